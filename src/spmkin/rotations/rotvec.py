"""Rotation vectors ``v = angle * axis`` (rad): ``R = exp([v]_x)`` (Rodrigues), and back with
the angle in [0, pi].
"""

from __future__ import annotations

import math

import numpy as np

from ..boundary import as_real_array, require_finite
from ..errors import InputError
from .checks import as_rotation


def rotation_from_rotvec(rotvec) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from rotation vectors (..., 3) (rad).

    Any finite rotation vector gives a rotation (never NaN): tiny and denormal vectors give
    the identity to rounding, and a vector too long for its squared norm (above about 1e154)
    is rescaled before its length is taken. Its angle is then reduced modulo 2 pi by the exact
    argument reduction of the sine and cosine; beyond about 1e15 rad that angle is lost to the
    rounding of ``|rotvec|`` itself (one unit in the last place exceeds 0.1 rad), and the result
    is the well-defined, but arbitrary, rotation by the double-precision length.

    Examples
    --------
    >>> np.allclose(rotation_from_rotvec([0.0, 0.0, 0.0]), np.eye(3))
    True
    >>> np.allclose(rotation_from_rotvec([0.0, 0.0, 2 * np.pi + 0.25]),
    ...             rotation_from_rotvec([0.0, 0.0, 0.25]))
    True
    """
    rv = as_real_array(rotvec, "rotvec")
    if rv.shape[-1:] != (3,):
        raise InputError(f"Expected rotvec of shape (..., 3), got shape {rv.shape}")
    with np.errstate(over="ignore"):  # the fast check's sum may overflow for huge entries
        require_finite(rv, "rotvec")
    flat = rv.reshape(-1, 3)
    if flat.shape[0] == 0:
        return np.empty(rv.shape[:-1] + (3, 3))
    big = np.max(np.abs(flat), axis=-1) > _ROTVEC_RESCALE
    if big.any():  # |rotvec|^2 would overflow: the same rotations with angles in (-pi, pi]
        flat = flat.copy()
        for i in np.flatnonzero(big):
            flat[i] = _short_rotvec(flat[i])
    from scipy.spatial.transform import Rotation  # on first use (start-up)

    return Rotation.from_rotvec(flat).as_matrix().reshape(rv.shape[:-1] + (3, 3))


#: Above this largest component, the squared norm of a rotation vector could overflow.
_ROTVEC_RESCALE = 1e150


def _wrap_scalar(a: float) -> float:
    """``a`` in (-pi, pi] by libm's exact argument reduction (any finite double)."""
    return math.atan2(math.sin(a), math.cos(a))


def _short_rotvec(v: np.ndarray) -> np.ndarray:
    """The rotation vector of the rotation ``v`` (3,), with its angle in (-pi, pi]."""
    scale = float(np.max(np.abs(v)))
    axis = v / scale
    norm = float(np.sqrt(axis @ axis))  # in [1, sqrt 3]
    angle = scale * norm
    if math.isfinite(angle):
        angle = _wrap_scalar(angle)
    else:  # |v| beyond the largest double: 4 times its quarter
        angle = _wrap_scalar(4.0 * _wrap_scalar(scale / 4.0 * norm))
    return axis / norm * angle


def rotvec_from_rotation(R) -> np.ndarray:
    """Rotation vectors (..., 3) (rad, angle in [0, pi]) of rotation matrices (..., 3, 3).

    The inverse of :func:`rotation_from_rotvec` for angles below pi (at pi, ``v`` and ``-v``
    are the same rotation; either may come back). ``R`` is checked by
    :func:`~spmkin.rotations.as_rotation`.

    Examples
    --------
    >>> np.round(rotvec_from_rotation(rotation_from_rotvec([0.1, -0.2, 0.3])), 12)
    array([ 0.1, -0.2,  0.3])
    """
    R = as_rotation(R)
    flat = R.reshape(-1, 3, 3)
    if flat.shape[0] == 0:
        return np.empty(R.shape[:-2] + (3,))
    from scipy.spatial.transform import Rotation  # on first use (start-up)

    return Rotation.from_matrix(flat).as_rotvec().reshape(R.shape[:-2] + (3,))
