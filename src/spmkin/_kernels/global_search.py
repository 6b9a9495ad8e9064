"""The compiled global maximum-likelihood kernel: candidates, Gauss-Newton from each, verdict.

One function, :func:`solve_sample`, decides one sample; the batch, the one-sample path, the
prepared estimator of the stream and the tracker all call it, so they agree bit for bit.

Candidates (starting rotations), when the three actuated sensors are read:

* every redundant closed form (:mod:`spmkin.redundant`) that is well posed among the passive
  sensors read,
* every real assembly mode of the 3-sensor forward kinematics (:mod:`spmkin.forward`),
* every fold of its eliminant (:func:`spmkin._kernels.forward.fold_starts`): a local minimum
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
from .forward import (
    CLOSURE_TOLERANCE,
    MAX_FOLDS,
    MAX_MODES,
    fk_sample,
    fk_workspace,
    fold_starts,
    sort_order,
)
from .jit import canonical, chunk_kernel, inline_kernel, kernel, run_parallel, run_serial
from .params import unpack
from .redundant import RED_OK, redundant_sample
from .sensitivity import joint_model
from .vec3 import wrap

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
MAX_STEP = 0.2
#: The chi-square rise over +-3 sigma may differ from the quadratic model's by this factor.
QUAD_RATIO = 1.5


@inline_kernel
def _label_minimum(csrc, cmode, cR, c, mmode, mR, j):
    """Minimum j, found again from candidate c: it takes c's assembly-mode label when c is a
    mode sitting on it and the minimum has none yet."""
    if csrc[c] == SRC_MODE and mmode[j] < 0 and _geodesic(cR[c], mR[j]) < LABEL_DISTANCE:
        mmode[j] = cmode[c]


@kernel
def invert_spd(H, out):
    """out = inv(H) for a symmetric positive semi-definite 3x3 H; False when H is singular to
    working precision (det / trace^3 bounds lambda_min / lambda_max from below)."""
    c00 = H[1, 1] * H[2, 2] - H[1, 2] * H[2, 1]
    c01 = H[1, 2] * H[2, 0] - H[1, 0] * H[2, 2]
    c02 = H[1, 0] * H[2, 1] - H[1, 1] * H[2, 0]
    det = H[0, 0] * c00 + H[0, 1] * c01 + H[0, 2] * c02
    tr = H[0, 0] + H[1, 1] + H[2, 2]
    if not (tr > 0.0 and det > 1e-15 * tr * tr * tr):
        return False
    out[0, 0] = c00 / det
    out[0, 1] = (H[0, 2] * H[2, 1] - H[0, 1] * H[2, 2]) / det
    out[0, 2] = (H[0, 1] * H[1, 2] - H[0, 2] * H[1, 1]) / det
    out[1, 0] = c01 / det
    out[1, 1] = (H[0, 0] * H[2, 2] - H[0, 2] * H[2, 0]) / det
    out[1, 2] = (H[0, 2] * H[1, 0] - H[0, 0] * H[1, 2]) / det
    out[2, 0] = c02 / det
    out[2, 1] = (H[0, 1] * H[2, 0] - H[0, 0] * H[2, 1]) / det
    out[2, 2] = (H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]) / det
    return True


@kernel
def rotate_by(d0, d1, d2, src, dst):
    """dst = exp([d]x) src (Rodrigues); src and dst are (3, 3) and may be the same array."""
    th = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if th == 0.0:
        for i in range(3):
            for j in range(3):
                dst[i, j] = src[i, j]
        return
    k0, k1, k2 = d0 / th, d1 / th, d2 / th
    s = math.sin(th)
    c = 1.0 - math.cos(th)
    e00 = 1.0 - c * (k1 * k1 + k2 * k2)
    e01 = -s * k2 + c * k0 * k1
    e02 = s * k1 + c * k0 * k2
    e10 = s * k2 + c * k0 * k1
    e11 = 1.0 - c * (k0 * k0 + k2 * k2)
    e12 = -s * k0 + c * k1 * k2
    e20 = -s * k1 + c * k0 * k2
    e21 = s * k0 + c * k1 * k2
    e22 = 1.0 - c * (k0 * k0 + k1 * k1)
    for j in range(3):
        r0, r1, r2 = src[0, j], src[1, j], src[2, j]
        dst[0, j] = e00 * r0 + e01 * r1 + e02 * r2
        dst[1, j] = e10 * r0 + e11 * r1 + e12 * r2
        dst[2, j] = e20 * r0 + e21 * r1 + e22 * r2


@kernel
def log_relative(Ra, Rb):
    """The rotation vector e (base frame) with Ra = exp([e]x) Rb, and its angle."""
    # M = Ra Rb^T (its entries as scalars: no allocation per call)
    m00 = Ra[0, 0] * Rb[0, 0] + Ra[0, 1] * Rb[0, 1] + Ra[0, 2] * Rb[0, 2]
    m01 = Ra[0, 0] * Rb[1, 0] + Ra[0, 1] * Rb[1, 1] + Ra[0, 2] * Rb[1, 2]
    m02 = Ra[0, 0] * Rb[2, 0] + Ra[0, 1] * Rb[2, 1] + Ra[0, 2] * Rb[2, 2]
    m10 = Ra[1, 0] * Rb[0, 0] + Ra[1, 1] * Rb[0, 1] + Ra[1, 2] * Rb[0, 2]
    m11 = Ra[1, 0] * Rb[1, 0] + Ra[1, 1] * Rb[1, 1] + Ra[1, 2] * Rb[1, 2]
    m12 = Ra[1, 0] * Rb[2, 0] + Ra[1, 1] * Rb[2, 1] + Ra[1, 2] * Rb[2, 2]
    m20 = Ra[2, 0] * Rb[0, 0] + Ra[2, 1] * Rb[0, 1] + Ra[2, 2] * Rb[0, 2]
    m21 = Ra[2, 0] * Rb[1, 0] + Ra[2, 1] * Rb[1, 1] + Ra[2, 2] * Rb[1, 2]
    m22 = Ra[2, 0] * Rb[2, 0] + Ra[2, 1] * Rb[2, 1] + Ra[2, 2] * Rb[2, 2]
    s0 = 0.5 * (m21 - m12)
    s1 = 0.5 * (m02 - m20)
    s2 = 0.5 * (m10 - m01)
    sn = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    c = 0.5 * (m00 + m11 + m22 - 1.0)
    th = math.atan2(sn, c)
    if sn > 1e-9 and c > -0.99:
        f = th / sn
        return s0 * f, s1 * f, s2 * f, th
    if c >= 0.0:  # tiny angle
        return s0, s1, s2, sn
    # near pi: the axis from the symmetric part (R + I) / 2 = k k^T (for th = pi)
    b0 = math.sqrt(max(0.0, 0.5 * (m00 + 1.0)))
    b1 = math.sqrt(max(0.0, 0.5 * (m11 + 1.0)))
    b2 = math.sqrt(max(0.0, 0.5 * (m22 + 1.0)))
    if b0 >= b1 and b0 >= b2:
        b1 = math.copysign(b1, m01 + m10)
        b2 = math.copysign(b2, m02 + m20)
    elif b1 >= b2:
        b0 = math.copysign(b0, m01 + m10)
        b2 = math.copysign(b2, m12 + m21)
    else:
        b0 = math.copysign(b0, m02 + m20)
        b1 = math.copysign(b1, m12 + m21)
    nb = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
    if s0 * b0 + s1 * b1 + s2 * b2 < 0.0:
        nb = -nb
    return b0 / nb * th, b1 / nb * th, b2 / nb * th, th


@kernel
def information(u, m, um, vp, link, wm, R, idx, z, sig, angles, D, scratch, H, g):
    """Information H (3, 3), gradient g (3,) and chi-square at R (1, 3, 3): (status, chi2)."""
    status, _det = joint_model(R, u, m, um, vp, link, wm, angles, D, scratch)
    if status != OK:
        return UNREACHABLE, math.inf
    for i in range(3):
        g[i] = 0.0
        for j in range(3):
            H[i, j] = 0.0
    chi2 = 0.0
    for q in range(idx.shape[0]):
        k = idx[q]
        w = 1.0 / sig[q]
        r = wrap(angles[k] - z[q]) * w
        chi2 += r * r
        a0 = D[k, 0] * w
        a1 = D[k, 1] * w
        a2 = D[k, 2] * w
        g[0] += a0 * r
        g[1] += a1 * r
        g[2] += a2 * r
        H[0, 0] += a0 * a0
        H[0, 1] += a0 * a1
        H[0, 2] += a0 * a2
        H[1, 1] += a1 * a1
        H[1, 2] += a1 * a2
        H[2, 2] += a2 * a2
    H[1, 0] = H[0, 1]
    H[2, 0] = H[0, 2]
    H[2, 1] = H[1, 2]
    return OK, chi2


@kernel
def chi2_at(u, m, um, vp, link, wm, R, idx, z, sig, work):
    """The chi-square at R (3, 3) (inf where the pose is unreachable)."""
    angles, D, scratch, H, g, R1, Rt, Hinv = work
    R1[0] = R
    status, _det = joint_model(R1, u, m, um, vp, link, wm, angles, D, scratch)
    if status != OK:
        return math.inf
    chi2 = 0.0
    for q in range(idx.shape[0]):
        r = wrap(angles[idx[q]] - z[q]) / sig[q]
        chi2 += r * r
    return chi2


@kernel
def _predict(u, m, um, vp, link, wm, R, idx, z, sig, work, end):
    """The chi-square at R, the Gauss-Newton model's minimum from R and its minimiser (in
    ``end``): (chi2, predicted minimum); inf where R is unreachable or unobservable."""
    angles, D, scratch, H, g, R1, Rt, Hinv = work
    R1[0] = R
    st, chi2 = information(u, m, um, vp, link, wm, R1, idx, z, sig, angles, D, scratch, H, g)
    if st != OK:
        return math.inf, math.inf
    if not invert_spd(H, Hinv):
        end[:, :] = R
        return chi2, chi2
    d0 = -(Hinv[0, 0] * g[0] + Hinv[0, 1] * g[1] + Hinv[0, 2] * g[2])
    d1 = -(Hinv[1, 0] * g[0] + Hinv[1, 1] * g[1] + Hinv[1, 2] * g[2])
    d2 = -(Hinv[2, 0] * g[0] + Hinv[2, 1] * g[1] + Hinv[2, 2] * g[2])
    drop = -(g[0] * d0 + g[1] * d1 + g[2] * d2)  # g^T H^-1 g >= 0
    rotate_by(d0, d1, d2, R, end)
    return chi2, max(0.0, chi2 - drop)


@kernel
def gauss_newton(u, m, um, vp, link, wm, R0, idx, z, sig, max_iter, R_out, H_out, work):
    """Gauss-Newton on SO(3) from R0 with a trust region (a step that raises the chi-square
    is refused and the region shrinks). Fills R_out and the information H_out at it;
    returns (status, chi2, iterations)."""
    angles, D, scratch, H, g, R1, Rt, Hinv = work
    R1[0] = R0
    st, chi2 = information(u, m, um, vp, link, wm, R1, idx, z, sig, angles, D, scratch, H, g)
    if st != OK:
        for i in range(3):
            for j in range(3):
                R_out[i, j] = R0[i, j]
                H_out[i, j] = math.nan
        return st, math.inf, 0
    radius = MAX_STEP
    status = NOT_CONVERGED
    it = 0
    for _ in range(max_iter):
        it += 1
        if not invert_spd(H, Hinv):
            status = UNOBSERVABLE
            break
        d0 = -(Hinv[0, 0] * g[0] + Hinv[0, 1] * g[1] + Hinv[0, 2] * g[2])
        d1 = -(Hinv[1, 0] * g[0] + Hinv[1, 1] * g[1] + Hinv[1, 2] * g[2])
        d2 = -(Hinv[2, 0] * g[0] + Hinv[2, 1] * g[1] + Hinv[2, 2] * g[2])
        step = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if not math.isfinite(step):
            status = UNOBSERVABLE
            break
        if step < 1e-7:  # quadratic convergence: what remains is ~step^2
            rotate_by(d0, d1, d2, R1[0], R1[0])
            st, chi2 = information(u, m, um, vp, link, wm, R1, idx, z, sig, angles, D,
                                    scratch, H, g)
            status = st
            break
        if step > radius:
            f = radius / step
            d0, d1, d2 = d0 * f, d1 * f, d2 * f
        for i in range(3):
            for j in range(3):
                Rt[0, i, j] = R1[0, i, j]
        rotate_by(d0, d1, d2, Rt[0], R1[0])
        st, chi2_new = information(u, m, um, vp, link, wm, R1, idx, z, sig, angles, D,
                                    scratch, H, g)
        if st == OK and chi2_new <= chi2 * (1.0 + 1e-12) + 1e-300:
            chi2 = chi2_new
            radius = min(MAX_STEP, 2.0 * radius)
        else:  # refuse the step: back to the previous rotation, smaller region
            R1[0] = Rt[0]
            information(u, m, um, vp, link, wm, R1, idx, z, sig, angles, D, scratch, H, g)
            radius = 0.25 * min(radius, step)
            if radius < 1e-9:
                break
    for i in range(3):
        for j in range(3):
            R_out[i, j] = R1[0, i, j]
            H_out[i, j] = H[i, j]
    return status, chi2, it


@kernel
def _geodesic(Ra, Rb):
    t = 0.0
    for i in range(3):
        for j in range(3):
            t += Ra[i, j] * Rb[i, j]
    c = 0.5 * (t - 1.0)
    # accurate for small angles: |Ra - Rb|_F = 2 sqrt(2) sin(th / 2)
    f = 0.0
    for i in range(3):
        for j in range(3):
            d = Ra[i, j] - Rb[i, j]
            f += d * d
    s = min(1.0, math.sqrt(f) / (2.0 * math.sqrt(2.0)))
    if c > 0.0:
        return 2.0 * math.asin(s)
    return math.acos(max(-1.0, c))


@kernel
def _mahalanobis2(Ra, Rb, H):
    """(log(Ra Rb^T))^T H log(Ra Rb^T): squared distance of Ra from Rb in sigmas of Rb."""
    e0, e1, e2, _th = log_relative(Ra, Rb)
    return (H[0, 0] * e0 * e0 + H[1, 1] * e1 * e1 + H[2, 2] * e2 * e2
            + 2.0 * (H[0, 1] * e0 * e1 + H[0, 2] * e0 * e2 + H[1, 2] * e1 * e2))


@kernel
def actuated_gain(D, out_inv, scratch):
    """sqrt(trace(inv(sum_k D_k^T D_k))) over the actuated rows: the RMS gain (rad of
    orientation per rad of actuated noise) of the 3-sensor forward kinematics."""
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += D[k, i] * D[k, j]
            scratch[i, j] = s
    if not invert_spd(scratch, out_inv):
        return math.inf
    return math.sqrt(out_inv[0, 0] + out_inv[1, 1] + out_inv[2, 2])


@kernel
def _quadratic_ratio(u, m, um, vp, link, wm, R, cov, chi2, idx, z, sig, work, probe):
    """The worst ratio of the chi-square rise at +-3 sigma (along the Cholesky columns of the
    covariance) to the quadratic model's 9, as max(ratio, 1 / ratio); inf where a probe is
    unreachable."""
    l00 = math.sqrt(cov[0, 0])
    l10 = cov[1, 0] / l00
    l20 = cov[2, 0] / l00
    l11 = math.sqrt(max(0.0, cov[1, 1] - l10 * l10))
    l21 = (cov[2, 1] - l20 * l10) / l11 if l11 > 0.0 else 0.0
    l22 = math.sqrt(max(0.0, cov[2, 2] - l20 * l20 - l21 * l21))
    worst = 1.0
    for col in range(3):
        if col == 0:
            c0, c1, c2 = l00, l10, l20
        elif col == 1:
            c0, c1, c2 = 0.0, l11, l21
        else:
            c0, c1, c2 = 0.0, 0.0, l22
        rise = 0.0
        for sgn in (-3.0, 3.0):
            rotate_by(sgn * c0, sgn * c1, sgn * c2, R, probe)
            c = chi2_at(u, m, um, vp, link, wm, probe, idx, z, sig, work)
            if not math.isfinite(c):
                return math.inf
            rise += 0.5 * (c - chi2)
        ratio = rise / 9.0
        if not ratio > 0.0:
            return math.inf
        worst = max(worst, ratio, 1.0 / ratio)
    return worst


#: The profile of the chi-square along the weakest direction is walked to PROFILE_SIGMAS
#: sigmas in steps of PROFILE_STEP sigmas; its rise there must reach PROFILE_SIGMAS^2 /
#: QUAD_RATIO (the quadratic model's rise, within the factor).
PROFILE_SIGMAS = 6.0
PROFILE_STEP = 1.5


@kernel
def _weakest_direction(cov):
    """Unit eigenvector of the largest eigenvalue of a 3x3 SPD cov and that eigenvalue
    (power iteration from its largest column)."""
    k = 0
    for i in range(1, 3):
        if cov[i, i] > cov[k, k]:
            k = i
    e0, e1, e2 = cov[0, k], cov[1, k], cov[2, k]
    lam = 0.0
    for _ in range(60):
        f0 = cov[0, 0] * e0 + cov[0, 1] * e1 + cov[0, 2] * e2
        f1 = cov[1, 0] * e0 + cov[1, 1] * e1 + cov[1, 2] * e2
        f2 = cov[2, 0] * e0 + cov[2, 1] * e1 + cov[2, 2] * e2
        nf = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
        if not nf > 0.0:
            break
        lam = nf / math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        e0, e1, e2 = f0 / nf, f1 / nf, f2 / nf
    ne = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    return e0 / ne, e1 / ne, e2 / ne, lam


@kernel
def _profile_min(u, m, um, vp, link, wm, R, e0, e1, e2, idx, z, sig, work):
    """Minimise the chi-square over the rotations exp(d) R with d orthogonal to e (in place):
    Gauss-Newton in that plane with step halving. Returns the chi-square (inf where R is
    unreachable)."""
    angles, D, scratch, H, g, R1, Rt, Hinv = work
    # an orthonormal basis (a, b) of the plane orthogonal to e
    if abs(e0) < 0.9:  # e x e_x, else e x e_y
        a0, a1, a2 = 0.0, e2, -e1
    else:
        a0, a1, a2 = -e2, 0.0, e0
    na = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    a0, a1, a2 = a0 / na, a1 / na, a2 / na
    b0, b1, b2 = e1 * a2 - e2 * a1, e2 * a0 - e0 * a2, e0 * a1 - e1 * a0
    R1[0] = R
    st, chi2 = information(u, m, um, vp, link, wm, R1, idx, z, sig, angles, D, scratch, H, g)
    if st != OK:
        return math.inf
    for _ in range(10):
        # projected system in the basis (a, b)
        haa = a0 * (H[0, 0] * a0 + H[0, 1] * a1 + H[0, 2] * a2) + \
            a1 * (H[1, 0] * a0 + H[1, 1] * a1 + H[1, 2] * a2) + \
            a2 * (H[2, 0] * a0 + H[2, 1] * a1 + H[2, 2] * a2)
        hbb = b0 * (H[0, 0] * b0 + H[0, 1] * b1 + H[0, 2] * b2) + \
            b1 * (H[1, 0] * b0 + H[1, 1] * b1 + H[1, 2] * b2) + \
            b2 * (H[2, 0] * b0 + H[2, 1] * b1 + H[2, 2] * b2)
        hab = a0 * (H[0, 0] * b0 + H[0, 1] * b1 + H[0, 2] * b2) + \
            a1 * (H[1, 0] * b0 + H[1, 1] * b1 + H[1, 2] * b2) + \
            a2 * (H[2, 0] * b0 + H[2, 1] * b1 + H[2, 2] * b2)
        ga = a0 * g[0] + a1 * g[1] + a2 * g[2]
        gb = b0 * g[0] + b1 * g[1] + b2 * g[2]
        det = haa * hbb - hab * hab
        if not det > 1e-300:
            break
        ca = -(hbb * ga - hab * gb) / det
        cb = -(haa * gb - hab * ga) / det
        d0, d1, d2 = ca * a0 + cb * b0, ca * a1 + cb * b1, ca * a2 + cb * b2
        step = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if not math.isfinite(step):
            break
        if step > MAX_STEP:
            f = MAX_STEP / step
            d0, d1, d2, step = d0 * f, d1 * f, d2 * f, MAX_STEP
        Rt[0] = R1[0]
        accepted = False
        for _h in range(6):
            rotate_by(d0, d1, d2, Rt[0], R1[0])
            st, c = information(u, m, um, vp, link, wm, R1, idx, z, sig, angles, D, scratch,
                                 H, g)
            if st == OK and c <= chi2:
                accepted = True
                break
            d0, d1, d2 = 0.5 * d0, 0.5 * d1, 0.5 * d2
        if not accepted:
            R1[0] = Rt[0]
            information(u, m, um, vp, link, wm, R1, idx, z, sig, angles, D, scratch, H, g)
            break
        done = chi2 - c < 1e-6 * (1.0 + chi2) or step < 1e-9
        chi2 = c
        if done:
            break
    R[:, :] = R1[0]
    return chi2


@kernel
def profile_rise(u, m, um, vp, link, wm, R, cov, chi2, idx, z, sig, work, probe):
    """The smallest rise of the chi-square profile along the weakest direction of ``cov``
    (its largest eigenvector, 1-sigma ``s``) at PROFILE_SIGMAS sigmas, on either side, over
    the quadratic model's PROFILE_SIGMAS^2: 1 where the covariance describes the chi-square
    that far out, well below 1 in a flat or curved valley (near a parallel singularity, where
    the true pose can lie many stated sigmas away, or a second basin along it). The profile is
    walked in steps of PROFILE_STEP sigmas, each step minimising over the orthogonal plane
    and following the valley's weakest direction; a side that runs out of the workspace
    counts as steep. Returns the ratio (inf when no side could be walked)."""
    w0, w1, w2, lam = _weakest_direction(cov)
    s = math.sqrt(lam)
    target = PROFILE_SIGMAS * PROFILE_SIGMAS
    worst = math.inf
    n_steps = int(PROFILE_SIGMAS / PROFILE_STEP + 0.5)
    for side in (-1.0, 1.0):
        probe[:, :] = R
        e0, e1, e2 = side * w0, side * w1, side * w2
        c = chi2
        ok = True
        for _k in range(n_steps):
            rotate_by(PROFILE_STEP * s * e0, PROFILE_STEP * s * e1, PROFILE_STEP * s * e2,
                      probe, probe)
            c = _profile_min(u, m, um, vp, link, wm, probe, e0, e1, e2, idx, z, sig, work)
            if not math.isfinite(c):
                ok = False
                break
            # follow the valley: the weakest direction of the information there
            Hw = work[3]
            Hinv = work[7]
            if invert_spd(Hw, Hinv):
                f0, f1, f2, _l = _weakest_direction(Hinv)
                if f0 * e0 + f1 * e1 + f2 * e2 < 0.0:
                    f0, f1, f2 = -f0, -f1, -f2
                e0, e1, e2 = f0, f1, f2
        if ok:
            worst = min(worst, (c - chi2) / target)
    return worst


@kernel
def make_workspace():
    gn = (np.empty(9), np.empty((9, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3),
          np.empty((1, 3, 3)), np.empty((1, 3, 3)), np.empty((3, 3)))
    fk = fk_workspace()
    fk_out = (np.empty((1, MAX_MODES, 3, 3)), np.empty((1, MAX_MODES), np.bool_),
              np.empty((5, 1, MAX_MODES)), np.empty((1, MAX_MODES), np.int8),
              np.empty((MAX_FOLDS, 3, 3)))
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
        cR[nc] = init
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
                    return _finish(u, m, um, vp, link, wm, idx, z, sig, par, mR, mH, mchi2,
                                   msrc, mmode, 1, 0, init, False, gn, small, R_out, cov_out,
                                   aux, True, -1)
    # ---- stage 2: every assembly mode; Gauss-Newton from every candidate that could win
    aux[A_SEARCHED] = 1.0
    n_modes = 0
    if has_act:
        fR, fvalid, fF, fms, folds = fk_out
        fk_sample(u, m, um, vp, link, pairs, frames, theta1, 0, CLOSURE_TOLERANCE, fk, fR,
                  fvalid, fF, fms)
        for k in range(MAX_MODES):  # the real modes come first
            if fvalid[0, k]:
                n_modes += 1
        aux[A_N_MODES] = n_modes
        for k in range(n_modes):
            cR[nc] = fR[0, k]
            csrc[nc] = SRC_MODE
            cmode[nc] = k
            ccond[nc] = math.nan
            nc += 1
        # where a pair of modes has just turned complex (the readings beyond a fold of the
        # actuated map, by noise), the true pose has no real mode near it: a start there
        smax = 0.0
        for q in range(n_sens):
            smax = max(smax, sig[q])
        n_folds = fold_starts(fk[1], fk[0], link, frames, fk[2], min(0.05, 50.0 * smax), folds)
        for k in range(n_folds):
            cR[nc] = folds[k]
            csrc[nc] = SRC_FOLD
            cmode[nc] = -1
            ccond[nc] = math.nan
            nc += 1
    # the Gauss-Newton model at each start: its chi-square, the model's minimum and where
    for c in range(nc):
        if c == b:
            cpred[c] = math.inf
            continue
        ccost[c], cpred[c] = _predict(u, m, um, vp, link, wm, cR[c], idx, z, sig, gn, cend[c])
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
            if _geodesic(cend[c], mR[j]) < SAME_MINIMUM or (
                    dof >= 1 and _mahalanobis2(cend[c], mR[j], mH[j]) < 1.0):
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
            if _geodesic(mR[n_min], mR[j]) < SAME_MINIMUM:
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
            _geodesic(cR[c], mR[n_min]) < LABEL_DISTANCE else -1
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
    return _finish(u, m, um, vp, link, wm, idx, z, sig, par, mR, mH, mchi2, msrc, mmode, n_min,
                   n_modes, init, has_init, gn, small, R_out, cov_out, aux, has_act, init_min)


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
                d = _geodesic(mR[j], init)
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
    d_init = _geodesic(mR[chosen], init) if has_init else 0.0
    ref = mchi2[best] if dof == 0 else chi2
    for j in range(n_min):
        if j == chosen:
            continue
        if mchi2[j] <= ref + amb:
            d2 = _mahalanobis2(mR[j], mR[chosen], mH[chosen])
            if dof >= 1 and d2 < 1.0:  # the same peak of the likelihood
                continue
            if d2 < sep2:
                sep2 = d2
            if mchi2[j] < second:
                second = mchi2[j]
            if has_init and _geodesic(mR[j], init) < 2.0 * d_init:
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
        ratio = _quadratic_ratio(u, m, um, vp, link, wm, R_out, cov_out, chi2, idx, z, sig, gn,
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
