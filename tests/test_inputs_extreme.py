"""Extreme and malformed inputs to the core modules, and result types that stay linear in their
failed samples: huge integers, deep or BOM TOML, non-finite values, non-rotations, booleans as
numbers, thresholds out of range (each a typed error naming the argument)."""

from __future__ import annotations

import time

import numpy as np
import pytest

import spmkin
from spmkin import errors
from spmkin.errors import DesignError, InputError, NotARotationError

HAPTIC = spmkin.Design.preset("haptic")


# --- finding 4: reason is built once per result -------------------------------------------

def _count_reasons(monkeypatch, module):
    """Count the reasons built: every result type builds them through spmkin.results (the
    Verdict mixin), whichever room (``module``) made the result."""
    import spmkin.results

    assert issubclass(module.__dict__[_RESULT[module.__name__]], spmkin.results.Verdict)
    calls = []

    def counting(failed, describe):
        calls.append(1)
        return errors.reasons_where(failed, describe)

    monkeypatch.setattr(spmkin.results, "reasons_where", counting)
    return calls


_RESULT = {"spmkin.inverse": "IKSolution", "spmkin.forward": "FKSolution",
           "spmkin.jacobians": "JacobianResult", "spmkin.fusion.tracker": "TrackResult"}


def test_ik_reason_built_once(monkeypatch):
    import spmkin.inverse as inv
    calls = _count_reasons(monkeypatch, inv)
    sol = spmkin.inverse_kinematics(HAPTIC, np.stack([np.eye(3)] * 5))
    assert [sol.reason[k] for k in range(5)] == [sol.reason[0]] * 5
    assert len(calls) == 1


def test_fk_and_nearest_reason_built_once(monkeypatch):
    import spmkin.forward as fwd
    calls = _count_reasons(monkeypatch, fwd)
    fk = spmkin.forward_kinematics(HAPTIC, np.zeros((4, 3)))
    _ = [fk.reason[k] for k in range(4)]
    near = fk.nearest(np.eye(3))
    _ = [near.reason[k] for k in range(4)]
    assert len(calls) == 2


def test_jacobian_reason_built_once(monkeypatch):
    import spmkin.jacobians as jac
    calls = _count_reasons(monkeypatch, jac)
    res = jac.velocity_analysis(HAPTIC, np.stack([np.eye(3)] * 4))
    _ = [res.reason[k] for k in range(4)]
    assert len(calls) == 1


def test_track_reason_built_once(monkeypatch):
    import spmkin.fusion.tracker as tr
    calls = _count_reasons(monkeypatch, tr)
    S = ("theta1A", "theta1B", "theta1C", "theta3A")
    joints = spmkin.inverse_kinematics(HAPTIC, HAPTIC.central_rotation(
        np.radians([30.0, 33.0, 36.0]))).joints
    z = {s: joints[:, spmkin.ALL_SENSORS.index(s)].copy() for s in S}
    z["theta3A"][1] += 0.05
    res = tr.Tracker(HAPTIC, S, np.radians(0.04)).run(z)
    _ = [res.reason[k] for k in range(3)]
    assert len(calls) == 1


def test_ik_reason_loop_is_linear():
    sol = spmkin.inverse_kinematics(HAPTIC, np.stack([np.eye(3)] * 20000))
    t0 = time.perf_counter()
    out = [sol.reason[k] for k in range(20000)]
    assert time.perf_counter() - t0 < 20.0  # quadratic: hours; linear: well under a second
    assert out[-1].startswith("unreachable")


# --- finding 5: typed errors instead of tracebacks ----------------------------------------

def test_deeply_nested_toml_is_a_design_error(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("a=" + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(DesignError, match=r"deep\.toml: not valid TOML \(nested too deeply\)"):
        spmkin.Design.from_toml(path)


@pytest.mark.parametrize(("call", "name"), [
    (lambda: spmkin.rotation_from_euler(10 ** 400, 0, 0), "psi"),
    (lambda: spmkin.rotation_from_euler(0, [0, -10 ** 400], 0), "theta"),
    (lambda: spmkin.wrap_angle(10 ** 400), "angle"),
    (lambda: spmkin.forward_kinematics(HAPTIC, [0, 0, 10 ** 400]), "theta1"),
])
def test_integers_too_large_for_a_float_are_input_errors(call, name):
    with pytest.raises(InputError, match=rf"Expected {name} as real numbers within the range"):
        call()


def test_huge_integer_design_angle_is_a_design_error():
    with pytest.raises(DesignError, match="alpha1"):
        spmkin.Design(10 ** 400, 1.0, 1.0)
    with pytest.raises(DesignError, match="alpha1_deg"):
        spmkin.Design.from_dict({"alpha1_deg": 10 ** 400, "alpha2_deg": 90, "beta_deg": 90})


def test_tracker_initial_of_the_wrong_shape():
    with pytest.raises(InputError, match=r"Expected initial of shape \(3, 3\), got \(2, 3, 3\)"):
        spmkin.Tracker(HAPTIC, spmkin.ACTUATED, 1e-3, initial=np.stack([np.eye(3)] * 2))
    tr = spmkin.Tracker(HAPTIC, spmkin.ACTUATED, 1e-3)
    with pytest.raises(InputError, match=r"Expected initial of shape \(3, 3\)"):
        tr.reset(np.stack([np.eye(3)] * 2))


@pytest.mark.parametrize("theta1", ["x", np.full(3, np.nan), [0.1, np.inf, 0.0], np.zeros(2)])
def test_intermediate_axes_names_theta1(theta1):
    with pytest.raises(InputError, match="theta1"):
        HAPTIC.intermediate_axes(theta1)


def test_replace_unknown_field():
    with pytest.raises(DesignError,
                       match=r"Expected a design field among alpha1, .*working_mode.*, got 'foo'"):
        HAPTIC.replace(foo=1)


# --- finding 6: no silent NaN ---------------------------------------------------------------

@pytest.mark.parametrize(("matrix", "error"), [
    (np.where(np.eye(3) > 0, np.nan, 0.0), InputError), (np.zeros((3, 3)), NotARotationError),
    (-np.eye(3), NotARotationError), (np.eye(3) * 1e200, NotARotationError),
])
@pytest.mark.parametrize("which", ["R1", "R2"])
def test_geodesic_angle_validates_rotations(matrix, error, which):
    args = {"R1": np.eye(3), "R2": np.eye(3), which: np.stack([np.eye(3), matrix])}
    with np.errstate(all="raise"), pytest.raises(error, match=rf"{which}.*index \(1"):
        spmkin.geodesic_angle(args["R1"], args["R2"])


def test_geodesic_angle_of_an_unsolved_sample_is_nan():
    """An all-NaN matrix is a solver's 'not solved' (its R there): NaN, not an error, so a
    batch with failed samples can be compared whole; a partly NaN matrix is bad input."""
    R = np.stack([np.eye(3), np.full((3, 3), np.nan)])
    np.testing.assert_array_equal(spmkin.geodesic_angle(R, np.eye(3)), [0.0, np.nan])
    np.testing.assert_array_equal(spmkin.geodesic_angle(np.eye(3), R), [0.0, np.nan])


@pytest.mark.parametrize("value", [np.inf, -np.inf, np.nan])
def test_wrap_angle_refuses_non_finite(value):
    with pytest.raises(InputError, match=r"Expected angle finite, got .* at index \(1,\)"):
        spmkin.wrap_angle([0.0, value])


@pytest.mark.parametrize("design", [HAPTIC, HAPTIC.with_sensor_model(offsets={"theta1A": 0.1})])
@pytest.mark.parametrize("fn", [spmkin.joints_from_readings, spmkin.readings_from_joints])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_reading_model_refuses_non_finite(design, fn, value):
    with np.errstate(all="raise"), pytest.raises(
            InputError, match=r"Expected theta1A finite, got .* at index \(2,\)"):
        fn(design, "theta1A", [0.0, 0.1, value])


@pytest.mark.parametrize("fn", [spmkin.joints_from_readings, spmkin.readings_from_joints])
def test_reading_model_wraps_with_or_without_a_sensor_model(fn):
    z = np.array([0.3, 7.0, -7.0, 1e300, np.pi, -np.pi])
    plain = fn(HAPTIC, "theta2B", z)
    flipped = HAPTIC.with_sensor_model(directions={"theta2B": -1})
    assert np.all(np.abs(plain) <= np.pi)
    np.testing.assert_array_equal(plain[[0, 4, 5]], z[[0, 4, 5]])  # in range: unchanged
    np.testing.assert_allclose(plain[1:3], [7.0 - 2 * np.pi, 2 * np.pi - 7.0], atol=1e-15)
    np.testing.assert_allclose(np.cos(fn(flipped, "theta2B", z)), np.cos(plain), atol=1e-12)


def test_ik_readings_still_nan_where_unreachable():
    ik = spmkin.inverse_kinematics(HAPTIC.with_sensor_model(offsets={"theta1A": 0.1}),
                                   np.stack([HAPTIC.central_rotation(0.5), np.eye(3)]))
    z = ik.readings()["theta1A"]
    assert np.isfinite(z[0]) and np.isnan(z[1])


def test_crb_at_an_unreachable_pose_names_the_index():
    R = np.stack([HAPTIC.central_rotation(0.5), np.eye(3)])
    with pytest.raises(errors.UnreachableError, match=r"pose \(1,\) unreachable"):
        spmkin.crb(HAPTIC, R, spmkin.ACTUATED + ("theta3A",), 1e-3)
    cov = spmkin.crb(HAPTIC, R, spmkin.ACTUATED + ("theta3A",), 1e-3, unreachable="nan")
    assert np.isfinite(cov[0]).all() and np.isnan(cov[1]).all()
    with pytest.raises(InputError, match="unreachable"):
        spmkin.crb(HAPTIC, R, spmkin.ACTUATED, 1e-3, unreachable="ignore")


# --- finding 7: nonsense parameters are refused ----------------------------------------------

@pytest.mark.parametrize(("kwargs", "name"), [
    ({"min_condition": np.nan}, "min_condition"), ({"min_condition": -1.0}, "min_condition"),
    ({"min_condition": "0.1"}, "min_condition"), ({"max_gain": -1.0}, "max_gain"),
    ({"max_gain": 0.0}, "max_gain"), ({"max_gain": np.nan}, "max_gain"),
    ({"max_gain": True}, "max_gain"),
])
def test_safe_sensors_refuses_nonsense_thresholds(kwargs, name):
    with pytest.raises(InputError, match=rf"Expected {name} as"):
        spmkin.safe_sensors(HAPTIC, HAPTIC.central_rotation(0.5), **kwargs)


@pytest.mark.parametrize("value", [0, -3, 2.5, True, "10"])
def test_tracker_max_iterations_like_estimate(value):
    with pytest.raises(InputError, match=r"Expected max_iterations as a whole number >= 1"):
        spmkin.Tracker(HAPTIC, spmkin.ACTUATED, 1e-3, max_iterations=value)


def test_booleans_are_not_numbers_in_a_design():
    with pytest.raises(DesignError, match="working_mode"):
        spmkin.Design(*np.radians([50, 105, 54.7356]), working_mode=(True, 1, 1))
    with pytest.raises(DesignError, match="direction of theta1A"):
        HAPTIC.with_sensor_model(directions={"theta1A": True})
    with pytest.raises(DesignError, match="alpha1"):
        spmkin.Design(True, 1.0, 1.0)


def _general_args():
    return (HAPTIC.base_axes, HAPTIC.w0, HAPTIC.alpha2_legs, HAPTIC.platform_axes, (-1, -1, -1))


def test_from_axes_accepts_a_mapping_of_sensor_values():
    d = spmkin.Design.from_axes(*_general_args(), offsets={"theta1A": 0.1},
                                directions={"theta2B": -1})
    assert d.offsets[0] == 0.1 and d.offsets[1:] == (0.0,) * 8
    assert d.directions[4] == -1
    with pytest.raises(errors.UnknownSensorError, match="theta9A"):
        spmkin.Design.from_axes(*_general_args(), offsets={"theta9A": 0.1})


# --- finding 8: design messages ----------------------------------------------------------------

def test_huge_finite_axes_are_normalised(capfd):
    u, w0, a2, vp, wm = _general_args()
    with np.errstate(all="raise"):
        d = spmkin.Design.from_axes(np.asarray(u) * 1e300, w0, a2, vp, wm)
        big = spmkin.Design.from_axes(np.asarray(u) * 1e308, w0, a2, np.asarray(vp) * 1e307, wm)
    ref = HAPTIC.to_general()
    np.testing.assert_allclose(d.base_axes, ref.base_axes, atol=1e-15)
    np.testing.assert_allclose(big.platform_axes, ref.platform_axes, atol=1e-15)
    assert capfd.readouterr().err == ""


def test_huge_eta0_is_named():
    with pytest.raises(DesignError, match=r"eta0 = 1e\+17 rad: too large"):
        spmkin.Design(*np.radians([50, 105, 54.7356]), eta0=1e17)


def test_symmetry_axis_errors_do_not_name_a_leg():
    with pytest.raises(DesignError, match=r"^Expected symmetry_axis as a non-zero vector") as info:
        spmkin.Design.from_axes(*_general_args(), symmetry_axis=[0, 0, 0])
    assert "leg" not in str(info.value)
    with pytest.raises(DesignError, match=r"^Expected symmetry_axis as finite"):
        spmkin.Design.from_axes(*_general_args(), symmetry_axis=[0, np.nan, 1])


def test_toml_with_a_byte_order_mark(tmp_path):
    path = tmp_path / "bom.toml"
    plain = tmp_path / "plain.toml"
    plain.write_text(HAPTIC.to_toml(), encoding="utf-8")
    path.write_bytes(b"\xef\xbb\xbf" + HAPTIC.to_toml().encode())
    assert spmkin.Design.from_toml(path) == spmkin.Design.from_toml(plain)


@pytest.mark.parametrize("name", ["a\x00b", "two\nlines", "tab\there", "\x1b[31mred"])
def test_design_name_with_control_characters(name, tmp_path):
    with pytest.raises(DesignError, match="Expected name as printable text"):
        HAPTIC.replace(name=name)
    path = tmp_path / "n.toml"
    path.write_text(HAPTIC.to_toml().replace('name = "haptic"', 'name = "\\u0000"'))
    if 'name = "\\u0000"' in path.read_text():
        with pytest.raises(DesignError, match="name"):
            spmkin.Design.from_toml(path)


# --- other review: singularity verdicts, crb docstring ----------------------------------------

@pytest.mark.parametrize("name", ["haptic", "agile_eye", "orbita3d"])
def test_jacobian_and_fk_agree_on_near_singular(name):
    from spmkin.jacobians import velocity_analysis
    d = spmkin.Design.preset(name)
    if name == "haptic":
        phis = np.radians([30.0, 49.0, 49.9, 49.99995923816225 + 2e-5, 50.0, 50.00001])
    else:
        phis = np.radians([0.0, 20.0, 45.0])
    R = d.central_rotation(phis)
    ik = spmkin.inverse_kinematics(d, R)
    R, t1 = R[ik.ok], ik.theta1[ik.ok]
    near = spmkin.forward_kinematics(d, t1).nearest(R)
    res = velocity_analysis(d, R)
    dist = spmkin.forward_kinematics(d, t1).singular_distance[np.arange(len(R)), near.index]
    clear = (dist < 0.5 * spmkin.forward.NEAR_SINGULAR_DISTANCE) | \
        (dist > 5 * spmkin.forward.NEAR_SINGULAR_DISTANCE)
    assert clear.any()
    np.testing.assert_array_equal(res.status[clear], near.status[clear])


def test_jacobian_is_near_singular_where_fk_is_at_the_haptic_centre():
    from spmkin.jacobians import velocity_analysis
    R = HAPTIC.central_rotation(np.radians(50.0))
    res = velocity_analysis(HAPTIC, R)
    assert res.status == spmkin.Status.NEAR_SINGULAR and "1/cond(A)" in res.reason
    assert spmkin.forward_kinematics(HAPTIC, spmkin.inverse_kinematics(HAPTIC, R).theta1
                                     ).nearest(R).status == spmkin.Status.NEAR_SINGULAR


def test_twist_angle_and_yaw_unwrapper_refuse_non_rotations():
    from spmkin.unwrap import YawUnwrapper, twist_angle

    R = spmkin.rotation_from_euler(0.3, 0.2, 0.1)
    with pytest.raises(spmkin.NotARotationError):
        twist_angle(2.0 * R, [0, 0, 1])
    with pytest.raises(spmkin.NotARotationError):
        YawUnwrapper([0, 0, 1]).update(np.ones((3, 3)))
    with pytest.raises(spmkin.InputError, match="shape"):
        YawUnwrapper([0, 0, 1]).update(np.eye(2))
    # an unsolved sample (NaN) is NaN in a batch and in the unwrapper, which keeps its state
    out = twist_angle(np.stack([R, np.full((3, 3), np.nan)]), [0, 0, 1])
    assert np.isfinite(out[0]) and np.isnan(out[1])
    u = YawUnwrapper([0, 0, 1])
    assert np.isfinite(u.update(R)) and np.isnan(u.update(np.full((3, 3), np.nan)))
