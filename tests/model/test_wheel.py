"""A wheel's numeric fields: real numbers only, each refused by name."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from omni_gym.model.wheel import OMNI_ROLLER_ANGLE_RAD, Wheel

POSITION, DRIVE, RADIUS = (0.2, 0.0), (0.0, 1.0), 0.05


@pytest.mark.parametrize("bad", ["45", True, np.bool_(True), 1 + 0j, None, float("nan"), [45]])
def test_from_degrees_refuses_a_roller_angle_that_is_not_a_real_number(bad: Any) -> None:
    with pytest.raises(ValueError, match="wheel roller_angle_deg must be a finite number, got"):
        Wheel.from_degrees(POSITION, DRIVE, RADIUS, bad)


def test_from_degrees_is_the_wheel_of_the_angle_in_radians() -> None:
    assert Wheel.from_degrees(POSITION, DRIVE, RADIUS).roller_angle_rad == OMNI_ROLLER_ANGLE_RAD
    for deg in (45, -45.0, np.float32(30.0), np.int64(60)):
        wheel = Wheel.from_degrees(POSITION, DRIVE, RADIUS, deg)
        assert wheel == Wheel(POSITION, DRIVE, RADIUS, math.radians(float(deg)))


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("position_m", (True, 0.0), r"wheel position_m must be 2 real numbers, got \(True, 0.0\)"),
        ("drive_direction", (np.bool_(True), 0), "wheel drive_direction must be 2 real numbers"),
        ("position_m", ("0.2", 0.0), "wheel position_m must be 2 real numbers"),
        ("radius_m", "0.05", "wheel radius_m must be a finite number, got '0.05'"),
        ("radius_m", True, "wheel radius_m must be a finite number, got True"),
        ("roller_angle_rad", "1.0", "wheel roller_angle_rad must be a finite number, got '1.0'"),
    ],
)
def test_wheel_refuses_non_real_fields_by_name(field: str, value: Any, match: str) -> None:
    kwargs: dict[str, Any] = {"position_m": POSITION, "drive_direction": DRIVE, "radius_m": RADIUS}
    with pytest.raises(ValueError, match=match):
        Wheel(**{**kwargs, field: value})
