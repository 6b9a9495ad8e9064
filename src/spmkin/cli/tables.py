"""CSV input and output of the command line: named columns, degrees, errors with line numbers."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import IO, cast

import numpy as np

from ..errors import InputError
from ..status import Status


class TableError(InputError):
    """A CSV input is malformed: the message names the file, line and column.

    Examples
    --------
    >>> err = TableError("in.csv, line 3: column psi is not a number: 'x'", 3)
    >>> err.line, isinstance(err, InputError)
    (3, True)
    """

    def __init__(self, message: str, line: int | None = None):
        super().__init__(message)
        self.line = line


@dataclass(slots=True)
class Table:
    """Numeric columns read from a CSV file.

    ``values`` is (n, len(columns)) in the order of ``columns``; ``lines`` the file line of
    each row; ``error`` the first malformed row (rows before it are kept), or None;
    ``status`` the status label of each row when the input has a status column (rows not
    ``ok`` hold NaN), else None; ``codes`` the same statuses as :class:`Status` codes, when
    the bulk reader read them (else None: derive them from ``status``).

    Examples
    --------
    >>> import io
    >>> data = io.BytesIO(b"psi,theta,phi\\n10,20,30\\n")
    >>> t = read_table(data, ("psi", "theta", "phi"), "in.csv")
    >>> t.columns, t.values.tolist(), t.lines.tolist()
    (('psi', 'theta', 'phi'), [[10.0, 20.0, 30.0]], [2])
    """

    columns: tuple[str, ...]
    values: np.ndarray
    lines: np.ndarray
    error: TableError | None = None
    status: list[str] | None = None
    codes: np.ndarray | None = None


def _text_lines(stream: IO[bytes] | IO[str], name: str, failure: list) -> Iterator[str]:
    """The lines of a byte stream, decoded one at a time (UTF-8, a leading BOM dropped).

    A line that is not UTF-8 ends the iteration and leaves its :class:`TableError` in
    ``failure``, so the lines before it are still read.
    """
    # mypy joins the two IO item types to Sequence[object]: each line is a str or a bytes
    lines = cast(Iterable[str | bytes], stream)
    for number, raw in enumerate(lines, start=1):
        if isinstance(raw, str):
            yield raw
            continue
        try:
            text = raw.decode("utf-8-sig" if number == 1 else "utf-8")
        except UnicodeDecodeError as exc:
            failure.append(TableError(
                f"{name}, line {number}: not UTF-8 text (byte {raw[exc.start]:#04x} at "
                f"column {exc.start + 1})", number))
            return
        yield text


def read_table(stream: IO[bytes] | IO[str], columns: Sequence[str], name: str = "<input>",
               status_column: str | None = None) -> Table:
    """Read the named numeric columns of a CSV stream with a header row.

    A regular file (UTF-8, no quotes, no blank lines, every row with the header's fields,
    every cell read a finite ASCII number, every status ok) of at least
    :data:`FAST_MIN_ROWS` rows is read in bulk by ``numpy.loadtxt``; any other input by the
    row reader below, which gives the same table and every message (a file with a bad row is
    read by the row reader from its start). The rules:

    ``stream`` is binary (decoded line by line, so a line that is not UTF-8 is one bad row)
    or text. Rows are read up to the first bad one (missing cell, non-number, NaN or
    infinity, not UTF-8); that row's problem is returned in ``Table.error`` and the rows
    before it in ``values``. A missing column or an empty file raises :class:`TableError`
    at once.

    With ``status_column`` (e.g. ``"status"``, as ``spmkin ik`` writes it) and that column
    in the header, a row whose status is not ``ok`` is kept with NaN values (its cells may
    be empty) and its status in ``Table.status``; the status must be one of the labels of
    :class:`spmkin.status.Status`.

    Examples
    --------
    >>> import io
    >>> t = read_table(io.BytesIO(b"a,b,status\\n1,2,ok\\n,,unreachable\\n"), ("a", "b"),
    ...                status_column="status")
    >>> t.values.tolist(), t.status, t.error
    ([[1.0, 2.0], [nan, nan]], ['ok', 'unreachable'], None)
    """
    data = stream.read()
    fast = _fast_table(data, columns, name, status_column)
    if fast is not None:
        return fast
    again = io.BytesIO(data) if isinstance(data, bytes) else io.StringIO(data)
    return _read_rows(again, columns, name, status_column)


def _read_rows(stream: IO[bytes] | IO[str], columns: Sequence[str], name: str,
               status_column: str | None) -> Table:
    """The row reader of :func:`read_table` (every rule and message)."""
    failure: list[TableError] = []
    reader = csv.reader(_text_lines(stream, name, failure))
    try:
        header = next(reader)
    except StopIteration:
        if failure:
            raise failure[0] from None
        raise TableError(f"{name}: empty file, expected a header with {', '.join(columns)}",
                         1) from None
    except csv.Error as exc:
        raise TableError(f"{name}, line 1: not a CSV header: {exc}", 1) from None
    index, status_index = _header(header, columns, name, status_column)
    rows: list[list[float]] = []
    lines: list[int] = []
    statuses: list[str] = []
    error = None
    while True:
        # a row's first line (a quoted field may span lines: line_num is then its last one)
        line = reader.line_num + 1
        try:
            row = next(reader)
        except StopIteration:
            break
        except csv.Error as exc:
            error = TableError(f"{name}, line {line}: not a CSV row: {exc}", line)
            break
        if not row or all(not cell.strip() for cell in row):
            continue
        if len(row) > len(header):
            error = TableError(f"{name}, line {line}: {len(row)} fields, the header has "
                               f"{len(header)}", line)
            break
        try:
            status = "ok"
            if status_index is not None:
                assert status_column is not None  # status_index is only found from it
                status = _status(row, status_index, status_column, name, line)
            if status == "ok":
                values = [_cell(row, i, c, name, line) for i, c in zip(index, columns,
                                                                          strict=True)]
            else:
                values = [math.nan] * len(columns)
        except TableError as exc:
            error = exc
            break
        rows.append(values)
        lines.append(line)
        statuses.append(status)
    if error is None and failure:
        error = failure[0]
    table_values = np.array(rows, dtype=float).reshape(len(rows), len(columns))
    return Table(tuple(columns), table_values, np.array(lines, dtype=int), error,
                 statuses if status_index is not None else None)


#: Inputs with fewer data rows than this are read by the row reader (the fast reader's set-up
#: costs more than it saves; both give the same table, see :func:`read_table`).
FAST_MIN_ROWS = 64


def _fast_table(data: bytes | str, columns: Sequence[str], name: str,
               status_column: str | None) -> Table | None:
    """The table of a regular CSV read in bulk (:func:`spmkin.stream.csvio.parse_table`,
    compiled), or None where anything is irregular (then the row reader reads it, with its
    exact messages): not UTF-8, a quote, a lone CR, a blank line, a row whose field count is
    not the header's, a cell that is not a plain finite ASCII number, a status that is not a
    label of :class:`~spmkin.status.Status`."""
    from ..stream.csvio import parse_table  # the compiled reader (numba)

    if isinstance(data, str):
        if data.startswith("\ufeff"):  # as the row reader: a BOM is dropped from bytes only
            return None
        data = data.encode("utf-8")
    elif data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    if not data.isascii() or b'"' in data:
        return None
    if b"\r" in data and data.count(b"\r") != data.count(b"\r\n"):
        return None
    end = data.find(b"\n")
    if end < 0:
        return None
    body = data[end + 1:]
    if body.endswith(b"\n"):
        body = body[:-1]
    if not body:
        return None
    n_rows = body.count(b"\n") + 1
    if n_rows < FAST_MIN_ROWS:
        return None
    header = next(csv.reader([data[:end].decode("ascii").rstrip("\r")]))
    index, status_index = _header(header, columns, name, status_column)
    got = parse_table(body, len(header), index, status_index, _STATUS_LABELS)
    if got.stop is not None:
        return None
    status = codes = None
    if status_index is not None:
        status = np.asarray(_STATUS_LABELS, dtype=object)[got.codes].tolist()
        codes = _STATUS_CODES[got.codes]
    return Table(tuple(columns), got.values, np.arange(2, n_rows + 2), None, status, codes)


#: the labels a status column may hold, and their status codes
_STATUS_LABELS = tuple(s.label for s in Status)
_STATUS_CODES = np.array([int(s) for s in Status], dtype=np.int64)


def _header(header: list[str], columns: Sequence[str], name: str,
            status_column: str | None) -> tuple[list[int], int | None]:
    """The positions of ``columns`` (and of the status column, if any) in a header row, or
    the header's :class:`TableError`."""
    header = [h.strip() for h in header]
    repeated = sorted({h for h in header if h and header.count(h) > 1})
    if repeated:
        raise TableError(f"{name}, line 1: column(s) {', '.join(repeated)} appear more than "
                         "once in the header", 1)
    missing = [c for c in columns if c not in header]
    if missing:
        raise TableError(
            f"{name}, line 1: missing column(s) {', '.join(missing)} (header has "
            f"{', '.join(header) or 'nothing'})", 1)
    index = [header.index(c) for c in columns]
    status_index = (header.index(status_column)
                    if status_column is not None and status_column in header else None)
    return index, status_index


def _status(row: list[str], i: int, column: str, name: str, line: int) -> str:
    labels = [s.label for s in Status]
    text = row[i].strip() if i < len(row) else ""
    if text not in labels:
        raise TableError(f"{name}, line {line}: column {column} must be one of "
                         f"{', '.join(labels)}, got {text!r}", line)
    return text


def _cell(row: list[str], i: int, column: str, name: str, line: int) -> float:
    if i >= len(row) or not row[i].strip():
        raise TableError(f"{name}, line {line}: column {column} is empty", line)
    text = row[i].strip()
    try:
        # float() reads 1_0 as 10 and Arabic-Indic or fullwidth digits as numbers: a CSV
        # number is ASCII, without underscores
        if "_" in text or not text.isascii():
            raise ValueError
        value = float(text)
    except ValueError:
        raise TableError(f"{name}, line {line}: column {column} is not a number: {text!r}",
                         line) from None
    if not math.isfinite(value):
        raise TableError(f"{name}, line {line}: column {column} is not finite: {text!r}", line)
    return value


def format_number(x: float) -> str:
    """A float for CSV output: 12 decimals (1e-12 deg), empty for NaN.

    Examples
    --------
    >>> format_number(0.1), format_number(2.0), format_number(float("nan")), format_number(0.0)
    ('0.1', '2', '', '0')
    """
    if not math.isfinite(x):
        return ""
    return f"{x:.12f}".rstrip("0").rstrip(".") if x != 0 else "0"


def write_rows(stream: IO[str], header: Sequence[str], rows: Iterator[Sequence]) -> int:
    """Write a header and rows (floats formatted by :func:`format_number`); returns the count.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> write_rows(out, ["psi", "status"], iter([(10.5, "ok"), (float("nan"), "unreachable")]))
    2
    >>> print(out.getvalue(), end="")
    psi,status
    10.5,ok
    ,unreachable
    """
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(header)
    n = 0
    for row in rows:
        writer.writerow([format_number(v) if isinstance(v, float) else v for v in row])
        n += 1
    return n


# ------------------------------------------------------------------ compiled output
#: the column kinds of :func:`write_table` (see :mod:`spmkin.stream.csvio`): an angle or a
#: ratio with 12 decimals (:func:`format_number`), a count, a status label, and a number of
#: any scale with 16 significant digits (``%.16g``: a covariance in rad^2)
FIXED, COUNT, TEXT, SIGNIFICANT = 0, 1, 2, 3


def _python_cell(value: float, kind: int, labels: Sequence[str]) -> str:
    if kind == FIXED:
        return format_number(value)
    if kind == COUNT:
        return str(int(value)) if value >= 0 else ""
    if kind == TEXT:
        return labels[int(value)]
    return "" if math.isnan(value) else f"{value:.16g}"


def write_table(stream: IO[str], header: Sequence[str], columns: Sequence[tuple[int, object]],
                labels: Sequence[str] = ()) -> int:
    """Write a header and the rows of ``columns``, each ``(kind, values)`` of one length: a
    :data:`FIXED` column as :func:`format_number` (the text of :func:`write_rows`), a
    :data:`COUNT` column as integers (negative: empty), a :data:`TEXT` column as the
    ``labels`` its values index, a :data:`SIGNIFICANT` column as ``%.16g`` (NaN: empty), in
    one compiled pass (:func:`spmkin.stream.csvio.format_table`). Returns the row count.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> write_table(out, ["psi", "status", "cov"], [(FIXED, [10.5, np.nan, 12345.5]),
    ...                                             (TEXT, [0, 1, 0]),
    ...                                             (SIGNIFICANT, [1.25e-7, np.nan, 0.0])],
    ...             ["ok", "unreachable"])
    3
    >>> print(out.getvalue(), end="")
    psi,status,cov
    10.5,ok,1.25e-07
    ,unreachable,
    12345.5,ok,0
    """
    from ..stream.csvio import format_table  # the compiled writer (numba)

    csv.writer(stream, lineterminator="\n").writerow(header)
    kinds = [int(k) for k, _ in columns]
    if not columns:
        return 0
    table = np.column_stack([np.asarray(v, dtype=float).reshape(-1) for _, v in columns])

    def python(i: int) -> str:
        return ",".join(_python_cell(float(v), k, labels)
                        for v, k in zip(table[i], kinds, strict=True)) + "\n"

    text = format_table(table, kinds, labels, python)
    binary = getattr(stream, "buffer", None)
    if binary is not None:  # a text file: its bytes directly (the text flushed first)
        stream.flush()
        binary.write(text)
        binary.flush()  # (standard output: before any message on stderr; a closed pipe here)
    else:
        stream.write(text.decode("ascii"))
    return len(table)


def label_codes(labels, known: Sequence[str]) -> np.ndarray:
    """The index in ``known`` of each label (an unknown one raises KeyError).

    Examples
    --------
    >>> label_codes(["ok", "unreachable", "ok"], ("ok", "unreachable")).tolist()
    [0, 1, 0]
    """
    index = {s: i for i, s in enumerate(known)}
    return np.fromiter((index[s] for s in labels), dtype=np.int64, count=len(labels))
