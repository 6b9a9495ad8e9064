"""The plumbing every result type shares: ``ok`` / ``reason`` from ``status``, the reason
built once per result, the scalar sigma of a covariance.

A result type (``IKSolution``, ``FKSolution``, ``RedundantFKSolution``, ``Estimate``,
``TrackResult``, the statics and haptics results, ...) holds a ``status`` of
:class:`spmkin.status.Status` codes and says, per sample, why it is not ok. :class:`Verdict`
gives it

- ``ok``: ``status == OK`` (an array of the batch shape, a bool for one sample);
- ``reason``: "" where ok, else the sentence of the type's ``_describe(idx)`` (by default
  the status's sentence, :func:`spmkin.status.reason_of`), built on first use and cached in
  the ``_reason`` attribute (``reason[k]`` in a loop stays linear);

and :func:`largest_sigma` is the conventions' scalar uncertainty of a covariance: the square
root of its largest eigenvalue, NaN where the covariance is not finite.

Examples
--------
>>> import numpy as np
>>> class Result(Verdict):
...     def __init__(self, status):
...         self.status, self._reason = np.asarray(status, np.int8), None
>>> r = Result([0, 1])
>>> r.ok.tolist(), r.reason.tolist()
([True, False], ['', 'unreachable: the pose is outside the workspace of the working mode'])
"""

from __future__ import annotations

import numpy as np

from .errors import reasons_where
from .status import OK, reason_of


class Verdict:
    """Mixin of a result type with a ``status``: ``ok`` and the cached ``reason``.

    The type provides ``status`` and an attribute (or slot, or dataclass field) ``_reason``
    initialised to None; it may override ``_describe(idx)``, the sentence of the failed sample
    at ``idx``.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> sol = spmkin.inverse_kinematics(d, np.stack([d.central_rotation(0.5), np.eye(3)]))
    >>> isinstance(sol, Verdict), sol.ok.tolist(), sol.reason[1].split(" cannot")[0]
    (True, [True, False], 'unreachable: leg C')
    """

    __slots__ = ()

    @property
    def ok(self):
        """(...) bool: ``status == OK``.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> spmkin.inverse_kinematics(d, np.stack([d.central_rotation(0.5), np.eye(3)])).ok
        array([ True, False])
        """
        return self.status == OK  # type: ignore[attr-defined]

    @property
    def reason(self):
        """(...) str: why a sample is not ok ("" where it is); a str for a single sample.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> spmkin.inverse_kinematics(d, d.central_rotation(np.radians(30.0))).reason
        ''
        """
        cached = getattr(self, "_reason", None)
        if cached is None:  # once per result: reason[k] in a loop stays linear
            cached = reasons_where(self.status != OK, self._describe)  # type: ignore[attr-defined]
            self._reason = cached
        return cached

    def _describe(self, idx) -> str:
        return reason_of(int(self.status[idx]))  # type: ignore[attr-defined]


def largest_sigma(cov) -> np.ndarray:
    """sqrt of the largest eigenvalue of each (..., 3, 3) covariance (rad), NaN where it is not
    finite: the conventions' scalar sigma, for every solver.

    Examples
    --------
    >>> largest_sigma(np.array([np.diag([1.0, 4.0, 9.0]), np.full((3, 3), np.nan)])).tolist()
    [3.0, nan]
    >>> float(largest_sigma(np.diag([1e-6, 4e-6, 0.0])))
    0.002
    """
    cov = np.asarray(cov, dtype=float)
    out = np.full(cov.shape[:-2], np.nan)
    good = np.all(np.isfinite(cov), axis=(-2, -1))
    if np.any(good):
        lam = np.linalg.eigvalsh(cov[good])[..., -1]
        out[good] = np.sqrt(np.maximum(lam, 0.0))
    return out


__all__ = ["Verdict", "largest_sigma"]
