"""Randomized campaign of :func:`spmkin.estimate` near parallel singularities of coaxial and
general designs (issue 17): poses within 1 deg of det(A) = 0 (bracketed along random directions
and bisected), four- and five-sensor sets, with and without an initial orientation.

For every ok sample the Mahalanobis distance d^2 = e^T Sigma^-1 e of the true error must follow
chi-square with 3 dof: no silent failure (ok and d^2 > chi2_3(1 - 1e-6)), and a tail beyond
chi2_3(1 - 1e-4) of about 1e-4 per design class. The bounded test runs in seconds; ``-m slow``
runs the long campaign (its figures are printed with ``-s``; ``python
tests/test_estimate_campaign.py SEED SCALE`` prints them too).
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

import spmkin
from spmkin.fusion import estimate

sys.path.insert(0, os.path.dirname(__file__))
from test_fusion_coverage import (  # noqa: E402
    _det_a,
    _reachable,
    random_cone_design,
    regular_poses,
)

DEG = math.pi / 180
SIG = 0.04 * DEG
SILENT = stats.chi2.ppf(1 - 1e-6, 3)
TAIL = stats.chi2.ppf(1 - 1e-4, 3)


def _unit(a):
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def _closes(design):
    R = Rotation.random(64, random_state=1).as_matrix()
    return spmkin.inverse_kinematics(design, R).ok.mean() > 0.05


def random_coaxial_design(rng):
    while True:
        try:
            d = spmkin.Design.coaxial(rng.uniform(60, 130) * DEG, rng.uniform(60, 120) * DEG,
                                      rng.uniform(50, 130) * DEG,
                                      eta0=rng.uniform(-180, 180) * DEG,
                                      sigma0=rng.uniform(-180, 180) * DEG,
                                      working_mode=tuple(rng.choice([-1, 1], 3)))
        except spmkin.DesignError:
            continue
        if _closes(d):
            return d


def random_general_design(rng):
    """Per-leg random axes (as conftest.general_designs' "random"), or a symmetric/coaxial
    design perturbed per leg by up to 2 deg (an as-built device)."""
    while True:
        if rng.uniform() < 0.5:
            u = _unit(rng.normal(size=(3, 3)))
            a1 = rng.uniform(30, 150, size=3) * DEG
            m = _unit(np.cross(u, _unit(rng.normal(size=(3, 3)))))
            w0 = np.cos(a1)[:, None] * u + np.sin(a1)[:, None] * m
            vp = _unit(rng.normal(size=(3, 3)))
            a2 = rng.uniform(40, 140, size=3) * DEG
            mode = tuple(rng.choice([-1, 1], 3))
            sym = None
        else:
            base = random_coaxial_design(rng) if rng.uniform() < 0.5 else random_cone_design(rng)
            s = 2 * DEG
            u = np.array(base.base_axes) + rng.normal(scale=s, size=(3, 3))
            w0 = np.array(base.w0) + rng.normal(scale=s, size=(3, 3))
            vp = np.array(base.platform_axes) + rng.normal(scale=s, size=(3, 3))
            a2 = np.array(base.alpha2_legs) + rng.normal(scale=s, size=3)
            mode = base.working_mode
            sym = base.symmetry_axis
        try:
            d = spmkin.Design.from_axes(u, w0, a2, vp, mode, symmetry_axis=sym)
        except spmkin.DesignError:
            continue
        if _closes(d):
            return d


def near_singular_poses(design, n, rng, within=1 * DEG, per_bracket=8):
    """Poses within ``within`` (rad, along the path) of a parallel singularity: from regular
    poses along random directions, the first sign change of det(A) bracketed and bisected,
    then ``per_bracket`` poses drawn uniformly within +-within of it."""
    out = []
    steps = np.linspace(0.0, 2.0, 81)
    for _attempt in range(6):  # a design may have no singularity within reach
        if len(out) >= n:
            break
        R0 = regular_poses(design, 32, rng)
        axis = _unit(rng.normal(size=(32, 3)))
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
            for t in 0.5 * (lo + hi) + rng.uniform(-within, within, per_bracket):
                R = Rotation.from_rotvec(t * axis[k]).as_matrix() @ R0[k]
                if _reachable(design, R[None])[0]:
                    out.append(R)
    return np.array(out[:n]).reshape(-1, 3, 3)


def sensor_sets(rng, n5=2):
    """The actuated three plus each passive sensor (four), plus ``n5`` random pairs (five)."""
    sets = [spmkin.ACTUATED + (p,) for p in spmkin.PASSIVE]
    for _ in range(n5):
        sets.append(spmkin.ACTUATED + tuple(sorted(rng.choice(spmkin.PASSIVE, 2, replace=False))))
    return sets


def run(design, R_true, sets, rng, spread=2 * DEG, reps=1):
    """Per sample and sensor set (``reps`` noise draws, with and without an initial): d^2 of
    the ok ones."""
    res = {"cases": 0, "ok": 0, "flagged": 0, "silent": 0, "tail": 0, "worst": []}
    if R_true.shape[0] == 0:
        return res
    n = R_true.shape[0]
    joints = spmkin.inverse_kinematics(design, R_true).joints
    for sensors in [s for s in sets for _ in range(reps)]:
        cols = [spmkin.ALL_SENSORS.index(s) for s in sensors]
        z = joints[:, cols] + rng.normal(scale=SIG, size=(n, len(sensors)))
        readings = {s: np.angle(np.exp(1j * z[:, i])) for i, s in enumerate(sensors)}
        init = Rotation.from_rotvec(rng.normal(scale=spread, size=(n, 3))).as_matrix() @ R_true
        for initial in (None, init):
            est = estimate(design, readings, SIG, initial=initial)
            ok = est.ok
            e = Rotation.from_matrix(np.einsum("nij,nkj->nik", est.R[ok], R_true[ok])).as_rotvec()
            d2 = np.einsum("ni,nij,nj->n", e, np.linalg.inv(est.covariance[ok]), e)
            res["cases"] += n
            res["ok"] += int(ok.sum())
            res["flagged"] += int((~ok).sum())
            res["silent"] += int((d2 > SILENT).sum())
            res["tail"] += int((d2 > TAIL).sum())
            for k in np.flatnonzero(d2 > SILENT):
                i = np.flatnonzero(ok)[k]
                res["worst"].append((sensors, initial is not None, float(d2[k]),
                                     {s: float(v[i]) for s, v in readings.items()},
                                     R_true[i].tolist()))
    return res


CLASSES = ("orbita3d", "coaxial", "general", "cone")


def make_design(cls, rng):
    if cls == "orbita3d":
        return spmkin.Design.preset("orbita3d")
    if cls == "coaxial":
        return random_coaxial_design(rng)
    if cls == "general":
        return random_general_design(rng)
    return random_cone_design(rng)


def campaign(seed, n_designs=3, per=40, n5=2, within=1 * DEG, reps=1, classes=CLASSES):
    """Per design class: cases, ok, flagged, silent failures, tail (see the module doc).
    orbita3d has no parallel singularity in its working mode's workspace (det(A) changes sign
    only across unreachable regions; 1 / cond(A) >= 0.32 over 20,000 random poses): its poses
    come back empty and its class counts nothing."""
    rng = np.random.default_rng(seed)
    out = {}
    for cls in classes:
        tot = {"cases": 0, "ok": 0, "flagged": 0, "silent": 0, "tail": 0, "worst": []}
        for _ in range(1 if cls == "orbita3d" else n_designs):
            design = make_design(cls, rng)
            poses = near_singular_poses(design, per * (n_designs if cls == "orbita3d" else 1),
                                        rng, within)
            r = run(design, poses, sensor_sets(rng, n5), rng, reps=reps)
            for k in tot:
                tot[k] += r[k]
        out[cls] = tot
    return out


def _report(stats_):
    lines = []
    for cls, s in stats_.items():
        lines.append(f"{cls:9s} cases {s['cases']:6d} ok {s['ok']:6d} flagged "
                     f"{s['flagged'] / max(s['cases'], 1):.3f} silent {s['silent']} tail "
                     f"{s['tail'] / max(s['ok'], 1):.2e}")
    return "\n".join(lines)


def test_near_singular_campaign_has_no_silent_failure():
    st = campaign(17, n_designs=1, per=12, n5=1, within=1e-3)
    print("\n" + _report(st))
    # 336 cases 1e-3 rad from det(A) = 0; readings beyond every fold (no real assembly mode)
    # are near-singular, so about a third are flagged on this general design
    assert sum(s["ok"] for s in st.values()) > 200
    for s in st.values():
        assert s["silent"] == 0, s["worst"][:2]


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_long_near_singular_campaign(seed, request):
    expr = request.config.getoption("markexpr") or ""
    if not (os.environ.get("SPMKIN_SLOW") or ("slow" in expr and "not slow" not in expr)):
        pytest.skip("long campaign: run with -m slow or SPMKIN_SLOW=1")
    for within in (1e-3, 1 * DEG):
        st = campaign(seed, n_designs=3, per=150, n5=2, within=within, reps=2,
                      classes=CLASSES[1:])
        print(f"\nwithin {within:g} rad\n" + _report(st))
        for s in st.values():
            assert s["silent"] == 0, s["worst"][:2]
            assert s["tail"] <= max(3, 5e-4 * s["ok"])


if __name__ == "__main__":
    import time

    seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
    scale = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
    within = float(sys.argv[3]) if len(sys.argv) > 3 else DEG
    t0 = time.perf_counter()
    st = campaign(seed, n_designs=max(1, int(3 * scale)), per=int(100 * scale), within=within,
                  reps=2, classes=CLASSES[1:])
    print(_report(st))
    for cls, s in st.items():
        for w in s["worst"][:3]:
            print(cls, w[0], w[1], round(w[2], 1))
    print(f"{time.perf_counter() - t0:.1f} s")
