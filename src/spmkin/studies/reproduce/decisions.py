"""How the report decides the paper's accuracy claims: the claims of section 3 and the
placement claim from one accuracy sample (:func:`decide_accuracy`), the sample size each
claim needs from a pilot sample (:func:`sample_sizes`, the power calculation of
:mod:`spmkin.studies.power`), and the same claims on other phi windows and link angles
(:func:`sensitivity_variants`, :func:`variant_design`). Numbers and tiers only; the words are
:mod:`.prose`'s, the sections :mod:`.sections`' and :mod:`.sensitivity`'s.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...design import Design
from ...jacobians import parallel_dexterity
from .. import power
from ..accuracy import AccuracyResult
from ..stats import (
    LEVEL,
    Interval,
    fraction_below,
    paired_quantile_difference,
    paired_quantile_ratio,
    quantile_interval,
)
from .claims import claim
from .measures import case1_fraction_above, in_deg
from .options import DEG, THRESHOLD

#: The claims decided on the accuracy sample, in the report's order.
ACCURACY_CLAIMS = ("case2_90pct_below", "case1_90pct_above", "case1_p90_above",
                   "case2_better_phi", "case2_better_geodesic", "fourth_sensor_gain",
                   "second_joint_better")


def accuracy_values(acc: AccuracyResult, n_boot: int, seed: int,
                    level: float = LEVEL) -> dict[str, Any]:
    """The value (an :class:`Interval`, in deg where it is an angle, or a list of them) that
    decides each claim of :data:`ACCURACY_CLAIMS`, at the confidence ``level``.

    Examples
    --------
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> v = accuracy_values(run_accuracy(Design.preset("haptic"), n=40), 50, 0)
    >>> sorted(v) == sorted(ACCURACY_CLAIMS), len(v["second_joint_better"])
    (True, 3)
    """
    e = acc.errors
    c1, c2, f3 = e["theta2A"], e["theta3A"], e["fk3"]
    out: dict[str, Any] = {
        "case2_90pct_below": fraction_below(c2.phi_error, THRESHOLD, level),
        "case1_90pct_above": case1_fraction_above(c1, level),
        "case1_p90_above": in_deg(quantile_interval(c1.phi_error, 0.9, level)),
        "case2_better_phi": in_deg(paired_quantile_difference(
            c2.phi_error, c1.phi_error, 0.9, n_boot, seed, level)),
        "case2_better_geodesic": in_deg(paired_quantile_difference(
            c2.geodesic_error, c1.geodesic_error, 0.9, n_boot, seed, level)),
        "fourth_sensor_gain": paired_quantile_ratio(f3.phi_error, c2.phi_error, 0.9, n_boot,
                                                    seed, level),
    }
    legs = []
    for k in "ABC":
        if f"theta3{k}" in e and f"theta2{k}" in e:
            legs.append(in_deg(paired_quantile_difference(
                e[f"theta3{k}"].geodesic_error, e[f"theta2{k}"].geodesic_error, 0.9, n_boot,
                seed, level)))
    out["second_joint_better"] = legs
    return out


def decide(claim_id: str, value) -> str:
    """The tier of one accuracy claim from its value of :func:`accuracy_values`.

    Examples
    --------
    >>> decide("second_joint_better", [Interval(-0.01, -0.02, -0.005)] * 3)
    'reproduced'
    """
    if claim_id == "second_joint_better":
        return claim(claim_id).decide({"legs": value})
    return claim(claim_id).decide(value)


def sample_sizes(pilot: AccuracyResult, n_boot: int, seed: int, n_max: int) -> dict:
    """The sample size each accuracy claim needs for 90 % power against its effect
    (``Claim.effect``), from the pilot sample's standard errors (fractions exact); returns
    ``{"n": the run's n (the largest need, capped at n_max, at least the pilot's n),
    "claims": {id: {"effect", "n_required", "se1"}}}``.

    Examples
    --------
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> plan = sample_sizes(run_accuracy(Design.preset("haptic"), n=200), 50, 0, 30000)
    >>> 8000 < plan["claims"]["case2_90pct_below"]["n_required"] < 11000, plan["n"] <= 30000
    (True, True)
    """
    values = accuracy_values(pilot, n_boot, seed)
    out: dict = {}
    for cid in ACCURACY_CLAIMS:
        c = claim(cid)
        effect = c.effect
        assert effect is not None
        if cid in ("case2_90pct_below", "case1_90pct_above"):
            assert isinstance(c.threshold, float)
            need = power.n_for_fraction(c.threshold, effect)
            se1 = math.sqrt(c.threshold * (1 - c.threshold))
        elif cid == "fourth_sensor_gain":
            # a ratio: its effect is relative (ratio 3 (1 + effect) against 3), on the log
            # scale where its standard error does not grow with the ratio
            v = values[cid]
            log_iv = Interval(math.log(v.value), math.log(max(v.low, 1e-300)),
                              math.log(v.high)) if v.low > 0 else Interval(0, -math.inf, 0)
            se1 = power.standard_error(log_iv, pilot.n)
            need = power.n_for_se(se1, math.log1p(effect))
        else:
            v = values[cid]
            ivs = v if isinstance(v, list) else [v]
            se1 = max(power.standard_error(iv, pilot.n) for iv in ivs) if ivs else math.inf
            need = power.n_for_se(se1, effect)
        out[cid] = {"effect": effect, "n_required": int(need), "se1": float(se1)}
    n = int(min(n_max, max([pilot.n] + [v["n_required"] for v in out.values()])))
    return {"n": n, "claims": out}


def power_at(claim_id: str, plan_row: dict, n: int) -> float:
    """The power at ``n`` samples against the claim's effect (all three legs together for the
    placement claim: the product of the legs' powers, a lower bound for correlated legs).

    Examples
    --------
    >>> round(power_at("case2_90pct_below", {"effect": 0.01, "se1": 0.3}, 20000), 3)
    0.998
    """
    c = claim(claim_id)
    if claim_id in ("case2_90pct_below", "case1_90pct_above"):
        assert isinstance(c.threshold, float)
        return power.fraction_power(n, c.threshold, c.threshold + plan_row["effect"])
    effect = plan_row["effect"]
    if claim_id == "fourth_sensor_gain":
        effect = math.log1p(effect)
    p = power.normal_power(plan_row["se1"], n, effect)
    return p ** 3 if claim_id == "second_joint_better" else p


def singular_phi(design: Design) -> float | None:
    """The self-rotation (rad) at the central position where the parallel dexterity eta_A
    is smallest, or None when it stays above 0.05 (no parallel singularity there).

    Examples
    --------
    >>> round(math.degrees(singular_phi(Design.preset("haptic"))), 1)
    50.0
    """
    phi = np.radians(np.arange(-180.0, 180.0, 0.25))
    eta = parallel_dexterity(design, design.central_rotation(phi))
    eta = np.where(np.isfinite(eta), eta, np.inf)
    i = int(np.argmin(eta))
    if not eta[i] < 0.05:
        return None
    fine = phi[i] + np.radians(np.linspace(-0.25, 0.25, 201))
    e2 = parallel_dexterity(design, design.central_rotation(fine))
    return float(fine[int(np.nanargmin(e2))])


def variant_design(alpha1_deg: float, alpha2_deg: float) -> Design:
    """The haptic reconstruction with other link angles (same base, platform and working
    mode).

    Examples
    --------
    >>> variant_design(50, 105).describe() == Design.preset("haptic").describe().replace(
    ...     "haptic", "haptic alpha1 50, alpha2 105")
    True
    """
    h = Design.preset("haptic")
    assert h.beta is not None and h.eta0 is not None
    return Design(alpha1=math.radians(alpha1_deg), alpha2=math.radians(alpha2_deg),
                  beta=h.beta, eta0=h.eta0, base="orthogonal", working_mode=h.working_mode,
                  name=f"haptic alpha1 {alpha1_deg:g}, alpha2 {alpha2_deg:g}")


#: The variants of the sensitivity section: (label, alpha1, alpha2 (deg), half-width of the
#: phi window (deg), its centre: "50" or "singular" (the variant's own singular phi)).
VARIANTS = (
    ("reconstruction, phi in [40, 60] (the run's choices)", 50.0, 105.0, 10.0, "50"),
    ("phi in [45, 55]", 50.0, 105.0, 5.0, "50"),
    ("phi in [48, 52]", 50.0, 105.0, 2.0, "50"),
    ("phi in [30, 70]", 50.0, 105.0, 20.0, "50"),
    ("alpha1 = 45 deg", 45.0, 105.0, 10.0, "singular"),
    ("alpha1 = 55 deg", 55.0, 105.0, 10.0, "singular"),
    ("alpha2 = 100 deg", 50.0, 100.0, 10.0, "singular"),
    ("alpha2 = 110 deg", 50.0, 110.0, 10.0, "singular"),
)


def sensitivity_variants(quick: bool = False):
    """The variants to run: (label, design, phi window (rad) or None when the variant has no
    central parallel singularity, its singular phi (rad) or None).

    Examples
    --------
    >>> rows = sensitivity_variants()
    >>> rows[0][0][:14], [round(math.degrees(x)) for x in rows[0][2]]
    ('reconstruction', [40, 60])
    """
    out = []
    chosen = VARIANTS if not quick else VARIANTS[:2] + VARIANTS[4:5]
    for label, a1, a2, half, centre in chosen:
        d = Design.preset("haptic") if (a1, a2) == (50.0, 105.0) else variant_design(a1, a2)
        ps = singular_phi(d)
        if centre == "50":
            mid: float | None = 50 * DEG
        else:
            mid = ps
        window = None if mid is None else (mid - half * DEG, mid + half * DEG)
        out.append((label, d, window, ps))
    return out


def three_sensor_failures(acc: AccuracyResult, limit_deg: float = 10.0) -> dict:
    """The 3-sensor estimates that err by more than ``limit_deg``: their fraction (exact
    interval), median error (deg), and how far their true phi lies from the singular one
    (the mean phi of the failures, deg).

    Examples
    --------
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> f = three_sensor_failures(run_accuracy(Design.preset("haptic"), n=100))
    >>> sorted(f)
    ['fraction', 'median_error_deg', 'n', 'phi_max_deg', 'phi_min_deg']
    """
    e = np.nan_to_num(acc.errors["fk3"].geodesic_error, nan=np.inf)
    bad = e > limit_deg * DEG
    k = int(bad.sum())
    phis = np.degrees(acc.phi_true[bad])
    fin = e[bad][np.isfinite(e[bad])]
    return {"n": k,
            "fraction": fraction_below(-bad.astype(float), -0.5),
            "median_error_deg": float(np.degrees(np.median(fin))) if fin.size else math.nan,
            "phi_min_deg": float(phis.min()) if k else math.nan,
            "phi_max_deg": float(phis.max()) if k else math.nan}


def interval_list(ivs: list[Interval], spec: str = "+.4f") -> str:
    """Intervals joined with "; ", for a table cell.

    Examples
    --------
    >>> interval_list([Interval(-0.01, -0.02, 0.0)])
    '-0.0100 [-0.0200, +0.0000]'
    """
    return "; ".join(iv.format(spec) for iv in ivs)
