"""The boundary: checks of the values that come into spmkin, in one message style.

Every check here raises :class:`~spmkin.errors.InputError` with a message "Expected
<argument> ..., got <what came> [at index (i, j)]" naming the argument (and, in a batch, the
first offending index), never a traceback from numpy and never a silent NaN. The module knows
nothing of a design: it sits just above :mod:`spmkin.errors`, so every room may use it.

- :func:`as_real_array`: numbers, sequences and arrays of real numbers as a float array
  (None, strings, booleans, complex numbers, ragged sequences are refused);
- :func:`require_finite`: no NaN or infinity (the first bad index named);
- :func:`as_positive`: one positive finite number; :func:`as_limit`: a threshold (zero or
  infinity allowed on request);
- :func:`as_actuated`: actuated angles (rad) of shape (..., 3), finite;
- :func:`as_sigma`, :func:`as_sigma_value`: the readings' noise (rad), one for all or one
  per sensor, within [:data:`MIN_SIGMA`, :data:`MAX_SIGMA`] (their one meaning in spmkin);
- :func:`as_working_mode`, :func:`working_mode_tuple`: working modes, each entry exactly +1
  or -1 (booleans refused everywhere: Design and the solvers agree);
- :func:`index_text`, :func:`describe`, :func:`is_real_number`: the pieces of the messages.

Sensor names (:func:`spmkin.sensors.sensor_names`, :func:`spmkin.sensors.sensor_indices`)
live with the names in :mod:`spmkin.sensors`, one layer up.

:mod:`spmkin.rotations` re-exports these names, so ``from spmkin.rotations import
as_real_array`` keeps working.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import lru_cache
from typing import Any

import numpy as np

from .errors import InputError, UnknownSensorError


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
    kind_of = type(value)  # the common cases first, by exact type (one-sample hot paths)
    if kind_of is np.ndarray and value.dtype.kind in "iuf":
        return value.astype(float, copy=False)
    if kind_of is float:
        return np.array(value)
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
        if kind in "US" and not isinstance(value, np.ndarray):  # a string among numbers:
            try:  # name it, not the first number turned into a string
                arr = np.asarray(value, dtype=object)
            except (ValueError, TypeError):  # pragma: no cover - stacked above
                pass
        if kind == "c" and np.any(arr.imag != 0):  # name the first value with an imaginary part
            idx = np.argwhere(arr.imag != 0)[0]
            where = f" at index {index_text(idx)}" if arr.ndim else ""
            raise InputError(f"Expected {name} as real numbers, got "
                             f"{describe(complex(arr[tuple(idx)]))}{where}")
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
    >>> require_finite(np.array([0.0, np.nan]), "theta")
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected theta finite, got nan at index (1,)
    """
    if math.isfinite(a.sum()):  # fast path: a sum of finite values is finite (or overflows)
        return
    bad = ~np.isfinite(a)
    if bad.any():
        idx = np.argwhere(bad)[0]
        raise InputError(finite_message(name, float(a[tuple(idx)]), idx))


def finite_message(name: str, value: float, idx=()) -> str:
    """The message of a non-finite value: "Expected <name> finite, got <value> at index (i,)".

    Examples
    --------
    >>> finite_message("theta1B", float("inf"), (3,))
    'Expected theta1B finite, got inf at index (3,)'
    >>> finite_message("sigma", float("nan"))
    'Expected sigma finite, got nan'
    """
    where = f" at index {index_text(idx)}" if len(idx) else ""
    return f"Expected {name} finite, got {value!r}{where}"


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


def as_actuated(theta1, name: str = "theta1") -> np.ndarray:
    """Actuated angles (rad): real numbers of shape (..., 3) (legs A, B, C), finite.

    Raises
    ------
    InputError
        Naming ``name`` and, in a batch, the first offending index.

    Examples
    --------
    >>> as_actuated([0.1, 0.2, 0.3]).shape
    (3,)
    >>> as_actuated([0.1, 0.2])
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected theta1 of shape (..., 3) (legs A, B, C), got shape (2,)
    """
    t1 = as_real_array(theta1, name)
    if t1.ndim < 1 or t1.shape[-1] != 3:
        raise InputError(f"Expected {name} of shape (..., 3) (legs A, B, C), got shape "
                         f"{t1.shape}")
    require_finite(t1, name)
    return t1


def as_limit(value, name: str, *, allow_zero: bool = False, allow_inf: bool = False) -> float:
    """A threshold: one real number > 0 (>= 0 with ``allow_zero``), finite unless
    ``allow_inf``; booleans, strings and NaN refused with :class:`~spmkin.errors.InputError`.

    Examples
    --------
    >>> as_limit(float("inf"), "max_sigma", allow_inf=True), as_limit(0, "m", allow_zero=True)
    (inf, 0.0)
    >>> as_limit(-1.0, "max_sigma", allow_inf=True)
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected max_sigma as a positive number, got -1.0
    """
    what = "a number >= 0" if allow_zero else "a positive number"
    if not allow_inf:
        what = "a finite number >= 0" if allow_zero else "a positive finite number"
    if isinstance(value, bool | np.bool_) or not is_real_number(value):
        raise InputError(f"Expected {name} as {what}, got {describe(value)}")
    v = float(value)
    if math.isnan(v) or v < 0.0 or (v == 0.0 and not allow_zero) or (
            math.isinf(v) and not allow_inf):
        raise InputError(f"Expected {name} as {what}, got {value!r}")
    return v


#: The range of a reading's noise sigma (rad), for every solver, the bound and the tracker:
#: below it the information overflows double precision, above it a reading says nothing.
#: (A solver's verdict limit on the *propagated* error is another thing, with another name:
#: :data:`spmkin.redundant.MAX_PROPAGATED_SIGMA`.)
MIN_SIGMA = 1e-12
MAX_SIGMA = math.pi


def as_sigma_value(v, label: str = "sigma") -> float:
    """One reading's noise sigma (rad) in [:data:`MIN_SIGMA`, :data:`MAX_SIGMA`], or
    :class:`~spmkin.errors.InputError` naming ``label``.

    Examples
    --------
    >>> as_sigma_value(0.001)
    0.001
    >>> as_sigma_value("x")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected sigma in [1e-12, pi] rad (...), got a string 'x'
    """
    if type(v) is float and MIN_SIGMA <= v <= MAX_SIGMA:
        return v
    if isinstance(v, bool | np.bool_) or not is_real_number(v):
        raise InputError(f"Expected {label} in [{MIN_SIGMA:g}, pi] rad (a reading's noise), "
                         f"got {describe(v)}")
    f = float(v)
    if not MIN_SIGMA <= f <= MAX_SIGMA:
        raise InputError(f"Expected {label} in [{MIN_SIGMA:g}, pi] rad (a reading's noise), "
                         f"got {v!r}")
    return f


def as_sigma(sigma, sensors, name: str = "sigma") -> np.ndarray:
    """The readings' noise (rad) per sensor, as a float array of ``len(sensors)``.

    ``sigma`` is one real number for every sensor, a mapping sensor name -> number covering
    exactly ``sensors``, or a sequence of numbers in the order of ``sensors``. Every value
    must lie in [:data:`MIN_SIGMA`, :data:`MAX_SIGMA`]; booleans, strings, None, complex and
    non-finite numbers are refused with :class:`~spmkin.errors.InputError` ("Expected
    sigma ..., got ..."); a key that is not a sensor read raises
    :class:`~spmkin.errors.UnknownSensorError`. The result of one float may be a cached
    read-only array.

    Examples
    --------
    >>> as_sigma(1e-3, ("theta1A", "theta3A")).tolist()
    [0.001, 0.001]
    >>> as_sigma({"theta1A": 1e-3, "theta3A": 2e-3}, ("theta1A", "theta3A")).tolist()
    [0.001, 0.002]
    >>> as_sigma(True, ("theta1A",))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected sigma in [1e-12, pi] rad (...), got a boolean True
    >>> as_sigma({"theta1A": 1e-3}, ("theta1A", "theta3A"))
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected sigma for every sensor, got no value for ['theta3A']
    """
    n = len(sensors)
    if type(sigma) is float and MIN_SIGMA <= sigma <= MAX_SIGMA:  # the common case, fast
        return _uniform(n, sigma)
    if isinstance(sigma, Mapping):
        missing = [s for s in sensors if s not in sigma]
        extra = [k for k in sigma if k not in sensors]
        if extra:
            also = f"; and no value for {missing}" if missing else ""
            raise UnknownSensorError(f"Expected {name} for the sensors read {list(sensors)} "
                                     f"only, got {extra} too{also}")
        if missing:
            raise InputError(f"Expected {name} for every sensor, got no value for {missing}")
        return np.array([as_sigma_value(sigma[s], f"{name}[{s!r}]") for s in sensors])
    if isinstance(sigma, list | tuple | np.ndarray):
        if np.ndim(sigma) != 1 or len(sigma) != n:
            raise InputError(f"Expected {name} as one number or {n} (one per sensor of "
                             f"{list(sensors)}), got shape {np.shape(sigma)}")
        return np.array([as_sigma_value(v, f"{name}[{i}]") for i, v in enumerate(sigma)])
    f = as_sigma_value(sigma, name)
    return _uniform(n, f)


@lru_cache(maxsize=64)
def _uniform(n: int, sigma: float) -> np.ndarray:
    out = np.full(n, sigma)
    out.setflags(write=False)
    return out


def as_working_mode(working_mode, name: str = "working_mode") -> np.ndarray:
    """Working modes as a float array of shape (..., 3), each entry exactly +1 or -1.

    Integers and floats equal to +-1 are accepted; booleans (``(True, True, True)``),
    strings, None and any other value are refused with :class:`~spmkin.errors.InputError`,
    the same rule as :class:`spmkin.Design`'s (:func:`working_mode_tuple`).

    Examples
    --------
    >>> as_working_mode((1, -1.0, 1)).tolist()
    [1.0, -1.0, 1.0]
    >>> as_working_mode((True, True, True))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected working_mode as +1/-1 ..., got a boolean True at index (0,)
    >>> as_working_mode((1, 0, 1))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected working_mode as +1/-1 values ..., got 0.0 at index (1,)
    """
    what = f"{name} as +1/-1 values of shape (..., 3)"
    if isinstance(working_mode, np.ndarray) and working_mode.dtype.kind == "b":
        raise InputError(f"Expected {what}, got a boolean array")
    try:
        wm = as_real_array(working_mode, name)
    except InputError as exc:
        text = str(exc)
        head = f"Expected {name} as real numbers, "
        raise InputError(f"Expected {what}, {text[len(head):]}" if text.startswith(head)
                         else text) from None
    if wm.ndim < 1 or wm.shape[-1] != 3:
        raise InputError(f"Expected {what}, got shape {wm.shape}")
    bad = (wm != 1.0) & (wm != -1.0)
    if bad.any():
        idx = np.argwhere(bad)[0]
        raise InputError(f"Expected {what}, got {float(wm[tuple(idx)])!r} at index "
                         f"{index_text(idx)}")
    return wm


def working_mode_tuple(working_mode, name: str = "working_mode") -> tuple[int, int, int]:
    """One working mode as a tuple of three ints +-1 (the form :class:`spmkin.Design` keeps).

    Examples
    --------
    >>> working_mode_tuple([1.0, -1, 1])
    (1, -1, 1)
    >>> working_mode_tuple([[1, 1, 1]])
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected working_mode as three values +1/-1, got shape (1, 3)
    """
    wm = as_working_mode(working_mode, name)
    if wm.shape != (3,):
        raise InputError(f"Expected {name} as three values +1/-1, got shape {wm.shape}")
    return (int(wm[0]), int(wm[1]), int(wm[2]))
