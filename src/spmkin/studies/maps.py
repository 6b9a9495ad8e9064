"""Dexterity and singularity maps (paper Fig. 2) over (psi, theta) at a fixed self-rotation.

At each grid orientation: reachability in the design's working mode, the dexterity
``eta = 1/cond(J)``, the parallel dexterity ``eta_A = 1/cond(A)``, the serial measure, and the
conditions of the redundant closed forms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..design import Design
from ..errors import InputError
from ..fusion.bound import crb
from ..inverse import inverse_kinematics
from ..jacobians import dexterity, parallel_dexterity, serial_measure
from ..redundant import forward_kinematics_redundant
from ..rotations import rotation_from_euler
from ..sensors import ACTUATED, PASSIVE

DEG = math.pi / 180.0

#: Below these the maps mark a configuration as near a singularity.
NEAR_PARALLEL = 0.05
NEAR_SERIAL = 0.05


@dataclass
class MapResult:
    """The maps over a (psi, theta) grid at one self-rotation phi; arrays are
    (n_theta, n_psi), NaN where unreachable.

    Examples
    --------
    >>> m = run_maps(Design.preset("haptic"), n_psi=5, n_theta=4, sensors=("theta3A",))
    >>> m.eta.shape, list(m.condition), sorted(m.gain)[0]
    ((4, 5), ['theta3A'], '3 sensors')
    """

    design: Design
    phi: float
    psi: np.ndarray  # (n_psi,) rad
    theta: np.ndarray  # (n_theta,) rad
    reachable: np.ndarray  # (n_theta, n_psi) bool
    eta: np.ndarray  # NaN where unreachable
    eta_A: np.ndarray
    serial: np.ndarray
    condition: dict[str, np.ndarray] = field(default_factory=dict)
    #: sqrt(trace(CRB)) per unit sensor noise, by sensor set: the error gain of the best
    #: estimator with those sensors (inf where they do not determine the orientation)
    gain: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def near_parallel(self) -> np.ndarray:
        """Reachable points near a parallel singularity (``eta_A < NEAR_PARALLEL``).

        Examples
        --------
        >>> m = run_maps(Design.preset("haptic"), n_psi=9, n_theta=6, sensors=())
        >>> m.near_parallel.shape, m.near_parallel.dtype
        ((6, 9), dtype('bool'))
        """
        return self.reachable & (self.eta_A < NEAR_PARALLEL)

    @property
    def near_serial(self) -> np.ndarray:
        """Reachable points near a serial singularity (``serial < NEAR_SERIAL``).

        Examples
        --------
        >>> m = run_maps(Design.preset("haptic"), n_psi=9, n_theta=6, sensors=())
        >>> bool((m.near_serial <= m.reachable).all())
        True
        """
        return self.reachable & (self.serial < NEAR_SERIAL)


def run_maps(design: Design, phi: float = 50 * DEG,
             psi_range: tuple[float, float] = (45 * DEG, 225 * DEG),
             theta_range: tuple[float, float] = (1 * DEG, 110 * DEG),
             n_psi: int = 181, n_theta: int = 110, sensors=PASSIVE) -> MapResult:
    """Reachability, dexterities, serial measure, closed-form conditions and CRB gains over
    an ``n_theta`` x ``n_psi`` grid of (psi, theta) at self-rotation ``phi``.

    Examples
    --------
    >>> m = run_maps(Design.preset("haptic"), n_psi=7, n_theta=5, sensors=("theta2A",))
    >>> m.reachable.shape, bool(np.isnan(m.eta[~m.reachable]).all())
    ((5, 7), True)
    >>> run_maps(Design.preset("haptic"), n_psi=1, n_theta=5)
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected a grid of at least 2 x 2, got 1 x 5
    """
    if min(n_psi, n_theta) < 2:
        raise InputError(f"Expected a grid of at least 2 x 2, got {n_psi} x {n_theta}")
    psi = np.linspace(*psi_range, n_psi)
    theta = np.linspace(*theta_range, n_theta)
    P, T = np.meshgrid(psi, theta)
    R = rotation_from_euler(P, T, phi)
    ik = inverse_kinematics(design, R)
    ok = ik.ok
    nan = np.full(ok.shape, np.nan)
    eta, eta_A, serial = nan.copy(), nan.copy(), nan.copy()
    if ok.any():
        eta[ok] = dexterity(design, R[ok], ik.theta1[ok])
        eta_A[ok] = parallel_dexterity(design, R[ok], ik.theta1[ok])
        serial[ok] = serial_measure(design, R[ok], ik.theta1[ok])
    result = MapResult(design, phi, psi, theta, ok, eta, eta_A, serial)
    for sensor in sensors:
        joint, leg = int(sensor[5]), "ABC".index(sensor[6])
        cond = nan.copy()
        if ok.any():
            value = (ik.theta2 if joint == 2 else ik.theta3)[ok][:, leg]
            cond[ok] = forward_kinematics_redundant(design, ik.theta1[ok], sensor, value,
                                                    min_condition=0.0).condition
        result.condition[sensor] = cond
    for name, sset in (("3 sensors", ACTUATED), ("4 sensors: theta2A", ACTUATED + ("theta2A",)),
                       ("4 sensors: theta3A", ACTUATED + ("theta3A",))):
        g = nan.copy()
        if ok.any():
            g[ok] = np.sqrt(np.trace(crb(design, R[ok], sset, 1.0), axis1=-2, axis2=-1))
        result.gain[name] = g
    return result
