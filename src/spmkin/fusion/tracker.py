"""Tracking an orientation along a motion from joint sensors.

Each sample is decided in one compiled call (:mod:`spmkin._kernels.track`), by the first of
these paths that applies; the verdicts are those of :func:`~spmkin.fusion.estimate`.

**Local path** (four sensors or more, the previous sample ok). Gauss-Newton on SO(3) from the
previous estimate. Its fit is kept, ok, without any global search only when the estimator's
own early-exit rule holds there: a chi-square below its 1 - 1e-2 quantile (a jump of the
chi-square leaves the path), a well-conditioned closed form of a passive sensor and a small
noise gain of the actuated sensors against that condition (no second minimum can fit the
readings within noise: no parallel singularity near), a 1-sigma error small enough that the
chi-square is quadratic over +-3 sigma, and a step from the previous estimate of at most
``max_step``. Otherwise:

**Global path.** The global maximum-likelihood search of :func:`~spmkin.fusion.estimate`
with the previous estimate as one more candidate: chi-square test, convergence, ambiguity.
With five or more sensors an inconsistent sample is re-estimated without each sensor in turn;
the best consistent fit is kept with status ``GLITCH`` and the dropped sensor named. With four
(one redundant reading) every drop-one subset fits exactly, so no sensor can be blamed and the
sample stays ``INCONSISTENT``. With redundant sensors a step beyond ``max_step`` is simply
re-acquired by this search (its verdict needs no previous estimate).

**Three sensors (theta1A-C): the reach.** Every assembly mode fits exactly, so only the
motion picks the mode: the estimate is the mode nearest the previous one (the estimator's rule:
ok only if every other mode is 20 sigmas away and twice as far from the previous estimate).
The tracker follows a step of at most ``max_step`` (default :data:`MAX_STEP` = 0.1 rad, 5.7
deg per sample): a pick further than ``max_step`` from the previous estimate is beyond its
reach, and so is a change of the readings that predicts a larger step (the first
Gauss-Newton step from the previous estimate): the sample is ``LOST`` (no orientation), and
so is every later one until ``reset`` or ``home``. A second mode in the working mode within
``max_step`` of the previous estimate makes the sample ``NEAR_SINGULAR``: a step that size
could have gone to either. Once the modes could not be told apart (a ``NEAR_SINGULAR``
sample), later samples stay flagged (``inherited``) until ``reset`` or ``home``. A started
tracker is never re-acquired by the start-up rule: near a fold, noise can take the true pair
of modes off the real line and leave one real candidate elsewhere (in a campaign that
re-acquired so, 29 of 7,700 ok samples were 48-94 deg off).

Measured (three sensors, noise 0.04 deg, one step in a random direction from 400 random
poses of the workspace): steps of 0.25 and 0.5 max_step are followed (ok and right) in 95.5 %
(haptic; the rest flagged) and 100 % (orbita3d); at max_step itself 26 % and 34 % (the
predicted step often exceeds it: LOST); from 1.5 to 10 max_step none is ok on orbita3d (all
LOST) and 2 of 760 trials at 1.5-2 max_step were ok on another mode on haptic (0 at 5 and 10
max_step), the rest LOST or flagged. With four or more sensors a step beyond ``max_step``
only sends the sample to the global search.

**Start-up rule** (three actuated sensors, no ``initial``, never started). The candidates are the
assembly modes of the actuated readings in the design's working mode (whose inverse kinematics
in the working mode gives the readings back, within 1e-6 rad) and inside the joint limits.
One candidate starts the tracker (the estimator's verdict with it as ``initial``, flagged
``started``); several give ``AMBIGUOUS``, with the candidates named in the reason and no
orientation, sample after sample until a single one is left; none gives
``UNREACHABLE``. ``reset(R)`` or ``home(readings, R)`` start from a known pose.
With a fourth sensor the closed form starts the tracker (the estimator's global search).
Measured over 2,000 random poses of the workspace (``bench.sample_workspace``, seed 3, noise
0.04 deg): orbita3d starts from 53.7 % of them and is AMBIGUOUS at 46.4 % (two modes in the
working mode); haptic starts from 42.2 %, AMBIGUOUS 57.1 %, UNREACHABLE 0.8 % (the noisy
readings have no mode in the working mode); every start was the true pose (worst error 4.1
sigma).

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
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._kernels import global_search as G
from .._kernels import track as T
from .._special import chi2_quantile
from ..boundary import finite_message
from ..design import Design
from ..errors import InputError, UnknownSensorError
from ..forward import forward_kinematics
from ..inverse import inverse_kinematics, outside_limits
from ..results import Verdict, largest_sigma
from ..rotations import as_rotation, euler_from_rotation, wrap_angle
from ..sensors import joints_from_readings, sensor_names
from ..status import REASONS, Status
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

#: Default largest rotation between two samples that a tracker follows (rad): 0.1 rad
#: (5.7 deg) per sample, 100 rad/s at 1 kHz (see the module docstring for what it means and
#: what was measured).
MAX_STEP = 0.1


class _Context:
    """What a lost or ambiguous sample's reason needs: the design and the joint angles."""

    def __init__(self, design: Design, z: np.ndarray, act: np.ndarray):
        self.design = design
        self.z = z
        self.act = act

    def candidates(self, i: int) -> list[tuple[int, np.ndarray]]:
        """The start-up candidates of sample i: (FK mode index, Euler ZYZ deg)."""
        d = self.design
        theta1 = self.z[i, self.act]
        fk = forward_kinematics(d, theta1)
        out = []
        for k in range(int(fk.n_modes)):
            R = fk.R[k]
            ik = inverse_kinematics(d, R)
            if not bool(ik.ok):
                continue
            if np.max(np.abs(wrap_angle(ik.theta1 - theta1))) > 1e-6:
                continue
            if int(outside_limits(d, ik.joints)) >= 0:
                continue
            out.append((k, np.degrees(euler_from_rotation(R))))
        return out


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
class TrackResult(Verdict):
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
    flags: np.ndarray | None = None  # (n,) int: the paths taken (FL_* of _kernels.track)
    step: np.ndarray | None = None  # (n,) rad: rotation from the previous estimate (NaN: none)
    candidates: np.ndarray | None = None  # (n,) int: start-up candidates (-1: not counted)
    max_step: float = math.nan
    _context: Any = field(default=None, repr=False, compare=False)
    _reason: Any = field(default=None, init=False, repr=False, compare=False)

    @property
    def local(self) -> np.ndarray:
        """(n,) bool: decided by the local fit from the previous estimate (no global search).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> S = ("theta1A", "theta1B", "theta1C", "theta3A")
        >>> R = d.central_rotation(np.radians([30.0, 30.5, 31.0]))
        >>> joints = spmkin.inverse_kinematics(d, R).joints
        >>> res = Tracker(d, S, np.radians(0.04)).run(
        ...     {s: joints[:, spmkin.ALL_SENSORS.index(s)] for s in S})
        >>> res.local.tolist()  # the first sample has no previous estimate
        [False, True, True]
        """
        return self._flag(T.FL_LOCAL)

    @property
    def started(self) -> np.ndarray:
        """(n,) bool: the start-up rule picked the pose (the one assembly mode in the working
        mode within the joint limits) to start the tracker.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([[151.7, 151.7], [42.6, 42.6],
        ...                                             [-163.4, -162.4]]))
        >>> joints = spmkin.inverse_kinematics(d, R).joints
        >>> res = Tracker(d, spmkin.ACTUATED, np.radians(0.04)).run(
        ...     {s: joints[:, k] for k, s in enumerate(spmkin.ACTUATED)})
        >>> res.started.tolist(), res.status.tolist()
        ([True, False], [0, 0])
        """
        return self._flag(T.FL_STARTED | T.FL_REACQUIRED)

    def _flag(self, bit: int) -> np.ndarray:
        if self.flags is None:
            return np.zeros(len(self), bool)
        return (self.flags & bit) != 0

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
        return largest_sigma(self.covariance)

    def _describe(self, idx) -> str:
        i = idx[0] if isinstance(idx, tuple) else idx
        code = Status(int(self.status[i]))
        if code == Status.GLITCH:
            return (f"glitch: {self.dropped[i]} disagrees with the others (dropped; chi2 with "
                    f"every sensor {self.full_chi2[i]:.4g} > {self.estimate.threshold:.4g})")
        if code in (Status.AMBIGUOUS, Status.LOST):
            return self._lost_reason(i, code)
        flags = int(self.flags[i]) if self.flags is not None else 0
        if code == Status.NEAR_SINGULAR and flags & T.FL_REACH:
            return (f"near-singular: another assembly mode in the working mode lies within "
                    f"max_step ({math.degrees(self.max_step):.3g} deg) of the previous "
                    f"estimate: three sensors cannot tell which one the motion went to")
        if self.inherited[i]:
            return ("near-singular: the assembly mode is unknown since an earlier sample "
                    "where two modes merged (three sensors cannot tell which one the motion "
                    "left on); re-initialise the tracker")
        text = self.estimate._describe((i,))
        if code == Status.INCONSISTENT and len(self.sensors) < 5:
            text += "; a fifth sensor is needed to tell which one is wrong"
        return text

    def _lost_reason(self, i: int, code: Status) -> str:
        ctx = self._context
        cands = ctx.candidates(i) if ctx is not None else []
        names = "; ".join(f"mode {k} (Euler ZXZ {e[0]:.1f}, {e[1]:.1f}, {e[2]:.1f} deg)"
                          for k, e in cands)
        head = REASONS[code].split(" (reset")[0]
        if code == Status.LOST and self.flags is not None and self.step is not None and \
                self.flags[i] & T.FL_BEYOND:
            head = (f"lost: the nearest assembly mode is {math.degrees(self.step[i]):.3g} deg "
                    f"from the previous estimate, beyond max_step "
                    f"({math.degrees(self.max_step):.3g} deg), and several fit")
        if len(cands) == 1:
            return (f"{head}: one real assembly mode in the working mode ({names}), but the "
                    f"readings nearly fit a pose near the last estimate too (near a fold, "
                    f"noise can take the true pair of modes off the real line); reset(R) or "
                    f"home(readings, R) with a known pose")
        return (f"{head}; {len(cands)} candidates in the working mode within the joint "
                f"limits: {names}; reset(R) or home(readings, R) with a known pose")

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


def _pack_plan(plan) -> tuple[np.ndarray, np.ndarray]:
    """A plan as the kernel's two arrays (layout in :mod:`spmkin._kernels.track`)."""
    head = [len(plan.idx), int(plan.has_act), len(plan.leads)]
    ints = np.concatenate([head, plan.idx, plan.act, plan.leads, plan.joints, plan.cols])
    return ints.astype(np.int64), np.concatenate([plan.sig, plan.par]).astype(float)


def _stacked(rows: list[np.ndarray], dtype) -> np.ndarray:
    width = max(len(r) for r in rows)
    out = np.zeros((len(rows), width), dtype)
    for k, r in enumerate(rows):
        out[k, :len(r)] = r
    return out


def _config(design: Design, max_step: float) -> np.ndarray:
    """max_step and the design's joint limits, packed for the kernel's start-up rule."""
    cfg = np.zeros(T.N_CONFIG)
    cfg[T.CF_MAX_STEP] = max_step
    lim = design.limits
    if lim is not None and lim.any:
        cfg[T.CF_HAS_LIMITS] = 1.0
        for j, r in enumerate(lim.ranges):
            if r is not None:
                lo, hi = r
                b = T.CF_LIMITS + 4 * j
                cfg[b:b + 4] = (1.0, math.atan2(math.sin(lo), math.cos(lo)),
                                math.atan2(math.sin(hi), math.cos(hi)),
                                1.0 if hi - lo >= 2 * math.pi else 0.0)
        if lim.actuator_separation is not None:
            kp = design.kernel_params
            s = [math.atan2(float(np.cross(kp.m[0], kp.m[k]) @ kp.u[k]),
                            float(kp.m[0] @ kp.m[k])) for k in range(3)]
            cfg[T.CF_SEPARATION:T.CF_SEPARATION + 6] = (1.0, *lim.actuator_separation, *s)
    return cfg


_STATUSES = {int(s): s for s in Status}


class Tracker:
    """Follows the platform orientation sample by sample.

    Parameters
    ----------
    design : Design
    sensors : sequence of sensor names (three or more)
    sigma : float or mapping name -> float, sensor noise (rad)
    initial : (3, 3) rotation, optional: where the motion starts. With the three actuated
        sensors only and no ``initial``, the start-up rule picks the pose (see the module
        docstring): the one assembly mode in the working mode within the joint limits, or
        AMBIGUOUS while there are several.
    alpha : false-alarm probability of the chi-square test (``p_value`` of
        :func:`~spmkin.fusion.estimate`)
    ambiguity, separation, max_iterations : as in :func:`~spmkin.fusion.estimate`
    max_step : float, rad
        The largest rotation between two samples the tracker follows (default
        :data:`MAX_STEP`). A larger step sends the sample to the global search; with three
        sensors it is LOST.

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
                 separation: float = SEPARATION, max_iterations: int = MAX_ITERATIONS,
                 max_step: float = MAX_STEP):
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
        if isinstance(max_step, bool) or not isinstance(max_step, numbers.Real) or \
                not 0.0 < float(max_step) <= math.pi:
            raise InputError(f"Expected max_step in (0, pi] rad, got {max_step!r}")
        self.max_step: float = float(max_step)
        options = dict(p_value=alpha, ambiguity=ambiguity, separation=separation,
                       max_iterations=int(max_iterations))
        self.plan: Any = plan_for(design, self.sensors, sigma, **options)
        self.threshold = self.plan.threshold
        self._pi: np.ndarray
        self._pf: np.ndarray
        self._pi, self._pf = _pack_plan(self.plan)
        m = len(self.sensors)
        self.drop = m >= 5
        if self.drop:
            subs = [_pack_plan(make_plan(design, tuple(s for k, s in enumerate(self.sensors)
                                                       if k != j),
                                         np.delete(self.plan.sig, j), **options))
                    for j in range(m)]
            self._sub_pi: np.ndarray = _stacked([a for a, _ in subs], np.int64)
            self._sub_pf: np.ndarray = _stacked([b for _, b in subs], float)
        else:
            self._sub_pi = np.zeros((0, 1), np.int64)
            self._sub_pf = np.zeros((0, 1))
        self._cfg: np.ndarray = _config(design, self.max_step)
        self._limited: bool = design.limits is not None and design.limits.any
        self._P: np.ndarray = design.kernel_params.packed
        self._fast: bool = not self.plan.mapped
        self._state: np.ndarray = np.zeros(T.N_STATE)
        # update()'s outputs, filled by each call (what it returns is copied out)
        self._out1: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] = (
            np.empty((1, 3, 3)), np.empty((1, 3, 3)), np.empty((1, G.N_AUX)),
            np.empty((1, T.N_INFO)))
        self.reset(initial)

    @property
    def previous(self) -> np.ndarray | None:
        """The last usable estimate (3, 3), where the next sample starts (None before the
        first one, after ``reset()`` and while the tracker is lost).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> Tracker(d, spmkin.ACTUATED, 1e-3).previous is None
        True
        """
        if self._state[T.S_HAVE] == 0.0:
            return None
        return self._state[:9].reshape(3, 3).copy()

    def reset(self, initial=None) -> None:
        """Start again from ``initial`` (3, 3) (or from nothing: the start-up rule).

        Examples
        --------
        With the three actuated sensors only, two assembly modes of this pose are in the
        working mode: the start-up rule cannot choose, a known pose can:

        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R0 = d.central_rotation(np.radians(30.0))
        >>> joints = spmkin.inverse_kinematics(d, R0).joints
        >>> z = {s: float(joints[k]) for k, s in enumerate(spmkin.ACTUATED)}
        >>> tr = Tracker(d, spmkin.ACTUATED, np.radians(0.04))
        >>> tr.update(z).status.label
        'ambiguous'
        >>> tr.reset(R0)
        >>> tr.update(z).status.label
        'ok'
        """
        R = _initial(initial)
        self._state[:] = 0.0
        self._state[T.S_TRUSTED] = 1.0
        if R is not None:
            self._state[:9] = R.reshape(-1)
            self._state[T.S_HAVE] = 1.0
            self._state[T.S_STARTED] = 1.0
            self._state[T.S_LOCAL] = 1.0

    def home(self, readings: Mapping[str, float], R) -> TrackStep:
        """Homing: the device is at the known pose ``R`` (a mechanical stop, a jig); check
        that the readings agree with it and start the tracker there.

        The readings are tested at ``R`` itself (chi-square of every sensor's residual, m
        degrees of freedom, false-alarm rate ``alpha``): when they disagree the tracker is
        not started (``previous`` stays None) and the step is INCONSISTENT; otherwise the
        step is the tracker's first sample from ``R``.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("orbita3d")
        >>> R0 = np.eye(3)
        >>> joints = spmkin.inverse_kinematics(d, R0).joints
        >>> z = {s: float(joints[k]) for k, s in enumerate(spmkin.ACTUATED)}
        >>> tr = Tracker(d, spmkin.ACTUATED, 1e-3)
        >>> tr.home(z, R0).status.label
        'ok'
        >>> tr.home({**z, "theta1A": z["theta1A"] + 0.1}, R0).status.label  # 100 sigmas off
        'inconsistent'
        >>> tr.previous is None
        True
        """
        R = _initial(R)
        assert R is not None
        z = self._matrix(readings, batch=False)[0]
        ik = inverse_kinematics(self.design, R)
        if not bool(ik.ok):
            raise InputError(f"Expected a home pose R the design reaches, got one it does "
                             f"not: {ik.reason}")
        r = np.array([wrap_angle(float(ik.joints[k]) - z[q]) for q, k in
                      enumerate(self.plan.idx)]) / self.plan.sig
        chi2 = float(r @ r)
        limit = chi2_quantile(1.0 - self.plan.p_value, len(self.sensors))
        if not chi2 <= limit:
            self.reset(None)
            nan = np.full((3, 3), np.nan)
            return TrackStep(nan, nan.copy(), chi2, Status.INCONSISTENT, None,
                             f"inconsistent readings: chi2 {chi2:.4g} at the home pose > "
                             f"{limit:.4g} (the device is not at R, or a sensor is off)")
        self.reset(R)
        return self._track(z[None, :])[0]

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
                raise InputError(finite_message(s, float(v[i]), (i,) if batch else ()))
            cols.append(joints_from_readings(self.design, s, v) if self.plan.mapped else v)
        return np.ascontiguousarray(np.column_stack(cols))

    def run(self, readings: Mapping[str, np.ndarray]) -> TrackResult:
        """Track a batch of samples in time order (one compiled call): readings name ->
        (n,) arrays; the tracker's ``previous`` is the last usable estimate afterwards. The
        results are those of :meth:`update` called on each sample in turn, bit for bit.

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

        The real-time case (exactly the tracker's sensors as plain finite floats, no reading
        model) goes straight to the compiled kernel; anything else is checked first.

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
        >>> [step.status.label for step in steps]  # 60 deg steps: each found globally
        ['ok', 'ok', 'ok', 'ok']
        >>> bool(spmkin.geodesic_angle(steps[-1].R, R[-1]) < 1e-9)
        True
        """
        if self._fast and len(readings) == len(self.sensors):
            try:  # the real-time case: exactly our sensors, plain finite floats
                values = [readings[s] for s in self.sensors]
            except (KeyError, TypeError):
                values = None
            if values is not None and all(type(v) is float and math.isfinite(v)
                                          for v in values):
                return self._one(np.array([values]))
        return self._track(self._matrix(readings, batch=False))[0]

    def _one(self, z: np.ndarray) -> TrackStep:
        R, cov, aux, info = self._out1
        T.track_run(self._P, self._pi, self._pf, self._sub_pi, self._sub_pf, self._cfg, z,
                    self._state, R, cov, aux, info)
        if info[0, T.O_STATUS] != 0.0 or self._limited:
            return self._result(z, R.copy(), cov.copy(), aux.copy(), info.copy())[0]
        return TrackStep(R[0].copy(), cov[0].copy(), float(aux[0, G.A_CHI2]), Status.OK,
                         None, "")

    def _track(self, z: np.ndarray) -> TrackResult:
        n = z.shape[0]
        R = np.empty((n, 3, 3))
        cov = np.empty((n, 3, 3))
        aux = np.empty((n, G.N_AUX))
        info = np.empty((n, T.N_INFO))
        T.track_run(self._P, self._pi, self._pf, self._sub_pi, self._sub_pf, self._cfg, z,
                    self._state, R, cov, aux, info)
        return self._result(z, R, cov, aux, info)

    def _result(self, z, R, cov, aux, info) -> TrackResult:
        n = z.shape[0]
        status = info[:, T.O_STATUS].astype(np.int8)
        if self._limited:
            mark_out_of_limits(self.design, R, status)
        dropped = info[:, T.O_DROPPED].astype(np.int64)
        names = np.full(n, None, dtype=object)
        some = dropped >= 0
        if some.any():
            names[some] = np.array(self.sensors, dtype=object)[dropped[some]]
        est = estimate_from_kernel(self.plan, R, cov, aux, status, (n,))
        return TrackResult(R, cov, aux[:, G.A_CHI2].copy(), status, names, self.sensors, est,
                           info[:, T.O_FULL].copy(), info[:, T.O_INHERITED] > 0,
                           info[:, T.O_FLAGS].astype(np.int64), info[:, T.O_STEP].copy(),
                           info[:, T.O_CANDIDATES].astype(np.int64), self.max_step,
                           _Context(self.design, z, self.plan.act))


__all__ = ["TrackResult", "TrackStep", "Tracker", "best_without_one"]
