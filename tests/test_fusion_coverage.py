"""Calibration of the estimator's verdicts: for samples it calls ok, the Mahalanobis distance
d^2 = e^T Sigma^-1 e of the true error (e = rotvec(R_est R_true^T), scipy) must follow a
chi-square with 3 dof, at regular poses and within 1 deg of a parallel singularity (found by
bisection on det(A) along random directions), for sensor sets of 3 to 9 joints, with and
without an initial orientation. Silent failures (ok but > 10 sigma off) must not happen.

The bounded test runs in a few seconds; ``-m slow`` runs the long campaign whose figures are
printed (``-s``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

import spmkin
from spmkin.fusion import estimate

DEG = math.pi / 180
SIG = 0.04 * DEG
CHI2_TAIL = stats.chi2.ppf(1 - 1e-4, 3)


def _reachable(design, R):
    return spmkin.inverse_kinematics(design, R).ok & (spmkin.serial_measure(design, R) > 2e-2)


def regular_poses(design, n, rng):
    out = []
    while len(out) < n:
        R = Rotation.from_rotvec(rng.normal(scale=0.35, size=(4 * n, 3))).as_matrix() @ \
            design.central_rotation(rng.uniform(-math.pi, math.pi, 4 * n))
        out.extend(R[_reachable(design, R)])
    return np.array(out[:n])


def _det_a(design, R):
    A, _B = spmkin.velocity_matrices(design, R)
    return np.linalg.det(A)


def near_singular_poses(design, n, rng, within=1 * DEG):
    """Poses within ``within`` (geodesic) of a parallel singularity: from regular poses along
    random directions, the first sign change of det(A) bracketed and bisected."""
    out = []
    steps = np.linspace(0.0, 2.0, 81)
    for _attempt in range(max(4, n // 4)):  # a design may have no singularity within reach
        if len(out) >= n:
            break
        R0 = regular_poses(design, 32, rng)
        axis = rng.normal(size=(32, 3))
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        for k in range(32):
            path = Rotation.from_rotvec(steps[:, None] * axis[k]).as_matrix() @ R0[k]
            ok = _reachable(design, path)
            det = _det_a(design, path)
            flips = np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(det[:-1]) != np.sign(det[1:])))
            if flips.size == 0:
                continue
            lo, hi = steps[flips[0]], steps[flips[0] + 1]
            f_lo = det[flips[0]]
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                f = _det_a(design, Rotation.from_rotvec(mid * axis[k]).as_matrix() @ R0[k])
                if np.sign(f) == np.sign(f_lo):
                    lo, f_lo = mid, f
                else:
                    hi = mid
            t = 0.5 * (lo + hi) + rng.uniform(-within, within)
            R = Rotation.from_rotvec(t * axis[k]).as_matrix() @ R0[k]
            if _reachable(design, R[None])[0]:
                out.append(R)
    return np.array(out[:n]).reshape(-1, 3, 3)


def random_cone_design(rng):
    while True:
        d = spmkin.Design(rng.uniform(40, 100) * DEG, rng.uniform(50, 120) * DEG,
                          rng.uniform(30, 100) * DEG, rng.uniform(-180, 180) * DEG,
                          base=("cone", rng.uniform(30, 100) * DEG),
                          working_mode=tuple(rng.choice([-1, 1], 3)))
        R = d.central_rotation(np.linspace(-math.pi, math.pi, 24))
        if _reachable(d, R).mean() > 0.5:
            return d


def sensor_sets(rng, n_per_size=2):
    """Sensor sets of 3 to 9 joints: the actuated three plus passive ones, and random ones."""
    sets = [spmkin.ACTUATED]
    for size in range(4, 10):
        for _ in range(n_per_size):
            extra = rng.choice(spmkin.PASSIVE, size - 3, replace=False)
            sets.append(spmkin.ACTUATED + tuple(sorted(extra)))
    for size in (4, 5, 7):  # without all the actuated ones: needs an initial
        names = rng.choice(spmkin.ALL_SENSORS, size, replace=False)
        sets.append(tuple(sorted(names)))
    return sets


def campaign(design, R_true, sets, rng, initial_spread=2 * DEG):
    """Per (sensor set, with/without initial): d^2 of ok samples, silent failures, flags."""
    n = R_true.shape[0]
    if n == 0:
        return {"d2": np.empty(0), "cases": 0, "ok": 0, "silent": 0, "flagged": 0, "tail": 0}
    joints = spmkin.inverse_kinematics(design, R_true).joints
    out = {"d2": [], "cases": 0, "ok": 0, "silent": 0, "flagged": 0, "tail": 0}
    for sensors in sets:
        cols = [spmkin.ALL_SENSORS.index(s) for s in sensors]
        z = joints[:, cols] + rng.normal(scale=SIG, size=(n, len(sensors)))
        readings = {s: np.angle(np.exp(1j * z[:, i])) for i, s in enumerate(sensors)}
        init = Rotation.from_rotvec(rng.normal(scale=initial_spread, size=(n, 3))).as_matrix() \
            @ R_true
        for initial in (None, init):
            if initial is None and not all(s in sensors for s in spmkin.ACTUATED):
                continue
            est = estimate(design, readings, SIG, initial=initial)
            ok = est.ok
            e = Rotation.from_matrix(np.einsum("nij,nkj->nik", est.R[ok], R_true[ok])
                                     ).as_rotvec()
            d2 = np.einsum("ni,nij,nj->n", e, np.linalg.inv(est.covariance[ok]), e)
            out["d2"].append(d2)
            out["cases"] += n
            out["ok"] += int(ok.sum())
            out["flagged"] += int((~ok).sum())
            out["silent"] += int((d2 > 100).sum())
            out["tail"] += int((d2 > CHI2_TAIL).sum())
    out["d2"] = np.concatenate(out["d2"])
    return out


def _summary(name, res):
    ks = stats.kstest(res["d2"], stats.chi2(3).cdf).pvalue
    return (f"{name}: cases {res['cases']}, ok {res['ok']}, flagged "
            f"{res['flagged'] / max(res['cases'], 1):.4f}, silent {res['silent']}, "
            f"tail(>ppf 1-1e-4) {res['tail'] / max(res['ok'], 1):.2e}, KS p {ks:.3g}"), ks


def test_ok_verdicts_are_calibrated_at_regular_and_near_singular_poses(haptic, agile_eye):
    rng = np.random.default_rng(2024)
    total = {"d2": [], "ok": 0, "silent": 0, "tail": 0}
    designs = [haptic, agile_eye, random_cone_design(rng)]
    for design in designs:
        sets = sensor_sets(rng, n_per_size=1)
        for poses in (regular_poses(design, 25, rng), near_singular_poses(design, 12, rng)):
            res = campaign(design, poses, sets, rng)
            total["d2"].append(res["d2"])
            for k in ("ok", "silent", "tail"):
                total[k] += res[k]
            assert res["silent"] == 0
    d2 = np.concatenate(total["d2"])
    assert total["ok"] > 1000
    assert stats.kstest(d2, stats.chi2(3).cdf).pvalue > 1e-3
    # about 1e-4 of the ok samples beyond the 1 - 1e-4 quantile: at most a few here
    assert total["tail"] <= 3


@pytest.mark.slow
def test_long_calibration_campaign(haptic, agile_eye):
    rng = np.random.default_rng(7)
    lines = []
    all_d2 = []
    silent = 0
    classes = [("haptic", haptic), ("agile_eye", agile_eye)] + \
        [(f"cone{k}", random_cone_design(rng)) for k in range(4)]
    for name, design in classes:
        sets = sensor_sets(rng, n_per_size=2)
        for kind, poses in (("regular", regular_poses(design, 400, rng)),
                            ("near-singular", near_singular_poses(design, 200, rng))):
            res = campaign(design, poses, sets, rng)
            line, _ = _summary(f"{name} {kind}", res)
            lines.append(line)
            all_d2.append(res["d2"])
            silent += res["silent"]
    d2 = np.concatenate(all_d2)
    ks = stats.kstest(d2, stats.chi2(3).cdf).pvalue
    print("\n" + "\n".join(lines))
    print(f"all: ok {d2.size}, KS p {ks:.3g}, tail {(d2 > CHI2_TAIL).mean():.2e}, "
          f"silent {silent}")
    assert silent == 0
    assert ks > 1e-3
    assert (d2 > CHI2_TAIL).mean() < 5e-4
