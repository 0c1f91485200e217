"""Tests of omni_gym.sim.physics: fidelity against kinematics, walls, traction, actuator, state."""

from __future__ import annotations

import copy
import math
import pickle
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from omni_gym.model.robot import OmniRobot
from omni_gym.sim.constants import MAX_ACTIVE_SET_WHEELS
from omni_gym.sim.physics import OmniPhysics, PhysicsParams

ROBOT = OmniRobot.paper()
QMAX = ROBOT.wheel_speed_limit_rad_s
STEPS_PER_S = round(1.0 / PhysicsParams().control_period_s)


def scaled_wheels(twist: tuple[float, float, float], fraction: float) -> np.ndarray:
    """Rolling wheel speeds of a twist direction, scaled so that max |q̇| = fraction·q̇_max."""
    q = ROBOT.inverse_kinematics(twist)
    return np.asarray(q / np.max(np.abs(q)) * fraction * QMAX)


def twist_error(measured: np.ndarray, expected: np.ndarray, b: float) -> float:
    """Relative error of a twist, with ω weighted by the wheel distance (all terms in m/s)."""
    scale = np.array([1.0, 1.0, b])
    return float(np.linalg.norm((measured - expected) * scale) / np.linalg.norm(expected * scale))


def bits(values: Any) -> tuple[str, ...]:
    """Exact bit patterns of floats (``-0.0`` and ``0.0`` differ), for bit-identity checks."""
    return tuple(float(v).hex() for v in np.ravel(np.asarray(values, dtype=np.float64)))


def trace(phys: OmniPhysics, cmds: Any) -> list[tuple[Any, ...]]:
    """Step through the commands, recording the full observable state bit for bit."""
    out = []
    for cmd in cmds:
        phys.step(cmd)
        out.append(
            (
                bits(phys.pose),
                bits(phys.velocity_world),
                bits(phys.angular_velocity),
                bits(phys.wheel_speeds),
                bits(phys.integral_torques_nm),
                phys.wall_contact,
                phys.last_clipped,
            )
        )
    return out


def full_state(phys: OmniPhysics) -> tuple[Any, ...]:
    """Every read-out, bit for bit."""
    return (
        bits(phys.pose),
        bits(phys.velocity_world),
        bits(phys.angular_velocity),
        bits(phys.wheel_speeds),
        bits(phys.integral_torques_nm),
        bits(phys.last_applied_cmd),
        phys.last_clipped,
        phys.wall_contact,
        phys.time_s,
    )


RNG_CMDS = np.random.default_rng(7).uniform(-1.3 * QMAX, 1.3 * QMAX, size=(120, 3))


# --- fidelity -----------------------------------------------------------------------------------

MODERATE_COMMANDS = {
    "translation_x": scaled_wheels((1.0, 0.0, 0.0), 0.6),
    "translation_diagonal": scaled_wheels((0.6, -0.8, 0.0), 0.5),
    "rotation": scaled_wheels((0.0, 0.0, 1.0), 0.6),
    "translation_and_rotation": scaled_wheels((0.3, 0.2, 1.5), 0.6),
    "mixed_wheels": np.array([2.0, -4.0, 2.5]),
}


@pytest.mark.parametrize("name", sorted(MODERATE_COMMANDS))
def test_twist_matches_forward_kinematics_after_motor_transient(name: str) -> None:
    cmd = MODERATE_COMMANDS[name]
    phys = OmniPhysics(ROBOT)
    phys.reset((0.0, 0.0, 0.4))
    for _ in range(STEPS_PER_S):  # 1 s: the motor transient is over
        phys.step(cmd)
    errs = []
    for _ in range(10):
        phys.step(cmd)
        twist = phys.twist_body
        b = 0.2  # the paper robot's wheel distance
        errs.append(twist_error(twist, ROBOT.forward_kinematics(phys.wheel_speeds), b))
        errs.append(twist_error(twist, ROBOT.forward_kinematics(cmd), b))
    assert max(errs) <= 0.05, f"{name}: twist error {max(errs):.2%}"


def test_pure_rotation_spins_in_place_clockwise_for_positive_wheels() -> None:
    cmd = np.full(3, 5.0)
    omega_expected = float((ROBOT.J_w @ cmd)[0])
    assert omega_expected < 0.0
    phys = OmniPhysics(ROBOT)
    start = (0.4, -0.3, 0.2)
    phys.reset(start)
    duration_s = 2.0
    for _ in range(round(duration_s * STEPS_PER_S)):
        phys.step(cmd)
    x, y, phi = phys.pose
    assert math.hypot(x - start[0], y - start[1]) < 0.01
    assert phys.angular_velocity < 0.0
    assert phys.angular_velocity == pytest.approx(omega_expected, rel=0.01)
    # Heading: J_w's rate over 2 s, less the short spin-up lag.
    turned = phi - start[2]
    assert turned == pytest.approx(omega_expected * duration_s, rel=0.05)


def test_four_wheel_robot_also_matches_kinematics() -> None:
    robot = OmniRobot.circular(wheel_angles_rad=(0.0, math.pi / 2, math.pi, 3 * math.pi / 2))
    phys = OmniPhysics(robot)
    twist = np.array([0.15, -0.1, 0.5])
    cmd = robot.inverse_kinematics(twist)
    phys.reset((0.0, 0.0, 0.0))
    for _ in range(STEPS_PER_S):
        phys.step(cmd)
    assert twist_error(phys.twist_body, twist, 0.2) <= 0.05


# --- walls -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("start", "direction"),
    [
        ((2.0, 0.0, 0.0), (1.0, 0.0)),
        ((-2.2, 2.2, 0.7), (-1.0, 1.0)),
        ((0.5, -2.0, -2.0), (0.0, -1.0)),
    ],
)
def test_robot_driven_into_wall_stops_there_without_tunnelling(
    start: tuple[float, float, float], direction: tuple[float, float]
) -> None:
    params = PhysicsParams()
    limit = params.arena_half_size_m - params.chassis_radius_m
    phys = OmniPhysics(ROBOT, params)
    phys.reset(start)
    touched = False
    d = np.array(direction) / np.linalg.norm(direction)
    for _ in range(6 * STEPS_PER_S):
        # Full speed toward the wall: the body-frame direction follows the heading.
        phi = phys.pose[2]
        body_dir = np.array([[math.cos(phi), math.sin(phi)], [-math.sin(phi), math.cos(phi)]]) @ d
        phys.step(scaled_wheels((body_dir[0], body_dir[1], 0.0), 1.0))
        x, y, _ = phys.pose
        assert abs(x) <= limit + 2e-3 and abs(y) <= limit + 2e-3
        touched |= phys.wall_contact
    assert touched
    # It stays at the wall: pressed against it, not moving through or away along the normal.
    v = np.array(phys.velocity_world)
    assert abs(float(v @ d)) < 0.01


def test_fast_robot_cannot_tunnel_through_wall() -> None:
    params = PhysicsParams()
    limit = params.arena_half_size_m - params.chassis_radius_m
    speed = 8.0  # m/s, far beyond what the motors can reach
    phys = OmniPhysics(ROBOT, params)
    phys.reset((2.5, 0.0, 0.0), twist_body=(speed, 0.0, 0.0))
    for _ in range(20):
        phys.step(np.zeros(3))
        # The overlap at impact is at most one substep's travel, then it does not grow.
        assert abs(phys.pose[0]) <= limit + speed * params.substep_s
    assert phys.pose[0] > limit - 0.05  # stopped at the wall, neither through nor bounced away
    assert abs(phys.velocity_world[0]) < 1e-6


# --- traction ----------------------------------------------------------------------------------


def test_commanded_acceleration_beyond_traction_makes_wheels_slip() -> None:
    mu = 0.05
    params = PhysicsParams(friction_coefficient=mu)
    phys = OmniPhysics(ROBOT, params)
    phys.reset((0.0, 0.0, 0.0))
    cmd = scaled_wheels((1.0, 0.0, 0.0), 1.0)  # step command to full speed
    bound = mu * params.gravity_m_s2  # n·μ·N_i/m with N_i = m g / n
    v_prev = np.array(phys.velocity_world)
    accels = []
    for k in range(10):
        phys.step(cmd)
        v = np.array(phys.velocity_world)
        accels.append(float(np.linalg.norm(v - v_prev)) / params.control_period_s)
        v_prev = v
        slip = phys.wheel_slip_m_s
        driven = np.abs(cmd) > 1e-9
        # Rims run ahead of their contact points, in the commanded direction.
        assert np.all(slip[driven] * np.sign(cmd[driven]) > 0.02), (k, slip)
    assert max(accels) <= bound * (1.0 + 1e-9)
    # With a normal floor the same command accelerates far harder than this bound.
    grippy = OmniPhysics(ROBOT)
    grippy.reset((0.0, 0.0, 0.0))
    grippy.step(cmd)
    assert np.linalg.norm(grippy.velocity_world) / params.control_period_s > 3 * bound


@settings(max_examples=25, deadline=None)
@given(
    mu=st.floats(0.01, 1.5),
    cmds=st.lists(
        st.lists(st.floats(-2 * QMAX, 2 * QMAX), min_size=3, max_size=3), min_size=1, max_size=8
    ),
)
def test_traction_never_exceeds_coulomb_bound(mu: float, cmds: list[list[float]]) -> None:
    # Without roller damping the wheel-ground impulses are the only force on the chassis.
    params = PhysicsParams(friction_coefficient=mu, roller_damping_n_s_m=0.0)
    phys = OmniPhysics(ROBOT, params)
    phys.reset((0.0, 0.0, 0.0), twist_body=(0.3, -0.2, 1.0))
    bound = mu * params.gravity_m_s2 * params.control_period_s
    for cmd in cmds:
        v0 = np.array(phys.velocity_world)
        phys.step(cmd)
        dv = float(np.linalg.norm(np.array(phys.velocity_world) - v0))
        assert dv <= bound * (1.0 + 1e-9) + 1e-12
        assert np.all(np.isfinite(phys.wheel_speeds))


def test_many_wheel_robot_uses_gauss_seidel_within_coulomb_bound() -> None:
    n = MAX_ACTIVE_SET_WHEELS + 1
    robot = OmniRobot.circular(wheel_angles_rad=tuple(2 * math.pi * i / n for i in range(n)))
    params = PhysicsParams(friction_coefficient=0.1, roller_damping_n_s_m=0.0)
    phys = OmniPhysics(robot, params)
    assert phys.constants.active_set_inverse is None
    phys.reset((0.0, 0.0, 0.0))
    bound = params.friction_coefficient * params.gravity_m_s2 * params.control_period_s
    for cmd in np.random.default_rng(2).uniform(-1.5 * QMAX, 1.5 * QMAX, size=(20, n)):
        v0 = np.array(phys.velocity_world)
        phys.step(cmd)
        assert np.linalg.norm(np.array(phys.velocity_world) - v0) <= bound * (1 + 1e-9)
    cmd = np.full(n, 4.0)
    for _ in range(2 * STEPS_PER_S):
        phys.step(cmd)
    assert phys.angular_velocity == pytest.approx(float((robot.J_w @ cmd)[0]), rel=0.01)


# --- actuator ----------------------------------------------------------------------------------


def test_actuator_clips_commands_to_the_wheel_speed_limit() -> None:
    phys = OmniPhysics(ROBOT)
    phys.reset((0.0, 0.0, 0.0))
    cmd = np.array([3.0, -3.0, 0.2]) * QMAX
    peak = 0.0
    for _ in range(3 * STEPS_PER_S):
        phys.step(cmd)
        np.testing.assert_array_equal(phys.last_applied_cmd, [QMAX, -QMAX, 0.2 * QMAX])
        assert phys.last_clipped
        peak = max(peak, float(np.max(np.abs(phys.wheel_speeds))))
    assert peak <= 1.03 * QMAX
    np.testing.assert_allclose(phys.wheel_speeds, [QMAX, -QMAX, 0.2 * QMAX], rtol=0.01)
    inside = np.array([0.5, -0.9, 0.99]) * QMAX
    phys.step(inside)
    assert not phys.last_clipped
    np.testing.assert_array_equal(phys.last_applied_cmd, inside)


def test_wheel_speeds_stay_near_limit_under_random_saturating_commands() -> None:
    phys = OmniPhysics(ROBOT)
    phys.reset((0.0, 0.0, 0.0))
    for cmd in np.random.default_rng(3).uniform(-3 * QMAX, 3 * QMAX, size=(200, 3)):
        phys.step(cmd)
        assert np.all(np.abs(phys.last_applied_cmd) <= QMAX)
        assert np.max(np.abs(phys.wheel_speeds)) <= 1.1 * QMAX


def test_torque_limit_bounds_the_acceleration() -> None:
    """On a grippy floor the motors, not friction, limit a step response."""
    params = PhysicsParams()
    phys = OmniPhysics(ROBOT, params)
    phys.reset((0.0, 0.0, 0.0))
    phys.step(scaled_wheels((1.0, 0.0, 0.0), 1.0))
    accel = float(np.linalg.norm(phys.velocity_world)) / params.control_period_s
    # Total wheel force at the torque limit, ≤ n τ_max / ρ, over the mass.
    tau_bound = ROBOT.n_wheels * params.motor_torque_limit_nm / 0.05
    assert accel <= tau_bound / params.mass_kg
    assert accel < params.friction_coefficient * params.gravity_m_s2


# --- determinism and state ---------------------------------------------------------------------


def test_identical_commands_give_bit_identical_runs() -> None:
    a, b = OmniPhysics(ROBOT), OmniPhysics(ROBOT)
    a.reset((2.3, -2.4, 0.3), (0.2, 0.1, 0.5))
    b.reset((2.3, -2.4, 0.3), (0.2, 0.1, 0.5))
    assert trace(a, RNG_CMDS) == trace(b, RNG_CMDS)


def _at_wall_in_contact() -> OmniPhysics:
    phys = OmniPhysics(ROBOT)
    phys.reset((2.6, 0.0, 0.0))
    push = scaled_wheels((1.0, 0.3, 0.0), 1.0)
    for _ in range(15):
        phys.step(push)
    assert phys.wall_contact  # the contact cache is live
    return phys


def test_snapshot_restore_continues_bit_identically() -> None:
    phys = _at_wall_in_contact()
    state = phys.snapshot()
    first = trace(phys, RNG_CMDS)
    phys.restore(state)
    assert trace(phys, RNG_CMDS) == first
    other = OmniPhysics(ROBOT)
    other.restore(state)
    assert trace(other, RNG_CMDS) == first
    assert other.time_s == pytest.approx((15 + len(RNG_CMDS)) * 0.05)


def test_pickle_and_deepcopy_continue_bit_identically() -> None:
    phys = _at_wall_in_contact()
    clones = [pickle.loads(pickle.dumps(phys)), copy.deepcopy(phys)]
    reference = trace(phys, RNG_CMDS)
    for clone in clones:
        assert trace(clone, RNG_CMDS) == reference


def test_contact_free_fast_path_matches_pymunk_integration_bit_for_bit() -> None:
    ours = OmniPhysics(ROBOT)
    pymunk_only = OmniPhysics(ROBOT, contact_free_fast_path=False)
    ours.reset((0.0, 0.0, 0.3), (0.1, -0.05, 0.2))
    pymunk_only.reset((0.0, 0.0, 0.3), (0.1, -0.05, 0.2))
    reference = trace(pymunk_only, RNG_CMDS)
    assert trace(ours, RNG_CMDS) == reference


def test_reset_defaults_to_rolling_wheel_speeds_and_clears_history() -> None:
    phys = _at_wall_in_contact()
    phys.reset((0.1, 0.2, 0.3), twist_body=(0.2, -0.1, 0.4))
    np.testing.assert_allclose(phys.wheel_speeds, ROBOT.inverse_kinematics([0.2, -0.1, 0.4]))
    np.testing.assert_allclose(phys.twist_body, [0.2, -0.1, 0.4], atol=1e-15)
    np.testing.assert_allclose(phys.wheel_slip_m_s, 0.0, atol=1e-15)
    assert phys.time_s == 0.0 and not phys.wall_contact and not phys.last_clipped
    np.testing.assert_array_equal(phys.integral_torques_nm, 0.0)
    fresh = OmniPhysics(ROBOT)
    fresh.reset((0.1, 0.2, 0.3), twist_body=(0.2, -0.1, 0.4))
    assert trace(phys, RNG_CMDS) == trace(fresh, RNG_CMDS)


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "cmd",
    [
        [float("nan"), 0.0, 0.0],
        [0.0, float("inf"), 0.0],
        [0.0, 0.0, -float("inf")],
        [1.0, 2.0],
        [[1.0, 2.0, 3.0]],
        np.zeros(4),
        ["a", "b", "c"],
        None,
    ],
)
def test_bad_command_raises_and_leaves_state_unchanged(cmd: Any) -> None:
    phys = OmniPhysics(ROBOT)
    phys.reset((0.0, 0.0, 0.0))
    phys.step([3.0, -2.0, 1.0])
    before = full_state(phys)
    with pytest.raises(ValueError, match="wheel_cmd"):
        phys.step(cmd)
    assert full_state(phys) == before


def test_chassis_must_enclose_the_wheels() -> None:
    with pytest.raises(ValueError, match=r"outside the chassis .chassis_radius_m 0.2"):
        OmniPhysics(ROBOT, PhysicsParams(chassis_radius_m=0.2))
    with pytest.raises(ValueError, match=r"wheel 0 at .0.3, 0.0. lies outside"):
        OmniPhysics(OmniRobot.paper(wheel_distance_m=0.3))
    with pytest.raises(ValueError, match=r"outside the chassis .chassis_box_m .0.1, 0.3"):
        OmniPhysics(ROBOT, PhysicsParams(chassis_box_m=(0.1, 0.3)))


def test_reset_rejects_bad_pose_and_speeds() -> None:
    phys = OmniPhysics(ROBOT)
    with pytest.raises(ValueError, match="wall"):
        phys.reset((2.9, 0.0, 0.0))
    with pytest.raises(ValueError, match="pose"):
        phys.reset((0.0, float("nan"), 0.0))
    with pytest.raises(ValueError, match="twist_body"):
        phys.reset((0.0, 0.0, 0.0), twist_body=(0.0, 0.0))
    with pytest.raises(ValueError, match="wheel_speeds"):
        phys.reset((0.0, 0.0, 0.0), wheel_speeds=(1.0, 2.0, float("inf")))


def test_restore_rejects_state_of_other_parameters() -> None:
    state = OmniPhysics(ROBOT).snapshot()
    other = OmniPhysics(ROBOT, PhysicsParams(mass_kg=9.0))
    with pytest.raises(ValueError, match="parameters"):
        other.restore(state)


def test_a_diverging_state_raises_and_leaves_the_state() -> None:
    sim = OmniPhysics(ROBOT)
    sim.reset((0.0, 0.0, 0.0), twist_body=(0.0, 0.0, 1e307))  # finite, but absurd
    with pytest.raises(ValueError, match="diverged"):
        for _ in range(500):
            before = pickle.dumps((sim.pose, sim.velocity_world, sim.angular_velocity))
            sim.step([1.0, 1.0, 1.0])
    assert pickle.dumps((sim.pose, sim.velocity_world, sim.angular_velocity)) == before
