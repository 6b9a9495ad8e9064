import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import spmkin
from spmkin import InputError, NotARotationError


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


@given(st.floats(-3.1, 3.1), st.floats(0.01, 3.13), st.floats(-3.1, 3.1))
def test_euler_zxz_matches_the_conventions(psi, theta, phi):
    R = spmkin.rotation_from_euler(psi, theta, phi)
    np.testing.assert_allclose(R, rz(psi) @ rx(theta) @ rz(phi), atol=1e-14)
    # the conventions' explicit inverse
    expected = (math.atan2(R[0, 2], -R[1, 2]), math.acos(R[2, 2]), math.atan2(R[2, 0], R[2, 1]))
    np.testing.assert_allclose(spmkin.euler_from_rotation(R), expected, atol=1e-9)


def test_batch_shapes():
    psi = np.zeros((4, 5))
    R = spmkin.rotation_from_euler(psi, 0.3, np.linspace(0, 1, 5))
    assert R.shape == (4, 5, 3, 3)
    assert spmkin.euler_from_rotation(R).shape == (4, 5, 3)
    assert spmkin.quaternion_from_rotation(R).shape == (4, 5, 4)
    assert spmkin.geodesic_angle(R, np.eye(3)).shape == (4, 5)
    assert spmkin.rotation_from_euler([], [], []).shape == (0, 3, 3)


def test_gimbal_lock_is_quiet_and_consistent():
    R = spmkin.rotation_from_euler(0.4, 0.0, 0.3)
    e = spmkin.euler_from_rotation(R)
    assert e[1] == pytest.approx(0.0)
    np.testing.assert_allclose(spmkin.rotation_from_euler(*e), R, atol=1e-12)


@given(st.floats(1e-9, 3.1), st.integers(0, 1000))
def test_geodesic_angle_is_the_rotation_angle(angle, seed):
    axis = np.random.default_rng(seed).normal(size=3)
    axis /= np.linalg.norm(axis)
    R1 = Rotation.random(random_state=seed).as_matrix()
    R2 = Rotation.from_rotvec(axis * angle).as_matrix() @ R1
    assert spmkin.geodesic_angle(R1, R2) == pytest.approx(angle, rel=1e-9, abs=1e-15)


def test_wrap_angle():
    np.testing.assert_allclose(spmkin.wrap_angle([math.pi, -math.pi, 3 * math.pi, 0.5]),
                               [math.pi, math.pi, math.pi, 0.5])


def test_quaternion_is_scalar_first():
    q = spmkin.quaternion_from_rotation(spmkin.rotation_from_euler(0.0, 0.0, 0.5))
    np.testing.assert_allclose(q, [math.cos(0.25), 0, 0, math.sin(0.25)], atol=1e-15)


def test_bad_inputs_name_the_index():
    with pytest.raises(InputError, match=r"theta must be finite: value nan at index \(1,\)"):
        spmkin.rotation_from_euler([0.0, 1.0], [0.0, float("nan")], 0.0)
    R = np.stack([np.eye(3), 2 * np.eye(3)])
    with pytest.raises(NotARotationError, match=r"index \(1,\)"):
        spmkin.euler_from_rotation(R)
    with pytest.raises(NotARotationError):
        spmkin.euler_from_rotation(np.diag([1.0, 1.0, -1.0]))  # a reflection
    with pytest.raises(InputError, match="shape"):
        spmkin.euler_from_rotation(np.eye(4))
