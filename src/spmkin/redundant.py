"""Forward kinematics with a fourth sensor on a passive joint (the paper's section 4), with
the first-order covariance of its answer and checks that make ``ok`` trustworthy.

**The closed form.** With ``theta2_L`` known (case 1, eqs. 10-11), the two closure equations
are linear in ``(cos theta3_L, sin theta3_L)``; with ``theta3_L`` known (case 2, eqs. 12-13)
they are linear in ``(cos theta2_L, sin theta2_L)``. Either way the unknown angle z comes from
a 2x2 linear system ``M q + r = 0`` (row k: ``a_k cos z + b_k sin z + r_k = 0``, the closure
of leg L+1+k) and ``z = atan2(q_1, q_0)``: no polynomial, no assembly-mode choice. Legs B and
C are handled by taking them as the leading leg (relabelling). With noisy readings ``|q| != 1``
(four readings, three unknowns: ``|q| = 1`` is the one redundancy; ``consistency`` is
``(|q| - 1) / std(|q|)``).

**Covariance.** The readings are ``theta + N(0, sigma_i^2)`` (theta1A-C and the 4th). The
error of the answer is the rotation vector ``e = log(R_est R^T)`` in {B}; to first order
``e = J delta`` with J (3x4) the derivative of *the closed form as evaluated* (not of a fit):
the leading chain gives ``e = u_L d theta1_L + w_L dx + v_L dy`` (x = theta2_L, y = theta3_L;
one of them is the reading, the other is z), and z moves through the solve by the implicit
function theorem, ``dq = -M^-1 (dM q + dr)``, ``dz = (q_0 dq_1 - q_1 dq_0) / |q|^2``. The
coefficients' derivatives are exact: with respect to the reading they follow from E being
linear in (1, cos, sin) of the known angle; with respect to theta1 from
``A_k cos z + B_k sin z + C_k = w_k . v_k(z) - cos(alpha2)``, where ``v_k(z)`` turns about the
unknown's axis and a change of theta1_k (theta1_L) turns ``w_k`` about ``u_k`` (relative to the
leading chain, about ``-u_L``). Then ``Sigma = J diag(sigma_i^2) J^T`` and ``sigma`` is the
square root of its largest eigenvalue. All of it is computed in the same compiled pass.

**When the first order holds** (``ok`` means the answer lies within its covariance):

- ``margin = s_min(M) / ||dM||_sigma``, the distance of the 2x2 system to the singular set in
  units of its own noise (``||dM||_sigma^2 = sum_i sigma_i^2 ||dM/d input_i||_F^2``). The
  inverse ``M^-1`` changes by about ``k / margin`` for a k-sigma draw, so a small margin means
  the error is not linear in the noise; and where the true system is singular (theta2_L at
  alpha2 = 90 deg) noise alone gives a margin of a few, the answer of such a system is often
  the other orientation, turned by about 180 deg. ``margin < min_margin`` (default 8) is
  ``ILL_POSED``.
- ``nonlinearity = sigma * max(sigma_i) / sqrt(lambda_min(Sigma))``: the second-order term of
  the composed rotations (a large error sigma about one axis times a reading's sigma_i) leaks
  into the best-determined direction, whose 1-sigma is ``sqrt(lambda_min)``; above
  ``max_nonlinearity`` (default 0.2) the covariance understates the error there and the sample
  is ``UNCERTAIN``. ``condition = |det| / (|row1| |row2|)`` is kept as a diagnostic only: it is
  blind to the scale of the rows, and a system with condition near 1 and small rows amplifies
  the noise as much as a nearly singular one.
- ``sigma > max_sigma`` is ``UNCERTAIN`` too: the caller's accuracy requirement. The default
  1 deg is 25 times the paper's noise of 0.04 deg; it is not needed for the covariance to be
  right (margin and nonlinearity take care of that) but it bounds the second-order bias
  (about ``sigma^2``, 3e-4 rad at 1 deg) and rejects answers no application would use.
- ``|consistency| > max_consistency`` is ``INCONSISTENT``: the one redundancy ``|q| = 1``
  tested against its own propagated noise (a two-sided test, default 3.89 = the 1 - 1e-4
  quantile of chi-square 1, the false-alarm rate of the estimator's chi-square gate). A faulty
  reading (a slipped encoder, a glitch) that no noise explains fails it; a fixed closure
  residual cannot see it (0.05 is about 70 noise sigmas of the paper's readings), so a 2 deg
  fault on theta1A used to be ``ok`` with a stated sigma of 0.06 deg and an error of 1.8 deg.
  A closure residual above ``max_residual`` is ``INCONSISTENT`` too (readings no pose
  explains, whatever the noise). The test has no power against a fault the redundancy does
  not see (``fault_sensitivity`` near 0: near a parallel singularity a fault on the passive
  sensor moves the answer along the direction the actuated readings cannot check); such
  faults are beyond the noise model that ``covariance`` describes.

The defaults were chosen on a Monte Carlo campaign (haptic, agile_eye and random cone designs,
regular poses and poses within 1 deg of a parallel singularity, all six sensors, noise 0.04 and
0.2 deg; see ``tests/test_redundant_coverage.py``): for the ok samples the Mahalanobis
``d^2 = e^T Sigma^-1 e`` follows chi-square 3 (KS p > 1e-3 in every group) and the fraction
above the 1 - 1e-4 quantile is 1.0e-4 to 1.1e-4. Without the margin and nonlinearity checks the
same campaign has 1.2 % of the ok samples above that quantile and errors up to 180 deg.

Examples
--------
At the haptic design's central parallel singularity (phi = 50 deg) the three actuated
sensors cannot tell two modes apart; with theta3A the closed form is unique and ok:

>>> import numpy as np, spmkin
>>> d = spmkin.Design.preset("haptic")
>>> R = d.central_rotation(np.radians(50.0))
>>> ik = spmkin.inverse_kinematics(d, R)
>>> spmkin.Status(int(spmkin.forward_kinematics(d, ik.theta1).status)).label
'near-singular'
>>> sol = forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
>>> bool(sol.ok), bool(spmkin.geodesic_angle(sol.R, R) < 1e-12)
(True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from ._kernels.jit import dispatch
from ._kernels.redundant import (  # the result codes of the closed form are public here
    COL_CONDITION,
    COL_CONSISTENCY,
    COL_COVARIANCE,
    COL_HIDDEN,
    COL_MARGIN,
    COL_NONLINEARITY,
    COL_R,
    COL_RESIDUAL,
    COL_SIGMA,
    COL_STATUS,
    DETECTION_SIGMAS,
    NCOL,
    redundant_cov_parallel,
    redundant_cov_serial,
)
from ._kernels.redundant import RED_ILL_POSED as RED_ILL_POSED  # re-exported
from ._kernels.redundant import RED_INCONSISTENT as RED_INCONSISTENT  # re-exported
from ._kernels.redundant import RED_OK as RED_OK  # re-exported
from ._special import chi2_quantile
from .boundary import as_actuated, as_limit, as_real_array, as_sigma, finite_message
from .design import Design
from .errors import InputError
from .forward import mode_joints
from .inverse import inverse_kinematics, outside_limits
from .results import Verdict
from .sensors import ACTUATED, PASSIVE, joints_from_readings, parse_sensor
from .status import ILL_POSED, INCONSISTENT, OK, OUT_OF_LIMITS, UNCERTAIN

#: The smallest ``condition`` of the 2x2 system from which the estimator (fusion.mle) starts
#: at a closed form: below it sensor noise is amplified more than about 20 times (with noisy
#: readings an ill-posed system shows a condition of the order of the noise, not 0).
#: ``forward_kinematics_redundant``'s own ``min_condition`` defaults to 0 (its noise margin
#: decides).
MIN_CONDITION = 0.05
#: Default largest accepted closure residual of the estimate (readings that no pose explains).
MAX_RESIDUAL = 0.05
#: Default largest accepted ``|consistency|`` (noise sigmas of the one redundancy): the
#: two-sided 1 - 1e-4 test, sqrt of chi-square 1's quantile (3.8906).
MAX_CONSISTENCY = math.sqrt(chi2_quantile(1.0 - 1e-4, 1))


#: Default noise of every reading (rad): the paper's 0.04 deg.
DEFAULT_SIGMA = math.radians(0.04)
#: Default largest accepted propagated 1-sigma error (rad), see the module docstring: a
#: verdict limit on the answer (``max_sigma=``), not the range of a reading's noise, which is
#: :data:`spmkin.boundary.MIN_SIGMA` ... :data:`spmkin.boundary.MAX_SIGMA` as everywhere.
MAX_PROPAGATED_SIGMA = math.radians(1.0)
#: Default smallest accepted distance of the 2x2 system to the singular set, in units of its
#: noise (``margin``), see the module docstring.
MIN_MARGIN = 8.0
#: Default largest accepted ``nonlinearity`` (see the module docstring).
MAX_NONLINEARITY = 0.2


@dataclass(slots=True)
class RedundantFKSolution(Verdict):
    """Result of :func:`forward_kinematics_redundant` (views of one result buffer).

    Attributes
    ----------
    R : ndarray, shape (..., 3, 3)
        The platform rotation; NaN where the closed form is ill-posed.
    covariance : ndarray, shape (..., 3, 3)
        First-order covariance (rad^2) of the error ``e = log(R @ R_true.T)`` (rotation vector
        in {B}) propagated from the readings' noise through the closed form; NaN where the
        2x2 system is exactly singular.
    sigma : ndarray, shape (...)
        ``sqrt`` of the largest eigenvalue of ``covariance`` (rad).
    status : ndarray of int8, shape (...)
        :class:`spmkin.status.Status` codes: ``OK``; ``ILL_POSED`` (the 2x2 system is within
        ``min_margin`` noise-sigmas of singular, or ``condition < min_condition``);
        ``INCONSISTENT`` (``|consistency| > max_consistency``, or the closure residual
        exceeds ``max_residual``); ``UNCERTAIN`` (``sigma > max_sigma``).
    condition : ndarray, shape (...)
        ``|det| / (|row1| |row2|)`` of the 2x2 system, in [0, 1] (a diagnostic: it is blind
        to the scale of the rows, so a condition near 1 does not mean a small error).
    margin : ndarray, shape (...)
        Smallest singular value of the 2x2 system over the RMS noise of its matrix: the
        distance to the ill-posed set in noise-sigmas.
    consistency : ndarray, shape (...)
        ``(|q| - 1) / std(|q|)``: the one redundancy of four readings for three unknowns
        (``q`` the solved ``(cos z, sin z)``), about a standard normal for consistent readings
        (a diagnostic).
    nonlinearity : ndarray, shape (...)
        ``sigma * max(sigma_in) / sqrt(smallest eigenvalue of covariance)``: the second-order
        error relative to the best-known direction's 1-sigma; the covariance holds where it is
        small.
    residual : ndarray, shape (...)
        Largest loop-closure error ``|w_K . v_K - cos(alpha2)|`` of the estimate over the three
        legs (zero for exact readings; grows with sensor noise).
    sensor : str
        The passive-joint sensor used.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    >>> ik = spmkin.inverse_kinematics(d, R)
    >>> sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
    >>> bool(sol.ok), sol.sensor, round(float(np.degrees(sol.sigma)), 4)
    (True, 'theta3A', 0.0559)

    At the haptic design's central parallel singularity, where the three actuated
    sensors cannot tell two modes apart, the closed form stays well posed:

    >>> Rs = d.central_rotation(np.radians(50.0))
    >>> iks = spmkin.inverse_kinematics(d, Rs)
    >>> s = spmkin.forward_kinematics_redundant(d, iks.theta1, "theta3A", iks.theta3[0])
    >>> bool(s.ok), bool(spmkin.geodesic_angle(s.R, Rs) < 1e-12)
    (True, True)
    """

    buffer: np.ndarray  # (..., NCOL)
    sensor: str
    min_condition: float = 0.0
    min_margin: float = MIN_MARGIN
    max_sigma: float = MAX_PROPAGATED_SIGMA
    max_nonlinearity: float = MAX_NONLINEARITY
    max_residual: float = MAX_RESIDUAL
    max_consistency: float = 0.0
    #: (design, theta1 (n, 3), value (n,), sig, lim, code) for :attr:`hidden_fault`
    inputs: Any = field(default=None, repr=False, compare=False)
    _reason: Any = field(default=None, init=False, repr=False, compare=False)
    _hidden: Any = field(default=None, init=False, repr=False, compare=False)

    @property
    def R(self) -> np.ndarray:
        """(..., 3, 3) the platform rotation; NaN where the closed form is ill-posed.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> ik = spmkin.inverse_kinematics(d, R)
        >>> sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
        >>> sol.R.shape, bool(spmkin.geodesic_angle(sol.R, R) < 1e-12)
        ((3, 3), True)
        """
        return self.buffer[..., COL_R].reshape(self.buffer.shape[:-1] + (3, 3))

    @property
    def condition(self) -> np.ndarray:
        """(...) ``|det| / (|row1| |row2|)`` of the 2x2 system, in [0, 1] (a diagnostic).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> ik = spmkin.inverse_kinematics(d, R)
        >>> sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
        >>> round(float(sol.condition), 6)
        0.921631
        """
        return self.buffer[..., COL_CONDITION]

    @property
    def residual(self) -> np.ndarray:
        """(...) the largest loop-closure error of the estimate over the three legs.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> ik = spmkin.inverse_kinematics(d, R)
        >>> sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
        >>> bool(sol.residual < 1e-12)  # exact readings
        True
        """
        return self.buffer[..., COL_RESIDUAL]

    @property
    def status(self) -> np.ndarray:
        """(...) int8 :class:`spmkin.status.Status` codes.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> ik = spmkin.inverse_kinematics(d, R)
        >>> sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
        >>> int(sol.status)
        0
        >>> tight = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0],
        ...                                              max_sigma=np.radians(0.01))
        >>> spmkin.Status(int(tight.status)).label
        'uncertain'
        """
        return self.buffer[..., COL_STATUS].astype(np.int8)

    @property
    def covariance(self) -> np.ndarray:
        """(..., 3, 3) first-order covariance of the rotation error (rad^2, base frame).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> ik = spmkin.inverse_kinematics(d, R)
        >>> sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
        >>> np.round(np.degrees(np.sqrt(np.linalg.eigvalsh(sol.covariance))), 4).tolist()
        [0.0213, 0.032, 0.0559]
        """
        return self.buffer[..., COL_COVARIANCE].reshape(self.buffer.shape[:-1] + (3, 3))

    @property
    def margin(self) -> np.ndarray:
        """(...) the 2x2 system's distance to singular, in noise-sigmas.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> ik = spmkin.inverse_kinematics(d, R)
        >>> sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
        >>> bool(sol.margin > 8.0)  # far from ill-posed (min_margin = 8)
        True
        """
        return self.buffer[..., COL_MARGIN]

    @property
    def sigma(self) -> np.ndarray:
        """(...) rad: sqrt of the largest eigenvalue of ``covariance``.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> ik = spmkin.inverse_kinematics(d, R)
        >>> sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
        >>> round(float(np.degrees(sol.sigma)), 4)  # deg, for readings of 0.04 deg noise
        0.0559
        """
        return self.buffer[..., COL_SIGMA]

    @property
    def consistency(self) -> np.ndarray:
        """(...) ``(|q| - 1) / std(|q|)``, about standard normal for consistent readings.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> ik = spmkin.inverse_kinematics(d, R)
        >>> sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
        >>> round(float(sol.consistency), 6) + 0.0  # exact readings
        0.0
        >>> off = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0] + 0.01)
        >>> bool(off.consistency > 5)  # a 0.57 deg error on theta3A stands out
        True
        """
        return self.buffer[..., COL_CONSISTENCY]

    @property
    def nonlinearity(self) -> np.ndarray:
        """(...) the second-order error relative to the best-known direction's 1-sigma.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> ik = spmkin.inverse_kinematics(d, R)
        >>> sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
        >>> bool(sol.nonlinearity < 0.2)  # max_nonlinearity: the covariance holds
        True
        """
        return self.buffer[..., COL_NONLINEARITY]

    @property
    def hidden_fault(self) -> np.ndarray:
        """(...) the largest fault on one reading (rad) that can pass as ok with more than
        20 % probability (internal reliability): every larger fault on any of the four
        readings, of either sign, up to about 3 times it, is caught (not ok) with at least
        80 % probability, at most pi (any fault can hide: at a parallel singularity); NaN
        where the 2x2 system is exactly singular.

        Computed, on first access, from the closed form itself (not its linearisation, which
        overstates the power where a fault of that size moves the answer far): each reading
        is faulted by +-f on a geometric grid (ratio ``HIDDEN_RATIO``) from twice the
        smallest sigma to pi; a fault passes when the faulty readings still give an ok
        answer (every test but the consistency one, the branch check included) and move the
        consistency by less than 4.73 of its noise sigmas (the two-sided 1 - 1e-4 test's
        80 % power point). The result is the smallest grid fault from which on every fault
        up to about 3 times it (``HIDDEN_RUN`` grid points) is caught: far larger faults can
        pass again where they mimic the readings of another assembly mode as a whole (a
        different pose, which no single-sample test can tell). The first-order
        ``4.73 std(|q|) / |d|q|/d reading|`` where no input is kept.

        ``ok`` covers the readings' noise (``covariance``), not sensor faults: a fault
        smaller than this can pass the test and moves the answer by up to its own size
        times the answer's sensitivity to that reading. It is large where the one redundancy
        does not see a reading, e.g. the passive sensor near a parallel singularity.

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> ik = spmkin.inverse_kinematics(d, R)
        >>> sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
        >>> bool(np.degrees(sol.hidden_fault) < 1.0)  # any fault above 1 deg is caught
        True
        >>> Rs = d.central_rotation(np.radians(50.0))  # the central parallel singularity
        >>> iks = spmkin.inverse_kinematics(d, Rs)
        >>> near = spmkin.forward_kinematics_redundant(d, iks.theta1, "theta3A", iks.theta3[0])
        >>> bool(near.hidden_fault > sol.hidden_fault)
        True
        """
        if self._hidden is None:
            self._hidden = self.buffer[..., COL_HIDDEN] if self.inputs is None else \
                _hidden_fault(self.buffer, *self.inputs)
        return self._hidden

    def _describe(self, idx) -> str:
        """Why sample ``idx`` is not ok: the ``reason`` (see :class:`spmkin.results.Verdict`).

        Examples
        --------
        >>> import numpy as np, spmkin
        >>> d = spmkin.Design.preset("haptic")
        >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
        >>> ik = spmkin.inverse_kinematics(d, R)
        >>> sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
        >>> sol.reason
        ''
        >>> ae = spmkin.Design.preset("agile_eye")
        >>> ika = spmkin.inverse_kinematics(ae, ae.central_rotation(0.3))
        >>> bad = spmkin.forward_kinematics_redundant(ae, ika.theta1, "theta2A", ika.theta2[0])
        >>> bad.reason.split(" closed form")[0]  # the Agile Eye's theta2A: ill-posed everywhere
        'ill-posed: theta2A'
        """
        st = self.buffer[idx + (COL_STATUS,)]
        if st == ILL_POSED:
            cond = float(self.condition[idx])
            if cond < self.min_condition:
                return (f"ill-posed: {self.sensor} closed form has condition {cond:.3g} "
                        f"< {self.min_condition:g}")
            return (f"ill-posed: {self.sensor} closed form is {float(self.margin[idx]):.3g}"
                    f" noise-sigmas from singular (< {self.min_margin:g}; condition "
                    f"{cond:.3g})")
        if st == UNCERTAIN:
            if not self.sigma[idx] <= self.max_sigma:
                return (f"uncertain: propagated 1-sigma {math.degrees(self.sigma[idx]):.3g}"
                        f" deg > max_sigma {math.degrees(self.max_sigma):.3g} deg")
            sig = math.degrees(self.sigma[idx])
            return (f"uncertain: nonlinearity {float(self.nonlinearity[idx]):.3g} > "
                    f"{self.max_nonlinearity:g} (a 1-sigma of {sig:.3g} deg is beyond the "
                    "first-order covariance)")
        if st == OUT_OF_LIMITS:
            return "outside the joint limits of the design"
        if self.buffer[idx + (COL_CONSISTENCY,)] == _OTHER_BRANCH:
            return ("inconsistent readings: the closed form's answer is on another branch "
                    "(another working mode, or it does not give back the actuated readings "
                    f"to {MAX_ACTUATED_SIGMAS:g} sigmas)")
        if not abs(self.consistency[idx]) <= self.max_consistency:
            return (f"inconsistent readings: the redundancy |q| = 1 is off by "
                    f"{float(self.consistency[idx]):.3g} noise sigmas (> "
                    f"{self.max_consistency:.3g}): a reading is faulty or its sigma too "
                    "small")
        return (f"inconsistent readings: closure residual {float(self.residual[idx]):.3g}"
                f" > {self.max_residual:g}")


def _given_a_design(name: str) -> np.ndarray:
    raise InputError(f"Expected {name} as angles (rad), got a Design (arguments are design, "
                     "theta1, sensor, value)")


@lru_cache(maxsize=64)
def _limits(min_margin, max_sigma, max_nonlinearity, min_condition, max_residual,
            max_consistency) -> tuple[np.ndarray, tuple[float, ...]]:
    """The checked thresholds: (the kernels' ``lim`` array (read-only), the same as floats)."""
    values = (as_limit(min_margin, "min_margin", allow_zero=True),
              as_limit(max_sigma, "max_sigma", allow_inf=True),
              as_limit(max_nonlinearity, "max_nonlinearity", allow_inf=True),
              as_limit(min_condition, "min_condition", allow_zero=True),
              as_limit(max_residual, "max_residual", allow_inf=True),
              as_limit(max_consistency, "max_consistency", allow_inf=True))
    lim = np.array(values)
    lim.setflags(write=False)
    return lim, values


def forward_kinematics_redundant(
    design: Design,
    theta1,
    sensor: str,
    value,
    *,
    sigma=DEFAULT_SIGMA,
    max_sigma: float = MAX_PROPAGATED_SIGMA,
    min_margin: float = MIN_MARGIN,
    max_nonlinearity: float = MAX_NONLINEARITY,
    min_condition: float = 0.0,
    max_residual: float = MAX_RESIDUAL,
    max_consistency: float = MAX_CONSISTENCY,
) -> RedundantFKSolution:
    """Closed-form forward kinematics from the three actuated angles and one passive joint,
    with the first-order covariance of its error.

    Parameters
    ----------
    design : Design
    theta1 : array_like, shape (..., 3)
        Readings of theta1A, theta1B, theta1C (rad), mapped to joint angles with
        :func:`spmkin.sensors.joints_from_readings`.
    sensor : str
        The passive joint read: one of ``theta2A theta2B theta2C theta3A theta3B theta3C``
        (``theta2A`` is the paper's case 1, ``theta3A`` its case 2).
    value : array_like, shape (...)
        The reading of that joint (rad); broadcast against ``theta1[..., 0]``.
    sigma : float or mapping, optional
        Standard deviation of the readings' noise (rad): one for all, or a mapping sensor
        name -> sigma covering theta1A, theta1B, theta1C and ``sensor``. Default the paper's
        0.04 deg.
    max_sigma : float, optional
        Samples whose propagated 1-sigma error exceeds it are ``UNCERTAIN`` (rad, default
        1 deg; ``inf`` accepts any).
    min_margin : float, optional
        Samples whose 2x2 system is closer to singular than this many noise-sigmas are
        ``ILL_POSED``: there the first-order covariance does not describe the error.
    max_nonlinearity : float, optional
        Samples whose ``nonlinearity`` is larger are ``UNCERTAIN``: the second-order error is
        no longer small against the covariance's smallest axis.
    min_condition : float, optional
        Samples whose 2x2 ``condition`` is smaller are ``ILL_POSED`` (default 0: the margin
        decides).
    max_residual : float, optional
        Samples whose estimate leaves a larger closure residual are ``INCONSISTENT``.
    max_consistency : float, optional
        Samples whose ``|consistency|`` (the redundancy ``|q| = 1`` in units of its propagated
        noise) is larger are ``INCONSISTENT`` (default 3.89, a false-alarm rate of 1e-4 for
        readings with the stated noise; ``inf`` switches the test off).

    Returns
    -------
    RedundantFKSolution

    Raises
    ------
    InputError
        A non-finite, non-real or mis-shaped input, a sensor that is not a name, an actuated
        sensor as the fourth, or a bad ``sigma``.
    UnknownSensorError
        ``sensor`` (or a key of ``sigma``) is not a sensor name.

    Examples
    --------
    >>> import numpy as np
    >>> import spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    >>> ik = spmkin.inverse_kinematics(d, R)
    >>> sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
    >>> bool(sol.ok), float(spmkin.geodesic_angle(sol.R, R)) < 1e-12
    (True, True)
    >>> round(float(np.degrees(sol.sigma)), 3)  # 1-sigma error (deg) for 0.04 deg readings
    0.056
    >>> sol.covariance.shape
    (3, 3)
    """
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")
    code = PASSIVE_CODES.get(sensor) if isinstance(sensor, str) else None
    if code is None:
        if not isinstance(sensor, str):
            what = "a Design" if isinstance(sensor, Design) else repr(sensor)
            raise InputError(f"Expected sensor as a passive sensor name (theta2A ... theta3C), "
                             f"got {what}")
        info = parse_sensor(sensor)  # raises for an unknown name
        raise InputError(f"Expected sensor as a passive joint (theta2A ... theta3C), got "
                         f"the actuated {info.name}")
    t1 = _given_a_design("theta1") if isinstance(theta1, Design) else \
        as_real_array(theta1, "theta1")
    val = _given_a_design(sensor) if isinstance(value, Design) else as_real_array(value, sensor)
    sig = as_sigma(sigma, _READ[sensor])
    try:
        lim, checked = _limits(min_margin, max_sigma, max_nonlinearity, min_condition,
                               max_residual, max_consistency)
    except TypeError:  # an unhashable threshold
        lim, checked = _limits.__wrapped__(min_margin, max_sigma, max_nonlinearity,
                                           min_condition, max_residual, max_consistency)
    if t1.ndim < 1 or t1.shape[-1] != 3:
        raise InputError(f"Expected theta1 of shape (..., 3) (legs A, B, C), got shape "
                         f"{t1.shape}")
    shape = t1.shape[:-1]
    if val.shape != shape:
        try:
            shape = np.broadcast_shapes(shape, val.shape)
        except ValueError:
            raise InputError(f"Expected {sensor} of a shape that broadcasts with theta1 of "
                             f"shape {t1.shape}, got shape {val.shape}") from None
        t1 = np.broadcast_to(t1, shape + (3,))
        val = np.broadcast_to(val, shape)
    if design.offsets != _NO_OFFSETS or design.directions != _NO_DIRECTIONS:
        t1 = np.stack([joints_from_readings(design, s, t1[..., k])
                       for k, s in enumerate(ACTUATED)], axis=-1)
        val = joints_from_readings(design, sensor, val)
    t1f = np.ascontiguousarray(t1).reshape(-1, 3)
    vf = np.ascontiguousarray(val).reshape(-1)
    out = np.empty(shape + (NCOL,))
    run = dispatch(vf.shape[0], redundant_cov_serial, redundant_cov_parallel)
    bad = run(design.kernel_params.packed, code[0], code[1], t1f, vf, sig, lim,
              out.reshape(-1, NCOL))
    if bad:
        as_actuated(t1)  # raises, naming the first non-finite actuated angle
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(val))[0])
        raise InputError(finite_message(sensor, float(val[idx]), idx))
    _check_branch(design, t1f, out.reshape(-1, NCOL), sig)
    return RedundantFKSolution(out, sensor, checked[3], checked[0], checked[1], checked[2],
                               checked[4], checked[5], (design, t1f, vf, sig, lim, code))


#: Ratio of the geometric grid of faults on which :attr:`RedundantFKSolution.hidden_fault`
#: is found.
HIDDEN_RATIO = 1.12
#: ... and the number of consecutive grid faults (a factor 1.12^10 = 3.1) that must all be
#: caught above it.
HIDDEN_RUN = 10


def _hidden_fault(buffer, design, t1f, vf, sig, lim, code) -> np.ndarray:
    """The nonlinear hidden fault (see :attr:`RedundantFKSolution.hidden_fault`), shape of
    ``buffer[..., COL_HIDDEN]``."""
    flat = buffer.reshape(-1, NCOL)
    out = flat[:, COL_HIDDEN].copy()
    todo = np.flatnonzero(np.isfinite(flat[:, COL_CONSISTENCY]) & np.isfinite(out))
    if todo.size == 0:
        return out.reshape(buffer.shape[:-1])
    faults = 2.0 * float(np.min(sig)) * HIDDEN_RATIO ** np.arange(
        int(math.log(math.pi / (2.0 * float(np.min(sig)))) / math.log(HIDDEN_RATIO)) + 1)
    for c in range(0, todo.size, 256):  # a bounded work buffer
        out[todo[c:c + 256]] = _hidden_chunk(flat, todo[c:c + 256], design, t1f, vf, sig,
                                             lim, code, faults)
    return out.reshape(buffer.shape[:-1])


def _hidden_chunk(flat, todo, design, t1f, vf, sig, lim, code, faults) -> np.ndarray:
    n, k = todo.size, faults.size
    t1 = np.broadcast_to(t1f[todo][:, None, None, None, :], (n, 4, 2, k, 3)).copy()
    val = np.broadcast_to(vf[todo][:, None, None, None], (n, 4, 2, k)).copy()
    step = np.array([-1.0, 1.0])[:, None] * faults  # (2, k)
    for i in range(3):
        t1[:, i, :, :, i] += step
    val[:, 3] += step
    lim_off = np.array(lim, float)
    lim_off[5] = math.inf  # the consistency shift is judged here, not its noisy value
    res = np.empty((t1[..., 0].size, NCOL))
    run = dispatch(res.shape[0], redundant_cov_serial, redundant_cov_parallel)
    t1r = t1.reshape(-1, 3)
    run(design.kernel_params.packed, code[0], code[1], t1r, val.reshape(-1), sig, lim_off, res)
    _check_branch(design, t1r, res, sig)
    shift = np.abs(res[:, COL_CONSISTENCY].reshape(n, 4, 2, k)
                   - flat[todo, COL_CONSISTENCY][:, None, None, None])
    passes = (res[:, COL_STATUS].reshape(n, 4, 2, k) == OK) & (shift < DETECTION_SIGMAS)
    caught = ~passes.any(axis=(1, 2))  # (n, k)
    # the start of the first run of HIDDEN_RUN caught grid faults (a factor of about 3):
    # beyond it lie only faults that mimic another assembly mode's readings as a whole
    run_len = HIDDEN_RUN
    c = np.concatenate([np.zeros((n, 1)), np.cumsum(caught, axis=1)], axis=1)
    if k < run_len:
        return np.full(n, math.pi)
    full = (c[:, run_len:] - c[:, :-run_len]) == run_len  # (n, k - run_len + 1)
    first = np.where(full.any(axis=1), np.argmax(full, axis=1), -1)
    return np.where(first >= 0, faults[np.maximum(first, 0)], math.pi)


#: Status column values set after the kernel (see :func:`_check_branch`).
_OTHER_BRANCH = -1.0
_LIMITS = -2.0


#: Below this condition of its 2x2 system (two nearly parallel lines), the answer must give
#: back every actuated reading within ``MAX_ACTUATED_SIGMAS`` of its noise sigmas: the
#: solution of such a system can jump to the other branch with a small noise that the
#: first-order margin does not see.
BRANCH_CONDITION = 0.05
MAX_ACTUATED_SIGMAS = 6.0


def _check_branch(design: Design, theta1: np.ndarray, out: np.ndarray, sig) -> None:
    """The closed form solves two of the three closure equations exactly and normalises; it
    does not choose a working mode. Where its 2x2 system's lines are nearly parallel
    (``condition < BRANCH_CONDITION``, a small part of the workspace) and its answer puts a
    leg in another working mode than the design's, or does not give back the actuated
    readings through the inverse kinematics to ``MAX_ACTUATED_SIGMAS`` noise sigmas (another
    branch of the mechanism, often about half a turn away), and wherever the answer lies
    outside the design's joint limits, the sample is not ok (in place)."""
    status = out[:, COL_STATUS]
    okk = np.flatnonzero((status == OK) & (out[:, COL_CONDITION] < BRANCH_CONDITION))
    if okk.size:
        R = out[okk, COL_R].reshape(-1, 3, 3)
        w = design.intermediate_axes(theta1[okk])
        v = np.einsum("nij,kj->nki", R, design.platform_axes)
        s = np.einsum("nki,nki->nk", np.cross(design.base_axes, w), v)
        other = np.any(np.sign(s) != np.asarray(design.working_mode), axis=-1)
        ik = inverse_kinematics(design, R)
        d = np.abs(np.angle(np.exp(1j * (ik.theta1 - theta1[okk]))))
        other |= ~ik.ok | np.any(~(d <= MAX_ACTUATED_SIGMAS * np.asarray(sig)[:3]), axis=-1)
        out[okk[other], COL_STATUS] = INCONSISTENT
        out[okk[other], COL_CONSISTENCY] = _OTHER_BRANCH
    if design.limits is not None and design.limits.any:
        rest = np.flatnonzero(status == OK)
        if rest.size:
            Rr = out[rest, COL_R].reshape(-1, 3, 3)
            bad = outside_limits(design, mode_joints(design, Rr, theta1[rest])) >= 0
            out[rest[bad], COL_STATUS] = OUT_OF_LIMITS
            out[rest[bad], COL_CONSISTENCY] = _LIMITS


_NO_OFFSETS = (0.0,) * 9
_NO_DIRECTIONS = (1,) * 9

#: sensor name -> (leading leg, joint) of the passive joints
#: Passive sensor name -> (leading leg, joint 2 or 3) of its closed form.
PASSIVE_CODES = {name: (parse_sensor(name).leg, parse_sensor(name).joint) for name in PASSIVE}
#: Passive sensor name -> the four sensors read with it (the order of ``sigma``'s values).
_READ = {name: ACTUATED + (name,) for name in PASSIVE}
