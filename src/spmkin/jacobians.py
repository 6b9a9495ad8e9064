"""Joint axes, velocity matrices, dexterity and singularity measures.

Velocity equation ``A @ omega = B @ dtheta1`` with row K of ``A`` equal to ``(w_K x v_K)^T``
and ``B = diag((u_K x w_K) . v_K)``; ``J = inv(A) @ B``. ``det(A) = 0`` is a parallel
(type-2) singularity, ``det(B) = 0`` a serial (type-1) one.

Every function takes a batch of rotations ``R`` (..., 3, 3) and, optionally, the actuated
angles ``theta1`` (..., 3); without them the inverse kinematics in the design's working mode
supplies them. Nothing raises for one bad sample: a pose that the working mode cannot reach
gives NaN, and :func:`velocity_analysis` (or ``return_status=True`` on each function) gives
the per-sample ``status`` (:class:`spmkin.status.Status`), ``ok`` and ``reason``:

- ``UNREACHABLE`` / ``DEGENERATE``: the inverse kinematics failed (no theta1 for this pose,
  or ``v_K`` along ``u_K``); every quantity is NaN.
- ``INCONSISTENT``: the given ``theta1`` does not close the loops with ``R`` (closure error
  above ``CLOSURE_TOLERANCE``); the quantities are computed but describe no configuration.
- ``NEAR_SINGULAR``: ``eta_A = 1 / cond(A)`` (scale-free: the smallest singular value of
  ``A`` over its largest) is below ``PARALLEL_TOLERANCE``, or the serial measure is below
  ``SINGULAR_TOLERANCE``; ``J`` is NaN where ``A`` is exactly singular, the dexterities are
  (close to) 0. ``PARALLEL_TOLERANCE`` is the distance rule of
  :func:`spmkin.forward_kinematics` (``NEAR_SINGULAR_DISTANCE``, 2e-6): to first order
  ``eta_A`` is the pose's distance (rad) to ``det A = 0``, so a pose the forward kinematics
  calls near-singular is near-singular here too (at the haptic design's
  ``central_rotation(np.radians(50))``, 8e-7 rad from its central singularity, ``eta_A`` is
  6.5e-7 and both say ``NEAR_SINGULAR``).

Bad arguments (wrong types or shapes, non-finite values, a matrix that is not a rotation)
raise :class:`spmkin.errors.InputError` naming the argument.

Examples
--------
>>> import numpy as np, spmkin
>>> ae = spmkin.Design.preset("agile_eye")
>>> round(float(dexterity(ae, ae.central_rotation(0.0))), 6)  # isotropic at its centre
1.0
>>> d = spmkin.Design.preset("haptic")
>>> np.round(parallel_dexterity(d, d.central_rotation(np.radians([30.0, 50.0]))), 4).tolist()
[0.3523, 0.0]
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from ._kernels.jit import dispatch
from ._kernels.statics import matrices_parallel, matrices_serial
from .boundary import as_actuated
from .design import Design, intermediate_axes_unchecked
from .errors import InputError
from .forward import NEAR_SINGULAR_DISTANCE
from .inverse import IK_DEGENERATE, inverse_kinematics
from .results import Verdict
from .rotations import ROTATION_TOLERANCE, as_real_array, as_rotation
from .status import Status, reason_of

#: Largest loop-closure error ``|w_K . v_K - cos(alpha2)|`` of a consistent (R, theta1).
CLOSURE_TOLERANCE = 1e-9
#: Below this, the serial measure flags the sample NEAR_SINGULAR.
SINGULAR_TOLERANCE = 1e-10
#: Below this, ``eta_A = 1 / cond(A)`` flags the sample NEAR_SINGULAR (a parallel singularity):
#: the forward kinematics' ``NEAR_SINGULAR_DISTANCE`` (rad), since to first order ``eta_A`` is
#: the distance to ``det A = 0``.
PARALLEL_TOLERANCE = NEAR_SINGULAR_DISTANCE


def _check_design(design) -> None:
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")


def _inputs(design: Design, R, theta1):
    """Checked R, theta1 (broadcast to one batch shape) and the initial status array."""
    _check_design(design)
    R = as_rotation(R)
    if theta1 is None:
        ik = inverse_kinematics(design, R)
        t1 = ik.theta1
        status = np.where(ik.ok, Status.OK,
                          np.where(ik.status == IK_DEGENERATE, Status.DEGENERATE,
                                   Status.UNREACHABLE)).astype(np.int8)
        return R, t1, status, False
    t1 = as_actuated(theta1)
    try:
        shape = np.broadcast_shapes(R.shape[:-2], t1.shape[:-1])
    except ValueError:
        raise InputError(f"Expected R (..., 3, 3) and theta1 (..., 3) of broadcastable batch "
                         f"shapes, got {R.shape} and {t1.shape}") from None
    R = np.broadcast_to(R, shape + (3, 3))
    t1 = np.broadcast_to(t1, shape + (3,))
    return R, t1, np.zeros(shape, np.int8), True


def _axes(design: Design, R: np.ndarray, t1: np.ndarray):
    shape = np.broadcast_shapes(R.shape[:-2], t1.shape[:-1])
    w = np.broadcast_to(intermediate_axes_unchecked(design, t1), shape + (3, 3))
    v = np.broadcast_to(np.einsum("...ij,kj->...ki", R, design.platform_axes), shape + (3, 3))
    u = np.broadcast_to(design.base_axes, shape + (3, 3))
    return u, w, v


def _inverse_condition(M: np.ndarray) -> np.ndarray:
    """1 / cond(M) (2-norm) per matrix; NaN for a matrix holding NaN (no LinAlgError)."""
    out = np.full(M.shape[:-2], np.nan)
    finite = np.isfinite(M).all(axis=(-2, -1))
    if finite.any():
        s = np.linalg.svd(M[finite], compute_uv=False)
        with np.errstate(invalid="ignore", divide="ignore"):
            eta = s[..., -1] / s[..., 0]
        out[finite] = np.where(s[..., 0] > 0, eta, 0.0)
    return out


def _link_sines(design: Design) -> np.ndarray:
    """sin(alpha1_K) sin(alpha2_K) per leg."""
    return np.sin(design.alpha1_legs) * np.sin(design.alpha2_legs)


class JacobianResult(Verdict):
    """Velocity analysis of a batch of poses, with a per-sample status.

    Attributes
    ----------
    u, w, v : ndarray, shape (..., 3, 3)
        The joint axes (row K of leg K), NaN where the pose is unreachable.
    A, B : ndarray, shape (..., 3, 3)
        The velocity matrices of ``A @ omega = B @ dtheta1``.
    closure : ndarray, shape (...)
        The largest loop-closure error ``|w_K . v_K - cos(alpha2_K)|``.
    status : ndarray of int8, shape (...)
        :class:`spmkin.status.Status` codes (see the module doc).

    The derived quantities ``J``, ``eta``, ``eta_A`` and ``serial`` are computed on first
    use.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> from spmkin.jacobians import velocity_analysis
    >>> d = spmkin.Design.preset("agile_eye")
    >>> res = velocity_analysis(d, d.central_rotation(0.0))
    >>> bool(res.ok), round(float(res.eta), 12)
    (True, 1.0)
    """

    def __init__(self, design: Design, u, w, v, status, checked_closure: bool):
        self.u, self.w, self.v = u, w, v
        self.A = np.cross(w, v)
        self._b = np.einsum("...ki,...ki->...k", np.cross(u, w), v)
        self.B = self._b[..., :, None] * np.eye(3)
        a2 = design.alpha2_legs
        with np.errstate(invalid="ignore"):
            self.closure = np.max(np.abs(np.einsum("...ki,...ki->...k", w, v) - np.cos(a2)),
                                  axis=-1)
        self._sines = _link_sines(design)
        status = np.array(status, np.int8, copy=True)
        good = status == Status.OK
        if checked_closure:
            status[good & ~(self.closure <= CLOSURE_TOLERANCE)] = Status.INCONSISTENT
            good = status == Status.OK
        with np.errstate(invalid="ignore", divide="ignore"):
            singular = (self.eta_A < PARALLEL_TOLERANCE) | (self.serial < SINGULAR_TOLERANCE)
        status[good & singular] = Status.NEAR_SINGULAR
        self.status = status

    def _describe(self, idx) -> str:
        """Why sample ``idx`` is not ok: the ``reason`` (see :class:`spmkin.results.Verdict`).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> from spmkin.jacobians import velocity_analysis
        >>> d = spmkin.Design.preset("haptic")
        >>> res = velocity_analysis(d, d.central_rotation(0.5), theta1=np.zeros(3))
        >>> res.reason
        'inconsistent: theta1 does not close the loops with R (closure error 0.829 > 1e-09)'
        """
        code = int(self.status[idx])
        if code == Status.NEAR_SINGULAR:
            eta_a = float(self.eta_A[idx])
            if float(self.serial[idx]) >= SINGULAR_TOLERANCE:
                return (f"near-singular: parallel singularity, 1/cond(A) = {eta_a:.3g} "
                        f"< {PARALLEL_TOLERANCE:g} (J is not defined there)")
            leg = "ABC"[int(np.argmin(np.abs(self._b[idx]) / self._sines))]
            return (f"near-singular: serial singularity of leg {leg}, serial measure "
                    f"{float(self.serial[idx]):.3g}")
        if code == Status.INCONSISTENT:
            return (f"inconsistent: theta1 does not close the loops with R (closure error "
                    f"{float(self.closure[idx]):.3g} > {CLOSURE_TOLERANCE:g})")
        return reason_of(code)

    @cached_property
    def J(self) -> np.ndarray:
        """``inv(A) @ B`` (..., 3, 3); NaN where A is singular or the pose unreachable.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> from spmkin.jacobians import velocity_analysis
        >>> d = spmkin.Design.preset("haptic")
        >>> res = velocity_analysis(d, d.central_rotation(np.radians(30.0)))
        >>> bool(np.allclose(res.A @ res.J, res.B))
        True
        >>> ae = spmkin.Design.preset("agile_eye")
        >>> (np.round(velocity_analysis(ae, ae.central_rotation(0.0)).J, 6) + 0.0).tolist()
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        """
        out = np.full(self.A.shape, np.nan)
        with np.errstate(invalid="ignore"):
            good = np.abs(np.linalg.det(self.A)) > 1e-300
        if good.any():
            out[good] = np.linalg.solve(self.A[good], self.B[good])
        return out

    @cached_property
    def eta(self) -> np.ndarray:
        """``1 / cond(J)`` in [0, 1], computed as ``1 / cond(inv(B) @ A)``; NaN if unreachable.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> from spmkin.jacobians import velocity_analysis
        >>> d = spmkin.Design.preset("haptic")
        >>> res = velocity_analysis(d, d.central_rotation(np.radians([30.0, 50.0])))
        >>> np.round(res.eta, 4).tolist()  # 50 deg: the central parallel singularity
        [0.3523, 0.0]
        """
        b = self._b
        serial = np.any(np.abs(b) < 1e-300, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            M = self.A / np.where(serial[..., None], 1.0, b)[..., :, None]
        eta = _inverse_condition(M)
        return np.where(serial & np.isfinite(eta), 0.0, eta)

    @cached_property
    def eta_A(self) -> np.ndarray:
        """``1 / cond(A)`` in [0, 1]; NaN if unreachable.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> from spmkin.jacobians import velocity_analysis
        >>> d = spmkin.Design.preset("haptic")
        >>> res = velocity_analysis(d, d.central_rotation(np.radians([30.0, 50.0])))
        >>> np.round(res.eta_A, 4).tolist()
        [0.3523, 0.0]
        """
        return _inverse_condition(self.A)

    @cached_property
    def serial(self) -> np.ndarray:
        """``min_K |(u_K x w_K) . v_K| / sin(alpha1_K) sin(alpha2_K)`` in [0, 1].

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> from spmkin.jacobians import velocity_analysis
        >>> d = spmkin.Design.preset("haptic")
        >>> res = velocity_analysis(d, d.central_rotation(np.radians([30.0, 50.0])))
        >>> np.round(res.serial, 4).tolist()  # far from a serial singularity
        [0.8121, 0.9593]
        """
        return np.min(np.abs(self._b) / self._sines, axis=-1)


def velocity_analysis(design: Design, R, theta1=None) -> JacobianResult:
    """Joint axes, velocity matrices, Jacobian and dexterities with a per-sample status.

    Parameters
    ----------
    design : Design
    R : array_like, shape (..., 3, 3)
        Platform rotations.
    theta1 : array_like, shape (..., 3), optional
        Actuated angles (rad); by default those of the inverse kinematics in the design's
        working mode. Given, they are checked to close the loops with ``R``.

    Returns
    -------
    JacobianResult

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> res = velocity_analysis(d, np.stack([d.central_rotation(0.5), np.eye(3)]))
    >>> res.status.tolist(), res.reason[1]
    ([0, 1], 'unreachable: the pose is outside the workspace of the working mode')
    """
    if theta1 is None and isinstance(design, Design) and (design.limits is None
                                                          or not design.limits.any):
        return _compiled_analysis(design, R)
    R, t1, status, given = _inputs(design, R, theta1)
    u, w, v = _axes(design, R, t1)
    return JacobianResult(design, u, w, v, status, given)


def _compiled_analysis(design: Design, R) -> JacobianResult:
    """velocity_analysis in the working mode through one compiled pass (the inverse
    kinematics, the axes, A, b and eta_A per sample: spmkin._kernels.statics)."""
    R = as_real_array(R, "R")
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise InputError(f"Expected R as rotation matrices of shape (..., 3, 3), got shape "
                         f"{R.shape}")
    shape = R.shape[:-2]
    flat = np.ascontiguousarray(R.reshape(-1, 3, 3))
    n = flat.shape[0]
    t1 = np.empty((n, 3))
    b = np.empty((n, 3))
    aux = np.empty((n, 27))
    eta_a = np.empty(n)
    status = np.empty(n, np.int8)
    run = dispatch(n, matrices_serial, matrices_parallel)
    if run(design.kernel_params.packed, flat, t1, b, aux, eta_a, status, ROTATION_TOLERANCE):
        as_rotation(R)  # raises with the index and the defect of the first bad matrix
        raise InputError("Expected R as rotation matrices")  # pragma: no cover
    aux = aux.reshape(shape + (3, 3, 3))
    w = aux[..., 1, :, :].reshape(shape + (3, 3))
    v = np.einsum("...ij,kj->...ki", R, design.platform_axes)  # defined where unreachable too
    res = JacobianResult.__new__(JacobianResult)
    res.u = np.broadcast_to(design.base_axes, shape + (3, 3))
    res.w, res.v = w, v
    res.A = aux[..., 0, :, :].reshape(shape + (3, 3))
    res._b = b.reshape(shape + (3,))
    res.B = res._b[..., :, None] * np.eye(3)
    with np.errstate(invalid="ignore"):
        res.closure = np.max(np.abs(np.einsum("...ki,...ki->...k", w, v)
                                    - np.cos(design.alpha2_legs)), axis=-1)
    res._sines = _link_sines(design)
    res.__dict__["eta_A"] = eta_a.reshape(shape)  # the cached property, computed in the pass
    status = status.reshape(shape)
    with np.errstate(invalid="ignore"):
        singular = (res.eta_A < PARALLEL_TOLERANCE) | (res.serial < SINGULAR_TOLERANCE)
    status[(status == Status.OK) & singular] = Status.NEAR_SINGULAR
    res.status = status
    return res


def joint_axes(design: Design, R, theta1=None, *, return_status: bool = False):
    """The unit joint axes ``u``, ``w``, ``v`` of the three legs.

    Parameters
    ----------
    design : Design
    R : array_like, shape (..., 3, 3)
        Platform rotations.
    theta1 : array_like, shape (..., 3), optional
        Actuated angles (rad); by default those of the inverse kinematics in the design's
        working mode.
    return_status : bool
        Also return the :class:`JacobianResult` (``status``, ``ok``, ``reason``).

    Returns
    -------
    u, w, v : ndarray, each shape (..., 3, 3)
        Row K is the axis of leg K in the base frame: actuated (``u_K``), first passive
        (``w_K``) and platform (``v_K``) joint. ``w`` is NaN where the pose is unreachable.
    result : JacobianResult
        Only with ``return_status``.

    Examples
    --------
    >>> import spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> u, w, v = spmkin.joint_axes(d, d.central_rotation(0.5))
    >>> u.shape, round(float(w[0] @ v[0]), 12) == round(float(np.cos(d.alpha2_legs[0])), 12)
    ((3, 3), True)
    """
    res = velocity_analysis(design, R, theta1)
    return (res.u, res.w, res.v, res) if return_status else (res.u, res.w, res.v)


def velocity_matrices(design: Design, R, theta1=None, *, return_status: bool = False):
    """The matrices ``A`` and ``B`` of ``A @ omega = B @ dtheta1`` (omega in the base frame).

    Returns
    -------
    A : ndarray, shape (..., 3, 3)
        Row K is ``(w_K x v_K)^T``; NaN where the pose is unreachable.
    B : ndarray, shape (..., 3, 3)
        ``diag((u_K x w_K) . v_K)``.
    result : JacobianResult
        Only with ``return_status=True``.

    Examples
    --------
    >>> import spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> A, B, res = spmkin.velocity_matrices(d, d.central_rotation(0.5), return_status=True)
    >>> A.shape, bool(res.ok)
    ((3, 3), True)
    """
    res = velocity_analysis(design, R, theta1)
    return (res.A, res.B, res) if return_status else (res.A, res.B)


def jacobian(design: Design, R, theta1=None, *, return_status: bool = False):
    """``J = inv(A) @ B`` (..., 3, 3): actuated rates (rad/s) to omega (rad/s); NaN where A is
    singular or the pose unreachable (``return_status=True`` says which).

    Examples
    --------
    >>> import spmkin
    >>> d = spmkin.Design.preset("agile_eye")
    >>> J = spmkin.jacobian(d, d.central_rotation(0.0))
    >>> J.shape
    (3, 3)
    """
    res = velocity_analysis(design, R, theta1)
    return (res.J, res) if return_status else res.J


def dexterity(design: Design, R, theta1=None, *, return_status: bool = False):
    """``eta = 1 / cond(J)`` (2-norm), in [0, 1]; 0 at a serial or parallel singularity.

    Shape (...). Computed as ``1 / cond(inv(B) @ A)`` so it stays finite where A is singular;
    NaN where the pose is unreachable.

    Examples
    --------
    >>> import spmkin
    >>> d = spmkin.Design.preset("agile_eye")
    >>> round(float(spmkin.dexterity(d, d.central_rotation(0.0))), 12)
    1.0
    """
    res = velocity_analysis(design, R, theta1)
    return (res.eta, res) if return_status else res.eta


def parallel_dexterity(design: Design, R, theta1=None, *, return_status: bool = False):
    """``eta_A = 1 / cond(A)`` in [0, 1] (the paper's Fig. 2 map); 0 at a parallel singularity,
    NaN where the pose is unreachable. Shape (...).

    Examples
    --------
    >>> import spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> bool(spmkin.parallel_dexterity(d, d.central_rotation(np.radians(50))) < 1e-5)
    True
    """
    res = velocity_analysis(design, R, theta1)
    return (res.eta_A, res) if return_status else res.eta_A


def serial_measure(design: Design, R, theta1=None, *, return_status: bool = False):
    """``min_K |(u_K x w_K) . v_K| / sin(alpha1) sin(alpha2)`` in [0, 1]: 0 at a serial
    singularity of some leg, NaN where the pose is unreachable. Shape (...).

    Examples
    --------
    >>> import spmkin
    >>> d = spmkin.Design.preset("agile_eye")
    >>> round(float(spmkin.serial_measure(d, d.central_rotation(0.0))), 12)
    1.0
    """
    res = velocity_analysis(design, R, theta1)
    return (res.serial, res) if return_status else res.serial
