"""Unit quaternions in both orders: scalar first ``(w, x, y, z)`` (spmkin's records, scipy's
``scalar_first=True``) and scalar last ``(x, y, z, w)`` (ROS ``geometry_msgs/Quaternion``,
scipy's default, Pollen's Orbita3d API).

A quaternion ``q = (w, v)`` with ``|q| = 1`` is the rotation
``R = (w^2 - v.v) I + 2 v v^T + 2 w [v]_x``; ``q`` and ``-q`` are the same rotation, and
:func:`quaternion_from_rotation` returns the canonical one (``w >= 0``; at ``w = 0`` the first
nonzero of ``x, y, z`` positive, as scipy's ``canonical=True``).

:func:`rotation_from_quaternion` normalises its input, but only within a bound: a quaternion
whose norm differs from 1 by more than :data:`QUATERNION_TOLERANCE` (default 1e-4: a
quaternion typed with four decimals, or one stored in float32, passes; a zero quaternion, or
Euler angles passed as a quaternion, do not) is refused with
:class:`~spmkin.errors.InputError` naming the index.
"""

from __future__ import annotations

import numpy as np

from ..boundary import as_positive, as_real_array, require_finite
from ..errors import InputError
from .checks import as_rotation

#: Largest accepted ``| |q| - 1 |`` of a quaternion given as an orientation.
QUATERNION_TOLERANCE = 1e-4


def quaternion_from_rotation(R, scalar_first: bool = True, *, check: bool = True) -> np.ndarray:
    """Unit quaternions of rotations (..., 3, 3): ``(w, x, y, z)`` (``scalar_first``, the
    default) or ``(x, y, z, w)``; canonical (``w >= 0``).

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Rotation matrices (checked by :func:`~spmkin.rotations.as_rotation`).
    scalar_first : bool, default True
        ``(w, x, y, z)`` when True, ``(x, y, z, w)`` (ROS order) when False.
    check : bool, default True
        False for matrices known to be rotations (a solver's output): skips the
        orthonormality test of :func:`~spmkin.rotations.as_rotation` (about 1 us a matrix).

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------
    >>> quaternion_from_rotation(np.eye(3))
    array([1., 0., 0., 0.])
    >>> quaternion_from_rotation(np.diag([1.0, -1.0, -1.0]), scalar_first=False)
    array([1., 0., 0., 0.])
    """
    R = as_rotation(R, check=check)
    flat = R.reshape(-1, 3, 3)
    if flat.shape[0] == 0:
        return np.empty(R.shape[:-2] + (4,))
    from scipy.spatial.transform import Rotation  # on first use (start-up)

    q = Rotation.from_matrix(flat).as_quat(canonical=True, scalar_first=bool(scalar_first))
    return q.reshape(R.shape[:-2] + (4,))


def as_quaternion(q, scalar_first: bool = True, tolerance: float = QUATERNION_TOLERANCE,
                  name: str = "q") -> np.ndarray:
    """``q`` (..., 4) checked (real, finite, ``| |q| - 1 | <= tolerance``) and normalised, in
    the order given.

    Examples
    --------
    >>> as_quaternion([0.7071, 0.0, 0.0, 0.7071]).round(6)
    array([0.707107, 0.      , 0.      , 0.707107])
    >>> as_quaternion([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected q as unit quaternions ... got |q| = 0 at index (1,)
    """
    arr = as_real_array(q, name)
    if arr.shape[-1:] != (4,):
        order = "(w, x, y, z)" if scalar_first else "(x, y, z, w)"
        raise InputError(f"Expected {name} as quaternions {order} of shape (..., 4), got shape "
                         f"{arr.shape}")
    tol = as_positive(tolerance, "tolerance")
    with np.errstate(over="ignore"):
        require_finite(arr, name)
        norm = np.sqrt(np.einsum("...i,...i->...", arr, arr))
    bad = ~(np.abs(norm - 1.0) <= tol)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0]) if arr.ndim > 1 else ()
        raise InputError(f"Expected {name} as unit quaternions (| |q| - 1 | <= {tol:g}), got "
                         f"|q| = {float(norm[idx]):.6g} at index {idx}")
    return arr / norm[..., None]


def rotation_from_quaternion(q, scalar_first: bool = True,
                             tolerance: float = QUATERNION_TOLERANCE) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4), ``(w, x, y, z)`` when
    ``scalar_first`` (the default), else ``(x, y, z, w)``.

    The quaternion is normalised first; one whose norm is off 1 by more than ``tolerance``
    raises :class:`~spmkin.errors.InputError` (see the module).

    Examples
    --------
    >>> R = rotation_from_quaternion([0.0, 0.0, 0.0, 1.0])  # 180 deg about z
    >>> np.round(R, 12) + 0.0
    array([[-1.,  0.,  0.],
           [ 0., -1.,  0.],
           [ 0.,  0.,  1.]])
    >>> np.allclose(rotation_from_quaternion([0.0, 0.0, 1.0, 0.0], scalar_first=False), R)
    True
    """
    unit = as_quaternion(q, scalar_first, tolerance)
    flat = unit.reshape(-1, 4)
    if flat.shape[0] == 0:
        return np.empty(unit.shape[:-1] + (3, 3))
    from scipy.spatial.transform import Rotation  # on first use (start-up)

    mats = Rotation.from_quat(flat, scalar_first=bool(scalar_first)).as_matrix()
    return mats.reshape(unit.shape[:-1] + (3, 3))
