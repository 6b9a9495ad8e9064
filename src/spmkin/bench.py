"""``spmkin bench``: latency and throughput of the solvers against baselines run alongside.

Every figure is measured in the same run as its baseline, so the ratios hold on a noisy,
shared machine even when the absolute times wander.
"""

from __future__ import annotations

import json
import math
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .atomic import atomic_write_text
from .design import Design
from .forward import forward_kinematics
from .fusion.mle import estimate
from .fusion.tracker import Tracker
from .inverse import inverse_kinematics
from .redundant import forward_kinematics_redundant
from .rotations import rotation_from_rotvec
from .sensors import ACTUATED, ALL_SENSORS
from .timing import latency, machine_description, throughput

#: Targets of the core issue (single-call seconds, batch samples/s).
TARGETS = {
    "inverse_kinematics": {"batch_per_s": 5e6},
    "forward_kinematics": {"single_s": 100e-6, "batch_per_s": 1e5},
    "forward_kinematics_redundant": {"single_s": 10e-6, "batch_per_s": 2e6},
    "estimate_mle_4_sensors": {"single_s": 50e-6, "batch_per_s": 2e5},
}
#: Batch throughput as a fraction of numpy's ``einsum('nij,nj->ni')`` (a 3x3 matrix times a
#: 3-vector per sample) over the same batch size, timed in the same run (issue 20).
EINSUM_TARGETS = {"inverse_kinematics": 0.75, "forward_kinematics_redundant": 0.4,
                  "forward_kinematics": 0.04, "estimate_mle_4_sensors": 0.04}


@dataclass
class BenchRow:
    """BenchRow.

    Examples
    --------
    >>> row = BenchRow("inverse_kinematics", single_s=4e-6, batch_per_s=2e7, batch_size=1000,
    ...                baseline="numpy", baseline_single_s=4e-5, baseline_batch_per_s=4e6)
    >>> round(row.single_speedup, 6), round(row.batch_speedup, 6)
    (10.0, 5.0)
    """
    name: str
    single_s: float
    batch_per_s: float
    batch_size: int
    baseline: str
    baseline_single_s: float
    baseline_batch_per_s: float
    targets: dict = field(default_factory=dict)

    @property
    def single_speedup(self) -> float:
        """single_speedup.

        Examples
        --------
        >>> row = BenchRow("inverse_kinematics", single_s=4e-6, batch_per_s=2e7, batch_size=1000,
        ...                baseline="numpy", baseline_single_s=4e-5, baseline_batch_per_s=4e6)
        >>> round(row.single_speedup, 6)  # the baseline's time over ours
        10.0
        """
        return self.baseline_single_s / self.single_s

    @property
    def batch_speedup(self) -> float:
        """batch_speedup.

        Examples
        --------
        >>> row = BenchRow("inverse_kinematics", single_s=4e-6, batch_per_s=2e7, batch_size=1000,
        ...                baseline="numpy", baseline_single_s=4e-5, baseline_batch_per_s=4e6)
        >>> round(row.batch_speedup, 6)  # our rate over the baseline's
        5.0
        """
        return self.batch_per_s / self.baseline_batch_per_s


def sample_workspace(design: Design, n: int, seed: int = 0, spread: float = 0.3):
    """Reachable poses around the central position (phi uniform), with their joint angles.

    Examples
    --------
    >>> R, t1, t2, t3 = sample_workspace(Design.preset("haptic"), 5, seed=1)
    >>> R.shape, t1.shape, t3.shape
    ((5, 3, 3), (5, 3), (5, 3))
    """
    rng = np.random.default_rng(seed)
    R0 = design.central_rotation(rng.uniform(-np.pi, np.pi, 4 * n))
    rv = rng.normal(scale=spread, size=(4 * n, 3))
    R = rotation_from_rotvec(rv) @ R0
    ik = inverse_kinematics(design, R)
    keep = np.flatnonzero(ik.ok)[:n]
    if keep.size < n:
        raise RuntimeError("could not draw enough reachable poses for the benchmark")
    return R[keep], ik.theta1[keep], ik.theta2[keep], ik.theta3[keep]


# ------------------------------------------------------------------ baselines
def numpy_inverse_kinematics(design: Design, R: np.ndarray) -> np.ndarray:
    """The closed-form theta1 written in plain vectorised numpy (the IK baseline).

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> R, t1, _, _ = sample_workspace(d, 20)
    >>> bool(np.allclose(numpy_inverse_kinematics(d, R), t1))  # the baseline agrees with spmkin
    True
    """
    p = design.kernel_params
    v = np.einsum("...ij,kj->...ki", R, p.v_platform)
    a = p.link[:, 1] * np.einsum("kj,...kj->...k", p.m, v)
    b = p.link[:, 1] * np.einsum("kj,...kj->...k", p.um, v)
    c = p.link[:, 2] - p.link[:, 0] * np.einsum("kj,...kj->...k", p.u, v)
    rho = np.hypot(a, b)
    with np.errstate(invalid="ignore"):
        t = np.arctan2(b, a) - p.working_mode * np.arccos(np.clip(c / rho, -1, 1))
    return np.arctan2(np.sin(t), np.cos(t))


def fsolve_forward_kinematics(design: Design, theta1: np.ndarray, R_start: np.ndarray):
    """One assembly mode by ``scipy.optimize.fsolve`` on the three closure equations, started
    at ``R_start`` (what most engineers write first).

    Examples
    --------
    >>> from .rotations import geodesic_angle
    >>> d = Design.preset("haptic")
    >>> R, t1, _, _ = sample_workspace(d, 1, seed=2)
    >>> R_fk = fsolve_forward_kinematics(d, t1[0], R[0])  # started at the answer: stays there
    >>> bool(geodesic_angle(R_fk, R[0]) < 1e-8)
    True
    """
    from scipy.optimize import fsolve  # heavy optional: scipy.optimize, only for this baseline

    w = design.intermediate_axes(theta1)
    vp = design.platform_axes
    ca2 = np.cos(design.alpha2_legs)

    def closure(rv):
        R = rotation_from_rotvec(rv) @ R_start
        return np.einsum("ki,ki->k", w, vp @ R.T) - ca2

    rv = fsolve(closure, np.zeros(3), xtol=1e-12)
    return rotation_from_rotvec(rv) @ R_start


def least_squares_estimate(design: Design, readings: np.ndarray, sensors, sigma: float,
                           R_start: np.ndarray) -> np.ndarray:
    """The MLE baseline: ``scipy.optimize.least_squares`` on the same weighted residuals,
    with joint angles from the inverse kinematics and numerical derivatives.

    Examples
    --------
    >>> from .rotations import geodesic_angle
    >>> d = Design.preset("haptic")
    >>> R, t1, _, t3 = sample_workspace(d, 1, seed=2)
    >>> z = np.concatenate([t1[0], t3[0, :1]])  # theta1A..C and theta3A, noise-free
    >>> R_ls = least_squares_estimate(d, z, ("theta1A", "theta1B", "theta1C", "theta3A"),
    ...                               1e-3, R[0])
    >>> bool(geodesic_angle(R_ls, R[0]) < 1e-6)
    True
    """
    from scipy.optimize import least_squares  # heavy optional: scipy.optimize


    cols = [ALL_SENSORS.index(s) for s in sensors]

    def residual(rv):
        ik = inverse_kinematics(design, rotation_from_rotvec(rv) @ R_start)
        if not ik.ok:
            return np.full(len(cols), 1e3)
        return np.angle(np.exp(1j * (ik.joints[cols] - readings))) / sigma

    sol = least_squares(residual, np.zeros(3), xtol=1e-12)
    return rotation_from_rotvec(sol.x) @ R_start


def run_bench(design: Design, batch: int = 100_000, seed: int = 0, quick: bool = False
              ) -> dict:
    """Measure the three solvers and their baselines; returns a JSON-able report.

    Examples
    --------
    >>> report = run_bench(Design.preset("haptic"), batch=300, quick=True)  # doctest: +SKIP
    >>> [r["name"] for r in report["rows"]][0]  # doctest: +SKIP
    'inverse_kinematics'
    """
    if quick:
        batch = min(batch, 5_000)
    R, t1, _t2, t3 = sample_workspace(design, batch, seed)
    t3a = np.ascontiguousarray(t3[:, 0])
    n_base = 50 if quick else 300
    # warm starts a few degrees off the truth, as a tracking loop would have
    rng = np.random.default_rng(seed + 1)
    starts = rotation_from_rotvec(rng.normal(scale=np.radians(2.0), size=(n_base, 3))) @ R[:n_base]
    budget = 0.1 if quick else 0.4

    def fsolve_batch():
        for i in range(n_base):
            fsolve_forward_kinematics(design, t1[i], starts[i])

    fsolve_single = latency(lambda: fsolve_forward_kinematics(design, t1[0], starts[0]),
                            budget)
    fsolve_rate = throughput(fsolve_batch, n_base, rounds=1 if quick else 2)

    rows = [
        BenchRow(
            "inverse_kinematics",
            latency(lambda: inverse_kinematics(design, R[0]), budget),
            throughput(lambda: inverse_kinematics(design, R), batch),
            batch, "numpy vectorised closed form (theta1 only)",
            latency(lambda: numpy_inverse_kinematics(design, R[0]), budget),
            throughput(lambda: numpy_inverse_kinematics(design, R), batch),
        ),
        BenchRow(
            "inverse_kinematics_all_joints",
            latency(lambda: inverse_kinematics(design, R[0]).joints, budget),
            throughput(lambda: inverse_kinematics(design, R).joints, batch),
            batch, "numpy vectorised closed form (theta1 only)",
            latency(lambda: numpy_inverse_kinematics(design, R[0]), budget),
            throughput(lambda: numpy_inverse_kinematics(design, R), batch),
        ),
        BenchRow(
            "forward_kinematics",
            latency(lambda: forward_kinematics(design, t1[0]), budget),
            throughput(lambda: forward_kinematics(design, t1), batch),
            batch, "scipy fsolve, one mode, warm start", fsolve_single, fsolve_rate,
        ),
        BenchRow(
            "forward_kinematics_redundant",
            latency(lambda: forward_kinematics_redundant(design, t1[0], "theta3A", t3a[0]),
                    budget),
            throughput(lambda: forward_kinematics_redundant(design, t1, "theta3A", t3a), batch),
            batch, "scipy fsolve, one mode, warm start", fsolve_single, fsolve_rate,
        ),
    ]
    # maximum likelihood with the three actuated sensors and theta3A

    sigma = np.radians(0.04)
    noise = np.random.default_rng(seed + 2).normal(scale=sigma, size=(batch, 4))
    z = np.column_stack([t1, t3a]) + noise
    sensors = ACTUATED + ("theta3A",)
    batch_readings = {s: z[:, i] for i, s in enumerate(sensors)}
    one = {s: float(z[0, i]) for i, s in enumerate(sensors)}

    def ls_batch():
        for i in range(n_base):
            least_squares_estimate(design, z[i], sensors, sigma, starts[i])

    rows.append(BenchRow(
        "estimate_mle_4_sensors",
        latency(lambda: estimate(design, one, sigma), budget),
        throughput(lambda: estimate(design, batch_readings, sigma), batch),
        batch, "scipy least_squares on the same residuals, warm start",
        latency(lambda: least_squares_estimate(design, z[0], sensors, sigma, starts[0]),
                budget),
        throughput(ls_batch, n_base, rounds=1),
    ))
    for row in rows:
        row.targets = {k: {"target": v, "met": (getattr(row, k) <= v) if k == "single_s"
                           else (getattr(row, k) >= v)}
                       for k, v in TARGETS.get(row.name, {}).items()}
    einsum = throughput(lambda: np.einsum("nij,nj->ni", R, t1), batch, rounds=5)
    for row in rows:
        if row.name in EINSUM_TARGETS:
            ratio = row.batch_per_s / einsum
            row.targets["einsum_ratio"] = {"target": EINSUM_TARGETS[row.name], "ratio": ratio,
                                           "met": ratio >= EINSUM_TARGETS[row.name]}
    rows += statics_rows(design, R, budget, batch)  # velocities, torques, rendering
    return {
        "design": design.name,
        "machine": machine_description(),
        "einsum_per_s": einsum,
        "rows": [asdict(r) | {"single_speedup": r.single_speedup,
                              "batch_speedup": r.batch_speedup} for r in rows],
        "tracker": run_tracker_bench(design, quick=quick, seed=seed),
    }


#: Targets of the tracker (issue 18): ``Tracker.update`` with four sensors against one
#: ``numpy.linalg.solve`` of a 3x3 system timed alongside, and ``Tracker.run``'s rate.
TRACKER_TARGETS = {"median_ratio": 3.0, "p99_ratio": 10.0, "run_per_s": 1e6}


def tracker_motion(design: Design, n: int, seed: int = 0, rate: float = 1e-3):
    """A smooth motion of n samples about the central position (about ``rate`` rad per
    sample: 1 rad/s at 1 kHz) and its joint angles (n, 9).

    Examples
    --------
    >>> R, joints = tracker_motion(Design.preset("haptic"), 50)
    >>> R.shape, joints.shape, bool(np.isfinite(joints).all())
    ((50, 3, 3), (50, 9), True)
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) * rate
    f = rng.uniform(0.5, 1.0, 3)
    rv = 0.1 * np.column_stack([np.sin(f[0] * t), np.sin(f[1] * t + 1.0),
                                np.sin(f[2] * t + 2.0)])
    R = rotation_from_rotvec(rv) @ design.central_rotation(0.5 + 0.15 * np.sin(0.7 * t))
    ik = inverse_kinematics(design, R)
    if not ik.ok.all():
        raise RuntimeError(f"the tracker's bench motion leaves the workspace of {design.name}")
    return R, ik.joints


def run_tracker_bench(design: Design, quick: bool = False, seed: int = 0,
                      sensors=ACTUATED + ("theta3A",)) -> dict:
    """Latency of ``Tracker.update`` (median and p99 over a motion at 1 kHz pace, no sleep)
    against ``numpy.linalg.solve`` of one 3x3 system, each update followed by one solve
    (the same load for both), and the rate of ``Tracker.run`` on the same motion.

    Examples
    --------
    >>> out = run_tracker_bench(Design.preset("haptic"), quick=True)  # doctest: +SKIP
    >>> sorted(out)[:3]  # doctest: +SKIP
    ['floor_median_s', 'floor_p99_s', 'median_ratio']
    """
    n = 2_000 if quick else 20_000
    R, joints = tracker_motion(design, n, seed)
    cols = [ALL_SENSORS.index(s) for s in sensors]
    sigma = np.radians(0.04)
    z = joints[:, cols] + np.random.default_rng(seed + 3).normal(scale=sigma,
                                                                 size=(n, len(cols)))
    rows = [dict(zip(sensors, map(float, zz), strict=True)) for zz in z]
    A = np.eye(3) * 3.0 + np.random.default_rng(seed).random((3, 3))
    b = np.ones(3)
    tr = Tracker(design, sensors, sigma, initial=R[0])
    for r in rows[:50]:  # load every path
        tr.update(r)
        np.linalg.solve(A, b)
    tr.reset(R[0])
    t_up = np.empty(n)
    t_np = np.empty(n)
    clock = time.perf_counter
    local = 0
    for k, r in enumerate(rows):
        t0 = clock()
        tr.update(r)
        t1 = clock()
        np.linalg.solve(A, b)
        t2 = clock()
        t_up[k] = t1 - t0
        t_np[k] = t2 - t1
    batch = {s: z[:, i] for i, s in enumerate(sensors)}
    res = Tracker(design, sensors, sigma, initial=R[0]).run(batch)
    local = int(res.local.sum())
    rate = throughput(lambda: Tracker(design, sensors, sigma, initial=R[0]).run(batch), n,
                      rounds=2 if quick else 3)
    out: dict[str, Any] = {
        "sensors": list(sensors), "samples": n,
        "update_median_s": float(np.median(t_up)), "update_p99_s": float(np.percentile(t_up, 99)),
        "floor_median_s": float(np.median(t_np)), "floor_p99_s": float(np.percentile(t_np, 99)),
        "run_per_s": float(rate), "local_fraction": local / n,
        "ok_fraction": float(res.ok.mean()),
    }
    out["median_ratio"] = out["update_median_s"] / out["floor_median_s"]
    out["p99_ratio"] = out["update_p99_s"] / out["floor_median_s"]
    out["targets"] = {k: {"target": v, "met": bool(out[k] >= v if k == "run_per_s"
                                                   else out[k] <= v)}
                      for k, v in TRACKER_TARGETS.items()}
    return out


def format_tracker_report(t: dict) -> str:
    """The tracker lines of the report.

    Examples
    --------
    >>> t = {"sensors": ["theta1A", "theta1B", "theta1C", "theta3A"], "samples": 10,
    ...      "update_median_s": 2e-5, "update_p99_s": 5e-5, "floor_median_s": 1e-5,
    ...      "floor_p99_s": 2e-5, "run_per_s": 5e4, "local_fraction": 0.9, "ok_fraction": 1.0,
    ...      "median_ratio": 2.0, "p99_ratio": 5.0,
    ...      "targets": {"median_ratio": {"target": 3.0, "met": True}}}
    >>> print(format_tracker_report(t).splitlines()[1])
    Tracker.update         median 20.0 us, p99 50.0 us; numpy 3x3 solve 10.0 us (p99 20.0 us)
    """
    lines = [f"tracker ({', '.join(t['sensors'])}; {t['samples']} samples of a 1 rad/s "
             f"motion, {100 * t['local_fraction']:.1f} % local, "
             f"{100 * t['ok_fraction']:.1f} % ok)",
             f"{'Tracker.update':22s} median {t['update_median_s'] * 1e6:.1f} us, p99 "
             f"{t['update_p99_s'] * 1e6:.1f} us; numpy 3x3 solve "
             f"{t['floor_median_s'] * 1e6:.1f} us (p99 {t['floor_p99_s'] * 1e6:.1f} us)",
             f"{'':22s} ratios to the numpy median: {t['median_ratio']:.2f}x median, "
             f"{t['p99_ratio']:.2f}x p99",
             f"{'Tracker.run':22s} {t['run_per_s']:.3g} samples/s"]
    for key, v in t["targets"].items():
        lines.append(f"{'':22s} target {key} {'>=' if key == 'run_per_s' else '<='} "
                     f"{v['target']:g}: {'met' if v['met'] else 'NOT met'}")
    return "\n".join(lines)


#: Targets of issue 18 for the velocity and torque maps: one call at most this many times one
#: numpy.linalg.solve of a 3x3 system timed in the same run; batches at least this rate.
STATICS_SINGLE_RATIO = 1.5
STATICS_BATCH_PER_S = 1e6


def statics_rows(design: Design, R: np.ndarray, budget: float, batch: int) -> list[BenchRow]:
    """Rows of the velocity/torque maps, the Jacobian and the renderer against numpy's solve
    of one 3x3 system (batch: of a stack of them), timed in the same run.

    Examples
    --------
    >>> rows = statics_rows(Design.preset("haptic"), sample_workspace(
    ...     Design.preset("haptic"), 300)[0], 0.01, 300)  # doctest: +SKIP
    >>> rows[0].name  # doctest: +SKIP
    'statics_motor_torques'
    """
    from .haptics import Renderer, Spring
    from .jacobians import velocity_analysis
    from .statics import Prepared, angular_velocity, motor_torques

    rng = np.random.default_rng(18)
    A = rng.normal(size=(3, 3)) + 3.0 * np.eye(3)
    b = rng.normal(size=3)
    As = rng.normal(size=(batch, 3, 3)) + 3.0 * np.eye(3)
    bs = rng.normal(size=(batch, 3, 1))
    solve_one = latency(lambda: np.linalg.solve(A, b), budget)
    solve_many = throughput(lambda: np.linalg.solve(As, bs), batch)
    base = "numpy.linalg.solve of one 3x3 system (batch: a stack)"
    p = Prepared(design)
    R0 = np.ascontiguousarray(R[0])
    x = rng.normal(size=(batch, 3))
    x0 = np.ascontiguousarray(x[0])
    renderer = Renderer(design, [1.0, 1.0, 1.0], spring=Spring(R0, 2.0, 0.02))
    rows = [
        BenchRow("statics_motor_torques", latency(lambda: p.motor_torques(R0, x0), budget),
                 throughput(lambda: motor_torques(design, R, x), batch), batch, base,
                 solve_one, solve_many),
        BenchRow("statics_angular_velocity",
                 latency(lambda: p.angular_velocity(R0, x0), budget),
                 throughput(lambda: angular_velocity(design, R, x), batch), batch, base,
                 solve_one, solve_many),
        BenchRow("velocity_analysis_J", latency(lambda: velocity_analysis(design, R0).J, budget),
                 throughput(lambda: velocity_analysis(design, R).J, batch), batch, base,
                 solve_one, solve_many),
        BenchRow("haptics_render", latency(lambda: renderer.step(R0, x0), budget),
                 throughput(lambda: renderer.render(R, x), batch), batch, base,
                 solve_one, solve_many),
    ]
    for row in rows:
        ratio = row.single_s / row.baseline_single_s
        row.targets = {"single_ratio": {"target": STATICS_SINGLE_RATIO,
                                        "met": ratio <= STATICS_SINGLE_RATIO},
                       "batch_per_s": {"target": STATICS_BATCH_PER_S,
                                       "met": row.batch_per_s >= STATICS_BATCH_PER_S}}
    return rows


def format_report(report: dict) -> str:
    """format_report.

    Examples
    --------
    >>> row = BenchRow("inverse_kinematics", single_s=4e-6, batch_per_s=2e7, batch_size=1000,
    ...                baseline="numpy", baseline_single_s=4e-5, baseline_batch_per_s=4e6)
    >>> from dataclasses import asdict
    >>> report = {"design": "haptic", "machine": machine_description(),
    ...           "rows": [asdict(row) | {"single_speedup": row.single_speedup,
    ...                                   "batch_speedup": row.batch_speedup}]}
    >>> print(format_report(report).splitlines()[3][:60].rstrip())
    inverse_kinematics                  4.00 us      2e+07 /s
    """
    m = report["machine"]
    lines = [
        f"spmkin bench: design {report['design']}; {m['cpu_count']} cores, "
        f"{m['processor']}, numba {m['numba']} ({m['numba_threads']} threads)",
        "",
        f"{'operation':30s} {'single call':>12s} {'batch':>14s}   baseline "
        f"{'single':>10s} {'batch':>12s} {'x single':>9s} {'x batch':>9s}",
    ]
    for r in report["rows"]:
        lines.append(
            f"{r['name']:30s} {r['single_s'] * 1e6:9.2f} us {r['batch_per_s']:10.3g} /s   "
            f"{'':8s} {r['baseline_single_s'] * 1e6:7.1f} us {r['baseline_batch_per_s']:9.3g} /s"
            f" {r['single_speedup']:8.1f}x {r['batch_speedup']:8.1f}x")
        lines.append(f"{'':30s} baseline: {r['baseline']}")
        for key, t in r["targets"].items():
            what = (f"single call <= {t['target'] * 1e6:g} us" if key == "single_s"
                    else f"batch >= {t['target']:g} /s")
            if key == "single_ratio":
                what = f"single call <= {t['target']:g}x the baseline's"
            if key == "einsum_ratio":
                what = (f"batch >= {t['target']:g}x numpy einsum('nij,nj->ni') "
                        f"({report['einsum_per_s']:.3g} /s): {t['ratio']:.3g}x")
            lines.append(f"{'':30s} target {what}: {'met' if t['met'] else 'NOT met'}")
    if "tracker" in report:
        lines += ["", format_tracker_report(report["tracker"])]
    return "\n".join(lines)


def write_json(report: dict, path: str) -> None:
    """write_json.

    Examples
    --------
    >>> import os
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "bench.json")
    ...     write_json({"design": "haptic", "rows": []}, path)
    ...     print(json.load(open(path)))
    {'design': 'haptic', 'rows': []}
    """
    atomic_write_text(path, json.dumps(report, indent=2))


# ------------------------------------------------------------------ the stream command
def _stream_stats(stderr: str) -> dict:
    m = re.search(r"(\d+) records .* in ([\d.]+) s; latency read->write p50 ([\d.]+) us, "
                  r"p99 ([\d.]+) us, max ([\d.]+) us", stderr)
    if not m:
        raise RuntimeError(f"spmkin stream gave no statistics: {stderr[-500:]}")
    n, sec, p50, p99, mx = m.groups()
    return {"records": int(n), "seconds": float(sec), "p50_us": float(p50),
            "p99_us": float(p99), "max_us": float(mx)}


def run_stream_bench(design: Design, quick: bool = False, busy_poll: bool = True) -> dict:
    """``spmkin stream`` as a real subprocess: throughput from a file, and latency at 1 kHz
    through a pipe and through UDP on loopback (nothing may be dropped).

    Examples
    --------
    >>> s = run_stream_bench(Design.preset("haptic"), quick=True)  # doctest: +SKIP
    >>> sorted(s)  # doctest: +SKIP
    ['file', 'pipe_1khz', 'startup', 'udp_1khz']
    """

    n_file = 5_000 if quick else 100_000
    seconds = 0.5 if quick else 3.0
    sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    _, t1, _, t3 = sample_workspace(design, n_file, seed=3)
    rows = np.degrees(np.column_stack([t1, t3[:, 0]]))
    lines = [",".join([f"{i / 1000:.3f}"] + [repr(float(v)) for v in r])
             for i, r in enumerate(rows)]
    cmd = [sys.executable, "-m", "spmkin.cli", "stream", "--design", design.name
           if design.name in ("haptic", "agile_eye") else "haptic", "--stats",
           "--sensors", ",".join(sensors)]
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        path = f"{tmp}/in.csv"
        with open(path, "w") as fh:
            fh.write("t," + ",".join(sensors) + "\n" + "\n".join(lines) + "\n")
        done = subprocess.run(cmd + [path, "-o", f"{tmp}/out.csv"], capture_output=True,
                              text=True, check=True)
        s = _stream_stats(done.stderr)
        out["file"] = s | {"samples_per_s": s["records"] / s["seconds"], "target_per_s": 1e5}
        loadtxt = n_file / _wall(lambda: np.loadtxt(path, delimiter=",", skiprows=1), 3)
        out["file"] |= {"loadtxt_per_s": loadtxt, "loadtxt_ratio": out["file"]["samples_per_s"]
                        / loadtxt, "target_loadtxt_ratio": STREAM_LOADTXT_RATIO}
        out["startup"] = _stream_startup(cmd, lines[0], rounds=1 if quick else 3)
        try:  # the same samples from a ROS 2 bag (JointState, rad), next to the CSV file
            from .stream.mcap import write_joint_states

            bag = f"{tmp}/in.mcap"
            write_joint_states(bag, np.arange(n_file) / 1000.0,
                               {s: np.radians(rows[:, k]) for k, s in enumerate(sensors)})
            done = subprocess.run(cmd + ["--mcap-in", bag, "-o", f"{tmp}/out2.csv"],
                                  capture_output=True, text=True, check=True)
            s = _stream_stats(done.stderr)
            out["mcap_file"] = s | {"samples_per_s": s["records"] / s["seconds"]}
            done = subprocess.run(cmd + ["--mcap-in", bag, "--mcap-out", f"{tmp}/out.mcap"],
                                  capture_output=True, text=True, check=True)
            s = _stream_stats(done.stderr)
            out["mcap_to_mcap"] = s | {"samples_per_s": s["records"] / s["seconds"]}
        except ImportError:  # the extra ros is not installed
            pass
        # 1 kHz through a pipe
        n_live = int(1000 * seconds)
        live = cmd + (["--busy-poll"] if busy_poll else [])
        # stdin and stdout both pipes, as in a pipeline; a thread drains the output

        proc = subprocess.Popen(live, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        assert proc.stdin is not None and proc.stdout is not None and proc.stderr is not None
        proc.stderr.readline()  # "ready": its kernels are loaded
        counted: list[int] = []
        piped_out = proc.stdout  # narrowed above; a lambda does not keep the narrowing
        drain = threading.Thread(target=lambda: counted.append(sum(1 for _ in piped_out)))
        drain.start()
        _paced(lambda line: (proc.stdin.write(line + "\n"), proc.stdin.flush()),
               lines[:n_live])
        proc.stdin.close()
        err = proc.stderr.read()
        proc.wait()
        drain.join()
        s = _stream_stats(err)
        written = counted[0] - 1  # less the header
        out["pipe_1khz"] = s | {"sent": n_live, "written": written, "target_p99_us": 200.0}
        # 1 kHz through UDP on loopback
        rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        rx.bind(("127.0.0.1", 0))
        rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
        probe.close()
        proc = subprocess.Popen(live + ["--udp", f"127.0.0.1:{port}", "--udp-out",
                                       f"127.0.0.1:{rx.getsockname()[1]}",
                                       "--idle-timeout", "1.0"], stderr=subprocess.PIPE,
                                text=True)
        assert proc.stderr is not None
        proc.stderr.readline()  # "listening on ..."
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        _paced(lambda line: tx.sendto(line.encode(), ("127.0.0.1", port)), lines[:n_live])
        err = proc.stderr.read()
        proc.wait()
        rx.settimeout(0.5)
        received = 0
        try:
            while True:
                rx.recv(65536)
                received += 1
        except TimeoutError:
            pass
        rx.close()
        tx.close()
        s = _stream_stats(err)
        out["udp_1khz"] = s | {"sent": n_live, "received": received, "target_p99_us": 200.0}
    return out


#: Command-line targets (issue 20): ``spmkin ik`` and ``spmkin fk --sensor theta3A`` on a file
#: take at most CLI_RATIO x (numpy.loadtxt of the same file + the library call); ``spmkin
#: stream`` from a file runs at least STREAM_LOADTXT_RATIO x numpy.loadtxt's rate on the same
#: lines; ``spmkin --help`` returns within HELP_S seconds.
CLI_RATIO = 2.0
STREAM_LOADTXT_RATIO = 0.4
HELP_S = 0.5


def _wall(fn, rounds: int) -> float:
    """The best wall time (s) of ``rounds`` calls of fn."""
    best = math.inf
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def run_cli_bench(design: Design, quick: bool = False) -> dict:
    """The command line as real subprocesses against the library plus numpy.loadtxt of the
    same CSV in this process; ``spmkin --help``'s start-up.

    Examples
    --------
    >>> c = run_cli_bench(Design.preset("haptic"), quick=True)  # doctest: +SKIP
    >>> sorted(c)  # doctest: +SKIP
    ['fk', 'help', 'ik']
    """
    from .rotations import euler_from_rotation, rotation_from_euler

    n = 20_000 if quick else 200_000
    rounds = 1 if quick else 3
    R, _t1, _t2, _t3 = sample_workspace(design, n, seed=4)
    name = design.name if design.name in ("haptic", "agile_eye") else "haptic"
    if name != design.name:
        design = Design.preset(name)
    cli = [sys.executable, "-m", "spmkin.cli"]
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        ik_in, ik_out, fk_out = f"{tmp}/ik.csv", f"{tmp}/joints.csv", f"{tmp}/fk.csv"
        np.savetxt(ik_in, np.degrees(euler_from_rotation(R)), delimiter=",",
                   header="psi,theta,phi", comments="", fmt="%.17g")

        def ik_lib():
            e = np.radians(np.loadtxt(ik_in, delimiter=",", skiprows=1))
            return inverse_kinematics(design, rotation_from_euler(*e.T)).joints

        def fk_lib():
            t = np.radians(np.loadtxt(ik_out, delimiter=",", skiprows=1, usecols=(0, 1, 2, 6)))
            return forward_kinematics_redundant(design, t[:, :3], "theta3A", t[:, 3]).R

        runs = {"ik": (cli + ["ik", "--design", name, ik_in, "-o", ik_out], ik_lib),
                "fk": (cli + ["fk", "--design", name, "--sensor", "theta3A", ik_out, "-o",
                              fk_out], fk_lib)}
        for key, (cmd, lib) in runs.items():
            sec = _wall(lambda cmd=cmd: subprocess.run(cmd, check=True, capture_output=True),
                        rounds)
            base = _wall(lib, rounds)
            out[key] = {"rows": n, "cli_s": sec, "library_loadtxt_s": base,
                        "ratio": sec / base, "target_ratio": CLI_RATIO}
    sec = _wall(lambda: subprocess.run(cli + ["--help"], check=True, capture_output=True),
                3 if quick else 5)
    out["help"] = {"seconds": sec, "target_s": HELP_S}
    return out


def format_cli_report(c: dict) -> str:
    """The command-line section of the report: ``spmkin ik`` / ``fk`` against the library
    plus ``numpy.loadtxt`` with the 2x target, and ``spmkin --help``'s start-up.

    Examples
    --------
    >>> one = {"rows": 10, "cli_s": 1.0, "library_loadtxt_s": 0.8, "ratio": 1.25,
    ...        "target_ratio": 2.0}
    >>> print(format_cli_report({"ik": one, "fk": one,
    ...                          "help": {"seconds": 0.3, "target_s": 0.5}}).splitlines()[1])
      spmkin ik on 10 rows: 1 s, 1.25x numpy.loadtxt + the library (target <= 2x: met)
    """
    lines = ["command line (real subprocesses, best of the rounds):"]
    for key, what in (("ik", "spmkin ik"), ("fk", "spmkin fk --sensor theta3A")):
        r = c[key]
        lines.append(f"  {what} on {r['rows']} rows: {r['cli_s']:.3g} s, {r['ratio']:.3g}x "
                     f"numpy.loadtxt + the library (target <= {r['target_ratio']:g}x: "
                     f"{'met' if r['ratio'] <= r['target_ratio'] else 'NOT met'})")
    h = c["help"]
    lines.append(f"  spmkin --help: {h['seconds']:.2f} s (target <= {h['target_s']:g} s: "
                 f"{'met' if h['seconds'] <= h['target_s'] else 'NOT met'})")
    return "\n".join(lines)


def _stream_startup(cmd, line: str, rounds: int = 3) -> dict:
    """Start-up of ``spmkin stream``: seconds from the spawn to its "ready" line (imports,
    design, compiled kernels loaded) and to the exit after one sample through a pipe (the
    first record written); the median over ``rounds`` runs."""

    ready, total = [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        assert proc.stdin is not None and proc.stdout is not None and proc.stderr is not None
        proc.stderr.readline()  # "ready": the stream reads its first line after this
        ready.append(time.perf_counter() - t0)
        proc.stdin.write(line + "\n")
        proc.stdin.close()
        proc.stdout.read()
        proc.stderr.read()
        proc.wait(timeout=120)
        total.append(time.perf_counter() - t0)
    return {"ready_s": statistics.median(ready), "one_sample_s": statistics.median(total),
            "rounds": rounds, "target_s": 1.0}


def _paced(send, lines, rate: float = 1000.0) -> None:
    """Send lines at ``rate`` per second, sleeping between them as a device driver would
    (a short spin only for the last 0.2 ms, so the sender leaves the cores free)."""
    start = time.perf_counter()
    for i, line in enumerate(lines):
        due = start + i / rate
        while (left := due - time.perf_counter()) > 0:
            if left > 2e-4:
                time.sleep(left - 2e-4)
        send(line)


def format_stream_report(s: dict) -> str:
    """format_stream_report.

    Examples
    --------
    >>> lat = {"p50_us": 40.0, "p99_us": 90.0, "max_us": 300.0, "written": 500, "sent": 500,
    ...        "received": 500}
    >>> s = {"file": {"samples_per_s": 2.5e5, "target_per_s": 1e5}, "pipe_1khz": lat,
    ...      "udp_1khz": lat, "startup": {"ready_s": 0.5, "one_sample_s": 0.6, "target_s": 1.0}}
    >>> print(format_stream_report(s).splitlines()[1])
      from a file: 2.5e+05 samples/s (target >= 100000: met)
    """
    f, p, u = s["file"], s["pipe_1khz"], s["udp_1khz"]
    st = s["startup"]
    return "\n".join([
        "spmkin stream (a real subprocess; at 1 kHz with --busy-poll):",
        f"  from a file: {f['samples_per_s']:.3g} samples/s (target >= 100000: "
        f"{'met' if f['samples_per_s'] >= f['target_per_s'] else 'NOT met'})",
    ] + ([f"  from a file: {f['loadtxt_ratio']:.3g}x numpy.loadtxt's rate on the same lines "
          f"({f['loadtxt_per_s']:.3g} /s; target >= {f['target_loadtxt_ratio']:g}x: "
          f"{'met' if f['loadtxt_ratio'] >= f['target_loadtxt_ratio'] else 'NOT met'})"]
         if "loadtxt_ratio" in f else []) + [
        f"  start-up: ready after {st['ready_s']:.2f} s, one sample in and out in "
        f"{st['one_sample_s']:.2f} s (target < {st['target_s']:g} s: "
        f"{'met' if st['one_sample_s'] < st['target_s'] else 'NOT met'})",
        f"  pipe at 1 kHz: p50 {p['p50_us']:.0f} us, p99 {p['p99_us']:.0f} us, max "
        f"{p['max_us']:.0f} us; {p['written']}/{p['sent']} written (p99 target 200 us: "
        f"{'met' if p['p99_us'] <= 200 else 'NOT met'})",
        f"  UDP at 1 kHz: p50 {u['p50_us']:.0f} us, p99 {u['p99_us']:.0f} us, max "
        f"{u['max_us']:.0f} us; {u['received']}/{u['sent']} received (p99 target 200 us: "
        f"{'met' if u['p99_us'] <= 200 else 'NOT met'})",
    ] + [f"  {label}: {s[key]['samples_per_s']:.3g} samples/s "
         f"({s[key]['samples_per_s'] / f['samples_per_s']:.2f} x the CSV file)"
         for key, label in (("mcap_file", "from a ROS 2 bag (JointState) to CSV"),
                            ("mcap_to_mcap", "from a bag to a bag (Imu + status)"))
         if key in s])
