"""Roller damping against its documented rate: it removes kinetic energy, never adds it.

On a nearly frictionless floor the wheels cannot push the chassis (the traction impulse is
bounded by ``μ N_i h``), so the roller damping of step 2 of :mod:`omni_gym.sim.physics` is all
that acts on the chassis: ``ᴮv ← D ᴮv`` with ``D = (I₂ + (h c_r/m) Σ_i e_i e_iᵀ)⁻¹``. For three
wheels 120° apart ``Σ_i e_i e_iᵀ = (3/2) I₂`` (computed here from the angles), so every substep
divides the linear speed by ``1 + 3 h c_r / (2 m)`` and leaves ``ω`` alone (``e_i ∥ r_i``: no
torque). The expectations below come from that formula and the parameters only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from omni_gym.model.robot import OmniRobot
from omni_gym.sim.batch import BatchOmniPhysics
from omni_gym.sim.physics import OmniPhysics, PhysicsParams

#: Friction so small that the wheels' impulses move the chassis by under 1e-9 m/s a period.
SLIPPERY = 1e-12
ROBOT = OmniRobot.paper()


class _Batch:
    """One robot of :class:`BatchOmniPhysics` behind the single physics' read-outs."""

    def __init__(self, params: PhysicsParams) -> None:
        self._batch = BatchOmniPhysics(ROBOT, params, 2)

    def reset(self, pose: Any, twist_body: Any, wheel_speeds: Any = None) -> None:
        wheels = None if wheel_speeds is None else np.tile(wheel_speeds, (2, 1))
        self._batch.reset([0, 1], np.tile(pose, (2, 1)), np.tile(twist_body, (2, 1)), wheels)

    def step(self, cmd: Any) -> None:
        self._batch.step(np.tile(cmd, (2, 1)))

    @property
    def twist_body(self) -> np.ndarray:
        return np.asarray(self._batch.twist_body)[1]

    @property
    def velocity_world(self) -> tuple[float, float]:
        v = np.asarray(self._batch.velocity_world)[1]
        return float(v[0]), float(v[1])

    @property
    def angular_velocity(self) -> float:
        return float(np.asarray(self._batch.angular_velocity)[1])


#: Every way the physics runs a period: the free-flight kernel, through pymunk, batched (the
#: interpreted kernel: tests/test_jit_fallback.py reruns this file with OMNI_GYM_JIT=0).
BACKENDS: dict[str, Callable[[PhysicsParams], Any]] = {
    "kernel": lambda p: OmniPhysics(ROBOT, p),
    "pymunk": lambda p: OmniPhysics(ROBOT, p, contact_free_fast_path=False),
    "batch": _Batch,
}


def kinetic_energy(phys: Any, params: PhysicsParams) -> float:
    """``½ m |v|² + ½ I ω²`` of the chassis, ``I = ½ m r²`` (a uniform disk)."""
    assert params.chassis_box_m is None
    vx, vy = phys.velocity_world
    w = phys.angular_velocity
    moment = 0.5 * params.mass_kg * params.chassis_radius_m**2
    return 0.5 * params.mass_kg * (vx * vx + vy * vy) + 0.5 * moment * w * w


def roller_sum() -> np.ndarray:
    """``Σ_i e_i e_iᵀ`` with the roller directions ``e_i = (cos α_i, sin α_i)``."""
    e = np.array([[math.cos(a), math.sin(a)] for a in (0.0, 2 * math.pi / 3, 4 * math.pi / 3)])
    return e.T @ e


def test_roller_directions_sum_to_an_isotropic_matrix() -> None:
    """The premise of the rate below: three rollers 120° apart damp every direction alike."""
    np.testing.assert_allclose(roller_sum(), 1.5 * np.eye(2), atol=1e-15)


@pytest.mark.parametrize("backend", list(BACKENDS))
@pytest.mark.parametrize("twist", [(0.3, -0.2, 0.8), (-0.45, 0.1, -1.5), (0.0, 0.4, 0.0)])
def test_coasting_speed_decays_at_the_roller_damping_rate(
    backend: str, twist: tuple[float, float, float]
) -> None:
    c_r = 4.0
    params = PhysicsParams(roller_damping_n_s_m=c_r, friction_coefficient=SLIPPERY)
    phys = BACKENDS[backend](params)
    phi0 = 0.7
    phys.reset((0.1, -0.2, phi0), twist)
    periods = 20
    for _ in range(periods):
        phys.step(np.zeros(3))
    h, m = params.substep_s, params.mass_kg
    factor = (1.0 + 1.5 * h * c_r / m) ** -(periods * params.substeps)
    speed0 = math.hypot(twist[0], twist[1])
    v = phys.velocity_world
    assert math.hypot(v[0], v[1]) == pytest.approx(speed0 * factor, rel=1e-6, abs=1e-9)
    # Damping opposes the velocity: its world direction and the rotation rate are unchanged.
    c, s = math.cos(phi0), math.sin(phi0)
    v0 = np.array([c * twist[0] - s * twist[1], s * twist[0] + c * twist[1]])
    np.testing.assert_allclose(v, v0 * factor, rtol=1e-6, atol=1e-9)
    assert phys.angular_velocity == pytest.approx(twist[2], rel=1e-9, abs=1e-9)
    # The implicit step tracks the continuous decay exp(−3 c_r t / (2m)) of the documented rate.
    t = periods * params.control_period_s
    assert factor == pytest.approx(math.exp(-1.5 * c_r * t / m), rel=2e-3)


@pytest.mark.parametrize("backend", list(BACKENDS))
def test_without_roller_damping_a_coasting_robot_keeps_its_energy(backend: str) -> None:
    params = PhysicsParams(roller_damping_n_s_m=0.0, friction_coefficient=SLIPPERY)
    phys = BACKENDS[backend](params)
    phys.reset((0.0, 0.0, -0.4), (0.35, 0.25, 1.2))
    e0 = kinetic_energy(phys, params)
    for _ in range(10):
        phys.step(np.zeros(3))
    assert kinetic_energy(phys, params) == pytest.approx(e0, rel=1e-9)


@pytest.mark.parametrize("backend", list(BACKENDS))
@pytest.mark.parametrize("c_r", [0.5, 3.0, 40.0])
def test_roller_damping_never_adds_energy(backend: str, c_r: float) -> None:
    """Step by step, on random coasting states: the chassis energy never grows."""
    params = PhysicsParams(roller_damping_n_s_m=c_r, friction_coefficient=SLIPPERY)
    phys = BACKENDS[backend](params)
    rng = np.random.default_rng(int(c_r * 10))
    for _ in range(3):
        twist = rng.uniform(-0.5, 0.5, 3)
        phys.reset((0.0, 0.0, float(rng.uniform(-3, 3))), twist, rng.uniform(-5, 5, 3))
        energy = kinetic_energy(phys, params)
        for _ in range(5):
            phys.step(rng.uniform(-8.0, 8.0, 3))
            now = kinetic_energy(phys, params)
            assert now < energy
            energy = now


def test_roller_damping_brakes_a_robot_on_a_real_floor() -> None:
    """With traction, a robot sliding along its first wheel's rollers loses energy faster with
    more damping (the wheels hold their speed, so only the rollers resist that motion)."""
    energies = []
    for c_r in (0.0, 5.0, 50.0):
        params = PhysicsParams(roller_damping_n_s_m=c_r)
        phys = OmniPhysics(ROBOT, params)
        phys.reset((0.0, 0.0, 0.0), (0.3, 0.0, 0.0))
        start = kinetic_energy(phys, params)
        rolling = ROBOT.IK @ np.array([0.3, 0.0, 0.0])
        for _ in range(10):
            phys.step(rolling)
        energies.append(kinetic_energy(phys, params) / start)
    assert energies[0] > energies[1] > energies[2]
