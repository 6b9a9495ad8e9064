"""Experiment design: the poses that tell the most about the calibration parameters.

Pose i contributes the information ``M_i = Jp_i^T (I - JR_i H_i^-1 JR_i^T) Jp_i`` about the
parameters once its own orientation is eliminated (:func:`.solve.information`), a matrix of
rank ``m - 3``: ``M_i = U_i U_i^T`` with ``U_i = Jp_i^T Q_i``, ``Q_i`` an orthonormal basis of
the readings' directions that no change of the orientation explains. The plan is D-optimal:
greedy over a pool of reachable, well-conditioned candidate poses, each step adding the pose
that most increases ``log det(A)``, ``A = eps I + sum M_i``, by the determinant lemma
``log det(I + U_i^T A^-1 U_i)`` and a Woodbury update of ``A^-1`` (O(pool p^2) per step).
Parameters the pool cannot determine (gauges, equivalences) are held as in :func:`calibrate`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..boundary import as_sigma
from ..design import Design
from ..errors import InputError
from ..inverse import inverse_kinematics
from ..sensors import ALL_SENSORS
from .checks import count, real_in, seed_value
from .model import ALL_PARAMETERS, Chart, resolve_parameters
from .simulate import DEFAULT_SENSORS, random_poses
from .solve import Problem, choose_held, evaluate, gauge_spans, information

DEFAULT_SIGMA = math.radians(0.04)


@dataclass(frozen=True)
class PosePlan:
    """The result of :func:`calibration_poses`.

    Attributes
    ----------
    R : (n, 3, 3) the planned orientations.
    parameters : tuple of str  the parameters planned for (held ones excluded).
    held : dict name -> reason
    sigma_planned, sigma_random : dict name -> rad
        Predicted 1-sigma of each parameter from the planned poses and from n random poses
        of the same pool.

    Examples
    --------
    >>> plan = calibration_poses(Design.preset("haptic"), 10, "offsets", candidates=60)
    >>> plan.R.shape, plan.parameters[:2]
    ((10, 3, 3), ('offset_theta1A', 'offset_theta1B'))
    >>> all(plan.sigma_planned[n] > 0 for n in plan.parameters)
    True
    """

    R: np.ndarray
    parameters: tuple[str, ...]
    held: dict
    sigma_planned: dict
    sigma_random: dict

    def table(self) -> str:
        """Markdown: predicted 1-sigma (deg), planned vs random.

        Examples
        --------
        >>> plan = PosePlan(np.zeros((0, 3, 3)), ("offset_theta3A",), {},
        ...                 {"offset_theta3A": math.radians(0.01)},
        ...                 {"offset_theta3A": math.radians(0.02)})
        >>> print(plan.table().splitlines()[2])
        | offset_theta3A | 0.01000 | 0.02000 | 2.00 |
        """
        lines = ["| parameter | planned 1-sigma (deg) | random 1-sigma (deg) | ratio |",
                 "| --- | --- | --- | --- |"]
        for n in self.parameters:
            a, b = self.sigma_planned[n], self.sigma_random[n]
            lines.append(f"| {n} | {math.degrees(a):.5f} | {math.degrees(b):.5f} | "
                         f"{b / a:.2f} |")
        return "\n".join(lines)


def _contributions(design, R, names, sensors, sigma):
    """Per pose U_i (N, p, m - 3) and the problem's held parameters."""
    chart = Chart(design, azimuth=[f"azimuth_w0{k}" in names for k in "ABC"])
    sel = np.array([ALL_PARAMETERS.index(n) for n in names], dtype=np.int64)
    idx = np.array([ALL_SENSORS.index(s) for s in sensors], dtype=np.int64)
    joints = inverse_kinematics(design, R).joints
    z = np.array(design.directions, float)[idx] * joints[:, idx] + \
        np.array(design.offsets)[idx]
    prob = Problem(chart, sel, tuple(sensors), idx, np.array(design.directions, float)[idx],
                    sigma, z, None, 1.0)
    ev = evaluate(prob, np.zeros(len(sel)), R, np.arange(len(R)))
    keep = ev.ok
    JR, Jp = ev.JR[keep], ev.Jp[keep]
    Uq, _, _ = np.linalg.svd(JR, full_matrices=True)
    Q = Uq[:, :, 3:]  # (N, m, m - 3)
    U = np.einsum("nmp,nmk->npk", Jp, Q)
    return U, keep, chart, sel, JR, Jp


def calibration_poses(design: Design, n: int, params="offsets",
                      sensors: Sequence[str] = DEFAULT_SENSORS, sigma=DEFAULT_SIGMA, *,
                      candidates: int | None = None, seed: int = 0,
                      max_reach: float = 0.95) -> PosePlan:
    """n poses of the reachable workspace that maximise the information about ``params``.

    Parameters
    ----------
    design : Design
        The nominal design.
    n : int
        Number of poses.
    params : as in :func:`calibrate`
    sensors : the sensors read (at least four)
    sigma : float or mapping sensor -> float
        Sensor noise (rad), for the predicted sigmas.
    candidates : int, optional
        Size of the pool of random reachable poses (default ``max(2000, 4 n)``).
    seed : int
    max_reach : float
        Margin to the workspace boundary of the candidates (``IKSolution.reach``), so that an
        as-built device reaches the planned poses too.

    Returns
    -------
    PosePlan

    Examples
    --------
    >>> import math
    >>> plan = calibration_poses(Design.preset("haptic"), 40, "offsets", candidates=400)
    >>> plan.R.shape
    (40, 3, 3)
    """
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")
    n = count(n, "n", 1)
    seed = seed_value(seed)
    if candidates is not None:
        candidates = count(candidates, "candidates", 1)
    max_reach = real_in(max_reach, "max_reach", 0.0, 1.0, low_open=True)
    sensors = tuple(sensors)
    if len(sensors) < 4:
        raise InputError(f"Expected sensors with at least 4 sensors, got {list(sensors)}")
    sig = as_sigma(sigma, sensors)
    names, _notes = resolve_parameters(params, sensors)
    pool = int(candidates or max(2000, 4 * n))
    if pool < n:
        raise InputError(f"Expected candidates with at least n = {n}, got {pool}")
    R = random_poses(design, pool, seed, sensors=sensors, max_reach=max_reach)
    U, keep, chart, sel, JR, Jp = _contributions(design, R, names, sensors, sig)
    R = R[keep]
    S = information(JR, Jp)
    held_pos, free = choose_held(S, list(names), math.inf, gauge_spans(chart, sel))
    held = {names[i]: why for i, why in sorted(held_pos.items())}
    Uf = U[:, free]
    p = len(free)
    if p == 0:
        raise InputError(f"params: none of {list(names)} is determined by these sensors")
    Mtot = np.einsum("npk,nqk->pq", Uf, Uf)
    eps = 1e-6 * float(np.trace(Mtot)) / p / len(R)
    Ainv = np.eye(p) / eps
    picked: list[int] = []
    avail = np.ones(len(R), bool)
    k = Uf.shape[2]
    for _ in range(min(n, len(R))):
        W = np.einsum("pq,nqk->npk", Ainv, Uf)
        G = np.einsum("npk,npl->nkl", Uf, W) + np.eye(k)
        sign, logdet = np.linalg.slogdet(G)
        logdet[~avail] = -np.inf
        i = int(np.argmax(logdet))
        picked.append(i)
        avail[i] = False
        Wi = W[i]
        Ainv = Ainv - Wi @ np.linalg.solve(G[i], Wi.T)
    chosen = np.array(picked)

    def sig_of(rows):
        M = np.einsum("npk,nqk->pq", Uf[rows], Uf[rows])
        cov = np.linalg.pinv(M)
        return {names[f]: float(math.sqrt(max(cov[q, q], 0.0))) for q, f in enumerate(free)}

    rnd = np.arange(min(n, len(R)))  # the pool is random: its first n poses are a random set
    return PosePlan(R[chosen], tuple(names[f] for f in free), held, sig_of(chosen),
                    sig_of(rnd))
