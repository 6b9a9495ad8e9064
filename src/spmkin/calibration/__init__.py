"""Self-calibration of an SPM from its redundant sensors: the as-built geometry and encoder
offsets identified from the device's own readings (bundle adjustment), experiment design,
simulated devices and logs, reports, and the ``calibrate`` / ``simulate-log`` commands."""

from .model import ALL_PARAMETERS, GROUPS, Chart, resolve_parameters
from .plan import PosePlan, calibration_poses
from .report import write_report
from .simulate import AsBuilt, Log, device_frames, perturbed, random_poses, simulate_log
from .solve import Calibration, Direction, ParameterRow, calibrate, information
from .study import AsBuiltStudy, as_built_study, campaign

__all__ = ["ALL_PARAMETERS", "AsBuilt", "AsBuiltStudy", "Calibration", "Chart", "Direction",
           "GROUPS", "Log", "ParameterRow", "PosePlan", "as_built_study", "calibrate",
           "calibration_poses", "campaign", "device_frames", "information", "perturbed",
           "random_poses", "resolve_parameters", "simulate_log", "write_report"]
