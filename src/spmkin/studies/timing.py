"""Per-call time of the 3-sensor FKM (all assembly modes) and of the 4-sensor closed form,
measured in the same run at the singular central pose and at a generic pose (paper section 5:
"< 1 ms" against "100 ms").

Each figure is the mean time of one call over a batch of repeated calls; ``rounds`` batches
give a spread (min, median, max), and the ratio's interval pairs the extreme rounds.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from ..bench import machine_description
from ..design import Design
from ..forward import forward_kinematics
from ..inverse import inverse_kinematics
from ..redundant import forward_kinematics_redundant
from ..rotations import rotation_from_euler

PAPER_MS = {"fk3": 100.0, "fk4": 1.0}
#: The generic pose timed (ZXZ, deg): inside the task cone, away from every singularity.
GENERIC_EULER_DEG = (150.0, 45.0, 60.0)


def call_times(fn, budget_s: float = 0.4, rounds: int = 7) -> list[float]:
    """Mean time of one call (s) in each of ``rounds`` batches of calls."""
    fn()
    t0 = time.perf_counter()
    fn()
    one = max(time.perf_counter() - t0, 1e-7)
    calls = max(1, int(budget_s / rounds / one))
    out = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        out.append((time.perf_counter() - t0) / calls)
    return out


def _spread(v: list[float]) -> dict:
    return {"median": statistics.median(v), "min": min(v), "max": max(v)}


def run_timing(design: Design, budget_s: float = 0.5) -> dict:
    """Times at the singular central pose (phi = 50 deg) and at a generic pose."""
    poses = {"singular": design.central_rotation(50 * math.pi / 180),
             "generic": rotation_from_euler(*np.radians(GENERIC_EULER_DEG))}
    out: dict = {"poses": {}}
    for name, R in poses.items():
        ik = inverse_kinematics(design, R)
        t1, t3a = np.asarray(ik.theta1), float(ik.theta3[0])
        fk3 = call_times(lambda: forward_kinematics(design, t1), budget_s / 4)
        fk4 = call_times(lambda: forward_kinematics_redundant(design, t1, "theta3A", t3a),
                         budget_s / 4)
        s3, s4 = _spread(fk3), _spread(fk4)
        out["poses"][name] = {
            "fk3_s": s3, "fk4_s": s4,
            "ratio": {"median": s3["median"] / s4["median"], "min": s3["min"] / s4["max"],
                      "max": s3["max"] / s4["min"]},
        }
    g = out["poses"]["generic"]
    out.update({
        "fk3_s": g["fk3_s"]["median"], "fk4_s": g["fk4_s"]["median"],
        "ratio": g["ratio"]["median"],
        "paper_fk3_ms": PAPER_MS["fk3"], "paper_fk4_ms_upper": PAPER_MS["fk4"],
        "paper_ratio": PAPER_MS["fk3"] / PAPER_MS["fk4"],
        "generic_euler_deg": GENERIC_EULER_DEG,
        "machine": machine_description(),
    })
    return out
