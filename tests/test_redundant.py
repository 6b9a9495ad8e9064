import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

import spmkin
from conftest import designs, pose_near_center, rotations
from spmkin import InputError, UnknownSensorError


def reading(ik, sensor):
    joint, leg = int(sensor[5]), "ABC".index(sensor[6])
    return (ik.theta2 if joint == 2 else ik.theta3)[..., leg]


@given(designs(), rotations(), st.sampled_from(spmkin.PASSIVE))
def test_every_passive_sensor_gives_back_the_pose(design, pose, sensor):
    R = pose_near_center(design, *pose)
    ik = spmkin.inverse_kinematics(design, R)
    assume(ik.ok)
    sol = spmkin.forward_kinematics_redundant(design, ik.theta1, sensor, reading(ik, sensor))
    assert 0.0 <= sol.condition <= 1.0
    assume(sol.condition > spmkin.redundant.MIN_CONDITION)
    assert sol.ok and sol.reason == ""
    assert spmkin.geodesic_angle(sol.R, R) < 1e-10
    assert sol.residual < 1e-12


@pytest.mark.parametrize("sensor", spmkin.PASSIVE)
def test_haptic_is_well_posed_at_its_parallel_singularity(haptic, sensor):
    """The fourth sensor sees the self-rotation the actuators miss (the paper's point)."""
    phis = np.radians(np.linspace(40, 60, 21))
    R = haptic.central_rotation(phis)
    ik = spmkin.inverse_kinematics(haptic, R)
    sol = spmkin.forward_kinematics_redundant(haptic, ik.theta1, sensor, reading(ik, sensor))
    assert sol.ok.all() and sol.condition.min() > 0.1
    assert np.max(spmkin.geodesic_angle(sol.R, R)) < 1e-12


def test_agile_eye_case_1_is_ill_posed(agile_eye):
    """alpha2 = 90 deg: knowing theta2A leaves two platform orientations (condition 0)."""
    rng = np.random.default_rng(0)
    from scipy.spatial.transform import Rotation

    R = Rotation.from_rotvec(rng.normal(scale=0.4, size=(50, 3))).as_matrix() @ \
        agile_eye.central_rotation(0.3)
    ik = spmkin.inverse_kinematics(agile_eye, R)
    assert ik.ok.all()
    for sensor in ("theta2A", "theta2B", "theta2C"):
        sol = spmkin.forward_kinematics_redundant(agile_eye, ik.theta1, sensor,
                                                  reading(ik, sensor))
        assert (sol.condition < 1e-8).all()
        assert not sol.ok.any() and np.isnan(sol.R).all()
        assert all(r.startswith("ill-posed: " + sensor) for r in sol.reason)
    sol = spmkin.forward_kinematics_redundant(agile_eye, ik.theta1, "theta3A", ik.theta3[:, 0])
    assert sol.ok.all() and np.max(spmkin.geodesic_angle(sol.R, R)) < 1e-10


def test_noise_raises_the_residual_and_bad_readings_are_flagged(haptic):
    R = haptic.central_rotation(np.radians(30))
    ik = spmkin.inverse_kinematics(haptic, R)
    noisy = spmkin.forward_kinematics_redundant(haptic, ik.theta1 + 1e-3, "theta3A",
                                                ik.theta3[0])
    assert noisy.ok and 1e-6 < noisy.residual < 1e-2
    wild = spmkin.forward_kinematics_redundant(haptic, ik.theta1 + [0, 1.0, -1.0], "theta3A",
                                               ik.theta3[0] + 2.0)
    assert not wild.ok and "inconsistent" in wild.reason


def test_batch_shapes_broadcast_and_parallel(haptic):
    R = haptic.central_rotation(np.linspace(0.2, 1.2, 5000))
    ik = spmkin.inverse_kinematics(haptic, R)
    big = spmkin.forward_kinematics_redundant(haptic, ik.theta1, "theta3B", ik.theta3[:, 1])
    small = spmkin.forward_kinematics_redundant(haptic, ik.theta1[:3], "theta3B",
                                                ik.theta3[:3, 1])
    np.testing.assert_allclose(big.R[:3], small.R, atol=1e-15)
    t1 = ik.theta1[:6].reshape(2, 3, 3)
    sol = spmkin.forward_kinematics_redundant(haptic, t1, "theta2C", ik.theta2[:6, 2].reshape(2, 3))
    assert sol.R.shape == (2, 3, 3, 3) and sol.ok.shape == (2, 3)
    # one reading broadcast over several actuated triples
    sol = spmkin.forward_kinematics_redundant(haptic, t1, "theta2C", 0.1)
    assert sol.R.shape == (2, 3, 3, 3)
    one = spmkin.forward_kinematics_redundant(haptic, ik.theta1[0], "theta3A", ik.theta3[0, 0])
    assert one.R.shape == (3, 3) and one.ok.shape == ()


def test_bad_inputs(haptic):
    t1 = np.zeros((4, 3))
    with pytest.raises(UnknownSensorError, match="theta4A"):
        spmkin.forward_kinematics_redundant(haptic, t1, "theta4A", 0.0)
    with pytest.raises(InputError, match="actuated"):
        spmkin.forward_kinematics_redundant(haptic, t1, "theta1B", 0.0)
    bad = t1.copy()
    bad[2, 1] = np.nan
    with pytest.raises(InputError, match=r"theta1 must be finite: value nan at index \(2, 1\)"):
        spmkin.forward_kinematics_redundant(haptic, bad, "theta3A", np.zeros(4))
    with pytest.raises(InputError, match=r"theta3A must be finite: value inf at index \(3,\)"):
        spmkin.forward_kinematics_redundant(haptic, t1, "theta3A", [0, 0, 0, math.inf])
    with pytest.raises(InputError, match="broadcast"):
        spmkin.forward_kinematics_redundant(haptic, t1, "theta3A", np.zeros(3))
    with pytest.raises(InputError, match="shape"):
        spmkin.forward_kinematics_redundant(haptic, np.zeros(2), "theta3A", 0.0)
