"""spmkin: kinematics of 3-RRR spherical parallel manipulators.

Radians everywhere; conventions in ``docs/CONVENTIONS.md``. Importing compiles nothing and
loads nothing but the version: every public name (``spmkin.forward_kinematics``, ``from spmkin
import Design``) is imported from its module on first use (PEP 562 ``__getattr__``), so that
the command line starts without numpy, scipy or numba. The numba kernels compile (or load
from their on-disk cache) on first call.

Examples
--------
>>> import spmkin
>>> spmkin.forward_kinematics.__module__
'spmkin.forward'
>>> "Design" in dir(spmkin)
True
"""

from __future__ import annotations

import importlib

from ._version import __version__

TYPE_CHECKING = False  # (typing.TYPE_CHECKING without importing typing at start-up)
if TYPE_CHECKING:  # the names as a type checker sees them (imported lazily at run time)
    from typing import Any

    from . import calibration, export, fusion, haptics, statics, status, unwrap, workspace
    from .calibration import Calibration, calibrate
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
    from .haptics import Renderer, RenderStep, Spring, VelocityEstimator, Wall
    from .inverse import (
        ContinuousIK,
        IKSolution,
        all_working_modes,
        inverse_kinematics,
        nearest_turn,
        unwrap_turns,
    )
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
    from .statics import (
        actuated_rates,
        angular_velocity,
        gravity_torques,
        joint_rates,
        motor_torques,
        platform_torque,
        torque_capacity,
    )
    from .status import Status
    from .workspace import nearest_reachable, reachable, workspace_boundary

#: the module of each public name (None: the name is a submodule of spmkin)
_MODULE_OF: dict[str, str | None] = {
    "calibration": None,
    "fusion": None,
    "status": None,
    "unwrap": None,
    "workspace": None,
    "export": None,
    "haptics": None,
    "statics": None,
    "PRESETS": 'design',
    "Design": 'design',
    "JointLimits": 'design',
    "Legs": 'design',
    "DesignError": 'errors',
    "InputError": 'errors',
    "NotARotationError": 'errors',
    "SpmkinError": 'errors',
    "UnknownSensorError": 'errors',
    "UnreachableError": 'errors',
    "FKSolution": 'forward',
    "NearestMode": 'forward',
    "eliminant": 'forward',
    "forward_kinematics": 'forward',
    "Estimate": 'fusion',
    "Tracker": 'fusion',
    "crb": 'fusion',
    "estimate": 'fusion',
    "safe_sensors": 'fusion',
    "Renderer": 'haptics',
    "RenderStep": 'haptics',
    "Spring": 'haptics',
    "VelocityEstimator": 'haptics',
    "Wall": 'haptics',
    "ContinuousIK": 'inverse',
    "IKSolution": 'inverse',
    "all_working_modes": 'inverse',
    "inverse_kinematics": 'inverse',
    "nearest_turn": 'inverse',
    "unwrap_turns": 'inverse',
    "JacobianResult": 'jacobians',
    "dexterity": 'jacobians',
    "jacobian": 'jacobians',
    "joint_axes": 'jacobians',
    "parallel_dexterity": 'jacobians',
    "serial_measure": 'jacobians',
    "velocity_analysis": 'jacobians',
    "velocity_matrices": 'jacobians',
    "RedundantFKSolution": 'redundant',
    "forward_kinematics_redundant": 'redundant',
    "euler_from_rotation": 'rotations',
    "geodesic_angle": 'rotations',
    "quaternion_from_rotation": 'rotations',
    "rotation_from_euler": 'rotations',
    "rotation_from_quaternion": 'rotations',
    "rotation_from_rotvec": 'rotations',
    "rotation_from_rpy": 'rotations',
    "rotvec_from_rotation": 'rotations',
    "rpy_from_rotation": 'rotations',
    "wrap_angle": 'rotations',
    "ACTUATED": 'sensors',
    "ALL_SENSORS": 'sensors',
    "PASSIVE": 'sensors',
    "joints_from_readings": 'sensors',
    "readings_from_joints": 'sensors',
    "actuated_rates": 'statics',
    "angular_velocity": 'statics',
    "gravity_torques": 'statics',
    "joint_rates": 'statics',
    "motor_torques": 'statics',
    "platform_torque": 'statics',
    "torque_capacity": 'statics',
    "Status": 'status',
    "nearest_reachable": 'workspace',
    "reachable": 'workspace',
    "workspace_boundary": 'workspace',
    "calibrate": 'calibration',
    "Calibration": 'calibration',
}

__all__ = [
    "rotation_from_quaternion", "rotation_from_rpy", "rotvec_from_rotation",
    "rpy_from_rotation", "__version__", "ACTUATED", "ALL_SENSORS", "Calibration", "calibrate",
    "calibration", "Design", "JointLimits", "Legs", "Status", "status", "JacobianResult",
    "velocity_analysis", "unwrap", "joints_from_readings", "readings_from_joints",
    "DesignError", "Estimate", "FKSolution", "IKSolution", "InputError", "NearestMode",
    "NotARotationError", "PASSIVE", "PRESETS", "RedundantFKSolution", "SpmkinError", "Tracker",
    "UnknownSensorError", "UnreachableError", "all_working_modes", "crb", "dexterity",
    "eliminant", "estimate", "euler_from_rotation", "forward_kinematics",
    "forward_kinematics_redundant", "fusion", "geodesic_angle", "inverse_kinematics",
    "jacobian", "joint_axes", "parallel_dexterity", "quaternion_from_rotation",
    "rotation_from_euler", "rotation_from_rotvec", "safe_sensors", "serial_measure",
    "velocity_matrices", "wrap_angle", "haptics", "statics", "Renderer", "RenderStep",
    "Spring", "VelocityEstimator", "Wall", "actuated_rates", "angular_velocity",
    "gravity_torques", "joint_rates", "motor_torques", "platform_torque", "torque_capacity",
    "ContinuousIK", "nearest_turn", "unwrap_turns", "workspace", "reachable",
    "nearest_reachable", "workspace_boundary", "export",
]


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first use (and keep it: later uses are a
    plain attribute)."""
    try:
        module = _MODULE_OF[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    if module is None:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
