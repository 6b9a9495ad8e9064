"""spmkin: kinematics of 3-RRR spherical parallel manipulators.

Radians everywhere; conventions in ``docs/CONVENTIONS.md``. Importing compiles nothing: the
numba kernels compile (or load from their on-disk cache) on first use.
"""

from . import calibration, fusion, status, unwrap
from ._version import __version__
from .design import PRESETS, Design, JointLimits, Legs
from .errors import (
    DesignError,
    InputError,
    NotARotationError,
    SpmkinError,
    UnknownSensorError,
    UnreachableError,
)
from .forward import FKSolution, NearestMode, eliminant, forward_kinematics
from .fusion import Estimate, Tracker, crb, estimate, safe_sensors
from .inverse import IKSolution, all_working_modes, inverse_kinematics
from .jacobians import (
    JacobianResult,
    dexterity,
    jacobian,
    joint_axes,
    parallel_dexterity,
    serial_measure,
    velocity_analysis,
    velocity_matrices,
)
from .redundant import RedundantFKSolution, forward_kinematics_redundant
from .rotations import (
    euler_from_rotation,
    geodesic_angle,
    quaternion_from_rotation,
    rotation_from_euler,
    rotation_from_quaternion,
    rotation_from_rotvec,
    rotation_from_rpy,
    rotvec_from_rotation,
    rpy_from_rotation,
    wrap_angle,
)
from .sensors import (
    ACTUATED,
    ALL_SENSORS,
    PASSIVE,
    joints_from_readings,
    readings_from_joints,
)
from .status import Status

__all__ = [
    "rotation_from_quaternion", "rotation_from_rpy", "rotvec_from_rotation",
    "rpy_from_rotation",
    "__version__",
    "ACTUATED", "ALL_SENSORS", "Calibration", "calibrate", "calibration", "Design",
    "JointLimits", "Legs", "Status", "status", "JacobianResult", "velocity_analysis",
    "unwrap",
    "joints_from_readings", "readings_from_joints", "DesignError", "Estimate", "FKSolution",
    "IKSolution",
    "InputError", "NearestMode", "NotARotationError", "PASSIVE", "PRESETS",
    "RedundantFKSolution", "SpmkinError", "Tracker", "UnknownSensorError", "UnreachableError",
    "all_working_modes", "crb", "dexterity", "eliminant", "estimate", "euler_from_rotation",
    "forward_kinematics", "forward_kinematics_redundant", "fusion", "geodesic_angle",
    "inverse_kinematics", "jacobian", "joint_axes", "parallel_dexterity",
    "quaternion_from_rotation", "rotation_from_euler", "rotation_from_rotvec", "safe_sensors",
    "serial_measure", "velocity_matrices", "wrap_angle",
]


def __getattr__(name: str):
    # calibrate / Calibration load the calibration solver (and scipy.stats) on first use
    if name in ("calibrate", "Calibration"):
        return getattr(calibration, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
