"""``spmkin bench``: latency and throughput of the solvers against baselines run alongside.

Every figure is measured in the same run as its baseline, so the ratios hold on a noisy,
shared machine even when the absolute times wander. One module per part of the report:

- :mod:`.solvers`: IK, FK, the redundant closed form, the MLE and the velocity/torque maps
  against numpy/scipy baselines and numpy's ``einsum('nij,nj->ni')``;
- :mod:`.peak`: the machine's floating-point peak (numpy's matrix product, timed in the same
  run) and the fraction of it each batch kernel reaches;
- :mod:`.tracker`: ``Tracker.update`` and ``Tracker.run`` on a smooth 1 kHz motion;
- :mod:`.commands`: ``spmkin stream``, ``spmkin ik`` and ``spmkin fk`` as real subprocesses.

The cold start (an empty numba cache) is measured by :mod:`spmkin.warmup`.
"""

from __future__ import annotations

from .commands import (
    CLI_RATIO,
    HELP_S,
    STREAM_LOADTXT_RATIO,
    format_cli_report,
    format_stream_report,
    run_cli_bench,
    run_stream_bench,
)
from .solvers import (
    EINSUM_TARGETS,
    TARGETS,
    BenchRow,
    format_report,
    fsolve_forward_kinematics,
    least_squares_estimate,
    numpy_inverse_kinematics,
    run_bench,
    sample_workspace,
    statics_rows,
    write_json,
)
from .tracker import TRACKER_TARGETS, format_tracker_report, run_tracker_bench, tracker_motion

__all__ = ["CLI_RATIO", "EINSUM_TARGETS", "HELP_S", "STREAM_LOADTXT_RATIO", "TARGETS",
           "TRACKER_TARGETS", "BenchRow", "format_cli_report", "format_report",
           "format_stream_report", "format_tracker_report", "fsolve_forward_kinematics",
           "least_squares_estimate", "numpy_inverse_kinematics", "run_bench", "run_cli_bench",
           "run_stream_bench", "run_tracker_bench", "sample_workspace", "statics_rows",
           "tracker_motion", "write_json"]
