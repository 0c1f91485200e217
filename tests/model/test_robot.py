import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from omni_gym.model.catalog import ROBOT_NAMES, robot_design
from omni_gym.model.robot import (
    MAX_LAYOUT_CONDITION,
    PAPER_WHEEL_DISTANCE_M,
    PAPER_WHEEL_RADIUS_M,
    OmniRobot,
    right_pinv,
)
from omni_gym.model.wheel import Wheel

SQRT3 = math.sqrt(3.0)


def test_paper_jacobians_equal_eqs_11_12() -> None:
    r = OmniRobot.paper()
    rho, b = PAPER_WHEEL_RADIUS_M, PAPER_WHEEL_DISTANCE_M
    np.testing.assert_allclose(r.J_w, -rho / (3 * b) * np.ones((1, 3)), atol=1e-15)
    np.testing.assert_allclose(
        r.J_lv, rho / 3 * np.array([[0.0, SQRT3, -SQRT3], [-2.0, 1.0, 1.0]]), atol=1e-15
    )


def test_paper_robot_values() -> None:
    r = OmniRobot.paper()
    np.testing.assert_array_equal(r.wheel_radii, [0.05, 0.05, 0.05])
    assert r.wheel_speed_limit_rad_s == 8.7
    assert r.n_wheels == 3
    angles = np.degrees(np.arctan2(r.wheel_positions[:, 1], r.wheel_positions[:, 0]))
    np.testing.assert_allclose(angles % 360.0, [0.0, 120.0, 240.0])
    np.testing.assert_allclose(np.hypot(*r.wheel_positions.T), 0.2)


def test_eq_13_linear_and_angular_jacobians_are_orthogonal() -> None:
    r = OmniRobot.paper()
    np.testing.assert_allclose(r.J_lv @ r.J_w.T, 0.0, atol=1e-15)
    # Hence the pseudo-inverse contributions do not interfere (Section IV-A).
    np.testing.assert_allclose(r.J_w @ r.J_lv_pinv, 0.0, atol=1e-12)
    np.testing.assert_allclose(r.J_lv @ r.J_w_pinv, 0.0, atol=1e-12)


def test_pseudo_inverses_are_right_inverses_eq_22() -> None:
    r = OmniRobot.paper()
    np.testing.assert_allclose(r.J_lv @ r.J_lv_pinv, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(r.J_w @ r.J_w_pinv, np.eye(1), atol=1e-12)
    jl = r.J_lv
    np.testing.assert_allclose(r.J_lv_pinv, jl.T @ np.linalg.inv(jl @ jl.T), atol=1e-12)


def test_positive_wheel_speeds_turn_clockwise() -> None:
    twist = OmniRobot.paper().forward_kinematics([1.0, 1.0, 1.0])
    assert twist[2] < 0.0
    np.testing.assert_allclose(twist[:2], 0.0, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(
    n=st.integers(3, 8),
    seed=st.integers(0, 2**31),
    twist=st.lists(st.floats(-5, 5), min_size=3, max_size=3),
)
def test_forward_after_inverse_kinematics_is_identity(
    n: int, seed: int, twist: list[float]
) -> None:
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0, 2 * math.pi, n))
    # Keep wheel directions spread so the geometry is well conditioned.
    angles = np.linspace(0, 2 * math.pi, n, endpoint=False) + rng.uniform(-0.2, 0.2, n)
    r = OmniRobot.circular(
        tuple(angles), 0.1 + rng.uniform(0, 0.3), 0.03 + rng.uniform(0, 0.1), 10.0
    )
    np.testing.assert_allclose(r.forward_kinematics(r.inverse_kinematics(twist)), twist, atol=1e-9)
    np.testing.assert_allclose(r.J @ r.IK, np.eye(3), atol=1e-9)


def test_kinematics_accept_a_batch_axis() -> None:
    r = OmniRobot.paper()
    twists = np.random.default_rng(0).normal(size=(7, 3))
    q = r.inverse_kinematics(twists)
    assert q.shape == (7, 3)
    np.testing.assert_allclose(r.forward_kinematics(q), twists, atol=1e-12)


def test_row_formula_matches_drive_directions() -> None:
    r = OmniRobot.paper()
    v, w = np.array([0.3, -0.2]), 0.7
    expected = (r.wheel_directions @ v - PAPER_WHEEL_DISTANCE_M * w) / PAPER_WHEEL_RADIUS_M
    np.testing.assert_allclose(r.inverse_kinematics([*v, w]), expected)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"wheel_angles_rad": (0.0, 1.0)}, "at least 3 wheels"),
        ({"wheel_angles_rad": (0.0, 0.0, 0.0)}, "rank-deficient"),
        ({"wheel_angles_rad": (0.0, float("nan"), 1.0)}, "finite"),
        ({"wheel_radius_m": 0.0}, "wheel_radius_m"),
        ({"wheel_distance_m": -0.2}, "wheel_distance_m"),
        ({"wheel_speed_limit_rad_s": float("inf")}, "wheel_speed_limit_rad_s"),
        ({"wheel_speed_limit_rad_s": -1.0}, "wheel_speed_limit_rad_s"),
    ],
)
def test_bad_parameters_raise_value_error(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        OmniRobot.circular(**kwargs)  # type: ignore[arg-type]


def paper_layout(radius_m: float) -> dict[str, object]:
    """The paper's three wheels as a layout mapping, every wheel of radius ``radius_m``."""
    return {
        "wheels": [
            {
                "position_m": [0.2 * math.cos(a), 0.2 * math.sin(a)],
                "drive_direction": [math.sin(a), -math.cos(a)],
                "radius_m": radius_m,
            }
            for a in (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
        ]
    }


def test_nearly_parallel_drive_directions_are_refused_as_a_nearly_singular_layout() -> None:
    """Three drive directions parallel to within 1e-9 rad passed the rank test and then failed
    in ``right_pinv``; the conditioning test refuses them first, with the condition number."""
    wheels = [
        Wheel((x, y), (math.cos(t), math.sin(t)), 0.05)
        for (x, y), t in (((0.0, 0.2), 0.0), ((0.0, 0.0), 1e-9), ((0.0, -0.2), -1e-9))
    ]
    with pytest.raises(
        ValueError,
        match=r"the wheel layout is \(nearly\) singular: .*condition number 1\.41421e\+09 "
        r"\(exceeds 1e\+06\)",
    ):
        OmniRobot(tuple(wheels))


def test_a_layout_of_1e_300_m_wheels_is_refused_as_nearly_singular() -> None:
    """Radii of 1e-300 m give a well-conditioned ``IK`` whose ``J Jᵀ`` underflows to zero; the
    layout mapping is refused by the range of its singular values, naming them."""
    with pytest.raises(
        ValueError,
        match=r"the wheel layout is \(nearly\) singular: its kinematics IK has singular values "
        r"\[1\.22\d*e\+300, .*outside \[1e-100, 1e\+100\]",
    ):
        robot_design(paper_layout(1e-300))


def test_a_wheel_whose_kinematics_row_overflows_is_refused_by_index() -> None:
    """A radius of 1e-320 m makes wheel 0's row infinite; the message names the wheel."""
    wheels = list(OmniRobot.paper().wheels)
    wheels[0] = Wheel(wheels[0].position_m, wheels[0].drive_direction, 1e-320)
    with pytest.raises(
        ValueError,
        match=r"the wheel layout is \(nearly\) singular: the kinematics rows of wheel\(s\) "
        r"\[0\] are not finite \(radius_m \[1e-320\] too small\)",
    ):
        OmniRobot(tuple(wheels))


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_every_catalog_robot_is_far_inside_the_conditioning_bound(name: str) -> None:
    """The catalog's robots construct, and their ``IK`` is well conditioned (below 10), also
    with the calibration scales at the ends of their range."""
    robot = robot_design(name).robot
    for r in (robot, robot.scaled(0.5, 2.0), robot.scaled(2.0, 0.5)):
        sv = np.linalg.svd(r.IK, compute_uv=False)
        assert sv[0] / sv[-1] < 10.0 < MAX_LAYOUT_CONDITION


def test_bad_kinematics_input_shapes_raise() -> None:
    r = OmniRobot.paper()
    with pytest.raises(ValueError, match="twist"):
        r.inverse_kinematics([1.0, 2.0])
    with pytest.raises(ValueError, match="wheel_speeds"):
        r.forward_kinematics([1.0, 2.0, 3.0, 4.0])


def test_right_pinv_rejects_bad_matrices() -> None:
    with pytest.raises(ValueError, match="rank deficient"):
        right_pinv([[1.0, 1.0], [2.0, 2.0]])
    with pytest.raises(ValueError, match="NaN"):
        right_pinv([[np.nan, 1.0]])
    with pytest.raises(ValueError, match="2-D"):
        right_pinv([1.0, 2.0])


def test_robot_jacobians_are_read_only() -> None:
    r = OmniRobot.paper()
    with pytest.raises(ValueError, match="read-only"):
        r.J_lv[0, 0] = 1.0
