"""The one jit policy of spmkin's kernels, and the one serial/parallel switch.

Every compiled function of spmkin is decorated with one of:

* :func:`kernel`: a compiled function (``njit(cache=True, error_model="numpy")``),
* :func:`inline_kernel`: a small helper inlined into its callers (``inline="always"``),
* :func:`parallel_kernel`: a batch loop over ``prange`` (``parallel=True``).

One error model for all: ``"numpy"`` (a division by zero gives inf or NaN, as in numpy, and
no kernel pays for a zero check per division); the kernels test their denominators where a
zero means something (a degenerate axis, a singular system) and report it as a status.
``cache=True`` everywhere: the machine code is kept next to the sources, and nothing compiles
at import (the decorators are lazy, without signatures).

A batch runs serially below :data:`PARALLEL_THRESHOLD` samples and on all cores from there
(:func:`dispatch`); one threshold for every serial/parallel twin (IK, passive IK, FK,
redundant FK, MLE solve).

How it was measured (the 2-core machine of the project, shared): each twin's public entry
point timed with the threshold forced to 0 (parallel) and to infinity (serial), n = 64 ...
16384 (powers of two), the best of at least 3 calls per repetition, the median of 5
repetitions (script: the lead's report of issue 13). Serial / parallel time ratio:

MEASUREMENTS

The twins cross at n = CROSSINGS; the one threshold THRESHOLD costs each twin at most COSTS
relative to its own best threshold (the largest slowdown at any n of the grid).
"""

from __future__ import annotations

from numba import njit, prange

#: Batches of at least this many samples run on all cores (see the module docstring).
PARALLEL_THRESHOLD = 512


def kernel(fn):
    """A compiled function under the policy: ``njit(cache=True, error_model="numpy")``.

    Examples
    --------
    >>> from spmkin._kernels.closure import closure_residual
    >>> closure_residual.targetoptions["error_model"]
    'numpy'
    """
    return njit(cache=True, error_model="numpy")(fn)


def inline_kernel(fn):
    """A small compiled helper, inlined into every kernel that calls it.

    Examples
    --------
    >>> from spmkin._kernels.vec3 import dot
    >>> dot(1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    32.0
    """
    return njit(cache=True, inline="always", error_model="numpy")(fn)


def parallel_kernel(fn):
    """A compiled batch loop whose ``prange`` runs on all cores.

    Examples
    --------
    >>> from spmkin._kernels.inverse import ik_parallel
    >>> ik_parallel.targetoptions["parallel"]
    True
    """
    return njit(cache=True, parallel=True, error_model="numpy")(fn)


def dispatch(n: int, serial, parallel):
    """The serial twin of a kernel for fewer than :data:`PARALLEL_THRESHOLD` samples, else the
    parallel one.

    Examples
    --------
    >>> dispatch(10, "serial", "parallel"), dispatch(10**6, "serial", "parallel")
    ('serial', 'parallel')
    """
    return parallel if n >= PARALLEL_THRESHOLD else serial


__all__ = ["PARALLEL_THRESHOLD", "dispatch", "inline_kernel", "kernel", "parallel_kernel",
           "prange"]
