"""The geometry of a 3-RRR spherical parallel manipulator, as an immutable value.

Angles are in radians. The frames and axes follow ``docs/CONVENTIONS.md``. In general a design
is, for each leg K (sections *Geometry of a design* and *General designs*):

- its base axis ``u_K`` (actuated joint) in the base frame {B};
- its intermediate axis at zero actuated angle ``w_K^0`` (in {B}), so that
  ``alpha1_K = angle(u_K, w_K^0)`` and ``w_K(theta1_K) = Rot(u_K, theta1_K) @ w_K^0``;
- its distal link angle ``alpha2_K``: the loop closes when ``w_K . v_K = cos(alpha2_K)``;
- its platform axis ``v_K^P`` in the platform frame {P}, ``v_K = R @ v_K^P``;

plus the working mode, the base symmetry axis ``z_c`` (it defines the central position and the
default view, nothing in the kinematics), the reading model of every sensor
(``z_j = wrap(d_j theta_j + o_j)``) and optional joint limits.

The symmetric family of the paper (one ``alpha1``, one ``alpha2``, platform axes on a cone of
half-angle ``beta``) is the special case built by ``Design(alpha1, alpha2, beta, eta0, base)``:
``w_K^0 = cos(alpha1) u_K + sin(alpha1) m_K`` with ``m_K = unit(z_c - (z_c . u_K) u_K)``, or for
the coaxial base (``u_K = e_z``) ``w_K^0 = (sin a1 cos s_K, sin a1 sin s_K, cos a1)``,
``s_K = sigma0 + (0, 2pi/3, 4pi/3)``. Any other geometry is built with :meth:`Design.from_axes`.

Every kernel sees the same packed parameters (:class:`KernelParams`): per leg ``u_K``,
``m_K = unit(w_K^0 - (w_K^0 . u_K) u_K)``, ``u_K x m_K``, ``v_K^P`` and the link cosines and
sines ``(cos alpha1_K, sin alpha1_K, cos alpha2_K, sin alpha2_K)``, so that
``w_K(t) = cos(alpha1_K) u_K + sin(alpha1_K) (cos t m_K + sin t u_K x m_K)`` for every design.

Examples
--------
>>> import math, spmkin
>>> d = spmkin.Design.preset("haptic")
>>> d.is_symmetric, d.is_coaxial, d.working_mode
(True, False, (-1, -1, -1))
>>> o = spmkin.Design.coaxial(math.radians(126), math.pi / 2, math.pi / 2, eta0=math.pi / 2)
>>> o.replace(name="orbita3d") == spmkin.Design.preset("orbita3d")
True
>>> spmkin.Design.preset("as_built_haptic").is_symmetric
False
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ._kernels.params import pack
from .errors import DesignError, InputError, UnknownSensorError
from .rotations import as_real_array, require_finite, sample_rotations
from .sensors import ALL_SENSORS, LEGS

_TWO_PI_3 = 2.0 * math.pi / 3.0
_MAGIC_BETA = math.acos(1.0 / math.sqrt(3.0))

#: Smallest accepted link, cone or platform-pair angle (rad), and its distance from pi: below
#: it two axes are parallel to within what the kernels resolve and the mechanism is degenerate
#: (1e-6 rad = 5.7e-5 deg; the forward kinematics is tested down to 1.7e-6 rad).
MIN_ANGLE = 1e-6

_BASES = "'orthogonal', ('cone', gamma) or ('coaxial', sigma0)"


class KernelParams(NamedTuple):
    """Precomputed arrays handed to the compiled kernels (read-only, derived from a Design).

    Examples
    --------
    >>> p = Design.preset("haptic").kernel_params
    >>> p.u.shape, p.link.shape, p.platform_frames.shape, p.packed.shape
    ((3, 3), (3, 4), (3, 3, 3), (96,))
    >>> bool(p.packed.flags.writeable)
    False
    """

    u: np.ndarray  # (3, 3) row K = u_K
    m: np.ndarray  # (3, 3) row K = m_K = unit(w_K^0 - (w_K^0 . u_K) u_K)
    um: np.ndarray  # (3, 3) row K = u_K x m_K
    v_platform: np.ndarray  # (3, 3) row K = v_K^P
    link: np.ndarray  # (3, 4) row K: cos(alpha1_K), sin(alpha1_K), cos(alpha2_K), sin(alpha2_K)
    working_mode: np.ndarray  # (3,) float +-1
    platform_pairs: np.ndarray  # (3, 6) per leading leg L: cos/sin of angle(v_L, v_L+1),
    #   cos/sin of angle(v_L, v_L+2), cos/sin of the dihedral between the two pairs
    platform_frames: np.ndarray  # (3, 3, 3) per leading leg L: rows v_L^P, n(v_L^P, v_L+1^P), x
    packed: np.ndarray  # (96,) all of the above in one array, for cheap kernel calls


#: Largest accepted ``|eta0|`` (rad): beyond it ``eta0 + 2 pi / 3`` keeps too few digits.
MAX_ETA0 = 1e6


def _unit(a: np.ndarray) -> np.ndarray:
    return a / np.linalg.norm(a)


def _vec3_tuple(a) -> tuple[float, float, float]:
    return (float(a[0]), float(a[1]), float(a[2]))


def _unit_rows(value, what: str, per_leg: bool = True) -> tuple[tuple[float, float, float], ...]:
    """Three unit vectors from a (3, 3)-like value (row K = leg K), normalised; named errors.

    A row whose norm overflows is scaled by its largest magnitude first, so that any non-zero
    finite vector (even ``[1e308, 1e308, 0]``) is normalised. ``per_leg=False`` for
    a single vector broadcast to three rows (its errors do not name a leg).
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise DesignError(f"{what}: expected a (3, 3) array of numbers, got {value!r}") from None
    if arr.shape != (3, 3):
        raise DesignError(f"{what}: expected shape (3, 3) (row K = leg K), got {arr.shape}")
    rows = []
    for k in range(3):
        where = f"{what} of leg {LEGS[k]}" if per_leg else what
        if not np.all(np.isfinite(arr[k])):
            raise DesignError(f"{where}: expected finite numbers, got {arr[k]}")
        with np.errstate(over="ignore", under="ignore"):
            norm = float(np.linalg.norm(arr[k]))
        if norm < 1e-9:
            raise DesignError(f"{where}: expected a non-zero vector, got {arr[k]} (norm "
                              f"{norm:.3g})")
        if math.isfinite(norm):
            rows.append(_vec3_tuple(arr[k] / norm))
        else:  # the norm overflows: scale by the largest component first
            scaled = arr[k] / float(np.max(np.abs(arr[k])))
            rows.append(_vec3_tuple(scaled / float(np.linalg.norm(scaled))))
    return tuple(rows)


def sensor_values(current, given, what: str) -> tuple:
    """``current`` (9 values, one per sensor) updated by ``given``: None (unchanged), a mapping
    sensor name -> value (the others unchanged) or 9 values; checked later by the Design.

    Examples
    --------
    >>> sensor_values((0.0,) * 9, {"theta3A": 0.5}, "offsets")[6]
    0.5
    """
    if given is None:
        return tuple(current)
    if isinstance(given, Mapping):
        out = list(current)
        for key, value in given.items():
            if key not in ALL_SENSORS:
                raise UnknownSensorError(f"{what}: unknown sensor {key!r}; expected one of "
                                         f"{', '.join(ALL_SENSORS)}")
            out[ALL_SENSORS.index(key)] = value
        return tuple(out)
    if isinstance(given, str | bytes):
        raise DesignError(f"{what}: expected 9 values or a mapping sensor name -> value, got "
                          f"{given!r}")
    try:
        return tuple(np.asarray(given).tolist()) if isinstance(given, np.ndarray) \
            else tuple(given)
    except TypeError:
        raise DesignError(f"{what}: expected 9 values or a mapping sensor name -> value, got "
                          f"{given!r}") from None


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b))


def _check_angle(value: float, what: str) -> None:
    if not MIN_ANGLE <= value <= math.pi - MIN_ANGLE:
        raise DesignError(
            f"{what} = {value!r} rad ({math.degrees(value):.6g} deg): expected a value in "
            f"[{MIN_ANGLE:g}, pi - {MIN_ANGLE:g}] rad (0 or pi is a degenerate mechanism)")


def _number(value, what: str) -> float:
    if isinstance(value, bool | str | bytes) or value is None:
        raise DesignError(f"{what}: expected a number (radians), got {value!r}")
    try:
        out = float(value)
    except OverflowError:
        raise DesignError(f"{what}: expected a finite number (radians), got an integer too "
                          "large for a float") from None
    except (TypeError, ValueError):
        raise DesignError(f"{what}: expected a number (radians), got {value!r}") from None
    if isinstance(value, complex) or not math.isfinite(out):
        raise DesignError(f"{what}: expected a finite number (radians), got {value!r}")
    return out


@dataclass(frozen=True)
class Legs:
    """Explicit per-leg geometry of a general design (rows: legs A, B, C; unit vectors).

    Attributes
    ----------
    u, w0, v_platform : tuple of three (x, y, z)
        ``u_K`` and ``w_K^0`` in {B}, ``v_K^P`` in {P}.
    alpha2 : tuple of three floats
        ``alpha2_K`` (rad).
    symmetry_axis : (x, y, z)
        ``z_c`` in {B}.

    Examples
    --------
    >>> Design.preset("as_built_haptic").legs.alpha2[1] > 1.82
    True
    """

    u: tuple[tuple[float, float, float], ...]
    w0: tuple[tuple[float, float, float], ...]
    alpha2: tuple[float, float, float]
    v_platform: tuple[tuple[float, float, float], ...]
    symmetry_axis: tuple[float, float, float]


@dataclass(frozen=True)
class JointLimits:
    """Optional joint limits of a design (rad).

    Attributes
    ----------
    ranges : tuple of nine (lo, hi) or None
        Per joint, in the order of ``spmkin.ALL_SENSORS``; ``None`` is no limit. A range with
        ``lo > hi`` wraps through pi (e.g. ``(170 deg, -170 deg)``).
    actuator_separation : (lo, hi) or None
        For a coaxial design: the smallest and largest accepted angle, wrapped to [0, 2 pi),
        from actuator K to actuator K+1 (``theta1_{K+1} + s_{K+1} - theta1_K - s_K``, where
        ``s_K`` is the azimuth of ``w_K^0``), which keeps the arms from colliding.

    Examples
    --------
    >>> lim = JointLimits.from_mapping({"theta1A": (-1.0, 1.0)})
    >>> lim.ranges[0]
    (-1.0, 1.0)
    """

    ranges: tuple[tuple[float, float] | None, ...] = (None,) * 9
    actuator_separation: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        ranges = tuple(self.ranges)
        if len(ranges) != 9:
            raise DesignError(f"limits: expected 9 ranges (one per joint), got {len(ranges)}")
        out: list[tuple[float, float] | None] = []
        for name, r in zip(ALL_SENSORS, ranges, strict=True):
            if r is None:
                out.append(None)
                continue
            try:
                lo, hi = r
            except (TypeError, ValueError):
                raise DesignError(f"limits of {name}: expected (lo, hi), got {r!r}") from None
            out.append((_number(lo, f"limits of {name}"), _number(hi, f"limits of {name}")))
        object.__setattr__(self, "ranges", tuple(out))
        if self.actuator_separation is not None:
            try:
                lo, hi = self.actuator_separation
            except (TypeError, ValueError):
                raise DesignError("actuator_separation: expected (lo, hi), got "
                                  f"{self.actuator_separation!r}") from None
            lo = _number(lo, "actuator_separation")
            hi = _number(hi, "actuator_separation")
            if not 0.0 <= lo < hi <= 2 * math.pi:
                raise DesignError(f"actuator_separation: expected 0 <= lo < hi <= 2 pi rad, "
                                  f"got ({lo!r}, {hi!r})")
            object.__setattr__(self, "actuator_separation", (lo, hi))

    @classmethod
    def from_mapping(cls, ranges=None, actuator_separation=None) -> JointLimits:
        """Limits from a mapping sensor name -> (lo, hi) (rad).

        Examples
        --------
        >>> lim = JointLimits.from_mapping({"theta2A": (-1, 1)}, actuator_separation=(0.5, 3.0))
        >>> lim.ranges[3], lim.ranges[0], lim.actuator_separation
        ((-1.0, 1.0), None, (0.5, 3.0))
        >>> JointLimits.from_mapping({"theta4A": (0, 1)})  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        spmkin.errors.UnknownSensorError: limits: unknown joint 'theta4A'; expected one of ...
        """
        out: list[tuple[float, float] | None] = [None] * 9
        for key, value in (ranges or {}).items():
            if key not in ALL_SENSORS:
                raise UnknownSensorError(f"limits: unknown joint {key!r}; expected one of "
                                         f"{', '.join(ALL_SENSORS)}")
            out[ALL_SENSORS.index(key)] = value
        return cls(tuple(out), actuator_separation)

    @property
    def any(self) -> bool:
        """True when some limit is set.

        Examples
        --------
        >>> JointLimits.from_mapping().any, JointLimits.from_mapping({"theta1A": (-3, 3)}).any
        (False, True)
        """
        return self.actuator_separation is not None or any(r is not None for r in self.ranges)


def within_range(theta: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """True where the angle ``theta`` (rad) lies in [lo, hi] (wrapping through pi if lo > hi).

    Examples
    --------
    A range through pi (``lo > hi``) wraps:

    >>> import numpy as np
    >>> within_range(np.array([3.0, -3.0, 0.0]), 2.5, -2.5).tolist()
    [True, True, False]
    >>> within_range(np.array([0.0, 1.0]), -0.5, 0.5).tolist()
    [True, False]
    """
    t = np.arctan2(np.sin(theta), np.cos(theta))
    lo_w = math.atan2(math.sin(lo), math.cos(lo))
    hi_w = math.atan2(math.sin(hi), math.cos(hi))
    if hi - lo >= 2 * math.pi:
        return np.isfinite(theta)
    if lo_w <= hi_w:
        return (t >= lo_w - 1e-12) & (t <= hi_w + 1e-12)
    return (t >= lo_w - 1e-12) | (t <= hi_w + 1e-12)


@dataclass(frozen=True)
class Design:
    """A 3-RRR SPM design (immutable; algorithms never modify it).

    ``Design(alpha1, alpha2, beta, eta0, base, working_mode)`` builds the symmetric family of
    the paper; :meth:`from_axes` any geometry (per-leg axes and link angles), :meth:`coaxial`
    a coaxial SPM such as Orbita3d, :meth:`preset` the built-in designs.

    Parameters
    ----------
    alpha1 : float
        Angle of the proximal links, between ``u_K`` and ``w_K`` (rad), in (0, pi).
    alpha2 : float
        Angle of the distal links, between ``w_K`` and ``v_K`` (rad), in (0, pi).
    beta : float
        Angle between the platform axes ``v_K^P`` and the platform z axis (rad), in (0, pi).
    eta0 : float
        Azimuth of ``v_A^P`` in the platform frame (rad); legs B and C follow at +120 and
        +240 deg.
    base : "orthogonal", ("cone", gamma) or ("coaxial", sigma0)
        ``"orthogonal"``: ``u_A, u_B, u_C = e_x, e_y, e_z`` (the paper's device). ``("cone",
        gamma)``: the base axes on a cone of half-angle ``gamma`` (rad) about ``e_z``.
        ``("coaxial", sigma0)``: every ``u_K = e_z``, the proximal links at azimuths
        ``sigma0 + (0, 120, 240) deg`` (Orbita3d). ``"general"`` is set by :meth:`from_axes`.
    working_mode : tuple of three ints
        ``s_K = sign((u_K x w_K) . v_K)``, each +1 or -1: the branch the inverse kinematics
        returns.
    name : str
        A label for reports (not part of the value: equality ignores it).
    offsets, directions : tuple of nine
        The reading model ``z_j = wrap(d_j theta_j + o_j)`` per sensor, in the order of
        ``spmkin.ALL_SENSORS`` (default 0 and +1: a reading is the joint angle).
    legs : Legs or None
        The explicit per-leg geometry of a general design (set by :meth:`from_axes`).
    limits : JointLimits or None
        Optional joint limits.

    Examples
    --------
    >>> import math
    >>> d = Design(math.radians(50), math.radians(105), math.acos(3 ** -0.5))
    >>> d.is_symmetric, d.base_axes.shape
    (True, (3, 3))
    >>> Design.preset("orbita3d").is_coaxial
    True
    """

    alpha1: float | None = None
    alpha2: float | None = None
    beta: float | None = None
    eta0: float = 0.0
    base: str | tuple[str, float] = "orthogonal"
    working_mode: tuple[int, int, int] = (1, 1, 1)
    name: str = field(default="custom", compare=False)
    offsets: tuple[float, ...] = (0.0,) * 9
    directions: tuple[int, ...] = (1,) * 9
    legs: Legs | None = None
    limits: JointLimits | None = None

    def __post_init__(self) -> None:
        if self.legs is None:
            self._check_symmetric()
        else:
            self._check_general()
        try:
            if any(isinstance(s, bool | np.bool_) for s in self.working_mode):
                raise TypeError("a boolean is not a working mode")
            modes = tuple(int(s) for s in self.working_mode)
        except (TypeError, ValueError, OverflowError):
            raise DesignError(
                f"working_mode: expected three values of +1 or -1, got {self.working_mode!r}"
            ) from None
        if len(modes) != 3 or any(s not in (-1, 1) for s in modes) or any(
            float(s) != float(t) for s, t in zip(modes, self.working_mode, strict=True)
        ):
            raise DesignError(
                f"working_mode: expected three values of +1 or -1, got {self.working_mode!r}"
            )
        object.__setattr__(self, "working_mode", modes)
        if not isinstance(self.name, str):
            raise DesignError(f"name: expected a string, got {self.name!r}")
        if not self.name.isprintable():
            raise DesignError(f"name: expected printable text (no control characters such as "
                              f"NUL or a newline), got {self.name!r}")
        self._check_sensor_model()
        if self.limits is not None and not isinstance(self.limits, JointLimits):
            raise DesignError(f"limits: expected a JointLimits, got {self.limits!r}")
        self._check_platform()
        if self.limits is not None and self.limits.actuator_separation is not None \
                and not self.is_coaxial:
            raise DesignError("limits: actuator_separation is for a coaxial design (its arms "
                              "turn about one axis); this design's base axes differ")
        self._check_closes()

    # ------------------------------------------------------------------ validation
    def _check_symmetric(self) -> None:
        for fname in ("alpha1", "alpha2", "beta", "eta0"):
            value = getattr(self, fname)
            if value is None:
                raise DesignError(f"{fname}: expected a number (radians), got None "
                                  "(a general design is built with Design.from_axes)")
            object.__setattr__(self, fname, _number(value, fname))
        for fname in ("alpha1", "alpha2", "beta"):
            _check_angle(getattr(self, fname), fname)
        if abs(self.eta0) > MAX_ETA0:
            raise DesignError(f"eta0 = {self.eta0!r} rad: too large to place the platform axes "
                              f"(eta0 + 2 pi/3 loses its digits); expected an angle of at most "
                              f"{MAX_ETA0:g} rad in magnitude (reduce it mod 2 pi)")
        base = self.base
        if isinstance(base, str):
            if base != "orthogonal":
                raise DesignError(f"base: expected {_BASES}, got {base!r}")
            return
        try:
            kind, value = base
        except (TypeError, ValueError):
            raise DesignError(f"base: expected {_BASES}, got {base!r}") from None
        if kind == "cone":
            gamma = _number(value, "gamma")
            _check_angle(gamma, "gamma")
            object.__setattr__(self, "base", ("cone", gamma))
        elif kind == "coaxial":
            sigma0 = _number(value, "sigma0")
            object.__setattr__(self, "base", ("coaxial", sigma0))
        else:
            raise DesignError(f"base: expected {_BASES}, got {base!r}")

    def _check_general(self) -> None:
        if not isinstance(self.legs, Legs):
            raise DesignError(f"legs: expected a Legs value (use Design.from_axes), got "
                              f"{self.legs!r}")
        for fname in ("alpha1", "alpha2", "beta"):
            if getattr(self, fname) is not None:
                raise DesignError(f"{fname}: a general design (legs given) has per-leg angles; "
                                  f"expected None, got {getattr(self, fname)!r}")
        object.__setattr__(self, "base", "general")
        object.__setattr__(self, "eta0", 0.0)
        u = np.array(self.legs.u)
        w0 = np.array(self.legs.w0)
        for k in range(3):
            a1 = _angle(u[k], w0[k])
            if not MIN_ANGLE <= a1 <= math.pi - MIN_ANGLE:
                raise DesignError(
                    f"w0 of leg {LEGS[k]} is parallel to u (alpha1 = {math.degrees(a1):.6g} "
                    f"deg): expected an angle in [{MIN_ANGLE:g}, pi - {MIN_ANGLE:g}] rad")
            _check_angle(self.legs.alpha2[k], f"alpha2 of leg {LEGS[k]}")

    def _check_platform(self) -> None:
        vp = self.platform_axes
        for k in range(3):
            j = (k + 1) % 3
            a = _angle(vp[k], vp[j])
            if not MIN_ANGLE <= a <= math.pi - MIN_ANGLE:
                raise DesignError(
                    f"v_platform of legs {LEGS[k]} and {LEGS[j]} are parallel (angle "
                    f"{math.degrees(a):.6g} deg): the platform would not be determined")

    def _check_sensor_model(self) -> None:
        """Validate and normalise ``offsets`` (9 finite rad) and ``directions`` (9 of +-1)."""
        try:
            raw = tuple(self.offsets)
        except TypeError:
            raise DesignError(f"offsets: expected 9 numbers (rad), one per sensor, got "
                              f"{self.offsets!r}") from None
        if len(raw) != 9:
            raise DesignError(f"offsets: expected 9 numbers (rad), got {len(raw)}")
        offsets = tuple(_number(o, f"offset of {n}") for n, o in zip(ALL_SENSORS, raw,
                                                                     strict=True))
        try:
            raw_d = tuple(self.directions)
        except TypeError:
            raise DesignError(f"directions: expected 9 values of +1 or -1, got "
                              f"{self.directions!r}") from None
        if len(raw_d) != 9:
            raise DesignError(f"directions: expected 9 values of +1 or -1, got {len(raw_d)}")
        directions = []
        for name, d in zip(ALL_SENSORS, raw_d, strict=True):
            if isinstance(d, bool) or not isinstance(d, int | float | np.integer | np.floating) \
                    or float(d) not in (-1.0, 1.0):
                raise DesignError(f"direction of {name}: expected +1 or -1, got {d!r}")
            directions.append(int(d))
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "directions", tuple(directions))

    def _check_closes(self) -> None:
        """Reject a geometry whose three legs cannot close at any orientation.

        Leg K closes at R iff the angle between ``u_K`` and ``R v_K^P`` lies in
        ``[|alpha1_K - alpha2_K|, min(alpha1_K + alpha2_K, 2 pi - alpha1_K - alpha2_K)]``;
        4096 fixed quasi-random rotations are tried, then a local search from the best ones.
        """
        lo, hi, u, vp = self._closure_bands()
        R = sample_rotations()
        viol = _band_violation(R, lo, hi, u, vp)
        if float(viol.min()) <= 0.0:
            return
        from scipy.optimize import minimize
        from scipy.spatial.transform import Rotation

        for i in np.argsort(viol)[:8]:
            x0 = Rotation.from_matrix(R[i]).as_rotvec()

            def cost(x):
                Rx = Rotation.from_rotvec(x).as_matrix()[None]
                return float(_band_violation(Rx, lo, hi, u, vp)[0])

            res = minimize(cost, x0, method="Nelder-Mead",
                           options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 2000})
            if res.fun <= 0.0:
                return
        raise DesignError(
            "the three legs cannot close at any orientation: no rotation puts every R v_K^P "
            "within the reach of its leg (check alpha1, alpha2 and the axes)")

    def _closure_bands(self):
        a1 = self.alpha1_legs
        a2 = self.alpha2_legs
        lo = np.abs(a1 - a2)
        hi = np.minimum(a1 + a2, 2 * math.pi - a1 - a2)
        return lo, hi, np.array(self.base_axes), np.array(self.platform_axes)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def preset(cls, name: str = "haptic") -> Design:
        """A built-in design.

        ``"haptic"`` (the default, the paper's device as reconstructed in the conventions),
        ``"agile_eye"``, ``"orbita3d"`` (Pollen Robotics' coaxial actuator) or
        ``"as_built_haptic"`` (the conventions' per-leg example: ``u_C`` tilted by 0.5 deg,
        ``alpha2 = (105, 104.6, 105.3) deg``).

        Examples
        --------
        >>> Design.preset("agile_eye").working_mode
        (1, 1, 1)
        """
        if not isinstance(name, str):
            raise DesignError(f"preset: expected a name ({', '.join(PRESETS)}), got "
                              f"{type(name).__name__}")
        if name == "haptic":
            return cls(alpha1=math.radians(50.0), alpha2=math.radians(105.0), beta=_MAGIC_BETA,
                       eta0=math.radians(-84.1551), base="orthogonal",
                       working_mode=(-1, -1, -1), name="haptic")
        if name == "agile_eye":
            return cls(alpha1=math.pi / 2, alpha2=math.pi / 2, beta=_MAGIC_BETA,
                       eta0=math.pi / 2, base="orthogonal", working_mode=(1, 1, 1),
                       name="agile_eye")
        if name == "orbita3d":
            return cls.coaxial(math.radians(126.0), math.pi / 2, math.pi / 2,
                               eta0=math.pi / 2, sigma0=0.0, working_mode=(1, 1, 1),
                               name="orbita3d")
        if name == "as_built_haptic":
            # The conventions' vectors as printed (normalised on input): their worked examples
            # are computed from these rounded values.
            return cls.from_axes(
                [[1, 0, 0], [0, 1, 0], [0.0087, 0, 0.999962]],
                [[0.642788, 0.541675, 0.541675], [0.541675, 0.642788, 0.541675],
                 [0.544865, 0.544047, 0.638072]],
                np.radians([105.0, 104.6, 105.3]),
                [[0.083149, -0.812252, 0.57735], [0.661856, 0.478135, 0.57735],
                 [-0.745005, 0.334117, 0.57735]],
                working_mode=(-1, -1, -1), symmetry_axis=(1, 1, 1), name="as_built_haptic")
        raise DesignError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}")

    @classmethod
    def coaxial(cls, alpha1: float, alpha2: float, beta: float, eta0: float = 0.0,
                sigma0: float = 0.0, working_mode=(1, 1, 1), name: str = "custom") -> Design:
        """A coaxial SPM: the three actuators turn about ``e_z`` (Orbita3d's layout).

        ``w_K^0 = (sin a1 cos s_K, sin a1 sin s_K, cos a1)``, ``s_K = sigma0 + (0, 2pi/3,
        4pi/3)``; the platform axes as in the symmetric family (``beta``, ``eta0``).

        Examples
        --------
        >>> import math
        >>> d = Design.coaxial(math.radians(126), math.pi / 2, math.pi / 2, eta0=math.pi / 2)
        >>> d.base_axes[:, 2].tolist()
        [1.0, 1.0, 1.0]
        """
        return cls(alpha1=alpha1, alpha2=alpha2, beta=beta, eta0=eta0,
                   base=("coaxial", sigma0), working_mode=working_mode, name=name)

    @classmethod
    def from_axes(cls, u, w0, alpha2, v_platform, working_mode=(1, 1, 1), *,
                  symmetry_axis=None, name: str = "custom", offsets=None, directions=None,
                  limits: JointLimits | None = None) -> Design:
        """Any 3-RRR SPM from its per-leg axes (the conventions' *General designs*).

        Parameters
        ----------
        u, w0 : (3, 3) array_like
            Row K: the base axis ``u_K`` and the intermediate axis at zero actuated angle
            ``w_K^0``, in {B}; normalised on input (zero or non-finite rows are refused).
        alpha2 : float or (3,) array_like
            The distal link angles ``alpha2_K`` (rad), in (0, pi).
        v_platform : (3, 3) array_like
            Row K: ``v_K^P`` in {P}; normalised on input.
        working_mode : three of +1 / -1
        symmetry_axis : (3,) array_like, optional
            ``z_c`` (only the central position and the default view use it); default the
            normalised sum of the ``u_K`` (``e_z`` when that is zero).
        name, limits
            As in :class:`Design`.
        offsets, directions : mapping sensor name -> value, or 9 values, optional
            The reading model, as in :meth:`with_sensor_model` (a sensor left out of a
            mapping keeps the default: offset 0, direction +1).

        Examples
        --------
        >>> import numpy as np
        >>> h = Design.preset("haptic")
        >>> g = Design.from_axes(h.base_axes, h.w0, h.alpha2, h.platform_axes, (-1, -1, -1))
        >>> bool(np.allclose(g.kernel_params.packed, h.kernel_params.packed, atol=1e-15))
        True
        """
        uu = _unit_rows(u, "u")
        ww = _unit_rows(w0, "w0")
        vv = _unit_rows(v_platform, "v_platform")
        try:
            a2 = np.broadcast_to(np.asarray(alpha2, dtype=float), (3,))
        except (TypeError, ValueError):
            raise DesignError(f"alpha2: expected a number or 3 numbers (rad), got "
                              f"{alpha2!r}") from None
        a2t = (_number(a2[0], "alpha2 of leg A"), _number(a2[1], "alpha2 of leg B"),
               _number(a2[2], "alpha2 of leg C"))
        if symmetry_axis is None:
            s = np.sum(np.array(uu), axis=0)
            zc = s / np.linalg.norm(s) if np.linalg.norm(s) > 1e-9 else np.array([0.0, 0, 1])
        else:
            try:
                zc_row = np.broadcast_to(np.asarray(symmetry_axis, float), (3, 3))
            except (TypeError, ValueError, OverflowError):
                raise DesignError(f"symmetry_axis: expected 3 numbers, got "
                                  f"{symmetry_axis!r}") from None
            zc = np.array(_unit_rows(zc_row, "symmetry_axis", per_leg=False)[0])
        kwargs: dict[str, Any] = {}
        if offsets is not None:
            kwargs["offsets"] = sensor_values((0.0,) * 9, offsets, "offsets")
        if directions is not None:
            kwargs["directions"] = sensor_values((1,) * 9, directions, "directions")
        legs = Legs(uu, ww, a2t, vv, _vec3_tuple(zc))
        return cls(alpha1=None, alpha2=None, beta=None, base="general",
                   working_mode=working_mode, name=name, legs=legs, limits=limits, **kwargs)

    def to_general(self) -> Design:
        """The same mechanism as a general (per-leg) design.

        Examples
        --------
        >>> Design.preset("haptic").to_general().is_symmetric
        False
        """
        if self.legs is not None:
            return self
        return Design.from_axes(self.base_axes, self.w0, self.alpha2_legs, self.platform_axes,
                                self.working_mode, symmetry_axis=self.symmetry_axis,
                                name=self.name, offsets=self.offsets,
                                directions=self.directions, limits=self.limits)

    # ------------------------------------------------------------------ files
    @classmethod
    def from_dict(cls, data: dict[str, Any], name: str = "custom") -> Design:
        """Build a design from a mapping whose angles are in degrees (the TOML format).

        Symmetric form: ``alpha1_deg``, ``alpha2_deg``, ``beta_deg``, optional ``eta0_deg``
        (0), optional ``gamma_deg`` (a cone base) or ``base = "coaxial"`` with optional
        ``sigma0_deg``; without either the base is orthogonal. Per-leg form: three ``[[leg]]``
        tables with ``u``, ``w0``, ``alpha2_deg``, ``v_platform`` and optional ``offset_deg``,
        ``direction`` (three values each: joints 1, 2, 3 of the leg) and ``limits_deg`` (three
        ``[lo, hi]`` or empty ``[]``), and optional ``symmetry_axis``. Both forms take
        ``working_mode``, ``name``, ``offsets_deg`` / ``directions`` / ``limits_deg`` tables
        keyed by sensor name, and ``actuator_separation_deg = [lo, hi]``.

        Examples
        --------
        >>> d = Design.from_dict({"alpha1_deg": 50, "alpha2_deg": 105, "beta_deg": 54.7356})
        >>> d.base
        'orthogonal'
        """
        if not isinstance(data, dict):
            raise DesignError(f"expected a table of design keys, got {type(data).__name__}")
        common = {"working_mode", "name", "offsets_deg", "directions", "limits_deg",
                  "actuator_separation_deg"}
        symmetric = {"alpha1_deg", "alpha2_deg", "beta_deg", "eta0_deg", "gamma_deg",
                     "sigma0_deg", "base"}
        general = {"leg", "symmetry_axis"}
        known = common | symmetric | general
        unknown = sorted(set(data) - known)
        if unknown:
            raise DesignError(f"unknown design key(s) {unknown}; expected {sorted(known)}")
        name = data.get("name", name)
        if not isinstance(name, str):
            raise DesignError(f"name: expected a string, got {name!r}")
        offsets: list[float] = [0.0] * 9
        directions: list[Any] = [1] * 9
        ranges: list[Any] = [None] * 9
        tables: tuple[tuple[str, list[Any]], ...] = (
            ("offsets_deg", offsets), ("directions", directions), ("limits_deg", ranges))
        for key, table in tables:
            given = data.get(key, {})
            if not isinstance(given, dict):
                raise DesignError(f"{key}: expected a table keyed by sensor name, got {given!r}")
            for sensor, value in given.items():
                if sensor not in ALL_SENSORS:
                    raise DesignError(f"{key}: unknown sensor {sensor!r}; expected one of "
                                      f"{', '.join(ALL_SENSORS)}")
                i = ALL_SENSORS.index(sensor)
                if key == "offsets_deg":
                    table[i] = math.radians(_deg(value, f"{key}.{sensor}"))
                elif key == "directions":
                    table[i] = value
                else:
                    table[i] = _deg_pair(value, f"{key}.{sensor}")
        if "leg" in data:
            if set(data) & (symmetric - {"base"}) or data.get("base", "general") != "general":
                raise DesignError("a design file has either [[leg]] tables or the symmetric "
                                  "keys (alpha1_deg, ...), not both")
            legs = data["leg"]
            if not isinstance(legs, list) or len(legs) != 3:
                raise DesignError("expected three [[leg]] tables (legs A, B, C), got "
                                  f"{len(legs) if isinstance(legs, list) else legs!r}")
            u, w0, a2, vp = [], [], [], []
            leg_keys = {"u", "w0", "alpha2_deg", "v_platform", "offset_deg", "direction",
                        "limits_deg"}
            for k, leg in enumerate(legs):
                where = f"leg {LEGS[k]}"
                if not isinstance(leg, dict):
                    raise DesignError(f"{where}: expected a table, got {leg!r}")
                bad = sorted(set(leg) - leg_keys)
                if bad:
                    raise DesignError(f"{where}: unknown key(s) {bad}; expected "
                                      f"{sorted(leg_keys)}")
                for key in ("u", "w0", "alpha2_deg", "v_platform"):
                    if key not in leg:
                        raise DesignError(f"{where} is missing the key {key!r}")
                u.append(_vector(leg["u"], f"{where}.u"))
                w0.append(_vector(leg["w0"], f"{where}.w0"))
                vp.append(_vector(leg["v_platform"], f"{where}.v_platform"))
                a2.append(math.radians(_deg(leg["alpha2_deg"], f"{where}.alpha2_deg")))
                leg_tables: tuple[tuple[str, list[Any]], ...] = (
                    ("offset_deg", offsets), ("direction", directions), ("limits_deg", ranges))
                for key, table in leg_tables:
                    if key not in leg:
                        continue
                    values = leg[key]
                    if not isinstance(values, list) or len(values) != 3:
                        raise DesignError(f"{where}.{key}: expected three values (joints 1, 2, "
                                          f"3), got {values!r}")
                    for j, value in enumerate(values):
                        i = ALL_SENSORS.index(f"theta{j + 1}{LEGS[k]}")
                        if key == "offset_deg":
                            table[i] = math.radians(_deg(value, f"{where}.{key}"))
                        elif key == "direction":
                            table[i] = value
                        elif value not in ([], None):
                            table[i] = _deg_pair(value, f"{where}.{key}")
            zc = data.get("symmetry_axis")
            if zc is not None:
                zc = _vector(zc, "symmetry_axis")
            return cls.from_axes(u, w0, a2, vp, _working_mode(data), symmetry_axis=zc,
                                 name=name, offsets=offsets, directions=directions,
                                 limits=_limits(ranges, data))
        for key in ("alpha1_deg", "alpha2_deg", "beta_deg"):
            if key not in data:
                raise DesignError(f"design is missing the key {key!r}")
        base: str | tuple[str, float] = "orthogonal"
        kind = data.get("base", "cone" if "gamma_deg" in data else "orthogonal")
        if kind == "cone":
            if "gamma_deg" not in data:
                raise DesignError("base 'cone' needs gamma_deg (or use 'orthogonal')")
            base = ("cone", math.radians(_deg(data["gamma_deg"], "gamma_deg")))
        elif kind == "coaxial":
            if "gamma_deg" in data:
                raise DesignError("gamma_deg is given but base is 'coaxial'")
            base = ("coaxial", math.radians(_deg(data.get("sigma0_deg", 0.0), "sigma0_deg")))
        elif kind == "orthogonal":
            if "gamma_deg" in data or "sigma0_deg" in data:
                raise DesignError("gamma_deg / sigma0_deg given but base is 'orthogonal'")
        else:
            raise DesignError(f"base: expected 'orthogonal', 'cone' or 'coaxial', got {kind!r}")
        return cls(alpha1=math.radians(_deg(data["alpha1_deg"], "alpha1_deg")),
                   alpha2=math.radians(_deg(data["alpha2_deg"], "alpha2_deg")),
                   beta=math.radians(_deg(data["beta_deg"], "beta_deg")),
                   eta0=math.radians(_deg(data.get("eta0_deg", 0.0), "eta0_deg")),
                   base=base, working_mode=_working_mode(data), name=name,
                   offsets=tuple(offsets), directions=tuple(directions),
                   limits=_limits(ranges, data))

    @classmethod
    def from_toml(cls, path: str | Path) -> Design:
        """Read a design from a TOML file (angles in degrees, see :meth:`from_dict`).

        Examples
        --------
        >>> import tempfile, pathlib
        >>> p = pathlib.Path(tempfile.mkdtemp()) / "o.toml"
        >>> _ = p.write_text(Design.preset("orbita3d").to_toml())
        >>> Design.from_toml(p) == Design.preset("orbita3d")
        True
        """
        if not isinstance(path, str | Path):
            raise DesignError(f"design file: expected a path, got {type(path).__name__}")
        path = Path(path)
        if not path.exists():
            raise DesignError(f"design file {str(path)!r} does not exist")
        if path.is_dir():
            raise DesignError(f"design file {str(path)!r} is a folder, expected a TOML file")
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise DesignError(f"design file {str(path)!r} cannot be read: "
                              f"{exc.strerror or exc}") from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise DesignError(f"design file {str(path)!r} is not UTF-8 text (byte "
                              f"{exc.start})") from None
        text = text.removeprefix("\ufeff")  # a byte-order mark, as CSV files are read
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise DesignError(f"{path}: not valid TOML: {exc}") from None
        except RecursionError:
            raise DesignError(f"{path}: not valid TOML (nested too deeply)") from None
        try:
            return cls.from_dict(data, name=path.stem)
        except DesignError as exc:
            raise DesignError(f"{path}: {exc}") from None

    @classmethod
    def from_spec(cls, spec: str | Path | Design) -> Design:
        """A preset name, a TOML path, or a Design (returned as is).

        Examples
        --------
        >>> Design.from_spec("haptic").name
        'haptic'
        """
        if isinstance(spec, Design):
            return spec
        if not isinstance(spec, str | Path):
            raise DesignError(f"design: expected a preset name, a TOML path or a Design, got "
                              f"{type(spec).__name__}")
        if str(spec).strip() == "":
            raise DesignError(f"design: expected a preset ({', '.join(PRESETS)}) or a TOML "
                              "file, got an empty string")
        if str(spec) in PRESETS:
            return cls.preset(str(spec))
        path = Path(spec)
        if path.suffix == ".toml" or path.exists():
            return cls.from_toml(path)
        raise DesignError(
            f"design {str(spec)!r} is neither a preset ({', '.join(PRESETS)}) nor a TOML file"
        )

    def to_dict(self) -> dict[str, Any]:
        """The TOML mapping of this design (degrees); :meth:`from_dict` reads it back.

        Examples
        --------
        >>> h = Design.preset("haptic")
        >>> back = Design.from_dict(h.to_dict())
        >>> abs(back.eta0 - h.eta0) < 1e-15
        True
        """
        out: dict[str, Any] = {"name": self.name}
        if self.legs is None:
            a1, a2, beta = self.symmetric_angles()
            out.update({"alpha1_deg": math.degrees(a1),
                        "alpha2_deg": math.degrees(a2),
                        "beta_deg": math.degrees(beta),
                        "eta0_deg": math.degrees(self.eta0)})
            if isinstance(self.base, tuple) and self.base[0] == "cone":
                out["gamma_deg"] = math.degrees(self.base[1])
            elif isinstance(self.base, tuple):
                out["base"] = "coaxial"
                out["sigma0_deg"] = math.degrees(self.base[1])
        out["working_mode"] = list(self.working_mode)
        lim = self.limits
        if self.legs is not None:
            out["symmetry_axis"] = list(self.legs.symmetry_axis)
            legs = []
            for k in range(3):
                idx = [ALL_SENSORS.index(f"theta{j}{LEGS[k]}") for j in (1, 2, 3)]
                leg: dict[str, Any] = {
                    "u": list(self.legs.u[k]), "w0": list(self.legs.w0[k]),
                    "alpha2_deg": math.degrees(self.legs.alpha2[k]),
                    "v_platform": list(self.legs.v_platform[k]),
                    "offset_deg": [math.degrees(self.offsets[i]) for i in idx],
                    "direction": [self.directions[i] for i in idx],
                }
                if lim is not None and any(lim.ranges[i] is not None for i in idx):
                    leg["limits_deg"] = [[math.degrees(v) for v in r] if r is not None else []
                                         for r in (lim.ranges[i] for i in idx)]
                legs.append(leg)
            out["leg"] = legs
        else:
            offs = {n: math.degrees(o) for n, o in zip(ALL_SENSORS, self.offsets, strict=True)
                    if o != 0.0}
            dirs = {n: d for n, d in zip(ALL_SENSORS, self.directions, strict=True) if d != 1}
            if offs:
                out["offsets_deg"] = offs
            if dirs:
                out["directions"] = dirs
            if lim is not None and any(r is not None for r in lim.ranges):
                out["limits_deg"] = {n: [math.degrees(v) for v in r]
                                     for n, r in zip(ALL_SENSORS, lim.ranges, strict=True)
                                     if r is not None}
        if lim is not None and lim.actuator_separation is not None:
            out["actuator_separation_deg"] = [math.degrees(v) for v in lim.actuator_separation]
        return out

    def to_toml(self) -> str:
        """This design as TOML text (degrees; floats written exactly, so a round trip through
        :meth:`from_toml` gives the same design to 1e-12).

        Examples
        --------
        >>> print(Design.preset("agile_eye").to_toml().splitlines()[0])
        name = "agile_eye"
        """
        return _toml_dumps(self.to_dict())

    def replace(self, **changes: Any) -> Design:
        """A copy with some fields changed (the design itself never changes).

        Examples
        --------
        >>> Design.preset("haptic").replace(working_mode=(1, 1, 1)).working_mode
        (1, 1, 1)
        """
        fields = {
            "alpha1": self.alpha1, "alpha2": self.alpha2, "beta": self.beta,
            "eta0": self.eta0, "base": self.base, "working_mode": self.working_mode,
            "name": self.name, "offsets": self.offsets, "directions": self.directions,
            "legs": self.legs, "limits": self.limits,
        }
        unknown = sorted(set(changes) - set(fields))
        if unknown:
            raise DesignError(f"unknown design field {unknown[0]!r}: expected one of "
                              f"{', '.join(fields)}")
        if self.legs is not None:
            symmetric = {"alpha1", "alpha2", "beta", "eta0", "base"} & set(changes)
            if symmetric:
                raise DesignError(f"{sorted(symmetric)}: a general design has per-leg "
                                  "geometry; build a new one with Design.from_axes")
        fields.update(changes)
        return Design(**fields)  # type: ignore[arg-type]

    def with_sensor_model(self, offsets=None, directions=None) -> Design:
        """A copy with the readings' offsets and directions (``z_j = wrap(d_j theta_j + o_j)``).

        Parameters
        ----------
        offsets, directions : mapping sensor name -> value, or 9 values in the order of
            ``spmkin.ALL_SENSORS``; a sensor left out keeps its current value.

        Examples
        --------
        >>> import math
        >>> d = Design.preset("haptic").with_sensor_model(offsets={"theta3A": math.radians(1)})
        >>> round(math.degrees(d.offsets[6]), 6)
        1.0
        """

        return self.replace(offsets=sensor_values(self.offsets, offsets, "offsets"),
                            directions=sensor_values(self.directions, directions, "directions"))

    def with_limits(self, ranges=None, actuator_separation=None) -> Design:
        """A copy with joint limits (``ranges``: mapping joint name -> (lo, hi) rad).

        Examples
        --------
        >>> d = Design.preset("orbita3d").with_limits({"theta1A": (-3.0, 3.0)})
        >>> d.limits.ranges[0]
        (-3.0, 3.0)
        """
        return self.replace(limits=JointLimits.from_mapping(ranges, actuator_separation))

    @property
    def has_sensor_model(self) -> bool:
        """True when some reading differs from its joint angle (an offset or a direction).

        Examples
        --------
        >>> d = Design.preset("haptic")
        >>> d.has_sensor_model, d.with_sensor_model(directions={"theta1B": -1}).has_sensor_model
        (False, True)
        """
        return any(o != 0.0 for o in self.offsets) or any(d != 1 for d in self.directions)

    # ------------------------------------------------------------------ geometry
    def symmetric_angles(self) -> tuple[float, float, float]:
        """(alpha1, alpha2, beta) of a symmetric design.

        Examples
        --------
        >>> import numpy as np
        >>> np.round(np.degrees(Design.preset("haptic").symmetric_angles()), 4).tolist()
        [50.0, 105.0, 54.7356]
        >>> Design.preset("as_built_haptic").symmetric_angles()  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        spmkin.errors.DesignError: a general design has no symmetric alpha1, alpha2, beta; ...
        """
        if self.alpha1 is None or self.alpha2 is None or self.beta is None:
            raise DesignError("a general design has no symmetric alpha1, alpha2, beta; use "
                              "alpha1_legs, alpha2_legs, platform_axes")
        return self.alpha1, self.alpha2, self.beta

    @property
    def is_symmetric(self) -> bool:
        """True for the symmetric family (one alpha1, one alpha2, platform cone).

        Examples
        --------
        >>> Design.preset("haptic").is_symmetric, Design.preset("as_built_haptic").is_symmetric
        (True, False)
        """
        return self.legs is None

    @property
    def is_coaxial(self) -> bool:
        """True when the three base axes coincide (to 1e-9).

        Examples
        --------
        >>> import math
        >>> Design.preset("orbita3d").is_coaxial, Design.preset("haptic").is_coaxial
        (True, False)
        >>> Design.coaxial(math.radians(120), math.radians(90), math.radians(80)).is_coaxial
        True
        """
        u = self.base_axes
        return bool(np.all(np.linalg.norm(np.cross(u[0], u[1:]), axis=-1) < 1e-9))

    @cached_property
    def base_axes(self) -> np.ndarray:
        """(3, 3) array, row K = ``u_K`` in the base frame.

        Examples
        --------
        >>> Design.preset("haptic").base_axes.tolist()  # orthogonal base: u_K along x, y, z
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        >>> Design.preset("orbita3d").base_axes[:, 2].tolist()  # coaxial: all along e_z
        [1.0, 1.0, 1.0]
        """
        if self.legs is not None:
            u = np.array(self.legs.u)
        elif self.base == "orthogonal":
            u = np.eye(3)
        elif self.base[0] == "coaxial":
            u = np.tile([0.0, 0.0, 1.0], (3, 1))
        else:
            gamma = self.base[1]
            lam = np.array([0.0, _TWO_PI_3, 2 * _TWO_PI_3])
            u = np.stack(
                [np.sin(gamma) * np.cos(lam), np.sin(gamma) * np.sin(lam),
                 np.full(3, np.cos(gamma))], axis=-1)
        u.setflags(write=False)
        return u

    @cached_property
    def symmetry_axis(self) -> np.ndarray:
        """(3,) the base symmetry axis ``z_c``.

        Examples
        --------
        >>> import numpy as np
        >>> np.round(Design.preset("haptic").symmetry_axis, 6).tolist()
        [0.57735, 0.57735, 0.57735]
        >>> Design.preset("orbita3d").symmetry_axis.tolist()
        [0.0, 0.0, 1.0]
        """
        if self.legs is not None:
            z = np.array(self.legs.symmetry_axis)
        elif self.base == "orthogonal":
            z = np.ones(3) / math.sqrt(3.0)
        else:
            z = np.array([0.0, 0, 1])
        z.setflags(write=False)
        return z

    @cached_property
    def platform_axes(self) -> np.ndarray:
        """(3, 3) array, row K = ``v_K^P`` in the platform frame.

        Examples
        --------
        >>> import numpy as np
        >>> (np.round(Design.preset("orbita3d").platform_axes, 6) + 0.0).tolist()
        [[0.0, 1.0, 0.0], [-0.866025, -0.5, 0.0], [0.866025, -0.5, 0.0]]
        """
        if self.legs is not None:
            v = np.array(self.legs.v_platform)
        else:
            beta = self.symmetric_angles()[2]
            e = self.eta0 + np.array([0.0, _TWO_PI_3, 2 * _TWO_PI_3])
            v = np.stack(
                [np.sin(beta) * np.cos(e), np.sin(beta) * np.sin(e),
                 np.full(3, np.cos(beta))], axis=-1)
        v.setflags(write=False)
        return v

    @cached_property
    def _m(self) -> np.ndarray:
        """(3, 3) row K = m_K, the unit vector of w_K^0 orthogonal to u_K."""
        u = self.base_axes
        if self.legs is not None:
            w0 = np.array(self.legs.w0)
            m = np.stack([_unit(w0[k] - (w0[k] @ u[k]) * u[k]) for k in range(3)])
        elif self.base != "orthogonal" and self.base[0] == "coaxial":
            s = self.base[1] + np.array([0.0, _TWO_PI_3, 2 * _TWO_PI_3])
            m = np.stack([np.cos(s), np.sin(s), np.zeros(3)], axis=-1)
        else:
            zc = self.symmetry_axis
            m = np.stack([_unit(zc - (zc @ uk) * uk) for uk in u])
        return m

    @cached_property
    def alpha1_legs(self) -> np.ndarray:
        """(3,) ``alpha1_K = angle(u_K, w_K^0)`` (rad).

        Examples
        --------
        >>> import numpy as np
        >>> np.round(np.degrees(Design.preset("as_built_haptic").alpha1_legs), 4).tolist()
        [50.0, 50.0, 50.0]
        """
        if self.legs is None:
            a = np.full(3, self.alpha1)
        else:
            u = self.base_axes
            w0 = np.array(self.legs.w0)
            a = np.array([_angle(u[k], w0[k]) for k in range(3)])
        a.setflags(write=False)
        return a

    @cached_property
    def alpha2_legs(self) -> np.ndarray:
        """(3,) ``alpha2_K`` (rad).

        Examples
        --------
        >>> import numpy as np
        >>> np.round(np.degrees(Design.preset("as_built_haptic").alpha2_legs), 6).tolist()
        [105.0, 104.6, 105.3]
        """
        a = np.full(3, self.alpha2) if self.legs is None else np.array(self.legs.alpha2)
        a.setflags(write=False)
        return a

    @cached_property
    def w0(self) -> np.ndarray:
        """(3, 3) row K = ``w_K^0``, the intermediate axis at zero actuated angle (in {B}).

        Examples
        --------
        >>> import numpy as np
        >>> d = Design.preset("haptic")
        >>> np.round(d.w0[0], 6).tolist()
        [0.642788, 0.541675, 0.541675]
        >>> np.round(np.degrees(np.arccos(np.sum(d.w0 * d.base_axes, axis=1))), 6).tolist()
        [50.0, 50.0, 50.0]
        """
        if self.legs is not None:
            w = np.array(self.legs.w0)
        else:
            a1 = self.alpha1_legs[:, None]
            w = np.cos(a1) * self.base_axes + np.sin(a1) * self._m
        w.setflags(write=False)
        return w

    @cached_property
    def kernel_params(self) -> KernelParams:
        """Arrays derived once for the compiled kernels.

        Examples
        --------
        >>> import numpy as np
        >>> p = Design.preset("haptic").kernel_params
        >>> np.round(p.link[0], 6).tolist()  # cos, sin of alpha1 = 50 deg, alpha2 = 105 deg
        [0.642788, 0.766044, -0.258819, 0.965926]
        >>> p.working_mode.tolist()
        [-1.0, -1.0, -1.0]
        """
        u = np.array(self.base_axes)
        m = np.array(self._m)
        um = np.cross(u, m)
        vp = np.array(self.platform_axes)
        pairs = np.empty((3, 6))
        frames = np.empty((3, 3, 3))
        for lead in range(3):
            a, b, c = vp[lead], vp[(lead + 1) % 3], vp[(lead + 2) % 3]
            nab = _unit(np.cross(a, b))
            nac = _unit(np.cross(a, c))
            pairs[lead] = (a @ b, np.linalg.norm(np.cross(a, b)),
                           a @ c, np.linalg.norm(np.cross(a, c)),
                           nab @ nac, np.cross(nab, nac) @ a)
            frames[lead] = np.stack([a, nab, np.cross(a, nab)])
        a1 = self.alpha1_legs
        a2 = self.alpha2_legs
        link = np.stack([np.cos(a1), np.sin(a1), np.cos(a2), np.sin(a2)], axis=-1)
        wm = np.array(self.working_mode, dtype=float)
        packed = pack(u, m, um, vp, link, wm, pairs, frames)
        params = KernelParams(u, m, um, vp, link, wm, pairs, frames, packed)
        for arr in params:
            arr.setflags(write=False)
        return params

    def intermediate_axes(self, theta1: np.ndarray) -> np.ndarray:
        """``w_K(theta1_K)`` for theta1 of shape (..., 3): returns (..., 3, 3), row K = w_K.

        Examples
        --------
        >>> import numpy as np
        >>> d = Design.preset("haptic")
        >>> bool(np.allclose(d.intermediate_axes(np.zeros(3)), d.w0))
        True
        >>> d.intermediate_axes([0.1, np.nan, 0.2])  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        spmkin.errors.InputError: theta1 must be finite: value nan at index (1,) ...
        """
        t = as_real_array(theta1, "theta1")
        if t.ndim < 1 or t.shape[-1] != 3:
            raise InputError(f"Expected theta1 of shape (..., 3) (legs A, B, C), got shape "
                             f"{t.shape}")
        require_finite(t, "theta1")
        return intermediate_axes_unchecked(self, t)

    def central_rotation(self, phi: float | np.ndarray = 0.0) -> np.ndarray:
        """The central position: platform z axis along ``z_c``, self-rotation ``phi`` (rad).

        Returns (..., 3, 3) for phi of shape (...).

        Examples
        --------
        >>> import numpy as np
        >>> bool(np.allclose(Design.preset("orbita3d").central_rotation(0.0), np.eye(3)))
        True
        """
        from .rotations import rotation_from_euler

        zc = self.symmetry_axis
        theta = math.acos(float(np.clip(zc[2], -1.0, 1.0)))
        psi = math.atan2(zc[0], -zc[1]) if theta > 0 else 0.0
        return rotation_from_euler(psi, theta, phi)

    def describe(self) -> str:
        """One line with the parameters in degrees.

        Examples
        --------
        >>> Design.preset("agile_eye").describe().split(":")[0]
        'agile_eye'
        """
        if self.legs is not None:
            a1 = ", ".join(f"{math.degrees(a):.4f}" for a in self.alpha1_legs)
            a2 = ", ".join(f"{math.degrees(a):.4f}" for a in self.alpha2_legs)
            return (f"{self.name}: general design, alpha1 = ({a1}) deg, alpha2 = ({a2}) deg, "
                    f"working mode {self.working_mode}")
        if isinstance(self.base, tuple):
            kind, value = self.base
            base = (f"cone {math.degrees(value):.4g} deg" if kind == "cone"
                    else f"coaxial, sigma0 {math.degrees(value):.4g} deg")
        else:
            base = self.base
        sa1, sa2, sbeta = self.symmetric_angles()
        return (
            f"{self.name}: alpha1 = {math.degrees(sa1):.4f} deg, "
            f"alpha2 = {math.degrees(sa2):.4f} deg, "
            f"beta = {math.degrees(sbeta):.4f} deg, "
            f"eta0 = {math.degrees(self.eta0):.4f} deg, base {base}, "
            f"working mode {self.working_mode}"
        )

    def __repr__(self) -> str:
        extra = []
        if self.has_sensor_model:
            extra.append("with a sensor model")
        if self.limits is not None and self.limits.any:
            extra.append("with joint limits")
        tail = f" ({', '.join(extra)})" if extra else ""
        return f"<Design {self.describe()}{tail}>"

    def summary(self) -> str:
        """A multi-line table of the per-leg geometry, the sensor model and the limits.

        Examples
        --------
        >>> print(Design.preset("haptic").summary().splitlines()[0])
        haptic: alpha1 = 50.0000 deg, alpha2 = 105.0000 deg, beta = 54.7356 deg, eta0 = -84.1551 deg, base orthogonal, working mode (-1, -1, -1)
        """  # noqa: E501
        lines = [self.describe()]
        vec = "({:+.6f}, {:+.6f}, {:+.6f})".format
        for k in range(3):
            lines.append(
                f"  leg {LEGS[k]}: u = {vec(*self.base_axes[k])}, w0 = {vec(*self.w0[k])}, "
                f"v_platform = {vec(*self.platform_axes[k])}, "
                f"alpha1 = {math.degrees(self.alpha1_legs[k]):.6f} deg, "
                f"alpha2 = {math.degrees(self.alpha2_legs[k]):.6f} deg")
        lines.append(f"  symmetry axis z_c = {vec(*self.symmetry_axis)}"
                     + ("; coaxial base" if self.is_coaxial else ""))
        if self.has_sensor_model:
            for n, o, d in zip(ALL_SENSORS, self.offsets, self.directions, strict=True):
                if o != 0.0 or d != 1:
                    lines.append(f"  sensor {n}: offset {math.degrees(o):+.6f} deg, "
                                 f"direction {d:+d}")
        else:
            lines.append("  sensors: readings are the joint angles (no offsets, directions +1)")
        if self.limits is not None and self.limits.any:
            for n, r in zip(ALL_SENSORS, self.limits.ranges, strict=True):
                if r is not None:
                    lines.append(f"  limit {n}: [{math.degrees(r[0]):.4f}, "
                                 f"{math.degrees(r[1]):.4f}] deg")
            if self.limits.actuator_separation is not None:
                lo, hi = self.limits.actuator_separation
                lines.append(f"  actuator separation: [{math.degrees(lo):.4f}, "
                             f"{math.degrees(hi):.4f}] deg")
        return "\n".join(lines)


PRESETS = ("haptic", "agile_eye", "orbita3d", "as_built_haptic")


# ---------------------------------------------------------------------- helpers
def intermediate_axes_unchecked(design: Design, theta1: np.ndarray) -> np.ndarray:
    """:meth:`Design.intermediate_axes` without the checks, for the solvers' own float arrays
    (..., 3): a NaN angle (a sample that was not solved) gives NaN axes.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> w = intermediate_axes_unchecked(d, np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]]))
    >>> bool(np.allclose(w[0], d.w0)), bool(np.isnan(w[1, 0]).all())
    (True, True)
    """
    p = design.kernel_params
    t = np.asarray(theta1, dtype=float)[..., :, None]
    return (p.link[:, 0:1] * p.u
            + p.link[:, 1:2] * (np.cos(t) * p.m + np.sin(t) * p.um))


def _band_violation(R, lo, hi, u, vp) -> np.ndarray:
    """Per rotation, the largest distance (rad) of angle(u_K, R v_K^P) outside its band."""
    v = np.einsum("nij,kj->nki", R, vp)
    delta = np.arccos(np.clip(np.einsum("nki,ki->nk", v, u), -1.0, 1.0))
    return np.max(np.maximum(lo - delta, delta - hi), axis=-1)


def _deg(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DesignError(f"{what}: expected a number (degrees), got {value!r}")
    if isinstance(value, int) and abs(value) > 10 ** 308:
        raise DesignError(f"{what}: expected a finite number (degrees), got an integer too "
                          "large for a float")
    if not math.isfinite(value):
        raise DesignError(f"{what}: expected a finite number (degrees), got {value!r}")
    return float(value)


def _deg_pair(value, what: str) -> tuple[float, float]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise DesignError(f"{what}: expected [lo, hi] (degrees), got {value!r}")
    return (math.radians(_deg(value[0], what)), math.radians(_deg(value[1], what)))


def _vector(value, what: str) -> list[float]:
    if not isinstance(value, list) or len(value) != 3:
        raise DesignError(f"{what}: expected three numbers, got {value!r}")
    return [_deg(v, what) for v in value]


def _working_mode(data: dict) -> tuple:
    wm = data.get("working_mode", (1, 1, 1))
    if not isinstance(wm, list | tuple):
        raise DesignError(f"working_mode: expected three values of +1 or -1, got {wm!r}")
    return tuple(wm)


def _limits(ranges: list, data: dict) -> JointLimits | None:
    sep = data.get("actuator_separation_deg")
    if sep is not None:
        sep = _deg_pair(sep, "actuator_separation_deg")
    if sep is None and all(r is None for r in ranges):
        return None
    return JointLimits(tuple(ranges), sep)


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else
                                                         ("inf" if value > 0 else "-inf"))
    if isinstance(value, str):
        escaped = value.replace("\\", "\\\\").replace('"', '\\"')
        escaped = "".join(c if c.isprintable() else f"\\u{ord(c):04x}" for c in escaped)
        return f'"{escaped}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {value!r} to TOML")


def _toml_dumps(data: dict[str, Any]) -> str:
    """A small TOML writer for the design mapping (scalars, arrays, tables, [[leg]])."""
    lines = []
    tables = []
    for key, value in data.items():
        if key == "leg":
            continue
        if isinstance(value, dict):
            tables.append((key, value))
        else:
            lines.append(f"{key} = {_toml_value(value)}")
    for key, value in tables:
        lines.append("")
        lines.append(f"[{key}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in value.items())
    for leg in data.get("leg", []):
        lines.append("")
        lines.append("[[leg]]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in leg.items())
    return "\n".join(lines) + "\n"
