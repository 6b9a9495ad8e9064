"""Derivatives of every joint angle with respect to the platform rotation (compiled).

Leg K is a serial chain u_K -> w_K -> v_K, so the platform's angular velocity is
``omega = dtheta1 u + dtheta2 w + dtheta3 v`` (base frame) and the joint rates are
``[u w v]^-1 omega``: the rows of the inverse are ``(w x v, v x u, u x w) / det[u, w, v]``.
``det[u, w, v] = (u x w) . v`` vanishes at the leg's serial singularity.
"""

from __future__ import annotations

import math

import numpy as np

from ..status import OK
from .inverse import ik_sample
from .jit import kernel
from .params import unpack
from .vec3 import cross, dot, intermediate_axis


@kernel
def joint_model(R, u, m, um, vp, link, wm, angles, D, scratch):
    """Joint angles (9,) and their derivatives D (9, 3) d angle / d omega at rotation R (1, 3, 3).

    Order: theta1A..C, theta2A..C, theta3A..C. Returns (status, min |det[u, w, v]|).
    """
    t1 = scratch[0:1]
    t2 = scratch[1:2]
    t3 = scratch[2:3]
    status, _leg, _reach = ik_sample(R, 0, u, m, um, vp, link, wm, t1, t2, t3, 1e-6, True)
    if status != OK:
        return status, 0.0
    smallest = math.inf
    for k in range(3):
        angles[k] = t1[0, k]
        angles[3 + k] = t2[0, k]
        angles[6 + k] = t3[0, k]
        w0, w1, w2 = intermediate_axis(u, m, um, link, k, t1[0, k])
        v0 = R[0, 0, 0] * vp[k, 0] + R[0, 0, 1] * vp[k, 1] + R[0, 0, 2] * vp[k, 2]
        v1 = R[0, 1, 0] * vp[k, 0] + R[0, 1, 1] * vp[k, 1] + R[0, 1, 2] * vp[k, 2]
        v2 = R[0, 2, 0] * vp[k, 0] + R[0, 2, 1] * vp[k, 1] + R[0, 2, 2] * vp[k, 2]
        a = cross(w0, w1, w2, v0, v1, v2)
        b = cross(v0, v1, v2, u[k, 0], u[k, 1], u[k, 2])
        c = cross(u[k, 0], u[k, 1], u[k, 2], w0, w1, w2)
        det = dot(c[0], c[1], c[2], v0, v1, v2)
        smallest = min(smallest, abs(det))
        for i in range(3):
            D[k, i] = a[i] / det
            D[3 + k, i] = b[i] / det
            D[6 + k, i] = c[i] / det
    return OK, smallest


@kernel
def sensitivities_batch(P, R, wm, angles, D, status, det):
    u, m, um, vp, link, _wm, _pairs, _frames = unpack(P)
    scratch = np.empty((3, 3))
    Rn = np.empty((1, 3, 3))
    wmn = np.empty((1, 3))
    for n in range(R.shape[0]):
        # element loops: a slice assignment compiles numba's shape-mismatch error formatter
        for i in range(3):
            for j in range(3):
                Rn[0, i, j] = R[n, i, j]
            wmn[0, i] = wm[n % wm.shape[0], i]
        status[n], det[n] = joint_model(Rn, u, m, um, vp, link, wmn, angles[n], D[n], scratch)
