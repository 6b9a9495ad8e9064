"""The stream's loop: read a batch, parse it, solve it, write its records, in input order.

Every record of a batch is written before the next read. A stop signal (SIGINT, SIGTERM)
that arrives while the loop waits for input ends it at once; one that arrives while a batch
is processed ends it after that batch is written (no record is ever cut in half).

Throughput from a file (issue 20; ``run_stream`` in-process, CPU time, best of 3, 2-core
znver3 shared, load 3-5; haptic, theta1A-C and theta3A, 100,000 lines of 17-digit ``repr``
cells; ``numpy.loadtxt`` of the same file timed alongside, 5.7-6.4e5 lines/s): the bench's
smooth 1 kHz motion (``bench.tracker_motion``, 0.04 deg noise) 9.4e4-1.0e5 -> 1.9-2.0e5
samples/s, 0.15 -> 0.32 x loadtxt; random workspace poses (every sample a jump, re-acquired
by the global search) 5.3e4 -> 7.0-7.2e4/s, 0.09 -> 0.12 x. Per smooth sample about 5.1 us:
the tracker's kernel 4.3 (its global search on 6.7 % of the samples over half of it, see
:mod:`spmkin._kernels.track`), parsing 0.5, the records 0.6 (``%.16g``) and their angles 0.3,
Python around the kernels 0.5.
"""

from __future__ import annotations

import bisect
import math
import signal
import time
from dataclasses import dataclass

import numpy as np

from ..status import Status
from .parse import LineParser, clip
from .render import StreamRenderer
from .sinks import RecordBatch, RecordWriter, solved_table, table_width
from .solver import UNREACHABLE, Solved, StreamSolver
from .sources import Batches

BAD_INPUT = int(Status.BAD_INPUT)


class LatencyHistogram:
    """Per-sample latency in a fixed log-spaced histogram (flat memory for any stream).

    Examples
    --------
    >>> h = LatencyHistogram()
    >>> h.add(2e-5, count=3)
    >>> h.summary()["samples"]
    3
    """

    EDGES = np.logspace(-7, 1, 801)  # 0.1 us .. 10 s
    _EDGE_LIST = EDGES.tolist()

    def __init__(self):
        self.counts = np.zeros(self.EDGES.size + 1, np.int64)
        self.maximum = 0.0
        self.n = 0

    def add(self, seconds: float, count: int = 1) -> None:
        """add.

        Examples
        --------
        >>> h = LatencyHistogram()
        >>> h.add(1.5e-5)
        >>> h.add(3e-5, count=2)
        >>> h.n, round(h.maximum * 1e6, 3)
        (3, 30.0)
        """
        self.counts[bisect.bisect_left(self._EDGE_LIST, seconds)] += count
        self.maximum = max(self.maximum, seconds)
        self.n += count

    def quantile(self, q: float) -> float:
        """quantile.

        Examples
        --------
        >>> h = LatencyHistogram()
        >>> for s in (1e-5, 2e-5, 4e-5, 1e-3):
        ...     h.add(s)
        >>> round(h.quantile(0.5) * 1e6, 1)  # an edge of the log-spaced bins, 2.3 % apart
        20.4
        >>> import math; math.isnan(LatencyHistogram().quantile(0.5))
        True
        """
        if self.n == 0:
            return math.nan
        k = np.searchsorted(np.cumsum(self.counts), q * self.n)
        return float(self.EDGES[min(k, self.EDGES.size - 1)])

    def summary(self) -> dict:
        """summary.

        Examples
        --------
        >>> h = LatencyHistogram()
        >>> h.add(1e-4, count=10)
        >>> {k: round(v, 1) for k, v in h.summary().items()}
        {'samples': 10, 'p50_us': 100.0, 'p99_us': 100.0, 'max_us': 100.0}
        """
        return {"samples": self.n, "p50_us": self.quantile(0.5) * 1e6,
                "p99_us": self.quantile(0.99) * 1e6, "max_us": self.maximum * 1e6}


@dataclass
class StreamStats:
    """StreamStats.

    Examples
    --------
    >>> stats = StreamStats()
    >>> stats.samples += 5
    >>> stats
    StreamStats(samples=5, bad=0, seconds=0.0)
    """
    samples: int = 0
    bad: int = 0
    seconds: float = 0.0


class _Stop(Exception):
    """SIGINT or SIGTERM while waiting for input: stop."""


class StopGuard:
    """Turns SIGINT / SIGTERM into an orderly stop: an exception while ``waiting`` (to leave a
    blocking read), a flag otherwise (checked after each batch).

    Examples
    --------
    >>> guard = StopGuard()
    >>> guard.install()
    >>> guard._handler(signal.SIGTERM, None)  # what a SIGTERM does outside a blocking read
    >>> guard.requested
    True
    >>> StopGuard.uninstall()
    """

    def __init__(self):
        self.waiting = False
        self.requested = False

    def _handler(self, signum, frame):
        self.requested = True
        if self.waiting:
            raise _Stop

    def install(self) -> None:
        """install.

        Examples
        --------
        >>> guard = StopGuard()
        >>> guard.install()
        >>> signal.getsignal(signal.SIGTERM) == guard._handler
        True
        >>> StopGuard.uninstall()
        """
        signal.signal(signal.SIGTERM, self._handler)
        signal.signal(signal.SIGINT, self._handler)

    @staticmethod
    def uninstall() -> None:
        """uninstall.

        Examples
        --------
        >>> StopGuard().install()
        >>> StopGuard.uninstall()
        >>> signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
        True
        """
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)


def process_lines(lines: list[bytes], parser: LineParser, solver: StreamSolver,
                  render: StreamRenderer | None = None) -> tuple[RecordBatch, int]:
    """The records of a batch of lines (one per non-blank, non-header line, in order) and
    the number of bad-input records among them; with ``render`` (``--render``), each record's
    motor torques and render status in ``RecordBatch.render``.

    Examples
    --------
    >>> from spmkin import Design, inverse_kinematics
    >>> d = Design.preset("haptic")
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> j = np.degrees(inverse_kinematics(d, d.central_rotation(0.5)).joints)[[0, 1, 2, 6]]
    >>> lines = [b"t," + ",".join(sensors).encode(), b"0.1," + ",".join(map(str, j)).encode(),
    ...          b"0.2,1,2,x,4"]
    >>> records, bad = process_lines(lines, LineParser(sensors),
    ...                              StreamSolver(d, sensors, np.radians(0.04)))
    >>> [r.status for r in records.records()], bad
    (['ok', 'bad-input'], 1)
    """
    if render is not None:
        return _rendered(lines, parser, solver, render)
    batch = parser.parse_batch(lines)
    width = table_width(solver)
    if batch.rows.size == batch.n:  # every line a sample (the fast path)
        if batch.n == 0:
            return RecordBatch(np.empty((0, width)), np.empty(0, np.int8), []), 0
        solved = _solve_safely(solver, batch.values)
        return RecordBatch(solved_table(batch.t, solved), solved.status, solved.error), 0
    table = np.full((batch.n, width), np.nan)
    status = np.full(batch.n, BAD_INPUT, np.int8)
    error = [""] * batch.n
    if batch.rows.size:
        solved = _solve_safely(solver, batch.values)
        table[batch.rows] = solved_table(batch.t, solved)
        status[batch.rows] = solved.status
        for pos, e in zip(batch.rows.tolist(), solved.error, strict=True):
            error[pos] = e
    for pos, t, message in batch.bad:
        table[pos, 0] = t
        error[pos] = message
    return RecordBatch(table, status, error), len(batch.bad)


def _rendered(lines, parser, solver, render: StreamRenderer) -> tuple[RecordBatch, int]:
    """process_lines with the render columns: the tracker's orientation of every record (NaN
    where none) goes to ``render``."""
    batch = parser.parse_batch(lines)
    width = table_width(solver)
    table = np.full((batch.n, width), np.nan)
    status = np.full(batch.n, BAD_INPUT, np.int8)
    error = [""] * batch.n
    R = np.full((batch.n, 3, 3), np.nan)
    if batch.rows.size:
        solved = _solve_safely(solver, batch.values)
        table[batch.rows] = solved_table(batch.t, solved)
        status[batch.rows] = solved.status
        R[batch.rows] = solved.R
        for pos, e in zip(batch.rows.tolist(), solved.error, strict=True):
            error[pos] = e
    for pos, t, message in batch.bad:
        table[pos, 0] = t
        error[pos] = message
    return (RecordBatch(table, status, error, render=render.apply(table[:, 0], R, status)),
            len(batch.bad))


def _solve_safely(solver: StreamSolver, values: np.ndarray) -> Solved:
    """solver.solve, and if it raises (a bug, not the input's fault: readings are checked
    finite and in range), each sample alone, a failing one ``unreachable`` with the error."""
    try:
        return solver.solve(values)
    except Exception:  # noqa: BLE001 - the stream must go on
        parts = []
        for i in range(values.shape[0]):
            try:
                parts.append(solver.solve(values[i:i + 1]))
            except Exception as exc:  # noqa: BLE001
                parts.append(Solved(np.full((1, 3, 3), np.nan), np.full(1, np.nan),
                                    np.full(1, UNREACHABLE, np.int8),
                                    [clip(f"solver error: {type(exc).__name__}: {exc}")],
                                    cov=np.full((1, 3, 3), np.nan)))
        return Solved(np.concatenate([p.R for p in parts]),
                      np.concatenate([p.sigma for p in parts]),
                      np.concatenate([p.status for p in parts]),
                      [e for p in parts for e in p.error],
                      yaw=(np.concatenate([p.yaw if p.yaw is not None else np.full(1, np.nan)
                                           for p in parts]) if solver.unwrap else None),
                      cov=(np.concatenate([p.cov if p.cov is not None else _NO_COV
                                           for p in parts]) if solver.covariance else None))


_NO_COV = np.full((1, 3, 3), math.nan)


def run_stream(batches: Batches, parser: LineParser, solver: StreamSolver,
               writer: RecordWriter, latency: LatencyHistogram,
               guard: StopGuard | None = None, render: StreamRenderer | None = None
               ) -> StreamStats:
    """Process batches of lines until the source ends or a stop is requested; every record
    is written (in input order) before the next batch is read; ``render`` adds the motor
    torques of each record (:mod:`.render`).

    Examples
    --------
    >>> import io, time
    >>> from spmkin import Design
    >>> d = Design.preset("haptic")
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> out = io.BytesIO()
    >>> batches = [([b"0.1,0,0,0,0", b"0.2,1,2,x,4"], time.perf_counter())]
    >>> stats = run_stream(batches, LineParser(sensors), StreamSolver(d, sensors, 1e-3),
    ...                    RecordWriter("csv", out), LatencyHistogram())
    >>> stats.samples, stats.bad, len(out.getvalue().splitlines())  # the header and 2 records
    (2, 1, 3)
    """
    stats = StreamStats()
    guard = guard or StopGuard()
    t_start = time.perf_counter()
    it = iter(batches)
    try:
        while not guard.requested:
            guard.waiting = True
            if guard.requested:
                break
            try:
                lines, t_read = next(it)
            except StopIteration:
                break
            finally:
                guard.waiting = False
            records, bad = process_lines(lines, parser, solver, render)
            if records.n:
                writer.write(records)
                stats.samples += records.n
                stats.bad += bad
                latency.add(time.perf_counter() - t_read, records.n)
    except _Stop:
        pass
    finally:
        close = getattr(it, "close", None)
        if close is not None:
            close()
    stats.seconds = time.perf_counter() - t_start
    return stats
