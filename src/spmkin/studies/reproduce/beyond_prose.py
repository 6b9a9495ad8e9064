"""The words of the report's sections beyond the paper (7 to 11): the workspace maps, the
fusion of every sensor, as-built devices, spmkin's own checks and how the verdicts move with
the sensitivity runs. The paper's own sections and the front matter are in :mod:`.prose`;
nothing here runs a study or decides a claim.
"""

from __future__ import annotations

import math

from .options import ReproduceOptions

# ------------------------------------------------------------------ 7. workspace
WORKSPACE_HEADING = "7. The whole workspace: where each closed form breaks down"
WORKSPACE_INTRO = (
    "The paper studies one point, the central position. Here the error each "
    "estimator is predicted to reach is mapped over (psi, theta) at phi = 40, 50 "
    "and 60 deg: the 90th percentile of the geodesic error under the sensor noise, "
    "computed from the covariance propagated to first order (the closed forms by "
    "finite differences of the solver, the MLE by its Cramer-Rao bound, which it "
    "reaches). The prediction is checked against Monte Carlo at a few poses below.")
CHECKS_HEADER = ["pose", "estimator", "predicted p90 (deg)", "Monte Carlo p90 (deg)", "agrees"]
TASK_PLACEMENT_HEADER = ["4th sensor", "CF median p90 (deg)", "CF worst-10 % p90 (deg)",
                         "CF best at", "CF ill-posed at", "CF p90 > 0.2 deg at",
                         "MLE median p90 (deg)", "MLE best at"]


def workspace_caption(broken: list[tuple[str, float, float]]) -> str:
    """Caption of the workspace maps; ``broken`` is (label, fraction of the reachable grid,
    fraction of the task cone) where each estimator's predicted p90 exceeds 0.2 deg.

    Examples
    --------
    >>> workspace_caption([("case 2: theta3A", 0.05, 0.012)]).endswith(
    ...     "case 2: theta3A: 5.0 % of the reachable grid, 1.2 % of the task cone.")
    True
    """
    parts = [f"{label}: {100 * grid:.1f} % of the reachable grid, "
             f"{100 * cone:.1f} % of the task cone" for label, grid, cone in broken]
    return ("Predicted p90 geodesic error over the workspace (rows: estimators; columns: "
            "phi; yellow is accurate, dark is large). A closed form breaks down along its "
            "ill-posed curve (cyan), where its 2x2 system loses rank, and the MLE with the "
            "same four sensors has no such curve; none of the 4-sensor estimators sees the "
            "parallel singularity (red) that defeats the 3-sensor FKM. Predicted p90 above "
            "0.2 deg (twice the paper's threshold), over phi = 40, 50, 60 deg: "
            + "; ".join(parts) + ".")


def checks_caption(samples: int, n_ok: int, n_checks: int, allowed: int = 0) -> str:
    """Caption of the prediction-against-Monte-Carlo table.

    Examples
    --------
    >>> "11 of 12 predictions lie inside" in checks_caption(500, 11, 12, 2)
    True
    """
    return (f"The first-order prediction against Monte Carlo ({samples} noisy readings per "
            f"pose): {n_ok} of {n_checks} predictions lie inside the Monte Carlo p90's 95 % "
            "interval, with no slack. Each interval misses a correct prediction 5 % of the "
            f"time, so with {n_checks} checks chance alone leaves up to {allowed} outside in "
            "95 % of runs (the 95 % quantile of Binomial"
            f"({n_checks}, 0.05)); that is the check's stated tolerance. A prediction outside "
            "its interval by a few per cent is also what the first-order (linear) "
            "propagation's own error looks like.")


def task_placement_caption(n: int) -> str:
    """Caption of the placement-over-the-task-workspace table, over ``n`` poses.

    Examples
    --------
    >>> task_placement_caption(200)[:60]
    'Single 4th sensors over the task workspace (200 poses unifor'
    """
    return (f"Single 4th sensors over the task workspace ({n} poses uniform in "
            "the 26 deg cone, phi uniform in [40, 60] deg): the predicted p90 at "
            "each pose, summarised over the poses, for the closed form (CF) and "
            "the MLE with the same four sensors. 'Best at': the share of poses "
            "where that sensor is the best. These shares are over random poses uniform in "
            "the cone; the workspace maps and the maps of section 2 count the cells of a "
            "(psi, theta) grid at three values of phi (and section 2 at phi = 50 deg only), "
            "so the same quantity differs between them by a few tenths of a per cent: they "
            "sample differently, they do not disagree.")


def task_placement(best: str, rows: list[dict]) -> str:
    """The conclusion of the placement over the task workspace, from the rows of
    :meth:`spmkin.studies.workspace.PlacementOverWorkspace.summary`.

    Examples
    --------
    >>> rows = [{"sensor": s, "cf_median_p90_deg": p, "cf_above_0p2deg_fraction": 0.01}
    ...         for s, p in (("theta2A", 0.06), ("theta3A", 0.05))]
    >>> "the best single 4th sensor is **theta3A** (0.0500 deg)" in task_placement(
    ...     "theta3A", rows)
    True
    """
    cf_sorted = sorted(rows, key=lambda r: r["cf_median_p90_deg"])
    spread_pct = 100 * (cf_sorted[-1]["cf_median_p90_deg"]
                        / cf_sorted[0]["cf_median_p90_deg"] - 1)
    return (f"**Placement over the task workspace:** by the median predicted p90 of its "
            f"closed form the best single 4th sensor is **{best}** "
            f"({cf_sorted[0]['cf_median_p90_deg']:.4f} deg), then "
            f"{cf_sorted[1]['sensor']} ({cf_sorted[1]['cf_median_p90_deg']:.4f} deg); the "
            f"six placements lie within {spread_pct:.0f} % of each other, and no one is "
            "best over the whole task: the best sensor changes from pose to pose (the "
            "'best at' column). The choice matters less than the paper's single point "
            "suggests; what matters more is to stay off the closed form's ill-posed curve, "
            "or to use the MLE, which removes it. "
            + ("Robustness over the task: the closed form's p90 exceeds 0.2 deg at "
               + ", ".join(f"{100 * r['cf_above_0p2deg_fraction']:.1f} % of the poses for "
                           f"{r['sensor']}" for r in rows) + "."))


# ------------------------------------------------------------------ 8. fusion
FUSION_HEADING = "8. Optimal fusion and its bound; five sensors and more"
FUSION_INTRO = ("The closed forms drop one of the equations they could use. The maximum-"
                "likelihood estimate (Gauss-Newton on SO(3) with analytic joint derivatives) "
                "uses every reading with its weight and reports a covariance; the Cramer-Rao "
                "bound is the smallest covariance an unbiased estimator can reach with those "
                "sensors, to first order.")
FUSION_HEADER = ["estimator", "sensors", "geodesic p90 (deg)", "RMS (deg)", "bound RMS (deg)",
                 "RMS / bound"]
FUSION_CAPTION = ("Estimators with four, five and nine sensors at the central position, "
                  "against the Cramer-Rao bound of their sensor set (ratio with a "
                  "bootstrap interval; 1 = efficient).")
FUSION_CDF_CAPTION = (
    "Geodesic error CDFs (95 % bands) of the case-2 closed form and the MLE with "
    "4, 5 and 9 sensors: the MLE with the same four sensors as case 2 is slightly "
    "better; each added sensor helps, with diminishing returns.")


def three_sensor_bound(bound_rms_deg: float, rms_deg: float) -> str:
    """Why the 3-sensor bound is not tabled: its RMS against the 3-sensor estimate's.

    Examples
    --------
    >>> three_sensor_bound(4.2e3, 1.7)[:70]
    'The 3-sensor bound is not tabled: it is 4.2e+03 deg RMS here, and it m'
    """
    return (f"The 3-sensor bound is not tabled: it is {bound_rms_deg:.3g}"
            " deg RMS here, and it means nothing. A Cramer-Rao bound linearises the "
            "measurement at the true pose; at the singularity the actuated angles are "
            "stationary in phi, the linearisation has (almost) no information and the "
            "bound explodes, while the real 3-sensor estimate (given the real root nearest "
            f"the truth) errs by {rms_deg:.3g}"
            " deg RMS, most of it from the far-off failures of section 3, where no real root "
            "is near the truth at all: second-order terms still inform it, and its likelihood "
            "is multi-modal (two assembly modes merge), so no unbiased linear bound applies.")


def agile_eye(n: int, closed_form_ok: float, mle_ok: str, rms_over_bound: str) -> str:
    """The Agile Eye paragraph: ``n`` poses, the closed form's success fraction, the MLE's
    (formatted) and its RMS / bound (formatted).

    Examples
    --------
    >>> text = agile_eye(480, 0.02, "100.0 % [99.2, 100.0]", "1.01 [0.95, 1.07]")
    >>> "(theta2A) is ill-posed at 98 % of them" in text
    True
    """
    return (f"Agile Eye (alpha2 = 90 deg), {n} poses about its central position: the "
            f"case-1 closed form (theta2A) is ill-posed at {100 * (1 - closed_form_ok):.0f} % "
            f"of them; the MLE with the same four sensors succeeds at {mle_ok} with RMS "
            f"error / bound = {rms_over_bound}.")


# ------------------------------------------------------------------ 9. as-built
AS_BUILT_HEADING = "9. An as-built device: self-calibration from the redundant sensors"
AS_BUILT_HEADER = ["model", "sensors", "median (deg)", "RMS (deg)", "95 % (deg)", "flagged",
                   "no fit"]
AS_BUILT_CAPTION = ("Orientation error of the MLE with the nominal, calibrated and true "
                    "models of the first simulated as-built device.")
AS_BUILT_DEVICES_HEADER = ["device", "RMS calibrated / true, worse of 4, 5 sensors (95 % "
                           "paired bootstrap)",
                           "RMS nominal / calibrated (smaller of 4, 5 sensors)"]


def as_built_devices_caption(k: int, ratios, gains) -> str:
    """Caption of the per-device table: ``k`` devices, their ratios and gains.

    Examples
    --------
    >>> as_built_devices_caption(3, [1.01, 1.05, 1.02], [9.0, 12.0, 7.0])[:30]
    'Every simulated device (3, eac'
    """
    import numpy as np

    r, g = np.asarray(ratios), np.asarray(gains)
    return (f"Every simulated device ({k}, each its own perturbation, calibration log and "
            f"test poses): calibrated / true from {r.min():.3f} to {r.max():.3f}, nominal / "
            f"calibrated from {g.min():.1f} to {g.max():.1f}. Each ratio's interval is over "
            "that device's test poses; the claim is decided on the worst device's point "
            "value. "
            + (f"{k} devices show the spread between devices but do not bound it"
               if k > 1 else "One device says nothing of the spread between devices")
            + " (a larger campaign: `spmkin.calibration.campaign`).")


def as_built_intro(o: ReproduceOptions, scale: float) -> str:
    """The as-built device: its perturbation ``scale`` (rad), noise, logs and test poses.

    Examples
    --------
    >>> as_built_intro(ReproduceOptions(), 0.2 * math.pi / 180)[:86]
    'A simulated haptic device whose every link angle, axis direction and encoder offset is'
    """
    return (f"A simulated haptic device whose every link angle, axis direction and encoder "
            f"offset is off its drawing by about {math.degrees(scale):.1g} deg (1-sigma, "
            f"seed {o.seed}), read with sigma = {math.degrees(o.sigma):.3g} deg noise. The "
            f"maximum-likelihood estimate is run with the nominal model, with the model "
            f"calibrated from the device's own log ({o.as_built_calibration} planned poses; "
            f"theta1A-C + theta2A, and + theta3A) and with the true model, on "
            f"{o.as_built_test} random test poses. Errors are those of each model's best "
            "fit; 'flagged' counts the fits the estimator did not call ok (a nominal model "
            "that is not the device fails the chi-square test: spmkin says so).")


def as_built_caption(rms: dict[tuple[str, str], float]) -> str:
    """Caption of the as-built CDFs from the RMS error (deg) by (model, sensors).

    Examples
    --------
    >>> rms = {("nominal", "5"): 0.5, ("calibrated", "5"): 0.05, ("true", "5"): 0.05,
    ...        ("calibrated", "4"): 0.066, ("true", "4"): 0.06}
    >>> "within 1.00x (5 sensors) and 1.10x (4 sensors)" in as_built_caption(rms)
    True
    """
    return (f"Error CDFs on the as-built device: the nominal model errs by about "
            f"{rms[('nominal', '5')]:.2g} deg RMS (5 sensors), the calibrated models are "
            f"within {rms[('calibrated', '5')] / rms[('true', '5')]:.2f}x (5 sensors) and "
            f"{rms[('calibrated', '4')] / rms[('true', '4')]:.2f}x (4 sensors) of the "
            "true model's RMS error.")


# ------------------------------------------------------------------ 10. spmkin's checks
CHECKS_HEADING = "10. spmkin's own checks"
OWN_RESULTS_HEADER = ["spmkin's result", "this run (95 % interval)", "decided by", "verdict"]
OWN_RESULTS_CAPTION = "spmkin's own results (not claims of the paper), each with its check."


# ------------------------------------------------------------------ 11. how verdicts move
SENSITIVITY_HEADING = "11. Sample sizes, multiplicity and sensitivity of the verdicts"
POWER_HEADER = ["claim (decided on the accuracy sample)", "smallest effect of interest",
                "n for 90 % power", "n used", "power at n used"]


def power_intro(n_pilot: int, n_max: int) -> str:
    """How the accuracy sample's size was chosen.

    Examples
    --------
    >>> "pilot sample of 1000" in power_intro(1000, 50000)
    True
    """
    return ("**Sample sizes.** Each accuracy claim is decided by whether its 95 % interval "
            "clears its threshold; the sample must be large enough that a true value a small "
            "but relevant distance from the threshold (the 'smallest effect of interest', set "
            "before the run) is decided with 90 % power. For the fractions the power is exact "
            "(binomial, Clopper-Pearson); for quantiles, differences and ratios it uses the "
            f"standard error measured on a pilot sample of {n_pilot} (another seed; it "
            "estimates the spread only, never the effect). The run takes the largest n any "
            f"claim needs (at most {n_max}) and decides every accuracy claim on one fresh "
            "sample of that size; the closed forms cost microseconds per sample, so this is "
            "cheap. Timing, trajectory and spmkin's own checks are not decided by this "
            "sample.")


def power_caption(n: int) -> str:
    """Caption of the power table.

    Examples
    --------
    >>> power_caption(9500)[:40]
    'Sample size and power of each accuracy c'
    """
    return (f"Sample size and power of each accuracy claim (n used = {n}). A power below "
            "90 % means the run could not afford the n that claim needs: an 'inconclusive' "
            "verdict there is a want of samples, not evidence either way. The placement "
            "claim's power is for all three legs at once (the product of the legs').")


def multiplicity(m: int, level: float, changed: list[tuple[str, str, str]]) -> str:
    """The word on multiplicity: ``m`` verdicts, the Bonferroni ``level``, what changes.

    Examples
    --------
    >>> "Bonferroni" in multiplicity(12, 1 - 0.05 / 12, [])
    True
    """
    change = ("none of the accuracy verdicts changes." if not changed else
              "these change: " + "; ".join(f"'{s}' from {a} to {b}" for s, a, b in changed)
              + ".")
    return (f"**Multiplicity.** The verdict table holds {m} verdicts, each at 95 %. If every "
            "interval were independent and every threshold sat exactly at the truth, about "
            f"{0.05 * m:.1f} of them would come out on the wrong side by chance; most verdicts "
            "here are far from their thresholds, so the risk is concentrated on the close "
            f"ones. Decided again at the Bonferroni level {100 * level:.2f} % (family-wise "
            f"95 % over the {m}), " + change)


SENSITIVITY_HEADER = ["variant", "phi window (deg)", "case 2: phi < 0.1 deg",
                      "3 sensors > 10 deg off"]


def sensitivity_intro(n: int) -> str:
    """The sensitivity table's set-up.

    Examples
    --------
    >>> sensitivity_intro(5000)[:30]
    '**Sensitivity.** Two choices b'
    """
    return ("**Sensitivity.** Two choices behind the verdicts are spmkin's, not the paper's: "
            "the window of phi the accuracy study draws from ([40, 60] deg: the paper says "
            "only 'near the central singularity') and the link angles of the reconstructed "
            "design (the paper does not publish them). The accuracy claims are decided again "
            f"with other windows and other link angles ({n} samples each, another seed). A "
            "design with other link angles has its central singularity at another phi; its "
            "window is centred there (the paper's facts are then kept except phi = 50 deg).")


def sensitivity_caption() -> str:
    """Caption of the sensitivity table.

    Examples
    --------
    >>> "verdict of each accuracy claim" in sensitivity_caption()
    True
    """
    return ("The verdict of each accuracy claim under other phi windows and link angles. The "
            "3-sensor statistics depend directly on the window: the far-off failures all lie "
            "within a few degrees of the singular phi, so their share falls as the window "
            "widens.")


def sensitivity_conclusion(record: list[dict], short: dict[str, str]) -> str:
    """Which verdicts hold over every variant and which move (``short``: claim id -> its
    short name).

    Examples
    --------
    >>> rec = [{"run": True, "tiers": {"a": "reproduced"}}, {"run": True,
    ...         "tiers": {"a": "inconclusive"}}]
    >>> "move" in sensitivity_conclusion(rec, {"a": "claim a"})
    True
    """
    runs = [r for r in record if r.get("run")]
    if not runs:
        return "No variant could be run."
    ids = list(runs[0]["tiers"])
    stable = [c for c in ids if len({r["tiers"][c] for r in runs}) == 1]
    moving = [c for c in ids if c not in stable]
    text = (f"Over the {len(runs)} variants run, "
            + (f"{len(stable)} of the {len(ids)} verdicts hold ("
               + "; ".join(f"{short.get(c, c)}: {runs[0]['tiers'][c]}" for c in stable) + ")"
               if stable else "no verdict holds throughout"))
    if moving:
        text += ("; these move with the window or the link angles: "
                 + "; ".join(short.get(c, c) for c in moving)
                 + ". Their verdict in Table 1 is a property of spmkin's choices as much as "
                   "of the method.")
    else:
        text += ": none depends on the window or the link angles tried."
    return text
