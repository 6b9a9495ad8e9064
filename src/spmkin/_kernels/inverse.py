"""Kernels of the inverse kinematics (the mathematics: :mod:`spmkin.inverse`).

The batch kernel (issue 20). :func:`ik_chunk` works by blocks of :data:`BLOCK` samples: the
block's rotations are copied into a work array by fields (structure of arrays), then one
branch-free loop over the block does the rotation test and the three legs with selects
instead of branches and theta1 by :func:`~spmkin._kernels.vec3.atan2_poly` (libm's atan2 is
a scalar call: it kept the loop scalar), which LLVM vectorises (AVX2: four samples at once);
the statuses follow sample by sample from the stored rho and ratio, in :func:`ik_sample`'s
order. That loop must not receive an array argument through an inlined helper (numba then
counts references inside it, and those calls stop the vectoriser), nor write to more than
the one work array (each further array is a runtime alias check, beyond LLVM's budget).
Results against the per-sample code (ik_sample, the old batch path): statuses, worst legs,
reach and the cosine and sine of theta1 to the bit; theta1 within one ulp of pi (4.4e-16
rad; 1e5 workspace poses plus 5e4 random rotations of each preset, with random working
modes). CPU time per sample of the serial kernel (1e5 haptic workspace poses, best of 15,
the 2-core machine at load average 5): 250 -> 50-53 ns (einsum('nij,nj->ni') 20 ns).
First call with an empty cache (CPU time of ``inverse_kinematics`` on 10 poses): 2.7 -> 2.6
s; the leg helper and atan2_poly are plain kernels that LLVM inlines (as forced inlines,
numba's own inlining and typing of three copies took the first call to 3.7 s).
``inverse_kinematics`` on 1e5 workspace poses against einsum in the same run (best of 7,
both cores, load average 1-5, old and new interleaved): haptic 0.075-0.18x -> 0.28-0.45x,
orbita3d 0.075-0.15x -> 0.33-0.46x, agile_eye 0.075-0.094x -> 0.35x. Not yet the 0.75x of
the issue: 50-57 ns per sample per core against einsum's 20 ns single-threaded, the second
core mostly taken by other jobs, and the wrapper's private copy of R for the passive pass
(about 3 ns per sample). One-sample latency unchanged (9.6 us).
"""

from __future__ import annotations

import math

import numpy as np

from ..status import BAD_INPUT, DEGENERATE, OK, UNREACHABLE
from .jit import canonical, chunk_kernel, inline_kernel, kernel, run_parallel, run_serial
from .params import unpack
from .vec3 import atan2_poly, cross, dot, rotate9, signed_angle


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


#: Samples per block of :func:`ik_chunk` (its work array holds one block, in L1).
BLOCK = 64
# fields of ik_chunk's work array, each a row of BLOCK samples: R (9), working mode (3),
# then per leg rho and ratio, reach, 0 (not a rotation), 1 (not ok) or 2 (ok), then
# theta1, cos and sin of each leg
_F_R = 0
_F_WM = 9
_F_LEG = 12  # + 2 k + (0 rho, 1 ratio)
_F_REACH = 18
_F_ROT = 19
_F_T1 = 20  # + k theta1, + 3 + k cos, + 6 + k sin
_NF = 29


@kernel
def _leg_block(r, w, vp0, vp1, vp2, m0, m1, m2, um0, um1, um2, u0, u1, u2,
               ca1, sa1, ca2):
    """One leg of one sample (R as its 9 entries r, working mode w): the arithmetic of
    :func:`ik_sample`, branch free, theta1 by :func:`atan2_poly`; returns theta1, its cosine
    and sine, rho and ratio (no array argument: numba would count its references in the
    loop, and those calls keep LLVM from vectorising it). A plain kernel: LLVM inlines it.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> p = d.kernel_params
    >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    >>> k = 1
    >>> t, c, s, rho, ratio = _leg_block(tuple(R.ravel()), p.working_mode[k], *p.v_platform[k],
    ...                                  *p.m[k], *p.um[k], *p.u[k], *p.link[k, :3])
    >>> bool(abs(t - spmkin.inverse_kinematics(d, R).theta1[k]) < 1e-15), ratio < 1.0
    (True, True)
    """
    v0 = r[0] * vp0 + r[1] * vp1 + r[2] * vp2
    v1 = r[3] * vp0 + r[4] * vp1 + r[5] * vp2
    v2 = r[6] * vp0 + r[7] * vp1 + r[8] * vp2
    a = sa1 * (m0 * v0 + m1 * v1 + m2 * v2)
    b = sa1 * (um0 * v0 + um1 * v1 + um2 * v2)
    c = ca2 - ca1 * (u0 * v0 + u1 * v1 + u2 * v2)
    rho = math.sqrt(a * a + b * b)
    q = c / rho
    ratio = abs(q)  # abs(c) / rho, to the bit
    cd = min(1.0, max(-1.0, q))
    sd = -w * math.sqrt(max(0.0, 1.0 - cd * cd))
    ct = (a * cd - b * sd) / rho
    st = (b * cd + a * sd) / rho
    return atan2_poly(st, ct), ct, st, rho, ratio


@chunk_kernel
def ik_chunk(P, R, wm, t1, t2, t3, status, worst, reach, tol, lo, hi):
    """theta1 of samples lo .. hi - 1 (t2, t3 left holding cos and sin of theta1), by blocks
    of :data:`BLOCK`: R copied into a work array by fields, a branch-free pass over the block
    that LLVM vectorises (the rotation test and every leg, theta1 by :func:`atan2_poly`),
    then the statuses sample by sample from the stored rho and ratio, in
    :func:`ik_sample`'s order. Returns the number of BAD_INPUT samples."""
    u, m, um, vp, link, _wm, _pairs, _frames = unpack(P)
    # the design's constants as scalars (a store to t1 might alias P: LLVM reloads them)
    vpA0, vpA1, vpA2 = vp[0, 0], vp[0, 1], vp[0, 2]
    vpB0, vpB1, vpB2 = vp[1, 0], vp[1, 1], vp[1, 2]
    vpC0, vpC1, vpC2 = vp[2, 0], vp[2, 1], vp[2, 2]
    mA0, mA1, mA2 = m[0, 0], m[0, 1], m[0, 2]
    mB0, mB1, mB2 = m[1, 0], m[1, 1], m[1, 2]
    mC0, mC1, mC2 = m[2, 0], m[2, 1], m[2, 2]
    umA0, umA1, umA2 = um[0, 0], um[0, 1], um[0, 2]
    umB0, umB1, umB2 = um[1, 0], um[1, 1], um[1, 2]
    umC0, umC1, umC2 = um[2, 0], um[2, 1], um[2, 2]
    uA0, uA1, uA2 = u[0, 0], u[0, 1], u[0, 2]
    uB0, uB1, uB2 = u[1, 0], u[1, 1], u[1, 2]
    uC0, uC1, uC2 = u[2, 0], u[2, 1], u[2, 2]
    caA, saA, cbA = link[0, 0], link[0, 1], link[0, 2]
    caB, saB, cbB = link[1, 0], link[1, 1], link[1, 2]
    caC, saC, cbC = link[2, 0], link[2, 1], link[2, 2]
    per_sample = wm.shape[0] > 1  # (1, 3): one working mode for the batch; else (N, 3)
    S = np.empty(_NF * BLOCK)
    bad = 0
    for base in range(lo, hi, BLOCK):
        cnt = min(BLOCK, hi - base)
        for j in range(cnt):  # the block by fields
            n = base + j
            for i in range(3):
                for q in range(3):
                    S[(_F_R + 3 * i + q) * BLOCK + j] = R[n, i, q]
            row = n if per_sample else 0
            for k in range(3):
                S[(_F_WM + k) * BLOCK + j] = wm[row, k]
        for j in range(cnt):  # branch free: LLVM vectorises this loop
            r = (S[0 * BLOCK + j], S[1 * BLOCK + j], S[2 * BLOCK + j], S[3 * BLOCK + j],
                 S[4 * BLOCK + j], S[5 * BLOCK + j], S[6 * BLOCK + j], S[7 * BLOCK + j],
                 S[8 * BLOCK + j])
            g00 = r[0] * r[0] + r[3] * r[3] + r[6] * r[6]
            g01 = r[0] * r[1] + r[3] * r[4] + r[6] * r[7]
            g02 = r[0] * r[2] + r[3] * r[5] + r[6] * r[8]
            g11 = r[1] * r[1] + r[4] * r[4] + r[7] * r[7]
            g12 = r[1] * r[2] + r[4] * r[5] + r[7] * r[8]
            g22 = r[2] * r[2] + r[5] * r[5] + r[8] * r[8]
            det = (r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6])
                   + r[2] * (r[3] * r[7] - r[4] * r[6]))
            # is_rotation's test (a non-finite entry makes a diagonal entry fail it)
            rot = ((abs(g00 - 1.0) <= tol) & (abs(g11 - 1.0) <= tol) & (abs(g22 - 1.0) <= tol)
                   & (abs(g01) <= tol) & (abs(g02) <= tol) & (abs(g12) <= tol)
                   & (abs(det - 1.0) <= tol))
            ta, ca, sa, pa, ra = _leg_block(r, S[_F_WM * BLOCK + j], vpA0, vpA1, vpA2, mA0,
                                            mA1, mA2, umA0, umA1, umA2, uA0, uA1, uA2, caA,
                                            saA, cbA)
            tb, cb, sb, pb, rb = _leg_block(r, S[(_F_WM + 1) * BLOCK + j], vpB0, vpB1, vpB2,
                                            mB0, mB1, mB2, umB0, umB1, umB2, uB0, uB1, uB2,
                                            caB, saB, cbB)
            tc, cc, sc, pc, rc = _leg_block(r, S[(_F_WM + 2) * BLOCK + j], vpC0, vpC1, vpC2,
                                            mC0, mC1, mC2, umC0, umC1, umC2, uC0, uC1, uC2,
                                            caC, saC, cbC)
            top = 0.0
            top = ra if ra > top else top
            top = rb if rb > top else top
            top = rc if rc > top else top
            good = (rot & (pa >= 1e-14) & (pb >= 1e-14) & (pc >= 1e-14) & (ra <= 1.0 + 1e-12)
                    & (rb <= 1.0 + 1e-12) & (rc <= 1.0 + 1e-12))
            S[_F_T1 * BLOCK + j] = ta
            S[(_F_T1 + 1) * BLOCK + j] = tb
            S[(_F_T1 + 2) * BLOCK + j] = tc
            S[(_F_T1 + 3) * BLOCK + j] = ca
            S[(_F_T1 + 4) * BLOCK + j] = cb
            S[(_F_T1 + 5) * BLOCK + j] = cc
            S[(_F_T1 + 6) * BLOCK + j] = sa
            S[(_F_T1 + 7) * BLOCK + j] = sb
            S[(_F_T1 + 8) * BLOCK + j] = sc
            S[_F_REACH * BLOCK + j] = top
            S[_F_ROT * BLOCK + j] = (2.0 if good else 1.0) if rot else 0.0
            S[(_F_LEG + 0) * BLOCK + j] = pa
            S[(_F_LEG + 1) * BLOCK + j] = ra
            S[(_F_LEG + 2) * BLOCK + j] = pb
            S[(_F_LEG + 3) * BLOCK + j] = rb
            S[(_F_LEG + 4) * BLOCK + j] = pc
            S[(_F_LEG + 5) * BLOCK + j] = rc
        for j in range(cnt):  # statuses, in ik_sample's order
            n = base + j
            flag = S[_F_ROT * BLOCK + j]
            if flag == 2.0:
                status[n] = OK
                worst[n] = -1
                reach[n] = S[_F_REACH * BLOCK + j]
                for k in range(3):
                    t1[n, k] = S[(_F_T1 + k) * BLOCK + j]
                    t2[n, k] = S[(_F_T1 + 3 + k) * BLOCK + j]
                    t3[n, k] = S[(_F_T1 + 6 + k) * BLOCK + j]
                continue
            for k in range(3):
                t1[n, k] = math.nan
                t2[n, k] = math.nan
                t3[n, k] = math.nan
            st = OK
            wk = -1
            rch = S[_F_REACH * BLOCK + j]
            if flag == 0.0:
                st = BAD_INPUT
                rch = math.nan
                bad += 1
            else:
                for k in range(3):
                    if S[(_F_LEG + 2 * k) * BLOCK + j] < 1e-14:
                        st = DEGENERATE
                        rch = math.inf
                        wk = k
                    elif S[(_F_LEG + 2 * k + 1) * BLOCK + j] > 1.0 + 1e-12 and st == OK:
                        st = UNREACHABLE
                        wk = k
            status[n] = st
            worst[n] = wk
            reach[n] = rch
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
