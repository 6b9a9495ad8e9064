"""The sizes, noise and seed of one ``spmkin reproduce`` run (:class:`ReproduceOptions`), and
the two constants every part of the report shares (:data:`DEG`, :data:`THRESHOLD`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InputError

DEG = math.pi / 180.0
THRESHOLD = 0.1 * DEG  # the paper's 0.1 deg


@dataclass
class ReproduceOptions:
    """Sizes of every study of one run; the defaults are the full report, :meth:`quick` the
    smoke test of ``spmkin reproduce --quick``.

    Examples
    --------
    >>> o = ReproduceOptions(n=500, seed=2)
    >>> o.n, o.seed, o.map_size, round(math.degrees(o.sigma), 6)
    (500, 2, (181, 110), 0.04)
    >>> ReproduceOptions(seeds=0)
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected seeds >= 1, got 0
    """

    n: int = 1000
    sigma: float = 0.04 * DEG
    seed: int = 0
    #: repeat the accuracy Monte Carlo over seeds seed, seed + 1, ..., seed + seeds - 1
    seeds: int = 1
    trajectory_samples: int = 401
    map_size: tuple[int, int] = (181, 110)
    workspace_size: tuple[int, int] = (91, 56)
    workspace_samples: int = 1000
    check_samples: int = 3000
    timing_budget_s: float = 0.5
    n_boot: int = 2000
    #: the as-built device: planned poses of each calibration log, random test poses
    as_built_calibration: int = 500
    as_built_test: int = 1000
    #: as-built devices simulated (each its own perturbation, log and test poses)
    as_built_devices: int = 3
    #: the largest sample the power calculation may ask for (the closed forms' claims)
    claims_n_max: int = 50_000
    #: samples of each variant of the sensitivity section (None: the claims' n)
    sensitivity_n: int | None = 10_000
    #: only three of the sensitivity variants (the quick run)
    sensitivity_few: bool = False

    def __post_init__(self) -> None:
        for name in ("n", "seeds", "trajectory_samples", "workspace_samples", "check_samples",
                     "n_boot", "as_built_calibration", "as_built_test", "as_built_devices",
                     "claims_n_max"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise InputError(f"Expected {name} >= 1, got {value!r}")
        if self.trajectory_samples < 3:
            raise InputError(f"Expected trajectory_samples >= 3, got {self.trajectory_samples}")
        if not (math.isfinite(self.sigma) and self.sigma > 0):
            raise InputError(f"Expected sigma > 0, got {math.degrees(self.sigma):g} deg")

    @classmethod
    def quick(cls, seed: int = 0, n: int = 300, seeds: int = 1,
              sigma: float = 0.04 * DEG) -> ReproduceOptions:
        """The small sizes of ``spmkin reproduce --quick`` (a smoke test, about a minute on
        a shared 2-core machine with a warm cache).

        Examples
        --------
        >>> o = ReproduceOptions.quick(seed=3)
        >>> o.n, o.seed, o.map_size, o.n_boot
        (300, 3, (55, 36), 400)
        """
        return cls(n=n, sigma=sigma, seed=seed, seeds=seeds, trajectory_samples=161,
                   map_size=(55, 36),
                   workspace_size=(27, 19), workspace_samples=200, check_samples=500,
                   timing_budget_s=0.1, n_boot=400, as_built_calibration=150,
                   as_built_test=200, as_built_devices=1, claims_n_max=20_000,
                   sensitivity_n=3000, sensitivity_few=True)

    @classmethod
    def smoke(cls, seed: int = 0) -> ReproduceOptions:
        """The smallest sizes that run every study (the examples of this package use them;
        their numbers decide nothing).

        Examples
        --------
        >>> o = ReproduceOptions.smoke()
        >>> o.n, o.trajectory_samples, o.workspace_size
        (40, 21, (5, 4))
        """
        return cls(n=40, seed=seed, trajectory_samples=21, map_size=(9, 6),
                   workspace_size=(5, 4), workspace_samples=20, check_samples=40,
                   timing_budget_s=0.005, n_boot=50, as_built_calibration=24,
                   as_built_test=10, as_built_devices=1, claims_n_max=200, sensitivity_n=40,
                   sensitivity_few=True)
