"""The calibration report's accuracy section: the "before" figure counts every pose the
nominal model has a fit for (not only those its estimator calls ok), both models on the same
poses, and what could not be computed is said in words (no NaN, no numpy warning)."""

import math
import warnings

import numpy as np

from spmkin import Design
from spmkin.calibration.report import _accuracy, accuracy_lines, write_report
from spmkin.calibration.simulate import perturbed, simulate_log
from spmkin.calibration.solve import calibrate


def test_before_accuracy_is_not_restricted_to_the_poses_the_nominal_model_accepts(tmp_path):
    nominal = Design.preset("haptic")
    dev = perturbed(nominal, math.radians(0.3), seed=3)
    sigma = math.radians(0.02)
    log = simulate_log(dev.design, 120, sigma, seed=4, unreachable="drop")
    cal = calibrate(nominal, log.readings, sigma)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        acc = _accuracy(cal, log.R)
        md = write_report(cal, tmp_path / "cal", truth=dev.design, truth_R=log.R).read_text()
    assert acc is not None
    fitted = np.isfinite(acc["nominal"]).sum()
    # the nominal model is flagged at some poses, yet they count in "before"
    assert fitted + acc["no_fit"] == acc["poses"]
    assert fitted > acc["poses"] - acc["flagged"]["nominal"] or acc["flagged"]["nominal"] == 0
    assert np.isfinite(acc["calibrated"]).sum() == fitted  # the same poses
    assert "nan" not in md.split("## Accuracy")[-1]
    assert f"over {fitted} poses" in md


def test_nothing_computed_is_said_in_words():
    acc = {"flagged": {"nominal": 0, "calibrated": 0}, "poses": 3, "no_fit": 3,
           "nominal": np.full(3, np.nan), "calibrated": np.full(3, np.nan)}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lines = accuracy_lines(acc)
    assert lines[0].startswith("- nominal: not computed")
    assert not any("nan" in ln for ln in lines)
