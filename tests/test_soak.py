"""The soak loop (spmkin.soak) and `spmkin bench --loop` on a short run."""

from __future__ import annotations

import json

import numpy as np
import pytest

import spmkin
from spmkin import InputError
from spmkin.cli import main
from spmkin.soak import SOAK_SENSORS, run_loop, simulated_motion


def test_simulated_readings_are_those_of_the_motion():
    d = spmkin.Design.preset("orbita3d")
    R, z = simulated_motion(d, 50, 1000.0)
    ik = spmkin.inverse_kinematics(d, R)
    cols = [spmkin.ALL_SENSORS.index(s) for s in SOAK_SENSORS]
    np.testing.assert_allclose(z, ik.joints[:, cols], atol=1e-12)


def test_short_loop_tracks_and_renders():
    rep = run_loop(spmkin.Design.preset("haptic"), 0.05, sigma=1e-4)
    assert rep["samples"] == 50 and 1 <= rep["iterations"] <= 50
    assert rep["iterations"] + rep["skipped_slots"] == 50
    lat = rep["latency"]
    assert 0 < lat["median_s"] <= lat["p99_s"] <= lat["p999_s"] <= lat["max_s"]
    assert set(rep["tracker_status"]) == {"ok"} and rep["max_error_rad"] < 0.01
    assert set(rep["render_status"]) <= {"ok", "saturated"}
    with pytest.raises(InputError, match="seconds"):
        run_loop(spmkin.Design.preset("haptic"), -1.0)


def test_bench_loop_command(tmp_path, capsys):
    out = tmp_path / "loop.json"
    assert main(["bench", "--loop", "0.02", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "latency: median" in text and "deadline misses" in text
    assert json.loads(out.read_text())["loop"]["samples"] == 20
    assert main(["bench", "--loop", "0"]) == 2
