"""Kernels of orientations: the geodesic angle (unchecked) and the Euler angles and quaternions
of trusted rotation matrices (the checked API: :mod:`spmkin.rotations`)."""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel


def geodesic(R1: np.ndarray, R2: np.ndarray) -> np.ndarray:
    """The geodesic angle ``2 arcsin(|R1 - R2|_F / sqrt 8)`` of :func:`spmkin.geodesic_angle`,
    without checks (NaN in, NaN out; numpy, broadcasting (..., 3, 3))."""
    d = R1 - R2
    norm = np.sqrt(np.sum(d * d, axis=(-2, -1)))
    return 2.0 * np.arcsin(np.minimum(norm / (2.0 * np.sqrt(2.0)), 1.0))


@kernel
def euler_quaternion_kernel(R, euler, quat):
    """Fill euler (n, 3) and quat (n, 4) from R (n, 3, 3); see :func:`euler_quaternion_fast`."""
    for n in range(R.shape[0]):
        r = R[n]
        st = math.sqrt(r[2, 0] * r[2, 0] + r[2, 1] * r[2, 1])
        theta = math.atan2(st, r[2, 2])  # accurate near 0 and pi, unlike arccos
        if st < 1e-14:  # gimbal lock: R = Rz(psi) Rx(0 or pi), phi = 0
            psi = math.atan2(r[1, 0], r[0, 0])
            phi = 0.0
        else:
            psi = math.atan2(r[0, 2], -r[1, 2])
            phi = math.atan2(r[2, 0], r[2, 1])
        euler[n, 0] = math.atan2(math.sin(psi), math.cos(psi))
        euler[n, 1] = theta
        euler[n, 2] = math.atan2(math.sin(phi), math.cos(phi))
        tr = r[0, 0] + r[1, 1] + r[2, 2]
        if tr >= r[0, 0] and tr >= r[1, 1] and tr >= r[2, 2]:
            s = 2.0 * math.sqrt(1.0 + tr)
            w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, \
                (r[1, 0] - r[0, 1]) / s
        elif r[0, 0] >= r[1, 1] and r[0, 0] >= r[2, 2]:
            s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
            w, x, y, z = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, \
                (r[0, 2] + r[2, 0]) / s
        elif r[1, 1] >= r[2, 2]:
            s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
            w, x, y, z = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, \
                (r[1, 2] + r[2, 1]) / s
        else:
            s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
            w, x, y, z = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, \
                (r[1, 2] + r[2, 1]) / s, 0.25 * s
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        if w < 0:
            norm = -norm
        quat[n, 0] = w / norm
        quat[n, 1] = x / norm
        quat[n, 2] = y / norm
        quat[n, 3] = z / norm
