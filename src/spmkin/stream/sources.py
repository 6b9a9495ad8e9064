"""Where lines come from: a file descriptor (stdin, a pipe, a file), UDP datagrams, or a
recorded log replayed at its pace. Every source yields ``(lines, t_read)``: the complete
lines read (bytes, split on ``b"\\n"`` only) and the ``perf_counter`` time they were read.

Memory stays bounded whatever arrives: a line longer than
:data:`~spmkin.stream.parse.MAX_LINE_BYTES` is kept as its first ``MAX_LINE_BYTES + 1`` bytes
(the parser makes it one bad-input record) and the rest of it is skipped as it arrives.
"""

from __future__ import annotations

import math
import os
import select
import socket
import sys
import time
from collections.abc import Iterator

from .parse import MAX_LINE_BYTES, BadLine, LineParser

Batches = Iterator[tuple[list[bytes], float]]


class LineSplitter:
    """Complete lines out of a byte stream that arrives in pieces, with bounded memory.

    Examples
    --------
    >>> s = LineSplitter()
    >>> s.feed(b"1,2\\r\\n3"), s.feed(b",4\\n"), s.finish()
    ([b'1,2\\r'], [b'3,4'], [])
    """

    def __init__(self, cap: int = MAX_LINE_BYTES):
        self.cap = cap
        self.pending = b""
        self.overlong: bytes | None = None  # the head of a line being skipped

    def feed(self, chunk: bytes) -> list[bytes]:
        """The complete lines of ``chunk`` (with what was pending), an overlong line cut to the cap
        and marked by a NUL.

        Examples
        --------
        >>> s = LineSplitter(cap=8)
        >>> s.feed(b"0,1,2\\n0,1,2,3,4,5,6")  # the second line is already over the cap
        [b'0,1,2']
        >>> s.feed(b"\\n1,2\\n")  # an overlong line: its head and a NUL, cap + 1 bytes
        [b'0,1,2,3,\\x00', b'1,2']
        >>> s.feed(b" " * 20), s.feed(b"0,1,2\\n")  # blanks, then a sample, in one line:
        ([], [b'        \\x00'])
        """
        if self.overlong is not None:
            cut = chunk.find(b"\n")
            if cut < 0:
                return []
            lines = [self.overlong]
            self.overlong = None
            chunk = chunk[cut + 1:]
        else:
            lines = []
        parts = (self.pending + chunk).split(b"\n")
        self.pending = parts.pop()
        if len(self.pending) > self.cap:
            # cap + 1 bytes, so the parser reports the line as too long; ended by a NUL so
            # that a head of blanks is not taken for a blank line (which has no record)
            self.overlong = self.pending[: self.cap] + b"\x00"
            self.pending = b""
        lines += parts
        return lines

    def finish(self) -> list[bytes]:
        """The last line when the input does not end with a newline.

        Examples
        --------
        >>> s = LineSplitter()
        >>> s.feed(b"1,2\\n3,4")
        [b'1,2']
        >>> s.finish(), s.finish()
        ([b'3,4'], [])
        """
        last = self.overlong if self.overlong is not None else self.pending
        self.pending, self.overlong = b"", None
        return [last] if last else []


def fd_batches(fd: int, max_bytes: int = 1 << 16, busy_poll: bool = False) -> Batches:
    """Complete lines as they arrive on a file descriptor, with the time they were read.

    ``busy_poll`` spins on a non-blocking read instead of sleeping in the kernel: it keeps a
    core busy, and the process hot, for the lowest latency at a device's pace.

    Examples
    --------
    >>> r, w = os.pipe()
    >>> _ = os.write(w, b"0,1,2,3\\n0.1,1,2,3")
    >>> os.close(w)
    >>> [lines for lines, _ in fd_batches(r)]
    [[b'0,1,2,3'], [b'0.1,1,2,3']]
    >>> os.close(r)
    """
    split = LineSplitter()
    if busy_poll:
        os.set_blocking(fd, False)
    while True:
        try:
            chunk = os.read(fd, max_bytes)
        except BlockingIOError:
            continue
        now = time.perf_counter()
        if not chunk:
            last = split.finish()
            if last:
                yield last, now
            return
        lines = split.feed(chunk)
        if lines:
            yield lines, now


def datagram_lines(data: bytes) -> list[bytes]:
    """The lines of one datagram (split on ``b"\\n"``; a final newline ends the last line).

    Examples
    --------
    >>> datagram_lines(b"1,2\\x0b3\\r\\n4\\n")
    [b'1,2\\x0b3\\r', b'4']
    """
    lines = data.split(b"\n")
    if lines and not lines[-1]:
        lines.pop()
    return lines


def bind_udp(host: str, port: int) -> socket.socket:
    """A UDP socket bound to host:port (OSError when the address is in use or invalid).

    Examples
    --------
    >>> sock = bind_udp("127.0.0.1", 0)  # port 0: any free port
    >>> sock.getsockname()[0]
    '127.0.0.1'
    >>> sock.close()
    """
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)  # absorb bursts
        sock.bind((host, port))
    except BaseException:
        sock.close()
        raise
    return sock


def udp_batches(sock: socket.socket, idle_timeout: float | None, busy_poll: bool = False
                ) -> Batches:
    """Lines of the datagrams received on a bound socket (each datagram one or more lines);
    stops after ``idle_timeout`` seconds without data; ``busy_poll`` as in
    :func:`fd_batches`.

    Examples
    --------
    >>> rx = bind_udp("127.0.0.1", 0)
    >>> tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    >>> _ = tx.sendto(b"0,1,2,3\\n0.1,1,2,3", rx.getsockname())
    >>> [lines for lines, _ in udp_batches(rx, idle_timeout=0.2)]
    [[b'0,1,2,3', b'0.1,1,2,3']]
    >>> tx.close(); rx.close()
    """
    host, port = sock.getsockname()[:2]
    print(f"spmkin stream: listening on {host}:{port}", file=sys.stderr, flush=True)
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
                yield datagram_lines(data), time.perf_counter()
                continue
            ready, _, _ = select.select([sock], [], [], idle_timeout)
            if not ready:
                return
            now = time.perf_counter()
            lines: list[bytes] = []
            try:  # everything that has arrived, as one batch
                while len(lines) < 100_000:
                    lines += datagram_lines(sock.recv(65536, flags))
            except BlockingIOError:
                pass
            yield lines, now
    finally:
        sock.close()


def capped_lines(fh, cap: int = MAX_LINE_BYTES) -> Iterator[bytes]:
    """The lines of a binary file, each cut to ``cap + 1`` bytes (flat memory).

    Examples
    --------
    >>> import io
    >>> list(capped_lines(io.BytesIO(b"1,2\\n" + b"9" * 20 + b"\\n3,4"), cap=5))
    [b'1,2', b'999999', b'3,4']
    """
    while True:
        line = fh.readline(cap + 1)
        if not line:
            return
        if line.endswith(b"\n"):
            yield line[:-1]
            continue
        if len(line) > cap:  # skip the rest of an overlong line
            while (more := fh.readline(1 << 16)) and not more.endswith(b"\n"):
                pass
        yield line


#: The longest pause (s) of a replay at the log's own pace: a longer gap in its t column (a
#: pause in the recording, or t in another unit) is replayed as this long, and noted.
MAX_REPLAY_GAP = 1.0


def replay_batches(fh, rate: float | None, sensors, on_gap=None,
                   max_gap: float = MAX_REPLAY_GAP) -> Batches:
    """A recorded log (binary file), line by line, at ``rate`` samples per second or, without
    a rate, at its original pace (from its t column, seconds; a line without a readable t is
    sent at once). At its own pace, a step of t longer than ``max_gap`` seconds is replayed
    as ``max_gap`` (the log is not waited for silently): ``on_gap(line, step)`` is called at
    the first such step (``line`` counts from 1).

    Examples
    --------
    >>> import io
    >>> log = io.BytesIO(b"t,theta1A,theta1B,theta1C\\n0,1,2,3\\n0.01,1,2,3\\n")
    >>> [lines for lines, _ in replay_batches(log, rate=1000.0, sensors=("theta1A", "theta1B",
    ...                                                                 "theta1C"))]
    [[b't,theta1A,theta1B,theta1C'], [b'0,1,2,3'], [b'0.01,1,2,3']]
    >>> gap = io.BytesIO(b"0,1,2,3\\n1e6,1,2,3\\n")
    >>> got = []
    >>> _ = list(replay_batches(gap, None, ("theta1A", "theta1B", "theta1C"),
    ...                         on_gap=lambda line, step: got.append((line, step)),
    ...                         max_gap=0.01))
    >>> got
    [(2, 1000000.0)]
    """
    timing = LineParser(sensors)
    start = time.perf_counter()
    t0 = None
    t_prev = None
    noted = False
    for i, line in enumerate(capped_lines(fh)):
        if rate:
            due = start + i / rate
        else:
            try:
                got = timing.parse_line(line)
                t = got[0] if got is not None else math.nan
            except BadLine:
                t = math.nan
            if not math.isfinite(t):
                due = time.perf_counter()
            else:
                t0 = t if t0 is None else t0
                if t_prev is not None and t - t_prev > max_gap:
                    if on_gap is not None and not noted:
                        on_gap(i + 1, t - t_prev)
                    noted = True
                    start -= (t - t_prev) - max_gap  # the rest of the log moves up
                t_prev = t
                due = start + (t - t0)
        while (wait := due - time.perf_counter()) > 0:
            time.sleep(min(wait, 0.01) if wait > 2e-3 else 0)
        yield [line], time.perf_counter()
