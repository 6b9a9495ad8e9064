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
    assert claim("mc_prediction").decide((12, 12)) == REPRODUCED
    traj = claim("trajectory_follow")
    assert traj.decide({"fk3_max_deg": 148.0, "case2_max_deg": 0.16}) == REPRODUCED
    assert traj.decide({"fk3_max_deg": 0.5, "case2_max_deg": 2.0}) == NOT_REPRODUCED
    assert traj.decide({"fk3_max_deg": 3.0, "case2_max_deg": 2.0}) == INCONCLUSIVE
    place = claim("theta3A_best")
    assert place.decide({"theta3A_best": True, "others_tied": False,
                         "theta3A_tied": True}) == REPRODUCED
    assert place.decide({"theta3A_best": True, "others_tied": True,
                         "theta3A_tied": True}) == INCONCLUSIVE
    assert place.decide({"theta3A_best": False, "others_tied": True,
                         "theta3A_tied": True}) == INCONCLUSIVE
    assert place.decide({"theta3A_best": False, "others_tied": True,
                         "theta3A_tied": False}) == NOT_REPRODUCED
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


def test_an_interrupted_run_writes_the_report_and_raises_again(tmp_path):
    started = []

    def progress(message):
        started.append(message)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        reproduce(Design.preset("haptic"), tmp_path, ReproduceOptions.smoke(),
                  progress=progress)
    assert started == ["mechanism pictures"]
    md = (tmp_path / "report.md").read_text()
    assert "The run was interrupted" in md and "**Table 1.**" in md
    summary = json.loads((tmp_path / "data" / "summary.json").read_text())
    assert summary["interrupted"] and summary["claims"] == []


def test_import_spmkin_does_not_load_the_studies():
    code = ("import sys, spmkin; print(sorted(m for m in sys.modules "
            "if m.startswith('spmkin.studies') or m in ('matplotlib', 'scipy.stats')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
