import json
import math

import numpy as np
import pytest

import spmkin
from spmkin.cli import main
from spmkin.studies.accuracy import empirical_cdf, error_stats, run_accuracy
from spmkin.studies.maps import run_maps
from spmkin.studies.trajectory import run_trajectory, sweep

DEG = math.pi / 180


def test_empirical_cdf_and_stats_of_a_known_sample():
    e = np.array([0.3, 0.1, np.nan, 0.2])
    x, y = empirical_cdf(e)
    np.testing.assert_allclose(x, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(y, [0.25, 0.5, 0.75])  # the failure never arrives
    s = error_stats(np.radians([0.05, 0.05, 0.2, 0.3]), 0.1 * DEG)
    assert s["frac_below"] == 0.5
    assert s["p50_deg"] == pytest.approx(0.05)  # quantiles of the empirical CDF
    assert error_stats(np.array([np.nan, 0.0]), 1.0)["rms_deg"] == math.inf


def test_noise_free_accuracy_study_is_exact(haptic):
    acc = run_accuracy(haptic, n=200, sigma=0.0, seed=3)
    for err in acc.errors.values():
        assert err.ok.all()
        assert np.degrees(err.phi_error).max() < 1e-9
        assert np.degrees(err.geodesic_error).max() < 1e-9
    assert (np.degrees(acc.phi_true) >= 40).all() and (np.degrees(acc.phi_true) <= 60).all()


def test_accuracy_study_is_repeatable_and_follows_the_noise(haptic):
    a = run_accuracy(haptic, n=300, seed=11)
    b = run_accuracy(haptic, n=300, seed=11)
    np.testing.assert_array_equal(a.errors["theta3A"].phi_error, b.errors["theta3A"].phi_error)
    c = run_accuracy(haptic, n=300, seed=11, sigma=0.4 * DEG)
    # ten times the noise: about ten times the error of a closed form (linear regime)
    ratio = (np.median(c.errors["theta3A"].geodesic_error)
             / np.median(a.errors["theta3A"].geodesic_error))
    assert 7 < ratio < 13


def test_trajectory_sweep_and_noise_free_tracking(haptic):
    phi = sweep(40 * DEG, 60 * DEG, 41)
    assert phi.size == 41 and phi[0] == phi[-1] == pytest.approx(40 * DEG)
    assert phi.max() == pytest.approx(60 * DEG)
    tr = run_trajectory(haptic, n=41, sigma=0.0)
    for key in ("theta2A", "theta3A"):
        assert np.nanmax(tr.tracks[key].geodesic_error) < 1e-11
    # without noise the 3-sensor tracker follows until the singularity, where two modes merge
    fk3 = tr.tracks["fk3"].geodesic_error
    assert np.nanmax(fk3[phi < 48 * DEG]) < 1e-9


def test_maps_match_pointwise_computation(haptic):
    maps = run_maps(haptic, n_psi=7, n_theta=5, sensors=("theta3A",))
    i, j = 2, 4
    R = spmkin.rotation_from_euler(maps.psi[j], maps.theta[i], maps.phi)
    ik = spmkin.inverse_kinematics(haptic, R)
    assert maps.reachable[i, j] == ik.ok
    if ik.ok:
        assert maps.eta[i, j] == pytest.approx(spmkin.dexterity(haptic, R))
        assert maps.eta_A[i, j] == pytest.approx(spmkin.parallel_dexterity(haptic, R))
    assert np.isnan(maps.eta[~maps.reachable]).all()


def test_reproduce_quick_writes_every_file(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["reproduce", "--quick", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "seed 0" in text and "report:" in text
    for name in ("report.md", "report.html", "data/summary.json", "data/accuracy_errors.csv",
                 "data/trajectory.csv", "data/maps.csv", "data/timing.json",
                 "data/placement.csv"):
        assert (out / name).stat().st_size > 100, name
    for fig in ("mechanism_central", "mechanism_three_phi", "maps", "maps_closed_forms",
                "accuracy_cdf_cases", "accuracy_cdf_with_without", "accuracy_cdf_geodesic",
                "trajectory", "placement", "breakdown"):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 10_000, fig
        assert (out / "figures" / f"{fig}.svg").exists()
    summary = json.loads((out / "data" / "summary.json").read_text())
    assert not summary["interrupted"]
    rows = {r["estimator"]: r for r in summary["accuracy"]}
    # sane numbers: the closed forms are accurate to a fraction of a degree at sigma 0.04 deg
    assert 0.005 < rows["theta3A"]["geodesic_p50_deg"] < 0.2
    assert rows["fk3"]["geodesic_p90_deg"] > rows["theta3A"]["geodesic_p90_deg"]
    assert len(summary["claims"]) >= 8
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 10


def test_study_and_draw_commands(tmp_path, capsys):
    assert main(["study", "accuracy", "-n", "100", "--sensors", "theta3A,theta2B",
                 "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    assert "seed 0" in out and "theta2B" in out
    assert (tmp_path / "a" / "figures" / "accuracy_cdf.png").exists()
    assert main(["study", "trajectory", "-n", "41"]) == 0
    assert main(["study", "maps", "--grid", "9", "7"]) == 0
    png = tmp_path / "m.png"
    assert main(["draw", "--euler", "135", "54.7356", "30", "-o", str(png)]) == 0
    assert png.stat().st_size > 10_000
    assert main(["draw", "--euler", "180", "150", "0", "-o", str(png)]) != 0
