"""The constructors of a design beyond the symmetric family: the built-in presets and the general
(per-leg) designs built from their axes (``docs/CONVENTIONS.md``, *General designs*).

Examples
--------
>>> preset("orbita3d").is_coaxial
True
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import DesignError
from .parts import (
    MAGIC_BETA,
    JointLimits,
    Legs,
    ParameterCovariance,
    fixed_unit,
    number,
    sensor_values,
    unit_rows,
    vec3_tuple,
)
from .value import Design

#: The built-in designs (:func:`preset`).
PRESETS = ("haptic", "agile_eye", "orbita3d", "as_built_haptic")


def preset(name: str = "haptic") -> Design:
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
        raise DesignError(f"Expected preset as a name ({', '.join(PRESETS)}), got "
                          f"{type(name).__name__}")
    if name == "haptic":
        return Design(alpha1=math.radians(50.0), alpha2=math.radians(105.0), beta=MAGIC_BETA,
                      eta0=math.radians(-84.1551), base="orthogonal",
                      working_mode=(-1, -1, -1), name="haptic")
    if name == "agile_eye":
        return Design(alpha1=math.pi / 2, alpha2=math.pi / 2, beta=MAGIC_BETA,
                      eta0=math.pi / 2, base="orthogonal", working_mode=(1, 1, 1),
                      name="agile_eye")
    if name == "orbita3d":
        return Design.coaxial(math.radians(126.0), math.pi / 2, math.pi / 2,
                              eta0=math.pi / 2, sigma0=0.0, working_mode=(1, 1, 1),
                              name="orbita3d")
    if name == "as_built_haptic":
        # The conventions' vectors as printed (normalised on input): their worked examples
        # are computed from these rounded values.
        return from_axes(
            [[1, 0, 0], [0, 1, 0], [0.0087, 0, 0.999962]],
            [[0.642788, 0.541675, 0.541675], [0.541675, 0.642788, 0.541675],
             [0.544865, 0.544047, 0.638072]],
            np.radians([105.0, 104.6, 105.3]),
            [[0.083149, -0.812252, 0.57735], [0.661856, 0.478135, 0.57735],
             [-0.745005, 0.334117, 0.57735]],
            working_mode=(-1, -1, -1), symmetry_axis=(1, 1, 1), name="as_built_haptic")
    raise DesignError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}")


def from_axes(u, w0, alpha2, v_platform, working_mode=(1, 1, 1), *, symmetry_axis=None,
              name: str = "custom", offsets=None, directions=None,
              limits: JointLimits | None = None,
              covariance: ParameterCovariance | None = None) -> Design:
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
    uu = unit_rows(u, "u")
    ww = unit_rows(w0, "w0")
    vv = unit_rows(v_platform, "v_platform")
    try:
        a2 = np.broadcast_to(np.asarray(alpha2, dtype=float), (3,))
    except (TypeError, ValueError):
        raise DesignError(f"Expected alpha2 as a number or 3 numbers (rad), got "
                          f"{alpha2!r}") from None
    a2t = (number(a2[0], "alpha2 of leg A"), number(a2[1], "alpha2 of leg B"),
           number(a2[2], "alpha2 of leg C"))
    if symmetry_axis is None:
        s = np.sum(np.array(uu), axis=0)
        zc = np.array(fixed_unit(s)) if np.linalg.norm(s) > 1e-9 else np.array([0.0, 0, 1])
    else:
        try:
            zc_row = np.broadcast_to(np.asarray(symmetry_axis, float), (3, 3))
        except (TypeError, ValueError, OverflowError):
            raise DesignError(f"Expected symmetry_axis as 3 numbers, got "
                              f"{symmetry_axis!r}") from None
        zc = np.array(unit_rows(zc_row, "symmetry_axis", per_leg=False)[0])
    kwargs: dict[str, Any] = {}
    if offsets is not None:
        kwargs["offsets"] = sensor_values((0.0,) * 9, offsets, "offsets")
    if directions is not None:
        kwargs["directions"] = sensor_values((1,) * 9, directions, "directions")
    legs = Legs(uu, ww, a2t, vv, vec3_tuple(zc))
    return Design(alpha1=None, alpha2=None, beta=None, base="general",
                  working_mode=working_mode, name=name, legs=legs, limits=limits,
                  covariance=covariance, **kwargs)
