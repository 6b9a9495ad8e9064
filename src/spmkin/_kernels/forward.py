"""Kernels of the forward kinematics: the eliminant, its real roots, the polish and the
verdict of each mode (the mathematics and the rules: :mod:`spmkin.forward`).

Cost (issue 20; the project's 2-core machine shared with four other sessions, load average
4-8, so CPU seconds, not wall time; results bit for bit before and after on 1e5 workspace
poses of haptic, agile_eye, orbita3d and as_built_haptic)

* Cold start (empty numba cache, one process, compile CPU seconds of the first
  ``forward_kinematics`` call, ``fk_chunk`` inclusive): 15.4 -> 10.0-11.3; 49 -> 24 distinct
  compiled functions. What paid: no array slice assignment in a kernel (``R[n, i] = Rs[k]``
  compiled numba's shape-mismatch error formatter, 3.6 s), one call site of
  :func:`_add_candidate` (it had three), :func:`_normalised_closure` a plain kernel that
  LLVM inlines (numba's IR inlining of its two copies, each with two ``io_residual``, cost
  1.4 s more). What did not: IR-inlining helpers with several call sites (``_quartic_minor``,
  ``_circle_angles``: slower to compile), ``horner`` as a plain kernel (12.1 CPU s instead of
  10, and 20 % slower per sample), ``NUMBA_OPT=1`` (LLVM's level is not where the time goes:
  the estimate's cold start 46.1 against 49.1 CPU s at the default 3).
* Serial CPU time per sample (2e4 workspace poses, best of 5): haptic 9.1 -> 7.9 us,
  orbita3d 10.3 -> 8.7, as_built_haptic 9.0 -> 7.9; the parallel batch of 1e5 haptic poses
  (load 1.6) 2.2e5 -> 2.5e5 per second, 0.0044x -> 0.0051x einsum; one sample unchanged
  (22-24 us). The
  intermediate axes w_K (:func:`_closure_residual`) and each mode's cos/sin (for
  :func:`_singular_distance`) are computed once per sample instead of once per candidate.
  About half of what remains is the root isolation (:func:`real_roots_in`: the derivative
  cascade on the polynomial and on its reverse, 33 brackets per sample on haptic, 5.4
  Newton steps each; 28 brackets of 13 steps on agile_eye, whose symmetric eliminant has
  double roots), the other half the polish, the rotation and the checks of some 6 candidates
  (a few dozen libm calls each). The issue's 0.04x of einsum (about 1 us per sample per
  core) needs a different root isolation, not tuning. The estimate's fold starts reuse this
  cascade's roots of p', p'' and p''' (:func:`spmkin._kernels.global_search.fold_starts_from_fk`).
"""

from __future__ import annotations

import math

import numpy as np

from ..status import DEGENERATE, NEAR_SINGULAR, OK, UNREACHABLE
from .closure import (
    equations_at_x,
    io_coefficients,
    io_residual,
    rotation_from_leading,
    store_rotation,
)
from .jit import canonical, chunk_kernel, inline_kernel, kernel, run_parallel, run_serial
from .params import unpack
from .vec3 import dot, intermediate_axis, wrap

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
@inline_kernel
def _quad(E, k, j):
    """(1 + tau^2) * (a + b cos x + d sin x), ascending in tau, for column j of equation k."""
    a = E[k, 0, j]
    b = E[k, 1, j]
    d = E[k, 2, j]
    return a + b, 2.0 * d, a - b


@kernel
def _quartic_minor(p1, q2, p2, q1):
    """p1 * q2 - p2 * q1 for quadratics (ascending coefficients, 3-tuples): a 5-tuple, each
    coefficient summed from 0 in the order of the index of p1 (as an accumulating loop)."""
    o0 = 0.0
    o0 += p1[0] * q2[0] - p2[0] * q1[0]
    o1 = 0.0
    o1 += p1[0] * q2[1] - p2[0] * q1[1]
    o1 += p1[1] * q2[0] - p2[1] * q1[0]
    o2 = 0.0
    o2 += p1[0] * q2[2] - p2[0] * q1[2]
    o2 += p1[1] * q2[1] - p2[1] * q1[1]
    o2 += p1[2] * q2[0] - p2[2] * q1[0]
    o3 = 0.0
    o3 += p1[1] * q2[2] - p2[1] * q1[2]
    o3 += p1[2] * q2[1] - p2[2] * q1[1]
    o4 = 0.0
    o4 += p1[2] * q2[2] - p2[2] * q1[2]
    return o0, o1, o2, o3, o4


@kernel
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
    >>> bool(np.allclose(coeffs, spmkin.eliminant(d, t1)))
    True
    """
    L1 = _quad(E, 0, 1)
    M1 = _quad(E, 0, 2)
    N1 = _quad(E, 0, 0)
    L2 = _quad(E, 1, 1)
    M2 = _quad(E, 1, 2)
    N2 = _quad(E, 1, 0)
    X = _quartic_minor(M1, N2, M2, N1)
    Y = _quartic_minor(L1, N2, L2, N1)
    D = _quartic_minor(L1, M2, L2, M1)
    for i in range(9):
        coeffs[i] = 0.0
    for i in range(5):
        for j in range(5):
            coeffs[i + j] += X[i] * X[j] + Y[i] * Y[j] - D[i] * D[j]


@inline_kernel
def horner(c, deg, x):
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


@inline_kernel
def _bracketed_root(c, deg, a, b, fa):
    """The root of a polynomial monotone on [a, b] with a sign change (Newton + bisection)."""
    x = 0.5 * (a + b)
    for _ in range(100):
        f, df, bound = horner(c, deg, x)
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


@kernel
def real_roots_in(c, lo, hi, derivs, crit, nxt, out, n_out, reverse, keep):
    """Append to out the x = 2 atan(tau) of the real roots tau in [lo, hi] of sum c[i] tau^i
    (tau = 1 / s for the reversed polynomial when reverse); returns the new count. keep (4, 9)
    receives the roots of p', p'', p''' in [lo, hi] (rows 0-2, ascending) and their counts
    (row 3), for the fold starts
    (:func:`spmkin._kernels.global_search.fold_starts_from_fk`).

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
        fa, _d, _b = horner(derivs[k], deg, a)
        for i in range(n_crit + 1):
            b = crit[i] if i < n_crit else hi
            fb, _d, _b = horner(derivs[k], deg, b)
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
                out[n_out] = angle_from(nxt[i], reverse)
                n_out += 1
            # tangencies: critical points where p vanishes (double roots)
            for i in range(n_crit):
                f, _d, bound = horner(derivs[0], 8, crit[i])
                if abs(f) <= 1e-8 * bound:
                    out[n_out] = angle_from(crit[i], reverse)
                    n_out += 1
        else:
            for i in range(n_new):
                crit[i] = nxt[i]
            n_crit = n_new
            if k <= 3:
                for i in range(n_new):
                    keep[k - 1, i] = nxt[i]
                keep[3, k - 1] = n_new
    return n_out


@inline_kernel
def angle_from(t, reverse):
    if reverse:
        return wrap(2.0 * math.atan2(1.0, t))
    return 2.0 * math.atan(t)


@inline_kernel
def _eliminant_roots(c, out, derivs, roots, levels):
    """x = theta2A of every real root of the eliminant c (ascending in tan(x/2)); returns the
    count (duplicates possible near tau = +-1). Roots with |tau| <= 1 come from the polynomial,
    the others from its reverse in 1/tau, so a root at x = pi is an ordinary root there.
    derivs (9, 9) and roots (3, 9) are scratch; levels (2, 4, 9) receives the derivative roots
    of the polynomial and of its reverse (see :func:`real_roots_in`)."""
    crit = roots[0]
    nxt = roots[1]
    rev = roots[2]
    for i in range(9):
        rev[i] = c[8 - i]
    n = real_roots_in(c, -1.001, 1.001, derivs, crit, nxt, out, 0, False, levels[0])
    return real_roots_in(rev, -1.001, 1.001, derivs, crit, nxt, out, n, True, levels[1])


@kernel
def _normalised_closure(E, x, y, s1, s2):
    """The two closure equations divided by their scales, and their derivatives in x, y."""
    cx = math.cos(x)
    sx = math.sin(x)
    cy = math.cos(y)
    sy = math.sin(y)
    f1, a, b = io_residual(E, 0, cx, sx, cy, sy)
    f2, c, d = io_residual(E, 1, cx, sx, cy, sy)
    return f1 / s1, a / s1, b / s1, f2 / s2, c / s2, d / s2


@inline_kernel
def _smallest_singular_value(a, b, c, d):
    """sigma_min of [[a, b], [c, d]] (closed form; 0 for a zero or non-finite matrix)."""
    fro2 = a * a + b * b + c * c + d * d
    if not fro2 > 0.0 or not math.isfinite(fro2):
        return 0.0
    det = abs(a * d - b * c)
    smax = math.sqrt(0.5 * (fro2 + math.sqrt(max(fro2 * fro2 - 4.0 * det * det, 0.0))))
    return det / smax


@kernel
def polish(E, x, y, s1, s2):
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


@kernel
def _add_candidate(E, frame, w, vp, link, frames, x, y, tol, s1, s2, xs, ys, res, sig, trig, Rs,
                   count, flags, stalls):
    """Polish (x, y); if it closes and is a new root, store it; returns the new count.

    Two polished candidates are one root when their rotations differ by less than the
    resolution of the less well-conditioned one, ``MERGE_FACTOR * eps / sigma`` (at least
    ``MERGE_FLOOR``): well-conditioned roots are resolved to rounding, so distinct modes that
    are close (near a parallel singularity) stay distinct. A candidate that nearly closes but
    is rejected (the polish stalled between a pair of roots on the verge of turning complex)
    is kept in ``stalls`` (``flags[0]`` counts them); ``flags[1]`` is set when more than
    ``MAX_MODES`` distinct roots were found. ``w`` (3, 3): the intermediate axes w_K of the
    sample (they depend on theta1 only); ``trig`` (4, MAX_MODES): cos x, sin x, cos y, sin y of
    each root kept (for :func:`_singular_distance`: the same values, not computed again).
    """
    x, y, sigma = polish(E, x, y, s1, s2)
    cx = math.cos(x)
    sx = math.sin(x)
    cy = math.cos(y)
    sy = math.sin(y)
    r = rotation_from_leading(frame, link, frames, 0, cx, sx, cy, sy)
    resid = _closure_residual(r, w, vp, link)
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
                trig[0, i], trig[1, i], trig[2, i], trig[3, i] = cx, sx, cy, sy
                store_rotation(r, Rs, i)
            return count
    if count >= Rs.shape[0]:
        flags[1] = 1
        return count
    xs[count] = x
    ys[count] = y
    res[count] = resid
    sig[count] = sigma
    trig[0, count], trig[1, count], trig[2, count], trig[3, count] = cx, sx, cy, sy
    store_rotation(r, Rs, count)
    return count + 1


@inline_kernel
def _closure_residual(r, w, vp, link):
    """max_K |w_K . (R v_K^P) - cos(alpha2_K)| (:func:`spmkin._kernels.closure.closure_residual`,
    the same operations) with the intermediate axes w (3, 3) given: they depend on theta1
    only, so a sample computes them once instead of once per candidate (6 trigonometric calls
    per candidate)."""
    worst = 0.0
    for k in range(3):
        v0 = r[0] * vp[k, 0] + r[1] * vp[k, 1] + r[2] * vp[k, 2]
        v1 = r[3] * vp[k, 0] + r[4] * vp[k, 1] + r[5] * vp[k, 2]
        v2 = r[6] * vp[k, 0] + r[7] * vp[k, 1] + r[8] * vp[k, 2]
        e = abs(dot(w[k, 0], w[k, 1], w[k, 2], v0, v1, v2) - link[k, 2])
        if e > worst or math.isnan(e):
            worst = e
    return worst


@inline_kernel
def _resolution(sigma):
    """How far apart (Frobenius norm of R1 - R2) two polishes of one root can land."""
    if not sigma > 0.0:
        return MERGE_CAP
    return min(MERGE_CAP, max(MERGE_FLOOR, MERGE_FACTOR * 2.2e-16 / sigma))


@inline_kernel
def _singular_distance(E, cx, sx, cy, sy):
    """First-order distance (rad, in (theta2A, theta3A)) from (x, y) (given by cos and sin) to the
    parallel
    singularity: ``|det J| / |grad det J|`` with ``J`` the 2x2 closure Jacobian (its determinant
    vanishes exactly where det(A) does). inf where det J is locally constant and non-zero."""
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


@kernel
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


@kernel
def sort_order(a, count, order):
    """order[:count] = the indices sorting a[:count] ascending, NaN last, ties in index order
    (a stable insertion sort: numba's ``np.argsort`` for up to 16 values, without its
    allocation per call and without compiling numba's quicksort).

    Examples
    --------
    >>> import numpy as np
    >>> order = np.empty(4, np.int64)
    >>> sort_order(np.array([3.0, np.nan, 1.0, 3.0]), 4, order)
    >>> order.tolist()
    [2, 0, 3, 1]
    """
    for i in range(count):
        order[i] = i
    for i in range(1, count):
        k = order[i]
        v = a[k]
        j = i
        while j > 0:
            w = a[order[j - 1]]
            if not (v < w or (math.isnan(w) and not math.isnan(v))):
                break
            order[j] = order[j - 1]
            j -= 1
        order[j] = k


@kernel
def fk_sample(u, m, um, vp, link, pairs, frames, theta1, n, tol, work, R, valid, F, ms):
    """All assembly modes of sample n, written to R[n], valid[n], ...; returns the sample's
    status (spmkin.status codes) and fills ms[n] with each mode's status."""
    frame, E, coeffs, xc, xs, ys, res, sig, Rs, flags, stalls, order, derivs, roots, _y4, w, \
        trig, levels = work
    for k in range(2):
        levels[k, 3, 0] = 0.0  # none yet (a degenerate sample finds none)
        levels[k, 3, 1] = 0.0
        levels[k, 3, 2] = 0.0
    flags[0] = 0
    flags[1] = 0
    th = (theta1[n, 0], theta1[n, 1], theta1[n, 2])
    io_coefficients(u, m, um, link, pairs, 0, th, frame, E)
    for k in range(3):
        w[k, 0], w[k, 1], w[k, 2] = intermediate_axis(u, m, um, link, k, th[k])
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
        n_cand = _eliminant_roots(coeffs, xc, derivs, roots, levels)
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
            # a row far below its equation's scale has no reliable direction: treat as singular
            weak = min(math.sqrt(L1 * L1 + M1 * M1) / e1, math.sqrt(L2 * L2 + M2 * M2) / e2)
            circles = cond < CIRCLE_CONDITION or weak < CIRCLE_CONDITION
            # candidate 0: paper eq. (3); 1-4: both circle angles of each equation. One call
            # site of _add_candidate (LLVM inlined each of three, with its polish: cold start)
            for j in range(5):
                if j == 0:
                    if not cond > 0.0:
                        continue
                    cy = (M1 * N2 - M2 * N1) / D
                    sy = -(L1 * N2 - L2 * N1) / D
                    y = math.atan2(sy, cy)
                else:
                    if not circles:
                        break
                    if j <= 2:
                        y1, y2 = _circle_angles(L1, M1, N1)
                    else:
                        y1, y2 = _circle_angles(L2, M2, N2)
                    if math.isnan(y1):
                        continue
                    y = y1 if j % 2 == 1 else y2
                count = _add_candidate(E, frame, w, vp, link, frames, x, y, tol, scale1, scale2,
                                       xs, ys, res, sig, trig, Rs, count, flags, stalls)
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
    sort_order(xs, count, order)
    for i in range(MAX_MODES):
        if i < count:
            k = order[i]
            for a in range(3):  # element loops: a slice assignment compiles numba's
                for b in range(3):  # shape-mismatch error formatter (3 s of cold start)
                    R[n, i, a, b] = Rs[k, a, b]
            valid[n, i] = True
            F[0, n, i] = xs[k]
            F[1, n, i] = ys[k]
            F[2, n, i] = res[k]
            F[3, n, i] = sig[k]
            dist = _singular_distance(E, trig[0, k], trig[1, k], trig[2, k], trig[3, k])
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


@kernel
def fk_workspace():
    """The scratch arrays of :func:`_fk_sample` (one set per thread).

    Examples
    --------
    >>> work = fk_workspace()
    >>> len(work), work[0].shape, work[8].shape
    (18, (3, 3), (8, 3, 3))
    """
    return (np.empty((3, 3)), np.empty((2, 3, 3)), np.empty(9), np.empty(40),
            np.empty(MAX_MODES), np.empty(MAX_MODES), np.empty(MAX_MODES),
            np.empty(MAX_MODES), np.empty((MAX_MODES, 3, 3)), np.zeros(2, np.int64),
            np.empty((MAX_MODES, 3, 3)), np.empty(MAX_MODES, np.int64), np.empty((9, 9)),
            np.empty((9, 9)), np.empty(4), np.empty((3, 3)), np.empty((4, MAX_MODES)),
            np.empty((2, 4, 9)))


@chunk_kernel
def fk_chunk(P, theta1, tol, R, valid, F, ms, status, lo, hi):
    u, m, um, vp, link, _wm, pairs, frames = unpack(P)
    work = fk_workspace()  # once per range, not per sample
    for n in range(lo, hi):
        status[n] = fk_sample(u, m, um, vp, link, pairs, frames, theta1, n, tol, work, R,
                              valid, F, ms)


def fk_serial(P, theta1, tol, R, valid, F, ms, status):
    """Every assembly mode of a batch theta1 (n, 3), into R, valid, F, ms, status."""
    run_serial(fk_chunk, theta1.shape[0], (P, canonical(theta1), float(tol), R, valid, F, ms,
                                           status))


def fk_parallel(P, theta1, tol, R, valid, F, ms, status):
    """:func:`fk_serial` on every core."""
    run_parallel(fk_chunk, theta1.shape[0], (P, canonical(theta1), float(tol), R, valid, F, ms,
                                             status), heavy=True)


@kernel
def eliminant_batch(u, m, um, link, pairs, theta1, out):
    frame = np.empty((3, 3))
    E = np.empty((2, 3, 3))
    for n in range(theta1.shape[0]):
        th = (theta1[n, 0], theta1[n, 1], theta1[n, 2])
        io_coefficients(u, m, um, link, pairs, 0, th, frame, E)
        eliminant_from_io(E, out[n])
