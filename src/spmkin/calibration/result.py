"""The result of a calibration: the parameter table, the covariance, the verdict.

Examples
--------
>>> ParameterRow("offset_theta1A", 0.0, 0.0, math.nan, math.nan, "the gauge").held
'the gauge'
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..design import Design, ParameterCovariance
from ..status import Status, reason_of
from .model import ALL_PARAMETERS, Chart, frame_rotated, rodrigues
from .problem import wrap


@dataclass(frozen=True)
class ParameterRow:
    """One row of the parameter table (radians).

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.calibration.solve import Problem, calibrate, evaluate, information
    >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
    >>> from spmkin.sensors import ALL_SENSORS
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
    >>> from spmkin import Design
    >>> from spmkin.calibration.solve import Problem, calibrate, evaluate, information
    >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
    >>> from spmkin.sensors import ALL_SENSORS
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
    >>> from spmkin import Design
    >>> from spmkin.calibration.solve import Problem, calibrate, evaluate, information
    >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
    >>> from spmkin.sensors import ALL_SENSORS
    >>> from spmkin.calibration.simulate import simulate_log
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
        """True when the calibration converged, is consistent and every estimated parameter is
        observable (``status`` is OK).

        Examples
        --------
        >>> from types import SimpleNamespace
        >>> Calibration.ok.fget(SimpleNamespace(status=Status.OK))
        True
        """
        return self.status == Status.OK

    @property
    def reason(self) -> str:
        """Why the calibration is not ok, in words (empty when it is), with the verdict's detail.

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
    def parameter_covariance(self):
        """The calibrated design's parameter covariance (rad^2): the estimated parameters and
        the nuisance ones (held as too weakly determined, spread ``prior_sigma``), in the chart
        about the calibrated design; ``cal.design.covariance``, kept by its TOML file.

        Examples
        --------
        >>> from types import SimpleNamespace
        >>> from spmkin import Design
        >>> Calibration.parameter_covariance.fget(SimpleNamespace(
        ...     design=Design.preset("haptic"))) is None
        True
        """
        return self.design.covariance

    @property
    def correlation(self) -> np.ndarray:
        """The correlation matrix of the estimated parameters (their covariance scaled to a unit
        diagonal).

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
        >>> from spmkin import Design
        >>> from spmkin.calibration.solve import Problem, calibrate, evaluate, information
        >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
        >>> from spmkin.sensors import ALL_SENSORS
        >>> from spmkin.calibration.simulate import perturbed, simulate_log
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
            diff = float(wrap(est - t)) if c < 9 else est - t
            out[name] = (t, diff, diff / math.sqrt(self.covariance[i, i]))
        return out


def truth_coordinates(cal: Calibration, truth: Design) -> np.ndarray:
    """Chart coordinates (30,) of ``truth`` in the gauge of ``cal`` (see
    :meth:`Calibration.compare`).

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.calibration.solve import Problem, calibrate, evaluate, information
    >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
    >>> from spmkin.sensors import ALL_SENSORS
    >>> from spmkin.calibration.simulate import perturbed, simulate_log
    >>> nominal = Design.preset("haptic")
    >>> device = perturbed(nominal, math.radians(0.3), seed=1)
    >>> log = simulate_log(device.design, 8, math.radians(0.01), seed=2,
    ...                    sensors=("theta1A", "theta1B", "theta1C", "theta2A", "theta3A"))
    >>> cal = calibrate(nominal, log.readings, math.radians(0.01), params="offsets")
    >>> x = truth_coordinates(cal, device.design)
    >>> x.shape, bool(np.all(np.isfinite(x)))
    ((30,), True)
    """
    from scipy.optimize import least_squares  # loaded on first use (start-up time)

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



def parameter_table(chart: Chart, names: Sequence[str], x: np.ndarray, held: dict[str, str],
                    free: list[int], cov: np.ndarray,
                    prior_sigma: float | None) -> tuple[ParameterRow, ...]:
    """The rows of every requested parameter: estimated (with its 1-sigma from ``cov``), held
    as a nuisance of spread ``prior_sigma``, or held with its reason.

    Examples
    --------
    >>> from spmkin import Design
    >>> chart = Chart(Design.preset("haptic"))
    >>> rows = parameter_table(chart, ["offset_theta1A", "offset_theta3A"], np.array([2e-3, 0]),
    ...                        {"offset_theta3A": "not seen"}, [0], np.array([[1e-8]]), None)
    >>> [(r.name, round(r.change_sigmas, 6), r.held) for r in rows]
    [('offset_theta1A', 20.0, ''), ('offset_theta3A', nan, 'not seen')]
    """
    from .identifiability import WEAK

    sig_free = {names[i]: math.sqrt(cov[q, q]) for q, i in enumerate(free)}
    table = []
    for i, nm in enumerate(names):
        nom = chart.nominal_value(nm)
        est = nom + x[i]
        if nm in held and prior_sigma and held[nm].startswith(WEAK):
            table.append(ParameterRow(nm, nom, nom, float(prior_sigma), 0.0, held[nm] +
                                      "; a nuisance of spread prior_sigma"))
        elif nm in held:
            table.append(ParameterRow(nm, nom, nom, math.nan, math.nan, held[nm]))
        else:
            s = sig_free[nm]
            table.append(ParameterRow(nm, nom, float(est), s, float(x[i] / s), ""))
    return tuple(table)


def design_covariance(names: Sequence[str], free: list[int], weak: list[int], cov: np.ndarray,
                      leak: np.ndarray, prior_sigma: float | None) -> ParameterCovariance | None:
    """The joint covariance of the estimated parameters and the nuisances (the weakly
    determined, with a prior) that the calibrated design carries; None when there is none or
    it is not finite.

    Examples
    --------
    >>> pc = design_covariance(["a", "b"], [0], [1], np.array([[2.0]]), np.array([[-0.5]]), 1.0)
    >>> pc.names, pc.array.tolist()
    (('a', 'b'), [[2.0, -0.5], [-0.5, 1.0]])
    """
    pc_names = [names[i] for i in free] + ([names[i] for i in weak] if prior_sigma else [])
    full_cov = np.zeros((len(pc_names), len(pc_names)))
    nf = len(free)
    full_cov[:nf, :nf] = cov
    if prior_sigma and weak:
        full_cov[:nf, nf:] = prior_sigma ** 2 * leak
        full_cov[nf:, :nf] = full_cov[:nf, nf:].T
        full_cov[nf:, nf:] = prior_sigma ** 2 * np.eye(len(weak))
    full_cov = 0.5 * (full_cov + full_cov.T)
    return ParameterCovariance(tuple(pc_names), tuple(map(tuple, full_cov))) \
        if pc_names and np.all(np.isfinite(full_cov)) else None


def status_of(converged: bool, inconsistent: bool, undetermined: bool) -> Status:
    """The status of a fit: not converged, else inconsistent (fails its goodness-of-fit
    test), else unobservable (a weak parameter without a prior), else OK.

    Examples
    --------
    >>> status_of(True, False, True).name
    'UNOBSERVABLE'
    """
    if not converged:
        return Status.NOT_CONVERGED
    if inconsistent:
        return Status.INCONSISTENT
    if undetermined:
        return Status.UNOBSERVABLE
    return Status.OK


def rms_by_sensor(residuals: np.ndarray, poses: np.ndarray,
                  sensors: tuple[str, ...]) -> dict[str, float]:
    """The RMS of each sensor's residuals (columns of ``residuals``) over ``poses``.

    Examples
    --------
    >>> rms_by_sensor(np.array([[3.0], [4.0], [np.nan]]), np.array([0, 1]), ("theta1A",))
    {'theta1A': 3.5355339059327378}
    """
    return {s: float(np.sqrt(np.mean(residuals[poses, q] ** 2)))
            for q, s in enumerate(sensors)}
