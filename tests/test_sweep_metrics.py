"""The sweep's error metrics count every non-ok verdict: ``cf_p90_deg`` is ``inf`` exactly
when more than 10 % of the samples are flagged, and ``*_flagged_fraction`` says how many
(``cf_ill_posed_fraction`` used to be the only count, so an inf p90 could show 0 there)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from spmkin.cli import main
from spmkin.errors import InputError
from spmkin.status import Status
from spmkin.sweep import metrics
from spmkin.sweep.engine import read_dataset, run_sweep
from spmkin.sweep.grid import design_grid, parse_values, parse_working_modes
from spmkin.sweep.metrics import SweepSpec, evaluate_design

EYE = design_grid([90.0], [90.0], [math.degrees(math.acos(1 / math.sqrt(3)))], [90.0])[0]
SPEC = SweepSpec(sensors=("theta3A",), samples=40, cone_deg=20.0, phi_deg=(-10.0, 10.0),
                 mle=False)


@pytest.mark.parametrize("n_flagged,finite", [(0, True), (4, True), (5, False), (20, False)])
def test_p90_is_inf_exactly_when_more_than_a_tenth_is_flagged(monkeypatch, n_flagged, finite):
    real = metrics.forward_kinematics_redundant

    def flagging(*args, **kwargs):  # the first n_flagged samples uncertain (not ill-posed)
        res = real(*args, **kwargs)
        R = np.where(np.isfinite(res.R).all(axis=(-2, -1))[:, None, None], res.R, np.eye(3))
        status = np.full(len(R), Status.OK, np.int8)
        status[:n_flagged] = Status.UNCERTAIN
        return SimpleNamespace(R=R, status=status, ok=status == Status.OK)

    monkeypatch.setattr(metrics, "forward_kinematics_redundant", flagging)
    (row,) = evaluate_design(EYE, SPEC)
    assert row["cf_ill_posed_fraction"] == 0.0
    assert row["cf_flagged_fraction"] == n_flagged / 40
    assert math.isfinite(row["cf_p90_deg"]) is finite


def test_flagged_fraction_is_stored_and_bounds_the_ill_posed_one(tmp_path):
    spec = SweepSpec(sensors=("theta2A", "theta3A"), samples=50, cone_deg=20.0,
                     phi_deg=(-10.0, 10.0))
    run_sweep([EYE], spec, tmp_path / "s", workers=0)
    d = read_dataset(tmp_path / "s")
    n = d["samples"][0] * spec.draws
    for i in range(len(d["key"])):
        cf, ill, mle = (d["cf_flagged_fraction"][i], d["cf_ill_posed_fraction"][i],
                        d["mle_flagged_fraction"][i])
        assert 0.0 <= ill <= cf <= 1.0 and 0.0 <= mle <= 1.0
        assert math.isinf(d["cf_p90_deg"][i]) == (round(cf * n) > n // 10)
        assert math.isinf(d["mle_p90_deg"][i]) == (round(mle * n) > n // 10)


@pytest.mark.parametrize("text", ["nan", "30,inf", "nan:90:5", "30:inf:5"])
def test_grid_values_refuse_nan_and_inf(text):
    with pytest.raises(InputError, match="Expected --.* as start:stop:step"):
        parse_values(text, "beta")


@pytest.mark.parametrize("text", ["++", "+++,", "", "+x", "1,1", "1,2,1", "a,b,c"])
def test_malformed_working_modes_are_input_errors(text):
    with pytest.raises(InputError, match="--working-mode"):
        parse_working_modes(text)


def test_sweep_command_refuses_a_nan_range_with_one_line(tmp_path, capsys):
    code = main(["sweep", "--alpha1", "nan", "--alpha2", "90", "--out", str(tmp_path / "s"),
                 "--workers", "0"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--alpha1" in err


@pytest.mark.parametrize("kwargs", [{"samples": 0}, {"draws": 0}, {"sigma_deg": math.nan},
                                    {"sigma_deg": 0.0}, {"cone_deg": -1.0},
                                    {"phi_deg": (60.0, 40.0)}, {"phi_deg": (math.nan, 1.0)},
                                    {"sensors": ()}, {"sensors": ("theta1A",)},
                                    {"samples": 2.5}])
def test_sweep_spec_refuses_settings_that_would_give_nan_metrics(kwargs):
    with pytest.raises(InputError):
        SweepSpec(**kwargs)


def test_record_writer_refuses_an_unknown_format_with_a_typed_error():
    from spmkin.stream.sinks import RecordWriter

    with pytest.raises(InputError, match="expected format csv or jsonl"):
        RecordWriter("xml")
