import numpy as np
import pytest
from hypothesis import assume, given
from scipy.spatial.transform import Rotation

import spmkin
from conftest import axes_reference, closure_reference, designs, pose_near_center, rotations


@given(designs(), rotations())
def test_joint_axes_match_the_conventions(design, pose):
    R = pose_near_center(design, *pose)
    ik = spmkin.inverse_kinematics(design, R)
    assume(ik.ok)
    for got, ref in zip(spmkin.joint_axes(design, R), axes_reference(design, R, ik.theta1),
                        strict=True):
        np.testing.assert_allclose(got, ref, atol=1e-13)


@given(designs(), rotations())
def test_velocity_matrices_against_finite_differences_of_the_closure(design, pose):
    """d closure / d theta1 = B and d closure / d omega = -A (omega in the base frame)."""
    R = pose_near_center(design, *pose)
    ik = spmkin.inverse_kinematics(design, R)
    assume(ik.ok)
    A, B = spmkin.velocity_matrices(design, R)
    h = 1e-6
    dtheta = np.empty((3, 3))
    domega = np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        dtheta[:, j] = (closure_reference(design, R, ik.theta1 + e)
                        - closure_reference(design, R, ik.theta1 - e)) / (2 * h)
        Rp = Rotation.from_rotvec(e).as_matrix() @ R
        Rm = Rotation.from_rotvec(-e).as_matrix() @ R
        domega[:, j] = (closure_reference(design, Rp, ik.theta1)
                        - closure_reference(design, Rm, ik.theta1)) / (2 * h)
    np.testing.assert_allclose(dtheta, B, atol=1e-8)
    np.testing.assert_allclose(domega, -A, atol=1e-8)


@given(designs(), rotations())
def test_jacobian_maps_actuated_rates_to_omega(design, pose):
    R = pose_near_center(design, *pose)
    ik = spmkin.inverse_kinematics(design, R)
    assume(ik.ok and spmkin.dexterity(design, R) > 1e-2)
    J = spmkin.jacobian(design, R)
    omega = np.array([0.3, -0.2, 0.5])
    h = 1e-6
    plus = spmkin.inverse_kinematics(design, Rotation.from_rotvec(h * omega).as_matrix() @ R)
    minus = spmkin.inverse_kinematics(design, Rotation.from_rotvec(-h * omega).as_matrix() @ R)
    assume(plus.ok and minus.ok)
    rates = (plus.theta1 - minus.theta1) / (2 * h)
    np.testing.assert_allclose(J @ rates, omega, atol=1e-6)
    eta = spmkin.dexterity(design, R)
    s = np.linalg.svd(J, compute_uv=False)
    assert eta == pytest.approx(s[-1] / s[0], rel=1e-9)
    assert 0 < spmkin.parallel_dexterity(design, R) <= 1
    assert 0 < spmkin.serial_measure(design, R) <= 1


def test_singular_configurations_give_zero_not_nan(haptic):
    R = haptic.central_rotation(np.radians(50.0))
    # at the (nearly exact) central singularity, J blows up but eta and eta_A stay defined
    assert spmkin.dexterity(haptic, R) < 1e-5
    assert spmkin.parallel_dexterity(haptic, R) < 1e-5
    # a serial singularity of leg A: theta2A = pi makes u_A, w_A, v_A coplanar
    from conftest import pose_from_leg_a

    Rs = pose_from_leg_a(haptic, 0.3, np.pi, 0.4)
    ik = spmkin.inverse_kinematics(haptic, Rs)
    theta1 = np.array([0.3, ik.theta1[1], ik.theta1[2]])
    A, B = spmkin.velocity_matrices(haptic, Rs, theta1)
    assert abs(B[0, 0]) < 1e-12 and np.count_nonzero(B - np.diag(np.diagonal(B))) == 0
    assert spmkin.dexterity(haptic, Rs, theta1) < 1e-10
    assert spmkin.serial_measure(haptic, Rs, theta1) < 1e-10
    shaped = spmkin.dexterity(haptic, np.broadcast_to(R, (2, 4, 3, 3)))
    assert shaped.shape == (2, 4) and np.all(shaped < 1e-5)
