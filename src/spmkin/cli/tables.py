"""CSV input and output of the command line: named columns, degrees, errors with line numbers."""

from __future__ import annotations

import csv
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
    ``ok`` hold NaN), else None.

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
