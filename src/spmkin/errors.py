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


class UnknownSensorError(SpmkinError, KeyError):
    """A sensor name is not one of ``theta1A ... theta3C``."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable
        return str(self.args[0]) if self.args else ""
