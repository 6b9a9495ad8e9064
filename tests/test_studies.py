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


# ---------------------------------------------------------------- statistics of the studies
def test_fraction_interval_covers_at_its_level():
    from spmkin.studies.stats import fraction_interval

    rng = np.random.default_rng(5)
    p, n = 0.9, 300
    ks = rng.binomial(n, p, size=2000)
    cover = np.mean([(lambda iv: iv.low <= p <= iv.high)(fraction_interval(int(k), n))
                     for k in ks])
    assert 0.94 <= cover <= 0.99  # exact interval: at least 95 %, a bit more (discreteness)
    assert fraction_interval(0, 10).low == 0.0 and fraction_interval(10, 10).high == 1.0


def test_quantile_interval_covers_the_true_quantile():
    from spmkin.studies.stats import quantile_interval

    rng = np.random.default_rng(6)
    true_p90 = 1.2815515655446004  # of N(0, 1)
    hits = 0
    for _ in range(400):
        iv = quantile_interval(rng.normal(size=500), 0.9)
        hits += iv.low <= true_p90 <= iv.high
    assert 0.93 <= hits / 400 <= 0.995
    # a failure (NaN) is an infinite error: it can only raise the quantile
    e = np.r_[np.ones(95), np.full(5, np.nan)]
    assert quantile_interval(e, 0.9).value == 1.0
    assert quantile_interval(e, 0.99).value == math.inf


def test_paired_difference_and_verdict_tiers():
    from spmkin.studies.stats import (
        Interval,
        paired_quantile_difference,
        paired_quantile_ratio,
        verdict,
    )

    rng = np.random.default_rng(7)
    x = np.abs(rng.normal(size=3000))
    d = paired_quantile_difference(1.1 * x, x, 0.9, n_boot=400)
    assert d.low > 0 and d.low < d.value < d.high
    same = paired_quantile_difference(x, x, 0.9, n_boot=200)
    assert same.low == same.high == 0.0
    r = paired_quantile_ratio(3 * x, x, 0.9, n_boot=200)
    assert r.value == pytest.approx(3.0) and r.low == pytest.approx(3.0)
    assert verdict(Interval(0.5, 0.4, 0.6), 0.3, claim_above=True) == "reproduced"
    assert verdict(Interval(0.5, 0.4, 0.6), 0.7, claim_above=True) == "not reproduced"
    assert verdict(Interval(0.5, 0.4, 0.6), 0.5, claim_above=False) == "inconclusive"
    assert verdict(Interval(0.5, 0.4, 0.6), 0.7, claim_above=False) == "reproduced"


def test_closed_form_covariance_matches_monte_carlo(haptic):
    """The first-order covariance of a closed form (finite differences of the solver)
    against the empirical covariance of its errors under small noise."""
    from scipy.spatial.transform import Rotation

    from spmkin.studies.workspace import closed_form_covariance, monte_carlo_p90, norm_quantile

    sigma = 0.01 * DEG
    R = spmkin.rotation_from_euler(*np.radians([150.0, 45.0, 60.0]))
    for sensor in ("theta2A", "theta3C"):
        cov, ok = closed_form_covariance(haptic, R, sensor, sigma)
        assert ok
        rng = np.random.default_rng(3)
        from spmkin.studies.accuracy import noisy_readings

        Rm = np.broadcast_to(R, (4000, 3, 3)).copy()
        z = noisy_readings(haptic, Rm, sigma, rng)
        t1 = np.stack([z[s] for s in spmkin.ACTUATED], axis=-1)
        sol = spmkin.forward_kinematics_redundant(haptic, t1, sensor, z[sensor])
        e = Rotation.from_matrix(sol.R @ R.T).as_rotvec()
        emp = np.cov(e.T)
        scale = np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
        np.testing.assert_allclose(emp / scale, cov / scale, atol=0.08)
        mc = np.nanquantile(monte_carlo_p90(haptic, R, sensor, sigma, 4000, seed=4), 0.9)
        assert norm_quantile(cov) == pytest.approx(mc, rel=0.05)


def test_task_samples_fill_the_cone(haptic):
    from spmkin.studies.workspace import TASK_CONE, task_samples, task_tilt

    R = task_samples(haptic, 2000, seed=1)
    tilt = task_tilt(haptic, R)
    assert tilt.max() <= TASK_CONE + 1e-9
    # uniform in solid angle: P(tilt < c) = (1 - cos c) / (1 - cos 26 deg)
    c = 13 * DEG
    expected = (1 - math.cos(c)) / (1 - math.cos(TASK_CONE))
    assert np.mean(tilt < c) == pytest.approx(expected, abs=0.04)
    phi = spmkin.euler_from_rotation(R)[:, 2]
    assert np.degrees(phi).min() >= 40 - 1e-9 and np.degrees(phi).max() <= 60 + 1e-9


def test_reproduce_options_refuse_empty_studies():
    from spmkin.errors import InputError
    from spmkin.studies.reproduce import ReproduceOptions

    for bad in ({"n": 0}, {"n": -3}, {"seeds": 0}, {"sigma": 0.0}):
        with pytest.raises(InputError, match="Expected"):
            ReproduceOptions(**bad)
