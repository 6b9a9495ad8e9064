"""The chi-square rules of a calibration: which poses the fit drops as outliers, and whether
the model explains the poses it keeps.

A pose's chi-square ``c2_i = sum_j r_ij^2`` (normalised residuals) has ``dof = m - 3``
degrees of freedom (``m`` readings, plus 3 with a reference orientation); it fails its test
when ``c2_i > chi2.isf(outlier_p, dof)``.

*The outlier rule* (:func:`robust_fit`). A first pass with the Huber loss (iteratively
reweighted, at most 25 iterations to a tolerance of 1e-6: it only has to come close enough to
tell the outliers), then up to three rounds: the poses that fail their test are dropped and the
fit is repeated with the plain quadratic loss. When the bulk of the log fits (the median pose
chi-square below the 3/4 quantile of its distribution, ``chi2.ppf(0.75, dof)``) the failing
poses are gross outliers, dropped up to half of the log; otherwise the model does not explain
the log and at most ``max_outliers`` of it may be dropped (more fail: none is dropped, and the
misfit is reported).

*The goodness of fit* (:func:`goodness_of_fit`), judged at the final solution: more than
``max_outliers`` of the poses kept fail their test, or their total chi-square exceeds its
``1 - outlier_p`` quantile (``dof`` per pose less the estimated parameters), and the model
does not explain the log (the fit is ``INCONSISTENT``). A total below its ``outlier_p``
quantile is a warning: the sigma given overstates the noise.

Examples
--------
>>> goodness_of_fit(np.ones(100), 1, 2, 1e-4, 0.1, "")
('', [])
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.stats import chi2 as chi2_dist

from ..errors import InputError
from .problem import Problem, evaluate
from .solver import gauss_newton


class Fit(NamedTuple):
    """The fit after the outlier rounds: parameters ``x`` (selected), orientations ``R``
    (n, 3, 3), the poses kept (``active``) and dropped (``outliers``, sorted), the iterations,
    whether the last fit converged, and the misfit of the last round ("" unless too many poses
    failed to drop any)."""

    x: np.ndarray
    R: np.ndarray
    active: np.ndarray
    outliers: np.ndarray
    iterations: int
    converged: bool
    misfit: str


def misfit_text(c2: np.ndarray, thresh: float, dof: int) -> str:
    """The goodness-of-fit failure in words.

    Examples
    --------
    >>> misfit_text(np.array([1.0, 30.0]), 10.0, 1)[:30]
    '1 of 2 poses (50 %) fail the c'
    """
    bad = c2 > thresh
    return (f"{int(bad.sum())} of {len(c2)} poses ({100 * bad.mean():.0f} %) fail the "
            f"chi-square test (mean chi-square / dof {np.mean(c2) / dof:.3g}): the model does "
            "not explain this log (calibrate more parameters?)")


def robust_fit(prob: Problem, R0: np.ndarray, poses: np.ndarray, free: np.ndarray,
               huber: float | None, outlier_p: float, max_outliers: float,
               max_iterations: int, need: int) -> Fit:
    """The robust first pass from ``x = 0`` and ``R0`` over ``poses``, then the outlier rounds
    (see the module docstring); ``need`` is the fewest poses the parameters need.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.calibration.simulate import simulate_log
    >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
    >>> from spmkin.sensors import ALL_SENSORS
    >>> d = Design.preset("haptic")
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> log = simulate_log(d, 12, 1e-4, seed=0, sensors=sensors)
    >>> z = np.stack([log.readings[s] for s in sensors], axis=1)
    >>> z[5, 3] += 0.05  # a gross error on one pose
    >>> sel = np.array([ALL_PARAMETERS.index(f"offset_{s}") for s in sensors])
    >>> idx = np.array([ALL_SENSORS.index(s) for s in sensors])
    >>> prob = Problem(Chart(d), sel, sensors, idx, np.ones(4), np.full(4, 1e-4), z, None, 1.0)
    >>> fit = robust_fit(prob, log.R, np.arange(12), np.arange(4), 3.0, 1e-4, 0.1, 100, 5)
    >>> fit.outliers.tolist(), fit.converged
    ([5], True)
    """
    dof = prob.rows - 3
    thresh = float(chi2_dist.isf(outlier_p, dof))
    x, R = np.zeros(len(prob.sel)), R0.copy()
    outliers = np.zeros(0, dtype=np.int64)
    active = poses.copy()
    # the robust (IRLS) pass only has to come close enough to tell the outliers
    x, R, iterations, converged = gauss_newton(prob, x, R, active, free, huber,
                                               min(max_iterations, 25), tol=1e-6)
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
        x, R, it, converged = gauss_newton(prob, x, R, active, free, None, max_iterations)
        iterations += it
    return Fit(x, R, active, np.sort(outliers), iterations, converged, misfit)


def goodness_of_fit(c2: np.ndarray, dof: int, estimated: int, outlier_p: float,
                    max_outliers: float, misfit: str) -> tuple[str, list[str]]:
    """The verdict on the poses kept (``""`` when the model explains them) and the warnings:
    the robust fit's ``misfit`` when no pose was dropped for it, too small a chi-square.

    ``c2``: the chi-square of each pose kept; ``estimated``: the number of parameters
    estimated.

    Examples
    --------
    >>> verdict, _ = goodness_of_fit(np.full(100, 40.0), 1, 2, 1e-4, 0.1, "")
    >>> verdict[:32]
    '100 of 100 poses (100 %) fail th'
    >>> goodness_of_fit(np.full(100, 1e-3), 1, 2, 1e-4, 0.1, "")[1][0][:22]
    'chi-square / dof = 0.0'
    """
    thresh = float(chi2_dist.isf(outlier_p, dof))
    total_dof = max(dof * len(c2) - estimated, 1)
    total = float(np.sum(c2))
    limit = float(chi2_dist.isf(outlier_p, total_dof))
    warnings = []
    verdict = ""
    if np.mean(c2 > thresh) > max_outliers or total > limit:
        verdict = (misfit_text(c2, thresh, dof) + f"; total chi-square {total:.4g} on "
                   f"{total_dof} dof (limit {limit:.4g}); the 1-sigmas assume the model is "
                   "right and are not trustworthy")
    elif misfit:
        warnings.append(f"the robust fit: {misfit}; no pose dropped")
    # too small a chi-square: the sigma given overstates the noise (the 1-sigmas with it)
    if not verdict and total < float(chi2_dist.ppf(outlier_p, total_dof)):
        ratio = total / total_dof
        warnings.append(f"chi-square / dof = {ratio:.3g} is below its {outlier_p:g} quantile: "
                        f"the readings' noise is about {math.sqrt(ratio):.3g} x the sigma given "
                        "(sigma overstated?), and the 1-sigmas are that much too large")
    return verdict, warnings
