"""The stream's solver: a batch of readings in, an orientation, its uncertainty and a verdict
per sample out.

The policy (until :class:`spmkin.fusion.Tracker` offers the same batch interface):

- Readings (deg) become joint angles through the design's reading model
  (:func:`spmkin.sensors.joints_from_readings`).
- With theta1A-C and at least one passive sensor, each sample is solved on its own, from its
  own readings (no state carried from sample to sample, so a sample gives the same record
  alone or in any batch): maximum likelihood (Gauss-Newton on SO(3)) started from the
  redundant closed form; where no closed form is well posed (about 2 % of the workspace with
  theta3A), from the assembly mode of the three actuated readings that best explains every
  reading (a search over the up to 8 modes).
- Other sensor sets are tracked: maximum likelihood started from the previous accepted
  estimate (``initial`` for the first sample), sample after sample.
- The verdict: ``inconsistent`` when the fit fails the chi-square test at false-alarm rate
  ``alpha`` (chi-square with ``len(sensors) - 3`` degrees of freedom); with five or more
  sensors the fit without each sensor in turn is tried first, and one that passes gives
  ``glitch`` (the dropped sensor named); ``near-singular`` when the 1-sigma uncertainty
  ``sigma = sqrt(largest eigenvalue of the covariance)`` exceeds ``near_singular`` times the
  sensor noise; ``unreachable`` (no orientation, the reason in ``error``) when no fit exists.
  A tracked estimate that is ``inconsistent`` is not used as the next start (gating).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ..design import Design
from ..errors import InputError
from ..sensors import ACTUATED, ALL_SENSORS, PASSIVE, joints_from_readings, parse_sensor
from ..status import Status, reason_of

OK = int(Status.OK)
NEAR_SINGULAR = int(Status.NEAR_SINGULAR)
GLITCH = int(Status.GLITCH)
INCONSISTENT = int(Status.INCONSISTENT)
UNREACHABLE = int(Status.UNREACHABLE)
_NO_START = int(Status.NO_START)
#: Samples per compiled call: below the library's parallel thresholds (1024 for maximum
#: likelihood, 512 for the forward kinematics), so no thread pool is ever started (its start
#: and a parallel kernel's first load stall a real-time stream for up to seconds).
CHUNK = 500


class Solved(NamedTuple):
    """A solved batch: ``R`` (n, 3, 3) and ``sigma`` (n,) rad (NaN where there is no
    orientation), ``status`` (n,) int8 codes of :class:`spmkin.status.Status` (OK,
    NEAR_SINGULAR, GLITCH, INCONSISTENT, UNREACHABLE) and ``error`` (n,) texts ("" when ok)."""

    R: np.ndarray
    sigma: np.ndarray
    status: np.ndarray
    error: list[str]
    euler: np.ndarray | None = None  #: (n, 3) rad of R when already known
    quat: np.ndarray | None = None  #: (n, 4) of R when already known


def chi2_quantile(p: float, dof: int) -> float:
    """The ``p`` quantile of chi-square with ``dof`` degrees of freedom (scipy.special only:
    ``scipy.stats`` costs 0.3 s to import).

    Examples
    --------
    >>> round(chi2_quantile(0.95, 1), 4)
    3.8415
    """
    from scipy.special import gammaincinv

    return 2.0 * float(gammaincinv(dof / 2.0, p))


def largest_sigma(cov: np.ndarray) -> np.ndarray:
    """sqrt(largest eigenvalue) of covariances (n, 3, 3) rad^2 -> (n,) rad; NaN where not
    finite (the conventions' scalar sigma)."""
    from ._compiled import largest_sigma as kernel

    out = np.empty(cov.shape[0])
    kernel(np.ascontiguousarray(cov, dtype=float), out)
    return out


class StreamSolver:
    """Orientation, uncertainty and verdict of each sample of a stream (see the module).

    Parameters
    ----------
    design : Design
    sensors : sequence of sensor names, in the order of the readings' columns
    sigma : float, the sensor noise (rad)
    near_singular : float, flag samples whose sigma exceeds this many ``sigma`` (> 0)
    alpha : float, false-alarm probability of the chi-square test
    initial : (3, 3) rotation, the start of a tracked stream (needed without theta1A-C and
        a passive sensor)

    Examples
    --------
    >>> import numpy as np
    >>> from spmkin import Design, inverse_kinematics
    >>> d = Design.preset("haptic")
    >>> s = StreamSolver(d, ("theta1A", "theta1B", "theta1C", "theta3A"), np.radians(0.04))
    >>> j = np.degrees(inverse_kinematics(d, d.central_rotation(0.5)).joints)
    >>> out = s.solve(j[[0, 1, 2, 6]][None, :])
    >>> out.status.tolist(), out.error
    ([0], [''])
    """

    def __init__(self, design: Design, sensors: Sequence[str], sigma: float,
                 near_singular: float = 10.0, alpha: float = 1e-4, initial=None):
        for s in sensors:
            parse_sensor(s)  # UnknownSensorError naming it
        if len(set(sensors)) != len(sensors) or len(sensors) < 3:
            raise InputError(f"expected three or more distinct sensors, got {list(sensors)}")
        if not (math.isfinite(sigma) and sigma > 0):
            raise InputError(f"expected a sensor noise sigma > 0, got {sigma!r}")
        if not (math.isfinite(near_singular) and near_singular > 0):
            raise InputError(f"expected near_singular > 0, got {near_singular!r}")
        self.design = design
        self.sensors = tuple(sensors)
        self.m = len(self.sensors)
        self.sigma = float(sigma)
        self.near_singular = float(near_singular)
        self.limit = self.near_singular * self.sigma
        self.threshold = chi2_quantile(1.0 - alpha, max(self.m - 3, 1))
        self.closed_form = all(s in self.sensors for s in ACTUATED) and \
            any(s in self.sensors for s in PASSIVE)
        self.previous = None if initial is None else np.asarray(initial, float)
        self._idx = np.array([ALL_SENSORS.index(s) for s in self.sensors])
        self._act = [self.sensors.index(s) for s in ACTUATED] if self.closed_form else []
        if self.closed_form:
            from ..fusion.bound import sensor_indices, sigma_array
            from ..fusion.mle import MAX_ITERATIONS

            self._gn_idx = sensor_indices(self.sensors)
            self._gn_sig = sigma_array(self.sensors, self.sigma)
            self._max_iter = MAX_ITERATIONS
            self._passive = [(s, self.sensors.index(s)) for s in PASSIVE if s in self.sensors]
            from ..fusion.mle import PreparedEstimator

            # one sample in one compiled call: the same closed form and Gauss-Newton
            self._one = PreparedEstimator(design, self.sensors, self.sigma)

    # ---------------------------------------------------------------- public
    def joints(self, readings_deg: np.ndarray) -> np.ndarray:
        """Joint angles (n, m) rad of readings (n, m) deg, through the reading model."""
        z = np.radians(np.asarray(readings_deg, dtype=float))
        if not self.design.has_sensor_model:
            return np.ascontiguousarray(z)
        return np.ascontiguousarray(np.column_stack(
            [joints_from_readings(self.design, s, z[:, i]) for i, s in enumerate(self.sensors)]))

    def solve(self, readings_deg: np.ndarray) -> Solved:
        """Readings (n, m) deg, in time order -> :class:`Solved`."""
        z = self.joints(readings_deg)
        n = z.shape[0]
        if n == 0:
            return Solved(np.empty((0, 3, 3)), np.empty(0), np.empty(0, np.int8), [])
        if self.closed_form and n > CHUNK:  # serial kernels only: no thread pool to start
            parts = [self.solve(readings_deg[i:i + CHUNK]) for i in range(0, n, CHUNK)]
            return Solved(np.concatenate([p.R for p in parts]),
                          np.concatenate([p.sigma for p in parts]),
                          np.concatenate([p.status for p in parts]),
                          [e for p in parts for e in p.error])
        if self.closed_form:
            if n == 1:  # the device's pace: one compiled call when all is well
                code, chi2, R, cov, euler, quat = self._one.solve_one(z[0])
                if code == 0 and chi2 <= self.threshold:
                    sigma = largest_sigma(cov[None])
                    if sigma[0] <= self.limit:
                        status, error = OK, ""
                    else:
                        status, error = NEAR_SINGULAR, self._near_error(sigma[0])
                    return Solved(R[None], sigma, np.array([status], np.int8), [error],
                                  euler[None], quat[None])
            return self._solve_independent(z)
        return self._solve_tracked(z)

    def warm_up(self) -> None:
        """Load the compiled kernels of every path before the first sample."""
        from ..fusion.bound import joint_sensitivities
        from ..sensors import readings_from_joints

        previous = self.previous
        R = self.design.central_rotation(np.linspace(-np.pi, np.pi, 12, endpoint=False))
        angles, _, ok = joint_sensitivities(self.design, R)
        if ok.any():
            joints = angles[np.flatnonzero(ok)[0]]
            z = np.degrees([readings_from_joints(self.design, s, joints[ALL_SENSORS.index(s)])
                            for s in self.sensors])
            from ..rotations import euler_quaternion_fast

            for rows in (1, 2):  # the one-sample and the batch paths
                out = self.solve(np.repeat(z[None, :], rows, axis=0))
            euler_quaternion_fast(np.nan_to_num(out.R))  # the records' angles
            if self.closed_form:
                self._global_start(self.joints(z[None, :]))
        self.previous = previous

    # ---------------------------------------------------------------- policies
    def closed_form_start(self, z: np.ndarray):
        """Per sample (n, m) rad: the redundant closed form with the best condition among the
        passive sensors read (n, 3, 3), and whether one is well posed (n,)."""
        from ..redundant import forward_kinematics_redundant

        theta1 = np.ascontiguousarray(z[:, self._act])
        R0 = np.empty((z.shape[0], 3, 3))
        best = np.full(z.shape[0], -1.0)
        for name, col in self._passive:
            sol = forward_kinematics_redundant(self.design, theta1, name,
                                               np.ascontiguousarray(z[:, col]))
            better = sol.ok & (sol.condition > best)
            R0[better] = sol.R[better]
            best[better] = sol.condition[better]
        return R0, best >= 0

    def _solve_independent(self, z: np.ndarray) -> Solved:
        R0, found = self.closed_form_start(z)
        no_start = np.flatnonzero(~found)
        if no_start.size:
            start, ok = self._global_start(z[no_start])
            R0[no_start] = start
            found[no_start[ok]] = True
        R, cov, chi2, code = self._from(z, R0, found)
        code = code.astype(np.int64)
        status = np.zeros(z.shape[0], np.int8)
        error = [""] * z.shape[0]
        trouble = np.flatnonzero((code != 0) | ~(chi2 <= self.threshold))
        if trouble.size:
            R, cov = R.copy(), cov.copy()
        for i in trouble:
            near = R[i] if code[i] == 0 else (R0[i] if found[i] else None)
            R[i], cov[i], status[i], error[i] = self._verdict(z[i], R[i], cov[i],
                                                              float(chi2[i]), int(code[i]),
                                                              near)
        return self._finish(R, cov, status, error)

    def _solve_tracked(self, z: np.ndarray) -> Solved:
        from ..fusion.mle import estimate

        n = z.shape[0]
        R = np.full((n, 3, 3), np.nan)
        cov = np.full((n, 3, 3), np.nan)
        status = np.zeros(n, np.int8)
        error = [""] * n
        for i in range(n):
            if self.previous is None:
                status[i] = UNREACHABLE
                error[i] = "no prior orientation to start from (give an initial orientation)"
                continue
            est = estimate(self.design, dict(zip(self.sensors, z[i].tolist(), strict=True)),
                           self.sigma, initial=self.previous)
            R[i], cov[i], status[i], error[i] = self._verdict(
                z[i], est.R, est.covariance, float(est.chi2), int(est.status), self.previous)
            if status[i] in (OK, GLITCH):
                self.previous = R[i].copy()
        return self._finish(R, cov, status, error)

    # ---------------------------------------------------------------- pieces
    def _from(self, z: np.ndarray, start: np.ndarray, found: np.ndarray):
        """Maximum likelihood of samples z (n, m) rad started at ``start`` (n, 3, 3) where
        ``found`` (else status NO_START): (R, covariance, chi2, status)."""
        from ..fusion.mle import _gauss_newton

        start = np.where(found[:, None, None], start, np.eye(3))
        R, cov, chi2, _iters, status = _gauss_newton(
            self.design, np.ascontiguousarray(start), found, self._gn_idx,
            np.ascontiguousarray(z), self._gn_sig, self._max_iter)
        return R, cov, chi2, status

    def _global_start(self, z: np.ndarray):
        """Per sample (k, m) rad: the assembly mode of the actuated readings whose joint
        angles best match every reading (k, 3, 3), and whether one exists (k,)."""
        from ..forward import forward_kinematics
        from ..fusion.bound import joint_sensitivities

        fk = forward_kinematics(self.design, z[:, self._act])
        R = np.where(fk.valid[..., None, None], fk.R, np.eye(3))
        angles, _, ok = joint_sensitivities(self.design, R)
        resid = np.angle(np.exp(1j * (angles[..., self._idx] - z[:, None, :])))
        cost = np.where(fk.valid & ok, np.sum(resid**2, axis=-1), np.inf)
        k = np.argmin(cost, axis=-1)
        best = np.take_along_axis(R, k[:, None, None, None], axis=1)[:, 0]
        return best, np.isfinite(np.min(cost, axis=-1))

    def _verdict(self, z, R, cov, chi2: float, code: int, near):
        """(R, cov, status, error) of one sample whose fit failed or is suspect."""
        if code == 0 and chi2 <= self.threshold:
            return R, cov, OK, ""
        if self.m >= 5 and near is not None and np.isfinite(near).all():
            from ..fusion.tracker import best_without_one

            best, dropped = best_without_one(
                self.design, dict(zip(self.sensors, z.tolist(), strict=True)), self.sigma,
                near)
            if best is not None and best.chi2 <= self.threshold:
                return (best.R, best.covariance, GLITCH,
                        f"sensor {dropped} inconsistent with the others (dropped)")
        if code == 0:
            text = (f"readings inconsistent with the noise model (chi2 {chi2:.3g} > "
                    f"{self.threshold:.3g})")
            if self.m < 5:
                text += "; a fifth sensor is needed to tell which one"
            return R, cov, INCONSISTENT, text
        nan = np.full((3, 3), np.nan)
        if code == _NO_START:
            text = ("unreachable: no closed form is well posed and the actuated readings have "
                    "no real assembly mode")
        else:
            text = reason_of(code)
        return nan, nan, UNREACHABLE, text

    def _near_error(self, sigma: float) -> str:
        return (f"uncertainty {math.degrees(sigma):.3g} deg is over {self.near_singular:g} x "
                "the sensor noise")

    def _finish(self, R, cov, status, error) -> Solved:
        sigma = largest_sigma(cov)
        near = np.flatnonzero((status == OK) & ~(sigma <= self.limit))
        for i in near:
            status[i] = NEAR_SINGULAR
            error[i] = self._near_error(sigma[i])
        none = status == UNREACHABLE
        if none.any():
            R[none] = np.nan
            sigma[none] = np.nan
        return Solved(R, sigma, status, error)
