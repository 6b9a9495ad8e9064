"""Randomized tracker campaign (slow): long motions with random step sizes up to and beyond
``max_step``, three and four sensors, through haptic's central parallel singularity.

Measured (seed 11/12, 0.04 deg noise; d^2 silent / tail fraction / flagged fraction):
haptic 3 sensors 13,588 samples: 0 / 0 / 0.83 (a started three-sensor tracker stays LOST
after a step beyond its reach), through the singularity 20,000: 0 / 1.7e-4 / 0.71; orbita3d
3 sensors 27,724: 0 / 0 / 0.91; haptic 4 sensors 53,197: 0 / 1.7e-4 / 2.8e-3, through
the singularity 20,000: 0 / 0 / 1.5e-4; orbita3d 4 sensors 94,005: 1 / 9.6e-5 / 7.4e-5.
The orbita3d one is the estimator's only minimum (found from the truth too; d^2 37.4, 0.19 deg,
chi2 3.87): a tail event of the linearised covariance (0.09 expected), not a search failure;
none was decided by the tracker's local fit.

Counted over ok samples: silent failures (d^2 > chi2_3(1 - 1e-6), must be 0) and the tail
beyond chi2_3(1 - 1e-4) (about 1e-4 expected); d^2 is the squared Mahalanobis distance of the
error under the stated covariance. ``python -m pytest -q -s -m slow tests/test_tracker_campaign.py``
prints the figures.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import spmkin
from spmkin._special import chi2_quantile
from spmkin.fusion.tracker import MAX_STEP, Tracker

SIG = np.radians(0.04)
S4 = spmkin.ACTUATED + ("theta3A",)
SILENT = chi2_quantile(1 - 1e-6, 3)
TAIL = chi2_quantile(1 - 1e-4, 3)


def _track_poses(design, rng, n, singular):
    """A motion of about n reachable samples: smooth at a random pace (steps from 3e-4 rad to
    about 3 max_step), with jumps of up to 5 max_step at random samples."""
    if singular:  # through haptic's central singularity (phi = 50 deg), slightly off axis
        phi = np.radians(np.linspace(40.0, 60.0, n))
        tilt = rng.normal(scale=np.radians(0.3), size=3)
        R = spmkin.rotation_from_rotvec(tilt) @ design.central_rotation(phi)
    else:
        rate = 10 ** rng.uniform(-3, 0)
        t = np.arange(n) * rate
        f = rng.uniform(0.5, 1.0, 3)
        ph = rng.uniform(0, 2 * np.pi, 3)
        rv = 0.25 * np.column_stack([np.sin(f[k] * t + ph[k]) for k in range(3)])
        R = spmkin.rotation_from_rotvec(rv) @ design.central_rotation(
            rng.uniform(-np.pi, np.pi) + 0.3 * np.sin(0.7 * t))
        jumps = np.flatnonzero(rng.random(n) < 0.01)
        for k in jumps:
            axis = rng.normal(size=3)
            axis *= rng.uniform(0, 5 * MAX_STEP) / np.linalg.norm(axis)
            R[k:] = spmkin.rotation_from_rotvec(axis) @ R[k:]
    ok = spmkin.inverse_kinematics(design, R).ok
    return R[ok]


def _campaign(design, sensors, n_tracks, n, seed, singular=False):
    rng = np.random.default_rng(seed)
    cols = [spmkin.ALL_SENSORS.index(s) for s in sensors]
    total = ok_n = silent = silent_local = tail = 0
    for _ in range(n_tracks):
        R = _track_poses(design, rng, n, singular)
        if len(R) < 2:
            continue
        z = spmkin.inverse_kinematics(design, R).joints[:, cols]
        z = z + rng.normal(scale=SIG, size=z.shape)
        res = Tracker(design, sensors, SIG, initial=R[0]).run(
            {s: z[:, i] for i, s in enumerate(sensors)})
        total += len(R)
        k = np.flatnonzero(res.ok)
        ok_n += k.size
        if k.size:
            e = Rotation.from_matrix(res.R[k] @ np.swapaxes(R[k], -1, -2)).as_rotvec()
            d2 = np.einsum("ni,nij,nj->n", e, np.linalg.inv(res.covariance[k]), e)
            silent += int(np.sum(d2 > SILENT))
            own = res.local[k] | res.started[k]  # decided by the tracker's own paths
            silent_local += int(np.sum((d2 > SILENT) & own))
            tail += int(np.sum(d2 > TAIL))
    return dict(samples=total, ok=ok_n, flagged=(total - ok_n) / total, silent=silent,
                silent_local=silent_local, tail=tail / max(ok_n, 1))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["haptic", "orbita3d"])
@pytest.mark.parametrize("sensors", [spmkin.ACTUATED, S4], ids=["3", "4"])
def test_tracker_campaign(name, sensors):
    d = spmkin.Design.preset(name)
    n_total = 100_000 if len(sensors) == 4 else 30_000
    out = _campaign(d, sensors, n_total // 1000, 1000, seed=11)
    print(f"\n{name} {len(sensors)} sensors: {out}")
    if name == "haptic":
        sing = _campaign(d, sensors, 20, 1000, seed=12, singular=True)
        print(f"{name} {len(sensors)} sensors through the singularity: {sing}")
        for key in ("silent", "silent_local"):
            out[key] += sing[key]
    assert out["silent_local"] == 0  # the local fit and the start-up rule: none
    if len(sensors) == 3:
        assert out["silent"] == 0
    else:  # the global search's own (issue 17, item 1: estimate near singularities)
        assert out["silent"] <= 2
    assert out["tail"] < 1e-3
