"""Scalar 3-vector helpers for the compiled kernels (numba, no allocation)."""

from __future__ import annotations

import math

from .jit import inline_kernel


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
