"""MuJoCo (MJCF) model of any spmkin design: nine hinges, two loop closures, three actuators.

The tree is leg A through the platform (base -> proximal A -> distal A -> platform) and legs
B and C as open chains ending in a light *bearing* body whose frame is {P} when the loop is
closed (frames and axes: :mod:`spmkin.export.frames`). Every body frame at ``qpos = 0`` is the
body's pose at the conventions' zero angles, so **MuJoCo's qpos of joint ``thetaXK`` is
spmkin's joint angle thetaXK** (modulo 2 pi: MuJoCo does not wrap hinges), for all nine joints,
without a ``ref`` offset. ``qpos`` is ordered leg by leg, :data:`QPOS_ORDER`.

**Closure.** Each bearing is welded to the platform (``<weld site1 site2>`` on two sites at O
with the frame {P}): three independent rotational rows per leg, which is exactly the
constraint of a closed loop (the three translational rows vanish identically: every body turns
about O). ``closure="connect"`` uses instead two ``connect`` points per leg, ``r v_K^P`` and
``r v_{K+1}^P`` (r the platform radius): six rows of rank three per leg, in metres. Weld is
the default: its rows are independent and dimensionless (the connect rows scale with r and
carry one redundant row per point, which the solver only regularises); the test suite
measures both.

**Actuators** on theta1A, theta1B, theta1C: position servos (``kp``, ``kv``; ``ctrl`` is the
target angle, rad) by default, or torque motors (``actuator="motor"``, ``ctrl`` in N m).
**Sensors**: ``jointpos`` named as spmkin's sensors (``theta1A`` ... ``theta3C``),
``jointvel`` named ``dtheta1A`` ... ``dtheta3C``, and ``framequat`` ``platform_quat`` (the
platform orientation, w x y z, {P} in {B}). **Joint ranges** come from the design's limits; a
range that wraps through pi (``lo > hi``) becomes ``(lo, hi + 2 pi)``.

Examples
--------
>>> import spmkin
>>> xml = to_mjcf(spmkin.Design.preset("haptic"))
>>> xml.count("<joint name="), xml.count("<weld "), xml.count("<position ")
(9, 2, 3)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..design import Design
from ..errors import InputError
from ..inverse import inverse_kinematics
from ..jacobians import parallel_dexterity
from ..rotations import as_real_array, as_rotation, require_finite
from ..sensors import ALL_SENSORS
from .deps import require
from .frames import (
    LEGS,
    Inertial,
    LinkGeometry,
    MassProperties,
    check_design,
    fmt,
    geometry_and_masses,
    model_parts,
    positive,
)

#: MuJoCo's qpos (and qvel) order: leg by leg, the tree's order.
QPOS_ORDER = tuple(f"theta{j}{k}" for k in LEGS for j in (1, 2, 3))
#: ``joints[..., QPOS_INDEX]`` reorders spmkin's joints (ALL_SENSORS order) into qpos order.
QPOS_INDEX = np.array([ALL_SENSORS.index(n) for n in QPOS_ORDER])


def qpos_from_joints(joints) -> np.ndarray:
    """MuJoCo's qpos (..., 9) from spmkin's nine joint angles (..., 9) (ALL_SENSORS order).

    Examples
    --------
    >>> qpos_from_joints(list(range(9))).tolist()
    [0.0, 3.0, 6.0, 1.0, 4.0, 7.0, 2.0, 5.0, 8.0]
    """
    j = as_real_array(joints, "joints")
    if j.shape[-1:] != (9,):
        raise InputError(f"Expected joints of shape (..., 9), got shape {j.shape}")
    return j[..., QPOS_INDEX]


def joints_from_qpos(qpos) -> np.ndarray:
    """spmkin's nine joint angles (ALL_SENSORS order, wrapped to (-pi, pi]) from MuJoCo's qpos.

    Examples
    --------
    >>> import numpy as np
    >>> q = qpos_from_joints(np.arange(9) * 0.1)
    >>> np.round(joints_from_qpos(q), 12).tolist()[:4]
    [0.0, 0.1, 0.2, 0.3]
    """
    q = as_real_array(qpos, "qpos")
    if q.shape[-1:] != (9,):
        raise InputError(f"Expected qpos of shape (..., 9), got shape {q.shape}")
    out = np.empty_like(q)
    out[..., QPOS_INDEX] = q
    return np.pi - np.mod(np.pi - out, 2 * np.pi)


def default_home(design: Design) -> np.ndarray | None:
    """A reachable home orientation: the central position with the self-rotation (every
    10 deg, the smallest |phi| among equals) of largest parallel dexterity, or None when none
    is reachable.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> R = default_home(spmkin.Design.preset("agile_eye"))
    >>> round(float(np.degrees(spmkin.euler_from_rotation(R)[2])), 1)
    0.0
    """
    steps = np.arange(0.0, 181.0, 10.0)
    phi = np.radians(np.stack([steps, -steps], axis=1).ravel()[1:-1])  # 0, 10, -10, ...
    R = design.central_rotation(phi)
    ok = inverse_kinematics(design, R).ok
    if not ok.any():
        return None
    eta = np.where(ok, np.nan_to_num(parallel_dexterity(design, R), nan=-1.0), -1.0)
    eta = np.round(eta, 9)  # ties (symmetric designs) go to the smallest |phi|
    return R[int(np.argmax(eta))]


def _inertial(ine: Inertial, indent: str) -> str:
    i = ine.inertia
    full = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
    return (f'{indent}<inertial pos="{fmt(ine.com)}" mass="{fmt([ine.mass])}" '
            f'fullinertia="{fmt(full)}"/>\n')


def _capsules(points: np.ndarray, name: str, rgba: str, thickness: float,
              indent: str) -> str:
    out = []
    for i in range(len(points) - 1):
        out.append(f'{indent}<geom name="{name}_{i}" type="capsule" '
                   f'fromto="{fmt(points[i])} {fmt(points[i + 1])}" size="{thickness!r}" '
                   f'rgba="{rgba}"/>\n')
    return "".join(out)


def _joint(design: Design, name: str, axis: np.ndarray, indent: str) -> str:
    limits = design.limits.ranges[ALL_SENSORS.index(name)] if design.limits else None
    rng = ""
    if limits is not None:
        lo, hi = limits
        if lo > hi:
            hi += 2 * math.pi
        rng = f' range="{fmt([lo, hi])}" limited="true"'
    return f'{indent}<joint name="{name}" type="hinge" axis="{fmt(axis)}"{rng}/>\n'


def _xyaxes(q: np.ndarray) -> str:
    return fmt(np.concatenate([q[:, 0], q[:, 1]]))


def _options(actuator, kp, kv, torque_limit, closure, gravity, timestep, joint_damping,
             armature, solref_timeconst, geometry, masses):
    if actuator not in ("position", "motor"):
        raise InputError(f"Expected actuator 'position' or 'motor', got {actuator!r}")
    if closure not in ("weld", "connect"):
        raise InputError(f"Expected closure 'weld' or 'connect', got {closure!r}")
    for value, name in ((kp, "kp"), (timestep, "timestep"),
                        (solref_timeconst, "solref_timeconst")):
        positive(value, name)
    for value, name in ((kv, "kv"), (joint_damping, "joint_damping"), (armature, "armature")):
        positive(value, name, allow_zero=True)
    if torque_limit is not None:
        positive(torque_limit, "torque_limit")
    if solref_timeconst < 2 * timestep:
        raise InputError(f"Expected solref_timeconst >= 2 timestep ({2 * timestep!r} s), got "
                         f"{solref_timeconst!r}")
    g = as_real_array(gravity, "gravity")
    if g.shape != (3,):
        raise InputError(f"Expected gravity of shape (3,), got shape {g.shape}")
    require_finite(g, "gravity")
    return (g, *geometry_and_masses(geometry, masses))


def to_mjcf(design: Design, *, actuator: str = "position", kp: float = 20.0, kv: float = 0.5,
            torque_limit: float | None = None, geometry: LinkGeometry | None = None,
            masses: MassProperties | None = None, closure: str = "weld",
            gravity=(0.0, 0.0, -9.81), timestep: float = 5e-4, joint_damping: float = 1e-3,
            armature: float = 1e-5, solref_timeconst: float = 2e-3,
            solimp=(0.99, 0.999, 0.001), collide: bool = False, home=None) -> str:
    """The MJCF text of ``design`` (see the module docstring for the model).

    Parameters
    ----------
    design : Design
        Any design: symmetric, coaxial or per-leg.
    actuator : {"position", "motor"}
        Position servos on theta1A..C (``kp`` N m/rad, ``kv`` N m s/rad), or torque motors.
    torque_limit : float, optional
        Force (torque) limit of the actuators (N m); none by default.
    geometry, masses : LinkGeometry, MassProperties, optional
        The arcs' radii (m) and the links', platform's and payload's masses (kg), with the
        documented defaults.
    closure : {"weld", "connect"}
        How the loops of legs B and C are closed.
    gravity : (3,) m/s^2 in {B}; timestep : s; joint_damping : N m s/rad on every joint;
    armature : kg m^2 on every joint; solref_timeconst : s, the equality constraints' time
        constant (at least twice the timestep); solimp : their impedance (dmin, dmax, width),
        stiffer than MuJoCo's default (0.9, 0.95, 0.001): under a 0.5 kg payload the loops
        then stay closed to about 0.005 deg (0.3 deg with the default).
    collide : bool
        Whether the link geoms collide (off by default: a kinematic model; parent-child and
        welded pairs never collide).
    home : (3, 3) rotation, optional
        The pose of the keyframe ``home`` (qpos from spmkin's inverse kinematics, ctrl the
        actuated angles); default :func:`default_home`. No keyframe when it is unreachable.

    Returns
    -------
    str
        The XML text; compile it with :func:`compile_mjcf` (needs ``spmkin[sim]``).

    Examples
    --------
    >>> import spmkin
    >>> xml = to_mjcf(spmkin.Design.preset("orbita3d"), actuator="motor", closure="connect")
    >>> xml.count("<motor "), xml.count("<connect "), xml.count('<jointpos name="theta')
    (3, 4, 9)
    >>> to_mjcf(spmkin.Design.preset("haptic"), actuator="servo")
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected actuator 'position' or 'motor', got 'servo'
    """
    check_design(design)
    g, geometry, masses = _options(actuator, kp, kv, torque_limit, closure, gravity, timestep,
                                   joint_damping, armature, solref_timeconst, geometry, masses)
    imp = as_real_array(solimp, "solimp")
    if imp.shape != (3,) or not (0 < imp[0] <= imp[1] < 1 and imp[2] > 0):
        raise InputError(f"Expected solimp as (dmin, dmax, width) with 0 < dmin <= dmax < 1 "
                         f"and width > 0, got {solimp!r}")
    parts = model_parts(design, geometry, masses)
    legs, geo = parts.legs, parts.geo
    t = geometry.thickness
    contact = "1" if collide else "0"
    out: list[str] = []
    w = out.append
    w(f'<mujoco model="spmkin_{design.name}">\n')
    w("  <!-- Exported by spmkin.export.to_mjcf from the design below (docs/CONVENTIONS.md).\n"
      "       qpos of joint thetaXK = spmkin's joint angle thetaXK (rad, modulo 2 pi): every\n"
      "       body frame at qpos = 0 is its pose at the conventions' zero angles.\n"
      f"       qpos order: {' '.join(QPOS_ORDER)}.\n"
      "       Loops of legs B and C: bearing_B / bearing_C (frame {P} when closed) are tied\n"
      f"       to the platform by the equality constraints below ({closure}).\n")
    for line in design.summary().splitlines():
        w(f"       {line.replace('--', '- -')}\n")
    w("  -->\n")
    w('  <compiler angle="radian" autolimits="true"/>\n')
    w(f'  <option timestep="{timestep!r}" integrator="implicitfast" gravity="{fmt(g)}"/>\n')
    w("  <default>\n")
    w(f'    <joint damping="{joint_damping!r}" armature="{armature!r}"/>\n')
    w(f'    <geom contype="{contact}" conaffinity="{contact}" density="0"/>\n')
    w(f'    <equality solref="{solref_timeconst!r} 1" solimp="{fmt(imp)}"/>\n')
    w("  </default>\n")
    w("  <worldbody>\n")
    w('    <geom name="base_marker" type="sphere" size="0.004" rgba="0.3 0.3 0.3 1"/>\n')
    colors = ("0.85 0.3 0.25 1", "0.3 0.65 0.3 1", "0.25 0.45 0.85 1")
    for k, (leg, lg) in enumerate(zip(legs, geo, strict=True)):
        K = LEGS[k]
        i2, i3, i4 = "      ", "        ", "          "
        w(f'    <body name="proximal_{K}">\n')
        w(_inertial(lg.proximal_inertial, i2))
        w(_joint(design, f"theta1{K}", leg.u, i2))
        w(_capsules(lg.proximal, f"proximal_{K}", colors[k], t, i2))
        w(f'{i2}<body name="distal_{K}">\n')
        w(_inertial(lg.distal_inertial, i3))
        w(_joint(design, f"theta2{K}", leg.w0, i3))
        w(_capsules(lg.distal, f"distal_{K}", colors[k], t, i3))
        end = "platform" if k == 0 else f"bearing_{K}"
        w(f'{i3}<body name="{end}" xyaxes="{_xyaxes(leg.q_end)}">\n')
        w(_joint(design, f"theta3{K}", leg.v_p, i4))
        if k == 0:
            w(_inertial(parts.platform_inertial, i4))
            for j, pts in enumerate(parts.platform_arcs):
                w(_capsules(pts, f"platform_{j}", "0.7 0.7 0.2 1", t, i4))
            w(f'{i4}<site name="platform_origin" size="{t!r}"/>\n')
            for j in (1, 2):
                for s, p in _closure_sites(design, geometry, j, closure):
                    w(f'{i4}<site name="platform_{s}" pos="{fmt(p)}" size="{t!r}"/>\n')
        else:
            w(_inertial(parts.bearing_inertials[k - 1], i4))
            w(f'{i4}<geom name="bearing_{K}" type="sphere" size="{2 * t!r}" '
              f'pos="{fmt(geometry.platform_radius * leg.v_p)}" rgba="{colors[k]}"/>\n')
            for s, p in _closure_sites(design, geometry, k, closure):
                w(f'{i4}<site name="bearing_{s}" pos="{fmt(p)}" size="{t!r}"/>\n')
        w(f"{i3}</body>\n{i2}</body>\n    </body>\n")
    w("  </worldbody>\n")
    w("  <contact>\n")
    for K in "BC":
        w(f'    <exclude body1="platform" body2="bearing_{K}"/>\n')
        w(f'    <exclude body1="platform" body2="distal_{K}"/>\n')
    w("  </contact>\n")
    w("  <equality>\n")
    for k in (1, 2):
        for s, _p in _closure_sites(design, geometry, k, closure):
            w(f'    <{closure} name="close_{s}" site1="platform_{s}" site2="bearing_{s}"/>\n')
    w("  </equality>\n")
    w("  <actuator>\n")
    for k, K in enumerate(LEGS):
        lim = design.limits.ranges[k] if design.limits else None
        extra = ""
        if torque_limit is not None:
            extra += f' forcerange="{fmt([-torque_limit, torque_limit])}"'
        if actuator == "position":
            if lim is not None and lim[0] < lim[1]:
                extra += f' ctrlrange="{fmt(lim)}"'
            w(f'    <position name="motor_{K}" joint="theta1{K}" kp="{kp!r}" kv="{kv!r}"'
              f"{extra}/>\n")
        else:
            if torque_limit is not None:
                extra += f' ctrlrange="{fmt([-torque_limit, torque_limit])}"'
            w(f'    <motor name="motor_{K}" joint="theta1{K}" gear="1"{extra}/>\n')
    w("  </actuator>\n")
    w("  <sensor>\n")
    for name in ALL_SENSORS:
        w(f'    <jointpos name="{name}" joint="{name}"/>\n')
    for name in ALL_SENSORS:
        w(f'    <jointvel name="d{name}" joint="{name}"/>\n')
    w('    <framequat name="platform_quat" objtype="body" objname="platform"/>\n')
    w("  </sensor>\n")
    R_home = default_home(design) if home is None else as_rotation(home, name="home")
    if R_home is not None:
        ik = inverse_kinematics(design, R_home)
        if bool(ik.ok):
            qpos = qpos_from_joints(ik.joints)
            ctrl = ik.theta1 if actuator == "position" else np.zeros(3)
            w(f'  <keyframe>\n    <key name="home" qpos="{fmt(qpos)}" ctrl="{fmt(ctrl)}"/>\n'
              "  </keyframe>\n")
        elif home is not None:
            raise InputError(f"Expected home as a reachable orientation, got one that is "
                             f"{ik.reason}")
    w("</mujoco>\n")
    return "".join(out)


def _closure_sites(design: Design, geometry: LinkGeometry, k: int, closure: str):
    """(name, position in {P}) of the closure sites of leg k (1 = B, 2 = C)."""
    K = LEGS[k]
    if closure == "weld":
        return [(K, np.zeros(3))]
    vp = design.platform_axes
    r = geometry.platform_radius
    return [(f"{K}0", r * vp[k]), (f"{K}1", r * vp[(k + 1) % 3])]


def compile_mjcf(xml: str) -> Any:
    """Compile MJCF text into a ``mujoco.MjModel`` (needs ``pip install spmkin[sim]``).

    Examples
    --------
    >>> import spmkin
    >>> model = compile_mjcf(to_mjcf(spmkin.Design.preset("haptic")))
    >>> model.njnt, model.neq, model.nu, model.nsensor
    (9, 2, 3, 19)
    """
    mujoco = require("mujoco")
    if not isinstance(xml, str):
        raise InputError(f"Expected xml as MJCF text (str), got {type(xml).__name__}")
    return mujoco.MjModel.from_xml_string(xml)


def load_mujoco(design: Design, **options) -> tuple[Any, Any]:
    """``(model, data)`` of :func:`to_mjcf` ``(design, **options)``, the data at the ``home``
    keyframe when there is one (needs ``spmkin[sim]``).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("agile_eye")
    >>> model, data = load_mujoco(d)
    >>> R = data.xmat[model.body("platform").id].reshape(3, 3)
    >>> bool(np.allclose(R, d.central_rotation(0.0), atol=1e-12))
    True
    """
    mujoco = require("mujoco")
    model = compile_mjcf(to_mjcf(design, **options))
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    return model, data
