"""Every named robot in the physics: fidelity on the free floor, spin, slip, its chassis."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_gym.model.catalog import ROBOT_NAMES, robot_design
from omni_gym.sim.batch import BatchOmniPhysics
from omni_gym.sim.params import PhysicsParams
from omni_gym.sim.physics import OmniPhysics

STEPS_PER_S = 20
DIRECTIONS = {
    "forward": (1.0, 0.0, 0.0),
    "sideways": (0.0, 1.0, 0.0),
    "diagonal": (0.7, -0.7, 0.0),
    "arc": (0.5, 0.3, 1.0),
}


def make(name: str, **physics: float) -> tuple[OmniPhysics, np.ndarray, PhysicsParams]:
    design = robot_design(name)
    params = PhysicsParams(**{**design.physics, **physics})
    return OmniPhysics(design.robot, params), design.robot.IK, params


def half_limit_command(
    name: str, direction: tuple[float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """The twist along ``direction`` whose wheel speeds peak at 50 % of the limit, and those."""
    robot = robot_design(name).robot
    d = np.array(direction)
    q = robot.inverse_kinematics(d)
    scale = 0.5 * robot.wheel_speed_limit_rad_s / np.max(np.abs(q))
    return d * scale, q * scale


@pytest.mark.parametrize("direction", list(DIRECTIONS))
@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_the_simulated_twist_follows_the_inverse_kinematics_within_1_percent(
    name: str, direction: str
) -> None:
    twist, cmd = half_limit_command(name, DIRECTIONS[direction])
    phys, _, _ = make(name)
    phys.reset((0.0, 0.0, 0.3))
    for _ in range(STEPS_PER_S):  # 1 s: the motor transient is over
        phys.step(cmd)
    for _ in range(5):
        phys.step(cmd)
        err = np.abs(phys.twist_body - twist)
        # 1 % of the twist's size, per component (linear in m/s, rotation in rad/s · 0.25 m).
        size = max(math.hypot(twist[0], twist[1]), 0.25 * abs(twist[2]))
        assert max(err[0], err[1], 0.25 * err[2]) <= 0.01 * size, (name, direction, err)
        assert np.max(np.abs(phys.wheel_slip_m_s)) < 0.01


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_spin_in_place(name: str) -> None:
    twist, cmd = half_limit_command(name, (0.0, 0.0, 1.0))
    phys, _, _ = make(name)
    start = (0.3, -0.2, 0.1)
    phys.reset(start)
    for _ in range(2 * STEPS_PER_S):
        phys.step(cmd)
    x, y, _ = phys.pose
    assert math.hypot(x - start[0], y - start[1]) < 0.01
    assert phys.angular_velocity == pytest.approx(twist[2], rel=0.01)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_slip_on_a_slippery_floor_is_reported(name: str) -> None:
    """At μ = 0.05 a full-speed step command makes the wheels spin ahead of the floor."""
    _, cmd = half_limit_command(name, (1.0, 0.0, 0.0))
    phys, _, params = make(name, friction_coefficient=0.05)
    phys.reset((0.0, 0.0, 0.0))
    phys.step(2.0 * cmd)
    slip = phys.wheel_slip_m_s
    assert np.max(np.abs(slip)) > 0.01
    # The grip bounds the acceleration: μ g.
    accel = float(np.linalg.norm(phys.velocity_world)) / params.control_period_s
    assert accel <= params.friction_coefficient * params.gravity_m_s2 * (1 + 1e-9)


def test_inconsistent_wheel_speeds_make_a_redundant_robot_slip() -> None:
    """Wheel speeds off the range of the inverse kinematics: on mecanum4 the wheels fight."""
    robot = robot_design("mecanum4").robot
    fight = np.array([1.0, 1.0, -1.0, -1.0])  # in the null space of J: no consistent twist
    np.testing.assert_allclose(robot.J @ fight, 0.0, atol=1e-12)
    phys, _, _ = make("mecanum4", friction_coefficient=0.3)
    phys.reset((0.0, 0.0, 0.0))
    for _ in range(10):
        phys.step(6.0 * fight)
    assert np.max(np.abs(phys.wheel_slip_m_s)) > 0.01
    assert float(np.linalg.norm(phys.velocity_world)) < 0.05  # it hardly moves


def test_the_box_chassis_meets_the_wall_with_its_corner() -> None:
    """mecanum4's box: touching the wall depends on its heading, not on a bounding circle."""
    design = robot_design("mecanum4")
    params = PhysicsParams(**design.physics)
    a, c = params.chassis_box_m  # type: ignore[misc]
    for heading, extent in ((0.0, a), (math.pi / 2, c)):
        phys = OmniPhysics(design.robot, params)
        x0 = params.arena_half_size_m - math.hypot(a, c) - 0.05
        phys.reset((x0, 0.0, heading))
        cmd = design.robot.inverse_kinematics(
            [0.3 * math.cos(heading), -0.3 * math.sin(heading), 0]
        )
        touched = False
        for _ in range(3 * STEPS_PER_S):
            phys.step(cmd)
            touched |= phys.wall_contact
        x = phys.pose[0]
        assert touched
        # Stopped by the wall at the box's extent along x (pymunk's contact slop: 1 cm).
        assert x + extent == pytest.approx(params.arena_half_size_m, abs=0.01)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_the_contact_free_path_equals_pymunk_bit_for_bit(name: str) -> None:
    design = robot_design(name)
    params = PhysicsParams(**design.physics)
    runs = []
    for fast in (True, False):
        batch = BatchOmniPhysics(design.robot, params, 2, contact_free_fast_path=fast)
        batch.reset([0, 1], [[0.0, 0.0, 0.2], [1.0, -0.5, 2.0]])
        rng = np.random.default_rng(4)
        lim = design.robot.wheel_speed_limit_rad_s
        for _ in range(40):
            batch.step(rng.uniform(-lim, lim, (2, design.robot.n_wheels)))
        runs.append((batch.poses, batch.wheel_speeds, batch.integral_torques_nm))
    for a, b in zip(*runs, strict=True):
        np.testing.assert_array_equal(a, b)


def test_mecanum_roller_damping_removes_energy() -> None:
    """A coasting mecanum4 (motors off: zero gains) loses energy through its rollers only."""
    design = robot_design("mecanum4")
    params = PhysicsParams(
        **{
            **design.physics,
            "speed_loop_kp": 1e-9,
            "speed_loop_ki": 0.0,
            "roller_damping_n_s_m": 4.0,
        }
    )
    phys = OmniPhysics(design.robot, params)
    phys.reset((0.0, 0.0, 0.0), twist_body=(0.3, -0.2, 0.5))
    moment = params.chassis_moment_kg_m2

    def energy() -> float:
        v = np.asarray(phys.velocity_world)
        return 0.5 * params.mass_kg * float(v @ v) + 0.5 * moment * phys.angular_velocity**2

    last = energy()
    for _ in range(10):
        phys.step(np.zeros(4))
        now = energy()
        assert now < last
        last = now
