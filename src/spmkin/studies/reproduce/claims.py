"""The claims the report checks, as data: each statement of the paper, restated as the
paper makes it with its own words quoted beside (``quote``), and each of spmkin's own results,
with the section that measures it, the quantity and the comparison that decide it, the
smallest effect the run must detect (``effect``, for the power calculation of
:mod:`spmkin.studies.power`) and the designs it is measured on (:data:`CLAIMS`).
:meth:`Claim.decide` turns a measured value into a verdict tier (:mod:`spmkin.studies.stats`);
a claim the paper makes from its experiment on the real device (``experimental``) is at best
*consistent in simulation*, never *reproduced*, by a simulation. :meth:`Claim.result` makes
the row the report and ``summary.json`` keep. What the numbers are is computed in
:mod:`.sections`; nothing here runs a study.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ...errors import InputError
from ..stats import (
    CONSISTENT_IN_SIMULATION,
    INCONCLUSIVE,
    NOT_REPRODUCED,
    REPRODUCED,
    Interval,
    verdict,
)

#: Who makes the claim: the paper, or spmkin (its own results, beyond the paper).
PAPER = "paper"
SPMKIN = "spmkin"

#: How a claim is decided from its measured value.
#: ``above`` / ``below``: the 95 % interval against ``threshold`` (three tiers);
#: ``inside``: the interval inside the band ``threshold = (low, high)`` (three tiers);
#: ``value_below``: one measured number strictly below ``threshold`` (two tiers);
#: ``all``: ``(passed, total)`` checks, reproduced when every one passed (two tiers);
#: ``rule``: several quantities, decided by the claim's rule in :data:`RULES`.
COMPARISONS = ("above", "below", "inside", "value_below", "all", "rule")


def _trajectory_rule(fk3_max_deg: float, case2_max_deg: float) -> str:
    ok = fk3_max_deg > 1.0 > case2_max_deg
    wrong = fk3_max_deg < 1.0 and case2_max_deg > 1.0
    return REPRODUCED if ok else NOT_REPRODUCED if wrong else INCONCLUSIVE


def _flat_rule(span_ratio: float) -> str:
    return REPRODUCED if span_ratio < 0.2 else NOT_REPRODUCED if span_ratio > 0.5 \
        else INCONCLUSIVE


def _second_joint_rule(legs: list[Interval]) -> str:
    """The second passive joint beats the first on every leg: each leg's paired p90
    difference (2nd - 1st) wholly below 0; not reproduced when one is wholly above."""
    if all(iv.high < 0 for iv in legs):
        return REPRODUCED
    return NOT_REPRODUCED if any(iv.low > 0 for iv in legs) else INCONCLUSIVE


def _chance_rule(outside: int, total: int, allowed: int) -> str:
    """``outside`` of ``total`` 95 % checks failed; ``allowed`` is what chance alone gives
    in 95 % of runs (the 95 % quantile of Binomial(total, 0.05))."""
    return REPRODUCED if outside <= allowed else NOT_REPRODUCED


def _agile_eye_rule(mle_ok: Interval, rms_over_bound: Interval) -> str:
    ok, r = mle_ok, rms_over_bound
    if ok.low >= 0.95 and 0.9 <= r.low and r.high <= 1.1:
        return REPRODUCED
    if ok.high < 0.95 or r.high < 0.9 or r.low > 1.1:
        return NOT_REPRODUCED
    return INCONCLUSIVE


def _as_built_rule(calibrated_over_true: float, nominal_over_calibrated: float) -> str:
    ratio, gain = calibrated_over_true, nominal_over_calibrated
    return (REPRODUCED if ratio <= 1.1 and gain >= 3 else
            NOT_REPRODUCED if ratio > 1.3 or gain < 1.5 else INCONCLUSIVE)


#: The rules of the claims decided by several quantities (comparison ``rule``), by claim id.
RULES: dict[str, Callable[..., str]] = {
    "trajectory_follow": _trajectory_rule,
    "fk3_phi_flat": _flat_rule,
    "second_joint_better": _second_joint_rule,
    "mc_prediction": _chance_rule,
    "agile_eye_mle": _agile_eye_rule,
    "self_calibration": _as_built_rule,
}


@dataclass(frozen=True)
class Claim:
    """One claim the report checks.

    ``statement`` is the claim as the report words it, restated as the paper makes it;
    ``quote`` the paper's own words; ``quantity`` what is measured and ``rule`` how it is
    decided (the "decided by" column); ``comparison`` (one of :data:`COMPARISONS`) and
    ``threshold`` decide it. ``effect`` is the smallest departure from the threshold, in the
    claim's units, that the run's sample size must detect with 90 % power (None when the claim
    is not decided by a sample, or its sample is fixed). ``experimental``: the paper's claim
    rests on its experiment on the real device, so a simulation can at best be *consistent*
    with it. ``designs`` is None when the claim is measured on the run's design, whichever it
    is, else the presets it is always measured on.

    Examples
    --------
    >>> c = claim("fk4_under_1ms")
    >>> c.section, c.source, c.comparison, c.threshold
    (5, 'paper', 'value_below', 0.001)
    >>> c.decide(40e-6)
    'reproduced'
    """

    id: str
    section: int
    statement: str
    quantity: str
    rule: str
    comparison: str
    threshold: float | tuple[float, float] | None = None
    source: str = PAPER
    designs: tuple[str, ...] | None = None
    quote: str = ""
    effect: float | None = None
    experimental: bool = False

    def __post_init__(self) -> None:
        if self.comparison not in COMPARISONS:
            raise InputError(f"Expected a comparison in {COMPARISONS}, got "
                             f"{self.comparison!r}")
        if self.comparison == "rule" and self.id not in RULES:
            raise InputError(f"Expected a rule for claim {self.id!r} in RULES, got none")

    @property
    def text(self) -> str:
        """The claim as tabled: spmkin's own results are marked "(spmkin)".

        Examples
        --------
        >>> claim("mle4_efficient").text
        '(spmkin) the MLE with theta1A-C + theta3A reaches the bound within 5 %'
        """
        return f"(spmkin) {self.statement}" if self.source == SPMKIN else self.statement

    def decide(self, value: Any) -> str:
        """The verdict tier of the measured ``value``: an :class:`Interval` (``above``,
        ``below``, ``inside``), a number (``value_below``), ``(passed, total)`` (``all``) or
        a dict of the rule's quantities (``rule``).

        Examples
        --------
        >>> claim("case2_90pct_below").decide(Interval(0.903, 0.885, 0.922))
        'inconclusive'
        >>> claim("mle4_efficient").decide(Interval(1.01, 0.97, 1.04))
        'reproduced'
        >>> claim("trajectory_follow").decide({"fk3_max_deg": 145.0, "case2_max_deg": 0.2})
        'consistent in simulation'
        """
        tier = self._decide(value)
        if self.experimental and tier == REPRODUCED:
            return CONSISTENT_IN_SIMULATION
        return tier

    def _decide(self, value: Any) -> str:
        t = self.threshold
        if self.comparison in ("above", "below"):
            assert isinstance(t, float)
            return verdict(value, t, claim_above=self.comparison == "above")
        if self.comparison == "inside":
            assert isinstance(t, tuple)
            lo, hi = t
            return REPRODUCED if lo <= value.low and value.high <= hi else (
                NOT_REPRODUCED if value.high < lo or value.low > hi else INCONCLUSIVE)
        if self.comparison == "value_below":
            assert isinstance(t, float)
            return REPRODUCED if value < t else NOT_REPRODUCED
        if self.comparison == "all":
            passed, total = value
            return REPRODUCED if passed == total else NOT_REPRODUCED
        return RULES[self.id](**value)

    def result(self, measured: str, value: Any, **extra: Any) -> dict:
        """The claim's row: its text, what this run measured (``measured``, the words), the
        rule, the verdict of ``value`` and any ``extra`` fields.

        Examples
        --------
        >>> r = claim("tracker_no_jump").result("max error 0.01 deg", 0.01)
        >>> r["verdict"], r["reproduced"], r["rule"]
        ('reproduced', True, 'max error vs 1 deg')
        """
        tier = self.decide(value)
        return {"id": self.id, "claim": self.text, "quote": self.quote, "measured": measured,
                "rule": self.rule, "verdict": tier, "reproduced": tier == REPRODUCED, **extra}


#: Every claim the report checks, in the order it tables them (the paper's, then spmkin's).
CLAIMS: tuple[Claim, ...] = (
    Claim("case2_90pct_below", 3,
          "Case 2 (theta3A): the phi error of 90 % of the samples is below 0.1 deg",
          "fraction of the case-2 phi errors below 0.1 deg",
          "fraction below 0.1 deg vs 90 %", "above", 0.9,
          quote="The error in 90% of samples of case 2 is less than 0.1°.", effect=0.01),
    Claim("case1_90pct_above", 3,
          "Case 1 (theta2A): the phi error of 90 % of the samples is above 0.1 deg (as "
          "written)",
          "fraction of the case-1 phi errors above 0.1 deg",
          "fraction above 0.1 deg vs 90 %", "above", 0.9,
          quote="On the other side, the error in 90% of sample of case 1 is bigger than 0.1°.",
          effect=0.01),
    Claim("case1_p90_above", 3,
          "Case 1 (theta2A), lenient reading: its 90th percentile is above 0.1 deg",
          "p90 of the case-1 phi errors (deg)", "p90 vs 0.1 deg", "above", 0.1,
          quote="the error in 90% of sample of case 1 is bigger than 0.1°", effect=0.005),
    Claim("case2_better_phi", 3,
          "The second passive joint (case 2) is more accurate than the first (case 1), in the "
          "paper's self-rotation error",
          "paired p90 difference case 2 - case 1 of the phi errors (deg)",
          "p90 difference vs 0", "below", 0.0,
          quote="So we can conclude that placing the sensor in second passive joint A3 is more "
                "accurate than the first passive joint A2.", effect=0.002),
    Claim("case2_better_geodesic", 3,
          "The second passive joint (case 2) is more accurate than the first (case 1), in the "
          "whole orientation error (geodesic)",
          "paired p90 difference case 2 - case 1 of the geodesic errors (deg)",
          "p90 difference vs 0", "below", 0.0,
          quote="placing the sensor in second passive joint A3 is more accurate than the first "
                "passive joint A2.", effect=0.002),
    Claim("fourth_sensor_gain", 3,
          "A 4th sensor highly increases the accuracy of the FKM near the singularity",
          "paired p90 ratio (phi) 3 sensors / case 2",
          "ratio of p90 (phi) vs 3 ('highly' read as more than 3 times)", "above", 3.0,
          quote="adding a 4th sensor highly increase the accuracy of solving the FKM",
          effect=0.2),
    Claim("fk3_phi_flat", 4,
          "With 3 sensors the estimated phi barely varies while the platform's phi is varied "
          "about the singular position",
          "spread (p5-p95) of the 3-sensor phi over the samples after it leaves the motion, "
          "over the true phi's range there (one simulated sweep)",
          "spread ratio vs 0.2 ('almost zero'); > 0.5 contradicts", "rule",
          quote="Unlike the method using three sensors where the variation of the "
                "self-rotation is almost zero, [...]", experimental=True),
    Claim("trajectory_follow", 4,
          "With 4 sensors the variation of phi is seen: the 4-sensor FKM follows phi through "
          "the singularity, the 3-sensor FKM does not",
          "largest geodesic error along the sweep (deg), 3 sensors and case 2",
          "max error vs 1 deg (one simulated sweep)", "rule",
          quote="[...] the variation of φ is noted.", experimental=True),
    Claim("fk4_under_1ms", 5, "4-sensor FKM: a single call takes less than 1 ms",
          "time of one 4-sensor call (s): the upper 95 % bound of the median over the rounds, "
          "the larger of the two poses", "upper bound vs 1 ms",
          "value_below", 1e-3,
          quote="The duration of a single call on a PC (2 core 3.17 GHz) is less than 1 ms"),
    Claim("fk3_100x_slower", 5,
          "A single 3-sensor FKM call takes 100 ms, about 100 times the 4-sensor one",
          "time ratio of one call, 3 sensors / 4 sensors at the generic pose (median of the "
          "rounds, 95 % interval)",
          "ratio vs 30 (within a factor 3 of the paper's 100)", "above", 30.0,
          quote="(100 ms for 3 sensors FKM case)"),
    Claim("fourth_sensor_faster", 5,
          "The 4th sensor strongly decreases the computation time of the FKM",
          "time per sample in a batch, 3 sensors / 4 sensors (median of the rounds, 95 % "
          "interval)", "ratio vs 3 ('strongly' read as more than 3 times)", "above", 3.0,
          quote="The addition of the 4th sensor has strongly decreased the computation time "
                "of FKM."),
    Claim("second_joint_better", 6,
          "The 4th sensor belongs on the second passive joint: it beats the first passive "
          "joint on each of the three legs (symmetric at the central position)",
          "paired geodesic p90 difference 2nd - 1st passive joint, per leg (deg)",
          "every leg's difference vs 0", "rule",
          quote="Given the symmetry of the structure, two cases could be considered [...] "
                "this 4th sensor must be in the second passive joint of leg A to have the "
                "maximum of accuracy.", effect=0.002),
    Claim("mc_prediction", 7,
          "the propagated covariance predicts the p90 error of the closed forms and the MLE",
          "first-order predicted p90 inside the Monte Carlo 95 % interval (no slack), pose by "
          "pose",
          "checks outside vs what chance gives (95 % quantile of Binomial(m, 5 %))", "rule",
          source=SPMKIN),
    Claim("mle4_efficient", 8,
          "the MLE with theta1A-C + theta3A reaches the bound within 5 %",
          "RMS geodesic error over the Cramer-Rao bound's RMS",
          "interval inside [0.95, 1.05]", "inside", (0.95, 1.05), source=SPMKIN),
    Claim("tracker_no_jump", 8,
          "the tracker follows the singular trajectory with no mode jump",
          "largest geodesic error of the tracker along the sweep (deg)",
          "max error vs 1 deg", "value_below", 1.0, source=SPMKIN),
    Claim("agile_eye_mle", 8,
          "where a closed form is ill-posed everywhere (Agile Eye, theta2A), the MLE stays at "
          "the bound",
          "MLE success fraction and RMS / bound about the Agile Eye's central position",
          "MLE ok >= 95 % and RMS / bound inside [0.9, 1.1]", "rule", source=SPMKIN,
          designs=("agile_eye",)),
    Claim("self_calibration", 9,
          "self-calibration from the device's own log recovers the true model's accuracy on "
          "an as-built device",
          "RMS error calibrated / true model and nominal / calibrated model, worst of the "
          "simulated devices",
          "calibrated within 1.1x of true, nominal at least 3x worse", "rule", source=SPMKIN,
          designs=("haptic",)),
)

_BY_ID = {c.id: c for c in CLAIMS}


def claim(claim_id: str) -> Claim:
    """The claim of :data:`CLAIMS` with this id.

    Examples
    --------
    >>> claim("second_joint_better").section
    6
    >>> claim("nope")
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected a claim id such as 'case2_90pct_below', got 'nope'
    """
    if claim_id not in _BY_ID:
        raise InputError(f"Expected a claim id such as {CLAIMS[0].id!r}, got {claim_id!r}")
    return _BY_ID[claim_id]
