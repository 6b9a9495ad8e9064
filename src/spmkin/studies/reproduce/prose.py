"""The words of the report: every heading, paragraph, caption and table cell that
``spmkin reproduce`` writes, as constants and small functions of the numbers a section
measured. Nothing here runs a study or decides a claim (:mod:`.sections`, :mod:`.claims`).
"""

from __future__ import annotations

import math

from ...design import Design
from ..accuracy import AccuracyResult
from ..stats import CONSISTENT_IN_SIMULATION, INCONCLUSIVE, NOT_REPRODUCED, REPRODUCED, Interval
from .measures import error_intervals, in_deg
from .options import ReproduceOptions

#: The verdict column's words for each tier.
VERDICT_TEXT = {REPRODUCED: "reproduced", INCONCLUSIVE: "**inconclusive at this n**",
                NOT_REPRODUCED: "**not reproduced**",
                CONSISTENT_IN_SIMULATION: "consistent in simulation"}


def fmt(iv: Interval, spec: str = ".4f", unit: str = "") -> str:
    """An interval as "value [low, high]".

    Examples
    --------
    >>> fmt(Interval(0.12345, 0.1, 0.15))
    '0.1235 [0.1000, 0.1500]'
    """
    return iv.format(spec, unit)


def pct(iv: Interval) -> str:
    """A fraction's interval in percent.

    Examples
    --------
    >>> pct(Interval(0.903, 0.8834, 0.9211))
    '90.3 % [88.3, 92.1]'
    """
    return f"{100 * iv.value:.1f} % [{100 * iv.low:.1f}, {100 * iv.high:.1f}]"


def accuracy_table(acc: AccuracyResult, keys) -> tuple[list[str], list[list]]:
    """Header and rows of the accuracy table of the estimators ``keys`` (deg, intervals).

    Examples
    --------
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> acc = run_accuracy(Design.preset("haptic"), n=30)
    >>> header, rows = accuracy_table(acc, ["fk3", "theta3A"])
    >>> len(header), [r[0] for r in rows]
    (6, ['3 sensors (FKM, nearest mode)', 'case 2: theta3A'])
    """
    header = ["estimator", "phi p50 (deg)", "phi p90 (deg)", "phi < 0.1 deg",
              "geodesic p50 (deg)", "geodesic p90 (deg)"]
    rows = []
    for k in keys:
        iv = error_intervals(acc.errors[k])
        fails = int((~acc.errors[k].ok).sum())
        rows.append([acc.errors[k].estimator.label + (f" ({fails} failed)" if fails else ""),
                     fmt(in_deg(iv["phi_p50"])), fmt(in_deg(iv["phi_p90"])),
                     pct(iv["phi_below"]), fmt(in_deg(iv["geo_p50"])),
                     fmt(in_deg(iv["geo_p90"]))])
    return header, rows


# ------------------------------------------------------------------ front and back matter
def introduction(design: Design, o: ReproduceOptions) -> str:
    """The report's opening paragraph: the design, that it is simulated, the sizes.

    Examples
    --------
    >>> text = introduction(Design.preset("haptic"), ReproduceOptions(n=500, seeds=3))
    >>> "n = 500 samples" in text, "(and 2 more seeds, 0..2)" in text
    (True, True)
    """
    return (
        f"Design {design.describe()}. The paper does not publish its link angles; this design "
        "is the reconstruction of `docs/CONVENTIONS.md`, which keeps every fact the paper "
        "states (actuated axes along x, y, z; a central parallel singularity at phi = 50 "
        "deg; a 26 deg task cone). **Everything below is a simulation of that design**; "
        "the paper's section 5 (Fig. 6) is an experiment on the real device. "
        f"Seed {o.seed}"
        + (f" (and {o.seeds - 1} more seeds, {o.seed}..{o.seed + o.seeds - 1})"
           if o.seeds > 1 else "")
        + f", n = {o.n} samples (the pilot; the accuracy claims are decided on a larger "
        "sample, its size from a power calculation: sections 3 and 11), sensor noise normal "
        "with sigma = "
        f"{math.degrees(o.sigma):.4g} deg. Angles in degrees. Every fraction and quantile "
        "carries its 95 % interval in brackets (exact binomial for fractions, order "
        "statistics for quantiles, paired bootstrap for differences and ratios).")


VERDICT_HEADING = "Verdict: the paper's claims"
VERDICT_INTRO = ("Each claim is restated as the paper makes it, its own words quoted beside. "
                 "A claim is **reproduced** when its whole 95 % interval lies on the claim's "
                 "side of its threshold, **not reproduced** when the whole interval lies on the "
                 "other side, and **inconclusive at this n** when the interval straddles the "
                 "threshold. A claim the paper rests on its experiment with the real device "
                 "(section 5, Fig. 6b) can at best be **consistent in simulation**: a "
                 "simulation of the reconstructed design agrees with it, which is not a "
                 "reproduction of the experiment. The accuracy claims are decided on a sample "
                 "whose size comes from a power calculation, and section 11 says how each "
                 "verdict moves with the phi window and the link angles, and what multiplicity "
                 "does to them. spmkin's own results are in their own section below.")
VERDICT_HEADER = ["claim of the paper (restated)", "the paper's words",
                  "this run (95 % interval)", "decided by", "verdict"]
VERDICT_CAPTION = "The paper's claims, as measured in this run."


def verdict_rows(claims: list[dict], strip: str = "", quotes: bool = True) -> list[list[str]]:
    """Rows (claim, the paper's words, measured, rule, verdict words) of a verdict table;
    ``strip`` is removed from each claim's text; without ``quotes`` no quote column.

    Examples
    --------
    >>> from spmkin.studies.reproduce.claims import claim
    >>> verdict_rows([claim("tracker_no_jump").result("max 0.2 deg", 0.2)], "(spmkin) ",
    ...              quotes=False)
    [['the tracker follows the singular trajectory with no mode jump', 'max 0.2 deg', \
'max error vs 1 deg', 'reproduced']]
    """
    rows = []
    for c in claims:
        text = c["claim"].replace(strip, "") if strip else c["claim"]
        quote = [f"\u201c{c['quote']}\u201d" if c.get("quote") else ""] if quotes else []
        rows.append([text] + quote + [c["measured"], c["rule"], VERDICT_TEXT[c["verdict"]]])
    return rows


DATA_HEADING = "Data and reproducibility"


def data_and_reproducibility(design: Design, o: ReproduceOptions, seconds: float) -> str:
    """The closing paragraph: the files of the run and the command that repeats it.

    Examples
    --------
    >>> text = data_and_reproducibility(Design.preset("haptic"), ReproduceOptions(n=300), 12.3)
    >>> text.split("`")[-2]
    'spmkin reproduce --design haptic --seed 0 -n 300'
    """
    return (f"Raw numbers in `data/` (per-sample errors `accuracy_errors.csv` of the "
            "deciding sample and `accuracy_pilot_errors.csv` of the pilot, "
            "`trajectory.csv`, `maps.csv`, `workspace.csv`, `placement.csv`, `timing.json`, "
            "`summary.json` with every verdict, sample size, power and sensitivity row), every "
            "figure as PNG and SVG in `figures/` (the SVGs are byte for byte reproducible). "
            "The run took "
            f"{seconds:.1f} s. `spmkin reproduce --design "
            f"{design.name} --seed {o.seed} -n {o.n}"
            + (f" --seeds {o.seeds}" if o.seeds > 1 else "")
            + (f" --sigma-deg {math.degrees(o.sigma):.4g}"
               if abs(math.degrees(o.sigma) - 0.04) > 1e-12 else "")
            + "` repeats it exactly (timings aside).")


INTERRUPTED_HEADING = "Interrupted"
INTERRUPTED = ("**The run was interrupted: this report is incomplete.** The sections above "
               "finished; the sections after them, and their claims, are missing, and the "
               "verdict table lists only the claims decided before the interrupt. The "
               "previous complete report, if any, is untouched in the output folder.")

BEYOND_HEADING = "spmkin's own results (beyond the paper)"
BEYOND = ("The sections below are not claims of the paper: they extend its "
          "studies (every passive joint, the whole workspace, optimal fusion). "
          "Their checks are tabled in section 10, apart from the paper's claims.")


# ------------------------------------------------------------------ 1. the mechanism
MECHANISM_HEADING = "1. The mechanism and its central singularity (paper Figs. 1 and 3)"
MECHANISM_INTRO = ("Base axes (grey), each leg's proximal link (thick arc) and distal link "
                   "(thin arc) on the unit sphere, and the platform triangle through the three "
                   "platform axes; legs in the leg palette (purple A, brown B, magenta C), "
                   "joints marked by kind.")
MECHANISM_CENTRAL_CAPTION = (
    "The central singular configuration (phi = 50 deg). Each leg has one actuated "
    "joint (circle, the three sensors of the paper's FKM) and two passive joints: "
    "the first (square, theta2K) and the second (triangle, theta3K). The ring "
    "marks the paper's case-2 4th sensor, theta3A; case 1 is the square of leg A. "
    "Thick arcs: proximal links; thin arcs: distal links. In this configuration leg A's "
    "second passive joint lies, on the picture, next to leg B's actuated joint; the ring and "
    "its label mark the one on the platform triangle.")
MECHANISM_THREE_PHI_CAPTION = (
    "The paper's Fig. 3b: phi = 40 (green), 50 (black) and 60 deg (blue). Thick arcs are "
    "the proximal links (base axis u_K to the first passive joint w_K), thin arcs the distal "
    "links (w_K to the platform axis v_K). The three proximal links of each leg lie on top "
    "of one another, so only the last drawn (blue) shows: they barely move, the actuated "
    "angles changing by the fraction of a degree of the next figure, while the platform and "
    "the distal links turn.")


def singular_joints_caption(actuated_deg: float, passive_deg: float) -> str:
    """Caption of the singular-joints figure: the largest change (deg) of the actuated and of
    the passive joints while phi sweeps 50 +- 10 deg.

    Examples
    --------
    >>> text = singular_joints_caption(0.061, 12.34)
    >>> "at most 0.06 deg (left" in text, "up to 12.3 deg (right)" in text
    (True, True)
    """
    return (f"The key fact of the singularity: while phi sweeps 50 +- 10 deg at the central "
            f"position, the actuated angles change by at most {actuated_deg:.2f} deg (left; "
            "they are stationary at 50 deg, so the three sensors cannot see the motion), while "
            f"the passive joints change by up to {passive_deg:.1f} deg (right): a 4th "
            "sensor on any of them sees it. At the central position the three legs "
            "coincide by symmetry.")


# ------------------------------------------------------------------ 2. the maps
MAPS_HEADING = "2. Singularity maps (paper Fig. 2)"


def maps_caption(near_parallel_cone: float) -> str:
    """Caption of the maps figure, with the near-singular fraction of the task cone.

    Examples
    --------
    >>> "31 % of the cone is within eta_A < 0.05" in maps_caption(0.314)
    True
    """
    return ("The paper's Fig. 2 at phi = 50 deg: (a) the serial-singularity measure "
            "(smallest |(u_K x w_K) . v_K| over the legs; zero where a leg is stretched "
            "or folded), which vanishes only at the border of the reachable region; (b) "
            "the parallel dexterity eta_A, whose near-singular band (red) runs through the "
            f"middle of the 26 deg task cone and through the central position (star): "
            f"{100 * near_parallel_cone:.0f} % of the cone is within eta_A < 0.05"
            + (" (a share of the cone's solid angle: each grid cell weighted by sin(theta)). "
               "The serial measure of (a) is normalised by sin(alpha1) sin(alpha2), its "
               "largest possible value, so it runs from 0 (a leg stretched or folded) to 1; "
               "its near-serial contour is magenta."))


def condition_maps_caption(min_condition: float, case2: tuple, case1: tuple) -> str:
    """Caption of the closed forms' condition maps; ``case2``, ``case1`` are (name, sensor,
    minimum condition, ill-posed fraction of the reachable grid, of the task cone).

    Examples
    --------
    >>> text = condition_maps_caption(0.01, ("Case 2", "theta3A", 0.0, 0.05, 0.02),
    ...                               ("case 1", "theta2A", 0.21, 0.0, 0.0))
    >>> text.split("; ")[-1]
    'case 1 (theta2A) has none at this phi (minimum condition 0.210).'
    """
    def describe(name, sensor, c_min, ill, ill_cone):
        if ill > 0:
            return (f"{name} ({sensor}) has a zero-condition curve that crosses the "
                    f"workspace (cyan: ill-posed on {100 * ill:.1f} % of the reachable grid, "
                    f"{100 * ill_cone:.1f} % of the task cone; minimum condition "
                    f"{c_min:.3f})")
        return f"{name} ({sensor}) has none at this phi (minimum condition {c_min:.3f})"

    return ("Condition of the two closed forms at phi = 50 deg: condition = |det M| / (|row "
            "1| |row 2|) of the 2x2 system M, the sine of the angle between its two "
            "equations, so 1 = well posed (orthogonal rows) and 0 = singular (parallel rows), "
            f"the reverse of a condition number's usual sense; below {min_condition} "
            "(spmkin.redundant.MIN_CONDITION) a pose counts as ill-posed here and the "
            "estimator does not start from that closed form. "
            + describe(*case2) + "; " + describe(*case1) + ".")


def closed_forms_why(only_case2_breaks: bool) -> str:
    """Why the two closed forms break down in different places; ``only_case2_breaks`` when
    case 2's curve crosses the workspace and case 1 has none.

    Examples
    --------
    >>> len(closed_forms_why(True)) > len(closed_forms_why(False))
    True
    """
    return ("Why the two closed forms break down in different places: case 1 knows "
            "theta2A and solves the two spherical four-bar equations (1), (2) for the "
            "unknown (cos, sin) of theta3A; case 2 knows theta3A and solves them, as eq. "
            "(12), for theta2A. Each is a 2x2 linear system that loses rank where its two "
            "equations become parallel, which happens along a curve of poses, and a "
            "different curve for each unknown. "
            + ("On this design the curve of case 2 runs through the reachable workspace and "
               "case 1 has none at phi = 50 deg: case 1's solver never breaks down here, "
               "case 2's does, away from the central position. " if only_case2_breaks
               else "")
            + "The MLE (section 8) solves neither 2x2 system and has no such curve; section 7 "
              "maps the consequence for the error over the whole workspace.")


# ------------------------------------------------------------------ 3. accuracy
ACCURACY_HEADING = "3. Accuracy near the singularity (paper section 4.3, Fig. 5)"
ACCURACY_TABLE_CAPTION = (
    "Accuracy of the paper's three estimators (deg; a failure would count as an "
    "infinite error). Case 2's p90 and its fraction below 0.1 deg sit on the paper's "
    "threshold: their intervals decide the verdict (Table 1).")


def accuracy_intro(n: int, n_pilot: int = 0, separate: bool = False,
                   metric: str = "ZXZ phi") -> str:
    """The accuracy study's set-up, its two samples and its two error measures.

    Examples
    --------
    >>> accuracy_intro(300)[:40]
    '300 orientations at the central position'
    >>> "pilot sample of 1000" in accuracy_intro(9500, 1000, True)
    True
    """
    samples = ("" if not separate else
               f" (the deciding sample; a pilot sample of {n_pilot}, another seed, set this "
               "size by the power calculation of section 11 and serves the MLE of section 8)")
    twist = ("" if metric == "ZXZ phi" else
             " On this design the central position lies at the ZXZ angles' own singularity "
             "(theta = 0), where phi is not defined apart from psi: the self-rotation error "
             "is measured as the twist about the design's symmetry axis instead.")
    return (f"{n} orientations at the central position with phi uniform in [40, 60] deg"
            f"{samples}; every sensor gets independent normal noise. The 3-sensor FKM keeps "
            "the real root (assembly mode) nearest the true pose, its best case; the "
            "4-sensor closed forms need no choice. Two error measures: the paper's "
            "self-rotation error |phi_est - phi| and the geodesic angle between the estimated "
            "and the true orientation. The geodesic angle is the size of the whole "
            "orientation error; the phi error is one ZXZ Euler component of it, and it is not "
            "a symmetric measure: ZXZ angles refer to the base z axis, which is leg C's "
            "actuated axis, so the 3-fold symmetry that maps leg A onto B and C (and the "
            "error of a sensor on A onto that of the same sensor on B, C) does not map phi "
            "onto itself. Equal geodesic errors can show as different phi errors for "
            "different legs." + twist)


def three_sensor_failures(f: dict, n: int) -> str:
    """The 3-sensor estimates that are far off, from
    :func:`.decisions.three_sensor_failures`.

    Examples
    --------
    >>> f = {"n": 79, "fraction": Interval(0.079, 0.063, 0.097), "median_error_deg": 145.0,
    ...      "phi_min_deg": 47.8, "phi_max_deg": 52.2}
    >>> "79 of 1000" in three_sensor_failures(f, 1000)
    True
    """
    if f["n"] == 0:
        return ("No 3-sensor estimate errs by more than 10 deg in this sample: its errors are "
                "those of the noise near the singularity.")
    return (f"**The 3-sensor failures.** {f['n']} of {n} 3-sensor estimates "
            f"({pct(f['fraction'])}) err by more than 10 deg, by {f['median_error_deg']:.0f} "
            "deg (median): these are not noise but a different orientation. All of them have "
            f"a true phi between {f['phi_min_deg']:.1f} and {f['phi_max_deg']:.1f} deg, next "
            "to the singular phi = 50 deg, where two assembly modes merge; there the noise can "
            "turn the pair of real roots nearest the truth into a complex pair, and the "
            "nearest real root left is far away. The 3-sensor FKM is given the root nearest "
            "the truth, which no real device could pick, and still has none near it.")


def cdf_crossing(acc: AccuracyResult) -> dict:
    """Where case 2's geodesic CDF separates from case 1's and how often case 2 wins a
    paired sample: ``{"below_deg": the error below which the two CDFs are within two
    standard errors of each other somewhere (None if they are apart everywhere),
    "case2_wins": fraction of samples where case 2's error is the smaller}``.

    Examples
    --------
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> c = cdf_crossing(run_accuracy(Design.preset("haptic"), n=200))
    >>> 0 < c["case2_wins"] < 1
    True
    """
    import numpy as np

    e1 = np.nan_to_num(acc.errors["theta2A"].geodesic_error, nan=np.inf)
    e2 = np.nan_to_num(acc.errors["theta3A"].geodesic_error, nan=np.inf)
    n = e1.size
    x = np.quantile(np.concatenate([e1, e2])[np.isfinite(np.concatenate([e1, e2]))],
                    np.linspace(0.01, 0.99, 99))
    F1 = np.array([np.mean(e1 <= v) for v in x])
    F2 = np.array([np.mean(e2 <= v) for v in x])
    F = (F1 + F2) / 2
    apart = (F2 - F1) > 2 * np.sqrt(2 * F * (1 - F) / n)
    close = np.flatnonzero(~apart)
    below = None if close.size == 0 else float(np.degrees(x[close[-1]]))
    wins = float(np.mean(e2 < e1))
    return {"below_deg": below, "case2_wins": wins}


def left_out(acc: AccuracyResult, keys, low_deg: float = 1e-3) -> str:
    """What the CDF panels' x range (from ``low_deg``) leaves out, in words (empty if
    nothing).

    Examples
    --------
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> left_out(run_accuracy(Design.preset("haptic"), n=20, sigma=0.0), ["theta3A"])[:30]
    ' The x axis starts at 0.001 de'
    """
    import numpy as np

    parts = []
    for k in keys:
        e = np.degrees(acc.errors[k].phi_error)
        frac = float(np.mean(np.nan_to_num(e, nan=np.inf) < low_deg))
        if frac > 0:
            parts.append(f"{100 * frac:.1f} % of {acc.errors[k].estimator.label}")
    if not parts:
        return ""
    return (f" The x axis starts at {low_deg:g} deg; smaller phi errors (" + ", ".join(parts)
            + ") lie left of it, counted in the curve's starting height.")


#: How case 2's CDF compares to case 1's, by the tier of "case 2 is more accurate".
SAY_BETTER = {REPRODUCED: "lies left of (is better than) case 1's",
              INCONCLUSIVE: "cannot be told from case 1's at this n",
              NOT_REPRODUCED: "lies right of (is worse than) case 1's"}


def cdf_cases_caption(phi_tier: str, geodesic_tier: str, case2_p90: str,
                      cross: dict | None = None, left: str = "") -> str:
    """Caption of Fig. 5a: the tiers of "case 2 is more accurate" in each metric, case 2's
    p90 (formatted, deg), where the geodesic CDFs cross (:func:`cdf_crossing`) and what the
    x range leaves out (:func:`left_out`).

    Examples
    --------
    >>> text = cdf_cases_caption("reproduced", "inconclusive", "0.1 [0.09, 0.11]",
    ...                          {"below_deg": 0.05, "case2_wins": 0.52})
    >>> "by its p90, case 2's CDF lies left of (is better than) case 1's in phi" in text
    True
    >>> "up to about 0.05 deg" in text
    True
    """
    cross = cross or {}
    crossing = ""
    if cross.get("below_deg") is not None:
        crossing = (" The geodesic curves are not apart everywhere: up to about "
                    f"{cross['below_deg']:.2g} deg they lie within two standard errors of "
                    "each other, and case 2 "
                    "leads only above it: 'more accurate' holds for the upper percentiles, "
                    "not for the whole distribution.")
    if "case2_wins" in cross:
        crossing += (f" Case 2's error is the smaller in {100 * cross['case2_wins']:.0f} % "
                     "of the paired samples.")
    return ("The paper's Fig. 5a with 95 % bands (pointwise exact binomial); by its p90, "
            f"case 2's CDF {SAY_BETTER[phi_tier]} in phi (left) and "
            f"{SAY_BETTER[geodesic_tier]} in the geodesic metric (right)." + crossing
            + " The dotted lines mark 0.1 deg and 90 %: case 2 crosses 90 % at "
            f"{case2_p90} deg, which is why the claim '90 % below 0.1 deg' is decided by its "
            "interval." + left)


def cdf_with_without_caption(ratio: str, left: str = "") -> str:
    """Caption of Fig. 5b with the p90 ratio without / with the 4th sensor (formatted).

    Examples
    --------
    >>> "the p90 error is 12.3 [10.1, 15.0] times larger" in cdf_with_without_caption(
    ...     "12.3 [10.1, 15.0]")
    True
    """
    return ("The paper's Fig. 5b with 95 % bands: without the 4th sensor the p90 error is "
            f"{ratio} times larger near the singularity, even though the 3-sensor FKM is "
            "given the real root nearest the truth; its curve flattens below 1 where the "
            "far-off failures (the paragraph above) begin." + left)


def seed_spread_caption(o: ReproduceOptions, case2_above_90: int) -> str:
    """Caption of the seed-spread table; ``case2_above_90`` seeds had case 2 above 90 %.

    Examples
    --------
    >>> seed_spread_caption(ReproduceOptions(n=300, seeds=4), 3).endswith(" in 3 of 4 seeds.")
    True
    """
    return (f"The accuracy study repeated over {o.seeds} seeds ({o.seed}..{o.seed + o.seeds - 1}"
            f", n = {o.n} each): the spread of each statistic from seed to seed. Case 2 is "
            f"above 90 % below 0.1 deg in {case2_above_90} of {o.seeds} seeds.")


def seed_pooled(seeds: int, n: int, fraction: str, p90: str, tier: str) -> str:
    """Case 2's claim on the samples of every seed pooled (formatted numbers).

    Examples
    --------
    >>> seed_pooled(2, 600, "90.5 % [87.9, 92.7]", "0.099 [0.09, 0.11]",
    ...             "inconclusive").endswith("is inconclusive at this pooled n.")
    True
    """
    return (f"Pooled over the {seeds} seeds ({n} samples), case 2 has "
            f"{fraction} of its phi errors below 0.1 deg (p90 {p90} deg): the "
            f"claim '90 % below 0.1 deg' is {tier} at this pooled n.")


# ------------------------------------------------------------------ 4. trajectory
TRAJECTORY_HEADING = "4. Through the singularity (paper section 5, Fig. 6b)"
TRAJECTORY_HEADER = ["estimator", "median error (deg)", "max error (deg)",
                     "mode jumps (> 5 deg)", "lost samples"]
TRAJECTORY_CAPTION = "Geodesic error along the simulated sweep."


def trajectory_intro(departure: int | None, departure_phi: float | None) -> str:
    """The simulated sweep and where the 3-sensor estimate leaves the true motion.

    Examples
    --------
    >>> "at sample 37, phi = 49.6 deg" in trajectory_intro(37, 49.61)
    True
    >>> "never leaves" in trajectory_intro(None, None)
    True
    """
    return ("The paper's Fig. 6b is an experiment: the real device moved about its central "
            "singular position. Here it is **simulated**: the platform sweeps phi 40 -> 60 "
            "-> 40 deg at the central position; each estimator follows it from noisy "
            "sensors, the 3-sensor FKM keeping the mode nearest its previous estimate. "
            + ("In this run the 3-sensor estimate first leaves the true motion (its error "
               "exceeds ten times the largest case-2 error, and 0.5 deg) at sample "
               f"{departure}, phi = {departure_phi:.1f} deg, measured from the data, as the "
               "true mode merges with another near the singular phi = 50 deg. "
               if departure is not None
               else "In this run the 3-sensor estimate never leaves the true motion. ")
            + "The 4-sensor estimates follow it throughout.")


def trajectory_caption(departure_phi: float | None) -> str:
    """Caption of the trajectory figure.

    Examples
    --------
    >>> "(black) at phi = 49.6 deg and" in trajectory_caption(49.61)
    True
    """
    return ("Simulated sweep through the singularity (the paper's Fig. 6b is measured on the "
            "real device; this simulation can only be consistent with it): "
            "the 3-sensor estimate (red) leaves the true phi (black)"
            + (f" at phi = {departure_phi:.1f} deg" if departure_phi is not None else "")
            + " and stays on a wrong branch; the 4-sensor closed forms and the tracker "
              "follow the motion within the noise (bottom: geodesic error, log scale; the "
              "two closed forms overlap there, told apart by line style and marker). The "
              "x axis is the sample, with the true phi at each tick below it.")


def phi_flatness(flat: dict) -> str:
    """The paper's observation that the 3-sensor phi barely varies, as measured.

    Examples
    --------
    >>> flat = {"from_sample": 100, "fk3_low_deg": 74.8, "fk3_high_deg": 77.5,
    ...         "true_low_deg": 40.0, "true_high_deg": 60.0, "span_ratio": 0.135}
    >>> "74.8 to 77.5 deg" in phi_flatness(flat)
    True
    """
    return ("The paper's observation is that with three sensors 'the variation of the "
            "self-rotation is almost zero'. Measured from this sweep (sample "
            f"{flat['from_sample']} on): the 3-sensor phi stays within "
            f"{flat['fk3_low_deg']:.1f} to {flat['fk3_high_deg']:.1f} deg (5th to 95th "
            f"percentile) while the true phi moves from {flat['true_low_deg']:.1f} to "
            f"{flat['true_high_deg']:.1f} deg, a spread {flat['span_ratio']:.2f} times the "
            "true one ('almost zero' is read as below 0.2). Once on the wrong branch the "
            "3-sensor estimate is an orientation the actuated joints cannot tell from the "
            "truth, and its phi hardly moves.")


# ------------------------------------------------------------------ 5. timing
TIMING_HEADING = "5. Computation time (paper section 5)"
TIMING_HEADER = ["measurement", "3 sensors (all 8 modes)", "4 sensors (case 2)", "ratio"]
TIMING_CAPTION = ("Time of the FKM with 3 and 4 sensors: one call at a time, and per sample "
                  "in one batch call; each the median of the rounds with its 95 % interval "
                  "(order statistics of the rounds).")


def timing_intro(machine: dict, load: dict | None = None, rounds: int = 15) -> str:
    """How the times were measured, on which machine, under which load.

    Examples
    --------
    >>> m = {"cpu_count": 2, "processor": "x86_64", "python": "3.12", "numba": "0.60"}
    >>> timing_intro(m)[:60]
    'Measured in this run on 2 cores (x86_64, Python 3.12, numba '
    >>> "load average 3.1 before" in timing_intro(m, {"before": [3.1, 2, 1], "after": None})
    True
    """
    m = machine
    load = load or {}
    before, after = load.get("before"), load.get("after")
    busy = ""
    if before:
        busy = (f" The machine was shared: load average {before[0]:.1f} before and "
                + (f"{after[0]:.1f} after" if after else "unknown after")
                + f" the timing (1-minute, on {m['cpu_count']} cores); above the core count "
                  "the times are slower and noisier than on a quiet machine, the ratios less "
                  "so (the two solvers are timed back to back).")
    return (f"Measured in this run on {m['cpu_count']} cores "
            f"({m['processor']}, Python {m['python']}, numba {m['numba']}), at the singular "
            f"pose and at a generic one: {rounds} rounds of repeated single calls, the two "
            "solvers back to back in each round, and a few rounds of one batch call each; "
            "each figure is the median over the rounds with its 95 % interval (order "
            "statistics, the rounds taken as independent)." + busy)


def timing_discussion(generic_ratio: float, singular_ratio: float, batch_ratio: float,
                      fk3_call_s: float, fk3_sample_s: float) -> str:
    """What the measured ratios (3-sensor / 4-sensor time) say against the paper's 100.

    Examples
    --------
    >>> text = timing_discussion(1.46, 0.72, 18.4, 40e-6, 29.5e-6)
    >>> "1.5 (generic) and 0.7 (singular)" in text, "about 18" in text
    (True, True)
    """
    return (f"Both are far below the paper's times. One call at a time the ratio is "
            f"{generic_ratio:.1f} (generic) and {singular_ratio:.1f} (singular), because a "
            f"single call ({fk3_call_s * 1e6:.0f} us for 3 sensors) is mostly the fixed "
            "overhead of the Python entry point (argument checks, the result object), the "
            "same for both solvers. Per sample in a batch, where that overhead is shared, "
            f"the 3-sensor FKM costs {fk3_sample_s * 1e6:.1f} us and the ratio is about "
            f"{batch_ratio:.0f}: the method's own saving (one closed form against the "
            "degree-8 eliminant of eq. (4), its real roots isolated and each back-"
            "substituted), smaller than the paper's 100. spmkin's 3-sensor FKM is compiled "
            "and non-iterative; the paper does not describe its implementation, and our "
            "guess (only a guess) is that its 100 ms comes from an interpreted or iterative "
            "solver.")


# ------------------------------------------------------------------ 6. placement
PLACEMENT_HEADING = "6. Which passive joint? A single 4th sensor at the central position"
PLACEMENT_INTRO = (
    "The accuracy study of section 3 with the 4th sensor on each of the six passive "
    "joints, one at a time (estimators with five or more sensors are compared in "
    "section 8). The placement is decided on the geodesic error, which measures the "
    "whole orientation error the same way for every leg; the phi error is shown "
    "beside it. At the central position the three legs are symmetric: each "
    "sensor on leg B or C is the image of the same joint on leg A, and their "
    "geodesic errors agree within their intervals, while their phi errors differ "
    "because phi is not a symmetric measure (section 3).")
PLACEMENT_HEADER = ["4th sensor", "leg", "joint", "geodesic p50 (deg)", "geodesic p90 (deg)",
                    "p90 minus smallest (deg)", "phi p90 (deg)", "tied with smallest"]
PLACEMENT_CAPTION = (
    "Single 4th sensors at the central position (phi uniform in [40, 60] deg), with "
    "95 % intervals; 'p90 minus smallest' is the paired bootstrap difference of the "
    "geodesic p90 to the sensor with the smallest p90 in this sample, tied when its "
    "interval reaches 0. The smallest is picked from the same data, so these differences are "
    "biased towards it and decide nothing; the claim is decided leg by leg in the next "
    "table.")
#: "Is the second passive joint better?", by the tier of "2nd - 1st < 0".
SECOND_BETTER_WORD = {REPRODUCED: "yes", NOT_REPRODUCED: "no (1st better)",
                      INCONCLUSIVE: "tied"}
PER_LEG_HEADER = ["leg", "geodesic p90: 2nd - 1st (deg)", "2nd better (geodesic)",
                  "phi p90: 2nd - 1st (deg)", "2nd better (phi)"]
PER_LEG_CAPTION = ("The paper's placement claim, leg by leg: second against first passive "
                   "joint (paired bootstrap of the p90 difference; 'yes' when the whole "
                   "interval is below 0). By the symmetry of the central position the "
                   "geodesic answer is the same for the three legs up to sampling; a leg "
                   "whose phi answer differs shows the metric artefact, not a leg effect.")


def placement_caption(best: str, tied: list[str]) -> str:
    """Caption of the placement chart: the smallest p90 and those tied with it.

    Examples
    --------
    >>> text = placement_caption("theta3B", ["theta3A"])
    >>> "theta3B has the smallest p90 in this sample, tied with theta3A" in text
    True
    """
    return (f"Error of each single 4th sensor with 95 % intervals, both panels on one scale. "
            f"In the geodesic metric (left) {best} has the smallest p90 in this sample"
            + (f", tied with {', '.join(tied)}" if tied else "")
            + ": by the symmetry of the central position the same joint on the three legs "
              "has the same error distribution, so which of them comes out smallest is "
              "noise; what the chart shows is that the second passive joints (plain bars) "
              "sit below the first (hatched). The phi metric (right) separates the legs only "
              "because it is not symmetric.")


def placement_conclusion(best: str, best_p90: str, tied: list[str], second_better: bool,
                         per_leg_table: str) -> str:
    """The conclusion at the central position (``best_p90`` formatted, deg).

    Examples
    --------
    >>> placement_conclusion("theta3A", "0.08 [0.07, 0.09]", [], False, "Table 5")[-33:]
    'is decided leg by leg in Table 5.'
    """
    del best, best_p90, tied
    return ("**Conclusion at the central position:** the paper's choice is between the "
            "first and the second passive joint ('given the symmetry of the structure, two "
            "cases could be considered'), and that is the claim tested: "
            + ("the second passive joint beats the first on every leg in the geodesic "
               "metric (each leg's interval below 0), as the paper says. Which leg carries it "
               "does not matter at this position." if second_better else
               f"second against first joint is decided leg by leg in {per_leg_table}."))
