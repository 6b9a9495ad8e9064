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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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
from .errors import InputError
from .rotations import as_rotation, geodesic_angle

MAX_MODES = 8

#: A mode is accepted when its largest closure residual is at most this.
CLOSURE_TOLERANCE = 1e-12
#: Two polished modes closer than this in (theta2A, theta3A) (rad) are one mode.
DUPLICATE_TOLERANCE = 1e-6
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
    """Fill coeffs (9,) ascending in tau = tan(theta2A / 2) with the eliminant of E."""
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


@njit(cache=True)
def _polish(E, x, y):
    """Newton (Levenberg-damped) on the two closure equations; returns x, y."""
    for _ in range(60):
        cx = math.cos(x)
        sx = math.sin(x)
        cy = math.cos(y)
        sy = math.sin(y)
        f1, a, b = io_residual(E, 0, cx, sx, cy, sy)
        f2, c, d = io_residual(E, 1, cx, sx, cy, sy)
        if abs(f1) < 2e-16 and abs(f2) < 2e-16:  # closure at the rounding level
            break
        # (J^T J + lam I) delta = J^T f
        j11 = a * a + c * c
        j12 = a * b + c * d
        j22 = b * b + d * d
        g1 = a * f1 + c * f2
        g2 = b * f1 + d * f2
        lam = 1e-16 * (j11 + j22) + 1e-300
        j11 += lam
        j22 += lam
        det = j11 * j22 - j12 * j12
        dx = (j22 * g1 - j12 * g2) / det
        dy = (j11 * g2 - j12 * g1) / det
        size = math.sqrt(dx * dx + dy * dy)
        if size > 0.5:  # keep the step within the Newton basin
            dx *= 0.5 / size
            dy *= 0.5 / size
        x -= dx
        y -= dy
        if size < 1e-14:  # quadratic convergence: the next step would be below rounding
            break
    return wrap(x), wrap(y)


@njit(cache=True)
def _add_candidate(E, frame, u, m, um, vp, link, frames, theta1, x, y, tol, xs, ys, res, Rs,
                   count):
    """Polish (x, y); if it closes and is new, store it; returns the new count."""
    x, y = _polish(E, x, y)
    r = rotation_from_leading(frame, link, frames, 0, math.cos(x), math.sin(x),
                              math.cos(y), math.sin(y))
    resid = closure_residual(r, u, m, um, vp, link, theta1)
    if not resid <= tol:
        return count
    for i in range(count):
        if (abs(wrap(xs[i] - x)) < DUPLICATE_TOLERANCE
                and abs(wrap(ys[i] - y)) < DUPLICATE_TOLERANCE):
            if resid < res[i]:
                xs[i], ys[i], res[i] = x, y, resid
                store_rotation(r, Rs, i)
            return count
    if count >= Rs.shape[0]:
        return count
    xs[count] = x
    ys[count] = y
    res[count] = resid
    store_rotation(r, Rs, count)
    return count + 1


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


@njit(cache=True)
def _fk_sample(u, m, um, vp, link, pairs, frames, theta1, n, tol, work, R, valid, xo, yo, ro):
    """All assembly modes of sample n, written to R[n], valid[n], ...; returns their count."""
    frame, E, coeffs, xc, xs, ys, res, Rs = work
    th = (theta1[n, 0], theta1[n, 1], theta1[n, 2])
    io_coefficients(u, m, um, link, pairs, 0, th, frame, E)
    eliminant_from_io(E, coeffs)
    scale = 0.0
    for i in range(9):
        scale = max(scale, abs(coeffs[i]))
    count = 0
    if scale > 0.0:
        n_cand = _eliminant_roots(coeffs, xc)
        scale1 = 0.0
        scale2 = 0.0
        for i in range(3):
            for j in range(3):
                scale1 += E[0, i, j] * E[0, i, j]
                scale2 += E[1, i, j] * E[1, i, j]
        scale1 = math.sqrt(scale1) + 1e-300
        scale2 = math.sqrt(scale2) + 1e-300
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
                                       math.atan2(sy, cy), tol, xs, ys, res, Rs, count)
            # a row far below its equation's scale has no reliable direction: treat as singular
            weak = min(math.sqrt(L1 * L1 + M1 * M1) / scale1,
                       math.sqrt(L2 * L2 + M2 * M2) / scale2)
            if cond < CIRCLE_CONDITION or weak < CIRCLE_CONDITION:
                for (a, b, r) in ((L1, M1, N1), (L2, M2, N2)):
                    y1, y2 = _circle_angles(a, b, r)
                    if not math.isnan(y1):
                        count = _add_candidate(E, frame, u, m, um, vp, link, frames, th, x,
                                               y1, tol, xs, ys, res, Rs, count)
                        count = _add_candidate(E, frame, u, m, um, vp, link, frames, th, x,
                                               y2, tol, xs, ys, res, Rs, count)
    # sort the modes by theta2A, then write them out
    order = np.argsort(xs[:count])
    for i in range(MAX_MODES):
        if i < count:
            k = order[i]
            R[n, i] = Rs[k]
            valid[n, i] = True
            xo[n, i] = xs[k]
            yo[n, i] = ys[k]
            ro[n, i] = res[k]
        else:
            R[n, i] = math.nan
            valid[n, i] = False
            xo[n, i] = math.nan
            yo[n, i] = math.nan
            ro[n, i] = math.nan
    return count


@njit(cache=True)
def _fk_chunk(P, theta1, tol, start, stop, R, valid, xo, yo, ro, count):
    u, m, um, vp, link, _wm, pairs, frames = unpack(P)
    work = (np.empty((3, 3)), np.empty((2, 3, 3)), np.empty(9), np.empty(40),
            np.empty(MAX_MODES), np.empty(MAX_MODES), np.empty(MAX_MODES),
            np.empty((MAX_MODES, 3, 3)))
    for n in range(start, stop):
        count[n] = _fk_sample(u, m, um, vp, link, pairs, frames, theta1, n, tol, work, R,
                              valid, xo, yo, ro)


@njit(cache=True)
def _fk_serial(P, theta1, tol, R, valid, xo, yo, ro, count):
    _fk_chunk(P, theta1, tol, 0, theta1.shape[0], R, valid, xo, yo, ro, count)


@njit(cache=True, parallel=True)
def _fk_parallel(P, theta1, tol, R, valid, xo, yo, ro, count):
    n_total = theta1.shape[0]
    chunk = 256
    for c in prange((n_total + chunk - 1) // chunk):
        _fk_chunk(P, theta1, tol, c * chunk, min(n_total, (c + 1) * chunk), R, valid, xo, yo,
                  ro, count)


PARALLEL_THRESHOLD = 512


# ----------------------------------------------------------------- public API
def as_actuated(theta1) -> np.ndarray:
    """Check actuated angles: shape (..., 3), finite; returns a float array."""
    t1 = np.asarray(theta1, dtype=float)
    if t1.ndim < 1 or t1.shape[-1] != 3:
        raise InputError(f"theta1 must have shape (..., 3) (legs A, B, C), got {t1.shape}")
    bad = ~np.isfinite(t1)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(f"theta1 must be finite: value {float(t1[idx])!r} at index {idx}")
    return t1


@dataclass(slots=True)
class NearestMode:
    """The assembly mode nearest a reference orientation, per sample."""

    R: np.ndarray  # (..., 3, 3), NaN where no mode exists
    index: np.ndarray  # (...) int, -1 where no mode exists
    distance: np.ndarray  # (...) geodesic angle to the reference (rad), inf where none

    @property
    def ok(self) -> np.ndarray:
        return self.index >= 0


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
    """

    R: np.ndarray
    valid: np.ndarray
    theta2A: np.ndarray
    theta3A: np.ndarray
    residual: np.ndarray

    @property
    def n_modes(self) -> np.ndarray:
        """(...) int: the number of real assembly modes."""
        return self.valid.sum(axis=-1)

    @property
    def ok(self) -> np.ndarray:
        """(...) bool: at least one real mode (the actuated angles are feasible)."""
        return self.valid.any(axis=-1)

    def nearest(self, R_ref) -> NearestMode:
        """Per sample, the mode closest (geodesic angle) to ``R_ref`` (..., 3, 3)."""
        R_ref = as_rotation(R_ref)
        dist = geodesic_angle(self.R, R_ref[..., None, :, :])
        dist = np.where(self.valid, dist, np.inf)
        index = np.argmin(dist, axis=-1)
        best = np.take_along_axis(dist, index[..., None], axis=-1)[..., 0]
        found = np.isfinite(best)
        Rb = np.take_along_axis(self.R, index[..., None, None, None], axis=-3)[..., 0, :, :]
        return NearestMode(Rb, np.where(found, index, -1), best)

    def working_modes(self, design: Design, theta1) -> np.ndarray:
        """(..., 8, 3) the working mode ``s_K`` of each leg in each mode (0 where invalid)."""
        from .jacobians import joint_axes

        t1 = np.broadcast_to(np.asarray(theta1, float)[..., None, :], self.valid.shape + (3,))
        R = np.where(self.valid[..., None, None], self.R, np.eye(3))
        u, w, v = joint_axes(design, R, t1)
        s = np.sign(np.einsum("...i,...i->...", np.cross(u, w), v))
        return np.where(self.valid[..., None], s, 0.0)


def forward_kinematics(design: Design, theta1, *, tol: float = CLOSURE_TOLERANCE) -> FKSolution:
    """All assembly modes of the platform for given actuated angles.

    Parameters
    ----------
    design : Design
    theta1 : array_like, shape (..., 3)
        Actuated angles theta1A, theta1B, theta1C (rad).
    tol : float
        Largest loop-closure residual of an accepted mode.

    Returns
    -------
    FKSolution
        ``R`` (..., 8, 3, 3), ``valid`` (..., 8), and :meth:`FKSolution.nearest`.
    """
    t1 = as_actuated(theta1)
    shape = t1.shape[:-1]
    flat = np.ascontiguousarray(t1.reshape(-1, 3))
    n = flat.shape[0]
    R = np.empty((n, MAX_MODES, 3, 3))
    valid = np.empty((n, MAX_MODES), np.bool_)
    xo = np.empty((n, MAX_MODES))
    yo = np.empty((n, MAX_MODES))
    ro = np.empty((n, MAX_MODES))
    count = np.empty(n, np.int64)
    run = _fk_parallel if n >= PARALLEL_THRESHOLD else _fk_serial
    run(design.kernel_params.packed, flat, float(tol), R, valid, xo, yo, ro, count)
    k = (MAX_MODES,)
    return FKSolution(R.reshape(shape + k + (3, 3)), valid.reshape(shape + k),
                      xo.reshape(shape + k), yo.reshape(shape + k), ro.reshape(shape + k))


def eliminant(design: Design, theta1) -> np.ndarray:
    """The degree-8 eliminant (paper eq. 4) in ``tau = tan(theta2A / 2)``.

    Returns (..., 9) coefficients, ascending powers of tau; its real roots are the values of
    ``tan(theta2A / 2)`` of the assembly modes.
    """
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
