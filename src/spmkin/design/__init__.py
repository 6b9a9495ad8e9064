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

The package's rooms: :mod:`~spmkin.design.parts` (the small values and checks: legs, limits,
kernel parameters, the parameter covariance), :mod:`~spmkin.design.value` (the :class:`Design`
value and its derived geometry), :mod:`~spmkin.design.validation` (the checks of its
constructor arguments, and that the legs can close), :mod:`~spmkin.design.presets` (the
built-in and per-leg constructors), :mod:`~spmkin.design.files` (the TOML format, exact on
round trips) and :mod:`~spmkin.design.chart` (the 30 calibration coordinates about a design).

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

from .files import exact_degrees, from_toml_text, radians_of
from .parts import (
    MAX_ETA0,
    MIN_ANGLE,
    JointLimits,
    KernelParams,
    Legs,
    ParameterCovariance,
    sensor_values,
    within_range,
)
from .presets import PRESETS
from .value import Design, intermediate_axes_unchecked

__all__ = [
    "MAX_ETA0",
    "MIN_ANGLE",
    "PRESETS",
    "Design",
    "JointLimits",
    "KernelParams",
    "Legs",
    "ParameterCovariance",
    "exact_degrees",
    "from_toml_text",
    "intermediate_axes_unchecked",
    "radians_of",
    "sensor_values",
    "within_range",
]
