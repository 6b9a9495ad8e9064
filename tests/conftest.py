"""Shared test helpers: independent numpy implementations of the conventions, and strategies.

Nothing here calls the compiled kernels: these are the independent answers the kernels are
checked against.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

# the one-line notice of a first compilation (spmkin._kernels.notice) stays out of the CLI's
# one-line error contract checked on stderr; tests/test_warmup.py checks the notice itself
os.environ["SPMKIN_COMPILE_NOTICE"] = "0"

import spmkin  # noqa: E402


def pytest_sessionstart(session):
    """Compile every kernel once, up front, one process per core, before the tests start.

    A clean clone has an empty numba cache: without this, the first test of each solver (on
    each xdist worker) compiles it alone on one core. Only the controlling process does it
    (not the xdist workers, which start after it and load the cache), and only for a run of
    the whole suite (``python -m pytest`` with no paths); ``SPMKIN_TEST_WARMUP=0`` skips it.
    A warm cache makes it a few seconds of loading.
    """
    config = session.config
    if hasattr(config, "workerinput") or os.environ.get("SPMKIN_TEST_WARMUP", "1") == "0":
        return
    if config.args_source is not pytest.Config.ArgsSource.TESTPATHS:
        return
    import time

    from spmkin.warmup import warmup

    start = time.perf_counter()
    try:
        warmup()
    except Exception as exc:  # tests/test_warmup_groups.py fails on it; the tests still run
        print(f"\nspmkin warm-up failed ({exc}); the tests compile as they go", flush=True)
        return
    print(f"\nspmkin warm-up: kernels compiled or loaded in "
          f"{time.perf_counter() - start:.0f} s ({os.cpu_count()} processes)", flush=True)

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


def w0_reference(design: spmkin.Design):
    """w_K^0 (3, 3) from the conventions: the symmetric formulas, or the given per-leg rows."""
    u = np.asarray(design.base_axes)
    if design.legs is not None:
        return unit(np.asarray(design.legs.w0))
    if isinstance(design.base, tuple) and design.base[0] == "coaxial":
        s = design.base[1] + np.array([0.0, 2 * math.pi / 3, 4 * math.pi / 3])
        a1 = design.alpha1
        return np.stack([math.sin(a1) * np.cos(s), math.sin(a1) * np.sin(s),
                         np.full(3, math.cos(a1))], axis=-1)
    zc = np.asarray(design.symmetry_axis)
    m = unit(zc - (u @ zc)[:, None] * u)
    return math.cos(design.alpha1) * u + math.sin(design.alpha1) * m


def alpha2_reference(design: spmkin.Design):
    """(3,) alpha2_K."""
    if design.legs is not None:
        return np.asarray(design.legs.alpha2, float)
    return np.full(3, design.alpha2)


def axes_reference(design: spmkin.Design, R, theta1):
    """u, w, v (..., 3, 3) straight from the conventions' definitions."""
    u = np.asarray(design.base_axes)
    w0 = w0_reference(design)
    theta1 = np.asarray(theta1, float)
    Q = rot(np.broadcast_to(u, theta1.shape + (3,)), theta1)
    w = np.einsum("...kij,kj->...ki", Q, w0)
    v = np.einsum("...ij,kj->...ki", np.asarray(R), design.platform_axes)
    return np.broadcast_to(u, w.shape), w, v


def closure_reference(design, R, theta1):
    """(..., 3) loop-closure residuals w_K . v_K - cos(alpha2)."""
    _, w, v = axes_reference(design, R, theta1)
    return np.einsum("...ki,...ki->...k", w, v) - np.cos(alpha2_reference(design))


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
    vA = rot(p, alpha2_reference(design)[0]) @ wA  # w_A turned by alpha2_A about n(w_A, v_A)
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
    try:
        return spmkin.Design(alpha1 * DEG, alpha2 * DEG, beta * DEG, eta0 * DEG, base, mode)
    except spmkin.DesignError:  # a geometry whose legs cannot close anywhere is refused
        from hypothesis import assume
        assume(False)


def random_unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


@st.composite
def general_designs(draw):
    """Any 3-RRR SPM: per-leg random unit axes and link angles in (10, 170) deg, coaxial bases
    and per-leg perturbations of symmetric ones; only designs that close somewhere."""
    kind = draw(st.sampled_from(["random", "coaxial", "perturbed"]))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    mode = tuple(draw(st.sampled_from([-1, 1])) for _ in range(3))
    if kind == "coaxial":
        d = spmkin.Design.coaxial(draw(st.floats(40.0, 140.0)) * DEG,
                                  draw(st.floats(40.0, 140.0)) * DEG,
                                  draw(st.floats(30.0, 150.0)) * DEG,
                                  eta0=draw(st.floats(-180.0, 180.0)) * DEG,
                                  sigma0=draw(st.floats(-180.0, 180.0)) * DEG, working_mode=mode)
        if draw(st.booleans()):
            return d
        base = d
    elif kind == "perturbed":
        base = draw(designs())
    else:
        u = np.stack([random_unit(rng) for _ in range(3)])
        w0 = []
        for k in range(3):
            a1 = rng.uniform(10, 170) * DEG
            m = unit(np.cross(u[k], random_unit(rng)))
            w0.append(math.cos(a1) * u[k] + math.sin(a1) * m)
        vp = np.stack([random_unit(rng) for _ in range(3)])
        a2 = rng.uniform(10, 170, size=3) * DEG
        try:
            return spmkin.Design.from_axes(u, np.array(w0), a2, vp, mode)
        except spmkin.DesignError:
            from hypothesis import assume
            assume(False)
    # per-leg perturbation of a symmetric design (an as-built device), up to 2 deg
    scale = 2 * DEG
    u = np.array(base.base_axes) + rng.normal(scale=scale, size=(3, 3))
    w0 = np.array(base.w0) + rng.normal(scale=scale, size=(3, 3))
    vp = np.array(base.platform_axes) + rng.normal(scale=scale, size=(3, 3))
    a2 = np.array(base.alpha2_legs) + rng.normal(scale=scale, size=3)
    try:
        return spmkin.Design.from_axes(u, w0, a2, vp, base.working_mode,
                                       symmetry_axis=base.symmetry_axis)
    except spmkin.DesignError:
        from hypothesis import assume
        assume(False)


def reachable_pose(design, rng, tries=400):
    """A random rotation the design reaches in its working mode, or None."""
    for _ in range(tries):
        R = Rotation.from_rotvec(rng.normal(scale=0.6, size=3)).as_matrix() @ \
            design.central_rotation(rng.uniform(-math.pi, math.pi))
        if tries > 200 and _ > 200:
            R = Rotation.random(random_state=rng).as_matrix()
        if spmkin.inverse_kinematics(design, R).ok:
            return R
    return None


def scan_modes(design, theta1, n_grid=4000):
    """All assembly modes by a scan over theta2A, independent of the eliminant (any design):
    v_A on its cone about w_A, v_B on the intersection of the cone about w_B with the cone of
    the platform angle about v_A, and leg C's closure bracketed by brentq."""
    from scipy.optimize import brentq

    _, w, _ = axes_reference(design, np.eye(3), theta1)
    u = np.asarray(design.base_axes)
    vp = np.asarray(design.platform_axes)
    a2 = alpha2_reference(design)
    a1 = unit(np.cross(u[0], w[0]))
    cb = vp[0] @ vp[1]
    ca2b, ca2c = math.cos(a2[1]), math.cos(a2[2])

    def v_a(x):
        p = rot(w[0], x) @ a1
        return rot(p, a2[0]) @ w[0]

    def c2(x):
        vA = v_a(x)
        g_ = vA @ w[1]
        det = 1 - g_ * g_
        q = vA * (cb - g_ * ca2b) / det + w[1] * (ca2b - g_ * cb) / det
        return (1 - q @ q) / det

    def pose(x, branch):
        vA = v_a(x)
        g = vA @ w[1]
        det = 1 - g * g
        q = vA * (cb - g * ca2b) / det + w[1] * (ca2b - g * cb) / det
        c = (1 - q @ q) / det
        if c < -1e-12:
            return None
        vB = q + branch * math.sqrt(max(c, 0.0)) * np.cross(vA, w[1])
        nP = unit(np.cross(vp[0], vp[1]))
        nB = unit(np.cross(vA, vB))
        FB = np.stack([vA, nB, np.cross(vA, nB)], -1)
        FP = np.stack([vp[0], nP, np.cross(vp[0], nP)], -1)
        return FB @ FP.T

    def g(x, branch):
        R = pose(x, branch)
        return np.nan if R is None else w[2] @ (R @ vp[2]) - ca2c

    xs = np.linspace(-math.pi, math.pi, n_grid)
    c2s = np.array([c2(x) for x in xs])
    ends = [brentq(c2, xs[i], xs[i + 1], xtol=1e-16)
            for i in np.flatnonzero(np.sign(c2s[:-1]) * np.sign(c2s[1:]) < 0)]
    xs = np.sort(np.concatenate([xs, ends]))
    found = []
    for branch in (1, -1):
        vals = np.array([g(x, branch) for x in xs])
        for i in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0):
            x = brentq(g, xs[i], xs[i + 1], args=(branch,), xtol=1e-15)
            found.append(pose(x, branch))
    return found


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
