"""``spmkin reproduce``: every study of the paper on one design, with figures, raw data and a
report that sets the paper's claims beside what this run measured, each with a 95 % interval
and a three-tier verdict (:mod:`.stats`), and spmkin's own results in their own section.

The paper's section 5 is an experiment on the real device; here every study is a simulation
of the reconstructed design (the report says so where it matters).
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..design import Design
from ..errors import InputError
from ..report import Report
from ..sensors import PASSIVE
from . import stats
from .accuracy import AccuracyResult, run_accuracy
from .maps import MapResult, run_maps
from .stats import (
    INCONCLUSIVE,
    NOT_REPRODUCED,
    REPRODUCED,
    Interval,
    fraction_below,
    paired_quantile_difference,
    paired_quantile_ratio,
    quantile_interval,
    verdict,
)
from .timing import run_timing
from .trajectory import TrajectoryResult, run_trajectory

DEG = math.pi / 180.0
THRESHOLD = 0.1 * DEG  # the paper's 0.1 deg


@dataclass
class ReproduceOptions:
    n: int = 1000
    sigma: float = 0.04 * DEG
    seed: int = 0
    #: repeat the accuracy Monte Carlo over seeds seed, seed + 1, ..., seed + seeds - 1
    seeds: int = 1
    trajectory_samples: int = 401
    map_size: tuple[int, int] = (181, 110)
    workspace_size: tuple[int, int] = (91, 56)
    workspace_samples: int = 1000
    check_samples: int = 3000
    timing_budget_s: float = 0.5
    n_boot: int = 2000
    #: the as-built device: planned poses of each calibration log, random test poses
    as_built_calibration: int = 500
    as_built_test: int = 1000

    def __post_init__(self) -> None:
        for name in ("n", "seeds", "trajectory_samples", "workspace_samples", "check_samples",
                     "n_boot", "as_built_calibration", "as_built_test"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise InputError(f"Expected {name} >= 1, got {value!r}")
        if self.trajectory_samples < 3:
            raise InputError(f"Expected trajectory_samples >= 3, got {self.trajectory_samples}")
        if not (math.isfinite(self.sigma) and self.sigma > 0):
            raise InputError(f"Expected sigma > 0, got {math.degrees(self.sigma):g} deg")

    @classmethod
    def quick(cls, seed: int = 0, n: int = 300, seeds: int = 1,
              sigma: float = 0.04 * DEG) -> ReproduceOptions:
        return cls(n=n, sigma=sigma, seed=seed, seeds=seeds, trajectory_samples=161,
                   map_size=(55, 36),
                   workspace_size=(27, 19), workspace_samples=200, check_samples=500,
                   timing_budget_s=0.1, n_boot=400, as_built_calibration=150,
                   as_built_test=200)


def save_figure(fig, out_dir: Path, name: str) -> Path:
    """PNG (embedded in the HTML) and SVG (heat maps rasterised inside, so it stays small)."""
    import matplotlib

    png = out_dir / "figures" / f"{name}.png"
    fig.savefig(png)
    with matplotlib.rc_context({"svg.fonttype": "none"}):  # text as text: small and fast
        fig.savefig(out_dir / "figures" / f"{name}.svg")
    return png


def write_csv(path: Path, header: list[str], rows) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def _deg(iv: Interval) -> Interval:
    return iv.scaled(1 / DEG)


def _fmt(iv: Interval, fmt: str = ".4f", unit: str = "") -> str:
    return iv.format(fmt, unit)


def _pct(iv: Interval) -> str:
    return f"{100 * iv.value:.1f} % [{100 * iv.low:.1f}, {100 * iv.high:.1f}]"


# ------------------------------------------------------------------ statistics of a run
def error_intervals(err, threshold: float = THRESHOLD) -> dict[str, Interval]:
    """Intervals (rad, fractions) of one estimator's errors: p50, p90 and the fraction below
    the threshold, for the self-rotation and the geodesic metric."""
    out = {}
    for m, e in (("phi", err.phi_error), ("geo", err.geodesic_error)):
        out[f"{m}_p50"] = quantile_interval(e, 0.5)
        out[f"{m}_p90"] = quantile_interval(e, 0.9)
        out[f"{m}_below"] = fraction_below(e, threshold)
    return out


def accuracy_table(acc: AccuracyResult, keys) -> tuple[list[str], list[list]]:
    header = ["estimator", "phi p50 (deg)", "phi p90 (deg)", "phi < 0.1 deg",
              "geodesic p50 (deg)", "geodesic p90 (deg)"]
    rows = []
    for k in keys:
        iv = error_intervals(acc.errors[k])
        fails = int((~acc.errors[k].ok).sum())
        rows.append([acc.errors[k].estimator.label + (f" ({fails} failed)" if fails else ""),
                     _fmt(_deg(iv["phi_p50"])), _fmt(_deg(iv["phi_p90"])),
                     _pct(iv["phi_below"]), _fmt(_deg(iv["geo_p50"])),
                     _fmt(_deg(iv["geo_p90"]))])
    return header, rows


def _claim(claim: str, measured: str, rule: str, tier: str, **extra) -> dict:
    return {"claim": claim, "measured": measured, "rule": rule, "verdict": tier,
            "reproduced": tier == REPRODUCED, **extra}


def accuracy_claims(acc: AccuracyResult, n_boot: int = 2000, seed: int = 0) -> list[dict]:
    """The paper's statements of section 4.3, each decided by its 95 % interval."""
    e = acc.errors
    c1, c2, f3 = e["theta2A"], e["theta3A"], e["fk3"]
    i1, i2 = error_intervals(c1), error_intervals(c2)
    n = acc.n
    out = []
    out.append(_claim(
        "Case 2 (theta3A): the error of 90 % of the samples is below 0.1 deg",
        f"{_pct(i2['phi_below'])} below 0.1 deg; p90 {_fmt(_deg(i2['phi_p90']))} deg",
        "fraction below 0.1 deg vs 90 %",
        verdict(i2["phi_below"], 0.9, claim_above=True)))
    above = fraction_below(-np.nan_to_num(c1.phi_error, nan=np.inf), -THRESHOLD)
    out.append(_claim(
        "Case 1 (theta2A): the error of 90 % of the samples is above 0.1 deg (as written)",
        f"{_pct(above)} above 0.1 deg", "fraction above 0.1 deg vs 90 %",
        verdict(above, 0.9, claim_above=True)))
    out.append(_claim(
        "Case 1 (theta2A), lenient reading: its 90th percentile is above 0.1 deg",
        f"p90 {_fmt(_deg(i1['phi_p90']))} deg; {_pct(i1['phi_below'])} below",
        "p90 vs 0.1 deg", verdict(_deg(i1["phi_p90"]), 0.1, claim_above=True)))
    for attr, name in (("phi_error", "the paper's self-rotation error"),
                       ("geodesic_error", "geodesic error")):
        d = _deg(paired_quantile_difference(getattr(c2, attr), getattr(c1, attr), 0.9, n_boot,
                                            seed))
        out.append(_claim(
            f"Case 2 is more accurate than case 1 ({name})",
            f"p90 case 2 - case 1 = {_fmt(d, '+.4f')} deg", "p90 difference vs 0",
            verdict(d, 0.0, claim_above=False)))
    r = paired_quantile_ratio(f3.phi_error, c2.phi_error, 0.9, n_boot, seed)
    out.append(_claim(
        "The 4th sensor highly increases the accuracy near the singularity",
        f"p90 without / with (case 2) = x{_fmt(r, '.1f')}",
        "ratio of p90 (phi) vs 3 ('highly' read as more than 3 times)",
        verdict(r, 3.0, claim_above=True)))
    out[-1]["n"] = n
    return out


def placement_rows(acc: AccuracyResult, n_boot: int, seed: int) -> list[dict]:
    """Single 4th sensors at the central position: intervals of p50/p90 (geodesic and phi, deg)
    and the paired p90 (geodesic) difference to the best, with ties."""
    rows: list[dict[str, Any]] = []
    for s in PASSIVE:
        iv = error_intervals(acc.errors[s])
        rows.append({"sensor": s, **{k: _deg(v) for k, v in iv.items() if "below" not in k}})
    best = min(rows, key=lambda r: r["geo_p90"].value)["sensor"]
    for r in rows:
        d = _deg(paired_quantile_difference(acc.errors[r["sensor"]].geodesic_error,
                                            acc.errors[best].geodesic_error, 0.9, n_boot,
                                            seed))
        r["diff_to_best"] = d
        r["tied_with_best"] = r["sensor"] == best or d.low <= 0.0
    return rows


def _rms_ratio(e: np.ndarray, bound_rms: float, n_boot: int, seed: int) -> Interval:
    e = np.asarray(e, float)
    idx = np.random.default_rng(seed).integers(0, e.size, (n_boot, e.size))
    with np.errstate(invalid="ignore"):
        boot = np.sqrt(np.mean(e[idx] ** 2, axis=1)) / bound_rms
    point = float(np.sqrt(np.mean(e ** 2)) / bound_rms)
    boot = np.where(np.isnan(boot), np.inf, boot)
    return Interval(point, float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975)))


def trajectory_summary(traj: TrajectoryResult) -> list[dict]:
    rows = []
    for key, tr in traj.tracks.items():
        step = np.abs(np.diff(np.unwrap(np.nan_to_num(tr.phi))))
        jumps = int(np.sum(step > 5 * DEG))
        rows.append({"estimator": key, "label": tr.estimator.label,
                     "median_geodesic_deg": float(np.degrees(np.nanmedian(tr.geodesic_error))),
                     "max_geodesic_deg": float(np.degrees(np.nanmax(tr.geodesic_error))),
                     "mode_jumps": jumps, "lost_samples": int(tr.lost.sum())})
    return rows


def departure_sample(traj: TrajectoryResult, key: str = "fk3",
                     factor: float = 10.0) -> int | None:
    """First sample where ``key``'s error exceeds ``factor`` times the largest error of the
    case-2 closed form over the whole sweep (and 0.5 deg): where it leaves the true motion."""
    ref = np.nanmax(traj.tracks["theta3A"].geodesic_error) if "theta3A" in traj.tracks \
        else 0.05 * DEG
    limit = max(factor * ref, 0.5 * DEG)
    e = np.nan_to_num(traj.tracks[key].geodesic_error, nan=np.inf)
    hit = np.flatnonzero(e > limit)
    return int(hit[0]) if hit.size else None


# ------------------------------------------------------------------ the job
def reproduce(design: Design, out_dir: Path, options: ReproduceOptions,
              progress: Callable[[str], None] | None = None,
              accuracy_extra=None, trajectory_extra=None) -> dict:
    """Run every study, write figures, data and the report; returns a summary dict.

    On KeyboardInterrupt the report is written with the studies already done, then the
    interrupt is raised again.
    """
    out_dir = Path(out_dir)
    (out_dir / "figures").mkdir(parents=True, exist_ok=True)
    (out_dir / "data").mkdir(parents=True, exist_ok=True)
    say = progress or (lambda _msg: None)
    summary: dict = {"design": design.to_dict(), "seed": options.seed, "seeds": options.seeds,
                     "n": options.n, "sigma_deg": math.degrees(options.sigma), "claims": [],
                     "spmkin_claims": []}
    t_start = time.perf_counter()
    job = _Job(design, out_dir, options, say, summary, accuracy_extra, trajectory_extra)
    interrupted = False
    try:
        job.run()
    except KeyboardInterrupt:
        interrupted = True
        job.body.heading("Interrupted")
        job.body.para("The run was interrupted; the sections above are complete.")
    summary["seconds"] = time.perf_counter() - t_start
    summary["interrupted"] = interrupted
    rep = job.assemble()
    (out_dir / "data" / "summary.json").write_text(json.dumps(summary, indent=2, default=_json))
    rep.write(out_dir)
    if interrupted:
        raise KeyboardInterrupt
    return summary


def _json(o):
    if isinstance(o, Interval):
        return o.as_dict()
    if isinstance(o, (np.integer, np.floating)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


VERDICT_TEXT = {REPRODUCED: "reproduced", INCONCLUSIVE: "**inconclusive at this n**",
                NOT_REPRODUCED: "**not reproduced**"}


class _Job:
    """The report is built as one body; the verdict table (filled as the studies finish) is
    put in front of it at the end, so every claim is tabled once."""

    def __init__(self, design, out_dir, options, say, summary, accuracy_extra,
                 trajectory_extra):
        self.design, self.out, self.o, self.say, self.summary = (design, out_dir, options, say,
                                                                  summary)
        self.accuracy_extra, self.trajectory_extra = accuracy_extra, trajectory_extra
        self.body = Report(f"spmkin reproduce: {design.name}")
        self.figure_offset = 0

    # -------------------------------------------------------------- assembling
    def assemble(self) -> Report:
        o, d = self.o, self.design
        rep = Report(self.body.title)
        rep.para(
            f"Design {d.describe()}. The paper does not publish its link angles; this design "
            "is the reconstruction of `docs/CONVENTIONS.md`, which keeps every fact the paper "
            "states (actuated axes along x, y, z; a central parallel singularity at phi = 50 "
            "deg; a 26 deg task cone). **Everything below is a simulation of that design**; "
            "the paper's section 5 (Fig. 6) is an experiment on the real device. "
            f"Seed {o.seed}"
            + (f" (and {o.seeds - 1} more seeds, {o.seed}..{o.seed + o.seeds - 1})"
               if o.seeds > 1 else "")
            + f", n = {o.n} samples, sensor noise normal with sigma = "
            f"{math.degrees(o.sigma):.4g} deg. Angles in degrees. Every fraction and quantile "
            "carries its 95 % interval in brackets (exact binomial for fractions, order "
            "statistics for quantiles, paired bootstrap for differences and ratios).")
        rep.heading("Verdict: the paper's claims")
        rep.para("A claim is **reproduced** when its whole 95 % interval lies on the claim's "
                 "side of its threshold, **not reproduced** when the whole interval lies on the "
                 "other side, and **inconclusive at this n** when the interval straddles the "
                 "threshold (more samples, `-n`, or more seeds, `--seeds`, would decide it). "
                 "spmkin's own results are in their own section below.")
        rep.table(["claim of the paper", "this run (95 % interval)", "decided by", "verdict"],
                  [[c["claim"], c["measured"], c["rule"], VERDICT_TEXT[c["verdict"]]]
                   for c in self.summary["claims"]],
                  caption="The paper's claims, as measured in this run.")
        rep.blocks += self.body.blocks
        rep.n_figures, rep.n_tables = self.body.n_figures, self.body.n_tables + 1
        # the body's tables were numbered from 1; shift them by the verdict table
        shifted = []
        for b in rep.blocks[len(rep.blocks) - len(self.body.blocks):]:
            if b[0] == "table" and b[4]:
                b = b[:4] + (b[4] + 1,)
            shifted.append(b)
        rep.blocks[len(rep.blocks) - len(self.body.blocks):] = shifted
        rep.heading("Data and reproducibility")
        rep.para(f"Raw numbers in `data/` (per-sample errors `accuracy_errors.csv`, "
                 "`trajectory.csv`, `maps.csv`, `workspace.csv`, `placement.csv`, `timing.json`, "
                 "`summary.json`), every figure as PNG and SVG in `figures/`. The run took "
                 f"{self.summary.get('seconds', float('nan')):.1f} s. `spmkin reproduce --design "
                 f"{d.name} --seed {o.seed} -n {o.n}"
                 + (f" --seeds {o.seeds}" if o.seeds > 1 else "")
                 + (f" --sigma-deg {math.degrees(o.sigma):.4g}"
                    if abs(math.degrees(o.sigma) - 0.04) > 1e-12 else "")
                 + "` repeats it exactly (timings aside).")
        return rep

    def last_table(self) -> str:
        """'Table N' of the body's last table, numbered after the verdict table."""
        return f"Table {self.body.n_tables + 1}"

    def fig(self, fig, name: str, caption: str) -> int:
        return self.body.image(save_figure(fig, self.out, name), caption)

    # -------------------------------------------------------------- the studies
    def run(self) -> None:
        self.mechanism()
        maps = self.maps()
        acc = self.accuracy()
        traj = self.trajectory()
        self.timing()
        self.body.heading("spmkin's own results (beyond the paper)")
        self.body.para("The sections below are not claims of the paper: they extend its "
                       "studies (every passive joint, the whole workspace, optimal fusion). "
                       "Their checks are tabled in section 10, apart from the paper's claims.")
        place = self.placement(acc)
        self.workspace(place)
        self.fusion(acc, traj, maps)
        self.as_built()
        self.checks()

    def mechanism(self) -> None:
        from ..inverse import inverse_kinematics
        from ..plotting.mechanism import figure_mechanism, figure_singular_joints

        d, b = self.design, self.body
        self.say("mechanism pictures")
        b.heading("1. The mechanism and its central singularity (paper Figs. 1 and 3)")
        R50 = d.central_rotation(50 * DEG)
        b.para("Base axes (grey), each leg's proximal link (thick arc) and distal link (thin "
               "arc) on the unit sphere, and the platform triangle through the three platform "
               "axes; legs in the leg palette (purple A, brown B, magenta C), joints marked by "
               "kind.")
        self.fig(figure_mechanism(d, R50, title=f"{d.name}: central configuration, phi = 50 deg",
                                  sensor="theta3A"), "mechanism_central",
                 "The central singular configuration (phi = 50 deg). Each leg has one actuated "
                 "joint (circle, the three sensors of the paper's FKM) and two passive joints: "
                 "the first (square, theta2K) and the second (triangle, theta3K). The ring "
                 "marks the paper's case-2 4th sensor, theta3A; case 1 is the square of leg A.")
        phi = np.linspace(40, 60, 201) * DEG
        ik = inverse_kinematics(d, d.central_rotation(phi))
        ik0 = inverse_kinematics(d, R50)
        dt1 = np.degrees(np.abs(ik.theta1 - ik0.theta1)).max()
        dt3 = np.degrees(np.abs(ik.theta3[:, 0] - ik0.theta3[0])).max()
        dt2 = np.degrees(np.abs(ik.theta2[:, 0] - ik0.theta2[0])).max()
        self.summary["singular_joints"] = {"theta1_max_change_deg": float(dt1),
                                           "theta3A_max_change_deg": float(dt3),
                                           "theta2A_max_change_deg": float(dt2)}
        self.fig(figure_singular_joints(d), "singular_joints",
                 f"The key fact of the singularity: while phi sweeps 50 +- 10 deg at the central "
                 f"position, the actuated angles change by at most {dt1:.2f} deg (left; they "
                 "are stationary at 50 deg, so the three sensors cannot see the motion), while "
                 f"the passive joints change by up to {max(dt2, dt3):.1f} deg (right): a 4th "
                 "sensor on any of them sees it. At the central position the three legs "
                 "coincide by symmetry.")
        self.fig(figure_mechanism(
            d, d.central_rotation(np.array([40, 50, 60]) * DEG),
            labels=["phi = 40 deg", "phi = 50 deg", "phi = 60 deg"],
            colors=["green", "black", "blue"],
            title=f"{d.name}: three self-rotations about the central position"),
            "mechanism_three_phi",
            "The paper's Fig. 3b: phi = 40 (green), 50 (black) and 60 deg (blue). The "
            "proximal links (on the base axes) barely move between the three; the platform "
            "and the distal links turn.")

    def maps(self) -> MapResult:
        from ..redundant import MIN_CONDITION
        from .figures import figure_condition_maps, figure_maps

        d, b, o = self.design, self.body, self.o
        self.say("dexterity and singularity maps")
        maps = run_maps(d, n_psi=o.map_size[0], n_theta=o.map_size[1])
        _write_maps(self.out / "data" / "maps.csv", maps)
        b.heading("2. Singularity maps (paper Fig. 2)")
        reach = maps.reachable
        tilt = _tilt(d, maps.psi, maps.theta)
        cone = reach & (tilt <= 26 * DEG)
        near_par_cone = float(np.mean(maps.near_parallel[cone])) if cone.any() else 0.0
        self.fig(figure_maps(maps), "maps",
                 "The paper's Fig. 2 at phi = 50 deg: (a) the serial-singularity measure "
                 "(smallest |(u_K x w_K) . v_K| over the legs; zero where a leg is stretched "
                 "or folded), which vanishes only at the border of the reachable region; (b) "
                 "the parallel dexterity eta_A, whose near-singular band (red) runs through the "
                 f"middle of the 26 deg task cone and through the central position (star): "
                 f"{100 * near_par_cone:.0f} % of the cone is within eta_A < 0.05.")
        c2, c3 = maps.condition["theta2A"], maps.condition["theta3A"]
        ill2 = float(np.mean(c2[reach] < MIN_CONDITION))
        ill3 = float(np.mean(c3[reach] < MIN_CONDITION))
        ill3_cone = float(np.mean(c3[cone] < MIN_CONDITION)) if cone.any() else 0.0
        ill2_cone = float(np.mean(c2[cone] < MIN_CONDITION)) if cone.any() else 0.0
        def describe(name, sensor, c, ill, ill_cone):
            if ill > 0:
                return (f"{name} ({sensor}) has a zero-condition curve that crosses the "
                        f"workspace (cyan: ill-posed on {100 * ill:.1f} % of the reachable grid, "
                        f"{100 * ill_cone:.1f} % of the task cone; minimum condition "
                        f"{np.nanmin(c):.3f})")
            return (f"{name} ({sensor}) has none at this phi (minimum condition "
                    f"{np.nanmin(c):.3f})")

        self.fig(figure_condition_maps(maps, min_condition=MIN_CONDITION), "maps_closed_forms",
                 "Condition of the two closed forms at phi = 50 deg (1 = well posed; below "
                 f"{MIN_CONDITION} the solver reports the pose ill-posed). "
                 + describe("Case 2", "theta3A", c3, ill3, ill3_cone) + "; "
                 + describe("case 1", "theta2A", c2, ill2, ill2_cone) + ".")
        b.para("Why the two closed forms break down in different places: case 1 knows "
               "theta2A and solves the two spherical four-bar equations (1), (2) for the "
               "unknown (cos, sin) of theta3A; case 2 knows theta3A and solves them, as eq. "
               "(12), for theta2A. Each is a 2x2 linear system that loses rank where its two "
               "equations become parallel, which happens along a curve of poses, and a "
               "different curve for each unknown. "
               + ("On this design the curve of case 2 runs through the reachable workspace and "
                  "case 1 has none at phi = 50 deg: case 1's solver never breaks down here, "
                  "case 2's does, away from the central position. " if ill3 > 0 and ill2 == 0
                  else "")
               + "The MLE (section 8) solves neither 2x2 system and has no such curve; section 7 "
                 "maps the consequence for the error over the whole workspace.")
        self.summary["maps"] = {
            "reachable_fraction": float(reach.mean()),
            "near_parallel_fraction_task_cone": near_par_cone,
            "eta_A_min": float(np.nanmin(maps.eta_A)),
            "ill_posed_fraction": {"theta2A": ill2, "theta3A": ill3},
            "ill_posed_fraction_task_cone": {"theta2A": ill2_cone, "theta3A": ill3_cone},
            "min_condition": {"theta2A": float(np.nanmin(c2)), "theta3A": float(np.nanmin(c3))},
        }
        return maps

    def accuracy(self) -> AccuracyResult:
        from .figures import figure_cdf

        d, b, o = self.design, self.body, self.o
        self.say(f"accuracy study (n = {o.n}, seed {o.seed})")
        acc = run_accuracy(d, n=o.n, sigma=o.sigma, seed=o.seed, extra=self.accuracy_extra)
        _write_accuracy(self.out / "data", acc)
        b.heading("3. Accuracy near the singularity (paper section 4.3, Fig. 5)")
        b.para(f"{o.n} orientations at the central position with phi uniform in [40, 60] deg; "
               "every sensor gets independent normal noise. The 3-sensor FKM keeps the "
               "assembly mode nearest the true pose (its best case); the 4-sensor closed forms "
               "need no choice. Two error measures: the paper's self-rotation error |phi_est - "
               "phi| and the geodesic angle between the estimated and the true orientation. "
               "The geodesic angle is the size of the whole orientation error; the phi error is "
               "one ZXZ Euler component of it, and it is not a symmetric measure: ZXZ angles "
               "refer to the base z axis, which is leg C's actuated axis, so the 3-fold "
               "symmetry that maps leg A onto B and C (and the error of a sensor on A onto that "
               "of the same sensor on B, C) does not map phi onto itself. Equal geodesic "
               "errors can show as different phi errors for different legs.")
        header, rows = accuracy_table(acc, ["fk3", "theta2A", "theta3A"])
        b.table(header, rows, caption=(
            "Accuracy of the paper's three estimators (deg; a failure would count as an "
            "infinite error). Case 2's p90 and its fraction below 0.1 deg sit on the paper's "
            "threshold: their intervals decide the verdict (Table 1)."))
        claims = accuracy_claims(acc, o.n_boot, o.seed)
        better = {("geodesic" if "geodesic" in c["claim"] else "phi"): c["verdict"]
                  for c in claims if c["claim"].startswith("Case 2 is more accurate")}
        say_better = {REPRODUCED: "lies left of (is better than) case 1's",
                      INCONCLUSIVE: "cannot be told from case 1's at this n",
                      NOT_REPRODUCED: "lies right of (is worse than) case 1's"}
        i2 = error_intervals(acc.errors["theta3A"])
        n5 = self.fig(figure_cdf(acc, ["theta2A", "theta3A"],
                                 "Fig. 5a: case 1 (theta2A) vs case 2 (theta3A)"),
                      "accuracy_cdf_cases",
                      "The paper's Fig. 5a with 95 % bands (pointwise exact binomial). By its "
                      f"p90, case 2's CDF {say_better[better['phi']]} in phi (left) and "
                      f"{say_better[better['geodesic']]} in the geodesic metric (right). The "
                      "dotted lines mark 0.1 deg and 90 %: case 2 crosses 90 % at "
                      f"{_fmt(_deg(i2['phi_p90']))} deg, which is why the claim '90 % below "
                      "0.1 deg' is decided by its interval.")
        ratio = next(c for c in claims if c["claim"].startswith("The 4th sensor highly"))
        self.fig(figure_cdf(acc, ["fk3", "theta3A"],
                            "Fig. 5b: without (3 sensors) and with the 4th sensor (case 2)"),
                 "accuracy_cdf_with_without",
                 "The paper's Fig. 5b with 95 % bands: without the 4th sensor the p90 error is "
                 f"{ratio['measured'].split('= x')[-1]} times larger near the singularity, even "
                 "though the 3-sensor FKM is given its best assembly mode.")
        self.summary["claims"] += claims
        self.summary["accuracy"] = acc.table()
        self.acc_intervals = {k: error_intervals(acc.errors[k]) for k in acc.errors}
        if o.seeds > 1:
            self.seed_spread(acc)
        self.summary["figure_cdf"] = n5
        return acc

    def seed_spread(self, acc0: AccuracyResult) -> None:
        from .estimators import FK3, passive_estimator

        o, b = self.o, self.body
        stat_rows: dict[str, list[float]] = {}
        pooled: list[np.ndarray] = []
        for s in range(o.seed, o.seed + o.seeds):
            self.say(f"accuracy study, seed {s}")
            acc = acc0 if s == o.seed else run_accuracy(
                self.design, n=o.n, sigma=o.sigma, seed=s,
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
        self.summary["seed_spread"] = {k: stats.spread(v) for k, v in stat_rows.items()}
        below = stat_rows["case 2: phi < 0.1 deg (%)"]
        b.table(["statistic", "min", "median", "max", "std"], rows, caption=(
            f"The accuracy study repeated over {o.seeds} seeds ({o.seed}..{o.seed + o.seeds - 1}"
            f", n = {o.n} each): the spread of each statistic from seed to seed. Case 2 is "
            f"above 90 % below 0.1 deg in {sum(v > 90 for v in below)} of {o.seeds} seeds."))
        all_e = np.concatenate(pooled)
        frac = fraction_below(all_e, THRESHOLD)
        p90 = _deg(quantile_interval(all_e, 0.9))
        tier = verdict(frac, 0.9, claim_above=True)
        self.summary["seed_pooled_case2"] = {"n": int(all_e.size), "frac_below": frac.as_dict(),
                                             "p90_deg": p90.as_dict(), "verdict": tier}
        b.para(f"Pooled over the {o.seeds} seeds ({all_e.size} samples), case 2 has "
               f"{_pct(frac)} of its phi errors below 0.1 deg (p90 {_fmt(p90)} deg): the "
               f"claim '90 % below 0.1 deg' is {tier} at this pooled n.")

    def trajectory(self) -> TrajectoryResult:
        from .figures import figure_trajectory

        d, b, o = self.design, self.body, self.o
        self.say("singular trajectory")
        traj = run_trajectory(d, n=o.trajectory_samples, sigma=o.sigma, seed=o.seed,
                              extra=self.trajectory_extra)
        _write_trajectory(self.out / "data" / "trajectory.csv", traj)
        b.heading("4. Through the singularity (paper section 5, Fig. 6b)")
        dep = departure_sample(traj)
        dep_phi = None if dep is None else float(np.degrees(traj.phi_true[dep]))
        b.para("The paper's Fig. 6b is an experiment: the real device moved about its central "
               "singular position. Here it is **simulated**: the platform sweeps phi 40 -> 60 "
               "-> 40 deg at the central position; each estimator follows it from noisy "
               "sensors, the 3-sensor FKM keeping the mode nearest its previous estimate. "
               + ("In this run the 3-sensor estimate first leaves the true motion (its error "
                  "exceeds ten times the largest case-2 error, and 0.5 deg) at sample "
                  f"{dep}, phi = {dep_phi:.1f} deg, measured from the data, as the true mode "
                  "merges with another near the singular phi = 50 deg. " if dep is not None
                  else "In this run the 3-sensor estimate never leaves the true motion. ")
               + "The 4-sensor estimates follow it throughout.")
        self.fig(figure_trajectory(traj, dep), "trajectory",
                 "Simulated sweep through the singularity (the paper's Fig. 6b is measured): "
                 "the 3-sensor estimate (red) leaves the true phi (black)"
                 + (f" at phi = {dep_phi:.1f} deg" if dep_phi is not None else "")
                 + " and stays on a wrong branch; the 4-sensor closed forms and the tracker "
                   "follow the motion within the noise (bottom: geodesic error).")
        tsum = trajectory_summary(traj)
        b.table(["estimator", "median error (deg)", "max error (deg)", "mode jumps (> 5 deg)",
                 "lost samples"],
                [[r["label"], r["median_geodesic_deg"], r["max_geodesic_deg"],
                  r["mode_jumps"], r["lost_samples"]] for r in tsum],
                caption="Geodesic error along the simulated sweep.")
        fk3 = next(r for r in tsum if r["estimator"] == "fk3")
        c2 = next(r for r in tsum if r["estimator"] == "theta3A")
        ok = fk3["max_geodesic_deg"] > 1.0 > c2["max_geodesic_deg"]
        wrong = fk3["max_geodesic_deg"] < 1.0 and c2["max_geodesic_deg"] > 1.0
        self.summary["claims"].append(_claim(
            "The 3-sensor FKM does not follow phi through the singularity; the 4-sensor FKM "
            "does (an experiment in the paper, simulated here)",
            f"max error 3 sensors {fk3['max_geodesic_deg']:.3g} deg, case 2 "
            f"{c2['max_geodesic_deg']:.3g} deg; 3 sensors leave at phi = "
            + (f"{dep_phi:.1f} deg" if dep_phi is not None else "never"),
            "max error vs 1 deg (one simulated sweep)",
            REPRODUCED if ok else NOT_REPRODUCED if wrong else INCONCLUSIVE))
        self.summary["trajectory"] = tsum
        self.summary["trajectory_departure_phi_deg"] = dep_phi
        return traj

    def timing(self) -> None:
        o, b = self.o, self.body
        self.say("timing")
        t = run_timing(self.design, o.timing_budget_s)
        (self.out / "data" / "timing.json").write_text(json.dumps(t, indent=2))
        b.heading("5. Computation time (paper section 5)")
        m = t["machine"]
        rows = []
        for pose, label in (("singular", "singular: central, phi = 50 deg"),
                            ("generic", "generic: psi, theta, phi = {:g}, {:g}, {:g} deg"
                             .format(*t["generic_euler_deg"]))):
            p = t["poses"][pose]
            rows.append([label, f"{p['fk3_s']['median'] * 1e6:.2f} us",
                         f"{p['fk4_s']['median'] * 1e6:.2f} us",
                         f"{p['ratio']['median']:.1f} [{p['ratio']['min']:.1f}, "
                         f"{p['ratio']['max']:.1f}]"])
        rows.append(["paper (2-core 3.17 GHz PC)", "100 ms", "< 1 ms", "> 100"])
        b.para(f"One call each, measured in this run on {m['cpu_count']} cores "
               f"({m['processor']}, Python {m['python']}, numba {m['numba']}), at the singular "
               "pose and at a generic one (median over 7 rounds, the two solvers timed back "
               "to back in each round; the ratio's range is that of the per-round ratios).")
        b.table(["pose", "3 sensors (all 8 modes)", "4 sensors (case 2)", "ratio"], rows,
                caption="Time of one FKM call, absolute and as a ratio.")
        sing, gen = t["poses"]["singular"], t["poses"]["generic"]
        b.para(f"Both calls are far below the paper's times. The ratio is the part that does "
               f"not carry over: the paper finds a factor of at least 100, spmkin "
               f"{gen['ratio']['median']:.0f} (generic) and {sing['ratio']['median']:.0f} "
               "(singular). spmkin's 3-sensor FKM is a compiled, non-iterative solver (the "
               "degree-8 eliminant of eq. (4), its real roots isolated by a derivative cascade, "
               "each root back-substituted), so it costs a few closed forms; the paper does not "
               "describe its implementation, and 100 ms on a 3.17 GHz PC points to an "
               "interpreted or iterative one. The speed-up of the 4th sensor is an "
               "implementation property more than a property of the method; the method's "
               "real gain is accuracy and uniqueness.")
        fk4_max = max(p["fk4_s"]["max"] for p in t["poses"].values())
        self.summary["claims"].append(_claim(
            "4-sensor FKM: a single call takes less than 1 ms",
            f"{gen['fk4_s']['median'] * 1e6:.2f} us generic, "
            f"{sing['fk4_s']['median'] * 1e6:.2f} us singular (slowest round "
            f"{fk4_max * 1e6:.2f} us)",
            "slowest round vs 1 ms", REPRODUCED if fk4_max < 1e-3 else NOT_REPRODUCED))
        lo = min(p["ratio"]["min"] for p in t["poses"].values())
        hi = max(p["ratio"]["max"] for p in t["poses"].values())
        self.summary["claims"].append(_claim(
            "The 3-sensor FKM is about 100 times slower (100 ms against < 1 ms)",
            f"x{gen['ratio']['median']:.1f} generic, x{sing['ratio']['median']:.1f} singular "
            f"(rounds: [{lo:.1f}, {hi:.1f}]); 3 sensors {gen['fk3_s']['median'] * 1e6:.1f} us, "
            "not 100 ms",
            "ratio vs 30 (within a factor 3 of the paper's 100)",
            verdict(Interval(gen["ratio"]["median"], lo, hi), 30.0, claim_above=True)))
        self.summary["timing"] = {k: v for k, v in t.items() if k != "machine"}

    # -------------------------------------------------------------- beyond the paper
    def placement(self, acc: AccuracyResult) -> list[dict]:
        from .figures import figure_placement

        o, b = self.o, self.body
        self.say("placement")
        b.heading("6. Which passive joint? A single 4th sensor at the central position")
        rows = placement_rows(acc, o.n_boot, o.seed)
        best = min(rows, key=lambda r: r["geo_p90"].value)
        tied = [r["sensor"] for r in rows if r["tied_with_best"] and r is not best]
        nfig = self.body.next_figure()
        b.para("The accuracy study of section 3 with the 4th sensor on each of the six passive "
               "joints, one at a time (estimators with five or more sensors are compared in "
               "section 8). The placement is decided on the geodesic error, which measures the "
               "whole orientation error the same way for every leg; the phi error is shown "
               "beside it. At the central position the three legs are symmetric: each "
               "sensor on leg B or C is the image of the same joint on leg A, and their "
               "geodesic errors agree within their intervals, while their phi errors differ "
               "because phi is not a symmetric measure (section 3).")
        header = ["4th sensor", "leg", "joint", "geodesic p50 (deg)", "geodesic p90 (deg)",
                  "p90 minus best (deg)", "phi p90 (deg)", "tied with best"]
        table = []
        for r in rows:
            s = r["sensor"]
            table.append([s + (" (case 1)" if s == "theta2A" else " (case 2)"
                               if s == "theta3A" else ""), s[6],
                          "1st passive" if s[5] == "2" else "2nd passive",
                          _fmt(r["geo_p50"]), _fmt(r["geo_p90"]),
                          "best" if r is best else _fmt(r["diff_to_best"], "+.4f"),
                          _fmt(r["phi_p90"]),
                          "yes" if r["tied_with_best"] and r is not best else
                          ("-" if r is best else "no")])
        b.table(header, table, caption=(
            "Single 4th sensors at the central position (phi uniform in [40, 60] deg), with "
            "95 % intervals; 'p90 minus best' is the paired bootstrap difference of the "
            "geodesic p90 to the best sensor, tied when its interval reaches 0."))
        per_leg = []
        for k in "ABC":
            d = _deg(paired_quantile_difference(acc.errors[f"theta3{k}"].geodesic_error,
                                                acc.errors[f"theta2{k}"].geodesic_error, 0.9,
                                                o.n_boot, o.seed))
            dphi = _deg(paired_quantile_difference(acc.errors[f"theta3{k}"].phi_error,
                                                   acc.errors[f"theta2{k}"].phi_error, 0.9,
                                                   o.n_boot, o.seed))
            per_leg.append((k, d, dphi))
        word = {REPRODUCED: "yes", NOT_REPRODUCED: "no (1st better)", INCONCLUSIVE: "tied"}
        b.table(["leg", "geodesic p90: 2nd - 1st (deg)", "2nd better (geodesic)",
                 "phi p90: 2nd - 1st (deg)", "2nd better (phi)"],
                [[k, _fmt(d, "+.4f"), word[verdict(d, 0.0, claim_above=False)],
                  _fmt(dphi, "+.4f"), word[verdict(dphi, 0.0, claim_above=False)]]
                 for k, d, dphi in per_leg],
                caption=("Second against first passive joint, leg by leg (paired bootstrap). "
                         "By the symmetry of the central position the geodesic answer is the "
                         "same for the three legs up to sampling (their intervals overlap); a "
                         "leg whose phi answer differs shows the metric artefact, not a leg "
                         "effect."))
        self.fig(figure_placement(rows, "Single 4th sensor at the central position"),
                 "placement",
                 f"Error of each single 4th sensor with 95 % intervals. In the geodesic metric "
                 f"(left) {best['sensor']} has the smallest p90"
                 + (f", statistically tied with {', '.join(tied)}" if tied else "")
                 + "; the same joint on different legs gives the same error. The phi metric "
                   "(right) separates the legs only because it is not symmetric.")
        second_better = all(verdict(d, 0.0, claim_above=False) == REPRODUCED
                            for _, d, _ in per_leg)
        b.para(f"**Conclusion at the central position:** the best single 4th sensor by "
               f"geodesic p90 is **{best['sensor']}** ({_fmt(best['geo_p90'])} deg)"
               + (f", tied within the intervals with {', '.join(tied)}" if tied else "")
               + ". " + ("The second passive joint beats the first on every leg in the "
                         "geodesic metric." if second_better else
                         "Second against first joint is decided leg by leg in "
                         f"{self.last_table()}."))
        c3a = next(r for r in rows if r["sensor"] == "theta3A")
        tier = REPRODUCED if c3a is best and not tied else (
            INCONCLUSIVE if c3a is best or c3a["tied_with_best"] else NOT_REPRODUCED)
        self.summary["claims"].append(_claim(
            "The 4th sensor must be on the second passive joint of leg A (theta3A) for the "
            "maximum accuracy",
            f"best {best['sensor']} (geodesic p90 {_fmt(best['geo_p90'])} deg); theta3A "
            + ("is the best" if c3a is best else
               f"p90 {_fmt(c3a['diff_to_best'], '+.4f')} deg from it")
            + (f"; tied: {', '.join(tied)}" if tied else ""),
            "paired p90 differences (geodesic) vs 0", tier))
        write_csv(self.out / "data" / "placement.csv",
                  ["sensor", "geo_p50_deg", "geo_p50_low", "geo_p50_high", "geo_p90_deg",
                   "geo_p90_low", "geo_p90_high", "phi_p90_deg", "phi_p90_low", "phi_p90_high",
                   "diff_to_best_deg", "diff_low", "diff_high", "tied_with_best"],
                  [[r["sensor"]] + [x for k in ("geo_p50", "geo_p90", "phi_p90", "diff_to_best")
                                    for x in (r[k].value, r[k].low, r[k].high)]
                   + [int(r["tied_with_best"])] for r in rows])
        self.summary["placement_central"] = {
            "best": best["sensor"], "tied": tied,
            "rows": [{k: (v.as_dict() if isinstance(v, Interval) else v) for k, v in r.items()}
                     for r in rows]}
        del nfig
        return rows

    def workspace(self, place_rows: list[dict]) -> None:
        from .figures import figure_workspace
        from .workspace import (
            monte_carlo_p90,
            placement_over_workspace,
            predicted_p90,
            run_workspace_maps,
            task_samples,
        )

        d, o, b = self.design, self.o, self.body
        self.say("whole workspace")
        b.heading("7. The whole workspace: where each closed form breaks down")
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
        _write_workspace(self.out / "data" / "workspace.csv", ws)
        b.para("The paper studies one point, the central position. Here the error each "
               "estimator is predicted to reach is mapped over (psi, theta) at phi = 40, 50 "
               "and 60 deg: the 90th percentile of the geodesic error under the sensor noise, "
               "computed from the covariance propagated to first order (the closed forms by "
               "finite differences of the solver, the MLE by its Cramer-Rao bound, which it "
               "reaches). The prediction is checked against Monte Carlo at a few poses below.")
        assert ws.tilt is not None and ws.reachable is not None  # run_workspace_maps sets them
        cone = ws.tilt <= 26 * DEG
        broken = {}
        for key in order:
            v = ws.p90[key]
            reach = ws.reachable
            bad = np.where(reach, v > 0.2 * DEG, False) | (reach & ~np.isfinite(v))
            broken[key] = (float(bad[reach].mean()),
                           float(bad[:, cone][reach[:, cone]].mean()) if cone.any() else 0.0)
        parts = [f"{labels[k]}: {100 * broken[k][0]:.1f} % of the reachable grid, "
                 f"{100 * broken[k][1]:.1f} % of the task cone" for k in order]
        self.fig(figure_workspace(ws, order, best_task), "workspace",
                 "Predicted p90 geodesic error over the workspace (rows: estimators; columns: "
                 "phi; yellow is accurate, dark is large). A closed form breaks down along its "
                 "ill-posed curve (cyan), where its 2x2 system loses rank, and the MLE with the "
                 "same four sensors has no such curve; none of the 4-sensor estimators sees the "
                 "parallel singularity (red) that defeats the 3-sensor FKM. Predicted p90 above "
                 "0.2 deg (twice the paper's threshold), over phi = 40, 50, 60 deg: "
                 + "; ".join(parts) + ".")
        self.summary["workspace_breakdown_fraction"] = {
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
                checks.append([name, labels.get(key, key), pred / DEG, _fmt(_deg(iv)),
                               "yes" if 0.97 * iv.low <= pred <= 1.03 * iv.high else "no"])
        n_ok = sum(c[-1] == "yes" for c in checks)
        b.table(["pose", "estimator", "predicted p90 (deg)", "Monte Carlo p90 (deg)",
                 "agrees"], checks,
                caption=(f"The first-order prediction against Monte Carlo ({o.check_samples} "
                         "noisy readings per pose): it agrees (within the Monte Carlo interval, "
                         f"+-3 %) in {n_ok} of {len(checks)} cases."))
        self.summary["spmkin_claims"].append(_claim(
            "(spmkin) the propagated covariance predicts the p90 error of the closed forms and "
            "the MLE", f"{n_ok} of {len(checks)} checks within the Monte Carlo interval",
            "all checks agree", REPRODUCED if n_ok == len(checks) else NOT_REPRODUCED))
        rows = []
        for r in summ:
            rows.append([r["sensor"], r["cf_median_p90_deg"], r["cf_worst10_p90_deg"],
                         f"{100 * r['cf_best_fraction']:.0f} %",
                         f"{100 * r['cf_ill_posed_fraction']:.1f} %",
                         f"{100 * r['cf_above_0p2deg_fraction']:.1f} %",
                         r["mle_median_p90_deg"], f"{100 * r['mle_best_fraction']:.0f} %"])
        b.table(["4th sensor", "CF median p90 (deg)", "CF worst-10 % p90 (deg)", "CF best at",
                 "CF ill-posed at", "CF p90 > 0.2 deg at", "MLE median p90 (deg)",
                 "MLE best at"], rows,
                caption=(f"Single 4th sensors over the task workspace ({pw.n} poses uniform in "
                         "the 26 deg cone, phi uniform in [40, 60] deg): the predicted p90 at "
                         "each pose, summarised over the poses, for the closed form (CF) and "
                         "the MLE with the same four sensors. 'Best at': the share of poses "
                         "where that sensor is the best."))
        cf_sorted = sorted(summ, key=lambda r: r["cf_median_p90_deg"])
        spread_pct = 100 * (cf_sorted[-1]["cf_median_p90_deg"]
                            / cf_sorted[0]["cf_median_p90_deg"] - 1)
        b.para(f"**Placement over the task workspace:** by the median predicted p90 of its "
               f"closed form the best single 4th sensor is **{best_task}** "
               f"({cf_sorted[0]['cf_median_p90_deg']:.4f} deg), then "
               f"{cf_sorted[1]['sensor']} ({cf_sorted[1]['cf_median_p90_deg']:.4f} deg); the "
               f"six placements lie within {spread_pct:.0f} % of each other, and no one is "
               "best over the whole task: the best sensor changes from pose to pose (the "
               "'best at' column). The choice matters less than the paper's single point "
               "suggests; what matters more is to stay off the closed form's ill-posed curve, "
               "or to use the MLE, which removes it. "
               + ("Robustness over the task: the closed form's p90 exceeds 0.2 deg at "
                  + ", ".join(f"{100 * r['cf_above_0p2deg_fraction']:.1f} % of the poses for "
                              f"{r['sensor']}" for r in summ) + "."))
        self.summary["placement_task"] = {"best": best_task, "rows": summ, "n": pw.n}

    def fusion(self, acc: AccuracyResult, traj, maps) -> None:
        from ..fusion.bound import crb, rms_bound
        from ..fusion.mle import estimate as mle
        from ..inverse import inverse_kinematics
        from ..rotations import geodesic_angle, rotation_from_rotvec
        from .accuracy import noisy_readings
        from .estimators import CASE1, FK3
        from .estimators import estimate as closed_form
        from .figures import figure_cdf
        from .fusion_extra import accuracy_bounds

        d, o, b = self.design, self.o, self.body
        self.say("optimal fusion")
        b.heading("8. Optimal fusion and its bound; five sensors and more")
        b.para("The closed forms drop one of the equations they could use. The maximum-"
               "likelihood estimate (Gauss-Newton on SO(3) with analytic joint derivatives) "
               "uses every reading with its weight and reports a covariance; the Cramer-Rao "
               "bound is the smallest covariance an unbiased estimator can reach with those "
               "sensors, to first order.")
        bounds = accuracy_bounds(d, d.central_rotation(acc.phi_true), acc.sigma)
        keys = [k for k in ("theta3A", "mle4", "theta2A", "mle5", "mle9") if k in acc.errors]
        bound_of = {"theta3A": "4 sensors (theta3A)", "mle4": "4 sensors (theta3A)",
                    "theta2A": "4 sensors (theta2A)", "mle5": "5 sensors", "mle9": "9 sensors"}
        rows = []
        ratios = {}
        for k in keys:
            e = acc.errors[k].geodesic_error
            bd = bounds[bound_of[k]]
            r = _rms_ratio(e, bd, o.n_boot, o.seed)
            ratios[k] = r
            iv = self.acc_intervals[k]
            n_s = 4 if k in ("theta3A", "theta2A", "mle4") else 5 if k == "mle5" else 9
            rows.append([acc.errors[k].estimator.label, n_s, _fmt(_deg(iv["geo_p90"])),
                         math.degrees(float(np.sqrt(np.nanmean(e ** 2)))), math.degrees(bd),
                         _fmt(r, ".3f")])
        b.table(["estimator", "sensors", "geodesic p90 (deg)", "RMS (deg)", "bound RMS (deg)",
                 "RMS / bound"], rows,
                caption=("Estimators with four, five and nine sensors at the central position, "
                         "against the Cramer-Rao bound of their sensor set (ratio with a "
                         "bootstrap interval; 1 = efficient)."))
        rms3 = math.degrees(float(np.sqrt(np.nanmean(acc.errors["fk3"].geodesic_error ** 2))))
        b.para(f"The 3-sensor bound is not tabled: it is {math.degrees(bounds['3 sensors']):.3g}"
               " deg RMS here, and it means nothing. A Cramer-Rao bound linearises the "
               "measurement at the true pose; at the singularity the actuated angles are "
               "stationary in phi, the linearisation has (almost) no information and the "
               "bound explodes, while the real 3-sensor estimate (given its true mode) errs "
               f"by {rms3:.3g}"
               " deg RMS: second-order terms still inform it, and its likelihood is "
               "multi-modal (two assembly modes merge), so no unbiased linear bound applies.")
        extra_keys = [k for k in ("theta3A", "mle4", "mle5", "mle9") if k in acc.errors]
        self.fig(figure_cdf(acc, extra_keys, "Four, five and nine sensors",
                            metric="geodesic"), "accuracy_cdf_fusion",
                 "Geodesic error CDFs (95 % bands) of the case-2 closed form and the MLE with "
                 "4, 5 and 9 sensors: the MLE with the same four sensors as case 2 is slightly "
                 "better; each added sensor helps, with diminishing returns.")
        claims = []
        r4 = ratios.get("mle4")
        if r4 is not None:
            tier = REPRODUCED if 0.95 <= r4.low and r4.high <= 1.05 else (
                NOT_REPRODUCED if r4.high < 0.95 or r4.low > 1.05 else INCONCLUSIVE)
            claims.append(_claim("(spmkin) the MLE with theta1A-C + theta3A reaches the bound "
                                 "within 5 %", f"RMS / bound = {_fmt(r4, '.3f')}",
                                 "interval inside [0.95, 1.05]", tier))
        fused = traj.tracks.get("tracker4")
        if fused is not None:
            worst = float(np.degrees(np.nanmax(fused.geodesic_error)))
            claims.append(_claim("(spmkin) the tracker follows the singular trajectory with no "
                                 "mode jump", f"max error {worst:.3g} deg, median "
                                 f"{np.degrees(np.nanmedian(fused.geodesic_error)):.3g} deg",
                                 "max error vs 1 deg",
                                 REPRODUCED if worst < 1.0 else NOT_REPRODUCED))
        # the case where a closed form is ill-posed over the whole workspace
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
        _, ok3 = closed_form(eye, FK3, readings, R)
        e = geodesic_angle(est.R[est.ok], R[est.ok])
        b_rms = rms_bound(crb(eye, R, sensors, o.sigma))
        r_eye = _rms_ratio(e, b_rms, o.n_boot, o.seed)
        ok_iv = stats.fraction_interval(int(np.sum(est.ok)), int(est.ok.size))
        b.para(f"Agile Eye (alpha2 = 90 deg), {len(R)} poses about its central position: the "
               f"case-1 closed form (theta2A) is ill-posed at {100 * (1 - ok_cf.mean()):.0f} % of "
               f"them; the MLE with the same four sensors succeeds at {_pct(ok_iv)} with RMS "
               f"error / bound = {_fmt(r_eye, '.3f')}.")
        claims.append(_claim(
            "(spmkin) where a closed form is ill-posed everywhere (Agile Eye, theta2A), the MLE "
            "stays at the bound",
            f"closed form ok {100 * ok_cf.mean():.0f} %, MLE ok {_pct(ok_iv)}, RMS / bound "
            f"{_fmt(r_eye, '.3f')}", "MLE ok >= 95 % and RMS / bound inside [0.9, 1.1]",
            REPRODUCED if ok_iv.low >= 0.95 and 0.9 <= r_eye.low and r_eye.high <= 1.1 else
            NOT_REPRODUCED if ok_iv.high < 0.95 or r_eye.high < 0.9 or r_eye.low > 1.1 else
            INCONCLUSIVE))
        self.summary["spmkin_claims"] += claims
        self.summary["fusion"] = {"bound_rms_deg": {k: math.degrees(v)
                                                    for k, v in bounds.items()},
                                  "rms_over_bound": {k: v.as_dict() for k, v in ratios.items()},
                                  "agile_eye_case1_ok": float(ok_cf.mean()),
                                  "agile_eye_mle_rms_over_bound": r_eye.as_dict()}
        del maps

    def as_built(self) -> None:
        """Section 9: a perturbed haptic device, its nominal model, self-calibration from 4
        and from 5 sensors (:func:`spmkin.calibration.as_built_study`), and the true model."""
        from ..calibration.study import as_built_study
        from .figures import figure_as_built

        o, b = self.o, self.body
        self.say("as-built device")
        scale = 0.2 * DEG
        study = as_built_study(Design.preset("haptic"), scale=scale, sigma=o.sigma,
                               n_calibration=o.as_built_calibration, n_test=o.as_built_test,
                               seed=o.seed)
        b.heading("9. An as-built device: self-calibration from the redundant sensors")
        b.para(f"A simulated haptic device whose every link angle, axis direction and encoder "
               f"offset is off its drawing by about {math.degrees(scale):.1g} deg (1-sigma, "
               f"seed {o.seed}), read with sigma = {math.degrees(o.sigma):.3g} deg noise. The "
               f"maximum-likelihood estimate is run with the nominal model, with the model "
               f"calibrated from the device's own log ({o.as_built_calibration} planned poses; "
               f"theta1A-C + theta2A, and + theta3A) and with the true model, on "
               f"{o.as_built_test} random test poses. Errors are those of each model's best "
               "fit; 'flagged' counts the fits the estimator did not call ok (a nominal model "
               "that is not the device fails the chi-square test: spmkin says so).")
        rows = [[r["model"], r["sensors"], r["median_deg"], r["rms_deg"], r["p95_deg"],
                 r["flagged"], r["failed"]] for r in study.rows]
        b.table(["model", "sensors", "median (deg)", "RMS (deg)", "95 % (deg)", "flagged",
                 "no fit"], rows,
                caption="Orientation error of the MLE with the nominal, calibrated and true "
                        "models of one as-built device.")
        rms = {(r["model"], r["sensors"]): r["rms_deg"] for r in study.rows}
        self.fig(figure_as_built(study.errors), "as_built_cdf",
                 f"Error CDFs on the as-built device: the nominal model errs by about "
                 f"{rms[('nominal', '5')]:.2g} deg RMS (5 sensors), the calibrated models are "
                 f"within {rms[('calibrated', '5')] / rms[('true', '5')]:.2f}x (5 sensors) and "
                 f"{rms[('calibrated', '4')] / rms[('true', '4')]:.2f}x (4 sensors) of the "
                 "true model's RMS error.")
        ratio = max(rms[("calibrated", k)] / rms[("true", k)] for k in ("4", "5"))
        gain = min(rms[("nominal", k)] / rms[("calibrated", k)] for k in ("4", "5"))
        self.summary["as_built"] = {"rows": study.rows, "seconds": study.seconds}
        self.summary["spmkin_claims"].append(_claim(
            "(spmkin) self-calibration from the device's own log recovers the true model's "
            "accuracy on an as-built device",
            f"RMS calibrated / true <= {ratio:.3f}; nominal / calibrated >= {gain:.1f}",
            "calibrated within 1.1x of true, nominal at least 3x worse",
            REPRODUCED if ratio <= 1.1 and gain >= 3 else
            NOT_REPRODUCED if ratio > 1.3 or gain < 1.5 else INCONCLUSIVE))

    def checks(self) -> None:
        b = self.body
        b.heading("10. spmkin's own checks")
        b.table(["spmkin's result", "this run (95 % interval)", "decided by", "verdict"],
                [[c["claim"].replace("(spmkin) ", ""), c["measured"], c["rule"],
                  VERDICT_TEXT[c["verdict"]]] for c in self.summary["spmkin_claims"]],
                caption="spmkin's own results (not claims of the paper), each with its check.")


def _tilt(design: Design, psi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    P, T = np.meshgrid(psi, theta)
    z = np.stack([np.sin(P) * np.sin(T), -np.cos(P) * np.sin(T), np.cos(T)], axis=-1)
    return np.arccos(np.clip(z @ design.symmetry_axis, -1, 1))


def _write_accuracy(data: Path, acc: AccuracyResult) -> None:
    keys = list(acc.errors)
    header = ["sample", "phi_true_deg"] + [f"{k}_{m}_deg" for k in keys
                                           for m in ("phi_error", "geodesic_error")]
    rows = []
    for i in range(acc.n):
        row = [i, math.degrees(acc.phi_true[i])]
        for k in keys:
            e = acc.errors[k]
            row += [math.degrees(e.phi_error[i]), math.degrees(e.geodesic_error[i])]
        rows.append(row)
    write_csv(data / "accuracy_errors.csv", header, rows)
    (data / "accuracy_summary.json").write_text(json.dumps(
        {"seed": acc.seed, "n": acc.n, "sigma_deg": math.degrees(acc.sigma),
         "estimators": acc.table(),
         "intervals": {k: {m: v.scaled(1 / DEG if "below" not in m else 1).as_dict()
                           for m, v in error_intervals(e).items()}
                       for k, e in acc.errors.items()}}, indent=2))


def _write_trajectory(path: Path, traj: TrajectoryResult) -> None:
    keys = list(traj.tracks)
    header = ["sample", "phi_true_deg"] + [f"{k}_{m}" for k in keys
                                           for m in ("phi_deg", "geodesic_error_deg", "lost")]
    rows = []
    for i in range(traj.phi_true.size):
        row = [i, math.degrees(traj.phi_true[i])]
        for k in keys:
            t = traj.tracks[k]
            row += [math.degrees(t.phi[i]), math.degrees(t.geodesic_error[i]), int(t.lost[i])]
        rows.append(row)
    write_csv(path, header, rows)


def _write_maps(path: Path, maps: MapResult) -> None:
    sensors = list(maps.condition)
    header = ["psi_deg", "theta_deg", "reachable", "eta", "eta_A", "serial"] + [
        f"condition_{s}" for s in sensors]
    rows = []
    for i, th in enumerate(maps.theta):
        for j, ps in enumerate(maps.psi):
            rows.append([math.degrees(ps), math.degrees(th), int(maps.reachable[i, j]),
                         maps.eta[i, j], maps.eta_A[i, j], maps.serial[i, j]]
                        + [maps.condition[s][i, j] for s in sensors])
    write_csv(path, header, rows)


def _write_workspace(path: Path, ws) -> None:
    keys = list(ws.p90)
    header = ["phi_deg", "psi_deg", "theta_deg", "reachable", "eta_A"] + [
        f"p90_{k.replace(':', '_')}_deg" for k in keys] + [f"condition_{s}" for s in ws.condition]
    rows = []
    for c, ph in enumerate(ws.phis):
        for i, th in enumerate(ws.theta):
            for j, ps in enumerate(ws.psi):
                rows.append([math.degrees(ph), math.degrees(ps), math.degrees(th),
                             int(ws.reachable[c, i, j]), ws.eta_A[c, i, j]]
                            + [math.degrees(ws.p90[k][c, i, j]) for k in keys]
                            + [ws.condition[s][c, i, j] for s in ws.condition])
    write_csv(path, header, rows)
