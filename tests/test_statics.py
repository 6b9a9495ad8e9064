"""Velocities and torques (spmkin.statics) against independent answers: the power balance,
central finite differences of the inverse and forward kinematics, the payload's potential
energy, brute-force capacity, and the worked examples of docs/CONVENTIONS.md."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from scipy.spatial.transform import Rotation

import spmkin
from conftest import general_designs, passive_reference, reachable_pose
from spmkin import InputError, NotARotationError, Status, statics
from spmkin._kernels import statics as kstatics
from spmkin.jacobians import PARALLEL_TOLERANCE, SINGULAR_TOLERANCE


def test_worked_examples_of_the_conventions():
    h = spmkin.Design.preset("haptic")
    R = h.central_rotation(math.radians(30.0))
    r6 = lambda a: (np.round(a, 6) + 0.0).tolist()  # noqa: E731
    assert r6(statics.motor_torques(h, R, [0, 0, 1]).value) == [-0.746266, -0.579766, -0.159823]
    assert r6(statics.platform_torque(h, R, [1, 0, 0]).value) == [1.0, -0.532667, -1.140346]
    g = statics.gravity_torques(h, R, 0.5, [0.0, 0.0, 0.05])
    assert r6(g.tau_platform) == [0.141595, -0.141595, 0.0]
    assert r6(g.tau_motor) == [0.059462, -0.083037, 0.023576]
    o = spmkin.Design.preset("orbita3d")
    Ro = Rotation.from_euler("x", 10.0, degrees=True).as_matrix()
    yaw = statics.motor_torques(o, Ro, [0, 0, 1]).value
    assert r6(yaw) == [0.333623, 0.401823, 0.264553]
    assert math.isclose(yaw.sum(), 1.0, abs_tol=1e-12)  # the coaxial actuators share the yaw
    assert r6(statics.gravity_torques(o, Ro, 0.5, [0, 0, 0.05]).tau_motor) == \
        [-0.038642, 0.015284, 0.023359]


def test_kernel_tolerances_are_those_of_jacobians():
    assert kstatics.PARALLEL_TOLERANCE == PARALLEL_TOLERANCE
    assert kstatics.SERIAL_TOLERANCE == SINGULAR_TOLERANCE


def _poses(design, rng, n=6):
    out = [reachable_pose(design, rng) for _ in range(n)]
    out = [R for R in out if R is not None]
    return np.array(out) if out else None


@settings(max_examples=30)
@given(general_designs())
def test_power_balance_and_round_trips_on_random_designs(design):
    rng = np.random.default_rng(1)
    R = _poses(design, rng)
    if R is None:
        return
    dt1 = rng.normal(size=(len(R), 3))
    tau_m = rng.normal(size=(len(R), 3))
    w = statics.angular_velocity(design, R, dt1)
    tp = statics.platform_torque(design, R, tau_m)
    ok = w.ok & tp.ok & (w.condition > 1e-3) & (tp.condition > 1e-3)
    if not ok.any():
        return
    lhs = np.einsum("ni,ni->n", tau_m, dt1)[ok]
    rhs = np.einsum("ni,ni->n", tp.value, w.value)[ok]
    scale = (np.linalg.norm(tau_m, axis=-1) * np.linalg.norm(dt1, axis=-1))[ok] / w.condition[ok]
    assert np.all(np.abs(lhs - rhs) <= 1e-12 * scale)
    back = statics.motor_torques(design, R, tp.value)
    np.testing.assert_allclose(back.value[ok], tau_m[ok], atol=1e-12 / w.condition[ok].min())
    rates = statics.actuated_rates(design, R, w.value)
    np.testing.assert_allclose(rates.value[ok], dt1[ok], atol=1e-12 / w.condition[ok].min())


def _log(R):
    return Rotation.from_matrix(R).as_rotvec()


@pytest.mark.parametrize("name", ["haptic", "orbita3d", "as_built_haptic", "agile_eye"])
def test_joint_rates_against_finite_differences_of_the_inverse_kinematics(name):
    d = spmkin.Design.preset(name)
    rng = np.random.default_rng(2)
    h = 1e-6
    for R in _poses(d, rng, 5):
        omega = rng.normal(size=3)
        res = statics.joint_rates(d, R, omega)
        assert res.ok
        Rp = Rotation.from_rotvec(h * omega).as_matrix() @ R  # dR/dt = [omega]_x R
        Rm = Rotation.from_rotvec(-h * omega).as_matrix() @ R
        ip, im = spmkin.inverse_kinematics(d, Rp), spmkin.inverse_kinematics(d, Rm)
        for got, a, b in ((res.dtheta1, ip.theta1, im.theta1),):
            np.testing.assert_allclose(got, np.angle(np.exp(1j * (a - b))) / (2 * h), atol=1e-6)
        # the passive rates against the conventions' own passive angles (conftest)
        p2, p3 = passive_reference(d, Rp, ip.theta1)
        m2, m3 = passive_reference(d, Rm, im.theta1)
        np.testing.assert_allclose(res.dtheta2, np.angle(np.exp(1j * (p2 - m2))) / (2 * h),
                                   atol=1e-6)
        np.testing.assert_allclose(res.dtheta3, np.angle(np.exp(1j * (p3 - m3))) / (2 * h),
                                   atol=1e-6)


@pytest.mark.parametrize("name", ["haptic", "orbita3d", "as_built_haptic"])
def test_angular_velocity_against_finite_differences_of_the_forward_kinematics(name):
    d = spmkin.Design.preset(name)
    rng = np.random.default_rng(3)
    h = 1e-6
    for R in _poses(d, rng, 4):
        t1 = spmkin.inverse_kinematics(d, R).theta1
        for k in range(3):
            e = np.eye(3)[k]
            res = statics.angular_velocity(d, R, e)
            if res.condition < 1e-2:
                continue
            Rp = spmkin.forward_kinematics(d, t1 + h * e).nearest(R).R
            Rm = spmkin.forward_kinematics(d, t1 - h * e).nearest(R).R
            np.testing.assert_allclose(res.value, _log(Rp @ Rm.T) / (2 * h), atol=1e-6)


@pytest.mark.parametrize("name", ["haptic", "orbita3d", "as_built_haptic"])
def test_gravity_torques_are_the_gradient_of_the_potential_energy(name):
    d = spmkin.Design.preset(name)
    rng = np.random.default_rng(4)
    mass, com, g = 0.7, np.array([0.01, -0.02, 0.05]), np.array([0.3, -1.0, -9.7])
    h = 1e-6
    for R in _poses(d, rng, 4):
        res = statics.gravity_torques(d, R, mass, com, g)
        assert res.ok
        np.testing.assert_allclose(res.tau_platform, -np.cross(R @ com, mass * g), atol=1e-15)
        t1 = res.theta1

        def energy(theta1, R=R):
            Rt = spmkin.forward_kinematics(d, theta1).nearest(R).R
            return -mass * g @ (Rt @ com)

        grad = [(energy(t1 + h * e) - energy(t1 - h * e)) / (2 * h) for e in np.eye(3)]
        np.testing.assert_allclose(res.tau_motor, grad, atol=1e-7)


def test_default_gravity_points_down_the_base_z_axis():
    d = spmkin.Design.preset("orbita3d")
    R = Rotation.from_euler("x", 10.0, degrees=True).as_matrix()
    a = statics.gravity_torques(d, R, 0.5, [0, 0, 0.05])
    b = statics.gravity_torques(d, R, 0.5, [0, 0, 0.05], gravity=[0, 0, -9.81])
    assert np.array_equal(a.tau_motor, b.tau_motor)


def test_near_singular_maps_are_flagged_with_their_condition_never_inf():
    d = spmkin.Design.preset("haptic")
    R = d.central_rotation(np.radians([30.0, 50.0]))  # 50 deg: the central parallel singularity
    mt = statics.motor_torques(d, R, [0.0, 0.0, 1.0])
    assert mt.status.tolist() == [Status.OK, Status.NEAR_SINGULAR]
    assert np.isfinite(mt.value).all() and mt.condition[1] < PARALLEL_TOLERANCE
    assert "1/cond(A)" in mt.reason[1] and mt.reason[0] == ""
    np.testing.assert_allclose(mt.condition, spmkin.parallel_dexterity(d, R), rtol=1e-6)
    w = statics.angular_velocity(d, R, [1.0, 0.0, 0.0])
    assert w.status.tolist() == [Status.OK, Status.NEAR_SINGULAR]
    # the maps through inv(B) stay fine at a parallel singularity
    assert statics.actuated_rates(d, R, [0.0, 0.0, 1.0]).ok.all()
    assert statics.platform_torque(d, R, [1.0, 0.0, 0.0]).ok.all()
    np.testing.assert_allclose(statics.platform_torque(d, R, [1, 0, 0]).condition,
                               spmkin.serial_measure(d, R), rtol=1e-12)


def test_the_grid_pose_nearest_the_central_singularity_is_flagged_and_finite():
    d = spmkin.Design.preset("haptic")
    grid = np.radians(np.linspace(40.0, 60.0, 2001))
    eta = spmkin.parallel_dexterity(d, d.central_rotation(grid))
    R = d.central_rotation(grid[np.argmin(eta)])
    res = statics.motor_torques(d, R, [1.0, 1.0, 1.0])
    assert res.status == Status.NEAR_SINGULAR and not np.isinf(res.value).any()


def test_unreachable_pose_gives_nan_and_its_status():
    d = spmkin.Design.preset("haptic")
    for fn in (statics.angular_velocity, statics.actuated_rates, statics.platform_torque,
               statics.motor_torques):
        res = fn(d, np.eye(3), [1.0, 0.0, 0.0])
        assert res.status == Status.UNREACHABLE and np.isnan(res.value).all()
        assert res.reason.startswith("unreachable")
    g = statics.gravity_torques(d, np.eye(3), 1.0, [0, 0, 0.1])
    assert np.isnan(g.tau_motor).all() and np.isnan(g.tau_platform).all()


def test_batches_broadcast_and_keep_their_shape():
    d = spmkin.Design.preset("haptic")
    R = d.central_rotation(np.radians(np.linspace(20, 40, 6))).reshape(2, 3, 3, 3)
    res = statics.motor_torques(d, R, [0.0, 0.0, 1.0])
    assert res.value.shape == (2, 3, 3) and res.status.shape == (2, 3)
    one = statics.motor_torques(d, R[1, 2], [0.0, 0.0, 1.0])
    assert np.array_equal(one.value, res.value[1, 2])
    many = statics.angular_velocity(d, R[0, 0], np.eye(3))
    assert many.value.shape == (3, 3)


def test_prepared_equals_the_batch_bit_for_bit():
    d = spmkin.Design.preset("as_built_haptic")
    rng = np.random.default_rng(5)
    R = _poses(d, rng, 8)
    x = rng.normal(size=(len(R), 3))
    p = statics.Prepared(d, mass=0.4, com=[0.0, 0.01, 0.04], gravity=[0.0, 0.0, -9.81])
    cases = [(p.angular_velocity, statics.angular_velocity),
             (p.actuated_rates, statics.actuated_rates),
             (p.platform_torque, statics.platform_torque),
             (p.motor_torques, statics.motor_torques)]
    for one, batch in cases:
        res = batch(d, R, x)
        for i in range(len(R)):
            assert np.array_equal(one(np.ascontiguousarray(R[i]), x[i]), res.value[i])
            assert p.status == res.status[i] and p.condition == res.condition[i]
    g = statics.gravity_torques(d, R, 0.4, [0.0, 0.01, 0.04])
    for i in range(len(R)):
        assert np.array_equal(p.gravity_torques(R[i]), g.tau_motor[i])
        assert np.array_equal(p.tau_platform, g.tau_platform[i])
        assert np.array_equal(p.theta1, g.theta1[i])
    # a transposed (non-contiguous) view is read correctly
    assert np.array_equal(p.motor_torques(R[0].T.copy().T, x[0]),
                          statics.motor_torques(d, R[0], x[0]).value)


def test_prepared_flags_bad_samples_without_raising():
    p = statics.Prepared(spmkin.Design.preset("orbita3d"))
    out = p.motor_torques(2 * np.eye(3), np.zeros(3))
    assert p.status == Status.BAD_INPUT and np.isnan(out).all()
    out = p.motor_torques(np.eye(3), np.array([np.inf, 0.0, 0.0]))
    assert p.status == Status.BAD_INPUT and np.isnan(out).all() and not p.ok
    p.motor_torques(np.eye(3), np.zeros(3))
    assert p.ok and p.reason == ""


def test_capacity_against_brute_force():
    d = spmkin.Design.preset("haptic")
    R = d.central_rotation(np.radians(30.0))
    lim = np.array([1.0, 2.0, 0.5])
    rng = np.random.default_rng(6)
    dirs = rng.normal(size=(4000, 3))
    dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
    cap = statics.torque_capacity(d, R, lim, direction=dirs)
    # along d: the motor torques of cap * d touch a limit and stay inside all
    tm = statics.motor_torques(d, R, cap.along[:, None] * dirs).value
    np.testing.assert_allclose(np.max(np.abs(tm) / lim, axis=-1), 1.0, rtol=1e-12)
    iso = float(cap.isotropic[0])
    assert cap.along.min() >= iso * (1 - 1e-12) and cap.along.min() <= iso * 1.01
    weak = statics.torque_capacity(d, R, lim, direction=cap.weakest[0])
    assert math.isclose(float(weak.along), iso, rel_tol=1e-12)
    # 0 at the parallel singularity, never inf or NaN
    sing = statics.torque_capacity(d, d.central_rotation(np.radians(50.0)), lim, [0, 0, 1])
    assert sing.ok and 0 <= sing.isotropic < 1e-5 and 0 <= sing.along < 1e-4
    assert statics.torque_capacity(d, R, lim).along is None


@pytest.mark.parametrize("call, message", [
    (lambda d: statics.motor_torques(d, np.eye(3), [1.0, 2.0]), "tau_platform of shape"),
    (lambda d: statics.angular_velocity(d, np.eye(3), [np.nan, 0, 0]), "Expected dtheta1 finite"),
    (lambda d: statics.actuated_rates(d, np.eye(2), [0, 0, 0]), "Expected R as rotation"),
    (lambda d: statics.motor_torques(d, np.zeros((2, 3, 3)), np.zeros((3, 3))),
     "broadcastable"),
    (lambda d: statics.gravity_torques(d, np.eye(3), -1.0, [0, 0, 0]), "Expected mass"),
    (lambda d: statics.gravity_torques(d, np.eye(3), 1.0, [0, 0]), "com of shape"),
    (lambda d: statics.torque_capacity(d, np.eye(3), [1.0, 0.0, 1.0]), "Expected limits"),
    (lambda d: statics.torque_capacity(d, np.eye(3), [1, 1, 1], [0, 0, 0]), "nonzero"),
    (lambda d: statics.motor_torques("haptic", np.eye(3), [0, 0, 0]), "Expected design"),
])
def test_bad_arguments_raise_typed_errors_naming_them(call, message):
    with pytest.raises(InputError, match=message):
        call(spmkin.Design.preset("haptic"))


def test_a_matrix_that_is_not_a_rotation_is_named():
    d = spmkin.Design.preset("haptic")
    R = np.stack([d.central_rotation(0.5), 2 * np.eye(3)])
    with pytest.raises(NotARotationError, match=r"index \(1,\)"):
        statics.motor_torques(d, R, [0.0, 0.0, 1.0])


@pytest.mark.parametrize("name", ["haptic", "orbita3d", "as_built_haptic"])
def test_prepared_jacobian_and_the_compiled_velocity_analysis_match_the_conventions(name):
    d = spmkin.Design.preset(name)
    rng = np.random.default_rng(7)
    R = _poses(d, rng, 6)
    p = statics.Prepared(d)
    t1 = spmkin.inverse_kinematics(d, R).theta1
    ref = spmkin.velocity_analysis(d, R, theta1=t1)  # the numpy path, theta1 given
    fast = spmkin.velocity_analysis(d, R)  # the compiled path
    np.testing.assert_allclose(fast.A, ref.A, atol=1e-14)
    np.testing.assert_allclose(fast.B, ref.B, atol=1e-14)
    np.testing.assert_allclose(fast.w, ref.w, atol=1e-14)
    np.testing.assert_allclose(fast.eta_A, ref.eta_A, rtol=1e-9)
    assert np.array_equal(fast.status, ref.status)
    for i in range(len(R)):
        np.testing.assert_allclose(p.jacobian(R[i]), ref.J[i], rtol=1e-10, atol=1e-12)
        assert p.status == ref.status[i]
    assert np.isnan(p.jacobian(np.eye(3) if name != "orbita3d" else 2 * np.eye(3))).all()
