"""Kernels of the velocity and torque maps (the mathematics: :mod:`spmkin.statics`).

Per sample: the inverse kinematics in the working mode (:func:`.inverse.ik_sample`), the
joint axes, ``A`` (row K = ``w_K x v_K``) and ``b`` (``B = diag(b)``, ``b_K = (u_K x w_K) .
v_K``) as scalars, then one map chosen by ``mode``. The maps that invert ``A`` report
``eta_A = 1 / cond(A)`` (2-norm, one-sided Jacobi: accurate for the small singular value),
those that invert ``B`` the serial measure ``min_K |b_K| / (sin alpha1_K sin alpha2_K)``.
"""

from __future__ import annotations

import math

import numpy as np

from ..status import BAD_INPUT, NEAR_SINGULAR, OK
from .inverse import ik_sample
from .jit import canonical, chunk_kernel, inline_kernel, kernel, run_parallel, run_serial
from .params import unpack
from .vec3 import cross, dot, rotate9

#: omega = inv(A) B x (x = dtheta1)
OMEGA = 0
#: dtheta1 = inv(B) A x (x = omega); with aux of N rows, dtheta2, dtheta3 in aux[n]
RATES = 1
#: tau_platform = A^T inv(B) x (x = tau_motor)
TAU_PLATFORM = 2
#: tau_motor = B inv(A)^T x (x = tau_platform)
TAU_MOTOR = 3
#: tau_motor holding a payload: x[0] = (m c (3), g (3)); tau_platform = -(R m c) x g in aux[n]
GRAVITY = 4
#: the matrices only: y[n] = b, aux[n] = A (row-major), for spmkin.jacobians
MATRICES = 5


@inline_kernel
def jacobi_pair(p0, p1, p2, q0, q1, q2):
    """One Hestenes rotation making columns p and q orthogonal; the flag says if it rotated."""
    alpha = p0 * p0 + p1 * p1 + p2 * p2
    beta = q0 * q0 + q1 * q1 + q2 * q2
    gamma = p0 * q0 + p1 * q1 + p2 * q2
    if not abs(gamma) > 1e-15 * math.sqrt(alpha * beta):
        return p0, p1, p2, q0, q1, q2, False
    zeta = (beta - alpha) / (2.0 * gamma)
    if abs(zeta) > 1e150:
        t = 0.5 / zeta
    else:
        t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
    c = 1.0 / math.sqrt(1.0 + t * t)
    s = c * t
    return (c * p0 - s * q0, c * p1 - s * q1, c * p2 - s * q2,
            s * p0 + c * q0, s * p1 + c * q1, s * p2 + c * q2, True)


@kernel
def inverse_condition(a):
    """1 / cond(M) (2-norm) of the 3x3 matrix M given as its 9 entries (row-major); 0 for
    M = 0, NaN if an entry is not finite.

    Examples
    --------
    >>> import numpy as np
    >>> round(inverse_condition(tuple(np.diag([1.0, 2.0, 4.0]).ravel())), 12)
    0.25
    """
    for x in a:
        if not math.isfinite(x):
            return math.nan
    x0, x1, x2 = a[0], a[3], a[6]  # the three columns
    y0, y1, y2 = a[1], a[4], a[7]
    z0, z1, z2 = a[2], a[5], a[8]
    for _sweep in range(30):
        x0, x1, x2, y0, y1, y2, r1 = jacobi_pair(x0, x1, x2, y0, y1, y2)
        x0, x1, x2, z0, z1, z2, r2 = jacobi_pair(x0, x1, x2, z0, z1, z2)
        y0, y1, y2, z0, z1, z2, r3 = jacobi_pair(y0, y1, y2, z0, z1, z2)
        if not (r1 or r2 or r3):
            break
    s0 = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    s1 = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
    s2 = math.sqrt(z0 * z0 + z1 * z1 + z2 * z2)
    hi = max(s0, s1, s2)
    if hi == 0.0:
        return 0.0
    return min(s0, s1, s2) / hi


@inline_kernel
def cofactors(a):
    """The cofactor matrix C of M (9 entries, row-major): inv(M) = C^T / det(M)."""
    c00 = a[4] * a[8] - a[5] * a[7]
    c01 = a[5] * a[6] - a[3] * a[8]
    c02 = a[3] * a[7] - a[4] * a[6]
    c10 = a[2] * a[7] - a[1] * a[8]
    c11 = a[0] * a[8] - a[2] * a[6]
    c12 = a[1] * a[6] - a[0] * a[7]
    c20 = a[1] * a[5] - a[2] * a[4]
    c21 = a[2] * a[3] - a[0] * a[5]
    c22 = a[0] * a[4] - a[1] * a[3]
    return c00, c01, c02, c10, c11, c12, c20, c21, c22


@inline_kernel
def leg_axes(u, m, um, vp, link, r, ct, st, k):
    """w_K (from cos, sin theta1_K) and v_K = R v_K^P of leg k, as 6 scalars."""
    ca1 = link[k, 0]
    sa1 = link[k, 1]
    w0 = ca1 * u[k, 0] + sa1 * (ct * m[k, 0] + st * um[k, 0])
    w1 = ca1 * u[k, 1] + sa1 * (ct * m[k, 1] + st * um[k, 1])
    w2 = ca1 * u[k, 2] + sa1 * (ct * m[k, 2] + st * um[k, 2])
    v0, v1, v2 = rotate9(r, vp, k)
    return w0, w1, w2, v0, v1, v2


@inline_kernel
def leg_row(u, m, um, vp, link, r, ct, st, k):
    """Row k of A (w_K x v_K) and b_K = (u_K x w_K) . v_K."""
    w0, w1, w2, v0, v1, v2 = leg_axes(u, m, um, vp, link, r, ct, st, k)
    a0, a1, a2 = cross(w0, w1, w2, v0, v1, v2)
    c0, c1, c2 = cross(u[k, 0], u[k, 1], u[k, 2], w0, w1, w2)
    return a0, a1, a2, dot(c0, c1, c2, v0, v1, v2)


@inline_kernel
def matrices(u, m, um, vp, link, r, t2, t3, n):
    """A (9 entries, row-major) and b (3) of sample n, from the (cos, sin) theta1 that the
    inverse kinematics left in t2[n], t3[n]."""
    a0, a1, a2, b0 = leg_row(u, m, um, vp, link, r, t2[n, 0], t3[n, 0], 0)
    a3, a4, a5, b1 = leg_row(u, m, um, vp, link, r, t2[n, 1], t3[n, 1], 1)
    a6, a7, a8, b2 = leg_row(u, m, um, vp, link, r, t2[n, 2], t3[n, 2], 2)
    return (a0, a1, a2, a3, a4, a5, a6, a7, a8), (b0, b1, b2)


@kernel
def map_sample(R, n, u, m, um, vp, link, wm, t1, t2, t3, tol, mode, x, y, aux, cond):
    """Sample n of one map (``mode``); fills t1[n], y[n], cond[n] (and aux[n]); returns the
    status (OK, NEAR_SINGULAR, or the inverse kinematics' failure). t2[n], t3[n] are
    scratch."""
    status, _worst, _reach = ik_sample(R, n, u, m, um, vp, link, wm, t1, t2, t3, tol, False)
    if status != OK:
        for k in range(3):
            y[n, k] = math.nan
        if aux.shape[0] > n:
            for k in range(aux.shape[1]):
                aux[n, k] = math.nan
        cond[n] = math.nan
        return status
    r = (R[n, 0, 0], R[n, 0, 1], R[n, 0, 2], R[n, 1, 0], R[n, 1, 1], R[n, 1, 2],
         R[n, 2, 0], R[n, 2, 1], R[n, 2, 2])
    a, b = matrices(u, m, um, vp, link, r, t2, t3, n)
    if mode == MATRICES:
        for k in range(3):
            y[n, k] = b[k]
            w0, w1, w2, v0, v1, v2 = leg_axes(u, m, um, vp, link, r, t2[n, k], t3[n, k], k)
            aux[n, 9 + 3 * k] = w0
            aux[n, 10 + 3 * k] = w1
            aux[n, 11 + 3 * k] = w2
            aux[n, 18 + 3 * k] = v0
            aux[n, 19 + 3 * k] = v1
            aux[n, 20 + 3 * k] = v2
        for i in range(9):
            aux[n, i] = a[i]
        cond[n] = inverse_condition(a)
        return OK
    if mode == RATES or mode == TAU_PLATFORM:
        serial = math.inf
        for k in range(3):
            s = abs(b[k]) / (link[k, 1] * link[k, 3])
            if s < serial:
                serial = s
        cond[n] = serial
        status = NEAR_SINGULAR if serial < SERIAL_TOLERANCE else OK
        x0 = x[n % x.shape[0], 0]
        x1 = x[n % x.shape[0], 1]
        x2 = x[n % x.shape[0], 2]
        if serial == 0.0:
            for k in range(3):
                y[n, k] = math.nan
            if mode == RATES and aux.shape[0] > n and aux.shape[1] >= 6:
                for k in range(6):
                    aux[n, k] = math.nan
            return status
        if mode == TAU_PLATFORM:  # A^T (x / b)
            q0 = x0 / b[0]
            q1 = x1 / b[1]
            q2 = x2 / b[2]
            for i in range(3):
                y[n, i] = a[i] * q0 + a[3 + i] * q1 + a[6 + i] * q2
            return status
        for k in range(3):  # inv(B) A omega, then the passive rates per leg
            p0 = a[3 * k]
            p1 = a[3 * k + 1]
            p2 = a[3 * k + 2]
            dt1 = dot(p0, p1, p2, x0, x1, x2) / b[k]
            y[n, k] = dt1
            if aux.shape[0] > n and aux.shape[1] >= 6:
                # omega - dt1 u = dt2 w + dt3 v: cross with v and with w
                w0, w1, w2, v0, v1, v2 = leg_axes(u, m, um, vp, link, r, t2[n, k], t3[n, k], k)
                s0 = x0 - dt1 * u[k, 0]
                s1 = x1 - dt1 * u[k, 1]
                s2 = x2 - dt1 * u[k, 2]
                pp = dot(p0, p1, p2, p0, p1, p2)
                e0, e1, e2 = cross(s0, s1, s2, v0, v1, v2)
                f0, f1, f2 = cross(w0, w1, w2, s0, s1, s2)
                aux[n, k] = dot(e0, e1, e2, p0, p1, p2) / pp
                aux[n, 3 + k] = dot(f0, f1, f2, p0, p1, p2) / pp
        return status
    # the maps through inv(A)
    eta = inverse_condition(a)
    cond[n] = eta
    status = NEAR_SINGULAR if eta < PARALLEL_TOLERANCE else OK
    c = cofactors(a)
    det = a[0] * c[0] + a[1] * c[1] + a[2] * c[2]
    if mode == GRAVITY:
        g0 = x[0, 0]
        g1 = x[0, 1]
        g2 = x[0, 2]
        c0 = r[0] * g0 + r[1] * g1 + r[2] * g2  # R (m c)
        c1 = r[3] * g0 + r[4] * g1 + r[5] * g2
        c2 = r[6] * g0 + r[7] * g1 + r[8] * g2
        h0, h1, h2 = cross(c0, c1, c2, x[0, 3], x[0, 4], x[0, 5])
        x0 = -h0
        x1 = -h1
        x2 = -h2
        aux[n, 0] = x0
        aux[n, 1] = x1
        aux[n, 2] = x2
    else:
        x0 = x[n % x.shape[0], 0]
        x1 = x[n % x.shape[0], 1]
        x2 = x[n % x.shape[0], 2]
    if det == 0.0 or not math.isfinite(det):
        for k in range(3):
            y[n, k] = math.nan
        return status
    if mode == OMEGA:  # inv(A) (b * x) = C^T (b * x) / det
        q0 = b[0] * x0 / det
        q1 = b[1] * x1 / det
        q2 = b[2] * x2 / det
        for i in range(3):
            y[n, i] = c[i] * q0 + c[3 + i] * q1 + c[6 + i] * q2
        return status
    # TAU_MOTOR, GRAVITY: b * (inv(A)^T x) = b * (C x) / det
    for k in range(3):
        y[n, k] = b[k] * (c[3 * k] * x0 + c[3 * k + 1] * x1 + c[3 * k + 2] * x2) / det
    return status


#: Copies of spmkin.jacobians' tolerances (kept equal by tests/test_statics.py).
PARALLEL_TOLERANCE = 2e-6
SERIAL_TOLERANCE = 1e-10


@chunk_kernel
def map_chunk(P, R, mode, x, t1, y, aux, cond, status, tol, t2, t3, lo, hi):
    """The map ``mode`` over samples lo..hi-1 (t2, t3 (n, 3) scratch); returns the number of
    BAD_INPUT samples."""
    u, m, um, vp, link, wmp, _pairs, _frames = unpack(P)
    wm = wmp.reshape((1, 3)).copy()  # writable, as ik_chunk gets it
    bad = 0
    for i in range(lo, hi):
        status[i] = map_sample(R, i, u, m, um, vp, link, wm, t1, t2, t3, tol, mode, x, y, aux,
                               cond)
        bad += status[i] == BAD_INPUT
    return bad


def _map_args(P, R, mode, x, t1, y, aux, cond, status, tol):
    n = R.shape[0]
    return (P, canonical(R), int(mode), canonical(x), t1, y, aux, cond, status, float(tol),
            np.empty((n, 3)), np.empty((n, 3)))


def map_serial(P, R, mode, x, t1, y, aux, cond, status, tol):
    """The map ``mode`` over a batch; returns the number of BAD_INPUT samples."""
    return run_serial(map_chunk, R.shape[0], _map_args(P, R, mode, x, t1, y, aux, cond, status,
                                                       tol))


def map_parallel(P, R, mode, x, t1, y, aux, cond, status, tol):
    """:func:`map_serial` on every core."""
    return run_parallel(map_chunk, R.shape[0], _map_args(P, R, mode, x, t1, y, aux, cond,
                                                         status, tol))


@kernel
def map_one(P, R, mode, x, out, info, tol):
    """One sample: R (3, 3) of any layout, x (3,) (or (6,) = (m c, g) for GRAVITY); fills out
    (3,) and info = (status, condition, theta1 (3), tau_platform (3) for GRAVITY); returns the
    status (BAD_INPUT for a non-finite x or a matrix that is not a rotation)."""
    u, m, um, vp, link, wmp, _pairs, _frames = unpack(P)
    wm = wmp.reshape((1, 3)).copy()  # writable, as ik_chunk gets it
    R1 = np.empty((1, 3, 3))
    for i in range(3):
        for j in range(3):
            R1[0, i, j] = R[i, j]
    x1 = np.empty((1, x.shape[0]))
    finite = True
    for i in range(x.shape[0]):
        x1[0, i] = x[i]
        if not math.isfinite(x[i]):
            finite = False
    t1 = np.empty((1, 3))
    t2 = np.empty((1, 3))
    t3 = np.empty((1, 3))
    y = np.empty((1, 3))
    aux = np.empty((1, 3))
    cond = np.empty(1)
    s = map_sample(R1, 0, u, m, um, vp, link, wm, t1, t2, t3, tol, mode, x1, y, aux, cond)
    if not finite and s != BAD_INPUT:
        s = BAD_INPUT
        for k in range(3):
            y[0, k] = math.nan
            aux[0, k] = math.nan
    for k in range(3):
        out[k] = y[0, k]
        info[2 + k] = t1[0, k]
        info[5 + k] = aux[0, k]
    info[0] = s
    info[1] = cond[0]
    return s


@kernel
def capacity_sample(R, n, u, m, um, vp, link, wm, t1, t2, t3, tol, limits, d, out):
    """Torque capacity of sample n: out[n] = (isotropic, along d[n], weakest direction (3),
    eta_A); returns the inverse kinematics' status (OK) or its failure."""
    status, _worst, _reach = ik_sample(R, n, u, m, um, vp, link, wm, t1, t2, t3, tol, False)
    if status != OK:
        for k in range(6):
            out[n, k] = math.nan
        return status
    r = (R[n, 0, 0], R[n, 0, 1], R[n, 0, 2], R[n, 1, 0], R[n, 1, 1], R[n, 1, 2],
         R[n, 2, 0], R[n, 2, 1], R[n, 2, 2])
    t, b = matrices(u, m, um, vp, link, r, t2, t3, n)
    c = cofactors(t)
    det = abs(t[0] * c[0] + t[1] * c[1] + t[2] * c[2])
    # column K of J = inv(A) B is b_K C[K, :]^T / det: motor K limits |tau_platform| along it
    iso = math.inf
    best = -1
    for k in range(3):
        norm = abs(b[k]) * math.sqrt(c[3 * k] ** 2 + c[3 * k + 1] ** 2 + c[3 * k + 2] ** 2)
        if norm > 0.0:
            cap = limits[k] * det / norm
            if cap < iso:
                iso = cap
                best = k
    out[n, 0] = iso
    if best >= 0:
        s = 1.0 if b[best] >= 0.0 else -1.0
        nrm = math.sqrt(c[3 * best] ** 2 + c[3 * best + 1] ** 2 + c[3 * best + 2] ** 2)
        for i in range(3):
            out[n, 2 + i] = s * c[3 * best + i] / nrm
    else:
        for i in range(3):
            out[n, 2 + i] = math.nan
    # along d: tau_motor = b * (C d) / det; the largest t with |t tau_motor_K| <= limit_K
    j = n % d.shape[0]
    worst = 0.0
    for k in range(3):
        tk = abs(b[k] * (c[3 * k] * d[j, 0] + c[3 * k + 1] * d[j, 1] + c[3 * k + 2] * d[j, 2]))
        q = tk / limits[k]
        if q > worst:
            worst = q
    out[n, 1] = det / worst if worst > 0.0 else math.inf
    out[n, 5] = inverse_condition(t)
    return OK


@chunk_kernel
def capacity_chunk(P, R, limits, d, t1, out, status, tol, t2, t3, lo, hi):
    u, m, um, vp, link, wmp, _pairs, _frames = unpack(P)
    wm = wmp.reshape((1, 3)).copy()  # writable, as ik_chunk gets it
    bad = 0
    for i in range(lo, hi):
        status[i] = capacity_sample(R, i, u, m, um, vp, link, wm, t1, t2, t3, tol, limits, d,
                                    out)
        bad += status[i] == BAD_INPUT
    return bad


def capacity_serial(P, R, limits, d, t1, out, status, tol):
    """The capacity of a batch; returns the number of BAD_INPUT samples."""
    n = R.shape[0]
    return run_serial(capacity_chunk, n, (P, canonical(R), canonical(limits), canonical(d), t1,
                                          out, status, float(tol),
                                          np.empty((n, 3)), np.empty((n, 3))))


def capacity_parallel(P, R, limits, d, t1, out, status, tol):
    """:func:`capacity_serial` on every core."""
    n = R.shape[0]
    return run_parallel(capacity_chunk, n, (P, canonical(R), canonical(limits), canonical(d),
                                            t1, out, status, float(tol),
                                            np.empty((n, 3)), np.empty((n, 3))))


def matrices_serial(P, R, t1, b, aux, cond, status, tol):
    """A, b, w, v and eta_A of a batch (the MATRICES mode): b (n, 3), aux (n, 27) = A, w, v
    (row-major each), cond = eta_A. Returns the number of BAD_INPUT samples."""
    return map_serial(P, R, MATRICES, np.empty((1, 3)), t1, b, aux, cond, status, tol)


def matrices_parallel(P, R, t1, b, aux, cond, status, tol):
    """:func:`matrices_serial` on every core."""
    return map_parallel(P, R, MATRICES, np.empty((1, 3)), t1, b, aux, cond, status, tol)


@kernel
def jacobian_one(P, R, J, info, tol):
    """One sample: J = inv(A) B (3, 3) of R (3, 3) in the working mode, NaN where A is exactly
    singular or the pose unreachable; info = (status, eta_A, theta1 (3), serial measure);
    returns the status (NEAR_SINGULAR by the rule of spmkin.jacobians)."""
    u, m, um, vp, link, wmp, _pairs, _frames = unpack(P)
    wm = wmp.reshape((1, 3)).copy()  # writable, as ik_chunk gets it
    R1 = np.empty((1, 3, 3))
    for i in range(3):
        for j in range(3):
            R1[0, i, j] = R[i, j]
    t1 = np.empty((1, 3))
    t2 = np.empty((1, 3))
    t3 = np.empty((1, 3))
    b = np.empty((1, 3))
    aux = np.empty((1, 27))
    cond = np.empty(1)
    s = map_sample(R1, 0, u, m, um, vp, link, wm, t1, t2, t3, tol, MATRICES, b, b, aux, cond)
    for k in range(3):
        info[2 + k] = t1[0, k]
    info[1] = cond[0]
    if s != OK:
        for i in range(3):
            for j in range(3):
                J[i, j] = math.nan
        info[0] = s
        info[5] = math.nan
        return s
    a = (aux[0, 0], aux[0, 1], aux[0, 2], aux[0, 3], aux[0, 4], aux[0, 5], aux[0, 6], aux[0, 7],
         aux[0, 8])
    c = cofactors(a)
    det = a[0] * c[0] + a[1] * c[1] + a[2] * c[2]
    serial = math.inf
    for k in range(3):
        q = abs(b[0, k]) / (link[k, 1] * link[k, 3])
        if q < serial:
            serial = q
    info[5] = serial
    for i in range(3):
        for j in range(3):  # inv(A) = C^T / det
            J[i, j] = c[3 * j + i] * b[0, j] / det if det != 0.0 else math.nan
    if cond[0] < PARALLEL_TOLERANCE or serial < SERIAL_TOLERANCE:
        s = NEAR_SINGULAR
    info[0] = s
    return s


__all__ = ["GRAVITY", "MATRICES", "OMEGA", "PARALLEL_TOLERANCE", "RATES", "SERIAL_TOLERANCE",
           "TAU_MOTOR", "TAU_PLATFORM", "capacity_chunk", "capacity_parallel",
           "capacity_serial", "inverse_condition", "jacobian_one", "map_chunk", "map_one",
           "map_parallel", "map_sample", "map_serial", "matrices_serial", "matrices_parallel"]
