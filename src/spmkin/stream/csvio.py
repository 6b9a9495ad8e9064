"""Bulk CSV tables in and out, compiled: the numeric rows of a block of CSV text read in one
pass, and rows of numbers and labels written in one pass (for ``spmkin ik`` / ``fk`` and
any table of many rows; :mod:`spmkin.stream._compiled` holds the kernels).

Reading: a number is ``[+-]digits[.digits][(e|E)[+-]digits]`` (a subset of what Python's
``float`` reads, and the same double: Clinger's exact fast path, ``m * 10**e`` with
``m < 2**53`` and ``|e| <= 22``, one correctly rounded operation; 16 to 18 significant digits
with ``-22 <= e < 0``, e.g. Python's 17-digit ``repr``, by an exact remainder test, see
``_compiled._long_quotient``; any other number, e.g. more than 18 significant digits, is read
by ``float``: a file of 17-digit cells was read 3x slower when each went through ``float``).
Anything else in a row (an empty or odd
cell, another field count, an unknown status) stops the read at that row, so that the caller
can give the row reader's exact message.

Writing: :data:`FIXED12` is ``f"{x:.12f}"`` with trailing zeros and a trailing point
dropped (an absolute 1e-12 deg for an angle); :data:`G16` is C's ``%.16g`` (16 significant
digits: a relative 1e-16, for quantities of any scale such as a covariance in rad^2);
:data:`INTEGER` a non-negative integer; :data:`LABEL` one of the labels given. NaN (and a
negative integer) is an empty cell.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from . import _compiled

FIXED12 = _compiled.FIXED12
INTEGER = _compiled.INTEGER
LABEL = _compiled.LABEL
G16 = _compiled.G16

__all__ = ["FIXED12", "INTEGER", "LABEL", "G16", "ParsedTable", "parse_table", "format_table"]


class ParsedTable(NamedTuple):
    """The rows read by :func:`parse_table`: ``values`` (n, k), ``codes`` (n,) the index of
    each row's status label, and ``stop``: the 0-based data row where reading stopped (a
    row the caller must read itself), or None when every row was read."""

    values: np.ndarray
    codes: np.ndarray
    stop: int | None


def _label_table(labels: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    raw = [s.encode("ascii") for s in labels]
    table = np.zeros((max(1, len(raw)), max([1, *map(len, raw)])), dtype=np.uint8)
    for i, b in enumerate(raw):
        table[i, :len(b)] = np.frombuffer(b, dtype=np.uint8)
    return table, np.array([len(b) for b in raw] or [0], dtype=np.int64)


def parse_table(body: bytes, n_fields: int, wanted: Sequence[int], status_field: int | None = None,
                labels: Sequence[str] = ("ok",), ok: str = "ok") -> ParsedTable:
    """Read the numbers of fields ``wanted`` of every row of ``body`` (ASCII CSV rows
    without the header; no quotes), ``n_fields`` fields a row.

    With ``status_field``, that field must be one of ``labels``; a row whose status is not
    ``ok`` has NaN values (its cells are not read).

    Examples
    --------
    >>> t = parse_table(b"1,2.5,x\\n-3e2,0.125,y\\n", 3, [1, 0])
    >>> t.values.tolist(), t.stop
    ([[2.5, 1.0], [0.125, -300.0]], None)
    >>> parse_table(b"1,2\\n1,\\n", 2, [0, 1]).stop  # an empty cell: the caller reads row 1
    1
    >>> t = parse_table(b"1,ok\\n,unreachable\\n", 2, [0], 1, ("ok", "unreachable"))
    >>> t.values.tolist(), t.codes.tolist()
    ([[1.0], [nan]], [0, 1])
    """
    data = np.frombuffer(body, dtype=np.uint8)
    n_max = body.count(b"\n") + 1
    k = len(wanted)
    values = np.empty((n_max, k))
    codes = np.zeros(n_max, dtype=np.int64)
    hard = np.zeros((n_max, k), dtype=bool)
    table, lengths = _label_table(labels)
    got = _compiled.parse_table(data, n_fields, np.asarray(wanted, dtype=np.int64),
                                -1 if status_field is None else status_field, table, lengths,
                                list(labels).index(ok), values, codes, hard)
    stop = None
    if got < 0:
        stop = -got - 1
        got = stop
    values, codes, hard = values[:got], codes[:got], hard[:got]
    if hard.any():
        rows, cols = np.nonzero(hard)
        lines = body.split(b"\n", int(rows.max()) + 1)
        for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
            cell = lines[i].rstrip(b"\r").split(b",")[wanted[j]]
            value = float(cell)
            if not np.isfinite(value):  # the caller's row reader names it
                return ParsedTable(values[:i], codes[:i], i)
            values[i, j] = value
    return ParsedTable(values, codes, stop)


def format_table(table: np.ndarray, kinds: Sequence[int], labels: Sequence[str] = (),
                 python: Callable[[int], str] | None = None) -> bytes:
    """The CSV rows (one ``\\n`` each, no header) of ``table`` (n, c), column j written as
    ``kinds[j]`` says (a :data:`LABEL` column holds label indices); a row the kernel cannot
    write (a :data:`FIXED12` number of 9000 or more, a :data:`G16` number outside 1e-28 to
    1e15) is ``python(i)``, the text of row i with its newline (required when such a row
    may occur).

    Examples
    --------
    >>> t = np.array([[0.1, 2.0, 0, 3.5e-7], [np.nan, -1e-13, 1, np.nan]])
    >>> print(format_table(t, [FIXED12, FIXED12, LABEL, G16], ["ok", "unreachable"]).decode(),
    ...       end="")
    0.1,2,ok,3.5e-07
    ,-0,unreachable,
    """
    table = np.ascontiguousarray(table, dtype=float)
    n, c = table.shape
    label_table, lengths = _label_table(labels)
    width = 24 * c + int(lengths.max()) * c + 2
    buf = np.empty(n * width + 1, dtype=np.uint8)
    ends = np.zeros(n, dtype=np.int64)
    flagged = np.zeros(n, dtype=np.bool_)
    used = _compiled.table_rows(table, np.asarray(kinds, dtype=np.int64), label_table, lengths,
                                buf, ends, flagged)
    if not flagged.any():
        return buf[:used].tobytes()
    if python is None:
        raise ValueError(f"Expected a python formatter for row {int(np.argmax(flagged))}, "
                         "got None")
    parts = []
    start = 0
    for i in np.flatnonzero(flagged).tolist():
        parts.append(buf[start:ends[i]].tobytes())
        parts.append(python(i).encode("ascii"))
        start = ends[i]
    parts.append(buf[start:used].tobytes())
    return b"".join(parts)
