"""The named robots against closed forms, and layouts given as mappings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_gym.model.catalog import MECANUM4_HALF_LENGTH_M as HALF_LENGTH_M
from omni_gym.model.catalog import MECANUM4_HALF_TRACK_M as HALF_TRACK_M
from omni_gym.model.catalog import ROBOT_NAMES, robot_design
from omni_gym.model.robot import OmniRobot
from omni_gym.model.wheel import Wheel


def test_the_named_robots() -> None:
    assert ROBOT_NAMES == ("paper3", "omni4", "mecanum4")
    assert [robot_design(n).robot.n_wheels for n in ROBOT_NAMES] == [3, 4, 4]


def test_paper3_is_the_papers_robot_eqs_11_to_13() -> None:
    r = robot_design("paper3").robot
    rho, b = 0.05, 0.2
    np.testing.assert_allclose(r.J_w, -rho / (3 * b) * np.ones((1, 3)), atol=1e-15)
    s3 = math.sqrt(3.0)
    np.testing.assert_allclose(
        r.J_lv, rho / 3 * np.array([[0.0, s3, -s3], [-2.0, 1.0, 1.0]]), atol=1e-15
    )
    np.testing.assert_allclose(r.J_lv @ r.J_w.T, 0.0, atol=1e-15)  # eq. (13)
    assert r.wheel_speed_limit_rad_s == 8.7
    assert robot_design("paper3").physics == {}


def test_mecanum4_follows_the_standard_mecanum_relation() -> None:
    """ω_i = (v_x ∓ v_y ∓ (l_x + l_y) ω) / ρ, wheels FL, FR, RL, RR (catalog docstring)."""
    r = robot_design("mecanum4").robot
    k = HALF_LENGTH_M + HALF_TRACK_M
    rho = 0.05
    rng = np.random.default_rng(0)
    for vx, vy, w in rng.uniform(-1, 1, (20, 3)):
        expected = (
            np.array([vx - vy - k * w, vx + vy + k * w, vx + vy - k * w, vx - vy + k * w]) / rho
        )
        np.testing.assert_allclose(r.inverse_kinematics([vx, vy, w]), expected, rtol=1e-12)
    np.testing.assert_allclose(r.wheel_positions, [[0.235, 0.15], [0.235, -0.15],
                                                   [-0.235, 0.15], [-0.235, -0.15]])  # fmt: skip
    np.testing.assert_allclose(np.abs(r.constrained_directions), math.sqrt(0.5))


def test_omni4_is_an_x_of_four_omni_wheels() -> None:
    r = robot_design("omni4").robot
    angles = np.degrees(np.arctan2(r.wheel_positions[:, 1], r.wheel_positions[:, 0])) % 360
    np.testing.assert_allclose(angles, [45.0, 135.0, 225.0, 315.0])
    # Omni wheels: traction along the drive direction, ρ q̇_i = d_i·v − b ω.
    np.testing.assert_array_equal(r.constrained_directions, r.wheel_directions)
    v, w = np.array([0.3, -0.2]), 0.7
    np.testing.assert_allclose(
        r.inverse_kinematics([*v, w]), (r.wheel_directions @ v - 0.2 * w) / 0.05, rtol=1e-12
    )


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_inverse_and_forward_kinematics_are_inverse(name: str) -> None:
    r = robot_design(name).robot
    twist = np.array([0.2, -0.1, 0.6])
    np.testing.assert_allclose(r.forward_kinematics(r.inverse_kinematics(twist)), twist, atol=1e-12)
    np.testing.assert_allclose(r.J @ r.IK, np.eye(3), atol=1e-12)


def test_a_mapping_builds_the_layout_it_describes() -> None:
    spec = {
        "wheels": [
            {"position_m": [0.2, 0.1], "drive_direction": [1, 0], "radius_m": 0.04,
             "roller_angle_deg": -45},
            {"position_m": [0.2, -0.1], "drive_direction": [1, 0], "radius_m": 0.04,
             "roller_angle_deg": 45},
            {"position_m": [-0.2, 0.1], "drive_direction": [1, 0], "radius_m": 0.04,
             "roller_angle_deg": 45},
            {"position_m": [-0.2, -0.1], "drive_direction": [1, 0], "radius_m": 0.04,
             "roller_angle_deg": -45},
        ],
        "wheel_speed_limit_rad_s": 10.0,
        "chassis_box_m": [0.25, 0.15],
        "name": "small_mecanum",
    }  # fmt: skip
    d = robot_design(spec)
    assert d.name == "small_mecanum" and d.physics == {"chassis_box_m": [0.25, 0.15]}
    assert d.robot.wheel_speed_limit_rad_s == 10.0
    np.testing.assert_allclose(d.robot.IK[0], np.array([1.0, -1.0, -0.3]) / 0.04, rtol=1e-12)


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("mecanum", "unknown robot 'mecanum'; valid robots: paper3, omni4, mecanum4"),
        (3, "robot must be a name or a mapping"),
        ({"wheels": "abc"}, "robot 'wheels' must be a non-empty list"),
        ({"wheels": [1, 2, 3]}, "robot wheel 0 must be a mapping"),
        ({"wheels": [{"radius": 1}]}, "unknown robot wheel 0 key 'radius'"),
        (
            {"wheels": [{"position_m": [0, 0], "drive_direction": [1, 0], "radius_m": -1}] * 3},
            "robot wheel 0: wheel radius_m must be positive",
        ),
        (
            {
                "wheels": [
                    {
                        "position_m": [0, 0],
                        "drive_direction": [1, 0],
                        "radius_m": 0.05,
                        "roller_angle_deg": 0,
                    }
                ]
                * 3
            },
            "within 1° of the axle",
        ),
        (
            {"wheels": [{"position_m": [0.1, 0], "drive_direction": [0, 1], "radius_m": 0.05}] * 4},
            "cannot produce every body twist",
        ),
        (
            {"wheels": [], "chassis_radius_m": 0.3, "chassis_box_m": [0.2, 0.2]},
            "robot 'wheels' must be a non-empty list",
        ),
    ],
)
def test_bad_layouts_are_refused_naming_the_problem(spec: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        robot_design(spec)  # type: ignore[arg-type]


def test_wheel_directions_follow_the_roller_angle() -> None:
    omni = Wheel((0.2, 0.0), (0.0, -1.0), 0.05)
    assert omni.constrained_direction == (0.0, -1.0)  # exactly the drive direction
    assert omni.free_direction == (1.0, 0.0) and omni.free_moment_arm_m == 0.0
    assert omni.rim_factor_m == 0.05
    mec = Wheel((0.2, 0.1), (1.0, 0.0), 0.05, math.pi / 4)
    np.testing.assert_allclose(mec.constrained_direction, (math.sqrt(0.5), math.sqrt(0.5)))
    assert mec.rim_factor_m == pytest.approx(0.05 * math.sqrt(0.5))
    with pytest.raises(ValueError, match="unit vector"):
        Wheel((0.0, 0.0), (1.0, 1.0), 0.05)


def test_a_robot_needs_wheels() -> None:
    with pytest.raises(ValueError, match="wheels must be a sequence of Wheel"):
        OmniRobot((1, 2, 3))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least 3 wheels"):
        OmniRobot((Wheel((0.1, 0.0), (0.0, 1.0), 0.05),) * 2)


def test_a_layout_refuses_a_string_roller_angle() -> None:
    wheels = [
        {
            "position_m": [0.2 * math.cos(a), 0.2 * math.sin(a)],
            "drive_direction": [-math.sin(a), math.cos(a)],
            "radius_m": 0.05,
            "roller_angle_deg": "45",
        }
        for a in (0.0, 2.1, 4.2)
    ]
    with pytest.raises(ValueError, match="roller_angle_deg must be a finite number, got '45'"):
        robot_design({"wheels": wheels})
