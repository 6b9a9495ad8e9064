"""Orientation representations, checks of rotations and the geodesic angle.

One module per representation (as pytransform3d's ``rotations``), each batch-first (shapes
(...)) with its inverse and typed errors, on :class:`scipy.spatial.transform.Rotation`:

- :mod:`.zxz`: the paper's ZXZ Euler angles (spmkin's default), the wrap to (-pi, pi], and
  the unchecked fast path of the stream;
- :mod:`.rpy`: roll-pitch-yaw, extrinsic ``"xyz"`` (ROS/URDF) and intrinsic ``"XYZ"``;
- :mod:`.quaternion`: unit quaternions, ``(w, x, y, z)`` or ``(x, y, z, w)``;
- :mod:`.rotvec`: rotation vectors;
- :mod:`.checks`: :func:`as_rotation`; :mod:`.geodesic`: the geodesic angle;
  :mod:`.samples`: a fixed uniform sample of SO(3).

The general input checks (:func:`as_real_array`, :func:`require_finite`, :func:`as_positive`)
live in :mod:`spmkin.boundary`; they are re-exported here for the callers that import them
from this room.

Examples
--------
>>> R = rotation_from_rpy(0.1, 0.2, 0.3)
>>> q = quaternion_from_rotation(R, scalar_first=False)
>>> float(geodesic_angle(rotation_from_quaternion(q, scalar_first=False), R)) < 1e-15
True
"""

from ..boundary import as_positive, as_real_array, describe, index_text, require_finite
from .checks import ROTATION_TOLERANCE, as_rotation
from .geodesic import geodesic_angle
from .quaternion import (
    QUATERNION_TOLERANCE,
    as_quaternion,
    quaternion_from_rotation,
    rotation_from_quaternion,
)
from .rotvec import rotation_from_rotvec, rotvec_from_rotation
from .rpy import rotation_from_rpy, rpy_from_rotation
from .samples import sample_rotations
from .zxz import euler_from_rotation, euler_quaternion_fast, rotation_from_euler, wrap_angle

__all__ = [
    "QUATERNION_TOLERANCE", "ROTATION_TOLERANCE", "as_positive", "as_quaternion",
    "as_real_array", "as_rotation", "describe", "euler_from_rotation", "euler_quaternion_fast",
    "geodesic_angle", "index_text", "quaternion_from_rotation", "require_finite",
    "rotation_from_euler", "rotation_from_quaternion", "rotation_from_rotvec",
    "rotation_from_rpy", "rotvec_from_rotation", "rpy_from_rotation", "sample_rotations",
    "wrap_angle",
]
