"""Orientation estimators compared in the studies: the 3-sensor FKM and the redundant closed
forms, each from (noisy) joint readings."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..forward import forward_kinematics
from ..redundant import forward_kinematics_redundant
from ..sensors import ACTUATED, PASSIVE


@dataclass(frozen=True)
class Estimator:
    """An estimator: ``key`` is "fk3" (three actuated sensors, the assembly mode nearest a
    reference) or a passive sensor name (its closed form with the three actuated ones).

    Examples
    --------
    >>> CASE2.key, CASE2.label
    ('theta3A', 'case 2: theta3A')
    """

    key: str
    label: str

    @property
    def sensors(self) -> tuple[str, ...]:
        """The sensors the estimator reads.

        Examples
        --------
        >>> FK3.sensors, CASE1.sensors[-1]
        (('theta1A', 'theta1B', 'theta1C'), 'theta2A')
        """
        return ACTUATED if self.key == "fk3" else ACTUATED + (self.key,)


FK3 = Estimator("fk3", "3 sensors (FKM, nearest mode)")
CASE1 = Estimator("theta2A", "case 1: theta2A")
CASE2 = Estimator("theta3A", "case 2: theta3A")
PAPER_ESTIMATORS = (FK3, CASE1, CASE2)


def passive_estimator(sensor: str) -> Estimator:
    """The closed form with a 4th sensor on the passive joint ``sensor``.

    Examples
    --------
    >>> passive_estimator("theta3A") is CASE2, passive_estimator("theta2B").label
    (True, '4th sensor: theta2B')
    """
    if sensor == "theta2A":
        return CASE1
    if sensor == "theta3A":
        return CASE2
    return Estimator(sensor, f"4th sensor: {sensor}")


ALL_PASSIVE_ESTIMATORS = tuple(passive_estimator(s) for s in PASSIVE)


def estimate(design: Design, estimator: Estimator, readings: dict[str, np.ndarray],
             reference: np.ndarray, sigma: float | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
    """Orientations (n, 3, 3) and an ok mask (n,) from readings (rad) of shape (n,).

    ``reference`` (n, 3, 3) picks the assembly mode of the 3-sensor FKM (the true pose in the
    accuracy study, the previous estimate when tracking); the closed forms ignore it.
    ``sigma`` (rad) is the readings' noise, for the closed forms' verdicts (their
    consistency test and covariance); None or 0 (noise-free readings) uses the default
    0.04 deg.

    Examples
    --------
    >>> from spmkin.inverse import inverse_kinematics
    >>> d = Design.preset("haptic")
    >>> R = d.central_rotation(np.array([0.75, 0.95]))
    >>> j = inverse_kinematics(d, R).joints
    >>> readings = {s: j[:, i] for i, s in enumerate(ACTUATED + PASSIVE)}
    >>> R_est, ok = estimate(d, CASE2, readings, R)
    >>> bool(ok.all()), bool(np.allclose(R_est, R))
    (True, True)
    """
    theta1 = np.stack([readings[s] for s in ACTUATED], axis=-1)
    if estimator.key == "fk3":
        near = forward_kinematics(design, theta1).nearest(reference)
        return near.R, near.ok
    noise = {} if sigma is None or not sigma > 0 else {"sigma": float(sigma)}
    sol = forward_kinematics_redundant(design, theta1, estimator.key, readings[estimator.key],
                                       **noise)
    return sol.R, sol.ok
