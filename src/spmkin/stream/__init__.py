"""``spmkin stream``: joint-encoder samples in, platform orientations out, one record per line.

Input: CSV lines (``t,theta1A,...`` in degrees, header optional) or JSON lines, on standard
input, from a file, from UDP datagrams, or replayed from a log at a given rate. Output: CSV or
JSON lines with ``t, psi, theta, phi`` (deg), the unit quaternion ``qw, qx, qy, qz``, the
1-sigma orientation uncertainty ``sigma_deg``, a ``status`` (ok, near-singular, glitch,
inconsistent, unreachable, bad-input) and an ``error`` text when the status is not ok.

Samples are processed in the order read, in micro-batches of whatever has arrived: one line at
a time at a device's pace (low latency), thousands at a time from a file (high throughput); a
line gives the same record either way. Every record is written before the next read; memory
does not grow with the stream (lines are capped, latency statistics live in a fixed
histogram).

Modules: :mod:`.parse` (lines -> readings), :mod:`.solver` (readings -> orientation and
verdict), :mod:`.sources` and :mod:`.sinks` (where lines come from and records go),
:mod:`.loop` (the loop); the command line is :mod:`spmkin.cli.stream`. ROS 2 messages in
MCAP files (the optional extra ``ros``, imported only when used): :mod:`.mcap` (JointState in,
Imu / QuaternionStamped and DiagnosticStatus out) and :mod:`.cdr` (their wire format).

With ``covariance=True`` (``--covariance``) the solver also gives the full 3x3 covariance and
the records carry its six unique entries ``cov_xx .. cov_zz`` (rad^2, in {B}); a writer's
``orientation`` (``--orientation``) picks the orientation columns (``zxz-deg``, ``rpy-deg``,
``quat-wxyz``, ``quat-xyzw``, ``matrix``).

With a render spec (``--render``, :mod:`.render`) each record also carries the motor torques
``tau_A, tau_B, tau_C`` (N m) of a haptic rendering at its orientation and a ``render_status``.
"""

from .._special import chi2_quantile
from .loop import LatencyHistogram, StopGuard, StreamStats, process_lines, run_stream
from .parse import MAX_ABS_DEG, MAX_ERROR_CHARS, MAX_LINE_BYTES, BadLine, LineParser, ParsedBatch
from .sinks import (
    FIELDS,
    STATUSES,
    Record,
    RecordBatch,
    RecordWriter,
    bad_record,
    solved_records,
    solved_table,
)
from .solver import Solved, StreamSolver
from .sources import LineSplitter, datagram_lines, fd_batches, replay_batches, udp_batches

__all__ = [
    "FIELDS", "MAX_ABS_DEG", "MAX_ERROR_CHARS", "MAX_LINE_BYTES", "STATUSES", "BadLine",
    "LatencyHistogram", "LineParser", "LineSplitter", "ParsedBatch", "Record", "RecordBatch",
    "RecordWriter",
    "Solved", "StopGuard", "StreamSolver", "StreamStats", "bad_record",
    "chi2_quantile", "datagram_lines", "fd_batches",
    "process_lines", "replay_batches", "run_stream", "solved_records", "solved_table",
    "udp_batches",
]
