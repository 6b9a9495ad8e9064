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

How it was measured (issue 13, on the project's 2-core machine, shared with other jobs: load
average about 7): each twin's public entry point (``inverse_kinematics``, ``IKSolution.theta2``,
``forward_kinematics``, ``forward_kinematics_redundant`` with theta3A, ``estimate`` with five
sensors) on one design (haptic), reachable poses, n = 64 ... 16384 (powers of two), the
threshold forced to 0 (parallel) and to infinity (serial), 5 repetitions of at least 3 calls,
two passes. The median of the repetitions was dominated by 10-40 ms stalls of the parallel
runs (a thread waiting for a core held by another process), so the figures are the best call
of both passes. Serial time / parallel time:

=============  =====  =====  =====  =====  =====  =====  =====
n                 64    128    256    512   1024   2048   4096
=============  =====  =====  =====  =====  =====  =====  =====
IK              0.85   1.10   1.31   1.24   1.83   1.78   1.91
passive IK      1.13   1.34   1.71   1.41   1.51   2.03   1.75
FK              0.95   1.01   0.87   4.08*  1.39   1.07   1.15
redundant FK    0.87   0.88   0.46   0.67   1.04   1.16   2.80
MLE solve       0.59   0.56   0.67   1.69   1.17   1.09   1.05
=============  =====  =====  =====  =====  =====  =====  =====

(* a stalled serial run.) At n = 8192 and 16384 even the best parallel call of
IK and passive IK stalled (ratios 0.1-0.9): those sizes are left out of the choice. Parallel
overtakes serial from n = 128 (IK), 64 (passive IK), 512 (FK), 1024 (redundant FK) and 512
(MLE solve). The one threshold, 512, costs each twin relative to its own best threshold
(mean over n = 64 ... 4096 of the time relative to the faster of the two; worst single n):
IK +5.9 % (n = 256: +31 %), passive IK +17 % (n = 256: +71 %, 0.03 ms), FK 0 %, redundant
FK +7.0 % (n = 512: +49 %, 0.3 ms), MLE solve 0 %. The thresholds it replaces (IK 2048, FK
512, redundant FK 4096, MLE 512; passive IK used IK's) cost IK +21 %, passive IK +30 % and
redundant FK +2.9 % by the same measure. Run on a quiet machine, the crossings may move.
"""

from __future__ import annotations

import os
import sys

from numba import njit, prange
from numba.core import event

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


__all__ = ["NOTICE", "PARALLEL_THRESHOLD", "dispatch", "inline_kernel", "install_notice",
           "kernel", "parallel_kernel", "prange"]



# ------------------------------------------------------------------ the compile notice
# One line on stderr the first time a process compiles a kernel (a cache miss), so that a new
# install's slow first call says what it is doing. numba fires its "numba:compile" event only
# when it compiles a function, not when it loads one from the on-disk cache, so a warm
# install prints nothing. At most once per process, and never when the environment variable
# SPMKIN_COMPILE_NOTICE is "0" (the test suite sets it, so that the command line's one-line
# error contract is checked on a cold cache too).
NOTICE = ("spmkin: compiling the numba kernels on their first use (once per install, then "
          "cached on disk; `spmkin warmup` compiles them ahead of time)")


class _FirstCompile(event.Listener):
    """Prints :data:`NOTICE` on the first compilation of the process (it stays registered:
    numba walks its listener list while notifying, which an unregister would disturb)."""

    said = False

    def on_start(self, ev):
        if not self.said:
            self.said = True
            if os.environ.get("SPMKIN_COMPILE_NOTICE", "1") != "0":
                print(NOTICE, file=sys.stderr, flush=True)

    def on_end(self, ev):
        pass


def install_notice() -> None:
    """Listen for the process's first compilation (idempotent; done when this module loads).

    Examples
    --------
    >>> install_notice(); install_notice()  # nothing changes
    """
    global _installed
    if not _installed:
        event.register("numba:compile", _FirstCompile())
        _installed = True


_installed = False


install_notice()
