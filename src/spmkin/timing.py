"""Timing helpers shared by ``spmkin bench`` and the report's timing study (below both).

``latency`` is the median over rounds of the mean time of one call; ``throughput`` the best
samples per second of a batch call; ``machine_description`` what the figures were measured on.

Examples
--------
>>> latency(lambda: None, budget_s=0.01) < 1e-3
True
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Callable

import numba
import numpy as np
import scipy


def latency(fn: Callable[[], object], budget_s: float = 0.4, rounds: int = 7) -> float:
    """Median over rounds of the mean time of one call (s).

    Examples
    --------
    >>> t = latency(lambda: sum(range(10)), budget_s=0.01, rounds=3)
    >>> 0 < t < 0.01
    True
    """
    fn()
    t0 = time.perf_counter()
    fn()
    one = max(time.perf_counter() - t0, 1e-7)
    calls = max(1, int(budget_s / rounds / one))
    means = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        means.append((time.perf_counter() - t0) / calls)
    return statistics.median(means)


def throughput(fn: Callable[[], object], n: int, rounds: int = 3) -> float:
    """Best samples per second of a batch call over a few rounds.

    Examples
    --------
    >>> rate = throughput(lambda: np.sort(np.arange(1000.0)), 1000, rounds=2)
    >>> rate > 1000
    True
    """
    fn()
    best = min(_timed(fn) for _ in range(rounds))
    return n / best


def _timed(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def machine_description() -> dict:
    """The machine and library versions a timing was measured with.

    Examples
    --------
    >>> d = machine_description()
    >>> sorted(d)[:3], d["numpy"] == np.__version__
    (['cpu_count', 'numba', 'numba_threads'], True)
    """
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "numba_threads": numba.get_num_threads(),
    }


