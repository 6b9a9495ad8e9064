"""The optional dependencies of the export package: MuJoCo and yourdfpy (``spmkin[sim]``).

Writing MJCF or URDF text needs neither; compiling, simulating and loading do. A missing one
raises :class:`spmkin.extras.MissingDependencyError` (here also called
:data:`MissingExtraError`) naming the extra to install, through :func:`spmkin.extras.require`.

Examples
--------
>>> from spmkin.extras import EXTRA_OF
>>> EXTRA_OF["mujoco"], EXTRA_OF["yourdfpy"]
('sim', 'sim')
>>> require("json").__name__
'json'
"""

from __future__ import annotations

from ..extras import MissingDependencyError, require

#: The error of a missing optional module (the project's one type, under the export name).
MissingExtraError = MissingDependencyError

__all__ = ["MissingExtraError", "require"]
