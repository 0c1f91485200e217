"""The shared input checks of :mod:`omni_gym.validation`."""

import math
from typing import Any

import numpy as np
import pytest

from omni_gym.validation import check_positive, finite_vector, float_array


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, True, "2", None])
def test_check_positive_names_the_first_bad_value(bad: object) -> None:
    with pytest.raises(ValueError, match=r"^dt_s must be a finite positive number, got "):
        check_positive(duration_s=1.0, dt_s=bad, gain=-1.0)


def test_check_positive_accepts_python_and_numpy_reals() -> None:
    check_positive(a=1, b=0.5, c=np.float32(2.0), d=np.int64(3))


@pytest.mark.parametrize("value", [(True, 0.0), [0.5, np.bool_(False)], ("0.2", 0.1), (1j, 0.0)])
def test_finite_vector_refuses_a_value_that_is_not_a_real_number_among_numbers(value: Any) -> None:
    with pytest.raises(ValueError, match="offset must be 2 real numbers"):
        finite_vector(value, 2, "offset")


def test_finite_vector_takes_python_and_numpy_reals() -> None:
    assert finite_vector((1, np.float32(0.5)), 2, "offset") == [1.0, 0.5]
    assert finite_vector(np.array([2, 3]), 2, "offset") == [2.0, 3.0]


@pytest.mark.parametrize(
    "value",
    [[[True, 0.0]], ([0.5, 1.0], [np.bool_(False), 2.0]), [np.array([True, False]), [1.0, 2.0]]],
)
def test_float_array_refuses_a_bool_anywhere_in_nested_lists(value: Any) -> None:
    with pytest.raises(ValueError, match=r"^bounds must hold real numbers only \(no bools\)"):
        float_array(value, "bounds")


def test_float_array_takes_nested_lists_of_reals_and_arrays() -> None:
    got = float_array([[1, 2.5], (np.float32(0.5), np.int64(3))], "bounds")
    assert got.dtype == np.float64 and got.tolist() == [[1.0, 2.5], [0.5, 3.0]]
    assert float_array([np.array([1.0, 2.0]), np.array([3, 4])], "bounds").shape == (2, 2)
