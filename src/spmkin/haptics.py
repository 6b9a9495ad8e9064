"""Haptic rendering: virtual springs, walls and torques turned into motor torques.

A :class:`Renderer` adds up, in {B} (N m), the platform torques of

- a spring-damper towards a target orientation ``R_t``: ``tau = k e - c omega`` with the
  rotation vector ``e = log(R_t R^T)`` (in {B}, rad; the rotation that takes the platform to
  the target) and the angular velocity ``omega`` (rad/s, in {B}); ``k`` in N m/rad, ``c`` in
  N m s/rad. It is the gradient of the energy ``E = k |e|^2 / 2``: moving the platform by a
  small rotation ``delta`` (``R -> exp([delta]_x) R``) changes ``e`` by ``-J^-1(e) delta``
  (``J`` the Jacobian of the exponential map), and ``e^T J^-1(e) = e^T``, so ``dE = -k e .
  delta``: the spring's torque is exactly ``k e`` (checked against finite differences of ``E``
  in the tests);
- a wall: a cone of half-angle ``a`` about a unit axis ``n_w`` (in {B}) that a pointer ``p``
  of the platform (unit, in {P}, default its z axis) must stay inside. With ``x = R p`` and
  the angle ``t = angle(n_w, x)``, outside the cone (``t > a``) the wall pushes back with
  ``tau = -(k_w (t - a) + c_w max(0, omega . q)) q``, ``q = unit(n_w x x)`` (rotating about
  ``q`` tilts ``x`` away from the axis): the gradient of ``k_w (t - a)^2 / 2`` plus a damper
  on the motion into the wall only; inside the cone it is exactly zero;
- a constant torque.

The demand ``tau_d`` becomes motor torques ``tau_m = J^T tau_d`` (:mod:`spmkin.statics`).
Motors have limits ``|tau_m_K| <= L_K``: if one is exceeded, all three are scaled by the one
factor ``s = min_K L_K / |tau_m_K|`` (never clipped per motor), so the platform receives ``s
tau_d``, the demanded direction with less magnitude, and the status is SATURATED. Where the
pose cannot be rendered (unreachable, a non-finite input) the motor torques are 0 and the
status says why; near a parallel singularity (NEAR_SINGULAR, the rule of
:mod:`spmkin.statics`) the scaled torques are still given (finite, the direction kept) but the
status is not ok.

The angular velocity comes from successive orientations: ``omega_k = log(R_k R_{k-1}^T) /
(t_k - t_{k-1})`` in {B} (:class:`VelocityEstimator`, :func:`estimate_angular_velocity`), the
exact constant angular velocity that carries one to the other.

Examples
--------
>>> import numpy as np, spmkin
>>> from spmkin.haptics import Renderer, Spring
>>> d = spmkin.Design.preset("haptic")
>>> R0 = d.central_rotation(np.radians(30.0))
>>> target = spmkin.rotation_from_rotvec([0.0, 0.0, 0.1]) @ R0
>>> r = Renderer(d, limits=[1.0, 1.0, 1.0], spring=Spring(target, stiffness=2.0))
>>> step = r.step(R0, np.zeros(3))
>>> (np.round(step.tau_platform, 6) + 0.0).tolist(), step.status.name
([0.0, 0.0, 0.2], 'OK')
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._kernels.haptics import (
    NOUT,
    NPARAM,
    relative_rotvec,
    render_one,
    render_parallel,
    render_serial,
)
from ._kernels.jit import dispatch
from .boundary import as_limit
from .design import Design
from .errors import InputError, NotARotationError
from .jacobians import PARALLEL_TOLERANCE
from .results import Verdict
from .rotations import ROTATION_TOLERANCE, as_positive, as_real_array, as_rotation, require_finite
from .status import BAD_INPUT, Status, reason_of


def _nonnegative(value, name: str) -> float:
    return as_limit(value, name, allow_zero=True)


def _unit3(value, name: str) -> np.ndarray:
    v = as_real_array(value, name)
    if v.shape != (3,):
        raise InputError(f"Expected {name} of shape (3,), got shape {v.shape}")
    require_finite(v, name)
    norm = float(np.linalg.norm(v))
    if norm == 0.0:
        raise InputError(f"Expected {name} as a nonzero vector, got {v.tolist()}")
    return v / norm


@dataclass(frozen=True)
class Spring:
    """A spring-damper towards ``target`` (a rotation): ``stiffness`` N m/rad, ``damping`` N m
    s/rad.

    Examples
    --------
    >>> Spring(np.eye(3), stiffness=1.5).damping
    0.0
    """

    target: object
    stiffness: float
    damping: float = 0.0


@dataclass(frozen=True)
class Wall:
    """A cone wall: the platform's ``pointer`` (unit, in {P}) stays within ``half_angle`` (rad)
    of ``axis`` (in {B}; default the design's symmetry axis), pushed back with ``stiffness`` N
    m/rad and ``damping`` N m s/rad.

    Examples
    --------
    >>> Wall(half_angle=0.4, stiffness=5.0).pointer
    (0.0, 0.0, 1.0)
    """

    half_angle: float
    stiffness: float
    axis: object = None
    damping: float = 0.0
    pointer: object = (0.0, 0.0, 1.0)


class RenderStep:
    """One rendered sample.

    Attributes
    ----------
    tau_motor : ndarray (3,)
        Motor torques to command (N m): 0 where the pose cannot be rendered.
    tau_platform : ndarray (3,)
        The platform torque they produce (N m, {B}): ``scale * demand``.
    demand : ndarray (3,)
        The platform torque asked for by the spring, the wall and the constant torque.
    scale : float
        The common saturation factor (1 when within the limits, 0 when nothing is rendered).
    condition : float
        ``eta_A = 1 / cond(A)`` of the pose.
    theta1 : ndarray (3,)
    status : Status
        OK, SATURATED, NEAR_SINGULAR, UNREACHABLE, DEGENERATE or BAD_INPUT.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> r = Renderer(spmkin.Design.preset("haptic"), [1.0, 1.0, 1.0], torque=[0.0, 0.0, 0.1])
    >>> step = r.step(np.eye(3), np.zeros(3))  # outside the workspace
    >>> step.status.name, step.tau_motor.tolist(), step.ok
    ('UNREACHABLE', [0.0, 0.0, 0.0], False)
    """

    __slots__ = ("tau_motor", "tau_platform", "demand", "scale", "condition", "theta1",
                 "status")

    def __init__(self, row: np.ndarray):
        self.tau_motor = row[0:3]
        self.tau_platform = row[3:6]
        self.demand = row[6:9]
        self.scale = float(row[9])
        self.condition = float(row[10])
        self.theta1 = row[NOUT:NOUT + 3]
        self.status = Status(int(row[NOUT + 3]))

    @property
    def ok(self) -> bool:
        """The demand is rendered as asked (status OK).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("orbita3d")
        >>> Renderer(d, [1.0, 1.0, 1.0]).step(np.eye(3), np.zeros(3)).ok
        True
        """
        return self.status == Status.OK

    @property
    def reason(self) -> str:
        """Why the demand is not rendered as asked ("" if ok).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("orbita3d")
        >>> r = Renderer(d, [0.1, 0.1, 0.1], torque=[0.0, 0.0, 1.0])
        >>> r.step(np.eye(3), np.zeros(3)).reason  # doctest: +ELLIPSIS
        'saturated: ... (scale 0.3)'
        """
        return _describe(int(self.status), self.scale, self.condition)


def _describe(code: int, scale: float, condition: float) -> str:
    if code == Status.SATURATED:
        return f"{reason_of(code)} (scale {scale:.3g})"
    if code == Status.NEAR_SINGULAR:
        return (f"near-singular: parallel singularity, 1/cond(A) = {condition:.3g} < "
                f"{PARALLEL_TOLERANCE:g}: the device cannot render a torque here")
    return reason_of(code)


class Rendering(Verdict):
    """A rendered batch: the attributes of :class:`RenderStep` with a leading batch shape, and
    ``status`` (int8), ``ok`` and ``reason`` per sample.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("orbita3d")
    >>> out = Renderer(d, [1.0, 1.0, 1.0], torque=[0, 0, 0.3]).render(np.eye(3), np.zeros(3))
    >>> (np.round(out.tau_motor, 12) + 0.0).tolist(), out.ok.tolist()
    ([0.1, 0.1, 0.1], True)
    """

    def __init__(self, out: np.ndarray, theta1: np.ndarray, status: np.ndarray):
        self.tau_motor = out[..., 0:3]
        self.tau_platform = out[..., 3:6]
        self.demand = out[..., 6:9]
        self.scale = out[..., 9]
        self.condition = out[..., 10]
        self.theta1 = theta1
        self.status = status

    def _describe(self, idx) -> str:
        """Why sample ``idx`` is not ok: the ``reason`` (see :class:`spmkin.results.Verdict`).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> r = Renderer(spmkin.Design.preset("haptic"), [1.0, 1.0, 1.0])
        >>> r.render(np.stack([np.eye(3)] * 2), np.zeros(3)).ok.tolist()
        [False, False]
        >>> r.render(np.eye(3), np.zeros(3)).reason
        'unreachable: the pose is outside the workspace of the working mode'
        """
        return _describe(int(self.status[idx]), float(self.scale[idx]),
                         float(self.condition[idx]))


class Renderer:
    """Turns a spring-damper, a wall and a constant torque into saturated motor torques.

    Parameters
    ----------
    design : Design
    limits : array_like (3,)
        Positive motor torque limits (N m).
    spring : Spring, optional
    wall : Wall, optional
    torque : array_like (3,), optional
        A constant platform torque (N m, {B}), e.g. the gravity compensation of
        :func:`spmkin.statics.gravity_torques`' ``tau_platform``.

    Everything is validated here; :meth:`step` (one sample, for a control loop) and
    :meth:`render` (a batch) then go straight to the compiled kernel, with equal results.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> R0 = d.central_rotation(np.radians(30.0))
    >>> r = Renderer(d, [0.5, 0.5, 0.5], spring=Spring(R0, 2.0, damping=0.05))
    >>> step = r.step(R0, np.array([0.0, 0.0, 1.0]))  # moving at 1 rad/s: the damper brakes
    >>> (np.round(step.demand, 6) + 0.0).tolist(), step.status.name
    ([0.0, 0.0, -0.05], 'OK')
    """

    def __init__(self, design: Design, limits, *, spring: Spring | None = None,
                 wall: Wall | None = None, torque=None):
        if not isinstance(design, Design):
            raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")
        self.design = design
        self._P = design.kernel_params.packed
        lim = as_real_array(limits, "limits")
        if lim.shape != (3,) or not np.all(np.isfinite(lim)) or not np.all(lim > 0):
            raise InputError(f"Expected limits as three positive torques (N m), got "
                             f"{np.asarray(limits).tolist()}")
        p = np.zeros(NPARAM)
        p[23:26] = lim
        p[0:9] = np.eye(3).ravel()
        if spring is not None:
            if not isinstance(spring, Spring):
                raise InputError(f"Expected spring as a spmkin.haptics.Spring, got "
                                 f"{type(spring).__name__}")
            target = as_rotation(spring.target, name="spring.target")
            if target.shape != (3, 3):
                raise InputError(f"Expected spring.target of shape (3, 3), got {target.shape}")
            p[0:9] = target.ravel()
            p[9] = _nonnegative(spring.stiffness, "spring.stiffness")
            p[10] = _nonnegative(spring.damping, "spring.damping")
            p[26] = 1.0
        if wall is not None:
            if not isinstance(wall, Wall):
                raise InputError(f"Expected wall as a spmkin.haptics.Wall, got "
                                 f"{type(wall).__name__}")
            axis = design.symmetry_axis if wall.axis is None else wall.axis
            p[11:14] = _unit3(axis, "wall.axis")
            p[14:17] = _unit3(wall.pointer, "wall.pointer")
            half = as_positive(wall.half_angle, "wall.half_angle")
            if half >= math.pi:
                raise InputError(f"Expected wall.half_angle below pi (rad), got {half!r}")
            p[17] = half
            p[18] = _nonnegative(wall.stiffness, "wall.stiffness")
            p[19] = _nonnegative(wall.damping, "wall.damping")
            p[27] = 1.0
        if torque is not None:
            t = as_real_array(torque, "torque")
            if t.shape != (3,):
                raise InputError(f"Expected torque of shape (3,), got shape {t.shape}")
            require_finite(t, "torque")
            p[20:23] = t
        self._params = p
        self.spring, self.wall = spring, wall

    def set_target(self, target) -> None:
        """Move the spring's target (a (3, 3) rotation, checked); needs a spring.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("orbita3d")
        >>> r = Renderer(d, [1.0, 1.0, 1.0], spring=Spring(np.eye(3), 1.0))
        >>> r.set_target(spmkin.rotation_from_rotvec([0.0, 0.0, 0.2]))
        >>> np.round(r.step(np.eye(3), np.zeros(3)).tau_platform, 6).tolist()
        [0.0, 0.0, 0.2]
        """
        if self._params[26] == 0.0:
            raise InputError("Expected a Renderer with a spring to set its target, got none")
        target = as_rotation(target, name="target")
        if target.shape != (3, 3):
            raise InputError(f"Expected target of shape (3, 3), got {target.shape}")
        self._params[0:9] = target.ravel()

    def step(self, R: np.ndarray, omega: np.ndarray) -> RenderStep:
        """Render one sample: ``R`` a (3, 3) rotation and ``omega`` (3,) rad/s, float64 arrays.

        Not checked per call beyond the kernel's own test (a non-finite value or a matrix that
        is not a rotation gives BAD_INPUT and zero torques).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("orbita3d")
        >>> r = Renderer(d, [1.0, 1.0, 1.0], torque=[0.0, 0.0, 0.3])
        >>> (np.round(r.step(np.eye(3), np.zeros(3)).tau_motor, 12) + 0.0).tolist()
        [0.1, 0.1, 0.1]
        """
        out = np.empty(NOUT + 4)
        render_one(self._P, R, omega, self._params, out, ROTATION_TOLERANCE)
        return RenderStep(out)

    def render(self, R, omega) -> Rendering:
        """Render a batch: ``R`` (..., 3, 3), ``omega`` (..., 3) broadcast against it.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("orbita3d")
        >>> r = Renderer(d, [1.0, 1.0, 1.0], spring=Spring(np.eye(3), 1.0))
        >>> R = spmkin.rotation_from_rotvec([[0.0, 0.0, 0.1], [0.0, 0.0, -0.2]])
        >>> np.round(r.render(R, np.zeros(3)).tau_platform[:, 2], 6).tolist()
        [-0.1, 0.2]
        """
        R = as_real_array(R, "R")
        if R.ndim < 2 or R.shape[-2:] != (3, 3):
            raise InputError(f"Expected R as rotation matrices of shape (..., 3, 3), got "
                             f"shape {R.shape}")
        w = as_real_array(omega, "omega")
        if w.ndim < 1 or w.shape[-1] != 3:
            raise InputError(f"Expected omega of shape (..., 3), got shape {w.shape}")
        require_finite(w, "omega")
        try:
            shape = np.broadcast_shapes(R.shape[:-2], w.shape[:-1])
        except ValueError:
            raise InputError(f"Expected R (..., 3, 3) and omega (..., 3) of broadcastable "
                             f"batch shapes, got {R.shape} and {w.shape}") from None
        flat = np.ascontiguousarray(np.broadcast_to(R, shape + (3, 3)).reshape(-1, 3, 3))
        wf = np.ascontiguousarray(np.broadcast_to(w, shape + (3,)).reshape(-1, 3))
        n = flat.shape[0]
        t1 = np.empty((n, 3))
        out = np.empty((n, NOUT))
        status = np.empty(n, np.int8)
        run = dispatch(n, render_serial, render_parallel)
        bad = run(self._P, flat, wf, self._params, t1, out, status, ROTATION_TOLERANCE)
        if bad:
            as_rotation(R)
            idx = np.unravel_index(int(np.argmax(status == BAD_INPUT)), shape)
            raise NotARotationError(f"Expected R as rotation matrices, got one that is not at "
                                    f"index {tuple(map(int, idx))}")
        return Rendering(out.reshape(shape + (NOUT,)), t1.reshape(shape + (3,)),
                         status.reshape(shape))


class VelocityEstimator:
    """The angular velocity from successive orientations and their times (a 1 kHz loop).

    ``update(R, t)`` returns ``log(R_k R_{k-1}^T) / (t_k - t_{k-1})`` (rad/s, in {B}), zero on
    the first sample and after :meth:`reset`; with ``cutoff`` (Hz) a first-order low-pass
    filter ``omega <- omega + g (raw - omega)``, ``g = dt / (dt + 1 / (2 pi cutoff))``, tames
    the differentiated noise. A time that does not increase raises InputError.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> est = VelocityEstimator()
    >>> est.update(np.eye(3), 0.0).tolist()
    [0.0, 0.0, 0.0]
    >>> R = spmkin.rotation_from_rotvec([0.0, 0.002, 0.0])
    >>> (np.round(est.update(R, 0.001), 12) + 0.0).tolist()
    [0.0, 2.0, 0.0]
    """

    def __init__(self, cutoff: float | None = None):
        self.cutoff = None if cutoff is None else as_positive(cutoff, "cutoff")
        self.reset()

    def reset(self) -> None:
        """Forget the previous sample.

        Examples
        --------
        >>> est = VelocityEstimator()
        >>> est.reset()
        """
        self._prev: np.ndarray | None = None
        self._t = 0.0
        self._omega = np.zeros(3)

    def update(self, R: np.ndarray, t: float) -> np.ndarray:
        """The angular velocity (3,) at the sample ``R`` (a (3, 3) rotation) taken at ``t`` (s).

        Examples
        --------
        >>> import numpy as np
        >>> est = VelocityEstimator(cutoff=50.0)
        >>> _ = est.update(np.eye(3), 0.0)
        >>> bool(np.all(est.update(np.eye(3), 0.001) == 0.0))
        True
        """
        if self._prev is None:
            self._prev = np.array(R, dtype=float)
            self._t = float(t)
            return self._omega.copy()
        dt = float(t) - self._t
        if not dt > 0.0:
            raise InputError(f"Expected t increasing, got {t!r} after {self._t!r}")
        e0, e1, e2 = relative_rotvec(R, self._prev)
        raw = np.array((e0 / dt, e1 / dt, e2 / dt))
        if self.cutoff is None:
            self._omega = raw
        else:
            g = dt / (dt + 1.0 / (2.0 * math.pi * self.cutoff))
            self._omega = self._omega + g * (raw - self._omega)
        self._prev = np.array(R, dtype=float)
        self._t = float(t)
        return self._omega.copy()


def estimate_angular_velocity(R, t) -> np.ndarray:
    """The angular velocity (N, 3) of a sampled motion ``R`` (N, 3, 3) at times ``t`` (N,):
    row k is ``log(R_k R_{k-1}^T) / (t_k - t_{k-1})`` in {B}, row 0 repeats row 1 (zero for
    one sample).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> t = np.arange(4) * 0.01
    >>> R = spmkin.rotation_from_rotvec(np.outer(t, [0.0, 0.0, 3.0]))
    >>> np.round(estimate_angular_velocity(R, t), 9).tolist()[0]
    [0.0, 0.0, 3.0]
    """
    R = as_rotation(R)
    t = as_real_array(t, "t")
    if R.ndim != 3 or t.shape != R.shape[:1]:
        raise InputError(f"Expected R (N, 3, 3) and t (N,), got shapes {R.shape} and {t.shape}")
    require_finite(t, "t")
    dt = np.diff(t)
    if not np.all(dt > 0):
        k = int(np.argmax(~(dt > 0))) + 1
        raise InputError(f"Expected t increasing, got t[{k}] = {t[k]!r} after {t[k - 1]!r}")
    out = np.zeros((len(R), 3))
    for k in range(1, len(R)):
        out[k] = np.asarray(relative_rotvec(R[k], R[k - 1])) / dt[k - 1]
    if len(R) > 1:
        out[0] = out[1]
    return out


__all__ = ["RenderStep", "Renderer", "Rendering", "Spring", "VelocityEstimator", "Wall",
           "estimate_angular_velocity"]
