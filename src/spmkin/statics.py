"""Velocities and torques: the velocity equation and its dual, payload gravity, torque capacity.

The contract is the section "Velocities and torques" of ``docs/CONVENTIONS.md``.

Velocities
    ``omega`` (rad/s, in {B}) is the angular velocity of the platform, ``dR/dt = [omega]_x R``.
    Differentiating the loop closure ``w_K . v_K = cos(alpha2_K)`` with ``dw_K/dt =
    dtheta1_K u_K x w_K`` and ``dv_K/dt = omega x v_K`` gives, per leg, ``(w_K x v_K) . omega
    = ((u_K x w_K) . v_K) dtheta1_K``: the velocity equation ``A omega = B dtheta1`` of
    :mod:`spmkin.jacobians` (row K of ``A`` is ``(w_K x v_K)^T``, ``B = diag(b)``, ``b_K =
    (u_K x w_K) . v_K``). Hence ``omega = J dtheta1`` with ``J = inv(A) B`` (needs inv(A):
    unbounded at a parallel singularity, det A = 0) and ``dtheta1 = inv(B) A omega`` (needs
    inv(B): unbounded at a serial singularity, some b_K = 0).

Passive rates
    Each leg is a serial chain base -> proximal link (about ``u_K``) -> distal link (about
    ``w_K``) -> platform (about ``v_K``), and the joint angles of ``docs/CONVENTIONS.md`` grow
    with the relative rotation about their axis, so ``omega = dtheta1_K u_K + dtheta2_K w_K +
    dtheta3_K v_K`` for every K. With ``s = omega - dtheta1_K u_K = dtheta2_K w_K + dtheta3_K
    v_K``: crossing with ``v_K`` and with ``w_K`` gives ``dtheta2_K = (s x v_K) . n / |n|^2``
    and ``dtheta3_K = (w_K x s) . n / |n|^2``, ``n = w_K x v_K`` (``|n| = sin alpha2_K``).

Torques (power balance)
    ``tau_motor`` (N m) are the actuator torques about ``u_K``, ``tau_platform`` (N m, in {B})
    the torque the mechanism applies to the platform about the centre. With massless,
    frictionless links the power in equals the power out, ``tau_motor . dtheta1 =
    tau_platform . omega`` for every motion, so ``tau_motor = J^T tau_platform = B inv(A)^T
    tau_platform`` (needs inv(A)) and ``tau_platform = inv(J)^T tau_motor = A^T inv(B)
    tau_motor`` (needs inv(B)). Using ``J^T`` where ``inv(J)^T`` is meant breaks that balance.

Payload gravity
    The platform and its load have mass ``m`` (kg), centre of mass ``c`` in {P} (m); gravity
    ``g`` in {B} (m/s^2, default ``(0, 0, -9.81)``). Gravity's torque about the centre is ``(R
    c) x (m g)``; holding the platform still takes ``tau_platform = -(R c) x (m g)`` and
    ``tau_motor = J^T tau_platform``. Equivalently ``tau_motor_K = dV/dtheta1_K`` with the
    potential energy ``V = -m g . (R c)`` (virtual work), which is how the tests check it.

Torque capacity
    With motor limits ``|tau_motor_K| <= L_K``, the platform torques available are the image of
    that box under ``A^T inv(B)``. Along a unit direction ``d`` the largest is ``t(d) = 1 /
    max_K (|(J^T d)_K| / L_K)``; over all directions its minimum (the torque available in
    every direction, "isotropic") is ``min_K L_K / |J e_K|`` (``J e_K`` is the platform
    torque direction that loads motor K alone... more precisely the column K of J), attained
    along ``J e_K / |J e_K|`` for the minimising K (``weakest``). Both are computed through
    the cofactors of ``A`` (``inv(A) = C^T / det A``) so they go to 0, never to inf or NaN,
    at a parallel singularity: they need no inverse, and their status is OK wherever the pose
    is reachable.

Status
    Every function takes a batch of rotations ``R`` (..., 3, 3) (the actuated angles come
    from the inverse kinematics in the design's working mode; joint limits are not applied,
    the maps hold at any assembled pose) and returns a small result with ``status``, ``ok``
    and ``reason`` per sample: UNREACHABLE or DEGENERATE where the inverse kinematics fails
    (NaN values), NEAR_SINGULAR where the matrix the map inverts is within the tolerances of
    :mod:`spmkin.jacobians` of a singularity (``eta_A = 1 / cond(A) < PARALLEL_TOLERANCE`` for
    the maps through inv(A), the serial measure ``min_K |b_K| / (sin alpha1_K sin alpha2_K) <
    SINGULAR_TOLERANCE`` for those through inv(B)); the measure is in ``condition`` and the
    value stays finite unless the matrix is exactly singular (then NaN, never inf). Bad
    arguments raise :class:`spmkin.errors.InputError` naming the argument.

:class:`Prepared` is the per-sample path for a control loop: one design validated once, one
(3, 3) rotation and one (3,) vector per call, straight to the compiled kernel.

Examples
--------
>>> import numpy as np, spmkin
>>> from spmkin import statics
>>> d = spmkin.Design.preset("haptic")
>>> R = d.central_rotation(np.radians(30.0))
>>> np.round(statics.motor_torques(d, R, [0.0, 0.0, 1.0]).value, 6).tolist()
[-0.746266, -0.579766, -0.159823]
>>> np.round(statics.platform_torque(d, R, [1.0, 0.0, 0.0]).value, 6).tolist()
[1.0, -0.532667, -1.140346]
"""

from __future__ import annotations

import numpy as np

from ._kernels.jit import dispatch
from ._kernels.statics import (
    GRAVITY,
    OMEGA,
    RATES,
    TAU_MOTOR,
    TAU_PLATFORM,
    capacity_parallel,
    capacity_serial,
    jacobian_one,
    map_one,
    map_parallel,
    map_serial,
)
from .design import Design
from .errors import InputError, NotARotationError
from .jacobians import PARALLEL_TOLERANCE, SINGULAR_TOLERANCE
from .results import Verdict
from .rotations import ROTATION_TOLERANCE, as_real_array, as_rotation, require_finite
from .status import BAD_INPUT, Status, reason_of

#: Gravity in {B} (m/s^2) unless given.
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)

#: Which matrix each map inverts: "A" (parallel) or "B" (serial).
_INVERTS = {OMEGA: "A", RATES: "B", TAU_PLATFORM: "B", TAU_MOTOR: "A", GRAVITY: "A"}


def _near_reason(inverts: str, condition: float) -> str:
    if inverts == "A":
        return (f"near-singular: parallel singularity, 1/cond(A) = {condition:.3g} < "
                f"{PARALLEL_TOLERANCE:g} (this map needs inv(A))")
    return (f"near-singular: serial singularity, serial measure {condition:.3g} < "
            f"{SINGULAR_TOLERANCE:g} (this map needs inv(B))")


class StaticsResult(Verdict):
    """One velocity or torque map over a batch, with a per-sample status.

    Attributes
    ----------
    value : ndarray, shape (..., 3)
        The mapped vector (``quantity`` names it: omega, dtheta1, tau_platform, tau_motor);
        NaN where the pose is unreachable or the inverted matrix exactly singular.
    quantity : str
    theta1 : ndarray, shape (..., 3)
        The actuated angles of the pose (inverse kinematics, working mode of the design).
    condition : ndarray, shape (...)
        ``eta_A = 1 / cond(A)`` for the maps through inv(A) (``inverts == "A"``), the serial
        measure for those through inv(B).
    inverts : str
        "A" or "B".
    status : ndarray of int8, shape (...)
        :class:`spmkin.status.Status` codes (see the module doc).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> from spmkin.statics import angular_velocity
    >>> d = spmkin.Design.preset("agile_eye")
    >>> res = angular_velocity(d, d.central_rotation(0.0), [1.0, 0.0, 0.0])
    >>> res.quantity, bool(res.ok), (np.round(res.value, 12) + 0.0).tolist()
    ('omega', True, [1.0, 0.0, 0.0])
    """

    def __init__(self, quantity: str, value, theta1, condition, status, inverts: str):
        self.quantity = quantity
        self.value = value
        self.theta1 = theta1
        self.condition = condition
        self.status = status
        self.inverts = inverts

    def _describe(self, idx) -> str:
        """Why sample ``idx`` is not ok: the ``reason`` (see :class:`spmkin.results.Verdict`).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> res = spmkin.statics.motor_torques(d, d.central_rotation(np.radians(50)), [0, 0, 1])
        >>> res.reason  # doctest: +ELLIPSIS
        'near-singular: parallel singularity, 1/cond(A) = ... < 2e-06 (this map needs inv(A))'
        """
        code = int(self.status[idx])
        if code == Status.NEAR_SINGULAR:
            return _near_reason(self.inverts, float(self.condition[idx]))
        return reason_of(code)


class JointRates(StaticsResult):
    """:class:`StaticsResult` of :func:`joint_rates`: ``value`` is ``dtheta1``, and the passive
    rates ``dtheta2`` (about ``w_K``) and ``dtheta3`` (about ``v_K``), (..., 3) each, rad/s.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> r = spmkin.statics.joint_rates(d, d.central_rotation(0.5), [0.0, 0.0, 0.1])
    >>> r.dtheta1.shape, r.dtheta2.shape, r.dtheta3.shape
    ((3,), (3,), (3,))
    """

    def __init__(self, value, passive, theta1, condition, status):
        super().__init__("dtheta1", value, theta1, condition, status, "B")
        self.dtheta1 = value
        self.dtheta2 = passive[..., :3]
        self.dtheta3 = passive[..., 3:]


class GravityResult(StaticsResult):
    """:class:`StaticsResult` of :func:`gravity_torques`: ``value`` is ``tau_motor`` (N m), the
    motor torques that hold the payload still; ``tau_platform`` (..., 3) the platform torque
    they produce, ``-(R c) x (m g)`` (N m, in {B}).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> g = spmkin.statics.gravity_torques(d, d.central_rotation(np.radians(30)), 0.5,
    ...                                    [0.0, 0.0, 0.05])
    >>> (np.round(g.tau_platform, 6) + 0.0).tolist(), np.round(g.tau_motor, 6).tolist()
    ([0.141595, -0.141595, 0.0], [0.059462, -0.083037, 0.023576])
    """

    def __init__(self, value, tau_platform, theta1, condition, status):
        super().__init__("tau_motor", value, theta1, condition, status, "A")
        self.tau_motor = value
        self.tau_platform = tau_platform


def _check_design(design) -> None:
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")


def _vector(x, name: str, size: int = 3) -> np.ndarray:
    x = as_real_array(x, name)
    if x.ndim < 1 or x.shape[-1] != size:
        raise InputError(f"Expected {name} of shape (..., {size}), got shape {x.shape}")
    require_finite(x, name)
    return x


def _rotations(R) -> np.ndarray:
    R = as_real_array(R, "R")
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise InputError(f"Expected R as rotation matrices of shape (..., 3, 3), got shape "
                         f"{R.shape}")
    return R


def _raise_bad(R: np.ndarray, status: np.ndarray, shape) -> None:
    as_rotation(R)  # raises with the index and the defect of the first bad matrix
    idx = np.unravel_index(int(np.argmax(status == BAD_INPUT)), shape)
    raise NotARotationError(f"Expected R as rotation matrices, got one that is not at index "
                            f"{tuple(map(int, idx))}")


def _run(design: Design, R, mode: int, x, name: str):
    """The kernel ``mode`` over the broadcast batch of R and x: value, aux, theta1, condition,
    status, each of the batch shape."""
    _check_design(design)
    R = _rotations(R)
    if mode == GRAVITY:
        shape = R.shape[:-2]
        xs = np.ascontiguousarray(x, dtype=float).reshape(1, 6)
    else:
        x = _vector(x, name)
        try:
            shape = np.broadcast_shapes(R.shape[:-2], x.shape[:-1])
        except ValueError:
            raise InputError(f"Expected R (..., 3, 3) and {name} (..., 3) of broadcastable "
                             f"batch shapes, got {R.shape} and {x.shape}") from None
        xs = np.ascontiguousarray(np.broadcast_to(x, shape + (3,)).reshape(-1, 3))
    flat = np.ascontiguousarray(np.broadcast_to(R, shape + (3, 3)).reshape(-1, 3, 3))
    n = flat.shape[0]
    t1 = np.empty((n, 3))
    y = np.empty((n, 3))
    aux = np.empty((n, 6 if mode == RATES else 3))
    cond = np.empty(n)
    status = np.empty(n, np.int8)
    run = dispatch(n, map_serial, map_parallel)
    bad = run(design.kernel_params.packed, flat, mode, xs, t1, y, aux, cond, status,
              ROTATION_TOLERANCE)
    if bad:
        _raise_bad(R, status, shape)
    return (y.reshape(shape + (3,)), aux.reshape(shape + aux.shape[-1:]),
            t1.reshape(shape + (3,)), cond.reshape(shape), status.reshape(shape))


def _result(quantity: str, mode: int, design: Design, R, x, name: str) -> StaticsResult:
    y, _aux, t1, cond, status = _run(design, R, mode, x, name)
    return StaticsResult(quantity, y, t1, cond, status, _INVERTS[mode])


def angular_velocity(design: Design, R, dtheta1) -> StaticsResult:
    """The platform's angular velocity ``omega = J dtheta1`` (rad/s, in {B}), ``J = inv(A) B``.

    Parameters
    ----------
    design : Design
    R : array_like, shape (..., 3, 3)
        Platform rotations.
    dtheta1 : array_like, shape (..., 3)
        Actuated rates (rad/s); broadcast against R.

    Returns
    -------
    StaticsResult
        ``value`` is omega; NEAR_SINGULAR near a parallel singularity (``condition`` is
        ``eta_A``).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("orbita3d")
    >>> res = angular_velocity(d, np.eye(3), [1.0, 1.0, 1.0])  # all motors together: a yaw
    >>> (np.round(res.value, 12) + 0.0).tolist()
    [0.0, 0.0, 1.0]
    """
    return _result("omega", OMEGA, design, R, dtheta1, "dtheta1")


def actuated_rates(design: Design, R, omega) -> StaticsResult:
    """The actuated rates ``dtheta1 = inv(B) A omega`` (rad/s) of an angular velocity omega.

    Finite at a parallel singularity; NEAR_SINGULAR near a serial one (``condition`` is the
    serial measure).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("orbita3d")
    >>> (np.round(actuated_rates(d, np.eye(3), [0.0, 0.0, 2.0]).value, 12) + 0.0).tolist()
    [2.0, 2.0, 2.0]
    """
    return _result("dtheta1", RATES, design, R, omega, "omega")


def joint_rates(design: Design, R, omega) -> JointRates:
    """All joint rates of an angular velocity: ``dtheta1 = inv(B) A omega`` and the passive
    rates from ``omega = dtheta1_K u_K + dtheta2_K w_K + dtheta3_K v_K`` (module doc).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("orbita3d")
    >>> r = joint_rates(d, np.eye(3), [0.0, 0.0, 1.0])  # a pure yaw turns no passive joint
    >>> (np.round(r.dtheta2, 12) + 0.0).tolist(), (np.round(r.dtheta3, 12) + 0.0).tolist()
    ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    """
    y, aux, t1, cond, status = _run(design, R, RATES, omega, "omega")
    return JointRates(y, aux, t1, cond, status)


def platform_torque(design: Design, R, tau_motor) -> StaticsResult:
    """The torque on the platform ``tau_platform = A^T inv(B) tau_motor`` (N m, in {B}) that
    motor torques ``tau_motor`` (N m, about ``u_K``) produce.

    NEAR_SINGULAR near a serial singularity (``condition`` is the serial measure).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("orbita3d")
    >>> (np.round(platform_torque(d, np.eye(3), [1.0, 1.0, 1.0]).value, 12) + 0.0).tolist()
    [0.0, 0.0, 3.0]
    """
    return _result("tau_platform", TAU_PLATFORM, design, R, tau_motor, "tau_motor")


def motor_torques(design: Design, R, tau_platform) -> StaticsResult:
    """The motor torques ``tau_motor = J^T tau_platform`` (N m) that make the mechanism exert
    ``tau_platform`` (N m, in {B}) on the platform.

    NEAR_SINGULAR near a parallel singularity (``condition`` is ``eta_A``).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("orbita3d")
    >>> R = spmkin.rotation_from_rotvec([np.radians(10.0), 0.0, 0.0])
    >>> np.round(motor_torques(d, R, [0.0, 0.0, 1.0]).value, 6).tolist()
    [0.333623, 0.401823, 0.264553]
    """
    return _result("tau_motor", TAU_MOTOR, design, R, tau_platform, "tau_platform")


def _payload(mass, com, gravity) -> np.ndarray:
    m = as_real_array(mass, "mass")
    if m.ndim != 0 or not (np.isfinite(m) and m >= 0):
        raise InputError(f"Expected mass as one finite number >= 0 (kg), got {mass!r}")
    c = _vector(com, "com")
    g = _vector(gravity, "gravity")
    if c.shape != (3,) or g.shape != (3,):
        raise InputError(f"Expected com and gravity of shape (3,), got {c.shape} and "
                         f"{g.shape}")
    return np.concatenate([float(m) * c, g])


def gravity_torques(design: Design, R, mass, com, gravity=DEFAULT_GRAVITY) -> GravityResult:
    """The motor torques that hold a payload still against gravity.

    Parameters
    ----------
    design : Design
    R : array_like, shape (..., 3, 3)
    mass : float
        Mass of the platform and its load (kg).
    com : array_like, shape (3,)
        Their centre of mass in {P} (m).
    gravity : array_like, shape (3,)
        Gravity in {B} (m/s^2), default ``(0, 0, -9.81)``.

    Returns
    -------
    GravityResult
        ``tau_motor`` (= ``value``) and ``tau_platform = -(R c) x (m g)``; NEAR_SINGULAR near
        a parallel singularity.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("orbita3d")
    >>> R = spmkin.rotation_from_rotvec([np.radians(10.0), 0.0, 0.0])
    >>> np.round(gravity_torques(d, R, 0.5, [0.0, 0.0, 0.05]).tau_motor, 6).tolist()
    [-0.038642, 0.015284, 0.023359]
    """
    y, aux, t1, cond, status = _run(design, R, GRAVITY, _payload(mass, com, gravity), "")
    return GravityResult(y, aux, t1, cond, status)


class CapacityResult(Verdict):
    """Torque capacity over a batch of poses for given motor torque limits.

    Attributes
    ----------
    isotropic : ndarray, shape (...)
        The largest platform torque (N m) available in every direction: ``min_K L_K / |J
        e_K|``.
    weakest : ndarray, shape (..., 3)
        A unit direction (in {B}) along which only ``isotropic`` is available.
    along : ndarray, shape (...) or None
        The largest platform torque along the given direction (N m); None without one.
    eta_A : ndarray, shape (...)
        ``1 / cond(A)``: both capacities go to 0 at a parallel singularity.
    theta1, status : ndarray
        Actuated angles and :class:`spmkin.status.Status` codes (OK, or the inverse
        kinematics' failure: then NaN).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("agile_eye")
    >>> cap = spmkin.statics.torque_capacity(d, d.central_rotation(0.0), [2.0, 2.0, 2.0])
    >>> round(float(cap.isotropic), 12), bool(cap.ok)
    (2.0, True)
    """

    def __init__(self, isotropic, weakest, along, eta_A, theta1, status):
        self.isotropic = isotropic
        self.weakest = weakest
        self.along = along
        self.eta_A = eta_A
        self.theta1 = theta1
        self.status = status


def torque_capacity(design: Design, R, limits, direction=None) -> CapacityResult:
    """The platform torque available for motor torque limits ``|tau_motor_K| <= limits_K``.

    Parameters
    ----------
    design : Design
    R : array_like, shape (..., 3, 3)
    limits : array_like, shape (3,)
        Positive motor torque limits (N m).
    direction : array_like, shape (..., 3), optional
        A direction in {B} (normalised here) along which to report the capacity.

    Returns
    -------
    CapacityResult

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> cap = torque_capacity(d, d.central_rotation(np.radians([30.0, 50.0])), [1.0, 1.0, 1.0],
    ...                       direction=[0.0, 0.0, 1.0])
    >>> np.round(cap.along, 4).tolist()  # 50 deg: by the central parallel singularity
    [1.34, 0.0]
    >>> bool(cap.isotropic[0] <= cap.along[0]), cap.ok.tolist()
    (True, [True, True])
    """
    _check_design(design)
    R = _rotations(R)
    lim = _vector(limits, "limits")
    if lim.shape != (3,) or not (lim > 0).all():
        raise InputError(f"Expected limits as three positive torques (N m), got {lim.tolist()}")
    if direction is None:
        shape = R.shape[:-2]
        d = np.zeros((1, 3))
    else:
        dv = _vector(direction, "direction")
        norm = np.linalg.norm(dv, axis=-1, keepdims=True)
        if not (norm > 0).all():
            raise InputError("Expected direction as nonzero vectors, got a zero vector")
        try:
            shape = np.broadcast_shapes(R.shape[:-2], dv.shape[:-1])
        except ValueError:
            raise InputError(f"Expected R (..., 3, 3) and direction (..., 3) of broadcastable "
                             f"batch shapes, got {R.shape} and {dv.shape}") from None
        d = np.ascontiguousarray(np.broadcast_to(dv / norm, shape + (3,)).reshape(-1, 3))
    flat = np.ascontiguousarray(np.broadcast_to(R, shape + (3, 3)).reshape(-1, 3, 3))
    n = flat.shape[0]
    t1 = np.empty((n, 3))
    out = np.empty((n, 6))
    status = np.empty(n, np.int8)
    run = dispatch(n, capacity_serial, capacity_parallel)
    bad = run(design.kernel_params.packed, flat, np.ascontiguousarray(lim), d, t1, out, status,
              ROTATION_TOLERANCE)
    if bad:
        _raise_bad(R, status, shape)
    out = out.reshape(shape + (6,))
    along = None if direction is None else out[..., 1]
    return CapacityResult(out[..., 0], out[..., 2:5], along, out[..., 5],
                          t1.reshape(shape + (3,)), status.reshape(shape))


class Prepared:
    """The per-sample path of the maps for one design (a control loop at 1 kHz and more).

    The design and the payload are validated once here; each call takes one rotation ``R`` (a
    (3, 3) float64 array) and one (3,) float64 vector, goes straight to the compiled kernel
    and returns a new (3,) array. Nothing is checked per call beyond what the kernel does (a
    non-finite value or a matrix that is not a rotation gives NaN and BAD_INPUT); the status
    of the last call is in :attr:`status` (``ok``, ``condition``, ``theta1``, ``reason``).
    Values are those of the batch functions bit for bit.

    Parameters
    ----------
    design : Design
    mass, com, gravity
        The payload for :meth:`gravity_torques` (as :func:`gravity_torques`); default none.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> p = Prepared(d)
    >>> R = d.central_rotation(np.radians(30.0))
    >>> np.round(p.motor_torques(R, np.array([0.0, 0.0, 1.0])), 6).tolist()
    [-0.746266, -0.579766, -0.159823]
    >>> p.status == spmkin.Status.OK, round(p.condition, 4)
    (True, 0.3523)
    """

    def __init__(self, design: Design, mass=0.0, com=(0.0, 0.0, 0.0), gravity=DEFAULT_GRAVITY):
        _check_design(design)
        self.design = design
        self._P = design.kernel_params.packed
        self._payload = _payload(mass, com, gravity)
        self._info = np.full(8, np.nan)
        self._mode = OMEGA

    def angular_velocity(self, R: np.ndarray, dtheta1: np.ndarray) -> np.ndarray:
        """omega (3,) from the actuated rates (see :func:`angular_velocity`).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> p = Prepared(spmkin.Design.preset("orbita3d"))
        >>> (np.round(p.angular_velocity(np.eye(3), np.ones(3)), 12) + 0.0).tolist()
        [0.0, 0.0, 1.0]
        """
        out = np.empty(3)
        self._mode = OMEGA
        map_one(self._P, R, OMEGA, dtheta1, out, self._info, ROTATION_TOLERANCE)
        return out

    def actuated_rates(self, R: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """dtheta1 (3,) from omega (see :func:`actuated_rates`).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> p = Prepared(spmkin.Design.preset("orbita3d"))
        >>> (np.round(p.actuated_rates(np.eye(3), np.array([0.0, 0.0, 1.0])), 12) + 0).tolist()
        [1.0, 1.0, 1.0]
        """
        out = np.empty(3)
        self._mode = RATES
        map_one(self._P, R, RATES, omega, out, self._info, ROTATION_TOLERANCE)
        return out

    def platform_torque(self, R: np.ndarray, tau_motor: np.ndarray) -> np.ndarray:
        """tau_platform (3,) from motor torques (see :func:`platform_torque`).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> p = Prepared(spmkin.Design.preset("orbita3d"))
        >>> (np.round(p.platform_torque(np.eye(3), np.ones(3)), 12) + 0.0).tolist()
        [0.0, 0.0, 3.0]
        """
        out = np.empty(3)
        self._mode = TAU_PLATFORM
        map_one(self._P, R, TAU_PLATFORM, tau_motor, out, self._info, ROTATION_TOLERANCE)
        return out

    def motor_torques(self, R: np.ndarray, tau_platform: np.ndarray) -> np.ndarray:
        """tau_motor (3,) exerting tau_platform (see :func:`motor_torques`).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> p = Prepared(spmkin.Design.preset("orbita3d"))
        >>> (np.round(p.motor_torques(np.eye(3), np.array([0.0, 0.0, 3.0])), 12) + 0).tolist()
        [1.0, 1.0, 1.0]
        """
        out = np.empty(3)
        self._mode = TAU_MOTOR
        map_one(self._P, R, TAU_MOTOR, tau_platform, out, self._info, ROTATION_TOLERANCE)
        return out

    def gravity_torques(self, R: np.ndarray) -> np.ndarray:
        """tau_motor (3,) holding the payload of the constructor (see :func:`gravity_torques`);
        the platform torque is then in :attr:`tau_platform`.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> p = Prepared(d, mass=0.5, com=[0.0, 0.0, 0.05])
        >>> np.round(p.gravity_torques(d.central_rotation(np.radians(30))), 6).tolist()
        [0.059462, -0.083037, 0.023576]
        """
        out = np.empty(3)
        self._mode = GRAVITY
        map_one(self._P, R, GRAVITY, self._payload, out, self._info, ROTATION_TOLERANCE)
        return out

    def jacobian(self, R: np.ndarray) -> np.ndarray:
        """``J = inv(A) B`` (3, 3) at ``R`` (as :func:`spmkin.jacobian`, NaN where A is exactly
        singular); :attr:`condition` is then ``eta_A`` and the status follows the rule of
        :mod:`spmkin.jacobians` (parallel or serial).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = d.central_rotation(np.radians(30.0))
        >>> bool(np.allclose(Prepared(d).jacobian(R), spmkin.jacobian(d, R), atol=1e-12))
        True
        """
        J = np.empty((3, 3))
        self._mode = OMEGA
        jacobian_one(self._P, R, J, self._info, ROTATION_TOLERANCE)
        return J

    @property
    def status(self) -> Status:
        """The :class:`spmkin.status.Status` of the last call.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> p = Prepared(spmkin.Design.preset("haptic"))
        >>> _ = p.motor_torques(np.eye(3), np.zeros(3))
        >>> p.status.name
        'UNREACHABLE'
        """
        return Status(int(self._info[0]))

    @property
    def ok(self) -> bool:
        """The last call is OK.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> p = Prepared(spmkin.Design.preset("orbita3d"))
        >>> _ = p.motor_torques(np.eye(3), np.zeros(3))
        >>> p.ok
        True
        """
        return int(self._info[0]) == Status.OK

    @property
    def condition(self) -> float:
        """``eta_A`` or the serial measure of the last call (the one its map inverts).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> p = Prepared(spmkin.Design.preset("agile_eye"))
        >>> _ = p.motor_torques(p.design.central_rotation(0.0), np.zeros(3))
        >>> round(p.condition, 12)
        1.0
        """
        return float(self._info[1])

    @property
    def theta1(self) -> np.ndarray:
        """The actuated angles (3,) of the last call's pose.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> p = Prepared(spmkin.Design.preset("orbita3d"))
        >>> _ = p.motor_torques(np.eye(3), np.zeros(3))
        >>> (np.round(p.theta1, 12) + 0.0).tolist()
        [0.0, 0.0, 0.0]
        """
        return self._info[2:5].copy()

    @property
    def tau_platform(self) -> np.ndarray:
        """The platform torque (3,) of the last :meth:`gravity_torques` call.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> p = Prepared(d, mass=0.5, com=[0.0, 0.0, 0.05])
        >>> _ = p.gravity_torques(d.central_rotation(np.radians(30)))
        >>> (np.round(p.tau_platform, 6) + 0.0).tolist()
        [0.141595, -0.141595, 0.0]
        """
        return self._info[5:8].copy()

    @property
    def reason(self) -> str:
        """The sentence of the last call's status ("" if ok).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> p = Prepared(spmkin.Design.preset("orbita3d"))
        >>> _ = p.motor_torques(np.eye(3), np.array([np.nan, 0.0, 0.0]))
        >>> p.reason
        'bad input: a value is not finite'
        """
        code = int(self._info[0])
        if code == Status.NEAR_SINGULAR:
            return _near_reason(_INVERTS[self._mode], self.condition)
        return reason_of(code)


__all__ = ["DEFAULT_GRAVITY", "CapacityResult", "GravityResult", "JointRates", "Prepared",
           "StaticsResult", "actuated_rates", "angular_velocity", "gravity_torques",
           "joint_rates", "motor_torques", "platform_torque", "torque_capacity"]
