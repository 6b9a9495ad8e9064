"""Self-calibration of an SPM from its redundant sensors: the as-built geometry and encoder
offsets identified from the device's own readings (bundle adjustment), experiment design,
simulated devices and logs, and reports. The ``calibrate`` / ``simulate-log`` commands live in
:mod:`spmkin.cli.calibration`.

The names below are loaded on first use (the solver needs ``scipy.stats``, which the
command line's start-up should not pay for).
"""

from __future__ import annotations

import importlib

_WHERE = {
    "ALL_PARAMETERS": "model", "GROUPS": "model", "Chart": "model",
    "resolve_parameters": "model", "PosePlan": "plan", "calibration_poses": "plan",
    "write_report": "report", "AsBuilt": "simulate", "Log": "simulate",
    "device_frames": "simulate", "perturbed": "simulate", "random_poses": "simulate",
    "simulate_log": "simulate", "Calibration": "solve", "Direction": "solve",
    "ParameterRow": "solve", "calibrate": "solve", "information": "solve",
    "AsBuiltStudy": "study", "as_built_study": "study", "campaign": "study",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_WHERE))
