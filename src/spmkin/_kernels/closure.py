"""Kernels of the loop-closure equations in the angles of a leading leg (the mathematics:
:mod:`spmkin.closure`)."""

from __future__ import annotations

import math

from .jit import inline_kernel, kernel
from .vec3 import cross, dot, intermediate_axis, unit


@kernel
def leading_frame(u, m, um, link, lead, theta1, frame):
    """Fill frame (3, 3) with rows w_L, a1 = n(u_L, w_L), a2 = w_L x a1 (theta1: 3-tuple).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> p = d.kernel_params
    >>> frame = np.empty((3, 3))
    >>> leading_frame(p.u, p.m, p.um, p.link, 0, (0.1, 0.2, 0.3), frame)
    >>> bool(np.allclose(frame @ frame.T, np.eye(3)))  # an orthonormal frame
    True
    >>> bool(np.allclose(frame[0], d.intermediate_axes(np.array([0.1, 0.2, 0.3]))[0]))  # w_A
    True
    """
    w0, w1, w2 = intermediate_axis(u, m, um, link, lead, theta1[lead])
    frame_from_axis(u, lead, w0, w1, w2, frame)


@inline_kernel
def frame_from_axis(u, lead, w0, w1, w2, frame):
    """The leading leg's frame (w_L, a, b) (rows of frame) from its intermediate axis w_L."""
    c0, c1, c2 = cross(u[lead, 0], u[lead, 1], u[lead, 2], w0, w1, w2)
    a0, a1, a2 = unit(c0, c1, c2)
    b0, b1, b2 = cross(w0, w1, w2, a0, a1, a2)
    frame[0, 0], frame[0, 1], frame[0, 2] = w0, w1, w2
    frame[1, 0], frame[1, 1], frame[1, 2] = a0, a1, a2
    frame[2, 0], frame[2, 1], frame[2, 2] = b0, b1, b2


@kernel
def io_coefficients(u, m, um, link, pairs, lead, theta1, frame, E):
    """Fill E (2, 3, 3): the closure equations of legs L+1 and L+2 (see the module doc).

    Examples
    --------
    The joint angles of a reachable pose close both equations (leading leg A):

    >>> import math, numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> p = d.kernel_params
    >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    >>> ik = spmkin.inverse_kinematics(d, R)
    >>> t1, x, y = tuple(ik.theta1.tolist()), float(ik.theta2[0]), float(ik.theta3[0])
    >>> frame, E = np.empty((3, 3)), np.empty((2, 3, 3))
    >>> io_coefficients(p.u, p.m, p.um, p.link, p.platform_pairs, 0, t1, frame, E)
    >>> E.shape
    (2, 3, 3)
    >>> [abs(io_residual(E, k, math.cos(x), math.sin(x), math.cos(y), math.sin(y))[0]) < 1e-12
    ...  for k in range(2)]
    [True, True]
    """
    leading_frame(u, m, um, link, lead, theta1, frame)
    for k in range(2):
        leg = (lead + 1 + k) % 3
        g0, g1, g2 = intermediate_axis(u, m, um, link, leg, theta1[leg])
        equations_from_axis(link, pairs, lead, k, leg, g0, g1, g2, frame, E)


@inline_kernel
def equations_from_axis(link, pairs, lead, k, leg, g0, g1, g2, frame, E):
    """Fill E[k], the closure equation of leg ``leg`` (L + 1 + k), from its intermediate axis
    (g0, g1, g2) and the leading frame."""
    ca2 = link[lead, 2]
    sa2 = link[lead, 3]
    gw = dot(g0, g1, g2, frame[0, 0], frame[0, 1], frame[0, 2])
    ga = dot(g0, g1, g2, frame[1, 0], frame[1, 1], frame[1, 2])
    gb = dot(g0, g1, g2, frame[2, 0], frame[2, 1], frame[2, 2])
    if k == 0:
        cb, sb, cd, sd = pairs[lead, 0], pairs[lead, 1], 1.0, 0.0
    else:
        cb, sb, cd, sd = pairs[lead, 2], pairs[lead, 3], pairs[lead, 4], pairs[lead, 5]
    # w_leg . v_L, w_leg . t, w_leg . p in the basis (1, cos x, sin x)
    dv0, dv1, dv2 = gw * ca2, -sa2 * gb, sa2 * ga
    dt0, dt1, dt2 = -gw * sa2, -ca2 * gb, ca2 * ga
    dp0, dp1, dp2 = 0.0, ga, gb
    E[k, 0, 0] = cb * dv0 - link[leg, 2]
    E[k, 1, 0] = cb * dv1
    E[k, 2, 0] = cb * dv2
    E[k, 0, 1] = sb * (cd * dt0 + sd * dp0)
    E[k, 1, 1] = sb * (cd * dt1 + sd * dp1)
    E[k, 2, 1] = sb * (cd * dt2 + sd * dp2)
    E[k, 0, 2] = sb * (-sd * dt0 + cd * dp0)
    E[k, 1, 2] = sb * (-sd * dt1 + cd * dp1)
    E[k, 2, 2] = sb * (-sd * dt2 + cd * dp2)


@inline_kernel
def io_residual(E, k, cx, sx, cy, sy):
    """Value and derivatives (d/dx, d/dy) of closure equation k.

    Examples
    --------
    >>> import math, numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> p = d.kernel_params
    >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    >>> ik = spmkin.inverse_kinematics(d, R)
    >>> t1, x, y = tuple(ik.theta1.tolist()), float(ik.theta2[0]), float(ik.theta3[0])
    >>> frame, E = np.empty((3, 3)), np.empty((2, 3, 3))
    >>> io_coefficients(p.u, p.m, p.um, p.link, p.platform_pairs, 0, t1, frame, E)
    >>> f, fx, fy = io_residual(E, 1, math.cos(x), math.sin(x), math.cos(y), math.sin(y))
    >>> abs(f) < 1e-12, abs(fx) > 0.1, abs(fy) > 0.1
    (True, True, True)
    """
    f = 0.0
    fx = 0.0
    fy = 0.0
    for i in range(3):
        bx = 1.0 if i == 0 else (cx if i == 1 else sx)
        dbx = 0.0 if i == 0 else (-sx if i == 1 else cx)
        for j in range(3):
            by = 1.0 if j == 0 else (cy if j == 1 else sy)
            dby = 0.0 if j == 0 else (-sy if j == 1 else cy)
            e = E[k, i, j]
            f += e * bx * by
            fx += e * dbx * by
            fy += e * bx * dby
    return f, fx, fy


@kernel
def rotation_from_leading(frame, link, frames, lead, cx, sx, cy, sy):
    """R (9-tuple, row-major) from the leading leg's angles x, y (given by cos and sin).

    Examples
    --------
    >>> import math, numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> p = d.kernel_params
    >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    >>> ik = spmkin.inverse_kinematics(d, R)
    >>> t1, x, y = tuple(ik.theta1.tolist()), float(ik.theta2[0]), float(ik.theta3[0])
    >>> frame, E = np.empty((3, 3)), np.empty((2, 3, 3))
    >>> io_coefficients(p.u, p.m, p.um, p.link, p.platform_pairs, 0, t1, frame, E)
    >>> r = rotation_from_leading(frame, p.link, p.platform_frames, 0, math.cos(x), math.sin(x),
    ...                           math.cos(y), math.sin(y))
    >>> bool(np.allclose(np.reshape(r, (3, 3)), R))
    True
    """
    ca2 = link[lead, 2]
    sa2 = link[lead, 3]
    p0 = cx * frame[1, 0] + sx * frame[2, 0]
    p1 = cx * frame[1, 1] + sx * frame[2, 1]
    p2 = cx * frame[1, 2] + sx * frame[2, 2]
    # p x w = sin x a1 - cos x a2
    q0 = sx * frame[1, 0] - cx * frame[2, 0]
    q1 = sx * frame[1, 1] - cx * frame[2, 1]
    q2 = sx * frame[1, 2] - cx * frame[2, 2]
    v0 = ca2 * frame[0, 0] + sa2 * q0
    v1 = ca2 * frame[0, 1] + sa2 * q1
    v2 = ca2 * frame[0, 2] + sa2 * q2
    # t = p x v_L, and n(v_L, v_L+1) = cos y p - sin y t
    t0 = ca2 * q0 - sa2 * frame[0, 0]
    t1 = ca2 * q1 - sa2 * frame[0, 1]
    t2 = ca2 * q2 - sa2 * frame[0, 2]
    r0 = cy * p0 - sy * t0
    r1 = cy * p1 - sy * t1
    r2 = cy * p2 - sy * t2
    c0, c1, c2 = cross(v0, v1, v2, r0, r1, r2)
    f = frames[lead]
    return (v0 * f[0, 0] + r0 * f[1, 0] + c0 * f[2, 0],
            v0 * f[0, 1] + r0 * f[1, 1] + c0 * f[2, 1],
            v0 * f[0, 2] + r0 * f[1, 2] + c0 * f[2, 2],
            v1 * f[0, 0] + r1 * f[1, 0] + c1 * f[2, 0],
            v1 * f[0, 1] + r1 * f[1, 1] + c1 * f[2, 1],
            v1 * f[0, 2] + r1 * f[1, 2] + c1 * f[2, 2],
            v2 * f[0, 0] + r2 * f[1, 0] + c2 * f[2, 0],
            v2 * f[0, 1] + r2 * f[1, 1] + c2 * f[2, 1],
            v2 * f[0, 2] + r2 * f[1, 2] + c2 * f[2, 2])


@kernel
def closure_residual(r, u, m, um, vp, link, theta1):
    """max_K |w_K . (R v_K^P) - cos(alpha2_K)|, the loop-closure error from first principles.

    r: R as a 9-tuple (row-major); theta1: the actuated angles as a 3-tuple.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> p = d.kernel_params
    >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    >>> t1 = tuple(spmkin.inverse_kinematics(d, R).theta1.tolist())
    >>> bool(closure_residual(tuple(R.ravel()), p.u, p.m, p.um, p.v_platform, p.link, t1) < 1e-12)
    True
    >>> bool(closure_residual(tuple(np.eye(3).ravel()), p.u, p.m, p.um, p.v_platform, p.link,
    ...                       t1) > 0.1)
    True
    """
    worst = 0.0
    for k in range(3):
        w0, w1, w2 = intermediate_axis(u, m, um, link, k, theta1[k])
        v0 = r[0] * vp[k, 0] + r[1] * vp[k, 1] + r[2] * vp[k, 2]
        v1 = r[3] * vp[k, 0] + r[4] * vp[k, 1] + r[5] * vp[k, 2]
        v2 = r[6] * vp[k, 0] + r[7] * vp[k, 1] + r[8] * vp[k, 2]
        e = abs(dot(w0, w1, w2, v0, v1, v2) - link[k, 2])
        if e > worst or math.isnan(e):
            worst = e
    return worst


@inline_kernel
def store_rotation(r, out, n):
    """out[n] = R given as a 9-tuple.

    Examples
    --------
    >>> import numpy as np
    >>> out = np.zeros((2, 3, 3))
    >>> store_rotation(tuple(float(i) for i in range(9)), out, 1)
    >>> out[1].tolist()
    [[0.0, 1.0, 2.0], [3.0, 4.0, 5.0], [6.0, 7.0, 8.0]]
    """
    for i in range(3):
        for j in range(3):
            out[n, i, j] = r[3 * i + j]


@inline_kernel
def equations_at_x(E, cx, sx):
    """With x fixed: each closure equation as ``a_k cos y + b_k sin y + r_k = 0`` (the paper's
    L_k, M_k, N_k of eqs. 1-2); returns (a1, b1, r1, a2, b2, r2).

    Examples
    --------
    >>> import math, numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> p = d.kernel_params
    >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    >>> ik = spmkin.inverse_kinematics(d, R)
    >>> t1, x, y = tuple(ik.theta1.tolist()), float(ik.theta2[0]), float(ik.theta3[0])
    >>> frame, E = np.empty((3, 3)), np.empty((2, 3, 3))
    >>> io_coefficients(p.u, p.m, p.um, p.link, p.platform_pairs, 0, t1, frame, E)
    >>> a1, b1, r1, a2, b2, r2 = equations_at_x(E, math.cos(x), math.sin(x))
    >>> abs(a1 * math.cos(y) + b1 * math.sin(y) + r1) < 1e-12
    True
    >>> abs(a2 * math.cos(y) + b2 * math.sin(y) + r2) < 1e-12
    True
    """
    return (E[0, 0, 1] + cx * E[0, 1, 1] + sx * E[0, 2, 1],
            E[0, 0, 2] + cx * E[0, 1, 2] + sx * E[0, 2, 2],
            E[0, 0, 0] + cx * E[0, 1, 0] + sx * E[0, 2, 0],
            E[1, 0, 1] + cx * E[1, 1, 1] + sx * E[1, 2, 1],
            E[1, 0, 2] + cx * E[1, 1, 2] + sx * E[1, 2, 2],
            E[1, 0, 0] + cx * E[1, 1, 0] + sx * E[1, 2, 0])


@inline_kernel
def equations_at_y(E, cy, sy):
    """With y fixed: each closure equation as ``a_k cos x + b_k sin x + r_k = 0`` (the paper's
    eq. 12); returns (a1, b1, r1, a2, b2, r2).

    Examples
    --------
    >>> import math, numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> p = d.kernel_params
    >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    >>> ik = spmkin.inverse_kinematics(d, R)
    >>> t1, x, y = tuple(ik.theta1.tolist()), float(ik.theta2[0]), float(ik.theta3[0])
    >>> frame, E = np.empty((3, 3)), np.empty((2, 3, 3))
    >>> io_coefficients(p.u, p.m, p.um, p.link, p.platform_pairs, 0, t1, frame, E)
    >>> a1, b1, r1, a2, b2, r2 = equations_at_y(E, math.cos(y), math.sin(y))
    >>> abs(a1 * math.cos(x) + b1 * math.sin(x) + r1) < 1e-12
    True
    >>> abs(a2 * math.cos(x) + b2 * math.sin(x) + r2) < 1e-12
    True
    """
    return (E[0, 1, 0] + cy * E[0, 1, 1] + sy * E[0, 1, 2],
            E[0, 2, 0] + cy * E[0, 2, 1] + sy * E[0, 2, 2],
            E[0, 0, 0] + cy * E[0, 0, 1] + sy * E[0, 0, 2],
            E[1, 1, 0] + cy * E[1, 1, 1] + sy * E[1, 1, 2],
            E[1, 2, 0] + cy * E[1, 2, 1] + sy * E[1, 2, 2],
            E[1, 0, 0] + cy * E[1, 0, 1] + sy * E[1, 0, 2])
