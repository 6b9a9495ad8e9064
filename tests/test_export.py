"""spmkin.export: MJCF and URDF of any design, checked against MuJoCo's constraint solver and
yourdfpy's forward kinematics (independent implementations of the same mechanism)."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from hypothesis import given, settings

import spmkin
from conftest import (
    DEG,
    axes_reference,
    general_designs,
    reachable_pose,
    sangle,
    unit,
    w0_reference,
)
from spmkin.export import (
    LinkGeometry,
    MassProperties,
    MissingExtraError,
    compile_mjcf,
    joints_from_qpos,
    load_urdf,
    qpos_from_joints,
    to_mjcf,
    to_urdf,
    urdf_forward,
)

mujoco = pytest.importorskip("mujoco")
PASSIVE_QPOS = [1, 2, 4, 5, 7, 8]


def angles_from_mujoco(model, data, design):
    """The nine joint angles from MuJoCo's world-frame axes and frames, by the conventions'
    definitions (ALL_SENSORS order)."""
    ax = {model.joint(j).name: data.xaxis[j].copy() for j in range(model.njnt)}
    frame = {K: data.xmat[model.body("platform" if K == "A" else f"bearing_{K}").id]
             .reshape(3, 3) for K in "ABC"}
    vp = np.asarray(design.platform_axes)
    w0 = w0_reference(design)
    t1, t2, t3 = [], [], []
    for k, K in enumerate("ABC"):
        u, w, v = ax[f"theta1{K}"], ax[f"theta2{K}"], ax[f"theta3{K}"]
        vn = frame[K] @ vp[(k + 1) % 3]  # v_{K+1} as leg K's own platform side carries it
        t1.append(sangle(unit(w0[k] - (w0[k] @ u) * u), unit(w - (w @ u) * u), u))
        t2.append(sangle(unit(np.cross(u, w)), unit(np.cross(w, v)), w))
        t3.append(sangle(unit(np.cross(w, v)), unit(np.cross(v, vn)), v))
    return np.array(t1 + t2 + t3)


def well_conditioned_pose(design, rng, tries=20):
    for _ in range(tries):
        R = reachable_pose(design, rng)
        if R is None:
            return None
        if float(spmkin.parallel_dexterity(design, R)) > 0.05:
            return R
    return None


def settle(model, data, theta1, qpos_start, max_steps=40000):
    """Hold the motors at theta1 and let MuJoCo close the loops from qpos_start, until the
    joints stop (|qvel| < 1e-9 rad/s); returns the steps taken."""
    mujoco.mj_resetData(model, data)
    data.qpos[:] = qpos_start
    data.ctrl[:] = theta1
    steps = 0
    while steps < max_steps:
        mujoco.mj_step(model, data, nstep=250)
        steps += 250
        if np.abs(data.qvel).max() < 1e-9:
            break
    return steps


def equality_violation(model, data):
    mujoco.mj_forward(model, data)
    return float(np.abs(data.efc_pos[:data.ne]).max())


def platform(model, data):
    return data.xmat[model.body("platform").id].reshape(3, 3).copy()


@pytest.mark.parametrize("name", spmkin.PRESETS)
def test_every_preset_compiles_and_qpos_reads_the_joint_angles(name):
    d = spmkin.Design.preset(name)
    for closure in ("weld", "connect"):
        model = compile_mjcf(to_mjcf(d, closure=closure))
        assert (model.njnt, model.nu, model.nsensor) == (9, 3, 19)
        assert model.neq == (2 if closure == "weld" else 4)
        assert [model.sensor(i).name for i in range(9)] == list(spmkin.ALL_SENSORS)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(5)
    for _ in range(4):
        R = reachable_pose(d, rng)
        ik = spmkin.inverse_kinematics(d, R)
        data.qpos[:] = qpos_from_joints(ik.joints)
        mujoco.mj_forward(model, data)
        assert equality_violation(model, data) < 1e-9
        assert float(spmkin.geodesic_angle(platform(model, data), R)) < 1e-12
        # the sensors read the joint angles, and so do the conventions on MuJoCo's geometry
        np.testing.assert_allclose(data.sensordata[:9], ik.joints, atol=1e-12)
        np.testing.assert_allclose(angles_from_mujoco(model, data, d), ik.joints, atol=1e-10)
        # MuJoCo's joint axes are the conventions' u_K, w_K, v_K
        u, w, v = axes_reference(d, R, ik.theta1)
        for k, K in enumerate("ABC"):
            for j, axis in ((1, u), (2, w), (3, v)):
                np.testing.assert_allclose(data.xaxis[model.joint(f"theta{j}{K}").id],
                                           axis[k], atol=1e-12)


@pytest.mark.parametrize("name", spmkin.PRESETS)
def test_joint_zero_is_the_conventions_zero_joint_by_joint(name):
    """Each of the nine joints alone at delta, the others at zero: the conventions' angles on
    MuJoCo's geometry are delta for that joint and zero for the eight others."""
    d = spmkin.Design.preset(name)
    model = compile_mjcf(to_mjcf(d))
    data = mujoco.MjData(model)
    for j, joint in enumerate(spmkin.ALL_SENSORS):
        for delta in (0.0, 0.7, -2.5):
            data.qpos[:] = 0.0
            data.qpos[model.joint(joint).qposadr[0]] = delta
            mujoco.mj_kinematics(model, data)
            expected = np.zeros(9)
            expected[j] = delta
            np.testing.assert_allclose(angles_from_mujoco(model, data, d), expected,
                                       atol=1e-12)
            np.testing.assert_allclose(joints_from_qpos(data.qpos)[j], delta, atol=1e-15)


@settings(max_examples=12)
@given(general_designs())
def test_mujoco_closes_the_loops_where_spmkin_does(design):
    """Motors held at spmkin's IK, passive joints started 1 deg off: MuJoCo's constraint solver
    settles on spmkin's nine joint angles and platform orientation (1e-6 rad). Poses within
    eta_A < 0.05 of a parallel singularity are skipped: there the motors barely hold the
    platform (a near-zero stiffness), and a settle takes arbitrarily long."""
    rng = np.random.default_rng(11)
    model = compile_mjcf(to_mjcf(design, gravity=(0, 0, 0)))
    data = mujoco.MjData(model)
    for _ in range(2):
        R = well_conditioned_pose(design, rng)
        if R is None:
            return
        ik = spmkin.inverse_kinematics(design, R)
        q = qpos_from_joints(ik.joints)
        data.qpos[:] = q
        assert equality_violation(model, data) < 1e-9
        start = q.copy()
        start[PASSIVE_QPOS] += rng.normal(scale=1 * DEG, size=6)
        settle(model, data, ik.theta1, start)
        diff = spmkin.wrap_angle(joints_from_qpos(data.qpos) - ik.joints)
        assert np.abs(diff).max() < 1e-6
        assert float(spmkin.geodesic_angle(platform(model, data), R)) < 1e-6


def test_weld_is_better_conditioned_than_connect():
    """The constraint Jacobian's nonzero singular values at a closed pose: the weld rows are
    dimensionless with a ratio near 3, the connect rows in metres with a larger ratio."""
    d = spmkin.Design.preset("haptic")
    R = d.central_rotation(30 * DEG)
    q = qpos_from_joints(spmkin.inverse_kinematics(d, R).joints)
    cond = {}
    for closure in ("weld", "connect"):
        model = compile_mjcf(to_mjcf(d, closure=closure))
        data = mujoco.MjData(model)
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        J = np.zeros((data.nefc, model.nv))
        if mujoco.mj_isSparse(model):
            mujoco.mju_sparse2dense(J, data.efc_J, data.efc_J_rownnz, data.efc_J_rowadr,
                                    data.efc_J_colind)
        else:
            J[:] = data.efc_J.reshape(data.nefc, model.nv)
        s = np.linalg.svd(J[:data.ne], compute_uv=False)
        s = s[s > 1e-9 * s[0]]
        assert len(s) == 6  # three independent rotational constraints per loop
        cond[closure] = s[0] / s[-1]
    assert cond["weld"] < cond["connect"]


def test_options_reach_the_model():
    d = spmkin.Design.preset("haptic").with_limits({"theta1A": (-1.0, 2.0),
                                                    "theta3B": (3.0, -3.0)})
    masses = MassProperties(payload_mass=0.5, payload_com=(0.0, 0.0, 0.05))
    model = compile_mjcf(to_mjcf(d, masses=masses, actuator="motor", torque_limit=2.0))
    total = masses.proximal_mass * 3 + masses.distal_mass * 3 + masses.platform_mass \
        + masses.payload_mass + 2 * masses.bearing_mass
    assert math.isclose(float(model.body_subtreemass[0]), total, rel_tol=1e-12)
    np.testing.assert_allclose(model.jnt_range[model.joint("theta1A").id], (-1.0, 2.0))
    np.testing.assert_allclose(model.jnt_range[model.joint("theta3B").id],
                               (3.0, 2 * math.pi - 3.0))
    assert bool(model.jnt_limited[model.joint("theta1A").id])
    assert not bool(model.jnt_limited[model.joint("theta2A").id])
    np.testing.assert_allclose(model.actuator_forcerange[0], (-2.0, 2.0))
    # the payload's centre of mass, 5 cm up the platform's z axis, moves the platform's
    pid = model.body("platform").id
    assert float(model.body_mass[pid]) == pytest.approx(0.6)
    radius = LinkGeometry(proximal_radius=0.03, distal_radius=0.2)
    xml = to_mjcf(d, geometry=radius)
    assert "0.2" in xml and compile_mjcf(xml).ngeom > 0


@pytest.mark.parametrize("kwargs, message", [
    (dict(closure="rope"), "Expected closure 'weld' or 'connect', got 'rope'"),
    (dict(kp=0.0), "Expected kp finite and > 0, got 0.0"),
    (dict(gravity=(0, 0)), "Expected gravity of shape (3,), got shape (2,)"),
    (dict(timestep=1e-3, solref_timeconst=1e-3), "Expected solref_timeconst >= 2 timestep"),
    (dict(masses="heavy"), "Expected masses as a MassProperties, got str"),
    (dict(home=np.eye(3) * 2), "home"),
])
def test_bad_options_raise_typed_errors(kwargs, message):
    with pytest.raises(spmkin.InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        to_mjcf(spmkin.Design.preset("haptic"), **kwargs)


def test_an_unreachable_home_is_refused():
    with pytest.raises(spmkin.InputError, match="Expected home as a reachable orientation"):
        to_mjcf(spmkin.Design.preset("haptic"), home=np.eye(3))


def test_missing_extras_name_the_extra(monkeypatch):
    for module, call in (("mujoco", lambda: compile_mjcf("<mujoco/>")),
                         ("yourdfpy", lambda: load_urdf("<robot/>"))):
        monkeypatch.setitem(sys.modules, module, None)  # import fails as if not installed
        with pytest.raises(MissingExtraError, match=r"pip install .spmkin\[sim\]") as e:
            call()
        assert isinstance(e.value, spmkin.SpmkinError) and isinstance(e.value, ImportError)


# ------------------------------------------------------------------ URDF


@pytest.mark.parametrize("name", spmkin.PRESETS)
def test_urdf_of_every_preset_loads_and_its_fk_gives_the_platform(name):
    pytest.importorskip("yourdfpy")
    d = spmkin.Design.preset(name)
    robot = load_urdf(to_urdf(d))
    assert sorted(robot.actuated_joint_names) == sorted(spmkin.ALL_SENSORS)
    rng = np.random.default_rng(3)
    for _ in range(5):
        R = reachable_pose(d, rng)
        joints = spmkin.inverse_kinematics(d, R).joints
        for frame in ("platform", "closing_B_1", "closing_B_2", "closing_C_2"):
            assert float(spmkin.geodesic_angle(urdf_forward(robot, joints, frame), R)) < 1e-9


@settings(max_examples=6)
@given(general_designs())
def test_urdf_fk_matches_spmkin_on_general_designs(design):
    pytest.importorskip("yourdfpy")
    rng = np.random.default_rng(2)
    R = reachable_pose(design, rng)
    if R is None:
        return
    robot = load_urdf(to_urdf(design))
    joints = spmkin.inverse_kinematics(design, R).joints
    for frame in ("platform", "closing_B_2", "closing_C_2"):
        assert float(spmkin.geodesic_angle(urdf_forward(robot, joints, frame), R)) < 1e-9


def test_urdf_writes_limits_and_the_closure_comment():
    d = spmkin.Design.preset("orbita3d").with_limits({"theta2C": (-0.5, 0.5)})
    text = to_urdf(d)
    assert "LOOP CLOSURES" in text and "closing_K_1 (on platform)" in text
    assert text.count('type="revolute"') == 1 and text.count('type="continuous"') == 8
    assert '<limit lower="-0.5" upper="0.5"' in text
