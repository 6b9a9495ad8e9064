"""The global search, the verdicts, one code path for one sample and a batch, the tracker's
batch method, and typed input errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import spmkin
from spmkin import InputError, UnknownSensorError
from spmkin.fusion import Tracker, crb, estimate
from spmkin.status import Status
from test_fusion_coverage import near_singular_poses, regular_poses

DEG = math.pi / 180
SIG = 0.04 * DEG
S4 = spmkin.ACTUATED + ("theta3A",)
S5 = spmkin.ACTUATED + ("theta2A", "theta3A")


def _readings(design, R, sensors, rng, sigma=SIG):
    joints = spmkin.inverse_kinematics(design, R).joints
    cols = [spmkin.ALL_SENSORS.index(s) for s in sensors]
    z = joints[..., cols] + rng.normal(scale=sigma, size=joints.shape[:-1] + (len(cols),))
    return {s: z[..., i] for i, s in enumerate(sensors)}


@pytest.mark.parametrize("sensors", [spmkin.ACTUATED, S4, S5, spmkin.ALL_SENSORS,
                                     ("theta1A", "theta1B", "theta3C", "theta2C")])
def test_one_sample_and_batch_give_identical_results(haptic, sensors):
    rng = np.random.default_rng(3)
    R = np.concatenate([regular_poses(haptic, 12, rng), near_singular_poses(haptic, 8, rng)])
    z = _readings(haptic, R, sensors, rng)
    init = Rotation.from_rotvec(rng.normal(scale=2 * DEG, size=(len(R), 3))).as_matrix() @ R
    for initial in (None, init):
        if initial is None and len(sensors) == 4 and "theta1C" not in sensors:
            continue
        batch = estimate(haptic, z, SIG, initial=initial)
        for i in range(len(R)):
            one = estimate(haptic, {s: float(v[i]) for s, v in z.items()}, SIG,
                           initial=None if initial is None else initial[i])
            assert int(one.status) == int(batch.status[i])
            np.testing.assert_array_equal(one.R, batch.R[i])
            np.testing.assert_array_equal(one.covariance, batch.covariance[i])
            assert one.chi2 == batch.chi2[i] or (np.isnan(one.chi2) and np.isnan(batch.chi2[i]))


def test_three_sensors_pick_the_mode_nearest_initial_not_a_gauss_newton_drift(haptic):
    """The old estimator, started 4 deg from the truth with three sensors, could end 22 deg
    away; the chosen mode is now the nearest exact fit, or the sample is flagged."""
    rng = np.random.default_rng(11)
    R = regular_poses(haptic, 300, rng)
    z = _readings(haptic, R, spmkin.ACTUATED, rng)
    axis = rng.normal(size=(len(R), 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    init = Rotation.from_rotvec(4 * DEG * axis).as_matrix() @ R
    est = estimate(haptic, z, SIG, initial=init)
    err = spmkin.geodesic_angle(est.R, R)
    assert est.ok.mean() > 0.9
    assert np.all(err[est.ok] < 10 * est.sigma[est.ok])
    fk = spmkin.forward_kinematics(haptic, np.stack([z[s] for s in spmkin.ACTUATED], -1))
    near = fk.nearest(init)
    np.testing.assert_array_equal(est.mode[est.ok], near.index[est.ok])
    # no initial: never ok, even where one real solution is left (near a fold the true pair
    # of modes may have vanished)
    bare = estimate(haptic, z, SIG)
    assert not bare.ok.any() and (bare.status == Status.NO_START).mean() > 0.9


def test_three_sensors_with_initial_between_two_modes_is_ambiguous(haptic):
    R = haptic.central_rotation(30 * DEG)
    t1 = spmkin.inverse_kinematics(haptic, R).theta1
    fk = spmkin.forward_kinematics(haptic, t1)
    modes = fk.R[fk.valid]
    d = spmkin.geodesic_angle(modes[:, None], modes[None])
    d[np.diag_indices_from(d)] = np.inf
    i, j = np.unravel_index(np.argmin(d), d.shape)
    e = Rotation.from_matrix(modes[j] @ modes[i].T).as_rotvec()
    middle = Rotation.from_rotvec(0.5 * e).as_matrix() @ modes[i]
    est = estimate(haptic, dict(zip(spmkin.ACTUATED, t1, strict=True)), SIG, initial=middle)
    assert est.status == Status.NEAR_SINGULAR
    assert "ambiguous" in est.reason


def test_wrong_local_minima_are_not_reported_ok(haptic, agile_eye):
    """Readings at many poses with every sensor set: an ok estimate is within 10 sigma of
    the truth, and a glitch is INCONSISTENT with its chi-square in the reason."""
    rng = np.random.default_rng(5)
    for design in (haptic, agile_eye):
        R = np.concatenate([regular_poses(design, 150, rng), near_singular_poses(design, 50,
                                                                                 rng)])
        for sensors in (S4, S5, spmkin.ALL_SENSORS):
            z = _readings(design, R, sensors, rng)
            est = estimate(design, z, SIG)
            err = spmkin.geodesic_angle(est.R, R)
            assert np.all(err[est.ok] < 10 * est.sigma[est.ok])
            assert est.ok.mean() > 0.85
            z["theta1B"] = z["theta1B"] + 3 * DEG  # a glitch
            bad = estimate(design, z, SIG)
            # (a glitch along the fit's own freedom is absorbed, undetectably: a model
            # violation no test can see, so only most glitches are caught)
            inconsistent = bad.status == Status.INCONSISTENT
            assert inconsistent.mean() > 0.7
            k = int(np.flatnonzero(inconsistent)[0])
            assert f"chi2 {bad.chi2[k]:.4g} >" in bad.reason[k]


def test_p_value_and_threshold_set_the_test(haptic):
    rng = np.random.default_rng(8)
    R = regular_poses(haptic, 400, rng)
    z = _readings(haptic, R, S5, rng)
    est = estimate(haptic, z, SIG, p_value=0.2)
    rejected = est.status == Status.INCONSISTENT
    assert est.threshold == pytest.approx(-2 * math.log(0.2))  # chi-square, 2 dof
    np.testing.assert_array_equal(rejected, est.chi2 > est.threshold)
    assert 0.13 < rejected.mean() < 0.27
    fixed = estimate(haptic, z, SIG, chi2_threshold=1.0)
    assert fixed.threshold == 1.0
    np.testing.assert_array_equal(fixed.status == Status.INCONSISTENT, fixed.chi2 > 1.0)


def test_tracker_update_and_run_agree_and_follow_a_motion(haptic):
    rng = np.random.default_rng(4)
    R = haptic.central_rotation(np.linspace(40 * DEG, 60 * DEG, 60))
    for sensors in (spmkin.ACTUATED, S4, S5):
        z = _readings(haptic, R, sensors, rng)
        batch = Tracker(haptic, sensors, SIG, initial=R[0]).run(z)
        one = Tracker(haptic, sensors, SIG, initial=R[0])
        for i in range(len(R)):
            step = one.update({s: float(v[i]) for s, v in z.items()})
            assert step.status == batch.status[i]
            np.testing.assert_array_equal(step.R, batch.R[i])
        err = spmkin.geodesic_angle(batch.R, R)
        usable = ~batch.lost
        assert np.all(err[batch.ok] < 10 * batch.sigma[batch.ok])
        if len(sensors) > 3:
            assert usable.mean() > 0.95
        else:  # the 3-sensor FK crosses the singularity at 50 deg: flagged from there on
            # (and a few degrees before it: ok needs the other mode 20 sigmas away)
            assert batch.ok.mean() >= 0.25
            assert "re-initialise" in batch.reason[-1]
            assert not np.any(batch.ok & (err > 10 * batch.sigma))


def test_tracker_errors_name_the_key(haptic):
    tr = Tracker(haptic, S4, SIG)
    with pytest.raises(InputError, match="theta3A"):
        tr.update({"theta1A": 0.1, "theta1B": 0.2, "theta1C": 0.3})
    with pytest.raises(UnknownSensorError, match="theta9Z"):
        tr.update({"theta1A": 0.1, "theta1B": 0.2, "theta1C": 0.3, "theta3A": 0, "theta9Z": 1})
    with pytest.raises(UnknownSensorError, match="theta2B"):
        tr.update({"theta1A": 0.1, "theta1B": 0.2, "theta1C": 0.3, "theta3A": 0, "theta2B": 1})
    with pytest.raises(InputError, match="string"):
        tr.update({"theta1A": "0.1", "theta1B": 0.2, "theta1C": 0.3, "theta3A": 0})
    with pytest.raises(InputError, match="complex"):
        tr.update({"theta1A": 0.1 + 1j, "theta1B": 0.2, "theta1C": 0.3, "theta3A": 0})
    with pytest.raises(InputError, match=r"shape \(3,\)"):
        tr.run({"theta1A": np.zeros(3), "theta1B": np.zeros(3), "theta1C": np.zeros(3),
                "theta3A": np.zeros(4)})
    with pytest.raises(InputError, match="Design"):
        Tracker(haptic, haptic, SIG)
    with pytest.raises(InputError, match="string"):
        Tracker(haptic, "theta1A", SIG)


@pytest.mark.parametrize("sigma", [0.0, -1e-3, math.nan, math.inf, "0.1", 1j])
def test_bad_sigma(haptic, sigma):
    with pytest.raises(InputError, match="sigma"):
        estimate(haptic, {"theta1A": 0.1, "theta1B": 0.2, "theta1C": 0.3}, sigma)


def test_bad_readings_and_sensor_names(haptic):
    base = {"theta1A": 0.1, "theta1B": 0.2, "theta1C": 0.3}
    with pytest.raises(InputError, match="string"):
        estimate(haptic, base | {"theta3A": "x"}, SIG)
    with pytest.raises(InputError, match="complex"):
        estimate(haptic, base | {"theta3A": np.array([1j, 0])}, SIG)
    with pytest.raises(UnknownSensorError):
        estimate(haptic, base | {haptic: 0.1}, SIG)
    with pytest.raises(InputError, match="mapping"):
        estimate(haptic, [0.1, 0.2, 0.3], SIG)
    with pytest.raises(InputError, match="Design"):
        estimate("haptic", base, SIG)
    with pytest.raises(InputError, match="p_value"):
        estimate(haptic, base, SIG, p_value=2.0)
    R = haptic.central_rotation(0.5)
    cov = crb(haptic, R, {s: 0.0 for s in S4}, SIG)  # readings' keys
    np.testing.assert_allclose(cov, crb(haptic, R, S4, SIG))
    with pytest.raises(UnknownSensorError):
        crb(haptic, R, {"theta1A": 0, "theta4A": 0, "theta1C": 0}, SIG)
    with pytest.raises(InputError, match="Design"):
        crb(haptic, R, haptic, SIG)


def test_reading_model_is_undone(haptic):
    design = haptic.with_sensor_model(offsets={"theta1A": 0.3, "theta3A": -0.2},
                                      directions={"theta1B": -1})
    R = haptic.central_rotation(0.6)
    joints = spmkin.inverse_kinematics(haptic, R).joints
    z = {s: float(spmkin.sensors.readings_from_joints(design, s,
                                                      joints[spmkin.ALL_SENSORS.index(s)]))
         for s in S4}
    est = estimate(design, z, SIG)
    assert est.ok and spmkin.geodesic_angle(est.R, R) < 1e-10
    step = Tracker(design, S4, SIG).update(z)
    assert step.ok and spmkin.geodesic_angle(step.R, R) < 1e-10


def test_early_exit_agrees_with_the_full_search(haptic):
    """The early exit (no other assembly mode can compete) never changes a verdict or an
    estimate: the same samples with the full search forced (gate off)."""
    import dataclasses

    from spmkin._kernels import global_search as G
    from spmkin.fusion.mle import plan_for, run_plan
    from test_fusion_coverage import random_cone_design, sensor_sets

    rng = np.random.default_rng(3)
    early = 0
    for design in (haptic, random_cone_design(rng)):
        R = np.concatenate([regular_poses(design, 120, rng), near_singular_poses(design, 60,
                                                                                 rng)])
        for sensors in sensor_sets(rng, 1):
            if not all(s in sensors for s in spmkin.ACTUATED) or len(sensors) == 3:
                continue
            z = _readings(design, R, sensors, rng)
            zz = np.ascontiguousarray(np.stack([z[s] for s in sensors], -1))
            plan = plan_for(design, sensors, SIG)
            par = plan.par.copy()
            par[G.P_GATE] = -1.0
            Ra, _, aux, sa = run_plan(design, plan, zz, None)
            Rb, _, _, sb = run_plan(design, dataclasses.replace(plan, par=par), zz, None)
            np.testing.assert_array_equal(sa, sb)
            assert np.all(spmkin.geodesic_angle(Ra, Rb)[sa == 0] < 1e-9)
            early += int((aux[:, G.A_SEARCHED] == 0).sum())
    assert early > 1000


def test_an_ill_conditioned_closed_form_is_still_a_candidate_start():
    """Found by a hostile review (a coaxial design, four sensors): the better minimum lies
    in the basin of the theta2C closed form, whose 2x2 system is ill-conditioned; the search
    used to leave it out and report the worse minimum, 12.6 deg off, as ok."""
    r = np.radians
    d = spmkin.Design.coaxial(r(78.13013079833682), r(113.33737657599139),
                              r(59.374819734268506), r(76.54706675586658),
                              r(22.007061489367967), (1, -1, -1))
    R_true = spmkin.rotation_from_euler(*r([-82.0726, 9.9563, -92.7899]))
    z = {"theta1A": r(110.1295), "theta1B": r(16.51474), "theta1C": r(5.34737),
         "theta2C": r(-122.28554)}
    est = spmkin.estimate(d, z, r(0.05))
    err = spmkin.geodesic_angle(est.R, R_true)
    assert not est.ok or err < 4 * est.sigma
    assert est.chi2 < 5.0  # the better of the two minima (9.54 and 3.17)


def test_three_sensor_estimates_near_the_singularity_are_not_overconfident(haptic):
    """With three sensors and ``initial`` = the truth, poses within 1 deg of the central
    singularity used to pass as ok with mean d^2 8.9 (chi-square 3 has 3): an estimate that
    noise pushed away from the fold has a smaller covariance than the truth's. Now the other
    mode must be 20 sigmas away; what passes is calibrated."""
    from scipy.spatial.transform import Rotation
    rng = np.random.default_rng(2)
    n = 1500
    R = Rotation.from_rotvec(rng.normal(0, 0.3 * DEG, (n, 3))).as_matrix() @ \
        haptic.central_rotation(rng.uniform(49 * DEG, 51 * DEG, n))
    ik = spmkin.inverse_kinematics(haptic, R)
    R, t1 = R[ik.ok], ik.theta1[ik.ok]
    z = {s: t1[:, i] + rng.normal(0, SIG, len(R)) for i, s in enumerate(spmkin.ACTUATED)}
    est = spmkin.estimate(haptic, z, SIG, initial=R)
    ok = np.asarray(est.ok)
    if ok.any():
        e = Rotation.from_matrix(est.R[ok] @ np.swapaxes(R[ok], -1, -2)).as_rotvec()
        d2 = np.einsum("ni,nij,nj->n", e, np.linalg.inv(est.covariance[ok]), e)
        assert np.all(d2 < 16.27)  # chi-square 3's 1 - 1e-3 quantile
    assert ok.mean() < 0.005


def test_estimate_applies_the_joint_limits_one_sample_and_batch(haptic):
    dl = haptic.with_limits({"theta2A": (-0.1, 0.1)})
    R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))  # theta2A = -77.8 deg
    j = spmkin.inverse_kinematics(dl, R).joints[[0, 1, 2, 6]]
    assert estimate(dl, dict(zip(S4, j, strict=True)), 1e-3).status == Status.OUT_OF_LIMITS
    batch = estimate(dl, {s: np.array([v]) for s, v in zip(S4, j, strict=True)}, 1e-3)
    assert batch.status.tolist() == [Status.OUT_OF_LIMITS]
    assert estimate(haptic, dict(zip(S4, j, strict=True)), 1e-3).ok  # no limits: ok


def test_fold_starts_from_the_forward_cascade_match_the_stand_alone_ones(haptic):
    # the estimate takes the roots of p', p'' and p''' from the forward kinematics' cascade
    # (on [-1.001, 1.001]); the stand-alone fold starts isolate them again (on [-1, 1]): the
    # same starts to rounding, near haptic's central singularity and on regular poses
    from spmkin._kernels import forward as F
    from spmkin._kernels import global_search as G

    rng = np.random.default_rng(5)
    R = np.concatenate([regular_poses(haptic, 40, rng), near_singular_poses(haptic, 40, rng)])
    t1 = spmkin.inverse_kinematics(haptic, R).theta1 + rng.normal(scale=1e-3, size=(len(R), 3))
    p = haptic.kernel_params
    work = F.fk_workspace()
    out = (np.empty((1, F.MAX_MODES, 3, 3)), np.empty((1, F.MAX_MODES), np.bool_),
           np.empty((5, 1, F.MAX_MODES)), np.empty((1, F.MAX_MODES), np.int8))
    a, b = np.empty((G.MAX_FOLDS, 3, 3)), np.empty((G.MAX_FOLDS, 3, 3))
    n_total = 0
    for th in t1:
        F.fk_sample(p.u, p.m, p.um, p.v_platform, p.link, p.platform_pairs, p.platform_frames,
                    th[None], 0, F.CLOSURE_TOLERANCE, work, *out)
        nb = G.fold_starts_from_fk(work[1], work[0], p.link, p.platform_frames, work[2], 0.05,
                                   b, work[17], work[12], work[13], work[3], work[14])
        na = G.fold_starts(work[1], work[0], p.link, p.platform_frames, work[2], 0.05, a)
        assert na == nb
        np.testing.assert_allclose(b[:nb], a[:na], atol=1e-8)
        n_total += na
        # a zero leading coefficient: the stand-alone cascades, the same code bit for bit
        c = work[2].copy()
        c[8] = 0.0
        nb = G.fold_starts_from_fk(work[1], work[0], p.link, p.platform_frames, c, 0.05, b,
                                   work[17], work[12], work[13], work[3], work[14])
        na = G.fold_starts(work[1], work[0], p.link, p.platform_frames, c, 0.05, a)
        assert na == nb and np.array_equal(b[:nb], a[:na])
    assert n_total > len(R) // 2  # the comparison is not vacuous
