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
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .._kernels.rotations import geodesic
from ..errors import DesignError, InputError
from ..fusion.mle import estimate
from ..inverse import inverse_kinematics
from ..jacobians import velocity_analysis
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
    tilt, azimuth, phi = _workspace_draws(spec)
    zc = np.asarray(design.symmetry_axis)
    theta_c = math.acos(float(np.clip(zc[2], -1, 1)))
    psi_c = math.atan2(zc[0], -zc[1]) if theta_c > 0 else 0.0
    Rc = rotation_from_euler(psi_c, theta_c, phi)
    # tilt about a horizontal axis of the central frame, at the drawn azimuth
    e1 = Rc[:, :, 0]
    e2 = Rc[:, :, 1]
    axis = np.cos(azimuth)[:, None] * e1 + np.sin(azimuth)[:, None] * e2
    return rotation_from_rotvec(axis * tilt[:, None]) @ Rc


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
    base = {"key": point.key, "alpha1_deg": point.alpha1_deg, "alpha2_deg": point.alpha2_deg,
            "beta_deg": point.beta_deg, "eta0_deg": point.eta0_deg,
            "gamma_deg": math.nan if point.gamma_deg is None else point.gamma_deg,
            "sigma0_deg": math.nan if point.sigma0_deg is None else point.sigma0_deg,
            "legs": ";".join(f"{n}={v:g}" for n, v in point.legs_deg),
            "working_mode": "".join("+" if s > 0 else "-" for s in point.working_mode),
            "samples": int(R.shape[0]), "reachable_fraction": float(ok.mean())}
    R_ok = R[ok]
    if ok.any():
        assert design is not None  # without a design ``ok`` is all False
        # one velocity analysis of the reachable poses gives every measure below
        va = velocity_analysis(design, R_ok, ik.theta1[ok])
        eta = va.eta
        det = np.linalg.det(va.A)
        eta_A = va.eta_A
        # a sign change of det(A) inside the workspace means a parallel singularity crossed
        crossed = bool((det > 0).any() and (det < 0).any())
        base |= {"eta_min": float(eta.min()), "eta_mean": float(eta.mean()),
                 "eta_p10": float(np.percentile(eta, 10)), "eta_max": float(eta.max()),
                 "parallel_closest": 0.0 if crossed else float(eta_A.min()),
                 "parallel_crossed": crossed,
                 "serial_closest": float(va.serial.min())}
    else:
        base |= {k: math.nan for k in ("eta_min", "eta_mean", "eta_p10", "eta_max",
                                       "parallel_closest", "serial_closest")}
        base["parallel_crossed"] = False
    rows = []
    rng = np.random.default_rng([spec.seed, 2, zlib.crc32(point.key.encode())])
    sigma = spec.sigma_deg * DEG
    joints = ik.joints[ok] if design is not None else np.empty((0, 9))
    noisy = None
    if ok.any():
        reps = spec.draws
        joints_r = np.repeat(joints, reps, axis=0)
        R_r = np.repeat(R_ok, reps, axis=0)
        noisy = wrap_angle(joints_r + rng.normal(scale=sigma, size=joints_r.shape))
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
        cf = forward_kinematics_redundant(design, noisy[:, :3], sensor, noisy[:, col],
                                          sigma=sigma)
        err = _errors(cf.ok, cf.R, R_r)
        cf_p50, cf_p90 = _q(err)
        row |= {"cf_p50_deg": cf_p50, "cf_p90_deg": cf_p90,
                "cf_ill_posed_fraction": float((cf.status == Status.ILL_POSED).mean()),
                "cf_flagged_fraction": float((~cf.ok).mean())}
        if spec.mle:
            sensors = ACTUATED + (sensor,)
            # started from the closed form, else the mode that best fits every reading
            est = estimate(design, {s: noisy[:, ALL_SENSORS.index(s)] for s in sensors}, sigma)
            mle_p50, mle_p90 = _q(_errors(est.ok, est.R, R_r))
            row |= {"mle_p50_deg": mle_p50, "mle_p90_deg": mle_p90,
                    "mle_flagged_fraction": float((~est.ok).mean())}
        else:
            row |= {"mle_p50_deg": math.nan, "mle_p90_deg": math.nan,
                    "mle_flagged_fraction": math.nan}
        rows.append(row)
    return rows


def _errors(ok: np.ndarray, R: np.ndarray, R_true: np.ndarray) -> np.ndarray:
    """The geodesic angle (rad) of each solved sample to the truth, ``inf`` where flagged.

    The solvers return proper rotations where ok and the truths are built as rotations, so
    the unchecked kernel of :func:`spmkin.geodesic_angle` is used (the same arithmetic)."""
    return np.where(ok, geodesic(np.where(ok[:, None, None], R, np.eye(3)), R_true), np.inf)


def _q(err: np.ndarray) -> tuple[float, float]:
    """The p50 and p90 (deg) of the errors, each the sample's own value (``inverted_cdf``)."""
    p50, p90 = np.degrees(np.percentile(err, [50, 90], method="inverted_cdf"))
    return float(p50), float(p90)


def solves_per_design(spec: SweepSpec) -> int:
    """Forward-kinematics solves one design costs (closed form + MLE per sensor and draw).

    Examples
    --------
    >>> solves_per_design(SweepSpec(sensors=("theta2A", "theta3A"), samples=100, draws=2))
    800
    """
    return spec.samples * spec.draws * len(spec.sensors) * (2 if spec.mle else 1)
