"""Self-calibration of an SPM from its own redundant readings (bundle adjustment).

A log of n poses read by m >= 4 sensors gives n m readings ``z_ij = wrap(d_j theta_j(R_i; g) +
o_j) + e_ij`` for 3 n unknown orientation angles: every pose gives m - 3 equations about the
geometry ``g`` and the offsets ``o``. The unknowns (the chosen parameters ``p`` of
:mod:`.model` and the n orientations) minimise

    sum_ij rho( wrap(z_ij - d_j theta_j(R_i) - o_j) / sigma_j )     (+ reference terms)

with a Huber loss ``rho`` (robust to outlier poses) by Levenberg-Marquardt, each orientation
updated as ``R_i <- exp(delta_i) R_i`` (base frame). The normal equations are solved by their
Schur complement on the parameters: per pose ``H_i = JR_i^T JR_i`` (3 x 3), and

    S = sum_i Jp_i^T Jp_i - Jp_i^T JR_i H_i^-1 JR_i^T Jp_i

is the parameter information with the orientations eliminated, O(n p^2) per step instead of a
sparse solve of 3 n + p unknowns. ``JR`` is analytic (the serial-chain sensitivities),
``Jp`` central differences of the vectorised forward model (one batched evaluation for all the
geometric parameters; offsets analytic).

Identifiability. ``S`` (before the fit, at the nominal design and the per-pose MLE) decides
what the log determines: its eigen-directions with an eigenvalue below ``1e-9 lambda_max`` (a
null direction: a gauge freedom or an equivalence) or with a predicted 1-sigma above
``max_sigma`` are not estimated. One parameter per such direction is held at its nominal value,
chosen by the gauge rule's priority (:data:`.model.GAUGE_PRIORITY`, then the chart order) among
those the direction moves; each held parameter is named with its reason: a frame rotation (the
direction lies in the span of :func:`.model.gauge_generators`), an equivalence with the named
parameters, unseen by every reading, or too weakly determined. The result's covariance is
``S^-1`` over the estimated parameters at the solution (sigma taken as given, not rescaled).

Goodness of fit. After the last fit, the log is judged against the model: when more than
``max_outliers`` of the poses kept fail their chi-square test, or the total chi-square of the
poses kept exceeds its ``1 - outlier_p`` quantile (``dof`` per pose, less the estimated
parameters), the model does not explain the log (unmodelled geometry errors, a wrong
``sigma``). The result is then ``Status.INCONSISTENT``, the numbers in ``reason``. Its
covariance is kept as computed (noise only, sigma as given), NOT rescaled by the reduced
chi-square: a model error is not noise, and scaling would still understate the error by an
unknown factor (about 20x for a 0.2 deg geometry error fitted with offsets only). Instead
the parameter table marks every 1-sigma as not trustworthy, and ``spmkin calibrate`` prints
a verdict line and exits with code 3.

After the robust fit, poses whose chi-square (``m - 3`` degrees of freedom, ``m`` with a
reference) exceeds its ``1 - outlier_p`` quantile are dropped and the fit is repeated with the
plain quadratic loss (up to three rounds).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import cast

import numpy as np
from scipy.stats import chi2 as chi2_dist

from ..design import Design, ParameterCovariance
from ..errors import InputError
from ..fusion import estimate
from ..fusion.bound import sigma_array
from ..rotations import as_real_array, as_rotation
from ..sensors import ALL_SENSORS, joints_from_readings, parse_sensor
from ..status import Status, reason_of
from .checks import count, real_in
from .model import (
    ALL_PARAMETERS,
    GAUGE_PRIORITY,
    Chart,
    frame_rotated,
    gauge_generators,
    joint_angles,
    log_rotation,
    resolve_parameters,
    rodrigues,
)

_FD_STEP = 1e-6
NULL_TOLERANCE = 1e-9

#: The default spread of a parameter held as too weakly determined (rad): a manufacturing
#: tolerance of 0.5 deg on every angle of the geometry and every sensor offset.
PRIOR_SIGMA = math.radians(0.5)


def _wrap(a):
    return np.arctan2(np.sin(a), np.cos(a))


@dataclass
class Problem:
    """Problem.

    Examples
    --------
    >>> from ..inverse import inverse_kinematics
    >>> from .simulate import random_poses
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
        """rows.

        Examples
        --------
        >>> from ..inverse import inverse_kinematics
        >>> from .simulate import random_poses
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

    def full(self, x_sel: np.ndarray) -> np.ndarray:
        """full.

        Examples
        --------
        >>> from ..inverse import inverse_kinematics
        >>> from .simulate import random_poses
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


@dataclass
class _Eval:
    r: np.ndarray  # (n, M)
    ok: np.ndarray  # (n,)
    JR: np.ndarray | None = None  # (n, M, 3)
    Jp: np.ndarray | None = None  # (n, M, p)


def evaluate(prob: Problem, x_sel: np.ndarray, R: np.ndarray, poses: np.ndarray,
              jac: bool = True) -> _Eval:
    """Residuals (sigma units) and Jacobians at the poses ``poses`` (indices).

    Examples
    --------
    >>> from ..inverse import inverse_kinematics
    >>> from .simulate import random_poses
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
    r = _wrap(z - model) / prob.sigma
    rows = [r]
    if prob.reference is not None:
        e = _log_batch(np.einsum("nij,nkj->nik", Rp, prob.reference[poses]))
        rows.append(e / prob.reference_sigma)
    res = np.concatenate(rows, axis=1)
    ok = ok & np.all(np.isfinite(res), axis=1)
    if not jac:
        return _Eval(res, ok)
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
            X[1 + 2 * q, prob.sel[i]] += _FD_STEP
            X[2 + 2 * q, prob.sel[i]] -= _FD_STEP
        th, _ = joint_angles(chart.geometry(X[1:]), Rp, chart.working_mode)
        th = th[:, :, prob.idx]
        for q, i in enumerate(geo):
            dth = _wrap(th[2 * q] - th[2 * q + 1]) / (2 * _FD_STEP)
            Jp[:, :m, i] = -(prob.d / prob.sigma) * dth
    for i, c in enumerate(prob.sel):
        if c < 9:
            hits = np.flatnonzero(prob.idx == c)
            for row in hits:
                Jp[:, row, i] = -1.0 / prob.sigma[row]
    bad = ~np.all(np.isfinite(JR), axis=(1, 2)) | ~np.all(np.isfinite(Jp), axis=(1, 2))
    ok = ok & ~bad
    return _Eval(res, ok, JR, Jp)


def _log_batch(R: np.ndarray) -> np.ndarray:
    return log_rotation(R)


def _robust_weights(r: np.ndarray, k: float | None) -> np.ndarray:
    if k is None:
        return np.ones_like(r)
    a = np.abs(r)
    return np.where(a <= k, 1.0, k / np.maximum(a, 1e-300))


def _cost(r: np.ndarray, k: float | None) -> float:
    if k is None:
        return 0.5 * float(np.sum(r * r))
    a = np.abs(r)
    return float(np.sum(np.where(a <= k, 0.5 * r * r, k * a - 0.5 * k * k)))


def _schur(JR, Jp, r, lam, free):
    """The damped Schur-complement step: (dp over free, dR (n, 3))."""
    H = np.einsum("nmi,nmj->nij", JR, JR)
    Hd = H + lam * (H * np.eye(3))
    Hinv = np.linalg.inv(Hd)
    gR = np.einsum("nmi,nm->ni", JR, r)
    Jf = Jp[:, :, free]
    if Jf.shape[2]:
        A = np.einsum("nmi,nmj->nij", JR, Jf)
        HA = Hinv @ A
        P = np.einsum("nmi,nmj->ij", Jf, Jf)
        S = P + lam * np.diag(np.diag(P)) - np.einsum("nki,nkj->ij", A, HA)
        b = np.einsum("nmi,nm->i", Jf, r) - np.einsum("nki,nk->i", HA, gR)
        dp = -np.linalg.solve(S, b)
        dR = -np.einsum("nij,nj->ni", Hinv, gR + A @ dp)
    else:
        dp = np.zeros(0)
        dR = -np.einsum("nij,nj->ni", Hinv, gR)
    return dp, dR


def information(JR: np.ndarray, Jp: np.ndarray) -> np.ndarray:
    """The parameter information with the orientations eliminated: sum over poses of
    ``Jp^T (I - JR (JR^T JR)^-1 JR^T) Jp`` (p, p).

    Examples
    --------
    >>> from ..inverse import inverse_kinematics
    >>> from .simulate import random_poses
    >>> d = Design.preset("haptic")
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> chart = Chart(d)
    >>> sel = np.array([ALL_PARAMETERS.index(f"offset_{s}") for s in sensors])
    >>> idx = np.array([ALL_SENSORS.index(s) for s in sensors])
    >>> R = random_poses(d, 6, seed=0)  # reachable poses
    >>> z = inverse_kinematics(d, R).joints[:, idx]  # noise-free readings, zero offsets
    >>> prob = Problem(chart, sel, sensors, idx, np.ones(4), np.full(4, 1e-3), z, None, 1.0)
    >>> ev = evaluate(prob, np.zeros(4), R, np.arange(6))
    >>> S = information(ev.JR, ev.Jp)
    >>> S.shape, bool(np.allclose(S, S.T))
    ((4, 4), True)
    >>> int(np.linalg.matrix_rank(S, tol=1e-6 * np.abs(S).max()))  # the 4 offsets determined
    4
    """
    H = np.einsum("nmi,nmj->nij", JR, JR)
    A = np.einsum("nmi,nmj->nij", JR, Jp)
    return np.einsum("nmi,nmj->ij", Jp, Jp) - np.einsum("nki,nkj->ij", A,
                                                       np.linalg.solve(H, A))


def _gauss_newton(prob, x, R, poses, free, k, max_iter, tol=1e-10):
    """Levenberg-Marquardt on (x[free], R[poses]); returns (x, R, iterations, converged)."""
    lam = 1e-3
    ev = evaluate(prob, x, R, poses)
    cost = _cost(ev.r, k)
    it = 0
    converged = False
    while it < max_iter:
        w = np.sqrt(_robust_weights(ev.r, k))
        r, JR, Jp = ev.r * w, ev.JR * w[..., None], ev.Jp * w[..., None]
        while True:
            dp, dR = _schur(JR, Jp, r, lam, free)
            x_new = x.copy()
            x_new[free] += dp
            R_new = R.copy()
            R_new[poses] = rodrigues(dR) @ R[poses]
            trial = evaluate(prob, x_new, R_new, poses, jac=False)
            new_cost = _cost(trial.r, k) if trial.ok.all() else math.inf
            if new_cost <= cost:
                break
            lam *= 5.0
            if lam > 1e10:
                return x, R, it, converged
        it += 1
        step = max(float(np.max(np.abs(dp), initial=0.0)), float(np.max(np.abs(dR))))
        decrease = cost - new_cost
        x, R, cost = x_new, R_new, new_cost
        lam = max(lam / 3.0, 1e-9)
        if step < 1e-12 or decrease <= tol * max(cost, 1e-300) or cost < 1e-24:
            converged = True
            break
        ev = evaluate(prob, x, R, poses)
    return x, R, it, converged


@dataclass(frozen=True)
class ParameterRow:
    """One row of the parameter table (radians).

    Examples
    --------
    >>> row = ParameterRow("offset_theta3A", nominal=0.0, estimate=0.002, sigma=0.0001,
    ...                    change_sigmas=20.0, held="")
    >>> row.held or "estimated", round(math.degrees(row.estimate - row.nominal), 4)
    ('estimated', 0.1146)
    >>> ParameterRow("offset_theta1A", 0.0, 0.0, math.nan, math.nan, "the gauge").held
    'the gauge'

    The rows of a fit are :attr:`Calibration.parameters` (see :func:`calibrate`).
    """

    name: str
    nominal: float
    estimate: float
    sigma: float  # NaN where held
    change_sigmas: float  # (estimate - nominal) / sigma; NaN where held
    held: str  # "" where estimated, else the reason it is held at nominal


@dataclass(frozen=True)
class Direction:
    """An eigen-direction of the parameter information: predicted 1-sigma (rad, inf for a
    null direction), the parameters it moves (name, coefficient; largest first) and a label.

    Examples
    --------
    >>> weak = Direction(sigma=math.radians(0.5),
    ...                  combination=(("offset_theta1A", 0.71), ("offset_theta2A", -0.70)),
    ...                  label="theta1A - theta2A")
    >>> round(math.degrees(weak.sigma), 6), [name for name, _ in weak.combination]
    (0.5, ['offset_theta1A', 'offset_theta2A'])

    A fit's directions, weakest first, are :attr:`Calibration.spectrum`.
    """

    sigma: float
    combination: tuple[tuple[str, float], ...]
    label: str


@dataclass
class Calibration:
    """The result of :func:`calibrate`.

    Attributes
    ----------
    design : Design
        The calibrated design (geometry and sensor model), ready for every function of spmkin
        and for :meth:`Design.to_toml`.
    nominal : Design
    parameters : tuple of ParameterRow
        Every requested parameter: nominal, estimate, 1-sigma, change in sigmas, or the reason
        it is held at nominal.
    estimated : tuple of str
        The parameters estimated, the order of ``covariance``.
    covariance, correlation : (p, p)
    held : dict name -> reason
        The parameters the log does not determine (kept at nominal).
    spectrum : tuple of Direction
        The eigen-directions of the information of every requested parameter, weakest first.
    residuals_before, residuals_after : (n, m) rad
        Reading residuals with the nominal design at its per-pose MLE, and with the calibrated
        design at the fitted orientations (NaN where a pose has no start).
    rms_before, rms_after : dict sensor -> rad
        RMS of those residuals over the poses kept.
    chi2 : (n,) per-pose chi-square at the solution (``dof`` degrees of freedom).
    outliers : (k,) int  poses dropped by the chi-square test.
    no_start : (k,) int  poses without a starting orientation (dropped).
    orientations : (n, 3, 3) the fitted orientations (NaN where dropped).
    readings : (n, m) the log (rad), columns in the order of ``sensors``.
    iterations : int
    status : int  a :class:`spmkin.status.Status` code (OK, NOT_CONVERGED, ...).
    warnings : list of str

    Examples
    --------
    >>> from .simulate import simulate_log
    >>> nominal = Design.preset("haptic")
    >>> device = nominal.with_sensor_model(offsets={"theta1A": 0.01, "theta3A": -0.004})
    >>> log = simulate_log(device, 8, math.radians(0.01), seed=2,
    ...                    sensors=("theta1A", "theta1B", "theta1C", "theta2A", "theta3A"))
    >>> cal = calibrate(nominal, log.readings, math.radians(0.01), params="offsets")
    >>> cal.ok, cal.reason, cal.estimated[:2]
    (True, '', ('offset_theta1A', 'offset_theta1B'))
    >>> print(cal.message)
    estimated 5 parameter(s) from 8 pose(s).
    >>> cal.correlation.shape, sorted(cal.sigmas) == sorted(cal.estimates)
    ((5, 5), True)
    """

    design: Design
    nominal: Design
    parameters: tuple[ParameterRow, ...]
    estimated: tuple[str, ...]
    covariance: np.ndarray
    held: dict[str, str]
    spectrum: tuple[Direction, ...]
    residuals_before: np.ndarray
    residuals_after: np.ndarray
    rms_before: dict[str, float]
    rms_after: dict[str, float]
    chi2: np.ndarray
    dof: int
    outliers: np.ndarray
    no_start: np.ndarray
    orientations: np.ndarray
    iterations: int
    status: int
    sensors: tuple[str, ...]
    sigma: np.ndarray
    chart: Chart = field(repr=False)
    x: np.ndarray = field(repr=False)
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    readings: np.ndarray | None = field(default=None, repr=False)  # (n, m) the log (rad)
    verdict: str = ""  #: why the fit fails its goodness-of-fit test ("" when it passes)

    @property
    def ok(self) -> bool:
        """ok.

        Examples
        --------
        >>> from types import SimpleNamespace
        >>> Calibration.ok.fget(SimpleNamespace(status=Status.OK))
        True
        """
        return self.status == Status.OK

    @property
    def reason(self) -> str:
        """reason.

        Examples
        --------
        >>> from types import SimpleNamespace
        >>> Calibration.reason.fget(SimpleNamespace(status=Status.NOT_CONVERGED, verdict=""))
        'not converged'
        """
        if self.status in (Status.INCONSISTENT, Status.UNOBSERVABLE) and self.verdict:
            return f"{reason_of(self.status).split(':')[0]}: {self.verdict}"
        return reason_of(self.status)

    @property
    def correlation(self) -> np.ndarray:
        """correlation.

        Examples
        --------
        >>> from types import SimpleNamespace
        >>> cov = np.array([[4.0, 1.0], [1.0, 1.0]])
        >>> Calibration.correlation.fget(SimpleNamespace(covariance=cov)).tolist()
        [[1.0, 0.5], [0.5, 1.0]]
        """
        s = np.sqrt(np.diag(self.covariance))
        return self.covariance / np.outer(s, s) if len(s) else self.covariance

    @property
    def sigmas(self) -> dict[str, float]:
        """1-sigma of each estimated parameter (rad).

        Examples
        --------
        >>> from types import SimpleNamespace
        >>> c = SimpleNamespace(covariance=np.diag([4e-6, 1e-6]),
        ...                     estimated=("offset_theta1A", "offset_theta3A"))
        >>> Calibration.sigmas.fget(c)
        {'offset_theta1A': 0.002, 'offset_theta3A': 0.001}
        """
        return {n: float(math.sqrt(self.covariance[i, i]))
                for i, n in enumerate(self.estimated)}

    @property
    def estimates(self) -> dict[str, float]:
        """Value of every requested parameter (rad; nominal where held).

        Examples
        --------
        >>> from types import SimpleNamespace
        >>> rows = (ParameterRow("offset_theta1A", 0.0, 0.01, 0.001, 10.0, ""),
        ...         ParameterRow("offset_theta1B", 0.0, 0.0, math.nan, math.nan, "the gauge"))
        >>> Calibration.estimates.fget(SimpleNamespace(parameters=rows))
        {'offset_theta1A': 0.01, 'offset_theta1B': 0.0}
        """
        return {r.name: r.estimate for r in self.parameters}

    @property
    def message(self) -> str:
        """One paragraph: what was estimated, what was refused and why.

        Examples
        --------
        >>> from types import SimpleNamespace
        >>> c = SimpleNamespace(estimated=("offset_theta3A",), chi2=np.ones(10),
        ...                     outliers=np.array([4]), held={"offset_theta1B": "the gauge"},
        ...                     status=Status.OK)
        >>> print(Calibration.message.fget(c))  # doctest: +NORMALIZE_WHITESPACE
        estimated 1 parameter(s) from 9 pose(s). held at nominal (not determined by this
        log): offset_theta1B (the gauge). 1 outlier pose(s) dropped.
        """
        parts = [f"estimated {len(self.estimated)} parameter(s) from "
                 f"{int(np.sum(np.isfinite(self.chi2)) - len(self.outliers))} pose(s)"]
        if self.held:
            parts.append("held at nominal (not determined by this log): " + "; ".join(
                f"{n} ({why})" for n, why in self.held.items()))
        if len(self.outliers):
            parts.append(f"{len(self.outliers)} outlier pose(s) dropped")
        if self.status != Status.OK:
            parts.append(reason_of(self.status))  # the details: reason
        return ". ".join(parts) + "."

    def table(self, degrees: bool = True) -> str:
        """The parameter table as Markdown (degrees by default).

        Examples
        --------
        >>> from types import SimpleNamespace
        >>> rows = (ParameterRow("offset_theta1A", 0.0, math.radians(0.03),
        ...                      math.radians(0.004), 7.5, ""),)
        >>> print(Calibration.table(SimpleNamespace(parameters=rows)).splitlines()[2])
        | offset_theta1A | 0.00000 | 0.03000 | 0.00400 | +7.5 | estimated |
        """
        f = math.degrees if degrees else float
        unit = "deg" if degrees else "rad"
        # a fit that fails its goodness-of-fit test: its 1-sigmas are not the uncertainty
        untrusted = getattr(self, "status", Status.OK) in (Status.INCONSISTENT,
                                                           Status.UNOBSERVABLE)
        note = "estimated (1-sigma not trustworthy)" if untrusted else "estimated"
        lines = [f"| parameter | nominal ({unit}) | estimate ({unit}) | 1-sigma ({unit}) | "
                 "change (sigmas) | note |", "| --- | --- | --- | --- | --- | --- |"]
        for r in self.parameters:
            sig = "" if r.held else f"{f(r.sigma):.5f}"
            ch = "" if r.held else f"{r.change_sigmas:+.1f}"
            lines.append(f"| {r.name} | {f(r.nominal):.5f} | {f(r.estimate):.5f} | {sig} | "
                         f"{ch} | {r.held or note} |")
        if untrusted:
            lines.append("")
            lines.append("The fit fails its goodness-of-fit test (see the reason): the "
                         "1-sigmas and changes in sigmas assume the model explains the log, "
                         "and they do not hold.")
        return "\n".join(lines)

    def compare(self, truth: Design) -> dict[str, tuple[float, float, float]]:
        """Estimates against a known true design: name -> (truth, estimate - truth, in sigmas).

        The truth is first expressed in this calibration's gauge (the frame rotations that
        bring its held frame parameters to their nominal values), since no reading tells
        frames apart.

        Examples
        --------
        >>> from .simulate import perturbed, simulate_log
        >>> nominal = Design.preset("haptic")
        >>> device = perturbed(nominal, math.radians(0.3), seed=1)
        >>> log = simulate_log(device.design, 8, math.radians(0.01), seed=2,
        ...                    sensors=("theta1A", "theta1B", "theta1C", "theta2A", "theta3A"))
        >>> cal = calibrate(nominal, log.readings, math.radians(0.01), params="offsets")
        >>> cmp = cal.compare(device.design)
        >>> truth, diff, in_sigmas = cmp["offset_theta3A"]
        >>> bool(abs(in_sigmas) < 5)  # the estimate agrees with the truth within its uncertainty
        True
        """
        x_true = truth_coordinates(self, truth)
        out = {}
        for i, name in enumerate(self.estimated):
            c = ALL_PARAMETERS.index(name)
            t = self.chart.nominal_value(name) + x_true[c]
            est = self.chart.nominal_value(name) + self.x[c]
            diff = float(_wrap(est - t)) if c < 9 else est - t
            out[name] = (t, diff, diff / math.sqrt(self.covariance[i, i]))
        return out


def truth_coordinates(cal: Calibration, truth: Design) -> np.ndarray:
    """Chart coordinates (30,) of ``truth`` in the gauge of ``cal`` (see
    :meth:`Calibration.compare`).

    Examples
    --------
    >>> from .simulate import perturbed, simulate_log
    >>> nominal = Design.preset("haptic")
    >>> device = perturbed(nominal, math.radians(0.3), seed=1)
    >>> log = simulate_log(device.design, 8, math.radians(0.01), seed=2,
    ...                    sensors=("theta1A", "theta1B", "theta1C", "theta2A", "theta3A"))
    >>> cal = calibrate(nominal, log.readings, math.radians(0.01), params="offsets")
    >>> x = truth_coordinates(cal, device.design)
    >>> x.shape, bool(np.all(np.isfinite(x)))
    ((30,), True)
    """
    from scipy.optimize import least_squares  # heavy optional: scipy.optimize

    chart = cal.chart
    gauge_held = [ALL_PARAMETERS.index(n) for n, why in cal.held.items() if "frame" in why]
    if not gauge_held:
        return chart.coordinates(truth)

    def fun(q):
        d = frame_rotated(truth, base=rodrigues(q[:3]), platform=rodrigues(q[3:]))
        x = chart.coordinates(d)
        return np.concatenate([x[gauge_held], 1e-6 * q])

    sol = least_squares(fun, np.zeros(6), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    return chart.coordinates(frame_rotated(truth, base=rodrigues(sol.x[:3]),
                                           platform=rodrigues(sol.x[3:])))


# ---------------------------------------------------------------------- identifiability
def gauge_spans(chart: Chart, sel: np.ndarray, at: Design | None = None):
    """Orthonormal bases (p, k) of the base, platform and joint frame rotations expressible
    with the selected parameters alone.

    Examples
    --------
    >>> from ..inverse import inverse_kinematics
    >>> from .simulate import random_poses
    >>> d = Design.preset("haptic")
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> chart = Chart(d)
    >>> sel = np.array([ALL_PARAMETERS.index(f"offset_{s}") for s in sensors])
    >>> idx = np.array([ALL_SENSORS.index(s) for s in sensors])
    >>> R = random_poses(d, 6, seed=0)  # reachable poses
    >>> z = inverse_kinematics(d, R).joints[:, idx]  # noise-free readings, zero offsets
    >>> prob = Problem(chart, sel, sensors, idx, np.ones(4), np.full(4, 1e-3), z, None, 1.0)
    >>> [g.shape[1] for g in gauge_spans(chart, sel)]  # offsets alone turn no frame
    [0, 0, 0]
    >>> [g.shape[1] for g in gauge_spans(chart, np.arange(9, 30))]  # the geometry: the platform's
    [0, 3, 3]
    """
    G = gauge_generators(chart, at)
    excl = np.setdiff1d(np.arange(30), sel)
    out = []
    for cols in (slice(0, 3), slice(3, 6), slice(0, 6)):
        Gc = G[:, cols]
        if len(excl):
            _, s, vt = np.linalg.svd(Gc[excl], full_matrices=True)
            rank = int(np.sum(s > 1e-8 * max(1.0, s.max(initial=0.0))))
            null = vt[rank:].T
        else:
            null = np.eye(Gc.shape[1])
        span = Gc[sel] @ null
        if span.shape[1]:
            q, rr = np.linalg.qr(span)
            keep = np.abs(np.diag(rr)) > 1e-8
            span = q[:, keep]
        out.append(span)
    return out


_WEAK = "too weakly determined"
_BASE = "base frame: a gauge freedom (turning the whole base changes no reading)"
_PLATFORM = "platform frame: a gauge freedom (turning the platform frame changes no reading)"


def _label(v: np.ndarray, names, spans, weak_sigma: float | None, j: int) -> str:
    v = v / np.linalg.norm(v)
    if weak_sigma is not None:
        return (f"{_WEAK}: predicted 1-sigma {math.degrees(weak_sigma):.3g} deg "
                "exceeds max_sigma")
    fits = [s.shape[1] > 0 and np.linalg.norm(v - s @ (s.T @ v)) < 1e-3 for s in spans]
    if fits[0]:
        return _BASE
    if fits[1]:
        return _PLATFORM
    if fits[2]:
        return "base and platform frames: a gauge freedom"
    others = [names[i] for i in np.argsort(-np.abs(v)) if i != j and abs(v[i]) > 0.05]
    if not others:
        return "not seen: no reading of this log depends on it"
    return "equivalent to a combination of " + ", ".join(others[:4]) + \
        (" ..." if len(others) > 4 else "") + " (only the combination is determined)"


def _pivot(N: np.ndarray, order, exclude) -> list[int]:
    """Rows of N (in priority order) that together make N[rows] well-conditioned."""
    chosen: list[int] = []
    for tol in (0.1, 1e-3):
        for i in order:
            if len(chosen) == N.shape[1] or i in exclude or i in chosen:
                continue
            if np.linalg.svd(N[chosen + [i]], compute_uv=False)[-1] > tol:
                chosen.append(i)
    return chosen


def choose_held(S: np.ndarray, names: Sequence[str], max_sigma: float, spans):
    """Held parameters (positions, reasons) and the spectrum of S.

    Examples
    --------
    >>> from ..inverse import inverse_kinematics
    >>> from .simulate import random_poses
    >>> d = Design.preset("haptic")
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> chart = Chart(d)
    >>> sel = np.array([ALL_PARAMETERS.index(f"offset_{s}") for s in sensors])
    >>> idx = np.array([ALL_SENSORS.index(s) for s in sensors])
    >>> R = random_poses(d, 6, seed=0)  # reachable poses
    >>> z = inverse_kinematics(d, R).joints[:, idx]  # noise-free readings, zero offsets
    >>> prob = Problem(chart, sel, sensors, idx, np.ones(4), np.full(4, 1e-3), z, None, 1.0)
    >>> ev = evaluate(prob, np.zeros(4), R, np.arange(6))
    >>> held, free = choose_held(information(ev.JR, ev.Jp), [f"offset_{s}" for s in sensors],
    ...                          math.inf, gauge_spans(chart, sel))
    >>> held, free  # no frame rotation in these four offsets: all of them estimated
    ({}, [0, 1, 2, 3])
    """
    p = len(names)
    held: dict[int, str] = {}
    free = list(range(p))
    order = [names.index(n) for n in GAUGE_PRIORITY if n in names]
    order += [i for i in range(p) if i not in order]
    # the frame rotations first: held by the gauge rule's priority when the data leave them open
    Gs = spans[2]
    if Gs.shape[1]:
        top = max(float(np.linalg.eigvalsh(S).max(initial=0.0)), 1e-300)
        if np.all(np.einsum("pk,pq,qk->k", Gs, S, Gs) < NULL_TOLERANCE * top):
            chosen = _pivot(Gs, order, [])
            inv = np.linalg.pinv(Gs[chosen])
            for pos, i in enumerate(chosen):
                v = Gs @ inv[:, pos]
                v = v / np.linalg.norm(v)
                inb = [sp.shape[1] > 0 and np.linalg.norm(v - sp @ (sp.T @ v)) < 1e-3
                       for sp in spans[:2]]
                held[i] = (_BASE if inb[0] else _PLATFORM if inb[1] else
                           "base and platform frames: a gauge freedom")
            free = [i for i in free if i not in held]
    for _round in range(6):
        Sf = S[np.ix_(free, free)]
        if not free:
            break
        evals, evecs = np.linalg.eigh(Sf)
        top = max(float(evals.max(initial=0.0)), 1e-300)
        null = evals < NULL_TOLERANCE * top
        weak = ~null & (evals < 1.0 / max_sigma ** 2)
        bad = null | weak
        if not bad.any():
            break
        N = np.zeros((p, int(bad.sum())))
        N[free] = evecs[:, bad]
        chosen = _pivot(N, order, list(held))
        if not chosen:
            break
        inv = np.linalg.pinv(N[chosen])
        for pos, i in enumerate(chosen):
            v = N @ inv[:, pos]  # the open direction that moves parameter i alone among chosen
            rq = float(v @ S @ v) / float(v @ v)
            weak_sigma = None if rq < NULL_TOLERANCE * top else 1.0 / math.sqrt(rq)
            held[i] = _label(v, names, spans, weak_sigma, i)
        free = [i for i in free if i not in held]
    return held, free


def _spectrum(S: np.ndarray, names: Sequence[str], spans) -> tuple[Direction, ...]:
    """Eigen-directions of S, weakest first; the null space split into the frame rotations
    (base, platform) and the rest (undetermined)."""
    evals, evecs = np.linalg.eigh(S)
    top = max(float(evals.max(initial=0.0)), 1e-300)
    null = evals < NULL_TOLERANCE * top
    Nn = evecs[:, null]
    dirs: list[tuple[np.ndarray, float, str]] = []
    if Nn.shape[1]:
        used = np.zeros((len(names), 0))
        for sp, label in ((spans[0], "gauge: base frame"), (spans[1], "gauge: platform frame")):
            if not sp.shape[1]:
                continue
            inside = np.linalg.norm(sp - Nn @ (Nn.T @ sp), axis=0) < 1e-3
            for v in sp[:, inside].T:
                v = v - used @ (used.T @ v)
                if np.linalg.norm(v) > 1e-3:
                    v = v / np.linalg.norm(v)
                    used = np.column_stack([used, v])
                    dirs.append((v, math.inf, label))
        rest = Nn - used @ (used.T @ Nn)
        u_, sv, _ = np.linalg.svd(rest, full_matrices=False)
        for v in u_[:, sv > 1e-3][:, :Nn.shape[1] - used.shape[1]].T:
            dirs.append((v, math.inf, "undetermined"))
    for e, v in zip(evals[~null], evecs[:, ~null].T, strict=True):
        dirs.append((v, 1.0 / math.sqrt(e), ""))
    out = []
    for v, sig, label in dirs:
        order = np.argsort(-np.abs(v))
        comb = tuple((names[i], float(v[i])) for i in order if abs(v[i]) > 0.1)
        out.append(Direction(sig, comb, label))
    return tuple(out)


# ---------------------------------------------------------------------- the entry point
def _readings(readings) -> tuple[tuple[str, ...], np.ndarray]:
    if not isinstance(readings, Mapping):
        raise InputError(f"readings: expected a mapping sensor name -> (n,) array, got "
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
        raise InputError(f"readings: expected the same number of poses for every sensor, got "
                         f"{ {s: len(a) for s, a in zip(sensors, cols, strict=True)} }")
    z = np.stack(cols, axis=1) if cols else np.zeros((0, 0))
    bad = np.argwhere(~np.isfinite(z))
    if len(bad):
        i, q = bad[0]
        raise InputError(f"readings[{sensors[q]!r}]: expected finite values, got "
                         f"{z[i, q]!r} at index {int(i)}")
    return sensors, z


def _start(design: Design, sensors, z: np.ndarray, sig: np.ndarray):
    """The per-pose MLE with the nominal design: (estimate, usable poses)."""
    plain = design.replace(offsets=(0.0,) * 9, directions=(1,) * 9)
    joints = {s: joints_from_readings(design, s, z[:, q]) for q, s in enumerate(sensors)}
    est = estimate(plain, joints, dict(zip(sensors, sig.tolist(), strict=True)))
    # a nominal model that is not the device fails the chi-square test: that is what
    # calibration is for, so an inconsistent (or ambiguous) best fit is a good start
    usable = np.isin(est.status, (Status.OK, Status.INCONSISTENT, Status.NEAR_SINGULAR))
    usable &= np.isfinite(est.R).all(axis=(-2, -1))
    return est, usable


def _start_misfit(design: Design, sensors, z: np.ndarray, sig: np.ndarray) -> float:
    est, usable = _start(design, sensors, z, sig)
    c2 = np.where(usable, np.asarray(est.chi2, dtype=float), np.inf)
    return float(np.median(c2))


def _directions(design: Design, sensors, z: np.ndarray, sig: np.ndarray):
    """The reading directions that explain the log: an encoder that turns the other way than
    the nominal design makes the start misfit by the whole angle; each sensor's direction is
    flipped in turn while that lowers the median chi-square of the start tenfold (greedy)."""
    best = _start_misfit(design, sensors, z, sig)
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
            trials.append((_start_misfit(cand, sensors, z, sig), s, cand))
        c, s, cand = min(trials, key=lambda t: t[0])
        if not c < 0.1 * best:
            break
        best, design = c, cand
        flipped = [f for f in flipped if f != s] if s in flipped else flipped + [s]
    return design, flipped


def _misfit_text(c2: np.ndarray, thresh: float, dof: int) -> str:
    bad = c2 > thresh
    return (f"{int(bad.sum())} of {len(c2)} poses ({100 * bad.mean():.0f} %) fail the "
            f"chi-square test (mean chi-square / dof {np.mean(c2) / dof:.3g}): the model does "
            "not explain this log (calibrate more parameters?)")


def calibrate(design: Design, readings: Mapping[str, np.ndarray], sigma, params="offsets",
              reference=None, reference_sigma: float | None = None, *, loss: str = "huber",
              huber: float = 3.0, outlier_p: float = 1e-4, max_sigma: float = math.radians(1.0),
              max_outliers: float = 0.1, max_iterations: int = 100,
              prior_sigma: float | None = PRIOR_SIGMA) -> Calibration:
    """Identify the as-built geometry and sensor offsets of an SPM from a log of its readings.

    Parameters
    ----------
    design : Design
        The nominal design (the drawing); its sensor model (offsets, directions) is the
        starting point, the directions are kept.
    readings : mapping sensor name -> (n,) array
        The readings (rad) of at least four sensors at n poses (three with ``reference``).
    sigma : float or mapping sensor -> float
        Noise of each sensor (rad).
    params : str or list of str
        ``"offsets"`` (the offsets of the sensors read), ``"links"`` (``alpha1_K``,
        ``alpha2_K``), ``"axes"`` (tilts of ``u_K`` and ``v_K^P``, the azimuths of ``w_K^0``),
        a list of these, or parameter names (``"alpha2_B"``, ``"offset_theta3A"``, see
        :data:`spmkin.calibration.model.ALL_PARAMETERS`).
    reference : (n, 3, 3) array_like, optional
        External measurements of the orientations (e.g. a motion-capture system) in the base
        and platform frames of the design; they fix the frames.
    reference_sigma : float, optional
        Noise of ``reference`` (rad, per axis of its rotation-vector error); required with it.
    loss : "huber" or "linear"
        Loss of the first (robust) fit; outliers are then dropped and the fit is repeated
        with the linear (quadratic) loss.
    huber : float
        Huber threshold (in sigmas).
    outlier_p : float
        A pose is an outlier when its chi-square exceeds the ``1 - outlier_p`` quantile.
    max_outliers : float
        Largest fraction of poses dropped as outliers when the bulk of the log does not fit
        either (the median pose chi-square beyond the 3/4 quantile of its distribution): the
        model is then judged wrong and none is dropped. When the bulk fits, the poses that
        fail the test are gross outliers and are dropped, up to half of the log.
    max_sigma : float
        A direction of the parameters whose predicted 1-sigma exceeds this (rad) is not
        estimated (held at nominal, named in ``held``).
    max_iterations : int
    prior_sigma : float or None
        The spread (rad, 1-sigma) of a parameter held as too weakly determined about its
        nominal value: the manufacturing tolerance, by default :data:`PRIOR_SIGMA` (0.5 deg).
        Such a parameter enters the covariance as a nuisance (a consider covariance: its
        deviation leaks into the estimated ones through their correlation), so the 1-sigmas
        stay honest. ``None``: no prior; a weakly determined parameter then makes the fit
        ``UNOBSERVABLE``, the parameters named in ``reason``.

    Returns
    -------
    Calibration

    Examples
    --------
    >>> import math
    >>> from spmkin import Design
    >>> from spmkin.calibration import perturbed, simulate_log, calibrate
    >>> nominal = Design.preset("haptic")
    >>> device = nominal.with_sensor_model(offsets={"theta1A": 0.01, "theta3A": -0.004})
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta2A", "theta3A")
    >>> log = simulate_log(device, 200, math.radians(0.01), seed=2, sensors=sensors)
    >>> cal = calibrate(nominal, log.readings, math.radians(0.01), params="offsets")
    >>> bool(cal.ok)
    True

    Offsets alone cannot explain a device whose links and axes are off by 0.3 deg: the fit
    fails its goodness-of-fit test, and its 1-sigmas are not the uncertainty:

    >>> bent = perturbed(nominal, math.radians(0.3), seed=1).design
    >>> log = simulate_log(bent, 200, math.radians(0.01), seed=2, sensors=sensors)
    >>> misfit = calibrate(nominal, log.readings, math.radians(0.01), params="offsets")
    >>> Status(misfit.status).label, "not trustworthy" in misfit.table()
    ('inconsistent', True)
    """
    if not isinstance(design, Design):
        raise InputError(f"design: expected a Design, got {type(design).__name__}")
    huber = real_in(huber, "huber (sigmas)", 0.0, 1e6, low_open=True)
    outlier_p = real_in(outlier_p, "outlier_p", 0.0, 1.0, low_open=True, high_open=True)
    max_sigma = real_in(max_sigma, "max_sigma (rad)", 0.0, math.inf, low_open=True) \
        if max_sigma != math.inf else math.inf
    max_outliers = real_in(max_outliers, "max_outliers", 0.0, 1.0, high_open=True)
    max_iterations = count(max_iterations, "max_iterations", 1)
    if prior_sigma is not None:
        prior_sigma = real_in(prior_sigma, "prior_sigma (rad)", 0.0, math.pi, low_open=True)
    sensors, z = _readings(readings)
    n, m = z.shape
    ref = None
    if reference is not None:
        ref = as_rotation(reference)
        if ref.shape != (n, 3, 3):
            raise InputError(f"reference: expected shape ({n}, 3, 3), got {ref.shape}")
        if reference_sigma is None:
            raise InputError("Expected reference_sigma (rad) with reference, got None")
        reference_sigma = real_in(reference_sigma, "reference_sigma (rad)", 0.0, math.pi,
                                  low_open=True)
    if m < 4 and not (ref is not None and m >= 3):
        raise InputError(f"readings: expected at least 4 sensors (or 3 with a reference), got "
                         f"{len(sensors)} ({', '.join(sensors)})")

    sig = sigma_array(sensors, sigma)
    names, notes = resolve_parameters(params, sensors)
    if loss not in ("huber", "linear"):
        raise InputError(f"loss: expected 'huber' or 'linear', got {loss!r}")
    k = huber if loss == "huber" else None
    nominal = design
    if m >= 4:  # an encoder may turn the other way than the drawing says: part of the start
        design, flipped = _directions(design, sensors, z, sig)
        notes.extend(f"{s} reads the other way than the nominal design (direction "
                     f"{design.directions[ALL_SENSORS.index(s)]:+d}): kept in the calibrated "
                     "design" for s in flipped)
    chart = Chart(design, azimuth=[f"azimuth_w0{leg}" in names for leg in "ABC"])
    sel = np.array([ALL_PARAMETERS.index(nm) for nm in names], dtype=np.int64)
    idx = np.array([ALL_SENSORS.index(s) for s in sensors], dtype=np.int64)
    d = np.array(design.directions, dtype=float)[idx]
    # reference_sigma was checked above to be a positive number whenever ref is given
    prob = Problem(chart, sel, sensors, idx, d, sig, z, ref,
                    float(cast(float, reference_sigma)) if ref is not None else 1.0)
    rows = prob.rows
    dof = rows - 3
    need = math.ceil((len(names) + 1) / dof)
    if n < need:
        raise InputError(f"readings: expected at least {need} poses to identify "
                         f"{len(names)} parameter(s) ({dof} equation(s) per pose), got {n}")

    # --- starting orientations: the per-pose MLE with the nominal design
    R0 = np.full((n, 3, 3), np.nan)
    start = np.zeros(n, bool)
    if m >= 4:
        est, usable = _start(design, sensors, z, sig)
        R0[usable] = est.R[usable]
        start |= usable
    if ref is not None:
        R0[~start] = ref[~start]
        start[:] = True
    poses = np.flatnonzero(start)
    x0 = np.zeros(len(sel))
    ev0 = evaluate(prob, x0, R0, poses)
    poses = poses[ev0.ok]
    no_start = np.flatnonzero(~np.isin(np.arange(n), poses))
    if len(poses) < need:
        raise InputError(f"readings: only {len(poses)} pose(s) have a starting orientation "
                         f"with the nominal design, expected at least {need}")
    ev0 = evaluate(prob, x0, R0, poses)
    resid_before = np.full((n, m), np.nan)
    resid_before[poses] = ev0.r[:, :m] * sig

    # --- identifiability at the start
    assert ev0.JR is not None and ev0.Jp is not None  # evaluated with jac=True
    S0 = information(ev0.JR, ev0.Jp)
    spans = gauge_spans(chart, sel)
    held_pos, free = choose_held(S0, list(names), max_sigma, spans)
    held = {names[i]: why for i, why in sorted(held_pos.items())}
    warnings = [f"{nm} is held at nominal: {why}" for nm, why in held.items()]
    free_arr = np.array(free, dtype=np.int64)

    # --- robust fit, outlier rejection, plain refit
    x, R = x0.copy(), R0.copy()
    iterations = 0
    converged = False
    outliers = np.zeros(0, dtype=np.int64)
    active = poses.copy()
    thresh = float(chi2_dist.isf(outlier_p, dof))
    # the robust (IRLS) pass only has to come close enough to tell the outliers
    x, R, it, converged = _gauss_newton(prob, x, R, active, free_arr, k,
                                        min(max_iterations, 25), tol=1e-6)
    iterations += it
    misfit = ""  # the last round's misfit (too many poses fail): no pose is dropped then
    for _round in range(3):
        ev = evaluate(prob, x, R, active, jac=False)
        c2 = np.sum(ev.r ** 2, axis=1)
        bad = c2 > thresh
        misfit = ""
        # the bulk of the log fits (its median chi-square is below the 3/4 quantile): the
        # poses beyond the threshold are gross outliers, dropped up to half of the log;
        # otherwise the model does not explain the log and max_outliers bounds the drop
        bulk_fits = float(np.median(c2)) <= float(chi2_dist.ppf(0.75, dof))
        if bad.mean() > (0.5 if bulk_fits else max_outliers):
            misfit = _misfit_text(c2, thresh, dof)
            bad[:] = False
        if not bad.any() and _round > 0:
            break
        outliers = np.concatenate([outliers, active[bad]])
        active = active[~bad]
        if len(active) < need:
            raise InputError(f"readings: only {len(active)} pose(s) left after dropping "
                             f"{len(outliers)} outlier(s), expected at least {need}")
        x, R, it, converged = _gauss_newton(prob, x, R, active, free_arr, None, max_iterations)
        iterations += it
    outliers = np.sort(outliers)

    # --- results
    ev = evaluate(prob, x, R, active)
    assert ev.JR is not None and ev.Jp is not None  # evaluated with jac=True
    S = information(ev.JR, ev.Jp)
    cov = np.linalg.inv(S[np.ix_(free, free)]) if free else np.zeros((0, 0))
    # the parameters held as too weakly determined: nuisance with the prior spread (their
    # deviation from nominal leaks into the estimates through S_fh), or UNOBSERVABLE
    weak = [i for i, nm in enumerate(names) if held.get(nm, "").startswith(_WEAK)]
    undetermined = ""
    leak = np.zeros((len(free), len(weak)))
    if weak and prior_sigma is None:
        undetermined = (f"the log does not determine {', '.join(names[i] for i in weak)} "
                        "(held at nominal: their deviation biases the estimated parameters); "
                        "give prior_sigma (their tolerance) or a log that spans them")
    elif weak and free and prior_sigma is not None:
        leak = -cov @ S[np.ix_(free, weak)]  # d x_free / d x_weak
        cov = cov + (prior_sigma ** 2) * leak @ leak.T
    chi2 = np.full(n, np.nan)
    resid_after = np.full((n, m), np.nan)
    kept = np.concatenate([active, outliers]).astype(np.int64)
    ev_all = evaluate(prob, x, R, kept, jac=False)
    chi2[kept] = np.sum(ev_all.r ** 2, axis=1)
    resid_after[kept] = ev_all.r[:, :m] * sig
    orient = np.full((n, 3, 3), np.nan)
    orient[active] = R[active]
    # goodness of fit of the final solution: too many poses beyond the outlier quantile, or
    # a total chi-square beyond its 1 - outlier_p quantile, and the model does not explain
    # the log; the covariance (sigma as given) is then not the uncertainty
    c2_active = chi2[active]
    total_dof = max(dof * len(active) - len(free), 1)
    verdict = ""
    if np.mean(c2_active > thresh) > max_outliers or \
            float(np.sum(c2_active)) > float(chi2_dist.isf(outlier_p, total_dof)):
        verdict = (_misfit_text(c2_active, thresh, dof) + f"; total chi-square "
                   f"{float(np.sum(c2_active)):.4g} on {total_dof} dof (limit "
                   f"{float(chi2_dist.isf(outlier_p, total_dof)):.4g}); the 1-sigmas assume "
                   "the model is right and are not trustworthy")
    elif misfit:
        warnings.append(f"the robust fit: {misfit}; no pose dropped")
    # too small a chi-square: the sigma given overstates the noise (the 1-sigmas with it)
    total = float(np.sum(c2_active))
    if not verdict and total < float(chi2_dist.ppf(outlier_p, total_dof)):
        ratio = total / total_dof
        warnings.append(f"chi-square / dof = {ratio:.3g} is below its {outlier_p:g} quantile: "
                        f"the readings' noise is about {math.sqrt(ratio):.3g} x the sigma given "
                        "(sigma overstated?), and the 1-sigmas are that much too large")
    if undetermined:
        verdict = verdict or undetermined
    if not converged:
        status = Status.NOT_CONVERGED
    elif verdict and verdict != undetermined:
        status = Status.INCONSISTENT  # fails its goodness-of-fit test
    elif undetermined:
        status = Status.UNOBSERVABLE
    else:
        status = Status.OK
    xfull = prob.full(x)
    # the calibrated design carries the covariance of the estimated and nuisance parameters
    pc_names = [names[i] for i in free] + ([names[i] for i in weak] if prior_sigma else [])
    full_cov = np.zeros((len(pc_names), len(pc_names)))
    nf = len(free)
    full_cov[:nf, :nf] = cov
    if prior_sigma and weak:
        full_cov[:nf, nf:] = prior_sigma ** 2 * leak
        full_cov[nf:, :nf] = full_cov[:nf, nf:].T
        full_cov[nf:, nf:] = prior_sigma ** 2 * np.eye(len(weak))
    full_cov = 0.5 * (full_cov + full_cov.T)
    pcov = ParameterCovariance(tuple(pc_names), tuple(map(tuple, full_cov))) \
        if pc_names and np.all(np.isfinite(full_cov)) else None
    calibrated = chart.design(xfull).replace(covariance=pcov)
    sig_free = {names[i]: math.sqrt(cov[q, q]) for q, i in enumerate(free)}
    table = []
    for i, nm in enumerate(names):
        nom = chart.nominal_value(nm)
        est = nom + x[i]
        if nm in held and prior_sigma and held[nm].startswith(_WEAK):
            table.append(ParameterRow(nm, nom, nom, float(prior_sigma), 0.0, held[nm] +
                                      "; a nuisance of spread prior_sigma"))
        elif nm in held:
            table.append(ParameterRow(nm, nom, nom, math.nan, math.nan, held[nm]))
        else:
            s = sig_free[nm]
            table.append(ParameterRow(nm, nom, float(est), s, float(x[i] / s), ""))
    spectrum = _spectrum(S, list(names), gauge_spans(chart, sel, calibrated))
    if not converged:
        warnings.append("the fit did not converge in max_iterations")

    def rms(res, rows_):
        return {s: float(np.sqrt(np.mean(res[rows_, q] ** 2))) for q, s in enumerate(sensors)}

    return Calibration(
        design=calibrated, nominal=nominal, parameters=tuple(table),
        estimated=tuple(names[i] for i in free), covariance=cov, held=held, spectrum=spectrum,
        residuals_before=resid_before, residuals_after=resid_after,
        rms_before=rms(resid_before, poses), rms_after=rms(resid_after, active), chi2=chi2,
        dof=dof, outliers=outliers, no_start=no_start, orientations=orient,
        iterations=iterations, status=int(status), sensors=sensors, sigma=sig, chart=chart,
        x=xfull, warnings=warnings, notes=notes, readings=z, verdict=verdict)
