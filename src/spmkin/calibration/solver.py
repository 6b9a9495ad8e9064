"""The solver: Levenberg-Marquardt on the Schur complement of the orientations, with an
optional Huber weighting (iteratively reweighted), see :mod:`spmkin.calibration.solve`.

Examples
--------
>>> robust_weights(np.array([[1.0, 6.0]]), 3.0).tolist()
[[1.0, 0.5]]
"""

from __future__ import annotations

import math

import numpy as np

from .model import rodrigues
from .problem import evaluate


def robust_weights(r: np.ndarray, k: float | None) -> np.ndarray:
    if k is None:
        return np.ones_like(r)
    a = np.abs(r)
    return np.where(a <= k, 1.0, k / np.maximum(a, 1e-300))


def _cost(r: np.ndarray, k: float | None) -> float:
    if k is None:
        return 0.5 * float(np.sum(r * r))
    a = np.abs(r)
    return float(np.sum(np.where(a <= k, 0.5 * r * r, k * a - 0.5 * k * k)))


def _schur(JR, Jp, r, lam, free):
    """The damped Schur-complement step: (dp over free, dR (n, 3))."""
    H = np.einsum("nmi,nmj->nij", JR, JR)
    Hd = H + lam * (H * np.eye(3))
    Hinv = np.linalg.inv(Hd)
    gR = np.einsum("nmi,nm->ni", JR, r)
    Jf = Jp[:, :, free]
    if Jf.shape[2]:
        A = np.einsum("nmi,nmj->nij", JR, Jf)
        HA = Hinv @ A
        P = np.einsum("nmi,nmj->ij", Jf, Jf)
        S = P + lam * np.diag(np.diag(P)) - np.einsum("nki,nkj->ij", A, HA)
        b = np.einsum("nmi,nm->i", Jf, r) - np.einsum("nki,nk->i", HA, gR)
        dp = -np.linalg.solve(S, b)
        dR = -np.einsum("nij,nj->ni", Hinv, gR + A @ dp)
    else:
        dp = np.zeros(0)
        dR = -np.einsum("nij,nj->ni", Hinv, gR)
    return dp, dR


def information(JR: np.ndarray, Jp: np.ndarray) -> np.ndarray:
    """The parameter information with the orientations eliminated: sum over poses of
    ``Jp^T (I - JR (JR^T JR)^-1 JR^T) Jp`` (p, p).

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.calibration.solve import Problem, calibrate, evaluate, information
    >>> from spmkin.calibration.model import ALL_PARAMETERS, Chart
    >>> from spmkin.sensors import ALL_SENSORS
    >>> from ..inverse import inverse_kinematics
    >>> from .simulate import random_poses
    >>> d = Design.preset("haptic")
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> chart = Chart(d)
    >>> sel = np.array([ALL_PARAMETERS.index(f"offset_{s}") for s in sensors])
    >>> idx = np.array([ALL_SENSORS.index(s) for s in sensors])
    >>> R = random_poses(d, 6, seed=0)  # reachable poses
    >>> z = inverse_kinematics(d, R).joints[:, idx]  # noise-free readings, zero offsets
    >>> prob = Problem(chart, sel, sensors, idx, np.ones(4), np.full(4, 1e-3), z, None, 1.0)
    >>> ev = evaluate(prob, np.zeros(4), R, np.arange(6))
    >>> S = information(ev.JR, ev.Jp)
    >>> S.shape, bool(np.allclose(S, S.T))
    ((4, 4), True)
    >>> int(np.linalg.matrix_rank(S, tol=1e-6 * np.abs(S).max()))  # the 4 offsets determined
    4
    """
    H = np.einsum("nmi,nmj->nij", JR, JR)
    A = np.einsum("nmi,nmj->nij", JR, Jp)
    return np.einsum("nmi,nmj->ij", Jp, Jp) - np.einsum("nki,nkj->ij", A,
                                                       np.linalg.solve(H, A))


def gauss_newton(prob, x, R, poses, free, k, max_iter, tol=1e-10):
    """Levenberg-Marquardt on (x[free], R[poses]); returns (x, R, iterations, converged)."""
    lam = 1e-3
    ev = evaluate(prob, x, R, poses)
    cost = _cost(ev.r, k)
    it = 0
    converged = False
    while it < max_iter:
        w = np.sqrt(robust_weights(ev.r, k))
        r, JR, Jp = ev.r * w, ev.JR * w[..., None], ev.Jp * w[..., None]
        while True:
            dp, dR = _schur(JR, Jp, r, lam, free)
            x_new = x.copy()
            x_new[free] += dp
            R_new = R.copy()
            R_new[poses] = rodrigues(dR) @ R[poses]
            trial = evaluate(prob, x_new, R_new, poses, jac=False)
            new_cost = _cost(trial.r, k) if trial.ok.all() else math.inf
            if new_cost <= cost:
                break
            lam *= 5.0
            if lam > 1e10:
                return x, R, it, converged
        it += 1
        step = max(float(np.max(np.abs(dp), initial=0.0)), float(np.max(np.abs(dR))))
        decrease = cost - new_cost
        x, R, cost = x_new, R_new, new_cost
        lam = max(lam / 3.0, 1e-9)
        if step < 1e-12 or decrease <= tol * max(cost, 1e-300) or cost < 1e-24:
            converged = True
            break
        ev = evaluate(prob, x, R, poses)
    return x, R, it, converged

