"""The geometry of a 3-RRR spherical parallel manipulator, as an immutable value.

Angles are in radians. The frames and axes follow ``docs/CONVENTIONS.md``:

- base axes ``u_K`` (actuated joints) in the base frame;
- platform axes ``v_K^P`` in the platform frame, ``v_K = R @ v_K^P``;
- intermediate axes ``w_K(theta1_K) = Rot(u_K, theta1_K) @ w_K^0`` with
  ``w_K^0 = cos(alpha1) u_K + sin(alpha1) m_K`` and ``m_K = unit(z_c - (z_c . u_K) u_K)``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .errors import DesignError

_TWO_PI_3 = 2.0 * math.pi / 3.0
_MAGIC_BETA = math.acos(1.0 / math.sqrt(3.0))


class KernelParams(NamedTuple):
    """Precomputed arrays handed to the compiled kernels (read-only, derived from a Design)."""

    u: np.ndarray  # (3, 3) row K = u_K
    m: np.ndarray  # (3, 3) row K = m_K
    um: np.ndarray  # (3, 3) row K = u_K x m_K
    v_platform: np.ndarray  # (3, 3) row K = v_K^P
    link: np.ndarray  # (4,) cos(alpha1), sin(alpha1), cos(alpha2), sin(alpha2)
    working_mode: np.ndarray  # (3,) float +-1
    platform_pairs: np.ndarray  # (3, 6) per leading leg L: cos/sin of angle(v_L, v_L+1),
    #   cos/sin of angle(v_L, v_L+2), cos/sin of the dihedral between the two pairs
    platform_frames: np.ndarray  # (3, 3, 3) per leading leg L: rows v_L^P, n(v_L^P, v_L+1^P), x
    packed: np.ndarray  # (88,) all of the above in one array, for cheap kernel calls


def _unit(a: np.ndarray) -> np.ndarray:
    return a / np.linalg.norm(a)


@dataclass(frozen=True)
class Design:
    """A 3-RRR SPM design (immutable; algorithms never modify it).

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
    base : "orthogonal" or ("cone", gamma)
        ``"orthogonal"``: ``u_A, u_B, u_C = e_x, e_y, e_z`` (the paper's device). ``("cone",
        gamma)``: the base axes on a cone of half-angle ``gamma`` (rad) about ``e_z``.
    working_mode : tuple of three ints
        ``s_K = sign((u_K x w_K) . v_K)``, each +1 or -1: the branch the inverse kinematics
        returns.
    name : str
        A label for reports.
    """

    alpha1: float
    alpha2: float
    beta: float
    eta0: float = 0.0
    base: str | tuple[str, float] = "orthogonal"
    working_mode: tuple[int, int, int] = (1, 1, 1)
    name: str = field(default="custom", compare=False)
    offsets: tuple[float, ...] = (0.0,) * 9
    directions: tuple[int, ...] = (1,) * 9

    def __post_init__(self) -> None:
        for fname in ("alpha1", "alpha2", "beta", "eta0"):
            value = getattr(self, fname)
            try:
                fvalue = float(value)
            except (TypeError, ValueError):
                raise DesignError(f"{fname} must be a number (radians), got {value!r}") from None
            if not math.isfinite(fvalue):
                raise DesignError(f"{fname} must be finite, got {value!r}")
            object.__setattr__(self, fname, fvalue)
        for fname in ("alpha1", "alpha2", "beta"):
            value = getattr(self, fname)
            if not 0.0 < value < math.pi:
                raise DesignError(
                    f"{fname} = {value!r} rad ({math.degrees(value):.6g} deg) is outside (0, pi)"
                )
        base = self.base
        if isinstance(base, str):
            if base != "orthogonal":
                raise DesignError(f"base must be 'orthogonal' or ('cone', gamma), got {base!r}")
        else:
            try:
                kind, gamma = base
                gamma = float(gamma)
            except (TypeError, ValueError):
                raise DesignError(
                    f"base must be 'orthogonal' or ('cone', gamma), got {base!r}"
                ) from None
            if kind != "cone":
                raise DesignError(f"base must be 'orthogonal' or ('cone', gamma), got {base!r}")
            if not math.isfinite(gamma) or not 0.0 < gamma < math.pi:
                raise DesignError(f"gamma = {gamma!r} rad is outside (0, pi)")
            object.__setattr__(self, "base", ("cone", gamma))
        try:
            modes = tuple(int(s) for s in self.working_mode)
        except (TypeError, ValueError):
            raise DesignError(
                f"working_mode must be three values of +1 or -1, got {self.working_mode!r}"
            ) from None
        if len(modes) != 3 or any(s not in (-1, 1) for s in modes) or any(
            float(s) != float(t) for s, t in zip(modes, self.working_mode, strict=True)
        ):
            raise DesignError(
                f"working_mode must be three values of +1 or -1, got {self.working_mode!r}"
            )
        object.__setattr__(self, "working_mode", modes)
        self._check_sensor_model()

    def _check_sensor_model(self) -> None:
        """Validate and normalise ``offsets`` (9 finite rad) and ``directions`` (9 of +-1)."""
        from .sensors import ALL_SENSORS

        try:
            offsets = tuple(float(o) for o in self.offsets)
        except (TypeError, ValueError):
            raise DesignError(
                f"offsets must be 9 numbers (rad), one per sensor, got {self.offsets!r}") from None
        if len(offsets) != 9:
            raise DesignError(f"offsets must be 9 numbers (rad), got {len(offsets)}")
        for name, o in zip(ALL_SENSORS, offsets, strict=True):
            if not math.isfinite(o):
                raise DesignError(f"offset of {name} must be finite, got {o!r}")
        try:
            directions = tuple(int(d) for d in self.directions)
        except (TypeError, ValueError):
            raise DesignError(
                f"directions must be 9 values of +1 or -1, got {self.directions!r}") from None
        if len(directions) != 9:
            raise DesignError(f"directions must be 9 values of +1 or -1, got {len(directions)}")
        for name, d, raw in zip(ALL_SENSORS, directions, self.directions, strict=True):
            if d not in (-1, 1) or float(raw) != float(d):
                raise DesignError(f"direction of {name} must be +1 or -1, got {raw!r}")
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "directions", directions)

    @property
    def has_sensor_model(self) -> bool:
        """True when some reading differs from its joint angle (an offset or a direction)."""
        return any(o != 0.0 for o in self.offsets) or any(d != 1 for d in self.directions)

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
        from .sensors import ALL_SENSORS

        def merged(current, given, what):
            if given is None:
                return current
            if isinstance(given, dict):
                out = list(current)
                for key, value in given.items():
                    if key not in ALL_SENSORS:
                        from .errors import UnknownSensorError
                        raise UnknownSensorError(
                            f"{what}: unknown sensor {key!r}; expected one of "
                            f"{', '.join(ALL_SENSORS)}")
                    out[ALL_SENSORS.index(key)] = value
                return tuple(out)
            return tuple(given)

        return self.replace(offsets=merged(self.offsets, offsets, "offsets"),
                            directions=merged(self.directions, directions, "directions"))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def preset(cls, name: str = "haptic") -> Design:
        """A built-in design: ``"haptic"`` (the default, the paper's device as reconstructed in
        the conventions) or ``"agile_eye"``."""
        if name == "haptic":
            return cls(
                alpha1=math.radians(50.0),
                alpha2=math.radians(105.0),
                beta=_MAGIC_BETA,
                eta0=math.radians(-84.1551),
                base="orthogonal",
                working_mode=(-1, -1, -1),
                name="haptic",
            )
        if name == "agile_eye":
            return cls(
                alpha1=math.pi / 2,
                alpha2=math.pi / 2,
                beta=_MAGIC_BETA,
                eta0=math.pi / 2,
                base="orthogonal",
                working_mode=(1, 1, 1),
                name="agile_eye",
            )
        raise DesignError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}")

    @classmethod
    def from_dict(cls, data: dict[str, Any], name: str = "custom") -> Design:
        """Build a design from a mapping whose angles are in degrees (the TOML format).

        Keys: ``alpha1_deg``, ``alpha2_deg``, ``beta_deg``, optional ``eta0_deg`` (0),
        optional ``gamma_deg`` (a cone base; without it the base is orthogonal), optional
        ``working_mode`` (three of +1/-1, default (1, 1, 1)), optional ``name``.
        """
        known = {"alpha1_deg", "alpha2_deg", "beta_deg", "eta0_deg", "gamma_deg",
                 "working_mode", "name", "base"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise DesignError(f"unknown design key(s) {unknown}; expected {sorted(known)}")
        for key in ("alpha1_deg", "alpha2_deg", "beta_deg"):
            if key not in data:
                raise DesignError(f"design is missing the key {key!r}")

        def deg(key: str, default: float | None = None) -> float:
            value = data.get(key, default)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise DesignError(f"{key} must be a number (degrees), got {value!r}")
            if not math.isfinite(value):
                raise DesignError(f"{key} must be finite, got {value!r}")
            return math.radians(value)

        base: str | tuple[str, float] = "orthogonal"
        if "gamma_deg" in data:
            if data.get("base", "cone") != "cone":
                raise DesignError("gamma_deg is given but base is not 'cone'")
            base = ("cone", deg("gamma_deg"))
        elif data.get("base", "orthogonal") != "orthogonal":
            raise DesignError(f"base {data['base']!r} needs gamma_deg (or use 'orthogonal')")
        return cls(
            alpha1=deg("alpha1_deg"),
            alpha2=deg("alpha2_deg"),
            beta=deg("beta_deg"),
            eta0=deg("eta0_deg", 0.0),
            base=base,
            working_mode=tuple(data.get("working_mode", (1, 1, 1))),
            name=str(data.get("name", name)),
        )

    @classmethod
    def from_toml(cls, path: str | Path) -> Design:
        """Read a design from a TOML file (angles in degrees, see :meth:`from_dict`)."""
        path = Path(path)
        try:
            with path.open("rb") as fh:
                data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise DesignError(f"{path}: not valid TOML: {exc}") from None
        try:
            return cls.from_dict(data, name=path.stem)
        except DesignError as exc:
            raise DesignError(f"{path}: {exc}") from None

    @classmethod
    def from_spec(cls, spec: str | Path | Design) -> Design:
        """A preset name, a TOML path, or a Design (returned as is)."""
        if isinstance(spec, Design):
            return spec
        if str(spec) in PRESETS:
            return cls.preset(str(spec))
        path = Path(spec)
        if path.suffix == ".toml" or path.exists():
            if not path.exists():
                raise DesignError(f"design file {str(path)!r} does not exist")
            return cls.from_toml(path)
        raise DesignError(
            f"design {str(spec)!r} is neither a preset ({', '.join(PRESETS)}) nor a TOML file"
        )

    def to_dict(self) -> dict[str, Any]:
        """The TOML mapping of this design (degrees)."""
        out: dict[str, Any] = {
            "name": self.name,
            "alpha1_deg": math.degrees(self.alpha1),
            "alpha2_deg": math.degrees(self.alpha2),
            "beta_deg": math.degrees(self.beta),
            "eta0_deg": math.degrees(self.eta0),
            "working_mode": list(self.working_mode),
        }
        if self.base != "orthogonal":
            out["gamma_deg"] = math.degrees(self.base[1])
        return out

    def replace(self, **changes: Any) -> Design:
        """A copy with some fields changed (the design itself never changes)."""
        fields = {
            "alpha1": self.alpha1, "alpha2": self.alpha2, "beta": self.beta,
            "eta0": self.eta0, "base": self.base, "working_mode": self.working_mode,
            "name": self.name, "offsets": self.offsets, "directions": self.directions,
        }
        fields.update(changes)
        return Design(**fields)

    # ------------------------------------------------------------------ geometry
    @cached_property
    def base_axes(self) -> np.ndarray:
        """(3, 3) array, row K = ``u_K`` in the base frame."""
        if self.base == "orthogonal":
            u = np.eye(3)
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
        """(3,) the base symmetry axis ``z_c``."""
        z = np.ones(3) / math.sqrt(3.0) if self.base == "orthogonal" else np.array([0.0, 0, 1])
        z.setflags(write=False)
        return z

    @cached_property
    def platform_axes(self) -> np.ndarray:
        """(3, 3) array, row K = ``v_K^P`` in the platform frame."""
        e = self.eta0 + np.array([0.0, _TWO_PI_3, 2 * _TWO_PI_3])
        v = np.stack(
            [np.sin(self.beta) * np.cos(e), np.sin(self.beta) * np.sin(e),
             np.full(3, np.cos(self.beta))], axis=-1)
        v.setflags(write=False)
        return v

    @cached_property
    def kernel_params(self) -> KernelParams:
        """Arrays derived once for the compiled kernels."""
        u = np.array(self.base_axes)
        zc = np.array(self.symmetry_axis)
        m = np.stack([_unit(zc - (zc @ uk) * uk) for uk in u])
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
        link = np.array([math.cos(self.alpha1), math.sin(self.alpha1),
                         math.cos(self.alpha2), math.sin(self.alpha2)])
        wm = np.array(self.working_mode, dtype=float)
        packed = np.concatenate([a.ravel() for a in (u, m, um, vp, link, wm, pairs, frames)])
        params = KernelParams(u, m, um, vp, link, wm, pairs, frames, packed)
        for arr in params:
            arr.setflags(write=False)
        return params

    def intermediate_axes(self, theta1: np.ndarray) -> np.ndarray:
        """``w_K(theta1_K)`` for theta1 of shape (..., 3): returns (..., 3, 3), row K = w_K."""
        p = self.kernel_params
        t = np.asarray(theta1, dtype=float)[..., :, None]
        return p.link[0] * p.u + p.link[1] * (np.cos(t) * p.m + np.sin(t) * p.um)

    def central_rotation(self, phi: float | np.ndarray = 0.0) -> np.ndarray:
        """The central position: platform z axis along ``z_c``, self-rotation ``phi`` (rad).

        Returns (..., 3, 3) for phi of shape (...).
        """
        from .rotations import rotation_from_euler

        zc = self.symmetry_axis
        theta = math.acos(float(np.clip(zc[2], -1.0, 1.0)))
        psi = math.atan2(zc[0], -zc[1]) if theta > 0 else 0.0
        return rotation_from_euler(psi, theta, phi)

    def describe(self) -> str:
        """One line with the parameters in degrees."""
        base = ("orthogonal" if self.base == "orthogonal"
                else f"cone {math.degrees(self.base[1]):.4g} deg")
        return (
            f"{self.name}: alpha1 = {math.degrees(self.alpha1):.4f} deg, "
            f"alpha2 = {math.degrees(self.alpha2):.4f} deg, "
            f"beta = {math.degrees(self.beta):.4f} deg, "
            f"eta0 = {math.degrees(self.eta0):.4f} deg, base {base}, "
            f"working mode {self.working_mode}"
        )


PRESETS = ("haptic", "agile_eye")
