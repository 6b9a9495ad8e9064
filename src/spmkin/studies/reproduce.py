"""``spmkin reproduce``: every study of the paper on one design, with figures, raw data and a
report that sets the paper's claims beside what this run measured."""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design import Design
from ..report import Report
from .accuracy import AccuracyResult, run_accuracy
from .maps import MapResult, run_maps
from .timing import run_timing
from .trajectory import TrajectoryResult, run_trajectory

DEG = math.pi / 180.0


@dataclass
class ReproduceOptions:
    n: int = 1000
    sigma: float = 0.04 * DEG
    seed: int = 0
    trajectory_samples: int = 401
    map_size: tuple[int, int] = (181, 110)
    timing_budget_s: float = 0.5

    @classmethod
    def quick(cls, seed: int = 0) -> ReproduceOptions:
        return cls(n=300, seed=seed, trajectory_samples=161, map_size=(61, 40),
                   timing_budget_s=0.1)


def save_figure(fig, out_dir: Path, name: str) -> Path:
    png = out_dir / "figures" / f"{name}.png"
    fig.savefig(png)
    fig.savefig(out_dir / "figures" / f"{name}.svg")
    return png


def write_csv(path: Path, header: list[str], rows) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


# ------------------------------------------------------------------ claims
def accuracy_claims(acc: AccuracyResult) -> list[dict]:
    """The paper's statements of section 4.3, each checked against this run."""
    rows = {r["estimator"]: r for r in acc.table()}
    c1, c2, f3 = rows["theta2A"], rows["theta3A"], rows["fk3"]
    return [
        {"claim": "case 2 (theta3A): the error of 90 % of the samples is below 0.1 deg",
         "measured": f"{100 * c2['phi_frac_below']:.1f} % below 0.1 deg "
                     f"(p90 = {c2['phi_p90_deg']:.4f} deg)",
         "reproduced": c2["phi_p90_deg"] < 0.1},
        {"claim": "case 1 (theta2A): the 90th percentile of the error is above 0.1 deg",
         "measured": f"p90 = {c1['phi_p90_deg']:.4f} deg",
         "reproduced": c1["phi_p90_deg"] > 0.1},
        {"claim": "case 1 (theta2A), strict reading: 90 % of the samples are above 0.1 deg",
         "measured": f"{100 * (1 - c1['phi_frac_below']):.1f} % above 0.1 deg",
         "reproduced": c1["phi_frac_below"] <= 0.1},
        {"claim": "the sensor on the second passive joint (case 2) is more accurate than on "
                  "the first (case 1)",
         "measured": f"p50 {c2['phi_p50_deg']:.4f} vs {c1['phi_p50_deg']:.4f} deg, p90 "
                     f"{c2['phi_p90_deg']:.4f} vs {c1['phi_p90_deg']:.4f} deg",
         "reproduced": c2["phi_p90_deg"] < c1["phi_p90_deg"]
         and c2["phi_p50_deg"] < c1["phi_p50_deg"]},
        {"claim": "the 4th sensor highly increases the accuracy of the FKM near the singularity",
         "measured": f"p90 without {f3['phi_p90_deg']:.4f} deg, with (case 2) "
                     f"{c2['phi_p90_deg']:.4f} deg: "
                     f"x{f3['phi_p90_deg'] / c2['phi_p90_deg']:.1f}",
         "reproduced": f3["phi_p90_deg"] > 3 * c2["phi_p90_deg"]},
    ]


def timing_claims(t: dict) -> list[dict]:
    return [
        {"claim": "4-sensor FKM: a single call takes less than 1 ms",
         "measured": f"{t['fk4_s'] * 1e6:.2f} us", "reproduced": t["fk4_s"] < 1e-3},
        {"claim": "3-sensor FKM (all modes) is much slower (100 ms in the paper)",
         "measured": f"{t['fk3_s'] * 1e6:.2f} us here, {t['ratio']:.1f} x the 4-sensor call",
         "reproduced": t["fk3_s"] > t["fk4_s"]},
    ]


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


# ------------------------------------------------------------------ the job
def reproduce(design: Design, out_dir: Path, options: ReproduceOptions,
              progress: Callable[[str], None] | None = None,
              accuracy_extra=None, trajectory_extra=None) -> dict:
    """Run every study, write figures, data and the report; returns a summary dict.

    On KeyboardInterrupt the report is written with the studies already done, then the
    interrupt is raised again.
    """
    from ..plotting.figures import (
        figure_cdf,
        figure_condition_maps,
        figure_maps,
        figure_placement,
        figure_trajectory,
    )
    from ..plotting.mechanism import figure_mechanism

    out_dir = Path(out_dir)
    (out_dir / "figures").mkdir(parents=True, exist_ok=True)
    (out_dir / "data").mkdir(parents=True, exist_ok=True)
    say = progress or (lambda _msg: None)
    rep = Report(f"spmkin reproduce: {design.name}")
    summary: dict = {"design": design.to_dict(), "seed": options.seed,
                     "sigma_deg": math.degrees(options.sigma), "claims": []}
    t_start = time.perf_counter()
    rep.para(
        f"Design {design.describe()}. The paper does not publish its link "
        "angles; this design is the reconstruction of `docs/CONVENTIONS.md`, which keeps every "
        "fact the paper states (actuated axes along x, y, z; a central parallel singularity "
        "at phi = 50 deg; a 26 deg task cone). "
        f"Seed {options.seed}; sensor noise normal with sigma = "
        f"{math.degrees(options.sigma):.4g} deg. Angles in degrees.")
    interrupted = False
    try:
        # 1. mechanism pictures
        say("mechanism pictures")
        rep.heading("1. The mechanism (paper Figs. 1 and 3)")
        R50 = design.central_rotation(50 * DEG)
        png = save_figure(figure_mechanism(design, R50, title=(
            f"{design.name}: central configuration, phi = 50 deg")), out_dir, "mechanism_central")
        rep.para("Base axes (grey), each leg's proximal link (thick arc) and distal link (thin "
                 "arc) on the unit sphere, and the platform triangle through the three platform "
                 "axes. At phi = 50 deg the three distal links' planes meet in a line: the "
                 "parallel singularity, where a self-rotation of the platform is not seen by "
                 "the actuated joints.")
        rep.image(png, "Central singular configuration (phi = 50 deg)")
        png = save_figure(figure_mechanism(
            design, design.central_rotation(np.array([40, 50, 60]) * DEG),
            labels=["phi = 40 deg", "phi = 50 deg", "phi = 60 deg"],
            colors=["green", "black", "blue"],
            title=f"{design.name}: three self-rotations about the central position"),
            out_dir, "mechanism_three_phi")
        rep.image(png, "phi = 40 deg (green), 50 deg (black) and 60 deg (blue), as the paper's "
                       "Fig. 3b")

        # 2. maps
        say("dexterity and singularity maps")
        maps = run_maps(design, n_psi=options.map_size[0], n_theta=options.map_size[1])
        _write_maps(out_dir / "data" / "maps.csv", maps)
        rep.heading("2. Dexterity and singularity maps (paper Fig. 2)")
        rep.para("Over (psi, theta) at phi = 50 deg: the dexterity eta = 1/cond(J) and the "
                 "parallel dexterity eta_A = 1/cond(A). Red lines circle the near-parallel-"
                 "singular region that crosses the middle of the workspace, which is why the "
                 "3-sensor FKM loses accuracy there; hatched grey is out of reach.")
        rep.image(save_figure(figure_maps(maps), out_dir, "maps"),
                  "Dexterity (left) and parallel dexterity (right) at phi = 50 deg")
        rep.image(save_figure(figure_condition_maps(maps), out_dir, "maps_closed_forms"),
                  "Condition of the case-1 and case-2 closed forms (1 = well posed)")
        reach = maps.reachable
        summary["maps"] = {
            "reachable_fraction": float(reach.mean()),
            "eta_max": float(np.nanmax(maps.eta)),
            "near_parallel_fraction": float(maps.near_parallel.sum() / max(reach.sum(), 1)),
            "eta_A_min": float(np.nanmin(maps.eta_A)),
        }

        # 3. accuracy
        say(f"accuracy study (n = {options.n}, seed {options.seed})")
        acc = run_accuracy(design, n=options.n, sigma=options.sigma, seed=options.seed,
                           extra=accuracy_extra)
        _write_accuracy(out_dir / "data", acc)
        rep.heading("3. Accuracy near the singularity (paper section 4.3, Fig. 5)")
        rep.para(f"{options.n} orientations at the central position with phi uniform in "
                 "[40, 60] deg; every sensor gets independent normal noise. The 3-sensor FKM "
                 "keeps the assembly mode nearest the true pose (its best case); the 4-sensor "
                 "closed forms need no choice. The curves show how often each estimator's "
                 "self-rotation error stays below a given value.")
        paper_keys = [k for k in ("fk3", "theta2A", "theta3A") if k in acc.errors]
        rep.image(save_figure(figure_cdf(acc, paper_keys[1:], "Fig. 5a: case 1 vs case 2"),
                              out_dir, "accuracy_cdf_cases"),
                  "Self-rotation error CDF, case 1 (theta2A) and case 2 (theta3A)")
        rep.image(save_figure(figure_cdf(acc, ["fk3", "theta3A"] + [
            k for k in acc.errors if k.startswith(("mle", "crb"))],
            "Fig. 5b: with and without the 4th sensor"), out_dir, "accuracy_cdf_with_without"),
            "Self-rotation error CDF, 3 sensors against 4 sensors")
        rep.image(save_figure(figure_cdf(acc, list(acc.errors), "Geodesic error, every "
                                         "estimator", metric="geodesic"),
                              out_dir, "accuracy_cdf_geodesic"),
                  "Geodesic error CDF of every estimator")
        table = acc.table()
        rep.table(["estimator", "fails", "phi p50", "phi p90", "phi < 0.1 deg",
                   "geo p50", "geo p90", "geo RMS"],
                  [[r["label"], r["failures"], r["phi_p50_deg"], r["phi_p90_deg"],
                    f"{100 * r['phi_frac_below']:.1f} %", r["geodesic_p50_deg"],
                    r["geodesic_p90_deg"], r["geodesic_rms_deg"]] for r in table])
        rep.para("Errors in degrees. 'fails': samples with no estimate.")
        claims = accuracy_claims(acc)
        summary["claims"] += claims
        summary["accuracy"] = table
        _claims_table(rep, claims)

        # 4. trajectory
        say("singular trajectory")
        traj = run_trajectory(design, n=options.trajectory_samples, sigma=options.sigma,
                              seed=options.seed, extra=trajectory_extra)
        _write_trajectory(out_dir / "data" / "trajectory.csv", traj)
        rep.heading("4. Through the singularity (paper section 5, Fig. 6b)")
        rep.para("The platform sweeps phi 40 -> 60 -> 40 deg at the central position; each "
                 "estimator follows it from noisy sensors, the 3-sensor FKM keeping the mode "
                 "nearest its previous estimate. At phi = 50 deg the true mode merges with "
                 "another and the 3-sensor estimate leaves the true motion; the 4-sensor "
                 "estimates follow it throughout.")
        rep.image(save_figure(figure_trajectory(traj), out_dir, "trajectory"),
                  "Estimated and true self-rotation along the sweep")
        tsum = trajectory_summary(traj)
        rep.table(["estimator", "median error", "max error", "mode jumps (> 5 deg)", "lost"],
                  [[r["label"], r["median_geodesic_deg"], r["max_geodesic_deg"],
                    r["mode_jumps"], r["lost_samples"]] for r in tsum])
        fk3 = next(r for r in tsum if r["estimator"] == "fk3")
        c2 = next(r for r in tsum if r["estimator"] == "theta3A")
        tclaims = [{"claim": "3-sensor FKM does not follow phi through the singularity; "
                             "the 4-sensor FKM does",
                    "measured": f"max error 3 sensors {fk3['max_geodesic_deg']:.3g} deg, "
                                f"case 2 {c2['max_geodesic_deg']:.3g} deg",
                    "reproduced": fk3["max_geodesic_deg"] > 1.0 > c2["max_geodesic_deg"]}]
        summary["claims"] += tclaims
        summary["trajectory"] = tsum
        _claims_table(rep, tclaims)

        # 5. timing
        say("timing")
        timing = run_timing(design, options.timing_budget_s)
        (out_dir / "data" / "timing.json").write_text(json.dumps(timing, indent=2))
        rep.heading("5. Computation time (paper section 5)")
        m = timing["machine"]
        rep.para(f"One call each, measured in this run on {m['cpu_count']} cores "
                 f"({m['processor']}, Python {m['python']}, numba {m['numba']}); the paper "
                 "used a 2-core 3.17 GHz PC.")
        rep.table(["FKM", "this run", "paper"],
                  [["3 sensors, all assembly modes", f"{timing['fk3_s'] * 1e6:.2f} us",
                    "100 ms"],
                   ["4 sensors (case 2 closed form)", f"{timing['fk4_s'] * 1e6:.2f} us",
                    "< 1 ms"]])
        tc = timing_claims(timing)
        summary["claims"] += tc
        summary["timing"] = {k: v for k, v in timing.items() if k != "machine"}
        _claims_table(rep, tc)

        # 6. placement
        rep.heading("6. Which passive joint? (beyond the paper)")
        rep.para("The accuracy study of section 3 for a 4th sensor on each of the six passive "
                 "joints. Legs A, B, C are alike by symmetry only at the central position; the "
                 "table shows how much the joint and leg matter for this design.")
        place = [r for r in table if r["estimator"] not in ("fk3",)]
        best = min(place, key=lambda r: r["geodesic_p90_deg"])
        rep.image(save_figure(figure_placement(place, "Error by 4th-sensor placement"),
                              out_dir, "placement"), "Median and p90 geodesic error by placement")
        rep.para(f"Best placement for {design.name} by p90 geodesic error: **{best['label']}** "
                 f"({best['geodesic_p90_deg']:.4f} deg).")
        write_csv(out_dir / "data" / "placement.csv", list(place[0]),
                  [list(r.values()) for r in place])

        # 7. fusion
        say("optimal fusion and breakdown maps")
        _fusion_section(rep, design, acc, traj, maps, options, out_dir, summary)
    except KeyboardInterrupt:
        interrupted = True
        rep.heading("Interrupted")
        rep.para("The run was interrupted; the sections above are complete.")
    summary["seconds"] = time.perf_counter() - t_start
    summary["interrupted"] = interrupted
    rep.heading("Claims of the paper, as measured")
    _claims_table(rep, summary["claims"])
    (out_dir / "data" / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    rep.write(out_dir)
    if interrupted:
        raise KeyboardInterrupt
    return summary


def _fusion_section(rep: Report, design: Design, acc: AccuracyResult, traj, maps, options,
                    out_dir: Path, summary: dict) -> None:
    from ..fusion.bound import crb, rms_bound
    from ..fusion.mle import estimate as mle
    from ..fusion.studies import accuracy_bounds
    from ..inverse import inverse_kinematics
    from ..plotting.figures import figure_breakdown
    from ..rotations import geodesic_angle, rotation_from_rotvec
    from .accuracy import noisy_readings
    from .estimators import CASE1, FK3
    from .estimators import estimate as closed_form

    rep.heading("7. Optimal fusion, its bound, and where each solver breaks down "
                "(beyond the paper)")
    rep.para("The closed forms drop one of the equations they could use. The maximum-"
             "likelihood estimate (Gauss-Newton on SO(3) with analytic joint derivatives) uses "
             "every reading with its weight and reports a covariance; the Cramer-Rao bound is "
             "the smallest covariance any unbiased estimator can reach with those sensors.")
    bounds = accuracy_bounds(design, design.central_rotation(acc.phi_true), acc.sigma)
    rms = {k: float(np.sqrt(np.nanmean(e.geodesic_error ** 2))) for k, e in acc.errors.items()}
    rows = [[acc.errors[k].estimator.label, math.degrees(rms[k])] for k in
            ("fk3", "theta2A", "theta3A", "mle4", "mle5") if k in rms]
    rep.table(["estimator", "RMS geodesic error (deg)"], rows)
    rep.table(["Cramer-Rao bound", "RMS geodesic error (deg)"],
              [[k, math.degrees(v)] for k, v in bounds.items()])
    ratio = rms["mle4"] / bounds["4 sensors (theta3A)"]
    claims = [{"claim": "(spmkin) MLE with theta1A-C + theta3A reaches the bound within 5 %",
               "measured": f"RMS {math.degrees(rms['mle4']):.4f} deg vs bound "
                           f"{math.degrees(bounds['4 sensors (theta3A)']):.4f} deg "
                           f"(x{ratio:.3f})",
               "reproduced": abs(ratio - 1) < 0.05}]
    fused = traj.tracks.get("tracker4")
    if fused is not None:
        worst = float(np.degrees(np.nanmax(fused.geodesic_error)))
        claims.append({"claim": "(spmkin) the tracker follows the singular trajectory with no "
                                "mode jump",
                       "measured": f"max error {worst:.3g} deg, median "
                                   f"{np.degrees(np.nanmedian(fused.geodesic_error)):.3g} deg",
                       "reproduced": worst < 1.0})
    rep.image(save_figure(figure_breakdown(maps), out_dir, "breakdown"),
              "Error gain of the bound and condition of the closed forms")
    rep.para("Top: the RMS error per unit sensor noise that the bound allows. The 3-sensor "
             "gain explodes along the parallel singularity; with a passive sensor it stays "
             "small. Bottom: the closed forms' own breakdown, where their 2x2 system loses "
             "rank; the MLE does not depend on it.")
    # the case where a closed form is ill-posed over the whole workspace
    eye = Design.preset("agile_eye")
    rng = np.random.default_rng(options.seed)
    R = rotation_from_rotvec(rng.normal(scale=0.3, size=(min(options.n, 500), 3))) @ \
        eye.central_rotation(rng.uniform(-math.pi, math.pi, min(options.n, 500)))
    R = R[inverse_kinematics(eye, R).ok]
    readings = noisy_readings(eye, R, options.sigma, rng)
    _, ok_cf = closed_form(eye, CASE1, readings, R)
    sensors = ("theta1A", "theta1B", "theta1C", "theta2A")
    est = mle(eye, {s: readings[s] for s in sensors}, options.sigma)
    _, ok3 = closed_form(eye, FK3, readings, R)
    e_rms = float(np.sqrt(np.mean(geodesic_angle(est.R[est.ok], R[est.ok]) ** 2)))
    b_rms = rms_bound(crb(eye, R, sensors, options.sigma))
    rep.para(f"Agile Eye (alpha2 = 90 deg), {len(R)} poses about its central position: the "
             f"case-1 closed form (theta2A) is ill-posed at {100 * (1 - ok_cf.mean()):.0f} % of "
             f"them; the MLE with the same four sensors succeeds at {100 * est.ok.mean():.0f} "
             f"% with RMS error {math.degrees(e_rms):.4f} deg against a bound of "
             f"{math.degrees(b_rms):.4f} deg.")
    claims.append({"claim": "(spmkin) where a closed form is ill-posed everywhere (Agile Eye, "
                            "theta2A), the MLE stays at the bound",
                   "measured": f"closed form ok {100 * ok_cf.mean():.0f} %, MLE ok "
                               f"{100 * est.ok.mean():.0f} %, RMS/bound x{e_rms / b_rms:.3f}",
                   "reproduced": est.ok.mean() >= 0.95 and abs(e_rms / b_rms - 1) < 0.1})
    summary["fusion"] = {"rms_deg": {k: math.degrees(v) for k, v in rms.items()},
                         "bound_rms_deg": {k: math.degrees(v) for k, v in bounds.items()},
                         "agile_eye_case1_ok": float(ok_cf.mean()),
                         "agile_eye_mle_rms_over_bound": e_rms / b_rms}
    summary["claims"] += claims
    _claims_table(rep, claims)


def _claims_table(rep: Report, claims: list[dict]) -> None:
    rep.table(["paper's claim", "this run", "reproduced"],
              [[c["claim"], c["measured"], "yes" if c["reproduced"] else "**no**"]
               for c in claims])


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
         "estimators": acc.table()}, indent=2))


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
