"""The stream's solver: a batch of readings in, an orientation, its uncertainty and a verdict
per sample out.

The policy is the library's one tracking policy, :class:`spmkin.fusion.Tracker` (global
maximum likelihood per sample: every well-posed closed form, every real assembly mode of the
actuated readings and the previous estimate as candidates; chi-square gating; with five or
more sensors the faulty one is named and dropped). Readings (deg) go to the tracker, which
maps them to joint angles through the design's reading model. The stream adds:

- ``near-singular`` where the 1-sigma uncertainty ``sigma = sqrt(largest eigenvalue of the
  covariance)`` exceeds ``near_singular`` times the sensor noise (or where the tracker says
  so: two assembly modes merging);
- no orientation (the reason in ``error``) where the tracker has no usable fit, with the
  tracker's own status: ``unreachable``, ``unobservable``, ``not-converged`` or ``no-start``;
- ``glitch`` (the dropped sensor named) and ``inconsistent`` (the fit fails its chi-square test
  and no sensor can be blamed: the fit is kept, flagged) as the tracker decides.

The tracker's state (the previous estimate) advances sample by sample in the same way whether
the samples come one at a time or in batches, so a line gives the same record in any batch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ..boundary import as_positive, as_sigma_value
from ..design import Design
from ..errors import InputError
from ..fusion.bound import joint_sensitivities
from ..fusion.tracker import Tracker
from ..rotations import euler_quaternion_fast
from ..sensors import (
    ACTUATED,
    ALL_SENSORS,
    PASSIVE,
    joints_from_readings,
    readings_from_joints,
    sensor_names,
)
from ..status import Status, reason_of
from ..unwrap import YawUnwrapper
from ._compiled import largest_sigma as kernel

OK = int(Status.OK)
NEAR_SINGULAR = int(Status.NEAR_SINGULAR)
GLITCH = int(Status.GLITCH)
INCONSISTENT = int(Status.INCONSISTENT)
UNREACHABLE = int(Status.UNREACHABLE)
_NO_START = int(Status.NO_START)
#: The verdicts of a sample without an orientation, each with its own label: the tracker has
#: no usable fit (another failure of the tracker is reported ``unreachable``).
NO_ORIENTATION = (UNREACHABLE, int(Status.UNOBSERVABLE), int(Status.NOT_CONVERGED), _NO_START,
                  int(Status.AMBIGUOUS), int(Status.LOST))
_NO_ORIENTATION = np.zeros(128, dtype=bool)  # by status code (non-negative int8)
_NO_ORIENTATION[list(NO_ORIENTATION)] = True
#: Samples per compiled call for a design with joint limits: below the library's parallel
#: threshold (512: the inverse kinematics that checks the limits of a batch's ok samples), so
#: no thread pool is ever started (its start and a parallel kernel's first load stall a
#: real-time stream for up to seconds).
CHUNK = 500
#: Samples per compiled call without joint limits: the tracker's calls are all serial at any
#: size, so a whole batch in one call (the Python around a call, about 0.1 ms, amortised).
CHUNK_UNLIMITED = 8192


class Solved(NamedTuple):
    """A solved batch: ``R`` (n, 3, 3) and ``sigma`` (n,) rad (NaN where there is no
    orientation), ``status`` (n,) int8 codes of :class:`spmkin.status.Status` (OK,
    NEAR_SINGULAR, GLITCH, INCONSISTENT, or one of :data:`NO_ORIENTATION`) and ``error``
    (n,) texts ("" when ok).

    Examples
    --------
    >>> from spmkin import Design
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> s = StreamSolver(Design.preset("haptic"), sensors, 1e-3)
    >>> out = s.solve(np.array([[170.0, -170.0, 10.0, 0.0]]))  # no real assembly there
    >>> out.R.shape, out.status.tolist(), bool(np.isnan(out.sigma[0]))  # 1: unreachable
    ((1, 3, 3), [1], True)
    """

    R: np.ndarray
    sigma: np.ndarray
    status: np.ndarray
    error: list[str]
    euler: np.ndarray | None = None  #: (n, 3) rad of R when already known
    quat: np.ndarray | None = None  #: (n, 4) of R when already known
    yaw: np.ndarray | None = None  #: (n,) rad, the unwrapped yaw (with ``unwrap``)
    cov: np.ndarray | None = None  #: (n, 3, 3) rad^2 in {B} (with ``covariance``), NaN if none


def largest_sigma(cov: np.ndarray) -> np.ndarray:
    """sqrt(largest eigenvalue) of covariances (n, 3, 3) rad^2 -> (n,) rad; NaN where not
    finite (the conventions' scalar sigma).

    Examples
    --------
    >>> cov = np.array([np.diag([1.0, 4.0, 9.0]), np.full((3, 3), np.nan)])
    >>> largest_sigma(cov).tolist()
    [3.0, nan]
    """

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
    unwrap : bool, also report the continuous (unwrapped) rotation about the design's
        symmetry axis (:class:`spmkin.unwrap.YawUnwrapper`): no jump at +-180 deg
    covariance : bool, also report the full 3x3 covariance (rad^2) of the orientation error
        ``e = log(R_est R^T)`` in {B} (the conventions'; ``Solved.cov``)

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
                 near_singular: float = 10.0, alpha: float = 1e-4, initial=None,
                 unwrap: bool = False, covariance: bool = False):
        sensors = sensor_names(sensors)
        if len(sensors) < 3:
            raise InputError(f"Expected sensors as three or more distinct sensors, got "
                             f"{list(sensors)}")
        self.design = design
        self.sensors = sensors
        self.m = len(self.sensors)
        self.sigma = as_sigma_value(sigma)
        self.near_singular = as_positive(near_singular, "near_singular")
        self.limit = self.near_singular * self.sigma
        self.initial = None if initial is None else np.asarray(initial, float)
        self.closed_form = all(s in self.sensors for s in ACTUATED) and \
            any(s in self.sensors for s in PASSIVE)
        self.tracker = Tracker(design, self.sensors, self.sigma, initial=self.initial,
                               alpha=alpha)
        limited = design.limits is not None and design.limits.any
        self._chunk = CHUNK if limited else CHUNK_UNLIMITED
        self.unwrap = bool(unwrap)
        self.covariance = bool(covariance)
        self._yaw = YawUnwrapper(design.symmetry_axis) if self.unwrap else None

    # ---------------------------------------------------------------- public
    def joints(self, readings_deg: np.ndarray) -> np.ndarray:
        """Joint angles (n, m) rad of readings (n, m) deg, through the reading model.

        Examples
        --------
        >>> from spmkin import Design
        >>> d = Design.preset("haptic").with_sensor_model(offsets={"theta1A": 0.1})  # rad
        >>> s = StreamSolver(d, ("theta1A", "theta1B", "theta1C", "theta3A"), 1e-3)
        >>> bool(np.allclose(s.joints(np.array([[np.degrees(0.1), 0.0, 0.0, 0.0]])), 0.0))
        True
        """
        z = np.radians(np.asarray(readings_deg, dtype=float))
        if not self.design.has_sensor_model:
            return np.ascontiguousarray(z)
        return np.ascontiguousarray(np.column_stack(
            [joints_from_readings(self.design, s, z[:, i]) for i, s in enumerate(self.sensors)]))

    def solve(self, readings_deg: np.ndarray) -> Solved:
        """Readings (n, m) deg, in time order -> :class:`Solved`.

        Examples
        --------
        >>> from spmkin import Design, inverse_kinematics, geodesic_angle
        >>> d = Design.preset("haptic")
        >>> s = StreamSolver(d, ("theta1A", "theta1B", "theta1C", "theta3A"), np.radians(0.04))
        >>> R = d.central_rotation(np.array([0.2, 0.4]))
        >>> j = np.degrees(inverse_kinematics(d, R).joints)[:, [0, 1, 2, 6]]
        >>> out = s.solve(j)
        >>> out.status.tolist(), bool(geodesic_angle(out.R, R).max() < 1e-9)
        ([0, 0], True)
        """
        z = np.radians(np.asarray(readings_deg, dtype=float))
        n = z.shape[0]
        if n == 0:
            return Solved(np.empty((0, 3, 3)), np.empty(0), np.empty(0, np.int8), [])
        chunk = self._chunk
        if n > chunk:
            parts = [self.solve(readings_deg[i:i + chunk]) for i in range(0, n, chunk)]
            return Solved(np.concatenate([p.R for p in parts]),
                          np.concatenate([p.sigma for p in parts]),
                          np.concatenate([p.status for p in parts]),
                          [e for p in parts for e in p.error],
                          yaw=np.concatenate([p.yaw for p in parts]) if self.unwrap else None,
                          cov=(np.concatenate([p.cov for p in parts if p.cov is not None])
                               if self.covariance else None))
        res = self.tracker.run({s: z[:, i] for i, s in enumerate(self.sensors)})
        R = res.R.copy()
        cov = res.covariance
        status = np.zeros(n, np.int8)
        error = [""] * n
        code = res.status
        bad = np.flatnonzero(code != Status.OK)
        reasons = res.reason if bad.size else ()
        for i in bad:
            c = int(code[i])
            if c == Status.GLITCH:
                status[i] = GLITCH
                error[i] = f"sensor {res.dropped[i]} inconsistent with the others (dropped)"
            elif c in (Status.INCONSISTENT, Status.NEAR_SINGULAR) and np.isfinite(R[i]).all():
                status[i] = c
                error[i] = str(reasons[i])
            else:  # no orientation: the tracker's own verdict (not converged, ...)
                status[i] = c if c in NO_ORIENTATION else UNREACHABLE
                error[i] = str(reasons[i]) or reason_of(c)
        return self._finish(R, cov, status, error)

    def warm_up(self) -> None:
        """Load the compiled kernels of every path before the first sample (the tracker's
        state is restored afterwards).

        Examples
        --------
        >>> from spmkin import Design
        >>> s = StreamSolver(Design.preset("haptic"), ("theta1A", "theta1B", "theta1C", "theta3A"),
        ...                  1e-3, unwrap=True)
        >>> s.warm_up()  # every kernel loaded; the tracker and the unwrapper start afresh
        >>> s.solve(np.array([[170.0, -170.0, 10.0, 0.0]])).status.tolist()
        [1]
        """

        R = self.design.central_rotation(np.linspace(-np.pi, np.pi, 12, endpoint=False))
        angles, _, ok = joint_sensitivities(self.design, R)
        if ok.any():
            joints = angles[np.flatnonzero(ok)[0]]
            z = np.degrees([readings_from_joints(self.design, s, joints[ALL_SENSORS.index(s)])
                            for s in self.sensors])
            for rows in (1, 2):
                out = self.solve(np.repeat(z[None, :], rows, axis=0))
            euler_quaternion_fast(np.nan_to_num(out.R))  # the records' angles
        self.tracker.reset(self.initial)
        if self.unwrap:
            self._yaw = YawUnwrapper(self.design.symmetry_axis)

    # ---------------------------------------------------------------- pieces
    def _near_error(self, sigma: float) -> str:
        return (f"uncertainty {math.degrees(sigma):.3g} deg is over {self.near_singular:g} x "
                "the sensor noise")

    def _finish(self, R, cov, status, error) -> Solved:
        sigma = largest_sigma(cov)
        near = np.flatnonzero((status == OK) & ~(sigma <= self.limit))
        for i in near:
            status[i] = NEAR_SINGULAR
            error[i] = self._near_error(sigma[i])
        none = _NO_ORIENTATION[status]
        if none.any():
            R[none] = np.nan
            sigma[none] = np.nan
        yaw = None
        if self._yaw is not None:
            yaw = np.array([self._yaw.update(r) for r in R])
        full = None
        if self.covariance:
            full = np.array(cov, dtype=float, copy=True)
            if none.any():
                full[none] = np.nan
        return Solved(R, sigma, status, error, yaw=yaw, cov=full)
