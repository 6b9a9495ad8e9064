"""Typed exceptions of spmkin.

Every error raised on bad input names the offending field, value and (in a batch) index.

Examples
--------
>>> import spmkin
>>> try:
...     spmkin.estimate(spmkin.Design.preset("haptic"), {"theta1A": 0.1}, 1e-3)
... except InputError as e:
...     print(e)
Expected at least three sensors, got ['theta1A']
"""

from __future__ import annotations


class SpmkinError(Exception):
    """Base class of every error spmkin raises on purpose.

    Examples
    --------
    Every error spmkin raises on purpose can be caught as one type:

    >>> from spmkin.sensors import parse_sensor
    >>> try:
    ...     parse_sensor("theta4A")
    ... except SpmkinError as e:
    ...     print(type(e).__name__)
    UnknownSensorError
    """


class DesignError(SpmkinError, ValueError):
    """A design parameter is missing, non-finite or out of its range.

    Examples
    --------
    >>> import spmkin
    >>> try:
    ...     spmkin.Design.preset("haptic").replace(alpha1=4.0)
    ... except DesignError as e:
    ...     print(isinstance(e, ValueError))
    True
    """


class InputError(SpmkinError, ValueError):
    """An input array has the wrong shape or holds a non-finite value.

    Examples
    --------
    >>> import spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> try:
    ...     spmkin.forward_kinematics(d, [0.1, 0.2])
    ... except InputError as e:
    ...     print(e)
    Expected theta1 of shape (..., 3) (legs A, B, C), got shape (2,)
    """


class NotARotationError(InputError):
    """A matrix given as an orientation is not a proper rotation (orthonormal, det = +1).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> try:
    ...     spmkin.inverse_kinematics(d, 2.0 * np.eye(3))
    ... except NotARotationError as e:
    ...     print(isinstance(e, InputError))
    True
    """


class UnreachableError(SpmkinError, ValueError):
    """A pose that the design cannot reach (in its working mode) where one is required.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> from spmkin.studies.accuracy import noisy_readings
    >>> d = spmkin.Design.preset("haptic")
    >>> try:
    ...     noisy_readings(d, np.eye(3)[None], 0.0, np.random.default_rng(0))
    ... except UnreachableError as e:
    ...     print(str(e).split(":")[0])
    pose 0 of the study is unreachable
    """


class UnknownSensorError(InputError, KeyError):
    """A sensor name is not one of ``theta1A ... theta3C`` (an :class:`InputError`, and a
    ``KeyError`` as a lookup of a name).

    Examples
    --------
    >>> from spmkin.sensors import parse_sensor
    >>> try:
    ...     parse_sensor("theta1D")
    ... except UnknownSensorError as e:
    ...     print(str(e).split(" (")[0], isinstance(e, KeyError), isinstance(e, InputError))
    Expected sensor as a sensor name True True
    """

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable
        return str(self.args[0]) if self.args else ""


def reasons_where(failed, describe):
    """An object array of the shape of ``failed`` with ``describe(index)`` where it is True and
    "" elsewhere; a plain str for a single sample (0-d).

    Examples
    --------
    >>> import numpy as np
    >>> reasons_where(np.array([False, True]), lambda idx: f"bad sample {idx[0]}").tolist()
    ['', 'bad sample 1']
    >>> reasons_where(np.False_, lambda idx: "never")
    ''
    """
    import numpy as np

    failed = np.asarray(failed)
    out = np.full(failed.shape, "", dtype=object)
    for idx in np.argwhere(failed):
        out[tuple(idx)] = describe(tuple(idx))
    return out.item() if out.ndim == 0 else out
