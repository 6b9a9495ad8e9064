"""Export a design to simulators and robot description formats.

- :mod:`.frames`: the body frames (joint zero = the conventions' zero angle), link arcs and
  mass properties shared by the writers; the options :class:`LinkGeometry` and
  :class:`MassProperties`;
- :mod:`.mjcf`: :func:`to_mjcf`, a MuJoCo model with the loops closed by equality constraints;
- :mod:`.urdf`: :func:`to_urdf`, the open tree with its closure frames documented;
- :mod:`.deps`: the optional modules (``pip install spmkin[sim]``) and their typed error.

Writing the text needs no optional module; compiling (mujoco) and loading (yourdfpy) do.
"""

from .deps import MissingExtraError
from .frames import LinkGeometry, MassProperties
from .mjcf import (
    QPOS_ORDER,
    compile_mjcf,
    default_home,
    joints_from_qpos,
    load_mujoco,
    qpos_from_joints,
    to_mjcf,
)
from .urdf import load_urdf, to_urdf, urdf_forward

__all__ = [
    "LinkGeometry", "MassProperties", "MissingExtraError", "QPOS_ORDER", "compile_mjcf",
    "default_home", "joints_from_qpos", "load_mujoco", "load_urdf", "qpos_from_joints",
    "to_mjcf", "to_urdf", "urdf_forward",
]
