"""The wheels' PI speed loop: conditional integration and the anti-windup clamp |y_i| ≤ τ_max.

Step 8 of :mod:`omni_gym.sim.physics`: ``y_i += h k_i (ū_i − q̇⁺_i)`` unless the motor saturated
in the direction of the error, then ``|y_i| ≤ τ_max``. Checked on every way a period runs
(compiled, interpreted, through pymunk, batched), through the public read-outs only.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from omni_gym.model.robot import OmniRobot
from omni_gym.sim.batch import BatchOmniPhysics
from omni_gym.sim.physics import OmniPhysics, PhysicsParams

ROBOT = OmniRobot.paper()
LIMIT = ROBOT.wheel_speed_limit_rad_s


def make(backend: str, params: PhysicsParams) -> Any:
    """The free-flight kernel or pymunk every substep (the interpreted kernel: this file runs
    again with OMNI_GYM_JIT=0 in tests/test_jit_fallback.py)."""
    if backend == "kernel":
        return OmniPhysics(ROBOT, params)
    return OmniPhysics(ROBOT, params, contact_free_fast_path=False)


BACKENDS = ("kernel", "pymunk")


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_torque_saturated_motor_does_not_integrate(backend: str) -> None:
    """From rest, a full-speed spin command saturates every motor's torque for the whole first
    period (k_p·q̇_max ≈ 7 N·m against τ_max ≈ 0.69 N·m, and the wheels reach only ≈ 6 rad/s):
    the error has the sign of the saturation throughout, so the integrators stay at 0."""
    params = PhysicsParams()
    phys = make(backend, params)
    phys.reset((0.0, 0.0, 0.0))
    phys.step([LIMIT] * 3)
    q = phys.wheel_speeds
    assert np.all(q > 0.0) and np.all(
        params.speed_loop_kp * (LIMIT - q) > 2.0 * params.motor_torque_limit_nm
    )
    np.testing.assert_array_equal(phys.integral_torques_nm, np.zeros(3))
    # Once the wheels are near their command the torque leaves the limit and the loop
    # integrates again (the error is positive: the wheels still lag).
    for _ in range(20):
        phys.step([LIMIT] * 3)
    assert np.all(phys.integral_torques_nm != 0.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_unsaturated_motor_integrates_its_error(backend: str) -> None:
    """A small step command keeps the torque within τ_max, so the integrator moves from the
    first substep on, in the direction of the error."""
    phys = make(backend, PhysicsParams())
    phys.reset((0.0, 0.0, 0.0))
    phys.step([0.2, -0.2, 0.0])
    y = phys.integral_torques_nm
    assert y[0] > 0.0 and y[1] < 0.0


@pytest.mark.parametrize("backend", [*BACKENDS, "batch"])
def test_integrators_are_clamped_to_the_torque_limit(backend: str) -> None:
    """A stiff integral gain (one substep's increment ``h k_i e`` exceeds τ_max for errors above
    0.35 rad/s) drives the integrators into the clamp: they reach ±τ_max exactly and never pass
    it, whatever the commands."""
    params = PhysicsParams(speed_loop_ki=400.0)
    tmax = params.motor_torque_limit_nm
    rng = np.random.default_rng(0)
    n = 2
    if backend == "batch":
        phys = BatchOmniPhysics(ROBOT, params, n)
        phys.reset(range(n), np.zeros((n, 3)))
    else:
        phys = make(backend, params)
        phys.reset((0.0, 0.0, 0.0))
    peak, at_limit = 0.0, 0
    for _ in range(60):
        cmd = rng.uniform(-12.0, 12.0, 3)
        phys.step(np.tile(cmd, (n, 1)) if backend == "batch" else cmd)
        y = np.abs(np.asarray(phys.integral_torques_nm))
        peak = max(peak, float(y.max()))
        at_limit += int(np.count_nonzero(y == tmax))
    assert peak == tmax
    assert at_limit > 0


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("ki", [4.0, 25.0])
def test_one_substep_integrates_h_ki_times_the_speed_error(backend: str, ki: float) -> None:
    """With one substep per period, a period is one step 8: from ``y = 0``,
    ``y_i = h k_i (ū_i − q̇⁺_i)`` with ``q̇⁺`` the wheel speeds the period ends with."""
    params = PhysicsParams(speed_loop_ki=ki, control_period_s=0.005, substeps=1)
    phys = make(backend, params)
    phys.reset((0.0, 0.0, 0.0))
    cmd = np.array([0.3, -0.1, 0.05])  # small: the torques stay within τ_max
    phys.step(cmd)
    expected = params.control_period_s * ki * (cmd - phys.wheel_speeds)
    np.testing.assert_allclose(phys.integral_torques_nm, expected, rtol=1e-12, atol=1e-15)
    assert np.all(np.abs(expected) > 1e-4)
