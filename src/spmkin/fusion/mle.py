"""Maximum-likelihood orientation from any set of joint sensors, with a verdict.

The readings ``z_i = theta_i(R) + e_i`` with independent ``e_i ~ N(0, sigma_i^2)`` (after the
design's reading model, :func:`spmkin.sensors.joints_from_readings`); the estimate minimises

    chi2(R) = sum_i (wrap(theta_i(R) - z_i) / sigma_i)^2

over rotations by Gauss-Newton on SO(3) (``R <- exp(delta) R``, analytic derivatives of
:mod:`spmkin._kernels.sensitivity`, a trust region). Its covariance is the inverse information
at the estimate (the Cramer-Rao bound there).

The search is global, not local (:mod:`spmkin._kernels.global_search`): Gauss-Newton runs
from every candidate (each well-posed redundant closed form, each real assembly mode of the
3-sensor forward kinematics, each fold of its eliminant where a pair of modes has just turned
complex, ``initial``) unless the first fit provably has no competitor, and the lowest
chi-square wins. The verdict is a :class:`~spmkin.status.Status` per sample:

* ``OK``: converged, ``chi2 <= chi2_{m-3}.ppf(1 - p_value)`` (m sensors), no other minimum
  with a chi-square within ``ambiguity`` of it, and the chi-square quadratic over +-3 sigma
  where the covariance is large,
* ``INCONSISTENT``: the chi-square test rejects the fit (the value is in the reason),
* ``NEAR_SINGULAR``: another distinct minimum fits nearly as well, or the linearised
  covariance does not describe the chi-square (near a singularity): not quadratic over +-3
  sigma, or its profile along the least-determined direction rises less than 36 / 1.5 at 6
  sigma (a flat or curved valley in which the true pose may lie many stated sigmas away),
* with three sensors (0 degrees of freedom: every assembly mode fits exactly) the mode
  nearest ``initial`` is chosen and is ``OK`` only when Gauss-Newton from ``initial`` ends on
  it and every other mode is at least ``separation`` sigmas away and at least twice as far
  from ``initial``; without ``initial`` the result is ``NO_START`` (the modes are counted in
  the reason): even a unique real mode proves nothing, since near a fold the true pair of
  modes may have left the real line,
* ``NOT_CONVERGED``, ``UNREACHABLE``, ``UNOBSERVABLE``, ``NO_START`` otherwise.

The one-sample and batch paths run the same compiled kernel, so they agree bit for bit.

Examples
--------
An as-built device with a reading model (an encoder offset and a reversed encoder):

>>> import numpy as np, spmkin
>>> d = spmkin.Design.preset("as_built_haptic").with_sensor_model(
...     offsets={"theta1A": 0.2}, directions={"theta3A": -1})
>>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
>>> z = spmkin.inverse_kinematics(d, R).readings(sensors=("theta1A", "theta1B", "theta1C",
...                                                        "theta3A"))
>>> est = estimate(d, z, np.radians(0.04))
>>> bool(est.ok), bool(spmkin.geodesic_angle(est.R, R) < 1e-9)
(True, True)
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from .._kernels import global_search as G
from .._kernels.jit import canonical, dispatch
from .._kernels.local_fit import PROFILE_SIGMAS, QUAD_RATIO
from .._special import chi2_quantile
from ..boundary import as_sigma, finite_message
from ..design import Design
from ..errors import InputError
from ..inverse import inverse_kinematics, outside_limits
from ..redundant import MAX_RESIDUAL, MIN_CONDITION, PASSIVE_CODES
from ..results import Verdict, largest_sigma
from ..rotations import as_real_array, as_rotation
from ..sensors import (
    ACTUATED,
    PASSIVE,
    joints_from_readings,
    sensor_indices,
    sensor_names,
)
from ..status import REASONS, Status

MAX_ITERATIONS = 30
#: Default false-alarm probability of the chi-square test.
P_VALUE = 1e-4
#: Default chi-square margin within which a second minimum makes the estimate ambiguous.
AMBIGUITY = 9.0
#: Default separation (in sigmas of the estimate) of the other modes with three sensors. At 8
#: the estimates of poses within 1 deg of haptic's central singularity that passed were
#: overconfident (mean d^2 8.9 instead of 3: the pose is ok only because noise pushed the
#: estimate away from the fold, where its covariance is smaller than the truth's); at 20 none
#: of them passes and the regular workspace loses 1.2 % (haptic) to 0 % (orbita3d, agile_eye)
#: of its ok samples, whose mean d^2 is 2.9-3.0.
SEPARATION = 20.0
#: Default 1-sigma error (in units of the smallest sensor sigma) above which the chi-square is
#: checked to be quadratic over +-3 sigma.
QUAD_GAIN = 10.0
#: Early exit: the first fit ends the search when chi2 <= the quantile 1 - EARLY_P and
#: gain3 * sigma_max <= GATE * condition of the best closed form (>= GATE_CONDITION), gain3
#: being the RMS noise gain of the 3-sensor forward kinematics at the estimate.
EARLY_P = 1e-2
GATE = 0.005
GATE_CONDITION = 0.2

# compatibility names (the codes are those of spmkin.status)
MLE_OK = int(Status.OK)
_REASONS = {int(k): v for k, v in REASONS.items()}


@dataclass(slots=True)
class Estimate(Verdict):
    """Result of :func:`estimate`.

    Parameters
    ----------
    R, covariance, chi2, iterations, status, sensors, threshold
        The first fields (see Attributes), in this order, as filled by :func:`estimate` or
        the :class:`~spmkin.fusion.Tracker`.
    mode, n_modes, second_chi2, separation, searched, quadratic, p_value, n_minima : optional
        The diagnostics of the search (see Attributes); None (or the default) where not
        computed.

    Attributes
    ----------
    R : ndarray, shape (..., 3, 3)
        The best fit found (the one the verdict is about); NaN where none.
    covariance : ndarray, shape (..., 3, 3)
        Covariance of the rotation error in the base frame (rad^2): the inverse information
        at ``R``.
    chi2 : ndarray, shape (...)
        Weighted squared residual at ``R``: chi-square with ``len(sensors) - 3`` degrees of
        freedom when the noise model holds.
    iterations : ndarray of int, shape (...)
        Gauss-Newton iterations of the first fit.
    status : ndarray of int8, shape (...)
        :class:`~spmkin.status.Status` codes.
    sensors : tuple of str
        The sensors used, in order.
    threshold : float
        The chi-square threshold of the test (inf with three sensors).
    mode : ndarray of int, shape (...)
        Index of the 3-sensor assembly mode of ``R`` (sorted by theta2A), -1 when the modes
        were not enumerated (early exit) or none matches.
    n_modes : ndarray of int, shape (...)
        Number of real assembly modes, -1 when not enumerated.
    second_chi2 : ndarray, shape (...)
        Chi-square of the best competing minimum (inf when none).
    separation : ndarray, shape (...)
        Its distance from ``R`` in sigmas (Mahalanobis), inf when none.
    searched : ndarray of bool, shape (...)
        The full search ran (no early exit).
    quadratic : ndarray, shape (...)
        Worst ratio of the chi-square rise over +-3 sigma to the quadratic model's (NaN where
        the covariance was small enough not to check).
    p_value : float
        The false-alarm probability of the chi-square test.
    n_minima : ndarray of int, shape (...)
        Number of minima within ``ambiguity`` of the best (the plausible ones).
    repairs : ndarray of int, shape (...)
        With five or more sensors in a :class:`~spmkin.fusion.Tracker`: the bit mask (bit j:
        ``sensors[j]``) of the single-sensor repairs of an inconsistent sample that fit within
        ``ambiguity`` of the best repair (0 elsewhere). More than one bit: no sensor can be
        blamed, and the sample stays inconsistent with those candidates named.
    profile : ndarray, shape (...)
        Where ``quadratic`` was checked: the rise of the chi-square profile along the
        least-determined direction at 6 sigmas, over the quadratic model's 36 (NaN where not
        checked); below 1 / 1.5 the estimate is ``NEAR_SINGULAR``.
    ok, sigma, reason : ndarray, shape (...)
        Properties: ``status == OK``, the 1-sigma orientation uncertainty (rad) and a
        sentence per sample that is not ok.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> S = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> joints = spmkin.inverse_kinematics(d, d.central_rotation(np.radians([30.0, 40.0]))).joints
    >>> z = {s: joints[:, spmkin.ALL_SENSORS.index(s)] for s in S}
    >>> est = estimate(d, z, np.radians(0.04))
    >>> est.R.shape, est.status.tolist(), est.sensors == S
    ((2, 3, 3), [0, 0], True)
    >>> bool(np.all(est.chi2 < 1e-12)), round(est.threshold, 4)  # 1 dof at p = 1e-4
    (True, 15.1367)
    """

    R: np.ndarray
    covariance: np.ndarray
    chi2: np.ndarray
    iterations: np.ndarray
    status: np.ndarray
    sensors: tuple[str, ...]
    threshold: float = math.inf
    mode: np.ndarray | None = None
    n_modes: np.ndarray | None = None
    second_chi2: np.ndarray | None = None
    separation: np.ndarray | None = None
    searched: np.ndarray | None = None
    quadratic: np.ndarray | None = None
    p_value: float = P_VALUE
    n_minima: np.ndarray | None = None
    repairs: np.ndarray | None = None
    profile: np.ndarray | None = None
    _reason: Any = field(default=None, init=False, repr=False, compare=False)

    @property
    def sigma(self) -> np.ndarray:
        """(...) 1-sigma orientation uncertainty (rad): sqrt of the largest eigenvalue of
        ``covariance`` (the conventions' sigma, as for every solver); NaN where there is no
        covariance.

        Examples
        --------
        The worst axis's 1-sigma; :attr:`rms` is the Cramer-Rao bound's RMS error:

        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = d.central_rotation(np.radians(30.0))
        >>> S = ("theta1A", "theta1B", "theta1C", "theta3A")
        >>> joints, sig = spmkin.inverse_kinematics(d, R).joints, np.radians(0.04)
        >>> est = estimate(d, {s: joints[spmkin.ALL_SENSORS.index(s)] for s in S}, sig)
        >>> round(float(np.degrees(est.sigma)), 4)
        0.0368
        >>> lam = np.linalg.eigvalsh(est.covariance)
        >>> bool(np.isclose(est.sigma, np.sqrt(lam[-1])))
        True
        """
        return largest_sigma(self.covariance)

    @property
    def rms(self) -> np.ndarray:
        """(...) RMS orientation error (rad) the covariance predicts: sqrt(trace(covariance)).

        Examples
        --------
        At an exact fit it is the Cramer-Rao bound's RMS error:

        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = d.central_rotation(np.radians(30.0))
        >>> S = ("theta1A", "theta1B", "theta1C", "theta3A")
        >>> joints, sig = spmkin.inverse_kinematics(d, R).joints, np.radians(0.04)
        >>> est = estimate(d, {s: joints[spmkin.ALL_SENSORS.index(s)] for s in S}, sig)
        >>> round(float(np.degrees(est.rms)), 4)
        0.0463
        >>> round(float(np.degrees(spmkin.fusion.rms_bound(spmkin.crb(d, R, S, sig)))), 4)
        0.0463
        """
        return np.sqrt(np.trace(self.covariance, axis1=-2, axis2=-1))

    def _describe(self, idx) -> str:
        code = Status(int(self.status[idx]))
        m = len(self.sensors)
        chi2 = float(self.chi2[idx])
        if code == Status.INCONSISTENT:
            text = (f"inconsistent readings: chi2 {chi2:.4g} > {self.threshold:.4g} "
                    f"(chi-square test with {m - 3} dof at p = {self.p_value:g})")
            mask = int(self.repairs[idx]) if self.repairs is not None else 0
            names = [s for j, s in enumerate(self.sensors) if mask >> j & 1]
            if len(names) > 1:
                text += (f"; dropping any one of {', '.join(names)} fits about as well (chi2 "
                         "within the ambiguity margin of the best repair): the faulty sensor "
                         "cannot be told")
            return text
        mode = int(self.mode[idx]) if self.mode is not None else -1
        n_modes = int(self.n_modes[idx]) if self.n_modes is not None else -1
        second = float(self.second_chi2[idx]) if self.second_chi2 is not None else math.inf
        sep = float(self.separation[idx]) if self.separation is not None else math.inf
        quad = float(self.quadratic[idx]) if self.quadratic is not None else math.nan
        picked = f"mode {mode} of {n_modes}" if mode >= 0 else "the best fit"
        if code == Status.NO_START and m == 3 and n_modes >= 0:
            n_fit = int(self.n_minima[idx]) if self.n_minima is not None else -1
            if n_fit == 1:
                return (f"no starting point: 1 solution (of {n_modes} assembly modes) fits the "
                        f"three readings exactly and no initial was given; a unique one proves "
                        f"nothing, since near a singularity the true pair of modes may have "
                        f"vanished ({picked} returned)")
            return (f"no starting point: {n_fit} solutions (of {n_modes} assembly modes) fit "
                    f"the three readings exactly and no initial was given to pick one "
                    f"({picked} returned)")
        if code == Status.NO_START and n_modes > 1:
            n_fit = int(self.n_minima[idx]) if self.n_minima is not None else -1
            return (f"no starting point: {n_fit} solutions (of {n_modes} assembly modes) fit "
                    f"the three readings exactly and no initial was given to pick one "
                    f"({picked} returned)")
        if code == Status.NEAR_SINGULAR:
            if m == 3 and chi2 > G.EXACT_CHI2:
                return (f"near-singular: no assembly mode fits exactly near the initial "
                        f"(chi2 {chi2:.3g}): the readings are within noise of a fold where "
                        "two modes merge")
            if m == 3 and not math.isfinite(second):
                return ("near-singular: Gauss-Newton from the initial does not end on the "
                        f"picked {picked}: no exact fit near the initial (a pair of modes may "
                        "have vanished at a fold)")
            if math.isfinite(second):
                return (f"near-singular: ambiguous, {picked} (chi2 {chi2:.3g}) picked but "
                        f"another minimum with chi2 {second:.3g} lies {sep:.3g} sigma away"
                        + (" or about as close to the initial" if m == 3 else ""))
            searched = bool(np.asarray(self.searched)[idx]) if self.searched is not None \
                else False
            if m > 3 and searched and n_modes == 0 and all(s in self.sensors for s in ACTUATED):
                return ("near-singular: the actuated readings have no real assembly mode (within "
                        "noise of a parallel singularity, beyond a fold) and no well-conditioned "
                        "passive closed form settled it: another basin may fit the readings "
                        "as well")
            prof = float(self.profile[idx]) if self.profile is not None else math.nan
            if quad <= QUAD_RATIO and prof < 1.0 / QUAD_RATIO:
                return (f"near-singular: the chi-square along the least-determined direction "
                        f"rises only {prof * PROFILE_SIGMAS ** 2:.3g} at "
                        f"{PROFILE_SIGMAS:g} sigma (the covariance says "
                        f"{PROFILE_SIGMAS ** 2:g}): a flat or curved valley, the true pose "
                        "may lie many stated sigmas away")
            return (f"near-singular: the chi-square is not quadratic over +-3 sigma (worst "
                    f"ratio {quad:.3g}): the linearised covariance does not describe the error")
        if code == Status.UNOBSERVABLE and m == 3 and not all(s in self.sensors
                                                              for s in ACTUATED):
            return ("unobservable: with three sensors other than theta1A-C every solution "
                    "fits exactly and they cannot be enumerated, so no pick can be verified")
        return REASONS[code]


@dataclass(frozen=True)
class _Plan:
    """Everything the kernel needs for a design, sensor set, noise and verdict settings."""

    sensors: tuple[str, ...]
    idx: np.ndarray
    sig: np.ndarray
    has_act: bool
    act: np.ndarray
    leads: np.ndarray
    joints: np.ndarray
    cols: np.ndarray
    par: np.ndarray
    threshold: float
    p_value: float
    mapped: bool  # the design has a reading model to undo


def make_plan(design: Design, sensors: tuple[str, ...], sig: np.ndarray, *,
              p_value: float = P_VALUE, chi2_threshold: float | None = None,
              ambiguity: float = AMBIGUITY, separation: float = SEPARATION,
              max_iterations: int = MAX_ITERATIONS) -> _Plan:
    """The kernel's plan (sensor positions, closed forms, thresholds) for a sensor set.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> plan = make_plan(d, ("theta1A", "theta1B", "theta1C", "theta3A"), np.full(4, 1e-3))
    >>> plan.idx.tolist(), plan.cols.tolist(), round(plan.threshold, 4)
    ([0, 1, 2, 6], [3], 15.1367)
    >>> round(make_plan(d, ("theta1A", "theta1B", "theta1C", "theta3A"), np.full(4, 1e-3),
    ...                 p_value=0.01).threshold, 4)
    6.6349
    """
    idx = sensor_indices(sensors)
    dof = len(sensors) - 3
    if chi2_threshold is not None:
        if isinstance(chi2_threshold, bool) or not isinstance(chi2_threshold, numbers.Real):
            raise InputError(f"Expected chi2_threshold > 0, got {chi2_threshold!r}")
        threshold = float(chi2_threshold)
        if not threshold > 0:
            raise InputError(f"Expected chi2_threshold > 0, got {chi2_threshold!r}")
    else:
        if not (isinstance(p_value, numbers.Real) and 0.0 < p_value < 1.0):
            raise InputError(f"Expected p_value (a Tracker's alpha) in (0, 1), got "
                             f"{p_value!r}")
        threshold = chi2_quantile(1.0 - p_value, dof) if dof > 0 else math.inf
    early = min(threshold, chi2_quantile(1.0 - EARLY_P, dof)) if dof > 0 else 0.0
    for name, value in (("ambiguity", ambiguity), ("separation", separation)):
        if not (isinstance(value, numbers.Real) and math.isfinite(value) and value > 0):
            raise InputError(f"Expected {name} > 0, got {value!r}")
    has_act = all(s in sensors for s in ACTUATED)
    act = np.array([sensors.index(s) for s in ACTUATED] if has_act else [0, 0, 0], np.int64)
    passive = [s for s in PASSIVE if s in sensors] if has_act else []
    par = np.empty(G.N_PARAMS)
    par[G.P_THRESHOLD] = threshold
    par[G.P_AMBIGUITY] = ambiguity
    par[G.P_SEPARATION] = separation
    par[G.P_EARLY_CHI2] = early
    par[G.P_GATE] = GATE
    par[G.P_QUAD_GAIN] = QUAD_GAIN
    par[G.P_MAX_ITER] = int(max_iterations)
    par[G.P_MIN_CONDITION] = MIN_CONDITION
    par[G.P_GATE_CONDITION] = GATE_CONDITION
    par[G.P_MAX_RESIDUAL] = MAX_RESIDUAL
    mapped = any(design.offsets[k] != 0.0 or design.directions[k] != 1 for k in idx)
    # every array its own writable copy (the plan is cached; no kernel writes its inputs):
    # the kernels take C-contiguous writable arrays, so nothing is copied per call
    arrays = dict(idx=np.array(idx), sig=np.array(sig, float), act=act,
                  leads=np.array([PASSIVE_CODES[s][0] for s in passive], np.int64),
                  joints=np.array([PASSIVE_CODES[s][1] for s in passive], np.int64),
                  cols=np.array([sensors.index(s) for s in passive], np.int64), par=par)
    return _Plan(sensors, has_act=has_act, threshold=threshold, p_value=float(p_value),
                 mapped=mapped, **arrays)


@lru_cache(maxsize=128)
def _cached_plan(design: Design, sensors: tuple[str, ...], sig: bytes, options: tuple):
    return make_plan(design, sensors, np.frombuffer(sig, float), **dict(options))


def plan_for(design: Design, sensors: tuple[str, ...], sigma, **options) -> _Plan:
    """The plan of :func:`make_plan` after the checks of :func:`estimate` (a design, three or more
    sensor names, a valid ``sigma``), cached per design, sensors, sigma and options.

    Examples
    --------
    >>> import spmkin
    >>> d = spmkin.Design.preset("orbita3d")
    >>> plan = plan_for(d, ("theta1A", "theta1B", "theta1C", "theta2B"), 1e-3)
    >>> plan.sensors, plan.sig.tolist()
    (('theta1A', 'theta1B', 'theta1C', 'theta2B'), [0.001, 0.001, 0.001, 0.001])
    >>> plan is plan_for(d, ("theta1A", "theta1B", "theta1C", "theta2B"), 1e-3)
    True
    >>> plan_for(d, ("theta1A", "theta1B"), 1e-3)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected at least three sensors, got ['theta1A', 'theta1B']
    """
    if not isinstance(design, Design):
        raise InputError(f"Expected a Design, got {type(design).__name__}")
    sensors = sensor_names(sensors)
    if len(sensors) < 3:
        raise InputError(f"Expected at least three sensors, got {list(sensors)}")
    sig = as_sigma(sigma, sensors)
    return _cached_plan(design, sensors, sig.tobytes(), tuple(sorted(options.items())))


def run_plan(design: Design, plan: _Plan, z: np.ndarray, init: np.ndarray | None):
    """The kernel on readings z (n, m) (joint angles): R, cov, aux, status.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> plan = plan_for(d, ("theta1A", "theta1B", "theta1C", "theta3A"), 1e-3)
    >>> R = d.central_rotation(np.radians([30.0, 40.0]))
    >>> z = np.ascontiguousarray(spmkin.inverse_kinematics(d, R).joints[:, [0, 1, 2, 6]])
    >>> R_fit, cov, aux, status = run_plan(d, plan, z, None)
    >>> R_fit.shape, cov.shape, status.tolist()
    ((2, 3, 3), (2, 3, 3), [0, 0])
    >>> bool(np.all(spmkin.geodesic_angle(R_fit, R) < 1e-9))
    True
    """
    n = z.shape[0]
    R = np.empty((n, 3, 3))
    cov = np.empty((n, 3, 3))
    aux = np.empty((n, G.N_AUX))
    status = np.empty(n, np.int8)
    has_init = init is not None
    init_arr = np.ascontiguousarray(init, float) if has_init else _EYE
    if n == 1:  # one sample (a control loop): straight to the compiled loop
        G.solve_chunk(design.kernel_params.packed, plan.idx, canonical(z), plan.sig,
                      plan.has_act, plan.act, plan.leads, plan.joints, plan.cols, plan.par,
                      canonical(init_arr), has_init, R, cov, aux, status, 0, 1)
        return R, cov, aux, status
    run = dispatch(n, G.solve_serial, G.solve_parallel)
    run(design.kernel_params.packed, plan.idx, z, plan.sig, plan.has_act, plan.act, plan.leads,
        plan.joints, plan.cols, plan.par, init_arr, has_init, R, cov, aux, status)
    return R, cov, aux, status


def as_values(name: str, value):
    """A reading as a float array, or a typed error naming the sensor (strings, booleans,
    complex numbers, ragged sequences and non-numbers are refused: ``rotations.as_real_array``).

    Examples
    --------
    >>> as_values("theta1A", 0.5), as_values("theta1A", [0.5, 1]).tolist()
    (0.5, [0.5, 1.0])
    """
    if isinstance(value, float):
        return value
    return as_real_array(value, name)


def readings_matrix(design: Design, plan: _Plan, readings: Mapping[str, object]):
    """Readings name -> (...) as joint angles (n, m) in plan order, and the batch shape.

    Examples
    --------
    The readings of a design with a reading model (an offset on theta1A) become joint angles:

    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic").with_sensor_model(offsets={"theta1A": 0.1})
    >>> plan = plan_for(d, ("theta1A", "theta1B", "theta1C"), 1e-3)
    >>> z, shape = readings_matrix(d, plan, {"theta1A": [1.1, 1.2], "theta1B": 0.5,
    ...                                      "theta1C": [0.3, 0.4]})
    >>> np.round(z, 6).tolist(), shape
    ([[1.0, 0.5, 0.3], [1.1, 0.5, 0.4]], (2,))
    """
    sensors = plan.sensors
    values = [as_values(s, readings[s]) for s in sensors]
    if all(isinstance(v, float) for v in values):
        z = np.array(values, float)[None, :]
        shape = ()
    else:
        arrays = [np.asarray(v, float) for v in values]
        try:
            shape = np.broadcast_shapes(*(a.shape for a in arrays))
        except ValueError:
            raise InputError("Expected readings whose shapes broadcast together, got "
                             f"{ {s: a.shape for s, a in zip(sensors, arrays, strict=True)} }"
                             ) from None
        z = np.stack([np.broadcast_to(a, shape) for a in arrays], axis=-1).reshape(-1,
                                                                                  len(sensors))
    if not np.isfinite(z).all():
        n, q = np.argwhere(~np.isfinite(z))[0]
        where = tuple(map(int, np.unravel_index(int(n), shape))) if shape else ()
        raise InputError(finite_message(sensors[q], float(z[n, q]), where))
    if plan.mapped:
        z = np.column_stack([joints_from_readings(design, s, z[:, q])
                             for q, s in enumerate(sensors)])
    return np.ascontiguousarray(z), shape


_EYE = np.eye(3)[None]
_EYE.setflags(write=False)
#: (design, sensors, float sigma, options) -> plan, for the one-sample real-time case.
_FAST_PLANS: dict = {}


def estimate(design: Design, readings: Mapping[str, object], sigma, initial=None, *,
             p_value: float = P_VALUE, chi2_threshold: float | None = None,
             ambiguity: float = AMBIGUITY, separation: float = SEPARATION,
             max_iterations: int = MAX_ITERATIONS) -> Estimate:
    """Maximum-likelihood platform rotation from joint readings, with a verdict.

    Parameters
    ----------
    design : Design
    readings : mapping sensor name -> float or array_like (...)
        Sensor readings (rad), mapped to joint angles by the design's reading model; any set
        of three or more sensors.
    sigma : float or mapping sensor name -> float
        Standard deviation of each sensor's noise (rad), finite and > 0.
    initial : array_like (..., 3, 3), optional
        A prior orientation: a candidate start, and with three sensors the one that picks the
        assembly mode. Needed when the actuated sensors are not all read.
    p_value : float
        False-alarm probability of the chi-square test (``m - 3`` dof).
    chi2_threshold : float, optional
        The chi-square threshold itself (overrides ``p_value``).
    ambiguity : float
        A second minimum with a chi-square within this of the best makes it ambiguous.
    separation : float
        With three sensors, how many sigmas the other modes must be from the chosen one.
    max_iterations : int
        Gauss-Newton iterations per start.

    Returns
    -------
    Estimate
        ``R``, ``covariance``, ``chi2``, ``status``, ``ok``, ``reason`` and the diagnostics of
        the search (``mode``, ``n_modes``, ``second_chi2``, ``separation``). With a calibrated
        design (``design.covariance`` set) the covariance also holds the model's own
        uncertainty, :func:`spmkin.fusion.model_noise.model_covariance` (first order); the
        chi-square test stays that of the readings' noise. The tracker and the stream do not
        add it (it costs milliseconds per sample): add ``model_covariance`` to theirs.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> R = d.central_rotation(0.5)
    >>> ik = spmkin.inverse_kinematics(d, R)
    >>> z = {s: float(ik.joints[spmkin.ALL_SENSORS.index(s)])
    ...      for s in ("theta1A", "theta1B", "theta1C", "theta3A")}
    >>> est = spmkin.estimate(d, z, 1e-3)
    >>> bool(est.ok), float(spmkin.geodesic_angle(est.R, R)) < 1e-9
    (True, True)
    """
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")
    if not isinstance(readings, Mapping):
        raise InputError(f"Expected readings as a mapping sensor name -> values, got "
                         f"{type(readings).__name__}")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int | np.integer) \
            or max_iterations < 1:
        raise InputError(f"Expected max_iterations as a whole number >= 1, got "
                         f"{max_iterations!r}")
    key = (design, tuple(readings), sigma, p_value, chi2_threshold, ambiguity, separation,
           max_iterations)
    plan = _FAST_PLANS.get(key) if type(sigma) is float else None
    if plan is None:
        plan = plan_for(design, key[1], sigma, p_value=p_value, chi2_threshold=chi2_threshold,
                        ambiguity=ambiguity, separation=separation,
                        max_iterations=int(max_iterations))
        if type(sigma) is float and len(_FAST_PLANS) < 256:
            _FAST_PLANS[key] = plan
    z, shape = readings_matrix(design, plan, readings)
    init = None
    if initial is not None:
        init = as_rotation(initial)
        try:
            init = np.broadcast_to(init, shape + (3, 3)).reshape(-1, 3, 3)
        except ValueError:
            raise InputError(f"Expected initial of shape {shape + (3, 3)} (or broadcastable), "
                             f"got {np.shape(initial)}") from None
    R, cov, aux, status = run_plan(design, plan, z, init)
    if design.limits is not None and design.limits.any:
        mark_out_of_limits(design, R, status)
    if design.covariance is not None:  # a calibrated design: its own uncertainty too
        from .model_noise import model_covariance  # start-up: only calibrated designs

        extra = model_covariance(design, R, plan.sensors, sigma)
        add = np.isfinite(extra).all(axis=(-2, -1))
        cov[add] += extra[add]
    return estimate_from_kernel(plan, R, cov, aux, status, shape)


def mark_out_of_limits(design: Design, R: np.ndarray, status: np.ndarray) -> None:
    """An ok estimate outside the design's joint limits is OUT_OF_LIMITS (in place).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic").with_limits({"theta2A": (-0.1, 0.1)})
    >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))[None]  # theta2A = -77.8 deg
    >>> status = np.zeros(1, np.int8)
    >>> mark_out_of_limits(d, R, status)
    >>> spmkin.Status(int(status[0])).label
    'out-of-limits'
    """
    okk = np.flatnonzero(status == Status.OK)
    if okk.size:
        ik = inverse_kinematics(design, R[okk])
        out = outside_limits(design, ik.joints) >= 0
        status[okk[out]] = Status.OUT_OF_LIMITS


def estimate_from_kernel(plan: _Plan, R, cov, aux, status, shape) -> Estimate:
    """The :class:`Estimate` of batch shape ``shape`` from the kernel's outputs for ``plan``
    (R, cov (n, 3, 3), aux (n, N_AUX), status (n,)), as views.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> ik = spmkin.inverse_kinematics(d, d.central_rotation(0.5))
    >>> plan = plan_for(d, spmkin.ACTUATED + ("theta3A",), 1e-3)
    >>> z = ik.joints[None, [0, 1, 2, 6]]
    >>> est = estimate_from_kernel(plan, *run_plan(d, plan, z, None), ())
    >>> bool(est.ok), est.R.shape
    (True, (3, 3))
    """
    cols = aux.T.reshape((G.N_AUX,) + shape)  # views, one per diagnostic
    ints = aux[:, [G.A_ITERS, G.A_MODE, G.A_N_MODES, G.A_N_MINIMA]].T.astype(np.int64)
    ints = ints.reshape((4,) + shape)
    rep = aux[:, G.A_REPAIRS]
    repairs = np.where(np.isfinite(rep), rep, 0.0).astype(np.int64).reshape(shape)
    return Estimate(R.reshape(shape + (3, 3)), cov.reshape(shape + (3, 3)), cols[G.A_CHI2],
                    ints[0], status.reshape(shape), plan.sensors, plan.threshold, ints[1],
                    ints[2], cols[G.A_SECOND], cols[G.A_SEPARATION], cols[G.A_SEARCHED] > 0,
                    cols[G.A_QUAD], plan.p_value, ints[3], repairs, cols[G.A_PROFILE])
