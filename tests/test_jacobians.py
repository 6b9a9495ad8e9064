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


def test_unreachable_and_degenerate_poses_give_nan_and_a_status(haptic, agile_eye):
    """No LinAlgError on an unreachable pose in a batch: NaN there, a status and a reason,
    and the other samples unchanged."""
    from spmkin.jacobians import velocity_analysis
    from spmkin.status import Status

    R_ok = haptic.central_rotation(0.5)
    batch = np.stack([R_ok, np.eye(3), R_ok])  # the identity is outside haptic's workspace
    assert not spmkin.inverse_kinematics(haptic, np.eye(3)).ok
    for fn in (spmkin.dexterity, spmkin.parallel_dexterity, spmkin.serial_measure):
        value, res = fn(haptic, batch, return_status=True)
        assert np.isnan(value[1]) and np.isfinite(value[[0, 2]]).all()
        assert value[0] == pytest.approx(fn(haptic, R_ok), rel=1e-12)
        np.testing.assert_array_equal(res.status, [Status.OK, Status.UNREACHABLE, Status.OK])
        np.testing.assert_array_equal(res.ok, [True, False, True])
        assert res.reason[1].startswith("unreachable") and res.reason[0] == ""
    J, res = spmkin.jacobian(haptic, batch, return_status=True)
    assert np.isnan(J[1]).all() and np.isfinite(J[0]).all()
    A, B, res = spmkin.velocity_matrices(haptic, batch, return_status=True)
    assert np.isnan(A[1]).all()
    u, w, v, res = spmkin.joint_axes(haptic, batch, return_status=True)
    assert np.isnan(w[1]).all() and np.isfinite(u).all() and np.isfinite(v).all()
    # v_A along u_A: the inverse kinematics of leg A is undefined
    vp = np.asarray(agile_eye.platform_axes[0])
    axis = np.cross(vp, [1.0, 0.0, 0.0])
    R_deg = Rotation.from_rotvec(axis / np.linalg.norm(axis) * np.arccos(vp[0])).as_matrix()
    res = velocity_analysis(agile_eye, R_deg)
    assert res.status == Status.DEGENERATE and not res.ok
    assert np.isnan(res.eta)


def test_singular_and_inconsistent_samples_are_flagged(haptic):
    from conftest import pose_from_leg_a
    from spmkin.status import Status
    from test_forward_singular import singular_poses

    Rp = singular_poses(haptic, np.random.default_rng(1), 1, "parallel")[0]  # det(A) = 0
    Rs = pose_from_leg_a(haptic, 0.3, np.pi, 0.4)  # a serial singularity of leg A
    ik = spmkin.inverse_kinematics(haptic, Rs)
    ts = np.array([0.3, ik.theta1[1], ik.theta1[2]])
    Rg = haptic.central_rotation(0.5)
    tg = spmkin.inverse_kinematics(haptic, Rg).theta1
    R = np.stack([Rp, Rs, Rg, Rg])
    t1 = np.stack([spmkin.inverse_kinematics(haptic, Rp).theta1, ts, tg, tg + [0.0, 1e-3, 0]])
    eta, res = spmkin.dexterity(haptic, R, t1, return_status=True)
    np.testing.assert_array_equal(res.status, [Status.NEAR_SINGULAR, Status.NEAR_SINGULAR,
                                               Status.OK, Status.INCONSISTENT])
    assert "parallel" in res.reason[0] and "serial singularity of leg A" in res.reason[1]
    assert "closure error" in res.reason[3]
    assert eta[0] < 1e-10 and eta[1] < 1e-10 and eta[2] > 0.1
    # J where A is singular is not trusted: flagged (NaN only when A is exactly singular)
    assert res.eta_A[0] < 1e-10
