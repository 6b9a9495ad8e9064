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
from ..inverse import inverse_kinematics
from ..jacobians import dexterity, parallel_dexterity, serial_measure
from ..redundant import forward_kinematics_redundant
from ..rotations import rotation_from_euler
from ..sensors import PASSIVE

DEG = math.pi / 180.0

#: Below these the maps mark a configuration as near a singularity.
NEAR_PARALLEL = 0.05
NEAR_SERIAL = 0.05


@dataclass
class MapResult:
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
        return self.reachable & (self.eta_A < NEAR_PARALLEL)

    @property
    def near_serial(self) -> np.ndarray:
        return self.reachable & (self.serial < NEAR_SERIAL)


def run_maps(design: Design, phi: float = 50 * DEG,
             psi_range: tuple[float, float] = (45 * DEG, 225 * DEG),
             theta_range: tuple[float, float] = (1 * DEG, 110 * DEG),
             n_psi: int = 181, n_theta: int = 110, sensors=PASSIVE) -> MapResult:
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
    from ..fusion.bound import crb
    from ..sensors import ACTUATED

    for name, sset in (("3 sensors", ACTUATED), ("4 sensors: theta2A", ACTUATED + ("theta2A",)),
                       ("4 sensors: theta3A", ACTUATED + ("theta3A",))):
        g = nan.copy()
        if ok.any():
            g[ok] = np.sqrt(np.trace(crb(design, R[ok], sset, 1.0), axis1=-2, axis2=-1))
        result.gain[name] = g
    return result
