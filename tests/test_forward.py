import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import spmkin
from conftest import (
    DEG,
    closure_reference,
    designs,
    pose_from_leg_a,
    pose_near_center,
    rotations,
)
from spmkin import InputError

MAGIC = math.degrees(math.acos(1 / math.sqrt(3)))


def check_modes(design, theta1, sol):
    """Every returned mode is a proper rotation that closes all three legs; no duplicates."""
    R = sol.R[sol.valid]
    assert np.isnan(sol.R[~sol.valid]).all()
    assert R.shape[0] <= 8
    np.testing.assert_allclose(np.einsum("nji,njk->nik", R, R), np.broadcast_to(np.eye(3),
                               R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1, atol=1e-12)
    res = closure_reference(design, R, np.broadcast_to(theta1, (len(R), 3)))
    assert np.max(np.abs(res), initial=0) <= 1e-12
    for i in range(len(R)):
        for j in range(i):
            assert spmkin.geodesic_angle(R[i], R[j]) > 1e-7


@given(designs(), rotations())
def test_ik_then_fk_gives_back_the_pose(design, pose):
    R = pose_near_center(design, *pose)
    ik = spmkin.inverse_kinematics(design, R)
    assume(ik.ok)
    # keep away from singularities, where R is only determined to sqrt(eps)
    assume(spmkin.parallel_dexterity(design, R) > 1e-3)
    assume(spmkin.serial_measure(design, R) > 1e-3)
    sol = spmkin.forward_kinematics(design, ik.theta1)
    check_modes(design, ik.theta1, sol)
    near = sol.nearest(R)
    assert near.ok and near.distance < 1e-10
    assert spmkin.geodesic_angle(near.R, R) < 1e-10


@pytest.mark.parametrize(
    ("name", "pose"),
    [("haptic", (135, MAGIC, 30)), ("haptic", (150, 45, 60)), ("haptic", (120, 65, 40)),
     ("agile_eye", (135, MAGIC, 0)), ("agile_eye", (100, 70, 20))])
def test_worked_examples_have_eight_real_modes(name, pose):
    design = spmkin.Design.preset(name)
    R = spmkin.rotation_from_euler(*np.radians(pose))
    t1 = spmkin.inverse_kinematics(design, R).theta1
    sol = spmkin.forward_kinematics(design, t1)
    assert sol.n_modes == 8
    check_modes(design, t1, sol)
    assert sol.nearest(R).distance < 1e-12


@given(rotations(spread=1.0))
def test_agile_eye_returns_all_eight_modes_from_double_roots(pose):
    """The Agile Eye's eliminant is a perfect square and its 2x2 system is singular at every
    root: each root of theta2A carries two assembly modes."""
    design = spmkin.Design.preset("agile_eye")
    R = pose_near_center(design, *pose)
    ik = spmkin.inverse_kinematics(design, R)
    assume(ik.ok and spmkin.dexterity(design, R) > 1e-2)
    sol = spmkin.forward_kinematics(design, ik.theta1)
    check_modes(design, ik.theta1, sol)
    assert sol.n_modes == 8
    assert sol.nearest(R).distance < 1e-10
    x = sol.theta2A[sol.valid]
    same_root = np.abs(np.angle(np.exp(1j * (x[:, None] - x[None, :])))) < 1e-9
    np.testing.assert_array_equal(same_root.sum(axis=1), 2)  # two modes on each root
    # each root is a double root of the eliminant, written in x to allow x = pi
    c = spmkin.eliminant(design, ik.theta1)

    def eliminant_in_x(x):
        s, co = np.sin(x / 2), np.cos(x / 2)
        return sum(c[i] * s**i * co ** (8 - i) for i in range(9))

    h = 1e-6
    scale = np.abs(c).max()
    assert np.all(np.abs(eliminant_in_x(x)) < 1e-10 * scale)
    assert np.all(np.abs(eliminant_in_x(x + h) - eliminant_in_x(x - h)) / (2 * h) < 1e-6 * scale)


def reference_modes(design, theta1, n_grid=4000):
    """All assembly modes by a scan over theta2A, independent of the eliminant (the shared
    scan solver of conftest, which handles per-leg link angles too)."""
    from conftest import scan_modes

    return scan_modes(design, theta1, n_grid)


@pytest.mark.parametrize("seed", range(10))
def test_fk_finds_every_mode_of_an_independent_scan(seed):
    rng = np.random.default_rng(seed)
    design = spmkin.Design(*(rng.uniform([35, 45, 30], [100, 120, 100]) * DEG),
                           eta0=rng.uniform(-math.pi, math.pi))
    for _ in range(50):
        R = Rotation.from_rotvec(rng.normal(scale=0.5, size=3)).as_matrix() @ \
            design.central_rotation(rng.uniform(-math.pi, math.pi))
        ik = spmkin.inverse_kinematics(design, R)
        if ik.ok:
            break
    assert ik.ok
    sol = spmkin.forward_kinematics(design, ik.theta1)
    check_modes(design, ik.theta1, sol)
    ref = reference_modes(design, ik.theta1)
    assert len(ref) >= 2
    assert sol.n_modes == len(ref)
    for Rr in ref:
        assert np.min(spmkin.geodesic_angle(sol.R[sol.valid], Rr)) < 1e-8


@given(designs(), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))
def test_a_root_at_theta2A_pi_is_found(design, t1a, t3a):
    """theta2A = pi puts the root at tau = infinity: the eliminant's leading coefficient
    vanishes and the degree drops. (Leg A is then at a serial singularity: u_A, w_A and v_A
    are coplanar, so theta1A is taken from the chain rather than from the IK.)"""
    R = pose_from_leg_a(design, t1a, math.pi, t3a)
    ik = spmkin.inverse_kinematics(design, R)
    assume(ik.ok)
    theta1 = np.array([t1a, ik.theta1[1], ik.theta1[2]])
    assume(spmkin.parallel_dexterity(design, R, theta1) > 1e-3)
    np.testing.assert_allclose(closure_reference(design, R, theta1), 0, atol=1e-12)
    c = spmkin.eliminant(design, theta1)
    assert abs(c[8]) < 1e-12 * np.abs(c).max()
    sol = spmkin.forward_kinematics(design, theta1)
    check_modes(design, theta1, sol)
    near = sol.nearest(R)
    assert near.distance < 1e-9
    assert abs(abs(sol.theta2A[near.index]) - math.pi) < 1e-9


def test_infeasible_actuated_angles_give_no_mode(haptic):
    theta1 = np.radians([[-93.827, 135.534, -158.916], [68.1507, 68.1507, 68.1507]])
    sol = spmkin.forward_kinematics(haptic, theta1)
    assert sol.R.shape == (2, 8, 3, 3)
    np.testing.assert_array_equal(sol.n_modes, [0, 8])
    np.testing.assert_array_equal(sol.ok, [False, True])
    assert np.isnan(sol.R[0]).all()
    near = sol.nearest(np.eye(3))
    assert near.index.shape == (2,)
    np.testing.assert_array_equal(near.ok, [False, True])
    assert np.isinf(near.distance[0]) and near.index[0] == -1


def test_batch_shapes_and_parallel_agreement(haptic):
    rng = np.random.default_rng(3)
    R = Rotation.from_rotvec(rng.normal(scale=0.3, size=(700, 3))).as_matrix() @ \
        haptic.central_rotation(0.4)
    ik = spmkin.inverse_kinematics(haptic, R)
    t1 = ik.theta1[ik.ok]
    big = spmkin.forward_kinematics(haptic, t1)          # parallel kernel
    small = spmkin.forward_kinematics(haptic, t1[:5])    # serial kernel
    np.testing.assert_array_equal(big.valid[:5], small.valid)
    np.testing.assert_allclose(big.R[:5][small.valid], small.R[small.valid], atol=1e-13)
    shaped = spmkin.forward_kinematics(haptic, t1[:6].reshape(2, 3, 3))
    assert shaped.R.shape == (2, 3, 8, 3, 3) and shaped.n_modes.shape == (2, 3)
    modes = shaped.working_modes(haptic, t1[:6].reshape(2, 3, 3))
    assert modes.shape == (2, 3, 8, 3)
    # the true pose is among the modes, with the design's working mode
    near = big.nearest(R[ik.ok])
    assert np.median(near.distance) < 1e-12
    wm = big.working_modes(haptic, t1)
    picked = np.take_along_axis(wm, near.index[:, None, None], axis=1)[:, 0]
    good = near.distance < 1e-9
    np.testing.assert_array_equal(picked[good], np.broadcast_to(haptic.working_mode,
                                                                picked[good].shape))


def test_bad_inputs(haptic):
    with pytest.raises(InputError, match=r"index \(1, 2\)"):
        spmkin.forward_kinematics(haptic, [[0.1, 0.2, 0.3], [0.1, 0.2, np.inf]])
    with pytest.raises(InputError, match="shape"):
        spmkin.forward_kinematics(haptic, [0.1, 0.2])
    with pytest.raises(InputError, match="shape"):
        spmkin.forward_kinematics(haptic, 0.1)
