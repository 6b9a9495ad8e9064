"""Per-call time of the 3-sensor FKM (all assembly modes) and of the 4-sensor closed form,
measured in the same run (paper section 5: "< 1 ms" against "100 ms")."""

from __future__ import annotations

from ..bench import latency, machine_description, sample_workspace
from ..design import Design
from ..forward import forward_kinematics
from ..redundant import forward_kinematics_redundant

PAPER_MS = {"fk3": 100.0, "fk4": 1.0}


def run_timing(design: Design, budget_s: float = 0.5) -> dict:
    _, t1, _, t3 = sample_workspace(design, 16, seed=7)
    t3a = float(t3[0, 0])
    fk3 = latency(lambda: forward_kinematics(design, t1[0]), budget_s)
    fk4 = latency(lambda: forward_kinematics_redundant(design, t1[0], "theta3A", t3a), budget_s)
    return {
        "fk3_s": fk3,
        "fk4_s": fk4,
        "ratio": fk3 / fk4,
        "paper_fk3_ms": PAPER_MS["fk3"],
        "paper_fk4_ms_upper": PAPER_MS["fk4"],
        "machine": machine_description(),
        "fk4_below_1ms": fk4 < 1e-3,
        "speedup_vs_paper_fk3": PAPER_MS["fk3"] * 1e-3 / fk3,
    }
