"""Typed exceptions of spmkin.

Every error raised on bad input names the offending field, value and (in a batch) index.
"""

from __future__ import annotations


class SpmkinError(Exception):
    """Base class of every error spmkin raises on purpose."""


class DesignError(SpmkinError, ValueError):
    """A design parameter is missing, non-finite or out of its range."""


class InputError(SpmkinError, ValueError):
    """An input array has the wrong shape or holds a non-finite value."""


class NotARotationError(InputError):
    """A matrix given as an orientation is not a proper rotation (orthonormal, det = +1)."""


class UnreachableError(SpmkinError, ValueError):
    """A pose that the design cannot reach (in its working mode) where one is required."""


class UnknownSensorError(SpmkinError, KeyError):
    """A sensor name is not one of ``theta1A ... theta3C``."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable
        return str(self.args[0]) if self.args else ""


def reasons_where(failed, describe):
    """An object array of the shape of ``failed`` with ``describe(index)`` where it is True and
    "" elsewhere; a plain str for a single sample (0-d)."""
    import numpy as np

    failed = np.asarray(failed)
    out = np.full(failed.shape, "", dtype=object)
    for idx in np.argwhere(failed):
        out[tuple(idx)] = describe(tuple(idx))
    return out.item() if out.ndim == 0 else out
