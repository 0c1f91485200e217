"""The shared input checks of :mod:`omni_gym.validation`."""

import math

import numpy as np
import pytest

from omni_gym.validation import check_positive


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, True, "2", None])
def test_check_positive_names_the_first_bad_value(bad: object) -> None:
    with pytest.raises(ValueError, match=r"^dt_s must be a finite positive number, got "):
        check_positive(duration_s=1.0, dt_s=bad, gain=-1.0)


def test_check_positive_accepts_python_and_numpy_reals() -> None:
    check_positive(a=1, b=0.5, c=np.float32(2.0), d=np.int64(3))
