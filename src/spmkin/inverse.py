"""Inverse kinematics: actuated and passive joint angles of every leg for a platform rotation.

Leg K closes when ``w_K . v_K = cos(alpha2)``. With ``w_K(t)`` on the cone about ``u_K`` this is
``a cos t + b sin t = c`` (closed form): ``t = atan2(b, a) - s_K arccos(c / sqrt(a^2 + b^2))``,
the sign ``s_K`` being the leg's working mode.

Continuous motor commands
-------------------------
The closed form gives ``theta1`` on the circle, wrapped to (-pi, pi]. A motor that turns
without limit (a coaxial design such as Orbita3d turning about its axis) needs the angle on the
turn nearest its previous command ``p``: ``theta1 = w + 2 pi k`` with ``w`` the wrapped answer
and ``k = floor((p - w) / (2 pi) + 1/2)`` the integer that brings it nearest ``p``, that is
``theta1 = p + wrap(w - p)`` with ``wrap`` into (-pi, pi]. **Tie rule**: at exactly half a turn
from ``p`` the command turns forward, ``theta1 = p + pi`` (the (-pi, pi] convention of every
angle of the contract). On the first turn (``k = 0``) the command is the wrapped answer bit for
bit. Along a path (a batch along the first axis, :func:`unwrap_turns`) each sample takes the
turn nearest the one before: ``k_n = k_{n-1} + floor((w_{n-1} - w_n) / (2 pi) + 1/2)``, in
integers, so the command is ``w_n + 2 pi k_n`` with no accumulated rounding; this is
``numpy.unwrap(w, axis=0)`` on any path whose steps are below half a turn (to rounding: numpy
adds corrections that are multiples of 2 pi only to rounding), and differs from it only on a
step of exactly -pi, which numpy keeps backward and this rule turns forward. Samples that are
not solved (NaN) are skipped: the next solved one continues from the last solved one.

**Joint limits** are positions on the circle (:class:`spmkin.JointLimits`, a range through pi
when ``lo > hi``): they are checked on the wrapped angle, so a pose is OUT_OF_LIMITS or not
whatever turn its command is on. A theta1 range narrower than a turn is a stop the motor cannot
pass, so such a motor never turns without limit and its commands stay on one turn; a limit on
the number of turns (a cable that winds up) is not modelled: bound ``theta1`` yourself.

Examples
--------
>>> import numpy as np, spmkin
>>> d = spmkin.Design.preset("as_built_haptic")
>>> ik = inverse_kinematics(d, spmkin.rotation_from_euler(*np.radians([150, 45, 60])))
>>> bool(ik.ok), np.round(np.degrees(ik.theta1), 4).tolist()
(True, [59.523, 54.5237, 87.4929])
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._kernels.inverse import ik_parallel, ik_serial, passive_parallel, passive_serial
from ._kernels.inverse import is_rotation as is_rotation  # re-exported
from ._kernels.jit import dispatch
from .boundary import as_working_mode
from .design import Design, within_range
from .errors import InputError, NotARotationError
from .results import Verdict
from .rotations import ROTATION_TOLERANCE, as_real_array, as_rotation, require_finite
from .sensors import ALL_SENSORS, readings_from_joints, sensor_names
from .status import BAD_INPUT, DEGENERATE, OK, OUT_OF_LIMITS, UNREACHABLE

IK_OK = OK
IK_UNREACHABLE = UNREACHABLE
IK_DEGENERATE = DEGENERATE  # v_K along u_K: theta1_K undefined
IK_OUT_OF_LIMITS = OUT_OF_LIMITS  # reachable, but a joint is outside the design's limits
TWO_PI = 2.0 * math.pi


class IKSolution(Verdict):
    """Result of :func:`inverse_kinematics`.

    Attributes
    ----------
    theta1, theta2, theta3 : ndarray, shape (..., 3)
        Actuated, first passive and second passive joint angles of legs A, B, C (rad, in
        (-pi, pi]; ``theta1`` on the turn nearest ``previous`` when it was given); NaN where
        the sample is unreachable or degenerate (kept where OUT_OF_LIMITS). The passive
        angles are finished on first access (a second compiled pass over the batch): callers
        that need only the actuated angles do not pay for them.
    status : ndarray of int8, shape (...)
        A :class:`spmkin.status.Status` code: OK, UNREACHABLE (a leg cannot close),
        DEGENERATE (``v_K`` along ``u_K``) or OUT_OF_LIMITS (reachable, but a joint is outside
        the design's joint limits; the angles are kept).
    reach : ndarray, shape (...)
        ``max_K |c_K| / sqrt(a_K^2 + b_K^2)``: below 1 reachable, 1 at a leg's serial
        singularity, above 1 unreachable.
    leg : ndarray of int8, shape (...)
        The leg (0..2) that cannot close, -1 where none.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    >>> ik = spmkin.inverse_kinematics(d, np.stack([R, np.eye(3)]))
    >>> ik.theta1.shape, ik.status.tolist(), ik.leg.tolist()
    ((2, 3), [0, 1], [-1, 2])
    >>> np.round(np.degrees(ik.theta1[0]), 6).tolist()
    [59.523035, 55.046119, 86.86855]
    >>> bool(np.isnan(ik.theta1[1]).all()), round(float(ik.reach[0]), 6)
    (True, 0.397712)
    """

    __slots__ = ("theta1", "_theta2", "_theta3", "status", "reach", "leg", "_pending",
                 "_design", "_limit", "_reason")

    def __init__(self, theta1, theta2, theta3, status, reach, leg, pending=None, design=None):
        self._design = design
        self._limit = None  # (...) int: the joint (0..8, 9 = actuator separation) out of limits
        self.theta1 = theta1
        self._theta2 = theta2
        self._theta3 = theta3
        self.status = status
        self.reach = reach
        self.leg = leg
        self._pending = pending  # (packed design, flat R) until the passive pass has run
        self._reason: Any = None  # built once, on first use (the result is immutable)

    def _finish(self) -> None:
        if self._pending is not None:
            P, R = self._pending
            t2 = self._theta2.reshape(-1, 3)
            t3 = self._theta3.reshape(-1, 3)
            run = dispatch(R.shape[0], passive_serial, passive_parallel)
            run(P, R, t2, t3)
            self._pending = None

    @property
    def theta2(self) -> np.ndarray:
        """(..., 3) the first passive joint angles theta2A..C (rad), NaN where not ``ok``.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> ik = spmkin.inverse_kinematics(d, R)
        >>> np.round(np.degrees(ik.theta2), 6).tolist()
        [-77.783591, -88.524287, -108.64169]
        """
        self._finish()
        return self._theta2

    @property
    def theta3(self) -> np.ndarray:
        """(..., 3) the second passive joint angles theta3A..C (rad), NaN where not ``ok``.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> ik = spmkin.inverse_kinematics(d, R)
        >>> np.round(np.degrees(ik.theta3), 6).tolist()
        [141.618533, 159.9196, 146.61791]
        """
        self._finish()
        return self._theta3

    @property
    def joints(self) -> np.ndarray:
        """(..., 9) all joint angles in sensor order theta1A..C, theta2A..C, theta3A..C.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> ik = spmkin.inverse_kinematics(d, d.central_rotation(np.linspace(0.4, 0.6, 4)))
        >>> ik.joints.shape
        (4, 9)
        >>> bool(np.array_equal(ik.joints[..., 6:], ik.theta3))
        True
        """
        return np.concatenate([self.theta1, self.theta2, self.theta3], axis=-1)

    def _describe(self, idx) -> str:
        """Why sample ``idx`` is not ok: the ``reason`` (see :class:`spmkin.results.Verdict`).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> spmkin.inverse_kinematics(d, np.stack([R, np.eye(3)])).reason.tolist()
        ['', 'unreachable: leg C cannot close (|c|/rho = 1.00713 > 1)']
        >>> spmkin.inverse_kinematics(d.with_limits({"theta2A": (-0.1, 0.1)}), R).reason
        'outside the joint limits: theta2A = -77.7836 deg not in [-5.7296, 5.7296] deg'
        """
        if self.status[idx] == IK_UNREACHABLE:
            r = float(self.reach[idx])
            text = f"{r:.6g}" if f"{r:.6g}" != "1" else f"1 + {r - 1.0:.2g}"  # just beyond
            return (f"unreachable: leg {'ABC'[self.leg[idx]]} cannot close "
                    f"(|c|/rho = {text} > 1)")
        if self.status[idx] == IK_OUT_OF_LIMITS:
            j = int(self._limit[idx])
            if j == 9:
                return "outside the joint limits: actuator separation"
            x = float(self.joints[idx][j])  # a multi-turn command: on the circle
            value = math.degrees(math.atan2(math.sin(x), math.cos(x)) if j < 3 else x)
            lo, hi = (math.degrees(v) for v in self._design.limits.ranges[j])
            return (f"outside the joint limits: {ALL_SENSORS[j]} = {value:.4f} deg not in "
                    f"[{lo:.4f}, {hi:.4f}] deg")
        return "degenerate: a platform axis lies along its base axis"

    def readings(self, design: Design | None = None, sensors=None) -> dict[str, np.ndarray]:
        """The readings a real device would give at these joint angles.

        ``z_j = wrap(d_j theta_j + o_j)`` with the design's sensor model (offsets and
        directions), per sensor name; NaN where the sample is not reachable.

        Parameters
        ----------
        design : Design, optional
            The design whose sensor model is applied (default: the one solved for).
        sensors : sequence of str, optional
            Sensor names (default all nine).

        Examples
        --------
        >>> import numpy as np
        >>> from spmkin import Design, inverse_kinematics
        >>> d = Design.preset("haptic").with_sensor_model(offsets={"theta1A": 0.1})
        >>> ik = inverse_kinematics(d, d.central_rotation(0.5))
        >>> bool(np.isclose(ik.readings()["theta1A"] - ik.theta1[..., 0], 0.1))
        True
        """
        design = design if design is not None else self._design
        names = ALL_SENSORS if sensors is None else sensor_names(sensors)
        joints = self.joints
        solved = np.isfinite(joints).all(axis=-1)
        joints = np.where(solved[..., None], joints, 0.0)  # the model refuses NaN
        out = {}
        for name in names:
            j = ALL_SENSORS.index(name)
            out[name] = np.where(solved, readings_from_joints(design, name, joints[..., j]),
                                 np.nan)
        return out


def inverse_kinematics(design: Design, R, working_mode=None, previous=None) -> IKSolution:
    """Joint angles of the three legs for platform rotations ``R``.

    Parameters
    ----------
    design : Design
    R : array_like, shape (..., 3, 3)
        Platform rotations (platform to base frame).
    working_mode : None, sequence of 3 ints, or array_like (..., 3)
        The branch ``s_K`` of each leg (+1 or -1); default ``design.working_mode``.
    previous : None or array_like (..., 3)
        The previous motor commands (rad, finite, any turn), broadcast against R's leading
        shape: ``theta1`` is then given on the turn nearest them (continuous motor commands,
        see the module docstring; at exactly half a turn, forward). Default: wrapped to
        (-pi, pi]. The joint limits are checked on the wrapped angle either way.

    Returns
    -------
    IKSolution
        ``theta1``, ``theta2``, ``theta3`` (..., 3) in rad, ``ok`` and ``reason`` (...).

    Raises
    ------
    InputError, NotARotationError
        Wrong shape, a non-finite value, or a matrix that is not a rotation; ``previous`` not
        finite real numbers broadcastable to ``R.shape[:-2] + (3,)``.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("orbita3d")
    >>> ik = inverse_kinematics(d, d.central_rotation(np.radians([0.0, 90.0])))
    >>> (np.round(np.degrees(ik.theta1), 6) + 0.0).tolist()  # a pure yaw turns all three motors
    [[0.0, 0.0, 0.0], [90.0, 90.0, 90.0]]
    >>> bool(ik.ok.all())
    True

    Every working mode of the haptic design at one pose (the batch of modes broadcasts):

    >>> d = spmkin.Design.preset("haptic")
    >>> R = np.broadcast_to(spmkin.rotation_from_euler(*np.radians([150, 45, 60])), (8, 3, 3))
    >>> ik8 = inverse_kinematics(d, R, working_mode=all_working_modes())
    >>> ik8.theta1.shape, bool(ik8.ok.all())
    ((8, 3), True)

    Orbita3d turned by 190 deg about its axis, the motors last commanded at 170 deg: the
    command goes on to 190 deg instead of jumping to -170 deg.

    >>> d = spmkin.Design.preset("orbita3d")
    >>> R = d.central_rotation(np.radians(190.0))
    >>> np.round(np.degrees(inverse_kinematics(d, R).theta1), 6).tolist()
    [-170.0, -170.0, -170.0]
    >>> prev = np.radians([170.0, 170.0, 170.0])
    >>> np.round(np.degrees(inverse_kinematics(d, R, previous=prev).theta1), 6).tolist()
    [190.0, 190.0, 190.0]
    """
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")
    given = R
    R = as_real_array(R, "R")
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise InputError(f"Expected R as rotation matrices of shape (..., 3, 3), got shape "
                         f"{R.shape}")
    shape = R.shape[:-2]
    prev = None if previous is None else previous_array(previous, shape)
    flat = np.ascontiguousarray(R.reshape(-1, 3, 3))
    n = flat.shape[0]
    wm = working_mode_array(design, working_mode, shape).reshape(-1, 3)
    t1 = np.empty((n, 3))
    t2 = np.empty((n, 3))
    t3 = np.empty((n, 3))
    status = np.empty(n, np.int8)
    worst = np.empty(n, np.int8)
    reach = np.empty(n)
    run = dispatch(n, ik_serial, ik_parallel)
    bad = run(design.kernel_params.packed, flat, wm, t1, t2, t3, status, worst, reach,
              ROTATION_TOLERANCE)
    if bad:
        as_rotation(R)  # raises with the index and the defect of the first bad matrix
        idx = np.unravel_index(int(np.argmax(status == BAD_INPUT)), shape)
        raise NotARotationError(f"Expected R as rotation matrices, got one that is not at index "
                            f"{tuple(map(int, idx))}")
    # the passive pass reads R later: keep a private copy unless it is already our own
    own = flat.copy() if np.may_share_memory(flat, given) else flat
    sol = IKSolution(
        t1.reshape(shape + (3,)), t2.reshape(shape + (3,)), t3.reshape(shape + (3,)),
        status.reshape(shape), reach.reshape(shape), worst.reshape(shape),
        (design.kernel_params.packed, own), design,
    )
    if design.limits is not None and design.limits.any:
        _apply_limits(design, sol)  # on the wrapped angles
    if prev is not None:
        sol.theta1 = nearest_turn(sol.theta1, prev)
    return sol


def previous_array(previous, shape: tuple) -> np.ndarray:
    """``previous`` motor commands as finite floats broadcast to ``shape + (3,)``, or a typed
    error.

    Raises
    ------
    InputError
        Not real numbers, not finite, or not broadcastable to ``shape + (3,)``.

    Examples
    --------
    >>> previous_array([0.0, 1.0, 2.0], (2,)).shape
    (2, 3)
    >>> previous_array([0.0, 1.0], (2,))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected previous as motor commands of shape (..., 3) that ...
    """
    prev = as_real_array(previous, "previous")
    require_finite(prev, "previous")
    try:
        return np.broadcast_to(prev, shape + (3,))
    except ValueError:
        raise InputError(f"Expected previous as motor commands of shape (..., 3) that "
                         f"broadcast to {shape + (3,)}, got shape {prev.shape}") from None


def nearest_turn(theta, previous) -> np.ndarray:
    """``theta + 2 pi k`` (elementwise) with the integer ``k`` that brings it nearest
    ``previous``: ``previous + wrap(theta - previous)``, wrap into (-pi, pi] (at exactly half a
    turn the result is ``previous + pi``). ``theta`` itself where ``k = 0``; NaN stays NaN, and
    a NaN ``previous`` leaves ``theta`` as it is.

    Examples
    --------
    >>> import numpy as np
    >>> nearest_turn(np.array([-3.0, 0.5]), np.array([3.0, 13.0])).round(6).tolist()
    [3.283185, 13.066371]
    >>> float(nearest_turn(0.0, np.pi))  # half a turn: forward
    6.283185307179586
    """
    theta = as_real_array(theta, "theta")  # NaN allowed: unknown
    k = np.floor((as_real_array(previous, "previous") - theta) / TWO_PI + 0.5)
    return theta + TWO_PI * np.where(np.isnan(k), 0.0, k)


def unwrap_turns(theta, previous=None) -> np.ndarray:
    """Continuous angles along the first axis of ``theta`` (n, ...): each sample on the turn
    nearest the sample before (the first one nearest ``previous`` if given, else as it is).

    ``theta_n + 2 pi k_n`` with integer ``k_n`` (see the module docstring): equal to
    ``numpy.unwrap(theta, axis=0)`` where every step is below half a turn; a step of exactly
    half a turn goes forward. NaN samples are skipped (kept NaN, the next one continues from
    the last finite one).

    Parameters
    ----------
    theta : array_like (n, ...)
        Wrapped angles (rad), NaN where unknown.
    previous : None or array_like broadcastable to ``theta.shape[1:]``
        The angle before the first sample (NaN entries: none).

    Examples
    --------
    >>> import numpy as np
    >>> w = np.radians([170.0, -170.0, np.nan, -100.0, 0.0, 100.0, -100.0])
    >>> np.round(np.degrees(unwrap_turns(w)), 6).tolist()
    [170.0, 190.0, nan, 260.0, 360.0, 460.0, 620.0]
    >>> np.round(np.degrees(unwrap_turns(w[:2], previous=-np.pi)), 6).tolist()
    [-190.0, -170.0]
    """
    theta = as_real_array(theta, "theta")  # NaN allowed: unknown
    if theta.ndim == 0 or theta.shape[0] == 0:
        return theta.copy()
    n = theta.shape[0]
    valid = ~np.isnan(theta)
    index = np.arange(n).reshape((n,) + (1,) * (theta.ndim - 1))
    last = np.maximum.accumulate(np.where(valid, index, -1), axis=0)
    before = np.concatenate([np.full((1,) + theta.shape[1:], -1), last[:-1]], axis=0)
    prev_w = np.take_along_axis(theta, np.maximum(before, 0), axis=0)
    with np.errstate(invalid="ignore"):
        step = np.floor((prev_w - theta) / TWO_PI + 0.5)
    step = np.where(valid & (before >= 0), step, 0.0)
    if previous is not None:
        p = np.broadcast_to(as_real_array(previous, "previous"), theta.shape[1:])
        first = np.floor((p - theta) / TWO_PI + 0.5)
        step = np.where(valid & (before < 0) & ~np.isnan(first), first, step)
    return theta + TWO_PI * np.cumsum(step, axis=0)


class ContinuousIK:
    """Continuous motor commands for a control loop or a path: the inverse kinematics with
    ``theta1`` on the turn nearest the last command (see the module docstring).

    The state is the last command of each motor (NaN: none yet); :meth:`command` answers one
    sample (or a batch of devices) and keeps its solved commands, :meth:`path` a sequence along
    the first axis and keeps its last solved row. A sample that is not solved (unreachable,
    degenerate) leaves the state as it was. OUT_OF_LIMITS samples keep their angles, so they
    are commands too (check ``ok``).

    Parameters
    ----------
    design : Design
    working_mode : optional
        As for :func:`inverse_kinematics`.
    previous : None or array_like (..., 3)
        The motors' present commands (rad), if known.

    Examples
    --------
    Five turns of yaw on Orbita3d, a sample every 90 deg, in a loop:

    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("orbita3d")
    >>> c = ContinuousIK(d)
    >>> yaw = np.radians(np.arange(0, 1801, 90))
    >>> cmd = [c.command(d.central_rotation(a)).theta1[0] for a in yaw]
    >>> round(float(np.degrees(cmd[-1])), 6), round(float(np.degrees(np.diff(cmd)).max()), 6)
    (1800.0, 90.0)

    The same path as one batch:

    >>> sol = ContinuousIK(d).path(d.central_rotation(yaw))
    >>> bool(np.allclose(sol.theta1[:, 0], cmd))
    True
    """

    def __init__(self, design: Design, working_mode=None, previous=None) -> None:
        if not isinstance(design, Design):
            raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")
        self.design = design
        if working_mode is not None:
            as_working_mode(working_mode)  # refused now, not at the first command
        self.working_mode = working_mode
        self._previous: np.ndarray | None = None
        if previous is not None:
            self.reset(previous)

    @property
    def previous(self) -> np.ndarray | None:
        """The last command of each motor (rad, NaN where none yet), or None before the first.

        Examples
        --------
        >>> import spmkin
        >>> ContinuousIK(spmkin.Design.preset("orbita3d"), previous=[0.0, 1.0, 2.0]).previous
        array([0., 1., 2.])
        """
        return None if self._previous is None else self._previous.copy()

    def reset(self, previous=None) -> None:
        """Forget the last commands, or set them (rad, finite, shape (..., 3)).

        Examples
        --------
        >>> import spmkin
        >>> c = ContinuousIK(spmkin.Design.preset("orbita3d"), previous=[7.0, 7.0, 7.0])
        >>> c.reset(); c.previous is None
        True
        """
        if previous is None:
            self._previous = None
            return
        prev = as_real_array(previous, "previous")
        require_finite(prev, "previous")
        if prev.shape[-1:] != (3,):
            raise InputError(f"Expected previous as motor commands of shape (..., 3), got "
                             f"shape {prev.shape}")
        self._previous = prev.copy()

    def command(self, R) -> IKSolution:
        """The inverse kinematics of ``R`` (..., 3, 3), ``theta1`` nearest the last commands;
        the solved commands become the new state.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("orbita3d")
        >>> c = ContinuousIK(d)
        >>> [round(float(np.degrees(c.command(d.central_rotation(np.radians(a))).theta1[0])), 6)
        ...  for a in (170, -170, -90)]
        [170.0, 190.0, 270.0]
        """
        sol = inverse_kinematics(self.design, R, self.working_mode)
        prev = self._previous
        if prev is not None:
            try:
                prev = np.broadcast_to(prev, sol.theta1.shape)
            except ValueError:
                raise InputError(f"Expected R with leading shape {prev.shape[:-1]} (as the "
                                 f"last commands), got shape {np.shape(R)}") from None
            sol.theta1 = nearest_turn(sol.theta1, prev)
            self._previous = np.where(np.isnan(sol.theta1), prev, sol.theta1)
        else:
            self._previous = sol.theta1.copy()
        return sol

    def path(self, R) -> IKSolution:
        """The inverse kinematics along a path ``R`` (n, ..., 3, 3) (the first axis in order),
        each ``theta1`` on the turn nearest the one before (the first nearest the last
        commands); the last solved row of each motor becomes the state.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("orbita3d")
        >>> sol = ContinuousIK(d).path(d.central_rotation(np.linspace(0, 6 * np.pi, 61)))
        >>> round(float(np.degrees(sol.theta1[-1, 0])), 6)
        1080.0
        """
        sol = inverse_kinematics(self.design, R, self.working_mode)
        t = sol.theta1
        if t.ndim < 2:
            raise InputError(f"Expected R as a path of rotations (n, ..., 3, 3), got shape "
                             f"{np.shape(R)}")
        prev = self._previous
        if prev is not None:
            try:
                prev = np.broadcast_to(prev, t.shape[1:])
            except ValueError:
                raise InputError(f"Expected R of shape (n, {', '.join(map(str, prev.shape[:-1]))}"
                                 f"{', ' if prev.ndim > 1 else ''}3, 3) (as the last commands), "
                                 f"got shape {np.shape(R)}") from None
        sol.theta1 = unwrap_turns(t, prev)
        if t.shape[0]:
            index = np.arange(t.shape[0]).reshape((-1,) + (1,) * (t.ndim - 1))
            last = np.max(np.where(np.isnan(sol.theta1), -1, index), axis=0)
            kept = np.take_along_axis(sol.theta1, np.maximum(last, 0)[None], axis=0)[0]
            old = np.full(t.shape[1:], np.nan) if prev is None else prev
            self._previous = np.where(last >= 0, kept, old)
        return sol


def outside_limits(design: Design, joints: np.ndarray) -> np.ndarray:
    """(...) int: the first joint (0..8 in sensor order, 9 = actuator separation) outside the
    design's limits for joint angles (..., 9), -1 where all are inside (or NaN).

    Examples
    --------
    >>> import numpy as np
    >>> from spmkin import Design
    >>> d = Design.preset("haptic").with_limits({"theta1B": (-0.5, 0.5)})
    >>> int(outside_limits(d, np.array([0.0, 1.0] + [0.0] * 7)))
    1
    """
    joints = np.asarray(joints, dtype=float)
    first = np.full(joints.shape[:-1], -1, dtype=np.int8)
    lim = design.limits
    if lim is None:
        return first
    finite = np.all(np.isfinite(joints[..., :3]), axis=-1)
    for j, r in enumerate(lim.ranges):
        if r is None:
            continue
        bad = ~within_range(joints[..., j], *r) & np.isfinite(joints[..., j]) & (first < 0)
        first[bad] = j
    if lim.actuator_separation is not None:
        m = design.kernel_params.m
        u = design.kernel_params.u
        s = np.array([math.atan2(float(np.cross(m[0], m[k]) @ u[k]), float(m[0] @ m[k]))
                      for k in range(3)])
        az = joints[..., :3] + s
        sep = np.mod(np.roll(az, -1, axis=-1) - az, 2 * math.pi)
        lo, hi = lim.actuator_separation
        bad = (np.any((sep < lo) | (sep > hi), axis=-1)) & finite & (first < 0)
        first[bad] = 9
    return first


def _apply_limits(design: Design, sol: IKSolution) -> None:
    reachable = sol.status == IK_OK
    if not np.any(reachable):
        return
    first = outside_limits(design, sol.joints)
    bad = reachable & (first >= 0)
    sol.status[bad] = IK_OUT_OF_LIMITS
    sol._limit = first


def working_mode_array(design: Design, working_mode, shape) -> np.ndarray:
    """The working modes (+1/-1) of a batch of shape ``shape`` as a float array: (1, 3) for one
    mode for the whole batch (no copy), else ``shape + (3,)``; ``None`` is the design's.

    Raises
    ------
    InputError
        Not +1/-1 values of shape (..., 3), or not broadcastable to ``shape + (3,)``.

    Examples
    --------
    >>> from spmkin import Design
    >>> d = Design.preset("haptic")
    >>> working_mode_array(d, None, (5,)).shape
    (1, 3)
    >>> working_mode_array(d, [[1, 1, -1]] * 5, (5,)).shape
    (5, 3)
    """
    if working_mode is None:
        wm = design.kernel_params.working_mode
    else:
        wm = as_working_mode(working_mode)
    if wm.ndim == 1:
        return wm.reshape(1, 3)  # one working mode for the whole batch: no copy
    try:
        return np.ascontiguousarray(np.broadcast_to(wm, shape + (3,)))
    except ValueError:
        raise InputError(f"Expected working_mode of a shape that broadcasts to {shape + (3,)}, "
                         f"got shape {wm.shape}") from None


def all_working_modes() -> np.ndarray:
    """(8, 3) the 2^3 working modes, in the order (+,+,+), (+,+,-), ..., (-,-,-).

    Examples
    --------
    >>> modes = all_working_modes()
    >>> modes.shape, modes[:3].tolist()
    ((8, 3), [[1.0, 1.0, 1.0], [1.0, 1.0, -1.0], [1.0, -1.0, 1.0]])
    """
    return np.array([[1 - 2 * ((i >> (2 - k)) & 1) for k in range(3)] for i in range(8)],
                    dtype=float)


__all__ = ["ContinuousIK", "IKSolution", "inverse_kinematics", "all_working_modes",
           "nearest_turn", "unwrap_turns"]
