"""Frames, joint axes, link arcs and mass properties shared by the MJCF and URDF writers.

Every body of the exported model has its origin at the centre of rotation O (all joint axes
pass through O) and its frame chosen so that **the model's joint angle zero is the
conventions' zero angle** (docs/CONVENTIONS.md, "Joint angles and sensors"), for every one of
the nine joints; no ``ref`` offset is needed, and a simulator's joint coordinate *is* spmkin's
joint angle (modulo 2 pi: simulators do not wrap hinge angles).

Leg K is the chain base -> proximal link (hinge ``u_K``, angle theta1_K) -> distal link
(hinge ``w_K``, theta2_K) -> platform side (hinge ``v_K``, theta3_K):

- **Proximal link**: its frame is {B} at theta1_K = 0, the hinge axis is ``u_K``. Turning it by
  theta1_K about ``u_K`` carries ``w_K^0`` to ``w_K(theta1_K) = Rot(u_K, theta1_K) w_K^0``:
  exactly the conventions' actuated angle.
- **Distal link**: its frame is the proximal frame at theta2_K = 0, the hinge axis is
  ``w_K^0`` (in that frame). It carries the platform axis at
  ``v_K^0 = cos(alpha2_K) w_K^0 + sin(alpha2_K) (n_K x w_K^0)``, ``n_K = n(u_K, w_K^0)``,
  for which ``n(w_K, v_K) = n(u_K, w_K)``: theta2_K = sangle(n(u, w), n(w, v), w) = 0. A turn
  by q about ``w_K`` turns ``n(w_K, v_K)`` by q about ``w_K`` while ``n(u_K, w_K)`` stays:
  theta2_K = q.
- **Platform side**: its frame is {P} when the loop is closed; in the distal frame, at
  theta3_K = 0, it is the rotation ``Q_K`` with ``Q_K v_K^P = v_K^0`` and
  ``Q_K n(v_K^P, v_{K+1}^P) = n(w_K^0, v_K^0)``, i.e. ``Q_K = F_D F_P^T`` with the orthonormal
  frames ``F_P = [a, b, a x b]``, ``a = v_K^P``, ``b = n(v_K^P, v_{K+1}^P)`` and
  ``F_D = [v_K^0, n(w_K^0, v_K^0), v_K^0 x n(w_K^0, v_K^0)]``. The hinge axis is ``v_K^P``
  (in the child frame). Then theta3_K = sangle(n(w_K, v_K), n(v_K, v_{K+1}), v_K) = q.

For leg A the platform side *is* the platform (frame {P}); for legs B and C it is a light
"bearing" body whose frame must coincide with {P}: that is the loop closure (a ``weld`` of
the two frames in MJCF, a documented pair of closure frames in URDF).

**Links as arcs.** The proximal link is drawn as the great-circle arc from ``u_K`` to ``w_K``
on a sphere of radius ``proximal_radius``, the distal link from ``w_K`` to ``v_K`` on a sphere
of radius ``distal_radius``, the platform as the three arcs ``v_K^P -> v_{K+1}^P`` on a sphere
of radius ``platform_radius`` (SI units, metres). Each link's mass is spread uniformly on its
arc (a thin bent rod of radius ``thickness``): its centre of mass and inertia tensor about it
follow from the discretised arc (``samples`` points) plus the rod's own ``m t^2 / 2`` about
every axis (a small isotropic term that keeps the tensor positive definite). The platform's
payload is a point mass at ``payload_com`` (in {P}), added with the parallel-axis theorem.

Examples
--------
>>> import numpy as np, spmkin
>>> d = spmkin.Design.preset("haptic")
>>> legs = leg_frames(d)
>>> bool(np.allclose(legs[0].q_end @ d.platform_axes[0], legs[0].v0))
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..errors import InputError
from ..rotations import as_real_array, require_finite

#: The legs' letters, in the order of the trees the writers emit.
LEGS = "ABC"


def _unit(a: np.ndarray) -> np.ndarray:
    return a / np.linalg.norm(a)


def positive(value, name: str, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (or >= 0), or a typed error naming ``name``.

    Examples
    --------
    >>> positive(2, "kp")
    2.0
    >>> positive(float("inf"), "kp")
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected kp finite and > 0, got inf
    """
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InputError(f"Expected {name} as a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(f"Expected {name} finite and {bound}, got {value!r}")
    return x


def _positive_fields(options, names: tuple[str, ...], prefix: str) -> None:
    """Every field ``names`` of ``options`` checked by :func:`positive` as ``prefix.name``."""
    for name in names:
        positive(getattr(options, name), f"{prefix}.{name}")


def check_design(design) -> Design:
    """``design`` itself, or a typed error.

    Examples
    --------
    >>> check_design("haptic")
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected design as a spmkin.Design, got str
    """
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")
    return design


@dataclass(frozen=True)
class LinkGeometry:
    """Radii (m) of the spheres the links are drawn on, the rods' radius and the arcs'
    resolution.

    Examples
    --------
    >>> LinkGeometry(proximal_radius=0.05).distal_radius
    0.08
    >>> LinkGeometry(thickness=-1.0)
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected geometry.thickness finite and > 0, got -1.0
    """

    proximal_radius: float = 0.06
    distal_radius: float = 0.08
    platform_radius: float = 0.08
    thickness: float = 0.004
    segments: int = 8

    def __post_init__(self) -> None:
        _positive_fields(self, ("proximal_radius", "distal_radius", "platform_radius",
                                "thickness"), "geometry")
        if isinstance(self.segments, bool) or not isinstance(self.segments, int | np.integer) \
                or not 1 <= self.segments <= 64:
            raise InputError(f"Expected geometry.segments as a whole number in 1..64, got "
                             f"{self.segments!r}")


@dataclass(frozen=True)
class MassProperties:
    """Masses (kg) of the links and the platform, and the platform's payload.

    The design carries no masses; these defaults describe a small desktop SPM: 50 g per
    proximal and distal link, a 100 g platform, 1 g per closure bearing (legs B and C), no
    payload. ``payload_com`` is the payload's centre of mass in {P} (m).

    Examples
    --------
    >>> MassProperties(payload_mass=0.5, payload_com=(0, 0, 0.05)).payload_com
    (0.0, 0.0, 0.05)
    >>> MassProperties(platform_mass=0.0)
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected masses.platform_mass finite and > 0, got 0.0
    """

    proximal_mass: float = 0.05
    distal_mass: float = 0.05
    platform_mass: float = 0.10
    bearing_mass: float = 0.001
    payload_mass: float = 0.0
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        _positive_fields(self, ("proximal_mass", "distal_mass", "platform_mass",
                                "bearing_mass"), "masses")
        positive(self.payload_mass, "masses.payload_mass", allow_zero=True)
        c = as_real_array(self.payload_com, "masses.payload_com")
        if c.shape != (3,):
            raise InputError(f"Expected masses.payload_com of shape (3,), got shape {c.shape}")
        require_finite(c, "masses.payload_com")
        object.__setattr__(self, "payload_com", tuple(float(x) for x in c))


@dataclass(frozen=True)
class LegFrames:
    """The frames of one leg at its zero angles (see the module docstring).

    ``u``, ``w0`` and ``v0`` are in the proximal/distal frames (= {B} at zero), ``q_end`` is
    the platform side's rotation in the distal frame at theta3 = 0, ``v_p`` the hinge axis
    ``v_K^P`` in the platform side's frame.
    """

    u: np.ndarray
    w0: np.ndarray
    v0: np.ndarray
    q_end: np.ndarray
    v_p: np.ndarray


def leg_frames(design: Design) -> tuple[LegFrames, LegFrames, LegFrames]:
    """The zero-angle frames and hinge axes of legs A, B, C.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> legs = leg_frames(spmkin.Design.preset("orbita3d"))
    >>> [bool(np.allclose(leg.q_end.T @ leg.q_end, np.eye(3))) for leg in legs]
    [True, True, True]
    """
    check_design(design)
    u_all, w0_all = design.base_axes, design.w0
    vp_all, alpha2 = design.platform_axes, design.alpha2_legs
    out = []
    for k in range(3):
        u, w0, vp = u_all[k], w0_all[k], vp_all[k]
        n = _unit(np.cross(u, w0))
        v0 = math.cos(alpha2[k]) * w0 + math.sin(alpha2[k]) * np.cross(n, w0)
        a, b = vp, _unit(np.cross(vp, vp_all[(k + 1) % 3]))
        f_p = np.stack([a, b, np.cross(a, b)], axis=1)
        nd = _unit(np.cross(w0, v0))
        f_d = np.stack([v0, nd, np.cross(v0, nd)], axis=1)
        out.append(LegFrames(u.copy(), w0.copy(), v0, f_d @ f_p.T, vp.copy()))
    return out[0], out[1], out[2]


def arc(a: np.ndarray, b: np.ndarray, radius: float, n: int) -> np.ndarray:
    """``n + 1`` points of the great-circle arc from unit ``a`` to unit ``b`` (not antipodal)
    on the sphere of ``radius``.

    Examples
    --------
    >>> import numpy as np
    >>> p = arc(np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), 2.0, 2)
    >>> np.round(p, 6).tolist()[1]
    [1.414214, 1.414214, 0.0]
    """
    angle = math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b))
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    if angle < 1e-12:
        return radius * np.repeat(a[None], n + 1, axis=0)
    s = math.sin(angle)
    return radius * (np.sin((1 - t) * angle) * a + np.sin(t * angle) * b) / s


@dataclass(frozen=True)
class Inertial:
    """Mass (kg), centre of mass (m) and inertia tensor about it (kg m^2), in a body frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def rod_inertial(points: np.ndarray, mass: float, thickness: float) -> Inertial:
    """The inertial of ``mass`` spread uniformly along the polyline ``points`` (m, 2 or more).

    Examples
    --------
    A straight rod of length 1 along x: ``I_yy = m L^2 / 12`` (plus the rod's own term).

    >>> import numpy as np
    >>> p = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    >>> ine = rod_inertial(p, 1.0, 1e-6)
    >>> ine.com.tolist(), round(float(ine.inertia[1, 1]), 3)
    ([0.5, 0.0, 0.0], 0.083)
    """
    # midpoint rule on many sub-segments: each sub-segment's mass at its midpoint
    seg = np.diff(points, axis=0)
    length = np.linalg.norm(seg, axis=1)
    k = 32
    t = (np.arange(k) + 0.5) / k
    pts = (points[:-1, None, :] + t[None, :, None] * seg[:, None, :]).reshape(-1, 3)
    w = np.repeat(length / k, k)
    w = w / w.sum() * mass
    com = w @ pts
    d = pts - com
    inertia = (np.eye(3) * (w @ np.sum(d * d, axis=1)) - (d * w[:, None]).T @ d
               + np.eye(3) * mass * thickness**2 / 2)
    return Inertial(mass, com, 0.5 * (inertia + inertia.T))


def combine(parts: list[Inertial]) -> Inertial:
    """The inertial of rigidly joined parts (parallel-axis theorem).

    Examples
    --------
    >>> import numpy as np
    >>> a = Inertial(1.0, np.array([1.0, 0, 0]), np.zeros((3, 3)))
    >>> b = Inertial(1.0, np.array([-1.0, 0, 0]), np.zeros((3, 3)))
    >>> c = combine([a, b])
    >>> c.mass, c.com.tolist(), np.diag(c.inertia).tolist()
    (2.0, [0.0, 0.0, 0.0], [0.0, 2.0, 2.0])
    """
    mass = float(sum(p.mass for p in parts))
    com = np.sum([p.mass * p.com for p in parts], axis=0) / mass
    inertia = np.zeros((3, 3))
    for p in parts:
        d = p.com - com
        inertia += p.inertia + p.mass * (np.eye(3) * (d @ d) - np.outer(d, d))
    return Inertial(mass, com, inertia)


@dataclass(frozen=True)
class LegGeometry:
    """The arcs (points in the body frames, m) and inertials of one leg."""

    proximal: np.ndarray
    distal: np.ndarray
    proximal_inertial: Inertial
    distal_inertial: Inertial


def leg_geometry(legs, geometry: LinkGeometry, masses: MassProperties) -> list[LegGeometry]:
    """Arcs and inertials of the three legs' proximal and distal links.

    Examples
    --------
    >>> import spmkin
    >>> g = leg_geometry(leg_frames(spmkin.Design.preset("haptic")), LinkGeometry(),
    ...                  MassProperties())
    >>> g[0].proximal.shape, round(g[0].proximal_inertial.mass, 3)
    ((9, 3), 0.05)
    """
    out = []
    n = geometry.segments
    for leg in legs:
        prox = arc(leg.u, leg.w0, geometry.proximal_radius, n)
        dist = arc(leg.w0, leg.v0, geometry.distal_radius, n)
        out.append(LegGeometry(prox, dist,
                               rod_inertial(prox, masses.proximal_mass, geometry.thickness),
                               rod_inertial(dist, masses.distal_mass, geometry.thickness)))
    return out


def platform_arcs(design: Design, geometry: LinkGeometry) -> list[np.ndarray]:
    """The platform's three arcs ``v_K^P -> v_{K+1}^P`` (points in {P}, m).

    Examples
    --------
    >>> import spmkin
    >>> [a.shape for a in platform_arcs(spmkin.Design.preset("haptic"), LinkGeometry())]
    [(9, 3), (9, 3), (9, 3)]
    """
    vp = design.platform_axes
    return [arc(vp[k], vp[(k + 1) % 3], geometry.platform_radius, geometry.segments)
            for k in range(3)]


def platform_inertial(design: Design, geometry: LinkGeometry,
                      masses: MassProperties) -> Inertial:
    """The platform's inertial in {P}: its three arcs and the payload (a point mass).

    Examples
    --------
    >>> import spmkin
    >>> m = MassProperties(payload_mass=0.5, payload_com=(0, 0, 0.05))
    >>> ine = platform_inertial(spmkin.Design.preset("haptic"), LinkGeometry(), m)
    >>> round(ine.mass, 6)
    0.6
    """
    pts = np.concatenate(platform_arcs(design, geometry))
    parts = [rod_inertial(pts, masses.platform_mass, geometry.thickness)]
    if masses.payload_mass > 0:
        parts.append(Inertial(masses.payload_mass, np.array(masses.payload_com),
                              np.zeros((3, 3))))
    return combine(parts)


def bearing_inertial(legs, k: int, geometry: LinkGeometry, masses: MassProperties) -> Inertial:
    """The closure bearing of leg ``k`` (B or C): a small sphere on ``v_K^P`` (in {P}).

    Examples
    --------
    >>> import spmkin
    >>> legs = leg_frames(spmkin.Design.preset("haptic"))
    >>> bearing_inertial(legs, 1, LinkGeometry(), MassProperties()).mass
    0.001
    """
    r = 2 * geometry.thickness
    return Inertial(masses.bearing_mass, geometry.platform_radius * legs[k].v_p,
                    np.eye(3) * 0.4 * masses.bearing_mass * r * r)


def geometry_and_masses(geometry, masses) -> tuple[LinkGeometry, MassProperties]:
    """The writers' options ``geometry`` and ``masses``, checked, with their defaults for None.

    Examples
    --------
    >>> geometry_and_masses(None, None)[0] == LinkGeometry()
    True
    >>> geometry_and_masses(0.06, None)
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected geometry as a LinkGeometry, got float
    """
    if geometry is not None and not isinstance(geometry, LinkGeometry):
        raise InputError(f"Expected geometry as a LinkGeometry, got {type(geometry).__name__}")
    if masses is not None and not isinstance(masses, MassProperties):
        raise InputError(f"Expected masses as a MassProperties, got {type(masses).__name__}")
    return geometry or LinkGeometry(), masses or MassProperties()


@dataclass(frozen=True)
class ModelParts:
    """Everything the writers draw, for one design: the options, the legs' frames and
    geometry, the platform's arcs and inertial, and the inertials of the bearings of legs B
    and C (leg A's platform side is the platform itself)."""

    geometry: LinkGeometry
    masses: MassProperties
    legs: tuple[LegFrames, LegFrames, LegFrames]
    geo: list[LegGeometry]
    platform_arcs: list[np.ndarray]
    platform_inertial: Inertial
    bearing_inertials: tuple[Inertial, Inertial]


def model_parts(design: Design, geometry=None, masses=None) -> ModelParts:
    """The :class:`ModelParts` of ``design`` (``geometry`` and ``masses`` checked as by
    :func:`geometry_and_masses`).

    Examples
    --------
    >>> import spmkin
    >>> parts = model_parts(spmkin.Design.preset("haptic"))
    >>> len(parts.platform_arcs), [b.mass for b in parts.bearing_inertials]
    (3, [0.001, 0.001])
    """
    geometry, masses = geometry_and_masses(geometry, masses)
    legs = leg_frames(design)
    return ModelParts(geometry, masses, legs, leg_geometry(legs, geometry, masses),
                      platform_arcs(design, geometry),
                      platform_inertial(design, geometry, masses),
                      (bearing_inertial(legs, 1, geometry, masses),
                       bearing_inertial(legs, 2, geometry, masses)))


def fmt(x) -> str:
    """Numbers as exact decimal text (``repr`` of floats), space separated.

    Examples
    --------
    >>> fmt([0.1, 1.0, -2.5e-17])
    '0.1 1.0 -2.5e-17'
    """
    return " ".join(repr(float(v)) for v in np.ravel(x))
