"""The calibration parameters of an SPM: a chart of the as-built geometry around a nominal design.

(The coordinates of :class:`spmkin.design.ParameterCovariance`; re-exported by
:mod:`spmkin.calibration.model`.)

Every as-built geometry near a nominal design ``N`` is given by 30 small coordinates ``x``
(deltas from the drawing, radians), per leg K:

- ``tilt1_uK``, ``tilt2_uK``: the base axis turned by the rotation vector
  ``G_K = exp(a t1_K + b t2_K)`` (``t1_K, t2_K`` an orthonormal basis of the plane normal to
  the nominal ``u_K``); the proximal link turns with its axis, so a tilt leaves ``alpha1_K``
  alone: ``u_K = G_K u_K^N``, ``w_K^0 = G_K Rot(u_K^N, az_K) Rot(n_K, d alpha1_K) w_K^{0,N}``
  with ``n_K = n(u_K^N, w_K^{0,N})``;
- ``alpha1_K``, ``alpha2_K``: the link angles (``alpha1_K`` exactly ``alpha1_K^N + d``);
- ``azimuth_w0K`` (``az_K``): ``w_K^0`` turned about ``u_K``. It is *exactly* an offset of
  theta1_K: the same physical link at ``theta1_K - az_K``, so a reading
  ``z = d theta1 + o`` is the reading of the undisturbed link with the offset ``o - d az_K``.
  Unless ``azimuth_w0K`` is itself a parameter, the chart carries it in ``offset_theta1K``
  (the documented equivalence, never estimated twice);
- ``tilt1_vK``, ``tilt2_vK``: the platform axis ``v_K^P = exp(c s1_K + e s2_K) v_K^{P,N}``;
- ``offset_<sensor>`` for the nine sensors: ``o_j = o_j^N + d o_j``.

Tangent bases. ``t1`` of ``u_B`` is the unit component of ``u_A`` normal to ``u_B``, so that a
rotation of the whole base about ``u_A`` moves only ``tilt1_uB`` among the tilts of ``u_B``;
``s1`` of ``v_B^P`` likewise from ``v_A^P``. Other axes (and ``u_B`` of a coaxial base) use the
coordinate axis least aligned with them. ``t2 = axis x t1``.

Gauge freedoms. Without an external reference of the orientation, a rotation ``Q`` of the whole
base (``u_K, w_K^0 -> Q u_K, Q w_K^0``, every ``R -> Q R``) and a rotation of the whole
platform frame (``v_K^P -> Q v_K^P``, ``R -> R Q^T``) change no reading. The documented gauge
rule holds (in this order) ``tilt1_uA, tilt2_uA, tilt1_uB`` (base: ``u_A`` and the plane of
``u_A, u_B`` are the drawing's; for a coaxial base ``offset_theta1A`` takes the place of
``tilt1_uB``) and ``tilt1_vA, tilt2_vA, tilt1_vB`` (platform) at their nominal values; these are
the *device frames* of an as-built SPM. :func:`gauge_generators` gives the six generators in
chart coordinates, so any other dependency the data leave undetermined is told apart from a
frame rotation.

The forward model of a reading is ``z_j = wrap(d_j theta_j(R; geometry) + o_j)`` with the
conventions' joint angles, computed here in vectorised numpy over a batch of geometries (for
the finite differences of the parameter Jacobian) and of poses; its orientation derivatives are
the serial-chain rows ``(w x v, v x u, u x w) / det[u, w, v]`` of :mod:`spmkin.fusion`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError
from ..sensors import ACTUATED, ALL_SENSORS, LEGS
from .value import Design

#: The 30 chart coordinates, in order.
OFFSET_NAMES = tuple(f"offset_{s}" for s in ALL_SENSORS)
ALPHA1_NAMES = tuple(f"alpha1_{k}" for k in LEGS)
ALPHA2_NAMES = tuple(f"alpha2_{k}" for k in LEGS)
TILT_U_NAMES = tuple(f"tilt{i}_u{k}" for k in LEGS for i in (1, 2))
AZIMUTH_NAMES = tuple(f"azimuth_w0{k}" for k in LEGS)
TILT_V_NAMES = tuple(f"tilt{i}_v{k}" for k in LEGS for i in (1, 2))
ALL_PARAMETERS = (OFFSET_NAMES + ALPHA1_NAMES + ALPHA2_NAMES + TILT_U_NAMES + AZIMUTH_NAMES
                  + TILT_V_NAMES)
_INDEX = {n: i for i, n in enumerate(ALL_PARAMETERS)}
GROUPS = ("offsets", "links", "axes")

#: The gauge rule's priority: parameters held first when the data leave directions open.
GAUGE_PRIORITY = ("tilt1_uA", "tilt2_uA", "tilt1_uB", "tilt1_vA", "tilt2_vA", "tilt1_vB",
                  "azimuth_w0A", "azimuth_w0B", "azimuth_w0C", "offset_theta1A")


def index_of(name: str) -> int:
    """Position of a parameter name in :data:`ALL_PARAMETERS`.

    Examples
    --------
    >>> index_of(ALL_PARAMETERS[12]) == 12
    True
    >>> try:
    ...     index_of("no_such_parameter")
    ... except InputError as exc:
    ...     print(str(exc)[:44])
    params: unknown parameter 'no_such_parameter
    """
    try:
        return _INDEX[name]
    except KeyError:
        raise InputError(f"params: unknown parameter {name!r}; expected a group "
                         f"({', '.join(GROUPS)}) or one of {', '.join(ALL_PARAMETERS)}") from None


def resolve_parameters(params, sensors: Sequence[str]) -> tuple[tuple[str, ...], list[str]]:
    """Parameter names from groups and names; returns (names in chart order, notes).

    ``"offsets"``: the offsets of the sensors read; ``"links"``: ``alpha1_K, alpha2_K``;
    ``"axes"``: the tilts of ``u_K`` and ``v_K^P`` and ``azimuth_w0K`` -- the latter left out
    (with a note) when ``offset_theta1K`` is also estimated, being the same parameter.

    Examples
    --------
    >>> names, notes = resolve_parameters("offsets", ["theta1A", "theta1B", "theta1C",
    ...                                                "theta2A"])
    >>> names
    ('offset_theta1A', 'offset_theta1B', 'offset_theta1C', 'offset_theta2A')
    """
    if isinstance(params, str):
        items = [params]
    else:
        try:
            items = list(params)
        except TypeError:
            raise InputError(f"Expected params as a group name or a list of names, got "
                             f"{params!r}") from None
    if not items:
        raise InputError("Expected params with at least one parameter or group, got none")
    chosen: set[str] = set()
    groups: set[str] = set()
    for item in items:
        if not isinstance(item, str):
            raise InputError(f"Expected params as names (str), got {item!r}")
        item = item.strip()
        if item in GROUPS:
            groups.add(item)
        else:
            index_of(item)
            chosen.add(item)
    notes = []
    if "offsets" in groups:
        chosen.update(f"offset_{s}" for s in sensors)
    if "links" in groups:
        chosen.update(ALPHA1_NAMES + ALPHA2_NAMES)
    if "axes" in groups:
        chosen.update(TILT_U_NAMES + TILT_V_NAMES)
        for k in LEGS:
            if f"offset_theta1{k}" in chosen:
                notes.append(f"azimuth_w0{k} (w_{k}^0 turned about u_{k}) is the offset of "
                             f"theta1{k}: estimated as offset_theta1{k}")
            else:
                chosen.add(f"azimuth_w0{k}")
    return tuple(n for n in ALL_PARAMETERS if n in chosen), notes


def _unit(a):
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def rodrigues(rv: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of rotation vectors (..., 3) (exact, also near zero).

    Examples
    --------
    >>> import numpy as np
    >>> bool(np.allclose(rodrigues(np.array([0, 0, np.pi / 2])) @ [1, 0, 0], [0, 1, 0]))
    True
    """
    rv = np.asarray(rv, dtype=float)
    th = np.linalg.norm(rv, axis=-1)[..., None, None]
    K = np.zeros(rv.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -rv[..., 2], rv[..., 1], -rv[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = rv[..., 2], -rv[..., 1], rv[..., 0]
    small = th < 1e-4
    th2 = th * th
    a = np.where(small, 1 - th2 / 6 + th2 * th2 / 120, np.sin(th) / np.where(small, 1, th))
    b = np.where(small, 0.5 - th2 / 24 + th2 * th2 / 720,
                 (1 - np.cos(th)) / np.where(small, 1, th2))
    return np.eye(3) + a * K + b * (K @ K)


def log_rotation(R: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) of rotations (..., 3, 3) (accurate near zero).

    Examples
    --------
    >>> from spmkin.rotations import rotation_from_rotvec
    >>> np.round(log_rotation(rotation_from_rotvec(np.array([1e-9, 0.2, -0.3]))), 12).tolist()
    [1e-09, 0.2, -0.3]
    """

    R = np.asarray(R, dtype=float)
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_rotvec().reshape(R.shape[:-2] + (3,))


def _tangent(axis: np.ndarray, towards: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """An orthonormal basis (t1, t2) of the plane normal to a unit axis."""
    t = None
    if towards is not None:
        c = towards - (towards @ axis) * axis
        if np.linalg.norm(c) > 1e-6:
            t = c / np.linalg.norm(c)
    if t is None:
        e = np.zeros(3)
        e[int(np.argmin(np.abs(axis)))] = 1.0
        t = _unit(e - (e @ axis) * axis)
    return t, np.cross(axis, t)


def _rot_about(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations (..., 3, 3) about one fixed unit axis (3,) by angles (...)."""
    return rodrigues(np.asarray(angle)[..., None] * axis)


@dataclass(frozen=True)
class Geometry:
    """A batch of geometries: u, w0 (B, 3, 3) in {B}, alpha2 (B, 3), v_platform (B, 3, 3) in
    {P}, offsets (B, 9).

    Examples
    --------
    >>> g = Chart(Design.preset("haptic")).geometry(np.zeros((2, 30)))
    >>> g.u.shape, g.alpha2.shape, g.offsets.shape
    ((2, 3, 3), (2, 3), (2, 9))
    """

    u: np.ndarray
    w0: np.ndarray
    alpha2: np.ndarray
    v_platform: np.ndarray
    offsets: np.ndarray


class Chart:
    """The 30 chart coordinates of the as-built geometry around a nominal design.

    Parameters
    ----------
    nominal : Design
    azimuth : sequence of three bools, optional
        Whether ``azimuth_w0K`` is a coordinate of its own (True) or carried in
        ``offset_theta1K`` (False, the default: the two are the same parameter).

    Examples
    --------
    >>> import numpy as np
    >>> chart = Chart(Design.preset("haptic"))
    >>> d = chart.design(np.zeros(30))
    >>> bool(np.allclose(d.w0, Design.preset("haptic").w0))
    True
    """

    def __init__(self, nominal: Design, azimuth: Sequence[bool] = (False, False, False)):
        self.nominal = nominal
        self.azimuth = tuple(bool(a) for a in azimuth)
        u = np.array(nominal.base_axes, dtype=float)
        w0 = np.array(nominal.w0, dtype=float)
        vp = np.array(nominal.platform_axes, dtype=float)
        self.u = u
        self.w0 = w0
        self.vp = vp
        self.alpha1 = np.array(nominal.alpha1_legs, dtype=float)
        self.alpha2 = np.array(nominal.alpha2_legs, dtype=float)
        self.offsets = np.array(nominal.offsets, dtype=float)
        self.directions = np.array(nominal.directions, dtype=float)
        self.n = np.stack([_unit(np.cross(u[k], w0[k])) for k in range(3)])
        tu, tv = [], []
        for k in range(3):
            tu.append(_tangent(u[k], u[0] if k == 1 else None))
            tv.append(_tangent(vp[k], vp[0] if k == 1 else None))
        self.tu = np.array(tu)  # (3 legs, 2, 3)
        self.tv = np.array(tv)
        self.working_mode = np.array(nominal.working_mode, dtype=float)

    # ------------------------------------------------------------------ x -> geometry
    def geometry(self, x: np.ndarray) -> Geometry:
        """Geometries of a batch of coordinates x (B, 30) (or (30,): B = 1).

        Examples
        --------
        >>> chart = Chart(Design.preset("haptic"))
        >>> x = np.zeros(30)
        >>> x[index_of(ALL_PARAMETERS[0])] = 0.01  # an encoder offset (rad)
        >>> g = chart.geometry(x)
        >>> round(float(g.offsets[0, 0] - chart.offsets[0]), 12)
        0.01
        """
        x = np.atleast_2d(np.asarray(x, dtype=float))
        B = x.shape[0]
        off = self.offsets + x[:, :9]
        da1 = x[:, 9:12]
        a2 = self.alpha2 + x[:, 12:15]
        tu = x[:, 15:21].reshape(B, 3, 2)
        az = x[:, 21:24] * np.array(self.azimuth, dtype=float)
        tv = x[:, 24:30].reshape(B, 3, 2)
        u = np.empty((B, 3, 3))
        w0 = np.empty((B, 3, 3))
        vp = np.empty((B, 3, 3))
        for k in range(3):
            G = rodrigues(tu[:, k, 0:1] * self.tu[k, 0] + tu[:, k, 1:2] * self.tu[k, 1])
            w = _rot_about(self.n[k], da1[:, k]) @ self.w0[k]
            w = np.einsum("bij,bj->bi", _rot_about(self.u[k], az[:, k]), w)
            u[:, k] = G @ self.u[k]
            w0[:, k] = np.einsum("bij,bj->bi", G, w)
            Gv = rodrigues(tv[:, k, 0:1] * self.tv[k, 0] + tv[:, k, 1:2] * self.tv[k, 1])
            vp[:, k] = Gv @ self.vp[k]
        return Geometry(u, w0, a2, vp, off)

    def design(self, x: np.ndarray, name: str | None = None) -> Design:
        """The Design of coordinates x (30,): geometry and sensor model.

        Examples
        --------
        >>> chart = Chart(Design.preset("haptic"))
        >>> x = np.zeros(30)
        >>> x[0] = 0.01
        >>> d = chart.design(x, name="as-built")
        >>> d.name, round(float(d.offsets[0]), 12)
        ('as-built', 0.01)
        """
        g = self.geometry(x)
        nom = self.nominal
        return Design.from_axes(g.u[0], g.w0[0], g.alpha2[0], g.v_platform[0],
                                nom.working_mode, symmetry_axis=nom.symmetry_axis,
                                name=name or f"{nom.name}-calibrated",
                                offsets=tuple(float(o) for o in g.offsets[0]),
                                directions=nom.directions, limits=nom.limits)

    # ------------------------------------------------------------------ design -> x
    def coordinates(self, design: Design) -> np.ndarray:
        """The chart coordinates (30,) of a design near the nominal one (inverse of
        :meth:`design`; the azimuth folded into ``offset_theta1K`` where the chart says so).

        Examples
        --------
        >>> import numpy as np
        >>> chart = Chart(Design.preset("haptic"))
        >>> x = np.radians(np.linspace(-0.3, 0.3, 30))
        >>> x[21:24] = 0.0  # the azimuths are carried in the offsets of theta1 in this chart
        >>> bool(np.allclose(chart.coordinates(chart.design(x)), x, atol=1e-12))
        True
        """
        x = np.zeros(30)
        u = np.array(design.base_axes)
        w0 = np.array(design.w0)
        vp = np.array(design.platform_axes)
        x[:9] = np.array(design.offsets) - self.offsets
        x[12:15] = np.array(design.alpha2_legs) - self.alpha2
        for k in range(3):
            r = _minimal_rotvec(self.u[k], u[k])
            x[15 + 2 * k] = r @ self.tu[k, 0]
            x[16 + 2 * k] = r @ self.tu[k, 1]
            wt = rodrigues(r).T @ w0[k]
            a1 = math.atan2(float(np.linalg.norm(np.cross(self.u[k], wt))), float(self.u[k] @ wt))
            x[9 + k] = a1 - self.alpha1[k]
            m_nom = _unit(self.w0[k] - (self.w0[k] @ self.u[k]) * self.u[k])
            m_new = _unit(wt - (wt @ self.u[k]) * self.u[k])
            az = math.atan2(float(np.cross(m_nom, m_new) @ self.u[k]), float(m_nom @ m_new))
            if self.azimuth[k]:
                x[21 + k] = az
            else:
                j = ALL_SENSORS.index(ACTUATED[k])
                x[j] = _wrap(x[j] - self.directions[j] * az)
            rv = _minimal_rotvec(self.vp[k], vp[k])
            x[24 + 2 * k] = rv @ self.tv[k, 0]
            x[25 + 2 * k] = rv @ self.tv[k, 1]
        x[:9] = _wrap(x[:9])
        return x

    def nominal_value(self, name: str) -> float:
        """The drawing's value of a parameter (rad): the offset or link angle, 0 otherwise.

        Examples
        --------
        >>> d = Design.preset("haptic")
        >>> chart = Chart(d)
        >>> chart.nominal_value(ALL_PARAMETERS[0]) == float(d.offsets[0])
        True
        """
        i = index_of(name)
        if i < 9:
            return float(self.offsets[i])
        if i < 12:
            return float(self.alpha1[i - 9])
        if i < 15:
            return float(self.alpha2[i - 12])
        return 0.0


def _wrap(a):
    return np.arctan2(np.sin(a), np.cos(a))


def _minimal_rotvec(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation vector normal to a that turns unit a onto unit b."""
    c = np.cross(a, b)
    s = float(np.linalg.norm(c))
    ang = math.atan2(s, float(a @ b))
    if s < 1e-300:
        return np.zeros(3)
    return c / s * ang


def frame_rotated(design: Design, base: np.ndarray | None = None,
                  platform: np.ndarray | None = None) -> Design:
    """The same device described in rotated frames: the base axes turned by ``base`` (3, 3)
    and the platform axes by ``platform`` (3, 3). It gives the same readings at
    ``base @ R @ platform.T`` as ``design`` at R.

    Examples
    --------
    >>> import numpy as np
    >>> d = frame_rotated(Design.preset("haptic"), base=np.eye(3))
    >>> bool(np.allclose(d.w0, Design.preset("haptic").w0))
    True
    """
    Qb = np.eye(3) if base is None else np.asarray(base, float)
    Qp = np.eye(3) if platform is None else np.asarray(platform, float)
    u = np.array(design.base_axes) @ Qb.T
    w0 = np.array(design.w0) @ Qb.T
    vp = np.array(design.platform_axes) @ Qp.T
    return Design.from_axes(u, w0, design.alpha2_legs, vp, design.working_mode,
                            symmetry_axis=np.array(design.symmetry_axis) @ Qb.T,
                            name=design.name, offsets=design.offsets,
                            directions=design.directions, limits=design.limits)


def gauge_generators(chart: Chart, at: Design | None = None, h: float = 1e-6) -> np.ndarray:
    """(30, 6) chart directions of the frame rotations at the design ``at`` (default the
    nominal one): columns 0-2 the whole base turned about e_x, e_y, e_z, columns 3-5 the whole
    platform frame (central differences of :meth:`Chart.coordinates`).

    Examples
    --------
    >>> G = gauge_generators(Chart(Design.preset("haptic")))
    >>> G.shape, int(np.linalg.matrix_rank(G, tol=1e-6))  # six frame rotations, independent
    ((30, 6), 6)
    """
    at = chart.nominal if at is None else at
    out = np.empty((30, 6))
    for j in range(6):
        e = np.zeros(3)
        e[j % 3] = h
        cols = []
        for sgn in (1.0, -1.0):
            Q = rodrigues(sgn * e)
            d = frame_rotated(at, base=Q if j < 3 else None,
                              platform=Q if j >= 3 else None)
            cols.append(chart.coordinates(d))
        out[:, j] = (cols[0] - cols[1]) / (2 * h)
    return out


# ---------------------------------------------------------------------- the forward model
def _sangle(a, b, axis):
    return np.arctan2(np.einsum("...i,...i", np.cross(a, b), axis),
                      np.einsum("...i,...i", a, b))


def joint_angles(g: Geometry, R: np.ndarray, working_mode: np.ndarray, derivatives=False):
    """The nine joint angles of every geometry of a batch at every pose.

    Parameters
    ----------
    g : Geometry
        B geometries.
    R : (n, 3, 3)
        Platform rotations.
    working_mode : (3,)
    derivatives : bool
        Also return ``D`` (B, n, 9, 3) = d angle / d omega (base frame).

    Returns
    -------
    theta : (B, n, 9) in sensor order (NaN where a leg cannot close)
    ok : (B, n) bool
    D : (B, n, 9, 3), only with ``derivatives``

    Examples
    --------
    >>> from spmkin.inverse import inverse_kinematics
    >>> d = Design.preset("haptic")
    >>> chart = Chart(d)
    >>> R = d.central_rotation(np.array([0.3, 0.6]))
    >>> theta, ok = joint_angles(chart.geometry(np.zeros(30)), R, chart.working_mode)
    >>> theta.shape, ok.tolist(), bool(np.allclose(theta[0], inverse_kinematics(d, R).joints))
    ((1, 2, 9), [[True, True]], True)
    """
    u = g.u[:, None]  # (B, 1, 3, 3)
    w0 = g.w0[:, None]
    v = np.einsum("nij,bkj->bnki", R, g.v_platform)  # (B, n, 3, 3)
    ca1 = np.einsum("bnki,bnki->bnk", u, w0)
    mm = w0 - ca1[..., None] * u
    sa1 = np.linalg.norm(mm, axis=-1)
    m = mm / sa1[..., None]
    um = np.cross(u, m)
    a = sa1 * np.einsum("bnki,bnki->bnk", m, v)
    b = sa1 * np.einsum("bnki,bnki->bnk", um, v)
    c = np.cos(g.alpha2)[:, None, :] - ca1 * np.einsum("bnki,bnki->bnk", u, v)
    rho = np.sqrt(a * a + b * b)
    cd = c / rho
    ok = np.all(np.abs(cd) <= 1.0 + 1e-12, axis=-1)
    cd = np.clip(cd, -1.0, 1.0)
    sd = -working_mode * np.sqrt(1.0 - cd * cd)
    ct = (a * cd - b * sd) / rho
    st = (b * cd + a * sd) / rho
    t1 = np.arctan2(st, ct)
    w = ca1[..., None] * u + sa1[..., None] * (ct[..., None] * m + st[..., None] * um)
    uu = np.broadcast_to(u, w.shape)
    nuw = np.cross(uu, w)
    nwv = np.cross(w, v)
    nvv = np.cross(v, np.roll(v, -1, axis=-2))
    t2 = _sangle(nuw, nwv, w)
    t3 = _sangle(nwv, nvv, v)
    theta = np.concatenate([t1, t2, t3], axis=-1)
    theta[~ok] = np.nan
    if not derivatives:
        return theta, ok
    det = np.einsum("bnki,bnki->bnk", nuw, v)[..., None]
    det = np.where(det == 0.0, np.nan, det)
    D = np.concatenate([nwv / det, np.cross(v, uu) / det, nuw / det], axis=-2)
    D[~ok] = np.nan
    return theta, ok, D
