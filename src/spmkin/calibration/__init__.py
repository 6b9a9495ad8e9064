"""Self-calibration of an SPM from its redundant sensors: the as-built geometry and encoder
offsets identified from the device's own readings (bundle adjustment), experiment design,
simulated devices and logs, reports, and the ``calibrate`` / ``simulate-log`` commands."""

from .model import ALL_PARAMETERS, GROUPS, Chart, resolve_parameters
from .simulate import AsBuilt, Log, device_frames, perturbed, random_poses, simulate_log
from .solve import Calibration, Direction, ParameterRow, calibrate, information

__all__ = ["ALL_PARAMETERS", "AsBuilt", "Calibration", "Chart", "Direction", "GROUPS", "Log",
           "ParameterRow", "calibrate", "device_frames", "information", "perturbed",
           "random_poses", "resolve_parameters", "simulate_log"]
