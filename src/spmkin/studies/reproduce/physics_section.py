"""The report's section "Physics simulation (MuJoCo)": the paper's singular-trajectory
experiment (section 5, Fig. 6b) in a physics simulation of the design
(:mod:`spmkin.studies.physics`, MuJoCo driven by its motors), when that study and MuJoCo are
available; else the section says, in words, that it could not run and why, and the Fig. 6b
claims stay decided by the kinematic simulation of section 4. Either way a simulation:
the verdict tier of those claims is at best *consistent in simulation*.
"""

from __future__ import annotations

import math

import numpy as np

from .sections import Context

HEADING = "Physics simulation (MuJoCo)"


def _load():
    """``(run_physics, figure_physics)``, or the reason they cannot be used."""
    try:
        from ..physics import figure_physics, run_physics  # type: ignore[import-not-found]
    except ImportError as exc:  # the study or MuJoCo (its optional extra) is missing
        return None, f"the physics study could not be loaded ({exc})"
    return (run_physics, figure_physics), ""


def physics(ctx: Context) -> None:
    """The physics-simulation section, or a paragraph saying why there is none.

    Examples
    --------
    >>> from spmkin.studies.reproduce.sections import _smoke_context
    >>> ctx = _smoke_context()
    >>> physics(ctx)
    >>> "available" in ctx.summary["physics"]
    True
    """
    b, o = ctx.body, ctx.options
    b.heading(HEADING)
    funcs, reason = _load()
    if funcs is None:
        b.para("This build has no physics simulation of the experiment: "
               f"{reason}. The paper's Fig. 6b claims are therefore decided on the kinematic "
               "simulation of section 4 alone, and stay at **consistent in simulation**.")
        ctx.summary["physics"] = {"available": False, "reason": reason}
        return
    run_physics, figure_physics = funcs
    ctx.say("physics simulation (MuJoCo)")
    duration = 0.5 if o.n <= 300 else 2.0
    try:
        study = run_physics(ctx.design, seed=o.seed, duration=duration, sigma=o.sigma)
    except Exception as exc:  # a design MuJoCo cannot build, a missing extra: say so
        reason = f"the physics simulation could not run on {ctx.design.name} ({exc})"
        b.para(f"No physics simulation in this run: {reason}. The Fig. 6b claims stay at "
               "**consistent in simulation**, decided by the kinematic simulation of "
               "section 4.")
        ctx.summary["physics"] = {"available": False, "reason": reason}
        return
    b.para("The kinematic sweep of section 4 reads its sensors from spmkin's own inverse "
           "kinematics, so the platform follows the commanded path by construction. Here "
           "the design's MJCF model is **driven by its motors** in MuJoCo (a physics "
           "simulation, not the paper's device): the platform goes where inertia, gravity, "
           "the payload and the servos' compliance take it, and may change assembly mode "
           "at the singularity, which no kinematic simulation can show. Every estimator "
           f"reads the simulated joints with sigma = {math.degrees(o.sigma):.3g} deg noise "
           f"and is compared with MuJoCo's true orientation ({duration:g} s per scenario).")
    rows = []
    record = {}
    for name, sc in study.scenarios.items():
        dep = ("follows the command" if sc.departs_index is None else
               f"leaves it at t = {sc.t[sc.departs_index]:.3f} s")
        for tr in sc.estimators.values():
            ok = np.isfinite(tr.error)
            med = float(np.degrees(np.median(tr.error[ok]))) if ok.any() else math.nan
            first = tr.first_failure()
            rows.append([name, "changes mode" if sc.mode_changed else "keeps its mode", dep,
                         tr.label, f"{med:.4f}" if ok.any() else "no estimate",
                         f"{math.degrees(tr.max_error()):.4f}" if ok.any() else "no estimate",
                         "never" if first is None else f"t = {sc.t[first]:.3f} s"])
        record[name] = {"mode_changed": sc.mode_changed,
                        "departs_index": sc.departs_index,
                        "max_error_deg": {k: math.degrees(tr.max_error())
                                          for k, tr in sc.estimators.items()}}
    b.table(["scenario", "mechanism", "against the commanded path", "estimator",
             "median error (deg)", "max error (deg)", "first error > 1 deg"], rows,
            caption="The physics simulation of the singular trajectory: per scenario (gravity, "
                    "payload) whether the simulated mechanism changes assembly mode and "
                    "leaves the commanded path, and each estimator's error against MuJoCo's "
                    "truth.")
    ctx.fig(lambda: figure_physics(study), "physics",
            "Physics simulation (MuJoCo) of the paper's Fig. 6b experiment: commanded and "
            "true phi with each estimator's (left) and each estimator's error against the "
            "simulated truth (right), one row per scenario. A simulation of the "
            "reconstructed design, not the paper's measurement.")
    ctx.summary["physics"] = {"available": True, "scenarios": record,
                              "seconds": float(study.seconds)}
