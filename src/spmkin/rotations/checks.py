"""Checks of rotation matrices: ``R`` of shape (..., 3, 3), finite, orthonormal with
determinant +1 within :data:`ROTATION_TOLERANCE` (``max |R^T R - I|`` and ``|det R - 1|``).
"""

from __future__ import annotations

import numpy as np

from ..boundary import as_real_array, require_finite
from ..errors import InputError, NotARotationError

#: Largest accepted ``max |R^T R - I|`` and ``|det R - 1|`` for an input rotation matrix.
ROTATION_TOLERANCE = 1e-6


def as_rotation(R, tolerance: float = ROTATION_TOLERANCE, name: str = "R", *,
                check: bool = True) -> np.ndarray:
    """Check that ``R`` is a batch of proper rotation matrices and return it as floats.

    With ``check`` False only the type and the shape are checked: for matrices known to be
    rotations (a solver's own output), as the orthonormality test costs about 1 us per matrix
    (0.2 s for the 200 000 rows of ``spmkin fk``).

    Raises
    ------
    InputError
        If ``R`` is not real numbers of shape (..., 3, 3) or a value is not finite.
    NotARotationError
        If a matrix is not orthonormal with determinant +1 within ``tolerance``; the message
        names the argument and the first offending index.

    Examples
    --------
    >>> as_rotation(np.eye(3)).shape
    (3, 3)
    >>> as_rotation(2 * np.eye(3), check=False)[0, 0]  # trusted: not tested
    np.float64(2.0)
    >>> as_rotation(2 * np.eye(3))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.NotARotationError: Expected R as a proper rotation matrix ... det = 8 ...
    """
    R = as_real_array(R, name)
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise InputError(f"Expected {name} as rotation matrices of shape (..., 3, 3), got "
                         f"shape {R.shape}")
    if not check:
        return R
    require_finite(R, name)
    with np.errstate(over="ignore", invalid="ignore"):  # a huge matrix: inf, refused below
        gram = np.einsum("...ki,...kj->...ij", R, R) - np.eye(3)
        ortho = np.max(np.abs(gram), axis=(-2, -1))
        det = np.linalg.det(R) if R.size else np.empty(R.shape[:-2])
    bad = ~((ortho <= tolerance) & (np.abs(det - 1.0) <= tolerance))  # NaN from inf: bad
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0]) if R.ndim > 2 else ()
        raise NotARotationError(
            f"Expected {name} as a proper rotation matrix (R^T R = I, det R = +1 within "
            f"{tolerance:g}), got max|R^T R - I| = {ortho[idx]:.3g}, det = {det[idx]:.6g} at "
            f"index {idx}"
        )
    return R
