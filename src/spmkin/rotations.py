"""Orientation conversions (ZXZ Euler angles, quaternions), checks and the geodesic angle.

Conversions are built on :class:`scipy.spatial.transform.Rotation`; this module only adds
batch shapes ``(...)`` and the conventions' angle ranges.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numba import njit
from scipy.spatial.transform import Rotation

from .errors import InputError, NotARotationError

#: Largest accepted ``max |R^T R - I|`` and ``|det R - 1|`` for an input rotation matrix.
ROTATION_TOLERANCE = 1e-6


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles (rad) to (-pi, pi]."""
    a = np.asarray(angle, dtype=float)
    out = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    return out


def rotation_from_euler(psi, theta, phi) -> np.ndarray:
    """Rotation matrices ``R = Rz(psi) Rx(theta) Rz(phi)`` (intrinsic ZXZ).

    Parameters
    ----------
    psi, theta, phi : array_like, broadcastable to a common shape (...)
        Euler angles (rad).

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    psi, theta, phi = np.broadcast_arrays(
        np.asarray(psi, float), np.asarray(theta, float), np.asarray(phi, float)
    )
    for name, a in (("psi", psi), ("theta", theta), ("phi", phi)):
        _require_finite(a, name)
    angles = np.stack([psi, theta, phi], axis=-1)
    flat = angles.reshape(-1, 3)
    if flat.shape[0] == 0:
        return np.empty(angles.shape[:-1] + (3, 3))
    mats = Rotation.from_euler("ZXZ", flat).as_matrix()
    return mats.reshape(angles.shape[:-1] + (3, 3))


def euler_from_rotation(R) -> np.ndarray:
    """ZXZ Euler angles ``(psi, theta, phi)`` of rotation matrices.

    ``theta`` is in [0, pi], ``psi`` and ``phi`` in (-pi, pi]. At ``theta = 0`` or ``pi``
    (gimbal lock) only ``psi + phi`` (or ``psi - phi``) is defined; ``phi`` is then set to 0.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)

    Returns
    -------
    ndarray, shape (..., 3)
        ``[..., 0] = psi``, ``[..., 1] = theta``, ``[..., 2] = phi`` (rad).
    """
    R = as_rotation(R)
    flat = R.reshape(-1, 3, 3)
    if flat.shape[0] == 0:
        return np.empty(R.shape[:-2] + (3,))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: documented above
        angles = Rotation.from_matrix(flat).as_euler("ZXZ")
    angles = wrap_angle(angles)
    return angles.reshape(R.shape[:-2] + (3,))


def quaternion_from_rotation(R) -> np.ndarray:
    """Unit quaternions ``(w, x, y, z)`` (scalar first, w >= 0) of rotations (..., 3, 3)."""
    R = as_rotation(R)
    flat = R.reshape(-1, 3, 3)
    if flat.shape[0] == 0:
        return np.empty(R.shape[:-2] + (4,))
    q = Rotation.from_matrix(flat).as_quat(canonical=True, scalar_first=True)
    return q.reshape(R.shape[:-2] + (4,))


def rotation_from_rotvec(rotvec) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from rotation vectors (..., 3) (rad)."""
    rv = np.asarray(rotvec, dtype=float)
    if rv.shape[-1:] != (3,):
        raise InputError(f"rotation vectors must have shape (..., 3), got {rv.shape}")
    _require_finite(rv, "rotation vectors")
    flat = rv.reshape(-1, 3)
    if flat.shape[0] == 0:
        return np.empty(rv.shape[:-1] + (3, 3))
    return Rotation.from_rotvec(flat).as_matrix().reshape(rv.shape[:-1] + (3, 3))


def geodesic_angle(R1, R2) -> np.ndarray:
    """The geodesic angle (rad, in [0, pi]) between rotations, ``2 arcsin(|R1 - R2|_F / sqrt 8)``.

    Accurate near zero, unlike ``arccos`` of the trace. Shapes broadcast: (..., 3, 3).
    """
    d = np.asarray(R1, dtype=float) - np.asarray(R2, dtype=float)
    norm = np.sqrt(np.sum(d * d, axis=(-2, -1)))
    return 2.0 * np.arcsin(np.minimum(norm / (2.0 * np.sqrt(2.0)), 1.0))


def _require_finite(a: np.ndarray, what: str) -> None:
    bad = ~np.isfinite(a)
    if bad.any():
        idx = np.argwhere(bad)[0]
        raise InputError(
            f"{what} must be finite: value {float(a[tuple(idx)])!r} at index "
            f"{tuple(int(i) for i in idx)}"
        )


def as_rotation(R, tolerance: float = ROTATION_TOLERANCE) -> np.ndarray:
    """Check that ``R`` is a batch of proper rotation matrices and return it as floats.

    Raises
    ------
    InputError
        If the shape is not (..., 3, 3) or a value is not finite.
    NotARotationError
        If a matrix is not orthonormal with determinant +1 within ``tolerance``; the message
        names the first offending index.
    """
    R = np.asarray(R, dtype=float)
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise InputError(f"rotation matrices must have shape (..., 3, 3), got {R.shape}")
    _require_finite(R, "rotation matrices")
    gram = np.einsum("...ki,...kj->...ij", R, R) - np.eye(3)
    ortho = np.max(np.abs(gram), axis=(-2, -1))
    det = np.linalg.det(R) if R.size else np.empty(R.shape[:-2])
    bad = (ortho > tolerance) | (np.abs(det - 1.0) > tolerance)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0]) if R.ndim > 2 else ()
        raise NotARotationError(
            f"matrix at index {idx} is not a proper rotation: max|R^T R - I| = "
            f"{ortho[idx]:.3g}, det = {det[idx]:.6g} (tolerance {tolerance:g})"
        )
    return R


def euler_quaternion_fast(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ZXZ Euler angles (n, 3) and scalar-first canonical quaternions (n, 4) of trusted
    rotation matrices (n, 3, 3), without checks.

    For latency-bound paths (``spmkin stream``): scipy's ``Rotation.from_matrix`` costs about
    75 us per call here, more than the whole per-sample budget. The Euler angles follow the
    conventions' explicit inverse (phi = 0 at gimbal lock, as scipy does); the quaternion is
    Shepperd's method. Both are tested against scipy.
    """
    R = np.ascontiguousarray(R, dtype=float)
    euler = np.empty((R.shape[0], 3))
    quat = np.empty((R.shape[0], 4))
    euler_quaternion_kernel(R, euler, quat)
    return euler, quat


@njit(cache=True)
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


