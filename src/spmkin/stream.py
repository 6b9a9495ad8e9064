"""``spmkin stream``: joint-encoder samples in, platform orientations out, one record per sample.

Input: CSV lines (``t,theta1A,...`` in degrees, header optional) or JSON lines, on standard
input, from a file, from UDP datagrams, or replayed from a log at a given rate. Output: CSV or
JSON lines with ``t, psi, theta, phi`` (deg), the unit quaternion ``qw, qx, qy, qz``, the
1-sigma orientation uncertainty ``sigma_deg``, a ``status`` (ok, near-singular, glitch,
unreachable, bad-input) and an ``error`` text when the status is not ok.

Samples are processed in the order read, in micro-batches of whatever has arrived: one line at
a time at a device's pace (low latency), thousands at a time from a file (high throughput).
Every record is written before the next read; memory does not grow with the stream (latency
statistics are kept in a fixed histogram).
"""

from __future__ import annotations

import bisect
import gc
import json
import math
import os
import select
import signal
import socket
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from .design import Design
from .errors import InputError
from .sensors import ACTUATED, ALL_SENSORS

FIELDS = ("t", "psi", "theta", "phi", "qw", "qx", "qy", "qz", "sigma_deg", "status", "error")
OK, NEAR_SINGULAR, GLITCH, UNREACHABLE, BAD_INPUT = (
    "ok", "near-singular", "glitch", "unreachable", "bad-input")
#: Readings beyond this magnitude (deg) are out of range for an angle sensor.
MAX_ABS_DEG = 360.0


class BadInput(Exception):
    """A line that cannot be read as a sample; the message says which field."""


# ------------------------------------------------------------------ parsing
class LineParser:
    """Reads sample lines: CSV (with or without a header) or JSON objects.

    Without a header a CSV line is ``t`` then the sensors in the order given; a line with
    exactly as many numbers as sensors has no ``t`` (the sample index is used).
    """

    def __init__(self, sensors: Sequence[str]):
        self.sensors = tuple(sensors)
        self.columns: dict[str, int] | None = None
        self.count = 0

    def parse(self, line: str) -> tuple[float, np.ndarray]:
        """(t, readings in degrees (m,)); raises BadInput."""
        index = self.count
        self.count += 1
        text = line.strip()
        if text.startswith("{"):
            return self._json(text, index)
        cells = [c.strip() for c in text.split(",")]
        if self.columns is None and index == 0 and not _is_number(cells[0]):
            missing = [s for s in self.sensors if s not in cells]
            if missing:
                raise BadInput(f"header lacks column(s) {', '.join(missing)}")
            self.columns = {name: i for i, name in enumerate(cells)}
            raise _Header
        if self.columns is not None:
            t_cell = cells[self.columns["t"]] if "t" in self.columns and \
                self.columns["t"] < len(cells) else str(index)
            values = []
            for s in self.sensors:
                i = self.columns[s]
                values.append(_number(cells[i] if i < len(cells) else "", s))
            return _number(t_cell, "t"), _check_range(np.array(values), self.sensors)
        if len(cells) == len(self.sensors):
            t, rest = float(index), cells
        elif len(cells) == len(self.sensors) + 1:
            t, rest = _number(cells[0], "t"), cells[1:]
        else:
            raise BadInput(f"expected {len(self.sensors) + 1} fields (t, "
                           f"{', '.join(self.sensors)}), got {len(cells)}")
        values = np.array([_number(c, s) for c, s in zip(rest, self.sensors, strict=True)])
        return t, _check_range(values, self.sensors)

    def parse_many(self, lines: list[str]) -> tuple[np.ndarray, np.ndarray] | None:
        """Fast path for a batch of well-formed CSV lines: (t (n,), readings (n, m)) or None
        when any line needs the line-by-line path (header, JSON, a bad field)."""
        if self.count == 0 or not lines or lines[0].lstrip().startswith("{"):
            return None
        try:
            if len(lines) == 1:  # the device's pace: plain floats are cheaper than numpy
                cells = [float(x) for x in lines[0].split(",")]
                if not all(map(math.isfinite, cells)):
                    return None
                table = np.array([cells])
            else:
                table = np.array([ln.split(",") for ln in lines], dtype=float)
                if table.ndim != 2 or not np.isfinite(table).all():
                    return None
        except ValueError:
            return None
        m = len(self.sensors)
        n = table.shape[0]
        if self.columns is not None:
            if table.shape[1] != len(self.columns):
                return None
            cols = [self.columns[s] for s in self.sensors]
            t = (table[:, self.columns["t"]] if "t" in self.columns
                 else np.arange(self.count, self.count + n, dtype=float))
            values = table[:, cols]
        elif table.shape[1] == m + 1:
            t, values = table[:, 0], table[:, 1:]
        elif table.shape[1] == m:
            t, values = np.arange(self.count, self.count + n, dtype=float), table
        else:
            return None
        if np.abs(values).max(initial=0.0) > MAX_ABS_DEG:
            return None
        self.count += n
        return t, values

    def _json(self, text: str, index: int) -> tuple[float, np.ndarray]:
        try:
            obj = json.loads(text)
        except json.JSONDecodeError as exc:
            raise BadInput(f"not valid JSON: {exc.msg}") from None
        if not isinstance(obj, dict):
            raise BadInput("a JSON line must be an object")
        t = obj.get("t", index)
        values = []
        for s in ("t",) + self.sensors:
            v = t if s == "t" else obj.get(s)
            if v is None:
                raise BadInput(f"missing field {s}")
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise BadInput(f"field {s} is not a number: {v!r}")
            if not math.isfinite(v):
                raise BadInput(f"field {s} is not finite: {v!r}")
            values.append(float(v))
        return values[0], _check_range(np.array(values[1:]), self.sensors)


class _Header(Exception):
    """The line was a CSV header (no record)."""


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _number(text: str, field: str) -> float:
    if not text:
        raise BadInput(f"field {field} is missing")
    try:
        v = float(text)
    except ValueError:
        raise BadInput(f"field {field} is not a number: {text!r}") from None
    if not math.isfinite(v):
        raise BadInput(f"field {field} is not finite: {text!r}")
    return v


def _check_range(values: np.ndarray, sensors) -> np.ndarray:
    bad = np.flatnonzero(np.abs(values) > MAX_ABS_DEG)
    if bad.size:
        i = int(bad[0])
        raise BadInput(f"field {sensors[i]} is out of range: {float(values[i])!r} deg "
                       f"(|value| > {MAX_ABS_DEG:g})")
    return values


# ------------------------------------------------------------------ solving
class StreamSolver:
    """Orientation of each sample, in order, keeping the previous estimate as the prior.

    With the three actuated sensors and at least one passive one: maximum likelihood started
    from the redundant closed form, a chi-square glitch test (the worst sensor is dropped and
    the sample re-estimated), and ``near-singular`` where the 1-sigma uncertainty exceeds
    ``near_singular`` times the sensor noise. Other sets: maximum likelihood started from the
    previous estimate (the actuated-only set picks the assembly mode nearest it).
    """

    def __init__(self, design: Design, sensors: Sequence[str], sigma: float,
                 near_singular: float = 10.0, alpha: float = 1e-4, initial=None):
        from scipy.stats import chi2

        for s in sensors:
            if s not in ALL_SENSORS:
                raise InputError(f"unknown sensor {s!r}")
        if len(set(sensors)) != len(sensors) or len(sensors) < 3:
            raise InputError(f"need three or more distinct sensors, got {list(sensors)}")
        self.design = design
        self.sensors = tuple(sensors)
        self.sigma = float(sigma)
        self.near_singular = near_singular
        self.closed_form = all(s in sensors for s in ACTUATED) and len(sensors) > 3
        self.threshold = float(chi2.ppf(1 - alpha, max(len(sensors) - 3, 1)))
        self.previous = None if initial is None else np.asarray(initial, float)
        if self.closed_form:
            from .fusion.mle import PreparedEstimator

            self.prepared = PreparedEstimator(design, self.sensors, self.sigma)

    def warm_up(self) -> None:
        """Load the compiled kernels before the first sample (first use costs ~0.3 s)."""
        from .inverse import inverse_kinematics

        R = self.design.central_rotation(0.5)
        ik = inverse_kinematics(self.design, R)
        if ik.ok:
            joints = np.degrees(ik.joints)
            previous = self.previous
            z = joints[[ALL_SENSORS.index(s) for s in self.sensors]][None, :]
            self.solve(z)
            self.records([0.0], z)  # the one-sample compiled path
            self.previous = previous

    def records(self, ts, readings_deg: np.ndarray) -> list[tuple]:
        """Output records (FIELDS order) for samples with times ts and readings (n, m) deg."""
        if self.closed_form and readings_deg.shape[0] == 1:
            return [self._record_one(float(ts[0]), np.radians(readings_deg[0]))]
        R, sig, status, error = self.solve(readings_deg)
        return records_for(ts, R, sig, status, error)

    def _record_one(self, t: float, z: np.ndarray) -> tuple:
        """The real-time path: one sample through one compiled call when all is well."""
        code, chi2, R, cov, euler, quat = self.prepared.solve_one(z, self.previous)
        if code != 0 or not chi2 <= self.threshold:
            R_b, sig_b, status_b, error_b = self.solve(np.degrees(z)[None, :])
            return records_for([t], R_b, sig_b, status_b, error_b)[0]
        sig = math.sqrt(cov[0, 0] + cov[1, 1] + cov[2, 2])
        self.previous = R
        status, error = OK, ""
        if not sig <= self.near_singular * self.sigma:
            status = NEAR_SINGULAR
            error = self._near_singular_error(sig)
        e = np.degrees(euler)
        return (t, float(e[0]), float(e[1]), float(e[2]), float(quat[0]), float(quat[1]),
                float(quat[2]), float(quat[3]), math.degrees(sig), status, error)

    def solve(self, readings_deg: np.ndarray):
        """Readings (n, m) in degrees -> R (n, 3, 3), sigma (n,) rad, status (n,), error (n,)."""
        from .fusion.mle import estimate

        z = np.radians(readings_deg)
        n = z.shape[0]
        status = [OK] * n
        error = [""] * n
        if self.closed_form:
            R, cov, chi2, code = self.prepared.solve(z)
            ok = code == 0
            trouble = np.flatnonzero(~ok | (chi2 > self.threshold))
            if trouble.size:
                R, cov, ok = R.copy(), cov.copy(), ok.copy()
            for i in trouble:
                near = R[i] if ok[i] else (self.previous if i == 0 else R[i - 1])
                fixed = self._drop_worst(z[i], near)
                if fixed is not None:
                    R[i], cov[i], dropped = fixed
                    status[i] = GLITCH
                    error[i] = f"sensor {dropped} inconsistent with the others (dropped)"
                    ok[i] = True
                elif ok[i]:
                    status[i] = GLITCH
                    error[i] = f"readings inconsistent with the noise (chi2 {chi2[i]:.3g})"
                    if len(self.sensors) < 5:
                        error[i] += "; a fifth sensor is needed to tell which one"
                else:
                    from .fusion.mle import _REASONS

                    status[i] = UNREACHABLE
                    error[i] = _REASONS.get(int(code[i]), "no orientation explains the readings")
        else:
            R = np.full((n, 3, 3), np.nan)
            cov = np.full((n, 3, 3), np.nan)
            ok = np.zeros(n, bool)
            for i in range(n):
                if self.previous is None:
                    status[i], error[i] = UNREACHABLE, "no prior orientation to start from"
                    continue
                est = estimate(self.design, dict(zip(self.sensors, z[i], strict=True)),
                               self.sigma, initial=self.previous)
                if est.ok:
                    R[i], cov[i], ok[i] = est.R, est.covariance, True
                    self.previous = est.R
                    if est.chi2 > self.threshold:
                        status[i] = GLITCH
                        error[i] = f"readings inconsistent with the noise (chi2 {est.chi2:.3g})"
                else:
                    status[i], error[i] = UNREACHABLE, str(est.reason)
        sig = np.sqrt(np.trace(cov, axis1=-2, axis2=-1))
        limit = self.near_singular * self.sigma
        for i in np.flatnonzero(ok & ~(sig <= limit)):
            if status[i] == OK:
                status[i] = NEAR_SINGULAR
                error[i] = self._near_singular_error(sig[i])
        if ok.any():
            self.previous = R[np.flatnonzero(ok)[-1]]
        return R, sig, status, error

    def _drop_worst(self, z: np.ndarray, near):
        """Re-estimate without each sensor in turn (started at ``near``); the best fit, if it
        passes the chi-square test: (R, covariance, dropped sensor) or None."""
        from .fusion.tracker import best_without_one

        if near is None or not np.isfinite(near).all():
            return None
        best, dropped = best_without_one(self.design, dict(zip(self.sensors, z, strict=True)),
                                         self.sigma, near)
        if best is None or best.chi2 > self.threshold:
            return None
        return best.R, best.covariance, dropped

    def _near_singular_error(self, sig: float) -> str:
        return (f"uncertainty {math.degrees(sig):.3g} deg is over {self.near_singular:g} x "
                "the sensor noise")


# ------------------------------------------------------------------ output
class RecordWriter:
    """Writes records as CSV (with a header) or JSON lines, to a text stream or UDP."""

    def __init__(self, fmt: str, stream=None, udp: tuple[str, int] | None = None):
        self.fmt = fmt
        self.stream = stream
        self.udp = udp
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM) if udp else None
        if fmt == "csv" and stream is not None:
            stream.write(",".join(FIELDS) + "\n")

    def write(self, records: list[tuple]) -> None:
        lines = [self._format(r) for r in records]
        if self.sock is not None:
            for line in lines:
                self.sock.sendto(line.encode(), self.udp)
        if self.stream is not None:
            self.stream.write("".join(line + "\n" for line in lines))
            self.stream.flush()

    # 16 significant digits: within an ulp of the double, and twice as fast as repr here
    _CSV_NUMBERS = ",".join(["%.16g"] * 9)

    def _format(self, r: tuple) -> str:
        if self.fmt == "csv" and all(map(math.isfinite, r[:9])) and "," not in r[10] \
                and '"' not in r[10]:
            return f"{self._CSV_NUMBERS % r[:9]},{r[9]},{r[10]}"
        if self.fmt == "jsonl":
            obj = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                   for k, v in zip(FIELDS, r, strict=True)}
            return json.dumps(obj)
        return ",".join(_csv_cell(v) for v in r)

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()


def _csv_cell(v) -> str:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    text = str(v)
    return f'"{text}"' if ("," in text or '"' in text) else text


def records_for(ts, R, sig, status, error) -> list[tuple]:
    """Output tuples (FIELDS order) for solved samples."""
    from .rotations import euler_quaternion_fast

    n = len(ts)
    good = np.isfinite(R).all(axis=(-2, -1))
    euler = np.full((n, 3), np.nan)
    quat = np.full((n, 4), np.nan)
    if good.all():
        euler, quat = euler_quaternion_fast(R)
    elif good.any():
        euler[good], quat[good] = euler_quaternion_fast(R[good])
    rows = np.column_stack([np.asarray(ts, float), np.degrees(euler), quat,
                            np.degrees(sig)]).tolist()
    return [(*rows[i], status[i], error[i]) for i in range(n)]


def _line_time(line: str, index: int) -> float:
    """The t of a bad line when it can be read (first CSV field or JSON "t"), else its index."""
    text = line.strip()
    try:
        if text.startswith("{"):
            t = json.loads(text).get("t", index)
        else:
            t = text.split(",")[0]
        t = float(t)
        return t if math.isfinite(t) else float(index)
    except (ValueError, TypeError, AttributeError, json.JSONDecodeError):
        return float(index)


def bad_record(t, message: str) -> tuple:
    nan = math.nan
    return (float(t), nan, nan, nan, nan, nan, nan, nan, nan, BAD_INPUT, message)


# ------------------------------------------------------------------ latency
class LatencyHistogram:
    """Per-sample latency in a fixed log-spaced histogram (flat memory for any stream)."""

    EDGES = np.logspace(-7, 1, 801)  # 0.1 us .. 10 s

    def __init__(self):
        self.counts = np.zeros(self.EDGES.size + 1, np.int64)
        self.maximum = 0.0
        self.n = 0

    _EDGE_LIST = EDGES.tolist()

    def add(self, seconds: float, count: int = 1) -> None:
        self.counts[bisect.bisect_left(self._EDGE_LIST, seconds)] += count
        self.maximum = max(self.maximum, seconds)
        self.n += count

    def quantile(self, q: float) -> float:
        if self.n == 0:
            return math.nan
        k = np.searchsorted(np.cumsum(self.counts), q * self.n)
        return float(self.EDGES[min(k, self.EDGES.size - 1)])

    def summary(self) -> dict:
        return {"samples": self.n, "p50_us": self.quantile(0.5) * 1e6,
                "p99_us": self.quantile(0.99) * 1e6, "max_us": self.maximum * 1e6}


# ------------------------------------------------------------------ sources
class _Stop(Exception):
    """SIGINT or SIGTERM: flush and stop."""


def fd_batches(fd: int, max_bytes: int = 1 << 16, busy_poll: bool = False
               ) -> Iterator[tuple[list[str], float]]:
    """Complete lines as they arrive on a file descriptor, with the time they were read.

    ``busy_poll`` spins on a non-blocking read instead of sleeping in the kernel: it keeps a
    core busy, and the process hot, for the lowest latency at a device's pace.
    """
    pending = b""
    if busy_poll:
        os.set_blocking(fd, False)
    while True:
        try:
            chunk = os.read(fd, max_bytes)
        except BlockingIOError:
            continue
        now = time.perf_counter()
        if not chunk:
            if pending.strip():
                yield [pending.decode("utf-8", "replace")], now
            return
        pending += chunk
        *lines, pending = pending.split(b"\n")
        if lines:
            yield [ln.decode("utf-8", "replace") for ln in lines], now


def udp_batches(host: str, port: int, idle_timeout: float | None, busy_poll: bool = False
                ) -> Iterator[tuple[list[str], float]]:
    """Lines of the datagrams received on host:port (each datagram one or more lines);
    ``busy_poll`` as in :func:`fd_batches`."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)  # absorb bursts
    sock.bind((host, port))
    print(f"spmkin stream: listening on {host}:{sock.getsockname()[1]}", file=sys.stderr,
          flush=True)
    flags = socket.MSG_DONTWAIT
    try:
        while True:
            if busy_poll:  # spin on a non-blocking receive; each datagram as it comes
                last = time.monotonic()
                while True:
                    try:
                        data = sock.recv(65536, flags)
                        break
                    except BlockingIOError:
                        if idle_timeout is not None and time.monotonic() - last > idle_timeout:
                            return
                yield data.decode("utf-8", "replace").splitlines(), time.perf_counter()
                continue
            ready, _, _ = select.select([sock], [], [], idle_timeout)
            if not ready:
                return
            now = time.perf_counter()
            lines = []
            try:  # everything that has arrived, as one batch
                while True:
                    lines += sock.recv(65536, flags).decode("utf-8", "replace").splitlines()
            except BlockingIOError:
                pass
            yield lines, now
    finally:
        sock.close()


def replay_batches(path: str, rate: float | None, sensors
                   ) -> Iterator[tuple[list[str], float]]:
    """A recorded log, line by line, at its original pace (from its t column, seconds) or
    at ``rate`` samples per second."""
    with open(path) as fh:
        lines = [ln for ln in fh.read().splitlines() if ln.strip()]
    parser = LineParser(sensors)
    start = time.perf_counter()
    t0 = None
    for i, line in enumerate(lines):
        if rate:
            due = start + i / rate
        else:
            try:
                t, _ = parser.parse(line)
            except (_Header, BadInput):
                t = None
            if t is None:
                due = time.perf_counter()
            else:
                t0 = t if t0 is None else t0
                due = start + (t - t0)
        while (wait := due - time.perf_counter()) > 0:
            time.sleep(min(wait, 0.01) if wait > 2e-3 else 0)
        yield [line], time.perf_counter()


# ------------------------------------------------------------------ the loop
@dataclass
class StreamStats:
    samples: int = 0
    bad: int = 0
    seconds: float = 0.0


def run_stream(batches: Iterator[tuple[list[str], float]], parser: LineParser,
               solver: StreamSolver, writer: RecordWriter, latency: LatencyHistogram
               ) -> StreamStats:
    """Process batches of lines until the source ends or a stop signal; every record is
    written (in input order) before the next batch is read."""
    stats = StreamStats()
    t_start = time.perf_counter()
    try:
        for lines, t_read in batches:
            lines = [ln for ln in lines if ln.strip()]
            fast = parser.parse_many(lines)
            if fast is not None:
                records_fast = solver.records(fast[0], fast[1])
                writer.write(records_fast)
                stats.samples += len(records_fast)
                latency.add(time.perf_counter() - t_read, len(records_fast))
                continue
            records: list[tuple | None] = []
            good_t, good_v, slots = [], [], []
            for line in lines:
                if not line.strip():
                    continue
                try:
                    t, values = parser.parse(line)
                except _Header:
                    continue
                except BadInput as exc:
                    records.append(bad_record(_line_time(line, parser.count - 1), str(exc)))
                    stats.bad += 1
                    continue
                slots.append(len(records))
                records.append(None)
                good_t.append(t)
                good_v.append(values)
            if slots:
                for slot, rec in zip(slots, solver.records(good_t, np.array(good_v)),
                                     strict=True):
                    records[slot] = rec
            if records:
                writer.write(records)  # type: ignore[arg-type]
                stats.samples += len(records)
                latency.add(time.perf_counter() - t_read, len(records))
    except _Stop:
        pass
    stats.seconds = time.perf_counter() - t_start
    return stats


def install_stop_handlers() -> None:
    def stop(signum, frame):
        raise _Stop

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)


def parse_address(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit():
        raise InputError(f"expected HOST:PORT, got {text!r}")
    return host, int(port)


def cmd_stream(args) -> int:
    design = Design.from_spec(args.design)
    sensors = [s.strip() for s in args.sensors.split(",") if s.strip()]
    solver = StreamSolver(design, sensors, math.radians(args.sigma_deg),
                          near_singular=args.near_singular,
                          initial=None if args.initial is None else _initial(args.initial))
    parser = LineParser(sensors)
    out = open(args.output, "w") if args.output else (None if args.udp_out else sys.stdout)
    writer = RecordWriter(args.format, out, parse_address(args.udp_out) if args.udp_out
                          else None)
    latency = LatencyHistogram()
    solver.warm_up()
    # long-lived objects out of the collector's way, and fewer collections: shorter pauses
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 50, 100)
    install_stop_handlers()
    if args.stats and not args.udp:
        print("spmkin stream: ready", file=sys.stderr, flush=True)
    try:
        if args.replay:
            batches = replay_batches(args.replay, args.rate, sensors)
        elif args.udp:
            host, port = parse_address(args.udp)
            batches = udp_batches(host, port, args.idle_timeout, args.busy_poll)
        elif args.input and args.input != "-":
            fh = open(args.input, "rb")
            batches = fd_batches(fh.fileno())
        else:
            batches = fd_batches(sys.stdin.fileno(), busy_poll=args.busy_poll)
        stats = run_stream(batches, parser, solver, writer, latency)
    finally:
        writer.close()
        if out is not None and out is not sys.stdout:
            out.close()
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if args.stats:
        s = latency.summary()
        peak_mb = _peak_memory_mb()
        print(f"spmkin stream: {stats.samples} records ({stats.bad} bad input) in "
              f"{stats.seconds:.3f} s; latency read->write p50 {s['p50_us']:.1f} us, p99 "
              f"{s['p99_us']:.1f} us, max {s['max_us']:.1f} us; peak memory {peak_mb:.1f} MB",
              file=sys.stderr)
    return 0


def _peak_memory_mb() -> float:
    """Peak resident memory of this process image (MB): VmHWM on Linux (reset at exec,
    unlike ru_maxrss, which a forked child inherits from its parent)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _initial(euler_deg) -> np.ndarray:
    from .rotations import rotation_from_euler

    return rotation_from_euler(*np.radians(euler_deg))


def add_command(sub, design_help: str) -> None:
    p = sub.add_parser("stream", help="sensor samples in, orientations out (1 kHz and more)")
    p.add_argument("input", nargs="?", default="-", help="input file ('-' or none: stdin)")
    p.add_argument("--design", default="haptic", help=design_help)
    p.add_argument("--sensors", default="theta1A,theta1B,theta1C,theta3A",
                   help="comma-separated sensor names, in the input's column order")
    p.add_argument("--sigma-deg", type=float, default=0.04, help="sensor noise (deg)")
    p.add_argument("--format", choices=("csv", "jsonl"), default="csv")
    p.add_argument("-o", "--output", help="output file (default stdout)")
    p.add_argument("--udp", metavar="HOST:PORT", help="read datagrams on this local address")
    p.add_argument("--udp-out", metavar="HOST:PORT", help="send each record as a datagram")
    p.add_argument("--idle-timeout", type=float, default=None,
                   help="with --udp: stop after this many seconds without data")
    p.add_argument("--replay", metavar="LOG", help="replay a recorded log")
    p.add_argument("--rate", type=float, help="with --replay: samples per second "
                   "(default: the log's own pace, from its t column in seconds)")
    p.add_argument("--near-singular", type=float, default=10.0,
                   help="flag samples whose uncertainty exceeds this many sensor sigmas")
    p.add_argument("--initial", type=float, nargs=3, metavar=("PSI", "THETA", "PHI"),
                   help="starting orientation (deg), needed without a passive sensor")
    p.add_argument("--stats", action="store_true", help="print latency statistics at the end")
    p.add_argument("--busy-poll", action="store_true",
                   help="spin instead of sleeping between samples (a busy core, lower latency)")
    p.set_defaults(func=cmd_stream)
