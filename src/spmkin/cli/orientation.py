"""The ``--orientation`` and ``--covariance`` options of ``ik``, ``fk`` and ``stream``: how an
orientation is written in a CSV file (its columns, named in the header) and read back.

- ``zxz-deg``: ``psi, theta, phi``, the paper's ZXZ Euler angles (deg; the default);
- ``rpy-deg``: ``roll, pitch, yaw`` (deg), extrinsic ``xyz`` as ROS/URDF:
  ``R = Rz(yaw) Ry(pitch) Rx(roll)``;
- ``quat-wxyz``: ``qw, qx, qy, qz``; ``quat-xyzw``: ``qx, qy, qz, qw`` (ROS order); unit
  quaternions, read normalised within :data:`spmkin.rotations.QUATERNION_TOLERANCE`;
- ``matrix``: ``r11 .. r33``, the rotation matrix row by row.

``--covariance`` adds the six unique entries of the 3x3 covariance in {B} (rad^2) as
``cov_xx, cov_xy, cov_xz, cov_yy, cov_yz, cov_zz`` (the row-major upper triangle, the order of
``sensor_msgs/Imu.orientation_covariance``).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..rotations import (
    as_quaternion,
    as_rotation,
    euler_from_rotation,
    quaternion_from_rotation,
    rotation_from_euler,
    rotation_from_quaternion,
    rotation_from_rpy,
    rpy_from_rotation,
)
from ..stream.sinks import COV_FIELDS, COV_INDEX, ORIENTATIONS
from .args import add_orientation_option

DEFAULT = "zxz-deg"
__all__ = ["COV_FIELDS", "DEFAULT", "ORIENTATIONS", "add_orientation_option",
           "columns_from_rotations", "covariance_six", "rotations_from_columns"]


def rotations_from_columns(values: np.ndarray, orientation: str,
                           rows: np.ndarray | None = None) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of the columns (n, k) of ``orientation`` (angles in deg);
    a bad value raises :class:`~spmkin.errors.InputError` naming the data row (``rows`` gives
    the row number of each value row).

    Examples
    --------
    >>> R = rotations_from_columns(np.array([[0.0, 0.0, 90.0]]), "rpy-deg")
    >>> np.round(R[0], 12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    >>> rotations_from_columns(np.array([[0.0, 0.0, 0.0, 2.0]]), "quat-xyzw")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected qx, qy, qz, qw as a unit quaternion ... in row 0
    """
    values = np.asarray(values, dtype=float)
    rows = np.arange(len(values)) if rows is None else np.asarray(rows)
    names = ", ".join(ORIENTATIONS[orientation])
    if orientation == "zxz-deg":
        rad = np.radians(values)
        return rotation_from_euler(rad[:, 0], rad[:, 1], rad[:, 2])
    if orientation == "rpy-deg":
        rad = np.radians(values)
        return rotation_from_rpy(rad[:, 0], rad[:, 1], rad[:, 2])
    if orientation in ("quat-wxyz", "quat-xyzw"):
        first = orientation == "quat-wxyz"
        try:
            as_quaternion(values, scalar_first=first)
        except InputError:
            norm = np.linalg.norm(values, axis=1)
            k = int(np.flatnonzero(~(np.abs(norm - 1.0) <= 1e-4))[0])
            raise InputError(f"Expected {names} as a unit quaternion (| |q| - 1 | <= 0.0001), "
                             f"got |q| = {norm[k]:.6g} in row {int(rows[k])}") from None
        return rotation_from_quaternion(values, scalar_first=first)
    if orientation == "matrix":
        R = values.reshape(-1, 3, 3)
        try:
            return as_rotation(R, name="r11..r33")
        except InputError as exc:
            raise InputError(f"{exc} (index = data row)") from None
    raise InputError(f"Expected --orientation as one of {', '.join(ORIENTATIONS)}, got "
                     f"{orientation!r}")


def columns_from_rotations(R: np.ndarray, orientation: str, *, check: bool = True
                           ) -> np.ndarray:
    """The columns (n, k) of ``orientation`` of rotations (n, 3, 3) (angles in deg); ``check``
    False for a solver's own rotations (no orthonormality test, as in
    :func:`~spmkin.rotations.as_rotation`).

    Examples
    --------
    >>> columns_from_rotations(np.eye(3)[None], "quat-xyzw").tolist()
    [[0.0, 0.0, 0.0, 1.0]]
    """
    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    if orientation == "zxz-deg":
        return np.degrees(euler_from_rotation(R, check=check))
    if orientation == "rpy-deg":
        return np.degrees(rpy_from_rotation(R, check=check))
    if orientation == "quat-wxyz":
        return quaternion_from_rotation(R, check=check)
    if orientation == "quat-xyzw":
        return quaternion_from_rotation(R, scalar_first=False, check=check)
    if orientation == "matrix":
        return R.reshape(-1, 9).copy()
    raise InputError(f"Expected --orientation as one of {', '.join(ORIENTATIONS)}, got "
                     f"{orientation!r}")


def covariance_six(cov: np.ndarray) -> np.ndarray:
    """The six unique entries (n, 6) of covariances (n, 3, 3), in the order of
    :data:`COV_FIELDS`.

    Examples
    --------
    >>> covariance_six(np.arange(9.0).reshape(1, 3, 3)).tolist()
    [[0.0, 1.0, 2.0, 4.0, 5.0, 8.0]]
    """
    return np.asarray(cov, dtype=float).reshape(-1, 9)[:, list(COV_INDEX)]
