"""Per-call time of the 3-sensor FKM (all assembly modes) and of the 4-sensor closed form,
measured in the same run at the singular central pose and at a generic pose (paper section 5:
"< 1 ms" against "100 ms").

Each per-call figure is the mean time of one call over repeated calls; ``rounds`` rounds give
the median with its 95 % order-statistic interval (distribution-free, rounds taken as
independent); in each round both solvers are timed back to back, and the ratio's interval is
that of the per-round ratios. A single call costs mostly the per-call overhead of the Python
entry point (argument checks, result object); the time per sample of one batch call measures
the computation itself, so both are reported.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from ..design import Design
from ..forward import forward_kinematics
from ..inverse import inverse_kinematics
from ..redundant import forward_kinematics_redundant
from ..rotations import rotation_from_euler, rotation_from_rotvec
from ..timing import machine_description
from .stats import median_interval

PAPER_MS = {"fk3": 100.0, "fk4": 1.0}
#: The generic pose timed (ZXZ, deg): inside the task cone, away from every singularity.
GENERIC_EULER_DEG = (150.0, 45.0, 60.0)


def paired_call_times(fn_a, fn_b, budget_s: float = 0.4, rounds: int = 7):
    """Mean time of one call (s) of ``fn_a`` and of ``fn_b`` in each of ``rounds`` rounds,
    the two timed back to back in every round so their ratio sees the same machine load.

    Examples
    --------
    >>> ta, tb = paired_call_times(lambda: sum(range(100)), lambda: None, 0.002, rounds=3)
    >>> len(ta), len(tb), all(t > 0 for t in ta + tb)
    (3, 3, True)
    """
    def per_call(fn) -> float:
        fn()
        t0 = time.perf_counter()
        fn()
        return max(time.perf_counter() - t0, 1e-7)

    calls = [max(1, int(budget_s / 2 / rounds / per_call(f))) for f in (fn_a, fn_b)]
    ta: list[float] = []
    tb: list[float] = []
    for _ in range(rounds):
        for fn, k, out in ((fn_a, calls[0], ta), (fn_b, calls[1], tb)):
            t0 = time.perf_counter()
            for _ in range(k):
                fn()
            out.append((time.perf_counter() - t0) / k)
    return ta, tb


def _spread(v: list[float]) -> dict:
    iv = median_interval(v)
    return {"median": iv.value, "low": iv.low, "high": iv.high, "min": min(v), "max": max(v),
            "rounds": len(v)}


def _load() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except (AttributeError, OSError):  # not on every platform
        return None


def batch_times(design: Design, R: np.ndarray, rounds: int = 7) -> tuple[list, list]:
    """Time per sample (s) of one batch call of the 3-sensor FKM and of the 4-sensor closed
    form (theta3A) over the poses ``R`` (n, 3, 3), in each of ``rounds`` rounds, back to back.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> t3, t4 = batch_times(d, d.central_rotation(np.linspace(0.7, 1.0, 20)), rounds=2)
    >>> len(t3), all(t > 0 for t in t3 + t4)
    (2, True)
    """
    ik = inverse_kinematics(design, R)
    t1, t3a = np.asarray(ik.theta1), np.asarray(ik.theta3[:, 0])
    n = len(R)
    fk3, fk4 = [], []
    forward_kinematics(design, t1)
    forward_kinematics_redundant(design, t1, "theta3A", t3a)
    for _ in range(rounds):
        t0 = time.perf_counter()
        forward_kinematics(design, t1)
        fk3.append((time.perf_counter() - t0) / n)
        t0 = time.perf_counter()
        forward_kinematics_redundant(design, t1, "theta3A", t3a)
        fk4.append((time.perf_counter() - t0) / n)
    return fk3, fk4


def run_timing(design: Design, budget_s: float = 0.5, rounds: int = 15,
               batch: int = 4000) -> dict:
    """Times at the singular central pose (phi = 50 deg) and at a generic pose, one call at a
    time (``rounds`` rounds), and per sample in a batch of ``batch`` poses about the generic
    pose; every figure is the median of the rounds with its 95 % order-statistic interval
    (:func:`spmkin.studies.stats.median_interval`); the machine's load average before and
    after.

    Examples
    --------
    >>> t = run_timing(Design.preset("haptic"), budget_s=0.005, rounds=3, batch=50)
    >>> sorted(t["poses"]), sorted(t["poses"]["generic"]), t["paper_ratio"]
    (['generic', 'singular'], ['fk3_s', 'fk4_s', 'ratio'], 100.0)
    >>> sorted(t["batch"])
    ['fk3_s', 'fk4_s', 'n', 'ratio']
    """
    load_before = _load()
    poses = {"singular": design.central_rotation(50 * math.pi / 180),
             "generic": rotation_from_euler(*np.radians(GENERIC_EULER_DEG))}
    out: dict = {"poses": {}}
    for name, R in poses.items():
        ik = inverse_kinematics(design, R)
        t1, t3a = np.asarray(ik.theta1), float(ik.theta3[0])
        fk3, fk4 = paired_call_times(
            lambda t1=t1: forward_kinematics(design, t1),
            lambda t1=t1, t3a=t3a: forward_kinematics_redundant(design, t1, "theta3A", t3a),
            budget_s / 2, rounds=rounds)
        ratios = [a / b for a, b in zip(fk3, fk4, strict=True)]
        out["poses"][name] = {"fk3_s": _spread(fk3), "fk4_s": _spread(fk4),
                              "ratio": _spread(ratios)}
    rng = np.random.default_rng(0)
    dR = rotation_from_rotvec(rng.normal(scale=0.05, size=(batch, 3)))
    Rb = dR @ poses["generic"]
    Rb = Rb[inverse_kinematics(design, Rb).ok]
    b3, b4 = batch_times(design, Rb, rounds=max(3, rounds // 2))
    out["batch"] = {"n": int(len(Rb)), "fk3_s": _spread(b3), "fk4_s": _spread(b4),
                    "ratio": _spread([a / b for a, b in zip(b3, b4, strict=True)])}
    g = out["poses"]["generic"]
    out.update({
        "fk3_s": g["fk3_s"]["median"], "fk4_s": g["fk4_s"]["median"],
        "ratio": g["ratio"]["median"],
        "paper_fk3_ms": PAPER_MS["fk3"], "paper_fk4_ms_upper": PAPER_MS["fk4"],
        "paper_ratio": PAPER_MS["fk3"] / PAPER_MS["fk4"],
        "generic_euler_deg": GENERIC_EULER_DEG,
        "load_average": {"before": load_before, "after": _load()},
        "machine": machine_description(),
    })
    return out
