"""Sensor names of the conventions: ``theta{joint}{leg}``, joint 1..3, leg A..C."""

from __future__ import annotations

from typing import NamedTuple

from .errors import UnknownSensorError

LEGS = ("A", "B", "C")
ACTUATED = ("theta1A", "theta1B", "theta1C")
PASSIVE = ("theta2A", "theta2B", "theta2C", "theta3A", "theta3B", "theta3C")
ALL_SENSORS = ACTUATED + PASSIVE


class Sensor(NamedTuple):
    """A parsed sensor name: ``joint`` in 1..3 (1 = actuated), ``leg`` in 0..2 (A..C)."""

    joint: int
    leg: int

    @property
    def name(self) -> str:
        return f"theta{self.joint}{LEGS[self.leg]}"


def parse_sensor(name: str) -> Sensor:
    """Parse a sensor name such as ``"theta3A"``.

    Raises
    ------
    UnknownSensorError
        If ``name`` is not one of ``theta1A ... theta3C``.
    """
    if name not in ALL_SENSORS:
        raise UnknownSensorError(
            f"unknown sensor {name!r}; expected one of {', '.join(ALL_SENSORS)}"
        )
    return Sensor(int(name[5]), LEGS.index(name[6]))
