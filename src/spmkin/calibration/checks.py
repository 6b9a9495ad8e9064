"""The checks of the calibration's scalar arguments (one message style: "Expected ..., got ...",
naming the argument).

Examples
--------
>>> real_in(3.0, "huber", 0.0, math.inf, low_open=True)
3.0
>>> count(5, "n")
5
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..errors import InputError


def real_in(value, name: str, low: float, high: float, *, low_open: bool = False,
            high_open: bool = False) -> float:
    """A finite real number in the interval, or an InputError naming ``name``.

    Examples
    --------
    >>> real_in(0.5, "outlier_p", 0.0, 1.0, low_open=True, high_open=True)
    0.5
    >>> real_in(0, "outlier_p", 0.0, 1.0, low_open=True, high_open=True)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected outlier_p in (0, 1), got 0
    """
    lo = "(" if low_open else "["
    hi = ")" if high_open else "]"
    what = f"Expected {name} in {lo}{low:g}, {high:g}{hi}, got {value!r}"
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise InputError(what)
    v = float(value)
    if not math.isfinite(v) or v < low or v > high or (low_open and v == low) or \
            (high_open and v == high):
        raise InputError(what)
    return v


def count(value, name: str, low: int = 1) -> int:
    """An integer of at least ``low`` (not a bool, not a float), or an InputError.

    Examples
    --------
    >>> count(-1, "seed", 0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected seed as an integer >= 0, got -1
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral) or \
            int(value) < low:
        raise InputError(f"Expected {name} as an integer >= {low}, got {value!r}")
    return int(value)


def seed_value(seed, name: str = "seed"):
    """A seed for ``numpy.random.default_rng``: an integer >= 0 or a Generator.

    Examples
    --------
    >>> seed_value(3)
    3
    """
    if isinstance(seed, np.random.Generator):
        return seed
    return count(seed, name, 0)
