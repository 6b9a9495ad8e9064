"""Tracking an orientation along a motion from joint sensors.

Each sample is estimated by maximum likelihood started from the previous estimate (so the
assembly mode stays continuous: Gauss-Newton never jumps across a singularity to another
mode). A sample whose chi-square exceeds the noise model's quantile is flagged as a glitch;
with five or more sensors it is then re-estimated without its worst-fitting sensor; with four
(one redundant reading) the glitch is detected but cannot be pinned on a sensor, and the
flagged estimate is kept.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..errors import InputError
from ..sensors import ALL_SENSORS
from .mle import estimate

TRACK_OK = "ok"
TRACK_GLITCH = "glitch"
TRACK_LOST = "lost"


@dataclass(slots=True)
class TrackStep:
    """One tracked sample: rotation, covariance (rad^2), chi-square, status, and the sensor
    dropped as a glitch (or None)."""

    R: np.ndarray
    covariance: np.ndarray
    chi2: float
    status: str
    dropped: str | None


def best_without_one(design: Design, readings: Mapping[str, float], sigma, initial):
    """The estimate without each sensor in turn (started at ``initial``): the one that fits
    best, as (Estimate, dropped sensor), or (None, None) when none succeeds or fewer than
    five sensors are read (with one redundant reading every drop-one subset fits exactly, so
    no sensor can be blamed)."""
    if len(readings) < 5:
        return None, None
    best, dropped = None, None
    for s in readings:
        rest = {k: v for k, v in readings.items() if k != s}
        trial = estimate(design, rest, sigma, initial=initial)
        if trial.ok and (best is None or trial.chi2 < best.chi2):
            best, dropped = trial, s
    return best, dropped


class Tracker:
    """Follows the platform orientation sample by sample.

    Parameters
    ----------
    design : Design
    sensors : sequence of sensor names (three or more)
    sigma : float or mapping name -> float, sensor noise (rad)
    initial : (3, 3) rotation, optional: where the motion starts (needed when only the
        actuated sensors are read, to choose the assembly mode)
    alpha : false-alarm probability of the glitch test (chi-square quantile 1 - alpha)
    """

    def __init__(self, design: Design, sensors: Sequence[str], sigma, initial=None,
                 alpha: float = 1e-4):
        self.design = design
        self.sensors = tuple(sensors)
        for s in self.sensors:
            if s not in ALL_SENSORS:
                raise InputError(f"unknown sensor {s!r}")
        if len(self.sensors) < 3:
            raise InputError("a tracker needs at least three sensors")
        self.sigma = sigma
        self.previous = None if initial is None else np.asarray(initial, float)
        from scipy.stats import chi2 as chi2_dist

        dof = max(len(self.sensors) - 3, 1)
        self.threshold = float(chi2_dist.ppf(1.0 - alpha, dof))

    def update(self, readings: Mapping[str, float]) -> TrackStep:
        """Estimate one sample from its readings (rad)."""
        z = {s: float(readings[s]) for s in self.sensors}
        est = estimate(self.design, z, self.sigma, initial=self.previous)
        status, dropped = TRACK_OK, None
        if not est.ok or est.chi2 > self.threshold:
            status = TRACK_GLITCH if est.ok else TRACK_LOST
            est, dropped = self._without_worst(z, est)
        if est is not None and est.ok:
            self.previous = est.R
            return TrackStep(est.R, est.covariance, float(est.chi2), status, dropped)
        R = self.previous if self.previous is not None else np.full((3, 3), np.nan)
        return TrackStep(R, np.full((3, 3), np.nan), np.nan, TRACK_LOST, dropped)

    def _without_worst(self, z, est):
        if len(self.sensors) < 5 or self.previous is None:  # no culprit can be named
            return est, None
        return best_without_one(self.design, z, self.sigma, self.previous)

    def run(self, readings: Mapping[str, np.ndarray]) -> list[TrackStep]:
        """Track a batch of samples in time order: readings name -> (n,) arrays."""
        n = len(next(iter(readings.values())))
        return [self.update({s: readings[s][i] for s in self.sensors}) for i in range(n)]
