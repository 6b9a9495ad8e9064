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
