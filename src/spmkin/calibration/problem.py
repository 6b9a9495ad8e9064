"""The calibration problem: the parameters chosen, the log, and its residuals and Jacobians
(see :mod:`spmkin.calibration.solve` for the mathematics).

Examples
--------
>>> float(wrap(np.array(4.0)))  # doctest: +ELLIPSIS
-2.28318...
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..errors import InputError
from ..sensors import ALL_SENSORS
from .model import ALL_PARAMETERS, Chart, joint_angles, log_rotation

#: Central-difference step of the geometric parameter derivatives (rad).
FD_STEP = 1e-6


def wrap(a):
    """Angles wrapped to (-pi, pi].

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.calibration.solve import Problem, calibrate, evaluate, information
    >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
    >>> from spmkin.sensors import ALL_SENSORS
    >>> float(wrap(np.array(-4.0)))  # doctest: +ELLIPSIS
    2.28318...
    """
    return np.arctan2(np.sin(a), np.cos(a))


@dataclass
class Problem:
    """Problem.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.calibration.solve import Problem, calibrate, evaluate, information
    >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
    >>> from spmkin.sensors import ALL_SENSORS
    >>> from spmkin.inverse import inverse_kinematics
    >>> from spmkin.calibration.simulate import random_poses
    >>> from spmkin.sensors import ALL_SENSORS
    >>> d = Design.preset("haptic")
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> chart = Chart(d)
    >>> sel = np.array([ALL_PARAMETERS.index(f"offset_{s}") for s in sensors])
    >>> idx = np.array([ALL_SENSORS.index(s) for s in sensors])
    >>> R = random_poses(d, 6, seed=0)  # reachable poses
    >>> z = inverse_kinematics(d, R).joints[:, idx]  # noise-free readings, zero offsets
    >>> prob = Problem(chart, sel, sensors, idx, np.ones(4), np.full(4, 1e-3), z, None, 1.0)
    >>> prob.rows, prob.full(np.ones(4))[sel].tolist()
    (4, [1.0, 1.0, 1.0, 1.0])
    """
    chart: Chart
    sel: np.ndarray  # chart indices of the selected parameters
    sensors: tuple[str, ...]
    idx: np.ndarray  # sensor indices (into ALL_SENSORS)
    d: np.ndarray  # directions of the sensors read
    sigma: np.ndarray  # (m,)
    z: np.ndarray  # (n, m) readings
    reference: np.ndarray | None  # (n, 3, 3)
    reference_sigma: float

    @property
    def rows(self) -> int:
        """The number of residual rows (samples times sensors).

        Examples
        --------
        >>> from spmkin import Design
        >>> from spmkin.calibration.solve import Problem, calibrate, evaluate, information
        >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
        >>> from spmkin.sensors import ALL_SENSORS
        >>> from spmkin.inverse import inverse_kinematics
        >>> from spmkin.calibration.simulate import random_poses
        >>> from spmkin.sensors import ALL_SENSORS
        >>> d = Design.preset("haptic")
        >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
        >>> chart = Chart(d)
        >>> sel = np.array([ALL_PARAMETERS.index(f"offset_{s}") for s in sensors])
        >>> idx = np.array([ALL_SENSORS.index(s) for s in sensors])
        >>> R = random_poses(d, 6, seed=0)  # reachable poses
        >>> z = inverse_kinematics(d, R).joints[:, idx]  # noise-free readings, zero offsets
        >>> prob = Problem(chart, sel, sensors, idx, np.ones(4), np.full(4, 1e-3), z, None, 1.0)
        >>> prob.rows  # one residual per sensor (and three with a reference orientation)
        4
        """
        return len(self.sensors) + (3 if self.reference is not None else 0)

    @property
    def need(self) -> int:
        """The fewest poses that identify the parameters: ``ceil((p + 1) / (rows - 3))``
        (each pose gives ``rows - 3`` equations once its orientation is solved).

        Examples
        --------
        >>> from spmkin import Design
        >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
        >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
        >>> sel = np.arange(9, 30)  # the 21 geometric coordinates
        >>> prob = Problem(Chart(Design.preset("haptic")), sel, sensors, np.arange(4),
        ...                np.ones(4), np.ones(4), np.zeros((0, 4)), None, 1.0)
        >>> prob.need  # 22 equations at one per pose
        22
        """
        return math.ceil((len(self.sel) + 1) / (self.rows - 3))

    def full(self, x_sel: np.ndarray) -> np.ndarray:
        """The full parameter vector with the selected entries set to ``x_sel`` (the others at
        their nominal values).

        Examples
        --------
        >>> from spmkin import Design
        >>> from spmkin.calibration.solve import Problem, calibrate, evaluate, information
        >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
        >>> from spmkin.sensors import ALL_SENSORS
        >>> from spmkin.inverse import inverse_kinematics
        >>> from spmkin.calibration.simulate import random_poses
        >>> from spmkin.sensors import ALL_SENSORS
        >>> d = Design.preset("haptic")
        >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
        >>> chart = Chart(d)
        >>> sel = np.array([ALL_PARAMETERS.index(f"offset_{s}") for s in sensors])
        >>> idx = np.array([ALL_SENSORS.index(s) for s in sensors])
        >>> R = random_poses(d, 6, seed=0)  # reachable poses
        >>> z = inverse_kinematics(d, R).joints[:, idx]  # noise-free readings, zero offsets
        >>> prob = Problem(chart, sel, sensors, idx, np.ones(4), np.full(4, 1e-3), z, None, 1.0)
        >>> x = prob.full(np.array([0.1, 0.2, 0.3, 0.4]))
        >>> x.shape, x[sel].tolist(), float(x.sum())
        ((30,), [0.1, 0.2, 0.3, 0.4], 1.0)
        """
        x = np.zeros(30)
        x[self.sel] = x_sel
        return x


def build_problem(design: Design, names: Sequence[str], sensors: tuple[str, ...], z: np.ndarray,
                  sigma: np.ndarray, reference: np.ndarray | None,
                  reference_sigma: float) -> Problem:
    """The problem of the parameters ``names`` about ``design`` for the log ``z`` (n, m) of
    ``sensors``; an InputError when the log has fewer poses than :attr:`Problem.need`.

    Examples
    --------
    >>> from spmkin import Design
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> prob = build_problem(Design.preset("haptic"), ["offset_theta3A"], sensors,
    ...                      np.zeros((5, 4)), np.ones(4), None, 1.0)
    >>> prob.sel.tolist(), prob.need
    ([6], 2)
    """
    chart = Chart(design, azimuth=[f"azimuth_w0{leg}" in names for leg in "ABC"])
    sel = np.array([ALL_PARAMETERS.index(nm) for nm in names], dtype=np.int64)
    idx = np.array([ALL_SENSORS.index(s) for s in sensors], dtype=np.int64)
    d = np.array(design.directions, dtype=float)[idx]
    prob = Problem(chart, sel, sensors, idx, d, sigma, z, reference, reference_sigma)
    if len(z) < prob.need:
        raise InputError(f"Expected readings with at least {prob.need} poses to identify "
                         f"{len(names)} parameter(s) ({prob.rows - 3} equation(s) per pose), "
                         f"got {len(z)}")
    return prob


@dataclass
class Evaluation:
    """Residuals (sigma units) of the poses evaluated, which are usable, and the Jacobians.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.calibration.solve import Problem, calibrate, evaluate, information
    >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
    >>> from spmkin.sensors import ALL_SENSORS
    >>> Evaluation(np.zeros((2, 4)), np.ones(2, bool)).JR is None
    True
    """

    r: np.ndarray  # (n, M)
    ok: np.ndarray  # (n,)
    JR: np.ndarray | None = None  # (n, M, 3)
    Jp: np.ndarray | None = None  # (n, M, p)


def evaluate(prob: Problem, x_sel: np.ndarray, R: np.ndarray, poses: np.ndarray,
              jac: bool = True) -> Evaluation:
    """Residuals (sigma units) and Jacobians at the poses ``poses`` (indices).

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.calibration.solve import Problem, calibrate, evaluate, information
    >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
    >>> from spmkin.sensors import ALL_SENSORS
    >>> from spmkin.inverse import inverse_kinematics
    >>> from spmkin.calibration.simulate import random_poses
    >>> from spmkin.sensors import ALL_SENSORS
    >>> d = Design.preset("haptic")
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> chart = Chart(d)
    >>> sel = np.array([ALL_PARAMETERS.index(f"offset_{s}") for s in sensors])
    >>> idx = np.array([ALL_SENSORS.index(s) for s in sensors])
    >>> R = random_poses(d, 6, seed=0)  # reachable poses
    >>> z = inverse_kinematics(d, R).joints[:, idx]  # noise-free readings, zero offsets
    >>> prob = Problem(chart, sel, sensors, idx, np.ones(4), np.full(4, 1e-3), z, None, 1.0)
    >>> ev = evaluate(prob, np.zeros(4), R, np.arange(6))
    >>> bool(np.abs(ev.r).max() < 1e-6), bool(ev.ok.all()), ev.JR.shape, ev.Jp.shape
    (True, True, (6, 4, 3), (6, 4, 4))
    """
    chart = prob.chart
    x = prob.full(x_sel)
    z = prob.z[poses]
    Rp = R[poses]
    n = len(poses)
    m = len(prob.sensors)
    g = chart.geometry(x)
    out = joint_angles(g, Rp, chart.working_mode, derivatives=jac)
    theta, ok = out[0][0], out[1][0]
    offsets = g.offsets[0, prob.idx]
    model = prob.d * theta[:, prob.idx] + offsets
    r = wrap(z - model) / prob.sigma
    rows = [r]
    if prob.reference is not None:
        e = log_batch(np.einsum("nij,nkj->nik", Rp, prob.reference[poses]))
        rows.append(e / prob.reference_sigma)
    res = np.concatenate(rows, axis=1)
    ok = ok & np.all(np.isfinite(res), axis=1)
    if not jac:
        return Evaluation(res, ok)
    D = out[2][0][:, prob.idx]  # (n, m, 3)
    scale = (prob.d / prob.sigma)[None, :, None]
    JR = np.zeros((n, prob.rows, 3))
    JR[:, :m] = -scale * D
    if prob.reference is not None:
        JR[:, m:] = np.eye(3) / prob.reference_sigma
    p = len(prob.sel)
    Jp = np.zeros((n, prob.rows, p))
    geo = [i for i, c in enumerate(prob.sel) if c >= 9]
    if geo:
        X = np.tile(x, (1 + 2 * len(geo), 1))
        for q, i in enumerate(geo):
            X[1 + 2 * q, prob.sel[i]] += FD_STEP
            X[2 + 2 * q, prob.sel[i]] -= FD_STEP
        th, _ = joint_angles(chart.geometry(X[1:]), Rp, chart.working_mode)
        th = th[:, :, prob.idx]
        for q, i in enumerate(geo):
            dth = wrap(th[2 * q] - th[2 * q + 1]) / (2 * FD_STEP)
            Jp[:, :m, i] = -(prob.d / prob.sigma) * dth
    for i, c in enumerate(prob.sel):
        if c < 9:
            hits = np.flatnonzero(prob.idx == c)
            for row in hits:
                Jp[:, row, i] = -1.0 / prob.sigma[row]
    bad = ~np.all(np.isfinite(JR), axis=(1, 2)) | ~np.all(np.isfinite(Jp), axis=(1, 2))
    ok = ok & ~bad
    return Evaluation(res, ok, JR, Jp)



def log_batch(R: np.ndarray) -> np.ndarray:
    """Rotation vectors of rotations (..., 3, 3).

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.calibration.solve import Problem, calibrate, evaluate, information
    >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
    >>> from spmkin.sensors import ALL_SENSORS
    >>> log_batch(np.eye(3)[None]).tolist()
    [[0.0, 0.0, 0.0]]
    """
    return log_rotation(R)
