"""omni_gym.sim.params: the paper-derived defaults and the validation of every field."""

from __future__ import annotations

import math
from typing import Any

import pytest

from omni_gym.sim.params import (
    PhysicsParams,
    motor_torque_limit_from_rating,
    wheel_inertia_from_parts,
)


def test_motor_torque_limit_is_derived_from_rating() -> None:
    tau = motor_torque_limit_from_rating(90.0, 24.0, 5.6)
    omega_nominal = 290.0 * 24.0 * 0.9 * 2 * math.pi / 60
    assert tau == pytest.approx(90.0 / omega_nominal * 5.6 * 0.9)
    assert 0.5 < tau < 1.0
    assert PhysicsParams().motor_torque_limit_nm == tau
    with pytest.raises(ValueError, match="gear_efficiency"):
        motor_torque_limit_from_rating(90.0, 24.0, 5.6, gear_efficiency=1.2)
    with pytest.raises(ValueError, match="power_w"):
        motor_torque_limit_from_rating(float("nan"), 24.0, 5.6)


def test_wheel_inertia_includes_reflected_rotor() -> None:
    j = wheel_inertia_from_parts(0.25, 0.05, 6.5e-6, 5.6)
    assert j == pytest.approx(0.5 * 0.25 * 0.05**2 + 6.5e-6 * 5.6**2)
    assert PhysicsParams().wheel_inertia_kg_m2 == j
    with pytest.raises(ValueError, match="rotor_inertia_kg_m2"):
        wheel_inertia_from_parts(rotor_inertia_kg_m2=-1.0)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mass_kg", 0.0),
        ("mass_kg", -8.0),
        ("mass_kg", float("nan")),
        ("chassis_radius_m", float("inf")),
        ("wheel_inertia_kg_m2", 0.0),
        ("motor_torque_limit_nm", -1.0),
        ("speed_loop_kp", 0.0),
        ("speed_loop_ki", -0.1),
        ("friction_coefficient", 0.0),
        ("roller_damping_n_s_m", -1.0),
        ("gravity_m_s2", float("nan")),
        ("arena_half_size_m", 0.2),
        ("control_period_s", 0.0),
        ("substeps", 0),
        ("substeps", 2.5),
        ("substeps", True),
        ("mass_kg", "8"),
    ],
)
def test_invalid_params_raise_naming_the_field(field: str, value: Any) -> None:
    with pytest.raises(ValueError, match=field):
        PhysicsParams(**{field: value})


def test_substeps_longer_than_the_contact_allows_are_refused() -> None:
    with pytest.raises(ValueError, match=r"exceeds 0.01 s.*use substeps >= 50"):
        PhysicsParams(control_period_s=0.5, substeps=1)
    assert PhysicsParams(control_period_s=0.5, substeps=50).substep_s == pytest.approx(0.01)
