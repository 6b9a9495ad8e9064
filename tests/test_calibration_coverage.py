"""Coverage of the calibration's stated 1-sigmas over log kinds (slow: ``pytest -m slow -s
tests/test_calibration_coverage.py``): planned, random, clustered and narrow logs of
perturbed devices, with gross outliers and with a misstated sigma. Per kind: the rms of the
z-scores of every estimated parameter against the truth, the joint d^2 / p, and how many fits
said OK or were flagged (not ok, or warned)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from spmkin import Design, inverse_kinematics
from spmkin.calibration import ALL_PARAMETERS, calibrate, perturbed, simulate_log
from spmkin.calibration.plan import calibration_poses
from spmkin.calibration.solve import truth_coordinates

DEG = math.pi / 180.0
SENSORS = ("theta1A", "theta1B", "theta1C", "theta2A", "theta3A")
FULL = ["offsets", "links", "axes"]
SIGMA = 0.01 * DEG


def _reachable(design, R):
    return R[inverse_kinematics(design, R).ok]


def _log_poses(kind, nominal, device, n, rng):
    if kind == "planned":
        plan = calibration_poses(nominal, n, FULL, SENSORS, SIGMA, candidates=1500,
                                 seed=int(rng.integers(1 << 30)))
        return _reachable(device, plan.R)
    out: list = []
    while len(out) < n:
        if kind == "random":
            R = Rotation.random(8 * n, random_state=rng).as_matrix()
        elif kind == "clustered":  # four clusters of +-2 deg
            centres = Rotation.from_rotvec(rng.normal(scale=0.3, size=(4, 3))).as_matrix()
            R = Rotation.from_rotvec(rng.uniform(-2, 2, (8 * n, 3)) * DEG).as_matrix() @ \
                centres[rng.integers(4, size=8 * n)] @ nominal.central_rotation(0.0)
        else:  # narrow: +-3 deg tilt, phi +-10 deg
            R = Rotation.from_rotvec(rng.uniform(-3, 3, (8 * n, 3)) * DEG).as_matrix() @ \
                nominal.central_rotation(rng.uniform(-10, 10, 8 * n) * DEG)
        out.extend(_reachable(device, R))
    return np.array(out[:n])


def _fit(kind, seed, outliers=0, sigma_factor=1.0):
    nominal = Design.preset("haptic")
    device = perturbed(nominal, 0.2 * DEG, seed=seed).design
    rng = np.random.default_rng(seed)
    R = _log_poses(kind, nominal, device, 60, rng)
    log = simulate_log(device, poses=R, sigma=SIGMA, seed=seed, sensors=SENSORS,
                       outliers=outliers, outlier_size=2 * DEG)
    cal = calibrate(nominal, log.readings, SIGMA * sigma_factor, params=FULL)
    idx = [ALL_PARAMETERS.index(n) for n in cal.estimated]
    e = cal.x[idx] - truth_coordinates(cal, device)[idx]
    z = e / np.sqrt(np.diag(cal.covariance))
    d2p = float(e @ np.linalg.solve(cal.covariance, e)) / max(len(idx), 1)
    found = set(log.outliers.tolist()) <= set(cal.outliers.tolist())
    return cal, z, d2p, found


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "outliers", "sigma_factor"), [
    ("planned", 0, 1.0), ("random", 0, 1.0), ("clustered", 0, 1.0), ("narrow", 0, 1.0),
    ("random", 9, 1.0), ("random", 0, 10.0)])
def test_stated_sigmas_cover_the_truth(kind, outliers, sigma_factor):
    zs, d2s, ok, flagged, found = [], [], 0, 0, 0
    seeds = range(8)
    for seed in seeds:
        cal, z, d2p, f = _fit(kind, seed, outliers, sigma_factor)
        zs.append(z)
        d2s.append(d2p)
        ok += cal.ok
        flagged += (not cal.ok) or bool(cal.warnings and any(
            "sigma overstated" in w or "robust fit" in w for w in cal.warnings))
        found += f
        if cal.ok:  # an ok fit is right within its stated uncertainty
            assert np.abs(z).max() < 5.0 and d2p < 4.0, (kind, seed, cal.reason)
    zz = np.concatenate(zs)
    print(f"\n{kind:9s} outliers {outliers} sigma x{sigma_factor:g}: {len(seeds)} fits, "
          f"{ok} ok, {flagged} flagged; rms z {np.sqrt(np.mean(zz ** 2)):.2f} "
          f"(max |z| {np.abs(zz).max():.2f}), mean d^2/p {np.mean(d2s):.2f}"
          + (f", outliers found in {found}" if outliers else ""))
    if sigma_factor > 1:
        assert flagged == len(seeds)  # the overstated sigma is always warned
    if outliers:
        assert found == len(seeds)
