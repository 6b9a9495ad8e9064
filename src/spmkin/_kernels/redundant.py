"""Kernels of the redundant forward kinematics: the closed form from a fourth sensor and its
covariance (the mathematics: :mod:`spmkin.redundant`).

The batch kernel (issue 20). :func:`redundant_cov_rows` loops over the samples itself (a
call of a per-sample kernel with thirteen array arguments cost about 100 ns per sample in
reference counts) and takes one cosine and one sine per actuated angle (:func:`_axes`; the
axes w_K were recomputed by each helper, eight cosine/sine pairs per sample). Results are
unchanged to the bit (R, covariance, condition, residual, margin, sigma, consistency,
nonlinearity, hidden fault, statuses; 1e5 noisy workspace readings of each of four presets,
sensors theta3A, theta2B, theta3C). CPU time per sample of the serial kernel (1e5 haptic
readings, best of 7, the 2-core machine at load average 5-6): 624 -> 400-410 ns. First call
with an empty cache (CPU time of a 600-sample call, the IK of its branch check included,
load 5-6): 11.5-12.8 -> 11.6 s, not the 5 s of the issue: what is left is LLVM optimising
one large function (one copy per inlined helper) and typing it; forcing the whole loop
into the chunk (one compiled function) compiled 2 s slower, and numba inlining the sample
into its loop 5 s slower.
"""

from __future__ import annotations

import math

import numpy as np

from ..status import BAD_INPUT, ILL_POSED, INCONSISTENT, OK, UNCERTAIN
from .closure import (
    closure_residual,
    equations_at_x,
    equations_at_y,
    equations_from_axis,
    frame_from_axis,
    io_coefficients,
    rotation_from_leading,
)
from .jit import canonical, chunk_kernel, inline_kernel, kernel, run_parallel, run_serial
from .params import unpack
from .vec3 import cross, dot, rotate9

#: Columns of a result buffer: R (9, row-major), condition, residual, status, covariance (9),
#: margin, sigma, consistency, nonlinearity, hidden fault (named once below; the rooms read
#: the buffer by these names).
NCOL = 26
COL_R = slice(0, 9)  #: the rotation, row-major
COL_CONDITION = 9
COL_RESIDUAL = 10
COL_STATUS = 11
COL_COVARIANCE = slice(12, 21)  #: the covariance, row-major
COL_MARGIN = 21
COL_SIGMA = 22
COL_CONSISTENCY = 23
COL_NONLINEARITY = 24
COL_HIDDEN = 25
#: Non-centrality (noise sigmas of the redundancy) a fault must reach to be detected by the
#: two-sided 1 - 1e-4 consistency test with 80 % power: 3.8906 + 0.8416.
DETECTION_SIGMAS = 4.7322
#: Codes of :func:`redundant_sample` (the closed form without its covariance, for the global
#: search's candidates); :func:`redundant_cov_sample` returns spmkin.status codes.
RED_OK = 0
RED_ILL_POSED = 1
RED_INCONSISTENT = 2
RED_BAD_INPUT = 3  # a non-finite reading: raised as an exception, never returned


@kernel
def redundant_sample(u, m, um, vp, link, pairs, frames, lead, joint, theta1, values, n,
                     min_condition, max_residual, frame, E, out):
    """Sample n; fills out[n] = (R row-major, condition, residual); returns the status."""
    th = (theta1[n, 0], theta1[n, 1], theta1[n, 2])
    value = values[n]
    if not (math.isfinite(th[0]) and math.isfinite(th[1]) and math.isfinite(th[2])
            and math.isfinite(value)):
        out[n] = math.nan
        return RED_BAD_INPUT
    io_coefficients(u, m, um, link, pairs, lead, th, frame, E)
    c = math.cos(value)
    s = math.sin(value)
    # each equation as a cos(z) + b sin(z) + r = 0 in the unknown angle z
    if joint == 2:  # x known (paper eqs. 1-2)
        a1, b1, r1, a2, b2, r2 = equations_at_x(E, c, s)
    else:  # y known (paper eq. 12)
        a1, b1, r1, a2, b2, r2 = equations_at_y(E, c, s)
    det = a1 * b2 - a2 * b1
    scale = math.sqrt((a1 * a1 + b1 * b1) * (a2 * a2 + b2 * b2))
    condition = abs(det) / scale if scale > 0.0 else 0.0
    if det == 0.0 or not condition >= min_condition:
        out[n] = math.nan
        out[n, 9] = condition
        return RED_ILL_POSED
    cz = (b1 * r2 - b2 * r1) / det
    sz = -(a1 * r2 - a2 * r1) / det
    # atan2 of the paper's eqs. (11) and (13), taken as a direction in the plane
    nz = math.sqrt(cz * cz + sz * sz)
    if nz == 0.0:  # both equations are satisfied by no direction: nothing to normalise
        out[n] = math.nan
        out[n, 9] = condition
        return RED_INCONSISTENT
    if joint == 2:
        cx, sx, cy, sy = c, s, cz / nz, sz / nz
    else:
        cx, sx, cy, sy = cz / nz, sz / nz, c, s
    r = rotation_from_leading(frame, link, frames, lead, cx, sx, cy, sy)
    for i in range(9):
        out[n, i] = r[i]
    residual = closure_residual(r, u, m, um, vp, link, th)
    out[n, 9] = condition
    out[n, 10] = residual
    if not residual <= max_residual:
        return RED_INCONSISTENT
    return RED_OK


@inline_kernel
def _eqs(E, joint, c, s):
    """The two closure equations as a_k cos z + b_k sin z + r_k in the unknown angle z."""
    if joint == 2:
        return equations_at_x(E, c, s)
    return equations_at_y(E, c, s)


@inline_kernel
def _leg_partials(r, u, vp, k, w0, w1, w2, lead, a0, a1, a2, cu, su):
    """d(A_k, B_k, C_k) / d theta1_k and / d theta1_L of leg k's closure equation
    ``A_k cos z + B_k sin z + C_k = w_k . v_k(z) - cos(alpha2)``, z the unknown angle about
    the axis a. Both are ``h . v_k(z)`` for a direction h: h = u_k x w_k (w_k turns about
    u_k), h = w_k x u_L (the leading chain turns about u_L, i.e. w_k turns the other way
    relative to it); w = w_k."""
    v0, v1, v2 = rotate9(r, vp, k)
    av = dot(a0, a1, a2, v0, v1, v2)
    p0, p1, p2 = v0 - av * a0, v1 - av * a1, v2 - av * a2
    t0, t1, t2 = cross(a0, a1, a2, p0, p1, p2)
    # v_k(z) = av a + cos z P + sin z Q (p turned back from the estimate's angle)
    P0, P1, P2 = cu * p0 - su * t0, cu * p1 - su * t1, cu * p2 - su * t2
    Q0, Q1, Q2 = su * p0 + cu * t0, su * p1 + cu * t1, su * p2 + cu * t2
    h0, h1, h2 = cross(u[k, 0], u[k, 1], u[k, 2], w0, w1, w2)
    g0, g1, g2 = cross(w0, w1, w2, u[lead, 0], u[lead, 1], u[lead, 2])
    return ((dot(h0, h1, h2, P0, P1, P2), dot(h0, h1, h2, Q0, Q1, Q2),
             dot(h0, h1, h2, a0, a1, a2) * av),
            (dot(g0, g1, g2, P0, P1, P2), dot(g0, g1, g2, Q0, Q1, Q2),
             dot(g0, g1, g2, a0, a1, a2) * av))


@kernel
def _extreme_eigenvalues(a00, a01, a02, a11, a12, a22):
    """Largest and smallest eigenvalues of a symmetric 3x3 matrix (trigonometric closed form)."""
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00 = a00 - q
    b11 = a11 - q
    b22 = a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1
    if not p2 > 0.0:
        return q, q
    p = math.sqrt(p2 / 6.0)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
           + a02 * (a01 * a12 - b11 * a02))
    r = 0.5 * det / (p * p * p)
    r = min(1.0, max(-1.0, r))
    phi = math.acos(r) / 3.0
    return q + 2.0 * p * math.cos(phi), q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)


@inline_kernel
def _through_solve(da1, db1, dr1, da2, db2, dr2, a1, b1, a2, b2, det, cz, sz, nz2):
    """One input's change of the equations' coefficients carried through ``q = -M^-1 r``
    (implicit function: dq = -M^-1 (dM q + dr)): returns (dz, d|q| / |q|, |dM|_F^2)."""
    g1 = da1 * cz + db1 * sz + dr1
    g2 = da2 * cz + db2 * sz + dr2
    dq0 = -(b2 * g1 - b1 * g2) / det
    dq1 = -(a1 * g2 - a2 * g1) / det
    return ((cz * dq1 - sz * dq0) / nz2, (cz * dq0 + sz * dq1) / nz2,
            da1 * da1 + db1 * db1 + da2 * da2 + db2 * db2)


@inline_kernel
def _axes(u, m, um, link, th):
    """w_A, w_B, w_C (a 9-tuple, row K = w_K) with one cosine and one sine per leg: the
    arithmetic of :func:`~spmkin._kernels.vec3.intermediate_axis`, which the closed form
    called eight times per sample."""
    c0 = math.cos(th[0])
    s0 = math.sin(th[0])
    c1 = math.cos(th[1])
    s1 = math.sin(th[1])
    c2 = math.cos(th[2])
    s2 = math.sin(th[2])
    return (link[0, 0] * u[0, 0] + link[0, 1] * (c0 * m[0, 0] + s0 * um[0, 0]),
            link[0, 0] * u[0, 1] + link[0, 1] * (c0 * m[0, 1] + s0 * um[0, 1]),
            link[0, 0] * u[0, 2] + link[0, 1] * (c0 * m[0, 2] + s0 * um[0, 2]),
            link[1, 0] * u[1, 0] + link[1, 1] * (c1 * m[1, 0] + s1 * um[1, 0]),
            link[1, 0] * u[1, 1] + link[1, 1] * (c1 * m[1, 1] + s1 * um[1, 1]),
            link[1, 0] * u[1, 2] + link[1, 1] * (c1 * m[1, 2] + s1 * um[1, 2]),
            link[2, 0] * u[2, 0] + link[2, 1] * (c2 * m[2, 0] + s2 * um[2, 0]),
            link[2, 0] * u[2, 1] + link[2, 1] * (c2 * m[2, 1] + s2 * um[2, 1]),
            link[2, 0] * u[2, 2] + link[2, 1] * (c2 * m[2, 2] + s2 * um[2, 2]))


@inline_kernel
def _io_from_axes(u, link, pairs, lead, W, frame, E):
    """:func:`~spmkin._kernels.closure.io_coefficients` (with its leading frame) from the
    axes W of :func:`_axes`, to the bit."""
    frame_from_axis(u, lead, W[3 * lead], W[3 * lead + 1], W[3 * lead + 2], frame)
    for k in range(2):
        leg = (lead + 1 + k) % 3
        equations_from_axis(link, pairs, lead, k, leg, W[3 * leg], W[3 * leg + 1], W[3 * leg + 2],
                            frame, E)


@inline_kernel
def _residual_from_axes(r, W, vp, link):
    """:func:`~spmkin._kernels.closure.closure_residual` from the axes W, to the bit."""
    worst = 0.0
    for k in range(3):
        v0 = r[0] * vp[k, 0] + r[1] * vp[k, 1] + r[2] * vp[k, 2]
        v1 = r[3] * vp[k, 0] + r[4] * vp[k, 1] + r[5] * vp[k, 2]
        v2 = r[6] * vp[k, 0] + r[7] * vp[k, 1] + r[8] * vp[k, 2]
        e = abs(dot(W[3 * k], W[3 * k + 1], W[3 * k + 2], v0, v1, v2) - link[k, 2])
        if e > worst or math.isnan(e):
            worst = e
    return worst


#: rotation_from_leading compiled into its caller here (the same Python function: one fewer
#: compiled function on the closed form's first call)
_rotation_inline = inline_kernel(rotation_from_leading.py_func)


@kernel
def redundant_cov_sample(u, m, um, vp, link, pairs, frames, lead, joint, theta1, values, n,
                         sig, lim, frame, E, out):
    """Sample n with its covariance: fills out[n] (see ``NCOL``) but the status, returns it
    (:func:`redundant_cov_rows` on the one sample).

    sig (4,): noise of theta1A, theta1B, theta1C and the 4th reading; lim (6,): min_margin,
    max_sigma, max_nonlinearity, min_condition, max_residual, max_consistency.
    frame (3, 3) and E (2, 3, 3) are work arrays.
    """
    keep = out[n, 11]
    redundant_cov_rows(u, m, um, vp, link, pairs, frames, lead, joint, theta1, values, sig,
                       lim, frame, E, out, n, n + 1)
    st = int(out[n, 11])
    out[n, 11] = keep
    return st


@kernel
def redundant_cov_rows(u, m, um, vp, link, pairs, frames, lead, joint, theta1, values, sig,
                       lim, frame, E, out, lo, hi):
    """Samples lo .. hi - 1 with their covariance: fills out[n] (see ``NCOL``), the status
    included; returns the number of BAD_INPUT samples. sig (4,): noise of theta1A, theta1B,
    theta1C and the 4th reading; lim (6,): min_margin, max_sigma, max_nonlinearity,
    min_condition, max_residual, max_consistency; frame (3, 3) and E (2, 3, 3) are work
    arrays. The loop is inside, not a call of a per-sample kernel: passing the thirteen
    arrays to a compiled function cost about 100 ns per sample in reference counts.
    """
    min_margin, max_sigma, max_nonlinearity, min_condition, max_residual = (
        lim[0], lim[1], lim[2], lim[3], lim[4])
    max_consistency = lim[5]
    bad = 0
    for n in range(lo, hi):
        th = (theta1[n, 0], theta1[n, 1], theta1[n, 2])
        value = values[n]
        for i in range(NCOL):
            out[n, i] = math.nan
        if not (math.isfinite(th[0]) and math.isfinite(th[1]) and math.isfinite(th[2])
                and math.isfinite(value)):
            out[n, 11] = BAD_INPUT
            bad += 1
            continue
        W = _axes(u, m, um, link, th)
        _io_from_axes(u, link, pairs, lead, W, frame, E)
        c = math.cos(value)
        s = math.sin(value)
        a1, b1, r1, a2, b2, r2 = _eqs(E, joint, c, s)
        det = a1 * b2 - a2 * b1
        f2 = a1 * a1 + b1 * b1 + a2 * a2 + b2 * b2
        scale = math.sqrt((a1 * a1 + b1 * b1) * (a2 * a2 + b2 * b2))
        condition = abs(det) / scale if scale > 0.0 else 0.0
        out[n, 9] = condition
        if det == 0.0:
            out[n, 21] = 0.0
            out[n, 11] = ILL_POSED
            continue
        cz = (b1 * r2 - b2 * r1) / det
        sz = -(a1 * r2 - a2 * r1) / det
        nz2 = cz * cz + sz * sz
        if nz2 == 0.0:  # both equations are satisfied by no direction: nothing to normalise
            out[n, 11] = INCONSISTENT
            continue
        nz = math.sqrt(nz2)
        cu = cz / nz
        su = sz / nz
        if joint == 2:
            cx, sx, cy, sy = c, s, cu, su
        else:
            cx, sx, cy, sy = cu, su, c, s
        r = _rotation_inline(frame, link, frames, lead, cx, sx, cy, sy)
        l1 = (lead + 1) % 3
        l2 = (lead + 2) % 3
        # axis of the unknown angle: w_L (x unknown) or v_L (y unknown)
        if joint == 2:
            ax0, ax1, ax2 = rotate9(r, vp, lead)
        else:
            ax0, ax1, ax2 = frame[0, 0], frame[0, 1], frame[0, 2]
        # coefficients of equation k with respect to theta1_k and theta1_L (see the module doc)
        o1, q1 = _leg_partials(r, u, vp, l1, W[3 * l1], W[3 * l1 + 1], W[3 * l1 + 2], lead,
                               ax0, ax1, ax2, cu, su)
        o2, q2 = _leg_partials(r, u, vp, l2, W[3 * l2], W[3 * l2 + 1], W[3 * l2 + 2], lead,
                               ax0, ax1, ax2, cu, su)
        dl = (q1[0], q1[1], q1[2], q2[0], q2[1], q2[2])
        do = (o1[0], o1[1], o1[2], o2[0], o2[1], o2[2])
        # with respect to the reading: E is linear in (1, cos, sin) of the known angle
        e0 = _eqs(E, joint, 0.0, 0.0)
        e1 = _eqs(E, joint, -s, c)
        dv = (e1[0] - e0[0], e1[1] - e0[1], e1[2] - e0[2], e1[3] - e0[3], e1[4] - e0[4],
              e1[5] - e0[5])
        # per input (theta1_L, theta1_L+1, theta1_L+2, value): d(equation k)/d input at q, the
        # change of z through q = -M^-1 r (implicit function), and |dM|_F^2
        s_l = sig[lead]
        s_1 = sig[l1]
        s_2 = sig[l2]
        s_v = sig[3]
        dz_l, dn_l, f_l = _through_solve(dl[0], dl[1], dl[2], dl[3], dl[4], dl[5], a1, b1, a2, b2,
                                         det, cz, sz, nz2)
        dz_1, dn_1, f_1 = _through_solve(do[0], do[1], do[2], 0.0, 0.0, 0.0, a1, b1, a2, b2, det,
                                         cz, sz, nz2)
        dz_2, dn_2, f_2 = _through_solve(0.0, 0.0, 0.0, do[3], do[4], do[5], a1, b1, a2, b2, det,
                                         cz, sz, nz2)
        dz_v, dn_v, f_v = _through_solve(dv[0], dv[1], dv[2], dv[3], dv[4], dv[5], a1, b1, a2, b2,
                                         det, cz, sz, nz2)
        dm2 = s_l * s_l * f_l + s_1 * s_1 * f_1 + s_2 * s_2 * f_2 + s_v * s_v * f_v
        # distance of the 2x2 system to the singular set, in units of its noise
        smax2 = 0.5 * (f2 + math.sqrt(max(f2 * f2 - 4.0 * det * det, 0.0)))
        smin = abs(det) / math.sqrt(smax2)
        margin = smin / math.sqrt(dm2) if dm2 > 0.0 else math.inf
        out[n, 21] = margin
        residual = _residual_from_axes(r, W, vp, link)
        out[n, 10] = residual
        # rotation-vector Jacobian in {B}: e = u_L d theta1_L + w_L dx + v_L dy
        ul0, ul1, ul2 = u[lead, 0], u[lead, 1], u[lead, 2]
        w0, w1, w2 = frame[0, 0], frame[0, 1], frame[0, 2]
        v0, v1, v2 = rotate9(r, vp, lead)
        if joint == 2:  # z = y about v_L; the value x about w_L
            z0, z1, z2, k0, k1, k2 = v0, v1, v2, w0, w1, w2
        else:  # z = x about w_L; the value y about v_L
            z0, z1, z2, k0, k1, k2 = w0, w1, w2, v0, v1, v2
        # columns of J (theta1_L, theta1_L+1, theta1_L+2, value), each scaled by its sigma
        j00, j01, j02 = s_l * (ul0 + z0 * dz_l), s_l * (ul1 + z1 * dz_l), s_l * (ul2 + z2 * dz_l)
        j10, j11, j12 = s_1 * z0 * dz_1, s_1 * z1 * dz_1, s_1 * z2 * dz_1
        j20, j21, j22 = s_2 * z0 * dz_2, s_2 * z1 * dz_2, s_2 * z2 * dz_2
        j30, j31, j32 = s_v * (k0 + z0 * dz_v), s_v * (k1 + z1 * dz_v), s_v * (k2 + z2 * dz_v)
        c00 = j00 * j00 + j10 * j10 + j20 * j20 + j30 * j30
        c01 = j00 * j01 + j10 * j11 + j20 * j21 + j30 * j31
        c02 = j00 * j02 + j10 * j12 + j20 * j22 + j30 * j32
        c11 = j01 * j01 + j11 * j11 + j21 * j21 + j31 * j31
        c12 = j01 * j02 + j11 * j12 + j21 * j22 + j31 * j32
        c22 = j02 * j02 + j12 * j12 + j22 * j22 + j32 * j32
        var_n = ((s_l * dn_l) ** 2 + (s_1 * dn_1) ** 2 + (s_2 * dn_2) ** 2 + (s_v * dn_v) ** 2)
        out[n, 12], out[n, 13], out[n, 14] = c00, c01, c02
        out[n, 15], out[n, 16], out[n, 17] = c01, c11, c12
        out[n, 18], out[n, 19], out[n, 20] = c02, c12, c22
        lmax, lmin = _extreme_eigenvalues(c00, c01, c02, c11, c12, c22)
        sigma = math.sqrt(max(lmax, 0.0))
        out[n, 22] = sigma
        # second-order leak of the largest error into the best-known direction
        nonlinearity = sigma * max(max(s_l, s_1), max(s_2, s_v)) / math.sqrt(lmin) \
            if lmin > 0.0 else math.inf
        out[n, 24] = nonlinearity
        # the one redundancy: |q| = 1 for consistent readings; its normalised deviation
        # the largest fault on one reading that the consistency test misses (80 % power), rad
        hidden = 0.0
        sd_n = math.sqrt(var_n)
        for dn in (dn_l, dn_1, dn_2, dn_v):
            b = DETECTION_SIGMAS * sd_n / abs(dn) if dn != 0.0 else math.inf
            if b > hidden:
                hidden = b
        out[n, 25] = min(hidden, math.pi)  # pi: any fault can hide
        if var_n > 0.0:
            consistency = (nz - 1.0) / math.sqrt(var_n)
        else:  # no noise reaches |q|: consistent readings give |q| = 1 to rounding
            consistency = 0.0 if abs(nz - 1.0) <= 1e-12 else math.inf
        out[n, 23] = consistency
        if not (margin >= min_margin and condition >= min_condition):
            out[n, 11] = ILL_POSED
            continue
        for i in range(9):
            out[n, i] = r[i]
        if not (residual <= max_residual and abs(consistency) <= max_consistency):
            out[n, 11] = INCONSISTENT
            continue
        if not (sigma <= max_sigma and nonlinearity <= max_nonlinearity):
            out[n, 11] = UNCERTAIN
            continue
        out[n, 11] = OK
    return bad


@chunk_kernel
def redundant_cov_chunk(P, lead, joint, theta1, value, sig, lim, out, lo, hi):
    u, m, um, vp, link, _wm, pairs, frames = unpack(P)
    frame = np.empty((3, 3))
    E = np.empty((2, 3, 3))
    return redundant_cov_rows(u, m, um, vp, link, pairs, frames, lead, joint, theta1, value,
                              sig, lim, frame, E, out, lo, hi)


def redundant_cov_serial(P, lead, joint, theta1, value, sig, lim, out):
    """The closed form with its covariance over a batch (rows of out, see ``NCOL``); returns
    the number of BAD_INPUT samples."""
    return run_serial(redundant_cov_chunk, theta1.shape[0],
                      (P, int(lead), int(joint), canonical(theta1), canonical(value),
                       canonical(sig), canonical(lim), out))


def redundant_cov_parallel(P, lead, joint, theta1, value, sig, lim, out):
    """:func:`redundant_cov_serial` on every core."""
    return run_parallel(redundant_cov_chunk, theta1.shape[0],
                        (P, int(lead), int(joint), canonical(theta1), canonical(value),
                       canonical(sig), canonical(lim), out))
