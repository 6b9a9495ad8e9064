"""Maximum-likelihood orientation from any set of joint sensors (Gauss-Newton on SO(3)).

The readings ``z_i = theta_i(R) + e_i`` with independent ``e_i ~ N(0, sigma_i^2)``; the
estimate minimises ``sum_i (wrap(theta_i(R) - z_i) / sigma_i)^2`` over rotations, each step
``R <- exp(delta) R`` with ``delta`` from the analytic derivatives of :mod:`._sensitivity`.
Unlike the paper's closed forms, which drop one equation, it uses every reading with its
weight; its covariance is the inverse of the information matrix at the estimate (which is
the Cramer-Rao bound there).

It starts from the best closed form available: the redundant closed form with the best
condition among the passive sensors read, else the 3-sensor assembly mode nearest
``initial``, else ``initial`` itself.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit, prange

from .._vec3 import unpack
from ..design import Design
from ..errors import InputError, reasons_where
from ..redundant import _redundant_sample
from ..rotations import as_rotation, euler_quaternion_kernel
from ..sensors import ACTUATED, PASSIVE
from ._sensitivity import joint_model
from .bound import sensor_indices, sigma_array

MLE_OK = 0
MLE_UNREACHABLE = 1
MLE_UNOBSERVABLE = 2
MLE_NOT_CONVERGED = 3
MLE_NO_START = 4
_REASONS = {
    MLE_UNREACHABLE: "unreachable: an iterate left the workspace of the working mode",
    MLE_UNOBSERVABLE: "unobservable: these sensors do not determine the orientation here",
    MLE_NOT_CONVERGED: "not converged",
    MLE_NO_START: "no starting point: no closed form succeeded and no initial was given",
}
MAX_ITERATIONS = 20


@njit(cache=True, inline="always")
def _wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


@njit(cache=True)
def _invert_spd(H, out):
    """out = inv(H) for a symmetric positive semi-definite 3x3 H; False when H is singular to
    working precision (det / trace^3 bounds lambda_min / lambda_max from below)."""
    c00 = H[1, 1] * H[2, 2] - H[1, 2] * H[2, 1]
    c01 = H[1, 2] * H[2, 0] - H[1, 0] * H[2, 2]
    c02 = H[1, 0] * H[2, 1] - H[1, 1] * H[2, 0]
    det = H[0, 0] * c00 + H[0, 1] * c01 + H[0, 2] * c02
    tr = H[0, 0] + H[1, 1] + H[2, 2]
    if not (tr > 0.0 and det > 1e-15 * tr * tr * tr):
        return False
    out[0, 0] = c00 / det
    out[0, 1] = (H[0, 2] * H[2, 1] - H[0, 1] * H[2, 2]) / det
    out[0, 2] = (H[0, 1] * H[1, 2] - H[0, 2] * H[1, 1]) / det
    out[1, 0] = c01 / det
    out[1, 1] = (H[0, 0] * H[2, 2] - H[0, 2] * H[2, 0]) / det
    out[1, 2] = (H[0, 2] * H[1, 0] - H[0, 0] * H[1, 2]) / det
    out[2, 0] = c02 / det
    out[2, 1] = (H[0, 1] * H[2, 0] - H[0, 0] * H[2, 1]) / det
    out[2, 2] = (H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]) / det
    return True


@njit(cache=True)
def _rotate_by(delta0, delta1, delta2, R):
    """R <- exp([delta]x) R (Rodrigues), in place; R is (1, 3, 3)."""
    th = math.sqrt(delta0 * delta0 + delta1 * delta1 + delta2 * delta2)
    if th == 0.0:
        return
    k0, k1, k2 = delta0 / th, delta1 / th, delta2 / th
    s = math.sin(th)
    c = 1.0 - math.cos(th)
    e00 = 1.0 - c * (k1 * k1 + k2 * k2)
    e01 = -s * k2 + c * k0 * k1
    e02 = s * k1 + c * k0 * k2
    e10 = s * k2 + c * k0 * k1
    e11 = 1.0 - c * (k0 * k0 + k2 * k2)
    e12 = -s * k0 + c * k1 * k2
    e20 = -s * k1 + c * k0 * k2
    e21 = s * k0 + c * k1 * k2
    e22 = 1.0 - c * (k0 * k0 + k1 * k1)
    for j in range(3):
        r0, r1, r2 = R[0, 0, j], R[0, 1, j], R[0, 2, j]
        R[0, 0, j] = e00 * r0 + e01 * r1 + e02 * r2
        R[0, 1, j] = e10 * r0 + e11 * r1 + e12 * r2
        R[0, 2, j] = e20 * r0 + e21 * r1 + e22 * r2


@njit(cache=True)
def _information(u, m, um, vp, link, wm, R, idx, readings, sigma, angles, D, scratch, H, g):
    """Information matrix H (3, 3), gradient g (3,) and chi-square at R; returns
    (status, chi2)."""
    status, _det = joint_model(R, u, m, um, vp, link, wm, angles, D, scratch)
    if status != 0:
        return MLE_UNREACHABLE, math.nan
    for i in range(3):
        g[i] = 0.0
        for j in range(3):
            H[i, j] = 0.0
    chi2 = 0.0
    for q in range(idx.shape[0]):
        k = idx[q]
        r = _wrap(angles[k] - readings[q]) / sigma[q]
        chi2 += r * r
        for i in range(3):
            a = D[k, i] / sigma[q]
            g[i] += a * r
            for j in range(3):
                H[i, j] += a * D[k, j] / sigma[q]
    return MLE_OK, chi2


@njit(cache=True)
def _mle_sample(u, m, um, vp, link, wm, R0, idx, readings, sigma, max_iter, R_out, cov, work):
    """Gauss-Newton from R0 (3, 3); fills R_out, cov (3, 3); returns (status, chi2, iters)."""
    angles, D, scratch, H, g, R, Hinv = work
    R[0] = R0
    status = MLE_NOT_CONVERGED
    chi2 = math.nan
    iters = 0
    for it in range(max_iter):
        st, chi2 = _information(u, m, um, vp, link, wm, R, idx, readings, sigma, angles, D,
                                scratch, H, g)
        if st != MLE_OK:
            status = st
            break
        if not _invert_spd(H, Hinv):
            status = MLE_UNOBSERVABLE
            break
        d0 = -(Hinv[0, 0] * g[0] + Hinv[0, 1] * g[1] + Hinv[0, 2] * g[2])
        d1 = -(Hinv[1, 0] * g[0] + Hinv[1, 1] * g[1] + Hinv[1, 2] * g[2])
        d2 = -(Hinv[2, 0] * g[0] + Hinv[2, 1] * g[1] + Hinv[2, 2] * g[2])
        step = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if step > 0.2:  # a trust region: the model is linear only near the estimate
            d0, d1, d2 = d0 * 0.2 / step, d1 * 0.2 / step, d2 * 0.2 / step
        _rotate_by(d0, d1, d2, R)
        iters = it + 1
        if step < 1e-6:  # quadratic convergence: what remains is ~step^2, below 1e-12 rad
            status = MLE_OK
            break
    if status == MLE_OK:
        st, chi2 = _information(u, m, um, vp, link, wm, R, idx, readings, sigma, angles, D,
                                scratch, H, g)
        if st != MLE_OK:
            status = st
        elif not _invert_spd(H, cov):
            status = MLE_UNOBSERVABLE
    if status != MLE_OK:
        cov[:, :] = math.nan
    R_out[:, :] = R[0]
    return status, chi2, iters


@njit(cache=True)
def _make_work():
    return (np.empty(9), np.empty((9, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3),
            np.empty((1, 3, 3)), np.empty((3, 3)))


@njit(cache=True)
def _mle_serial(P, R0, has_start, idx, readings, sigma, max_iter, R, cov, chi2, iters, status):
    u, m, um, vp, link, wm, _pairs, _frames = unpack(P)
    wm2 = wm.reshape(1, 3)
    work = _make_work()
    for n in range(R0.shape[0]):
        if not has_start[n]:
            status[n] = MLE_NO_START
            R[n] = math.nan
            cov[n] = math.nan
            chi2[n] = math.nan
            iters[n] = 0
            continue
        status[n], chi2[n], iters[n] = _mle_sample(u, m, um, vp, link, wm2, R0[n], idx,
                                                   readings[n], sigma, max_iter, R[n], cov[n],
                                                   work)


@njit(cache=True, parallel=True)
def _mle_parallel(P, R0, has_start, idx, readings, sigma, max_iter, R, cov, chi2, iters,
                  status):
    n_total = R0.shape[0]
    chunk = 512
    for c in prange((n_total + chunk - 1) // chunk):
        lo = c * chunk
        hi = min(n_total, lo + chunk)
        _mle_serial(P, R0[lo:hi], has_start[lo:hi], idx, readings[lo:hi], sigma, max_iter,
                    R[lo:hi], cov[lo:hi], chi2[lo:hi], iters[lo:hi], status[lo:hi])


PARALLEL_THRESHOLD = 1024


@dataclass(slots=True)
class Estimate:
    """Result of :func:`estimate`.

    Attributes
    ----------
    R : (..., 3, 3) the maximum-likelihood rotation (NaN where not ok).
    covariance : (..., 3, 3) covariance of the rotation error in the base frame (rad^2).
    chi2 : (...) weighted squared residual at the estimate: chi-square with
        ``len(sensors) - 3`` degrees of freedom when the noise model holds.
    iterations : (...) Gauss-Newton iterations (-1 on the one-sample compiled path).
    status : (...) int8: 0 ok, 1 unreachable, 2 unobservable, 3 not converged, 4 no start.
    sensors : the sensors used, in order.
    """

    R: np.ndarray
    covariance: np.ndarray
    chi2: np.ndarray
    iterations: np.ndarray
    status: np.ndarray
    sensors: tuple[str, ...]

    @property
    def ok(self) -> np.ndarray:
        return self.status == MLE_OK

    @property
    def sigma(self) -> np.ndarray:
        """(...) 1-sigma orientation uncertainty (rad): sqrt(trace(covariance))."""
        return np.sqrt(np.trace(self.covariance, axis1=-2, axis2=-1))

    @property
    def reason(self):
        return reasons_where(~self.ok, lambda idx: _REASONS[int(self.status[idx])])


def estimate(design: Design, readings: Mapping[str, np.ndarray], sigma, initial=None, *,
             max_iterations: int = MAX_ITERATIONS) -> Estimate:
    """Maximum-likelihood platform rotation from joint readings.

    Parameters
    ----------
    design : Design
    readings : mapping sensor name -> array_like (...)
        Joint readings (rad), offsets removed; any set of three or more sensors.
    sigma : float or mapping sensor name -> float
        Standard deviation of each sensor's noise (rad).
    initial : array_like (..., 3, 3), optional
        A prior orientation: picks the assembly mode when only the actuated sensors are
        read, and is the starting point when the actuated sensors are not all read.

    Returns
    -------
    Estimate
    """
    sensors = tuple(readings)
    idx, sig = _plan(sensors, sigma)
    values = [readings[s] for s in sensors]
    if initial is None and all(isinstance(v, float) for v in values) and \
            _closed_form_start(sensors) and all(math.isfinite(v) for v in values):
        return _estimate_one(design, sensors, sig, np.array(values))
    arrays = [np.asarray(v, dtype=float) for v in values]
    shape = arrays[0].shape
    if any(a.shape != shape for a in arrays):
        try:
            shape = np.broadcast_shapes(*(a.shape for a in arrays))
        except ValueError:
            raise InputError("the readings' shapes do not broadcast: "
                             f"{ {s: a.shape for s, a in zip(sensors, arrays, strict=True)} }"
                             ) from None
        arrays = [np.broadcast_to(a, shape) for a in arrays]
    z = np.stack(arrays, axis=-1).reshape(-1, len(sensors))
    if not np.isfinite(z).all():
        n, q = np.argwhere(~np.isfinite(z))[0]
        where = np.unravel_index(int(n), shape) if shape else ()
        raise InputError(f"{sensors[q]} must be finite: value {float(z[n, q])!r} at index "
                         f"{tuple(map(int, where))}")
    if z.shape[0] == 1 and initial is None and _closed_form_start(sensors):
        one = _estimate_one(design, sensors, sig, z[0])
        return Estimate(one.R.reshape(shape + (3, 3)), one.covariance.reshape(shape + (3, 3)),
                        one.chi2.reshape(shape), one.iterations.reshape(shape),
                        one.status.reshape(shape), sensors)
    R0, has_start = _starting_points(design, sensors, z, shape, initial)
    R, cov, chi2, iters, status = _gauss_newton(design, R0, has_start, idx, z, sig,
                                                int(max_iterations))
    return Estimate(R.reshape(shape + (3, 3)), cov.reshape(shape + (3, 3)), chi2.reshape(shape),
                    iters.reshape(shape), status.reshape(shape), sensors)


def _gauss_newton(design: Design, R0, has_start, idx, z, sig, max_iterations: int):
    """Run the compiled Gauss-Newton on a batch: (R, covariance, chi2, iterations, status)."""
    n = z.shape[0]
    R = np.empty((n, 3, 3))
    cov = np.empty((n, 3, 3))
    chi2 = np.empty(n)
    iters = np.empty(n, np.int64)
    status = np.empty(n, np.int8)
    run = _mle_parallel if n >= PARALLEL_THRESHOLD else _mle_serial
    run(design.kernel_params.packed, R0, has_start, idx, z, sig, max_iterations, R, cov, chi2,
        iters, status)
    return R, cov, chi2, iters, status


def _estimate_one(design: Design, sensors, sig: np.ndarray, z: np.ndarray) -> Estimate:
    """One sample started from a closed form: the compiled one-call path (0-d results)."""
    prepared = _prepared(design, sensors, sig.tobytes())
    code, chi2, R, cov, _euler, _quat = prepared.solve_one(z)
    if code != MLE_OK:
        R[:] = np.nan
        cov[:] = np.nan
    return Estimate(R, cov, np.array(chi2), np.array(-1), np.array(code, np.int8), sensors)


def _closed_form_start(sensors) -> bool:
    return all(s in sensors for s in ACTUATED) and any(s in sensors for s in PASSIVE)


@lru_cache(maxsize=32)
def _prepared(design: Design, sensors: tuple[str, ...], sigmas: bytes) -> PreparedEstimator:
    """A prepared estimator per (design, sensors, per-sensor sigma as bytes)."""
    sig = np.frombuffer(sigmas, dtype=float)
    return PreparedEstimator(design, sensors, dict(zip(sensors, sig.tolist(), strict=True)))


def _plan(sensors: tuple[str, ...], sigma) -> tuple[np.ndarray, np.ndarray]:
    """Sensor indices and per-sensor sigma, cached for a scalar sigma (the real-time case)."""
    if isinstance(sigma, Mapping):
        return _checked_plan(sensors, sigma)
    try:
        value = float(sigma)
    except (TypeError, ValueError):
        raise InputError(f"sigma must be a number or a mapping, got {sigma!r}") from None
    return _cached_plan(sensors, value)


@lru_cache(maxsize=64)
def _cached_plan(sensors: tuple[str, ...], sigma: float):
    return _checked_plan(sensors, sigma)


def _checked_plan(sensors, sigma):
    if len(sensors) < 3:
        raise InputError(f"at least three sensors are needed, got {list(sensors)}")
    idx = sensor_indices(sensors)
    sig = sigma_array(sensors, sigma)
    idx.setflags(write=False)
    sig.setflags(write=False)
    return idx, sig


def _starting_points(design: Design, sensors, z: np.ndarray, shape, initial):
    """(n, 3, 3) starting rotations and a mask of the samples that have one."""
    from ..forward import forward_kinematics
    from ..redundant import forward_kinematics_redundant

    n = z.shape[0]
    R0 = np.empty((n, 3, 3))
    found = np.zeros(n, bool)
    init = None
    if initial is not None:
        init = np.broadcast_to(as_rotation(initial), shape + (3, 3)).reshape(-1, 3, 3)
    col = {s: i for i, s in enumerate(sensors)}
    if all(s in col for s in ACTUATED):
        theta1 = z[:, [col[s] for s in ACTUATED]]
        best = np.zeros(n)
        for s in PASSIVE:
            if s not in col:
                continue
            sol = forward_kinematics_redundant(design, theta1, s, z[:, col[s]])
            better = sol.ok & (sol.condition > best)
            if n == 1:  # the real-time case: skip the masked copies
                if better[0]:
                    R0[0], best[0], found[0] = sol.R[0], sol.condition[0], True
                continue
            R0[better] = sol.R[better]
            best[better] = sol.condition[better]
            found |= better
        if init is not None and not found.all():
            near = forward_kinematics(design, theta1[~found]).nearest(init[~found])
            rows = np.flatnonzero(~found)[near.ok]
            R0[rows] = near.R[near.ok]
            found[rows] = True
        elif not found.all() and len(sensors) > 3:
            # no closed form and no prior: the assembly mode that best explains every reading
            rows = np.flatnonzero(~found)
            best_R, ok = _most_consistent_mode(design, sensors, z[rows], theta1[rows])
            R0[rows[ok]] = best_R[ok]
            found[rows[ok]] = True
    if not found.all():
        if init is not None:
            R0[~found] = init[~found]
            found[:] = True
        else:
            R0[~found] = np.eye(3)
    return R0, found


def _most_consistent_mode(design: Design, sensors, z: np.ndarray, theta1: np.ndarray):
    """Per sample, the 3-sensor assembly mode whose joint angles best match all readings."""
    from ..forward import forward_kinematics
    from .bound import joint_sensitivities

    fk = forward_kinematics(design, theta1)
    idx = sensor_indices(sensors)
    R = np.where(fk.valid[..., None, None], fk.R, np.eye(3))
    angles, _, ok = joint_sensitivities(design, R)
    resid = np.angle(np.exp(1j * (angles[..., idx] - z[:, None, :])))
    cost = np.where(fk.valid & ok, np.sum(resid**2, axis=-1), np.inf)
    k = np.argmin(cost, axis=-1)
    best = np.take_along_axis(R, k[:, None, None, None], axis=1)[:, 0]
    return best, np.isfinite(np.min(cost, axis=-1))


class PreparedEstimator:
    """The maximum-likelihood estimate for a fixed design, sensor set and noise, with the
    checks and set-up done once: for real-time loops (``spmkin stream``), where a sample's
    whole budget is a few hundred microseconds.

    Needs the three actuated sensors and at least one passive one (the closed form gives the
    start). ``solve(z)`` takes readings (n, m) in radians, in the order of ``sensors``, and
    returns ``R (n, 3, 3), covariance (n, 3, 3), chi2 (n,), status (n,)``.
    """

    def __init__(self, design: Design, sensors, sigma: float,
                 max_iterations: int = MAX_ITERATIONS):
        self.design = design
        self.sensors = tuple(sensors)
        self.idx, self.sig = _plan(self.sensors, sigma)
        if not all(s in self.sensors for s in ACTUATED):
            raise InputError("a prepared estimator needs theta1A, theta1B and theta1C")
        self.actuated = [self.sensors.index(s) for s in ACTUATED]
        self.passive = [(s, self.sensors.index(s)) for s in PASSIVE if s in self.sensors]
        if not self.passive:
            raise InputError("a prepared estimator needs a passive sensor for its start")
        self.max_iterations = int(max_iterations)
        from ..redundant import _PASSIVE_CODES, MIN_CONDITION

        self._act = np.array(self.actuated, dtype=np.int64)
        self._leads = np.array([_PASSIVE_CODES[s][0] for s, _ in self.passive], dtype=np.int64)
        self._joints = np.array([_PASSIVE_CODES[s][1] for s, _ in self.passive], dtype=np.int64)
        self._cols = np.array([c for _, c in self.passive], dtype=np.int64)
        self._min_condition = MIN_CONDITION
        self._work = _one_sample_workspace()
        self._eye = np.eye(3)

    def solve_one(self, z: np.ndarray, fallback: np.ndarray | None = None):
        """One sample (m,) rad, all compiled: returns (status, chi2, R (3, 3), covariance
        (3, 3), euler (3,) rad, quaternion (4,)). The arrays are fresh for each call.
        ``fallback`` (3, 3) is the start where no closed form is well posed."""
        R = np.empty((3, 3))
        cov = np.empty((3, 3))
        euler = np.full((1, 3), np.nan)
        quat = np.full((1, 4), np.nan)
        use = fallback is not None
        status, chi2 = _prepared_one(self.design.kernel_params.packed, z, self.idx, self.sig,
                                     self._act, self._leads, self._joints, self._cols,
                                     self.max_iterations, self._min_condition, self._work,
                                     fallback if use else self._eye, use, R, cov, euler, quat)
        return status, chi2, R, cov, euler[0], quat[0]

    def solve(self, z: np.ndarray):
        from ..redundant import forward_kinematics_redundant

        z = np.ascontiguousarray(z, dtype=float)
        n = z.shape[0]
        theta1 = np.ascontiguousarray(z[:, self.actuated])
        R0 = None
        found = np.zeros(n, bool)
        for name, col in self.passive:
            sol = forward_kinematics_redundant(self.design, theta1, name, z[:, col])
            if R0 is None:
                R0, found = sol.R.copy(), sol.ok.copy()
            else:
                take = ~found & sol.ok
                R0[take] = sol.R[take]
                found |= take
            if found.all():
                break
        R0 = np.ascontiguousarray(np.where(found[:, None, None], R0, np.eye(3)))
        R, cov, chi2, _iters, status = _gauss_newton(self.design, R0, found, self.idx, z,
                                                     self.sig, self.max_iterations)
        return R, cov, chi2, status


@njit(cache=True)
def _prepared_one(P, z, idx, sig, act, leads, joints, cols, max_iter, min_condition, work,
                  fallback, use_fallback, R, cov, euler, quat):
    """One sample, all compiled: the best-conditioned closed form (else ``fallback``, e.g.
    the previous estimate of a stream), Gauss-Newton, then the Euler angles and quaternion
    of the estimate. Returns (status, chi2)."""
    u, m, um, vp, link, wm, pairs, frames = unpack(P)
    theta1, vals, frame, E, cf, R0, mle_work = work
    for k in range(3):
        theta1[0, k] = z[act[k]]
    best = -1.0
    for q in range(leads.shape[0]):
        vals[0] = z[cols[q]]
        st = _redundant_sample(u, m, um, vp, link, pairs, frames, leads[q], joints[q], theta1,
                               vals, 0, min_condition, 0.05, frame, E, cf)
        if st == 0 and cf[0, 9] > best:
            best = cf[0, 9]
            for i in range(3):
                for j in range(3):
                    R0[i, j] = cf[0, 3 * i + j]
    if best < 0.0:
        if not use_fallback:
            return MLE_NO_START, math.nan
        for i in range(3):
            for j in range(3):
                R0[i, j] = fallback[i, j]
    status, chi2, _iters = _mle_sample(u, m, um, vp, link, wm.reshape(1, 3), R0, idx, z, sig,
                                       max_iter, R, cov, mle_work)
    if status == MLE_OK:
        euler_quaternion_kernel(R.reshape(1, 3, 3), euler, quat)
    return status, chi2


def _one_sample_workspace():
    return (np.empty((1, 3)), np.empty(1), np.empty((3, 3)), np.empty((2, 3, 3)),
            np.empty((1, 11)), np.empty((3, 3)), _make_work())
