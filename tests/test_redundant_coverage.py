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


def near_singular_poses(design, rng, n, max_distance=1.0 * DEG, reach=1.2, steps=40,
                        return_singular=False):
    """Up to n reachable poses within ``max_distance`` (geodesic) of a parallel singularity.

    From reachable poses, walk along random directions; where det(A) changes sign between
    two reachable grid points, bisect to the singular pose, then step a uniform distance in
    [-max_distance, max_distance] along the direction."""
    R0 = regular_poses(design, rng, 4 * n)
    if len(R0) == 0:
        return (R0, R0) if return_singular else R0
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
    t_sing = 0.5 * (lo + hi)
    R = at(t_sing + rng.uniform(-max_distance, max_distance, m))
    keep = np.flatnonzero(has & _reachable(design, R))[:n]
    if return_singular:
        return R[keep], at(t_sing)[keep]
    return R[keep]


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
        x = np.linalg.solve(sol.covariance[ok], e[:, :, None])[:, :, 0]
        d2[ok] = np.einsum("ni,ni->n", e, x)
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


def summary(rows):
    """Totals per design class and overall from :func:`campaign` rows."""
    out = {}
    for key in sorted({r["cls"] for r in rows}) + ["all"]:
        sel = [r for r in rows if key in ("all", r["cls"])]
        n = sum(r["n"] for r in sel)
        n_ok = sum(r["n_ok"] for r in sel)
        d2 = np.concatenate([r["d2"] for r in sel])
        out[key] = dict(n=n, n_ok=n_ok, flagged=1 - n_ok / n,
                        tail_1e4=float(np.mean(d2 > CHI2_1E4)),
                        silent=sum(r["silent"] for r in sel),
                        ks_p=stats.kstest(d2, "chi2", args=(3,)).pvalue)
    return out


# ----------------------------------------------------------------------------- tests
SIGMAS = (0.04 * DEG, 0.2 * DEG)


@pytest.fixture(scope="module")
def pose_sets():
    """Per pose kind: [(design class, design, poses)] for haptic, agile_eye, 2 random designs."""
    rng = np.random.default_rng(20261214)
    classes = design_classes(rng, 2)
    out = {"regular": [], "near-singular": []}
    for cls, design in classes:
        out["regular"].append((cls, design, regular_poses(design, rng, 30)))
        out["near-singular"].append((cls, design, near_singular_poses(design, rng, 30)))
    return out


def test_near_singular_poses_are_within_1_deg_of_det_a_zero():
    rng = np.random.default_rng(4)
    for design in (spmkin.Design.preset("haptic"), random_design(np.random.default_rng(11))):
        R, S = near_singular_poses(design, rng, 20, return_singular=True)
        assert len(R) >= 10
        assert np.all(spmkin.geodesic_angle(R, S) <= 1.0 * DEG + 1e-12)
        assert _reachable(design, R).all()
        # S is on det(A) = 0: det(A) changes sign across it within 1e-9 rad
        A, _ = spmkin.velocity_matrices(design, S)
        scale = np.prod(np.linalg.norm(A, axis=-1), axis=-1)
        assert np.all(np.abs(np.linalg.det(A)) / scale < 1e-6)


@pytest.mark.parametrize("kind", ["regular", "near-singular"])
@pytest.mark.parametrize("sensor", spmkin.PASSIVE)
def test_ok_samples_are_within_their_covariance(pose_sets, sensor, kind):
    """d^2 of the ok samples is chi-square 3 (KS), with no excess in the far tail, pooled
    over haptic, agile_eye and random designs and noise 0.04 and 0.2 deg."""
    rng = np.random.default_rng(spmkin.PASSIVE.index(sensor) + 10 * (kind == "regular"))
    d2s, n, n_ok = [], 0, 0
    for _cls, design, poses in pose_sets[kind]:
        if len(poses) == 0:
            continue
        for sigma in SIGMAS:
            ok, d2, err, sig = mahalanobis(design, poses, sensor, sigma, 30, rng)
            d2s.append(d2[ok])
            n += ok.size
            n_ok += int(ok.sum())
            assert np.all(err[ok] <= 6 * sig[ok])
    d2 = np.concatenate(d2s)
    assert n_ok >= 2000 and n_ok / n > 0.3
    assert stats.kstest(d2, "chi2", args=(3,)).pvalue > 1e-3
    # the 1e-4 tail: Poisson(n_ok * 1e-4) counts, at most ~8 sigma of it
    assert np.sum(d2 > CHI2_1E4) <= n_ok * 1e-4 + 8 * math.sqrt(n_ok * 1e-4) + 1
    assert np.sum(d2 > CHI2_1E6) <= 1


def _old_verdict(sol):
    """The verdict before the covariance: condition >= 0.05 and residual <= 0.05."""
    return (sol.condition >= 0.05) & (sol.residual <= 0.05)


def test_old_silent_failures_are_now_flagged_or_within_sigma():
    """Noisy haptic readings (0.04 deg) at regular poses and near its parallel singularities
    where the old verdict said ok on an answer more than 1 deg off (the 8.8 deg case of
    theta3A): now not ok, or within 5 stated sigmas."""
    rng = np.random.default_rng(5)
    design = spmkin.Design.preset("haptic")
    poses = np.concatenate([regular_poses(design, rng, 100),
                            near_singular_poses(design, rng, 100)])
    caught = {}
    for sensor in spmkin.PASSIVE:
        t1, v = true_joints(design, poses, sensor)
        t1, v, Rt = (np.repeat(a, 20, axis=0) for a in (t1, v, poses))
        t1n = t1 + rng.normal(scale=0.04 * DEG, size=t1.shape)
        vn = v + rng.normal(scale=0.04 * DEG, size=v.shape)
        raw = spmkin.forward_kinematics_redundant(design, t1n, sensor, vn, min_margin=0,
                                                  max_sigma=np.inf, max_nonlinearity=np.inf)
        err = spmkin.geodesic_angle(raw.R, Rt)
        old_bad = _old_verdict(raw) & (err > 1.0 * DEG)
        new = spmkin.forward_kinematics_redundant(design, t1n, sensor, vn)
        assert np.all(~new.ok[old_bad] | (err[old_bad] <= 5 * new.sigma[old_bad]))
        caught[sensor] = int(old_bad.sum())
    assert sum(caught.values()) >= 50 and caught["theta3A"] >= 5, caught


def test_alpha2_90_flip_is_no_longer_ok():
    """alpha2 = 90 deg (agile_eye), theta2A: noise lifts the condition of the singular system
    above the old threshold and half the answers are turned by about 180 deg."""
    rng = np.random.default_rng(6)
    design = spmkin.Design.preset("agile_eye")
    poses = regular_poses(design, rng, 100)
    t1, v = true_joints(design, poses, "theta2A")
    t1, v, Rt = (np.repeat(a, 10, axis=0) for a in (t1, v, poses))
    t1n = t1 + rng.normal(scale=0.2 * DEG, size=t1.shape)
    vn = v + rng.normal(scale=0.2 * DEG, size=v.shape)
    raw = spmkin.forward_kinematics_redundant(design, t1n, "theta2A", vn, min_margin=0,
                                              max_sigma=np.inf, max_nonlinearity=np.inf)
    err = spmkin.geodesic_angle(raw.R, Rt)
    assert np.sum(_old_verdict(raw) & (err > 90 * DEG)) >= 10
    new = spmkin.forward_kinematics_redundant(design, t1n, "theta2A", vn, sigma=0.2 * DEG)
    assert not new.ok.any()
    assert (new.status == spmkin.status.Status.ILL_POSED).all()


@pytest.mark.slow
def test_campaign(request):
    """The long campaign (run with ``-m slow``): 14 designs, 2 pose kinds, 6 sensors, 2 noise
    levels, 60 poses x 100 draws each."""
    expr = request.config.getoption("markexpr") or ""
    if "slow" not in expr or "not slow" in expr:
        pytest.skip("long campaign: run with -m slow")
    rows = campaign(seed=3, n_random=12, n_poses=60, reps=100)
    tot = summary(rows)
    for key, t in tot.items():
        print(key, t)
    allr = tot["all"]
    assert allr["n"] > 1_000_000
    assert allr["ks_p"] > 1e-3
    assert allr["tail_1e4"] < 1.5e-4
    assert allr["silent"] <= 5


def test_a_branch_jump_of_a_nearly_parallel_system_is_not_ok():
    """Found by a hostile review: orbita3d, theta2C, readings 0.08 deg off the truth; the
    2x2 system's lines are nearly parallel (condition 1e-3) and the answer jumped half a turn
    while its first-order margin looked fine. It must not be reported ok."""
    import spmkin

    r = np.radians
    d = spmkin.Design.preset("orbita3d")
    R_true = spmkin.rotation_from_euler(*r([113.0288, 54.5769, 31.9175]))
    sol = spmkin.forward_kinematics_redundant(d, r([-155.844, 81.752, 145.1875]), "theta2C",
                                              r(91.9921), sigma=r(0.05))
    assert spmkin.geodesic_angle(sol.R, R_true) > 1.0 or not np.isfinite(sol.R).all()
    assert not sol.ok and "another branch" in sol.reason
