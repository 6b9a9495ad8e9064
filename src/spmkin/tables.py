"""CSV input and output of the command line: named columns, degrees, errors with line numbers."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import IO

import numpy as np

from .errors import InputError


class TableError(InputError):
    """A CSV input is malformed: the message names the file, line and column."""

    def __init__(self, message: str, line: int | None = None):
        super().__init__(message)
        self.line = line


@dataclass(slots=True)
class Table:
    """Numeric columns read from a CSV file.

    ``values`` is (n, len(columns)) in the order of ``columns``; ``lines`` the file line of
    each row; ``error`` the first malformed row (rows before it are kept), or None.
    """

    columns: tuple[str, ...]
    values: np.ndarray
    lines: np.ndarray
    error: TableError | None = None


def read_table(stream: IO[str], columns: Sequence[str], name: str = "<input>") -> Table:
    """Read the named numeric columns of a CSV stream with a header row.

    Rows are read up to the first bad one (missing cell, non-number, NaN or infinity); that
    row's problem is returned in ``Table.error`` and the rows before it in ``values``. A
    missing column or an empty file raises :class:`TableError` at once.
    """
    reader = csv.reader(stream)
    try:
        header = next(reader)
    except StopIteration:
        raise TableError(f"{name}: empty file, expected a header with {', '.join(columns)}",
                         1) from None
    header = [h.strip() for h in header]
    missing = [c for c in columns if c not in header]
    if missing:
        raise TableError(
            f"{name}, line 1: missing column(s) {', '.join(missing)} (header has "
            f"{', '.join(header) or 'nothing'})", 1)
    index = [header.index(c) for c in columns]
    rows: list[list[float]] = []
    lines: list[int] = []
    error = None
    for row in reader:
        line = reader.line_num
        if not row or all(not cell.strip() for cell in row):
            continue
        try:
            rows.append([_cell(row, i, c, name, line) for i, c in zip(index, columns,
                                                                         strict=True)])
            lines.append(line)
        except TableError as exc:
            error = exc
            break
    values = np.array(rows, dtype=float).reshape(len(rows), len(columns))
    return Table(tuple(columns), values, np.array(lines, dtype=int), error)


def _cell(row: list[str], i: int, column: str, name: str, line: int) -> float:
    if i >= len(row) or not row[i].strip():
        raise TableError(f"{name}, line {line}: column {column} is empty", line)
    text = row[i].strip()
    try:
        value = float(text)
    except ValueError:
        raise TableError(f"{name}, line {line}: column {column} is not a number: {text!r}",
                         line) from None
    if not math.isfinite(value):
        raise TableError(f"{name}, line {line}: column {column} is not finite: {text!r}", line)
    return value


def format_number(x: float) -> str:
    """A float for CSV output: 12 decimals (1e-12 deg), empty for NaN."""
    if not math.isfinite(x):
        return ""
    return f"{x:.12f}".rstrip("0").rstrip(".") if x != 0 else "0"


def write_rows(stream: IO[str], header: Sequence[str], rows: Iterator[Sequence]) -> int:
    """Write a header and rows (floats formatted by :func:`format_number`); returns the count."""
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(header)
    n = 0
    for row in rows:
        writer.writerow([format_number(v) if isinstance(v, float) else v for v in row])
        n += 1
    return n
