"""Sensor fusion: the maximum-likelihood orientation from any set of joint sensors, its
Cramer-Rao bound, and a tracker that follows a motion through singularities.

Examples
--------
>>> import numpy as np, spmkin
>>> d = spmkin.Design.preset("haptic")
>>> R = d.central_rotation(0.5)
>>> joints = spmkin.inverse_kinematics(d, R).joints
>>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
>>> est = estimate(d, {s: joints[spmkin.ALL_SENSORS.index(s)] for s in sensors}, 1e-3)
>>> bool(est.ok), bool(spmkin.geodesic_angle(est.R, R) < 1e-9)
(True, True)
>>> bool(est.sigma <= 1.01 * np.sqrt(np.trace(crb(d, R, sensors, 1e-3))))
True
"""

from .bound import crb, joint_sensitivities, rms_bound, safe_sensors
from .mle import Estimate, estimate
from .tracker import Tracker, TrackResult, TrackStep

__all__ = ["Estimate", "TrackResult", "TrackStep", "Tracker", "crb",
           "estimate", "joint_sensitivities", "rms_bound", "safe_sensors"]
