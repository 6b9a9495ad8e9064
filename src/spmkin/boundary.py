"""The boundary: checks of the values that come into spmkin, in one message style.

Every check here raises :class:`~spmkin.errors.InputError` with a message "Expected
<argument> ..., got <what came> [at index (i, j)]" naming the argument (and, in a batch, the
first offending index), never a traceback from numpy and never a silent NaN. The module knows
nothing of a design: it sits just above :mod:`spmkin.errors`, so every room may use it.

- :func:`as_real_array`: numbers, sequences and arrays of real numbers as a float array
  (None, strings, booleans, complex numbers, ragged sequences are refused);
- :func:`require_finite`: no NaN or infinity (the first bad index named);
- :func:`as_positive`: one positive finite number;
- :func:`index_text`, :func:`describe`, :func:`is_real_number`: the pieces of the messages.

:mod:`spmkin.rotations` re-exports these names, so ``from spmkin.rotations import
as_real_array`` keeps working.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import InputError


def index_text(idx) -> str:
    """The text of a batch index, ``(i, j)``.

    Examples
    --------
    >>> index_text(np.array([2, 0]))
    '(2, 0)'
    """
    return str(tuple(int(i) for i in idx))


def as_real_array(value, name: str) -> np.ndarray:
    """``value`` as a float array, or a typed error naming ``name`` (and the index).

    Accepts numbers, sequences and arrays of real numbers (int, float, object arrays holding
    real numbers). Rejects None, strings, booleans, complex numbers, ragged sequences and any
    element that is not a real number with :class:`~spmkin.errors.InputError`, in the style
    "Expected ..., got ...". Finiteness is checked by :func:`require_finite`.

    Examples
    --------
    >>> as_real_array([1, 2.5], "x")
    array([1. , 2.5])
    >>> as_real_array("1.0", "x")
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected x as real numbers, got a string '1.0'
    """
    if value is None:
        raise InputError(f"Expected {name} as real numbers, got None")
    if isinstance(value, str | bytes):
        raise InputError(f"Expected {name} as real numbers, got a string {value!r}")
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        return value.astype(float, copy=False)
    if isinstance(value, list | tuple):
        _refuse_booleans(value, name)  # numpy would read [1.0, True] as [1.0, 1.0]
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exc:  # ragged nested sequences
        raise InputError(f"Expected {name} as an array of real numbers with one shape, got "
                         f"{type(value).__name__} that numpy cannot stack ({exc})") from None
    kind = arr.dtype.kind
    if kind in "iuf":
        return arr.astype(float, copy=False)
    if kind == "O" or kind in "bcUSVMm":
        flat = arr.reshape(-1)
        for i, item in enumerate(flat):
            if not is_real_number(item):
                idx = np.unravel_index(i, arr.shape) if arr.ndim else ()
                where = f" at index {index_text(idx)}" if arr.ndim else ""
                raise InputError(f"Expected {name} as real numbers, got "
                                 f"{describe(item)}{where}")
        try:
            return arr.astype(float)
        except OverflowError:  # a Python int beyond the largest double
            for i, item in enumerate(flat):
                try:
                    float(item)
                except OverflowError:
                    idx = np.unravel_index(i, arr.shape) if arr.ndim else ()
                    where = f" at index {index_text(idx)}" if arr.ndim else ""
                    raise InputError(f"Expected {name} as real numbers within the range of a "
                                     f"float, got an integer of {len(str(abs(int(item))))} "
                                     f"digits{where}") from None
            raise InputError(f"Expected {name} as real numbers within the range of a float, "
                             f"got {arr.dtype}") from None  # pragma: no cover
        except (TypeError, ValueError) as exc:
            raise InputError(f"Expected {name} as real numbers, got {arr.dtype} ({exc})") from None
    raise InputError(f"Expected {name} as real numbers, got dtype {arr.dtype}")


def _refuse_booleans(value, name: str) -> None:
    """Refuse a boolean anywhere in nested lists / tuples, naming its index."""
    stack: list[tuple[tuple[int, ...], Any]] = [((), value)]
    while stack:
        idx, seq = stack.pop()
        for i, item in enumerate(seq):
            if isinstance(item, bool | np.bool_):
                raise InputError(f"Expected {name} as real numbers, got {describe(item)} at "
                                 f"index {index_text(idx + (i,))}")
            if isinstance(item, list | tuple):
                stack.append((idx + (i,), item))


def is_real_number(item) -> bool:
    """Whether ``item`` is one real number (booleans, None, complex numbers and strings are not).

    Examples
    --------
    >>> is_real_number(2), is_real_number(True), is_real_number(1j)
    (True, False, False)
    """
    if isinstance(item, bool | np.bool_) or item is None:
        return False
    if isinstance(item, int | float | np.integer | np.floating):
        return True
    if isinstance(item, complex | np.complexfloating | str | bytes):
        return False
    try:  # other real scalars (Fraction, Decimal, 0-d arrays)
        return np.asarray(item).dtype.kind in "iuf" and np.ndim(item) == 0
    except Exception:  # pragma: no cover - exotic objects
        return False


def describe(item) -> str:
    """How a message names a value that is not a real number.

    Examples
    --------
    >>> describe("x"), describe(None), describe(True)
    ("a string 'x'", 'None', 'a boolean True')
    """
    if item is None:
        return "None"
    if isinstance(item, str | bytes):
        return f"a string {item!r}"
    if isinstance(item, bool | np.bool_):
        return f"a boolean {bool(item)!r}"
    if isinstance(item, complex | np.complexfloating):
        return f"a complex number {complex(item)!r}"
    return f"{type(item).__name__} {item!r}"


def require_finite(a: np.ndarray, name: str) -> None:
    """Raise :class:`~spmkin.errors.InputError` naming ``name`` and the first non-finite index.

    Examples
    --------
    >>> require_finite(np.array([0.0, np.nan]), "theta")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: theta must be finite: value nan at index (1,) ...
    """
    if math.isfinite(a.sum()):  # fast path: a sum of finite values is finite (or overflows)
        return
    bad = ~np.isfinite(a)
    if bad.any():
        idx = np.argwhere(bad)[0]
        raise InputError(
            f"{name} must be finite: value {float(a[tuple(idx)])!r} at index "
            f"{index_text(idx)} (expected finite numbers)"
        )


def as_positive(value, name: str) -> float:
    """A positive finite float, or :class:`~spmkin.errors.InputError` naming ``name``.

    Examples
    --------
    >>> as_positive(1e-12, "tol")
    1e-12
    """
    arr = as_real_array(value, name)
    if arr.ndim != 0:
        raise InputError(f"Expected {name} as one number, got shape {arr.shape}")
    v = float(arr)
    if not (math.isfinite(v) and v > 0.0):
        raise InputError(f"Expected {name} as a positive finite number, got {v!r}")
    return v
