"""The compiled local fit of the maximum-likelihood estimate on SO(3), and the checks of one
minimum: the chi-square of the readings at a rotation (paper eq. 9: the residuals of every
sensor read, scaled by its sigma), its information matrix D^T Sigma^-1 D (the Cramer-Rao
bound's, :mod:`spmkin.fusion.bound`), Gauss-Newton with a trust region of MAX_STEP rad, the
geodesic and Mahalanobis distances between minima, the actuated sensors' gain, and the two
checks that the linearised covariance describes the error: the chi-square's rise over +-3
sigma against the quadratic model (:func:`quadratic_ratio`, within QUAD_RATIO) and its
profile along the least-determined direction (:func:`profile_rise`). The global search that
calls them (candidates, merging, verdict) is :mod:`.global_search`; the tracker's local path
(:mod:`.track`) calls them too.
"""

from __future__ import annotations

import math

from ..status import (
    NOT_CONVERGED,
    OK,
    UNOBSERVABLE,
    UNREACHABLE,
)
from .jit import inline_kernel, kernel
from .sensitivity import joint_model
from .vec3 import wrap

#: The largest Gauss-Newton step (rad): the trust region's radius.
MAX_STEP = 0.2
#: The chi-square rise over +-3 sigma may differ from the quadratic model's by this factor.
QUAD_RATIO = 1.5


@inline_kernel
def copy33(src, dst):
    """dst[:, :] = src for (3, 3) arrays, as element loops (a slice assignment compiles
    numba's shape-mismatch error formatter: seconds of cold start).

    Examples
    --------
    >>> import numpy as np
    >>> dst = np.zeros((3, 3))
    >>> copy33(np.eye(3), dst)
    >>> bool((dst == np.eye(3)).all())
    True
    """
    for i in range(3):
        for j in range(3):
            dst[i, j] = src[i, j]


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
    return OK, model_information(idx, z, sig, angles, D, H, g, True)


@inline_kernel
def cheap_wrap(d):
    """wrap(d) (an angle in (-pi, pi]); d itself when already there (wrap's atan2(sin, cos)
    gives it back within an ulp), so that a residual costs no libm call."""
    if -math.pi < d <= math.pi:
        return d
    return wrap(d)


@kernel
def model_information(idx, z, sig, angles, D, H, g, exact_wrap):
    """The chi-square, information H (3, 3) and gradient g (3,) of the readings z (sensors
    idx, sigmas sig) from a joint model (angles (9,), derivatives D (9, 3)) of a rotation. A
    residual is wrapped by :func:`~.vec3.wrap` when ``exact_wrap`` (the global search's
    fits), else by :func:`cheap_wrap` (the tracker's local fit: the same within an ulp)."""
    for i in range(3):
        g[i] = 0.0
        for j in range(3):
            H[i, j] = 0.0
    chi2 = 0.0
    for q in range(idx.shape[0]):
        k = idx[q]
        w = 1.0 / sig[q]
        d = angles[k] - z[q]
        r = (wrap(d) if exact_wrap else cheap_wrap(d)) * w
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
    return chi2


@kernel
def chi2_at(u, m, um, vp, link, wm, R, idx, z, sig, work):
    """The chi-square at R (3, 3) (inf where the pose is unreachable)."""
    angles, D, scratch, H, g, R1, Rt, Hinv = work
    copy33(R, R1[0])
    status, _det = joint_model(R1, u, m, um, vp, link, wm, angles, D, scratch)
    if status != OK:
        return math.inf
    chi2 = 0.0
    for q in range(idx.shape[0]):
        r = wrap(angles[idx[q]] - z[q]) / sig[q]
        chi2 += r * r
    return chi2


@kernel
def predict(u, m, um, vp, link, wm, R, idx, z, sig, work, end):
    """The chi-square at R, the Gauss-Newton model's minimum from R and its minimiser (in
    ``end``): (chi2, predicted minimum); inf where R is unreachable or unobservable."""
    angles, D, scratch, H, g, R1, Rt, Hinv = work
    copy33(R, R1[0])
    st, chi2 = information(u, m, um, vp, link, wm, R1, idx, z, sig, angles, D, scratch, H, g)
    if st != OK:
        return math.inf, math.inf
    if not invert_spd(H, Hinv):
        copy33(R, end)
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
    copy33(R0, R1[0])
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
            copy33(Rt[0], R1[0])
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
def geodesic(Ra, Rb):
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
def mahalanobis2(Ra, Rb, H):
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
def quadratic_ratio(u, m, um, vp, link, wm, R, cov, chi2, idx, z, sig, work, probe):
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
def weakest_direction(cov):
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
def profile_min(u, m, um, vp, link, wm, R, e0, e1, e2, idx, z, sig, work):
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
    copy33(R, R1[0])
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
        copy33(R1[0], Rt[0])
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
            copy33(Rt[0], R1[0])
            information(u, m, um, vp, link, wm, R1, idx, z, sig, angles, D, scratch, H, g)
            break
        done = chi2 - c < 1e-6 * (1.0 + chi2) or step < 1e-9
        chi2 = c
        if done:
            break
    copy33(R1[0], R)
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
    w0, w1, w2, lam = weakest_direction(cov)
    s = math.sqrt(lam)
    target = PROFILE_SIGMAS * PROFILE_SIGMAS
    worst = math.inf
    n_steps = int(PROFILE_SIGMAS / PROFILE_STEP + 0.5)
    for side in (-1.0, 1.0):
        copy33(R, probe)
        e0, e1, e2 = side * w0, side * w1, side * w2
        c = chi2
        ok = True
        for _k in range(n_steps):
            rotate_by(PROFILE_STEP * s * e0, PROFILE_STEP * s * e1, PROFILE_STEP * s * e2,
                      probe, probe)
            c = profile_min(u, m, um, vp, link, wm, probe, e0, e1, e2, idx, z, sig, work)
            if not math.isfinite(c):
                ok = False
                break
            # follow the valley: the weakest direction of the information there
            Hw = work[3]
            Hinv = work[7]
            if invert_spd(Hw, Hinv):
                f0, f1, f2, _l = weakest_direction(Hinv)
                if f0 * e0 + f1 * e1 + f2 * e2 < 0.0:
                    f0, f1, f2 = -f0, -f1, -f2
                e0, e1, e2 = f0, f1, f2
        if ok:
            worst = min(worst, (c - chi2) / target)
    return worst
