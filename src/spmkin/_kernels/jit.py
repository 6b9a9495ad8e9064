"""The one jit policy of spmkin's kernels, and the one serial/parallel switch.

Every compiled function of spmkin is decorated with one of:

* :func:`kernel`: a compiled function (``njit(cache=True, error_model="numpy")``),
* :func:`inline_kernel`: a small helper inlined into its callers (``inline="always"``),
* :func:`chunk_kernel`: a batch loop over the samples ``lo`` to ``hi - 1`` that releases the
  GIL (``nogil=True``); its serial twin calls it once (:func:`run_serial`), its parallel twin
  on contiguous ranges in :data:`THREADS` threads (:func:`run_parallel`),
* :func:`parallel_kernel`: a batch loop over ``prange`` (``parallel=True``; no batch uses it
  now, see below).

Each is a :class:`Kernel`: numba's dispatcher, except that a call from another kernel is
compiled for the argument types without their values (numba typed a constant ``0`` or
``True`` as a literal and compiled the callee, and its callees, once per constant).

Cold start (issue 20). numba compiles every kernel of a call tree on the first call and
re-optimises, at each level, the machine code of everything below it; a ``prange`` twin
compiled the whole tree a second time (and its parfor lowering typed the loop index as
unsigned, a third specialisation of the per-sample kernel). The twins now share one compiled
chunk loop; the Python-level entries pass their inputs through :func:`canonical`
(C-contiguous, writable) so that each chunk kernel has one signature. CPU seconds of each
warm-up group's first call with an empty cache (the project's 2-core machine shared with
four other sessions, load average 5-9; CPU time, as the wall time doubled or trebled with
the load): inverse 16-20 -> 9-10, forward (with its IK) 35 -> 21-22, redundant 15 -> 10-13,
estimate 105 -> 57-58, tracker 96 -> 70. The results are unchanged bit for bit (IK, FK,
redundant FK, four- and five-sensor estimates on two presets). The serial throughput is
unchanged within the noise (CPU time per sample: IK, redundant FK equal, FK +8 % from the
allocations removed per sample, MLE 3 % slower). Forced inlining stays: without it
(every ``inline_kernel`` a plain ``kernel``, left to LLVM) the estimate group compiled in 57
CPU seconds instead of 58, and the serial rates fell by 2 % (IK), 11 % (redundant FK), 12 %
(FK) and 6 % (MLE). Issue 20 (compile CPU seconds of the estimate's first call, empty cache):
the LLVM level is not where the time goes (``NUMBA_OPT=1`` 46.1 against 49.1 at the default
3), so the policy keeps 3; numba's IR inlining costs more to compile than a plain kernel
that LLVM inlines, helper by helper (``_normalised_closure`` of the FK polish: 1.4 s less as a
plain kernel, no slower; ``horner`` as a plain kernel: slower both ways), so the choice is
made per helper with measurements (:mod:`spmkin._kernels.forward`).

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

The threading layer (fork safety)
---------------------------------
The batch twins run on Python threads (:func:`run_parallel`, a pool re-created in a forked
child), not on numba's layer; the layer below matters for :func:`parallel_kernel` only.
Their batch rates against the ``prange`` twins on TBB they replace (two runs each,
interleaved, best of 3-5 calls, load average 10 on the 2 cores): IK 0.85-0.92x, redundant
FK 1.02-1.05x, FK 1.05-1.06x, MLE 0.88-0.98x (100 000 samples for IK and redundant FK, 10 000
for FK and MLE).
numba's default layer on Linux is GNU OpenMP when TBB is missing, and GNU OpenMP aborts a
``fork()``ed child that runs a parallel region after its parent has run one ("fork() called
from a process already using GNU OpenMP"): a web server's or a multiprocessing pool's worker
was killed by the first solver call. spmkin therefore chooses the layer itself, once, at
import (:data:`THREADING_LAYER`):

* ``tbb`` (Intel TBB, the ``tbb`` package from PyPI, a core dependency on x86-64): fork safe
  and thread safe. The PyPI wheel installs ``libtbb.so.12`` in ``<prefix>/lib``, where
  numba's ``tbbpool`` extension (which has no run path) does not look: it is loaded first,
  globally, by :func:`_load_tbb`.
* ``workqueue`` (numba's own, always there) where TBB cannot be loaded: fork safe, but not
  safe when two threads launch parallel kernels at once (numba then stops the process).

A user's own ``NUMBA_THREADING_LAYER`` is respected. The choice must precede numba's first
parallel launch in the process: importing numba and running a parallel kernel before
importing spmkin keeps the layer numba chose then.

Cost, measured on the project's 2-core machine (shared, load average about 8): the parallel
batch throughput of ``inverse_kinematics`` (2e5 haptic poses within about 15 deg of the
central position, best of 7 calls) and ``forward_kinematics`` (5e4 of their theta1, best of
3), each layer in its own subprocess, the three layers interleaved, three rounds in one run
(best / median of the rounds, samples per second):

=========  =================  =================
layer      IK                 FK
=========  =================  =================
omp        5.6e5 / 5.3e5      2.1e4 / 1.7e4
tbb        8.0e5 / 7.0e5      1.9e4 / 1.6e4
workqueue  6.6e5 / 4.9e5      1.4e4 / 1.2e4
=========  =================  =================

tbb costs nothing measurable against GNU OpenMP (within the load's noise, which is larger
than any difference); workqueue is the slowest by 20-30 %, the fallback only.
"""

from __future__ import annotations

import ctypes
import os
import sys
import threading

import numba
import numpy as np
from numba import prange
from numba.core import event, types
from numba.core.registry import CPUDispatcher


def _load_tbb() -> bool:
    """Make numba's TBB layer loadable: load the PyPI wheel's ``libtbb`` globally if numba's
    ``tbbpool`` does not find it by itself. True when ``tbbpool`` imports."""
    try:
        from numba.np.ufunc import tbbpool  # type: ignore[attr-defined]  # noqa: F401
        return True
    except ImportError:
        pass
    names = {"linux": "libtbb.so.12", "darwin": "libtbb.12.dylib"}
    name = names.get(sys.platform)
    if name is None:
        return False
    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix)):
        path = os.path.join(prefix, "lib", name)
        if os.path.exists(path):
            try:
                ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
                from numba.np.ufunc import tbbpool  # type: ignore[attr-defined]  # noqa: F401, F811
                return True
            except (ImportError, OSError):
                return False
    return False


def _choose_threading_layer() -> str:
    have_tbb = _load_tbb()  # also for a user who asks for tbb by name
    chosen = os.environ.get("NUMBA_THREADING_LAYER", "").strip().lower()
    if chosen:
        return chosen  # the user's choice
    layer = "tbb" if have_tbb else "workqueue"
    numba.config.THREADING_LAYER = layer  # type: ignore[attr-defined]
    return layer


#: The numba threading layer spmkin selected ("tbb", else "workqueue"; or the user's own
#: ``NUMBA_THREADING_LAYER``): fork safe (see the module docstring).
THREADING_LAYER = _choose_threading_layer()

#: Batches of at least this many samples run on all cores (see the module docstring).
PARALLEL_THRESHOLD = 512


class Kernel(CPUDispatcher):
    """numba's CPU dispatcher, but a call from another kernel is compiled for the types of its
    arguments without their values: numba types a constant argument (``0``, ``True``) as a
    literal and compiled a separate specialisation of the callee for each one (and, down the
    call tree, of everything it calls); every kernel here gets one specialisation per
    argument types instead (the cold start of the tracker compiled 136 functions, of which
    ``_finish`` five times).

    Examples
    --------
    >>> from spmkin._kernels.forward import fk_sample
    >>> isinstance(fk_sample, Kernel)
    True
    """

    def get_call_template(self, args, kws):
        args = tuple(types.unliteral(a) for a in args)
        kws = {k: types.unliteral(v) for k, v in kws.items()}
        return super().get_call_template(args, kws)


#: The sources whose code or constants the compiled kernels hold: every kernel module, the
#: stream's compiled CSV code and the status codes they return (see :func:`source_digest`).
KERNEL_SOURCES = ("_kernels/*.py", "stream/_compiled.py", "status.py")

_DIGEST: str | None = None


def source_digest(root=None) -> str:
    """A digest of every file of :data:`KERNEL_SOURCES` below ``root`` (default: this
    installation's package), part of each cached kernel's stamp.

    numba keys a cached function by its own file's modification time and size only. A kernel
    compiles its callees into itself, so a cached kernel whose file did not change but whose
    callee's file did (a ``git pull`` on an editable install) was loaded stale: machine code
    built against the callee's old arguments, which crashed the process. With the digest in
    the stamp, a change to any kernel source recompiles every kernel.

    Examples
    --------
    >>> len(source_digest())
    40
    """
    global _DIGEST
    if root is None and _DIGEST is not None:
        return _DIGEST
    import hashlib
    from pathlib import Path

    base = Path(__file__).resolve().parents[1] if root is None else Path(root)
    h = hashlib.sha1()
    for pattern in KERNEL_SOURCES:
        for path in sorted(base.glob(pattern)):
            h.update(path.relative_to(base).as_posix().encode())
            h.update(path.read_bytes())
    digest = h.hexdigest()
    if root is None:
        _DIGEST = digest
    return digest


def _compiled(fn, **options):
    """A cached :class:`Kernel` of fn with the one error model and ``options``; its cache
    entries are valid for this :func:`source_digest` only."""
    disp = Kernel(py_func=fn, locals={},
                  targetoptions={"nopython": True, "boundscheck": None,
                                 "error_model": "numpy", **options})
    disp.enable_caching()
    cache_file = disp._cache._cache_file
    cache_file._source_stamp = (cache_file._source_stamp, source_digest())
    return disp


def kernel(fn):
    """A compiled function under the policy: ``njit(cache=True, error_model="numpy")``.

    Examples
    --------
    >>> from spmkin._kernels.closure import closure_residual
    >>> closure_residual.targetoptions["error_model"]
    'numpy'
    """
    return _compiled(fn)


def inline_kernel(fn):
    """A small compiled helper, inlined into every kernel that calls it.

    Examples
    --------
    >>> from spmkin._kernels.vec3 import dot
    >>> dot(1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    32.0
    """
    return _compiled(fn, inline="always")


def parallel_kernel(fn):
    """A compiled batch loop whose ``prange`` runs on all cores (numba's threading layer).

    Examples
    --------
    >>> parallel_kernel(lambda x: x).targetoptions["parallel"]  # doctest: +SKIP
    True
    """
    return _compiled(fn, parallel=True)


def chunk_kernel(fn):
    """A compiled batch loop over the samples ``lo`` to ``hi - 1`` (its last two arguments) that
    releases the GIL (``nogil=True``): its serial and parallel twins (:func:`run_serial`,
    :func:`run_parallel`) call this one compiled function, so a batch kernel compiles once.

    Examples
    --------
    >>> from spmkin._kernels.inverse import ik_chunk
    >>> ik_chunk.targetoptions["nogil"]
    True
    """
    return _compiled(fn, nogil=True)


def canonical(a):
    """``a`` as a C-contiguous, writable array of its own dtype (a copy only when it is not):
    numba compiles a kernel once per argument type, and layout and read-only are part of it,
    so every batch entry passes its inputs through this and each chunk kernel has one
    signature however the caller's arrays were made.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.zeros((4, 3))
    >>> canonical(x) is x
    True
    >>> x.flags.writeable = False
    >>> canonical(x).flags.writeable, canonical(x[:, :2]).flags.c_contiguous
    (True, True)
    """
    if not isinstance(a, np.ndarray) or (a.flags.c_contiguous and a.flags.writeable):
        return a
    return a.copy(order="C")  # a C-contiguous writable copy (np.require: 7x slower)


def _sum(results) -> int | None:
    total = None
    for r in results:
        if r is not None:
            total = r if total is None else total + r
    return total


def run_serial(chunk, n: int, args: tuple):
    """``chunk(*args, 0, n)``: the whole batch in this thread.

    Examples
    --------
    >>> run_serial(lambda lo, hi: hi - lo, 7, ())
    7
    """
    return chunk(*args, 0, n)


#: A range of a parallel batch has at least this many samples (MIN_CHUNK_HEAVY for the
#: kernels of some 10 us or more per sample: FK, MLE).
MIN_CHUNK = 64
MIN_CHUNK_HEAVY = 16


def run_parallel(chunk, n: int, args: tuple, heavy: bool = False):
    """``chunk(*args, lo, hi)`` over ranges covering [0, n), on :data:`THREADS` threads at once
    (the calling one included); the sum of the returns (None when the chunk returns nothing).

    The compiled loop releases the GIL, so the threads run on every core; the ranges are
    contiguous and each sample is computed by the same code as in the serial twin, so the
    result is the serial one bit for bit. Up to 4 ranges per thread balance a machine shared
    with other processes (a stalled thread leaves its ranges to the others).

    Examples
    --------
    >>> run_parallel(lambda lo, hi: hi - lo, 1000, ())
    1000
    """
    workers = THREADS
    min_chunk = MIN_CHUNK_HEAVY if heavy else MIN_CHUNK
    pieces = max(1, min(4 * workers, n // max(1, min_chunk)))
    if workers <= 1 or pieces <= 1:
        return chunk(*args, 0, n)
    bounds = [n * i // pieces for i in range(pieces + 1)]
    results: list = [None] * pieces
    todo = iter(range(pieces))  # shared: each thread takes the next range until none is left
    lock = threading.Lock()

    def work():
        while True:
            with lock:
                i = next(todo, None)
            if i is None:
                return
            results[i] = chunk(*args, bounds[i], bounds[i + 1])

    pool = _pool()
    helpers = [pool.submit(work) for _ in range(min(workers, pieces) - 1)]
    work()  # the calling thread takes its share too
    for h in helpers:
        h.result()
    return _sum(results)


#: Threads of a parallel batch (numba's thread count: ``NUMBA_NUM_THREADS``, else the cores).
THREADS = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]

_POOL = None


def _pool():
    """The process's worker threads (created on first use, again in a forked child)."""
    global _POOL
    if _POOL is None:
        import concurrent.futures

        _POOL = concurrent.futures.ThreadPoolExecutor(max(1, THREADS - 1),
                                                      thread_name_prefix="spmkin")
    return _POOL


def _forget_pool() -> None:
    global _POOL
    _POOL = None  # a forked child has none of its parent's threads


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def dispatch(n: int, serial, parallel):
    """The serial twin of a kernel for fewer than :data:`PARALLEL_THRESHOLD` samples, else the
    parallel one.

    Examples
    --------
    >>> dispatch(10, "serial", "parallel"), dispatch(10**6, "serial", "parallel")
    ('serial', 'parallel')
    """
    return parallel if n >= PARALLEL_THRESHOLD else serial


__all__ = ["KERNEL_SOURCES", "Kernel", "MIN_CHUNK", "MIN_CHUNK_HEAVY", "NOTICE",
           "PARALLEL_THRESHOLD", "THREADING_LAYER", "THREADS", "canonical", "chunk_kernel",
           "dispatch", "inline_kernel", "install_notice", "kernel", "parallel_kernel", "prange",
           "run_parallel", "run_serial", "source_digest"]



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
