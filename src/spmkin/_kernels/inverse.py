"""Kernels of the inverse kinematics (the mathematics: :mod:`spmkin.inverse`)."""

from __future__ import annotations

import math

from ..status import BAD_INPUT, DEGENERATE, OK, UNREACHABLE
from .jit import canonical, chunk_kernel, inline_kernel, kernel, run_parallel, run_serial
from .params import unpack
from .vec3 import cross, dot, rotate9, signed_angle


@inline_kernel
def entries(R, n):
    """The 9 entries of R[n] (row-major), as scalars."""
    return (R[n, 0, 0], R[n, 0, 1], R[n, 0, 2], R[n, 1, 0], R[n, 1, 1], R[n, 1, 2],
            R[n, 2, 0], R[n, 2, 1], R[n, 2, 2])


@kernel
def ik_sample(R, n, u, m, um, vp, link, wm, t1, t2, t3, tol, passive=True):
    """Sample n; fills t1[n], t2[n], t3[n] and returns (status, worst leg, reach).

    With ``passive`` False, t2[n] and t3[n] are left holding cos and sin of theta1 for
    :func:`passive_angles` to finish later."""
    r = entries(R, n)
    if not is_rotation(r, tol):
        for k in range(3):
            t1[n, k] = math.nan
            t2[n, k] = math.nan
            t3[n, k] = math.nan
        return BAD_INPUT, -1, math.nan
    status = OK
    worst = -1
    reach = 0.0
    for k in range(3):
        ca1 = link[k, 0]
        sa1 = link[k, 1]
        ca2 = link[k, 2]
        v0, v1, v2 = rotate9(r, vp, k)
        a = sa1 * dot(m[k, 0], m[k, 1], m[k, 2], v0, v1, v2)
        b = sa1 * dot(um[k, 0], um[k, 1], um[k, 2], v0, v1, v2)
        c = ca2 - ca1 * dot(u[k, 0], u[k, 1], u[k, 2], v0, v1, v2)
        rho = math.sqrt(a * a + b * b)
        if rho < 1e-14:
            status = DEGENERATE
            reach = math.inf
            worst = k
            continue
        ratio = abs(c) / rho
        if ratio > reach:
            reach = ratio
        if ratio > 1.0 + 1e-12:
            if status == OK:
                status = UNREACHABLE
                worst = k
            continue
        # t = atan2(b, a) - s_K arccos(c / rho), with its cosine and sine found algebraically
        cd = min(1.0, max(-1.0, c / rho))
        sd = -wm[n % wm.shape[0], k] * math.sqrt(max(0.0, 1.0 - cd * cd))  # (1, 3) or (N, 3)
        ct = (a * cd - b * sd) / rho
        st = (b * cd + a * sd) / rho
        t1[n, k] = math.atan2(st, ct)
        t2[n, k] = ct  # scratch until the second pass overwrites it
        t3[n, k] = st
    if status != OK:
        for k in range(3):
            t1[n, k] = math.nan
            t2[n, k] = math.nan
            t3[n, k] = math.nan
        return status, worst, reach
    if passive:
        passive_angles(r, n, u, m, um, vp, link, t2, t3)
    return OK, -1, reach


@kernel
def passive_angles(r, n, u, m, um, vp, link, t2, t3):
    """Turn (cos theta1, sin theta1) held in t2[n], t3[n] into theta2, theta3 (in place)."""
    for k in range(3):
        ca1 = link[k, 0]
        sa1 = link[k, 1]
        v0, v1, v2 = rotate9(r, vp, k)
        n0, n1, n2 = rotate9(r, vp, (k + 1) % 3)
        ct = t2[n, k]
        st = t3[n, k]
        if math.isnan(ct):
            continue
        w0 = ca1 * u[k, 0] + sa1 * (ct * m[k, 0] + st * um[k, 0])
        w1 = ca1 * u[k, 1] + sa1 * (ct * m[k, 1] + st * um[k, 1])
        w2 = ca1 * u[k, 2] + sa1 * (ct * m[k, 2] + st * um[k, 2])
        uw0, uw1, uw2 = cross(u[k, 0], u[k, 1], u[k, 2], w0, w1, w2)
        wv0, wv1, wv2 = cross(w0, w1, w2, v0, v1, v2)
        vv0, vv1, vv2 = cross(v0, v1, v2, n0, n1, n2)
        t2[n, k] = signed_angle(uw0, uw1, uw2, wv0, wv1, wv2, w0, w1, w2)
        t3[n, k] = signed_angle(wv0, wv1, wv2, vv0, vv1, vv2, v0, v1, v2)


@chunk_kernel
def passive_chunk(P, R, t2, t3, lo, hi):
    u, m, um, vp, link, _wm, _pairs, _frames = unpack(P)
    for n in range(lo, hi):
        r = entries(R, n)
        passive_angles(r, n, u, m, um, vp, link, t2, t3)


def passive_serial(P, R, t2, t3):
    """theta2, theta3 of a batch from (cos, sin) of theta1 in t2, t3 (in place)."""
    run_serial(passive_chunk, R.shape[0], (P, canonical(R), t2, t3))


def passive_parallel(P, R, t2, t3):
    """:func:`passive_serial` on every core."""
    run_parallel(passive_chunk, R.shape[0], (P, canonical(R), t2, t3))


@inline_kernel
def is_rotation(r, tol):
    """R (its 9 entries, row-major) is finite, orthonormal and of determinant +1 within tol.

    Examples
    --------
    >>> import numpy as np
    >>> is_rotation(tuple(np.eye(3).ravel()), 1e-9)
    True
    >>> is_rotation(tuple(np.diag([1.0, 1.0, -1.0]).ravel()), 1e-9)  # a reflection
    False
    """
    for x in r:
        if not math.isfinite(x):
            return False
    for i in range(3):
        for j in range(3):
            g = r[i] * r[j] + r[3 + i] * r[3 + j] + r[6 + i] * r[6 + j]
            if abs(g - (1.0 if i == j else 0.0)) > tol:
                return False
    det = (r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6])
           + r[2] * (r[3] * r[7] - r[4] * r[6]))
    return abs(det - 1.0) <= tol


@chunk_kernel
def ik_chunk(P, R, wm, t1, t2, t3, status, worst, reach, tol, lo, hi):
    u, m, um, vp, link, _wm, _pairs, _frames = unpack(P)
    bad = 0
    for n in range(lo, hi):
        status[n], worst[n], reach[n] = ik_sample(R, n, u, m, um, vp, link, wm, t1, t2, t3,
                                                  tol, False)
        bad += status[n] == BAD_INPUT
    return bad


def ik_serial(P, R, wm, t1, t2, t3, status, worst, reach, tol):
    """theta1 of a batch (t2, t3 left holding cos and sin of theta1 for the passive pass);
    returns the number of BAD_INPUT samples."""
    return run_serial(ik_chunk, R.shape[0], (P, canonical(R), canonical(wm), t1, t2, t3,
                                             status, worst, reach, float(tol)))


def ik_parallel(P, R, wm, t1, t2, t3, status, worst, reach, tol):
    """:func:`ik_serial` on every core."""
    return run_parallel(ik_chunk, R.shape[0], (P, canonical(R), canonical(wm), t1, t2, t3,
                                               status, worst, reach, float(tol)))
