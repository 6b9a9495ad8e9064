"""The report's sections beyond the paper: which passive joint (placement), the whole
workspace, the fusion of every sensor, as-built devices and spmkin's own checks. Each function
takes the run's :class:`~.sections.Context`, writes its data file and figures and puts its
words (:mod:`.beyond_prose`) into the report; the paper's own sections are in :mod:`.sections`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import binom

from ...calibration.study import as_built_study
from ...design import Design
from ...fusion.bound import crb, rms_bound
from ...fusion.mle import estimate as mle
from ...inverse import inverse_kinematics
from ...rotations import geodesic_angle, rotation_from_rotvec
from .. import stats
from ..accuracy import AccuracyResult, noisy_readings
from ..estimators import CASE1
from ..estimators import estimate as closed_form
from ..figures import (
    figure_as_built,
    figure_cdf,
    figure_placement,
    figure_workspace,
)
from ..fusion_extra import accuracy_bounds
from ..stats import (
    REPRODUCED,
    Interval,
    paired_quantile_difference,
    quantile_interval,
    verdict,
)
from ..trajectory import TrajectoryResult
from ..workspace import (
    monte_carlo_p90,
    placement_over_workspace,
    predicted_p90,
    run_workspace_maps,
    task_samples,
)
from . import beyond_prose, decisions, prose
from .claims import claim
from .files import (
    write_csv,
    write_workspace,
)
from .measures import (
    error_intervals,
    in_deg,
    paired_rms_ratio,
    placement_rows,
    rms_ratio,
)
from .options import DEG, ReproduceOptions
from .prose import fmt, pct
from .sections import Context


# ------------------------------------------------------------------ beyond the paper
def placement(ctx: Context, acc: AccuracyResult) -> list[dict]:
    """Section 6: which passive joint for a single 4th sensor, at the central position, and
    the paper's placement claim read with the symmetry it invokes (the second passive joint
    beats the first, on each leg); writes ``data/placement.csv``. The "best" of the six is
    shown but decides nothing: the three legs are identically distributed at this position,
    so a best picked from the same data is noise.

    Examples
    --------
    >>> from spmkin.studies.reproduce.sections import _smoke_context
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> ctx = _smoke_context()
    >>> rows = placement(ctx, run_accuracy(ctx.design, n=40, sigma=ctx.options.sigma))
    >>> len(rows), ctx.summary["placement_central"]["best"] in [r["sensor"] for r in rows]
    (6, True)
    """
    o, b = ctx.options, ctx.body
    ctx.say("placement")
    b.heading(prose.PLACEMENT_HEADING)
    rows = placement_rows(acc, o.n_boot, o.seed)
    best = min(rows, key=lambda r: r["geo_p90"].value)
    tied = [r["sensor"] for r in rows if r["tied_with_best"] and r is not best]
    b.para(prose.PLACEMENT_INTRO)
    table = []
    for r in rows:
        s = r["sensor"]
        table.append([s + (" (case 1)" if s == "theta2A" else " (case 2)"
                           if s == "theta3A" else ""), s[6],
                      "1st passive" if s[5] == "2" else "2nd passive",
                      fmt(r["geo_p50"]), fmt(r["geo_p90"]),
                      "smallest" if r is best else fmt(r["diff_to_best"], "+.4f"),
                      fmt(r["phi_p90"]),
                      "yes" if r["tied_with_best"] and r is not best else
                      ("-" if r is best else "no")])
    b.table(prose.PLACEMENT_HEADER, table, caption=prose.PLACEMENT_CAPTION)
    legs = decisions.accuracy_values(acc, o.n_boot, o.seed)["second_joint_better"]
    per_leg = []
    for k, d in zip("ABC", legs, strict=True):
        dphi = in_deg(paired_quantile_difference(acc.errors[f"theta3{k}"].phi_error,
                                                 acc.errors[f"theta2{k}"].phi_error, 0.9,
                                                 o.n_boot, o.seed))
        per_leg.append((k, d, dphi))
    word = prose.SECOND_BETTER_WORD
    b.table(prose.PER_LEG_HEADER,
            [[k, fmt(d, "+.4f"), word[verdict(d, 0.0, claim_above=False)],
              fmt(dphi, "+.4f"), word[verdict(dphi, 0.0, claim_above=False)]]
             for k, d, dphi in per_leg],
            caption=prose.PER_LEG_CAPTION)
    ctx.fig(lambda: figure_placement(rows, "Single 4th sensor at the central position"),
            "placement", prose.placement_caption(best["sensor"], tied))
    tier = claim("second_joint_better").decide({"legs": legs})
    b.para(prose.placement_conclusion(best["sensor"], fmt(best["geo_p90"]), tied,
                                      tier == REPRODUCED, ctx.last_table()))
    ctx.summary["claims"].append(claim("second_joint_better").result(
        "geodesic p90 2nd - 1st: " + "; ".join(f"leg {k} {fmt(d, '+.4f')}"
                                                for k, d, _ in per_leg) + " deg",
        {"legs": legs}, n=acc.n))
    write_csv(ctx.out / "data" / "placement.csv",
              ["sensor", "geo_p50_deg", "geo_p50_low", "geo_p50_high", "geo_p90_deg",
               "geo_p90_low", "geo_p90_high", "phi_p90_deg", "phi_p90_low", "phi_p90_high",
               "diff_to_best_deg", "diff_low", "diff_high", "tied_with_best"],
              [[r["sensor"]] + [x for k in ("geo_p50", "geo_p90", "phi_p90", "diff_to_best")
                                for x in (r[k].value, r[k].low, r[k].high)]
               + [int(r["tied_with_best"])] for r in rows])
    ctx.summary["placement_central"] = {
        "best": best["sensor"], "tied": tied,
        "rows": [{k: (v.as_dict() if isinstance(v, Interval) else v) for k, v in r.items()}
                 for r in rows]}
    return rows


def workspace(ctx: Context) -> None:
    """Section 7: the predicted error over the whole workspace, its Monte Carlo check and the
    placement over the task workspace; writes ``data/workspace.csv``.

    Examples
    --------
    >>> from spmkin.studies.reproduce.sections import _smoke_context
    >>> ctx = _smoke_context()
    >>> workspace(ctx)
    >>> sorted(ctx.summary["workspace_breakdown_fraction"])[:2], ctx.summary["placement_task"]["n"]
    (['mle:theta3A', 'theta2A'], 20)
    """
    d, o, b = ctx.design, ctx.options, ctx.body
    ctx.say("whole workspace")
    b.heading(beyond_prose.WORKSPACE_HEADING)
    # placement over the task workspace, from the propagated covariance
    R_task = task_samples(d, o.workspace_samples, seed=o.seed)
    pw = placement_over_workspace(d, R_task, o.sigma)
    summ = pw.summary()
    best_task = min(summ, key=lambda r: r["cf_median_p90_deg"])["sensor"]
    order = ["theta2A", "theta3A"] + ([best_task] if best_task not in ("theta2A", "theta3A")
                                      else []) + ["mle:theta3A"]
    labels = {"theta2A": "case 1: theta2A", "theta3A": "case 2: theta3A",
              best_task: f"{best_task} (best in task)" if best_task not in
              ("theta2A", "theta3A") else best_task, "mle:theta3A": "MLE: theta1A-C + "
              "theta3A"}
    ws = run_workspace_maps(d, o.sigma, tuple(order), labels, n_psi=o.workspace_size[0],
                            n_theta=o.workspace_size[1],
                            condition_sensors=tuple(s for s in order if ":" not in s))
    write_workspace(ctx.out / "data" / "workspace.csv", ws)
    b.para(beyond_prose.WORKSPACE_INTRO)
    assert ws.tilt is not None and ws.reachable is not None  # run_workspace_maps sets them
    cone = ws.tilt <= 26 * DEG
    broken = {}
    for key in order:
        v = ws.p90[key]
        reach = ws.reachable
        bad = np.where(reach, v > 0.2 * DEG, False) | (reach & ~np.isfinite(v))
        broken[key] = (float(bad[reach].mean()),
                       float(bad[:, cone][reach[:, cone]].mean()) if cone.any() else 0.0)
    ctx.fig(lambda: figure_workspace(ws, order, best_task), "workspace",
            beyond_prose.workspace_caption([(labels[k], broken[k][0], broken[k][1])
                                            for k in order]))
    ctx.summary["workspace_breakdown_fraction"] = {
        k: {"reachable": v[0], "task_cone": v[1]} for k, v in broken.items()}
    # Monte Carlo check of the prediction at a few poses
    checks = []
    pts = [("central, phi = 50 deg", d.central_rotation(50 * DEG))] + [
        (f"task sample {i}", R_task[i]) for i in range(3)]
    for name, R in pts:
        for key in ("theta2A", "theta3A", "mle:theta3A"):
            pred = float(predicted_p90(d, R[None], key, o.sigma)[0])
            e = monte_carlo_p90(d, R, key, o.sigma, o.check_samples, seed=o.seed + 17)
            iv = quantile_interval(e, 0.9)
            checks.append([name, labels.get(key, key), pred / DEG, fmt(in_deg(iv)),
                           "yes" if iv.low <= pred <= iv.high else "no"])
    n_ok = sum(c[-1] == "yes" for c in checks)
    allowed = int(binom.ppf(0.95, len(checks), 0.05))
    b.table(beyond_prose.CHECKS_HEADER, checks,
            caption=beyond_prose.checks_caption(o.check_samples, n_ok, len(checks), allowed))
    ctx.summary["spmkin_claims"].append(claim("mc_prediction").result(
        f"{n_ok} of {len(checks)} predictions inside the Monte Carlo 95 % interval; "
        f"{len(checks) - n_ok} outside, chance alone gives up to {allowed}",
        {"outside": len(checks) - n_ok, "total": len(checks), "allowed": allowed}))
    rows = []
    for r in summ:
        rows.append([r["sensor"], r["cf_median_p90_deg"], r["cf_worst10_p90_deg"],
                     f"{100 * r['cf_best_fraction']:.0f} %",
                     f"{100 * r['cf_ill_posed_fraction']:.1f} %",
                     f"{100 * r['cf_above_0p2deg_fraction']:.1f} %",
                     r["mle_median_p90_deg"], f"{100 * r['mle_best_fraction']:.0f} %"])
    b.table(beyond_prose.TASK_PLACEMENT_HEADER, rows,
            caption=beyond_prose.task_placement_caption(pw.n))
    b.para(beyond_prose.task_placement(best_task, summ))
    ctx.summary["placement_task"] = {"best": best_task, "rows": summ, "n": pw.n}


def _agile_eye(o: ReproduceOptions) -> dict:
    """The MLE where a closed form is ill-posed over the whole workspace (Agile Eye)."""
    eye = Design.preset("agile_eye")
    rng = np.random.default_rng(o.seed)
    m = min(o.n, 500)
    R = rotation_from_rotvec(rng.normal(scale=0.3, size=(m, 3))) @ \
        eye.central_rotation(rng.uniform(-math.pi, math.pi, m))
    R = R[inverse_kinematics(eye, R).ok]
    readings = noisy_readings(eye, R, o.sigma, rng)
    _, ok_cf = closed_form(eye, CASE1, readings, R)
    sensors = ("theta1A", "theta1B", "theta1C", "theta2A")
    est = mle(eye, {s: readings[s] for s in sensors}, o.sigma)
    e = geodesic_angle(est.R[est.ok], R[est.ok])
    b_rms = rms_bound(crb(eye, R, sensors, o.sigma))
    return {"n": len(R), "ok_cf": ok_cf,
            "r_eye": rms_ratio(e, b_rms, o.n_boot, o.seed),
            "ok_iv": stats.fraction_interval(int(np.sum(est.ok)), int(est.ok.size))}


def fusion(ctx: Context, acc: AccuracyResult, traj: TrajectoryResult) -> None:
    """Section 8: the MLE and the tracker against the Cramer-Rao bound, with 4, 5 and 9
    sensors, and on the Agile Eye; needs the accuracy study run with the fusion estimators
    (:func:`spmkin.studies.fusion_extra.accuracy_extra`).

    Examples
    --------
    >>> from spmkin.studies.reproduce.sections import _smoke_context
    >>> from spmkin.studies.fusion_extra import accuracy_extra
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> from spmkin.studies.trajectory import run_trajectory
    >>> ctx = _smoke_context()
    >>> acc = run_accuracy(ctx.design, n=40, sigma=ctx.options.sigma, extra=accuracy_extra)
    >>> traj = run_trajectory(ctx.design, n=21, sigma=ctx.options.sigma)
    >>> fusion(ctx, acc, traj)
    >>> sorted(ctx.summary["fusion"]["rms_over_bound"])
    ['mle4', 'mle5', 'mle9', 'theta2A', 'theta3A']
    """
    d, o, b = ctx.design, ctx.options, ctx.body
    ctx.say("optimal fusion")
    b.heading(beyond_prose.FUSION_HEADING)
    b.para(beyond_prose.FUSION_INTRO)
    bounds = accuracy_bounds(d, d.central_rotation(acc.phi_true), acc.sigma)
    keys = [k for k in ("theta3A", "mle4", "theta2A", "mle5", "mle9") if k in acc.errors]
    bound_of = {"theta3A": "4 sensors (theta3A)", "mle4": "4 sensors (theta3A)",
                "theta2A": "4 sensors (theta2A)", "mle5": "5 sensors", "mle9": "9 sensors"}
    rows = []
    ratios = {}
    for k in keys:
        e = acc.errors[k].geodesic_error
        bd = bounds[bound_of[k]]
        r = rms_ratio(e, bd, o.n_boot, o.seed)
        ratios[k] = r
        iv = ctx.acc_intervals.get(k) or error_intervals(acc.errors[k])
        n_s = 4 if k in ("theta3A", "theta2A", "mle4") else 5 if k == "mle5" else 9
        rows.append([acc.errors[k].estimator.label, n_s, fmt(in_deg(iv["geo_p90"])),
                     math.degrees(float(np.sqrt(np.nanmean(e ** 2)))), math.degrees(bd),
                     fmt(r, ".3f")])
    b.table(beyond_prose.FUSION_HEADER, rows, caption=beyond_prose.FUSION_CAPTION)
    rms3 = math.degrees(float(np.sqrt(np.nanmean(acc.errors["fk3"].geodesic_error ** 2))))
    b.para(beyond_prose.three_sensor_bound(math.degrees(bounds["3 sensors"]), rms3))
    extra_keys = [k for k in ("theta3A", "mle4", "mle5", "mle9") if k in acc.errors]
    ctx.fig(lambda: figure_cdf(acc, extra_keys, "Four, five and nine sensors",
                               metric="geodesic"),
            "accuracy_cdf_fusion", beyond_prose.FUSION_CDF_CAPTION)
    claims = []
    r4 = ratios.get("mle4")
    if r4 is not None:
        claims.append(claim("mle4_efficient").result(f"RMS / bound = {fmt(r4, '.3f')}", r4))
    fused = traj.tracks.get("tracker4")
    if fused is not None:
        worst = float(np.degrees(np.nanmax(fused.geodesic_error)))
        claims.append(claim("tracker_no_jump").result(
            f"max error {worst:.3g} deg, median "
            f"{np.degrees(np.nanmedian(fused.geodesic_error)):.3g} deg", worst))
    # the case where a closed form is ill-posed over the whole workspace
    eye = _agile_eye(o)
    ok_cf, r_eye, ok_iv = eye["ok_cf"], eye["r_eye"], eye["ok_iv"]
    b.para(beyond_prose.agile_eye(eye["n"], float(ok_cf.mean()), pct(ok_iv), fmt(r_eye, ".3f")))
    claims.append(claim("agile_eye_mle").result(
        f"closed form ok {100 * ok_cf.mean():.0f} %, MLE ok {pct(ok_iv)}, RMS / bound "
        f"{fmt(r_eye, '.3f')}", {"mle_ok": ok_iv, "rms_over_bound": r_eye}))
    ctx.summary["spmkin_claims"] += claims
    ctx.summary["fusion"] = {"bound_rms_deg": {k: math.degrees(v) for k, v in bounds.items()},
                             "rms_over_bound": {k: v.as_dict() for k, v in ratios.items()},
                             "agile_eye_case1_ok": float(ok_cf.mean()),
                             "agile_eye_mle_rms_over_bound": r_eye.as_dict()}


def as_built(ctx: Context) -> None:
    """Section 9: a perturbed haptic device, its nominal model, self-calibration from 4
    and from 5 sensors (:func:`spmkin.calibration.as_built_study`), and the true model.

    Examples
    --------
    >>> from spmkin.studies.reproduce.sections import _smoke_context
    >>> ctx = _smoke_context()
    >>> as_built(ctx)
    >>> sorted({r["model"] for r in ctx.summary["as_built"]["rows"]})
    ['calibrated', 'nominal', 'true']
    """
    o, b = ctx.options, ctx.body
    scale = 0.2 * DEG
    studies = []
    for i in range(o.as_built_devices):
        ctx.say(f"as-built device {i + 1} of {o.as_built_devices}")
        studies.append(as_built_study(Design.preset("haptic"), scale=scale, sigma=o.sigma,
                                      n_calibration=o.as_built_calibration,
                                      n_test=o.as_built_test, seed=o.seed + 10 * i))
    study = studies[0]
    b.heading(beyond_prose.AS_BUILT_HEADING)
    b.para(beyond_prose.as_built_intro(o, scale))
    rows = [[r["model"], r["sensors"], r["median_deg"], r["rms_deg"], r["p95_deg"],
             r["flagged"], r["failed"]] for r in study.rows]
    b.table(beyond_prose.AS_BUILT_HEADER, rows, caption=beyond_prose.AS_BUILT_CAPTION)
    per_device = []
    intervals = []
    for st in studies:
        rms = {(r["model"], r["sensors"]): r["rms_deg"] for r in st.rows}
        per_device.append((max(rms[("calibrated", k)] / rms[("true", k)] for k in ("4", "5")),
                           min(rms[("nominal", k)] / rms[("calibrated", k)]
                               for k in ("4", "5"))))
        intervals.append(max((paired_rms_ratio(st.errors[f"calibrated ({k})"],
                                               st.errors[f"true ({k})"], o.n_boot, o.seed)
                              for k in ("4", "5")), key=lambda iv: iv.value))
    ratios = np.array([r for r, _ in per_device])
    gains = np.array([g for _, g in per_device])
    b.table(beyond_prose.AS_BUILT_DEVICES_HEADER,
            [[f"device {i + 1} (seed {o.seed + 10 * i})", fmt(iv, ".3f"), f"{g:.1f}"]
             for i, (iv, (_, g)) in enumerate(zip(intervals, per_device, strict=True))],
            caption=beyond_prose.as_built_devices_caption(len(studies), ratios, gains))
    rms0 = {(r["model"], r["sensors"]): r["rms_deg"] for r in study.rows}
    ctx.fig(lambda: figure_as_built(study.errors), "as_built_cdf",
            beyond_prose.as_built_caption(rms0))
    ratio, gain = float(ratios.max()), float(gains.min())
    ctx.summary["as_built"] = {"rows": study.rows, "seconds": study.seconds,
                               "devices": [{"calibrated_over_true": r,
                                            "nominal_over_calibrated": g}
                                           for r, g in per_device]}
    ctx.summary["spmkin_claims"].append(claim("self_calibration").result(
        f"RMS calibrated / true <= {ratio:.3f}; nominal / calibrated >= {gain:.1f} (worst of "
        f"{len(studies)} simulated device{'s' if len(studies) > 1 else ''})",
        {"calibrated_over_true": ratio, "nominal_over_calibrated": gain}))


def checks(ctx: Context) -> None:
    """Section 10: spmkin's own results, each with its check, in one table.

    Examples
    --------
    >>> from spmkin.studies.reproduce.sections import _smoke_context
    >>> ctx = _smoke_context()
    >>> ctx.summary["spmkin_claims"].append(claim("tracker_no_jump").result("max 0.2 deg", 0.2))
    >>> checks(ctx)
    >>> ctx.body.blocks[-1][2]
    [['the tracker follows the singular trajectory with no mode jump', 'max 0.2 deg', \
'max error vs 1 deg', 'reproduced']]
    """
    b = ctx.body
    b.heading(beyond_prose.CHECKS_HEADING)
    b.table(beyond_prose.OWN_RESULTS_HEADER, prose.verdict_rows(ctx.summary["spmkin_claims"],
                                                         "(spmkin) ", quotes=False),
            caption=beyond_prose.OWN_RESULTS_CAPTION)
