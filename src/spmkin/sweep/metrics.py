"""The metrics of one design over a task workspace (pure and deterministic: the same row
whatever the machine, the worker or the order the tasks run in).

The error metrics of an estimator (``cf_`` the closed form with the fourth sensor, ``mle_``
the maximum-likelihood fusion) are over every noisy sample of the reachable task workspace:

- ``*_flagged_fraction``: the fraction of samples whose status is not ok (ill-posed,
  near-singular, uncertain, inconsistent, out-of-limits, unreachable, ... : every verdict
  but ok); ``cf_ill_posed_fraction`` is the ill-posed part of it;
- ``*_p50_deg``, ``*_p90_deg``: percentiles (the sample's own value, ``inverted_cdf``) of
  the orientation error, a flagged sample counting as an infinite error. So the p90 is
  finite exactly when at most 10 % of the samples are flagged (at most ``floor(n / 10)`` of
  ``n``), and then it bounds the error of 90 % of all samples, flagged ones included;
  it is ``inf`` when more than 10 % are flagged (the flagged fraction says how many).

A design's work skips what the sweep itself guarantees, with the same floats as the general
functions (tests/test_sweep_exact.py): the task orientations are built once per sweep and
central axis, the velocity measures come from :func:`dexterity` (the formulas of
``velocity_analysis`` without its checks, one SVD call), the percentiles from one partial
sort, the MLE from its plan run straight on the finite readings of a design without a
reading model.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .._kernels.rotations import geodesic
from ..design.parts import cross3
from ..design.value import intermediate_axes_unchecked
from ..errors import DesignError, InputError
from ..fusion.mle import (
    AMBIGUITY,
    MAX_ITERATIONS,
    P_VALUE,
    SEPARATION,
    estimate,
    plan_for,
    run_plan,
)
from ..inverse import inverse_kinematics
from ..redundant import forward_kinematics_redundant
from ..rotations import rotation_from_euler, rotation_from_rotvec, wrap_angle
from ..sensors import ACTUATED, ALL_SENSORS
from ..status import Status
from .grid import DesignPoint

DEG = math.pi / 180.0


@dataclass(frozen=True)
class SweepSpec:
    """What every design is evaluated on.

    Examples
    --------
    >>> spec = SweepSpec(sensors=("theta3A",), samples=10, mle=False)
    >>> spec.cone_deg, spec.sigma_deg, solves_per_design(spec)
    (26.0, 0.04, 10)
    >>> SweepSpec(samples=0)
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: samples: expected an integer >= 1, got 0
    """

    sensors: tuple[str, ...] = ("theta2A", "theta3A")
    cone_deg: float = 26.0
    phi_deg: tuple[float, float] = (40.0, 60.0)
    samples: int = 100  # orientations of the task workspace
    draws: int = 1  # noise draws per orientation
    sigma_deg: float = 0.04
    seed: int = 0
    mle: bool = True

    def __post_init__(self):
        # bad settings would give NaN metrics (no sample) or a traceback deep in a task
        if not self.sensors or any(s not in ALL_SENSORS[3:] for s in self.sensors):
            raise InputError(f"sensors: expected passive joint names "
                             f"({', '.join(ALL_SENSORS[3:])}), got {list(self.sensors)}")
        for name in ("samples", "draws"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InputError(f"{name}: expected an integer >= 1, got {v!r}")
        if not (math.isfinite(self.sigma_deg) and self.sigma_deg > 0):
            raise InputError(f"sigma_deg: expected a number > 0, got {self.sigma_deg!r}")
        if not (math.isfinite(self.cone_deg) and 0 <= self.cone_deg <= 180):
            raise InputError(f"cone_deg: expected 0 to 180 (deg), got {self.cone_deg!r}")
        lo, hi = self.phi_deg
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise InputError(f"phi_deg: expected finite (lo, hi) with lo <= hi, got "
                             f"{self.phi_deg!r}")


def task_orientations(design, spec: SweepSpec) -> np.ndarray:
    """(samples, 3, 3): platform z axis uniform on the cap of half-angle ``cone_deg`` about
    the design's central axis, self-rotation uniform in ``phi_deg``. The same draws for every
    design of a sweep (seeded by the sweep's seed only).

    Examples
    --------
    >>> from spmkin import Design
    >>> R = task_orientations(Design.preset("haptic"), SweepSpec(samples=4))
    >>> R.shape, bool(np.allclose(R @ R.transpose(0, 2, 1), np.eye(3)))
    ((4, 3, 3), True)
    """
    return _orientations(spec, _axis_key(design)).copy()


def _axis_key(design) -> tuple[float, float, float]:
    """The design's central axis ``z_c`` as a hashable key of :func:`_orientations`."""
    zc = design.symmetry_axis
    return (float(zc[0]), float(zc[1]), float(zc[2]))


@lru_cache(maxsize=64)
def _orientations(spec: SweepSpec, zc: tuple[float, float, float]) -> np.ndarray:
    """:func:`task_orientations` about the axis ``zc``, built once per sweep and axis (the
    designs of a grid share one or two axes) and read-only."""
    tilt, azimuth, phi = _workspace_draws(spec)
    theta_c = math.acos(float(np.clip(zc[2], -1, 1)))
    psi_c = math.atan2(zc[0], -zc[1]) if theta_c > 0 else 0.0
    Rc = rotation_from_euler(psi_c, theta_c, phi)
    # tilt about a horizontal axis of the central frame, at the drawn azimuth
    e1 = Rc[:, :, 0]
    e2 = Rc[:, :, 1]
    axis = np.cos(azimuth)[:, None] * e1 + np.sin(azimuth)[:, None] * e2
    R = rotation_from_rotvec(axis * tilt[:, None]) @ Rc
    R.setflags(write=False)
    return R


@lru_cache(maxsize=8)
def _workspace_draws(spec: SweepSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tilts, azimuths and self-rotations (rad) of :func:`task_orientations`, drawn once
    per sweep (read-only: they are shared by every design of the sweep)."""
    rng = np.random.default_rng([spec.seed, 1])
    n = spec.samples
    cos_t = rng.uniform(math.cos(spec.cone_deg * DEG), 1.0, n)
    tilt = np.arccos(cos_t)
    azimuth = rng.uniform(-math.pi, math.pi, n)
    phi = rng.uniform(spec.phi_deg[0] * DEG, spec.phi_deg[1] * DEG, n)
    for a in (tilt, azimuth, phi):
        a.setflags(write=False)
    return tilt, azimuth, phi


def evaluate_design(point: DesignPoint, spec: SweepSpec) -> list[dict]:
    """One row per sensor of ``spec.sensors`` for this design.

    Examples
    --------
    >>> from spmkin.sweep import design_grid
    >>> eye = design_grid([90.0], [90.0], [54.7356103172], [90.0])[0]
    >>> (row,) = evaluate_design(eye, SweepSpec(sensors=("theta3A",), samples=10, mle=False))
    >>> row["sensor"], row["reachable_fraction"]
    ('theta3A', 1.0)
    >>> row["cf_flagged_fraction"] >= row["cf_ill_posed_fraction"]  # ill-posed is one flag
    True
    """
    try:
        design = point.design()
    except DesignError:  # a geometry whose legs cannot close anywhere: nothing is reachable
        design = None
    if design is not None:
        R = task_orientations(design, spec)
        ik = inverse_kinematics(design, R)
        ok = ik.ok
    else:
        R = np.broadcast_to(np.eye(3), (spec.samples, 3, 3))
        ok = np.zeros(spec.samples, bool)
    n_ok = int(np.count_nonzero(ok))
    base = {"key": point.key, "alpha1_deg": point.alpha1_deg, "alpha2_deg": point.alpha2_deg,
            "beta_deg": point.beta_deg, "eta0_deg": point.eta0_deg,
            "gamma_deg": math.nan if point.gamma_deg is None else point.gamma_deg,
            "sigma0_deg": math.nan if point.sigma0_deg is None else point.sigma0_deg,
            "legs": ";".join(f"{n}={v:g}" for n, v in point.legs_deg),
            "working_mode": "".join("+" if s > 0 else "-" for s in point.working_mode),
            "samples": int(R.shape[0]), "reachable_fraction": n_ok / ok.size}
    if n_ok:
        assert design is not None  # without a design ``ok`` is all False
        every = n_ok == ok.size
        R_ok = R if every else R[ok]
        joints = ik.joints if every else ik.joints[ok]
        # one pass over the reachable poses gives every measure below
        eta, eta_A, det, serial = dexterity(design, R_ok, joints[:, :3])
        # a sign change of det(A) inside the workspace means a parallel singularity crossed
        crossed = bool((det > 0).any() and (det < 0).any())
        base |= {"eta_min": float(eta.min()), "eta_mean": float(eta.mean()),
                 "eta_p10": float(np.percentile(eta, 10)), "eta_max": float(eta.max()),
                 "parallel_closest": 0.0 if crossed else float(eta_A.min()),
                 "parallel_crossed": crossed,
                 "serial_closest": float(serial.min())}
    else:
        base |= {k: math.nan for k in ("eta_min", "eta_mean", "eta_p10", "eta_max",
                                       "parallel_closest", "serial_closest")}
        base["parallel_crossed"] = False
    rows = []
    sigma = spec.sigma_deg * DEG
    noisy = None
    if n_ok:
        rng = np.random.default_rng([spec.seed, 2, zlib.crc32(point.key.encode())])
        reps = spec.draws
        joints_r = joints if reps == 1 else np.repeat(joints, reps, axis=0)
        R_r = R_ok if reps == 1 else np.repeat(R_ok, reps, axis=0)
        noisy = _wrap(joints_r + rng.normal(scale=sigma, size=joints_r.shape))
        theta1 = np.ascontiguousarray(noisy[:, :3])
    for sensor in spec.sensors:
        row = dict(base, sensor=sensor)
        if noisy is None:
            row |= {k: math.nan for k in ("cf_p50_deg", "cf_p90_deg", "cf_ill_posed_fraction",
                                          "mle_p50_deg", "mle_p90_deg", "cf_flagged_fraction",
                                          "mle_flagged_fraction")}
            rows.append(row)
            continue
        assert design is not None  # ``noisy`` is only drawn when some pose was reachable
        col = ALL_SENSORS.index(sensor)
        cf = forward_kinematics_redundant(design, theta1, sensor, noisy[:, col], sigma=sigma)
        cf_ok = cf.ok
        cf_p50, cf_p90 = _q(_errors(cf_ok, cf.R, R_r))
        row |= {"cf_p50_deg": cf_p50, "cf_p90_deg": cf_p90,
                "cf_ill_posed_fraction": _fraction(cf.status == Status.ILL_POSED),
                "cf_flagged_fraction": _fraction(~cf_ok)}
        if spec.mle:
            est_ok, est_R = _mle(design, noisy, ACTUATED + (sensor,), sigma)
            mle_p50, mle_p90 = _q(_errors(est_ok, est_R, R_r))
            row |= {"mle_p50_deg": mle_p50, "mle_p90_deg": mle_p90,
                    "mle_flagged_fraction": _fraction(~est_ok)}
        else:
            row |= {"mle_p50_deg": math.nan, "mle_p90_deg": math.nan,
                    "mle_flagged_fraction": math.nan}
        rows.append(row)
    return rows


def dexterity(design, R: np.ndarray, theta1: np.ndarray):
    """eta, eta_A, det(A) and the serial measure (n,) of reachable poses R (n, 3, 3) at their
    actuated angles theta1 (n, 3): the formulas of :class:`spmkin.jacobians.JacobianResult`
    (the same floats as ``velocity_analysis(design, R, theta1)``) without its checks and
    statuses, its two singular-value decompositions in one call.

    ``A`` has rows ``w_K x v_K``, ``b_K = (u_K x w_K) . v_K``; ``eta = 1 / cond(A / b)``
    (``0`` at a serial singularity, some ``b_K = 0``), ``eta_A = 1 / cond(A)``, the serial
    measure ``min_K |b_K| / (sin alpha1_K sin alpha2_K)``.

    Examples
    --------
    >>> from spmkin import Design, inverse_kinematics
    >>> from spmkin.jacobians import velocity_analysis
    >>> d = Design.preset("haptic")
    >>> R = d.central_rotation(np.radians([10.0, 30.0]))
    >>> t1 = inverse_kinematics(d, R).theta1
    >>> va = velocity_analysis(d, R, t1)
    >>> eta, eta_A, det, serial = dexterity(d, R, t1)
    >>> [bool(np.array_equal(x, y)) for x, y in
    ...  [(eta, va.eta), (eta_A, va.eta_A), (det, np.linalg.det(va.A)), (serial, va.serial)]]
    [True, True, True, True]
    """
    n = R.shape[0]
    w = intermediate_axes_unchecked(design, theta1)
    v = np.einsum("...ij,kj->...ki", R, design.platform_axes)
    u = np.broadcast_to(design.base_axes, (n, 3, 3))
    A = cross3(w, v)
    b = np.einsum("...ki,...ki->...k", cross3(u, w), v)
    at_serial = np.any(np.abs(b) < 1e-300, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        M = A / np.where(at_serial[..., None], 1.0, b)[..., :, None]
    inv = _inverse_condition(np.concatenate([M, A]))
    eta = np.where(at_serial & np.isfinite(inv[:n]), 0.0, inv[:n])
    sines = np.sin(design.alpha1_legs) * np.sin(design.alpha2_legs)
    return eta, inv[n:], np.linalg.det(A), np.min(np.abs(b) / sines, axis=-1)


def _inverse_condition(M: np.ndarray) -> np.ndarray:
    """1 / cond(M) (2-norm) per matrix, NaN for a matrix holding NaN (as the jacobians')."""
    out = np.full(M.shape[:-2], np.nan)
    finite = np.isfinite(M).all(axis=(-2, -1))
    if finite.any():
        s = np.linalg.svd(M if finite.all() else M[finite], compute_uv=False)
        with np.errstate(invalid="ignore", divide="ignore"):
            eta = s[..., -1] / s[..., 0]
        out[finite] = np.where(s[..., 0] > 0, eta, 0.0)
    return out


def _mle(design, noisy: np.ndarray, sensors: tuple[str, ...], sigma: float):
    """ok (n,) and R (n, 3, 3) of :func:`spmkin.estimate` with its default settings on the
    noisy joint angles ``noisy`` (n, 9) read by ``sensors``: the closed form of the fourth
    sensor as a start, else the mode that best fits every reading.

    A design of the grid has no reading model, limits or calibration covariance and the
    readings are finite, so the estimator's plan runs straight on the columns (what
    ``estimate`` does after its checks; the same R and statuses); any other design goes
    through :func:`spmkin.estimate` itself.
    """
    if design.has_sensor_model or design.limits is not None or design.covariance is not None:
        est = estimate(design, {s: noisy[:, ALL_SENSORS.index(s)] for s in sensors}, sigma)
        return est.ok, est.R
    plan = plan_for(design, sensors, sigma, p_value=P_VALUE, chi2_threshold=None,
                    ambiguity=AMBIGUITY, separation=SEPARATION, max_iterations=MAX_ITERATIONS)
    z = np.ascontiguousarray(noisy[:, [ALL_SENSORS.index(s) for s in plan.sensors]])
    R, _cov, _aux, status = run_plan(design, plan, z, None)
    return status == Status.OK, R


def _wrap(a: np.ndarray) -> np.ndarray:
    """:func:`spmkin.wrap_angle` of the noisy readings (finite: reachable joints plus noise),
    its checks run only if a value is not finite (then it raises as it would)."""
    if not np.isfinite(a).all():
        return wrap_angle(a)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def _fraction(mask: np.ndarray) -> float:
    """The fraction of True in a boolean array (the float ``mask.mean()`` gives)."""
    return float(np.count_nonzero(mask) / mask.size)


def _errors(ok: np.ndarray, R: np.ndarray, R_true: np.ndarray) -> np.ndarray:
    """The geodesic angle (rad) of each solved sample to the truth, ``inf`` where flagged.

    The solvers return proper rotations where ok and the truths are built as rotations, so
    the unchecked kernel of :func:`spmkin.geodesic_angle` is used (the same arithmetic)."""
    if ok.all():
        return geodesic(R, R_true)
    return np.where(ok, geodesic(np.where(ok[:, None, None], R, np.eye(3)), R_true), np.inf)


@lru_cache(maxsize=64)
def _ranks(n: int) -> tuple[int, int]:
    """The order statistics (0-based) that ``np.percentile(x, [50, 90], method=
    "inverted_cdf")`` returns for ``n`` values: it always picks one of the sorted values,
    whose rank depends on ``n`` only."""
    k = np.percentile(np.arange(n, dtype=float), [50, 90], method="inverted_cdf")
    return int(k[0]), int(k[1])


def _q(err: np.ndarray) -> tuple[float, float]:
    """The p50 and p90 (deg) of the errors, each the sample's own value (``inverted_cdf``),
    by one partial sort.

    Examples
    --------
    >>> err = np.random.default_rng(0).exponential(size=37)
    >>> err[:5] = np.inf
    >>> _q(err) == tuple(np.degrees(np.percentile(err, [50, 90], method="inverted_cdf")))
    True
    """
    if np.isnan(err).any():  # NaN sorts last in a partition but wins in np.percentile
        p50, p90 = np.degrees(np.percentile(err, [50, 90], method="inverted_cdf"))
        return float(p50), float(p90)
    k = _ranks(err.size)
    part = np.partition(err, k)
    return float(np.degrees(part[k[0]])), float(np.degrees(part[k[1]]))


def solves_per_design(spec: SweepSpec) -> int:
    """Forward-kinematics solves one design costs (closed form + MLE per sensor and draw).

    Examples
    --------
    >>> solves_per_design(SweepSpec(sensors=("theta2A", "theta3A"), samples=100, draws=2))
    800
    """
    return spec.samples * spec.draws * len(spec.sensors) * (2 if spec.mle else 1)
