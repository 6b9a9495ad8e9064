"""The parts of ``spmkin reproduce`` apart: the claims as data and their verdict rules, the
report's assembly, an interrupted run, and that ``import spmkin`` does not load the studies."""

import json
import subprocess
import sys

import pytest

from spmkin import Design
from spmkin.errors import InputError
from spmkin.studies.reproduce import CLAIMS, Claim, ReproduceOptions, claim, reproduce
from spmkin.studies.reproduce.claims import COMPARISONS, PAPER, RULES, SPMKIN
from spmkin.studies.stats import CONSISTENT_IN_SIMULATION as CONSISTENT
from spmkin.studies.stats import INCONCLUSIVE, NOT_REPRODUCED, REPRODUCED, Interval


def test_claims_are_unique_ordered_and_decidable():
    ids = [c.id for c in CLAIMS]
    assert len(set(ids)) == len(ids)
    assert all(c.comparison in COMPARISONS for c in CLAIMS)
    # the paper's claims come first, each group in the order of the report's sections
    sources = [c.source for c in CLAIMS]
    assert sources == sorted(sources, key=[PAPER, SPMKIN].index)
    for group in (PAPER, SPMKIN):
        sec = [c.section for c in CLAIMS if c.source == group]
        assert sec == sorted(sec)
    assert all(c.text.startswith("(spmkin) ") == (c.source == SPMKIN) for c in CLAIMS)
    assert {c.id for c in CLAIMS if c.comparison == "rule"} == set(RULES)
    assert claim("agile_eye_mle").designs == ("agile_eye",)
    assert claim("case2_90pct_below").designs is None


def test_a_claim_without_its_rule_or_with_an_unknown_comparison_is_refused():
    with pytest.raises(InputError, match="Expected a comparison"):
        Claim("x", 1, "s", "q", "r", "equal")
    with pytest.raises(InputError, match="Expected a rule"):
        Claim("x", 1, "s", "q", "r", "rule")
    with pytest.raises(InputError, match="Expected a claim id"):
        claim("missing")


def test_verdict_rules_keep_their_edges():
    # a single value: strictly below, two tiers (equal is not below)
    assert claim("tracker_no_jump").decide(1.0) == NOT_REPRODUCED
    assert claim("fk4_under_1ms").decide(0.999e-3) == REPRODUCED
    # a band: the whole interval inside (ends included), outside, or straddling
    band = claim("mle4_efficient")
    assert band.decide(Interval(1.0, 0.95, 1.05)) == REPRODUCED
    assert band.decide(Interval(0.9, 0.85, 0.94)) == NOT_REPRODUCED
    assert band.decide(Interval(1.0, 0.9, 1.0)) == INCONCLUSIVE
    traj = claim("trajectory_follow")
    assert traj.decide({"fk3_max_deg": 0.5, "case2_max_deg": 2.0}) == NOT_REPRODUCED
    assert traj.decide({"fk3_max_deg": 3.0, "case2_max_deg": 2.0}) == INCONCLUSIVE
    # the simulated experiment is at best consistent in simulation, never reproduced
    assert traj.decide({"fk3_max_deg": 148.0, "case2_max_deg": 0.16}) == CONSISTENT
    flat = claim("fk3_phi_flat")
    assert flat.decide({"span_ratio": 0.13}) == CONSISTENT
    assert flat.decide({"span_ratio": 0.3}) == INCONCLUSIVE
    assert flat.decide({"span_ratio": 0.9}) == NOT_REPRODUCED
    # placement: the second passive joint beats the first on every leg
    place = claim("second_joint_better")
    below, straddle, above = (Interval(-0.009, -0.01, -0.008), Interval(0.0, -0.001, 0.001),
                              Interval(0.01, 0.008, 0.012))
    assert place.decide({"legs": [below] * 3}) == REPRODUCED
    assert place.decide({"legs": [below, below, straddle]}) == INCONCLUSIVE
    assert place.decide({"legs": [below, above, straddle]}) == NOT_REPRODUCED
    # chance: up to the 95 % quantile of Binomial(m, 0.05) checks may fail
    mc = claim("mc_prediction")
    assert mc.decide({"outside": 1, "total": 12, "allowed": 2}) == REPRODUCED
    assert mc.decide({"outside": 3, "total": 12, "allowed": 2}) == NOT_REPRODUCED
    built = claim("self_calibration")
    assert built.decide({"calibrated_over_true": 1.09,
                         "nominal_over_calibrated": 14.9}) == REPRODUCED
    assert built.decide({"calibrated_over_true": 1.2,
                         "nominal_over_calibrated": 14.9}) == INCONCLUSIVE
    assert built.decide({"calibrated_over_true": 1.31,
                         "nominal_over_calibrated": 14.9}) == NOT_REPRODUCED
    eye = claim("agile_eye_mle")
    assert eye.decide({"mle_ok": Interval(1.0, 0.988, 1.0),
                       "rms_over_bound": Interval(1.018, 0.936, 1.108)}) == INCONCLUSIVE
    assert eye.decide({"mle_ok": Interval(1.0, 0.988, 1.0),
                       "rms_over_bound": Interval(1.0, 0.95, 1.05)}) == REPRODUCED


def test_an_interrupted_run_keeps_the_previous_report_and_says_incomplete(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "report.md").write_text("the previous, complete report")
    (out / "stale.csv").write_text("a file of an earlier run")
    started = []

    def progress(message):
        started.append(message)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        reproduce(Design.preset("haptic"), out, ReproduceOptions.smoke(), progress=progress)
    assert started == ["mechanism pictures"]
    # the previous report is untouched
    assert (out / "report.md").read_text() == "the previous, complete report"
    part = tmp_path / "rep.interrupted"
    md = (part / "report.md").read_text()
    assert "interrupted, incomplete" in md.splitlines()[0]
    assert "this report is incomplete" in md and "**Table 1.**" in md
    assert "the sections above are complete" not in md
    summary = json.loads((part / "data" / "summary.json").read_text())
    assert summary["interrupted"] and summary["claims"] == []
    # no temporary folder is left behind
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep", "rep.interrupted"]


def test_replace_moves_the_new_run_in_and_the_old_one_out(tmp_path):
    from spmkin.studies.reproduce.run import _replace

    out, new = tmp_path / "rep", tmp_path / ".new"
    (out / "data").mkdir(parents=True)
    (out / "data" / "stale.csv").write_text("a file of an earlier run")
    (out / "report.md").write_text("old")
    (out / "notes.txt").write_text("the user's own file")
    (new / "data").mkdir(parents=True)
    (new / "data" / "summary.json").write_text("{}")
    (new / "report.md").write_text("new")
    _replace(new, out)
    assert sorted(p.name for p in out.iterdir()) == ["data", "notes.txt", "report.md"]
    assert [p.name for p in (out / "data").iterdir()] == ["summary.json"]
    assert (out / "report.md").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


@pytest.mark.slow  # a whole smoke run: about a minute on a shared machine
def test_a_complete_run_replaces_the_previous_report_whole(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "data").mkdir()
    (out / "data" / "stale.csv").write_text("a file of an earlier run")
    reproduce(Design.preset("haptic"), out, ReproduceOptions.smoke())
    assert not (out / "data" / "stale.csv").exists()  # nothing of the earlier run is left
    assert (out / "report.md").exists() and (out / "data" / "summary.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_import_spmkin_does_not_load_the_studies():
    code = ("import sys, spmkin; print(sorted(m for m in sys.modules "
            "if m.startswith('spmkin.studies') or m in ('matplotlib', 'scipy.stats')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
