"""Reading sample lines: bytes in, (t, readings in degrees) or a bad-input message out.

A line is the bytes between two ``b"\\n"`` (a trailing ``b"\\r"`` is dropped), whatever the
source. A line is one of:

- blank (only spaces, tabs or ``\\r``): skipped, no record;
- the CSV header (a line none of whose cells is a number, before the first line read as a
  sample: blank and bad lines before it do not count): it names the columns, no record; a
  header that lacks a sensor or repeats a column raises :class:`HeaderError` (the stream
  stops: its rows would be misread);
- a CSV row: exactly as many fields as the header (without a header: ``t`` then the sensors
  in the order given, so ``1 + len(sensors)`` fields); numbers are read by Python's
  ``float`` on the raw bytes (ASCII only, and no ``_``: ``1_0`` is not a number);
- a JSON object (first non-space character ``{``): the fields ``t`` (optional) and one per
  sensor, extra keys ignored, no key repeated (``duplicate field NAME``).

Anything else, and any row with a missing, extra, empty, non-numeric, non-finite or out of
range (``|reading| > 360`` deg) field, invalid UTF-8, a line over :data:`MAX_LINE_BYTES`, a
JSON number too large for a double or JSON nested too deeply, is a :class:`BadLine` whose
message (at most :data:`MAX_ERROR_CHARS` characters) names the field. The ``t`` of a record is
the line's own ``t`` when it can be read, else NaN (never invented).

Batches of CSV rows take a fast path (one ``float`` per cell on the joined batch, numpy for
the checks) that accepts only lines the line-by-line path accepts and gives the same
numbers; any other line of the batch goes through the line-by-line path.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from itertools import repeat
from typing import NamedTuple

import numpy as np

from ..errors import InputError
from .csvio import parse_table

#: Longest line read (bytes); a longer one is a bad-input record (the rest of it is skipped).
MAX_LINE_BYTES = 1 << 16
#: Longest error text of a record (characters).
MAX_ERROR_CHARS = 200
#: Readings beyond this magnitude (deg) are out of range for an angle sensor.
MAX_ABS_DEG = 360.0
_SHOW = 40  # characters of an offending value quoted in a message


class BadLine(Exception):
    """A line that cannot be read as a sample: ``message`` names the field, ``t`` is the
    line's time when it could be read (else NaN).

    Examples
    --------
    >>> try:
    ...     LineParser(("theta1A", "theta1B", "theta1C")).parse_line(b"0.5,1,x,3")
    ... except BadLine as exc:
    ...     print(exc.t, "|", exc.message)
    0.5 | field theta1B is not a number: 'x'
    """

    def __init__(self, message: str, t: float = math.nan):
        super().__init__(clip(message))
        self.message = clip(message)
        self.t = t


class HeaderError(InputError):
    """The stream's header (its first non-blank line, when no cell is a number) does not
    name the sensors given, or repeats a column: every row after it would be misread, so
    the stream stops (``spmkin stream`` exits 2 naming ``--sensors`` and the header).

    Examples
    --------
    >>> try:
    ...     LineParser(("theta1A", "theta1B", "theta1C")).parse_line(b"t,theta1A,theta1B,x")
    ... except HeaderError as exc:
    ...     print(str(exc)[:45])
    --sensors: expected the header to name theta1
    """


class ParsedBatch(NamedTuple):
    """The lines of a batch, read: ``n`` records in input order; the samples at positions
    ``rows`` with times ``t`` and readings ``values`` (k, m) deg; the bad lines as
    ``(position, t, message)``.

    Examples
    --------
    >>> p = LineParser(("theta1A", "theta1B", "theta1C"))
    >>> b = p.parse_batch([b"0.1,1,2,3", b"0.2,1,2", b"0.3,4,5,6"])
    >>> b.n, b.rows.tolist(), b.t.tolist(), b.values.shape, [pos for pos, _, _ in b.bad]
    (3, [0, 2], [0.1, 0.3], (2, 3), [1])
    """

    n: int
    rows: np.ndarray
    t: np.ndarray
    values: np.ndarray
    bad: list[tuple[int, float, str]]


def clip(text: str, limit: int = MAX_ERROR_CHARS) -> str:
    """``text`` cut to ``limit`` characters (an ellipsis marks the cut).

    Examples
    --------
    >>> clip("x" * 300)[-5:], len(clip("x" * 300))
    ('xxx..', 200)
    """
    text = text.replace("\n", " ").replace("\r", " ")
    return text if len(text) <= limit else text[: limit - 2] + ".."


def _show(value) -> str:
    """A short, printable quote of an offending value."""
    if isinstance(value, bytes):
        value = value.decode("utf-8", "backslashreplace")
    text = repr(value)
    return text if len(text) <= _SHOW else text[: _SHOW - 3] + "..."


def _is_blank(line: bytes) -> bool:
    return not line.strip(b" \t\r")


def _float_or_nan(cell) -> float:
    try:
        if b"_" in cell:
            return math.nan
        v = float(cell)
    except (ValueError, TypeError, OverflowError):
        return math.nan
    return v if math.isfinite(v) else math.nan


class LineParser:
    """Reads sample lines for the sensors given (see the module docstring for the format).

    Examples
    --------
    >>> p = LineParser(("theta1A", "theta1B", "theta1C", "theta3A"))
    >>> p.parse_line(b"t,theta1A,theta1B,theta1C,theta3A") is None   # the header
    True
    >>> p.parse_line(b"0.5,1,2,3,4\\r")
    (0.5, array([1., 2., 3., 4.]))
    >>> try:
    ...     p.parse_line(b"0.6,1,2,3,4,")
    ... except BadLine as exc:
    ...     print(exc.t, exc.message)
    0.6 expected 5 fields (the header's columns), got 6
    """

    def __init__(self, sensors: Sequence[str]):
        self.sensors = tuple(sensors)
        self.m = len(self.sensors)
        self.started = False  # a header or a sample has been read (no header after that)
        self.header = False
        self.n_fields = self.m + 1
        self.t_col: int | None = 0
        self.cols = list(range(1, self.m + 1))

    # ---------------------------------------------------------------- one line
    def parse_line(self, line: bytes) -> tuple[float, np.ndarray] | None:
        """``(t, readings (m,) deg)`` of one line, ``None`` for a blank line or the header;
        raises :class:`BadLine`.

        Examples
        --------
        >>> p = LineParser(("theta1A", "theta1B", "theta1C"))
        >>> p.parse_line(b'{"t": 2.5, "theta1A": 1, "theta1B": 2, "theta1C": 3}')
        (2.5, array([1., 2., 3.]))
        >>> p.parse_line(b"   ") is None  # a blank line
        True
        """
        if _is_blank(line):
            return None
        # the header may come until the first line that was read as a sample: a bad first
        # line does not make a later header a row
        first = not self.started
        if len(line) > MAX_LINE_BYTES:
            raise BadLine(f"line longer than {MAX_LINE_BYTES} bytes")
        if line.endswith(b"\r"):
            line = line[:-1]
        try:
            text = line.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise BadLine(f"not valid UTF-8 (byte {exc.start})", self._csv_time(line)) from None
        if text.lstrip().startswith("{"):
            got = self._json(text)
            self.started = True
            return got
        cells = line.split(b",")
        if first and not any(map(_is_number, cells)):
            self._read_header(text)
            self.started = True
            return None
        if len(cells) != self.n_fields:
            what = ("the header's columns" if self.header else
                    f"t, {', '.join(self.sensors)}")
            raise BadLine(f"expected {self.n_fields} fields ({what}), got {len(cells)}",
                          self._csv_time(line))
        t = math.nan
        if self.t_col is not None:
            t = _number(cells[self.t_col], "t", math.nan)
        values = [_number(cells[c], s, t) for c, s in zip(self.cols, self.sensors, strict=True)]
        got = t, _check_range(values, self.sensors, t)
        self.started = True
        return got

    def _csv_time(self, line: bytes) -> float:
        if self.t_col is None:
            return math.nan
        cells = line.split(b",", self.t_col + 1)
        return _float_or_nan(cells[self.t_col]) if self.t_col < len(cells) else math.nan

    def _read_header(self, text: str) -> None:
        names = [c.strip() for c in text.lstrip("\ufeff").split(",")]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise HeaderError(f"the header {_show(text)} repeats column(s) "
                              f"{_show(', '.join(dup))}")
        missing = [s for s in self.sensors if s not in names]
        if missing:
            raise HeaderError(f"--sensors: expected the header to name {', '.join(self.sensors)}"
                              f", got {_show(text)} (no column {', '.join(missing)})")
        self.header = True
        self.n_fields = len(names)
        self.t_col = names.index("t") if "t" in names else None
        self.cols = [names.index(s) for s in self.sensors]

    def _json(self, text: str) -> tuple[float, np.ndarray]:
        try:  # integers read as floats: a 5000-digit integer is inf, not an exception
            obj = json.loads(text, parse_int=float, object_pairs_hook=_unique_keys)
        except RecursionError:
            raise BadLine("JSON nested too deeply") from None
        except _DuplicateKey as exc:
            raise BadLine(f"duplicate field {_show(exc.key)[1:-1]}") from None
        except ValueError as exc:
            raise BadLine(f"not valid JSON: {getattr(exc, 'msg', str(exc))}") from None
        if not isinstance(obj, dict):
            raise BadLine(f"a JSON line must be an object, got {type(obj).__name__}")
        t = obj.get("t")
        if t is None:
            t = math.nan
        elif isinstance(t, bool) or not isinstance(t, float):
            raise BadLine(f"field t is not a number: {_show(t)}")
        elif not math.isfinite(t):
            raise BadLine(f"field t is not finite: {_show(t)}")
        values = []
        for s in self.sensors:
            v = obj.get(s)
            if v is None:
                raise BadLine(f"missing field {s}", t)
            if isinstance(v, bool) or not isinstance(v, float):
                raise BadLine(f"field {s} is not a number: {_show(v)}", t)
            if not math.isfinite(v):
                raise BadLine(f"field {s} is not finite: {_show(v)}", t)
            values.append(v)
        return t, _check_range(values, self.sensors, t)

    # ---------------------------------------------------------------- a batch
    def parse_batch(self, lines: Sequence[bytes]) -> ParsedBatch:
        """Every line of a batch, in order (the fast path when they are all CSV rows).

        Examples
        --------
        >>> p = LineParser(("theta1A", "theta1B", "theta1C"))
        >>> b = p.parse_batch([b"t,theta1A,theta1B,theta1C", b"0,1,2,3", b"1,1,2,1e999"])
        >>> b.n, b.values.tolist(), b.bad[0][2]
        (2, [[1.0, 2.0, 3.0]], "field theta1C is not finite: '1e999'")
        """
        fast = self._fast(lines) if self.started and len(lines) > 1 else None
        if fast is not None:
            return fast
        rows, ts, values, bad = [], [], [], []
        n = 0
        for line in lines:
            try:
                got = self.parse_line(line)
            except BadLine as exc:
                bad.append((n, exc.t, exc.message))
                n += 1
                continue
            if got is None:
                continue
            rows.append(n)
            ts.append(got[0])
            values.append(got[1])
            n += 1
        return ParsedBatch(n, np.array(rows, dtype=np.int64), np.array(ts, dtype=float),
                           np.array(values, dtype=float).reshape(len(rows), self.m), bad)

    def _fast(self, lines: Sequence[bytes]) -> ParsedBatch | None:
        """All lines CSV rows with the right number of fields, every cell a number, and no
        line too long: the parsed batch (lines out of range or non-finite individually
        through :meth:`parse_line`); otherwise None."""
        n = len(lines)
        if max(map(len, lines)) > MAX_LINE_BYTES:
            return None
        wanted = ([self.t_col] if self.t_col is not None else []) + self.cols
        # the compiled reader (plain numbers, read exactly as float() reads them; it checks
        # the field count of every row too); a batch with anything else is read cell by
        # cell by float() below, once every line has the right number of fields
        got = parse_table(b"\n".join(lines), self.n_fields, wanted)
        if got.stop is None and len(got.values) == n:
            values = got.values[:, len(wanted) - self.m:]
            t = got.values[:, 0] if self.t_col is not None else np.full(n, math.nan)
        else:
            if list(map(bytes.count, lines, repeat(b","))).count(self.n_fields - 1) != n:
                return None
            joined = b",".join(lines)
            if b"_" in joined:  # float() reads 1_0 as 10: the line-by-line path refuses it
                return None
            try:
                flat = list(map(float, joined.split(b",")))
            except ValueError:
                return None
            table = np.array(flat).reshape(n, self.n_fields)
            values = table[:, self.cols]
            t = table[:, self.t_col] if self.t_col is not None else np.full(n, math.nan)
        good = np.isfinite(values).all(axis=1) & (np.abs(values) <= MAX_ABS_DEG).all(axis=1)
        if self.t_col is not None:
            good &= np.isfinite(t)
        rows = np.arange(n)
        bad: list[tuple[int, float, str]] = []
        if not good.all():
            for i in np.flatnonzero(~good):
                try:
                    # a numpy integer indexes a sequence; typeshed's Sequence wants an int
                    self.parse_line(lines[i])  # type: ignore[call-overload]
                except BadLine as exc:
                    bad.append((int(i), exc.t, exc.message))
                else:  # pragma: no cover - the fast path's checks mirror parse_line's
                    raise AssertionError("fast path rejected a line parse_line accepts")
            rows, t, values = rows[good], t[good], values[good]
        return ParsedBatch(n, rows, t, values, bad)


class _DuplicateKey(Exception):
    def __init__(self, key: str):
        super().__init__(key)
        self.key = key


def _unique_keys(pairs: list[tuple[str, object]]) -> dict:
    """A JSON object whose keys are distinct (json keeps the last of a repeated key)."""
    obj: dict = {}
    for key, value in pairs:
        if key in obj:
            raise _DuplicateKey(key)
        obj[key] = value
    return obj


def _is_number(cell: bytes) -> bool:
    if b"_" in cell:
        return False
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _number(cell: bytes, field: str, t: float) -> float:
    if not cell.strip():
        raise BadLine(f"field {field} is missing", t)
    try:
        if b"_" in cell:  # float() reads 1_0 as 10; a number here is plain ASCII
            raise ValueError
        v = float(cell)
    except ValueError:
        raise BadLine(f"field {field} is not a number: {_show(cell.strip())}", t) from None
    if not math.isfinite(v):
        raise BadLine(f"field {field} is not finite: {_show(cell.strip())}", t)
    return v


def _check_range(values: list[float], sensors, t: float) -> np.ndarray:
    for i, v in enumerate(values):
        if abs(v) > MAX_ABS_DEG:
            raise BadLine(f"field {sensors[i]} is out of range: {float(v)!r} deg "
                          f"(|value| > {MAX_ABS_DEG:g})", t)
    return np.array(values, dtype=float)
