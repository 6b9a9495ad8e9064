"""Tracking an orientation along a motion from joint sensors.

Each sample is the global maximum-likelihood estimate of :func:`~spmkin.fusion.estimate`
(every well-posed closed form and assembly mode, when needed) with the previous estimate as
one more candidate, so the verdict is the estimator's: chi-square test, convergence,
ambiguity (the global search). With three sensors the previous estimate picks the assembly
mode, and a sample where another mode is within ``separation`` sigmas (the modes merging at a
singularity) is flagged ``NEAR_SINGULAR`` while the tracker follows the nearest one. With five
or more sensors an inconsistent sample is re-estimated without each sensor in turn; the best
consistent fit is kept with status ``GLITCH`` and the dropped sensor named. With four (one
redundant reading) every drop-one subset fits exactly, so no sensor can be blamed and the
sample stays ``INCONSISTENT``.

The whole motion runs in one compiled call (:meth:`Tracker.run`), one sample in one
(:meth:`Tracker.update`).

Examples
--------
Through the haptic design's central parallel singularity (phi from 45 to 55 deg) with a
fourth sensor on theta3A:

>>> import numpy as np, spmkin
>>> d = spmkin.Design.preset("haptic")
>>> R = d.central_rotation(np.radians(np.linspace(45.0, 55.0, 11)))
>>> joints = spmkin.inverse_kinematics(d, R).joints
>>> S = ("theta1A", "theta1B", "theta1C", "theta3A")
>>> res = Tracker(d, S, np.radians(0.04)).run(
...     {s: joints[:, spmkin.ALL_SENSORS.index(s)] for s in S})
>>> bool(res.ok.all()), bool(np.all(spmkin.geodesic_angle(res.R, R) < 1e-9))
(True, True)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._kernels import global_search as G
from ..design import Design
from ..errors import InputError, UnknownSensorError, reasons_where
from ..rotations import as_rotation
from ..sensors import joints_from_readings
from ..status import Status
from .bound import sensor_names
from .mle import (
    AMBIGUITY,
    MAX_ITERATIONS,
    P_VALUE,
    SEPARATION,
    Estimate,
    as_values,
    estimate,
    estimate_from_kernel,
    make_plan,
    mark_out_of_limits,
    plan_for,
)

# the ten arrays of the drop-one-sensor plans (take, idx, sig, has_act, act, leads, joints,
# cols, n_pass, par), spread into the kernel's ten sub_* arguments: a fixed length lets mypy
# count the arguments of the call
_SubPlans = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                  np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass(slots=True)
class TrackStep:
    """One tracked sample: rotation, covariance (rad^2), chi-square, status
    (:class:`~spmkin.status.Status`), the sensor dropped as a glitch (or None), reason.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> S = ("theta1A", "theta1B", "theta1C", "theta3A", "theta3B")
    >>> joints = spmkin.inverse_kinematics(d, d.central_rotation(np.radians([30, 33, 36]))).joints
    >>> z = {s: joints[:, spmkin.ALL_SENSORS.index(s)].copy() for s in S}
    >>> z["theta3B"][1] += 0.05  # a 2.9 deg glitch of theta3B at the second sample
    >>> res = Tracker(d, S, np.radians(0.04)).run(z)
    >>> step = res[1]
    >>> step.status.label, step.dropped, step.R.shape, bool(step.chi2 < 1e-12)
    ('glitch', 'theta3B', (3, 3), True)
    """

    R: np.ndarray
    covariance: np.ndarray
    chi2: float
    status: Status
    dropped: str | None
    reason: str = ""

    @property
    def ok(self) -> bool:
        """True when ``status == OK``.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> S = ("theta1A", "theta1B", "theta1C", "theta3A", "theta3B")
        >>> R = d.central_rotation(np.radians([30.0, 33.0, 36.0]))
        >>> joints = spmkin.inverse_kinematics(d, R).joints
        >>> z = {s: joints[:, spmkin.ALL_SENSORS.index(s)].copy() for s in S}
        >>> z["theta3B"][1] += 0.05  # a 2.9 deg glitch of theta3B at the second sample
        >>> res = Tracker(d, S, np.radians(0.04)).run(z)
        >>> [step.ok for step in res]
        [True, False, True]
        """
        return self.status == Status.OK

    @property
    def lost(self) -> bool:
        """No usable estimate at this sample (neither ok nor a repaired glitch).

        Examples
        --------
        A repaired glitch is not ok, but not lost either:

        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> S = ("theta1A", "theta1B", "theta1C", "theta3A", "theta3B")
        >>> R = d.central_rotation(np.radians([30.0, 33.0, 36.0]))
        >>> joints = spmkin.inverse_kinematics(d, R).joints
        >>> z = {s: joints[:, spmkin.ALL_SENSORS.index(s)].copy() for s in S}
        >>> z["theta3B"][1] += 0.05  # a 2.9 deg glitch of theta3B at the second sample
        >>> res = Tracker(d, S, np.radians(0.04)).run(z)
        >>> [(step.ok, step.lost) for step in res][1]
        (False, False)
        """
        return self.status not in (Status.OK, Status.GLITCH)


@dataclass(slots=True)
class TrackResult:
    """A tracked motion (n samples): arrays, and :class:`TrackStep` by index or iteration.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> S = ("theta1A", "theta1B", "theta1C", "theta3A", "theta3B")
    >>> joints = spmkin.inverse_kinematics(d, d.central_rotation(np.radians([30, 33, 36]))).joints
    >>> z = {s: joints[:, spmkin.ALL_SENSORS.index(s)].copy() for s in S}
    >>> z["theta3B"][1] += 0.05  # a 2.9 deg glitch of theta3B at the second sample
    >>> res = Tracker(d, S, np.radians(0.04)).run(z)
    >>> len(res), res.R.shape, res.status.tolist(), res.dropped.tolist()
    (3, (3, 3, 3), [0, 11, 0], [None, 'theta3B', None])
    >>> [step.status.label for step in res]
    ['ok', 'glitch', 'ok']
    """

    R: np.ndarray
    covariance: np.ndarray
    chi2: np.ndarray
    status: np.ndarray
    dropped: np.ndarray  # (n,) object: the dropped sensor name or None
    sensors: tuple[str, ...]
    estimate: Estimate  # the per-sample diagnostics (mode, separation, ...)
    full_chi2: np.ndarray  # chi-square of the fit with every sensor
    inherited: np.ndarray  # (n,) bool: flagged because an earlier sample was ambiguous
    _reason: Any = field(default=None, init=False, repr=False, compare=False)

    @property
    def ok(self) -> np.ndarray:
        """(n,) bool: ``status == OK``.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> S = ("theta1A", "theta1B", "theta1C", "theta3A", "theta3B")
        >>> R = d.central_rotation(np.radians([30.0, 33.0, 36.0]))
        >>> joints = spmkin.inverse_kinematics(d, R).joints
        >>> z = {s: joints[:, spmkin.ALL_SENSORS.index(s)].copy() for s in S}
        >>> z["theta3B"][1] += 0.05  # a 2.9 deg glitch of theta3B at the second sample
        >>> res = Tracker(d, S, np.radians(0.04)).run(z)
        >>> res.ok.tolist()
        [True, False, True]
        """
        return self.status == Status.OK

    @property
    def lost(self) -> np.ndarray:
        """(n,) bool: no usable estimate (neither ok nor a repaired glitch).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> S = ("theta1A", "theta1B", "theta1C", "theta3A")
        >>> R = d.central_rotation(np.radians([30.0, 33.0, 36.0]))
        >>> joints = spmkin.inverse_kinematics(d, R).joints
        >>> z = {s: joints[:, spmkin.ALL_SENSORS.index(s)].copy() for s in S}
        >>> z["theta3A"][1] += 0.05  # with four sensors a bad reading cannot be blamed on one
        >>> res = Tracker(d, S, np.radians(0.04)).run(z)
        >>> res.lost.tolist(), res.status.tolist()
        ([False, True, False], [0, 9, 0])
        """
        return (self.status != Status.OK) & (self.status != Status.GLITCH)

    @property
    def sigma(self) -> np.ndarray:
        """(n,) rad: sqrt of the covariance's largest eigenvalue (the conventions' sigma).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> S = ("theta1A", "theta1B", "theta1C", "theta3A", "theta3B")
        >>> R = d.central_rotation(np.radians([30.0, 33.0, 36.0]))
        >>> joints = spmkin.inverse_kinematics(d, R).joints
        >>> z = {s: joints[:, spmkin.ALL_SENSORS.index(s)].copy() for s in S}
        >>> z["theta3B"][1] += 0.05  # a 2.9 deg glitch of theta3B at the second sample
        >>> res = Tracker(d, S, np.radians(0.04)).run(z)
        >>> np.round(np.degrees(res.sigma), 4).tolist()  # one sensor less at the glitch
        [0.0283, 0.0406, 0.0324]
        """
        cov = np.nan_to_num(self.covariance, nan=0.0)
        out = np.sqrt(np.maximum(np.linalg.eigvalsh(cov)[..., -1], 0.0))
        return np.where(np.isfinite(self.covariance).all(axis=(-2, -1)), out, np.nan)

    @property
    def reason(self) -> np.ndarray:
        """(n,) str: why a sample is not ok ("" where it is).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> S = ("theta1A", "theta1B", "theta1C", "theta3A")
        >>> R = d.central_rotation(np.radians([30.0, 33.0, 36.0]))
        >>> joints = spmkin.inverse_kinematics(d, R).joints
        >>> z = {s: joints[:, spmkin.ALL_SENSORS.index(s)].copy() for s in S}
        >>> z["theta3A"][1] += 0.05  # with four sensors a bad reading cannot be blamed on one
        >>> res = Tracker(d, S, np.radians(0.04)).run(z)
        >>> res.reason[0], res.reason[1].split("; ")[1]
        ('', 'a fifth sensor is needed to tell which one is wrong')
        """
        if self._reason is None:  # once per result: reason[k] in a loop stays linear
            self._reason = reasons_where(self.status != Status.OK, self._describe)
        return self._reason

    def _describe(self, idx) -> str:
        i = idx[0] if isinstance(idx, tuple) else idx
        code = Status(int(self.status[i]))
        if code == Status.GLITCH:
            return (f"glitch: {self.dropped[i]} disagrees with the others (dropped; chi2 with "
                    f"every sensor {self.full_chi2[i]:.4g} > {self.estimate.threshold:.4g})")
        if self.inherited[i]:
            return ("near-singular: the assembly mode is unknown since an earlier sample "
                    "where two modes merged (three sensors cannot tell which one the motion "
                    "left on); re-initialise the tracker")
        text = self.estimate._describe((i,))
        if code == Status.INCONSISTENT and len(self.sensors) < 5:
            text += "; a fifth sensor is needed to tell which one is wrong"
        return text

    def __len__(self) -> int:
        return self.status.shape[0]

    def __getitem__(self, i: int) -> TrackStep:
        code = Status(int(self.status[i]))
        return TrackStep(self.R[i], self.covariance[i], float(self.chi2[i]), code,
                         self.dropped[i], "" if code == Status.OK else self._describe(i))

    def __iter__(self):
        return (self[i] for i in range(len(self)))


def best_without_one(design: Design, readings: Mapping[str, float], sigma, initial):
    """The estimate without each sensor in turn (``initial`` as an extra candidate): the one
    that fits best and is ok, as (Estimate, dropped sensor), or (None, None) when none is or
    fewer than five sensors are read (with one redundant reading every drop-one subset fits
    exactly, so no sensor can be blamed).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> S = ("theta1A", "theta1B", "theta1C", "theta3A", "theta3B")
    >>> joints = spmkin.inverse_kinematics(d, d.central_rotation(np.radians(30.0))).joints
    >>> z = {s: float(joints[spmkin.ALL_SENSORS.index(s)]) for s in S}
    >>> z["theta3B"] += 0.05
    >>> est, dropped = best_without_one(d, z, np.radians(0.04), None)
    >>> bool(est.ok), dropped
    (True, 'theta3B')
    >>> best_without_one(d, {s: z[s] for s in S[:4]}, np.radians(0.04), None)
    (None, None)
    """
    if len(readings) < 5:
        return None, None
    best, dropped = None, None
    for s in readings:
        rest = {k: v for k, v in readings.items() if k != s}
        trial = estimate(design, rest, sigma, initial=initial)
        if trial.ok and (best is None or trial.chi2 < best.chi2):
            best, dropped = trial, s
    return best, dropped


def _initial(initial) -> np.ndarray | None:
    """The tracker's starting rotation (3, 3), or None; an InputError for any other shape."""
    if initial is None:
        return None
    R = as_rotation(initial, name="initial")
    if R.shape != (3, 3):
        raise InputError(f"Expected initial of shape (3, 3), got {R.shape}")
    return R.copy()


class Tracker:
    """Follows the platform orientation sample by sample.

    Parameters
    ----------
    design : Design
    sensors : sequence of sensor names (three or more)
    sigma : float or mapping name -> float, sensor noise (rad)
    initial : (3, 3) rotation, optional: where the motion starts (needed when only the
        actuated sensors are read, to choose the assembly mode)
    alpha : false-alarm probability of the chi-square test (``p_value`` of
        :func:`~spmkin.fusion.estimate`)
    ambiguity, separation, max_iterations : as in :func:`~spmkin.fusion.estimate`

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> R = d.central_rotation(np.linspace(0.4, 0.5, 5))
    >>> joints = spmkin.inverse_kinematics(d, R).joints
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> tr = Tracker(d, sensors, 1e-3)
    >>> res = tr.run({s: joints[:, spmkin.ALL_SENSORS.index(s)] for s in sensors})
    >>> bool(res.ok.all())
    True
    """

    def __init__(self, design: Design, sensors: Sequence[str], sigma, initial=None,
                 alpha: float = P_VALUE, *, ambiguity: float = AMBIGUITY,
                 separation: float = SEPARATION, max_iterations: int = MAX_ITERATIONS):
        self.design = design
        self.sensors = sensor_names(sensors)
        if len(self.sensors) < 3:
            raise InputError(f"Expected at least three sensors for a tracker, got "
                             f"{list(self.sensors)}")
        self.sigma = sigma
        if isinstance(max_iterations, bool) or not isinstance(max_iterations, int | np.integer) \
                or max_iterations < 1:  # as estimate() says
            raise InputError(f"Expected max_iterations as a whole number >= 1, got "
                             f"{max_iterations!r}")
        options = dict(p_value=alpha, ambiguity=ambiguity, separation=separation,
                       max_iterations=int(max_iterations))
        self.plan = plan_for(design, self.sensors, sigma, **options)
        self.threshold = self.plan.threshold
        self.previous = _initial(initial)
        self._trusted = np.ones(1, np.bool_)  # the previous estimate identifies the mode
        m = len(self.sensors)
        self.drop = m >= 5
        self._subs: _SubPlans = self._drop_plans(options) if self.drop else self._no_subs()

    def reset(self, initial=None) -> None:
        """Start again from ``initial`` (3, 3) (or from nothing).

        Examples
        --------
        With the three actuated sensors only, the tracker needs an initial to pick the mode:

        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R0 = d.central_rotation(np.radians(30.0))
        >>> joints = spmkin.inverse_kinematics(d, R0).joints
        >>> z = {s: float(joints[k]) for k, s in enumerate(spmkin.ACTUATED)}
        >>> tr = Tracker(d, spmkin.ACTUATED, np.radians(0.04))
        >>> tr.update(z).status.label
        'no-start'
        >>> tr.reset(R0)
        >>> tr.update(z).status.label
        'ok'
        """
        self.previous = _initial(initial)
        self._trusted[0] = True

    def _drop_plans(self, options):
        m = len(self.sensors)
        plans = []
        for j in range(m):
            rest = tuple(s for k, s in enumerate(self.sensors) if k != j)
            plans.append(make_plan(self.design, rest, np.delete(self.plan.sig, j), **options))
        n_pass = max(1, max(len(p.leads) for p in plans))

        def padded(key):
            out = np.zeros((m, n_pass), np.int64)
            for j, p in enumerate(plans):
                a = getattr(p, key)
                out[j, :len(a)] = a
            return out

        take = np.array([[k for k in range(m) if k != j] for j in range(m)], np.int64)
        return (take, np.stack([p.idx for p in plans]), np.stack([p.sig for p in plans]),
                np.array([p.has_act for p in plans]), np.stack([p.act for p in plans]),
                padded("leads"), padded("joints"), padded("cols"),
                np.array([len(p.leads) for p in plans], np.int64),
                np.stack([p.par for p in plans]))

    def _no_subs(self):
        m = len(self.sensors)
        z1 = np.zeros((1, max(m - 1, 1)), np.int64)
        return (z1, z1.copy(), np.ones((1, max(m - 1, 1))), np.zeros(1, bool),
                np.zeros((1, 3), np.int64), np.zeros((1, 1), np.int64),
                np.zeros((1, 1), np.int64), np.zeros((1, 1), np.int64),
                np.zeros(1, np.int64), np.stack([self.plan.par]))

    def _matrix(self, readings: Mapping[str, object], batch: bool) -> np.ndarray:
        if not isinstance(readings, Mapping):
            raise InputError(f"Expected readings as a mapping sensor name -> values, got "
                             f"{type(readings).__name__}")
        unknown = [k for k in readings if k not in self.sensors]
        if unknown:
            sensor_names(unknown)  # an unknown name or a non-string raises its own error
            raise UnknownSensorError(f"Expected readings of {list(self.sensors)} only, got "
                                     f"{unknown} too")
        missing = [s for s in self.sensors if s not in readings]
        if missing:
            raise InputError(f"Expected a reading for every sensor of the tracker, got none "
                             f"for {missing}")
        cols = []
        n = None
        for s in self.sensors:
            v = np.asarray(as_values(s, readings[s]), float)
            if batch:
                if v.ndim != 1:
                    raise InputError(f"Expected {s} of shape (n,), got {v.shape}")
                if n is None:
                    n = v.shape[0]
                elif v.shape[0] != n:
                    raise InputError(f"Expected every reading of shape ({n},), got {s} of "
                                     f"shape {v.shape}")
            elif v.ndim != 0:
                raise InputError(f"Expected one number for {s} in update(), got shape "
                                 f"{v.shape} (use run() for a batch)")
            v = v.reshape(-1)
            bad = ~np.isfinite(v)
            if bad.any():
                i = int(np.argmax(bad))
                raise InputError(f"{s} must be finite: value {float(v[i])!r} at index "
                                 f"{(i,) if batch else ()}")
            cols.append(joints_from_readings(self.design, s, v) if self.plan.mapped else v)
        return np.ascontiguousarray(np.column_stack(cols))

    def run(self, readings: Mapping[str, np.ndarray]) -> TrackResult:
        """Track a batch of samples in time order (one compiled call): readings name ->
        (n,) arrays; the tracker's ``previous`` is the last usable estimate afterwards.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> S = ("theta1A", "theta1B", "theta1C", "theta3A", "theta3B")
        >>> R = d.central_rotation(np.radians([30.0, 33.0, 36.0]))
        >>> joints = spmkin.inverse_kinematics(d, R).joints
        >>> z = {s: joints[:, spmkin.ALL_SENSORS.index(s)].copy() for s in S}
        >>> z["theta3B"][1] += 0.05  # a 2.9 deg glitch of theta3B at the second sample
        >>> res = Tracker(d, S, np.radians(0.04)).run(z)
        >>> res.status.tolist(), res.dropped[1]
        ([0, 11, 0], 'theta3B')
        >>> tr = Tracker(d, S, np.radians(0.04))
        >>> _ = tr.run(z)
        >>> bool(np.allclose(tr.previous, res.R[-1]))  # where the next call starts
        True
        """
        return self._track(self._matrix(readings, batch=True))

    def update(self, readings: Mapping[str, float]) -> TrackStep:
        """Estimate one sample from its readings (rad).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("orbita3d")
        >>> R = d.central_rotation(np.radians([0.0, 60.0, 120.0, 180.0]))
        >>> joints = spmkin.inverse_kinematics(d, R).joints
        >>> S = ("theta1A", "theta1B", "theta1C", "theta2A")
        >>> cols = [spmkin.ALL_SENSORS.index(s) for s in S]
        >>> tr = Tracker(d, S, 1e-3)
        >>> steps = [tr.update(dict(zip(S, j[cols].tolist()))) for j in joints]
        >>> [step.status.label for step in steps]
        ['ok', 'ok', 'ok', 'ok']
        >>> bool(spmkin.geodesic_angle(steps[-1].R, R[-1]) < 1e-9)
        True
        """
        try:  # the real-time case: exactly our sensors, plain finite floats
            if len(readings) == len(self.sensors) and not self.plan.mapped:
                values = [readings[s] for s in self.sensors]
                if all(type(v) is float and math.isfinite(v) for v in values):
                    return self._track(np.array([values]))[0]
        except (KeyError, TypeError):
            pass
        return self._track(self._matrix(readings, batch=False))[0]

    def _track(self, z: np.ndarray) -> TrackResult:
        p = self.plan
        n = z.shape[0]
        R = np.empty((n, 3, 3))
        cov = np.empty((n, 3, 3))
        aux = np.empty((n, G.N_AUX))
        status = np.empty(n, np.int8)
        dropped = np.empty(n, np.int64)
        full = np.empty(n)
        inherited = np.empty(n, np.bool_)
        has = self.previous is not None
        init = self.previous if has else np.eye(3)
        G.track_serial(self.design.kernel_params.packed, p.idx, z, p.sig, p.has_act, p.act,
                       p.leads, p.joints, p.cols, p.par, *self._subs, self.drop, init, has, R,
                       cov, aux, status, dropped, full, inherited, self._trusted)
        if self.design.limits is not None and self.design.limits.any:
            mark_out_of_limits(self.design, R, status)
        use = (status == Status.OK) | (status == Status.GLITCH) | \
            (status == Status.NEAR_SINGULAR)
        use &= np.isfinite(R[:, 0, 0])
        if use.any():
            self.previous = R[np.flatnonzero(use)[-1]].copy()
        names = np.array([None if d < 0 else self.sensors[d] for d in dropped], dtype=object)
        est = estimate_from_kernel(p, R, cov, aux, status, (n,))
        return TrackResult(R, cov, aux[:, G.A_CHI2].copy(), status, names, self.sensors, est,
                           full, inherited)


__all__ = ["TrackResult", "TrackStep", "Tracker", "best_without_one"]
