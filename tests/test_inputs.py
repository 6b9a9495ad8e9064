"""Bad inputs at the library boundary: every public function raises a typed spmkin error
(a SpmkinError subclass) whose message names the offending argument (and, in a batch, the
index), never a bare numpy/scipy/numba exception or a silent NaN."""

import re

import numpy as np
import pytest

import spmkin
from spmkin import SpmkinError
from spmkin.jacobians import velocity_analysis

HAPTIC = spmkin.Design.preset("haptic")
R_OK = HAPTIC.central_rotation(0.5)
T1_OK = spmkin.inverse_kinematics(HAPTIC, R_OK).theta1


def _obj(*items):
    a = np.empty(len(items), dtype=object)
    a[:] = items
    return a


#: hostile values for an argument of rotations (..., 3, 3), with the index the message names
HOSTILE_ROTATIONS = {
    "string": "identity",
    "list of strings": [["a", "b", "c"]] * 3,
    "None": None,
    "complex": np.eye(3) * (1 + 1j),
    "object array with a string": np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
                                            [0.0, 0.0, "x"]], dtype=object),
    "boolean": np.eye(3, dtype=bool),
    "ragged": [[1.0, 0.0, 0.0], [0.0, 1.0], [0.0, 0.0, 1.0]],
    "nan": np.where(np.eye(3) > 0, np.nan, 0.0),
    "inf in a batch": np.stack([np.eye(3), np.full((3, 3), np.inf)]),
    "not a rotation": 2.0 * np.eye(3),
    "reflection in a batch": np.stack([np.eye(3), np.diag([1.0, 1.0, -1.0])]),
    "wrong shape": np.eye(2),
    "scalar": 1.0,
}

#: hostile values for actuated angles (..., 3)
HOSTILE_ACTUATED = {
    "string": "0.1, 0.2, 0.3",
    "list of strings": ["0.1", "0.2", "0.3"],
    "None": None,
    "complex": np.array([0.1, 0.2j, 0.3]),
    "object array with a string": _obj(0.1, "x", 0.3),
    "object array with None": _obj(0.1, None, 0.3),
    "boolean": [True, False, True],
    "ragged": [[0.1, 0.2, 0.3], [0.1, 0.2]],
    "nan": [0.1, np.nan, 0.3],
    "inf in a batch": [[0.1, 0.2, 0.3], [0.1, 0.2, np.inf]],
    "wrong shape": [0.1, 0.2],
    "scalar": 0.1,
}

#: cases where the message must also name the batch index
INDEXED = {"inf in a batch": r"\(1, [0-2]\)|\(1, 2\)|\(1, [0-2], [0-2]\)",
           "reflection in a batch": r"\(1,\)"}


def _named(name: str) -> str:
    return rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])"


def check_raises(call, name, case):
    with pytest.raises(SpmkinError) as info:
        call()
    msg = str(info.value)
    assert re.search(_named(name), msg), f"message does not name {name!r}: {msg}"
    if case in INDEXED:
        assert re.search(INDEXED[case], msg), f"message does not name the index: {msg}"


#: (label, function of the hostile rotation, argument name); owned here or passing already
ROTATION_CALLS = [
    ("inverse_kinematics", lambda R: spmkin.inverse_kinematics(HAPTIC, R), "R"),
    ("jacobian", lambda R: spmkin.jacobian(HAPTIC, R), "R"),
    ("dexterity", lambda R: spmkin.dexterity(HAPTIC, R), "R"),
    ("parallel_dexterity", lambda R: spmkin.parallel_dexterity(HAPTIC, R), "R"),
    ("serial_measure", lambda R: spmkin.serial_measure(HAPTIC, R), "R"),
    ("velocity_matrices", lambda R: spmkin.velocity_matrices(HAPTIC, R), "R"),
    ("joint_axes", lambda R: spmkin.joint_axes(HAPTIC, R), "R"),
    ("velocity_analysis", lambda R: velocity_analysis(HAPTIC, R), "R"),
    ("euler_from_rotation", spmkin.euler_from_rotation, "R"),
    ("quaternion_from_rotation", spmkin.quaternion_from_rotation, "R"),
    ("FKSolution.nearest",
     lambda R: spmkin.forward_kinematics(HAPTIC, T1_OK).nearest(R), "R_ref"),
    ("crb", lambda R: spmkin.crb(HAPTIC, R, spmkin.ACTUATED, 1e-3), "R"),
]

#: geodesic_angle checks its arguments like every other function taking rotations (a matrix
#: NaN in all nine entries, an unsolved sample, gives NaN; the "nan" case is partly NaN)
GEODESIC_CASES = list(HOSTILE_ROTATIONS)

ACTUATED_CALLS = [
    ("forward_kinematics", lambda t: spmkin.forward_kinematics(HAPTIC, t), "theta1"),
    ("eliminant", lambda t: spmkin.eliminant(HAPTIC, t), "theta1"),
    ("jacobian", lambda t: spmkin.jacobian(HAPTIC, R_OK, t), "theta1"),
    ("dexterity", lambda t: spmkin.dexterity(HAPTIC, R_OK, t), "theta1"),
    ("parallel_dexterity", lambda t: spmkin.parallel_dexterity(HAPTIC, R_OK, t), "theta1"),
    ("serial_measure", lambda t: spmkin.serial_measure(HAPTIC, R_OK, t), "theta1"),
    ("velocity_matrices", lambda t: spmkin.velocity_matrices(HAPTIC, R_OK, t), "theta1"),
    ("joint_axes", lambda t: spmkin.joint_axes(HAPTIC, R_OK, t), "theta1"),
    ("forward_kinematics_redundant",
     lambda t: spmkin.forward_kinematics_redundant(HAPTIC, t, "theta2A", 0.1), "theta1"),
]

#: cases a function does not check yet: none left (xfail(strict=True) would list them here)
_NOT_OURS: set[tuple[str, str]] = set()


#: theta1=None is valid for the Jacobian family (the inverse kinematics supplies it)
_DEFAULTED = {"jacobian", "dexterity", "parallel_dexterity", "serial_measure",
              "velocity_matrices", "joint_axes"}


def _params(calls, cases):
    out = []
    for label, fn, name in calls:
        for case in cases:
            if case == "None" and label in _DEFAULTED and name == "theta1":
                continue
            marks = ()
            if (label, case) in _NOT_OURS:
                marks = pytest.mark.xfail(strict=True,
                                          reason=f"{label} does not check this case yet")
            out.append(pytest.param(fn, name, case, id=f"{label}-{case}", marks=marks))
    return out


#: hostile values for one reading of fusion.estimate (a batch of 3 samples)
HOSTILE_READING = {k: v for k, v in HOSTILE_ACTUATED.items()
                   if k not in ("wrong shape", "scalar", "inf in a batch", "ragged")}
HOSTILE_READING["ragged"] = [[0.1, 0.2], [0.3], [0.4]]


def _estimate_with(value):
    readings = {s: np.full(3, float(T1_OK[i])) for i, s in enumerate(spmkin.ACTUATED)}
    readings["theta1B"] = value
    return spmkin.estimate(HAPTIC, readings, 1e-3)


ESTIMATE_CALLS = [("estimate", _estimate_with, "theta1B")]


@pytest.mark.parametrize(("fn", "name", "case"), _params(ESTIMATE_CALLS, HOSTILE_READING))
def test_hostile_readings_raise_a_typed_error_naming_the_sensor(fn, name, case):
    check_raises(lambda: fn(HOSTILE_READING[case]), name, case)


@pytest.mark.parametrize(("fn", "name", "case"), _params(ROTATION_CALLS, HOSTILE_ROTATIONS))
def test_hostile_rotations_raise_a_typed_error_naming_the_argument(fn, name, case):
    check_raises(lambda: fn(HOSTILE_ROTATIONS[case]), name, case)


@pytest.mark.parametrize(("fn", "name", "case"), _params(ACTUATED_CALLS, HOSTILE_ACTUATED))
def test_hostile_actuated_angles_raise_a_typed_error_naming_the_argument(fn, name, case):
    check_raises(lambda: fn(HOSTILE_ACTUATED[case]), name, case)


@pytest.mark.parametrize("case", GEODESIC_CASES)
@pytest.mark.parametrize("which", ["R1", "R2"])
def test_geodesic_angle_names_its_bad_argument(case, which):
    args = {"R1": np.eye(3), "R2": np.eye(3), which: HOSTILE_ROTATIONS[case]}
    check_raises(lambda: spmkin.geodesic_angle(args["R1"], args["R2"]), which, case)


@pytest.mark.parametrize("case", ["string", "list of strings", "None", "complex",
                                  "object array with a string", "object array with None",
                                  "boolean", "ragged", "nan"])
@pytest.mark.parametrize("which", ["psi", "theta", "phi"])
def test_rotation_from_euler_names_its_bad_argument(case, which):
    value = HOSTILE_ACTUATED[case]
    if case == "ragged":
        value = [[0.1, 0.2], [0.3]]
    args = {"psi": 0.1, "theta": 0.2, "phi": 0.3, which: value}
    check_raises(lambda: spmkin.rotation_from_euler(args["psi"], args["theta"], args["phi"]),
                 which, case)


@pytest.mark.parametrize("case", ["string", "None", "complex", "object array with a string",
                                  "nan", "wrong shape", "scalar"])
def test_rotation_from_rotvec_names_its_bad_argument(case):
    check_raises(lambda: spmkin.rotation_from_rotvec(HOSTILE_ACTUATED[case]), "rotvec", case)


def test_mismatched_batch_shapes():
    R = np.broadcast_to(R_OK, (4, 3, 3))
    t1 = np.broadcast_to(T1_OK, (3, 3))
    for fn in (spmkin.jacobian, spmkin.dexterity, spmkin.parallel_dexterity,
               spmkin.serial_measure, spmkin.velocity_matrices, spmkin.joint_axes):
        check_raises(lambda fn=fn: fn(HAPTIC, R, t1), "theta1", "mismatched")
    check_raises(lambda: spmkin.geodesic_angle(R, np.broadcast_to(np.eye(3), (3, 3, 3))),
                 "R2", "mismatched")
    check_raises(lambda: spmkin.rotation_from_euler([0.1, 0.2], [0.1, 0.2, 0.3], 0.0),
                 "theta", "mismatched")
    sol = spmkin.forward_kinematics(HAPTIC, np.broadcast_to(T1_OK, (2, 3)))
    check_raises(lambda: sol.nearest(np.broadcast_to(R_OK, (3, 3, 3))), "R_ref", "mismatched")


@pytest.mark.parametrize("tol", [0.0, -1.0, np.nan, "small", None, [1e-12, 1e-12]])
def test_forward_kinematics_tolerance_is_checked(tol):
    check_raises(lambda: spmkin.forward_kinematics(HAPTIC, T1_OK, tol=tol), "tol", "tol")


@pytest.mark.parametrize("design", [None, "haptic", 3.0])
def test_design_must_be_a_design(design):
    for fn in (lambda: spmkin.forward_kinematics(design, T1_OK),
               lambda: spmkin.dexterity(design, R_OK)):
        check_raises(fn, "design", "design")


def test_valid_inputs_in_other_forms_are_accepted():
    """Lists, ints, object arrays of floats and 0-d arrays are real numbers: accepted."""
    t_list = [float(x) for x in T1_OK]
    a = spmkin.forward_kinematics(HAPTIC, t_list)
    b = spmkin.forward_kinematics(HAPTIC, _obj(*t_list))
    np.testing.assert_array_equal(a.R, b.R)
    assert spmkin.forward_kinematics(HAPTIC, [0, 0, 0]).R.shape == (8, 3, 3)
    assert spmkin.geodesic_angle(np.eye(3).tolist(), np.eye(3, dtype=int)) == 0.0
    assert np.isnan(spmkin.geodesic_angle(np.full((3, 3), np.nan), np.eye(3)))
    np.testing.assert_allclose(spmkin.rotation_from_euler(np.float32(0.0), 0, np.array(0.0)),
                               np.eye(3))
