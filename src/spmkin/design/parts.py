"""The small values and checks a design is made of: its per-leg geometry (:class:`Legs`), joint
limits (:class:`JointLimits`), the kernels' packed parameters (:class:`KernelParams`), the
normalisation of unit vectors and the checks of angles (``MIN_ANGLE <= a <= pi - MIN_ANGLE``).

A unit vector is stored as the fixed point of normalisation (:func:`unit_rows`): normalising it
again gives the same floats, so that a design read back from its own TOML file (whose floats
are written repr-exactly) is the same value.

Examples
--------
>>> unit_rows([[2, 0, 0], [0, 3, 0], [0, 0, 4]], "u")[1]
(0.0, 1.0, 0.0)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import DesignError, UnknownSensorError
from ..sensors import ALL_SENSORS, LEGS

#: 120 deg (rad), the spacing of the legs of the symmetric family.
TWO_PI_3 = 2.0 * math.pi / 3.0
#: The magic angle ``acos(1 / sqrt(3))`` (rad): the platform cone of the orthogonal designs.
MAGIC_BETA = math.acos(1.0 / math.sqrt(3.0))

#: Smallest accepted link, cone or platform-pair angle (rad), and its distance from pi: below
#: it two axes are parallel to within what the kernels resolve and the mechanism is degenerate
#: (1e-6 rad = 5.7e-5 deg; the forward kinematics is tested down to 1.7e-6 rad).
MIN_ANGLE = 1e-6

#: The default reading model (no offsets, directions +1), already normalised: a design built
#: with these very tuples skips their checks.
NO_OFFSETS: tuple[float, ...] = (0.0,) * 9
NO_DIRECTIONS: tuple[int, ...] = (1,) * 9

#: The accepted bases of a symmetric design, as the error messages name them.
BASES = "'orthogonal', ('cone', gamma) or ('coaxial', sigma0)"


class KernelParams(NamedTuple):
    """Precomputed arrays handed to the compiled kernels (read-only, derived from a Design).

    Examples
    --------
    >>> from spmkin import Design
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


def unit(a: np.ndarray) -> np.ndarray:
    """``a / |a|`` (no check: the callers' vectors are non-zero).

    Examples
    --------
    >>> unit(np.array([3.0, 4.0, 0.0])).tolist()
    [0.6, 0.8, 0.0]
    """
    return a / np.linalg.norm(a)


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` of float 3-vectors (..., 3) broadcast together: the same floats
    (each component one product minus another, as numpy computes it) without its axis
    handling, which costs ~15 us a call on small arrays.

    Examples
    --------
    >>> a, b = np.array([[1.0, 2.0, 3.0]]), np.array([[-4.0, 0.5, 2.0]])
    >>> cross3(a, b).tolist() == np.cross(a, b).tolist()
    True
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(a.shape if a.shape == b.shape else np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out


def vec3_tuple(a) -> tuple[float, float, float]:
    """Three Python floats from a 3-vector.

    Examples
    --------
    >>> vec3_tuple(np.array([1, 2, 3]))
    (1.0, 2.0, 3.0)
    """
    return (float(a[0]), float(a[1]), float(a[2]))


def fixed_unit(v: np.ndarray) -> tuple[float, float, float]:
    """``v / |v|``, a fixed point of itself: ``fixed_unit`` of its result gives the same floats
    (a stored axis read back from a file stays the same value). A vector already of unit norm
    to rounding (within 8 ulp) is kept as it is; another is divided by its norm, and the
    quotient refined a few times towards a fixed point of the division (it is then of unit
    norm to rounding, so kept by a second call even where the division alone would walk on
    by an ulp a step).

    Examples
    --------
    >>> u = fixed_unit(np.array([0.0087, 0.0, 0.999962]))
    >>> fixed_unit(np.array(u)) == u
    True
    """
    norm = float(np.linalg.norm(v))
    if abs(norm - 1.0) <= _UNIT_TOLERANCE:
        return vec3_tuple(v)
    out = vec3_tuple(v / norm)
    for _ in range(8):
        arr = np.array(out)
        again = vec3_tuple(arr / float(np.linalg.norm(arr)))
        if again == out:
            break
        out = again
    return out


#: A vector whose norm is within this of 1 is a unit vector to rounding (8 ulp of 1).
_UNIT_TOLERANCE = 8 * 2.220446049250313e-16


def unit_rows(value, what: str, per_leg: bool = True) -> tuple[tuple[float, float, float], ...]:
    """Three unit vectors from a (3, 3)-like value (row K = leg K), normalised; named errors.

    A row whose norm overflows is scaled by its largest magnitude first, so that any non-zero
    finite vector (even ``[1e308, 1e308, 0]``) is normalised; every row is a fixed point of
    the normalisation (:func:`fixed_unit`). ``per_leg=False`` for a single vector broadcast to
    three rows (its errors do not name a leg).

    Examples
    --------
    >>> unit_rows(np.eye(3) * 2.0, "u")[2]
    (0.0, 0.0, 1.0)
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise DesignError(f"Expected {what} as a (3, 3) array of numbers, got {value!r}") from None
    if arr.shape != (3, 3):
        raise DesignError(f"Expected {what} of shape (3, 3) (row K = leg K), got {arr.shape}")
    rows = []
    for k in range(3):
        where = f"{what} of leg {LEGS[k]}" if per_leg else what
        if not np.all(np.isfinite(arr[k])):
            raise DesignError(f"Expected {where} as finite numbers, got {arr[k]}")
        with np.errstate(over="ignore", under="ignore"):
            norm = float(np.linalg.norm(arr[k]))
        if norm < 1e-9:
            raise DesignError(f"Expected {where} as a non-zero vector, got {arr[k]} (norm "
                              f"{norm:.3g})")
        if math.isfinite(norm):
            rows.append(fixed_unit(arr[k]))
        else:  # the norm overflows: scale by the largest component first
            rows.append(fixed_unit(arr[k] / float(np.max(np.abs(arr[k])))))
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
        raise DesignError(f"Expected {what} as 9 values or a mapping sensor name -> value, got "
                          f"{given!r}")
    try:
        return tuple(np.asarray(given).tolist()) if isinstance(given, np.ndarray) \
            else tuple(given)
    except TypeError:
        raise DesignError(f"Expected {what} as 9 values or a mapping sensor name -> value, got "
                          f"{given!r}") from None


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """The angle (rad) between two 3-vectors, accurate at 0 and pi (atan2 of |a x b|, a . b).

    Examples
    --------
    >>> round(angle_between(np.array([1.0, 0, 0]), np.array([0.0, 1, 0])), 12)
    1.570796326795
    """
    return math.atan2(float(np.linalg.norm(cross3(a, b))), float(a @ b))


def check_angle(value: float, what: str) -> None:
    """Refuse an angle outside ``[MIN_ANGLE, pi - MIN_ANGLE]`` (a degenerate mechanism).

    Examples
    --------
    >>> check_angle(3.2, "alpha1")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.DesignError: Expected alpha1 in [...
    """
    if not MIN_ANGLE <= value <= math.pi - MIN_ANGLE:
        raise DesignError(
            f"Expected {what} in [{MIN_ANGLE:g}, pi - {MIN_ANGLE:g}] rad (0 or pi is a "
            f"degenerate mechanism), got {value!r} rad ({math.degrees(value):.6g} deg)")


def number(value, what: str) -> float:
    """A finite real number (radians) or a DesignError naming ``what``.

    Examples
    --------
    >>> number(1, "eta0")
    1.0
    """
    if isinstance(value, bool | str | bytes) or value is None:
        raise DesignError(f"Expected {what} as a number (radians), got {value!r}")
    try:
        out = float(value)
    except OverflowError:
        raise DesignError(f"Expected {what} as a finite number (radians), got an integer too "
                          "large for a float") from None
    except (TypeError, ValueError):
        raise DesignError(f"Expected {what} as a number (radians), got {value!r}") from None
    if isinstance(value, complex) or not math.isfinite(out):
        raise DesignError(f"Expected {what} as a finite number (radians), got {value!r}")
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
    >>> from spmkin import Design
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
            raise DesignError(f"Expected limits as 9 ranges (one per joint), got {len(ranges)}")
        out: list[tuple[float, float] | None] = []
        for name, r in zip(ALL_SENSORS, ranges, strict=True):
            if r is None:
                out.append(None)
                continue
            try:
                lo, hi = r
            except (TypeError, ValueError):
                raise DesignError(f"limits of {name}: expected (lo, hi), got {r!r}") from None
            out.append((number(lo, f"limits of {name}"), number(hi, f"limits of {name}")))
        object.__setattr__(self, "ranges", tuple(out))
        if self.actuator_separation is not None:
            try:
                lo, hi = self.actuator_separation
            except (TypeError, ValueError):
                raise DesignError("Expected actuator_separation as (lo, hi), got "
                                  f"{self.actuator_separation!r}") from None
            lo = number(lo, "actuator_separation")
            hi = number(hi, "actuator_separation")
            if not 0.0 <= lo < hi <= 2 * math.pi:
                raise DesignError(f"Expected actuator_separation as 0 <= lo < hi <= 2 pi rad, "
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
class ParameterCovariance:
    """The covariance (rad^2) of some calibration parameters of a design, as a calibration
    left it: what is known of the as-built geometry beyond its nominal value.

    The coordinates are the chart of :mod:`spmkin.design.chart` *about this design*
    (``x = 0`` is the design itself; the names are its ``ALL_PARAMETERS``); a parameter not
    named is known exactly (its covariance is 0), as the gauge rule makes the six frame
    parameters. :func:`spmkin.fusion.model_noise.model_covariance` turns it into the
    covariance it adds to an orientation estimate.

    Attributes
    ----------
    names : tuple of str
        The parameters, distinct.
    matrix : tuple of tuples of float
        The (p, p) covariance, symmetric positive semi-definite, finite.

    Examples
    --------
    >>> c = ParameterCovariance(("offset_theta1A", "alpha2_B"), ((1e-6, 0.0), (0.0, 4e-6)))
    >>> c.array.diagonal().tolist()
    [1e-06, 4e-06]
    >>> ParameterCovariance(("a",), ((-1.0,),))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.DesignError: Expected covariance as a positive semi-definite matrix, ...
    """

    names: tuple[str, ...]
    matrix: tuple[tuple[float, ...], ...]

    def __post_init__(self) -> None:
        try:
            names = tuple(self.names)
        except TypeError:
            raise DesignError(f"Expected covariance as a tuple of parameter names, got "
                              f"{self.names!r}") from None
        if not names or not all(isinstance(n, str) and n.isidentifier() for n in names):
            raise DesignError(f"Expected covariance as parameter names (identifiers), got "
                              f"{names!r}")
        if len(set(names)) != len(names):
            raise DesignError(f"Expected covariance with distinct parameter names, got {names!r}")
        p = len(names)
        try:
            m = np.array(self.matrix, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise DesignError(f"Expected covariance as a ({p}, {p}) matrix of numbers, got "
                              f"{self.matrix!r}") from None
        if m.shape != (p, p):
            raise DesignError(f"Expected covariance as a ({p}, {p}) matrix (one row per "
                              f"parameter), got shape {m.shape}")
        if not np.all(np.isfinite(m)):
            raise DesignError("Expected covariance as finite numbers, got a NaN or infinity")
        if not np.array_equal(m, m.T):
            raise DesignError("Expected covariance as a symmetric matrix")
        eig = np.linalg.eigvalsh(m)
        if eig[0] < -1e-9 * max(float(eig[-1]), 0.0) - 1e-300:
            raise DesignError(f"Expected covariance as a positive semi-definite matrix, got an "
                              f"eigenvalue {eig[0]:.3g}")
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "matrix", tuple(tuple(float(v) for v in row) for row in m))

    @property
    def array(self) -> np.ndarray:
        """The matrix as a read-only (p, p) array (rad^2).

        Examples
        --------
        >>> ParameterCovariance(("a", "b"), ((1.0, 0.5), (0.5, 1.0))).array.shape
        (2, 2)
        """
        out = np.array(self.matrix, dtype=float)
        out.setflags(write=False)
        return out

    @property
    def sigmas(self) -> dict[str, float]:
        """The 1-sigma (rad) of every parameter.

        Examples
        --------
        >>> ParameterCovariance(("a",), ((4e-6,),)).sigmas
        {'a': 0.002}
        """
        return {n: math.sqrt(self.matrix[i][i]) for i, n in enumerate(self.names)}
