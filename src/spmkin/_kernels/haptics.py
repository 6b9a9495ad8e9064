"""Kernels of the haptic renderer (the mathematics: :mod:`spmkin.haptics`)."""

from __future__ import annotations

import math

import numpy as np

from ..status import BAD_INPUT, NEAR_SINGULAR, OK, SATURATED
from .jit import canonical, chunk_kernel, inline_kernel, kernel, run_parallel, run_serial
from .params import unpack
from .statics import TAU_MOTOR, map_sample
from .vec3 import cross, dot

#: Layout of the renderer's parameters: target R (9, row-major), spring stiffness, damping,
#: wall axis (3, {B}), wall pointer (3, {P}), wall half-angle, stiffness, damping, constant
#: torque (3), motor limits (3), spring on, wall on.
NPARAM = 28
#: Columns of a render output row: tau_motor (3), tau_platform rendered (3), demand (3),
#: scale, condition.
NOUT = 11


@inline_kernel
def rotvec(q0, q1, q2, q3, q4, q5, q6, q7, q8):
    """log(Q) as a rotation vector (angle in [0, pi]) of a rotation Q (9 entries)."""
    v0 = 0.5 * (q7 - q5)
    v1 = 0.5 * (q2 - q6)
    v2 = 0.5 * (q3 - q1)
    s = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    c = 0.5 * (q0 + q4 + q8 - 1.0)
    angle = math.atan2(s, c)
    if c > -0.9:
        f = 1.0 + angle * angle / 6.0 if s < 1e-8 else angle / s
        return f * v0, f * v1, f * v2
    # near pi: the axis from the symmetric part (1 - cos) n n^T = (Q + Q^T)/2 - cos I
    d0 = q0 - c
    d1 = q4 - c
    d2 = q8 - c
    if d0 >= d1 and d0 >= d2:
        n0, n1, n2 = d0, 0.5 * (q1 + q3), 0.5 * (q2 + q6)
    elif d1 >= d2:
        n0, n1, n2 = 0.5 * (q1 + q3), d1, 0.5 * (q5 + q7)
    else:
        n0, n1, n2 = 0.5 * (q2 + q6), 0.5 * (q5 + q7), d2
    norm = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if dot(n0, n1, n2, v0, v1, v2) < 0.0:
        norm = -norm
    return angle * n0 / norm, angle * n1 / norm, angle * n2 / norm


@kernel
def relative_rotvec(Ra, Rb):
    """log(Ra Rb^T) (rotation vector in {B}) of two (3, 3) rotations, as 3 scalars.

    Examples
    --------
    >>> import numpy as np
    >>> c, s = np.cos(0.3), np.sin(0.3)
    >>> Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    >>> [round(x, 12) + 0.0 for x in relative_rotvec(Rz, np.eye(3))]
    [0.0, 0.0, 0.3]
    """
    q = np.empty(9)
    for i in range(3):
        for j in range(3):
            q[3 * i + j] = Ra[i, 0] * Rb[j, 0] + Ra[i, 1] * Rb[j, 1] + Ra[i, 2] * Rb[j, 2]
    return rotvec(q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7], q[8])


@inline_kernel
def demand(R, n, omega, j, p):
    """The demanded platform torque (3 scalars, {B}) of sample n (omega row j)."""
    w0 = omega[j, 0]
    w1 = omega[j, 1]
    w2 = omega[j, 2]
    t0 = p[20]
    t1 = p[21]
    t2 = p[22]
    if p[26] != 0.0:  # spring-damper: k log(R_target R^T) - c omega
        q = np.empty(9)
        for i in range(3):
            for k in range(3):
                q[3 * i + k] = (p[3 * i] * R[n, k, 0] + p[3 * i + 1] * R[n, k, 1]
                                + p[3 * i + 2] * R[n, k, 2])
        e0, e1, e2 = rotvec(q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7], q[8])
        t0 += p[9] * e0 - p[10] * w0
        t1 += p[9] * e1 - p[10] * w1
        t2 += p[9] * e2 - p[10] * w2
    if p[27] != 0.0:  # the cone wall
        a0 = p[11]
        a1 = p[12]
        a2 = p[13]
        x0 = R[n, 0, 0] * p[14] + R[n, 0, 1] * p[15] + R[n, 0, 2] * p[16]
        x1 = R[n, 1, 0] * p[14] + R[n, 1, 1] * p[15] + R[n, 1, 2] * p[16]
        x2 = R[n, 2, 0] * p[14] + R[n, 2, 1] * p[15] + R[n, 2, 2] * p[16]
        c0, c1, c2 = cross(a0, a1, a2, x0, x1, x2)
        s = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        angle = math.atan2(s, dot(a0, a1, a2, x0, x1, x2))
        depth = angle - p[17]
        if depth > 0.0:
            if s > 0.0:
                n0 = c0 / s
                n1 = c1 / s
                n2 = c2 / s
            else:  # pointer opposite the axis: any axis perpendicular to it
                n0, n1, n2 = cross(a0, a1, a2, 1.0, 0.0, 0.0)
                if n0 * n0 + n1 * n1 + n2 * n2 < 0.25:
                    n0, n1, n2 = cross(a0, a1, a2, 0.0, 1.0, 0.0)
                norm = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
                n0 /= norm
                n1 /= norm
                n2 /= norm
            # push back towards the axis, damp only the motion into the wall
            f = p[18] * depth + p[19] * max(0.0, dot(n0, n1, n2, w0, w1, w2))
            t0 -= f * n0
            t1 -= f * n1
            t2 -= f * n2
    return t0, t1, t2


@kernel
def render_sample(R, n, u, m, um, vp, link, wm, t1, t2, t3, tol, omega, p, x, y, aux, cond,
                  out):
    """Sample n: out[n] = (tau_motor, tau_platform rendered, demand, scale, condition);
    returns the status (the map's, or SATURATED when scaled down)."""
    j = n % omega.shape[0]
    d0, d1, d2 = demand(R, n, omega, j, p)
    x[n, 0] = d0
    x[n, 1] = d1
    x[n, 2] = d2
    status = map_sample(R, n, u, m, um, vp, link, wm, t1, t2, t3, tol, TAU_MOTOR, x, y, aux,
                        cond)
    out[n, 6] = d0
    out[n, 7] = d1
    out[n, 8] = d2
    out[n, 10] = cond[n]
    if status != OK and status != NEAR_SINGULAR or not (
            math.isfinite(y[n, 0]) and math.isfinite(y[n, 1]) and math.isfinite(y[n, 2])):
        for k in range(6):
            out[n, k] = 0.0  # nothing rendered where the device cannot render
        out[n, 9] = 0.0
        return status
    scale = 1.0
    for k in range(3):
        a = abs(y[n, k])
        if a * scale > p[23 + k]:
            scale = p[23 + k] / a
    for k in range(3):
        out[n, k] = scale * y[n, k]
    out[n, 3] = scale * d0
    out[n, 4] = scale * d1
    out[n, 5] = scale * d2
    out[n, 9] = scale
    if status == OK and scale < 1.0:
        return SATURATED
    return status


@chunk_kernel
def render_chunk(P, R, omega, p, t1, out, status, tol, scratch, cond, lo, hi):
    """Samples lo..hi-1 (scratch (4, n, 3): theta2, theta3, x, y; cond (n,)); returns the number
    of BAD_INPUT samples."""
    u, m, um, vp, link, wmp, _pairs, _frames = unpack(P)
    wm = wmp.reshape((1, 3)).copy()  # writable, as ik_chunk gets it
    t2 = scratch[0]
    t3 = scratch[1]
    x = scratch[2]
    y = scratch[3]
    aux = np.empty((0, 3))
    bad = 0
    for i in range(lo, hi):
        status[i] = render_sample(R, i, u, m, um, vp, link, wm, t1, t2, t3, tol, omega, p, x,
                                  y, aux, cond, out)
        bad += status[i] == BAD_INPUT
    return bad


def render_serial(P, R, omega, p, t1, out, status, tol):
    """The rendering of a batch; returns the number of BAD_INPUT samples."""
    n = R.shape[0]
    return run_serial(render_chunk, n, (P, canonical(R), canonical(omega), canonical(p), t1,
                                        out, status, float(tol),
                                        np.empty((4, n, 3)), np.empty(n)))


def render_parallel(P, R, omega, p, t1, out, status, tol):
    """:func:`render_serial` on every core."""
    n = R.shape[0]
    return run_parallel(render_chunk, n, (P, canonical(R), canonical(omega), canonical(p), t1,
                                          out, status, float(tol),
                                          np.empty((4, n, 3)), np.empty(n)))


@kernel
def render_one(P, R, omega, p, out, tol):
    """One sample: R (3, 3) and omega (3,) of any layout; fills out (NOUT + 4,) = (the output
    row, theta1 (3), status) and returns the status (BAD_INPUT for non-finite omega)."""
    u, m, um, vp, link, wmp, _pairs, _frames = unpack(P)
    wm = wmp.reshape((1, 3)).copy()  # writable, as ik_chunk gets it
    R1 = np.empty((1, 3, 3))
    for i in range(3):
        for j in range(3):
            R1[0, i, j] = R[i, j]
    w = np.empty((1, 3))
    finite = True
    for k in range(3):
        w[0, k] = omega[k]
        if not math.isfinite(omega[k]):
            finite = False
    t1 = np.empty((1, 3))
    t2 = np.empty((1, 3))
    t3 = np.empty((1, 3))
    x = np.empty((1, 3))
    y = np.empty((1, 3))
    aux = np.empty((0, 3))
    cond = np.empty(1)
    row = np.empty((1, NOUT))
    if finite:
        s = render_sample(R1, 0, u, m, um, vp, link, wm, t1, t2, t3, tol, w, p, x, y, aux,
                          cond, row)
    else:
        s = BAD_INPUT
        for k in range(NOUT):
            row[0, k] = 0.0 if k < 6 or k == 9 else math.nan
        for k in range(3):
            t1[0, k] = math.nan
    for k in range(NOUT):
        out[k] = row[0, k]
    for k in range(3):
        out[NOUT + k] = t1[0, k]
    out[NOUT + 3] = s
    return s


__all__ = ["NOUT", "NPARAM", "relative_rotvec", "render_chunk", "render_one", "render_parallel",
           "render_sample", "render_serial", "rotvec"]
