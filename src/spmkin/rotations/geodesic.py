"""The geodesic angle between rotations, ``2 arcsin(|R1 - R2|_F / sqrt 8)`` (the conventions'
error between orientations; accurate near zero, unlike ``arccos`` of the trace).
"""

from __future__ import annotations

import numpy as np

from .._kernels.rotations import geodesic
from ..boundary import as_real_array
from ..errors import InputError
from .checks import as_rotation


def geodesic_angle(R1, R2) -> np.ndarray:
    """The geodesic angle (rad, in [0, pi]) between rotations, ``2 arcsin(|R1 - R2|_F / sqrt 8)``.

    Accurate near zero, unlike ``arccos`` of the trace. Shapes broadcast: (..., 3, 3). Both
    arguments are checked like every rotation spmkin takes (:func:`as_rotation`): an infinite
    entry, a partly NaN matrix, or a matrix that is not a proper rotation (zeros, ``-I``, a
    scaled rotation) raises naming ``R1`` or ``R2`` and the index. A matrix that is entirely
    NaN is how a solver marks a sample it did not solve: its angle is NaN (so
    ``geodesic_angle(sol.R, R_true)`` works on a whole batch, NaN where not solved).

    Examples
    --------
    >>> from spmkin.rotations import rotation_from_rotvec
    >>> round(float(geodesic_angle(np.eye(3), rotation_from_rotvec([0.0, 0.0, 0.25]))), 12)
    0.25
    >>> geodesic_angle(np.stack([np.eye(3), np.full((3, 3), np.nan)]), np.eye(3))
    array([ 0., nan])
    >>> geodesic_angle(-np.eye(3), np.eye(3))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.NotARotationError: Expected R1 as a proper rotation matrix ... det = -1 ...
    """
    a, na = _rotation_or_unsolved(R1, "R1")
    b, nb = _rotation_or_unsolved(R2, "R2")
    try:
        shape = np.broadcast_shapes(a.shape, b.shape)
    except ValueError:
        raise InputError(f"Expected R1 and R2 of broadcastable shapes, got {a.shape} and "
                         f"{b.shape}") from None
    out = geodesic(a, b)
    unsolved = np.broadcast_to(na, shape[:-2]) | np.broadcast_to(nb, shape[:-2])
    if np.any(unsolved):
        out = np.where(unsolved, np.nan, out)
    return out


def _rotation_or_unsolved(R, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``R`` checked as rotations, where matrices that are entirely NaN (unsolved samples)
    stand for the identity; returns (checked array, mask of the unsolved ones)."""
    arr = as_real_array(R, name)
    if arr.ndim < 2 or arr.shape[-2:] != (3, 3):
        return as_rotation(arr, name=name), np.zeros((), bool)  # raises on the shape
    unsolved = np.all(np.isnan(arr), axis=(-2, -1))
    if np.any(unsolved):
        arr = np.where(unsolved[..., None, None], np.eye(3), arr)
    return as_rotation(arr, name=name), unsolved
