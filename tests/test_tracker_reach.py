"""The tracker's reach (issue 17), start-up rule and per-sample path (issue 18)."""

from __future__ import annotations

import numpy as np
import pytest

import spmkin
from spmkin.bench import sample_workspace
from spmkin.errors import InputError
from spmkin.fusion.tracker import MAX_STEP, Tracker
from spmkin.status import REASONS, Status

SIG = np.radians(0.04)
S4 = spmkin.ACTUATED + ("theta3A",)
S5 = spmkin.ACTUATED + ("theta3A", "theta3B")


def _z(design, R, sensors, rng=None, sigma=SIG):
    joints = spmkin.inverse_kinematics(design, R).joints
    z = joints[..., [spmkin.ALL_SENSORS.index(s) for s in sensors]]
    if rng is not None:
        z = z + rng.normal(scale=sigma, size=z.shape)
    return {s: z[..., i] for i, s in enumerate(sensors)}


def _motion(design, n, rate, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * rate
    f = rng.uniform(0.5, 1.0, 3)
    rv = 0.25 * np.column_stack([np.sin(f[0] * t), np.sin(f[1] * t + 1.0),
                                 np.sin(f[2] * t + 2.0)])
    return spmkin.rotation_from_rotvec(rv) @ design.central_rotation(0.5 + 0.3 * np.sin(0.7 * t))


def _same(a, b):
    return np.array_equal(a, b, equal_nan=True)


def test_new_codes_have_reasons():
    assert int(Status.AMBIGUOUS) == 13 and int(Status.LOST) == 14
    assert REASONS[Status.AMBIGUOUS].startswith("ambiguous")
    assert REASONS[Status.LOST].startswith("lost")


@pytest.mark.parametrize("name", ["haptic", "orbita3d"])
@pytest.mark.parametrize("sensors", [spmkin.ACTUATED, S4, S5])
def test_update_equals_run_bit_for_bit(name, sensors):
    d = spmkin.Design.preset(name)
    rng = np.random.default_rng(1)
    R = _motion(d, 80, 0.02)
    R[40:] = spmkin.rotation_from_rotvec([0.0, 0.0, 1.0]) @ R[40:]  # a 57 deg jump
    z = _z(d, R, sensors, rng)
    if len(sensors) == 5:
        z["theta3B"][10] += 0.05  # a glitch
    tb = Tracker(d, sensors, SIG, initial=R[0])
    batch = tb.run(z)
    one = Tracker(d, sensors, SIG, initial=R[0])
    for i in range(len(R)):
        step = one.update({s: float(v[i]) for s, v in z.items()})
        assert int(step.status) == int(batch.status[i]), i
        assert _same(step.R, batch.R[i]) and _same(step.covariance, batch.covariance[i])
        assert _same(step.chi2, batch.chi2[i])
    assert (one.previous is None) == (tb.previous is None)
    if tb.previous is not None:
        assert _same(one.previous, tb.previous)


@pytest.mark.parametrize("name", ["haptic", "orbita3d"])
def test_three_sensors_never_ok_on_another_mode_after_a_jump(name):
    """Issue 17: ~60 deg between two samples with the actuated sensors only."""
    d = spmkin.Design.preset(name)
    rng = np.random.default_rng(7)
    wrong = 0
    flagged = 0
    for trial in range(40):
        R0 = _motion(d, 1, 0.0, seed=trial)[0]
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R1 = spmkin.rotation_from_rotvec(np.radians(60.0) * axis) @ R0
        R = np.stack([R0, R0, R1, R1, R1])
        if not spmkin.inverse_kinematics(d, R).ok.all():
            continue
        res = Tracker(d, spmkin.ACTUATED, SIG, initial=R0).run(_z(d, R, spmkin.ACTUATED))
        err = spmkin.geodesic_angle(res.R, R)
        wrong += int(np.sum(res.ok & ~(err < 1e-6)))
        flagged += int(np.sum(~res.ok[2:]))
        assert res.status[2] != Status.OK
    assert wrong == 0
    assert flagged > 0


@pytest.mark.parametrize("name", ["haptic", "orbita3d"])
def test_reach_at_and_beyond_max_step(name):
    """Steps of 0.9 max_step are followed (ok and right, or flagged); steps of 1.5 and 5
    max_step are never ok on a wrong pose (LOST or flagged)."""
    d = spmkin.Design.preset(name)
    rng = np.random.default_rng(3)
    for factor in (0.9, 1.5, 5.0):
        followed = 0
        for trial in range(30):
            R0 = _motion(d, 1, 0.0, seed=100 + trial)[0]
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            R1 = spmkin.rotation_from_rotvec(factor * MAX_STEP * axis) @ R0
            R = np.stack([R0, R1])
            if not spmkin.inverse_kinematics(d, R).ok.all():
                continue
            res = Tracker(d, spmkin.ACTUATED, SIG, initial=R0).run(_z(d, R, spmkin.ACTUATED))
            err = float(spmkin.geodesic_angle(res.R[1], R1))
            if res.ok[1]:
                assert err < 1e-6
                followed += 1
            else:  # near the limit the readings' predicted step may exceed it: LOST
                assert res.status[1] in (Status.LOST, Status.NEAR_SINGULAR)
        if factor < 1.0:
            assert followed >= 20


def test_lost_reason_names_the_candidates_and_reset_recovers():
    d = spmkin.Design.preset("haptic")
    R = d.central_rotation(np.radians([30.0, 30.0, 90.0, 90.0]))
    z = _z(d, R, spmkin.ACTUATED)
    tr = Tracker(d, spmkin.ACTUATED, SIG, initial=R[0])
    res = tr.run(z)
    assert res.ok[0] and not res.ok[2:].any()
    if (res.status == Status.LOST).any():
        k = int(np.flatnonzero(res.status == Status.LOST)[0])
        assert "max_step" in res.reason[k] and "mode " in res.reason[k]
        assert tr.previous is None
    tr.reset(R[3])
    assert tr.update({s: float(v[3]) for s, v in z.items()}).ok


@pytest.mark.parametrize("name", ["haptic", "orbita3d"])
def test_start_up_rule_without_initial(name):
    """Three sensors, no initial: one candidate starts (right pose), several are AMBIGUOUS
    with the candidates named (never NO_START); four sensors start from the closed form."""
    d = spmkin.Design.preset(name)
    R, _t1, _t2, _t3 = sample_workspace(d, 60, seed=5)
    z = _z(d, R, spmkin.ACTUATED)
    tr = Tracker(d, spmkin.ACTUATED, SIG)
    seen = set()
    for i in range(len(R)):
        tr.reset(None)
        step = tr.update({s: float(v[i]) for s, v in z.items()})
        seen.add(step.status)
        assert step.status != Status.NO_START
        if step.ok:
            assert float(spmkin.geodesic_angle(step.R, R[i])) < 1e-6
        if step.status == Status.AMBIGUOUS:
            assert "candidates in the working mode" in step.reason
            assert step.reason.count("mode ") >= 2
            assert tr.previous is None
    assert Status.OK in seen or Status.AMBIGUOUS in seen
    est = Tracker(d, S4, SIG).update({s: float(v[0]) for s, v in _z(d, R, S4).items()})
    assert est.ok and float(spmkin.geodesic_angle(est.R, R[0])) < 1e-6


def test_ambiguous_start_resolves_when_the_motion_reaches_a_unique_pose():
    d = spmkin.Design.preset("haptic")
    R = _motion(d, 300, 0.05)
    R = R[spmkin.inverse_kinematics(d, R).ok]
    z = _z(d, R, spmkin.ACTUATED)
    res = Tracker(d, spmkin.ACTUATED, SIG).run(z)
    err = spmkin.geodesic_angle(res.R, R)
    assert not np.any(res.ok & ~(err < 1e-6))
    assert (res.status != Status.NO_START).all()


def test_home_checks_the_readings():
    d = spmkin.Design.preset("haptic")
    R0 = d.central_rotation(np.radians(30.0))
    z = {s: float(v) for s, v in _z(d, R0, spmkin.ACTUATED).items()}
    tr = Tracker(d, spmkin.ACTUATED, SIG)
    assert tr.update(z).status == Status.AMBIGUOUS
    step = tr.home(z, R0)
    assert step.ok and float(spmkin.geodesic_angle(step.R, R0)) < 1e-9
    bad = tr.home({**z, "theta1B": z["theta1B"] + 0.01}, R0)  # 14 sigmas
    assert bad.status == Status.INCONSISTENT and tr.previous is None
    with pytest.raises(InputError, match="initial"):
        tr.home(z, np.eye(2))


@pytest.mark.parametrize("value", [0.0, -0.1, np.nan, 4.0, "0.1", True])
def test_max_step_is_checked(value):
    with pytest.raises(InputError, match="max_step"):
        Tracker(spmkin.Design.preset("haptic"), S4, SIG, max_step=value)


@pytest.mark.parametrize("name, passive", [("haptic", "theta3A"), ("orbita3d", "theta2C")])
def test_local_path_agrees_with_the_estimator(name, passive):
    """The local fit is taken exactly where the estimator's early exit would stop its search
    (the same rule), and it gives the estimator's answer (within 1e-8 rad) and verdict."""
    d = spmkin.Design.preset(name)
    R = _motion(d, 200, 1e-3, seed=2)
    sensors = spmkin.ACTUATED + (passive,)
    z = _z(d, R, sensors, np.random.default_rng(2))
    res = Tracker(d, sensors, SIG, initial=R[0]).run(z)
    est = spmkin.estimate(d, z, SIG)
    assert res.local.sum() > 50
    assert np.mean(res.local[1:] == ~est.searched[1:]) > 0.95
    both = res.ok & est.ok
    assert both.mean() > 0.95
    assert np.all(spmkin.geodesic_angle(res.R[both], est.R[both]) < 1e-8)
    np.testing.assert_allclose(res.chi2[both], est.chi2[both], atol=1e-8)
    assert np.all(res.status[res.local] == Status.OK)


def test_a_chi_square_jump_leaves_the_local_path():
    d = spmkin.Design.preset("haptic")
    R = _motion(d, 20, 1e-3)
    z = _z(d, R, S4)
    z["theta3A"][10] += 0.05  # 72 sigmas: with four sensors nobody can be blamed
    res = Tracker(d, S4, SIG, initial=R[0]).run(z)
    assert not res.local[10] and res.status[10] == Status.INCONSISTENT
    assert res.ok[11:].all() and not res.local[11] and res.local[12:].all()


@pytest.mark.parametrize("name", ["haptic", "orbita3d", "agile_eye"])
def test_the_local_fits_joint_model_is_the_estimators_within_rounding(name):
    # the local path's own model (_kernels.track.sensed_model: the joints read only, no
    # cos/sin of theta1) against the one of the global search (sensitivity.joint_model)
    from spmkin._kernels import track as T
    from spmkin._kernels.params import unpack
    from spmkin._kernels.sensitivity import joint_model

    design = spmkin.Design.preset(name)
    u, m, um, vp, link, wm, _pairs, _frames = unpack(design.kernel_params.packed)
    wm2 = wm.reshape(1, 3).copy()
    rng = np.random.default_rng(5)
    R = np.concatenate([sample_workspace(design, 300, seed=4)[0],
                        spmkin.rotation_from_rotvec(rng.normal(scale=1.5, size=(300, 3)))])
    need = np.zeros(9, np.bool_)
    need[[0, 1, 2, 6, 4]] = True  # theta1A-C, theta3A and theta2B
    a1, D1, a2, D2 = np.empty(9), np.empty((9, 3)), np.empty(9), np.empty((9, 3))
    codes = []
    for r in R:
        st1, _det = joint_model(r[None].copy(), u, m, um, vp, link, wm2, a1, D1,
                                np.empty((3, 3)))
        st2 = T.sensed_model(r[None].copy(), u, m, um, vp, link, wm2, need, a2, D2)
        codes.append(st1)
        assert (st1 == Status.OK) == (st2 == Status.OK)
        if st1 == Status.OK:
            assert np.allclose(a2[need], a1[need], rtol=0, atol=1e-13)
            assert np.isnan(a2[~need]).all()
            assert np.allclose(D2, D1, rtol=1e-11, atol=1e-12)
    assert codes.count(Status.OK) >= 300
    if name != "agile_eye":  # it reaches every orientation; the others fail some of R too
        assert codes.count(Status.OK) < len(R)


def test_the_local_fits_residual_skips_the_wrap_only_inside_minus_pi_pi():
    from spmkin._kernels import track as T

    idx = np.array([0, 1, 2, 6])
    sig = np.full(4, 1e-3)
    angles = np.array([3.0, -3.1, 0.2, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    D = np.random.default_rng(2).normal(size=(9, 3))
    H, g = np.empty((3, 3)), np.empty(3)
    z = np.array([-3.0, 3.1, 0.2 + 2 * np.pi, 1.0 - 1e-4])  # three differences beyond pi
    chi2 = T.model_information(idx, z, sig, angles, D, H, g, False)  # the cheap wrap
    r = np.angle(np.exp(1j * (angles[idx] - z))) / sig
    assert np.isclose(chi2, r @ r, rtol=1e-12)
    a = D[idx] / sig[:, None]
    assert np.allclose(H, a.T @ a, rtol=1e-12) and np.allclose(g, a.T @ r, rtol=1e-9)
