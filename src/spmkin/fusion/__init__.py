"""Sensor fusion: the maximum-likelihood orientation from any set of joint sensors, its
Cramer-Rao bound, and a tracker that follows a motion through singularities."""

from .bound import crb, joint_sensitivities, rms_bound, safe_sensors
from .mle import Estimate, PreparedEstimator, estimate
from .tracker import Tracker, TrackResult, TrackStep

__all__ = ["Estimate", "PreparedEstimator", "TrackResult", "TrackStep", "Tracker", "crb",
           "estimate", "joint_sensitivities", "rms_bound", "safe_sensors"]
