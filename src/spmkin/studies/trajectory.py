"""Singular trajectory (paper section 5, Fig. 6b): the platform at the central position sweeps
its self-rotation phi from phi_start to phi_turn and back, through the central singularity;
each estimator tracks it from noisy sensors.

The 3-sensor FKM keeps, at each sample, the assembly mode nearest its previous estimate (it
starts from the true pose); the redundant closed forms need no memory. Where the 3-sensor
FKM has no real mode near (noise can remove the two merging modes at the singularity), it
keeps its previous estimate and the sample is marked lost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..design import Design
from ..errors import InputError
from ..forward import forward_kinematics
from ..rotations import euler_from_rotation, geodesic_angle
from ..sensors import ACTUATED
from .accuracy import noisy_readings
from .estimators import CASE1, CASE2, FK3, Estimator, estimate

DEG = math.pi / 180.0


@dataclass
class TrackedEstimate:
    estimator: Estimator
    phi: np.ndarray  # (n,) estimated self-rotation (rad)
    geodesic_error: np.ndarray  # (n,) rad
    lost: np.ndarray  # (n,) bool: no estimate at this sample (previous one kept)


@dataclass
class TrajectoryResult:
    design: Design
    seed: int
    sigma: float
    phi_true: np.ndarray
    tracks: dict[str, TrackedEstimate] = field(default_factory=dict)


def sweep(phi_start: float, phi_turn: float, n: int) -> np.ndarray:
    """phi_start -> phi_turn -> phi_start in n samples (a triangle wave)."""
    half = np.linspace(phi_start, phi_turn, n // 2 + 1)
    return np.concatenate([half, half[-2::-1]])[:n]


def track_fk3(design: Design, readings: dict[str, np.ndarray], R_start: np.ndarray):
    """3-sensor FKM along a motion: at each sample the mode nearest the previous estimate."""
    theta1 = np.stack([readings[s] for s in ACTUATED], axis=-1)
    sol = forward_kinematics(design, theta1)
    n = theta1.shape[0]
    R_est = np.empty((n, 3, 3))
    lost = np.zeros(n, bool)
    previous = R_start
    for i in range(n):
        if sol.valid[i].any():
            d = geodesic_angle(sol.R[i][sol.valid[i]], previous)
            previous = sol.R[i][sol.valid[i]][np.argmin(d)]
        else:
            lost[i] = True
        R_est[i] = previous
    return R_est, lost


def run_trajectory(design: Design, n: int = 401, sigma: float = 0.04 * DEG, seed: int = 0,
                   phi_start: float = 40 * DEG, phi_turn: float = 60 * DEG,
                   estimators: tuple[Estimator, ...] = (FK3, CASE1, CASE2),
                   extra=None) -> TrajectoryResult:
    """Run the singular-trajectory study. ``extra(design, readings, R_true, sigma)`` may add
    ``{key: (label, R, lost)}`` tracks (e.g. a tracking fusion estimator)."""
    if not isinstance(n, (int, np.integer)) or n < 3:
        raise InputError(f"Expected n >= 3 trajectory samples, got {n!r}")
    rng = np.random.default_rng(seed)
    phi = sweep(phi_start, phi_turn, n)
    R = design.central_rotation(phi)
    readings = noisy_readings(design, R, sigma, rng)
    result = TrajectoryResult(design, seed, sigma, phi)
    for est in estimators:
        if est.key == "fk3":
            R_est, lost = track_fk3(design, readings, R[0])
        else:
            R_est, ok = estimate(design, est, readings, R)
            lost = ~ok
            R_est = np.where(ok[:, None, None], R_est, np.nan)
        result.tracks[est.key] = _track(est, R_est, lost, R)
    if extra is not None:
        for key, (label, R_est, lost) in extra(design, readings, R, sigma).items():
            result.tracks[key] = _track(Estimator(key, label), R_est, lost, R)
    return result


def _track(est, R_est, lost, R_true) -> TrackedEstimate:
    good = np.isfinite(R_est).all(axis=(-2, -1))
    phi = np.full(good.shape, np.nan)
    geo = np.full(good.shape, np.nan)
    phi[good] = euler_from_rotation(R_est[good])[:, 2]
    geo[good] = geodesic_angle(R_est[good], R_true[good])
    return TrackedEstimate(est, phi, geo, lost)
