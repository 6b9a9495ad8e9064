"""Continuous motor commands: theta1 on the turn nearest the previous command (issue 18, item 4).

The independent answer is numpy.unwrap of the wrapped closed form, and for a pure yaw of a
coaxial design the yaw itself (every motor turns with the platform)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import spmkin
from conftest import DEG, general_designs, reachable_pose
from spmkin import InputError
from spmkin.inverse import ContinuousIK, nearest_turn, unwrap_turns

TAU = 2 * math.pi


def yaw_path(design, turns, n, tilt=20 * DEG, wobble=3.0):
    """Rotations about the symmetry axis through ``turns`` turns, with a tilt whose azimuth
    wobbles (a platform that turns and nods), and the yaw angles."""
    yaw = np.linspace(0.0, turns * TAU, n)
    z = design.symmetry_axis
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    az = wobble * yaw
    tilt_axis = np.cos(az)[:, None] * x + np.sin(az)[:, None] * y
    swing = Rotation.from_rotvec(tilt * np.sin(yaw / 2)[:, None] * tilt_axis).as_matrix()
    twist = Rotation.from_rotvec(yaw[:, None] * z).as_matrix()
    return swing @ twist @ design.central_rotation(0.0), yaw


def test_five_yaw_turns_on_orbita3d_without_a_jump():
    d = spmkin.Design.preset("orbita3d")
    R, yaw = yaw_path(d, 5, 3601)
    wrapped = spmkin.inverse_kinematics(d, R)
    assert wrapped.ok.all()
    assert np.abs(np.diff(wrapped.theta1, axis=0)).max() > 6.0  # the wrapped answer jumps
    sol = ContinuousIK(d).path(R)
    step = np.abs(np.diff(sol.theta1, axis=0)).max()
    assert step < 0.1  # 0.5 deg of yaw per sample: no jump
    np.testing.assert_allclose(sol.theta1[-1], sol.theta1[0] + 5 * TAU, atol=1e-9)
    # the same, one sample at a time through the control-loop helper, bit for bit
    c = ContinuousIK(d)
    loop = np.array([c.command(r).theta1 for r in R])
    np.testing.assert_array_equal(loop, sol.theta1)
    np.testing.assert_array_equal(c.previous, sol.theta1[-1])
    # a pure yaw turns every motor with the platform
    twist = d.central_rotation(yaw)
    np.testing.assert_allclose(ContinuousIK(d).path(twist).theta1, np.stack([yaw] * 3, -1),
                               atol=1e-9)


@settings(max_examples=15, deadline=None)
@given(st.floats(40.0, 140.0), st.floats(60.0, 120.0), st.floats(40.0, 140.0),
       st.floats(-180.0, 180.0), st.floats(-180.0, 180.0), st.integers(0, 2**31 - 1))
def test_coaxial_designs_turn_without_limit(a1, a2, beta, eta0, sigma0, seed):
    try:
        d = spmkin.Design.coaxial(a1 * DEG, a2 * DEG, beta * DEG, eta0=eta0 * DEG,
                                  sigma0=sigma0 * DEG)
    except spmkin.DesignError:
        return
    R0 = reachable_pose(d, np.random.default_rng(seed))
    if R0 is None:
        return
    # twenty turns forward, then back to the start: every pose is R0 turned about z_c
    turns = np.concatenate([np.linspace(0, 20 * TAU, 2001), np.linspace(20 * TAU, 0, 2001)])
    R = Rotation.from_rotvec(turns[:, None] * d.symmetry_axis).as_matrix() @ R0
    wrapped = spmkin.inverse_kinematics(d, R)
    assert wrapped.ok.all()
    sol = ContinuousIK(d).path(R)
    assert np.abs(np.diff(sol.theta1, axis=0)).max() < 0.1
    # a turn of the platform about the common axis turns every motor by the same angle
    np.testing.assert_allclose(sol.theta1 - sol.theta1[0], np.stack([turns] * 3, -1), atol=1e-8)
    np.testing.assert_allclose(sol.theta1[-1], sol.theta1[0], atol=1e-9)


@settings(max_examples=20, deadline=None)
@given(general_designs(), st.integers(0, 2**31 - 1))
def test_path_equals_numpy_unwrap_on_smooth_paths(design, seed):
    rng = np.random.default_rng(seed)
    R0 = reachable_pose(design, rng)
    if R0 is None:
        return
    # a random smooth walk about R0 (small steps), solved where it stays reachable
    steps = rng.normal(scale=0.02, size=(400, 3))
    R = Rotation.from_rotvec(np.cumsum(steps, axis=0)).as_matrix() @ R0
    wrapped = spmkin.inverse_kinematics(design, R)
    keep = np.flatnonzero(wrapped.ok)
    cut = np.flatnonzero(np.diff(keep) != 1)
    keep = keep[: cut[0] + 1] if cut.size else keep  # the first unbroken run
    if keep.size < 2:
        return
    w = wrapped.theta1[keep]
    assume_smooth = np.abs(np.angle(np.exp(1j * np.diff(w, axis=0)))).max() < 1.0
    if not assume_smooth:
        return
    sol = ContinuousIK(design).path(R[keep])
    np.testing.assert_allclose(sol.theta1, np.unwrap(w, axis=0), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(sol.status, wrapped.status[keep])


def test_unwrap_turns_equals_numpy_on_batches_and_skips_nan():
    rng = np.random.default_rng(3)
    true = np.cumsum(rng.uniform(-3.0, 3.0, size=(500, 4, 3)), axis=0)  # steps below pi
    w = np.angle(np.exp(1j * true))
    np.testing.assert_allclose(unwrap_turns(w), np.unwrap(w, axis=0), atol=1e-11)
    np.testing.assert_allclose(unwrap_turns(w), true - (true[0] - w[0]), atol=1e-10)
    # a hole of unsolved samples: the next one continues from the last solved one
    holes = w.copy()
    holes[100:103] = np.nan
    got = unwrap_turns(holes)
    assert np.isnan(got[100:103]).all()
    ref = np.unwrap(np.delete(w, [100, 101, 102], axis=0), axis=0)
    np.testing.assert_allclose(np.delete(got, [100, 101, 102], axis=0), ref, atol=1e-11)
    # every output is the input plus whole turns
    k = (unwrap_turns(w) - w) / TAU
    np.testing.assert_allclose(k, np.round(k), atol=1e-12)


def test_previous_gives_the_nearest_turn_and_keeps_the_first_turn_exact():
    d = spmkin.Design.preset("orbita3d")
    rng = np.random.default_rng(5)
    R = np.stack([reachable_pose(d, rng) for _ in range(50)])
    w = spmkin.inverse_kinematics(d, R).theta1
    # previous anywhere on the first turn's half-turn window: the wrapped answer bit for bit
    near = w + rng.uniform(-3.0, 3.0, size=w.shape)
    np.testing.assert_array_equal(spmkin.inverse_kinematics(d, R, previous=near).theta1, w)
    # previous some turns away: the answer is w + 2 pi k, within half a turn of previous
    far = w + TAU * rng.integers(-7, 8, size=w.shape) + rng.uniform(-3.0, 3.0, size=w.shape)
    got = spmkin.inverse_kinematics(d, R, previous=far).theta1
    k = (got - w) / TAU
    np.testing.assert_allclose(k, np.round(k), atol=1e-12)
    assert np.all(np.abs(got - far) <= math.pi)
    np.testing.assert_allclose(got, far + np.angle(np.exp(1j * (w - far))), atol=1e-12)
    # broadcasting: one previous command for the batch, or one per sample of a (10, 5) batch
    one = spmkin.inverse_kinematics(d, R, previous=[TAU, TAU, TAU]).theta1
    np.testing.assert_allclose(one, w + TAU, atol=1e-12)
    grid = spmkin.inverse_kinematics(d, R.reshape(10, 5, 3, 3), previous=far.reshape(10, 5, 3))
    np.testing.assert_array_equal(grid.theta1.reshape(50, 3), got)
    # the passive angles do not depend on it
    np.testing.assert_array_equal(spmkin.inverse_kinematics(d, R, previous=far).theta2,
                                  spmkin.inverse_kinematics(d, R).theta2)


def test_half_turn_tie_goes_forward():
    w = np.array([0.3, -2.0, 3.0])
    behind = w - math.pi  # w is exactly half a turn ahead of previous
    ahead = w + math.pi
    assert np.all(w - behind == math.pi) and np.all(w - ahead == -math.pi)
    np.testing.assert_array_equal(nearest_turn(w, behind), w)  # previous + pi
    np.testing.assert_array_equal(nearest_turn(w, ahead), w + TAU)  # previous + pi too
    np.testing.assert_allclose(nearest_turn(w, ahead) - ahead, math.pi, atol=1e-15)
    # a path: a step of exactly +pi or -pi both go forward; numpy.unwrap keeps -pi backward
    path = np.array([math.pi / 2, -math.pi / 2, math.pi / 2])
    np.testing.assert_allclose(unwrap_turns(path), [math.pi / 2, 1.5 * math.pi, 2.5 * math.pi])
    assert np.unwrap(path)[1] == -math.pi / 2
    up = np.array([-math.pi / 2, math.pi / 2])
    np.testing.assert_array_equal(unwrap_turns(up), np.unwrap(up))
    # on the device: Orbita3d turned by exactly half a turn from its last command
    d = spmkin.Design.preset("orbita3d")
    sol = spmkin.inverse_kinematics(d, d.central_rotation(math.pi / 2), previous=[-math.pi / 2] * 3)
    np.testing.assert_allclose(sol.theta1, math.pi / 2, atol=1e-12)


def test_joint_limits_are_checked_on_the_wrapped_angle():
    d = spmkin.Design.preset("orbita3d")
    lim = d.with_limits({"theta1A": (-1.0, 1.0)})
    phi = np.linspace(-3.0, 3.0, 61)
    R = d.central_rotation(phi)
    plain = spmkin.inverse_kinematics(lim, R)
    turned = spmkin.inverse_kinematics(lim, R, previous=[4 * math.pi] * 3)
    np.testing.assert_array_equal(turned.status, plain.status)
    assert set(plain.status.tolist()) == {spmkin.Status.OK, spmkin.Status.OUT_OF_LIMITS}
    np.testing.assert_allclose(turned.theta1, plain.theta1 + 4 * math.pi, atol=1e-12)
    assert turned.reason.tolist() == plain.reason.tolist()


def test_the_helper_keeps_the_last_solved_command():
    d = spmkin.Design.preset("orbita3d")
    c = ContinuousIK(d, previous=[TAU] * 3)
    assert c.command(d.central_rotation(0.2)).theta1[0] == pytest.approx(TAU + 0.2)
    far = Rotation.from_rotvec([75 * DEG, 0, 0]).as_matrix()  # tilted too far: unreachable
    bad = c.command(far)
    assert not bad.ok and np.isnan(bad.theta1).all()
    np.testing.assert_allclose(c.previous, TAU + 0.2)
    assert c.command(d.central_rotation(-3.0)).theta1[0] == pytest.approx(TAU + TAU - 3.0)
    # a path with an unsolved sample, then the state is its last solved row
    p = ContinuousIK(d)
    R = np.stack([d.central_rotation(3.0), far, d.central_rotation(-3.0), far])
    t = p.path(R).theta1
    assert t[2, 0] == pytest.approx(TAU - 3.0)
    np.testing.assert_allclose(p.previous, TAU - 3.0)
    c.reset()
    assert c.previous is None


def test_bad_previous_is_a_typed_error():
    d = spmkin.Design.preset("orbita3d")
    R = d.central_rotation(np.zeros(4))
    with pytest.raises(InputError, match="previous"):
        spmkin.inverse_kinematics(d, R, previous=[0.0, 1.0])
    with pytest.raises(InputError, match="Expected previous finite"):
        spmkin.inverse_kinematics(d, R, previous=[0.0, np.nan, 1.0])
    with pytest.raises(InputError, match="previous"):
        spmkin.inverse_kinematics(d, R, previous="0")
    with pytest.raises(InputError, match="previous"):
        spmkin.inverse_kinematics(d, R, previous=np.zeros((5, 3)))
    with pytest.raises(InputError, match="previous"):
        ContinuousIK(d, previous=[1.0, 2.0])
    with pytest.raises(InputError, match="design"):
        ContinuousIK("orbita3d")
    c = ContinuousIK(d, previous=np.zeros((4, 3)))
    with pytest.raises(InputError, match="leading shape"):
        c.command(np.eye(3)[None].repeat(2, 0))
    with pytest.raises(InputError, match="path"):
        ContinuousIK(d).path(np.eye(3))
