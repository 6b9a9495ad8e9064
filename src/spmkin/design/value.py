"""The design as a value: its fields and the geometry derived from them.

:class:`Design` is immutable; the checks of its fields live in :mod:`spmkin.design.validation`,
its constructors in :mod:`spmkin.design.presets`, its files in :mod:`spmkin.design.files` (the
classmethods here call them). The mathematics of a design is described in
:mod:`spmkin.design`.

Examples
--------
>>> Design.preset("haptic").is_symmetric
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .._kernels.params import pack
from ..boundary import working_mode_tuple
from ..errors import DesignError, InputError
from ..rotations import as_real_array, require_finite
from ..sensors import ALL_SENSORS, LEGS
from .parts import (
    NO_DIRECTIONS,
    NO_OFFSETS,
    TWO_PI_3,
    JointLimits,
    KernelParams,
    Legs,
    ParameterCovariance,
    angle_between,
    cross3,
    sensor_values,
    unit,
)
from .validation import validate_geometry, validate_rest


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
    covariance : ParameterCovariance or None
        What a calibration left unknown of this geometry (rad^2, in the calibration chart
        about this design); kept by :meth:`to_toml`. Like ``name``, not part of the value
        that equality compares.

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
    offsets: tuple[float, ...] = NO_OFFSETS
    directions: tuple[int, ...] = NO_DIRECTIONS
    legs: Legs | None = None
    limits: JointLimits | None = None
    covariance: ParameterCovariance | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        validate_geometry(self)
        try:
            modes = working_mode_tuple(self.working_mode)
        except InputError as exc:
            raise DesignError(str(exc)) from None
        object.__setattr__(self, "working_mode", modes)
        if not isinstance(self.name, str):
            raise DesignError(f"Expected name as a string, got {self.name!r}")
        if not self.name.isprintable():
            raise DesignError(f"Expected name as printable text (no control characters such "
                              f"as NUL or a newline), got {self.name!r}")
        validate_rest(self)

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
        from .presets import preset

        return preset(name)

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
                  limits: JointLimits | None = None,
                  covariance: ParameterCovariance | None = None) -> Design:
        """Any 3-RRR SPM from its per-leg axes (the conventions' *General designs*); the
        parameters are those of :func:`spmkin.design.presets.from_axes`.

        Examples
        --------
        >>> h = Design.preset("haptic")
        >>> Design.from_axes(h.base_axes, h.w0, h.alpha2, h.platform_axes).is_symmetric
        False
        """
        from .presets import from_axes

        return from_axes(u, w0, alpha2, v_platform, working_mode, symmetry_axis=symmetry_axis,
                         name=name, offsets=offsets, directions=directions, limits=limits,
                         covariance=covariance)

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
                                directions=self.directions, limits=self.limits,
                                covariance=self.covariance)

    # ------------------------------------------------------------------ files
    @classmethod
    def from_dict(cls, data: dict[str, Any], name: str = "custom") -> Design:
        """A design from a mapping whose angles are in degrees (the TOML format, described in
        :func:`spmkin.design.files.from_dict`).

        Examples
        --------
        >>> Design.from_dict({"alpha1_deg": 90, "alpha2_deg": 90, "beta_deg": 54.7356,
        ...                   "eta0_deg": 90, "working_mode": [1, 1, 1]}).base
        'orthogonal'
        """
        from .files import from_dict

        return from_dict(data, name)

    @classmethod
    def from_toml(cls, path: str | Path) -> Design:
        """Read a design from a TOML file (:func:`spmkin.design.files.from_toml`): a file
        written by :meth:`to_toml` gives back exactly the design written.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> p = pathlib.Path(tempfile.mkdtemp()) / "o.toml"
        >>> _ = p.write_text(Design.preset("orbita3d").to_toml())
        >>> Design.from_toml(p) == Design.preset("orbita3d")
        True
        """
        from .files import from_toml

        return from_toml(path)

    @classmethod
    def from_spec(cls, spec: str | Path | Design) -> Design:
        """A preset name, a TOML path, or a Design (returned as is).

        Examples
        --------
        >>> Design.from_spec("haptic").name
        'haptic'
        """
        from .files import from_spec

        return from_spec(spec)

    def to_dict(self) -> dict[str, Any]:
        """The TOML mapping of this design (degrees); :meth:`from_dict` reads it back.

        Examples
        --------
        >>> Design.preset("haptic").to_dict()["working_mode"]
        [-1, -1, -1]
        """
        from .files import to_dict

        return to_dict(self)

    def to_toml(self) -> str:
        """This design as TOML text (degrees; exact on a round trip through :meth:`from_toml`).

        Examples
        --------
        >>> print(Design.preset("agile_eye").to_toml().splitlines()[0])
        name = "agile_eye"
        """
        from .files import to_toml

        return to_toml(self)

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
            "legs": self.legs, "limits": self.limits, "covariance": self.covariance,
        }
        unknown = sorted(set(changes) - set(fields))
        if unknown:
            raise DesignError(f"Expected a design field among {', '.join(fields)}, got "
                              f"{unknown[0]!r} (unknown design field)")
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
            u = _on_cone(float(self.base[1]), 0.0)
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
            v = _on_cone(self.symmetric_angles()[2], self.eta0)
        v.setflags(write=False)
        return v

    @cached_property
    def _m(self) -> np.ndarray:
        """(3, 3) row K = m_K, the unit vector of w_K^0 orthogonal to u_K."""
        u = self.base_axes
        if self.legs is not None:
            w0 = np.array(self.legs.w0)
            m = np.stack([unit(w0[k] - (w0[k] @ u[k]) * u[k]) for k in range(3)])
        elif self.base != "orthogonal" and self.base[0] == "coaxial":
            s = self.base[1] + np.array([0.0, TWO_PI_3, 2 * TWO_PI_3])
            m = np.stack([np.cos(s), np.sin(s), np.zeros(3)], axis=-1)
        else:
            zc = self.symmetry_axis
            m = np.stack([unit(zc - (zc @ uk) * uk) for uk in u])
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
            a = np.array([angle_between(u[k], w0[k]) for k in range(3)])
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
        um = cross3(u, m)
        vp = np.array(self.platform_axes)
        # per leading leg L (row L): a = v_L, b = v_L+1, c = v_L+2, the three legs at once
        b, c = vp[[1, 2, 0]], vp[[2, 0, 1]]
        ab, ac = cross3(vp, b), cross3(vp, c)
        sab, sac = _norms(ab), _norms(ac)
        nab, nac = ab / sab[:, None], ac / sac[:, None]
        pairs = np.stack([_dots(vp, b), sab, _dots(vp, c), sac, _dots(nab, nac),
                          _dots(cross3(nab, nac), vp)], axis=-1)
        frames = np.stack([vp, nab, cross3(vp, nab)], axis=1)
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
        spmkin.errors.InputError: Expected theta1 finite, got nan at index (1,)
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
        from ..rotations import rotation_from_euler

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

# ---------------------------------------------------------------------- helpers
def _norms(a: np.ndarray) -> np.ndarray:
    """The norm of each row of a (3, 3) array, each as ``np.linalg.norm`` of the row alone
    (the same floats as the per-row loop it replaces)."""
    return np.sqrt(_dots(a, a))


def _dots(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a[k] @ b[k]`` per row of two (3, 3) arrays, summed in the order of ``a[k] @ b[k]``."""
    p = a * b
    return (p[:, 0] + p[:, 1]) + p[:, 2]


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


def _on_cone(half_angle: float, azimuth0: float) -> np.ndarray:
    """(3, 3) unit vectors on the cone of ``half_angle`` about ``e_z``, at the azimuths
    ``azimuth0 + (0, 120, 240) deg`` (the base cone and the platform cone)."""
    e = azimuth0 + np.array([0.0, TWO_PI_3, 2 * TWO_PI_3])
    return np.stack([np.sin(half_angle) * np.cos(e), np.sin(half_angle) * np.sin(e),
                     np.full(3, np.cos(half_angle))], axis=-1)
