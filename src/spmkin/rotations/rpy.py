"""Roll, pitch and yaw: rotations about x, y and z, named as scipy's ``Rotation.from_euler``.

- extrinsic ``"xyz"`` (the default; the ROS and URDF ``rpy``, fixed axes):
  ``R = Rz(yaw) Ry(pitch) Rx(roll)``: roll about the base's x first, then pitch about the
  base's y, then yaw about the base's z;
- intrinsic ``"XYZ"`` (moving axes): ``R = Rx(roll) Ry(pitch) Rz(yaw)``.

Angles in rad. :func:`rpy_from_rotation` returns roll and yaw in (-pi, pi] and pitch in
[-pi/2, pi/2]; at gimbal lock (``|pitch| = pi/2``) only a sum or difference of roll and yaw is
defined, and yaw (the third angle returned) is set to 0, as scipy does, in both sequences.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..boundary import as_real_array, require_finite
from ..errors import InputError
from .checks import as_rotation
from .zxz import wrap_angle


def _seq(extrinsic: bool) -> str:
    if not isinstance(extrinsic, bool | np.bool_):
        raise InputError(f"Expected extrinsic as True or False, got {extrinsic!r}")
    return "xyz" if extrinsic else "XYZ"


def rotation_from_rpy(roll, pitch, yaw, extrinsic: bool = True) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of roll, pitch, yaw (rad, broadcastable shapes (...)).

    ``extrinsic=True`` (default, scipy ``"xyz"``): ``Rz(yaw) Ry(pitch) Rx(roll)``;
    ``extrinsic=False`` (scipy ``"XYZ"``): ``Rx(roll) Ry(pitch) Rz(yaw)``.

    Examples
    --------
    >>> np.round(rotation_from_rpy(0.0, 0.0, np.pi / 2), 12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    seq = _seq(extrinsic)
    arrays = [as_real_array(v, name) for name, v in (("roll", roll), ("pitch", pitch),
                                                     ("yaw", yaw))]
    try:
        parts = np.broadcast_arrays(*arrays)
    except ValueError:
        raise InputError("Expected roll, pitch, yaw of broadcastable shapes, got shapes "
                         f"{', '.join(str(a.shape) for a in arrays)}") from None
    for name, a in zip(("roll", "pitch", "yaw"), parts, strict=True):
        require_finite(a, name)
    angles = np.stack(parts, axis=-1)
    flat = angles.reshape(-1, 3)
    if flat.shape[0] == 0:
        return np.empty(angles.shape[:-1] + (3, 3))
    from scipy.spatial.transform import Rotation  # on first use (start-up)

    return Rotation.from_euler(seq, flat).as_matrix().reshape(angles.shape[:-1] + (3, 3))


def rpy_from_rotation(R, extrinsic: bool = True, *, check: bool = True) -> np.ndarray:
    """``(roll, pitch, yaw)`` (..., 3) rad of rotation matrices (..., 3, 3); the inverse of
    :func:`rotation_from_rpy` with the same ``extrinsic``.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
    extrinsic : bool, default True
    check : bool, default True
        False for matrices known to be rotations (a solver's output): skips the
        orthonormality test of :func:`~spmkin.rotations.as_rotation` (about 1 us a matrix).

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> np.round(rpy_from_rotation(rotation_from_rpy(0.1, -0.2, 0.3)), 12)
    array([ 0.1, -0.2,  0.3])
    >>> np.round(rpy_from_rotation(rotation_from_rpy(0.1, -0.2, 0.3, extrinsic=False),
    ...                            extrinsic=False), 12)
    array([ 0.1, -0.2,  0.3])
    """
    seq = _seq(extrinsic)
    R = as_rotation(R, check=check)
    flat = R.reshape(-1, 3, 3)
    if flat.shape[0] == 0:
        return np.empty(R.shape[:-2] + (3,))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: documented above
        from scipy.spatial.transform import Rotation  # on first use (start-up)

        angles = Rotation.from_matrix(flat).as_euler(seq)
    return wrap_angle(angles).reshape(R.shape[:-2] + (3,))
