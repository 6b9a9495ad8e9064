"""Accuracy study (paper section 4.3, Fig. 5): estimators under normal sensor noise near the
central singularity.

n orientations at the central position with phi uniform in [phi_min, phi_max]; each sensor
reads its joint angle plus independent normal noise; the error of an estimator is its
self-rotation error ``|wrap(phi_est - phi_true)|`` and its geodesic angle to the true pose.

The self-rotation is the ZXZ Euler angle phi, the paper's measure, wherever the central
position is away from the Euler angles' own singularity (``theta`` = 0 or 180 deg). Where it
is not (a coaxial design such as ``orbita3d``, whose symmetry axis is the base z axis), phi and
psi are not defined separately and the ZXZ phi error would mean nothing: the study then
measures the self-rotation as the twist of the platform about the design's symmetry axis
(:func:`spmkin.unwrap.twist_angle`), and says so (``AccuracyResult.phi_metric``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..design import Design
from ..errors import InputError, UnreachableError
from ..inverse import inverse_kinematics
from ..rotations import euler_from_rotation, geodesic_angle, wrap_angle
from ..sensors import ALL_SENSORS
from .estimators import ALL_PASSIVE_ESTIMATORS, FK3, Estimator, estimate

DEG = math.pi / 180.0
#: The two measures of the self-rotation error (see the module docstring).
ZXZ_PHI = "ZXZ phi"
TWIST = "twist about the symmetry axis"


def phi_metric(design: Design) -> str:
    """The self-rotation measure of the accuracy study on ``design``.

    Examples
    --------
    >>> phi_metric(Design.preset("haptic")), phi_metric(Design.preset("orbita3d"))
    ('ZXZ phi', 'twist about the symmetry axis')
    """
    zc = design.symmetry_axis
    return TWIST if abs(float(zc[2])) > math.cos(1e-3) else ZXZ_PHI


@dataclass
class EstimatorErrors:
    """Per-sample errors (rad) of one estimator; NaN where it gave no orientation.

    Examples
    --------
    >>> err = run_accuracy(Design.preset("haptic"), n=20, seed=1).errors["theta3A"]
    >>> err.estimator.key, err.phi_error.shape, bool(err.ok.all())
    ('theta3A', (20,), True)
    """

    estimator: Estimator
    phi_error: np.ndarray
    geodesic_error: np.ndarray
    ok: np.ndarray

    def summary(self, threshold: float = 0.1 * DEG) -> dict:
        """The estimator's key, label, failures and :func:`error_stats` of both metrics.

        Examples
        --------
        >>> err = run_accuracy(Design.preset("haptic"), n=20, seed=1).errors["fk3"]
        >>> s = err.summary()
        >>> s["estimator"], s["n"], s["failures"], "geodesic_p90_deg" in s
        ('fk3', 20, 0, True)
        """
        return {
            "estimator": self.estimator.key,
            "label": self.estimator.label,
            "n": int(self.ok.size),
            "failures": int((~self.ok).sum()),
            **{f"phi_{k}": v for k, v in error_stats(self.phi_error, threshold).items()},
            **{f"geodesic_{k}": v
               for k, v in error_stats(self.geodesic_error, threshold).items()},
        }


def error_stats(errors: np.ndarray, threshold: float) -> dict:
    """p50, p90 (deg, quantiles of the empirical CDF) and the fraction below ``threshold``; a
    failure counts as an infinite error.

    Examples
    --------
    >>> s = error_stats(np.radians([0.05, 0.05, 0.2, np.nan]), 0.1 * DEG)
    >>> round(s["p50_deg"], 6), s["frac_below"], s["rms_deg"]
    (0.05, 0.5, inf)
    """
    e = np.where(np.isfinite(errors), errors, np.inf)
    return {
        "p50_deg": float(np.degrees(np.percentile(e, 50, method="inverted_cdf"))),
        "p90_deg": float(np.degrees(np.percentile(e, 90, method="inverted_cdf"))),
        "rms_deg": float(np.degrees(np.sqrt(np.mean(e**2)))),
        "frac_below": float(np.mean(e < threshold)),
    }


def empirical_cdf(errors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted finite errors and their cumulative fraction of all samples (failures never
    arrive, so the curve ends below 1 when some failed).

    Examples
    --------
    >>> x, y = empirical_cdf(np.array([0.3, 0.1, np.nan, 0.2]))
    >>> x.tolist(), y.tolist()
    ([0.1, 0.2, 0.3], [0.25, 0.5, 0.75])
    """
    e = np.sort(errors[np.isfinite(errors)])
    return e, np.arange(1, e.size + 1) / errors.size


@dataclass
class AccuracyResult:
    """One accuracy study: the true self-rotations and each estimator's errors, by key.

    Examples
    --------
    >>> acc = run_accuracy(Design.preset("haptic"), n=20, seed=2)
    >>> acc.n, acc.phi_true.shape, list(acc.errors)[:3]
    (20, (20,), ['fk3', 'theta2A', 'theta2B'])
    """

    design: Design
    seed: int
    n: int
    sigma: float
    phi_range: tuple[float, float]
    phi_true: np.ndarray
    errors: dict[str, EstimatorErrors] = field(default_factory=dict)
    #: how the self-rotation error is measured: :data:`ZXZ_PHI` or :data:`TWIST`
    phi_metric: str = "ZXZ phi"

    def table(self) -> list[dict]:
        """:meth:`EstimatorErrors.summary` of every estimator, in order.

        Examples
        --------
        >>> rows = run_accuracy(Design.preset("haptic"), n=20).table()
        >>> len(rows), rows[0]["label"]
        (7, '3 sensors (FKM, nearest mode)')
        """
        return [e.summary() for e in self.errors.values()]


def noisy_readings(design: Design, R: np.ndarray, sigma: float, rng: np.random.Generator,
                   sensors=ALL_SENSORS) -> dict[str, np.ndarray]:
    """Joint readings of poses R (n, 3, 3): exact angles plus N(0, sigma^2) noise (rad).

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> z = noisy_readings(d, d.central_rotation(np.array([0.8, 0.9])), 0.0,
    ...                    np.random.default_rng(0))
    >>> len(z), z["theta3A"].shape
    (9, (2,))
    """
    ik = inverse_kinematics(design, R)
    if not ik.ok.all():
        bad = int(np.flatnonzero(~ik.ok)[0])
        raise UnreachableError(f"pose {bad} of the study is unreachable: {ik.reason[bad]}")
    joints = ik.joints
    noise = rng.normal(scale=sigma, size=joints.shape) if sigma > 0 else 0.0
    noisy = wrap_angle(joints + noise)
    return {name: noisy[:, i] for i, name in enumerate(ALL_SENSORS) if name in sensors}


def run_accuracy(design: Design, n: int = 1000, sigma: float = 0.04 * DEG, seed: int = 0,
                 phi_range: tuple[float, float] = (40 * DEG, 60 * DEG),
                 estimators: tuple[Estimator, ...] = (FK3,) + ALL_PASSIVE_ESTIMATORS,
                 extra=None) -> AccuracyResult:
    """Run the accuracy study; ``extra(design, readings, R_true, sigma) -> {key: (label, R,
    ok)}`` adds estimators defined elsewhere (e.g. the fusion estimators).

    Examples
    --------
    >>> acc = run_accuracy(Design.preset("haptic"), n=30, sigma=0.0, seed=3)
    >>> bool(np.nanmax(acc.errors["theta3A"].geodesic_error) < 1e-9)
    True
    """
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"Expected n >= 1 samples, got {n!r}")
    if not (np.isfinite(sigma) and sigma >= 0):
        raise InputError(f"Expected sigma >= 0 (rad), got {sigma!r}")
    rng = np.random.default_rng(seed)
    phi = rng.uniform(*phi_range, size=n)
    R = design.central_rotation(phi)
    readings = noisy_readings(design, R, sigma, rng)

    metric = phi_metric(design)
    result = AccuracyResult(design, seed, n, sigma, phi_range, phi, phi_metric=metric)
    axis = design.symmetry_axis if metric == TWIST else None
    for est in estimators:
        R_est, ok = estimate(design, est, readings, R, sigma)
        result.errors[est.key] = _errors(est, R_est, ok, R, phi, axis)
    if extra is not None:
        for key, (label, R_est, ok) in extra(design, readings, R, sigma).items():
            result.errors[key] = _errors(Estimator(key, label), R_est, ok, R, phi, axis)
    return result


def self_rotation(R: np.ndarray, axis=None) -> np.ndarray:
    """The self-rotation of orientations ``R`` (..., 3, 3): the ZXZ phi, or with ``axis`` the
    twist about it (rad).

    Examples
    --------
    >>> d = Design.preset("orbita3d")
    >>> round(float(self_rotation(d.central_rotation(0.3), d.symmetry_axis)), 12)
    0.3
    """
    if axis is None:
        return euler_from_rotation(R)[..., 2]
    from ..unwrap import twist_angle

    return twist_angle(R, axis)


def _errors(est: Estimator, R_est, ok, R_true, phi_true, axis=None) -> EstimatorErrors:
    phi_err = np.full(ok.shape, np.nan)
    geo = np.full(ok.shape, np.nan)
    if ok.any():
        phi_est = self_rotation(R_est[ok], axis)
        ref = phi_true[ok] if axis is None else self_rotation(R_true[ok], axis)
        phi_err[ok] = np.abs(wrap_angle(phi_est - ref))
        geo[ok] = geodesic_angle(R_est[ok], R_true[ok])
    return EstimatorErrors(est, phi_err, geo, ok)
