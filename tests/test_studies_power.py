"""The power calculation of the report (spmkin.studies.power) against simulation, the
order-statistic interval of the timing medians, the chunked bootstrap, and the studies on
every preset without a warning (what they cannot compute said in words)."""

import math
import warnings

import numpy as np
import pytest
from scipy import stats as sps

from spmkin import Design
from spmkin.design import PRESETS
from spmkin.studies import power
from spmkin.studies import stats as st
from spmkin.studies.accuracy import TWIST, ZXZ_PHI, run_accuracy
from spmkin.studies.maps import run_maps
from spmkin.studies.reproduce.measures import trajectory_lines, trajectory_summary
from spmkin.studies.trajectory import run_trajectory


def _cp_decided(k, n, p0, level=0.95):
    a = (1 - level) / 2
    low = np.where(k == 0, 0.0, sps.beta.ppf(a, np.maximum(k, 1), n - k + 1))
    return low > p0


@pytest.mark.parametrize("n, p1", [(1000, 0.9123), (5000, 0.91), (20000, 0.905)])
def test_fraction_power_matches_simulated_decisions(n, p1):
    rng = np.random.default_rng(n)
    k = rng.binomial(n, p1, size=20000)
    simulated = float(np.mean(_cp_decided(k, n, 0.9)))
    assert abs(power.fraction_power(n, 0.9, p1) - simulated) < 0.012


def test_n_for_fraction_is_the_smallest_n_within_its_grid():
    n = power.n_for_fraction(0.9, 0.01)
    assert power.fraction_power(n, 0.9, 0.91) >= 0.9
    assert power.fraction_power(int(n / 1.03), 0.9, 0.91) < 0.9
    # a claim below its threshold: the same by symmetry of the calculation
    assert power.fraction_power(n, 0.9, 0.89) > 0.85


def test_normal_power_matches_simulated_intervals():
    se1, n, delta = 0.05, 400, 0.006
    rng = np.random.default_rng(3)
    means = rng.normal(delta, se1 / math.sqrt(n), size=40000)
    z = sps.norm.ppf(0.975)
    simulated = float(np.mean(means - z * se1 / math.sqrt(n) > 0))
    assert abs(power.normal_power(se1, n, delta) - simulated) < 0.01
    need = power.n_for_se(se1, delta)
    assert power.normal_power(se1, need, delta) >= 0.9 > power.normal_power(se1, need - 5,
                                                                              delta)


def test_standard_error_is_read_back_from_an_interval():
    iv = st.Interval(0.0, -1.0, 1.0)
    se1 = power.standard_error(iv, 100)
    assert math.isclose(se1 / math.sqrt(100) * 2 * sps.norm.ppf(0.975), 2.0)
    assert power.standard_error(st.Interval(0.0, -math.inf, 1.0), 10) == math.inf
    with pytest.raises(Exception, match="non-zero effect"):
        power.n_for_se(1.0, 0.0)


def test_median_interval_covers_the_median():
    rng = np.random.default_rng(5)
    hits = 0
    for _ in range(2000):
        iv = st.median_interval(rng.exponential(size=15))
        hits += iv.low <= math.log(2) <= iv.high
    assert hits / 2000 >= 0.95


def test_chunked_bootstrap_gives_the_same_resamples(monkeypatch):
    rng = np.random.default_rng(0)
    a, b = np.abs(rng.normal(size=500)), np.abs(rng.normal(size=500))
    whole = st.paired_quantile_difference(a, b, 0.9, 300, seed=4)
    monkeypatch.setattr(st, "_CHUNK", 500 * 7)  # 7 resamples a chunk
    chunked = st.paired_quantile_difference(a, b, 0.9, 300, seed=4)
    assert chunked == whole


@pytest.mark.parametrize("name", PRESETS)
def test_every_study_runs_on_every_preset_without_a_warning(name):
    d = Design.preset(name)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        acc = run_accuracy(d, n=30, seed=1)
        traj = run_trajectory(d, n=21, seed=1)
        lines = trajectory_lines(trajectory_summary(traj), 21)
        run_maps(d, n_psi=7, n_theta=5)
    assert not any("nan" in ln for ln in lines), lines
    # the self-rotation metric means something on every design: never far above the
    # whole orientation error (on orbita3d the ZXZ phi would be meaningless, 140 deg)
    c2 = acc.errors["theta3A"]
    ok = np.isfinite(c2.phi_error) & np.isfinite(c2.geodesic_error)
    if ok.any():
        assert np.all(c2.phi_error[ok] <= 2.0 * c2.geodesic_error[ok] + 1e-9), name
    assert acc.phi_metric == (TWIST if name == "orbita3d" else ZXZ_PHI)
