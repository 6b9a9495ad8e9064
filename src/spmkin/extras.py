"""The optional dependencies: which extra of ``pip install spmkin[EXTRA]`` brings which package,
and one clear error when a feature's package is missing.

The kinematics (IK, FK, the closed forms, the estimator, the tracker, statics) need only the
core dependencies: numpy, scipy, numba and tomli-w (tbb on x86-64). Drawing, the studies and
the report, sweeps, physics export and ROS 2 logs each need more; their modules import those
packages where they are used, and a missing one is reported by :func:`missing` (the command
line turns it into one line and exit code 2).

Examples
--------
>>> EXTRA_OF["matplotlib"]
'plot'
>>> str(missing(ModuleNotFoundError("No module named 'pyarrow'", name="pyarrow")))
"this needs the optional package 'pyarrow': pip install 'spmkin[sweep]' (or 'spmkin[all]')"
"""

from __future__ import annotations

import importlib

from .errors import SpmkinError

#: top-level package -> the extra that installs it
EXTRA_OF = {
    "matplotlib": "plot",
    "tqdm": "studies",
    "dask": "sweep",
    "distributed": "sweep",
    "pyarrow": "sweep",
    "mujoco": "sim",
    "yourdfpy": "sim",
    "mcap": "ros",
    "mcap_ros2": "ros",
}


class MissingDependencyError(SpmkinError, ImportError):
    """An optional package that a feature needs is not installed (names the extra)."""


def missing(exc: ModuleNotFoundError) -> MissingDependencyError | None:
    """The :class:`MissingDependencyError` for ``exc`` if it is an optional package's, else None.

    Examples
    --------
    >>> missing(ModuleNotFoundError("No module named 'nothing'", name="nothing")) is None
    True
    """
    top = (exc.name or "").split(".")[0]
    extra = EXTRA_OF.get(top)
    if extra is None:
        return None
    return MissingDependencyError(f"this needs the optional package {top!r}: pip install "
                                  f"'spmkin[{extra}]' (or 'spmkin[all]')")


def require(module: str):
    """Import ``module``, or raise :class:`MissingDependencyError` naming its extra.

    Examples
    --------
    >>> require("numpy").__name__
    'numpy'
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        err = missing(exc)
        if err is None:
            raise
        raise err from None


__all__ = ["EXTRA_OF", "MissingDependencyError", "missing", "require"]
