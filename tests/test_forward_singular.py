"""Forward kinematics at and near singularities: seeded campaigns against independent
references (the conventions' axes in numpy, scipy rotations, the closed-form inverse
kinematics).

A campaign walks from reachable poses along random directions until ``det(A)`` (from
``conftest.axes_reference``) changes sign, bisects to the parallel singularity, then perturbs
the singular pose by geodesic distances from 0 to 1e-3 rad; it also visits serial
singularities (the edge of the working mode's workspace, by bisection on the inverse
kinematics' success) and poses with ``v_K = +-u_K``. For each pose: theta1 from the inverse
kinematics, then every assembly mode. The contract checked:

- nothing raises, and every sample has a status;
- a *silent failure* is a sample whose true pose is not among its modes within 1e-8 rad
  while neither the sample nor its nearest mode is flagged: there must be none;
- farther than 1e-6 rad (first-order ``|det A| / |grad det A|``) from a parallel singularity,
  on designs whose link angles are not near-degenerate, the true pose is always there.

Run ``python tests/test_forward_singular.py [seed] [scale]`` for the figures.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import spmkin
from conftest import DEG, axes_reference, closure_reference, designs
from spmkin.status import Status

MISSING = 1e-8  # the true pose must be within this (rad) of a returned mode
FAR = 1e-6  # farther than this from a parallel singularity, it must always be there


def _expm(rv):
    rv = np.asarray(rv, float)
    return Rotation.from_rotvec(rv.reshape(-1, 3)).as_matrix().reshape(rv.shape[:-1] + (3, 3))


def _det_a(design, R, theta1):
    _, w, v = axes_reference(design, R, theta1)
    return np.linalg.det(np.cross(w, v))


def _ik(design, R):
    ik = spmkin.inverse_kinematics(design, R)
    return ik.theta1, ik.ok


def _bisect(f, lo, hi, flo):
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        fm = f(mid)
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return lo, hi


def _start(design, rng):
    if rng.random() < 0.5:
        return Rotation.random(random_state=rng).as_matrix()
    return _expm(rng.normal(scale=0.6, size=3)) @ design.central_rotation(rng.uniform(-3, 3))


def singular_poses(design, rng, n, kind):
    """n poses at parallel ("parallel") or serial ("serial") singularities, or with some
    v_K = +-u_K ("aligned")."""
    out = []
    if kind == "aligned":
        u = np.asarray(design.base_axes)
        vp = np.asarray(design.platform_axes)
        for _ in range(n):
            k = rng.integers(3)
            a, b = vp[k], rng.choice([-1.0, 1.0]) * u[k]
            ax = np.cross(a, b)
            s = np.linalg.norm(ax)
            R1 = _expm(ax / s * math.atan2(s, a @ b)) if s > 1e-12 else np.eye(3)
            out.append(_expm(u[k] * rng.uniform(-np.pi, np.pi)) @ R1)
        return out
    ts = np.linspace(0.0, 3.0, 301)
    for _ in range(40 * n):
        if len(out) == n:
            break
        R0 = _start(design, rng)
        if not _ik(design, R0)[1]:
            continue
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        Rs = _expm(ts[:, None] * d) @ R0
        t1, oks = _ik(design, Rs)
        if kind == "parallel":
            stop = int(np.argmax(~oks)) if (~oks).any() else len(ts)
            f = np.where(oks, _det_a(design, Rs, np.where(oks[:, None], t1, 0.0)), np.nan)

            def g(t, d=d, R0=R0):
                R = _expm(t * d) @ R0
                return _det_a(design, R, _ik(design, R)[0])
        else:
            stop = len(ts)
            f = np.where(oks, 1.0, -1.0)

            def g(t, d=d, R0=R0):
                return 1.0 if _ik(design, _expm(t * d) @ R0)[1] else -1.0
        sc = np.flatnonzero(np.sign(f[:stop - 1]) * np.sign(f[1:stop]) < 0)
        if not len(sc):
            continue
        lo, hi = _bisect(g, ts[sc[0]], ts[sc[0] + 1], f[sc[0]])
        t = lo if kind == "serial" else 0.5 * (lo + hi)  # serial: the reachable side
        out.append(_expm(t * d) @ R0)
    return out


def distance_to_parallel_singularity(design, R):
    """First-order geodesic distance ``|det A| / |grad det A|`` (gradient over the rotation
    vector in the base frame, central differences)."""
    h = 1e-7
    grad = np.empty(3)
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        Rp, Rm = _expm(e) @ R, _expm(-e) @ R
        grad[j] = (_det_a(design, Rp, _ik(design, Rp)[0])
                   - _det_a(design, Rm, _ik(design, Rm)[0])) / (2 * h)
    return abs(_det_a(design, R, _ik(design, R)[0])) / max(np.linalg.norm(grad), 1e-300)


def random_design(rng, degenerate=False):
    a1, a2, b = rng.uniform(25, 115), rng.uniform(30, 130), rng.uniform(20, 110)
    if degenerate:  # one link angle within 1e-4..1e-1 deg of 0 or 180 deg (beta also 90 deg)
        tiny = 10 ** rng.uniform(-4, -1)
        which = rng.integers(3)
        value = rng.choice([tiny, 180 - tiny] + ([90.0] if which == 2 else []))
        a1, a2, b = [value if i == which else x for i, x in enumerate((a1, a2, b))]
    return spmkin.Design(a1 * DEG, a2 * DEG, b * DEG, rng.uniform(-np.pi, np.pi),
                         ("cone", rng.uniform(25, 110) * DEG),
                         tuple(int(s) for s in rng.choice([-1, 1], 3)))


DELTAS = (0.0, 1e-10, 1e-8, 1e-7, 1e-6, 3e-6, 1e-5, 1e-4, 1e-3)


def campaign(seed=0, n_cone=2, n_degenerate=1, per=2, deltas=DELTAS,
             kinds=("parallel", "serial", "aligned")):
    """Run a campaign; returns ``{class: {"cases", "flagged", "silent", "far_missing",
    "cases_1e-4", "flagged_1e-4"}}`` and the failures (silent ones and far misses)."""
    rng = np.random.default_rng(seed)
    designs = [("haptic", spmkin.Design.preset("haptic")),
               ("agile_eye", spmkin.Design.preset("agile_eye"))]
    designs += [("cone", random_design(rng)) for _ in range(n_cone)]
    designs += [("degenerate", random_design(rng, True)) for _ in range(n_degenerate)]
    stats: dict[str, dict[str, int]] = {}
    failures = []
    for cls, design in designs:
        for kind in kinds:
            for Rs in singular_poses(design, rng, per, kind):
                e = rng.normal(size=(len(deltas), 3))
                e /= np.linalg.norm(e, axis=1, keepdims=True)
                R = _expm(np.asarray(deltas)[:, None] * e) @ Rs
                t1, ok = _ik(design, R)
                # the inverse kinematics accepts poses 1e-12 beyond the workspace's edge
                # (and clips); there theta1 does not close with R: no reference
                ok &= np.max(np.abs(closure_reference(design, R, np.where(
                    ok[:, None], t1, 0.0))), axis=-1) < 1e-14
                if not ok.any():
                    continue
                sol = spmkin.forward_kinematics(design, t1[ok])  # one batch: must not raise
                near = sol.nearest(R[ok])
                s = stats.setdefault(cls, {"cases": 0, "flagged": 0, "silent": 0,
                                           "far_missing": 0, "cases_1e-4": 0,
                                           "flagged_1e-4": 0})
                for i, j in enumerate(np.flatnonzero(ok)):
                    flagged = sol.status[i] != Status.OK or near.status[i] != Status.OK
                    missing = not near.distance[i] < MISSING
                    s["cases"] += 1
                    s["flagged"] += bool(flagged)
                    if deltas[j] >= 1e-4:  # false alarms far from the singularity
                        s["cases_1e-4"] += 1
                        s["flagged_1e-4"] += bool(flagged)
                    if not missing:
                        continue
                    dist = min(deltas[j], distance_to_parallel_singularity(design, R[j]))
                    info = (cls, kind, deltas[j], dist, float(near.distance[i]),
                            int(sol.status[i]), design, t1[j], R[j])
                    if not flagged:
                        s["silent"] += 1
                        failures.append(("silent",) + info)
                    elif dist > FAR:
                        s["far_missing"] += 1
                        failures.append(("far",) + info)
    return stats, failures


def _check(stats, failures):
    for cls, s in stats.items():
        assert s["silent"] == 0, (cls, [f[:7] for f in failures if f[0] == "silent"])
        if cls != "degenerate":
            assert s["far_missing"] == 0, (cls, [f[:7] for f in failures if f[0] == "far"])
            # few false alarms 1e-4 rad and more from the singularity (a random direction
            # may still pass closer to it, or near another singular branch)
            assert s["flagged_1e-4"] <= 0.03 * s["cases_1e-4"] + 1, (cls, s)
    assert {"haptic", "agile_eye", "cone"} <= set(stats)


@pytest.mark.parametrize("seed", [0, 1])
def test_campaign_near_singularities_has_no_silent_failure(seed):
    stats, failures = campaign(seed, n_cone=8, n_degenerate=4, per=8)
    _check(stats, failures)
    assert sum(s["cases"] for s in stats.values()) > 1000


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(10, 14))
def test_long_campaign_near_singularities(seed, request):
    """One to two minutes per seed on a busy machine: runs with ``-m slow`` or SPMKIN_SLOW=1."""
    expr = request.config.getoption("markexpr") or ""
    if not (os.environ.get("SPMKIN_SLOW") or ("slow" in expr and "not slow" not in expr)):
        pytest.skip("long campaign: run with -m slow or SPMKIN_SLOW=1")
    stats, failures = campaign(seed, n_cone=36, n_degenerate=24, per=36)
    _check(stats, failures)


# ---------------------------------------------------------------- regressions and details
ZERO_DIVISION_DESIGN = spmkin.Design(1.5696435476007928, 1.4405150422768453,
                                     0.8363926489448329, 2.447224238106835,
                                     ("cone", 1.1570835769075232), (-1, -1, 1))
#: actuated angles (found by the campaign, 7e-8 and 3e-7 rad from a parallel singularity)
#: at which the polish divided by zero (ZeroDivisionError) and killed the whole batch
ZERO_DIVISION_THETA1 = [[2.01108480455389, 2.537008054440604, -0.2845024092832855],
                        [0.6392001761302573, 0.2966568147033598, -2.3484099991407588]]


def test_a_zero_derivative_in_the_polish_does_not_kill_the_batch():
    design = ZERO_DIVISION_DESIGN
    rng = np.random.default_rng(5)
    R = _expm(rng.normal(scale=0.2, size=(600, 3))) @ design.central_rotation(0.3)
    t1, ok = _ik(design, R)
    batch = np.concatenate([ZERO_DIVISION_THETA1, t1[ok]])
    sol = spmkin.forward_kinematics(design, batch)  # the parallel kernel
    alone = spmkin.forward_kinematics(design, t1[ok][:5])
    np.testing.assert_array_equal(sol.valid[2:7], alone.valid)
    assert sol.n_modes[0] >= 1 and sol.n_modes[1] >= 1
    for k in range(2):
        serial = spmkin.forward_kinematics(design, ZERO_DIVISION_THETA1[k])
        assert serial.status == sol.status[k]
        assert isinstance(serial.reason, str)
    near = sol.nearest(np.concatenate([np.broadcast_to(np.eye(3), (2, 3, 3)), R[ok]]))
    assert np.median(near.distance[2:]) < 1e-12


def _off_singularity(design, Rs, distance, sign=1.0):
    """Rs moved by ``distance`` (rad) along the gradient of det(A): that far from the
    singularity, to first order."""
    h = 1e-7
    grad = np.empty(3)
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        Rp, Rm = _expm(e) @ Rs, _expm(-e) @ Rs
        grad[j] = (_det_a(design, Rp, _ik(design, Rp)[0])
                   - _det_a(design, Rm, _ik(design, Rm)[0])) / (2 * h)
    return _expm(sign * distance * grad / np.linalg.norm(grad)) @ Rs


@pytest.mark.parametrize("distance", [2e-7, 5e-7, 2e-6, 3e-5])
def test_close_modes_stay_distinct(haptic, distance):
    """A few microradians from a parallel singularity, on the side where two modes are
    about to merge, the true pose is returned to 1e-8 rad, its distance to the singularity
    is bounded, and no mode is lost: the mode count is the one at a pose 100 times
    farther on the same side (the old 1e-6 duplicate tolerance merged close modes)."""
    rng = np.random.default_rng(0)
    for Rs in singular_poses(haptic, rng, 4, "parallel"):
        for sign in (1.0, -1.0):
            R = _off_singularity(haptic, Rs, distance, sign)
            t1, ok = _ik(haptic, R)
            assert ok
            sol = spmkin.forward_kinematics(haptic, t1)
            near = sol.nearest(R)
            assert near.distance < MISSING
            # the distance to the singularity among the poses with this theta1A: not less
            # (to the metric's factor) than the geodesic distance to det(A) = 0
            d_est = sol.singular_distance[near.index]
            assert d_est > 0.2 * distance
            assert near.ok == (d_est >= 2e-6 and sol.condition[near.index] >= 1e-6)
            far_R = _off_singularity(haptic, Rs, 100 * distance, sign)
            far = spmkin.forward_kinematics(haptic, _ik(haptic, far_R)[0])
            assert sol.n_modes == far.n_modes


def test_status_at_the_central_singularity(haptic):
    """At the singular pose itself, the sample and its mode are flagged, with a reason."""
    R = haptic.central_rotation(50 * DEG)
    t1 = spmkin.inverse_kinematics(haptic, R).theta1
    sol = spmkin.forward_kinematics(haptic, t1)
    assert sol.status == Status.NEAR_SINGULAR and not sol.ok
    assert "near-singular" in sol.reason
    near = sol.nearest(R)
    assert near.found and not near.ok and near.status == Status.NEAR_SINGULAR
    assert near.distance < 1e-6
    # a regular pose of the same batch is unaffected
    R2 = haptic.central_rotation(30 * DEG)
    both = spmkin.forward_kinematics(haptic, np.stack([t1, spmkin.inverse_kinematics(
        haptic, R2).theta1]))
    np.testing.assert_array_equal(both.status, [Status.NEAR_SINGULAR, Status.OK])
    assert both.reason[1] == ""
    assert (both.mode_status[1][both.valid[1]] == Status.OK).all()


def test_unreachable_actuated_angles_have_a_status(haptic):
    theta1 = np.radians([[-93.827, 135.534, -158.916], [68.1507, 68.1507, 68.1507]])
    sol = spmkin.forward_kinematics(haptic, theta1)
    np.testing.assert_array_equal(sol.status, [Status.UNREACHABLE, Status.OK])
    np.testing.assert_array_equal(sol.feasible, [False, True])
    assert "no real assembly mode" in sol.reason[0]
    near = sol.nearest(np.eye(3))
    np.testing.assert_array_equal(near.status, [Status.UNREACHABLE, Status.OK])
    assert (sol.mode_status[0] == Status.UNREACHABLE).all()


def test_condition_and_singular_distance_against_finite_differences(haptic):
    """``condition`` is sigma_min of the closure Jacobian in (theta2A, theta3A); check it and
    the distance estimate against central differences of the independent closure."""
    from conftest import pose_from_leg_a

    R = haptic.central_rotation(40 * DEG)
    t1 = spmkin.inverse_kinematics(haptic, R).theta1
    sol = spmkin.forward_kinematics(haptic, t1)
    for i in np.flatnonzero(sol.valid):
        x, y = sol.theta2A[i], sol.theta3A[i]

        def closure(x, y):
            return closure_reference(haptic, pose_from_leg_a(haptic, t1[0], x, y), t1)[1:]

        def jac(x, y, h=1e-6):
            return np.stack([(closure(x + h, y) - closure(x - h, y)) / (2 * h),
                             (closure(x, y + h) - closure(x, y - h)) / (2 * h)], axis=1)

        J = jac(x, y)
        sigma = np.linalg.svd(J, compute_uv=False)[-1]
        assert sol.condition[i] == pytest.approx(sigma, rel=1e-5)
        g = 1e-4
        ddet = np.array([np.linalg.det(jac(x + g, y)) - np.linalg.det(jac(x - g, y)),
                         np.linalg.det(jac(x, y + g)) - np.linalg.det(jac(x, y - g))]) / (2 * g)
        assert sol.singular_distance[i] == pytest.approx(
            abs(np.linalg.det(J)) / np.linalg.norm(ddet), rel=1e-3)


if __name__ == "__main__":  # the figures of a campaign: seed, scale (6 = the slow test's)
    import time

    seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
    scale = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
    t0 = time.perf_counter()
    stats, failures = campaign(seed, n_cone=int(6 * scale), n_degenerate=int(4 * scale),
                               per=int(6 * scale))
    for cls, s in stats.items():
        print(f"{cls:11s} cases {s['cases']:5d}  flagged {s['flagged'] / s['cases']:.3f}  "
              f"silent {s['silent']}  far_missing {s['far_missing']}  flagged at >= 1e-4 rad "
              f"{s['flagged_1e-4'] / max(s['cases_1e-4'], 1):.3f} of {s['cases_1e-4']}")
    for f in failures[:20]:
        print(f[:7])
    print(f"{time.perf_counter() - t0:.1f} s")


@given(designs(), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0),
       st.sampled_from([-1.0, 1.0]), st.sampled_from([0.0, 1e-12, -1e-12, 1e-9, -1e-9]))
def test_roots_at_the_cascade_boundaries_are_found_once(design, t1a, t3a, side, eps):
    """theta2A = +-pi/2 is tau = +-1, where the cascade on the polynomial and the one on its
    reverse overlap: the mode is found, to the rounding level, and not twice."""
    from conftest import pose_from_leg_a

    R = pose_from_leg_a(design, t1a, side * math.pi / 2 + eps, t3a)
    ik = spmkin.inverse_kinematics(design, R)
    assume(ik.ok and abs(wrap(ik.theta1[0] - t1a)) < 1e-9)
    theta1 = ik.theta1
    sol = spmkin.forward_kinematics(design, theta1)
    near = sol.nearest(R)
    assume(near.ok)  # a near-singular mode may legitimately be its neighbour
    assert near.distance < 1e-9
    modes = sol.R[sol.valid & (sol.mode_status == Status.OK)]
    d = spmkin.geodesic_angle(modes[:, None], modes[None, :])
    assert (d[~np.eye(len(modes), dtype=bool)] > 1e-9).all()


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def _bisected(design, R0, d):
    """The first parallel singularity along exp(t d) R0 (t in [0, 3]), or None."""
    ts = np.linspace(0.0, 3.0, 151)
    Rs = _expm(ts[:, None] * d) @ R0
    t1, oks = _ik(design, Rs)
    stop = int(np.argmax(~oks)) if (~oks).any() else len(ts)
    if stop < 2:
        return None
    f = _det_a(design, Rs[:stop], t1[:stop])
    sc = np.flatnonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0)
    if not len(sc):
        return None

    def g(t):
        R = _expm(t * d) @ R0
        return _det_a(design, R, _ik(design, R)[0])

    lo, hi = _bisect(g, ts[sc[0]], ts[sc[0] + 1], f[sc[0]])
    return _expm(0.5 * (lo + hi) * d) @ R0


@given(designs(), st.tuples(*[st.floats(-1.0, 1.0)] * 3), st.tuples(*[st.floats(-1.0, 1.0)] * 3),
       st.floats(-3.0, 3.0), st.sampled_from([0.0, 1e-9, 1e-7, 1e-6, 3e-6, 1e-5, 1e-3]))
def test_near_a_parallel_singularity_the_true_pose_is_returned_or_flagged(
        design, rv, direction, phi, delta):
    d = np.asarray(direction)
    assume(np.linalg.norm(d) > 0.1)
    R0 = _expm(0.6 * np.asarray(rv)) @ design.central_rotation(phi)
    assume(spmkin.inverse_kinematics(design, R0).ok)
    Rs = _bisected(design, R0, d / np.linalg.norm(d))
    assume(Rs is not None)
    e = np.roll(d, 1) + 0.3
    R = _expm(delta * e / np.linalg.norm(e)) @ Rs
    ik = spmkin.inverse_kinematics(design, R)
    assume(ik.ok and np.abs(closure_reference(design, R, ik.theta1)).max() < 1e-14)
    sol = spmkin.forward_kinematics(design, ik.theta1)
    near = sol.nearest(R)
    if near.distance < MISSING:
        return
    assert not (sol.ok and near.ok), "silent failure: the true pose is missing, unflagged"
    assert min(delta, distance_to_parallel_singularity(design, R)) <= FAR


def test_nearest_broadcasts_one_sample_against_many_references(haptic):
    R = haptic.central_rotation(np.radians([20.0, 30.0, 70.0]))
    t1 = spmkin.inverse_kinematics(haptic, R[1]).theta1
    near = spmkin.forward_kinematics(haptic, t1).nearest(R)
    assert near.R.shape == (3, 3, 3) and near.status.shape == (3,)
    assert near.distance[1] < 1e-12 and near.found.all()
