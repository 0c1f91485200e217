"""The wheels' available acceleration (omni_gym.sim.accel) against the physics."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from omni_gym.model.catalog import ROBOT_NAMES, robot_design
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.accel import reflected_inertia, wheel_accel_limit, wheel_accel_parts
from omni_gym.sim.params import PhysicsParams
from omni_gym.sim.physics import OmniPhysics

#: The speed loop reaches a target only with its lag: the P loop's time constant with the
#: reflected chassis (``J/k_p``, 7-17 ms, see PhysicsParams.speed_loop_kp) is a fifth to a third
#: of the 50 ms period, so a box corner is reached to 83-93 % within one period (measured on
#: every robot and grip); the 20 % tolerance is that lag, and 3 % above allows the loop's
#: overshoot.
REACH_TOLERANCE = 0.2


def setup(name: str, mu: float) -> tuple[OmniRobot, PhysicsParams]:
    design = robot_design(name)
    return design.robot, PhysicsParams(**{**dict(design.physics), "friction_coefficient": mu})


def sign_patterns(robot: OmniRobot) -> list[np.ndarray]:
    """Every sign pattern of the wheels, made consistent (in the range of IK) for n > 3."""
    out = []
    ik = robot.IK
    for s in itertools.product((1.0, -1.0), repeat=robot.n_wheels):
        v = ik @ np.linalg.pinv(ik) @ np.array(s)
        if np.abs(v).max() > 1e-9:
            out.append(v / np.abs(v).max())
    return out


def one_period(robot: OmniRobot, params: PhysicsParams, cmd: np.ndarray) -> OmniPhysics:
    phys = OmniPhysics(robot, params)
    phys.reset((0.0, 0.0, 0.0))
    phys.step(cmd)
    return phys


def test_the_paper_robots_value_is_the_closed_form() -> None:
    """Three wheels 120° apart: C = G⁻ᵀ M G⁻¹ has the closed form of the symmetric layout."""
    robot, params = setup("paper3", 0.8)
    m, inertia, b = params.mass_kg, params.chassis_moment_kg_m2, 0.2
    rho = robot.wheel_radii[0]
    _, c = reflected_inertia(robot, params)
    diag, off = 4 * m / 9 + inertia / (9 * b * b), -2 * m / 9 + inertia / (9 * b * b)
    np.testing.assert_allclose(c, np.where(np.eye(3) == 1, diag, off), rtol=1e-12)
    torque, traction = wheel_accel_parts(robot, params)
    row = params.wheel_inertia_kg_m2 + rho**2 * (abs(diag) + 2 * abs(off))
    assert torque == pytest.approx(params.motor_torque_limit_nm / row, rel=1e-12)
    normal = m * params.gravity_m_s2 / 3
    assert traction == pytest.approx(0.8 * normal / (rho * (abs(diag) + 2 * abs(off))), rel=1e-12)
    np.testing.assert_array_equal(wheel_accel_limit(robot, params), min(torque, traction))


@pytest.mark.parametrize("mu", [0.8, 0.25])
@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_every_box_corner_is_reached_at_the_predicted_rate(name: str, mu: float) -> None:
    """From rest, a command at a corner of the box T·[−a, a]ⁿ is reached within one period.

    The slowest wheel's rate is ``a`` within the speed loop's lag (REACH_TOLERANCE), no wheel
    overshoots, and the wheels do not slip (the traction limit is inside the box).
    """
    robot, params = setup(name, mu)
    step = wheel_accel_limit(robot, params) * params.control_period_s
    for s in sign_patterns(robot):
        target = step * s
        phys = one_period(robot, params, target)
        moved = np.abs(target) > 1e-9
        reached = phys.wheel_speeds[moved] / target[moved]
        assert reached.min() >= 1.0 - REACH_TOLERANCE, (s, reached)
        assert reached.max() <= 1.03, (s, reached)
        assert np.abs(phys.wheel_slip_m_s).max() < 2e-4


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_beyond_the_box_the_limiting_effect_shows(name: str) -> None:
    """Twice the box: the grip-limited robot slips, the torque-limited one saturates its motors.

    So the box is the limit, not a loose bound: at μ = 0.25 (traction below torque) some
    pattern at ``2 a T`` slides the wheels by centimetres per second (inside the box they roll
    to a tenth of a millimetre per second), and at μ = 0.8 (torque below traction) the motors
    sit at ``±τ_max`` for most of the period.
    """
    robot, params = setup(name, 0.25)
    torque, traction = wheel_accel_parts(robot, params)
    assert traction < torque
    step = 2.0 * wheel_accel_limit(robot, params) * params.control_period_s
    slips = [
        np.abs(one_period(robot, params, step * s).wheel_slip_m_s).max()
        for s in sign_patterns(robot)
    ]
    assert max(slips) > 0.02
    robot, params = setup(name, 0.8)
    torque, traction = wheel_accel_parts(robot, params)
    assert torque < traction
    step = 2.0 * wheel_accel_limit(robot, params) * params.control_period_s
    shares = [
        one_period(robot, params, step * s).torque_saturated_share for s in sign_patterns(robot)
    ]
    assert max(shares) >= 0.9
    assert all(0.0 <= share <= 1.0 for share in shares)  # a share of wheel-substeps
    assert one_period(robot, params, 0.1 * step).torque_saturated_share == 0.0
