"""Workspace queries: is a pose reachable and why not, the nearest pose that is, and the
boundary of the workspace as the largest tilt per azimuth.

A pose ``R`` is **inside the workspace** when the inverse kinematics solves it in the working
mode and within the design's joint limits (:func:`spmkin.inverse_kinematics` status OK): every
leg closes (``|c_K| / rho_K <= 1``, the reach of :class:`spmkin.IKSolution`), no platform axis
lies along its base axis, and every joint is inside its limits. :func:`reachable` gives that
verdict with the reason (UNREACHABLE and the leg that cannot close, OUT_OF_LIMITS and the
joint, DEGENERATE).

**Nearest reachable pose.** For a pose ``R0`` outside, :func:`nearest_reachable` finds the pose
inside at the smallest geodesic angle from ``R0`` (the conventions' geodesic angle), the pose to
clamp a command onto. Every rotation is ``R = Exp(t n) R0`` for a unit axis ``n`` (in {B}) and
``t = geodesic angle(R, R0)`` in [0, pi], so the distance to the workspace is
``min_n t_in(n)``, with ``t_in(n)`` the smallest ``t`` at which the geodesic ray from ``R0``
along ``n`` enters the workspace. It is minimised in three stages: the rays along
``n_dirs`` directions (a Fibonacci sphere), each scanned at ``pi / n_steps`` spacing, give a
first ``t_in`` per direction; the entry of the best rays is bisected to 1e-12 rad; then a
pattern search over the direction (rings of eight directions about the best one, the cone
widened by 1.5 after a ring that improves and narrowed by 0.4 after one that does not, down to
1e-7 rad or 120 rings) lowers it to convergence. The answer is a pose inside (the feasible
end of the bisection) and its distance; a workspace region thinner than the scan spacing along
every ray can be missed (the spacing is an argument).

**Boundary.** :func:`workspace_boundary` tilts the platform away from a reference pose: with
``a`` the axis (default the design's symmetry axis ``z_c``), ``d(phi)`` the unit direction at
azimuth ``phi`` about ``a`` (azimuth 0 toward the projection of ``e_x`` on the plane
orthogonal to ``a``, or of ``e_y`` when ``a`` is within 25 deg of ``e_x``; right-handed about
``a``), and ``R_a`` the central pose with self-rotation ``twist`` turned by the smallest rotation
that takes ``z_c`` to ``a``, the pose at tilt ``t`` is ``Rot(a x d(phi), t) @ R_a``: the
platform axis (along ``a`` at ``R_a``) tilted by ``t`` toward ``d(phi)``, with no twist about
``a`` beyond ``twist``. The largest tilt at azimuth ``phi`` is where this ray first leaves the
workspace (scanned at ``step``, then bisected to 1e-12 rad): the boundary of the part of the
workspace that contains ``R_a``. Its status is the verdict of the first pose beyond it
(UNREACHABLE, OUT_OF_LIMITS, DEGENERATE), OK when the ray stays inside up to ``max_tilt``, and
the reference pose's own verdict (tilt NaN) when ``R_a`` is outside. A ray through an isolated
DEGENERATE pose (a platform axis exactly along its base axis, as on symmetric designs along
their planes of symmetry) stops there, with that status.

Examples
--------
>>> import numpy as np, spmkin
>>> d = spmkin.Design.preset("orbita3d")
>>> b = workspace_boundary(d, azimuths=np.radians([0.0, 90.0]))
>>> np.round(np.degrees(b.tilt), 4).tolist(), [s.label for s in map(spmkin.Status, b.status)]
([69.0948, 54.0], ['unreachable', 'unreachable'])
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from .design import Design
from .errors import InputError, reasons_where
from .inverse import inverse_kinematics
from .rotations import as_positive, as_real_array, as_rotation, require_finite
from .status import OK, Status, reason_of

#: Bisection iterations: the bracket shrinks from at most pi to below 1e-12 rad.
_BISECT = 42
#: The pattern search over the ray direction stops when its cone is below this (rad), or
#: after this many rounds.
_CONE_STOP = 1e-7
_ROUNDS = 120


class Reachability:
    """Result of :func:`reachable`.

    Attributes
    ----------
    status : ndarray of int8 (...)
        OK (inside), UNREACHABLE (a leg cannot close), OUT_OF_LIMITS (a joint outside the
        design's limits) or DEGENERATE (a platform axis along its base axis).
    reach : ndarray (...)
        ``max_K |c_K| / rho_K`` (below 1 every leg closes).
    leg : ndarray of int8 (...)
        The leg that cannot close (0..2), -1 where none.
    reason : ndarray of str (...)
        Why a pose is outside, "" where it is inside.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> r = reachable(d, np.stack([d.central_rotation(0.5), np.eye(3)]))
    >>> r.ok.tolist(), r.leg.tolist()
    ([True, False], [-1, 2])
    """

    __slots__ = ("status", "reach", "leg", "reason")

    def __init__(self, status, reach, leg, reason) -> None:
        self.status = status
        self.reach = reach
        self.leg = leg
        self.reason = reason

    @property
    def ok(self) -> np.ndarray:
        """(...) bool: the pose is inside the workspace and the joint limits.

        Examples
        --------
        >>> import spmkin
        >>> bool(reachable(spmkin.Design.preset("orbita3d"), [[1, 0, 0], [0, 1, 0], [0, 0, 1]]).ok)
        True
        """
        return self.status == OK


def reachable(design: Design, R, working_mode=None) -> Reachability:
    """Whether poses ``R`` (..., 3, 3) are inside the workspace (and the joint limits), and why not.

    Parameters
    ----------
    design : Design
    R : array_like (..., 3, 3)
        Platform rotations.
    working_mode : optional
        As for :func:`spmkin.inverse_kinematics` (default the design's).

    Returns
    -------
    Reachability

    Raises
    ------
    InputError, NotARotationError
        As :func:`spmkin.inverse_kinematics`.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic").with_limits({"theta1A": (-1.0, 1.0)})
    >>> R = np.stack([d.central_rotation(0.5), np.eye(3)])
    >>> r = reachable(d, R)
    >>> [spmkin.Status(s).label for s in r.status]
    ['out-of-limits', 'unreachable']
    >>> r.reason[1]
    'unreachable: leg C cannot close (|c|/rho = 1.00713 > 1)'
    """
    ik = inverse_kinematics(design, R, working_mode)
    return Reachability(ik.status, ik.reach, ik.leg, ik.reason)


def _feasible(design: Design, R: np.ndarray, working_mode) -> np.ndarray:
    return inverse_kinematics(design, R, working_mode).status == OK


def _fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    a = math.pi * (3.0 - math.sqrt(5.0)) * i
    return np.stack([r * np.cos(a), r * np.sin(a), z], axis=-1)


def _rays(R0: np.ndarray, dirs: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Exp(t n) @ R0 for directions (D, 3) and angles (D, K) -> (D, K, 3, 3)."""
    rv = dirs[:, None, :] * t[..., None]
    return Rotation.from_rotvec(rv.reshape(-1, 3)).as_matrix().reshape(t.shape + (3, 3)) @ R0


def _entry(design, R0, dirs, t_max, n_steps, working_mode):
    """The smallest t in (0, t_max] at which each ray Exp(t n) R0 is inside (bisected), inf
    where the scan finds none; R0 itself is outside."""
    ts = np.linspace(0.0, t_max, n_steps + 1)[1:]
    grid = np.broadcast_to(ts, (dirs.shape[0], n_steps))
    inside = _feasible(design, _rays(R0, dirs, grid), working_mode)
    found = inside.any(axis=1)
    j = np.argmax(inside, axis=1)
    hi = np.where(found, ts[j], np.inf)
    lo = np.where(j > 0, ts[np.maximum(j - 1, 0)], 0.0)
    idx = np.flatnonzero(found)
    if idx.size:
        a, b, d = lo[idx], hi[idx], dirs[idx]
        for _ in range(_BISECT):
            mid = 0.5 * (a + b)
            ok = _feasible(design, _rays(R0, d, mid[:, None])[:, 0], working_mode)
            b = np.where(ok, mid, b)
            a = np.where(ok, a, mid)
        hi[idx] = b
    return hi


def _ring(n: np.ndarray, angle: float, count: int, turn: float) -> np.ndarray:
    """``count`` unit directions at ``angle`` from the unit ``n``, evenly around it."""
    e = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    p = np.cross(n, e)
    p /= np.linalg.norm(p)
    q = np.cross(n, p)
    a = turn + 2 * math.pi * np.arange(count) / count
    off = np.cos(a)[:, None] * p + np.sin(a)[:, None] * q
    out = math.cos(angle) * n + math.sin(angle) * off
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def _nearest_one(design, R0, working_mode, n_dirs, n_steps):
    dirs = _fibonacci_sphere(n_dirs)
    t_in = _entry(design, R0, dirs, math.pi, n_steps, working_mode)
    if not np.isfinite(t_in).any():
        return None, math.inf
    best = int(np.argmin(t_in))
    n, t = dirs[best], float(t_in[best])
    cone = 2.0 * math.sqrt(4.0 * math.pi / n_dirs)  # about two spacings of the directions
    turn = 0.0
    for _ in range(_ROUNDS):
        if cone < _CONE_STOP:
            break
        ring = _ring(n, cone, 8, turn)
        t_ring = _entry(design, R0, ring, min(math.pi, t * (1.0 + 1e-9)), 12, working_mode)
        k = int(np.argmin(t_ring))
        if t_ring[k] < t - 1e-13:
            n, t = ring[k], float(t_ring[k])
            cone *= 1.5  # a step that worked: try a longer one
        else:
            cone *= 0.4
        turn += 0.37  # the next ring is turned, so successive rings do not align
    return Rotation.from_rotvec(n * t).as_matrix() @ R0, t


class NearestReachable:
    """Result of :func:`nearest_reachable`.

    Attributes
    ----------
    R : ndarray (..., 3, 3)
        The nearest pose inside the workspace and the joint limits (the input where it is
        inside); NaN where none was found.
    distance : ndarray (...)
        Its geodesic angle from the input (rad): 0 where the input is inside, inf where no
        pose inside was found.
    status : ndarray of int8 (...)
        The input's own verdict (:func:`reachable`): OK where it was inside.
    reason : ndarray of str (...)
        Why the input is outside ("" where it is inside), and "no pose inside the workspace
        was found" where ``R`` is NaN.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> near = nearest_reachable(d, d.central_rotation(0.5))
    >>> bool(near.ok), float(near.distance), bool(near.found)
    (True, 0.0, True)
    """

    __slots__ = ("R", "distance", "status", "reason")

    def __init__(self, R, distance, status, reason) -> None:
        self.R = R
        self.distance = distance
        self.status = status
        self.reason = reason

    @property
    def ok(self) -> np.ndarray:
        """(...) bool: the input was inside (returned unchanged).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> bool(nearest_reachable(spmkin.Design.preset("haptic"), np.eye(3)).ok)
        False
        """
        return self.status == OK

    @property
    def found(self) -> np.ndarray:
        """(...) bool: ``R`` is a pose inside the workspace (a command can be clamped onto it).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> bool(nearest_reachable(spmkin.Design.preset("haptic"), np.eye(3)).found)
        True
        """
        return np.isfinite(self.distance)


def nearest_reachable(design: Design, R, working_mode=None, n_dirs: int = 400,
                      n_steps: int = 180) -> NearestReachable:
    """The geodesically nearest pose inside the workspace and the joint limits, per sample.

    See the module docstring for the method. A pose inside is returned unchanged (distance 0).

    Parameters
    ----------
    design : Design
    R : array_like (..., 3, 3)
        Platform rotations (commands) to clamp.
    working_mode : optional
        As for :func:`spmkin.inverse_kinematics` (one mode for the batch).
    n_dirs, n_steps : int
        The first search: ``n_dirs`` ray directions, each scanned at ``pi / n_steps``.

    Returns
    -------
    NearestReachable

    Raises
    ------
    InputError, NotARotationError
        Bad ``R`` or search sizes.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> near = nearest_reachable(d, np.eye(3))
    >>> spmkin.Status(int(near.status)).label, round(float(np.degrees(near.distance)), 3)
    ('unreachable', 0.264)
    >>> bool(spmkin.inverse_kinematics(d, near.R).ok)
    True
    >>> round(float(np.degrees(spmkin.geodesic_angle(near.R, np.eye(3)))), 3)
    0.264
    """
    for value, name in ((n_dirs, "n_dirs"), (n_steps, "n_steps")):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 8:
            raise InputError(f"Expected {name} as an integer of at least 8, got {value!r}")
    R = as_rotation(R)
    shape = R.shape[:-2]
    flat = R.reshape(-1, 3, 3)
    ik = inverse_kinematics(design, flat, working_mode)
    out = flat.copy()
    dist = np.zeros(flat.shape[0])
    for i in np.flatnonzero(ik.status != OK):
        Ri, ti = _nearest_one(design, flat[i], working_mode, int(n_dirs), int(n_steps))
        if Ri is None:
            out[i] = np.nan
            dist[i] = math.inf
        else:
            out[i] = Ri
            dist[i] = ti
    status = ik.status.reshape(shape)
    base = np.asarray(ik.reason, dtype=object).reshape(shape)
    lost = ~np.isfinite(dist.reshape(shape))

    def describe(idx):
        text = str(base[idx])
        return text + "; no pose inside the workspace was found" if lost[idx] else text

    reason = reasons_where(status != OK, describe)
    return NearestReachable(out.reshape(R.shape), dist.reshape(shape), status, reason)


def _unit_axis(axis, name: str = "axis") -> np.ndarray:
    a = as_real_array(axis, name)
    if a.shape != (3,):
        raise InputError(f"Expected {name} as a 3-vector, got shape {a.shape}")
    require_finite(a, name)
    norm = float(np.linalg.norm(a))
    if not norm > 0.0:
        raise InputError(f"Expected {name} as a non-zero 3-vector, got {axis!r}")
    return a / norm


def _tilt_frame(design: Design, axis, twist: float):
    """(a, reference direction, its right-handed quarter turn, the reference pose R_a)."""
    a = design.symmetry_axis if axis is None else _unit_axis(axis)
    a = np.asarray(a, dtype=float)
    e = np.array([1.0, 0.0, 0.0])
    if abs(a @ e) > math.cos(math.radians(25.0)):
        e = np.array([0.0, 1.0, 0.0])
    ref = e - (e @ a) * a
    ref /= np.linalg.norm(ref)
    z = np.asarray(design.symmetry_axis, dtype=float)
    c = np.cross(z, a)
    s = float(np.linalg.norm(c))
    angle = math.atan2(s, float(z @ a))
    if s > 1e-15:
        turn = Rotation.from_rotvec(c / s * angle).as_matrix()
    elif angle > 1.0:  # a = -z_c: half a turn about any axis orthogonal to z_c
        turn = Rotation.from_rotvec(ref * math.pi).as_matrix()
    else:
        turn = np.eye(3)
    return a, ref, np.cross(a, ref), turn @ design.central_rotation(twist)


def tilted_poses(design: Design, azimuth, tilt, axis=None, twist: float = 0.0) -> np.ndarray:
    """The poses ``Rot(a x d(azimuth), tilt) @ R_a`` of the module docstring (..., 3, 3), for
    ``azimuth`` and ``tilt`` (rad) that broadcast.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("orbita3d")
    >>> R = tilted_poses(d, np.radians(90.0), np.radians(30.0))
    >>> np.round(R[:, 2], 6).tolist()  # the platform axis tilted 30 deg toward e_y
    [0.0, 0.5, 0.866025]
    """
    az = as_real_array(azimuth, "azimuth")
    tl = as_real_array(tilt, "tilt")
    require_finite(az, "azimuth")
    require_finite(tl, "tilt")
    tw = as_real_array(twist, "twist")
    if tw.ndim != 0 or not math.isfinite(float(tw)):
        raise InputError(f"Expected twist as a finite angle (rad), got {twist!r}")
    a, ref, quarter, Ra = _tilt_frame(design, axis, float(tw))
    az, tl = np.broadcast_arrays(az, tl)
    d = np.cos(az)[..., None] * ref + np.sin(az)[..., None] * quarter
    h = np.cross(a, d)
    rv = (h * tl[..., None]).reshape(-1, 3)
    return (Rotation.from_rotvec(rv).as_matrix() @ Ra).reshape(az.shape + (3, 3))


class WorkspaceBoundary:
    """Result of :func:`workspace_boundary`.

    Attributes
    ----------
    azimuth, tilt : ndarray (m,)
        The azimuths (rad) and the largest tilt at each (rad; NaN where the reference pose is
        outside).
    status : ndarray of int8 (m,)
        The verdict of the first pose beyond the boundary (OK where the ray stays inside up to
        ``max_tilt``; the reference pose's where it is outside).
    reason : ndarray of str (m,)
    axis : ndarray (3,)
        The tilt axis ``a``.
    twist : float

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> b = workspace_boundary(spmkin.Design.preset("agile_eye"), azimuths=np.zeros(1))
    >>> b.azimuth.shape, b.tilt.shape, b.status.dtype.name
    ((1,), (1,), 'int8')
    """

    __slots__ = ("azimuth", "tilt", "status", "reason", "axis", "twist")

    def __init__(self, azimuth, tilt, status, reason, axis, twist) -> None:
        self.azimuth = azimuth
        self.tilt = tilt
        self.status = status
        self.reason = reason
        self.axis = axis
        self.twist = twist


def workspace_boundary(design: Design, axis=None, azimuths=None, twist: float = 0.0,
                       working_mode=None, max_tilt: float = math.pi,
                       step: float = math.radians(0.5)) -> WorkspaceBoundary:
    """The largest tilt of the platform away from the reference pose, per azimuth.

    See the module docstring for the poses and the method.

    Parameters
    ----------
    design : Design
    axis : None or (3,) array_like
        The tilt axis ``a`` in {B} (default the design's symmetry axis ``z_c``).
    azimuths : None or array_like (m,)
        Azimuths about ``a`` (rad); default 72 values, 0 to 355 deg by 5 deg.
    twist : float
        The reference pose's self-rotation (rad), as in ``design.central_rotation``.
    working_mode : optional
        As for :func:`spmkin.inverse_kinematics`.
    max_tilt, step : float
        The largest tilt searched and the scan spacing (rad, positive; ``max_tilt`` at most
        pi).

    Returns
    -------
    WorkspaceBoundary

    Raises
    ------
    InputError
        A bad argument (named).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> b = workspace_boundary(d, azimuths=np.radians([0.0, 120.0, 240.0]), twist=0.5)
    >>> np.round(np.degrees(b.tilt), 3).tolist()
    [51.96, 51.96, 51.96]
    >>> b.reason[0]
    'unreachable: leg A cannot close (|c|/rho = 1 + 1e-12 > 1)'

    At zero twist the central pose of ``haptic`` is itself outside:

    >>> b0 = workspace_boundary(d, azimuths=np.zeros(1))
    >>> b0.tilt.tolist(), b0.reason[0][:54]
    ([nan], 'the reference pose is outside: unreachable: leg A cann')
    """
    if azimuths is None:
        az = np.radians(np.arange(0.0, 360.0, 5.0))
    else:
        az = as_real_array(azimuths, "azimuths")
        if az.ndim != 1 or az.size == 0:
            raise InputError(f"Expected azimuths as a non-empty 1-d array (rad), got shape "
                             f"{az.shape}")
        require_finite(az, "azimuths")
    max_tilt = as_positive(max_tilt, "max_tilt")
    if max_tilt > math.pi:
        raise InputError(f"Expected max_tilt at most pi rad, got {max_tilt!r}")
    step = as_positive(step, "step")
    a, *_ = _tilt_frame(design, axis, 0.0)
    n = max(1, math.ceil(max_tilt / step))
    ts = np.linspace(0.0, max_tilt, n + 1)
    poses = tilted_poses(design, az[:, None], ts[None, :], a, twist)
    ik = inverse_kinematics(design, poses, working_mode)
    inside = ik.status == OK
    start_ok = inside[:, 0]
    leaves = ~inside
    leaves[:, 0] = False
    out_any = leaves.any(axis=1)
    j = np.argmax(leaves, axis=1)  # the first scanned tilt outside
    tilt = np.where(out_any, ts[j], max_tilt)
    status = np.where(out_any, ik.status[np.arange(az.size), j], OK).astype(np.int8)
    status = np.where(start_ok, status, ik.status[:, 0]).astype(np.int8)
    tilt = np.where(start_ok, tilt, np.nan)
    first_out = np.full(az.size, np.nan, dtype=object)
    idx = np.flatnonzero(start_ok & out_any)
    if idx.size:
        lo = ts[j[idx] - 1]
        hi = ts[j[idx]]
        for _ in range(_BISECT):
            mid = 0.5 * (lo + hi)
            sol = inverse_kinematics(design, tilted_poses(design, az[idx], mid, a, twist),
                                     working_mode)
            ok = sol.status == OK
            lo = np.where(ok, mid, lo)
            hi = np.where(ok, hi, mid)
        tilt[idx] = lo
        # the verdict just beyond the boundary, with its reason
        beyond = inverse_kinematics(design, tilted_poses(design, az[idx], hi, a, twist),
                                    working_mode)
        status[idx] = beyond.status
        for i, k in enumerate(idx):
            first_out[k] = str(np.atleast_1d(beyond.reason)[i])

    def describe(k):
        (k,) = k
        if not start_ok[k]:
            return "the reference pose is outside: " + str(ik.reason[k, 0])
        text = first_out[k]
        return text if isinstance(text, str) else reason_of(Status(int(status[k])))

    reason = reasons_where(status != OK, describe)
    return WorkspaceBoundary(az, tilt, status, reason, a, float(twist))


__all__ = ["NearestReachable", "Reachability", "WorkspaceBoundary", "nearest_reachable",
           "reachable", "tilted_poses", "workspace_boundary"]
