"""Section 11 of the report: how the verdicts were decided and how they move. The sample
size of each accuracy claim from its power calculation (:func:`.decisions.sample_sizes`), a
word on multiplicity (the accuracy claims decided again at the Bonferroni level), and the
same claims on other phi windows and reconstructed link angles
(:data:`.decisions.VARIANTS`).
"""

from __future__ import annotations

import math

from ..accuracy import AccuracyResult, run_accuracy
from ..estimators import ALL_PASSIVE_ESTIMATORS, FK3
from ..stats import LEVEL
from . import beyond_prose, decisions, prose
from .claims import claim
from .sections import Context

#: The sensitivity table's short names of the accuracy claims.
SHORT = {"case2_90pct_below": "case 2: 90 % below 0.1", "case1_90pct_above":
         "case 1: 90 % above 0.1", "case1_p90_above": "case 1: p90 above 0.1",
         "case2_better_phi": "case 2 better (phi)", "case2_better_geodesic":
         "case 2 better (geodesic)", "fourth_sensor_gain": "4th sensor x3",
         "second_joint_better": "2nd joint better, 3 legs"}

#: A verdict tier in a table cell.
TIER_CELL = {"reproduced": "reproduced", "inconclusive": "inconclusive",
             "not reproduced": "**not reproduced**",
             "consistent in simulation": "consistent in simulation"}


def sensitivity(ctx: Context, acc: AccuracyResult) -> None:
    """Section 11: sample sizes and power, multiplicity, sensitivity.

    Examples
    --------
    >>> from spmkin.studies.reproduce.sections import _smoke_context, accuracy
    >>> ctx = _smoke_context()
    >>> acc, _ = accuracy(ctx)
    >>> sensitivity(ctx, acc)
    >>> len(ctx.summary["sensitivity"]), sorted(ctx.summary["multiplicity"])[:2]
    (3, ['changed', 'claims'])
    """
    o, b = ctx.options, ctx.body
    b.heading(beyond_prose.SENSITIVITY_HEADING)
    # sample sizes and power
    plan = ctx.summary.get("sample_sizes") or decisions.sample_sizes(acc, o.n_boot, o.seed,
                                                                   o.claims_n_max)
    n = acc.n
    rows = []
    powers = {}
    for cid, row in plan["claims"].items():
        p = decisions.power_at(cid, row, n)
        powers[cid] = p
        unit = "" if cid in ("case2_90pct_below", "case1_90pct_above",
                             "fourth_sensor_gain") else " deg"
        eff = (f"{100 * row['effect']:.1f} points" if unit == "" and cid != "fourth_sensor_gain"
               else f"{100 * row['effect']:.0f} % (ratio 3.6 against 3)"
               if cid == "fourth_sensor_gain" else f"{row['effect']:g}{unit}")
        rows.append([claim(cid).statement, eff, row["n_required"], n, f"{100 * p:.1f} %"])
    b.para(beyond_prose.power_intro(ctx.summary.get("accuracy_n", {}).get("pilot", o.n),
                             o.claims_n_max))
    b.table(beyond_prose.POWER_HEADER, rows, caption=beyond_prose.power_caption(n))
    ctx.summary["power"] = {cid: {**plan["claims"][cid], "n": n, "power": powers[cid]}
                            for cid in plan["claims"]}
    # multiplicity
    m = len(ctx.summary["claims"])
    level = 1 - (1 - LEVEL) / max(m, 1)
    strict = decisions.accuracy_values(acc, o.n_boot, o.seed, level)
    base = {c["id"]: c["verdict"] for c in ctx.summary["claims"]}
    changed = []
    for cid in decisions.ACCURACY_CLAIMS:
        if cid in base:
            t = decisions.decide(cid, strict[cid])
            if t != base[cid]:
                changed.append((claim(cid).statement, base[cid], t))
    b.para(beyond_prose.multiplicity(m, level, changed))
    ctx.summary["multiplicity"] = {"claims": m, "level": level,
                                   "changed": [list(c) for c in changed]}
    # sensitivity to the phi window and the link angles
    n_s = o.sensitivity_n or n
    table = []
    record = []
    for label, design, window, singular in decisions.sensitivity_variants(o.sensitivity_few):
        ctx.say(f"sensitivity: {label}")
        if window is None:
            table.append([label, "no central parallel singularity: not run"]
                         + [""] * (len(SHORT) + 1))
            record.append({"variant": label, "run": False})
            continue
        v_acc = run_accuracy(design, n=n_s, sigma=o.sigma, seed=o.seed + 2000,
                             phi_range=window, estimators=(FK3,) + ALL_PASSIVE_ESTIMATORS)
        values = decisions.accuracy_values(v_acc, o.n_boot, o.seed)
        tiers = {cid: decisions.decide(cid, values[cid]) for cid in SHORT}
        fails = decisions.three_sensor_failures(v_acc)
        win = f"[{math.degrees(window[0]):.1f}, {math.degrees(window[1]):.1f}]"
        table.append([label, win + ("" if singular is None else
                                    f" (singular {math.degrees(singular):.1f})"),
                      prose.pct(values["case2_90pct_below"]),
                      f"{100 * fails['fraction'].value:.1f} %"]
                     + [TIER_CELL[tiers[c]] for c in SHORT])
        record.append({"variant": label, "run": True, "window_deg": [
            math.degrees(w) for w in window], "tiers": tiers,
            "case2_below": values["case2_90pct_below"].as_dict(),
            "fk3_far_off": fails["fraction"].as_dict(), "n": n_s})
    b.para(beyond_prose.sensitivity_intro(n_s))
    b.table(beyond_prose.SENSITIVITY_HEADER + [SHORT[c] for c in SHORT], table,
            caption=beyond_prose.sensitivity_caption())
    b.para(beyond_prose.sensitivity_conclusion(record, SHORT))
    ctx.summary["sensitivity"] = record
