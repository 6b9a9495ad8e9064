"""The optional dependencies of the export package: MuJoCo and yourdfpy (``spmkin[sim]``).

Writing MJCF or URDF text needs neither; compiling, simulating and loading do. A missing one
raises :class:`MissingExtraError` naming the extra to install.

Examples
--------
>>> require("math").pi > 3
True
"""

from __future__ import annotations

import importlib
from types import ModuleType

from ..errors import SpmkinError

#: The extra that provides each optional module.
EXTRAS = {"mujoco": "sim", "yourdfpy": "sim"}


class MissingExtraError(SpmkinError, ImportError):
    """An optional dependency is not installed; the message names the extra.

    Examples
    --------
    >>> try:
    ...     require("spmkin_no_such_module")
    ... except MissingExtraError as e:
    ...     print(str(e)[:78])
    Expected the optional module 'spmkin_no_such_module' (pip install spmkin[sim])
    """


def require(name: str) -> ModuleType:
    """Import the optional module ``name``, or raise :class:`MissingExtraError`.

    Examples
    --------
    >>> require("json").__name__
    'json'
    """
    try:
        return importlib.import_module(name)
    except ImportError as e:
        extra = EXTRAS.get(name, "sim")
        raise MissingExtraError(f"Expected the optional module {name!r} (pip install "
                                f"spmkin[{extra}]), got ImportError: {e}") from None
