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
    """One estimator along the trajectory: its phi, its geodesic error, its lost samples.

    Examples
    --------
    >>> tr = run_trajectory(Design.preset("haptic"), n=11, sigma=0.0).tracks["theta3A"]
    >>> tr.phi.shape, int(tr.lost.sum())
    ((11,), 0)
    """

    estimator: Estimator
    phi: np.ndarray  # (n,) estimated self-rotation (rad)
    geodesic_error: np.ndarray  # (n,) rad
    lost: np.ndarray  # (n,) bool: no estimate at this sample (previous one kept)


@dataclass
class TrajectoryResult:
    """The singular trajectory: the true phi and each estimator's track, by key.

    Examples
    --------
    >>> traj = run_trajectory(Design.preset("haptic"), n=11)
    >>> traj.phi_true.shape, list(traj.tracks)
    ((11,), ['fk3', 'theta2A', 'theta3A'])
    """

    design: Design
    seed: int
    sigma: float
    phi_true: np.ndarray
    tracks: dict[str, TrackedEstimate] = field(default_factory=dict)


def sweep(phi_start: float, phi_turn: float, n: int) -> np.ndarray:
    """phi_start -> phi_turn -> phi_start in n samples (a triangle wave).

    Examples
    --------
    >>> sweep(0.0, 2.0, 5).tolist()
    [0.0, 1.0, 2.0, 1.0, 0.0]
    """
    half = np.linspace(phi_start, phi_turn, n // 2 + 1)
    return np.concatenate([half, half[-2::-1]])[:n]


def track_fk3(design: Design, readings: dict[str, np.ndarray], R_start: np.ndarray):
    """3-sensor FKM along a motion: at each sample the mode nearest the previous estimate.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> R = d.central_rotation(sweep(40 * DEG, 46 * DEG, 7))
    >>> z = noisy_readings(d, R, 0.0, np.random.default_rng(0))
    >>> R_est, lost = track_fk3(d, z, R[0])
    >>> bool(np.allclose(R_est, R, atol=1e-9)), int(lost.sum())
    (True, 0)
    """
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
    ``{key: (label, R, lost)}`` tracks (e.g. a tracking fusion estimator).

    Examples
    --------
    >>> traj = run_trajectory(Design.preset("haptic"), n=21, sigma=0.0)
    >>> bool(np.nanmax(traj.tracks["theta2A"].geodesic_error) < 1e-9)
    True
    """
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
            R_est, ok = estimate(design, est, readings, R, sigma)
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
