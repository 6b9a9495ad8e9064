"""The paper's ZXZ Euler angles: ``R = Rz(psi) Rx(theta) Rz(phi)`` (intrinsic ZXZ, scipy's
``"ZXZ"``), with ``theta`` in [0, pi] and ``psi``, ``phi`` in (-pi, pi]; at gimbal lock
(``theta = 0`` or ``pi``) ``phi = 0``. The default orientation representation of spmkin.
"""

from __future__ import annotations

import warnings

import numpy as np

from .._kernels.rotations import euler_quaternion_kernel
from ..boundary import as_real_array, require_finite
from ..errors import InputError
from .checks import as_rotation


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles (rad) to (-pi, pi].

    A non-finite angle (NaN, +-inf: there is no wrapped value) or any other bad input raises
    :class:`~spmkin.errors.InputError` naming the index.

    Examples
    --------
    >>> float(wrap_angle(3 * np.pi / 2))
    -1.5707963267948966
    >>> wrap_angle([0.0, np.inf])
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected angle finite, got inf at index (1,)
    """
    a = as_real_array(angle, "angle")
    require_finite(a, "angle")
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def rotation_from_euler(psi, theta, phi) -> np.ndarray:
    """Rotation matrices ``R = Rz(psi) Rx(theta) Rz(phi)`` (intrinsic ZXZ).

    Parameters
    ----------
    psi, theta, phi : array_like, broadcastable to a common shape (...)
        Euler angles (rad).

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> np.allclose(rotation_from_euler(0.0, 0.0, 0.0), np.eye(3))
    True
    >>> from scipy.spatial.transform import Rotation
    >>> bool(np.allclose(rotation_from_euler(0.1, 0.2, 0.3),
    ...                  Rotation.from_euler("ZXZ", [0.1, 0.2, 0.3]).as_matrix(), atol=1e-15))
    True
    """
    arrays = [as_real_array(v, name) for name, v in (("psi", psi), ("theta", theta),
                                                     ("phi", phi))]
    try:
        psi, theta, phi = np.broadcast_arrays(*arrays)
    except ValueError:
        raise InputError("Expected psi, theta, phi of broadcastable shapes, got shapes "
                         f"{', '.join(str(a.shape) for a in arrays)}") from None
    for name, a in (("psi", psi), ("theta", theta), ("phi", phi)):
        require_finite(a, name)
    # the product Rz(psi) Rx(theta) Rz(phi) written out (scipy's from_euler goes through
    # quaternions: the same matrices within 1e-15, 30x slower on the 200 000 rows of spmkin ik)
    ca, sa = np.cos(psi), np.sin(psi)
    cb, sb = np.cos(theta), np.sin(theta)
    cc, sc = np.cos(phi), np.sin(phi)
    R = np.empty(np.shape(psi) + (3, 3))
    R[..., 0, 0] = ca * cc - sa * cb * sc
    R[..., 0, 1] = -ca * sc - sa * cb * cc
    R[..., 0, 2] = sa * sb
    R[..., 1, 0] = sa * cc + ca * cb * sc
    R[..., 1, 1] = ca * cb * cc - sa * sc
    R[..., 1, 2] = -ca * sb
    R[..., 2, 0] = sb * sc
    R[..., 2, 1] = sb * cc
    R[..., 2, 2] = cb
    return R


def euler_from_rotation(R, *, check: bool = True) -> np.ndarray:
    """ZXZ Euler angles ``(psi, theta, phi)`` of rotation matrices.

    ``theta`` is in [0, pi], ``psi`` and ``phi`` in (-pi, pi]. At ``theta = 0`` or ``pi``
    (gimbal lock) only ``psi + phi`` (or ``psi - phi``) is defined; ``phi`` is then set to 0.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
    check : bool, default True
        False for matrices known to be rotations (a solver's output): skips the
        orthonormality test of :func:`~spmkin.rotations.as_rotation` (about 1 us a matrix).

    Returns
    -------
    ndarray, shape (..., 3)
        ``[..., 0] = psi``, ``[..., 1] = theta``, ``[..., 2] = phi`` (rad).

    Examples
    --------
    >>> np.round(euler_from_rotation(rotation_from_euler(0.1, 0.2, 0.3)), 12)
    array([0.1, 0.2, 0.3])
    """
    R = as_rotation(R, check=check)
    flat = R.reshape(-1, 3, 3)
    if flat.shape[0] == 0:
        return np.empty(R.shape[:-2] + (3,))
    from scipy.spatial.transform import Rotation  # on first use (0.2-0.6 s of start-up)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: documented above
        angles = Rotation.from_matrix(flat).as_euler("ZXZ")
    angles = wrap_angle(angles)
    return angles.reshape(R.shape[:-2] + (3,))


def euler_quaternion_fast(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ZXZ Euler angles (n, 3) and scalar-first canonical quaternions (n, 4) of trusted
    rotation matrices (n, 3, 3), without checks.

    For latency-bound paths (``spmkin stream``): scipy's ``Rotation.from_matrix`` costs about
    75 us per call here, more than the whole per-sample budget. The Euler angles follow the
    conventions' explicit inverse (phi = 0 at gimbal lock, as scipy does); the quaternion is
    Shepperd's method. Both are tested against scipy.

    Examples
    --------
    >>> euler, quat = euler_quaternion_fast(rotation_from_euler(0.1, 0.2, 0.3)[None])
    >>> np.round(euler, 12), np.round(quat, 6)
    (array([[0.1, 0.2, 0.3]]), array([[ 0.97517 ,  0.099335, -0.009967,  0.197677]]))
    """
    R = np.ascontiguousarray(R, dtype=float)
    euler = np.empty((R.shape[0], 3))
    quat = np.empty((R.shape[0], 4))
    euler_quaternion_kernel(R, euler, quat)
    return euler, quat
