"""The start of a calibration: the log as a matrix, the reading directions that explain it, and
the starting orientations (the per-pose maximum-likelihood estimate with the nominal design,
or the reference orientation where there is none).

Examples
--------
>>> readings_matrix({"theta1A": [0.1], "theta1B": [0.2]})[0]
('theta1A', 'theta1B')
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.stats import chi2 as chi2_dist

from ..design import Design
from ..errors import InputError
from ..fusion import estimate
from ..rotations import as_real_array
from ..sensors import ALL_SENSORS, joints_from_readings, parse_sensor
from ..status import Status
from .problem import Evaluation, Problem, evaluate


def readings_matrix(readings) -> tuple[tuple[str, ...], np.ndarray]:
    """The sensors and the (n, m) matrix of a log given as a mapping sensor -> (n,) readings.

    Examples
    --------
    >>> readings_matrix({"theta1A": [0.1, 0.2]})[1].shape
    (2, 1)
    """
    if not isinstance(readings, Mapping):
        raise InputError(f"Expected readings as a mapping sensor name -> (n,) array, got "
                         f"{type(readings).__name__}")
    sensors = tuple(readings)
    for s in sensors:
        parse_sensor(s)
    cols = []
    for s in sensors:
        a = as_real_array(readings[s], f"readings[{s!r}]")
        if a.ndim != 1:
            raise InputError(f"readings[{s!r}]: expected a 1-d array (one reading per pose), "
                             f"got shape {a.shape}")
        cols.append(a)
    n = {len(a) for a in cols}
    if len(n) != 1:
        raise InputError(f"Expected readings with the same number of poses for every sensor, got "
                         f"{ {s: len(a) for s, a in zip(sensors, cols, strict=True)} }")
    z = np.stack(cols, axis=1) if cols else np.zeros((0, 0))
    bad = np.argwhere(~np.isfinite(z))
    if len(bad):
        i, q = bad[0]
        raise InputError(f"readings[{sensors[q]!r}]: expected finite values, got "
                         f"{z[i, q]!r} at index {int(i)}")
    return sensors, z


def start_orientations(design: Design, sensors, z: np.ndarray, sig: np.ndarray):
    """The per-pose MLE with the nominal design: (estimate, usable poses).

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> from spmkin.calibration import simulate_log
    >>> log = simulate_log(d, 3, 0.0, sensors=("theta1A", "theta1B", "theta1C", "theta3A"))
    >>> s, z = readings_matrix(log.readings)
    >>> start_orientations(d, s, z, np.full(4, 1e-3))[1].tolist()
    [True, True, True]
    """
    plain = design.replace(offsets=(0.0,) * 9, directions=(1,) * 9)
    joints = {s: joints_from_readings(design, s, z[:, q]) for q, s in enumerate(sensors)}
    est = estimate(plain, joints, dict(zip(sensors, sig.tolist(), strict=True)))
    # a nominal model that is not the device fails the chi-square test: that is what
    # calibration is for, so an inconsistent (or ambiguous) best fit is a good start
    usable = np.isin(est.status, (Status.OK, Status.INCONSISTENT, Status.NEAR_SINGULAR))
    usable &= np.isfinite(est.R).all(axis=(-2, -1))
    return est, usable


def start_misfit(design: Design, sensors, z: np.ndarray, sig: np.ndarray) -> float:
    """The median chi-square of the start (inf for a pose without one).

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> from spmkin.calibration import simulate_log
    >>> log = simulate_log(d, 3, 0.0, sensors=("theta1A", "theta1B", "theta1C", "theta3A"))
    >>> s, z = readings_matrix(log.readings)
    >>> start_misfit(d, s, z, np.full(4, 1e-3)) < 1e-6
    True
    """
    est, usable = start_orientations(design, sensors, z, sig)
    c2 = np.where(usable, np.asarray(est.chi2, dtype=float), np.inf)
    return float(np.median(c2))


def reading_directions(design: Design, sensors, z: np.ndarray, sig: np.ndarray):
    """The reading directions that explain the log: an encoder that turns the other way than
    the nominal design makes the start misfit by the whole angle; each sensor's direction is
    flipped in turn while that lowers the median chi-square of the start tenfold (greedy).

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> from spmkin.calibration import simulate_log
    >>> dev = d.with_sensor_model(directions={"theta3A": -1})
    >>> log = simulate_log(dev, 8, 0.0, sensors=("theta1A", "theta1B", "theta1C", "theta3A"))
    >>> s, z = readings_matrix(log.readings)
    >>> reading_directions(d, s, z, np.full(4, 1e-3))[1]
    ['theta3A']
    """
    best = start_misfit(design, sensors, z, sig)
    flipped: list[str] = []
    limit = float(chi2_dist.isf(1e-4, max(len(sensors) - 3, 1)))
    for _round in range(len(sensors)):
        if best <= limit:
            break
        trials = []
        for s in sensors:
            j = ALL_SENSORS.index(s)
            d = list(design.directions)
            d[j] = -d[j]
            cand = design.replace(directions=tuple(d))
            trials.append((start_misfit(cand, sensors, z, sig), s, cand))
        c, s, cand = min(trials, key=lambda t: t[0])
        if not c < 0.1 * best:
            break
        best, design = c, cand
        flipped = [f for f in flipped if f != s] if s in flipped else flipped + [s]
    return design, flipped


def directions_of_log(design: Design, sensors, z: np.ndarray,
                      sig: np.ndarray) -> tuple[Design, list[str]]:
    """The design with the reading directions that explain the log (:func:`reading_directions`,
    with four sensors or more; three read too little to tell) and a note per sensor flipped.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> from spmkin.calibration import simulate_log
    >>> dev = d.with_sensor_model(directions={"theta3A": -1})
    >>> log = simulate_log(dev, 8, 0.0, sensors=("theta1A", "theta1B", "theta1C", "theta3A"))
    >>> s, z = readings_matrix(log.readings)
    >>> directions_of_log(d, s, z, np.full(4, 1e-3))[1][0][:40]
    'theta3A reads the other way than the nom'
    """
    if len(sensors) < 4:
        return design, []
    design, flipped = reading_directions(design, sensors, z, sig)
    return design, [f"{s} reads the other way than the nominal design (direction "
                    f"{design.directions[ALL_SENSORS.index(s)]:+d}): kept in the calibrated "
                    "design" for s in flipped]


def starting_orientations(prob: Problem, design: Design,
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, Evaluation]:
    """The starting orientations (n, 3, 3), the poses that have one (sorted), those without,
    and the evaluation (with Jacobians) at ``x = 0`` over the poses that have one.

    A pose starts from its per-pose MLE with ``design`` (four sensors or more) or else from
    the reference; a pose whose start does not evaluate (a leg that does not close) is
    dropped. An InputError when fewer than :attr:`Problem.need` poses are left.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> from spmkin.calibration import simulate_log
    >>> from spmkin.calibration.problem import build_problem
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> log = simulate_log(d, 6, 1e-4, seed=0, sensors=sensors)
    >>> s, z = readings_matrix(log.readings)
    >>> prob = build_problem(d, ["offset_theta3A"], s, z, np.full(4, 1e-4), None, 1.0)
    >>> R0, poses, no_start, ev0 = starting_orientations(prob, d)
    >>> poses.tolist(), no_start.tolist(), ev0.Jp.shape
    ([0, 1, 2, 3, 4, 5], [], (6, 4, 1))
    """
    z, ref = prob.z, prob.reference
    n = len(z)
    R0 = np.full((n, 3, 3), np.nan)
    start = np.zeros(n, bool)
    if len(prob.sensors) >= 4:
        est, usable = start_orientations(design, prob.sensors, z, prob.sigma)
        R0[usable] = est.R[usable]
        start |= usable
    if ref is not None:
        R0[~start] = ref[~start]
        start[:] = True
    poses = np.flatnonzero(start)
    x0 = np.zeros(len(prob.sel))
    ev0 = evaluate(prob, x0, R0, poses)
    poses = poses[ev0.ok]
    no_start = np.flatnonzero(~np.isin(np.arange(n), poses))
    if len(poses) < prob.need:
        raise InputError(f"readings: only {len(poses)} pose(s) have a starting orientation "
                         f"with the nominal design, expected at least {prob.need}")
    ev0 = evaluate(prob, x0, R0, poses)
    return R0, poses, no_start, ev0
