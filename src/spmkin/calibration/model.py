"""The calibration parameters of an SPM (the chart of :mod:`spmkin.design.chart`, where it lives
since it is also the coordinate system of a design's parameter covariance).

Examples
--------
>>> len(ALL_PARAMETERS)
30
"""

from ..design.chart import (
    ALL_PARAMETERS,
    ALPHA1_NAMES,
    ALPHA2_NAMES,
    AZIMUTH_NAMES,
    GAUGE_PRIORITY,
    GROUPS,
    OFFSET_NAMES,
    TILT_U_NAMES,
    TILT_V_NAMES,
    Chart,
    Geometry,
    frame_rotated,
    gauge_generators,
    index_of,
    joint_angles,
    log_rotation,
    resolve_parameters,
    rodrigues,
)

__all__ = ["ALL_PARAMETERS", "ALPHA1_NAMES", "ALPHA2_NAMES", "AZIMUTH_NAMES", "GAUGE_PRIORITY",
           "GROUPS", "OFFSET_NAMES", "TILT_U_NAMES", "TILT_V_NAMES", "Chart", "Geometry",
           "frame_rotated", "gauge_generators", "index_of", "joint_angles", "log_rotation",
           "resolve_parameters", "rodrigues"]
