"""Records and where they go: CSV (with a header) or JSON lines, to a text stream and/or UDP.

A record is one :class:`Record` per input line. ``unreachable`` and ``bad-input`` records
carry no orientation: their angle, quaternion and sigma fields are empty (CSV) or null
(JSON); an unreadable ``t`` is empty / null too.
"""

from __future__ import annotations

import json
import math
import socket
from typing import NamedTuple

import numpy as np

from ..status import Status

FIELDS = ("t", "psi", "theta", "phi", "qw", "qx", "qy", "qz", "sigma_deg", "status", "error")
#: The statuses a record can have (labels of :class:`spmkin.status.Status`).
STATUSES = tuple(Status(c).label for c in (Status.OK, Status.NEAR_SINGULAR, Status.GLITCH,
                                           Status.INCONSISTENT, Status.UNREACHABLE,
                                           Status.BAD_INPUT))
_LABELS = {int(c): c.label for c in Status}
BAD_INPUT = Status.BAD_INPUT.label
_NAN = math.nan


class Record(NamedTuple):
    """One output record: ``t`` (the input's, s), the ZXZ Euler angles ``psi, theta, phi``
    (deg), the scalar-first quaternion ``qw..qz``, the 1-sigma uncertainty ``sigma_deg``
    (NaN where there is no orientation), ``status`` (a label of :data:`STATUSES`) and
    ``error`` ("" when ok)."""

    t: float
    psi: float
    theta: float
    phi: float
    qw: float
    qx: float
    qy: float
    qz: float
    sigma_deg: float
    status: str
    error: str


def bad_record(t: float, message: str) -> Record:
    """The record of a line that could not be read."""
    return Record(float(t), _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, BAD_INPUT, message)


def solved_records(ts, solved) -> list[Record]:
    """Records of solved samples (times ``ts`` (n,), a :class:`.solver.Solved`)."""
    from ..rotations import euler_quaternion_fast

    R = solved.R
    n = len(ts)
    good = np.isfinite(R).all(axis=(-2, -1))
    if good.all():
        euler, quat = euler_quaternion_fast(R)
    else:
        euler = np.full((n, 3), np.nan)
        quat = np.full((n, 4), np.nan)
        if good.any():
            euler[good], quat[good] = euler_quaternion_fast(R[good])
    rows = np.column_stack([np.asarray(ts, float), np.degrees(euler), quat,
                            np.degrees(solved.sigma)]).tolist()
    labels = [_LABELS[c] for c in solved.status.tolist()]
    return [Record(*row, label, err)
            for row, label, err in zip(rows, labels, solved.error, strict=True)]


class RecordWriter:
    """Writes records as CSV (with a header) or JSON lines, to a text stream and/or as one
    UDP datagram per record to ``udp`` (host, port); a datagram that cannot be sent is
    counted in ``dropped``, never an exception."""

    def __init__(self, fmt: str, stream=None, udp: tuple[str, int] | None = None):
        if fmt not in ("csv", "jsonl"):
            raise ValueError(f"expected format csv or jsonl, got {fmt!r}")
        self.fmt = fmt
        self.stream = stream
        self.udp = udp
        self.dropped = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM) if udp else None
        if fmt == "csv" and stream is not None:
            stream.write(",".join(FIELDS) + "\n")
            stream.flush()

    def write(self, records: list[Record]) -> None:
        lines = [self.format(r) for r in records]
        if self.sock is not None:
            for line in lines:
                try:
                    self.sock.sendto(line.encode(), self.udp)
                except OSError:
                    self.dropped += 1
        if self.stream is not None:
            self.stream.write("".join(line + "\n" for line in lines))
            self.stream.flush()

    # 16 significant digits: within an ulp of the double, and faster than repr
    _CSV_NUMBERS = ",".join(["%.16g"] * 9)

    def format(self, r: Record) -> str:
        """One record as a line (no newline)."""
        if self.fmt == "jsonl":
            obj = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                   for k, v in zip(FIELDS, r, strict=True)}
            return json.dumps(obj)
        if all(map(math.isfinite, r[:9])) and _plain(r.error):
            return f"{self._CSV_NUMBERS % r[:9]},{r.status},{r.error}"
        return ",".join([*(f"{v:.16g}" if math.isfinite(v) else "" for v in r[:9]),
                         r.status, _csv_text(r.error)])

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()


def _plain(text: str) -> bool:
    return not any(c in text for c in ',"\n\r')


def _csv_text(text: str) -> str:
    """A CSV cell (RFC 4180 quoting when needed)."""
    if _plain(text):
        return text
    return '"' + text.replace('"', '""') + '"'
