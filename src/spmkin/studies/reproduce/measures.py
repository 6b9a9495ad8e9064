"""The statistics of a run that the report tables and its claims decide on: intervals of one
estimator's errors, the single-4th-sensor placement, the trajectory's summary and departure,
and the RMS-to-bound ratio. Numbers only; their wording is in :mod:`.prose`."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...sensors import PASSIVE
from ..accuracy import AccuracyResult, EstimatorErrors
from ..stats import LEVEL, Interval, fraction_below, paired_quantile_difference, quantile_interval
from ..trajectory import TrajectoryResult
from .options import DEG, THRESHOLD


def in_deg(iv: Interval) -> Interval:
    """An interval in radians, in degrees.

    Examples
    --------
    >>> in_deg(Interval(np.pi, 0.0, 2 * np.pi))
    Interval(value=180.0, low=0.0, high=360.0)
    """
    return iv.scaled(1 / DEG)


def error_intervals(err: EstimatorErrors, threshold: float = THRESHOLD) -> dict[str, Interval]:
    """Intervals (rad, fractions) of one estimator's errors: p50, p90 and the fraction below
    the threshold, for the self-rotation and the geodesic metric.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> acc = run_accuracy(Design.preset("haptic"), n=30, seed=1)
    >>> iv = error_intervals(acc.errors["theta3A"])
    >>> sorted(iv)
    ['geo_below', 'geo_p50', 'geo_p90', 'phi_below', 'phi_p50', 'phi_p90']
    >>> bool(iv["phi_p50"].low <= iv["phi_p50"].value <= iv["phi_p50"].high)
    True
    """
    out = {}
    for m, e in (("phi", err.phi_error), ("geo", err.geodesic_error)):
        out[f"{m}_p50"] = quantile_interval(e, 0.5)
        out[f"{m}_p90"] = quantile_interval(e, 0.9)
        out[f"{m}_below"] = fraction_below(e, threshold)
    return out


def placement_rows(acc: AccuracyResult, n_boot: int, seed: int) -> list[dict]:
    """Single 4th sensors at the central position: intervals of p50/p90 (geodesic and phi, deg)
    and the paired p90 (geodesic) difference to the best, with ties.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> rows = placement_rows(run_accuracy(Design.preset("haptic"), n=30), 50, 0)
    >>> [r["sensor"] for r in rows][:3], sum(r["diff_to_best"].value == 0 for r in rows)
    (['theta2A', 'theta2B', 'theta2C'], 1)
    """
    rows: list[dict[str, Any]] = []
    for s in PASSIVE:
        iv = error_intervals(acc.errors[s])
        rows.append({"sensor": s, **{k: in_deg(v) for k, v in iv.items() if "below" not in k}})
    best = min(rows, key=lambda r: r["geo_p90"].value)["sensor"]
    for r in rows:
        d = in_deg(paired_quantile_difference(acc.errors[r["sensor"]].geodesic_error,
                                              acc.errors[best].geodesic_error, 0.9, n_boot,
                                              seed))
        r["diff_to_best"] = d
        r["tied_with_best"] = r["sensor"] == best or d.low <= 0.0
    return rows


def rms_ratio(e: np.ndarray, bound_rms: float, n_boot: int, seed: int) -> Interval:
    """RMS of the errors ``e`` over ``bound_rms``, with a bootstrap interval (a failure, NaN,
    makes a resample's ratio infinite).

    Examples
    --------
    >>> rms_ratio(np.full(10, 2.0), 1.0, 20, 0)
    Interval(value=2.0, low=2.0, high=2.0)
    """
    e = np.asarray(e, float)
    idx = np.random.default_rng(seed).integers(0, e.size, (n_boot, e.size))
    with np.errstate(invalid="ignore"):
        boot = np.sqrt(np.mean(e[idx] ** 2, axis=1)) / bound_rms
    point = float(np.sqrt(np.mean(e ** 2)) / bound_rms)
    boot = np.where(np.isnan(boot), np.inf, boot)
    return Interval(point, float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975)))


def trajectory_summary(traj: TrajectoryResult) -> list[dict]:
    """Per tracked estimator: median and largest geodesic error (deg), mode jumps (steps of
    phi above 5 deg) and lost samples.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.studies.trajectory import run_trajectory
    >>> rows = trajectory_summary(run_trajectory(Design.preset("haptic"), n=21, sigma=0.0))
    >>> [(r["estimator"], r["lost_samples"]) for r in rows]
    [('fk3', 0), ('theta2A', 0), ('theta3A', 0)]
    >>> bool(rows[2]["max_geodesic_deg"] < 1e-9)
    True
    """
    rows = []
    for key, tr in traj.tracks.items():
        e = tr.geodesic_error[np.isfinite(tr.geodesic_error)]
        ok = np.isfinite(tr.phi)
        step = np.abs(np.diff(np.unwrap(tr.phi[ok]))) if ok.sum() > 1 else np.zeros(0)
        jumps = int(np.sum(step > 5 * DEG))
        rows.append({"estimator": key, "label": tr.estimator.label,
                     "median_geodesic_deg": float(np.degrees(np.median(e))) if e.size
                     else float("nan"),
                     "max_geodesic_deg": float(np.degrees(e.max())) if e.size
                     else float("nan"),
                     "mode_jumps": jumps, "lost_samples": int(tr.lost.sum()),
                     "estimated_samples": int(e.size)})
    return rows


def trajectory_lines(rows: list[dict], n: int) -> list[str]:
    """One line per estimator of :func:`trajectory_summary`, saying in words what it could
    not compute (no NaN printed).

    Examples
    --------
    >>> rows = [{"label": "case 1: theta2A", "median_geodesic_deg": float("nan"),
    ...          "max_geodesic_deg": float("nan"), "mode_jumps": 0, "lost_samples": 11,
    ...          "estimated_samples": 0}]
    >>> trajectory_lines(rows, 11)[0]
    'case 1: theta2A                    no estimate at any of the 11 samples (every one lost)'
    """
    out = []
    for r in rows:
        k = r.get("estimated_samples", n)
        if k == 0:
            out.append(f"{r['label']:34s} no estimate at any of the {n} samples (every one "
                       "lost)")
            continue
        partial = "" if k == n else f" (over the {k} of {n} samples it estimated)"
        out.append(f"{r['label']:34s} median {r['median_geodesic_deg']:.4f} deg, max "
                   f"{r['max_geodesic_deg']:.4f} deg, mode jumps {r['mode_jumps']}{partial}")
    return out


def departure_sample(traj: TrajectoryResult, key: str = "fk3",
                     factor: float = 10.0) -> int | None:
    """First sample where ``key``'s error exceeds ``factor`` times the largest error of the
    case-2 closed form over the whole sweep (and 0.5 deg): where it leaves the true motion.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.studies.trajectory import run_trajectory
    >>> traj = run_trajectory(Design.preset("haptic"), n=21, sigma=0.0)
    >>> departure_sample(traj, "theta3A") is None
    True
    """
    ref = np.nanmax(traj.tracks["theta3A"].geodesic_error) if "theta3A" in traj.tracks \
        else 0.05 * DEG
    limit = max(factor * ref, 0.5 * DEG)
    e = np.nan_to_num(traj.tracks[key].geodesic_error, nan=np.inf)
    hit = np.flatnonzero(e > limit)
    return int(hit[0]) if hit.size else None


def case1_fraction_above(err: EstimatorErrors, level: float = LEVEL) -> Interval:
    """Fraction of the phi errors above :data:`THRESHOLD` (a failure counts as above), with its
    exact interval: the paper's case-1 claim read as written.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> iv = case1_fraction_above(run_accuracy(Design.preset("haptic"), n=30).errors["theta2A"])
    >>> bool(0.0 <= iv.low <= iv.value <= iv.high <= 1.0)
    True
    """
    return fraction_below(-np.nan_to_num(err.phi_error, nan=np.inf), -THRESHOLD, level)


def paired_rms_ratio(a: np.ndarray, b: np.ndarray, n_boot: int, seed: int) -> Interval:
    """RMS(a) / RMS(b) of two error samples on the same poses (NaN, no fit, dropped from
    both), with a paired bootstrap interval.

    Examples
    --------
    >>> paired_rms_ratio(np.full(10, 2.0), np.ones(10), 20, 0)
    Interval(value=2.0, low=2.0, high=2.0)
    """
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = np.asarray(a)[keep], np.asarray(b)[keep]
    idx = np.random.default_rng(seed).integers(0, a.size, (n_boot, a.size))
    boot = np.sqrt(np.mean(a[idx] ** 2, axis=1) / np.mean(b[idx] ** 2, axis=1))
    point = float(np.sqrt(np.mean(a ** 2) / np.mean(b ** 2)))
    return Interval(point, float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975)))


def _cell(v: float, failures: int) -> str:
    return f"{v:9.4f}" if np.isfinite(v) else f"{'> ' + str(failures):>9s}"


def accuracy_lines(acc: AccuracyResult) -> list[str]:
    """The lines ``spmkin study accuracy`` prints: how phi is measured on this design, a
    header, one row per estimator, and in words what an estimator could not compute.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> lines = accuracy_lines(run_accuracy(Design.preset("orbita3d"), n=20))
    >>> "twist about the design's symmetry axis" in lines[0], any("nan" in ln for ln in lines)
    (True, False)
    """
    if acc.phi_metric == "ZXZ phi":
        out = ["self-rotation error: the ZXZ Euler angle phi (the paper's measure)"]
    else:
        out = ["self-rotation error: the twist about the design's symmetry axis (the central "
               "position is at the ZXZ angles' own singularity, theta = 0, where the ZXZ phi "
               "means nothing)"]
    out.append(f"{'estimator':34s} {'fails':>5s} {'phi p50':>9s} {'phi p90':>9s} "
               f"{'<0.1deg':>8s} {'geo p90':>9s}  (deg)")
    for r in acc.table():
        if r["failures"] == r["n"]:
            out.append(f"{r['label']:34s} {r['failures']:5d}  no estimate at any of the "
                       f"{r['n']} samples (the estimator failed everywhere)")
            continue

        k = int(r["failures"])
        out.append(f"{r['label']:34s} {k:5d} {_cell(r['phi_p50_deg'], k)} "
                   f"{_cell(r['phi_p90_deg'], k)} {100 * r['phi_frac_below']:7.1f}% "
                   f"{_cell(r['geodesic_p90_deg'], k)}")
    if any(0 < r["failures"] < r["n"] for r in acc.table()):
        out.append("a quantile shown as '> k' is not computed: the k failures, counted as "
                   "infinite errors, reach it")
    return out
