"""Compile every kernel ahead of time, on every core, and measure what a cold start costs.

spmkin's kernels are compiled by numba on their first use and cached on disk next to the
sources (``cache=True``, :mod:`spmkin._kernels.jit`); a new install pays for the compilation
once, on the first call of each solver. :func:`warmup` pays it up front: it calls every
solver's public entry point, one sample and one parallel batch each, in ``jobs`` fresh worker
processes at once (numba compiles in one thread per process, so two workers use the two cores
of a small machine), and returns the seconds each group took. Two workers may compile a
shared kernel twice (each writes the same cache entry; numba writes it atomically), which
costs CPU but not wall time.

:func:`cold_start` measures, in a fresh subprocess per solver with an empty cache
(``NUMBA_CACHE_DIR`` set to a new folder), the first call of each solver alone: the time a new
user waits for one answer.

Examples
--------
>>> sorted(GROUPS)
['estimate', 'forward', 'inverse', 'redundant', 'tracker']
"""

from __future__ import annotations

import concurrent.futures as futures
import multiprocessing
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

#: solver groups, each a function of this module run by a worker (heaviest first)
GROUPS = ("estimate", "tracker", "forward", "redundant", "inverse")

#: a batch this large runs on the parallel twin of each kernel (jit.PARALLEL_THRESHOLD is 512)
BATCH = 600


def _poses(n: int, seed: int = 0):
    """n reachable poses of haptic (drawn from a box of Euler angles, the unreachable ones
    left out: the solvers refuse NaN inputs)."""
    from .design import Design
    from .inverse import inverse_kinematics
    from .rotations import rotation_from_euler

    design = Design.preset("haptic")
    rng = np.random.default_rng(seed)
    m = 4 * n
    e = np.column_stack([rng.uniform(120, 150, m), rng.uniform(40, 65, m),
                         rng.uniform(20, 40, m)])
    R = rotation_from_euler(*np.radians(e).T)
    R = R[inverse_kinematics(design, R).ok][:n]
    if len(R) < n:
        raise RuntimeError(f"warm-up: only {len(R)} of {m} poses reachable, expected {n}")
    return design, R


def _inverse() -> None:
    from .inverse import inverse_kinematics
    from .jacobians import dexterity, velocity_analysis

    design, R = _poses(BATCH)
    for r in (R[0], R):
        sol = inverse_kinematics(design, r)
        _ = sol.theta2, sol.theta3, sol.readings()
        velocity_analysis(design, r)
        dexterity(design, r)


def _forward() -> None:
    from .forward import forward_kinematics
    from .inverse import inverse_kinematics

    design, R = _poses(BATCH)
    t1 = inverse_kinematics(design, R).theta1
    forward_kinematics(design, t1[0])
    forward_kinematics(design, t1)


def _redundant() -> None:
    from .inverse import inverse_kinematics
    from .redundant import forward_kinematics_redundant
    from .sensors import PASSIVE

    design, R = _poses(BATCH)
    ik = inverse_kinematics(design, R)
    joints = np.concatenate([ik.theta2, ik.theta3], axis=-1)
    for k, sensor in enumerate(PASSIVE):
        forward_kinematics_redundant(design, ik.theta1[0], sensor, joints[0, k])
        forward_kinematics_redundant(design, ik.theta1, sensor, joints[:, k])


def _readings(n: int):
    from .inverse import inverse_kinematics

    design, R = _poses(n)
    return design, R, inverse_kinematics(design, R).readings()


def _estimate() -> None:
    from .fusion.bound import crb
    from .fusion.mle import estimate

    design, R, z = _readings(BATCH)
    sigma = np.radians(0.04)
    for sensors in (("theta1A", "theta1B", "theta1C"),
                    ("theta1A", "theta1B", "theta1C", "theta3A"),
                    ("theta1A", "theta1B", "theta1C", "theta2A", "theta3A")):
        estimate(design, {s: z[s][0] for s in sensors}, sigma)
        estimate(design, {s: z[s] for s in sensors}, sigma)
        crb(design, R[0], sensors, sigma)


def _tracker() -> None:
    from .fusion.tracker import Tracker

    design, R, z = _readings(64)
    sigma = np.radians(0.04)
    for sensors in (("theta1A", "theta1B", "theta1C"),
                    ("theta1A", "theta1B", "theta1C", "theta3A"),
                    ("theta1A", "theta1B", "theta1C", "theta2A", "theta3A")):
        tracker = Tracker(design, sensors, sigma, initial=R[0])
        tracker.update({s: z[s][0] for s in sensors})
        tracker.reset(R[0])
        tracker.run({s: z[s] for s in sensors})


_RUN = {"inverse": _inverse, "forward": _forward, "redundant": _redundant,
        "estimate": _estimate, "tracker": _tracker}


def run_group(name: str) -> float:
    """Compile one group's kernels in this process; the seconds it took.

    Examples
    --------
    >>> run_group("inverse") >= 0  # warm: milliseconds
    True
    """
    if name not in _RUN:
        from .errors import InputError

        raise InputError(f"Expected a warm-up group among {', '.join(GROUPS)}, got {name!r}")
    start = time.perf_counter()
    _RUN[name]()
    return time.perf_counter() - start


def warmup(jobs: int | None = None, groups=GROUPS, progress=None) -> dict[str, float]:
    """Compile the kernels of ``groups`` in ``jobs`` fresh worker processes at once.

    Parameters
    ----------
    jobs : int, optional
        Worker processes (default: the number of cores, at most the number of groups).
    groups : sequence of str
        Among :data:`GROUPS`.
    progress : callable, optional
        Called with ``(group, seconds)`` as each group finishes.

    Returns
    -------
    dict
        Seconds per group (in the worker) and ``"total"`` (wall time).

    Examples
    --------
    >>> t = warmup(jobs=1, groups=("inverse",))  # doctest: +SKIP
    >>> sorted(t)  # doctest: +SKIP
    ['inverse', 'total']
    """
    groups = tuple(groups)
    for g in groups:
        if g not in _RUN:
            from .errors import InputError

            raise InputError(f"Expected warm-up groups among {', '.join(GROUPS)}, got {g!r}")
    n = jobs if jobs is not None else (os.cpu_count() or 1)
    if not (isinstance(n, int) and n >= 1):
        from .errors import InputError

        raise InputError(f"Expected jobs as a positive integer, got {jobs!r}")
    n = min(n, len(groups)) or 1
    start = time.perf_counter()
    out: dict[str, float] = {}
    # fresh interpreters ("spawn"): nothing of this process's state, no fork after threads
    ctx = multiprocessing.get_context("spawn")
    with futures.ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool:
        todo = {pool.submit(run_group, g): g for g in groups}
        for done in futures.as_completed(todo):
            g = todo[done]
            out[g] = done.result()
            if progress is not None:
                progress(g, out[g])
    out["total"] = time.perf_counter() - start
    return out


def cold_start(groups=GROUPS, timeout: float = 900.0) -> dict[str, float]:
    """The first call of each group's solvers in a fresh process with an empty numba cache.

    Each group runs alone (one subprocess, ``NUMBA_CACHE_DIR`` a new empty folder), so its
    figure is what a new user waits for that solver: import time excluded, compilation
    included.

    Examples
    --------
    >>> cold_start(("inverse",))  # doctest: +SKIP
    {'inverse': 2.7}
    """
    code = "import sys; import spmkin.warmup as w; print(w.run_group(sys.argv[1]))"
    return {g: _seconds_in_a_cold_process(code, [g], timeout) for g in groups}


def _seconds_in_a_cold_process(code: str, argv: list[str], timeout: float) -> float:
    """The number ``code`` prints last, run as ``python -c code *argv`` in a fresh process
    with a new, empty numba cache (``NUMBA_CACHE_DIR``, removed afterwards)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, SPMKIN_COMPILE_NOTICE="0")
        done = subprocess.run([sys.executable, "-c", code, *argv], env=env, text=True,
                              capture_output=True, timeout=timeout, check=True)
    return float(done.stdout.strip().splitlines()[-1])


#: Cold-start targets (issue 20): the first call of each solver group at most GROUP_TARGET_S
#: seconds, every kernel compiled (``spmkin warmup``, all cores) in at most TOTAL_TARGET_S.
GROUP_TARGET_S = 5.0
TOTAL_TARGET_S = 20.0


def cold_warmup(jobs: int | None = None, groups=GROUPS, timeout: float = 1800.0) -> float:
    """Wall seconds of :func:`warmup` in a fresh process with an empty numba cache (its
    workers inherit it): what ``spmkin warmup`` costs on a new install.

    Examples
    --------
    >>> cold_warmup(1, ("inverse",)) > 0  # doctest: +SKIP
    True
    """
    code = ("import sys, time; import spmkin.warmup as w; t0 = time.perf_counter(); "
            "w.warmup(None if sys.argv[1] == '-' else int(sys.argv[1]), sys.argv[2:]); "
            "print(time.perf_counter() - t0)")
    return _seconds_in_a_cold_process(code, ["-" if jobs is None else str(jobs), *groups],
                                      timeout)


__all__ = ["BATCH", "GROUPS", "GROUP_TARGET_S", "TOTAL_TARGET_S", "cold_start", "cold_warmup",
           "run_group", "warmup"]
