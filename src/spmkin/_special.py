"""Special functions shared by the solvers, without ``scipy.stats`` (0.3 s to import).

Examples
--------
>>> round(chi2_quantile(0.95, 1), 4)
3.8415
"""

from __future__ import annotations

from scipy.special import gammaincinv


def chi2_quantile(p: float, dof: int) -> float:
    """The ``p`` quantile of chi-square with ``dof`` degrees of freedom (``dof`` >= 1):
    ``2 P^-1(dof / 2, p)`` with the inverse regularised lower incomplete gamma function.

    Examples
    --------
    >>> round(chi2_quantile(1 - 1e-4, 3), 4)
    21.1075
    """
    return 2.0 * float(gammaincinv(dof / 2.0, p))
