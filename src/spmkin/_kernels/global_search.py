"""The compiled global maximum-likelihood kernel: candidates, Gauss-Newton from each, verdict
(the local fit itself, the chi-square and the checks of one minimum are in :mod:`.local_fit`).

One function, :func:`solve_sample`, decides one sample; the batch, the one-sample path, the
prepared estimator of the stream and the tracker all call it, so they agree bit for bit.

Candidates (starting rotations), when the three actuated sensors are read:

* every redundant closed form (:mod:`spmkin.redundant`) that is well posed among the passive
  sensors read,
* every real assembly mode of the 3-sensor forward kinematics (:mod:`spmkin.forward`),
* every fold of its eliminant (:func:`fold_starts`): a local minimum
  of ``|p|`` that is not a root, or an inflection point where ``|p|`` is within noise of 0
  (a near-triple root: the cusps of coaxial designs). There a pair of modes has just turned
  complex, so the true pose, whose actuated readings noise pushed beyond the fold, has no
  real mode near it; without these starts its basin was missed (issue 17: coaxial, general
  and cone designs 1e-3 rad from a parallel singularity, 1.3e-3 of the ok four-sensor
  estimates beyond the 1 - 1e-4 quantile, some 40 deg off),

and ``initial`` (or a tracker's previous estimate) when given. Gauss-Newton on SO(3) runs from
the best start first. When the best closed form was well conditioned, the fit is well inside
the chi-square threshold and the estimate is far from a parallel singularity of the actuated
sensors (their information matrix, scaled by the sensor noise and the closed form's
condition, is large), no other assembly mode can explain the readings as well (a second
pose fitting the passive reading within noise would make the closed form's 2x2 system
singular) and the search stops there ("early exit"). Otherwise the forward kinematics adds
every assembly mode, Gauss-Newton runs from every distinct candidate, equal minima are merged
and the lowest chi-square wins.

Five or more sensors in a tracker (:func:`spmkin._kernels.track.track_run`): an inconsistent
sample is refitted without each sensor in turn; the sensor is dropped (``GLITCH``) only when
its repair is ``OK`` and every other repair that fits has a chi-square at least ``ambiguity``
higher; otherwise it stays ``INCONSISTENT`` with the close repairs in ``aux[A_REPAIRS]`` (a bit
mask).

Verdict, per sample (codes of :mod:`spmkin.status`):

* ``NOT_CONVERGED`` / ``UNREACHABLE`` / ``UNOBSERVABLE`` when no candidate converged,
* ``INCONSISTENT`` when ``chi2 > threshold`` (m - 3 degrees of freedom),
* ``NEAR_SINGULAR`` when another distinct minimum (Mahalanobis distance >= 1 under the
  estimate's covariance) has a chi-square within ``ambiguity`` of the best, or when the
  chi-square is not quadratic over +-3 sigma along the principal directions of the
  covariance by more than a factor QUAD_RATIO (checked where the 1-sigma error exceeds
  ``quad_gain`` times the sensor noise), or (with redundant sensors) when the profile of the
  chi-square along the least-determined direction (:func:`profile_rise`: minimised over the
  orthogonal plane, following the valley where it curves) rises by less than
  PROFILE_SIGMAS^2 / QUAD_RATIO at PROFILE_SIGMAS sigmas on either side: the linearised
  covariance does not describe the error there (a flat or curved valley whose far end, or a
  second basin along it, fits the readings about as well),
* with exactly three sensors (0 degrees of freedom every assembly mode fits exactly): the mode
  nearest ``initial`` is picked and is ``OK`` only if every other plausible minimum is at
  least ``separation`` sigmas from it and at least twice as far from ``initial``;
  ``NO_START`` without ``initial`` when more than one mode exists; ``NEAR_SINGULAR`` when the
  minimum nearest ``initial`` is not an exact fit (the readings are within noise of a fold
  where two modes merge); ``UNOBSERVABLE`` for three sensors other than theta1A-C (their
  exact solutions cannot be enumerated, so no pick can be verified).

Cost (issue 20; the 2-core machine shared with four other sessions, load average 3-8, so CPU
seconds; every R, covariance and status bit for bit before and after on 2e4 noisy readings of
four presets, four and five sensors, chi2 within 2e-12):

* Serial CPU time per sample, four sensors (theta1A-C, theta3A), exact readings of 2e4
  workspace poses: haptic 11.4 -> 9.7 us, orbita3d 33.2 -> 27.0, as_built_haptic 11.5 -> 9.8;
  the parallel batch of 1e5 haptic poses (load 1.6) 1.7e5 -> 2.0e5 per second, 0.0034x ->
  0.0039x einsum; one sample unchanged within the noise (42-46 us). On haptic 75 % of the
  readings take the early exit (closed form, one Gauss-Newton iteration, the verdict:
  3.6 us); the other 25 % search (27.9 us, was 32.2: the forward kinematics 8 us, then the
  prediction from every candidate and Gauss-Newton from those that could win), and so cost
  two thirds of the batch. Poses within
  1 deg of haptic's central singularity all search: 30.5 -> 26.0 us. The fold starts reuse
  the forward kinematics' derivative cascade (:func:`fold_starts_from_fk`;
  two more cascades per polynomial cost 4 us per searched sample).
* Cold start (empty cache, compile CPU seconds of the first ``estimate``, ``solve_chunk``
  inclusive): 52.0 -> 40-43; 69 -> 45-47 distinct compiled functions. What paid: no array slice
  assignment in any kernel of the tree (numba's shape-mismatch error formatter: 3.7 s), one
  call site of ``_finish`` (the early exit sets a flag), the fold starts without allocation,
  the forward kinematics' own savings (:mod:`.forward`). What did not: IR-inlining the
  single-call checks of :mod:`.local_fit` into ``_finish`` (``quadratic_ratio``,
  ``profile_rise`` with ``profile_min``, ``predict``, ...): 47.6 -> 50.9 CPU s, reverted;
  ``NUMBA_OPT=1``: 46.1 against 49.1 CPU s, too little to change the policy of every
  kernel. The rest is numba's
  own cost per function (typing and lowering dominate, not LLVM's optimisation) over a tree
  of some 45 kernels: the issue's 5 s needs fewer, smaller kernels (or compiled ahead of
  time), not tuning.
"""

from __future__ import annotations

import math

import numpy as np

from ..status import (
    INCONSISTENT,
    NEAR_SINGULAR,
    NO_START,
    NOT_CONVERGED,
    OK,
    UNOBSERVABLE,
    UNREACHABLE,
)
from .closure import equations_at_x, rotation_from_leading, store_rotation
from .forward import (
    CIRCLE_CONDITION,
    CLOSURE_TOLERANCE,
    MAX_MODES,
    angle_from,
    eliminant_from_io,  # noqa: F401  (the doctest of fold_starts)
    fk_sample,
    fk_workspace,
    horner,
    polish,
    real_roots_in,
    sort_order,
)
from .jit import canonical, chunk_kernel, inline_kernel, kernel, run_parallel, run_serial
from .local_fit import (
    QUAD_RATIO,
    actuated_gain,
    copy33,
    gauss_newton,
    geodesic,
    invert_spd,
    mahalanobis2,
    predict,
    profile_rise,
    quadratic_ratio,
)
from .params import unpack
from .redundant import RED_OK, redundant_sample

#: At most this many fold starts (critical points of the eliminant and of its reverse).
MAX_FOLDS = 20


@kernel
def fold_starts(E, frame, link, frames, coeffs, reach, out):
    """Starting rotations at the folds of the eliminant ``coeffs`` (ascending in tan(x/2),
    x = theta2A), for closure coefficients ``E`` of leading leg A: one per local minimum of
    ``|p|`` that is not a root (a critical point where ``p * p'' > 0``, of the polynomial for
    ``|tau| <= 1`` and of its reverse beyond). There a pair of assembly modes has just turned
    complex: the readings are within noise of a pose the real modes miss. Also one per
    inflection point (a root of ``p''``) where ``|p| <= reach`` times its absolute-value bound:
    a near-triple root (a cusp, where three modes merge, as on coaxial designs), whose pair
    may have left the real line with no extremum of ``|p|`` to show it. ``y`` (theta3A)
    comes from the 2x2 closure system at ``x`` (both circle angles of each equation when it
    is ill-conditioned), polished to the least-squares closure point. Fills ``out`` (k, 3, 3)
    and returns k (at most ``MAX_FOLDS``; further ones are dropped).

    Examples
    --------
    The fold starts of the actuated angles of haptic's central singularity, moved by 1e-3:

    >>> import numpy as np, spmkin
    >>> from spmkin.closure import io_coefficients
    >>> d = spmkin.Design.preset("haptic")
    >>> p = d.kernel_params
    >>> R0 = d.central_rotation(np.radians(50.0))
    >>> t1 = tuple((spmkin.inverse_kinematics(d, R0).theta1 + 1e-3).tolist())
    >>> frame, E, c = np.empty((3, 3)), np.empty((2, 3, 3)), np.empty(9)
    >>> io_coefficients(p.u, p.m, p.um, p.link, p.platform_pairs, 0, t1, frame, E)
    >>> eliminant_from_io(E, c)
    >>> out = np.empty((MAX_FOLDS, 3, 3))
    >>> k = fold_starts(E, frame, p.link, p.platform_frames, c, 0.01, out)
    >>> 0 <= k <= MAX_FOLDS, bool(np.all(np.abs(np.linalg.det(out[:k]) - 1.0) < 1e-9))
    (True, True)
    """
    return _fold_starts(E, frame, link, frames, coeffs, reach, out, np.empty((2, 4, 9)),
                        np.empty((9, 9)), np.empty((9, 9)), np.empty(40), np.empty(4), True)


@inline_kernel
def fold_starts_from_fk(E, frame, link, frames, coeffs, reach, out, levels, derivs, rows, xs,
                        ys):
    """:func:`fold_starts` in the caller's scratch (the forward kinematics' workspace,
    :func:`fk_workspace`: ``levels``, derivs (9, 9), rows (9, 9), xs (40,), ys (4,) are its
    items 17, 12, 13, 3 and 14), after :func:`fk_sample` on the same sample: the roots of p' and
    p'' (and p''' for the tangencies) come from the forward kinematics' derivative cascade
    (``levels``, its workspace's item 17) instead of two more cascades per polynomial (10.7 us
    of the estimate's 32 us per searched sample on haptic). They are the same roots, isolated
    on [-1.001, 1.001] instead of [-1, 1] (those beyond 1 are dropped), so equal to rounding.
    Where a leading coefficient of the polynomial or of its reverse is exactly zero the two
    cascades are not the same (the padded derivatives vanish identically), and where a
    coefficient is not finite the forward kinematics ran no cascade: the stand-alone cascades
    of :func:`fold_starts` run then."""
    return _fold_starts(E, frame, link, frames, coeffs, reach, out, levels, derivs, rows, xs,
                        ys, False)


@kernel
def _fold_starts(E, frame, link, frames, coeffs, reach, out, levels, derivs, rows, xs, ys,
                 stand_alone):
    """The fold starts: the stand-alone cascades of the polynomial and of its reverse when
    ``stand_alone`` (:func:`fold_starts`), else the roots the forward kinematics left in
    ``levels`` where they are the same (:func:`fold_starts_from_fk`)."""
    finite = True
    for i in range(9):
        finite = finite and math.isfinite(coeffs[i])
    own = stand_alone or not finite or coeffs[0] == 0.0 or coeffs[8] == 0.0
    crit = rows[0]
    nxt = rows[1]
    dc = rows[3]
    poly = rows[4]
    keep = rows[5:9]
    count = 0
    for rev in range(2):
        for i in range(9):
            poly[i] = coeffs[8 - i] if rev == 1 else coeffs[i]
        for i in range(8):
            dc[i] = poly[i + 1] * (i + 1)
        dc[8] = 0.0
        if own:  # the stand-alone cascades
            n_x = real_roots_in(dc, -1.0, 1.0, derivs, crit, nxt, xs, 0, False, keep)
            for i in range(8):
                dc[i] = dc[i + 1] * (i + 1) if i < 7 else 0.0
            n_inf = real_roots_in(dc, -1.0, 1.0, derivs, crit, nxt, xs, n_x, False, keep)
            count = _fold_points(E, frame, link, frames, poly, rev, xs, n_x, n_inf, reach, ys,
                                 out, count)
            continue
        lev = levels[rev]
        n1 = int(lev[3, 0])
        n2 = int(lev[3, 1])
        n3 = int(lev[3, 2])
        n_x = 0
        for i in range(n1):  # the roots of p' in [-1, 1]
            t = lev[0, i]
            if -1.0 <= t <= 1.0:
                xs[n_x] = 2.0 * math.atan(t)
                n_x += 1
        for i in range(n2):  # its tangencies: roots of p'' where p' vanishes to rounding
            t = lev[1, i]
            if -1.0 <= t <= 1.0:
                f, _d, bound = horner(dc, 8, t)
                if abs(f) <= 1e-8 * bound:
                    xs[n_x] = 2.0 * math.atan(t)
                    n_x += 1
        for i in range(8):  # p''
            dc[i] = dc[i + 1] * (i + 1) if i < 7 else 0.0
        n_inf = n_x
        for i in range(n2):
            t = lev[1, i]
            if -1.0 <= t <= 1.0:
                xs[n_inf] = 2.0 * math.atan(t)
                n_inf += 1
        for i in range(n3):
            t = lev[2, i]
            if -1.0 <= t <= 1.0:
                f, _d, bound = horner(dc, 8, t)
                if abs(f) <= 1e-8 * bound:
                    xs[n_inf] = 2.0 * math.atan(t)
                    n_inf += 1
        count = _fold_points(E, frame, link, frames, poly, rev, xs, n_x, n_inf, reach, ys, out,
                             count)
    return count


@kernel
def _fold_points(E, frame, link, frames, poly, rev, xs, n_x, n_inf, reach, ys, out, count):
    """The fold starts at the candidate points xs[:n_inf] (x = 2 atan(tau); xs[:n_x] extrema
    of the polynomial poly, xs[n_x:n_inf] its inflection points, of the reverse when rev is 1),
    appended to out from count; returns the new count."""
    for i in range(n_inf):  # xs[:n_x]: extrema of p, xs[n_x:n_inf]: inflection points
        t = math.tan(0.5 * xs[i])
        f, _d, bound = horner(poly, 8, t)
        if i >= n_x:
            if not abs(f) <= reach * bound:
                continue
        else:
            f2 = 0.0
            for j in range(7, 0, -1):  # p'' by Horner on the second-derivative coefficients
                f2 = f2 * t + poly[j + 1] * (j + 1) * j
            if not f * f2 > 0.0:
                continue
        x = angle_from(t, rev == 1)
        cx = math.cos(x)
        sx = math.sin(x)
        L1, M1, N1, L2, M2, N2 = equations_at_x(E, cx, sx)
        D = L1 * M2 - L2 * M1
        norm = math.sqrt((L1 * L1 + M1 * M1) * (L2 * L2 + M2 * M2))
        ny = 0
        if norm > 0.0 and abs(D) / norm >= CIRCLE_CONDITION:
            ys[0] = math.atan2(-(L1 * N2 - L2 * N1) / D, (M1 * N2 - M2 * N1) / D)
            ny = 1
        else:
            for (a, b, r) in ((L1, M1, N1), (L2, M2, N2)):
                rho = math.sqrt(a * a + b * b)
                if rho > 0.0:  # the nearest points of the circle even when it misses
                    base = math.atan2(b, a)
                    d = math.acos(min(1.0, max(-1.0, -r / rho)))
                    ys[ny] = base + d
                    ys[ny + 1] = base - d
                    ny += 2
        for k in range(ny):
            if count >= out.shape[0]:
                return count
            xp, yp, _sig = polish(E, x, ys[k], 1.0, 1.0)
            r9 = rotation_from_leading(frame, link, frames, 0, math.cos(xp), math.sin(xp),
                                       math.cos(yp), math.sin(yp))
            ok = True
            for j in range(9):
                ok = ok and math.isfinite(r9[j])
            if ok:
                store_rotation(r9, out, count)
                count += 1
    return count



MAX_CANDIDATES = 6 + MAX_MODES + MAX_FOLDS + 1
# parameters (a float array, one per plan)
P_THRESHOLD, P_AMBIGUITY, P_SEPARATION, P_EARLY_CHI2, P_GATE, P_QUAD_GAIN, P_MAX_ITER, \
    P_MIN_CONDITION, P_GATE_CONDITION, P_MAX_RESIDUAL = range(10)
N_PARAMS = 10
# per-sample auxiliary outputs
A_CHI2, A_ITERS, A_N_MODES, A_SECOND, A_SEPARATION, A_SEARCHED, A_MODE, A_QUAD, A_N_MINIMA, \
    A_SOURCE, A_REPAIRS, A_PROFILE = range(12)
N_AUX = 12
SRC_CLOSED_FORM, SRC_MODE, SRC_INITIAL, SRC_FOLD = 0, 1, 2, 3
#: Two converged minima closer than this (rad) are the same minimum.
SAME_MINIMUM = 1e-7
#: A minimum is labelled with the assembly mode it lies this close to (rad).
LABEL_DISTANCE = 1e-6
#: With three sensors a minimum with a larger chi-square is not an exact fit.
EXACT_CHI2 = 1e-6


@inline_kernel
def _label_minimum(csrc, cmode, cR, c, mmode, mR, j):
    """Minimum j, found again from candidate c: it takes c's assembly-mode label when c is a
    mode sitting on it and the minimum has none yet."""
    if csrc[c] == SRC_MODE and mmode[j] < 0 and geodesic(cR[c], mR[j]) < LABEL_DISTANCE:
        mmode[j] = cmode[c]


@kernel
def make_workspace():
    gn = (np.empty(9), np.empty((9, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3),
          np.empty((1, 3, 3)), np.empty((1, 3, 3)), np.empty((3, 3)))
    fk = fk_workspace()
    fk_out = (np.empty((1, MAX_MODES, 3, 3)), np.empty((1, MAX_MODES), np.bool_),
              np.empty((5, 1, MAX_MODES)), np.empty((1, MAX_MODES), np.int8),
              np.empty((1, 3, 3)))  # the last one unused (the folds go straight to cand)
    red = (np.empty((1, 3)), np.empty(1), np.empty((3, 3)), np.empty((2, 3, 3)),
           np.empty((1, 12)))
    cand = (np.empty((MAX_CANDIDATES, 3, 3)), np.empty(MAX_CANDIDATES),
            np.empty(MAX_CANDIDATES, np.int64), np.empty(MAX_CANDIDATES, np.int64),
            np.empty(MAX_CANDIDATES), np.empty(MAX_CANDIDATES),
            np.empty((MAX_CANDIDATES, 3, 3)), np.empty(MAX_CANDIDATES, np.int64))
    mins = (np.empty((MAX_CANDIDATES, 3, 3)), np.empty((MAX_CANDIDATES, 3, 3)),
            np.empty(MAX_CANDIDATES), np.empty(MAX_CANDIDATES, np.int64),
            np.empty(MAX_CANDIDATES, np.int64), np.empty(MAX_CANDIDATES, np.int64))
    small = (np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)))
    return gn, fk, fk_out, red, cand, mins, small


@kernel
def solve_sample(u, m, um, vp, link, wm, pairs, frames, idx, z, sig, has_act, act, leads,
                 joints, cols, par, init, has_init, ws, R_out, cov_out, aux):
    """One sample: readings z (m,) (joint angles, order of ``idx``); fills R_out, cov_out
    (3, 3) and aux (N_AUX,); returns the status code."""
    gn, fk, fk_out, red, cand, mins, small = ws
    theta1, vals, frame, E, cf = red
    cR, ccost, csrc, cmode, ccond, cpred, cend, corder = cand
    mR, mH, mchi2, mstat, msrc, mmode = mins
    Rtmp, Htmp, inv3, sc3 = small
    n_sens = idx.shape[0]
    dof = n_sens - 3
    max_iter = int(par[P_MAX_ITER])
    for i in range(N_AUX):
        aux[i] = math.nan
    aux[A_N_MODES] = -1.0
    aux[A_N_MINIMA] = 0.0
    aux[A_ITERS] = 0.0
    aux[A_MODE] = -1.0
    aux[A_SEARCHED] = 0.0
    aux[A_SECOND] = math.inf
    aux[A_SEPARATION] = math.inf
    # ---- candidates: closed forms, then initial
    nc = 0
    best_cond = -1.0
    best_cf = -1
    if has_act:
        for k in range(3):
            theta1[0, k] = z[act[k]]
        for q in range(leads.shape[0]):
            vals[0] = z[cols[q]]
            # every closed form whose 2x2 system can be solved is a candidate start (an
            # ill-conditioned one may still be the only start in the true basin); only a
            # well-conditioned one may be the first start and allow the early exit
            st = redundant_sample(u, m, um, vp, link, pairs, frames, leads[q], joints[q],
                                  theta1, vals, 0, 1e-9, 1.0, frame, E, cf)
            if st == RED_OK:
                for i in range(3):
                    for j in range(3):
                        cR[nc, i, j] = cf[0, 3 * i + j]
                csrc[nc] = SRC_CLOSED_FORM
                cmode[nc] = -1
                # a closed form whose residual says the readings disagree never leads
                ccond[nc] = cf[0, 9] if cf[0, 10] <= par[P_MAX_RESIDUAL] else 0.0
                nc += 1
    if has_init:
        copy33(init, cR[nc])
        csrc[nc] = SRC_INITIAL
        cmode[nc] = -1
        ccond[nc] = math.nan
        nc += 1
    for c in range(nc):
        if csrc[c] == SRC_CLOSED_FORM and ccond[c] > best_cond and \
                ccond[c] >= par[P_MIN_CONDITION]:
            best_cf = c
            best_cond = ccond[c]
    # ---- stage 1: Gauss-Newton from the best-conditioned closed form, else the initial
    n_min = 0
    first_status = NO_START
    init_min = -1  # the minimum Gauss-Newton reaches from the initial
    early = False
    b = best_cf if best_cf >= 0 else nc - 1
    if nc > 0:
        st, chi2, iters = gauss_newton(u, m, um, vp, link, wm, cR[b], idx, z, sig, max_iter,
                                       mR[0], mH[0], gn)
        aux[A_ITERS] = iters
        first_status = st
        if st == OK:
            mchi2[0] = chi2
            mstat[0] = OK
            msrc[0] = csrc[b]
            mmode[0] = -1
            n_min = 1
            if csrc[b] == SRC_INITIAL:
                init_min = 0
            # early exit: well-posed closed form, fit well inside the threshold, far from a
            # parallel singularity of the actuated sensors (relative to noise / condition)
            if dof >= 1 and best_cf >= 0 and best_cond >= par[P_GATE_CONDITION] \
                    and chi2 <= par[P_EARLY_CHI2]:
                D = gn[1]  # the derivatives at the converged rotation
                gain3 = actuated_gain(D, inv3, sc3)
                smax = 0.0
                for q in range(n_sens):
                    smax = max(smax, sig[q])
                if gain3 * smax <= par[P_GATE] * best_cond:
                    early = True
    # ---- stage 2: every assembly mode; Gauss-Newton from every candidate that could win
    n_modes = 0
    if not early:
        aux[A_SEARCHED] = 1.0
    if not early and has_act:
        fR, fvalid, fF, fms, _folds = fk_out
        fk_sample(u, m, um, vp, link, pairs, frames, theta1, 0, CLOSURE_TOLERANCE, fk, fR,
                  fvalid, fF, fms)
        for k in range(MAX_MODES):  # the real modes come first
            if fvalid[0, k]:
                n_modes += 1
        aux[A_N_MODES] = n_modes
        for k in range(n_modes):
            copy33(fR[0, k], cR[nc])
            csrc[nc] = SRC_MODE
            cmode[nc] = k
            ccond[nc] = math.nan
            nc += 1
        # where a pair of modes has just turned complex (the readings beyond a fold of the
        # actuated map, by noise), the true pose has no real mode near it: a start there
        smax = 0.0
        for q in range(n_sens):
            smax = max(smax, sig[q])
        # written in place after the modes (MAX_CANDIDATES leaves room for MAX_FOLDS)
        n_folds = fold_starts_from_fk(fk[1], fk[0], link, frames, fk[2],
                                      min(0.05, 50.0 * smax), cR[nc:nc + MAX_FOLDS], fk[17],
                                      fk[12], fk[13], fk[3], fk[14])
        for _k in range(n_folds):
            csrc[nc] = SRC_FOLD
            cmode[nc] = -1
            ccond[nc] = math.nan
            nc += 1
    if early:
        nc = 0  # no search: straight to the verdict (one call site of _finish)
    # the Gauss-Newton model at each start: its chi-square, the model's minimum and where
    for c in range(nc):
        if c == b:
            cpred[c] = math.inf
            continue
        ccost[c], cpred[c] = predict(u, m, um, vp, link, wm, cR[c], idx, z, sig, gn, cend[c])
    sort_order(cpred, nc, corder)
    for i_c in range(nc):
        c = corder[i_c]
        if c == b or not math.isfinite(cpred[c]):
            continue
        best_now = math.inf
        for j in range(n_min):
            best_now = min(best_now, mchi2[j])
        if cpred[c] > 2.0 * (best_now + par[P_AMBIGUITY]) + 25.0:
            break  # sorted: no later start can win either
        dup = False
        for j in range(n_min):  # the model's step lands on a minimum already found
            if geodesic(cend[c], mR[j]) < SAME_MINIMUM or (
                    dof >= 1 and mahalanobis2(cend[c], mR[j], mH[j]) < 1.0):
                dup = True
                _label_minimum(csrc, cmode, cR, c, mmode, mR, j)
                break
        if dup:
            continue
        st, chi2, _it = gauss_newton(u, m, um, vp, link, wm, cR[c], idx, z, sig, max_iter,
                                     mR[n_min], mH[n_min], gn)
        if st != OK:
            if first_status == NO_START or first_status == OK:
                first_status = st
            continue
        for j in range(n_min):
            if geodesic(mR[n_min], mR[j]) < SAME_MINIMUM:
                dup = True
                if chi2 < mchi2[j]:
                    mchi2[j] = chi2
                _label_minimum(csrc, cmode, cR, c, mmode, mR, j)
                break
        if dup:
            continue
        mchi2[n_min] = chi2
        mstat[n_min] = OK
        msrc[n_min] = csrc[c]
        mmode[n_min] = cmode[c] if csrc[c] == SRC_MODE and \
            geodesic(cR[c], mR[n_min]) < LABEL_DISTANCE else -1
        n_min += 1
    if n_min == 0:
        for i in range(3):
            for j in range(3):
                R_out[i, j] = math.nan
                cov_out[i, j] = math.nan
        aux[A_N_MINIMA] = 0
        if nc == 0:
            return UNREACHABLE if has_act else NO_START
        return first_status if first_status != OK else NOT_CONVERGED
    # the early exit's verdict: the one minimum, without the initial (as before the search)
    return _finish(u, m, um, vp, link, wm, idx, z, sig, par, mR, mH, mchi2, msrc, mmode, n_min,
                   n_modes, init, has_init and not early, gn, small, R_out, cov_out, aux,
                   has_act or early, init_min)


@kernel
def _finish(u, m, um, vp, link, wm, idx, z, sig, par, mR, mH, mchi2, msrc, mmode, n_min,
            n_modes, init, has_init, gn, small, R_out, cov_out, aux, enumerated, init_min):
    """Choose among the minima found and give the verdict."""
    Rtmp, Htmp, inv3, sc3 = small
    n_sens = idx.shape[0]
    dof = n_sens - 3
    amb = par[P_AMBIGUITY]
    best = 0
    for j in range(1, n_min):
        if mchi2[j] < mchi2[best]:
            best = j
    chosen = best
    if dof == 0 and has_init:  # the plausible minimum nearest the initial
        dmin = math.inf
        for j in range(n_min):
            if mchi2[j] <= mchi2[best] + amb:
                d = geodesic(mR[j], init)
                if d < dmin:
                    dmin = d
                    chosen = j
    for i in range(3):
        for j in range(3):
            R_out[i, j] = mR[chosen, i, j]
    chi2 = mchi2[chosen]
    aux[A_CHI2] = chi2
    n_plausible = 0
    for j in range(n_min):
        if mchi2[j] <= mchi2[best] + amb:
            n_plausible += 1
    aux[A_N_MINIMA] = n_plausible
    aux[A_MODE] = mmode[chosen]
    aux[A_SOURCE] = msrc[chosen]
    if not invert_spd(mH[chosen], cov_out):
        for i in range(3):
            for j in range(3):
                cov_out[i, j] = math.nan
        return UNOBSERVABLE
    # the nearest competing minimum (in sigmas of the chosen one)
    sep2 = math.inf
    second = math.inf
    too_close_to_initial = False
    d_init = geodesic(mR[chosen], init) if has_init else 0.0
    ref = mchi2[best] if dof == 0 else chi2
    for j in range(n_min):
        if j == chosen:
            continue
        if mchi2[j] <= ref + amb:
            d2 = mahalanobis2(mR[j], mR[chosen], mH[chosen])
            if dof >= 1 and d2 < 1.0:  # the same peak of the likelihood
                continue
            if d2 < sep2:
                sep2 = d2
            if mchi2[j] < second:
                second = mchi2[j]
            if has_init and geodesic(mR[j], init) < 2.0 * d_init:
                too_close_to_initial = True
    aux[A_SECOND] = second
    aux[A_SEPARATION] = math.sqrt(sep2)
    # the verdict
    status = OK
    if dof >= 1:
        if chi2 > par[P_THRESHOLD]:
            return INCONSISTENT
        if math.isfinite(second):
            status = NEAR_SINGULAR
        elif enumerated and aux[A_SEARCHED] == 1.0 and n_modes == 0:
            # the actuated readings have no real assembly mode (noise pushed them beyond every
            # fold): the platform is within noise of a parallel singularity, no passive closed
            # form allowed the early exit, and the true basin may have had no start (a cone
            # design 1 deg from det(A) = 0: ok 34 deg off, the true minimum unfound)
            status = NEAR_SINGULAR
    else:
        if not enumerated:
            return UNOBSERVABLE
        if not has_init:
            # even a unique real solution proves nothing: near a fold the true pair of modes
            # may have left the real line
            return NO_START
        if chi2 > EXACT_CHI2 or chosen != init_min:
            # the fit from the initial is not an exact solution, or ends elsewhere
            status = NEAR_SINGULAR
        elif math.isfinite(second):
            if sep2 < par[P_SEPARATION] ** 2 or too_close_to_initial:
                status = NEAR_SINGULAR
    # the linearised covariance must describe the chi-square over +-3 sigma
    sig_min = math.inf
    for q in range(n_sens):
        sig_min = min(sig_min, sig[q])
    spread = math.sqrt(cov_out[0, 0] + cov_out[1, 1] + cov_out[2, 2])
    if spread > par[P_QUAD_GAIN] * sig_min:
        ratio = quadratic_ratio(u, m, um, vp, link, wm, R_out, cov_out, chi2, idx, z, sig, gn,
                                 Rtmp)
        aux[A_QUAD] = ratio
        if not ratio <= QUAD_RATIO and status == OK:
            status = NEAR_SINGULAR
        if status == OK and dof >= 1:
            # the covariance must also describe the tail: the chi-square along the weakest
            # direction, followed where the valley curves, rises as the quadratic model says
            rise = profile_rise(u, m, um, vp, link, wm, R_out, cov_out, chi2, idx, z, sig, gn,
                                Rtmp)
            aux[A_PROFILE] = rise
            if rise < 1.0 / QUAD_RATIO:
                status = NEAR_SINGULAR
    return status


@chunk_kernel
def solve_chunk(P, idx, z, sig, has_act, act, leads, joints, cols, par, init, has_init, R, cov,
                aux, status, lo, hi):
    u, m, um, vp, link, wm, pairs, frames = unpack(P)
    wm2 = wm.reshape(1, 3).copy()  # writable, as every other caller of joint_model passes
    ws = make_workspace()  # once per range, not per sample
    for n in range(lo, hi):
        status[n] = solve_sample(u, m, um, vp, link, wm2, pairs, frames, idx, z[n], sig,
                                 has_act, act, leads, joints, cols, par,
                                 init[n % init.shape[0]], has_init, ws, R[n], cov[n], aux[n])


def _solve_args(P, idx, z, sig, has_act, act, leads, joints, cols, par, init, has_init, R,
                cov, aux, status):
    c = canonical
    return (P, c(idx), c(z), c(sig), bool(has_act), c(act), c(leads), c(joints), c(cols), c(par),
            c(init), bool(has_init), R, cov, aux, status)


def solve_serial(P, idx, z, sig, has_act, act, leads, joints, cols, par, init, has_init, R,
                 cov, aux, status):
    """The estimate of every sample of z (n, m) into R, cov, aux, status."""
    run_serial(solve_chunk, z.shape[0], _solve_args(P, idx, z, sig, has_act, act, leads, joints,
                                                    cols, par, init, has_init, R, cov, aux,
                                                    status))


def solve_parallel(P, idx, z, sig, has_act, act, leads, joints, cols, par, init, has_init, R,
                   cov, aux, status):
    """:func:`solve_serial` on every core."""
    run_parallel(solve_chunk, z.shape[0], _solve_args(P, idx, z, sig, has_act, act, leads,
                                                      joints, cols, par, init, has_init, R,
                                                      cov, aux, status), heavy=True)
