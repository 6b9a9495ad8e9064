"""Forward kinematics from the three actuated angles: every assembly mode.

The method of the paper's section 2 (Bai et al.): with the closure equations of legs B and C
written as ``L_k(x) cos y + M_k(x) sin y + N_k(x) = 0`` (``x = theta2A``, ``y = theta3A``, see
:mod:`spmkin.closure`), eliminating ``y`` gives the eliminant (paper eq. 4)

    (M1 N2 - M2 N1)^2 + (L1 N2 - L2 N1)^2 - (L1 M2 - L2 M1)^2 = 0,

a polynomial of degree 8 in ``tau = tan(x / 2)``. Its real roots give ``x``; ``y`` follows from
the 2x2 linear system (paper eq. 3) or, where that system is singular at a root, from the circle
intersections of each equation (two modes per root: the Agile Eye's case). Every candidate is
polished by Newton's method on the two original trigonometric closure equations, checked on
the three closure equations from first principles, and duplicates are merged.

Real roots are isolated by a derivative cascade (the roots of p' split the interval into
pieces where p is monotone) on ``|tau| <= 1`` and on the reversed polynomial in ``1 / tau``.
Degenerate structures handled: a root at ``x = pi`` (the leading coefficient vanishes; it is an
ordinary root ``1 / tau = 0`` of the reverse), double roots (a critical point where p vanishes
to rounding is kept as a candidate and decided by the polish), and a singular 2x2 system at a
root (both circle intersections are tried).

Near a parallel singularity. There the 2x2 closure Jacobian ``J`` (in x, y) is nearly singular
(``det J = 0`` exactly where ``det(A) = 0``), two modes approach each other and the eliminant
has a close pair of roots. Three rules keep the verdicts trustworthy:

- the polish is a guarded Newton iteration: ``J^-1 f`` where ``J`` is well conditioned, the
  Gauss-Newton step along the dominant singular direction where it is rank one, halved until
  the residual decreases; it cannot divide by zero nor jump to the neighbouring root;
- two polished roots are one mode only when their rotations differ by less than the
  resolution ``MERGE_FACTOR * eps / sigma`` of the worse conditioned one (``sigma`` the
  smallest singular value of ``J``): a root resolved to rounding is never merged with a
  distinct neighbour a micro-radian away;
- each mode gets ``condition = sigma`` and ``singular_distance = |det J| / |grad det J|``, the
  first-order distance to the singularity among the poses sharing ``theta1A``; below
  NEAR_SINGULAR_DISTANCE (2e-6 rad) or NEAR_SINGULAR_CONDITION it is flagged NEAR_SINGULAR,
  and so is the sample. A polish that stalls short of closure (a root pair on the verge of
  turning complex in rounding) flags the sample too, unless both roots of the pair were
  found from their own brackets.

Seeded campaigns (``tests/test_forward_singular.py``) check the contract: the true pose is
returned within 1e-8 rad, or the sample or its nearest mode is flagged.

Examples
--------
The true pose is one of the eight assembly modes of its actuated angles:

>>> import numpy as np, spmkin
>>> d = spmkin.Design.preset("as_built_haptic")
>>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
>>> fk = forward_kinematics(d, spmkin.inverse_kinematics(d, R).theta1)
>>> int(fk.n_modes), bool(fk.ok), bool(fk.nearest(R).distance < 1e-12)
(8, True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np
from numba import njit, prange

from ._vec3 import unpack, wrap
from .closure import (
    closure_residual,
    equations_at_x,
    io_coefficients,
    io_residual,
    rotation_from_leading,
    store_rotation,
)
from .design import Design
from .errors import InputError, reasons_where
from .inverse import outside_limits
from .rotations import _geodesic, as_positive, as_real_array, as_rotation, require_finite
from .sensors import ACTUATED, joints_from_readings
from .status import DEGENERATE, NEAR_SINGULAR, OK, UNREACHABLE, Status, reason_of

MAX_MODES = 8

#: A mode is accepted when its largest closure residual is at most this.
CLOSURE_TOLERANCE = 1e-12
#: Two polished roots are one mode when ``|R1 - R2|_F`` is below the resolution of the worse
#: conditioned one, ``MERGE_FACTOR * eps / sigma`` clipped to [MERGE_FLOOR, MERGE_CAP], with
#: ``sigma`` the smallest singular value of the normalised 2x2 closure Jacobian at the root.
MERGE_FACTOR = 100.0
MERGE_FLOOR = 1e-11
MERGE_CAP = 1e-5
#: A mode is flagged near-singular when its estimated distance to the parallel singularity
#: (rad, in (theta2A, theta3A)) is below NEAR_SINGULAR_DISTANCE, or its ``sigma`` is below
#: NEAR_SINGULAR_CONDITION (rounding in the closure equations, up to ~1e-14, then moves the
#: root by more than 1e-8 rad).
NEAR_SINGULAR_DISTANCE = 2e-6
NEAR_SINGULAR_CONDITION = 1e-6
#: A rejected candidate whose closure residual is below this flags the sample near-singular:
#: a pair of modes is on the verge of turning complex and one may be lost.
NEAR_MISS_RESIDUAL = 1e-9
#: ... unless two modes were found within this (Frobenius) of the stalled point.
PAIR_RADIUS = 1e-3
#: Below this 2x2 condition at a root, the circle intersections are tried as well.
CIRCLE_CONDITION = 1e-2


# ----------------------------------------------------------------- polynomial tools
@njit(cache=True, inline="always")
def _quad(E, k, j, out):
    """(1 + tau^2) * (a + b cos x + d sin x), ascending in tau, for column j of equation k."""
    a = E[k, 0, j]
    b = E[k, 1, j]
    d = E[k, 2, j]
    out[0] = a + b
    out[1] = 2.0 * d
    out[2] = a - b


@njit(cache=True)
def _quartic_minor(p1, q2, p2, q1, out):
    """out = p1 * q2 - p2 * q1 for quadratics (ascending coefficients)."""
    for i in range(5):
        out[i] = 0.0
    for i in range(3):
        for j in range(3):
            out[i + j] += p1[i] * q2[j] - p2[i] * q1[j]


@njit(cache=True)
def eliminant_from_io(E, coeffs):
    """Fill coeffs (9,) ascending in tau = tan(theta2A / 2) with the eliminant of E.

    Examples
    --------
    The kernel behind :func:`eliminant`, on the closure coefficients of leading leg A:

    >>> import numpy as np, spmkin
    >>> from spmkin.closure import io_coefficients
    >>> d = spmkin.Design.preset("haptic")
    >>> p = d.kernel_params
    >>> t1 = np.radians([59.523035, 55.046119, 86.86855])
    >>> frame, E, coeffs = np.empty((3, 3)), np.empty((2, 3, 3)), np.empty(9)
    >>> io_coefficients(p.u, p.m, p.um, p.link, p.platform_pairs, 0, tuple(t1), frame, E)
    >>> eliminant_from_io(E, coeffs)
    >>> bool(np.allclose(coeffs, eliminant(d, t1)))
    True
    """
    L1 = np.empty(3)
    M1 = np.empty(3)
    N1 = np.empty(3)
    L2 = np.empty(3)
    M2 = np.empty(3)
    N2 = np.empty(3)
    _quad(E, 0, 1, L1)
    _quad(E, 0, 2, M1)
    _quad(E, 0, 0, N1)
    _quad(E, 1, 1, L2)
    _quad(E, 1, 2, M2)
    _quad(E, 1, 0, N2)
    X = np.empty(5)
    Y = np.empty(5)
    D = np.empty(5)
    _quartic_minor(M1, N2, M2, N1, X)
    _quartic_minor(L1, N2, L2, N1, Y)
    _quartic_minor(L1, M2, L2, M1, D)
    for i in range(9):
        coeffs[i] = 0.0
    for i in range(5):
        for j in range(5):
            coeffs[i + j] += X[i] * X[j] + Y[i] * Y[j] - D[i] * D[j]


@njit(cache=True, inline="always")
def _horner(c, deg, x):
    """Value, derivative and absolute-value bound of sum_i c[i] x^i."""
    p = c[deg]
    dp = 0.0
    bound = abs(c[deg])
    ax = abs(x)
    for k in range(deg - 1, -1, -1):
        dp = dp * x + p
        p = p * x + c[k]
        bound = bound * ax + abs(c[k])
    return p, dp, bound


@njit(cache=True)
def _bracketed_root(c, deg, a, b, fa):
    """The root of a polynomial monotone on [a, b] with a sign change (Newton + bisection)."""
    x = 0.5 * (a + b)
    for _ in range(100):
        f, df, bound = _horner(c, deg, x)
        if abs(f) <= 4e-16 * bound:  # at the rounding level of p: as good as it gets
            return x
        if (f > 0.0) == (fa > 0.0):
            a = x
            fa = f
        else:
            b = x
        step = f / df if df != 0.0 else math.inf
        xn = x - step
        if not (a < xn < b):
            xn = 0.5 * (a + b)
        if abs(xn - x) <= 4e-16 * (1.0 + abs(x)) or b - a <= 4e-16 * (1.0 + abs(x)):
            return xn
        x = xn
    return x


@njit(cache=True)
def _real_roots_in(c, lo, hi, derivs, crit, nxt, out, n_out, reverse):
    """Append to out the x = 2 atan(tau) of the real roots tau in [lo, hi] of sum c[i] tau^i
    (tau = 1 / s for the reversed polynomial when reverse); returns the new count.

    Derivative cascade: the roots of p^(k) split [lo, hi] into intervals where p^(k-1) is
    monotone, so each sign change brackets exactly one root. A double root, where p does not
    change sign, is a critical point (a root of p') at which p vanishes to rounding.
    """
    for i in range(9):
        derivs[0, i] = c[i]
    for k in range(1, 9):
        for i in range(9 - k):
            derivs[k, i] = derivs[k - 1, i + 1] * (i + 1)
    n_crit = 0
    for k in range(7, -1, -1):
        deg = 8 - k
        n_new = 0
        a = lo
        fa, _d, _b = _horner(derivs[k], deg, a)
        for i in range(n_crit + 1):
            b = crit[i] if i < n_crit else hi
            fb, _d, _b = _horner(derivs[k], deg, b)
            if fa == 0.0:
                nxt[n_new] = a
                n_new += 1
            elif fb != 0.0 and (fa > 0.0) != (fb > 0.0):
                nxt[n_new] = _bracketed_root(derivs[k], deg, a, b, fa)
                n_new += 1
            a = b
            fa = fb
        if k == 0:
            for i in range(n_new):
                out[n_out] = _angle_from(nxt[i], reverse)
                n_out += 1
            # tangencies: critical points where p vanishes (double roots)
            for i in range(n_crit):
                f, _d, bound = _horner(derivs[0], 8, crit[i])
                if abs(f) <= 1e-8 * bound:
                    out[n_out] = _angle_from(crit[i], reverse)
                    n_out += 1
        else:
            for i in range(n_new):
                crit[i] = nxt[i]
            n_crit = n_new
    return n_out


@njit(cache=True, inline="always")
def _angle_from(t, reverse):
    if reverse:
        return wrap(2.0 * math.atan2(1.0, t))
    return 2.0 * math.atan(t)


@njit(cache=True)
def _eliminant_roots(c, out):
    """x = theta2A of every real root of the eliminant c (ascending in tan(x/2)); returns the
    count (duplicates possible near tau = +-1). Roots with |tau| <= 1 come from the polynomial,
    the others from its reverse in 1/tau, so a root at x = pi is an ordinary root there."""
    derivs = np.empty((9, 9))
    crit = np.empty(9)
    nxt = np.empty(9)
    rev = np.empty(9)
    for i in range(9):
        rev[i] = c[8 - i]
    n = _real_roots_in(c, -1.001, 1.001, derivs, crit, nxt, out, 0, False)
    return _real_roots_in(rev, -1.001, 1.001, derivs, crit, nxt, out, n, True)


@njit(cache=True, inline="always")
def _normalised_closure(E, x, y, s1, s2):
    """The two closure equations divided by their scales, and their derivatives in x, y."""
    cx = math.cos(x)
    sx = math.sin(x)
    cy = math.cos(y)
    sy = math.sin(y)
    f1, a, b = io_residual(E, 0, cx, sx, cy, sy)
    f2, c, d = io_residual(E, 1, cx, sx, cy, sy)
    return f1 / s1, a / s1, b / s1, f2 / s2, c / s2, d / s2


@njit(cache=True, inline="always")
def _smallest_singular_value(a, b, c, d):
    """sigma_min of [[a, b], [c, d]] (closed form; 0 for a zero or non-finite matrix)."""
    fro2 = a * a + b * b + c * c + d * d
    if not fro2 > 0.0 or not math.isfinite(fro2):
        return 0.0
    det = abs(a * d - b * c)
    smax = math.sqrt(0.5 * (fro2 + math.sqrt(max(fro2 * fro2 - 4.0 * det * det, 0.0))))
    return det / smax


@njit(cache=True, error_model="numpy")
def _polish(E, x, y, s1, s2):
    """Newton's method on the two closure equations (scaled by s1, s2) from (x, y).

    The step is ``J^-1 f`` where the 2x2 Jacobian ``J`` is well conditioned and the
    minimum-norm Gauss-Newton step along its dominant singular direction where it is
    (numerically) rank one; it is capped at 0.5 rad and halved (up to 6 times) until the
    residual norm decreases, so the iteration never jumps across to a neighbouring root and
    never divides by zero (a zero Jacobian or a NaN ends it; the caller's closure check then
    rejects the candidate). Returns x, y (wrapped) and ``sigma``, the smallest singular value of
    the normalised closure Jacobian at the result (0 at a parallel singularity).
    """
    f1, a, b, f2, c, d = _normalised_closure(E, x, y, s1, s2)
    r2 = f1 * f1 + f2 * f2
    for _ in range(60):
        if abs(f1) < 2e-16 and abs(f2) < 2e-16:  # closure at the rounding level
            break
        det = a * d - b * c
        fro2 = a * a + b * b + c * c + d * d
        if not fro2 > 0.0 or not math.isfinite(fro2):
            break
        if abs(det) > 1e-10 * fro2:
            dx = (d * f1 - b * f2) / det
            dy = (a * f2 - c * f1) / det
        else:  # rank one: step along the dominant right singular vector of J
            g11 = a * a + c * c
            g12 = a * b + c * d
            g22 = b * b + d * d
            lam = 0.5 * (g11 + g22 + math.sqrt((g11 - g22) ** 2 + 4.0 * g12 * g12))
            v0, v1 = g12, lam - g11
            w0, w1 = lam - g22, g12
            if v0 * v0 + v1 * v1 < w0 * w0 + w1 * w1:
                v0, v1 = w0, w1
            nv = math.sqrt(v0 * v0 + v1 * v1)
            if not nv > 0.0:
                v0, v1, nv = 1.0, 0.0, 1.0
            v0 /= nv
            v1 /= nv
            k = (v0 * (a * f1 + c * f2) + v1 * (b * f1 + d * f2)) / lam
            dx = k * v0
            dy = k * v1
        size = math.sqrt(dx * dx + dy * dy)
        if not math.isfinite(size):
            break
        if size < 1e-13:  # quadratic convergence: this last step is at the rounding level
            x -= dx
            y -= dy
            break
        if size > 0.5:  # keep the step within the Newton basin
            dx *= 0.5 / size
            dy *= 0.5 / size
        t = 1.0
        accepted = False
        for _h in range(7):
            xn = x - t * dx
            yn = y - t * dy
            g1, na, nb, g2, nc, nd = _normalised_closure(E, xn, yn, s1, s2)
            rn2 = g1 * g1 + g2 * g2
            if rn2 < r2:
                accepted = True
                break
            t *= 0.5
        if not accepted:
            break
        x, y = xn, yn
        f1, a, b, f2, c, d = g1, na, nb, g2, nc, nd
        r2 = rn2
    return wrap(x), wrap(y), _smallest_singular_value(a, b, c, d)


@njit(cache=True, error_model="numpy")
def _add_candidate(E, frame, u, m, um, vp, link, frames, theta1, x, y, tol, s1, s2, xs, ys,
                   res, sig, Rs, count, flags, stalls):
    """Polish (x, y); if it closes and is a new root, store it; returns the new count.

    Two polished candidates are one root when their rotations differ by less than the
    resolution of the less well-conditioned one, ``MERGE_FACTOR * eps / sigma`` (at least
    ``MERGE_FLOOR``): well-conditioned roots are resolved to rounding, so distinct modes that
    are close (near a parallel singularity) stay distinct. A candidate that nearly closes but
    is rejected (the polish stalled between a pair of roots on the verge of turning complex)
    is kept in ``stalls`` (``flags[0]`` counts them); ``flags[1]`` is set when more than
    ``MAX_MODES`` distinct roots were found.
    """
    x, y, sigma = _polish(E, x, y, s1, s2)
    r = rotation_from_leading(frame, link, frames, 0, math.cos(x), math.sin(x),
                              math.cos(y), math.sin(y))
    resid = closure_residual(r, u, m, um, vp, link, theta1)
    if not resid <= tol:
        if resid <= NEAR_MISS_RESIDUAL:
            if flags[0] < stalls.shape[0]:
                store_rotation(r, stalls, flags[0])
                flags[0] += 1
            else:
                flags[1] = 1
        return count
    radius = _resolution(sigma)
    for i in range(count):
        d2 = 0.0
        for k in range(9):
            e = r[k] - Rs[i, k // 3, k % 3]
            d2 += e * e
        if math.sqrt(d2) < max(radius, _resolution(sig[i])):
            if resid < res[i]:
                xs[i], ys[i], res[i], sig[i] = x, y, resid, sigma
                store_rotation(r, Rs, i)
            return count
    if count >= Rs.shape[0]:
        flags[1] = 1
        return count
    xs[count] = x
    ys[count] = y
    res[count] = resid
    sig[count] = sigma
    store_rotation(r, Rs, count)
    return count + 1


@njit(cache=True, inline="always")
def _resolution(sigma):
    """How far apart (Frobenius norm of R1 - R2) two polishes of one root can land."""
    if not sigma > 0.0:
        return MERGE_CAP
    return min(MERGE_CAP, max(MERGE_FLOOR, MERGE_FACTOR * 2.2e-16 / sigma))


@njit(cache=True, error_model="numpy")
def _singular_distance(E, x, y):
    """First-order distance (rad, in (theta2A, theta3A)) from (x, y) to the parallel
    singularity: ``|det J| / |grad det J|`` with ``J`` the 2x2 closure Jacobian (its determinant
    vanishes exactly where det(A) does). inf where det J is locally constant and non-zero."""
    cx = math.cos(x)
    sx = math.sin(x)
    cy = math.cos(y)
    sy = math.sin(y)
    bx = (1.0, cx, sx)
    dbx = (0.0, -sx, cx)
    ddbx = (0.0, -cx, -sx)
    by = (1.0, cy, sy)
    dby = (0.0, -sy, cy)
    ddby = (0.0, -cy, -sy)
    # f_x, f_y, f_xx, f_xy, f_yy of equation 0 (p*) and equation 1 (q*)
    p0 = p1 = p2 = p3 = p4 = 0.0
    q0 = q1 = q2 = q3 = q4 = 0.0
    for i in range(3):
        for j in range(3):
            m0 = dbx[i] * by[j]
            m1 = bx[i] * dby[j]
            m2 = ddbx[i] * by[j]
            m3 = dbx[i] * dby[j]
            m4 = bx[i] * ddby[j]
            e = E[0, i, j]
            p0 += e * m0
            p1 += e * m1
            p2 += e * m2
            p3 += e * m3
            p4 += e * m4
            e = E[1, i, j]
            q0 += e * m0
            q1 += e * m1
            q2 += e * m2
            q3 += e * m3
            q4 += e * m4
    det = p0 * q1 - p1 * q0
    gx = p2 * q1 + p0 * q3 - p3 * q0 - p1 * q2
    gy = p3 * q1 + p0 * q4 - p4 * q0 - p1 * q3
    g = math.sqrt(gx * gx + gy * gy)
    if not g > 0.0:
        return math.inf if abs(det) > 0.0 else 0.0
    return abs(det) / g


@njit(cache=True)
def _circle_angles(a, b, r):
    """The (up to two) angles z with a cos z + b sin z + r = 0; NaN when none or degenerate."""
    rho = math.sqrt(a * a + b * b)
    if rho < 1e-14:
        return math.nan, math.nan
    q = -r / rho
    if abs(q) > 1.0 + 1e-6:
        return math.nan, math.nan
    q = min(1.0, max(-1.0, q))
    base = math.atan2(b, a)
    d = math.acos(q)
    return base + d, base - d


@njit(cache=True, error_model="numpy")
def _fk_sample(u, m, um, vp, link, pairs, frames, theta1, n, tol, work, R, valid, F, ms):
    """All assembly modes of sample n, written to R[n], valid[n], ...; returns the sample's
    status (spmkin.status codes) and fills ms[n] with each mode's status."""
    frame, E, coeffs, xc, xs, ys, res, sig, Rs, flags, stalls = work
    flags[0] = 0
    flags[1] = 0
    th = (theta1[n, 0], theta1[n, 1], theta1[n, 2])
    io_coefficients(u, m, um, link, pairs, 0, th, frame, E)
    eliminant_from_io(E, coeffs)
    scale = 0.0
    finite = True
    for i in range(9):
        scale = max(scale, abs(coeffs[i]))
        finite = finite and math.isfinite(coeffs[i])
    count = 0
    status = UNREACHABLE
    if not finite:
        status = DEGENERATE
    elif scale > 0.0:
        n_cand = _eliminant_roots(coeffs, xc)
        # the closure equations are w_K . v_K - cos(alpha2): absolute, O(1) units
        scale1 = 1.0
        scale2 = 1.0
        e1 = 0.0
        e2 = 0.0
        for i in range(3):
            for j in range(3):
                e1 += E[0, i, j] * E[0, i, j]
                e2 += E[1, i, j] * E[1, i, j]
        e1 = math.sqrt(e1) + 1e-300
        e2 = math.sqrt(e2) + 1e-300
        for ic in range(n_cand):
            x = xc[ic]
            cx = math.cos(x)
            sx = math.sin(x)
            # L_k cos y + M_k sin y + N_k = 0
            L1, M1, N1, L2, M2, N2 = equations_at_x(E, cx, sx)
            D = L1 * M2 - L2 * M1
            norm = math.sqrt((L1 * L1 + M1 * M1) * (L2 * L2 + M2 * M2))
            cond = abs(D) / norm if norm > 0.0 else 0.0
            if cond > 0.0:  # paper eq. (3)
                cy = (M1 * N2 - M2 * N1) / D
                sy = -(L1 * N2 - L2 * N1) / D
                count = _add_candidate(E, frame, u, m, um, vp, link, frames, th, x,
                                       math.atan2(sy, cy), tol, scale1, scale2, xs, ys, res,
                                       sig, Rs, count, flags, stalls)
            # a row far below its equation's scale has no reliable direction: treat as singular
            weak = min(math.sqrt(L1 * L1 + M1 * M1) / e1, math.sqrt(L2 * L2 + M2 * M2) / e2)
            if cond < CIRCLE_CONDITION or weak < CIRCLE_CONDITION:
                for (a, b, r) in ((L1, M1, N1), (L2, M2, N2)):
                    y1, y2 = _circle_angles(a, b, r)
                    if not math.isnan(y1):
                        count = _add_candidate(E, frame, u, m, um, vp, link, frames, th, x,
                                               y1, tol, scale1, scale2, xs, ys, res, sig, Rs,
                                               count, flags, stalls)
                        count = _add_candidate(E, frame, u, m, um, vp, link, frames, th, x,
                                               y2, tol, scale1, scale2, xs, ys, res, sig, Rs,
                                               count, flags, stalls)
        status = OK if count > 0 else UNREACHABLE
        if flags[1]:
            status = NEAR_SINGULAR
        # a stalled polish between two roots is harmless when both were found (from their own
        # brackets); otherwise a pair of modes may be lost to rounding: near-singular
        for i in range(flags[0]):
            near = 0
            for k in range(count):
                d2 = 0.0
                for j in range(9):
                    e = stalls[i, j // 3, j % 3] - Rs[k, j // 3, j % 3]
                    d2 += e * e
                if d2 < PAIR_RADIUS * PAIR_RADIUS:
                    near += 1
            if near < 2:
                status = NEAR_SINGULAR
    else:
        status = DEGENERATE  # the eliminant vanishes identically
    # sort the modes by theta2A, then write them out
    order = np.argsort(xs[:count])
    for i in range(MAX_MODES):
        if i < count:
            k = order[i]
            R[n, i] = Rs[k]
            valid[n, i] = True
            F[0, n, i] = xs[k]
            F[1, n, i] = ys[k]
            F[2, n, i] = res[k]
            F[3, n, i] = sig[k]
            dist = _singular_distance(E, xs[k], ys[k])
            F[4, n, i] = dist
            if sig[k] < NEAR_SINGULAR_CONDITION or dist < NEAR_SINGULAR_DISTANCE:
                ms[n, i] = NEAR_SINGULAR
                status = NEAR_SINGULAR
            else:
                ms[n, i] = OK
        else:
            R[n, i] = math.nan
            valid[n, i] = False
            F[0, n, i] = math.nan
            F[1, n, i] = math.nan
            F[2, n, i] = math.nan
            F[3, n, i] = math.nan
            F[4, n, i] = math.nan
            ms[n, i] = UNREACHABLE
    return status


@njit(cache=True)
def fk_workspace():
    """The scratch arrays of :func:`_fk_sample` (one set per thread).

    Examples
    --------
    >>> work = fk_workspace()
    >>> len(work), work[0].shape, work[8].shape
    (11, (3, 3), (8, 3, 3))
    """
    return (np.empty((3, 3)), np.empty((2, 3, 3)), np.empty(9), np.empty(40),
            np.empty(MAX_MODES), np.empty(MAX_MODES), np.empty(MAX_MODES),
            np.empty(MAX_MODES), np.empty((MAX_MODES, 3, 3)), np.zeros(2, np.int64),
            np.empty((MAX_MODES, 3, 3)))


@njit(cache=True)
def _fk_chunk(P, theta1, tol, start, stop, R, valid, F, ms, status):
    u, m, um, vp, link, _wm, pairs, frames = unpack(P)
    work = fk_workspace()
    for n in range(start, stop):
        status[n] = _fk_sample(u, m, um, vp, link, pairs, frames, theta1, n, tol, work, R,
                               valid, F, ms)


@njit(cache=True)
def _fk_serial(P, theta1, tol, R, valid, F, ms, status):
    _fk_chunk(P, theta1, tol, 0, theta1.shape[0], R, valid, F, ms, status)


@njit(cache=True, parallel=True)
def _fk_parallel(P, theta1, tol, R, valid, F, ms, status):
    n_total = theta1.shape[0]
    chunk = 256
    for c in prange((n_total + chunk - 1) // chunk):
        _fk_chunk(P, theta1, tol, c * chunk, min(n_total, (c + 1) * chunk), R, valid, F, ms,
                  status)


PARALLEL_THRESHOLD = 512


# ----------------------------------------------------------------- public API
def as_actuated(theta1, name: str = "theta1") -> np.ndarray:
    """Check actuated angles: real numbers of shape (..., 3), finite; returns a float array.

    Raises
    ------
    InputError
        Naming ``name`` and, in a batch, the first offending index.

    Examples
    --------
    >>> as_actuated([0.1, 0.2, 0.3]).shape
    (3,)
    """
    t1 = as_real_array(theta1, name)
    if t1.ndim < 1 or t1.shape[-1] != 3:
        raise InputError(f"Expected {name} of shape (..., 3) (legs A, B, C), got shape "
                         f"{t1.shape}")
    require_finite(t1, name)
    return t1


def _check_design(design) -> None:
    if not isinstance(design, Design):
        raise InputError(f"Expected design to be a spmkin.Design, got {type(design).__name__}")


@dataclass(slots=True)
class NearestMode:
    """The assembly mode nearest a reference orientation, per sample.

    Parameters
    ----------
    R, index, distance, status : ndarray
        The attributes below, as built by :meth:`FKSolution.nearest` (one entry per sample).

    Attributes
    ----------
    R : ndarray, shape (..., 3, 3)
        The nearest mode, NaN where no mode exists.
    index : ndarray of int, shape (...)
        Its index in the :class:`FKSolution`, -1 where no mode exists.
    distance : ndarray, shape (...)
        Its geodesic angle to the reference (rad), inf where none.
    status : ndarray of int8, shape (...)
        The :class:`spmkin.status.Status` of that mode: ``OK``, ``NEAR_SINGULAR`` (the mode is
        within rounding of a parallel singularity: it may be its neighbour), or the sample's
        status where no mode exists (``UNREACHABLE``, ``DEGENERATE``).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    >>> fk = spmkin.forward_kinematics(d, spmkin.inverse_kinematics(d, R).theta1)
    >>> near = fk.nearest(R)
    >>> int(near.index), bool(near.distance < 1e-12), near.R.shape, int(near.status)
    (1, True, (3, 3), 0)
    """

    R: np.ndarray
    index: np.ndarray
    distance: np.ndarray
    status: np.ndarray

    @property
    def found(self) -> np.ndarray:
        """(...) bool: a mode exists.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> fk = spmkin.forward_kinematics(d, np.array([[0.0, 0.0, 0.0], [1.5, -1.5, 0.0]]))
        >>> near = fk.nearest(np.eye(3))
        >>> near.found.tolist(), near.index.tolist()[0]  # no mode at all for (0, 0, 0)
        ([False, True], -1)
        """
        return self.index >= 0

    @property
    def ok(self) -> np.ndarray:
        """(...) bool: a mode exists and is trustworthy (``status == OK``).

        Examples
        --------
        At the haptic design's central singularity (phi = 50 deg) the nearest mode is found but it
        may be its merged neighbour:

        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = d.central_rotation(np.radians(50.0))
        >>> near = spmkin.forward_kinematics(d, spmkin.inverse_kinematics(d, R).theta1).nearest(R)
        >>> bool(near.found), bool(near.ok), spmkin.Status(int(near.status)).label
        (True, False, 'near-singular')
        """
        return self.status == Status.OK

    @property
    def reason(self):
        """A sentence per sample that is not ok ("" where ok).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> fk = spmkin.forward_kinematics(d, np.zeros(3))
        >>> fk.nearest(np.eye(3)).reason
        'unreachable: the pose is outside the workspace of the working mode'
        """
        return reasons_where(self.status != Status.OK,
                             lambda idx: reason_of(self.status[idx]))


@dataclass(slots=True)
class FKSolution:
    """Result of :func:`forward_kinematics`: up to 8 assembly modes per sample.

    Attributes
    ----------
    R : ndarray, shape (..., 8, 3, 3)
        The platform rotation of each mode, NaN where the mode is not real.
    valid : ndarray of bool, shape (..., 8)
        The real modes, first; modes are sorted by ``theta2A``.
    theta2A, theta3A : ndarray, shape (..., 8)
        The passive angles of leg A of each mode (rad), NaN where not valid.
    residual : ndarray, shape (..., 8)
        The largest loop-closure error of each mode.
    condition : ndarray, shape (..., 8)
        The smallest singular value of the normalised 2x2 closure Jacobian of each mode, in
        (theta2A, theta3A): it vanishes at a parallel singularity, and the mode is resolved
        to about ``eps / condition`` rad. NaN where not valid.
    singular_distance : ndarray, shape (..., 8)
        First-order estimate of each mode's distance to the parallel singularity among the
        poses that share ``theta1A`` (rad, in (theta2A, theta3A)), ``|det J| / |grad det J|``:
        what decides whether two modes can be told apart. It is not smaller, up to the factor
        of the metric, than the geodesic distance to ``det(A) = 0``. NaN where not valid.
    mode_status : ndarray of int8, shape (..., 8)
        ``OK`` or ``NEAR_SINGULAR`` (``singular_distance`` below ``NEAR_SINGULAR_DISTANCE``
        or ``condition`` below ``NEAR_SINGULAR_CONDITION``: its neighbouring mode may have
        merged into it or been lost) for a valid mode, ``UNREACHABLE`` elsewhere.
    status : ndarray of int8, shape (...)
        Per sample: ``OK`` (every real mode found and resolved), ``NEAR_SINGULAR`` (a mode is
        near-singular, or a pair of modes is on the verge of turning complex and one may be
        missing), ``UNREACHABLE`` (no real mode: the actuated angles cannot be reached
        together) or ``DEGENERATE`` (the eliminant vanishes identically).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> fk = spmkin.forward_kinematics(d, np.radians([59.523035, 55.046119, 86.86855]))
    >>> fk.R.shape, fk.valid.tolist().count(True), fk.status.tolist()
    ((8, 3, 3), 8, 0)
    >>> np.round(np.degrees(fk.theta2A), 4).tolist()  # sorted by theta2A
    [-110.5063, -77.7836, -28.3214, 20.7982, 53.5263, 118.8369, 172.1148, 179.493]
    >>> bool(np.all(fk.residual < 1e-12)), bool(np.all(fk.condition > 0))
    (True, True)
    """

    R: np.ndarray
    valid: np.ndarray
    theta2A: np.ndarray
    theta3A: np.ndarray
    residual: np.ndarray
    condition: np.ndarray | None = None
    singular_distance: np.ndarray | None = None
    mode_status: np.ndarray | None = None
    status: np.ndarray | None = None

    @property
    def n_modes(self) -> np.ndarray:
        """(...) int: the number of real assembly modes.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> fk = spmkin.forward_kinematics(d, np.array([[1.5, -1.5, 0.0], [2.0, -2.0, 2.0]]))
        >>> fk.n_modes.tolist()
        [8, 2]
        """
        return self.valid.sum(axis=-1)

    @property
    def feasible(self) -> np.ndarray | np.bool_:
        """(...) bool: at least one real mode (the actuated angles can be reached together).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> fk = spmkin.forward_kinematics(d, np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 3.0]]))
        >>> fk.feasible.tolist()
        [False, True]
        """
        return self.valid.any(axis=-1)

    @property
    def ok(self) -> np.ndarray:
        """(...) bool: ``status == OK``: real modes exist and none is near-singular.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> t1 = spmkin.inverse_kinematics(d, d.central_rotation(np.radians([40.0, 50.0]))).theta1
        >>> fk = spmkin.forward_kinematics(d, t1)
        >>> fk.ok.tolist(), fk.mode_status[1].tolist().count(spmkin.Status.NEAR_SINGULAR)
        ([True, False], 2)
        """
        # status (like mode_status) is always set by forward_kinematics
        return cast(np.ndarray, self.status) == Status.OK

    @property
    def reason(self):
        """A sentence per sample that is not ok ("" where ok); a str for a single sample.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> spmkin.forward_kinematics(d, np.zeros(3)).reason
        'unreachable: no real assembly mode (the actuated angles cannot be reached together)'
        >>> t1 = spmkin.inverse_kinematics(d, d.central_rotation(np.radians(50.0))).theta1
        >>> spmkin.forward_kinematics(d, t1).reason.split(" (")[1].split(" rad")[0]
        '2 of 8 modes within 2e-06'
        """

        def describe(idx):
            code = int(self.status[idx])
            if code == Status.NEAR_SINGULAR:
                near = int(np.sum(self.mode_status[idx] == Status.NEAR_SINGULAR))
                if near == 0:
                    return (f"{reason_of(code)} (a pair of modes about to merge: one of them "
                            "may be missing)")
                return (f"{reason_of(code)} ({near} of {int(self.n_modes[idx])} modes within "
                        f"{NEAR_SINGULAR_DISTANCE:g} rad of a parallel singularity, or resolved "
                        "to worse than 1e-8 rad)")
            if code == Status.UNREACHABLE:
                return ("unreachable: no real assembly mode (the actuated angles cannot be "
                        "reached together)")
            if code == Status.DEGENERATE:
                return f"{reason_of(code)} (the eliminant vanishes identically)"
            return reason_of(code)

        return reasons_where(self.status != Status.OK, describe)

    def nearest(self, R_ref) -> NearestMode:
        """Per sample, the mode closest (geodesic angle) to ``R_ref`` (..., 3, 3).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> near = spmkin.forward_kinematics(d, spmkin.inverse_kinematics(d, R).theta1).nearest(R)
        >>> bool(near.ok), bool(near.distance < 1e-12)
        (True, True)
        """
        R_ref = as_rotation(R_ref, name="R_ref")
        try:
            np.broadcast_shapes(R_ref.shape[:-2], self.valid.shape[:-1])
        except ValueError:
            raise InputError(f"Expected R_ref of shape {self.valid.shape[:-1] + (3, 3)} (or "
                             f"broadcastable), got {R_ref.shape}") from None
        dist = _geodesic(self.R, R_ref[..., None, :, :])
        dist = np.where(self.valid, dist, np.inf)
        index = np.argmin(dist, axis=-1)
        best = np.take_along_axis(dist, index[..., None], axis=-1)[..., 0]
        found = np.isfinite(best)
        R_all = np.broadcast_to(self.R, dist.shape + (3, 3))
        Rb = np.take_along_axis(R_all, index[..., None, None, None], axis=-3)[..., 0, :, :]
        # both always set by forward_kinematics
        mode_status, sample_status = cast(np.ndarray, self.mode_status), cast(np.ndarray,
                                                                             self.status)
        ms = np.take_along_axis(np.broadcast_to(mode_status, dist.shape), index[..., None],
                                axis=-1)[..., 0]
        status = np.where(found, ms, np.broadcast_to(sample_status, found.shape)).astype(np.int8)
        return NearestMode(Rb, np.where(found, index, -1), best, status)

    def working_modes(self, design: Design, theta1) -> np.ndarray:
        """(..., 8, 3) the working mode ``s_K`` of each leg in each mode (0 where invalid).

        Examples
        --------
        Assembly modes and working modes are not the same thing: two modes here share (-1, -1, -1),
        the working mode the haptic design's inverse kinematics uses.

        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> t1 = spmkin.inverse_kinematics(d, R).theta1
        >>> fk = spmkin.forward_kinematics(d, t1)
        >>> s = fk.working_modes(d, t1)
        >>> s.shape, s[1].tolist(), int(fk.nearest(R).index)
        ((8, 3), [-1.0, -1.0, -1.0], 1)
        >>> int(np.sum(np.all(s == -1, axis=-1)))
        2
        """
        t1 = np.broadcast_to(as_actuated(theta1)[..., None, :], self.valid.shape + (3,))
        R = np.where(self.valid[..., None, None], self.R, np.eye(3))
        u, w, v = _axes(design, R, t1)
        s = np.sign(np.einsum("...i,...i->...", np.cross(u, w), v))
        return np.where(self.valid[..., None], s, 0.0)


def forward_kinematics(design: Design, theta1, *, tol: float = CLOSURE_TOLERANCE) -> FKSolution:
    """All assembly modes of the platform for given actuated angles.

    Never raises for one sample: a sample with no real mode, a degenerate eliminant or modes
    within rounding of a parallel singularity gets a per-sample ``status`` (with ``reason``)
    and each mode a ``mode_status``.

    Parameters
    ----------
    design : Design
    theta1 : array_like, shape (..., 3)
        The readings of theta1A, theta1B, theta1C (rad): mapped to joint angles through the
        design's sensor model (``theta = wrap(d (z - o))``); for a design without one (the
        default) they are the actuated joint angles.
    tol : float
        Largest loop-closure residual of an accepted mode.

    Returns
    -------
    FKSolution
        ``R`` (..., 8, 3, 3), ``valid`` (..., 8), ``status`` (...), ``mode_status`` (..., 8)
        and :meth:`FKSolution.nearest`. With joint limits in the design, a real mode outside
        them has ``mode_status`` OUT_OF_LIMITS (and a sample all of whose modes are outside
        has status OUT_OF_LIMITS).

    Raises
    ------
    InputError
        ``theta1`` is not real, finite, of shape (..., 3); or ``tol`` is not a positive number.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> sol = spmkin.forward_kinematics(d, np.radians([68.1507, 68.1507, 68.1507]))
    >>> int(sol.n_modes), bool(sol.ok)
    (8, True)
    """
    _check_design(design)
    t1 = as_actuated(theta1)
    if design.has_sensor_model:
        t1 = np.stack([joints_from_readings(design, name, t1[..., k])
                       for k, name in enumerate(ACTUATED)], axis=-1)
    if not (type(tol) is float and 0.0 < tol < math.inf):
        tol = as_positive(tol, "tol")
    shape = t1.shape[:-1]
    flat = np.ascontiguousarray(t1.reshape(-1, 3))
    n = flat.shape[0]
    R = np.empty((n, MAX_MODES, 3, 3))
    valid = np.empty((n, MAX_MODES), np.bool_)
    F = np.empty((5, n, MAX_MODES))  # theta2A, theta3A, residual, condition, distance
    ms = np.empty((n, MAX_MODES), np.int8)
    status = np.empty(n, np.int8)
    run = _fk_parallel if n >= PARALLEL_THRESHOLD else _fk_serial
    run(design.kernel_params.packed, flat, tol, R, valid, F, ms, status)
    if design.limits is not None and design.limits.any:
        _mark_limits(design, flat, R, valid, ms, status)
    k = (MAX_MODES,)
    F = F.reshape((5,) + shape + k)
    return FKSolution(R.reshape(shape + k + (3, 3)), valid.reshape(shape + k), F[0], F[1],
                      F[2], F[3], F[4], ms.reshape(shape + k), status.reshape(shape))


def mode_joints(design: Design, R, theta1) -> np.ndarray:
    """(..., 9) every joint angle (sensor order) of the pose ``R`` (..., 3, 3) reached with the
    actuated angles ``theta1`` (..., 3), from the conventions' definitions.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> R = d.central_rotation(0.5)
    >>> ik = spmkin.inverse_kinematics(d, R)
    >>> bool(np.allclose(mode_joints(d, R, ik.theta1), ik.joints))
    True
    """
    u, w, v = _axes(design, R, theta1)
    vn = np.roll(v, -1, axis=-2)

    def sangle(a, b, axis):
        return np.arctan2(np.einsum("...i,...i", np.cross(a, b), axis),
                          np.einsum("...i,...i", a, b))

    wv = np.cross(w, v)
    t2 = sangle(np.cross(u, w), wv, w)
    t3 = sangle(wv, np.cross(v, vn), v)
    return np.concatenate([np.broadcast_to(theta1, t2.shape), t2, t3], axis=-1)


def _axes(design: Design, R, theta1):
    """u, w, v (..., 3, 3) of the legs at rotations R (..., 3, 3) and actuated angles theta1
    (..., 3) (joint angles), from the definitions."""
    R = np.asarray(R, dtype=float)
    w = design.intermediate_axes(theta1)
    v = np.einsum("...ij,kj->...ki", R, design.platform_axes)
    return np.broadcast_to(design.base_axes, w.shape), w, v


def _mark_limits(design: Design, theta1, R, valid, ms, status) -> None:
    """Modes outside the design's joint limits: mode_status OUT_OF_LIMITS (in place)."""
    if not valid.any():
        return
    n, k = np.nonzero(valid)
    out = outside_limits(design, mode_joints(design, R[n, k], theta1[n])) >= 0
    ms[n[out], k[out]] = Status.OUT_OF_LIMITS
    inside = valid & (ms != Status.OUT_OF_LIMITS)
    none = valid.any(axis=-1) & ~inside.any(axis=-1)
    status[none] = Status.OUT_OF_LIMITS


def eliminant(design: Design, theta1) -> np.ndarray:
    """The degree-8 eliminant (paper eq. 4) in ``tau = tan(theta2A / 2)``.

    Returns (..., 9) coefficients, ascending powers of tau; its real roots are the values of
    ``tan(theta2A / 2)`` of the assembly modes.

    Examples
    --------
    Its roots are ``tan(theta2A / 2)`` of the assembly modes:

    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> ik = spmkin.inverse_kinematics(d, spmkin.rotation_from_euler(*np.radians([150, 45, 60])))
    >>> c = eliminant(d, ik.theta1)
    >>> c.shape
    (9,)
    >>> tau = np.tan(ik.theta2[0] / 2)
    >>> bool(abs(np.polynomial.polynomial.polyval(tau, c)) < 1e-12 * np.abs(c).max())
    True
    """
    _check_design(design)
    t1 = as_actuated(theta1)
    flat = t1.reshape(-1, 3)
    out = np.empty((flat.shape[0], 9))
    _eliminant_batch(*design.kernel_params[:3], design.kernel_params.link,
                     design.kernel_params.platform_pairs, np.ascontiguousarray(flat), out)
    return out.reshape(t1.shape[:-1] + (9,))


@njit(cache=True)
def _eliminant_batch(u, m, um, link, pairs, theta1, out):
    frame = np.empty((3, 3))
    E = np.empty((2, 3, 3))
    for n in range(theta1.shape[0]):
        th = (theta1[n, 0], theta1[n, 1], theta1[n, 2])
        io_coefficients(u, m, um, link, pairs, 0, th, frame, E)
        eliminant_from_io(E, out[n])
