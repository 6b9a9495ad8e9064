import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import spmkin
from conftest import designs, pose_near_center, rotations
from spmkin import InputError
from spmkin.fusion import Tracker, crb, estimate, joint_sensitivities, rms_bound, safe_sensors
from spmkin.status import Status
from spmkin.studies.accuracy import noisy_readings

DEG = math.pi / 180
SIG = 0.04 * DEG
SETS = [spmkin.ACTUATED + ("theta3A",), spmkin.ACTUATED + ("theta2B",),
        spmkin.ACTUATED + ("theta2A", "theta3A"), ("theta1A", "theta1B", "theta3C", "theta2C"),
        spmkin.ALL_SENSORS]


@given(designs(), rotations(), st.sampled_from(SETS))
def test_noise_free_mle_gives_the_exact_pose(design, pose, sensors):
    R = pose_near_center(design, *pose)
    ik = spmkin.inverse_kinematics(design, R)
    assume(ik.ok and spmkin.serial_measure(design, R) > 1e-2)
    cov = crb(design, R, sensors, SIG)
    assume(np.all(np.isfinite(cov)) and rms_bound(cov) < 100 * SIG)
    readings = {s: ik.joints[spmkin.ALL_SENSORS.index(s)] for s in sensors}
    # start a few degrees away when no closed form is available
    start = Rotation.from_rotvec([0.02, -0.03, 0.01]).as_matrix() @ R
    est = estimate(design, readings, SIG, initial=start)
    if not all(a in sensors for a in spmkin.ACTUATED):
        # no closed form and no assembly modes: a local search from `initial` only, which may
        # leave the workspace near its edge; then it must say so (never a wrong ok)
        assume(est.ok or est.status not in (spmkin.Status.UNREACHABLE,
                                             spmkin.Status.NOT_CONVERGED))
    assert est.ok, est.reason
    assert spmkin.geodesic_angle(est.R, R) < 1e-10
    assert est.chi2 < 1e-12
    np.testing.assert_allclose(est.covariance, cov, rtol=1e-6, atol=1e-20)


@given(designs(), rotations())
def test_joint_derivatives_against_finite_differences(design, pose):
    R = pose_near_center(design, *pose)
    assume(spmkin.inverse_kinematics(design, R).ok)
    assume(spmkin.serial_measure(design, R) > 1e-2)
    angles, D, ok = joint_sensitivities(design, R)
    assert ok
    np.testing.assert_allclose(angles, spmkin.inverse_kinematics(design, R).joints, atol=1e-13)
    h = 1e-6
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        plus = spmkin.inverse_kinematics(design, Rotation.from_rotvec(e).as_matrix() @ R)
        minus = spmkin.inverse_kinematics(design, Rotation.from_rotvec(-e).as_matrix() @ R)
        assume(plus.ok and minus.ok)
        fd = np.angle(np.exp(1j * (plus.joints - minus.joints))) / (2 * h)
        np.testing.assert_allclose(D[:, i], fd, rtol=1e-5, atol=1e-5)
    # the actuated rows are J^-1 = inv(B) A
    A, B = spmkin.velocity_matrices(design, R)
    np.testing.assert_allclose(D[:3], A / np.diagonal(B)[:, None], atol=1e-10)


def test_mle_covariance_matches_monte_carlo(haptic):
    rng = np.random.default_rng(5)
    n = 4000
    R = np.broadcast_to(haptic.central_rotation(48 * DEG), (n, 3, 3))
    sensors = spmkin.ACTUATED + ("theta3A",)
    z = noisy_readings(haptic, R, SIG, rng)
    est = estimate(haptic, {s: z[s] for s in sensors}, SIG)
    # the chi-square test rejects about 1e-4 of the samples (its p-value)
    assert (~est.ok).sum() <= 3 and np.all(est.status[~est.ok] == Status.INCONSISTENT)
    est.R[~est.ok] = R[~est.ok]
    err = Rotation.from_matrix(np.einsum("nij,nkj->nik", est.R, R)).as_rotvec()  # base frame
    empirical = np.cov(err.T)
    predicted = est.covariance.mean(axis=0)
    # sampling error of a covariance with n draws: about sqrt(2 / n) = 2 % of its scale
    scale = np.sqrt(np.outer(np.diag(predicted), np.diag(predicted)))
    np.testing.assert_allclose(empirical / scale, predicted / scale, atol=0.08)
    assert np.mean(est.chi2) == pytest.approx(1.0, rel=0.1)  # 4 sensors - 3 dof = 1


def test_no_estimator_beats_the_bound_on_average(haptic):
    from spmkin.studies.accuracy import run_accuracy
    from spmkin.studies.fusion_extra import accuracy_bounds, accuracy_extra

    acc = run_accuracy(haptic, n=1000, seed=2, extra=accuracy_extra)
    bounds = accuracy_bounds(haptic, haptic.central_rotation(acc.phi_true), acc.sigma)
    rms = {k: np.sqrt(np.nanmean(e.geodesic_error ** 2)) for k, e in acc.errors.items()}
    slack = 1 - 3 / math.sqrt(2 * 1000)
    assert rms["fk3"] >= slack * bounds["3 sensors"]
    for key in ("theta3A", "mle4"):
        assert rms[key] >= slack * bounds["4 sensors (theta3A)"]
    assert rms["theta2A"] >= slack * bounds["4 sensors (theta2A)"]
    assert rms["mle5"] >= slack * bounds["5 sensors"]
    # and the MLE reaches it: within 5 % at n = 1000
    assert rms["mle4"] / bounds["4 sensors (theta3A)"] == pytest.approx(1.0, abs=0.05)
    assert rms["mle5"] / bounds["5 sensors"] == pytest.approx(1.0, abs=0.05)


def test_bound_blows_up_only_without_a_passive_sensor(haptic):
    R = haptic.central_rotation(np.radians([30.0, 49.99995923816225]))
    three = crb(haptic, R, spmkin.ACTUATED, SIG)
    four = crb(haptic, R, spmkin.ACTUATED + ("theta3A",), SIG)
    gain3 = np.sqrt(np.trace(three, axis1=-2, axis2=-1)) / SIG
    gain4 = np.sqrt(np.trace(four, axis1=-2, axis2=-1)) / SIG
    assert gain3[0] < 20 and (gain3[1] > 1e4 or not np.isfinite(gain3[1]))
    assert np.all(gain4 < 5)
    safe = safe_sensors(haptic, R)
    np.testing.assert_array_equal(safe["fk3"], [True, False])
    assert safe["theta3A"].all() and safe["mle:theta3A"].all()


def test_agile_eye_case_1_is_unsafe_but_the_mle_is_accurate(agile_eye):
    rng = np.random.default_rng(1)
    R = Rotation.from_rotvec(rng.normal(scale=0.3, size=(300, 3))).as_matrix() @ \
        agile_eye.central_rotation(0.4)
    R = R[spmkin.inverse_kinematics(agile_eye, R).ok]
    assert not safe_sensors(agile_eye, R)["theta2A"].any()
    sensors = spmkin.ACTUATED + ("theta2A",)
    z = noisy_readings(agile_eye, R, SIG, rng)
    est = estimate(agile_eye, {s: z[s] for s in sensors}, SIG)
    assert est.ok.mean() > 0.95
    rms = np.sqrt(np.mean(spmkin.geodesic_angle(est.R[est.ok], R[est.ok]) ** 2))
    assert rms / rms_bound(crb(agile_eye, R[est.ok], sensors, SIG)) < 1.15


def test_tracker_survives_glitches_and_the_singularity(haptic):
    from spmkin.studies.trajectory import sweep

    rng = np.random.default_rng(9)
    phi = sweep(40 * DEG, 60 * DEG, 201)
    R = haptic.central_rotation(phi)
    sensors = spmkin.ACTUATED + ("theta2A", "theta3A")
    z = noisy_readings(haptic, R, SIG, rng)
    glitches = [30, 100, 150]
    z["theta1B"] = z["theta1B"].copy()
    z["theta1B"][glitches] += 5 * DEG
    tracker = Tracker(haptic, sensors, SIG, initial=R[0])
    steps = tracker.run({s: z[s] for s in sensors})
    status = [s.status for s in steps]
    for g in glitches:
        assert status[g] == Status.GLITCH and steps[g].dropped == "theta1B"
        assert "theta1B" in steps[g].reason
    assert status.count(Status.GLITCH) <= len(glitches) + 2
    assert steps.ok.sum() + status.count(Status.GLITCH) >= len(steps) - 2
    err = spmkin.geodesic_angle(np.stack([s.R for s in steps]), R)
    bound = np.sqrt(np.trace(crb(haptic, R, sensors, SIG), axis1=-2, axis2=-1))
    assert np.max(err) < 6 * np.max(bound)          # no mode jump, even at phi = 50 deg
    assert np.sqrt(np.mean(err ** 2)) < 1.3 * rms_bound(crb(haptic, R, sensors, SIG))


def test_three_actuated_sensors_need_a_prior(haptic):
    R = haptic.central_rotation(30 * DEG)
    ik = spmkin.inverse_kinematics(haptic, R)
    readings = dict(zip(spmkin.ACTUATED, ik.theta1, strict=True))
    est = estimate(haptic, readings, SIG)
    assert not est.ok and "no starting point" in est.reason
    assert "fit the three readings exactly" in est.reason
    near = Rotation.from_rotvec([0.05, 0, 0]).as_matrix() @ R
    est = estimate(haptic, readings, SIG, initial=near)
    assert est.ok and spmkin.geodesic_angle(est.R, R) < 1e-10
    assert 0 <= est.mode < est.n_modes and est.separation > 8


def test_bad_inputs(haptic):
    with pytest.raises(InputError, match="three sensors"):
        estimate(haptic, {"theta1A": 0.1, "theta1B": 0.2}, SIG)
    with pytest.raises(spmkin.UnknownSensorError):
        estimate(haptic, {"theta1A": 0.1, "theta1B": 0.2, "theta9Z": 0.3}, SIG)
    with pytest.raises(InputError, match=r"Expected theta1B finite, got nan at index \(1,\)"):
        estimate(haptic, {"theta1A": [0.1, 0.1], "theta1B": [0.2, np.nan], "theta1C": 0.3}, SIG)
    with pytest.raises(InputError, match=r"^Expected sigma in \[1e-12, pi\] rad"):
        estimate(haptic, {"theta1A": 0.1, "theta1B": 0.2, "theta1C": 0.3}, -1.0)
    with pytest.raises(InputError, match="no value"):
        estimate(haptic, {"theta1A": 0.1, "theta1B": 0.2, "theta1C": 0.3}, {"theta1A": 1e-3})
    with pytest.raises(InputError, match="broadcast"):
        estimate(haptic, {"theta1A": [0.1, 0.2], "theta1B": [0.2, 0.1, 0.3], "theta1C": 0.3},
                 SIG)
