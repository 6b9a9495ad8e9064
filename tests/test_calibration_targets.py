"""The calibration targets, measured over many simulated devices (slow: run with
``SPMKIN_SLOW=1 pytest -m slow tests/test_calibration_targets.py``)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from spmkin import Design
from spmkin.calibration import calibrate, perturbed, simulate_log
from spmkin.calibration.plan import calibration_poses
from spmkin.calibration.study import SENSORS_4, SENSORS_5, as_built_study, campaign

DEG = math.pi / 180.0

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not os.environ.get("SPMKIN_SLOW"),
                                 reason="slow campaign: set SPMKIN_SLOW=1")]


def test_fifty_devices_within_three_sigma_and_calibrated_sigmas():
    out = campaign(50)
    assert out["within3"] > 0.99
    assert out["worst"] < 0.25, out["ratio"]


def test_as_built_haptic_accuracy():
    s = as_built_study()
    rms = {f"{r['model']} ({r['sensors']})": r["rms_deg"] for r in s.rows}
    for k in ("4", "5"):
        assert rms[f"calibrated ({k})"] < 1.1 * rms[f"true ({k})"]
        assert rms[f"nominal ({k})"] > 3 * rms[f"true ({k})"]


def test_offsets_from_four_sensors_and_the_geometry_from_five():
    # (how long these take is measured by spmkin bench, not asserted here)
    haptic = Design.preset("haptic")
    rng = np.random.default_rng(5)
    offsets = rng.normal(scale=0.3 * DEG, size=9)
    dev = haptic.with_sensor_model(offsets=tuple(offsets))
    plan = calibration_poses(haptic, 500, "offsets", SENSORS_4, 0.04 * DEG)
    log = simulate_log(dev, poses=plan.R, sigma=0.04 * DEG, seed=1, sensors=SENSORS_4)
    cal = calibrate(haptic, log.readings, 0.04 * DEG, params="offsets")
    for i, name in enumerate(SENSORS_4):
        assert abs(cal.estimates[f"offset_{name}"] - offsets[i]) < 0.01 * DEG
    device = perturbed(haptic, 0.3 * DEG, seed=2)
    plan = calibration_poses(haptic, 500, ["offsets", "links", "axes"], SENSORS_5, 0.04 * DEG)
    log = simulate_log(device.design, poses=plan.R, sigma=0.04 * DEG, seed=3,
                       sensors=SENSORS_5, unreachable="drop")
    cal = calibrate(haptic, log.readings, 0.04 * DEG, params=["offsets", "links", "axes"])
    assert cal.ok, cal.reason
    errors = cal.compare(device.design)
    assert max(abs(z) for _truth, _diff, z in errors.values()) < 5.0, errors
