"""Unlimited yaw: a continuous rotation angle about a design's symmetry axis.

A coaxial SPM (Orbita3d) turns without limit about its axis ``z_c``: a tracker must report the
yaw as a continuous (unwrapped) angle, with no jump at +-180 deg. The yaw of an orientation
``R`` is its *twist* about ``z_c`` in the swing-twist decomposition ``R = R_swing @ R_twist``,
``R_twist = Rot(z_c, yaw)``, ``R_swing`` a rotation about an axis orthogonal to ``z_c``: with
the unit quaternion ``(w, x)`` of ``R``, ``yaw = 2 atan2(x . z_c, w)`` (wrapped to (-pi, pi]).
It is defined everywhere except where the swing is a half-turn (``w = x . z_c = 0``: the
platform upside down, far outside any SPM's workspace).

:class:`YawUnwrapper` accumulates the wrapped yaw of successive samples into a continuous
angle: ``yaw_t = yaw_{t-1} + wrap(twist_t - twist_{t-1})``; valid as long as the platform turns
by less than 180 deg about the axis between two samples.

Examples
--------
>>> import numpy as np
>>> from scipy.spatial.transform import Rotation
>>> u = YawUnwrapper(np.array([0.0, 0.0, 1.0]))
>>> [round(float(np.degrees(u.update(Rotation.from_euler("z", a, degrees=True).as_matrix()))))
...  for a in (170, -170, -100, 0, 100)]
[170, 190, 260, 360, 460]
"""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError
from .rotations import as_real_array, as_rotation


def twist_angle(R, axis) -> np.ndarray:
    """The twist (yaw) of rotations ``R`` (..., 3, 3) about the unit ``axis`` (3,), in (-pi, pi].

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.spatial.transform import Rotation
    >>> R = Rotation.from_euler("zx", [0.7, 0.2]).as_matrix()  # yaw, then a tilt
    >>> round(float(twist_angle(R, [0, 0, 1])), 12)
    0.7

    An unsolved sample (all NaN) gives NaN; a matrix that is no rotation is an error:

    >>> twist_angle(np.stack([R, np.full((3, 3), np.nan)]), [0, 0, 1]).round(12).tolist()
    [0.7, nan]
    >>> twist_angle(2 * R, [0, 0, 1])
    Traceback (most recent call last):
    ...
    spmkin.errors.NotARotationError: ...
    """
    R = as_real_array(R, "R")
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise InputError(f"Expected R as rotation matrices of shape (..., 3, 3), got shape "
                         f"{R.shape}")
    solved = ~np.isnan(R).all(axis=(-2, -1))  # an all-NaN matrix: an unsolved sample
    if solved.any():  # the others must be rotations (scipy would orthonormalise anything)
        as_rotation(np.where(solved[..., None, None], R, np.eye(3)), name="R")
    a = as_real_array(axis, "axis")
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) == 0:
        raise InputError(f"Expected axis as a finite non-zero 3-vector, got {axis!r}")
    a = a / np.linalg.norm(a)
    # the unit quaternion (w, x) by scipy's robust extraction (also at a half-turn, where
    # 1 + trace and R - R^T both vanish)
    flat = np.where(solved[..., None, None], R, np.eye(3)).reshape(-1, 3, 3)
    from scipy.spatial.transform import Rotation  # on first use (start-up)

    q = Rotation.from_matrix(flat).as_quat(scalar_first=True).reshape(R.shape[:-2] + (4,))
    yaw = 2.0 * np.arctan2(q[..., 1:] @ a, q[..., 0])
    return np.where(solved, np.arctan2(np.sin(yaw), np.cos(yaw)), np.nan)


class YawUnwrapper:
    """Accumulate the twist about ``axis`` of successive orientations into a continuous angle.

    Parameters
    ----------
    axis : (3,) array_like
        The symmetry axis (``design.symmetry_axis``).

    Examples
    --------
    >>> import numpy as np
    >>> u = YawUnwrapper([0, 0, 1])
    >>> u.update(np.eye(3))
    0.0
    """

    def __init__(self, axis) -> None:
        self.axis = np.asarray(axis, dtype=float)
        twist_angle(np.eye(3), self.axis)  # validates the axis
        self._last: float | None = None
        self._total = 0.0

    def update(self, R) -> float:
        """The unwrapped yaw (rad) after orientation ``R`` (3, 3); NaN in, NaN out (the state
        is kept, so the next valid sample continues from the last valid one).

        Examples
        --------
        On Orbita3d, about its symmetry axis: a quarter turn, then past +-180 deg without a jump.

        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("orbita3d")
        >>> u = YawUnwrapper(d.symmetry_axis)
        >>> [round(float(np.degrees(u.update(d.central_rotation(np.radians(a))))), 6) + 0.0
        ...  for a in (90, 175, -175, -90)]
        [90.0, 175.0, 185.0, 270.0]
        >>> import math
        >>> math.isnan(u.update(np.full((3, 3), np.nan)))
        True
        >>> round(float(np.degrees(u.update(d.central_rotation(np.radians(-10))))), 6) + 0.0
        350.0
        """
        R = np.asarray(R, dtype=float)
        if R.shape != (3, 3):
            raise InputError(f"Expected R of shape (3, 3), got {R.shape}")
        if not np.all(np.isfinite(R)):  # an unsolved sample
            return math.nan
        t = float(twist_angle(R, self.axis))  # a matrix that is no rotation is an error
        if self._last is None:
            self._total = t
        else:
            d = t - self._last
            self._total += math.atan2(math.sin(d), math.cos(d))
        self._last = t
        return self._total

    def run(self, R) -> np.ndarray:
        """Unwrapped yaw (n,) along a sequence of orientations (n, 3, 3).

        Examples
        --------
        >>> import numpy as np
        >>> from scipy.spatial.transform import Rotation
        >>> yaw = np.radians(np.arange(0, 721, 30))
        >>> R = Rotation.from_euler("z", yaw[:, None]).as_matrix()
        >>> bool(np.allclose(YawUnwrapper([0, 0, 1]).run(R), yaw))
        True
        """
        return np.array([self.update(r) for r in np.asarray(R, dtype=float)])
