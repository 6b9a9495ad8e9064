"""Records and where they go: CSV (with a header) or JSON lines, to a text stream and/or UDP.

A record is one :class:`Record` per input line. ``unreachable``, ``unobservable``,
``not-converged``, ``no-start`` and ``bad-input`` records carry no orientation: their angle,
quaternion and sigma fields are empty (CSV) or null (JSON); an unreadable ``t`` is empty /
null too.

Numbers are written with 16 significant digits (C's ``%.16g``), except ``t``: it is the
input's time and reads back to exactly the float parsed from the input line, in every format
(``%.16g`` when that reads back, else the 17 digits that do; JSON's numbers are Python's
shortest round-trip ``repr``).
"""

from __future__ import annotations

import io
import json
import math
import socket
from typing import NamedTuple

import numpy as np

from ..errors import InputError
from ..rotations import euler_quaternion_fast, rotation_from_quaternion, rpy_from_rotation
from ..status import Status
from ._compiled import ROW_BYTES, csv_rows
from .render import RENDER_FIELDS

FIELDS = ("t", "psi", "theta", "phi", "qw", "qx", "qy", "qz", "sigma_deg", "status", "error")
#: The extra field of ``--unwrap``: the continuous rotation about the symmetry axis (deg).
YAW_FIELD = "yaw_deg"
#: The extra fields of ``--covariance``: the six unique entries of the 3x3 covariance (rad^2)
#: of the orientation error in {B}, in the order of the row-major upper triangle of
#: ``sensor_msgs/Imu.orientation_covariance`` (about x, y, z).
COV_FIELDS = ("cov_xx", "cov_xy", "cov_xz", "cov_yy", "cov_yz", "cov_zz")
#: Index of each entry of :data:`COV_FIELDS` in a row-major 3x3 matrix.
COV_INDEX = (0, 1, 2, 4, 5, 8)
#: The orientation columns of each ``--orientation`` (angles in deg; rpy extrinsic ``xyz``,
#: the ROS roll-pitch-yaw; quaternions canonical, w >= 0; the matrix row by row).
ORIENTATIONS = {
    "zxz-deg": ("psi", "theta", "phi"),
    "rpy-deg": ("roll", "pitch", "yaw"),
    "quat-wxyz": ("qw", "qx", "qy", "qz"),
    "quat-xyzw": ("qx", "qy", "qz", "qw"),
    "matrix": tuple(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)),
}
#: The statuses a record can have (labels of :class:`spmkin.status.Status`).
STATUSES = tuple(Status(c).label for c in (Status.OK, Status.NEAR_SINGULAR, Status.GLITCH,
                                           Status.INCONSISTENT, Status.UNREACHABLE,
                                           Status.BAD_INPUT, Status.UNOBSERVABLE,
                                           Status.NOT_CONVERGED, Status.NO_START))
_LABELS = {int(c): c.label for c in Status}
_CODES = {c.label: int(c) for c in Status}
BAD_INPUT = Status.BAD_INPUT.label
_NAN = math.nan
#: Exact powers of ten 10^0 .. 10^22 (the test of :func:`t_round_trips`).
_POW10 = np.array([float(10**k) for k in range(23)])


def t_text(t: float) -> str:
    """The CSV text of a time ``t``: ``%.16g`` when it reads back to exactly ``t``, else the
    17 significant digits that do; empty for NaN.

    Examples
    --------
    >>> t_text(0.001), t_text(100.0), t_text(0.1 + 0.2)
    ('0.001', '100', '0.30000000000000004')
    >>> float(t_text(1765000000.1234567)) == 1765000000.1234567
    True
    >>> t_text(float("nan"))
    ''
    """
    if not math.isfinite(t):
        return ""
    text = f"{t:.16g}"
    return text if float(text) == t else f"{t:.17g}"


def t_round_trips(t: np.ndarray) -> np.ndarray:
    """For each time of ``t`` (n,): whether its ``%.16g`` text reads back to exactly it (True
    for NaN and infinities, which are not written as numbers).

    A vectorized proof for most values (a decimal of at most 16 digits that rounds to ``t``
    exists, so the nearest one, ``%.16g``, does too); the rest are checked one by one.

    Examples
    --------
    >>> t_round_trips(np.array([0.001, 0.1 + 0.2, 1e300, np.nan])).tolist()
    [True, False, True, True]
    """
    t = np.asarray(t, dtype=float)
    a = np.abs(t)
    ok = ~np.isfinite(a) | (a == 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = 15 - np.floor(np.log10(np.where(ok, 1.0, a)))
    fast = ~ok & (k >= 0) & (k <= 22)
    if fast.any():
        scale = _POW10[k[fast].astype(np.int64)]
        m = np.rint(a[fast] * scale)
        ok[fast] = (m < 1e16) & (m / scale == a[fast])
    for i in np.flatnonzero(~ok).tolist():
        v = float(t[i])
        ok[i] = float(f"{v:.16g}") == v
    return ok


class Record(NamedTuple):
    """One output record: ``t`` (the input's, s), the ZXZ Euler angles ``psi, theta, phi``
    (deg), the scalar-first quaternion ``qw..qz``, the 1-sigma uncertainty ``sigma_deg``
    (NaN where there is no orientation), ``status`` (a label of :data:`STATUSES`) and
    ``error`` ("" when ok).

    Examples
    --------
    >>> r = bad_record(0.5, "field theta1A is missing")
    >>> r.t, r.status, r.error, math.isnan(r.psi)
    (0.5, 'bad-input', 'field theta1A is missing', True)
    """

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
    yaw_deg: float = _NAN  #: with ``--unwrap`` only: the unwrapped yaw (deg)
    cov_xx: float = _NAN  #: with ``--covariance`` only: the covariance (rad^2), in {B}
    cov_xy: float = _NAN
    cov_xz: float = _NAN
    cov_yy: float = _NAN
    cov_yz: float = _NAN
    cov_zz: float = _NAN


def bad_record(t: float, message: str) -> Record:
    """The record of a line that could not be read.

    Examples
    --------
    >>> RecordWriter("csv").format(bad_record(1.25, "not valid UTF-8 (byte 3)"))
    '1.25,,,,,,,,,bad-input,not valid UTF-8 (byte 3)'
    """
    return Record(float(t), _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, BAD_INPUT, message)


class RecordBatch(NamedTuple):
    """The records of a batch, column-wise: ``table`` (n, 9) the numbers of :data:`FIELDS`
    (``t`` .. ``sigma_deg``, NaN where empty), ``status`` (n,) int8 codes of
    :class:`spmkin.status.Status`, ``error`` (n,) texts. ``batch.records()`` gives the
    :class:`Record` of each line.

    Examples
    --------
    >>> batch = RecordBatch(np.zeros((2, 9)), np.array([0, 7], np.int8), ["", "unreadable"])
    >>> [(r.status, r.error) for r in batch.records()]
    [('ok', ''), ('bad-input', 'unreadable')]
    """

    table: np.ndarray
    status: np.ndarray
    error: list[str]
    #: with ``--render`` only: (n, 4) ``tau_A, tau_B, tau_C`` (N m) and the render status code
    render: np.ndarray | None = None

    @property
    def n(self) -> int:
        """n.

        Examples
        --------
        >>> RecordBatch(np.zeros((3, 9)), np.zeros(3, np.int8), [""] * 3).n
        3
        """
        return self.table.shape[0]

    def records(self) -> list[Record]:
        """records.

        Examples
        --------
        >>> batch = RecordBatch(np.ones((1, 9)), np.zeros(1, np.int8), [""])
        >>> batch.records()[0].qw, batch.records()[0].status
        (1.0, 'ok')
        """
        new = tuple.__new__
        return [new(Record, (*row[:9], _LABELS[c], e, *row[9:]) if len(row) > 9 else
                    (*row, _LABELS[c], e, _NAN))
                for row, c, e in zip(self.table.tolist(), self.status.tolist(), self.error,
                                     strict=True)]


def solved_table(ts, solved) -> np.ndarray:
    """The numbers (n, 9) of solved samples: t, Euler angles (deg), quaternion, sigma (deg);
    (n, 10) with the unwrapped yaw (deg) last when the solver unwraps.

    Examples
    --------
    >>> from spmkin import Design, inverse_kinematics
    >>> from spmkin.stream import StreamSolver
    >>> d = Design.preset("haptic")
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> j = np.degrees(inverse_kinematics(d, d.central_rotation(0.5)).joints)[[0, 1, 2, 6]]
    >>> table = solved_table(np.array([0.25]), StreamSolver(d, sensors, 1e-3).solve(j[None]))
    >>> table.shape, float(table[0, 0]), round(float(np.linalg.norm(table[0, 4:8])), 12)
    ((1, 9), 0.25, 1.0)
    """
    if solved.cov is not None:  # (n, 16): the yaw column (NaN without unwrap), then the six
        base = solved_table(ts, solved._replace(cov=None))
        if base.shape[1] == 9:
            base = np.column_stack([base, np.full(len(ts), np.nan)])
        six = np.asarray(solved.cov, dtype=float).reshape(-1, 9)[:, list(COV_INDEX)]
        return np.column_stack([base, six])
    if solved.yaw is not None:
        return np.column_stack([solved_table(ts, solved._replace(yaw=None)),
                                np.degrees(solved.yaw)])

    R = solved.R
    n = len(ts)
    if n == 1 and solved.euler is not None:  # the one-sample path: one small array
        return np.array([[ts[0], *np.degrees(solved.euler[0]).tolist(), *solved.quat[0].tolist(),
                          *np.degrees(solved.sigma).tolist()]])
    good = np.isfinite(R).all(axis=(-2, -1))
    table = np.empty((n, 9))
    table[:, 0] = ts
    table[:, 8] = np.degrees(solved.sigma)
    if solved.euler is not None:
        table[:, 1:4] = np.degrees(solved.euler)
        table[:, 4:8] = solved.quat
    elif good.all():
        euler, quat = euler_quaternion_fast(R)
        table[:, 1:4] = np.degrees(euler)
        table[:, 4:8] = quat
    else:
        table[:, 1:8] = np.nan
        if good.any():
            euler, quat = euler_quaternion_fast(R[good])
            table[good, 1:4] = np.degrees(euler)
            table[good, 4:8] = quat
    return table


def table_width(solver) -> int:
    """The columns of a record table: 9, 10 with the unwrapped yaw, 16 with the covariance
    (the yaw column then always present, NaN without ``unwrap``).

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.stream import StreamSolver
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> table_width(StreamSolver(Design.preset("haptic"), sensors, 1e-3, covariance=True))
    16
    """
    if getattr(solver, "covariance", False):
        return 16
    return 10 if getattr(solver, "unwrap", False) else 9


def orientation_columns(table: np.ndarray, orientation: str) -> np.ndarray:
    """The columns (n, k) of ``orientation`` (a key of :data:`ORIENTATIONS`) from a record
    table (its quaternion, columns 4-7); NaN where the record has no orientation.

    Examples
    --------
    >>> table = np.zeros((1, 9))
    >>> table[0, 4:8] = [np.cos(0.25), 0.0, 0.0, np.sin(0.25)]  # 0.5 rad about z
    >>> orientation_columns(table, "rpy-deg").round(9).tolist()
    [[0.0, 0.0, 28.647889757]]
    >>> bool(orientation_columns(table, "quat-xyzw")[0, 3] == np.cos(0.25))
    True
    """
    if orientation not in ORIENTATIONS:
        raise InputError(f"Expected orientation as one of {', '.join(ORIENTATIONS)}, got "
                         f"{orientation!r}")
    if orientation == "zxz-deg":
        return table[:, 1:4]
    q = table[:, 4:8]
    if orientation == "quat-wxyz":
        return q
    if orientation == "quat-xyzw":
        return q[:, [1, 2, 3, 0]]
    width = len(ORIENTATIONS[orientation])
    out = np.full((table.shape[0], width), np.nan)
    good = np.isfinite(q).all(axis=1)
    if good.any():
        R = rotation_from_quaternion(q[good])
        out[good] = (np.degrees(rpy_from_rotation(R)) if orientation == "rpy-deg"
                     else R.reshape(-1, 9))
    return out


def solved_records(ts, solved) -> list[Record]:
    """Records of solved samples (times ``ts`` (n,), a :class:`.solver.Solved`).

    Examples
    --------
    >>> from spmkin import Design, inverse_kinematics
    >>> from spmkin.stream import StreamSolver
    >>> d = Design.preset("haptic")
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> j = np.degrees(inverse_kinematics(d, d.central_rotation(0.5)).joints)[[0, 1, 2, 6]]
    >>> (r,) = solved_records([0.25], StreamSolver(d, sensors, 1e-3).solve(j[None]))
    >>> r.t, round(r.phi, 6), r.status
    (0.25, 28.64789, 'ok')
    """
    return RecordBatch(solved_table(ts, solved), solved.status, solved.error).records()


_LABEL_BYTES = np.zeros((max(_LABELS) + 1, 16), np.uint8)
_LABEL_LEN = np.zeros(max(_LABELS) + 1, np.int64)
for _code, _label in _LABELS.items():
    _LABEL_BYTES[_code, : len(_label)] = np.frombuffer(_label.encode(), np.uint8)
    _LABEL_LEN[_code] = len(_label)


class RecordWriter:
    """Writes records as CSV (with a header) or JSON lines, to a stream and/or as one UDP
    datagram per record to ``udp`` (host, port); a datagram that cannot be sent is counted
    in ``dropped``, never an exception. ``stream`` is a binary or a text stream.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> w = RecordWriter("jsonl", out)
    >>> w.write([bad_record(0.1, "field t is missing")])
    >>> out.getvalue()[:28]
    '{"t": 0.1, "psi": null, "the'
    """

    def __init__(self, fmt: str, stream=None, udp: tuple[str, int] | None = None,
                 unwrap: bool = False, orientation: str | None = None,
                 covariance: bool = False, render: bool = False):
        if fmt not in ("csv", "jsonl"):
            raise InputError(f"expected format csv or jsonl, got {fmt!r}")
        if orientation is not None and orientation not in ORIENTATIONS:
            raise InputError(f"Expected orientation as one of {', '.join(ORIENTATIONS)}, got "
                             f"{orientation!r}")
        self.fmt = fmt
        self.unwrap = unwrap
        self.orientation = orientation
        self.covariance = bool(covariance)
        self.render = bool(render)
        #: the default layout (the compiled CSV formatter) or the general one (Python)
        self.general = orientation is not None or self.covariance
        middle = FIELDS[1:8] if orientation is None else ORIENTATIONS[orientation]
        self.fields = (("t", *middle, "sigma_deg", "status", "error")
                       + ((YAW_FIELD,) if unwrap else ()) + (COV_FIELDS if covariance else ())
                       + (RENDER_FIELDS if self.render else ()))
        self.stream = stream
        self.udp = udp
        self.dropped = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM) if udp else None
        if fmt == "csv" and stream is not None:
            self._emit((",".join(self.fields) + "\n").encode())

    def _emit(self, data: bytes) -> None:
        out = self.stream
        if isinstance(out, io.TextIOBase):
            if hasattr(out, "buffer"):
                out.flush()
                out = out.buffer
            else:
                out.write(data.decode())
                out.flush()
                return
        out.write(data)
        out.flush()

    def write(self, records: RecordBatch | list[Record]) -> None:
        """Write the records (a :class:`RecordBatch` or a list of :class:`Record`).

        Examples
        --------
        >>> import io
        >>> out = io.BytesIO()
        >>> w = RecordWriter("csv", out)
        >>> w.write(RecordBatch(np.ones((1, 9)), np.zeros(1, np.int8), [""]))
        >>> out.getvalue().decode().splitlines()[1]
        '1,1,1,1,1,1,1,1,1,ok,'
        """
        data = self.encode(records)
        if self.sock is not None:
            assert self.udp is not None  # the socket is only opened with an address
            for line in data.split(b"\n")[:-1]:
                try:
                    self.sock.sendto(line, self.udp)
                except OSError:
                    self.dropped += 1
        if self.stream is not None:
            self._emit(data)

    def warm_up(self) -> None:
        """Load the compiled formatter before the first record.

        Examples
        --------
        >>> w = RecordWriter("csv")
        >>> w.warm_up()  # the compiled CSV formatter is loaded now, not on the first record
        >>> batch = RecordBatch(np.full((4, 9), 0.5), np.zeros(4, np.int8), [""] * 4)
        >>> w.encode(batch).count(b"\\n")
        4
        """
        if self.fmt == "csv" and not self.general:
            self.encode(RecordBatch(np.ones((4, 9)), np.zeros(4, np.int8), [""] * 4))

    def encode(self, records: RecordBatch | list[Record]) -> bytes:
        """The records as lines (bytes, each ending in a newline).

        Examples
        --------
        >>> table = np.full((4, 9), 2.0)
        >>> table[:, 0] = [0.1, 0.2, 0.1 + 0.2, 0.4]  # t read back exactly: 0.30000000000000004
        >>> lines = RecordWriter("csv").encode(RecordBatch(table, np.zeros(4, np.int8), [""] * 4))
        >>> [line.split(b",")[0] for line in lines.splitlines()]
        [b'0.1', b'0.2', b'0.30000000000000004', b'0.4']
        """
        if self.render:
            if (self.fmt == "csv" and not self.general and isinstance(records, RecordBatch)
                    and not any("\n" in e or "\r" in e for e in records.error)):
                return _append_render(self._encode_plain(records), records)
            return self._encode_general(records)
        if self.general:
            return self._encode_general(records)
        return self._encode_plain(records)

    def _encode_plain(self, records: RecordBatch | list[Record]) -> bytes:
        """The default layout: the compiled CSV formatter for batches of 4 or more."""
        if not isinstance(records, RecordBatch):
            return "".join(self.format(r) + "\n" for r in records).encode()
        if self.fmt == "jsonl" or records.n < 4 or self.unwrap:  # Python's %.16g: same text
            return "".join(self.format(r) + "\n" for r in records.records()).encode()

        n = records.n
        has_error = np.array([bool(e) for e in records.error], dtype=bool)
        buf = np.empty(n * ROW_BYTES, np.uint8)
        ends = np.empty(n, np.int64)
        python = np.empty(n, bool)
        used = csv_rows(np.ascontiguousarray(records.table), _LABEL_BYTES, _LABEL_LEN,
                        records.status.astype(np.int64), has_error, buf, ends, python)
        data = buf[:used].tobytes()
        python |= ~t_round_trips(records.table[:, 0])  # a t that needs 17 digits: Python's
        fix = np.flatnonzero(has_error | python)
        if fix.size == 0:
            return data
        parts, prev = [], 0
        recs = None
        for i in fix.tolist():
            if python[i]:  # the whole row by Python (the compiled text of it, if any, left out)
                parts.append(data[prev:ends[i - 1] if i else 0])
                recs = recs or records.records()
                parts.append((self.format(recs[i]) + "\n").encode())
            else:
                parts.append(data[prev:ends[i]])
                parts.append((_csv_text(records.error[i]) + "\n").encode())
            prev = ends[i]
        parts.append(data[prev:])
        return b"".join(parts)

    def format(self, r: Record) -> str:
        """One record as a line (no newline).

        Examples
        --------
        >>> RecordWriter("csv").format(bad_record(0.5, 'a "quoted", text'))
        '0.5,,,,,,,,,bad-input,"a ""quoted"", text"'
        """
        if self.general:
            return self._encode_general([r]).decode()[:-1]
        if self.fmt == "jsonl":
            obj = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                   for k, v in zip(self.fields, r, strict=False)}
            return json.dumps(obj)
        yaw = ""
        if self.unwrap:
            yaw = "," + (f"{r.yaw_deg:.16g}" if math.isfinite(r.yaw_deg) else "")
        if all(map(math.isfinite, r[:9])) and _plain(r.error):
            return t_text(r.t) + self._ROW % r[1:11] + yaw
        return ",".join([t_text(r.t), *(f"{v:.16g}" if math.isfinite(v) else "" for v in r[1:9]),
                         r.status, _csv_text(r.error)]) + yaw

    _ROW = "," + ",".join(["%.16g"] * 8) + ",%s,%s"

    def _encode_general(self, records: RecordBatch | list[Record]) -> bytes:
        """Records in the chosen orientation columns, with the covariance when asked."""
        render = None
        if isinstance(records, RecordBatch):
            table, error = records.table, records.error
            labels = [_LABELS[c] for c in records.status.tolist()]
            render = records.render
        else:
            table = np.array([r[:9] + (r.yaw_deg,) + tuple(r[12:18]) for r in records],
                             dtype=float).reshape(-1, 16)
            error, labels = [r.error for r in records], [r.status for r in records]
        n = table.shape[0]
        if n == 0:
            return b""
        middle = (table[:, 1:8] if self.orientation is None
                  else orientation_columns(table, self.orientation))
        head = np.column_stack([table[:, 0], middle, table[:, 8]]).tolist()
        tail_cols = []
        if self.unwrap:
            tail_cols.append(table[:, 9:10] if table.shape[1] > 9 else np.full((n, 1), np.nan))
        if self.covariance:
            tail_cols.append(table[:, 10:16] if table.shape[1] >= 16
                             else np.full((n, 6), np.nan))
        tail = np.column_stack(tail_cols).tolist() if tail_cols else [[]] * n
        if self.render:  # the torques (N m), then the render status label
            if render is None:
                render = np.full((n, 4), np.nan)
                render[:, 3] = [_CODES[lab] for lab in labels]
            tau = render[:, :3].tolist()
            rlabels = [_LABELS[c] for c in render[:, 3].astype(np.int64).tolist()]
            tail = [[*x, *tq] for x, tq in zip(tail, tau, strict=True)]
        else:
            rlabels = [""] * n
        lines = []
        if self.fmt == "jsonl":
            for h, lab, e, x, rl in zip(head, labels, error, tail, rlabels, strict=True):
                values = [*h, lab, e, *x] + ([rl] if self.render else [])
                lines.append(json.dumps({k: (None if isinstance(v, float) and not
                                             math.isfinite(v) else v)
                                         for k, v in zip(self.fields, values, strict=True)}))
        else:
            for h, lab, e, x, rl in zip(head, labels, error, tail, rlabels, strict=True):
                cells = [t_text(h[0]), *(f"{v:.16g}" if math.isfinite(v) else "" for v in h[1:]),
                         lab, _csv_text(e),
                         *(f"{v:.16g}" if math.isfinite(v) else "" for v in x)]
                if self.render:
                    cells.append(rl)
                lines.append(",".join(cells))
        return ("\n".join(lines) + "\n").encode()

    def close(self) -> None:
        """close.

        Examples
        --------
        >>> w = RecordWriter("jsonl", udp=("127.0.0.1", 9))
        >>> w.write([bad_record(0.1, "x")])  # one datagram (to the discard port)
        >>> w.close()
        >>> w.sock.fileno()  # closed
        -1
        """
        if self.sock is not None:
            self.sock.close()


def _render_cells(records: RecordBatch) -> list[str]:
    """The CSV cells ``tau_A,tau_B,tau_C,render_status`` of each record."""
    render = records.render
    if render is None:
        return [",,," + _LABELS[c] for c in records.status.tolist()]
    return [",".join([*(f"{v:.16g}" if math.isfinite(v) else "" for v in row[:3]),
                      _LABELS[int(row[3])]]) for row in render.tolist()]


def _append_render(data: bytes, records: RecordBatch) -> bytes:
    """CSV lines (no newline inside a cell) with the render cells appended to each."""
    lines = data.split(b"\n")
    cells = _render_cells(records)
    assert len(lines) == len(cells) + 1
    return b"".join(line + b"," + c.encode() + b"\n"
                    for line, c in zip(lines, cells, strict=False))


def _plain(text: str) -> bool:
    return not text or not any(c in text for c in ',"\n\r')


def _csv_text(text: str) -> str:
    """A CSV cell (RFC 4180 quoting when needed)."""
    if _plain(text):
        return text
    return '"' + text.replace('"', '""') + '"'
