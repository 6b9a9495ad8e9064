"""Sensor names of the conventions: ``theta{joint}{leg}``, joint 1..3, leg A..C.

Examples
--------
>>> ALL_SENSORS[:4], len(ALL_SENSORS)
(('theta1A', 'theta1B', 'theta1C', 'theta2A'), 9)
>>> import spmkin
>>> d = spmkin.Design.preset("haptic").with_sensor_model(offsets={"theta3A": 0.25})
>>> round(float(joints_from_readings(d, "theta3A", readings_from_joints(d, "theta3A", 1.0))), 12)
1.0
"""

from __future__ import annotations

from typing import NamedTuple

from .errors import UnknownSensorError

LEGS = ("A", "B", "C")
ACTUATED = ("theta1A", "theta1B", "theta1C")
PASSIVE = ("theta2A", "theta2B", "theta2C", "theta3A", "theta3B", "theta3C")
ALL_SENSORS = ACTUATED + PASSIVE
_INDEX = {s: k for k, s in enumerate(ALL_SENSORS)}


class Sensor(NamedTuple):
    """A parsed sensor name: ``joint`` in 1..3 (1 = actuated), ``leg`` in 0..2 (A..C).

    Examples
    --------
    >>> s = parse_sensor("theta3B")
    >>> s.joint, s.leg, s.name
    (3, 1, 'theta3B')
    """

    joint: int
    leg: int

    @property
    def name(self) -> str:
        """The sensor name ``theta{joint}{leg}``.

        Examples
        --------
        >>> Sensor(joint=2, leg=2).name
        'theta2C'
        """
        return f"theta{self.joint}{LEGS[self.leg]}"


_CODES = {s: Sensor(int(s[5]), LEGS.index(s[6])) for s in ALL_SENSORS}

def parse_sensor(name: str, argument: str = "sensor") -> Sensor:
    """Parse a sensor name such as ``"theta3A"``.

    Raises
    ------
    UnknownSensorError
        If ``name`` is not one of ``theta1A ... theta3C`` (the message names ``argument``).

    Examples
    --------
    >>> parse_sensor("theta1A")
    Sensor(joint=1, leg=0)
    >>> parse_sensor("theta9A")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.UnknownSensorError: Expected sensor as a sensor name (theta1A, ...), got 'theta9A'
    """
    if name not in _CODES:
        raise UnknownSensorError(f"Expected {argument} as a sensor name "
                                 f"({', '.join(ALL_SENSORS)}), got {_what(name)}")
    return _CODES[name]


def _what(value) -> str:
    if isinstance(value, str):
        return repr(value)
    return f"{type(value).__name__} {value!r}"


def sensor_names(sensors, argument: str = "sensors") -> tuple[str, ...]:
    """Validated, distinct sensor names from a sequence of names or a mapping (readings)
    keyed by them: the one check of a set of sensors.

    Raises :class:`~spmkin.errors.InputError` for a single string, a design or anything else
    that is not a collection of names, or a name given twice, and
    :class:`~spmkin.errors.UnknownSensorError` for a name that is not one of ``theta1A ...
    theta3C``.

    Examples
    --------
    >>> sensor_names({"theta1A": 0.1, "theta3A": 0.2})
    ('theta1A', 'theta3A')
    >>> sensor_names("theta1A")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected sensors as a sequence ..., got the string 'theta1A'
    """
    from .errors import InputError

    if isinstance(sensors, str | bytes):
        raise InputError(f"Expected {argument} as a sequence of sensor names, got the string "
                         f"{sensors!r}")
    if hasattr(sensors, "kernel_params"):  # a Design (sensors sits below design)
        raise InputError(f"Expected {argument} as a sequence of sensor names, got a Design")
    try:
        names = tuple(sensors)
    except TypeError:
        raise InputError(f"Expected {argument} as a sequence of sensor names, got "
                         f"{type(sensors).__name__}") from None
    for s in names:
        if not isinstance(s, str):
            raise UnknownSensorError(f"Expected {argument} as sensor names "
                                     f"({', '.join(ALL_SENSORS)}), got {_what(s)}")
        parse_sensor(s, argument)
    if len(set(names)) != len(names):
        raise InputError(f"Expected {argument} distinct, got {list(names)}")
    return names


def sensor_indices(sensors, argument: str = "sensors"):
    """Positions (int64 array) of sensor names in ``ALL_SENSORS`` (theta1A..C, theta2A..C,
    theta3A..C), after :func:`sensor_names`.

    Examples
    --------
    >>> sensor_indices(("theta1A", "theta3A", "theta2C")).tolist()
    [0, 6, 5]
    """
    import numpy as np

    return np.array([_INDEX[s] for s in sensor_names(sensors, argument)], dtype=np.int64)


def _wrap(a):
    import numpy as np

    return np.arctan2(np.sin(a), np.cos(a))


def _angles(z, name: str):
    """``z`` as a float array of finite angles, or an InputError naming the sensor (and the
    first non-finite index)."""
    from .boundary import as_real_array, require_finite

    arr = as_real_array(z, name)
    require_finite(arr, name)
    return arr


def _in_range(a):
    """``a`` where it is already in [-pi, pi], wrapped elsewhere (the identity reading model)."""
    import numpy as np

    inside = np.abs(a) <= np.pi
    if inside.all():
        return a
    return np.where(inside, a, _wrap(a))


def joints_from_readings(design, name: str, z):
    """Joint angle of sensor ``name`` from its reading: ``theta = wrap(d (z - o))``.

    The inverse of the reading model ``z = wrap(d theta + o)`` of the conventions, with the
    design's direction ``d`` (+-1) and offset ``o`` (rad). The result is always an angle in
    [-pi, pi], with or without a sensor model: for a design without one, a reading already in
    that range is returned unchanged and any other finite reading is wrapped (7 rad is the
    joint at ``7 - 2 pi``).

    Raises
    ------
    InputError
        If a reading is not a finite real number (naming the sensor and the index).

    Examples
    --------
    >>> import math
    >>> from spmkin import Design
    >>> d = Design.preset("haptic").with_sensor_model(offsets={"theta1A": 0.1})
    >>> round(float(joints_from_readings(d, "theta1A", 0.3)), 12)
    0.2
    """

    k = ALL_SENSORS.index(parse_sensor(name).name)
    o, d = design.offsets[k], design.directions[k]
    z = _angles(z, name)
    if o == 0.0 and d == 1:
        return _in_range(z)
    return _wrap(d * (z - o))


def readings_from_joints(design, name: str, theta):
    """The reading of sensor ``name`` for joint angle ``theta``: ``z = wrap(d theta + o)``.

    Wrapped like :func:`joints_from_readings`: always in [-pi, pi], an angle already in that
    range unchanged when the design has no sensor model.

    Raises
    ------
    InputError
        If a joint angle is not a finite real number (naming the sensor and the index).

    Examples
    --------
    >>> from spmkin import Design
    >>> d = Design.preset("haptic").with_sensor_model(directions={"theta2B": -1})
    >>> float(readings_from_joints(d, "theta2B", 0.5))
    -0.5
    """

    k = ALL_SENSORS.index(parse_sensor(name).name)
    o, d = design.offsets[k], design.directions[k]
    theta = _angles(theta, name)
    if o == 0.0 and d == 1:
        return _in_range(theta)
    return _wrap(d * theta + o)
