import math
import re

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
    with pytest.raises(InputError, match=r"Expected theta finite, got nan at index \(1,\)"):
        spmkin.rotation_from_euler([0.0, 1.0], [0.0, float("nan")], 0.0)
    R = np.stack([np.eye(3), 2 * np.eye(3)])
    with pytest.raises(NotARotationError, match=r"index \(1,\)"):
        spmkin.euler_from_rotation(R)
    with pytest.raises(NotARotationError):
        spmkin.euler_from_rotation(np.diag([1.0, 1.0, -1.0]))  # a reflection
    with pytest.raises(InputError, match="shape"):
        spmkin.euler_from_rotation(np.eye(4))


# ---------------------------------------------------------------- representations vs scipy
from spmkin import rotations as rot  # noqa: E402

_R = rot.sample_rotations()[:512]
_SCIPY = Rotation.from_matrix(_R)


def test_quaternion_both_orders_equal_scipy_and_round_trip():
    for first in (True, False):
        q = rot.quaternion_from_rotation(_R, scalar_first=first)
        np.testing.assert_allclose(q, _SCIPY.as_quat(canonical=True, scalar_first=first),
                                   atol=1e-15, rtol=0)
        back = rot.rotation_from_quaternion(q, scalar_first=first)
        np.testing.assert_allclose(back, Rotation.from_quat(q, scalar_first=first).as_matrix(),
                                   atol=1e-15, rtol=0)
        assert rot.geodesic_angle(back, _R).max() < 1e-14
    # the default is unchanged: scalar first
    np.testing.assert_array_equal(rot.quaternion_from_rotation(_R),
                                  rot.quaternion_from_rotation(_R, scalar_first=True))
    wxyz = rot.quaternion_from_rotation(_R)
    xyzw = rot.quaternion_from_rotation(_R, scalar_first=False)
    np.testing.assert_array_equal(np.roll(wxyz, -1, axis=-1), xyzw)


def test_quaternion_batch_shapes_and_sign():
    q = rot.quaternion_from_rotation(_R[:12].reshape(3, 4, 3, 3))
    assert q.shape == (3, 4, 4)
    R = rot.rotation_from_quaternion(-q)  # -q is the same rotation
    np.testing.assert_allclose(R, _R[:12].reshape(3, 4, 3, 3), atol=1e-15)
    assert rot.rotation_from_quaternion(np.empty((0, 4))).shape == (0, 3, 3)


def test_quaternion_normalised_within_the_bound_only():
    q = np.array([0.7071, 0.0, 0.0, 0.7071])  # four decimals: |q| - 1 = -1.3e-5
    R = rot.rotation_from_quaternion(q)
    np.testing.assert_allclose(R, Rotation.from_quat(q, scalar_first=True).as_matrix(),
                               atol=1e-15)
    for bad, what in (([0.0, 0.0, 0.0, 0.0], "|q| = 0 at index ()"),
                      ([[1, 0, 0, 0], [1.001, 0, 0, 0]], "|q| = 1.001 at index (1,)"),
                      ([0.1, 0.2, 0.3], "shape (..., 4), got shape (3,)")):
        with pytest.raises(InputError, match=r"Expected q as .*" + re.escape(what)):
            rot.rotation_from_quaternion(bad)
    with pytest.raises(InputError, match=r"Expected q finite, got nan at index \(2,\)"):
        rot.rotation_from_quaternion([1.0, 0.0, np.nan, 0.0])
    with pytest.raises(InputError, match="Expected q as real numbers, got a string"):
        rot.rotation_from_quaternion("1,0,0,0")
    # a wider bound on request
    rot.rotation_from_quaternion([1.001, 0, 0, 0], tolerance=1e-2)


@pytest.mark.parametrize("extrinsic,seq", [(True, "xyz"), (False, "XYZ")])
def test_rpy_equals_scipy_both_ways(extrinsic, seq):
    rpy = rot.rpy_from_rotation(_R, extrinsic=extrinsic)
    ref = _SCIPY.as_euler(seq)
    d = rpy - ref
    np.testing.assert_allclose(np.arctan2(np.sin(d), np.cos(d)), 0.0, atol=1e-15)
    assert np.all(np.abs(rpy[:, 1]) <= np.pi / 2)
    assert np.all((rpy > -np.pi) & (rpy <= np.pi))
    R = rot.rotation_from_rpy(rpy[:, 0], rpy[:, 1], rpy[:, 2], extrinsic=extrinsic)
    np.testing.assert_allclose(R, Rotation.from_euler(seq, rpy).as_matrix(), atol=1e-15, rtol=0)
    assert rot.geodesic_angle(R, _R).max() < 1e-13


def test_rpy_matches_its_definition():
    from scipy.spatial.transform import Rotation as S
    r, p, y = 0.3, -0.4, 1.2
    Rx, Ry, Rz = (S.from_rotvec(a * np.eye(3)[k]).as_matrix() for k, a in enumerate((r, p, y)))
    np.testing.assert_allclose(rot.rotation_from_rpy(r, p, y), Rz @ Ry @ Rx, atol=1e-15)
    np.testing.assert_allclose(rot.rotation_from_rpy(r, p, y, extrinsic=False), Rx @ Ry @ Rz,
                               atol=1e-15)
    # gimbal lock: yaw set to 0, the rotation kept
    R = rot.rotation_from_rpy(0.3, np.pi / 2, 0.2)
    rpy = rot.rpy_from_rotation(R)
    assert rpy[2] == 0.0
    assert rot.geodesic_angle(rot.rotation_from_rpy(*rpy), R) < 1e-12
    with pytest.raises(InputError, match="Expected extrinsic as True or False, got 'xyz'"):
        rot.rotation_from_rpy(0.0, 0.0, 0.0, extrinsic="xyz")
    with pytest.raises(InputError, match=r"Expected pitch finite, got inf at index \(1,\)"):
        rot.rotation_from_rpy([0, 0], [0, np.inf], 0)
    assert rot.rotation_from_rpy(np.zeros((2, 3)), 0.0, 0.0).shape == (2, 3, 3, 3)


def test_rotvec_both_ways_equal_scipy():
    v = rot.rotvec_from_rotation(_R)
    np.testing.assert_allclose(v, _SCIPY.as_rotvec(), atol=1e-15, rtol=0)
    back = rot.rotation_from_rotvec(v)
    np.testing.assert_allclose(back, Rotation.from_rotvec(v).as_matrix(), atol=1e-15, rtol=0)
    assert np.linalg.norm(v, axis=-1).max() <= np.pi
    with pytest.raises(NotARotationError, match="Expected R as a proper rotation"):
        rot.rotvec_from_rotation(2 * np.eye(3))


def test_zxz_stays_the_default_and_equals_scipy():
    e = rot.euler_from_rotation(_R)
    d = e - _SCIPY.as_euler("ZXZ")
    np.testing.assert_allclose(np.arctan2(np.sin(d), np.cos(d)), 0.0, atol=1e-15)
    R = rot.rotation_from_euler(e[:, 0], e[:, 1], e[:, 2])
    np.testing.assert_allclose(R, Rotation.from_euler("ZXZ", e).as_matrix(), atol=1e-15, rtol=0)


def test_every_name_imported_before_the_split_is_still_there():
    for name in ("ROTATION_TOLERANCE", "as_positive", "as_real_array", "as_rotation",
                 "euler_from_rotation", "euler_quaternion_fast", "geodesic_angle",
                 "quaternion_from_rotation", "require_finite", "rotation_from_euler",
                 "rotation_from_rotvec", "sample_rotations", "wrap_angle"):
        assert callable(getattr(rot, name)) or name == "ROTATION_TOLERANCE"
    from spmkin import boundary
    assert rot.as_real_array is boundary.as_real_array
    assert rot.require_finite is boundary.require_finite
