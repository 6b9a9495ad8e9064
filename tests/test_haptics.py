"""The haptic renderer (spmkin.haptics) against independent answers: energies differentiated
numerically (scipy's rotation vectors), the statics maps, and the saturation rule."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import spmkin
from spmkin import InputError, Status, statics
from spmkin.haptics import (
    Renderer,
    Spring,
    VelocityEstimator,
    Wall,
    estimate_angular_velocity,
)

H = spmkin.Design.preset("haptic")
R30 = H.central_rotation(math.radians(30.0))


def _exp(v):
    return Rotation.from_rotvec(v).as_matrix()


def _log(R):
    return Rotation.from_matrix(R).as_rotvec()


def _torque_of_energy(energy, R, h=1e-6):
    """-dE/d(delta) for R -> exp([delta]_x) R, by central differences."""
    return np.array([-(energy(_exp(h * e) @ R) - energy(_exp(-h * e) @ R)) / (2 * h)
                     for e in np.eye(3)])


@pytest.mark.parametrize("angle", [0.05, 0.8, 2.5])
def test_spring_torque_is_minus_the_gradient_of_its_energy(angle):
    k = 3.0
    rng = np.random.default_rng(0)
    axis = rng.normal(size=3)
    target = _exp(angle * axis / np.linalg.norm(axis)) @ R30
    r = Renderer(H, [1e3] * 3, spring=Spring(target, stiffness=k))
    got = r.step(R30, np.zeros(3)).demand
    want = _torque_of_energy(lambda Q: 0.5 * k * np.sum(_log(target @ Q.T) ** 2), R30)
    np.testing.assert_allclose(got, want, atol=1e-7)


def test_spring_damper_brakes_with_its_damping():
    r = Renderer(H, [1e3] * 3, spring=Spring(R30, stiffness=1.0, damping=0.2))
    omega = np.array([0.3, -0.1, 0.5])
    np.testing.assert_allclose(r.step(R30, omega).demand, -0.2 * omega, atol=1e-15)


def test_wall_is_inactive_inside_the_cone_and_a_gradient_outside():
    d = spmkin.Design.preset("orbita3d")
    axis = np.array([0.0, 0.0, 1.0])
    k, half = 4.0, 0.3
    r = Renderer(d, [1e3] * 3, wall=Wall(half_angle=half, stiffness=k, axis=axis,
                                         damping=0.5))
    rng = np.random.default_rng(1)
    for _ in range(20):  # inside: exactly zero, whatever the velocity
        v = rng.normal(size=3)
        R = _exp(rng.uniform(0, 0.99 * half) * v / np.linalg.norm(v[:2] + 1e-300) *
                 np.array([1.0, 1.0, 0.0]))
        tilt = math.acos(np.clip((R @ [0, 0, 1]) @ axis, -1, 1))
        if tilt >= half:
            continue
        assert np.array_equal(r.step(R, rng.normal(size=3)).demand, np.zeros(3))

    def energy(Q):
        t = math.acos(np.clip((Q @ [0.0, 0.0, 1.0]) @ axis, -1.0, 1.0))
        return 0.5 * k * max(0.0, t - half) ** 2

    R = _exp([0.5, 0.2, 0.1])  # tilted about 0.54 rad: inside the wall
    got = r.step(R, np.zeros(3)).demand
    np.testing.assert_allclose(got, _torque_of_energy(energy, R), atol=1e-7)
    assert np.linalg.norm(got) > 0.5
    # the damper acts only on the motion into the wall
    q = got / np.linalg.norm(got)
    into = -q  # rotating about -q tilts the pointer further out
    assert np.linalg.norm(r.step(R, into).demand) > np.linalg.norm(got)
    np.testing.assert_allclose(r.step(R, -into).demand, got, atol=1e-15)


def test_saturation_scales_all_motors_and_keeps_the_direction():
    lim = np.array([0.2, 0.3, 0.25])
    rng = np.random.default_rng(2)
    for _ in range(10):
        torque = rng.normal(size=3) * 5.0
        r = Renderer(H, lim, torque=torque)
        step = r.step(R30, np.zeros(3))
        assert step.status == Status.SATURATED and 0 < step.scale < 1
        assert step.reason.startswith("saturated")
        np.testing.assert_allclose(np.max(np.abs(step.tau_motor) / lim), 1.0, rtol=1e-12)
        # the platform receives the demanded direction: checked with the independent map
        tp = statics.platform_torque(H, R30, step.tau_motor).value
        np.testing.assert_allclose(tp, step.scale * torque, atol=1e-12)
        np.testing.assert_allclose(np.cross(tp, torque), 0, atol=1e-12)
        full = statics.motor_torques(H, R30, torque).value
        np.testing.assert_allclose(step.tau_motor, step.scale * full, rtol=1e-12)
    ok = Renderer(H, lim, torque=[0.0, 0.0, 0.01]).step(R30, np.zeros(3))
    assert ok.ok and ok.scale == 1.0


def test_singular_and_unreachable_poses_are_flagged():
    r = Renderer(H, [1.0] * 3, torque=[0.0, 0.0, 0.1])
    sing = r.step(H.central_rotation(math.radians(50.0)), np.zeros(3))
    assert sing.status == Status.NEAR_SINGULAR and np.isfinite(sing.tau_motor).all()
    assert np.max(np.abs(sing.tau_motor)) <= 1.0 + 1e-12 and "cannot render" in sing.reason
    far = r.step(np.eye(3), np.zeros(3))
    assert far.status == Status.UNREACHABLE and not far.tau_motor.any() and far.scale == 0
    bad = r.step(R30, np.array([np.nan, 0.0, 0.0]))
    assert bad.status == Status.BAD_INPUT and not bad.tau_motor.any()
    assert r.step(2 * np.eye(3), np.zeros(3)).status == Status.BAD_INPUT


def test_step_equals_render_bit_for_bit():
    rng = np.random.default_rng(3)
    R = _exp(rng.normal(scale=0.3, size=(50, 3))) @ R30
    omega = rng.normal(size=(50, 3))
    r = Renderer(H, [0.3, 0.3, 0.3], spring=Spring(R30, 2.0, 0.1),
                 wall=Wall(half_angle=0.2, stiffness=3.0, damping=0.1), torque=[0, 0.01, 0])
    batch = r.render(R, omega)
    assert set(batch.status.tolist()) >= {Status.OK, Status.SATURATED}
    for i in range(len(R)):
        s = r.step(R[i], omega[i])
        assert np.array_equal(s.tau_motor, batch.tau_motor[i])
        assert np.array_equal(s.demand, batch.demand[i]) and s.status == batch.status[i]
        assert s.scale == batch.scale[i] and np.array_equal(s.theta1, batch.theta1[i],
                                                            equal_nan=True)


def test_velocity_estimator_is_exact_for_a_constant_angular_velocity():
    omega = np.array([0.4, -1.2, 2.0])
    t = np.cumsum(np.full(20, 1e-3) * np.linspace(0.5, 1.5, 20))  # uneven steps
    R0 = _exp([0.1, 0.2, 0.3])
    R = np.array([_exp(omega * tk) @ R0 for tk in t])
    est = VelocityEstimator()
    got = np.array([est.update(R[k], t[k]) for k in range(len(t))])
    np.testing.assert_allclose(got[1:], np.broadcast_to(omega, (19, 3)), atol=1e-9)
    np.testing.assert_allclose(estimate_angular_velocity(R, t)[1:], got[1:], atol=1e-15)
    big = VelocityEstimator()  # near a half turn between samples
    big.update(np.eye(3), 0.0)
    np.testing.assert_allclose(big.update(_exp([0.0, 3.1, 0.0]), 1.0), [0.0, 3.1, 0.0],
                               atol=1e-12)
    with pytest.raises(InputError, match="t increasing"):
        est.update(R[-1], t[-1])


def test_filtered_estimator_converges_to_the_true_rate():
    omega = np.array([0.0, 0.0, 1.0])
    est = VelocityEstimator(cutoff=20.0)
    for k in range(400):
        w = est.update(_exp(omega * k * 1e-3), k * 1e-3)
    np.testing.assert_allclose(w, omega, atol=1e-9)


@pytest.mark.parametrize("kwargs, message", [
    (dict(limits=[1.0, 0.0, 1.0]), "Expected limits"),
    (dict(limits=[1.0] * 3, spring=Spring(2 * np.eye(3), 1.0)), "spring.target"),
    (dict(limits=[1.0] * 3, spring=Spring(np.eye(3), -1.0)), "spring.stiffness"),
    (dict(limits=[1.0] * 3, wall=Wall(half_angle=0.0, stiffness=1.0)), "wall.half_angle"),
    (dict(limits=[1.0] * 3, wall=Wall(0.3, 1.0, axis=[0, 0, 0])), "wall.axis"),
    (dict(limits=[1.0] * 3, torque=[0.0, np.inf, 0.0]), "Expected torque finite"),
    (dict(limits=[1.0] * 3, spring="soft"), "Expected spring"),
])
def test_bad_renderer_arguments_raise_typed_errors(kwargs, message):
    with pytest.raises(InputError, match=message):
        Renderer(H, **kwargs)
