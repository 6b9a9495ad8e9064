"""The compiled tracker: a local fit from the previous estimate first, the global search when
the fit or the conditioning asks for it, the reach of a step, and the start-up rule
(the mathematics and the rules: :mod:`spmkin.fusion.tracker`).

Per sample (:func:`track_run`), with m sensors and ``prev`` the previous estimate:

1. **Local path** (m >= 4, the previous sample ok): Gauss-Newton on SO(3) from ``prev``
   (no trust region: a step over ``LOCAL_MAX_STEP`` or one that raises the chi-square leaves
   the sample to the global search), stopped once a step is below ``LOCAL_TOL``. The fit is
   accepted only under the global estimator's early-exit rule (chi-square below the
   1 - 1e-2 quantile, the best closed form of a passive sensor well conditioned, the
   actuated noise gain small against that condition: no second minimum can fit the readings
   within noise), a 1-sigma error small enough that the quadratic check would not run, and a
   step from ``prev`` no larger than ``max_step``. Otherwise:
2. **Global path**: :func:`~spmkin._kernels.global_search.solve_sample` with ``prev`` as a
   candidate, then (five sensors or more) the drop-one repair of an inconsistent sample.
3. **Three sensors** (theta1A-C): the minima are the assembly modes in the design's working
   mode (the candidates: forward-kinematics modes whose inverse kinematics in the working
   mode gives back the readings, inside the joint limits). A pick more than ``max_step`` from
   ``prev``, or readings whose change predicts a larger step (the length of the first
   Gauss-Newton step from ``prev``), is beyond the reach: the sample is LOST.
   A second candidate within ``max_step`` of ``prev`` makes the pick NEAR_SINGULAR.
4. **Start-up rule** (three sensors, never started): one candidate starts the tracker (its
   verdict is the estimator's with that candidate as ``initial``); several give AMBIGUOUS
   with no orientation; none gives UNREACHABLE. A tracker that had started and lost the
   pose (or whose modes merged) is not re-acquired by it: LOST (or NEAR_SINGULAR,
   inherited) until ``reset`` or ``home``.

The local path's own joint model (:func:`sensed_model`): the inverse kinematics of every
theta1 and of the passive joints read only, w_K from theta1's algebraic cosine and sine, a
residual already in (-pi, pi] not wrapped by atan2(sin, cos): 10 libm calls an evaluation
instead of 33, the same numbers within rounding (R 8e-15, covariance 4e-21 rad^2 on 10,000 to
20,000 samples of haptic, orbita3d and agile_eye, four and five sensors, smooth and random;
statuses and path flags identical). The model at ``prev`` is kept in the state when the
local path set ``prev``, so a sample's first evaluation reuses it (2.4 evaluations a sample
on a smooth motion instead of 3.4).

Speed (issue 20; CPU time, best of 5, 2-core znver3 shared, load 3-6; haptic, theta1A-C and
theta3A, 0.04 deg noise): ``Tracker.run`` on the bench's smooth 1 kHz motion
(``bench.tracker_motion``) 1.41-1.48e5 -> 2.31-2.33e5 samples/s, on random workspace poses
(every sample re-acquired globally) 8.7e4 -> 9.2e4/s; ``Tracker.update`` median 23.6 ->
15.6-16.0 us; agile_eye smooth 1.9e5 -> 4.0e5/s. On the smooth motion 93.3 % of the samples
take the local path (about 2.1 us each); the other 6.7 % fail the estimator's own early-exit
gates (5.8 % the actuated gain, gain3 sigma / condition 0.005-0.0065 against 0.005; 1 % a
chi-square above its 99 % quantile) and take the global search (about 35 us each): over half
the time. orbita3d with theta3A never takes the local path (its theta3A closed form has
condition 0 there), 2.2e4/s. Cold start (empty numba cache, ``Tracker.run``, one process,
load 6-7): 151 s before, 171 s after (``sensed_model`` and ``model_information`` compile in
about 2 s quiet; the rest is the global search's).
"""

from __future__ import annotations

import math

import numpy as np

from ..status import (
    AMBIGUOUS,
    GLITCH,
    INCONSISTENT,
    LOST,
    NEAR_SINGULAR,
    NOT_CONVERGED,
    OK,
    UNOBSERVABLE,
    UNREACHABLE,
)
from .forward import CLOSURE_TOLERANCE, MAX_MODES, fk_sample, fk_workspace
from .global_search import (
    A_CHI2,
    A_ITERS,
    A_MODE,
    A_N_MINIMA,
    A_N_MODES,
    A_QUAD,
    A_REPAIRS,
    A_SEARCHED,
    A_SECOND,
    A_SEPARATION,
    A_SOURCE,
    N_AUX,
    N_PARAMS,
    P_AMBIGUITY,
    P_EARLY_CHI2,
    P_GATE,
    P_GATE_CONDITION,
    P_MAX_ITER,
    P_MAX_RESIDUAL,
    P_MIN_CONDITION,
    P_QUAD_GAIN,
    P_THRESHOLD,
    SRC_INITIAL,
    make_workspace,
    solve_sample,
)
from .inverse import entries, is_rotation
from .jit import inline_kernel, kernel
from .local_fit import (
    actuated_gain,
    geodesic,
    information,
    invert_spd,
    model_information,
    rotate_by,
)
from .params import unpack
from .redundant import RED_OK, redundant_sample
from .sensitivity import joint_model
from .vec3 import cross, dot, rotate9, signed_angle, wrap

#: A local step is final once it is below this (rad): what remains is ~1e-3 of it.
LOCAL_TOL = 1e-6
#: A larger local Gauss-Newton step hands the sample to the global search (rad).
LOCAL_MAX_STEP = 0.2
#: A forward-kinematics mode is in the working mode when its inverse kinematics gives back
#: every actuated reading within this (rad).
WORKING_MODE_TOL = 1e-6

# columns of a sample's ``info`` row
O_FULL, O_STATUS, O_DROPPED, O_INHERITED, O_FLAGS, O_CANDIDATES, O_STEP = range(7)
N_INFO = 7
# flags of a sample
FL_LOCAL, FL_GLOBAL, FL_STARTED, FL_REACQUIRED, FL_REACH, FL_BEYOND = 1, 2, 4, 8, 16, 32
# the state kept between calls: prev (9), then
S_HAVE, S_TRUSTED, S_LOST, S_STARTED, S_LOCAL = 9, 10, 11, 12, 13
# the joint model at prev, kept when the local path set prev (its last evaluation was there):
# a flag, the joint angles (9) and their derivatives (9, 3)
S_MODEL = 14
S_ANGLES = 15
S_D = S_ANGLES + 9
N_STATE = S_D + 27
# the tracker's configuration
CF_MAX_STEP, CF_HAS_LIMITS, CF_LIMITS = 0, 1, 2
CF_SEPARATION = CF_LIMITS + 36
N_CONFIG = CF_SEPARATION + 6
# a packed plan: ints [m, has_act, n_leads, idx (m), act (3), leads, joints, cols (n_leads)]
# and floats [sig (m), par (N_PARAMS)]
PI_HEAD = 3


@kernel
def plan_arrays(pi, pf):
    """Contiguous copies of a packed plan: (idx, sig, has_act, act, leads, joints, cols,
    par)."""
    m = pi[0]
    nl = pi[2]
    b = PI_HEAD
    idx = pi[b:b + m].copy()
    act = pi[b + m:b + m + 3].copy()
    leads = pi[b + m + 3:b + m + 3 + nl].copy()
    joints = pi[b + m + 3 + nl:b + m + 3 + 2 * nl].copy()
    cols = pi[b + m + 3 + 2 * nl:b + m + 3 + 3 * nl].copy()
    sig = pf[0:m].copy()
    par = pf[m:m + N_PARAMS].copy()
    return idx, sig, pi[1] != 0, act, leads, joints, cols, par



@inline_kernel
def _copy3(src, dst):
    """dst[:, :] = src for (3, 3) arrays, element by element (a slice assignment would
    compile numba's shape-mismatch error formatter)."""
    for i in range(3):
        for j in range(3):
            dst[i, j] = src[i, j]


@kernel
def sensed_model(R, u, m, um, vp, link, wm, need, angles, D):
    """The joint model of :func:`~.sensitivity.joint_model` at R (1, 3, 3) for the local fit:
    every theta1 and D row (the inverse kinematics of
    :func:`~.inverse.ik_sample`, its rotation check included), but a passive angle only where
    ``need`` (9,) asks for it (NaN elsewhere), and w_K from the algebraic cosine and sine of
    theta1 (no cos/sin call): the same numbers within an ulp, a third of the libm calls.
    Returns OK or UNREACHABLE (any failure of the inverse kinematics, as ``information``)."""
    r = entries(R, 0)
    if not is_rotation(r, 1e-6):
        return UNREACHABLE
    for k in range(3):
        ca1 = link[k, 0]
        sa1 = link[k, 1]
        ca2 = link[k, 2]
        v0, v1, v2 = rotate9(r, vp, k)
        a = sa1 * dot(m[k, 0], m[k, 1], m[k, 2], v0, v1, v2)
        b = sa1 * dot(um[k, 0], um[k, 1], um[k, 2], v0, v1, v2)
        c = ca2 - ca1 * dot(u[k, 0], u[k, 1], u[k, 2], v0, v1, v2)
        rho = math.sqrt(a * a + b * b)
        if rho < 1e-14 or abs(c) / rho > 1.0 + 1e-12:
            return UNREACHABLE
        cd = min(1.0, max(-1.0, c / rho))
        sd = -wm[0, k] * math.sqrt(max(0.0, 1.0 - cd * cd))
        ct = (a * cd - b * sd) / rho
        st = (b * cd + a * sd) / rho
        angles[k] = math.atan2(st, ct)
        w0 = ca1 * u[k, 0] + sa1 * (ct * m[k, 0] + st * um[k, 0])
        w1 = ca1 * u[k, 1] + sa1 * (ct * m[k, 1] + st * um[k, 1])
        w2 = ca1 * u[k, 2] + sa1 * (ct * m[k, 2] + st * um[k, 2])
        wv0, wv1, wv2 = cross(w0, w1, w2, v0, v1, v2)
        angles[3 + k] = math.nan
        angles[6 + k] = math.nan
        if need[3 + k]:
            uw0, uw1, uw2 = cross(u[k, 0], u[k, 1], u[k, 2], w0, w1, w2)
            angles[3 + k] = signed_angle(uw0, uw1, uw2, wv0, wv1, wv2, w0, w1, w2)
        if need[6 + k]:
            n0, n1, n2 = rotate9(r, vp, (k + 1) % 3)
            vv0, vv1, vv2 = cross(v0, v1, v2, n0, n1, n2)
            angles[6 + k] = signed_angle(wv0, wv1, wv2, vv0, vv1, vv2, v0, v1, v2)
        bx = cross(v0, v1, v2, u[k, 0], u[k, 1], u[k, 2])
        cx = cross(u[k, 0], u[k, 1], u[k, 2], w0, w1, w2)
        det = dot(cx[0], cx[1], cx[2], v0, v1, v2)
        D[k, 0] = wv0 / det
        D[k, 1] = wv1 / det
        D[k, 2] = wv2 / det
        for i in range(3):
            D[3 + k, i] = bx[i] / det
            D[6 + k, i] = cx[i] / det
    return OK


@kernel
def local_fit(u, m, um, vp, link, wm, prev, idx, z, sig, need, max_iter, lw, state):
    """Gauss-Newton from prev without a trust region; (status, chi2, iterations). The fit is
    in lw's R1[0], its information in H and the joint derivatives in D. The joint model at
    prev comes from ``state`` when kept there (the previous sample's last evaluation)."""
    angles, D, scratch, H, g, Hinv, R1, Rt = lw
    _copy3(prev, R1[0])
    if state[S_MODEL] != 0.0:
        for i in range(9):
            angles[i] = state[S_ANGLES + i]
            for j in range(3):
                D[i, j] = state[S_D + 3 * i + j]
    elif sensed_model(R1, u, m, um, vp, link, wm, need, angles, D) != OK:
        return UNREACHABLE, math.inf, 0
    chi2 = model_information(idx, z, sig, angles, D, H, g, False)
    for it in range(1, max_iter + 1):
        if not invert_spd(H, Hinv):
            return UNOBSERVABLE, chi2, it
        d0 = -(Hinv[0, 0] * g[0] + Hinv[0, 1] * g[1] + Hinv[0, 2] * g[2])
        d1 = -(Hinv[1, 0] * g[0] + Hinv[1, 1] * g[1] + Hinv[1, 2] * g[2])
        d2 = -(Hinv[2, 0] * g[0] + Hinv[2, 1] * g[1] + Hinv[2, 2] * g[2])
        step = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if not step <= LOCAL_MAX_STEP:
            return NOT_CONVERGED, chi2, it
        _copy3(R1[0], Rt[0])
        rotate_by(d0, d1, d2, Rt[0], R1[0])
        if sensed_model(R1, u, m, um, vp, link, wm, need, angles, D) != OK:
            return NOT_CONVERGED, chi2, it
        chi2_new = model_information(idx, z, sig, angles, D, H, g, False)
        if not chi2_new <= chi2 * (1.0 + 1e-9) + 1e-12:
            return NOT_CONVERGED, chi2, it
        chi2 = chi2_new
        if step < LOCAL_TOL:
            return OK, chi2, it
    return NOT_CONVERGED, chi2, max_iter


@kernel
def newton_step(u, m, um, vp, link, wm, prev, idx, z, sig, lw):
    """The length of the first Gauss-Newton step from prev (rad; inf where it is not
    defined)."""
    angles, D, scratch, H, g, Hinv, R1, Rt = lw
    _copy3(prev, R1[0])
    st, _chi2 = information(u, m, um, vp, link, wm, R1, idx, z, sig, angles, D, scratch, H, g)
    if st != OK or not invert_spd(H, Hinv):
        return math.inf
    d0 = Hinv[0, 0] * g[0] + Hinv[0, 1] * g[1] + Hinv[0, 2] * g[2]
    d1 = Hinv[1, 0] * g[0] + Hinv[1, 1] * g[1] + Hinv[1, 2] * g[2]
    d2 = Hinv[2, 0] * g[0] + Hinv[2, 1] * g[1] + Hinv[2, 2] * g[2]
    return math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


@kernel
def local_workspace():
    return (np.empty(9), np.empty((9, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3),
            np.empty((3, 3)), np.empty((1, 3, 3)), np.empty((1, 3, 3)))


@kernel
def best_condition(u, m, um, vp, link, pairs, frames, z, act, leads, joints, cols, par, cw):
    """The condition of the best closed form of a passive sensor whose residual agrees with
    the readings (0 when none is well posed), as the global search ranks its starts."""
    theta1, vals, frame, E, cf = cw
    for k in range(3):
        theta1[0, k] = z[act[k]]
    best = 0.0
    for q in range(leads.shape[0]):
        vals[0] = z[cols[q]]
        st = redundant_sample(u, m, um, vp, link, pairs, frames, leads[q], joints[q], theta1,
                              vals, 0, 1e-9, 1.0, frame, E, cf)
        if st == RED_OK and cf[0, 10] <= par[P_MAX_RESIDUAL] and cf[0, 9] >= \
                par[P_MIN_CONDITION] and cf[0, 9] > best:
            best = cf[0, 9]
    return best


@kernel
def inside_limits(angles, cfg):
    """The joint angles (9,) lie inside the packed limits of ``cfg``."""
    if cfg[CF_HAS_LIMITS] == 0.0:
        return True
    for j in range(9):
        b = CF_LIMITS + 4 * j
        if cfg[b] != 0.0 and cfg[b + 3] == 0.0:
            t = math.atan2(math.sin(angles[j]), math.cos(angles[j]))
            lo = cfg[b + 1]
            hi = cfg[b + 2]
            if lo <= hi:
                if not (lo - 1e-12 <= t <= hi + 1e-12):
                    return False
            elif not (t >= lo - 1e-12 or t <= hi + 1e-12):
                return False
    b = CF_SEPARATION
    if cfg[b] != 0.0:
        two_pi = 2.0 * math.pi
        for k in range(3):
            k1 = (k + 1) % 3
            sep = (angles[k1] + cfg[b + 3 + k1] - angles[k] - cfg[b + 3 + k]) % two_pi
            if sep < cfg[b + 1] or sep > cfg[b + 2]:
                return False
    return True


@kernel
def working_modes(u, m, um, vp, link, wm, pairs, frames, z, act, cfg, fw, lw, keep):
    """The assembly modes of the actuated readings in the design's working mode and inside
    the joint limits: their number; their rotations in keep[:count]."""
    fkw, fR, fvalid, fF, fms, theta1 = fw
    angles, D, scratch, H, g, Hinv, R1, Rt = lw
    for k in range(3):
        theta1[0, k] = z[act[k]]
    fk_sample(u, m, um, vp, link, pairs, frames, theta1, 0, CLOSURE_TOLERANCE, fkw, fR, fvalid,
              fF, fms)
    count = 0
    for k in range(MAX_MODES):
        if not fvalid[0, k]:
            continue
        _copy3(fR[0, k], R1[0])
        st, _det = joint_model(R1, u, m, um, vp, link, wm, angles, D, scratch)
        if st != OK:
            continue
        same = True
        for i in range(3):
            if not abs(wrap(angles[i] - theta1[0, i])) <= WORKING_MODE_TOL:
                same = False
        if same and inside_limits(angles, cfg):
            _copy3(fR[0, k], keep[count])
            count += 1
    return count


@kernel
def fk_scratch():
    return (fk_workspace(), np.empty((1, MAX_MODES, 3, 3)), np.empty((1, MAX_MODES), np.bool_),
            np.empty((5, 1, MAX_MODES)), np.empty((1, MAX_MODES), np.int8), np.empty((1, 3)))


@kernel
def track_run(P, pi, pf, sub_pi, sub_pf, cfg, z, state, R_out, cov_out, aux_out, info_out):
    """Track the samples z (n, m) (joint angles) in time order from ``state`` (updated in
    place): R, covariance (n, 3, 3), the diagnostics of the global search (n, N_AUX) and
    ``info`` (n, N_INFO): the chi-square with every sensor, status, dropped sensor (-1 when
    none), inherited flag, path flags, number of start-up candidates (-1 when not counted)
    and the step from the previous estimate (rad)."""
    u, m, um, vp, link, wm, pairs, frames = unpack(P)
    wm2 = wm.reshape(1, 3).copy()  # writable, as every other caller of joint_model passes
    idx, sig, has_act, act, leads, joints, cols, par = plan_arrays(pi, pf)
    n_sens = idx.shape[0]
    dof = n_sens - 3
    max_iter = int(par[P_MAX_ITER])
    max_step = cfg[CF_MAX_STEP]
    smax = 0.0
    smin = math.inf
    for q in range(n_sens):
        smax = max(smax, sig[q])
        smin = min(smin, sig[q])
    lw = local_workspace()
    cw = (np.empty((1, 3)), np.empty(1), np.empty((3, 3)), np.empty((2, 3, 3)),
          np.empty((1, 12)))
    inv3 = np.empty((3, 3))
    sc3 = np.empty((3, 3))
    prev = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            prev[i, j] = state[3 * i + j]
    local_allowed = dof >= 1 and has_act and leads.shape[0] > 0
    need = np.zeros(9, np.bool_)  # the joints read (the local fit's model computes only them)
    for q in range(n_sens):
        need[idx[q]] = True
    three = dof == 0 and has_act
    ws = make_workspace()  # the global search's scratch (allocated once per call)
    fw = fk_scratch()
    keep = np.empty((MAX_MODES, 3, 3))
    zs = np.empty(max(n_sens - 1, 1))
    Rj = np.empty((3, 3))
    covj = np.empty((3, 3))
    auxj = np.empty(N_AUX)
    chis = np.empty(max(n_sens, 1))
    Rbest = np.empty((3, 3))
    covbest = np.empty((3, 3))
    auxbest = np.empty(N_AUX)
    for n in range(z.shape[0]):
        row = info_out[n]
        zn = z[n]
        have = state[S_HAVE] != 0.0
        R = R_out[n]
        cov = cov_out[n]
        aux = aux_out[n]
        flags = 0
        row[O_DROPPED] = -1.0
        row[O_INHERITED] = 0.0
        row[O_CANDIDATES] = -1.0
        row[O_STEP] = math.nan
        st = NOT_CONVERGED
        done = False
        # ---- 1. the local path
        if local_allowed and have and state[S_LOCAL] != 0.0:
            stl, chi2, iters = local_fit(u, m, um, vp, link, wm2, prev, idx, zn, sig, need,
                                         max_iter, lw, state)
            Rl = lw[6][0]
            if stl == OK and chi2 <= par[P_EARLY_CHI2]:
                step = geodesic(prev, Rl)
                if step <= max_step and invert_spd(lw[3], cov):
                    spread = math.sqrt(cov[0, 0] + cov[1, 1] + cov[2, 2])
                    if spread <= par[P_QUAD_GAIN] * smin:
                        cond = best_condition(u, m, um, vp, link, pairs, frames, zn, act,
                                              leads, joints, cols, par, cw)
                        if cond >= par[P_GATE_CONDITION] and \
                                actuated_gain(lw[1], inv3, sc3) * smax <= par[P_GATE] * cond:
                            done = True
                            st = OK
                            flags |= FL_LOCAL
                            _copy3(Rl, R)
                            for i in range(N_AUX):
                                aux[i] = math.nan
                            aux[A_CHI2] = chi2
                            aux[A_ITERS] = iters
                            aux[A_N_MODES] = -1.0
                            aux[A_SECOND] = math.inf
                            aux[A_SEPARATION] = math.inf
                            aux[A_SEARCHED] = 0.0
                            aux[A_MODE] = -1.0
                            aux[A_QUAD] = math.nan
                            aux[A_N_MINIMA] = 1.0
                            aux[A_SOURCE] = SRC_INITIAL
                            row[O_STEP] = step
                            row[O_FULL] = chi2
        # ---- 2. the global path
        if not done:
            flags |= FL_GLOBAL
            start_up = three and (not have or state[S_TRUSTED] == 0.0)
            if not start_up:
                st = solve_sample(u, m, um, vp, link, wm2, pairs, frames, idx, zn, sig,
                                  has_act, act, leads, joints, cols, par, prev, have, ws, R,
                                  cov, aux)
                if have and math.isfinite(R[0, 0]):
                    row[O_STEP] = geodesic(prev, R)
            row[O_FULL] = aux[A_CHI2]
            if st == INCONSISTENT and sub_pi.shape[0] > 0:
                # the estimator's repair rule (global_search.repair_sample): drop sensor j
                # only when its fit is OK and every other repair that fits (OK or
                # NEAR_SINGULAR within its own threshold) is at least `ambiguity` worse;
                # otherwise INCONSISTENT, the close candidates in aux[A_REPAIRS]
                best = math.inf
                best_j = -1
                best_ok = False
                for j in range(n_sens):
                    chis[j] = math.inf
                    s_idx, s_sig, s_has, s_act, s_leads, s_joints, s_cols, s_par = \
                        plan_arrays(sub_pi[j], sub_pf[j])
                    q2 = 0
                    for q in range(n_sens):
                        if q != j:
                            zs[q2] = zn[q]
                            q2 += 1
                    stj = solve_sample(u, m, um, vp, link, wm2, pairs, frames, s_idx, zs,
                                       s_sig, s_has, s_act, s_leads, s_joints, s_cols, s_par,
                                       prev, have, ws, Rj, covj, auxj)
                    c = auxj[A_CHI2]
                    if (stj == OK or stj == NEAR_SINGULAR) and c <= s_par[P_THRESHOLD]:
                        chis[j] = c
                        if c < best:
                            best = c
                            best_j = j
                            best_ok = stj == OK
                            if best_ok:
                                _copy3(Rj, Rbest)
                                _copy3(covj, covbest)
                                for i in range(N_AUX):
                                    auxbest[i] = auxj[i]
                mask = 0
                n_close = 0
                for j in range(n_sens):
                    if chis[j] < best + par[P_AMBIGUITY]:
                        mask += 1 << j
                        n_close += 1
                if best_j >= 0 and best_ok and n_close == 1:
                    row[O_DROPPED] = best_j
                    _copy3(Rbest, R)
                    _copy3(covbest, cov)
                    for i in range(N_AUX):
                        aux[i] = auxbest[i]
                    st = GLITCH
                aux[A_REPAIRS] = mask
            if three:
                st, flags = _three_sensors(u, m, um, vp, link, wm2, pairs, frames, idx, zn,
                                           sig, has_act, act, leads, joints, cols, par, cfg,
                                           prev, state, start_up, st, flags, ws, fw, lw, keep,
                                           row, R, cov, aux)
                row[O_FULL] = aux[A_CHI2]
        # ---- the state for the next sample
        row[O_STATUS] = st
        row[O_FLAGS] = flags
        state[S_LOCAL] = 1.0 if st == OK else 0.0
        if (st == OK or st == GLITCH or st == NEAR_SINGULAR) and math.isfinite(R[0, 0]):
            _copy3(R, prev)
            state[S_HAVE] = 1.0
            state[S_STARTED] = 1.0
            state[S_LOST] = 0.0
            state[S_MODEL] = 0.0
        if flags & FL_LOCAL:  # prev is the local fit, whose joint model lw holds
            state[S_MODEL] = 1.0
            angles = lw[0]
            D = lw[1]
            for i in range(9):
                state[S_ANGLES + i] = angles[i]
                for j in range(3):
                    state[S_D + 3 * i + j] = D[i, j]
    for i in range(3):
        for j in range(3):
            state[3 * i + j] = prev[i, j]


@kernel
def _three_sensors(u, m, um, vp, link, wm, pairs, frames, idx, zn, sig, has_act, act, leads,
                   joints, cols, par, cfg, prev, state, start_up, st, flags, ws, fw, lw, keep,
                   row, R, cov, aux):
    """The reach and the start-up rule of a three-sensor sample; (status, flags)."""
    max_step = cfg[CF_MAX_STEP]
    count = working_modes(u, m, um, vp, link, wm, pairs, frames, zn, act, cfg, fw, lw, keep)
    row[O_CANDIDATES] = count
    reacquire = start_up
    if not start_up:
        # the readings' change: the first Gauss-Newton step from prev (J^-1 of the actuated
        # residuals) predicts the step of the motion, whichever mode is picked
        predicted = newton_step(u, m, um, vp, link, wm, prev, idx, zn, sig, lw)
        if math.isfinite(R[0, 0]) and (st == OK or st == NEAR_SINGULAR) and \
                (row[O_STEP] > max_step or not predicted <= max_step):
            flags |= FL_BEYOND
            reacquire = True
        elif st == OK:
            near = 0
            for k in range(count):
                if geodesic(keep[k], prev) <= max_step:
                    near += 1
            if near >= 2:
                flags |= FL_REACH
                st = NEAR_SINGULAR
    if reacquire:
        # only a tracker that never started takes a single candidate: once started, the
        # true pair of modes may have left the real line near a fold (noise) and left one
        # real candidate elsewhere (measured: 29 ok samples 48-94 deg off in 7,700 when a
        # lost or flagged track was re-acquired so); it stays LOST until reset or home
        if count == 1 and state[S_STARTED] == 0.0:
            st = solve_sample(u, m, um, vp, link, wm, pairs, frames, idx, zn, sig, has_act,
                              act, leads, joints, cols, par, keep[0], True, ws, R, cov, aux)
            flags |= FL_REACQUIRED if state[S_STARTED] != 0.0 else FL_STARTED
            if st == OK:
                state[S_TRUSTED] = 1.0
            row[O_STEP] = geodesic(prev, R) if state[S_HAVE] != 0.0 and \
                math.isfinite(R[0, 0]) else math.nan
        elif start_up and state[S_HAVE] != 0.0 and state[S_TRUSTED] == 0.0:
            # the modes merged earlier and the working mode does not decide: the nearest
            # mode, flagged (as before the start-up rule)
            st = solve_sample(u, m, um, vp, link, wm, pairs, frames, idx, zn, sig, has_act,
                              act, leads, joints, cols, par, prev, True, ws, R, cov, aux)
            if st == OK:
                st = NEAR_SINGULAR
                row[O_INHERITED] = 1.0
        else:
            for i in range(N_AUX):
                aux[i] = math.nan
            aux[A_N_MINIMA] = count
            aux[A_ITERS] = 0.0
            aux[A_MODE] = -1.0
            aux[A_N_MODES] = -1.0
            aux[A_SEARCHED] = 1.0
            aux[A_SECOND] = math.inf
            aux[A_SEPARATION] = math.inf
            for i in range(3):
                for j in range(3):
                    R[i, j] = math.nan
                    cov[i, j] = math.nan
            if count == 0:
                st = UNREACHABLE
            elif state[S_STARTED] != 0.0:
                st = LOST
            else:
                st = AMBIGUOUS
            state[S_HAVE] = 0.0
            state[S_LOST] = 1.0 if state[S_STARTED] != 0.0 else 0.0
            return st, flags
    if st == NEAR_SINGULAR:
        state[S_TRUSTED] = 0.0
    return st, flags
