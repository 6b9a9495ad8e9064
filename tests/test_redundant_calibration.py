"""Calibration of the redundant closed form's covariance (Monte Carlo against the truth).

For noisy readings (true joint angle + N(0, sigma) on theta1A-C and the 4th sensor) the
samples the solver reports ok must be within their stated covariance: the Mahalanobis
``d^2 = e^T Sigma^-1 e`` (``e`` the rotation vector of ``R_est R_true^T``, scipy) follows
chi-square with 3 degrees of freedom, with no excess in the far tail. Poses: regular ones around
the central position, and poses within 1 deg of a parallel singularity (found by bisection on
``det(A)`` along random directions from reachable poses); designs: haptic, agile_eye and random
cone designs. The long campaign is :func:`campaign` (``-m slow``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

import spmkin

DEG = math.pi / 180.0
CHI2_1E4 = stats.chi2.ppf(1 - 1e-4, 3)
CHI2_1E6 = stats.chi2.ppf(1 - 1e-6, 3)


def random_design(rng) -> spmkin.Design:
    """A random cone design (angles drawn in ranges where most have a workspace)."""
    a1, a2, beta = rng.uniform(35, 105), rng.uniform(40, 120), rng.uniform(30, 100)
    eta0, gamma = rng.uniform(-180, 180), rng.uniform(30, 100)
    mode = tuple(int(s) for s in rng.choice([-1, 1], 3))
    return spmkin.Design(a1 * DEG, a2 * DEG, beta * DEG, eta0 * DEG, ("cone", gamma * DEG),
                         mode, name="random")


def _reachable(design, R):
    return spmkin.inverse_kinematics(design, R).ok


def regular_poses(design, rng, n, spread=0.4):
    """Up to n reachable poses around the central position (phi uniform)."""
    m = 8 * n
    R = Rotation.from_rotvec(rng.normal(scale=spread, size=(m, 3))).as_matrix() @ \
        design.central_rotation(rng.uniform(-np.pi, np.pi, m))
    return R[_reachable(design, R)][:n]


def _det_a(design, R):
    A, _ = spmkin.velocity_matrices(design, R)
    with np.errstate(invalid="ignore"):
        return np.linalg.det(A)


def near_singular_poses(design, rng, n, max_distance=1.0 * DEG, reach=1.2, steps=40):
    """Up to n reachable poses within ``max_distance`` (geodesic) of a parallel singularity.

    From reachable poses, walk along random directions; where det(A) changes sign between
    two reachable grid points, bisect to the singular pose, then step a uniform distance in
    [-max_distance, max_distance] along the direction."""
    R0 = regular_poses(design, rng, 4 * n)
    if len(R0) == 0:
        return R0
    m = len(R0)
    axis = rng.normal(size=(m, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    t = np.linspace(0.0, reach, steps + 1)

    def at(tt):
        return Rotation.from_rotvec(axis * np.asarray(tt)[..., None]).as_matrix() @ R0

    dets = np.stack([_det_a(design, at(np.full(m, tk))) for tk in t], axis=1)
    oks = np.stack([_reachable(design, at(np.full(m, tk))) for tk in t], axis=1)
    change = (np.sign(dets[:, 1:]) != np.sign(dets[:, :-1])) & oks[:, 1:] & oks[:, :-1]
    has = change.any(axis=1)
    k = np.argmax(change, axis=1)
    lo, hi = t[k], t[k + 1]
    dlo = dets[np.arange(m), k]
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        dm = _det_a(design, at(mid))
        same = np.sign(dm) == np.sign(dlo)
        lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
    ts = 0.5 * (lo + hi) + rng.uniform(-max_distance, max_distance, m)
    R = at(ts)
    keep = has & _reachable(design, R)
    return R[keep][:n]


def true_joints(design, R, sensor):
    ik = spmkin.inverse_kinematics(design, R)
    j, leg = int(sensor[5]), "ABC".index(sensor[6])
    return ik.theta1, (ik.theta2 if j == 2 else ik.theta3)[..., leg]


def mahalanobis(design, R, sensor, sigma, reps, rng, **kw):
    """Noisy solves of every pose ``reps`` times: (ok, d2, err, sigma_est), each (n * reps,)."""
    t1, v = true_joints(design, R, sensor)
    t1 = np.repeat(t1, reps, axis=0)
    v = np.repeat(v, reps, axis=0)
    Rt = np.repeat(R, reps, axis=0)
    t1n = t1 + rng.normal(scale=sigma, size=t1.shape)
    vn = v + rng.normal(scale=sigma, size=v.shape)
    sol = spmkin.forward_kinematics_redundant(design, t1n, sensor, vn, sigma=sigma, **kw)
    ok = sol.ok
    d2 = np.full(ok.shape, np.nan)
    err = np.full(ok.shape, np.nan)
    if ok.any():
        e = Rotation.from_matrix(sol.R[ok] @ np.swapaxes(Rt[ok], -1, -2)).as_rotvec()
        d2[ok] = np.einsum("ni,ni->n", e, np.linalg.solve(sol.covariance[ok], e[:, :, None])[:, :, 0])
        err[ok] = np.linalg.norm(e, axis=1)
    return ok, d2, err, sol.sigma


def design_classes(rng, n_random):
    out = [("haptic", spmkin.Design.preset("haptic")),
           ("agile_eye", spmkin.Design.preset("agile_eye"))]
    while sum(name == "random" for name, _ in out) < n_random:
        d = random_design(rng)
        if len(regular_poses(d, rng, 4)) >= 4:
            out.append(("random", d))
    return out


def campaign(seed=1, n_random=12, n_poses=40, reps=50, sigmas=(0.04 * DEG, 0.2 * DEG),
             sensors=spmkin.PASSIVE, **kw):
    """Noisy solves over designs x pose kinds x sensors x noise levels; per group the KS
    p-value of d^2 against chi-square 3 and the tail counts. Returns (rows, totals)."""
    rng = np.random.default_rng(seed)
    rows = []
    for cls, design in design_classes(rng, n_random):
        for kind, poses in (("regular", regular_poses(design, rng, n_poses)),
                            ("near-singular", near_singular_poses(design, rng, n_poses))):
            if len(poses) == 0:
                continue
            for sigma in sigmas:
                for sensor in sensors:
                    ok, d2, err, sig = mahalanobis(design, poses, sensor, sigma, reps, rng,
                                                   **kw)
                    good = d2[ok]
                    rows.append(dict(
                        cls=cls, kind=kind, sigma_deg=sigma / DEG, sensor=sensor, n=ok.size,
                        n_ok=int(ok.sum()), d2=d2[ok], sig=sig[ok], err=err[ok],
                        ks_p=stats.kstest(good, "chi2", args=(3,)).pvalue if good.size else 1.0,
                        tail_1e4=int((good > CHI2_1E4).sum()),
                        silent=int(((good > CHI2_1E6) | (err[ok] > 5 * sig[ok])).sum())))
    return rows


# ----------------------------------------------------------------------------- tests
def _pooled(design, poses, sigma, rng, reps):
    d2s = []
    n = n_ok = 0
    for sensor in spmkin.PASSIVE:
        ok, d2, _, _ = mahalanobis(design, poses, sensor, sigma, reps, rng)
        d2s.append(d2[ok])
        n += ok.size
        n_ok += int(ok.sum())
    return np.concatenate(d2s), n, n_ok
