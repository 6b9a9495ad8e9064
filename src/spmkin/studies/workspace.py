"""The whole workspace: predicted error of each estimator from a propagated covariance.

For an estimator ``R_hat = f(z)`` of the sensor readings ``z`` with independent normal noise
of standard deviation ``sigma``, the rotation error ``e = log(R_hat R^T)`` (base frame) is,
to first order, ``e = J dz`` with ``J = d e / d z`` (3 x m), so ``Cov(e) = sigma^2 J J^T``.

- A closed form (three actuated sensors and one passive joint): ``J`` by central finite
  differences of :func:`spmkin.forward_kinematics_redundant` in each of its four inputs
  (:func:`closed_form_covariance`).
- The maximum-likelihood estimate: its covariance is the Cramer-Rao bound
  (:func:`spmkin.fusion.bound.crb`), which it reaches (see the accuracy study).

The geodesic error is ``|e|``; for ``e ~ N(0, Sigma)`` its q-quantile depends only on the
eigenvalues of ``Sigma`` (``|e|^2`` is a weighted sum of three chi-square(1) variables) and is
computed here from a fixed set of standard normal draws (:func:`norm_quantile`). The
prediction is first order: it fails where the estimator is not locally linear, for the
3-sensor FKM near the parallel singularity, and for a closed form near the curve where its
2x2 system loses rank; there it only says "large".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from ..design import Design
from ..fusion.bound import crb
from ..fusion.mle import estimate as mle
from ..inverse import inverse_kinematics
from ..jacobians import parallel_dexterity
from ..redundant import MIN_CONDITION, forward_kinematics_redundant
from ..rotations import geodesic_angle, rotation_from_euler
from ..sensors import ACTUATED, ALL_SENSORS, PASSIVE
from .accuracy import noisy_readings

DEG = math.pi / 180.0

#: Half-angle of the surgical task cone about the central axis (paper ref. [2]).
TASK_CONE = 26 * DEG
#: Self-rotation range of the task workspace (the paper's accuracy study).
TASK_PHI = (40 * DEG, 60 * DEG)
#: Finite-difference step (rad) of the closed-form propagation.
FD_STEP = 1e-6


def _rotvec(R: np.ndarray) -> np.ndarray:
    flat = R.reshape(-1, 3, 3)
    return Rotation.from_matrix(flat).as_rotvec().reshape(R.shape[:-2] + (3,))


def closed_form_covariance(design: Design, R, sensor: str, sigma: float,
                           step: float = FD_STEP) -> tuple[np.ndarray, np.ndarray]:
    """Covariance (..., 3, 3) (rad^2, base frame) of the closed form with ``sensor`` at the
    true poses ``R``, propagated to first order from sensor noise ``sigma`` (rad); and a mask
    (...) of the poses where it is defined (reachable, closed form solvable).

    This is the project's own propagation (finite differences of
    :func:`spmkin.forward_kinematics_redundant` with no condition cut-off), so the studies do
    not depend on a covariance attribute of the solution.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> cov, ok = closed_form_covariance(d, d.central_rotation(0.9), "theta3A", 1.0)
    >>> bool(ok), cov.shape, bool(np.all(np.linalg.eigvalsh(cov) > 0))
    (True, (3, 3), True)
    """
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]
    ik = inverse_kinematics(design, R)
    ok = np.asarray(ik.ok).copy()
    joints = np.asarray(ik.joints)
    theta1 = joints[..., 0:3]
    value = joints[..., ALL_SENSORS.index(sensor)]
    theta1 = np.where(ok[..., None], theta1, 0.0)
    value = np.where(ok, value, 0.0)
    J = np.zeros(shape + (3, 4))
    for i in range(4):
        cols = []
        for sign in (1.0, -1.0):
            t1 = theta1.copy()
            v = value.copy()
            if i < 3:
                t1[..., i] += sign * step
            else:
                v = v + sign * step
            sol = forward_kinematics_redundant(design, t1, sensor, v, min_condition=0.0,
                                               max_consistency=np.inf)  # a derivative
            good = np.asarray(sol.ok) & ok
            Rk = np.where(good[..., None, None], sol.R, np.eye(3))
            ok = good
            cols.append(_rotvec(Rk @ np.swapaxes(np.where(ok[..., None, None], R, np.eye(3)),
                                                 -1, -2)))
        J[..., :, i] = (cols[0] - cols[1]) / (2 * step)
    cov = sigma ** 2 * J @ np.swapaxes(J, -1, -2)
    cov[~ok] = np.nan
    return cov, ok


def mle_covariance(design: Design, R, sensors, sigma: float) -> np.ndarray:
    """Covariance of the maximum-likelihood estimate: the Cramer-Rao bound (NaN where
    unreachable, inf-like where the sensors do not determine the orientation).

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> mle_covariance(d, d.central_rotation(np.array([0.8, 0.9])), ACTUATED, 1e-3).shape
    (2, 3, 3)
    """
    return crb(design, R, tuple(sensors), sigma)


_DRAWS: dict[int, np.ndarray] = {}


def norm_quantile(cov: np.ndarray, q: float = 0.9, draws: int = 4000) -> np.ndarray:
    """q-quantile of ``|e|`` for ``e ~ N(0, cov)``, cov (..., 3, 3); NaN where cov is not
    finite.

    Examples
    --------
    >>> round(float(norm_quantile(np.eye(3) * 4.0, 0.5)), 2)   # 2 * sqrt(chi2_3 median)
    3.08
    """
    cov = np.asarray(cov, dtype=float)
    shape = cov.shape[:-2]
    flat = cov.reshape(-1, 3, 3)
    good = np.isfinite(flat).all(axis=(-2, -1))
    out = np.full(flat.shape[0], np.nan)
    if good.any():
        if draws not in _DRAWS:
            _DRAWS[draws] = np.random.default_rng(12345).normal(size=(draws, 3)) ** 2
        lam = np.clip(np.linalg.eigvalsh(flat[good]), 0.0, None)  # (g, 3)
        norms = np.sqrt(lam @ _DRAWS[draws].T)  # (g, draws)
        k = int(math.ceil(q * draws)) - 1
        out[good] = np.partition(norms, k, axis=1)[:, k]
    return out.reshape(shape)


def predicted_p90(design: Design, R, estimator: str, sigma: float) -> np.ndarray:
    """Predicted 90th percentile (rad) of the geodesic error of ``estimator`` at poses R:
    a passive sensor name (its closed form), or ``"mle:" + sensor`` (the MLE with the three
    actuated sensors and that one).

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> R = d.central_rotation(np.array([0.8]))
    >>> cf, ml = predicted_p90(d, R, "theta3A", 1e-3), predicted_p90(d, R, "mle:theta3A", 1e-3)
    >>> bool(0 < ml[0] <= cf[0])
    True
    """
    if estimator.startswith("mle:"):
        cov = mle_covariance(design, R, ACTUATED + (estimator[4:],), sigma)
    else:
        cov, _ = closed_form_covariance(design, R, estimator, sigma)
    return norm_quantile(cov, 0.9)


def task_tilt(design: Design, R) -> np.ndarray:
    """Angle (rad) between the platform z axis and the central axis ``z_c``.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> round(float(task_tilt(d, d.central_rotation(0.9))), 6)
    0.0
    """
    z = np.asarray(R)[..., :, 2]
    return np.arccos(np.clip(z @ design.symmetry_axis, -1.0, 1.0))


def task_samples(design: Design, n: int, seed: int = 0, cone: float = TASK_CONE,
                 phi_range: tuple[float, float] = TASK_PHI) -> np.ndarray:
    """n poses (n, 3, 3) uniform over the task workspace: the platform z axis uniform in solid
    angle within ``cone`` of ``z_c``, the ZXZ self-rotation phi uniform in ``phi_range``.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> R = task_samples(d, 50, seed=1)
    >>> R.shape, bool(task_tilt(d, R).max() <= TASK_CONE)
    ((50, 3, 3), True)
    """
    rng = np.random.default_rng(seed)
    zc = design.symmetry_axis
    a = np.cross(zc, [1.0, 0.0, 0.0] if abs(zc[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(zc, a)
    tilt = np.arccos(rng.uniform(math.cos(cone), 1.0, n))
    az = rng.uniform(-math.pi, math.pi, n)
    d = (np.cos(tilt)[:, None] * zc + np.sin(tilt)[:, None]
         * (np.cos(az)[:, None] * a + np.sin(az)[:, None] * b))
    theta = np.arccos(np.clip(d[:, 2], -1, 1))
    psi = np.arctan2(d[:, 0], -d[:, 1])
    phi = rng.uniform(*phi_range, n)
    return rotation_from_euler(psi, theta, phi)


@dataclass
class WorkspaceMaps:
    """Predicted p90 geodesic error (rad) over (psi, theta) at several phi, by estimator.

    Examples
    --------
    >>> ws = run_workspace_maps(Design.preset("haptic"), 1e-3, ("theta3A",), {}, phis=(0.9,),
    ...                         n_psi=3, n_theta=2)
    >>> ws.p90["theta3A"].shape, ws.tilt.shape
    ((1, 2, 3), (2, 3))
    """

    design: Design
    sigma: float
    psi: np.ndarray
    theta: np.ndarray
    phis: np.ndarray
    estimators: tuple[str, ...]
    labels: dict[str, str]
    p90: dict[str, np.ndarray] = field(default_factory=dict)  # key -> (n_phi, n_theta, n_psi)
    condition: dict[str, np.ndarray] = field(default_factory=dict)
    eta_A: np.ndarray | None = None
    reachable: np.ndarray | None = None
    tilt: np.ndarray | None = None  # (n_theta, n_psi): angle of the platform axis to z_c


def run_workspace_maps(design: Design, sigma: float, estimators: tuple[str, ...],
                       labels: dict[str, str], phis=(40 * DEG, 50 * DEG, 60 * DEG),
                       n_psi: int = 61, n_theta: int = 41,
                       psi_range: tuple[float, float] = (45 * DEG, 225 * DEG),
                       theta_range: tuple[float, float] = (1 * DEG, 110 * DEG),
                       condition_sensors=("theta2A", "theta3A")) -> WorkspaceMaps:
    """Predicted p90 maps. ``estimators`` are keys of :func:`predicted_p90` (a passive sensor
    name, or "mle:<sensor>"); "fk3" is the 3-sensor FKM in its true mode (the bound of the
    three actuated sensors, a first-order prediction that is meaningless near the
    singularity).

    Examples
    --------
    >>> ws = run_workspace_maps(Design.preset("haptic"), 1e-3, ("theta2A", "mle:theta3A"),
    ...                         {}, phis=(0.8, 0.9), n_psi=4, n_theta=3)
    >>> sorted(ws.p90), ws.reachable.shape, sorted(ws.condition)
    (['mle:theta3A', 'theta2A'], (2, 3, 4), ['theta2A', 'theta3A'])
    """
    psi = np.linspace(*psi_range, n_psi)
    theta = np.linspace(*theta_range, n_theta)
    P, T = np.meshgrid(psi, theta)
    phis = np.asarray(phis, dtype=float)
    R = rotation_from_euler(P[None], T[None], phis[:, None, None])  # (n_phi, nt, np, 3, 3)
    ik = inverse_kinematics(design, R)
    reach = np.asarray(ik.ok)
    out = WorkspaceMaps(design, sigma, psi, theta, phis, tuple(estimators), dict(labels))
    out.reachable = reach
    out.tilt = task_tilt(design, rotation_from_euler(P, T, 0.0))
    eta_A = np.full(reach.shape, np.nan)
    eta_A[reach] = parallel_dexterity(design, R[reach], np.asarray(ik.theta1)[reach])
    out.eta_A = eta_A
    Rr = R[reach]
    for key in estimators:
        v = np.full(reach.shape, np.nan)
        if key == "fk3":
            v[reach] = norm_quantile(mle_covariance(design, Rr, ACTUATED, sigma))
        else:
            v[reach] = predicted_p90(design, Rr, key, sigma)
        out.p90[key] = v
    joints = np.asarray(ik.joints)
    for s in condition_sensors:
        c = np.full(reach.shape, np.nan)
        c[reach] = forward_kinematics_redundant(
            design, joints[reach][:, :3], s, joints[reach][:, ALL_SENSORS.index(s)],
            min_condition=0.0).condition
        out.condition[s] = c
    return out


def monte_carlo_p90(design: Design, R: np.ndarray, estimator: str, sigma: float, m: int,
                    seed: int = 0):
    """Monte Carlo geodesic errors (rad, (m,)) of ``estimator`` at one pose R (3, 3) under
    noise sigma: the check of the first-order prediction.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> e = monte_carlo_p90(d, d.central_rotation(0.8), "theta3A", 1e-3, 40, seed=2)
    >>> e.shape, bool(np.isfinite(e).all())
    ((40,), True)
    """
    rng = np.random.default_rng(seed)
    Rm = np.broadcast_to(R, (m, 3, 3)).copy()
    z = noisy_readings(design, Rm, sigma, rng)
    if estimator.startswith("mle:"):
        sensors = ACTUATED + (estimator[4:],)
        est = mle(design, {s: z[s] for s in sensors}, sigma)
        R_est, ok = est.R, np.asarray(est.ok)
    else:
        t1 = np.stack([z[s] for s in ACTUATED], axis=-1)
        noise = {"sigma": sigma} if sigma > 0 else {}  # the verdicts' noise model
        sol = forward_kinematics_redundant(design, t1, estimator, z[estimator], **noise)
        R_est, ok = sol.R, np.asarray(sol.ok)
    e = np.full(m, np.nan)
    e[ok] = geodesic_angle(R_est[ok], Rm[ok])
    return e


@dataclass
class PlacementOverWorkspace:
    """Per 4th-sensor placement over poses of the task workspace: the predicted p90 (rad) of
    its closed form and of the MLE with the same four sensors, and the closed form's
    ill-posed fraction.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> pw = placement_over_workspace(d, task_samples(d, 10), 1e-3, sensors=("theta3A",))
    >>> pw.n, pw.closed_form_p90["theta3A"].shape
    (10, (10,))
    """

    n: int
    closed_form_p90: dict[str, np.ndarray]
    mle_p90: dict[str, np.ndarray]
    ill_posed: dict[str, float]

    def summary(self) -> list[dict]:
        """One row per sensor: the predicted p90 (deg) over the poses of its closed form and
        of the MLE, and the shares of poses where it is the best, ill-posed, above 0.2 deg.

        Examples
        --------
        >>> d = Design.preset("haptic")
        >>> pw = placement_over_workspace(d, task_samples(d, 10), 1e-3,
        ...                               sensors=("theta2A", "theta3A"))
        >>> rows = pw.summary()
        >>> [r["sensor"] for r in rows], round(sum(r["cf_best_fraction"] for r in rows), 6)
        (['theta2A', 'theta3A'], 1.0)
        """
        cf = np.stack([self.closed_form_p90[s] for s in self.closed_form_p90])
        cf_best = np.argmin(np.where(np.isfinite(cf), cf, np.inf), axis=0)
        ml = np.stack([self.mle_p90[s] for s in self.mle_p90])
        ml_best = np.argmin(np.where(np.isfinite(ml), ml, np.inf), axis=0)
        rows = []
        for i, s in enumerate(self.closed_form_p90):
            c = np.where(np.isfinite(self.closed_form_p90[s]), self.closed_form_p90[s], np.inf)
            rows.append({
                "sensor": s,
                "cf_median_p90_deg": float(np.degrees(np.median(c))),
                "cf_worst10_p90_deg": float(np.degrees(np.quantile(c, 0.9))),
                "cf_best_fraction": float(np.mean(cf_best == i)),
                "cf_ill_posed_fraction": self.ill_posed[s],
                "cf_above_0p2deg_fraction": float(np.mean(c > 0.2 * DEG)),
                "mle_median_p90_deg": float(np.degrees(np.nanmedian(self.mle_p90[s]))),
                "mle_worst10_p90_deg": float(np.degrees(np.nanquantile(self.mle_p90[s], 0.9))),
                "mle_best_fraction": float(np.mean(ml_best == i)),
            })
        return rows


def placement_over_workspace(design: Design, R: np.ndarray, sigma: float,
                             sensors=PASSIVE) -> PlacementOverWorkspace:
    """Each single 4th sensor over the reachable poses ``R``: the predicted p90 of its closed
    form (inf where ill-posed) and of the MLE, and the closed form's ill-posed fraction.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> pw = placement_over_workspace(d, task_samples(d, 10), 1e-3, sensors=("theta2B",))
    >>> list(pw.mle_p90), 0.0 <= pw.ill_posed["theta2B"] <= 1.0
    (['theta2B'], True)
    """
    ik = inverse_kinematics(design, R)
    keep = np.asarray(ik.ok)
    R = R[keep]
    joints = np.asarray(ik.joints)[keep]
    cf, ml, ill = {}, {}, {}
    for s in sensors:
        cov, ok = closed_form_covariance(design, R, s, sigma)
        cf[s] = np.where(ok, norm_quantile(cov), np.inf)
        cond = forward_kinematics_redundant(design, joints[:, :3], s,
                                            joints[:, ALL_SENSORS.index(s)],
                                            min_condition=0.0).condition
        ill[s] = float(np.mean(cond < MIN_CONDITION))
        ml[s] = norm_quantile(mle_covariance(design, R, ACTUATED + (s,), sigma))
    return PlacementOverWorkspace(int(R.shape[0]), cf, ml, ill)
