"""Forward kinematics from the three actuated angles: every assembly mode.

The method of the paper's section 2 (Bai et al.): with the closure equations of legs B and C
written as ``L_k(x) cos y + M_k(x) sin y + N_k(x) = 0`` (``x = theta2A``, ``y = theta3A``, see
:mod:`spmkin.closure`), eliminating ``y`` gives the eliminant (paper eq. 4)

    (M1 N2 - M2 N1)^2 + (L1 N2 - L2 N1)^2 - (L1 M2 - L2 M1)^2 = 0,

a polynomial of degree 8 in ``tau = tan(x / 2)``. Its real roots give ``x``; ``y`` follows from
the 2x2 linear system (paper eq. 3) or, where that system is singular at a root, from the circle
intersections of each equation (two modes per root: the Agile Eye's case). Every candidate is
polished by Newton's method on the two original trigonometric closure equations, checked on
the three closure equations from first principles, and duplicates are merged.

Real roots are isolated by a derivative cascade (the roots of p' split the interval into
pieces where p is monotone) on ``|tau| <= 1`` and on the reversed polynomial in ``1 / tau``.
Degenerate structures handled: a root at ``x = pi`` (the leading coefficient vanishes; it is an
ordinary root ``1 / tau = 0`` of the reverse), double roots (a critical point where p vanishes
to rounding is kept as a candidate and decided by the polish), and a singular 2x2 system at a
root (both circle intersections are tried).

Near a parallel singularity. There the 2x2 closure Jacobian ``J`` (in x, y) is nearly singular
(``det J = 0`` exactly where ``det(A) = 0``), two modes approach each other and the eliminant
has a close pair of roots. Three rules keep the verdicts trustworthy:

- the polish is a guarded Newton iteration: ``J^-1 f`` where ``J`` is well conditioned, the
  Gauss-Newton step along the dominant singular direction where it is rank one, halved until
  the residual decreases; it cannot divide by zero nor jump to the neighbouring root;
- two polished roots are one mode only when their rotations differ by less than the
  resolution ``MERGE_FACTOR * eps / sigma`` of the worse conditioned one (``sigma`` the
  smallest singular value of ``J``): a root resolved to rounding is never merged with a
  distinct neighbour a micro-radian away;
- each mode gets ``condition = sigma`` and ``singular_distance = |det J| / |grad det J|``, the
  first-order distance to the singularity among the poses sharing ``theta1A``; below
  NEAR_SINGULAR_DISTANCE (2e-6 rad) or NEAR_SINGULAR_CONDITION it is flagged NEAR_SINGULAR,
  and so is the sample. A polish that stalls short of closure (a root pair on the verge of
  turning complex in rounding) flags the sample too, unless both roots of the pair were
  found from their own brackets.

Seeded campaigns (``tests/test_forward_singular.py``) check the contract: the true pose is
returned within 1e-8 rad, or the sample or its nearest mode is flagged.

Examples
--------
The true pose is one of the eight assembly modes of its actuated angles:

>>> import numpy as np, spmkin
>>> d = spmkin.Design.preset("as_built_haptic")
>>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
>>> fk = forward_kinematics(d, spmkin.inverse_kinematics(d, R).theta1)
>>> int(fk.n_modes), bool(fk.ok), bool(fk.nearest(R).distance < 1e-12)
(8, True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from ._kernels.forward import (  # the kernels' constants are the room's public ones
    CIRCLE_CONDITION as CIRCLE_CONDITION,  # re-exported
)
from ._kernels.forward import (
    CLOSURE_TOLERANCE,
    MAX_MODES,
    NEAR_SINGULAR_DISTANCE,
    eliminant_batch,
    fk_parallel,
    fk_serial,
)
from ._kernels.forward import MERGE_CAP as MERGE_CAP  # re-exported
from ._kernels.forward import MERGE_FACTOR as MERGE_FACTOR  # re-exported
from ._kernels.forward import MERGE_FLOOR as MERGE_FLOOR  # re-exported
from ._kernels.forward import NEAR_MISS_RESIDUAL as NEAR_MISS_RESIDUAL  # re-exported
from ._kernels.forward import NEAR_SINGULAR_CONDITION as NEAR_SINGULAR_CONDITION  # re-exported
from ._kernels.forward import PAIR_RADIUS as PAIR_RADIUS  # re-exported
from ._kernels.forward import eliminant_from_io as eliminant_from_io  # re-exported
from ._kernels.forward import fk_workspace as fk_workspace  # re-exported
from ._kernels.jit import dispatch
from ._kernels.rotations import geodesic
from .boundary import as_actuated as as_actuated  # re-exported
from .design import Design, intermediate_axes_unchecked
from .errors import InputError
from .inverse import outside_limits
from .results import Verdict
from .rotations import as_positive, as_rotation
from .sensors import ACTUATED, joints_from_readings
from .status import Status, reason_of


# ----------------------------------------------------------------- public API
def _check_design(design) -> None:
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")


@dataclass(slots=True)
class NearestMode(Verdict):
    """The assembly mode nearest a reference orientation, per sample.

    Parameters
    ----------
    R, index, distance, status : ndarray
        The attributes below, as built by :meth:`FKSolution.nearest` (one entry per sample).

    Attributes
    ----------
    R : ndarray, shape (..., 3, 3)
        The nearest mode, NaN where no mode exists.
    index : ndarray of int, shape (...)
        Its index in the :class:`FKSolution`, -1 where no mode exists.
    distance : ndarray, shape (...)
        Its geodesic angle to the reference (rad), inf where none.
    status : ndarray of int8, shape (...)
        The :class:`spmkin.status.Status` of that mode: ``OK``, ``NEAR_SINGULAR`` (the mode is
        within rounding of a parallel singularity: it may be its neighbour), or the sample's
        status where no mode exists (``UNREACHABLE``, ``DEGENERATE``).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    >>> fk = spmkin.forward_kinematics(d, spmkin.inverse_kinematics(d, R).theta1)
    >>> near = fk.nearest(R)
    >>> int(near.index), bool(near.distance < 1e-12), near.R.shape, int(near.status)
    (1, True, (3, 3), 0)
    """

    R: np.ndarray
    index: np.ndarray
    distance: np.ndarray
    status: np.ndarray
    _reason: Any = field(default=None, init=False, repr=False, compare=False)

    @property
    def found(self) -> np.ndarray:
        """(...) bool: a mode exists.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> fk = spmkin.forward_kinematics(d, np.array([[0.0, 0.0, 0.0], [1.5, -1.5, 0.0]]))
        >>> near = fk.nearest(np.eye(3))
        >>> near.found.tolist(), near.index.tolist()[0]  # no mode at all for (0, 0, 0)
        ([False, True], -1)
        """
        return self.index >= 0


@dataclass(slots=True)
class FKSolution(Verdict):
    """Result of :func:`forward_kinematics`: up to 8 assembly modes per sample.

    Attributes
    ----------
    R : ndarray, shape (..., 8, 3, 3)
        The platform rotation of each mode, NaN where the mode is not real.
    valid : ndarray of bool, shape (..., 8)
        The real modes, first; modes are sorted by ``theta2A``.
    theta2A, theta3A : ndarray, shape (..., 8)
        The passive angles of leg A of each mode (rad), NaN where not valid.
    residual : ndarray, shape (..., 8)
        The largest loop-closure error of each mode.
    condition : ndarray, shape (..., 8)
        The smallest singular value of the normalised 2x2 closure Jacobian of each mode, in
        (theta2A, theta3A): it vanishes at a parallel singularity, and the mode is resolved
        to about ``eps / condition`` rad. NaN where not valid.
    singular_distance : ndarray, shape (..., 8)
        First-order estimate of each mode's distance to the parallel singularity among the
        poses that share ``theta1A`` (rad, in (theta2A, theta3A)), ``|det J| / |grad det J|``:
        what decides whether two modes can be told apart. It is not smaller, up to the factor
        of the metric, than the geodesic distance to ``det(A) = 0``. NaN where not valid.
    mode_status : ndarray of int8, shape (..., 8)
        ``OK`` or ``NEAR_SINGULAR`` (``singular_distance`` below ``NEAR_SINGULAR_DISTANCE``
        or ``condition`` below ``NEAR_SINGULAR_CONDITION``: its neighbouring mode may have
        merged into it or been lost) for a valid mode, ``UNREACHABLE`` elsewhere.
    status : ndarray of int8, shape (...)
        Per sample: ``OK`` (every real mode found and resolved), ``NEAR_SINGULAR`` (a mode is
        near-singular, or a pair of modes is on the verge of turning complex and one may be
        missing), ``UNREACHABLE`` (no real mode: the actuated angles cannot be reached
        together) or ``DEGENERATE`` (the eliminant vanishes identically).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> fk = spmkin.forward_kinematics(d, np.radians([59.523035, 55.046119, 86.86855]))
    >>> fk.R.shape, fk.valid.tolist().count(True), fk.status.tolist()
    ((8, 3, 3), 8, 0)
    >>> np.round(np.degrees(fk.theta2A), 4).tolist()  # sorted by theta2A
    [-110.5063, -77.7836, -28.3214, 20.7982, 53.5263, 118.8369, 172.1148, 179.493]
    >>> bool(np.all(fk.residual < 1e-12)), bool(np.all(fk.condition > 0))
    (True, True)
    """

    R: np.ndarray
    valid: np.ndarray
    theta2A: np.ndarray
    theta3A: np.ndarray
    residual: np.ndarray
    condition: np.ndarray | None = None
    singular_distance: np.ndarray | None = None
    mode_status: np.ndarray | None = None
    status: np.ndarray | None = None
    _reason: Any = field(default=None, init=False, repr=False, compare=False)

    @property
    def n_modes(self) -> np.ndarray:
        """(...) int: the number of real assembly modes.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> fk = spmkin.forward_kinematics(d, np.array([[1.5, -1.5, 0.0], [2.0, -2.0, 2.0]]))
        >>> fk.n_modes.tolist()
        [8, 2]
        """
        return self.valid.sum(axis=-1)

    @property
    def feasible(self) -> np.ndarray | np.bool_:
        """(...) bool: at least one real mode (the actuated angles can be reached together).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> fk = spmkin.forward_kinematics(d, np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 3.0]]))
        >>> fk.feasible.tolist()
        [False, True]
        """
        return self.valid.any(axis=-1)

    def _describe(self, idx) -> str:
        """Why sample ``idx`` is not ok: the ``reason`` (see :class:`spmkin.results.Verdict`).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> spmkin.forward_kinematics(d, np.zeros(3)).reason
        'unreachable: no real assembly mode (the actuated angles cannot be reached together)'
        >>> t1 = spmkin.inverse_kinematics(d, d.central_rotation(np.radians(50.0))).theta1
        >>> spmkin.forward_kinematics(d, t1).reason.split(" (")[1].split(" rad")[0]
        '2 of 8 modes within 2e-06'
        """
        code = int(cast(np.ndarray, self.status)[idx])
        if code == Status.NEAR_SINGULAR:
            near = int(np.sum(cast(np.ndarray, self.mode_status)[idx] == Status.NEAR_SINGULAR))
            if near == 0:
                return (f"{reason_of(code)} (a pair of modes about to merge: one of them "
                        "may be missing)")
            return (f"{reason_of(code)} ({near} of {int(self.n_modes[idx])} modes within "
                    f"{NEAR_SINGULAR_DISTANCE:g} rad of a parallel singularity, or resolved "
                    "to worse than 1e-8 rad)")
        if code == Status.UNREACHABLE:
            return ("unreachable: no real assembly mode (the actuated angles cannot be "
                    "reached together)")
        if code == Status.DEGENERATE:
            return f"{reason_of(code)} (the eliminant vanishes identically)"
        return reason_of(code)

    def nearest(self, R_ref) -> NearestMode:
        """Per sample, the mode closest (geodesic angle) to ``R_ref`` (..., 3, 3).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> near = spmkin.forward_kinematics(d, spmkin.inverse_kinematics(d, R).theta1).nearest(R)
        >>> bool(near.ok), bool(near.distance < 1e-12)
        (True, True)
        """
        R_ref = as_rotation(R_ref, name="R_ref")
        try:
            np.broadcast_shapes(R_ref.shape[:-2], self.valid.shape[:-1])
        except ValueError:
            raise InputError(f"Expected R_ref of shape {self.valid.shape[:-1] + (3, 3)} (or "
                             f"broadcastable), got {R_ref.shape}") from None
        dist = geodesic(self.R, R_ref[..., None, :, :])
        dist = np.where(self.valid, dist, np.inf)
        index = np.argmin(dist, axis=-1)
        best = np.take_along_axis(dist, index[..., None], axis=-1)[..., 0]
        found = np.isfinite(best)
        R_all = np.broadcast_to(self.R, dist.shape + (3, 3))
        Rb = np.take_along_axis(R_all, index[..., None, None, None], axis=-3)[..., 0, :, :]
        # both always set by forward_kinematics
        mode_status, sample_status = cast(np.ndarray, self.mode_status), cast(np.ndarray,
                                                                             self.status)
        ms = np.take_along_axis(np.broadcast_to(mode_status, dist.shape), index[..., None],
                                axis=-1)[..., 0]
        status = np.where(found, ms, np.broadcast_to(sample_status, found.shape)).astype(np.int8)
        return NearestMode(Rb, np.where(found, index, -1), best, status)

    def working_modes(self, design: Design, theta1) -> np.ndarray:
        """(..., 8, 3) the working mode ``s_K`` of each leg in each mode (0 where invalid).

        Examples
        --------
        Assembly modes and working modes are not the same thing: two modes here share (-1, -1, -1),
        the working mode the haptic design's inverse kinematics uses.

        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> t1 = spmkin.inverse_kinematics(d, R).theta1
        >>> fk = spmkin.forward_kinematics(d, t1)
        >>> s = fk.working_modes(d, t1)
        >>> s.shape, s[1].tolist(), int(fk.nearest(R).index)
        ((8, 3), [-1.0, -1.0, -1.0], 1)
        >>> int(np.sum(np.all(s == -1, axis=-1)))
        2
        """
        t1 = np.broadcast_to(as_actuated(theta1)[..., None, :], self.valid.shape + (3,))
        R = np.where(self.valid[..., None, None], self.R, np.eye(3))
        u, w, v = _axes(design, R, t1)
        s = np.sign(np.einsum("...i,...i->...", np.cross(u, w), v))
        return np.where(self.valid[..., None], s, 0.0)


def forward_kinematics(design: Design, theta1, *, tol: float = CLOSURE_TOLERANCE) -> FKSolution:
    """All assembly modes of the platform for given actuated angles.

    Never raises for one sample: a sample with no real mode, a degenerate eliminant or modes
    within rounding of a parallel singularity gets a per-sample ``status`` (with ``reason``)
    and each mode a ``mode_status``.

    Parameters
    ----------
    design : Design
    theta1 : array_like, shape (..., 3)
        The readings of theta1A, theta1B, theta1C (rad): mapped to joint angles through the
        design's sensor model (``theta = wrap(d (z - o))``); for a design without one (the
        default) they are the actuated joint angles.
    tol : float
        Largest loop-closure residual of an accepted mode.

    Returns
    -------
    FKSolution
        ``R`` (..., 8, 3, 3), ``valid`` (..., 8), ``status`` (...), ``mode_status`` (..., 8)
        and :meth:`FKSolution.nearest`. With joint limits in the design, a real mode outside
        them has ``mode_status`` OUT_OF_LIMITS (and a sample all of whose modes are outside
        has status OUT_OF_LIMITS).

    Raises
    ------
    InputError
        ``theta1`` is not real, finite, of shape (..., 3); or ``tol`` is not a positive number.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> sol = spmkin.forward_kinematics(d, np.radians([68.1507, 68.1507, 68.1507]))
    >>> int(sol.n_modes), bool(sol.ok)
    (8, True)
    """
    _check_design(design)
    t1 = as_actuated(theta1)
    if design.has_sensor_model:
        t1 = np.stack([joints_from_readings(design, name, t1[..., k])
                       for k, name in enumerate(ACTUATED)], axis=-1)
    if not (type(tol) is float and 0.0 < tol < math.inf):
        tol = as_positive(tol, "tol")
    shape = t1.shape[:-1]
    flat = np.ascontiguousarray(t1.reshape(-1, 3))
    n = flat.shape[0]
    R = np.empty((n, MAX_MODES, 3, 3))
    valid = np.empty((n, MAX_MODES), np.bool_)
    F = np.empty((5, n, MAX_MODES))  # theta2A, theta3A, residual, condition, distance
    ms = np.empty((n, MAX_MODES), np.int8)
    status = np.empty(n, np.int8)
    run = dispatch(n, fk_serial, fk_parallel)
    run(design.kernel_params.packed, flat, tol, R, valid, F, ms, status)
    if design.limits is not None and design.limits.any:
        _mark_limits(design, flat, R, valid, ms, status)
    k = (MAX_MODES,)
    F = F.reshape((5,) + shape + k)
    return FKSolution(R.reshape(shape + k + (3, 3)), valid.reshape(shape + k), F[0], F[1],
                      F[2], F[3], F[4], ms.reshape(shape + k), status.reshape(shape))


def mode_joints(design: Design, R, theta1) -> np.ndarray:
    """(..., 9) every joint angle (sensor order) of the pose ``R`` (..., 3, 3) reached with the
    actuated angles ``theta1`` (..., 3), from the conventions' definitions.

    Parameters
    ----------
    design : Design
        Only its geometry is used: its reading model (``offsets``, ``directions``) is
        ignored, unlike :func:`forward_kinematics`, which takes readings.
    R : array_like, shape (..., 3, 3)
        The platform rotations (not checked: the solvers' own arrays).
    theta1 : array_like, shape (..., 3)
        The actuated **joint angles** (rad), not sensor readings: for a design with a sensor
        model convert readings first with :func:`spmkin.joints_from_readings`. The result is
        joint angles too (``IKSolution.readings`` gives what the sensors would read).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> R = d.central_rotation(0.5)
    >>> ik = spmkin.inverse_kinematics(d, R)
    >>> bool(np.allclose(mode_joints(d, R, ik.theta1), ik.joints))
    True
    """
    u, w, v = _axes(design, R, theta1)
    vn = np.roll(v, -1, axis=-2)

    def sangle(a, b, axis):
        return np.arctan2(np.einsum("...i,...i", np.cross(a, b), axis),
                          np.einsum("...i,...i", a, b))

    wv = np.cross(w, v)
    t2 = sangle(np.cross(u, w), wv, w)
    t3 = sangle(wv, np.cross(v, vn), v)
    return np.concatenate([np.broadcast_to(theta1, t2.shape), t2, t3], axis=-1)


def _axes(design: Design, R, theta1):
    """u, w, v (..., 3, 3) of the legs at rotations R (..., 3, 3) and actuated angles theta1
    (..., 3) (joint angles), from the definitions."""
    R = np.asarray(R, dtype=float)
    w = intermediate_axes_unchecked(design, theta1)
    v = np.einsum("...ij,kj->...ki", R, design.platform_axes)
    return np.broadcast_to(design.base_axes, w.shape), w, v


def _mark_limits(design: Design, theta1, R, valid, ms, status) -> None:
    """Modes outside the design's joint limits: mode_status OUT_OF_LIMITS (in place)."""
    if not valid.any():
        return
    n, k = np.nonzero(valid)
    out = outside_limits(design, mode_joints(design, R[n, k], theta1[n])) >= 0
    ms[n[out], k[out]] = Status.OUT_OF_LIMITS
    inside = valid & (ms != Status.OUT_OF_LIMITS)
    none = valid.any(axis=-1) & ~inside.any(axis=-1)
    status[none] = Status.OUT_OF_LIMITS


def eliminant(design: Design, theta1) -> np.ndarray:
    """The degree-8 eliminant (paper eq. 4) in ``tau = tan(theta2A / 2)``.

    Returns (..., 9) coefficients, ascending powers of tau; its real roots are the values of
    ``tan(theta2A / 2)`` of the assembly modes.

    Parameters
    ----------
    design : Design
        Only its geometry is used: its reading model (``offsets``, ``directions``) is
        ignored, unlike :func:`forward_kinematics`, which takes readings.
    theta1 : array_like, shape (..., 3)
        The actuated **joint angles** (rad), not sensor readings: for a design with a sensor
        model convert readings first with :func:`spmkin.joints_from_readings`.

    Examples
    --------
    Its roots are ``tan(theta2A / 2)`` of the assembly modes:

    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> ik = spmkin.inverse_kinematics(d, spmkin.rotation_from_euler(*np.radians([150, 45, 60])))
    >>> c = eliminant(d, ik.theta1)
    >>> c.shape
    (9,)
    >>> tau = np.tan(ik.theta2[0] / 2)
    >>> bool(abs(np.polynomial.polynomial.polyval(tau, c)) < 1e-12 * np.abs(c).max())
    True
    """
    _check_design(design)
    t1 = as_actuated(theta1)
    flat = t1.reshape(-1, 3)
    out = np.empty((flat.shape[0], 9))
    eliminant_batch(*design.kernel_params[:3], design.kernel_params.link,
                     design.kernel_params.platform_pairs, np.ascontiguousarray(flat), out)
    return out.reshape(t1.shape[:-1] + (9,))


