"""URDF of any spmkin design: the open tree, with the loop closures documented as frames.

URDF describes trees only. The tree is the one of :mod:`spmkin.export.mjcf`: leg A through the
platform (``base_link -> proximal_A -> distal_A -> platform``) and legs B and C as open chains
ending in ``bearing_B`` and ``bearing_C``, whose frames are {P} when their loops are closed.
Frames and axes: :mod:`spmkin.export.frames`; every joint's zero is the conventions' zero angle,
so a joint value of ``thetaXK`` is spmkin's joint angle thetaXK.

**Closure, as PlaCo writes it.** Each loop K = B, C has a pair of frames (fixed joints, no
mass): ``closing_K_1`` on the platform and ``closing_K_2`` on the bearing of leg K, both at O
with the orientation {P}. The closed mechanism is the tree plus the constraint *the frames
closing_K_1 and closing_K_2 coincide* (three rotations; their origins coincide always). A
solver such as PlaCo closes the loop with a frame (or relative-orientation) task between each
pair; the file says so in a comment.

Joints without a limit in the design are ``continuous``; limited ones ``revolute`` with the
design's range (a range that wraps through pi becomes ``(lo, hi + 2 pi)``) and the ``effort``
and ``velocity`` given as options. Rotations are written as URDF's fixed-axis roll-pitch-yaw
(``R = Rz(yaw) Ry(pitch) Rx(roll)``) to 17 significant digits.

Examples
--------
>>> import spmkin
>>> text = to_urdf(spmkin.Design.preset("haptic"))
>>> text.count('type="continuous"'), text.count('<link name="closing_'), text.count("<inertial>")
(9, 4, 9)
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ..design import Design
from ..errors import InputError
from ..rotations import as_real_array, require_finite
from ..sensors import ALL_SENSORS
from .deps import require
from .frames import (
    LEGS,
    Inertial,
    LinkGeometry,
    MassProperties,
    check_design,
    fmt,
    model_parts,
    positive,
)


def _rpy(R: np.ndarray) -> str:
    # at pitch = +-90 deg scipy warns of gimbal lock and sets one angle to zero: the angles
    # still rebuild R (the URDF tests check the frames to 1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return fmt(Rotation.from_matrix(R).as_euler("xyz"))


def _inertial(ine: Inertial) -> str:
    i = ine.inertia
    return (f'    <inertial>\n      <origin xyz="{fmt(ine.com)}" rpy="0 0 0"/>\n'
            f'      <mass value="{fmt([ine.mass])}"/>\n'
            f'      <inertia ixx="{float(i[0, 0])!r}" ixy="{float(i[0, 1])!r}" '
            f'ixz="{float(i[0, 2])!r}" iyy="{float(i[1, 1])!r}" iyz="{float(i[1, 2])!r}" '
            f'izz="{float(i[2, 2])!r}"/>\n    </inertial>\n')


def _cylinders(points: np.ndarray, radius: float, material: str) -> str:
    out = []
    for i in range(len(points) - 1):
        a, b = points[i], points[i + 1]
        d = b - a
        length = float(np.linalg.norm(d))
        if length < 1e-12:
            continue
        z = d / length
        # a rotation taking e_z to z
        R = Rotation.align_vectors([z], [[0.0, 0.0, 1.0]])[0].as_matrix()
        out.append(f'    <visual>\n      <origin xyz="{fmt((a + b) / 2)}" rpy="{_rpy(R)}"/>\n'
                   f'      <geometry><cylinder radius="{radius!r}" length="{length!r}"/>'
                   f'</geometry>\n      <material name="{material}"/>\n    </visual>\n')
    return "".join(out)


def _joint(design: Design, name: str, parent: str, child: str, R: np.ndarray,
           axis: np.ndarray, effort: float, velocity: float) -> str:
    limits = design.limits.ranges[ALL_SENSORS.index(name)] if design.limits else None
    kind = "continuous" if limits is None else "revolute"
    text = (f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n    <origin xyz="0 0 0" rpy="{_rpy(R)}"/>\n'
            f'    <axis xyz="{fmt(axis)}"/>\n')
    if limits is not None:
        lo, hi = limits
        if lo > hi:
            hi += 2 * math.pi
        text += (f'    <limit lower="{lo!r}" upper="{hi!r}" effort="{effort!r}" '
                 f'velocity="{velocity!r}"/>\n')
    return text + "  </joint>\n"


def _fixed(name: str, parent: str, child: str) -> str:
    return (f'  <joint name="{name}" type="fixed">\n    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>\n'
            "  </joint>\n")


def to_urdf(design: Design, *, geometry: LinkGeometry | None = None,
            masses: MassProperties | None = None, effort: float = 10.0,
            velocity: float = 10.0) -> str:
    """The URDF text of ``design``: the open tree and the closure frames (module docstring).

    Parameters
    ----------
    design : Design
    geometry, masses : LinkGeometry, MassProperties, optional
        Arc radii (m) and masses (kg), with the documented defaults.
    effort, velocity : float
        The ``<limit>`` effort (N m) and velocity (rad/s) of limited joints.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic").with_limits({"theta1A": (-1.0, 2.0)})
    >>> text = to_urdf(d)
    >>> '<limit lower="-1.0" upper="2.0"' in text
    True
    >>> to_urdf(d, effort=-1)
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected effort finite and > 0, got -1
    """
    check_design(design)
    positive(effort, "effort")
    positive(velocity, "velocity")
    parts = model_parts(design, geometry, masses)
    legs, geo = parts.legs, parts.geo
    t = parts.geometry.thickness
    out: list[str] = []
    w = out.append
    w('<?xml version="1.0"?>\n')
    w(f'<robot name="spmkin_{design.name}">\n')
    w("  <!-- Exported by spmkin.export.to_urdf (docs/CONVENTIONS.md). A closed mechanism:\n"
      "       this tree is leg A through the platform, legs B and C open chains.\n"
      "       LOOP CLOSURES (not expressible in URDF): for K = B and C, the frames\n"
      "       closing_K_1 (on platform) and closing_K_2 (on bearing_K) must coincide\n"
      "       (same orientation; their origins are both the centre of rotation).\n"
      "       Joint value thetaXK = spmkin's joint angle thetaXK (rad); zero = the\n"
      "       conventions' zero angle.\n")
    for line in design.summary().splitlines():
        w(f"       {line.replace('--', '- -')}\n")
    w("  -->\n")
    for k, name in enumerate(("red", "green", "blue")):
        rgba = ("0.85 0.3 0.25 1", "0.3 0.65 0.3 1", "0.25 0.45 0.85 1")[k]
        w(f'  <material name="{name}"><color rgba="{rgba}"/></material>\n')
    w('  <material name="yellow"><color rgba="0.7 0.7 0.2 1"/></material>\n')
    w('  <link name="base_link"/>\n')
    eye = np.eye(3)
    for k, (leg, lg) in enumerate(zip(legs, geo, strict=True)):
        K = LEGS[k]
        color = ("red", "green", "blue")[k]
        w(f'  <link name="proximal_{K}">\n{_inertial(lg.proximal_inertial)}'
          f"{_cylinders(lg.proximal, t, color)}  </link>\n")
        w(_joint(design, f"theta1{K}", "base_link", f"proximal_{K}", eye, leg.u, effort,
                 velocity))
        w(f'  <link name="distal_{K}">\n{_inertial(lg.distal_inertial)}'
          f"{_cylinders(lg.distal, t, color)}  </link>\n")
        w(_joint(design, f"theta2{K}", f"proximal_{K}", f"distal_{K}", eye, leg.w0, effort,
                 velocity))
        if k == 0:
            visuals = "".join(_cylinders(p, t, "yellow")
                              for p in parts.platform_arcs)
            w(f'  <link name="platform">\n'
              f"{_inertial(parts.platform_inertial)}{visuals}  </link>\n")
            end = "platform"
        else:
            end = f"bearing_{K}"
            w(f'  <link name="{end}">\n{_inertial(parts.bearing_inertials[k - 1])}  </link>\n')
        w(_joint(design, f"theta3{K}", f"distal_{K}", end, leg.q_end, leg.v_p, effort,
                 velocity))
    for K in "BC":
        w(f'  <link name="closing_{K}_1"/>\n')
        w(_fixed(f"closing_{K}_1_fixed", "platform", f"closing_{K}_1"))
        w(f'  <link name="closing_{K}_2"/>\n')
        w(_fixed(f"closing_{K}_2_fixed", f"bearing_{K}", f"closing_{K}_2"))
    w("</robot>\n")
    return "".join(out)


def load_urdf(text: str) -> Any:
    """A ``yourdfpy.URDF`` from URDF text (needs ``pip install spmkin[sim]``).

    Examples
    --------
    >>> import spmkin
    >>> robot = load_urdf(to_urdf(spmkin.Design.preset("orbita3d")))
    >>> len(robot.actuated_joint_names)
    9
    """
    yourdfpy = require("yourdfpy")
    if not isinstance(text, str):
        raise InputError(f"Expected text as URDF (str), got {type(text).__name__}")
    import io

    return yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True,
                              load_meshes=False, build_collision_scene_graph=False)


def urdf_forward(robot: Any, joints, frame: str = "platform") -> np.ndarray:
    """The orientation (3, 3) of ``frame`` in ``base_link`` by the URDF's own forward
    kinematics (yourdfpy) at spmkin's nine joint angles (ALL_SENSORS order, rad).

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> R = d.central_rotation(np.radians(30))
    >>> joints = spmkin.inverse_kinematics(d, R).joints
    >>> robot = load_urdf(to_urdf(d))
    >>> [bool(np.allclose(urdf_forward(robot, joints, f), R, atol=1e-12))
    ...  for f in ("platform", "closing_B_2", "closing_C_2")]
    [True, True, True]
    """
    j = as_real_array(joints, "joints")
    if j.shape != (9,):
        raise InputError(f"Expected joints of shape (9,), got shape {j.shape}")
    require_finite(j, "joints")
    robot.update_cfg({name: float(j[i]) for i, name in enumerate(ALL_SENSORS)})
    return np.asarray(robot.get_transform(frame, "base_link"))[:3, :3].copy()
