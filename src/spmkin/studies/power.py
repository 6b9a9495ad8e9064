"""How many samples a claim needs: the power of the report's interval verdicts.

A claim "value > t" is decided *reproduced* when the whole 95 % interval lies above ``t``
(:func:`spmkin.studies.stats.verdict`). Its **power** against an effect ``delta`` is the
probability that a run decides it when the true value is ``t + delta``; the run chooses the
sample size ``n`` so that every claim has power ``POWER`` (90 %) against its smallest effect of
interest (stated per claim in the report), before looking at the confirmatory sample.

- A fraction (exact): the Clopper-Pearson lower bound of ``k / n`` exceeds ``p0`` from
  ``k >= k*(n)`` on, so the power at the true fraction ``p1`` is ``P(K >= k*)`` with
  ``K ~ Binomial(n, p1)`` (:func:`fraction_power`); :func:`n_for_fraction` is the smallest
  ``n`` (on a grid of 1 %) that reaches ``POWER``.
- Any other statistic (a quantile, a paired difference or ratio) is asymptotically normal
  with a standard error ``se(n) = se_1 / sqrt(n)``; ``se_1`` is estimated from a pilot sample
  (the width of its 95 % interval over ``2 z``), the nuisance parameter only, never the
  effect. The power is ``Phi(delta / se(n) - z)`` with ``z = z_{0.975}``
  (:func:`normal_power`), and ``n = ((z + z_power) se_1 / delta)^2`` (:func:`n_for_se`).
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

from ..errors import InputError
from .stats import LEVEL, Interval

#: The power every claim's sample size is chosen for.
POWER = 0.9

_N = NormalDist()


def _z(level: float) -> float:
    return _N.inv_cdf(1 - (1 - level) / 2)


def fraction_power(n: int, p0: float, p1: float, level: float = LEVEL) -> float:
    """Probability that the exact interval of ``k / n`` lies wholly on ``p1``'s side of
    ``p0`` when the true fraction is ``p1``.

    Examples
    --------
    >>> round(fraction_power(1000, 0.9, 0.9123), 2)
    0.25
    >>> round(fraction_power(20000, 0.9, 0.9123), 3)
    1.0
    """
    from scipy import stats

    if n < 1:
        raise InputError(f"Expected n >= 1, got {n}")
    a = (1 - level) / 2
    k = np.arange(n + 1)
    if p1 > p0:
        low = np.where(k == 0, 0.0, stats.beta.ppf(a, np.maximum(k, 1), n - k + 1))
        hit = np.flatnonzero(low > p0)
        return 0.0 if hit.size == 0 else float(stats.binom.sf(hit[0] - 1, n, p1))
    high = np.where(k == n, 1.0, stats.beta.ppf(1 - a, k + 1, np.maximum(n - k, 1)))
    hit = np.flatnonzero(high < p0)
    return 0.0 if hit.size == 0 else float(stats.binom.cdf(hit[-1], n, p1))


def n_for_fraction(p0: float, delta: float, power: float = POWER, level: float = LEVEL,
                   n_max: int = 10_000_000) -> int:
    """The smallest ``n`` (within 1 %) at which a fraction ``p0 + delta`` is decided against
    ``p0`` with probability ``power``.

    Examples
    --------
    >>> n = n_for_fraction(0.9, 0.01)
    >>> 8000 < n < 11000, fraction_power(n, 0.9, 0.91) >= 0.9
    (True, True)
    """
    if delta == 0:
        raise InputError("Expected a non-zero effect delta, got 0")
    p1 = p0 + delta
    z, zb = _z(level), _N.inv_cdf(power)
    guess = ((z * math.sqrt(p0 * (1 - p0)) + zb * math.sqrt(p1 * (1 - p1))) / delta) ** 2
    n = max(10, int(0.8 * guess))
    while fraction_power(n, p0, p1, level) < power:
        if n >= n_max:
            return n_max
        n = min(n_max, int(math.ceil(n * 1.01)))
    return n


def standard_error(pilot: Interval, n_pilot: int, level: float = LEVEL) -> float:
    """The standard error of one sample, ``se_1 = se(n) sqrt(n)``, from a pilot's interval.

    Examples
    --------
    >>> round(standard_error(Interval(0.0, -1.96, 1.96), 100), 3)
    10.0
    """
    width = pilot.high - pilot.low
    if not math.isfinite(width):
        return math.inf
    return width / (2 * _z(level)) * math.sqrt(n_pilot)


def normal_power(se1: float, n: int, delta: float, level: float = LEVEL) -> float:
    """Power against ``delta`` of a normal statistic with one-sample standard error ``se1``.

    Examples
    --------
    >>> round(normal_power(1.0, 100, 0.3242), 2)
    0.9
    """
    if not math.isfinite(se1):
        return 0.0
    if se1 == 0:
        return 1.0
    return _N.cdf(abs(delta) / (se1 / math.sqrt(n)) - _z(level))


def n_for_se(se1: float, delta: float, power: float = POWER, level: float = LEVEL,
             n_max: int = 10_000_000) -> int:
    """The ``n`` at which a normal statistic reaches ``power`` against ``delta``.

    Examples
    --------
    >>> n_for_se(1.0, 0.3242)
    100
    """
    if delta == 0:
        raise InputError("Expected a non-zero effect delta, got 0")
    if not math.isfinite(se1):
        return n_max
    n = ((_z(level) + _N.inv_cdf(power)) * se1 / abs(delta)) ** 2
    return int(min(n_max, max(10, math.ceil(n - 1e-9))))
