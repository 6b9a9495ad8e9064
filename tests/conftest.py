"""Shared test helpers: independent numpy implementations of the conventions, and strategies.

Nothing here calls the compiled kernels: these are the independent answers the kernels are
checked against.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import spmkin

settings.register_profile(
    "spmkin", deadline=None, max_examples=60, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
settings.load_profile("spmkin")

DEG = math.pi / 180.0


def rot(axis, angle):
    """Right-handed rotation matrices about unit axes (..., 3) by angles (...) (scipy)."""
    axis = np.asarray(axis, float)
    angle = np.asarray(angle, float)
    rv = axis * angle[..., None]
    return Rotation.from_rotvec(rv.reshape(-1, 3)).as_matrix().reshape(rv.shape[:-1] + (3, 3))


def sangle(a, b, axis):
    return np.arctan2(np.einsum("...i,...i", np.cross(a, b), axis), np.einsum("...i,...i", a, b))


def unit(a):
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def axes_reference(design: spmkin.Design, R, theta1):
    """u, w, v (..., 3, 3) straight from the conventions' definitions."""
    u = np.asarray(design.base_axes)
    zc = np.asarray(design.symmetry_axis)
    m = unit(zc - (u @ zc)[:, None] * u)
    w0 = math.cos(design.alpha1) * u + math.sin(design.alpha1) * m
    theta1 = np.asarray(theta1, float)
    Q = rot(np.broadcast_to(u, theta1.shape + (3,)), theta1)
    w = np.einsum("...kij,kj->...ki", Q, w0)
    v = np.einsum("...ij,kj->...ki", np.asarray(R), design.platform_axes)
    return np.broadcast_to(u, w.shape), w, v


def closure_reference(design, R, theta1):
    """(..., 3) loop-closure residuals w_K . v_K - cos(alpha2)."""
    _, w, v = axes_reference(design, R, theta1)
    return np.einsum("...ki,...ki->...k", w, v) - math.cos(design.alpha2)


def passive_reference(design, R, theta1):
    """theta2, theta3 (..., 3) from the conventions' definitions."""
    u, w, v = axes_reference(design, R, theta1)
    vn = np.roll(v, -1, axis=-2)
    t2 = sangle(unit(np.cross(u, w)), unit(np.cross(w, v)), w)
    t3 = sangle(unit(np.cross(w, v)), unit(np.cross(v, vn)), v)
    return t2, t3


def pose_from_leg_a(design, t1a, t2a, t3a):
    """The platform rotation of leg A's serial chain with joint angles (t1a, t2a, t3a)."""
    u, w, _ = axes_reference(design, np.eye(3), np.array([t1a, 0.0, 0.0]))
    uA, wA = u[0], w[0]
    a1 = unit(np.cross(uA, wA))
    p = rot(wA, t2a) @ a1                    # n(w_A, v_A)
    vA = rot(p, design.alpha2) @ wA          # w_A turned by alpha2 about n(w_A, v_A)
    r = rot(vA, t3a) @ p                     # n(v_A, v_B)
    vp = np.asarray(design.platform_axes)
    nP = unit(np.cross(vp[0], vp[1]))
    FB = np.stack([vA, r, np.cross(vA, r)], axis=-1)
    FP = np.stack([vp[0], nP, np.cross(vp[0], nP)], axis=-1)
    return FB @ FP.T


@st.composite
def designs(draw):
    alpha1 = draw(st.floats(25.0, 115.0))
    alpha2 = draw(st.floats(30.0, 130.0))
    beta = draw(st.floats(20.0, 110.0))
    eta0 = draw(st.floats(-180.0, 180.0))
    cone = draw(st.booleans())
    base = ("cone", draw(st.floats(25.0, 110.0)) * DEG) if cone else "orthogonal"
    mode = tuple(draw(st.sampled_from([-1, 1])) for _ in range(3))
    return spmkin.Design(alpha1 * DEG, alpha2 * DEG, beta * DEG, eta0 * DEG, base, mode)


@st.composite
def rotations(draw, spread=0.8):
    """Rotations around the central position of a design (applied later), as rotvecs."""
    rv = [draw(st.floats(-spread, spread)) for _ in range(3)]
    phi = draw(st.floats(-math.pi, math.pi))
    return np.array(rv), phi


def pose_near_center(design, rv, phi):
    return Rotation.from_rotvec(rv).as_matrix() @ design.central_rotation(phi)


@pytest.fixture
def haptic():
    return spmkin.Design.preset("haptic")


@pytest.fixture
def agile_eye():
    return spmkin.Design.preset("agile_eye")
