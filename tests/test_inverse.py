import math

import numpy as np
import pytest
from hypothesis import assume, given

import spmkin
from conftest import (
    DEG,
    axes_reference,
    closure_reference,
    designs,
    passive_reference,
    pose_near_center,
    rotations,
)
from spmkin import InputError, NotARotationError

MAGIC = math.degrees(math.acos(1 / math.sqrt(3)))

# The worked examples of the conventions (degrees): pose, theta1, theta2, theta3, eta.
WORKED = [
    ("haptic", (135, MAGIC, 30), (68.1507,) * 3, (-125.7021,) * 3, (117.7800,) * 3, 0.3523),
    ("haptic", (150, 45, 60), (59.5230, 55.0461, 86.8686), (-77.7836, -88.5243, -108.6417),
     (141.6185, 159.9196, 146.6179), 0.2718),
    ("haptic", (120, 65, 40), (72.1247, 84.4672, 45.0967), (-136.2816, -125.8751, -106.3519),
     (128.6342, 107.4258, 121.6000), 0.2736),
    ("agile_eye", (135, MAGIC, 0), (-45.0,) * 3, (90.0,) * 3, (90.0,) * 3, 1.0),
    ("agile_eye", (100, 70, 20), (-31.1540, -19.9771, -71.3167), (108.9263, 67.3250, 93.6828),
     (62.1148, 104.2018, 113.0226), 0.5590),
]


@pytest.mark.parametrize(("name", "pose", "t1", "t2", "t3", "eta"), WORKED)
def test_worked_examples(name, pose, t1, t2, t3, eta):
    design = spmkin.Design.preset(name)
    R = spmkin.rotation_from_euler(*np.radians(pose))
    sol = spmkin.inverse_kinematics(design, R)
    assert sol.ok
    np.testing.assert_allclose(np.degrees(sol.theta1), t1, atol=6e-5)
    np.testing.assert_allclose(np.degrees(sol.theta2), t2, atol=6e-5)
    np.testing.assert_allclose(np.degrees(sol.theta3), t3, atol=6e-5)
    assert spmkin.dexterity(design, R) == pytest.approx(eta, abs=6e-5)


@given(designs(), rotations())
def test_ik_closes_every_leg_and_matches_the_definitions(design, pose):
    R = pose_near_center(design, *pose)
    sol = spmkin.inverse_kinematics(design, R)
    assume(sol.ok)
    np.testing.assert_allclose(closure_reference(design, R, sol.theta1), 0, atol=1e-12)
    t2, t3 = passive_reference(design, R, sol.theta1)
    np.testing.assert_allclose(np.angle(np.exp(1j * (sol.theta2 - t2))), 0, atol=1e-10)
    np.testing.assert_allclose(np.angle(np.exp(1j * (sol.theta3 - t3))), 0, atol=1e-10)
    u, w, v = axes_reference(design, R, sol.theta1)
    s = np.sign(np.einsum("ki,ki->k", np.cross(u, w), v))
    np.testing.assert_array_equal(s, design.working_mode)
    assert np.all(np.abs(sol.theta1) <= math.pi)


@given(designs(), rotations())
def test_every_working_mode_closes(design, pose):
    R = pose_near_center(design, *pose)
    modes = spmkin.all_working_modes()
    sol = spmkin.inverse_kinematics(design, np.broadcast_to(R, (8, 3, 3)), working_mode=modes)
    assume(sol.ok.all())
    res = closure_reference(design, np.broadcast_to(R, (8, 3, 3)), sol.theta1)
    np.testing.assert_allclose(res, 0, atol=1e-12)
    u, w, v = axes_reference(design, np.broadcast_to(R, (8, 3, 3)), sol.theta1)
    s = np.sign(np.einsum("...ki,...ki->...k", np.cross(u, w), v))
    np.testing.assert_array_equal(s, modes)


def test_batch_shapes_and_mixed_status(haptic):
    R = np.broadcast_to(haptic.central_rotation(0.3), (2, 4, 3, 3)).copy()
    R[1, 2] = spmkin.rotation_from_euler(math.pi, 2.5, 0.0)  # out of reach
    sol = spmkin.inverse_kinematics(haptic, R)
    assert sol.theta1.shape == sol.theta2.shape == sol.theta3.shape == (2, 4, 3)
    assert sol.ok.shape == (2, 4) and sol.joints.shape == (2, 4, 9)
    assert not sol.ok[1, 2] and sol.ok.sum() == 7
    assert np.isnan(sol.theta1[1, 2]).all() and np.isfinite(sol.theta1[sol.ok]).all()
    assert "unreachable: leg" in sol.reason[1, 2] and sol.reason[0, 0] == ""
    assert sol.reach[1, 2] > 1 > sol.reach[0, 0]
    # a single pose gives scalar-shaped results
    one = spmkin.inverse_kinematics(haptic, R[0, 0])
    assert one.theta1.shape == (3,) and one.ok.shape == ()
    # large batches (parallel kernel) agree with small ones
    big = np.broadcast_to(R, (600, 2, 4, 3, 3))
    np.testing.assert_array_equal(spmkin.inverse_kinematics(haptic, big).theta1[7], sol.theta1)


def test_bad_rotations_name_their_index(haptic):
    R = np.broadcast_to(np.eye(3), (5, 3, 3)).copy()
    R[3] *= 1.01
    with pytest.raises(NotARotationError, match=r"index \(3,\)"):
        spmkin.inverse_kinematics(haptic, R)
    R[3] = np.diag([1.0, 1.0, -1.0])
    with pytest.raises(NotARotationError, match=r"index \(3,\)"):
        spmkin.inverse_kinematics(haptic, R)
    R[3] = np.nan
    with pytest.raises(InputError, match="finite"):
        spmkin.inverse_kinematics(haptic, R)
    with pytest.raises(InputError, match="shape"):
        spmkin.inverse_kinematics(haptic, np.eye(2))
    with pytest.raises(InputError, match="working_mode"):
        spmkin.inverse_kinematics(haptic, np.eye(3), working_mode=(1, 0, 1))


def test_haptic_central_singularity_facts(haptic):
    """At the central position with phi = 50 deg: det(A) = 0, equal and stationary theta1."""
    R = haptic.central_rotation(50 * DEG)
    sol = spmkin.inverse_kinematics(haptic, R)
    np.testing.assert_allclose(np.degrees(sol.theta1), 64.616, atol=5e-4)
    assert np.ptp(sol.theta1) < 1e-12
    A, _ = spmkin.velocity_matrices(haptic, R)
    assert abs(np.linalg.det(A)) < 2e-6  # eta0 is rounded to 1e-4 deg in the conventions
    assert spmkin.parallel_dexterity(haptic, R) < 1e-5
    # stationary in phi: a change of self-rotation is not seen by the actuators
    h = 1e-4
    up = spmkin.inverse_kinematics(haptic, haptic.central_rotation(50 * DEG + h)).theta1
    down = spmkin.inverse_kinematics(haptic, haptic.central_rotation(50 * DEG - h)).theta1
    assert np.max(np.abs(up - down)) / (2 * h) < 1e-3
    away = spmkin.inverse_kinematics(haptic, haptic.central_rotation(30 * DEG + h)).theta1
    assert np.max(np.abs(away - spmkin.inverse_kinematics(
        haptic, haptic.central_rotation(30 * DEG - h)).theta1)) / (2 * h) > 0.1


def test_agile_eye_isotropic_facts(agile_eye):
    R = agile_eye.central_rotation(0.0)
    sol = spmkin.inverse_kinematics(agile_eye, R)
    np.testing.assert_allclose(np.degrees(sol.theta1), -45.0, atol=1e-9)
    assert spmkin.dexterity(agile_eye, R) == pytest.approx(1.0, abs=1e-12)


def test_passive_angles_are_finished_on_access_and_safe_from_later_changes(haptic):
    R = haptic.central_rotation(np.linspace(0.3, 1.2, 3000))  # parallel kernels
    expected = spmkin.inverse_kinematics(haptic, R[:5])
    t2_small, t3_small = expected.theta2.copy(), expected.theta3.copy()
    sol = spmkin.inverse_kinematics(haptic, R)
    R[:] = np.eye(3)  # the caller reuses its buffer before reading the passive angles
    np.testing.assert_allclose(sol.theta2[:5], t2_small, atol=1e-14)
    np.testing.assert_allclose(sol.theta3[:5], t3_small, atol=1e-14)
    np.testing.assert_array_equal(sol.joints[:, 3:6], sol.theta2)  # idempotent
    t2, t3 = passive_reference(haptic, haptic.central_rotation(np.linspace(0.3, 1.2, 3000)),
                               sol.theta1)
    np.testing.assert_allclose(np.angle(np.exp(1j * (sol.theta2 - t2))), 0, atol=1e-10)
    np.testing.assert_allclose(np.angle(np.exp(1j * (sol.theta3 - t3))), 0, atol=1e-10)
