"""Uncertainty of the Monte Carlo studies: exact intervals on fractions and quantiles, paired
bootstrap intervals on differences, and the three-tier verdict of a claim.

- A fraction ``k / n`` (e.g. "90 % of the samples below 0.1 deg") gets the exact
  Clopper-Pearson interval: the bounds are quantiles of Beta(k, n - k + 1) and
  Beta(k + 1, n - k).
- A quantile ``x_q`` gets the distribution-free order-statistic interval: with the sorted
  sample ``x_(1) <= ... <= x_(n)``, ``P(x_(l) <= x_q <= x_(u)) = P(l <= K < u)`` with
  ``K ~ Binomial(n, q)``, so ``l`` and ``u`` are binomial quantiles (coverage >= 95 %).
  A failed sample counts as an infinite error, so it can only raise a quantile.
- A difference or ratio between two estimators run on the same noisy readings gets a
  paired percentile bootstrap (the samples are resampled jointly).
- A claim "value > threshold" (or "<") is *reproduced* when the whole interval lies on the
  claim's side, *not reproduced* when it lies on the other side, and *inconclusive at this n*
  when it straddles the threshold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from ..errors import InputError

#: Confidence level of every interval in the reports.
LEVEL = 0.95

REPRODUCED = "reproduced"
INCONCLUSIVE = "inconclusive"
NOT_REPRODUCED = "not reproduced"
#: The fourth tier: a claim the paper makes from an experiment on the real device, which a
#: simulation of the reconstructed design can agree with but not reproduce.
CONSISTENT_IN_SIMULATION = "consistent in simulation"
#: Every tier, in the order the report explains them.
TIERS = (REPRODUCED, CONSISTENT_IN_SIMULATION, INCONCLUSIVE, NOT_REPRODUCED)


@dataclass(frozen=True)
class Interval:
    """A point estimate with its two-sided ``LEVEL`` confidence interval.

    Examples
    --------
    >>> iv = Interval(0.5, 0.4, 0.6)
    >>> iv.low <= iv.value <= iv.high
    True
    """

    value: float
    low: float
    high: float

    def scaled(self, factor: float) -> Interval:
        """The interval times ``factor`` (a change of unit).

        Examples
        --------
        >>> Interval(0.5, 0.25, 1.0).scaled(2.0)
        Interval(value=1.0, low=0.5, high=2.0)
        """
        return Interval(self.value * factor, self.low * factor, self.high * factor)

    def format(self, fmt: str = ".4f", unit: str = "") -> str:
        """"value [low, high]" with the format ``fmt`` and a ``unit`` after the value.

        Examples
        --------
        >>> Interval(0.5, 0.4, 0.6).format(".2f", " deg")
        '0.50 deg [0.40, 0.60]'
        """
        return (f"{self.value:{fmt}}{unit} [{self.low:{fmt}}, {self.high:{fmt}}]")

    def overlaps(self, other: Interval) -> bool:
        """Whether the two intervals share a point.

        Examples
        --------
        >>> Interval(0.5, 0.4, 0.6).overlaps(Interval(0.7, 0.6, 0.8))
        True
        """
        return self.low <= other.high and other.low <= self.high

    def as_dict(self) -> dict:
        """The interval as a JSON-ready dict.

        Examples
        --------
        >>> Interval(0.5, 0.4, 0.6).as_dict()
        {'value': 0.5, 'low': 0.4, 'high': 0.6}
        """
        return {"value": self.value, "low": self.low, "high": self.high}


def _check_n(n: int) -> None:
    if n < 1:
        raise InputError(f"Expected at least one sample, got n = {n}")


def fraction_interval(k: int, n: int, level: float = LEVEL) -> Interval:
    """Exact (Clopper-Pearson) interval of a binomial fraction ``k / n``.

    Examples
    --------
    >>> iv = fraction_interval(903, 1000)
    >>> round(iv.value, 3), round(iv.low, 3), round(iv.high, 3)
    (0.903, 0.883, 0.921)
    """
    _check_n(n)
    a = (1 - level) / 2
    low = 0.0 if k == 0 else float(stats.beta.ppf(a, k, n - k + 1))
    high = 1.0 if k == n else float(stats.beta.ppf(1 - a, k + 1, n - k))
    return Interval(k / n, low, high)


def fraction_below(errors: np.ndarray, threshold: float, level: float = LEVEL) -> Interval:
    """Fraction of samples with an error below ``threshold`` (a NaN, a failure, is not).

    Examples
    --------
    >>> fraction_below(np.array([0.1, 0.3, np.nan, 0.05]), 0.2).value
    0.5
    """
    e = np.asarray(errors, dtype=float)
    return fraction_interval(int(np.sum(e < threshold)), e.size, level)


def order_statistic_ranks(n: int, q: float, level: float = LEVEL) -> tuple[int, int]:
    """1-based ranks ``(l, u)`` of the sorted sample bracketing the q-quantile with coverage at
    least ``level``; clipped to ``[1, n]`` (an end at the sample's edge is then open).

    Examples
    --------
    >>> order_statistic_ranks(1000, 0.9)
    (881, 919)
    """
    _check_n(n)
    a = (1 - level) / 2
    low = int(stats.binom.ppf(a, n, q))
    high = int(stats.binom.ppf(1 - a, n, q)) + 1
    return max(low, 1), min(high, n)


def quantile_interval(errors: np.ndarray, q: float, level: float = LEVEL) -> Interval:
    """The q-quantile of the empirical CDF (``inverted_cdf``) and its order-statistic
    interval; failures (NaN) count as infinite errors.

    Examples
    --------
    >>> iv = quantile_interval(np.arange(1, 1001) / 1000, 0.9)
    >>> iv.value, iv.low, iv.high
    (0.9, 0.881, 0.919)
    """
    e = np.asarray(errors, dtype=float)
    e = np.sort(np.where(np.isfinite(e), e, np.inf))
    n = e.size
    _check_n(n)
    point = float(np.percentile(e, 100 * q, method="inverted_cdf"))
    lo, hi = order_statistic_ranks(n, q, level)
    return Interval(point, float(e[lo - 1]), float(e[hi - 1]))


#: Bootstrap resamples are drawn in chunks of at most this many indices (memory stays small
#: at any n; the resamples are the same whatever the chunk size).
_CHUNK = 4_000_000


def _bootstrap_quantiles(arrays, q: float, n_boot: int, seed: int) -> list[np.ndarray]:
    """The ``inverted_cdf`` q-quantile of each of ``arrays`` (same length n) in each of
    ``n_boot`` paired resamples (the same indices for every array), drawn in chunks."""
    n = arrays[0].size
    rng = np.random.default_rng(seed)
    k = max(int(math.ceil(q * n)) - 1, 0)
    rows = max(1, _CHUNK // n)
    out: list[list[np.ndarray]] = [[] for _ in arrays]
    done = 0
    while done < n_boot:
        m = min(rows, n_boot - done)
        idx = rng.integers(0, n, size=(m, n))
        for o, a in zip(out, arrays, strict=True):
            o.append(np.partition(a[idx], k, axis=1)[:, k])
        done += m
    return [np.concatenate(o) for o in out]


def paired_quantile_difference(a: np.ndarray, b: np.ndarray, q: float, n_boot: int = 2000,
                               seed: int = 0, level: float = LEVEL) -> Interval:
    """``quantile(a) - quantile(b)`` for two error samples of the same draws, with a paired
    percentile-bootstrap interval (failures count as infinite errors).

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> x = np.abs(rng.normal(size=2000))
    >>> paired_quantile_difference(2 * x, x, 0.5).low > 0
    True
    """
    a = np.where(np.isfinite(a), a, np.inf)
    b = np.where(np.isfinite(b), b, np.inf)
    if a.shape != b.shape or a.ndim != 1:
        raise InputError(f"Expected two samples of the same length, got {a.shape} and {b.shape}")
    _check_n(a.size)
    qa, qb = _bootstrap_quantiles((a, b), q, n_boot, seed)
    with np.errstate(invalid="ignore"):
        d = qa - qb
        point = (float(np.percentile(a, 100 * q, method="inverted_cdf"))
                 - float(np.percentile(b, 100 * q, method="inverted_cdf")))
    d = np.where(np.isnan(d), np.inf, d)
    al = (1 - level) / 2
    return Interval(point, float(np.quantile(d, al)), float(np.quantile(d, 1 - al)))


def paired_quantile_ratio(a: np.ndarray, b: np.ndarray, q: float, n_boot: int = 2000,
                          seed: int = 0, level: float = LEVEL) -> Interval:
    """``quantile(a) / quantile(b)`` with a paired percentile-bootstrap interval.

    Examples
    --------
    >>> x = np.abs(np.random.default_rng(2).normal(size=500))
    >>> r = paired_quantile_ratio(3 * x, x, 0.9, n_boot=100)
    >>> round(r.value, 6), round(r.low, 6)
    (3.0, 3.0)
    """
    a = np.where(np.isfinite(a), a, np.inf)
    b = np.where(np.isfinite(b), b, np.inf)
    _check_n(a.size)
    qa, qb = _bootstrap_quantiles((a, b), q, n_boot, seed)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = qa / qb
        point = (float(np.percentile(a, 100 * q, method="inverted_cdf"))
                 / float(np.percentile(b, 100 * q, method="inverted_cdf")))
    al = (1 - level) / 2
    return Interval(point, float(np.nanquantile(r, al)), float(np.nanquantile(r, 1 - al)))


def cdf_band(errors: np.ndarray, x: np.ndarray, level: float = LEVEL):
    """Pointwise exact intervals of the empirical CDF ``F(x) = P(error <= x)`` at each x:
    (F, low, high), arrays of the shape of x.

    Examples
    --------
    >>> F, lo, hi = cdf_band(np.arange(1, 101) / 100, np.array([0.5]))
    >>> F.tolist(), bool(lo[0] < 0.5 < hi[0])
    ([0.5], True)
    """
    e = np.asarray(errors, dtype=float)
    n = e.size
    _check_n(n)
    s = np.sort(np.where(np.isfinite(e), e, np.inf))
    k = np.searchsorted(s, x, side="right")
    a = (1 - level) / 2
    with np.errstate(invalid="ignore"):
        low = np.where(k == 0, 0.0, stats.beta.ppf(a, k, n - k + 1))
        high = np.where(k == n, 1.0, stats.beta.ppf(1 - a, k + 1, n - k))
    return k / n, np.nan_to_num(low), np.nan_to_num(high, nan=1.0)


def verdict(interval: Interval, threshold: float, claim_above: bool) -> str:
    """Three tiers: the claim "value > threshold" (``claim_above``) or "value < threshold" is
    reproduced when the whole interval is on its side, not reproduced when the whole interval
    is on the other side, inconclusive when the interval contains the threshold.

    Examples
    --------
    >>> verdict(Interval(0.903, 0.885, 0.922), 0.9, claim_above=True)
    'inconclusive'
    >>> verdict(Interval(0.95, 0.93, 0.97), 0.9, claim_above=True)
    'reproduced'
    """
    lo, hi = interval.low, interval.high
    if claim_above:
        return REPRODUCED if lo > threshold else NOT_REPRODUCED if hi < threshold \
            else INCONCLUSIVE
    return REPRODUCED if hi < threshold else NOT_REPRODUCED if lo > threshold else INCONCLUSIVE


def spread(values) -> dict:
    """min, median, max and standard deviation of a statistic over repeated runs (seeds).

    Examples
    --------
    >>> s = spread([1.0, 2.0, 4.0])
    >>> s["min"], s["median"], s["max"], round(s["std"], 6), s["k"]
    (1.0, 2.0, 4.0, 1.527525, 3)
    """
    v = np.asarray(list(values), dtype=float)
    return {"min": float(v.min()), "median": float(np.median(v)), "max": float(v.max()),
            "std": float(v.std(ddof=1)) if v.size > 1 else 0.0, "k": int(v.size)}


def median_interval(values, level: float = LEVEL) -> Interval:
    """The median of repeated measurements (timing rounds) with its distribution-free
    order-statistic interval (coverage at least ``level``; 15 rounds give ranks 4 and 12).

    Examples
    --------
    >>> iv = median_interval(np.arange(1.0, 16.0))
    >>> iv.value, iv.low, iv.high
    (8.0, 4.0, 12.0)
    """
    v = np.sort(np.asarray(list(values), dtype=float))
    _check_n(v.size)
    lo, hi = order_statistic_ranks(v.size, 0.5, level)
    return Interval(float(np.median(v)), float(v[lo - 1]), float(v[hi - 1]))
