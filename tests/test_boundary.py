"""The boundary module: every public check, its message style and the names it gives."""

import numpy as np
import pytest

from spmkin import boundary
from spmkin.errors import InputError


@pytest.mark.parametrize("value,message", [
    (None, "Expected x as real numbers, got None"),
    ("1.0", "Expected x as real numbers, got a string '1.0'"),
    ([1.0, True], "Expected x as real numbers, got a boolean True at index (1,)"),
    ([[1.0, 2.0], [3.0, 1j]], "Expected x as real numbers, got a complex number"),
    ([[1.0, 2.0], [3.0, None]], "Expected x as real numbers, got None at index (1, 1)"),
    ([[1.0, 2.0], (3.0, False)], "Expected x as real numbers, got a boolean False at index "
                                 "(1, 1)"),
    ([[1.0], [1.0, 2.0]], "Expected x as an array of real numbers with one shape"),
    ([1.0, 10**400], "Expected x as real numbers within the range of a float, got an integer "
                     "of 401 digits at index (1,)"),
])
def test_as_real_array_refuses_with_the_argument_and_index(value, message):
    with pytest.raises(InputError) as info:
        boundary.as_real_array(value, "x")
    assert str(info.value).startswith(message)


def test_as_real_array_accepts_real_numbers():
    np.testing.assert_array_equal(boundary.as_real_array([1, np.float32(0.5)], "x"), [1.0, 0.5])
    a = np.arange(3.0)
    assert boundary.as_real_array(a, "x") is a  # no copy of a float array
    assert boundary.as_real_array(np.int8(3), "x").dtype == float


def test_require_finite_names_the_first_bad_index():
    boundary.require_finite(np.zeros((2, 2)), "a")
    with pytest.raises(InputError, match=r"Expected a finite, got -inf at index \(1, 0\)"):
        boundary.require_finite(np.array([[0.0, 1.0], [-np.inf, np.nan]]), "a")


@pytest.mark.parametrize("value,message", [
    (0.0, "Expected tol as a positive finite number, got 0.0"),
    (np.inf, "Expected tol as a positive finite number, got inf"),
    ([1.0, 2.0], "Expected tol as one number, got shape (2,)"),
    (True, "Expected tol as real numbers, got a boolean True"),
])
def test_as_positive(value, message):
    with pytest.raises(InputError) as info:
        boundary.as_positive(value, "tol")
    assert str(info.value) == message
    assert boundary.as_positive(2, "tol") == 2.0


def test_the_pieces():
    assert boundary.index_text((np.int64(1), 2)) == "(1, 2)"
    assert boundary.describe(b"x") == "a string b'x'"
    assert not boundary.is_real_number(None) and boundary.is_real_number(np.float32(1))


# --- the boundary over every public function (issue 19, item 1) ---------------------------
#
# Every callable of ``spmkin.__all__`` that takes one of the checked arguments is called with
# valid values for all its other arguments and one bad value for that argument; each call must
# raise an spmkin InputError whose message starts with "Expected" and names the argument. The
# list is built by introspection: a new public function that takes ``sigma``, ``working_mode``,
# ``sensors``, ``sensor``, ``R``, ``theta1`` or ``theta`` is walked too, and one whose other
# arguments have no valid value below fails ``test_every_public_function_is_walked``.

import inspect  # noqa: E402
import math  # noqa: E402

import spmkin  # noqa: E402
from spmkin.results import Verdict  # noqa: E402

HAPTIC = spmkin.Design.preset("haptic")
_R = HAPTIC.central_rotation(0.5)
_IK = spmkin.inverse_kinematics(HAPTIC, _R)
S4 = spmkin.ACTUATED + ("theta3A",)

#: A valid value of every argument a public function may require (by name).
VALID = {
    "design": HAPTIC, "R": _R, "R1": _R, "R2": _R, "theta1": _IK.theta1, "theta": 0.3,
    "sensors": S4, "sensor": "theta3A", "sigma": 1e-3, "working_mode": (-1, -1, -1),
    "readings": {s: float(_IK.joints[spmkin.ALL_SENSORS.index(s)]) for s in S4},
    "value": float(_IK.theta3[0]), "name": "theta3A", "z": 0.1, "omega": np.zeros(3),
    "dtheta1": np.zeros(3), "tau_platform": np.zeros(3), "tau_motor": np.zeros(3),
    "mass": 1.0, "com": (0.0, 0.0, 0.1), "limits": (1.0, 1.0, 1.0), "psi": 0.1, "phi": 0.2,
    "previous": _IK.theta1, "q": (1.0, 0.0, 0.0, 0.0), "roll": 0.1, "pitch": 0.2,
    "yaw": 0.3, "rotvec": (0.0, 0.0, 0.1), "angle": 0.1, "row": None, "cutoff": 10.0,
}

_ANGLES = [True, "x", None, math.nan, math.inf, [0.0, math.nan, 0.0]]
#: The bad values of each checked argument.
BAD = {
    "sigma": [True, "x", None, math.nan, math.inf, -1.0, 0, 1e300, [1e-3, 1e-3], 1j,
              {"theta1A": 1e-3}, {"theta9Z": 1e-3}],
    "working_mode": [True, "x", (True, True, True), (1, 0, 1), (2, 1, 1), (1, math.nan, 1),
                     (1, 1), np.ones(3, bool)],
    "sensors": ["theta1A", None, True, 3, ("theta1A", "theta1A", "theta1B", "theta3A"),
                ("theta1A", "theta1B", "theta9A"), (1, 2, 3), HAPTIC],
    "sensor": [True, None, "x", "theta1A", 5, HAPTIC],
    "R": [True, "x", None, math.nan, -1, 0, 1e300 * np.eye(3), np.full((3, 3), math.nan),
          np.full((3, 3), math.inf), np.eye(2), 2.0 * np.eye(3), np.zeros((3, 3))],
    "theta1": _ANGLES + [-1, 0, [0.0, 0.0], [[0.0, 0.0, 0.0], [0.0, 0.0]]],
    "theta": _ANGLES,
}

#: Public names that take a checked argument but are not entry points.
NOT_WALKED = {
    "Design": "design/ owns its checks (issue 19 item 4); see test_design_refuses_the_same_"
              "working_modes",
    "calibrate": "calibration/ owns its checks (issue 19 item 4)",
}


def _entry_points():
    out = []
    for name in spmkin.__all__:
        obj = getattr(spmkin, name)
        if not callable(obj) or inspect.ismodule(obj):
            continue
        if isinstance(obj, type) and (issubclass(obj, (BaseException, Verdict))
                                      or name in ("Status", "Calibration", "Estimate")):
            continue  # errors, results: made by spmkin, not called with user input
        try:
            params = inspect.signature(obj).parameters
        except (TypeError, ValueError):  # pragma: no cover - builtins
            continue
        if any(p in BAD for p in params):
            out.append((name, obj, params))
    return out


#: Functions whose angles may be NaN (unknown) by contract: only non-numbers are refused.
NAN_IS_UNKNOWN = {"nearest_turn", "unwrap_turns"}


def _applies(name: str, params, arg: str, bad) -> bool:
    if bad is None and params[arg].default is None:
        return False  # None is the documented default (jacobians' theta1: solved for)
    return not (name in NAN_IS_UNKNOWN and not isinstance(bad, str | bool | type(None)))


ENTRY = _entry_points()
CASES = [(name, arg, i) for name, _obj, params in ENTRY if name not in NOT_WALKED
         for arg in params if arg in BAD for i in range(len(BAD[arg]))
         if _applies(name, params, arg, BAD[arg][i])]


def test_every_public_function_is_walked():
    names = {name for name, _obj, _p in ENTRY}
    for must in ("estimate", "crb", "Tracker", "forward_kinematics_redundant",
                 "inverse_kinematics", "forward_kinematics", "ContinuousIK", "reachable"):
        assert must in names
    for name, _obj, params in ENTRY:
        missing = [p for p, v in params.items() if v.default is inspect.Parameter.empty
                   and v.kind not in (v.VAR_POSITIONAL, v.VAR_KEYWORD) and p not in VALID]
        assert not missing, f"add a valid value of {missing} for {name} to VALID"
    assert len(CASES) > 150


def _call(obj, params, arg, bad):
    kwargs = {p: (bad if p == arg else VALID[p]) for p, v in params.items()
              if p == arg or v.default is inspect.Parameter.empty}
    if arg == "sensors" and "readings" in params and "readings" in kwargs:
        pass  # readings keyed by the valid sensors: the bad sensors are what is refused
    return obj(**kwargs)


@pytest.mark.parametrize("name,arg,i", CASES, ids=[f"{n}-{a}-{i}" for n, a, i in CASES])
def test_bad_value_is_refused_naming_the_argument(name, arg, i):
    obj = getattr(spmkin, name)
    params = inspect.signature(obj).parameters
    bad = BAD[arg][i]
    with pytest.raises(InputError) as info:
        _call(obj, params, arg, bad)
    text = str(info.value)
    assert text.startswith("Expected"), text
    assert arg in text, text


@pytest.mark.parametrize("name", sorted({n for n, _a, _i in CASES}))
def test_the_valid_values_pass(name):
    obj = getattr(spmkin, name)
    params = inspect.signature(obj).parameters
    _call(obj, params, None, None)


@pytest.mark.parametrize("mode", BAD["working_mode"])
def test_design_refuses_the_same_working_modes(mode):
    """Design and the solvers agree on what a working mode is (booleans refused by both)."""
    with pytest.raises(spmkin.SpmkinError):
        spmkin.Design(*np.radians([50, 105, 54.7356]), working_mode=mode)


def test_the_solvers_agree_on_sigma():
    """One sigma parser: the estimator, the closed form, the bound, the tracker and the stream
    solver accept and refuse the same values (sigma=True was accepted by some)."""
    from spmkin.stream.solver import StreamSolver

    calls = [lambda s: spmkin.estimate(HAPTIC, VALID["readings"], s),
             lambda s: spmkin.forward_kinematics_redundant(HAPTIC, _IK.theta1, "theta3A",
                                                           VALID["value"], sigma=s),
             lambda s: spmkin.crb(HAPTIC, _R, S4, s),
             lambda s: spmkin.Tracker(HAPTIC, S4, s),
             lambda s: StreamSolver(HAPTIC, S4, s)]
    for call in calls:
        call(1e-3)
        call(np.float64(1e-3))
        call(boundary.MAX_SIGMA)
        for bad in (True, "x", None, math.nan, 0.0, -1.0, 2 * math.pi, 1e-13):
            with pytest.raises(InputError, match="^Expected sigma"):
                call(bad)


def test_one_meaning_of_the_sigma_range():
    from spmkin import redundant
    from spmkin.fusion import bound

    assert bound.MIN_SIGMA is boundary.MIN_SIGMA and bound.MAX_SIGMA is boundary.MAX_SIGMA
    assert boundary.MAX_SIGMA == math.pi and boundary.MIN_SIGMA == 1e-12
    assert not hasattr(redundant, "MAX_SIGMA")  # the verdict limit has its own name
    assert redundant.MAX_PROPAGATED_SIGMA == math.radians(1.0)


def test_as_sigma_forms():
    assert boundary.as_sigma([1e-3, 2e-3], ("theta1A", "theta2A")).tolist() == [1e-3, 2e-3]
    assert boundary.as_sigma(np.float32(1e-3), ("theta1A",)).dtype == float
    with pytest.raises(InputError, match=r"^Expected sigma\[1\] in \[1e-12, pi\] rad"):
        boundary.as_sigma([1e-3, True], ("theta1A", "theta2A"))
    with pytest.raises(spmkin.UnknownSensorError, match=r"only, got \['theta9Z'\] too"):
        boundary.as_sigma({"theta1A": 1e-3, "theta9Z": 1e-3}, ("theta1A",))


def test_working_mode_is_one_rule_for_design_and_inverse_kinematics():
    R = HAPTIC.central_rotation(0.5)
    for mode in ((True, True, True), (1, 0, 1), (2, 1, 1), np.ones(3, bool)):
        with pytest.raises(InputError, match="^Expected working_mode"):
            spmkin.inverse_kinematics(HAPTIC, R, working_mode=mode)
    np.testing.assert_array_equal(
        spmkin.inverse_kinematics(HAPTIC, R, working_mode=(-1.0, -1, -1)).theta1, _IK.theta1)
    assert boundary.working_mode_tuple((1.0, -1, 1)) == (1, -1, 1)


def test_unknown_sensor_is_an_input_error_and_a_key_error():
    with pytest.raises(spmkin.UnknownSensorError) as info:
        spmkin.sensors.parse_sensor("theta4A", "sensor")
    assert isinstance(info.value, InputError) and isinstance(info.value, KeyError)
    assert str(info.value).startswith("Expected sensor as a sensor name")
