"""Scalar 3-vector helpers for the compiled kernels (numba, no allocation)."""

from __future__ import annotations

import math

from .jit import inline_kernel, kernel


@inline_kernel
def dot(a0, a1, a2, b0, b1, b2):
    return a0 * b0 + a1 * b1 + a2 * b2


@inline_kernel
def cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@inline_kernel
def unit(a0, a1, a2):
    n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    return a0 / n, a1 / n, a2 / n


@inline_kernel
def signed_angle(a0, a1, a2, b0, b1, b2, x0, x1, x2):
    """Angle about axis x that takes a to b; a and b need not be unit (only their direction)."""
    c0, c1, c2 = cross(a0, a1, a2, b0, b1, b2)
    return math.atan2(dot(c0, c1, c2, x0, x1, x2), dot(a0, a1, a2, b0, b1, b2))


@inline_kernel
def wrap(a):
    """Wrap an angle to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


@inline_kernel
def intermediate_axis(u, m, um, link, k, t):
    """w_K(theta1) = cos(alpha1_K) u_K + sin(alpha1_K) (cos t m_K + sin t (u_K x m_K))."""
    ct = math.cos(t)
    st = math.sin(t)
    ca1 = link[k, 0]
    sa1 = link[k, 1]
    return (
        ca1 * u[k, 0] + sa1 * (ct * m[k, 0] + st * um[k, 0]),
        ca1 * u[k, 1] + sa1 * (ct * m[k, 1] + st * um[k, 1]),
        ca1 * u[k, 2] + sa1 * (ct * m[k, 2] + st * um[k, 2]),
    )


@inline_kernel
def platform_axis(R, vp, k):
    """v_K = R @ v_K^P."""
    return (
        R[0, 0] * vp[k, 0] + R[0, 1] * vp[k, 1] + R[0, 2] * vp[k, 2],
        R[1, 0] * vp[k, 0] + R[1, 1] * vp[k, 1] + R[1, 2] * vp[k, 2],
        R[2, 0] * vp[k, 0] + R[2, 1] * vp[k, 1] + R[2, 2] * vp[k, 2],
    )


@inline_kernel
def rotate9(r, vp, k):
    """v_K = R @ v_K^P with R given as its 9 entries (a tuple, row-major)."""
    return (r[0] * vp[k, 0] + r[1] * vp[k, 1] + r[2] * vp[k, 2],
            r[3] * vp[k, 0] + r[4] * vp[k, 1] + r[5] * vp[k, 2],
            r[6] * vp[k, 0] + r[7] * vp[k, 1] + r[8] * vp[k, 2])


@inline_kernel
def all_finite(a):
    for x in a.ravel():
        if not math.isfinite(x):
            return False
    return True


# Cephes' atan (S. L. Moshier, atan.c): atan(z) = z + z^3 P(z^2) / Q(z^2) on |z| <= 0.66
_ATAN_P0 = -8.750608600031904122785e-01
_ATAN_P1 = -1.615753718733365076637e+01
_ATAN_P2 = -7.500855792314704667340e+01
_ATAN_P3 = -1.228866684490136173410e+02
_ATAN_P4 = -6.485021904942025371773e+01
_ATAN_Q0 = 2.485846490142306297962e+01
_ATAN_Q1 = 1.650270098316988542046e+02
_ATAN_Q2 = 4.328810604912902668951e+02
_ATAN_Q3 = 4.853903996359136964868e+02
_ATAN_Q4 = 1.945506571482613964425e+02
_PIO4 = 7.85398163397448309616e-01
_PIO2 = 1.57079632679489661923e+00
_PI = 3.14159265358979323846e+00
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - _PIO2


@kernel
def atan2_poly(y, x):
    """atan2(y, x) for finite (x, y) not both zero, without a libm call: a loop of it
    vectorises (numba has no SIMD atan2; libm's is a scalar call). A plain kernel, not a
    forced inline: LLVM inlines it into the loop anyway, and numba's own inlining cost the
    IK batch kernel 0.4 s of its first compile.

    Branch free (selects only): t = min(|x|, |y|) / max(|x|, |y|) in [0, 1], reduced to
    |z| <= 0.66 by atan(t) = pi/4 + atan((t - 1) / (t + 1)) above 0.66, Cephes' rational
    approximation of atan there, then pi/2 - . where |y| > |x|, pi - . where x < 0, and
    the sign of y (so atan2(-0.0, 1.0) is -0.0, as math's). Against math.atan2 over a dense
    sweep (2e7 angles on the unit circle, 2e7 at radii 0.5-2, 2e7 random (x, y) of magnitudes
    1e-300 ... 1e300): at most 1 ulp of pi apart (4.4e-16 rad; 2 ulp of the result near 0),
    the same double in 91 % of 60,000 angles at radii 1, 0.7 and 1e-3, and math's own at the
    multiples of pi/4 and a few 1e-17 from pi/2 and pi (``tests/test_kernels.py``); 5 ns
    against libm's 38-40 ns per call in a loop.

    Examples
    --------
    >>> import math
    >>> abs(atan2_poly(1.0, -1.0) - math.atan2(1.0, -1.0)) <= 4.5e-16
    True
    >>> math.copysign(1.0, atan2_poly(-0.0, 2.0))
    -1.0
    """
    ax = abs(x)
    ay = abs(y)
    swap = ay > ax
    hi = ay if swap else ax
    lo = ax if swap else ay
    big = lo > 0.66 * hi  # t = lo / hi > 0.66: z = (t - 1) / (t + 1), in one division
    z = (lo - hi if big else lo) / (lo + hi if big else hi)
    zz = z * z
    p = (((_ATAN_P0 * zz + _ATAN_P1) * zz + _ATAN_P2) * zz + _ATAN_P3) * zz + _ATAN_P4
    q = ((((zz + _ATAN_Q0) * zz + _ATAN_Q1) * zz + _ATAN_Q2) * zz + _ATAN_Q3) * zz + _ATAN_Q4
    r = z * (zz * p / q) + z
    r = (_PIO4 + (r + 0.5 * _MOREBITS)) if big else r  # atan(t)
    neg = x < 0.0
    # pi/2 -+ atan(t) rounded once, so that an angle a few 1e-17 from pi/2 rounds as math's
    # (pi - (pi/2 - a), rounded twice, was 1 ulp above pi/2 for a tiny a: an exact half turn
    # from -pi/2 then read as more than half a turn)
    # (each candidate computed unconditionally and then selected: a conditional expression
    # with arithmetic in its arms stays a branch, and the loop no longer vectorises)
    sr = r if neg else -r
    near_pio2 = _PIO2 + (_MOREBITS + sr)
    near_pi = (_PI - r) + 2.0 * _MOREBITS
    other = near_pi if neg else r
    r = near_pio2 if swap else other
    return math.copysign(r, y)

