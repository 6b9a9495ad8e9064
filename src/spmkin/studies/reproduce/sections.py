"""The sections of the report, one function each: each runs its study on the
:class:`Context`'s design, writes its data file and figures, puts its words (:mod:`.prose`)
into the report's body, and records its numbers and its claims' rows (:mod:`.claims`) in the
run's summary. The order they run in, and what one passes the next, is :mod:`.run`'s.
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...design import Design
from ...inverse import inverse_kinematics
from ...plotting.mechanism import figure_mechanism, figure_singular_joints
from ...redundant import MIN_CONDITION
from ...report import Report
from .. import stats
from ..accuracy import AccuracyResult, run_accuracy
from ..estimators import ALL_PASSIVE_ESTIMATORS, FK3, passive_estimator
from ..figures import (
    figure_cdf,
    figure_condition_maps,
    figure_maps,
    figure_trajectory,
)
from ..maps import MapResult, run_maps
from ..stats import (
    Interval,
    fraction_below,
    quantile_interval,
    verdict,
)
from ..timing import run_timing
from ..trajectory import TrajectoryResult, run_trajectory
from . import decisions, prose
from .claims import claim
from .files import (
    save_figure,
    write_accuracy,
    write_maps,
    write_trajectory,
)
from .measures import (
    departure_sample,
    error_intervals,
    in_deg,
    trajectory_summary,
)
from .options import DEG, THRESHOLD, ReproduceOptions
from .prose import fmt, pct


@dataclass
class Context:
    """What every section works on: the design, the output folder, the options, the progress
    callback, the run's summary (numbers and claim rows) and the report's body. With
    ``draw=False`` the sections draw and save no figure (the body still numbers and captions
    each): their numbers and words only, fast (the examples use it).

    Examples
    --------
    >>> ctx = Context.create(Design.preset("haptic"), Path(tempfile.mkdtemp()),
    ...                      ReproduceOptions.smoke())
    >>> ctx.body.title, ctx.summary["claims"], (ctx.out / "figures").is_dir()
    ('spmkin reproduce: haptic', [], True)
    """

    design: Design
    out: Path
    options: ReproduceOptions
    say: Callable[[str], None]
    summary: dict
    body: Report
    accuracy_extra: Any = None
    trajectory_extra: Any = None
    acc_intervals: dict[str, dict[str, Interval]] = field(default_factory=dict)
    draw: bool = True

    @classmethod
    def create(cls, design: Design, out_dir: Path, options: ReproduceOptions,
               progress: Callable[[str], None] | None = None, accuracy_extra=None,
               trajectory_extra=None, draw: bool = True) -> Context:
        """A fresh context: the folders ``figures/`` and ``data/`` made, an empty summary
        and body.

        Examples
        --------
        >>> ctx = Context.create(Design.preset("haptic"), Path(tempfile.mkdtemp()),
        ...                      ReproduceOptions(n=200))
        >>> ctx.summary["n"], sorted(p.name for p in ctx.out.iterdir())
        (200, ['data', 'figures'])
        """
        out_dir = Path(out_dir)
        (out_dir / "figures").mkdir(parents=True, exist_ok=True)
        (out_dir / "data").mkdir(parents=True, exist_ok=True)
        summary: dict = {"design": design.to_dict(), "seed": options.seed,
                         "seeds": options.seeds, "n": options.n,
                         "sigma_deg": math.degrees(options.sigma), "claims": [],
                         "spmkin_claims": []}
        return cls(design, out_dir, options, progress or (lambda _msg: None), summary,
                   Report(f"spmkin reproduce: {design.name}"), accuracy_extra,
                   trajectory_extra, draw=draw)

    def fig(self, make: Callable[[], Any], name: str, caption: str) -> int:
        """Draw the figure ``make()``, save it (PNG and SVG) as ``name`` and add it to the
        body with its caption; returns its number. Without ``draw`` nothing is drawn.

        Examples
        --------
        >>> from matplotlib.figure import Figure
        >>> ctx = Context.create(Design.preset("haptic"), Path(tempfile.mkdtemp()),
        ...                      ReproduceOptions.smoke())
        >>> ctx.fig(lambda: Figure(figsize=(1, 1), dpi=20), "empty", "An empty figure.")
        1
        >>> (ctx.out / "figures" / "empty.svg").exists()
        True
        """
        if not self.draw:
            return self.body.image(self.out / "figures" / f"{name}.png", caption)
        return self.body.image(save_figure(make(), self.out, name), caption)

    def last_table(self) -> str:
        """'Table N' of the body's last table, numbered after the verdict table.

        Examples
        --------
        >>> ctx = Context.create(Design.preset("haptic"), Path(tempfile.mkdtemp()),
        ...                      ReproduceOptions.smoke())
        >>> ctx.body.table(["a"], [[1]], caption="One.")
        1
        >>> ctx.last_table()
        'Table 2'
        """
        return f"Table {self.body.n_tables + 1}"


def _smoke_context(design: str = "haptic") -> Context:
    """A context with the smoke sizes in a fresh temporary folder, drawing nothing (for the
    examples)."""
    return Context.create(Design.preset(design), Path(tempfile.mkdtemp()),
                          ReproduceOptions.smoke(), draw=False)


# ------------------------------------------------------------------ the paper's studies
def mechanism(ctx: Context) -> None:
    """Section 1: pictures of the mechanism at its central singularity, and how little the
    actuated joints move there (``summary["singular_joints"]``).

    Examples
    --------
    >>> ctx = _smoke_context()
    >>> mechanism(ctx)
    >>> ctx.body.n_figures, round(ctx.summary["singular_joints"]["theta1_max_change_deg"], 2)
    (3, 0.81)
    """
    d, b = ctx.design, ctx.body
    ctx.say("mechanism pictures")
    b.heading(prose.MECHANISM_HEADING)
    R50 = d.central_rotation(50 * DEG)
    b.para(prose.MECHANISM_INTRO)
    ctx.fig(lambda: figure_mechanism(d, R50, sensor="theta3A",
                                     title=f"{d.name}: central configuration, phi = 50 deg"),
            "mechanism_central", prose.MECHANISM_CENTRAL_CAPTION)
    phi = np.linspace(40, 60, 201) * DEG
    ik = inverse_kinematics(d, d.central_rotation(phi))
    ik0 = inverse_kinematics(d, R50)
    dt1 = np.degrees(np.abs(ik.theta1 - ik0.theta1)).max()
    dt3 = np.degrees(np.abs(ik.theta3[:, 0] - ik0.theta3[0])).max()
    dt2 = np.degrees(np.abs(ik.theta2[:, 0] - ik0.theta2[0])).max()
    ctx.summary["singular_joints"] = {"theta1_max_change_deg": float(dt1),
                                      "theta3A_max_change_deg": float(dt3),
                                      "theta2A_max_change_deg": float(dt2)}
    ctx.fig(lambda: figure_singular_joints(d), "singular_joints",
            prose.singular_joints_caption(dt1, max(dt2, dt3)))
    ctx.fig(lambda: figure_mechanism(
                d, d.central_rotation(np.array([40, 50, 60]) * DEG),
                labels=["phi = 40 deg", "phi = 50 deg", "phi = 60 deg"],
                colors=["green", "black", "blue"],
                title=f"{d.name}: three self-rotations about the central position"),
            "mechanism_three_phi", prose.MECHANISM_THREE_PHI_CAPTION)


def _tilt(design: Design, psi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    P, T = np.meshgrid(psi, theta)
    z = np.stack([np.sin(P) * np.sin(T), -np.cos(P) * np.sin(T), np.cos(T)], axis=-1)
    return np.arccos(np.clip(z @ design.symmetry_axis, -1, 1))


def maps(ctx: Context) -> MapResult:
    """Section 2: the singularity maps (paper Fig. 2) and where each closed form is
    ill-posed; writes ``data/maps.csv``.

    Examples
    --------
    >>> ctx = _smoke_context()
    >>> m = maps(ctx)
    >>> m.eta.shape, sorted(ctx.summary["maps"]["ill_posed_fraction"])
    ((6, 9), ['theta2A', 'theta3A'])
    """
    d, b, o = ctx.design, ctx.body, ctx.options
    ctx.say("dexterity and singularity maps")
    result = run_maps(d, n_psi=o.map_size[0], n_theta=o.map_size[1])
    write_maps(ctx.out / "data" / "maps.csv", result)
    b.heading(prose.MAPS_HEADING)
    reach = result.reachable
    tilt = _tilt(d, result.psi, result.theta)
    cone = reach & (tilt <= 26 * DEG)
    # a share of solid angle, not of grid cells: a (psi, theta) cell covers sin(theta)
    weight = np.broadcast_to(np.abs(np.sin(result.theta))[:, None], cone.shape)
    near_par_cone = (float(np.sum(weight[cone] * result.near_parallel[cone])
                           / np.sum(weight[cone])) if cone.any() else 0.0)
    ctx.fig(lambda: figure_maps(result), "maps", prose.maps_caption(near_par_cone))
    c2, c3 = result.condition["theta2A"], result.condition["theta3A"]
    ill2 = float(np.mean(c2[reach] < MIN_CONDITION))
    ill3 = float(np.mean(c3[reach] < MIN_CONDITION))
    ill3_cone = float(np.mean(c3[cone] < MIN_CONDITION)) if cone.any() else 0.0
    ill2_cone = float(np.mean(c2[cone] < MIN_CONDITION)) if cone.any() else 0.0
    ctx.fig(lambda: figure_condition_maps(result, min_condition=MIN_CONDITION),
            "maps_closed_forms",
            prose.condition_maps_caption(MIN_CONDITION,
                                         ("Case 2", "theta3A", float(np.nanmin(c3)), ill3,
                                          ill3_cone),
                                         ("case 1", "theta2A", float(np.nanmin(c2)), ill2,
                                          ill2_cone)))
    b.para(prose.closed_forms_why(ill3 > 0 and ill2 == 0))
    ctx.summary["maps"] = {
        "reachable_fraction": float(reach.mean()),
        "near_parallel_fraction_task_cone": near_par_cone,
        "eta_A_min": float(np.nanmin(result.eta_A)),
        "ill_posed_fraction": {"theta2A": ill2, "theta3A": ill3},
        "ill_posed_fraction_task_cone": {"theta2A": ill2_cone, "theta3A": ill3_cone},
        "min_condition": {"theta2A": float(np.nanmin(c2)), "theta3A": float(np.nanmin(c3))},
    }
    return result


def accuracy_claims(acc: AccuracyResult, n_boot: int = 2000, seed: int = 0,
                    level: float = stats.LEVEL) -> list[dict]:
    """The paper's statements of section 4.3, each decided by its interval at ``level``
    (the placement claim, decided on the same sample, is :func:`placement`'s).

    Examples
    --------
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> rows = accuracy_claims(run_accuracy(Design.preset("haptic"), n=40), n_boot=50)
    >>> len(rows), rows[1]["verdict"], rows[-1]["n"]
    (6, 'not reproduced', 40)
    """
    v = decisions.accuracy_values(acc, n_boot, seed, level)
    i2 = error_intervals(acc.errors["theta3A"])
    i1 = error_intervals(acc.errors["theta2A"])
    words = {
        "case2_90pct_below": f"{pct(v['case2_90pct_below'])} below 0.1 deg; p90 "
                             f"{fmt(in_deg(i2['phi_p90']))} deg",
        "case1_90pct_above": f"{pct(v['case1_90pct_above'])} above 0.1 deg",
        "case1_p90_above": f"p90 {fmt(v['case1_p90_above'])} deg; "
                           f"{pct(i1['phi_below'])} below",
        "case2_better_phi": f"p90 case 2 - case 1 = {fmt(v['case2_better_phi'], '+.4f')} deg",
        "case2_better_geodesic": "p90 case 2 - case 1 = "
                                 f"{fmt(v['case2_better_geodesic'], '+.4f')} deg",
        "fourth_sensor_gain": "p90 without / with (case 2) = "
                              f"x{fmt(v['fourth_sensor_gain'], '.1f')}",
    }
    return [claim(cid).result(text, v[cid], n=acc.n) for cid, text in words.items()]


def accuracy(ctx: Context) -> tuple[AccuracyResult, AccuracyResult]:
    """Section 3: the accuracy near the singularity (paper 4.3, Fig. 5) and its claims.

    A pilot sample of ``options.n`` (with the fusion estimators, for section 8) sets each
    claim's sample size by a power calculation (:func:`.decisions.sample_sizes`); a fresh
    sample of that size (seed + 1000, the closed forms and the 3-sensor FKM only) decides the
    claims. Writes ``data/accuracy_errors.csv`` (the deciding sample),
    ``data/accuracy_pilot_errors.csv`` and ``data/accuracy_summary.json``; returns
    (deciding sample, pilot).

    Examples
    --------
    >>> ctx = _smoke_context()
    >>> acc, pilot = accuracy(ctx)
    >>> pilot.n, acc.n >= pilot.n, len(ctx.summary["claims"]), ctx.body.n_figures
    (40, True, 6, 2)
    """
    d, b, o = ctx.design, ctx.body, ctx.options
    ctx.say(f"accuracy study: pilot (n = {o.n}, seed {o.seed})")
    pilot = run_accuracy(d, n=o.n, sigma=o.sigma, seed=o.seed, extra=ctx.accuracy_extra)
    plan = decisions.sample_sizes(pilot, o.n_boot, o.seed, o.claims_n_max)
    n = plan["n"]
    if n > o.n:
        ctx.say(f"accuracy study: deciding sample (n = {n}, seed {o.seed + 1000})")
        acc = run_accuracy(d, n=n, sigma=o.sigma, seed=o.seed + 1000,
                           estimators=(FK3,) + ALL_PASSIVE_ESTIMATORS)
    else:
        acc = pilot
    write_accuracy(ctx.out / "data", acc)
    if acc is not pilot:
        write_accuracy(ctx.out / "data", pilot, prefix="accuracy_pilot")
    b.heading(prose.ACCURACY_HEADING)
    b.para(prose.accuracy_intro(acc.n, pilot.n, acc is not pilot, acc.phi_metric))
    header, rows = prose.accuracy_table(acc, ["fk3", "theta2A", "theta3A"])
    b.table(header, rows, caption=prose.ACCURACY_TABLE_CAPTION)
    fails = decisions.three_sensor_failures(acc)
    b.para(prose.three_sensor_failures(fails, acc.n))
    claims = accuracy_claims(acc, o.n_boot, o.seed)
    tiers = {c["id"]: c["verdict"] for c in claims}
    i1, i2 = error_intervals(acc.errors["theta2A"]), error_intervals(acc.errors["theta3A"])
    cross = prose.cdf_crossing(acc)
    n5 = ctx.fig(lambda: figure_cdf(acc, ["theta2A", "theta3A"],
                                    "Fig. 5a: case 1 (theta2A) vs case 2 (theta3A)"),
                 "accuracy_cdf_cases",
                 prose.cdf_cases_caption(tiers["case2_better_phi"],
                                         tiers["case2_better_geodesic"],
                                         fmt(in_deg(i2["phi_p90"])), cross,
                                         prose.left_out(acc, ["theta2A", "theta3A"])))
    del i1
    ratio = next(c for c in claims if c["id"] == "fourth_sensor_gain")
    ctx.fig(lambda: figure_cdf(acc, ["fk3", "theta3A"],
                               "Fig. 5b: without (3 sensors) and with the 4th sensor (case 2)"),
            "accuracy_cdf_with_without",
            prose.cdf_with_without_caption(ratio["measured"].split("= x")[-1],
                                           prose.left_out(acc, ["fk3", "theta3A"])))
    ctx.summary["claims"] += claims
    ctx.summary["accuracy"] = acc.table()
    ctx.summary["accuracy_n"] = {"pilot": pilot.n, "deciding": acc.n,
                                 "deciding_seed": acc.seed}
    ctx.summary["sample_sizes"] = plan
    ctx.summary["three_sensor_failures"] = fails
    ctx.acc_intervals = {k: error_intervals(pilot.errors[k]) for k in pilot.errors}
    if o.seeds > 1:
        seed_spread(ctx, pilot)
    ctx.summary["figure_cdf"] = n5
    return acc, pilot


def seed_spread(ctx: Context, acc0: AccuracyResult) -> None:
    """Section 3, with ``--seeds K``: the accuracy study repeated over the seeds, the spread
    of its statistics and case 2's claim on the pooled samples.

    Examples
    --------
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> ctx = _smoke_context()
    >>> ctx.options.seeds = 2
    >>> seed_spread(ctx, run_accuracy(ctx.design, n=40, sigma=ctx.options.sigma))
    >>> spread = ctx.summary["seed_spread"]["case 2: phi p90 (deg)"]
    >>> ctx.summary["seed_pooled_case2"]["n"], spread["k"]
    (80, 2)
    """
    o, b = ctx.options, ctx.body
    stat_rows: dict[str, list[float]] = {}
    pooled: list[np.ndarray] = []
    for s in range(o.seed, o.seed + o.seeds):
        ctx.say(f"accuracy study, seed {s}")
        acc = acc0 if s == o.seed else run_accuracy(
            ctx.design, n=o.n, sigma=o.sigma, seed=s,
            estimators=(FK3, passive_estimator("theta2A"), passive_estimator("theta3A")))
        pooled.append(acc.errors["theta3A"].phi_error)
        for k, name in (("theta3A", "case 2"), ("theta2A", "case 1"), ("fk3", "3 sensors")):
            iv = error_intervals(acc.errors[k])
            stat_rows.setdefault(f"{name}: phi < 0.1 deg (%)", []).append(
                100 * iv["phi_below"].value)
            stat_rows.setdefault(f"{name}: phi p90 (deg)", []).append(
                iv["phi_p90"].value / DEG)
            stat_rows.setdefault(f"{name}: geodesic p90 (deg)", []).append(
                iv["geo_p90"].value / DEG)
    rows = []
    for name, v in stat_rows.items():
        sp = stats.spread(v)
        rows.append([name, f"{sp['min']:.4g}", f"{sp['median']:.4g}", f"{sp['max']:.4g}",
                     f"{sp['std']:.3g}"])
    ctx.summary["seed_spread"] = {k: stats.spread(v) for k, v in stat_rows.items()}
    below = stat_rows["case 2: phi < 0.1 deg (%)"]
    b.table(["statistic", "min", "median", "max", "std"], rows,
            caption=prose.seed_spread_caption(o, sum(v > 90 for v in below)))
    all_e = np.concatenate(pooled)
    frac = fraction_below(all_e, THRESHOLD)
    p90 = in_deg(quantile_interval(all_e, 0.9))
    tier = verdict(frac, 0.9, claim_above=True)
    ctx.summary["seed_pooled_case2"] = {"n": int(all_e.size), "frac_below": frac.as_dict(),
                                        "p90_deg": p90.as_dict(), "verdict": tier}
    b.para(prose.seed_pooled(o.seeds, int(all_e.size), pct(frac), fmt(p90), tier))


def trajectory(ctx: Context) -> TrajectoryResult:
    """Section 4: the sweep through the singularity (paper Fig. 6b, simulated) and its claim;
    writes ``data/trajectory.csv``.

    Examples
    --------
    >>> ctx = _smoke_context()
    >>> traj = trajectory(ctx)
    >>> traj.phi_true.size, [r["estimator"] for r in ctx.summary["trajectory"]]
    (21, ['fk3', 'theta2A', 'theta3A'])
    """
    d, b, o = ctx.design, ctx.body, ctx.options
    ctx.say("singular trajectory")
    traj = run_trajectory(d, n=o.trajectory_samples, sigma=o.sigma, seed=o.seed,
                          extra=ctx.trajectory_extra)
    write_trajectory(ctx.out / "data" / "trajectory.csv", traj)
    b.heading(prose.TRAJECTORY_HEADING)
    dep = departure_sample(traj)
    dep_phi = None if dep is None else float(np.degrees(traj.phi_true[dep]))
    b.para(prose.trajectory_intro(dep, dep_phi))
    ctx.fig(lambda: figure_trajectory(traj, dep), "trajectory",
            prose.trajectory_caption(dep_phi))
    tsum = trajectory_summary(traj)
    b.table(prose.TRAJECTORY_HEADER,
            [[r["label"], r["median_geodesic_deg"], r["max_geodesic_deg"],
              r["mode_jumps"], r["lost_samples"]] for r in tsum],
            caption=prose.TRAJECTORY_CAPTION)
    fk3 = next(r for r in tsum if r["estimator"] == "fk3")
    c2 = next(r for r in tsum if r["estimator"] == "theta3A")
    ctx.summary["claims"].append(claim("trajectory_follow").result(
        f"max error 3 sensors {fk3['max_geodesic_deg']:.3g} deg, case 2 "
        f"{c2['max_geodesic_deg']:.3g} deg; 3 sensors leave at phi = "
        + (f"{dep_phi:.1f} deg" if dep_phi is not None else "never"),
        {"fk3_max_deg": fk3["max_geodesic_deg"], "case2_max_deg": c2["max_geodesic_deg"]}))
    flat = phi_flatness(traj, dep)
    b.para(prose.phi_flatness(flat))
    ctx.summary["claims"].append(claim("fk3_phi_flat").result(
        f"3-sensor phi {flat['fk3_low_deg']:.1f} to {flat['fk3_high_deg']:.1f} deg (p5-p95) "
        f"while the true phi spans {flat['true_low_deg']:.1f} to {flat['true_high_deg']:.1f} "
        f"deg: ratio {flat['span_ratio']:.2f}", {"span_ratio": flat["span_ratio"]}))
    ctx.summary["trajectory"] = tsum
    ctx.summary["trajectory_departure_phi_deg"] = dep_phi
    ctx.summary["trajectory_phi_flatness"] = flat
    return traj


def phi_flatness(traj: TrajectoryResult, departure: int | None) -> dict:
    """How much the 3-sensor phi varies once it has left the motion (from ``departure`` on;
    the whole sweep if it never leaves) against the true phi over the same samples (deg).

    Examples
    --------
    >>> traj = run_trajectory(Design.preset("haptic"), n=21, sigma=0.0)
    >>> 0 < phi_flatness(traj, None)["span_ratio"] < 1.5
    True
    """
    start = 0 if departure is None else departure
    est = np.degrees(np.unwrap(np.nan_to_num(traj.tracks["fk3"].phi[start:])))
    true = np.degrees(traj.phi_true[start:])
    lo, hi = (float(v) for v in np.percentile(est, [5, 95]))
    t_lo, t_hi = float(true.min()), float(true.max())
    span = max(t_hi - t_lo, 1e-12)
    return {"from_sample": start, "fk3_low_deg": lo, "fk3_high_deg": hi,
            "true_low_deg": t_lo, "true_high_deg": t_hi, "span_ratio": (hi - lo) / span}


def timing(ctx: Context) -> None:
    """Section 5: the time of one FKM call with 3 and with 4 sensors, and its two claims;
    writes ``data/timing.json``.

    Examples
    --------
    >>> ctx = _smoke_context()
    >>> timing(ctx)
    >>> [c["claim"][:22] for c in ctx.summary["claims"]]
    ['4-sensor FKM: a single', 'A single 3-sensor FKM ', 'The 4th sensor strongl']
    """
    o, b = ctx.options, ctx.body
    ctx.say("timing")
    t = run_timing(ctx.design, o.timing_budget_s)
    (ctx.out / "data" / "timing.json").write_text(json.dumps(t, indent=2))
    b.heading(prose.TIMING_HEADING)
    rows = []

    def us(p: dict) -> str:
        return f"{p['median'] * 1e6:.2f} [{p['low'] * 1e6:.2f}, {p['high'] * 1e6:.2f}] us"

    def ratio(p: dict) -> str:
        return f"{p['median']:.1f} [{p['low']:.1f}, {p['high']:.1f}]"

    for pose, label in (("singular", "one call, singular: central, phi = 50 deg"),
                        ("generic", "one call, generic: psi, theta, phi = {:g}, {:g}, {:g} deg"
                         .format(*t["generic_euler_deg"]))):
        p = t["poses"][pose]
        rows.append([label, us(p["fk3_s"]), us(p["fk4_s"]), ratio(p["ratio"])])
    bt = t["batch"]
    rows.append([f"per sample, one batch call of {bt['n']} poses about the generic one",
                 us(bt["fk3_s"]), us(bt["fk4_s"]), ratio(bt["ratio"])])
    rows.append(["paper (2-core 3.17 GHz PC), one call", "100 ms", "< 1 ms", "> 100"])
    b.para(prose.timing_intro(t["machine"], t["load_average"],
                              t["poses"]["generic"]["ratio"]["rounds"]))
    b.table(prose.TIMING_HEADER, rows, caption=prose.TIMING_CAPTION)
    sing, gen = t["poses"]["singular"], t["poses"]["generic"]
    b.para(prose.timing_discussion(gen["ratio"]["median"], sing["ratio"]["median"],
                                   bt["ratio"]["median"], gen["fk3_s"]["median"],
                                   bt["fk3_s"]["median"]))
    fk4_high = max(p["fk4_s"]["high"] for p in t["poses"].values())
    fk4_max = max(p["fk4_s"]["max"] for p in t["poses"].values())
    ctx.summary["claims"].append(claim("fk4_under_1ms").result(
        f"{gen['fk4_s']['median'] * 1e6:.2f} us generic, "
        f"{sing['fk4_s']['median'] * 1e6:.2f} us singular (upper 95 % bound "
        f"{fk4_high * 1e6:.2f} us; slowest round {fk4_max * 1e6:.2f} us)", fk4_high))
    g = gen["ratio"]
    ctx.summary["claims"].append(claim("fk3_100x_slower").result(
        f"one call: x{ratio(g)} generic, x{ratio(sing['ratio'])} singular; 3 sensors "
        f"{gen['fk3_s']['median'] * 1e6:.1f} us, not 100 ms",
        Interval(g["median"], g["low"], g["high"])))
    r = bt["ratio"]
    ctx.summary["claims"].append(claim("fourth_sensor_faster").result(
        f"per sample in a batch: x{ratio(r)} ({bt['fk3_s']['median'] * 1e6:.2f} against "
        f"{bt['fk4_s']['median'] * 1e6:.2f} us)", Interval(r["median"], r["low"], r["high"])))
    ctx.summary["timing"] = {k: v for k, v in t.items() if k != "machine"}
