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

The rooms: :mod:`.problem` (the problem, residuals and Jacobians), :mod:`.solver`
(Levenberg-Marquardt on the Schur complement), :mod:`.identifiability` (held parameters and
the spectrum), :mod:`.result` (:class:`Calibration`), :mod:`.policy` (the log, the start,
the reading directions); this module holds :func:`calibrate`, which joins them.
"""


from __future__ import annotations

import math
from collections.abc import Mapping
from typing import cast

import numpy as np
from scipy.stats import chi2 as chi2_dist

from ..design import Design, ParameterCovariance
from ..errors import InputError
from ..fusion.bound import sigma_array
from ..rotations import as_rotation
from ..sensors import ALL_SENSORS
from ..status import Status
from .checks import count, real_in
from .identifiability import NULL_TOLERANCE, WEAK, choose_held, gauge_spans, spectrum
from .model import ALL_PARAMETERS, Chart, resolve_parameters
from .policy import misfit_text, reading_directions, readings_matrix, start_orientations
from .problem import Evaluation, Problem, evaluate
from .result import Calibration, Direction, ParameterRow, truth_coordinates
from .solver import gauss_newton, information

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
    sensors, z = readings_matrix(readings)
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
        design, flipped = reading_directions(design, sensors, z, sig)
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
        est, usable = start_orientations(design, sensors, z, sig)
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
    x, R, it, converged = gauss_newton(prob, x, R, active, free_arr, k,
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
            misfit = misfit_text(c2, thresh, dof)
            bad[:] = False
        if not bad.any() and _round > 0:
            break
        outliers = np.concatenate([outliers, active[bad]])
        active = active[~bad]
        if len(active) < need:
            raise InputError(f"readings: only {len(active)} pose(s) left after dropping "
                             f"{len(outliers)} outlier(s), expected at least {need}")
        x, R, it, converged = gauss_newton(prob, x, R, active, free_arr, None, max_iterations)
        iterations += it
    outliers = np.sort(outliers)

    # --- results
    ev = evaluate(prob, x, R, active)
    assert ev.JR is not None and ev.Jp is not None  # evaluated with jac=True
    S = information(ev.JR, ev.Jp)
    cov = np.linalg.inv(S[np.ix_(free, free)]) if free else np.zeros((0, 0))
    # the parameters held as too weakly determined: nuisance with the prior spread (their
    # deviation from nominal leaks into the estimates through S_fh), or UNOBSERVABLE
    weak = [i for i, nm in enumerate(names) if held.get(nm, "").startswith(WEAK)]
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
        verdict = (misfit_text(c2_active, thresh, dof) + f"; total chi-square "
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
        if nm in held and prior_sigma and held[nm].startswith(WEAK):
            table.append(ParameterRow(nm, nom, nom, float(prior_sigma), 0.0, held[nm] +
                                      "; a nuisance of spread prior_sigma"))
        elif nm in held:
            table.append(ParameterRow(nm, nom, nom, math.nan, math.nan, held[nm]))
        else:
            s = sig_free[nm]
            table.append(ParameterRow(nm, nom, float(est), s, float(x[i] / s), ""))
    directions = spectrum(S, list(names), gauge_spans(chart, sel, calibrated))
    if not converged:
        warnings.append("the fit did not converge in max_iterations")

    def rms(res, rows_):
        return {s: float(np.sqrt(np.mean(res[rows_, q] ** 2))) for q, s in enumerate(sensors)}

    return Calibration(
        design=calibrated, nominal=nominal, parameters=tuple(table),
        estimated=tuple(names[i] for i in free), covariance=cov, held=held, spectrum=directions,
        residuals_before=resid_before, residuals_after=resid_after,
        rms_before=rms(resid_before, poses), rms_after=rms(resid_after, active), chi2=chi2,
        dof=dof, outliers=outliers, no_start=no_start, orientations=orient,
        iterations=iterations, status=int(status), sensors=sensors, sigma=sig, chart=chart,
        x=xfull, warnings=warnings, notes=notes, readings=z, verdict=verdict)
