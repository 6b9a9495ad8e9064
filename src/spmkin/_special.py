"""Special functions shared by the solvers, without ``scipy.stats`` (0.3 s to import), and
without ``scipy.special`` (0.1-0.5 s) until a quantile of three or more degrees of freedom is
asked for: one and two degrees of freedom have closed forms (the normal quantile of the
standard library, and ``-2 log(1 - p)``), so that importing the solvers, and the command
line's start-up, do not load scipy.

Examples
--------
>>> round(chi2_quantile(0.95, 1), 4)
3.8415
"""

from __future__ import annotations

import math
from statistics import NormalDist


def chi2_quantile(p: float, dof: int) -> float:
    """The ``p`` quantile of chi-square with ``dof`` degrees of freedom (``dof`` >= 1):
    ``2 P^-1(dof / 2, p)`` with the inverse regularised lower incomplete gamma function
    (scipy's ``gammaincinv``); for ``dof`` 1 the square of the normal quantile of
    ``(1 - p) / 2`` and for ``dof`` 2 ``-2 log(1 - p)``, the same values within 1e-15 relative.

    Examples
    --------
    >>> round(chi2_quantile(1 - 1e-4, 3), 4)
    21.1075
    >>> from scipy.special import gammaincinv
    >>> all(abs(chi2_quantile(p, k) / (2 * gammaincinv(k / 2, p)) - 1) < 1e-13
    ...     for p in (0.5, 0.95, 1 - 1e-4, 1 - 1e-9) for k in (1, 2))
    True
    """
    if dof == 1:
        return NormalDist().inv_cdf(0.5 * (1.0 - p)) ** 2  # from the tail: 1 - p is exact
    if dof == 2:
        return -2.0 * math.log1p(-p)
    from scipy.special import gammaincinv  # on first use (start-up)

    return 2.0 * float(gammaincinv(dof / 2.0, p))
