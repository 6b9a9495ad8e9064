"""General designs (per-leg geometry, coaxial bases) through the library: their construction,
sensor model and files, and the kinematics, unwrapping, stream, sweep grid and limits on them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from scipy.spatial.transform import Rotation

import spmkin
from conftest import (
    DEG,
    closure_reference,
    general_designs,
    passive_reference,
    reachable_pose,
    scan_modes,
)
from spmkin import Design, DesignError
from spmkin.sensors import ALL_SENSORS, joints_from_readings, readings_from_joints

# The conventions' worked examples for general designs (degrees).
WORKED = {
    "orbita3d": [
        ((30, 20, -10), (34.4368, 13.9725, 12.3207), (114.6036, 81.6863, 74.2319),
         (-35.0116, -55.1700, -21.4717), 0.4159),
        ((120, 15, -160), (-49.8494, -32.5296, -37.7927), (72.5049, 104.1861, 93.1846),
         (-32.0633, -27.0753, -50.8243), 0.4384),
        ((-60, 25, 90), (30.0, 15.8956, 44.1044), (90.0, 63.1023, 116.8977),
         (-61.0, -26.0447, -26.0447), 0.4003),
    ],
    "as_built_haptic": [
        ((135, 54.7356, 30), (68.1507, 67.5096, 68.9600), (-125.7021, -125.2147, -126.8605),
         (117.7800, 118.0747, 117.2946), 0.3514),
        ((150, 45, 60), (59.5230, 54.5237, 87.4929), (-77.7836, -88.1915, -109.6113),
         (141.6185, 159.9077, 146.1422), 0.2684),
    ],
}


@pytest.mark.parametrize(("name", "row"), [(n, r) for n, rows in WORKED.items() for r in rows])
def test_worked_examples_of_general_designs(name, row):
    euler, t1, t2, t3, eta = row
    design = Design.preset(name)
    R = spmkin.rotation_from_euler(*np.radians(euler))
    ik = spmkin.inverse_kinematics(design, R)
    assert ik.ok
    np.testing.assert_allclose(np.degrees(ik.theta1), t1, atol=1e-4)
    np.testing.assert_allclose(np.degrees(ik.theta2), t2, atol=1e-4)
    np.testing.assert_allclose(np.degrees(ik.theta3), t3, atol=1e-4)
    # against the conventions' definitions, independently of the kernels
    r2, r3 = passive_reference(design, R, ik.theta1)
    np.testing.assert_allclose(ik.theta2, r2, atol=1e-12)
    np.testing.assert_allclose(ik.theta3, r3, atol=1e-12)
    assert float(spmkin.dexterity(design, R)) == pytest.approx(eta, abs=1e-4)
    fk = spmkin.forward_kinematics(design, ik.theta1)
    assert fk.n_modes == 8
    assert fk.nearest(R).distance < 1e-10


def test_orbita3d_parameters_and_home():
    d = Design.preset("orbita3d")
    assert d.is_coaxial and d.working_mode == (1, 1, 1)
    np.testing.assert_allclose(d.alpha1_legs, 126 * DEG)
    np.testing.assert_allclose(d.alpha2_legs, 90 * DEG)
    np.testing.assert_allclose(d.base_axes, np.tile([0, 0, 1.0], (3, 1)))
    # the published Orbita3d model: the home orientation maps to motor angles (0, 0, 0)
    ik = spmkin.inverse_kinematics(d, np.eye(3))
    assert ik.ok
    np.testing.assert_allclose(ik.theta1, 0, atol=1e-14)
    np.testing.assert_allclose(d.central_rotation(0.0), np.eye(3), atol=1e-15)


def test_orbita3d_fk_through_a_full_turn_of_yaw():
    d = Design.preset("orbita3d")
    yaw = np.linspace(-math.pi, math.pi, 73)
    tilt = Rotation.from_rotvec([0.2, -0.1, 0.0]).as_matrix()
    R = np.einsum("ij,njk->nik", tilt, Rotation.from_euler("z", yaw[:, None]).as_matrix())
    ik = spmkin.inverse_kinematics(d, R)
    assert ik.ok.all()
    fk = spmkin.forward_kinematics(d, ik.theta1)
    assert (fk.n_modes >= 2).all()
    assert np.max(fk.nearest(R).distance) < 1e-10
    # a pure yaw turns every actuator by the same angle
    ik0 = spmkin.inverse_kinematics(d, Rotation.from_euler("z", yaw[:, None]).as_matrix())
    d_t = np.angle(np.exp(1j * (ik0.theta1 - yaw[:, None])))
    np.testing.assert_allclose(d_t, 0, atol=1e-12)


@pytest.mark.parametrize("name", ["haptic", "agile_eye"])
def test_symmetric_designs_built_both_ways_agree(name):
    h = Design.preset(name)
    g = Design.from_axes(h.base_axes, h.w0, h.alpha2_legs, h.platform_axes, h.working_mode,
                         symmetry_axis=h.symmetry_axis)
    assert not g.is_symmetric and g != h
    np.testing.assert_allclose(g.kernel_params.packed, h.kernel_params.packed, atol=1e-15)
    rng = np.random.default_rng(3)
    R = Rotation.from_rotvec(rng.normal(scale=0.3, size=(50, 3))).as_matrix() @ \
        h.central_rotation(0.3)
    a, b = spmkin.inverse_kinematics(h, R), spmkin.inverse_kinematics(g, R)
    np.testing.assert_array_equal(a.ok, b.ok)
    ok = a.ok
    for x, y in ((a.theta1, b.theta1), (a.theta2, b.theta2), (a.theta3, b.theta3)):
        np.testing.assert_allclose(x[ok], y[ok], atol=1e-13)
    fa, fb = spmkin.forward_kinematics(h, a.theta1[ok]), spmkin.forward_kinematics(g, a.theta1[ok])
    np.testing.assert_array_equal(fa.n_modes, fb.n_modes)
    np.testing.assert_allclose(fa.R[fa.valid], fb.R[fb.valid], atol=1e-12)
    ra = spmkin.forward_kinematics_redundant(h, a.theta1[ok], "theta3A", a.theta3[ok, 0])
    rb = spmkin.forward_kinematics_redundant(g, a.theta1[ok], "theta3A", a.theta3[ok, 0])
    np.testing.assert_allclose(ra.R, rb.R, atol=1e-13)
    np.testing.assert_allclose(spmkin.jacobian(h, R[ok]), spmkin.jacobian(g, R[ok]), atol=1e-12)


@settings(max_examples=25)
@given(general_designs())
def test_ik_fk_round_trip_on_general_designs(design):
    rng = np.random.default_rng(0)
    R = reachable_pose(design, rng)
    if R is None:
        return
    ik = spmkin.inverse_kinematics(design, R)
    np.testing.assert_allclose(closure_reference(design, R, ik.theta1), 0, atol=1e-12)
    r2, r3 = passive_reference(design, R, ik.theta1)
    np.testing.assert_allclose(np.angle(np.exp(1j * (ik.theta2 - r2))), 0, atol=1e-9)
    np.testing.assert_allclose(np.angle(np.exp(1j * (ik.theta3 - r3))), 0, atol=1e-9)
    fk = spmkin.forward_kinematics(design, ik.theta1)
    Rm = fk.R[fk.valid]
    res = closure_reference(design, Rm, np.broadcast_to(ik.theta1, (len(Rm), 3)))
    assert np.max(np.abs(res), initial=0) <= 1e-12
    assert fk.nearest(R).distance < 1e-10


@pytest.mark.parametrize("seed", range(8))
def test_fk_mode_count_matches_an_independent_scan_on_general_designs(seed):
    rng = np.random.default_rng(100 + seed)
    h = Design.preset(["haptic", "agile_eye", "orbita3d", "as_built_haptic"][seed % 4])
    # a per-leg perturbation (an as-built device) of up to 1 deg
    design = Design.from_axes(
        np.array(h.base_axes) + rng.normal(scale=DEG, size=(3, 3)),
        np.array(h.w0) + rng.normal(scale=DEG, size=(3, 3)),
        np.array(h.alpha2_legs) + rng.normal(scale=DEG, size=3),
        np.array(h.platform_axes) + rng.normal(scale=DEG, size=(3, 3)), h.working_mode)
    R = reachable_pose(design, rng)
    assert R is not None
    ik = spmkin.inverse_kinematics(design, R)
    sol = spmkin.forward_kinematics(design, ik.theta1)
    ref = scan_modes(design, ik.theta1)
    Rm = sol.R[sol.valid]
    # every mode the scan brackets is found ...
    for Rr in ref:
        assert np.min(spmkin.geodesic_angle(Rm, Rr)) < 1e-8
    # ... and every mode found closes all three legs by the first-principles residual and is
    # distinct (a grid scan can miss a root where a branch ends: seed 1 under scipy 1.17 has a
    # mode the 4000-point scan steps over, with a closure residual of 2e-16)
    assert sol.n_modes >= len(ref)
    res = closure_reference(design, Rm, np.broadcast_to(ik.theta1, (len(Rm), 3)))
    assert np.max(np.abs(res)) <= 1e-12
    gaps = spmkin.geodesic_angle(Rm[:, None], Rm[None, :]) + np.eye(len(Rm)) * 10
    assert np.min(gaps) > 1e-6


def test_sensor_model_round_trip_and_ik_readings():
    rng = np.random.default_rng(1)
    offsets = rng.uniform(-math.pi, math.pi, 9)
    directions = rng.choice([-1, 1], 9)
    d = Design.preset("as_built_haptic").with_sensor_model(offsets=offsets,
                                                           directions=directions)
    assert d.has_sensor_model and d != Design.preset("as_built_haptic")
    theta = rng.uniform(-math.pi, math.pi, (20, 9))
    for j, name in enumerate(ALL_SENSORS):
        z = readings_from_joints(d, name, theta[:, j])
        np.testing.assert_allclose(z, np.angle(np.exp(1j * (directions[j] * theta[:, j]
                                                            + offsets[j]))), atol=1e-12)
        back = joints_from_readings(d, name, z)
        np.testing.assert_allclose(np.angle(np.exp(1j * (back - theta[:, j]))), 0, atol=1e-12)
    R = d.central_rotation(0.4)
    ik = spmkin.inverse_kinematics(d, R)
    z = ik.readings()
    for j, name in enumerate(ALL_SENSORS):
        np.testing.assert_allclose(joints_from_readings(d, name, z[name]), ik.joints[j],
                                   atol=1e-12)


def test_sensor_model_validation():
    h = Design.preset("haptic")
    with pytest.raises(DesignError, match="direction of theta2B"):
        h.with_sensor_model(directions={"theta2B": 0})
    with pytest.raises(DesignError, match="offset of theta1A"):
        h.with_sensor_model(offsets={"theta1A": float("nan")})
    with pytest.raises(spmkin.UnknownSensorError, match="theta4A"):
        h.with_sensor_model(offsets={"theta4A": 0.1})
    with pytest.raises(DesignError, match="offsets"):
        h.with_sensor_model(offsets=[0.0] * 8)


@pytest.mark.parametrize("name", ["haptic", "agile_eye", "orbita3d", "as_built_haptic"])
def test_toml_round_trip_of_any_design(tmp_path, name):
    rng = np.random.default_rng(7)
    d = Design.preset(name).with_sensor_model(offsets=rng.normal(scale=0.01, size=9),
                                              directions=rng.choice([-1, 1], 9))
    d = d.replace(limits=spmkin.design.JointLimits.from_mapping(
        {"theta1A": (-2.0, 2.5), "theta3C": (3.0, -3.0)},
        actuator_separation=(0.3, 3.0) if d.is_coaxial else None))
    path = tmp_path / f"{name}.toml"
    path.write_text(d.to_toml())
    back = Design.from_toml(path)
    assert back.name == name and back.is_symmetric == d.is_symmetric
    np.testing.assert_allclose(back.kernel_params.packed, d.kernel_params.packed, atol=1e-12)
    np.testing.assert_allclose(back.offsets, d.offsets, atol=1e-12)
    assert back.directions == d.directions
    np.testing.assert_allclose(np.array([r for r in back.limits.ranges if r is not None]),
                               np.array([r for r in d.limits.ranges if r is not None]),
                               atol=1e-12)
    assert back.working_mode == d.working_mode and back.base[0] == d.base[0]


def test_per_leg_toml_form(tmp_path):
    path = tmp_path / "dev.toml"
    path.write_text(
        'name = "dev"\nworking_mode = [-1, -1, -1]\n'
        '[[leg]]\nu = [1, 0, 0]\nw0 = [0.642788, 0.541675, 0.541675]\nalpha2_deg = 105\n'
        'v_platform = [0.083149, -0.812252, 0.57735]\noffset_deg = [0.5, 0, 0]\n'
        '[[leg]]\nu = [0, 2, 0]\nw0 = [0.541675, 0.642788, 0.541675]\nalpha2_deg = 104.6\n'
        'v_platform = [0.661856, 0.478135, 0.57735]\ndirection = [1, -1, 1]\n'
        '[[leg]]\nu = [0.0087, 0, 0.999962]\nw0 = [0.544865, 0.544047, 0.638072]\n'
        'alpha2_deg = 105.3\nv_platform = [-0.745005, 0.334117, 0.57735]\n'
        'limits_deg = [[-90, 90], [], []]\n')
    d = Design.from_toml(path)
    assert d.name == "dev" and not d.is_symmetric
    np.testing.assert_allclose(d.base_axes[1], [0, 1, 0])  # normalised on input
    assert d.offsets[0] == pytest.approx(0.5 * DEG) and d.directions[4] == -1
    assert d.limits.ranges[2] == pytest.approx((-90 * DEG, 90 * DEG))
    ref = Design.preset("as_built_haptic")
    np.testing.assert_allclose(d.kernel_params.packed, ref.kernel_params.packed, atol=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"u": [[0, 0, 0], [0, 1, 0], [0, 0, 1]]}, "Expected u of leg A as a non-zero vector"),
        ({"u": [[1, 0, 0], [0, np.nan, 0], [0, 0, 1]]}, "Expected u of leg B as finite"),
        ({"w0": [[0.6, 0.5, 0.5], [0.5, 0.6, 0.5], [0, 0, 3]]}, "w0 of leg C is parallel to u"),
        ({"alpha2": [1.8, 0.0, 1.8]}, "alpha2 of leg B"),
        ({"alpha2": [1.8, 1.8, math.pi]}, "alpha2 of leg C"),
        ({"v_platform": [[1, 0, 0], [1, 0, 0], [0, 1, 0]]}, "v_platform of legs A and B"),
        ({"u": [[1, 0, 0], [0, 1, 0]]}, r"Expected u of shape \(3, 3\)"),
        ({"alpha2": "wide"}, "alpha2"),
    ],
)
def test_general_design_validation_names_leg_and_field(kwargs, message):
    h = Design.preset("haptic")
    args = {"u": h.base_axes, "w0": h.w0, "alpha2": h.alpha2_legs, "v_platform": h.platform_axes,
            "working_mode": h.working_mode} | kwargs
    with pytest.raises(DesignError, match=message):
        Design.from_axes(**args)


def test_a_geometry_that_cannot_close_is_refused():
    # tiny links on axes far from the platform axes: no orientation closes all three legs
    u = np.eye(3)
    w0 = unit_rows([[1, 0.05, 0], [0, 1, 0.05], [0.05, 0, 1]])
    vp = unit_rows([[1, 0, 0], [1, 0.1, 0], [1, 0, 0.1]])
    with pytest.raises(DesignError, match="cannot close at any orientation"):
        Design.from_axes(u, w0, [0.05, 0.05, 0.05], vp)


def unit_rows(a):
    a = np.asarray(a, float)
    return a / np.linalg.norm(a, axis=1, keepdims=True)


def test_tiny_angles_are_refused_with_a_clear_bound():
    with pytest.raises(DesignError,
                       match=r"Expected beta in \[1e-06, pi - 1e-06\] rad.*got 1e-300 rad"):
        Design(1.0, 1.2, 1e-300)
    with pytest.raises(DesignError, match="gamma"):
        Design(1.0, 1.2, 0.9, base=("cone", 1e-9))


def test_design_value_semantics():
    a = Design.preset("as_built_haptic")
    b = Design.preset("as_built_haptic")
    assert a == b and hash(a) == hash(b) and a is not b
    assert len({a, b, Design.preset("haptic")}) == 2
    assert "as_built_haptic" in repr(a) and "general design" in repr(a)
    assert "coaxial" in repr(Design.preset("orbita3d"))
    with pytest.raises(DesignError, match="general design"):
        a.replace(alpha1=1.0)
    s = a.summary()
    assert "leg C" in s and "alpha2 = 105.300000 deg" in s


def test_design_files_give_clear_errors(tmp_path):
    with pytest.raises(DesignError, match="does not exist"):
        Design.from_toml(tmp_path / "missing.toml")
    with pytest.raises(DesignError, match="is a folder"):
        Design.from_toml(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"alpha1_deg = 50\n\xff\xfe\n")
    with pytest.raises(DesignError, match="not UTF-8"):
        Design.from_toml(bad)
    bad.write_text("this is not toml ][")
    with pytest.raises(DesignError, match="not valid TOML"):
        Design.from_toml(bad)
    with pytest.raises(DesignError, match="empty string"):
        Design.from_spec("")
    with pytest.raises(DesignError, match="Expected design as a preset name"):
        Design.from_spec(3.5)
    bad.write_text("[[leg]]\nu = [1, 0, 0]\n")
    with pytest.raises(DesignError, match="three"):
        Design.from_toml(bad)


def test_joint_limits_in_ik():
    d = Design.preset("orbita3d").with_limits({"theta1A": (-0.5, 0.5)},
                                              actuator_separation=(0.5, 3.5))
    e = np.radians([[30, 20, -10], [0, 0, 0], [-60, 25, 90]])
    R = spmkin.rotation_from_euler(e[:, 0], e[:, 1], e[:, 2])
    ik = spmkin.inverse_kinematics(d, R)
    assert list(ik.ok) == [False, True, False]
    assert ik.status[0] == spmkin.status.Status.OUT_OF_LIMITS
    assert "theta1A = 34.4368 deg" in ik.reason[0]
    assert np.isfinite(ik.theta1[0]).all()  # the angles are kept
    # actuator separation: two arms brought together are refused
    d2 = Design.preset("orbita3d").with_limits(actuator_separation=(100 * DEG, 140 * DEG))
    ik2 = spmkin.inverse_kinematics(d2, R)
    assert ik2.ok[1] and not ik2.ok[0]
    assert "actuator separation" in ik2.reason[0]


def test_yaw_unwraps_through_two_full_turns_of_a_coaxial_design():
    from spmkin.unwrap import YawUnwrapper, twist_angle

    d = Design.preset("orbita3d")
    yaw = np.linspace(0, 4 * math.pi, 400)  # two full turns, steps of 1.8 deg
    tilt = Rotation.from_rotvec([0.25, 0.1, 0.0]).as_matrix()
    R = np.einsum("ij,njk->nik", tilt, Rotation.from_euler("z", yaw[:, None]).as_matrix())
    np.testing.assert_allclose(np.angle(np.exp(1j * (twist_angle(R, d.symmetry_axis) - yaw))),
                               0, atol=1e-12)
    # at a half-turn (1 + trace and R - R^T both vanish): still the twist
    half = tilt @ Rotation.from_euler("z", math.pi).as_matrix()
    assert abs(abs(float(twist_angle(half, d.symmetry_axis))) - math.pi) < 1e-12
    ik = spmkin.inverse_kinematics(d, R)
    assert ik.ok.all()
    fk = spmkin.forward_kinematics(d, ik.theta1)
    est = fk.nearest(R).R
    out = YawUnwrapper(d.symmetry_axis).run(est)
    np.testing.assert_allclose(out, yaw, atol=1e-9)
    assert np.max(np.abs(np.diff(out))) < 2 * DEG  # no jump at +-180 deg


def test_sweep_grid_varies_per_leg_link_angles_and_coaxial_bases():
    from spmkin.sweep.grid import design_grid
    from spmkin.sweep.metrics import SweepSpec, evaluate_design

    pts = design_grid([50.0], [105.0], [54.7356], [-84.1551], working_modes=[(-1, -1, -1)],
                      per_leg={"alpha2_B": [104.0, 106.0], "alpha1_C": [49.0]})
    assert len(pts) == 2 and len({p.key for p in pts}) == 2
    d = pts[0].design()
    np.testing.assert_allclose(np.degrees(d.alpha2_legs), [105, 104, 105])
    np.testing.assert_allclose(np.degrees(d.alpha1_legs), [50, 50, 49])
    coax = design_grid([126.0], [90.0], [90.0], [90.0], sigma0=[0.0])
    assert coax[0].design().is_coaxial
    with pytest.raises(spmkin.InputError, match="alpha3_B"):
        design_grid([50.0], [105.0], [54.7356], per_leg={"alpha3_B": [1.0]})
    spec = SweepSpec(sensors=("theta3A",), cone_deg=10.0, phi_deg=(40.0, 60.0), samples=20,
                     draws=2, sigma_deg=0.04, seed=0, mle=False)
    rows = evaluate_design(pts[0], spec)
    assert rows[0]["legs"] == "alpha1_C=49;alpha2_B=104"
    assert rows[0]["reachable_fraction"] > 0.5


def test_fk_takes_readings_and_marks_modes_outside_the_joint_limits():
    rng = np.random.default_rng(5)
    d = Design.preset("orbita3d").with_sensor_model(offsets=rng.normal(scale=0.1, size=9),
                                                    directions=[-1, 1, 1, 1, -1, 1, 1, 1, -1])
    R = spmkin.rotation_from_euler(*np.radians([30, 20, -10]))
    ik = spmkin.inverse_kinematics(d, R)
    z = ik.readings()
    fk = spmkin.forward_kinematics(d, np.stack([z[s] for s in spmkin.ACTUATED], axis=-1))
    assert fk.nearest(R).distance < 1e-10
    # limits on theta2A around the true mode's value: every other mode with theta2A outside
    # them is marked, the true one is not
    t2a = float(ik.theta2[0])
    lim = d.with_limits({"theta2A": (t2a - 0.05, t2a + 0.05)})
    fk2 = spmkin.forward_kinematics(lim, np.stack([z[s] for s in spmkin.ACTUATED], axis=-1))
    near = fk2.nearest(R)
    assert near.distance < 1e-10 and near.status == spmkin.Status.OK
    marked = fk2.mode_status[fk2.valid] == spmkin.Status.OUT_OF_LIMITS
    joints = spmkin.forward.mode_joints(d, fk2.R[fk2.valid], ik.theta1)
    np.testing.assert_array_equal(marked, np.abs(joints[:, 3] - t2a) > 0.05 + 1e-12)
    assert marked.sum() >= 1


def test_a_coaxial_stream_unwraps_two_full_turns_of_yaw(tmp_path):
    import csv
    import subprocess
    import sys

    d = Design.preset("orbita3d")
    yaw = np.linspace(0, 4 * math.pi, 721)  # two full turns, 1 deg steps
    tilt = Rotation.from_rotvec([0.2, -0.15, 0.0]).as_matrix()
    R = np.einsum("ij,njk->nik", tilt, Rotation.from_euler("z", yaw[:, None]).as_matrix())
    ik = spmkin.inverse_kinematics(d, R)
    assert ik.ok.all()
    sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    cols = [spmkin.ALL_SENSORS.index(s) for s in sensors]
    lines = ["t," + ",".join(sensors)] + [
        f"{i * 0.001:.3f}," + ",".join(f"{v:.12f}" for v in np.degrees(ik.joints[i, cols]))
        for i in range(len(yaw))]
    path = tmp_path / "in.csv"
    path.write_text("\n".join(lines) + "\n")
    out = subprocess.run([sys.executable, "-m", "spmkin", "stream", "--design", "orbita3d",
                          "--sensors", ",".join(sensors), "--unwrap", str(path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader(out.stdout.splitlines()))
    assert len(rows) == len(yaw)
    assert {r["status"] for r in rows} <= {"ok", "near-singular"}
    got = np.radians([float(r["yaw_deg"]) for r in rows])
    np.testing.assert_allclose(got, yaw, atol=1e-6)
    assert np.max(np.abs(np.diff(got))) < math.radians(1.5)  # no jump at +-180 deg


def test_limits_reach_the_estimate_the_tracker_and_the_redundant_fk():
    h = Design.preset("haptic")
    d = h.with_limits({"theta1A": (0.0, 0.5)})
    R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))  # theta1A = 59.5 deg
    ik = spmkin.inverse_kinematics(h, R)
    sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    z = {s: float(ik.joints[spmkin.ALL_SENSORS.index(s)]) for s in sensors}
    assert spmkin.estimate(d, z, 1e-3).status == spmkin.Status.OUT_OF_LIMITS
    assert spmkin.estimate(h, z, 1e-3).ok
    red = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
    assert red.status == spmkin.Status.OUT_OF_LIMITS
    step = spmkin.Tracker(d, sensors, 1e-3).update(z)
    assert step.status == spmkin.Status.OUT_OF_LIMITS
    with pytest.raises(DesignError, match="coaxial"):
        h.with_limits(actuator_separation=(0.5, 3.5))
    with pytest.raises(DesignError, match="expected a path"):
        Design.from_toml(None)
    with pytest.raises(DesignError, match="Expected preset as a name"):
        Design.preset(np.array([1.0]))
    with pytest.raises(spmkin.InputError, match="working_mode"):
        spmkin.inverse_kinematics(h, R, working_mode="abc")
    with pytest.raises(spmkin.InputError, match="design"):
        spmkin.eliminant("haptic", ik.theta1)
