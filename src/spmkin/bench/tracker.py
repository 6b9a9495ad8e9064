"""The tracker's figures of ``spmkin bench``: ``Tracker.update``'s latency against one
``numpy.linalg.solve`` of a 3x3 system timed alongside, and ``Tracker.run``'s rate, on a smooth
1 kHz motion (:func:`tracker_motion`, also the stream benchmark's trajectory)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..design import Design
from ..fusion.tracker import Tracker
from ..inverse import inverse_kinematics
from ..rotations import rotation_from_rotvec
from ..sensors import ACTUATED, ALL_SENSORS
from ..timing import throughput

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
