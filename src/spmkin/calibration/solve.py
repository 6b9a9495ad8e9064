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
``S_ff^-1`` over the estimated parameters ``f`` at the solution (sigma taken as given, not
rescaled), plus, for the parameters ``h`` held as too weakly determined, their leak as a
nuisance of spread ``prior_sigma`` (a consider covariance): ``S_ff^-1 S_fh P S_hf S_ff^-1``,
``P = prior_sigma^2 I``, since their deviation from nominal biases the estimates by
``-S_ff^-1 S_fh dx_h``; without a prior such a fit is ``UNOBSERVABLE``, the parameters named.
The calibrated design carries the joint covariance of ``f`` and ``h``
(:class:`spmkin.design.ParameterCovariance`).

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
plain quadratic loss (up to three rounds). When the bulk of the log fits (the median pose
chi-square below the 3/4 quantile of its distribution) the failing poses are gross outliers,
dropped up to half of the log; otherwise at most ``max_outliers`` are. An encoder that turns
the other way than the nominal design is found at the start (each direction flipped while
that lowers the start's median chi-square tenfold). A total chi-square below its
``outlier_p`` quantile is a warning (sigma overstated, with the ratio).

The rooms: :mod:`.problem` (the problem, residuals and Jacobians), :mod:`.policy` (the log, the
reading directions, the starting orientations), :mod:`.identifiability` (held parameters, the
consider covariance, the spectrum), :mod:`.outliers` (the robust pass, the outlier rule, the
goodness of fit), :mod:`.solver` (Levenberg-Marquardt on the Schur complement),
:mod:`.result` (:class:`Calibration`, its table and status), :mod:`.checks` (the arguments);
this module holds :func:`calibrate`, which joins them: problem -> start -> held parameters ->
robust pass and outlier rounds -> covariance -> goodness of fit -> result.
"""


from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..boundary import as_sigma
from ..design import Design
from ..errors import InputError
from .checks import checked_reference, fit_options
from .identifiability import (
    NULL_TOLERANCE,
    WEAK,
    choose_held,
    consider_covariance,
    gauge_spans,
    held_parameters,
    spectrum,
)
from .model import resolve_parameters
from .outliers import goodness_of_fit, robust_fit
from .policy import directions_of_log, readings_matrix, starting_orientations
from .problem import Evaluation, Problem, build_problem, evaluate
from .result import (
    Calibration,
    Direction,
    ParameterRow,
    design_covariance,
    parameter_table,
    rms_by_sensor,
    status_of,
    truth_coordinates,
)
from .solver import information

__all__ = ["NULL_TOLERANCE", "PRIOR_SIGMA", "Calibration", "Direction", "Evaluation",
           "ParameterRow", "Problem", "calibrate", "choose_held", "evaluate", "gauge_spans",
           "information", "truth_coordinates"]

#: The default spread of a parameter held as too weakly determined (rad): a manufacturing
#: tolerance of 0.5 deg on every angle of the geometry and every sensor offset.
PRIOR_SIGMA = math.radians(0.5)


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
    >>> from spmkin.status import Status
    >>> Status(misfit.status).label, "not trustworthy" in misfit.table()
    ('inconsistent', True)
    """
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a Design, got {type(design).__name__}")
    opts = fit_options(huber, outlier_p, max_sigma, max_outliers, max_iterations, prior_sigma)
    sensors, z = readings_matrix(readings)
    ref, ref_sigma = checked_reference(reference, reference_sigma, sensors, len(z))
    sig = as_sigma(sigma, sensors)
    names, notes = resolve_parameters(params, sensors)
    if loss not in ("huber", "linear"):
        raise InputError(f"Expected loss as 'huber' or 'linear', got {loss!r}")
    # an encoder may turn the other way than the drawing says: part of the start
    start_design, flipped = directions_of_log(design, sensors, z, sig)
    notes.extend(flipped)
    prob = build_problem(start_design, names, sensors, z, sig, ref, ref_sigma)
    chart, n, m = prob.chart, len(z), len(sensors)

    # the start (the per-pose MLE with the nominal design) and what the log determines there
    R0, poses, no_start, ev0 = starting_orientations(prob, start_design)
    assert ev0.JR is not None and ev0.Jp is not None  # evaluated with jac=True
    held, free = held_parameters(chart, prob.sel, information(ev0.JR, ev0.Jp), names,
                                 opts.max_sigma)
    warnings = [f"{nm} is held at nominal: {why}" for nm, why in held.items()]

    # the robust pass, the outlier rounds and the plain refit
    fit = robust_fit(prob, R0, poses, np.array(free, dtype=np.int64),
                     opts.huber if loss == "huber" else None, opts.outlier_p,
                     opts.max_outliers, opts.max_iterations, prob.need)

    # the covariance at the solution, the weakly determined parameters as nuisances
    ev = evaluate(prob, fit.x, fit.R, fit.active)
    assert ev.JR is not None and ev.Jp is not None  # evaluated with jac=True
    S = information(ev.JR, ev.Jp)
    weak = [i for i, nm in enumerate(names) if held.get(nm, "").startswith(WEAK)]
    cov, leak, undetermined = consider_covariance(S, free, weak, names, opts.prior_sigma)

    # the residuals before and after, and the goodness of fit of the poses kept
    resid_before = np.full((n, m), np.nan)
    resid_before[poses] = ev0.r[:, :m] * sig
    chi2, resid_after = np.full(n, np.nan), np.full((n, m), np.nan)
    kept = np.concatenate([fit.active, fit.outliers]).astype(np.int64)
    ev_all = evaluate(prob, fit.x, fit.R, kept, jac=False)
    chi2[kept] = np.sum(ev_all.r ** 2, axis=1)
    resid_after[kept] = ev_all.r[:, :m] * sig
    orient = np.full((n, 3, 3), np.nan)
    orient[fit.active] = fit.R[fit.active]
    verdict, fit_warnings = goodness_of_fit(chi2[fit.active], prob.rows - 3, len(free),
                                            opts.outlier_p, opts.max_outliers, fit.misfit)
    warnings.extend(fit_warnings)
    status = status_of(fit.converged, bool(verdict), bool(undetermined))
    if not fit.converged:
        warnings.append("the fit did not converge in max_iterations")

    xfull = prob.full(fit.x)
    pcov = design_covariance(names, free, weak, cov, leak, opts.prior_sigma)
    calibrated = chart.design(xfull).replace(covariance=pcov)
    return Calibration(
        design=calibrated, nominal=design,
        parameters=parameter_table(chart, names, fit.x, held, free, cov, opts.prior_sigma),
        estimated=tuple(names[i] for i in free), covariance=cov, held=held,
        spectrum=spectrum(S, list(names), gauge_spans(chart, prob.sel, calibrated)),
        residuals_before=resid_before, residuals_after=resid_after,
        rms_before=rms_by_sensor(resid_before, poses, sensors),
        rms_after=rms_by_sensor(resid_after, fit.active, sensors), chi2=chi2,
        dof=prob.rows - 3, outliers=fit.outliers, no_start=no_start, orientations=orient,
        iterations=fit.iterations, status=int(status), sensors=sensors, sigma=sig,
        chart=chart, x=xfull, warnings=warnings, notes=notes, readings=z,
        verdict=verdict or undetermined)
