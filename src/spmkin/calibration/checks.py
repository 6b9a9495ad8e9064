"""The checks of the calibration's arguments (one message style: "Expected ..., got ...",
naming the argument): its scalars, its options and the reference orientations.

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
from typing import NamedTuple

import numpy as np

from ..errors import InputError
from ..rotations import as_rotation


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


class FitOptions(NamedTuple):
    """The checked options of :func:`spmkin.calibration.calibrate` (see it for their meaning)."""

    huber: float
    outlier_p: float
    max_sigma: float
    max_outliers: float
    max_iterations: int
    prior_sigma: float | None


def fit_options(huber, outlier_p, max_sigma, max_outliers, max_iterations,
                prior_sigma) -> FitOptions:
    """The options of a calibration checked, in the order of its signature.

    Examples
    --------
    >>> fit_options(3.0, 1e-4, math.inf, 0.1, 100, None).max_sigma
    inf
    >>> fit_options(3.0, 1e-4, 0.1, 1.0, 100, None)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected max_outliers in [0, 1), got 1.0
    """
    huber = real_in(huber, "huber (sigmas)", 0.0, 1e6, low_open=True)
    outlier_p = real_in(outlier_p, "outlier_p", 0.0, 1.0, low_open=True, high_open=True)
    max_sigma = real_in(max_sigma, "max_sigma (rad)", 0.0, math.inf, low_open=True) \
        if max_sigma != math.inf else math.inf
    max_outliers = real_in(max_outliers, "max_outliers", 0.0, 1.0, high_open=True)
    max_iterations = count(max_iterations, "max_iterations", 1)
    if prior_sigma is not None:
        prior_sigma = real_in(prior_sigma, "prior_sigma (rad)", 0.0, math.pi, low_open=True)
    return FitOptions(huber, outlier_p, max_sigma, max_outliers, max_iterations, prior_sigma)


def checked_reference(reference, reference_sigma, sensors: tuple[str, ...],
                      n: int) -> tuple[np.ndarray | None, float]:
    """The reference orientations (n, 3, 3) or None, with their noise (rad; 1.0 without), and
    the check that the log has enough sensors: four, or three with a reference.

    Examples
    --------
    >>> checked_reference(None, None, ("theta1A", "theta1B", "theta1C", "theta2A"), 5)
    (None, 1.0)
    >>> checked_reference(None, None, ("theta1A", "theta1B", "theta1C"), 5)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected readings with at least 4 sensors (or 3 with a reference), ...
    """
    ref = None
    if reference is not None:
        ref = as_rotation(reference)
        if ref.shape != (n, 3, 3):
            raise InputError(f"Expected reference of shape ({n}, 3, 3), got {ref.shape}")
        if reference_sigma is None:
            raise InputError("Expected reference_sigma (rad) with reference, got None")
        reference_sigma = real_in(reference_sigma, "reference_sigma (rad)", 0.0, math.pi,
                                  low_open=True)
    m = len(sensors)
    if m < 4 and not (ref is not None and m >= 3):
        raise InputError(f"Expected readings with at least 4 sensors (or 3 with a reference), got "
                         f"{len(sensors)} ({', '.join(sensors)})")
    return ref, float(reference_sigma) if ref is not None else 1.0
