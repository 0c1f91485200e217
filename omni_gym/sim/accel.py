"""The wheels' available acceleration ``a_i`` from the motors, the inertias and the traction.

In one control period ``T`` wheel ``i`` reaches the speeds
``[max(−q̇_max, q̇_i − a_i T), min(q̇_max, q̇_i + a_i T)]`` (issue 11). This module derives
``a_i`` from :class:`~omni_gym.sim.params.PhysicsParams` and the wheel geometry, for wheels that
roll (the traction substep of :mod:`omni_gym.sim.traction`, in continuous time).

**Dynamics.** Let ``ξ = (ᴮv, ω)`` be the body twist, ``G`` the ``n×3`` matrix with rows
``g_i = (a_i, p_i × a_i)`` (the wheel's constrained direction and its moment arm,
``OmniRobot.constrained_directions`` and ``moment_arms``), ``P = diag(ρ_i')`` the rim factors
(``OmniRobot.rim_factors``), ``M = diag(m, m, I)`` the chassis and ``F`` the wheel-ground forces
along ``a_i``. Each wheel obeys ``J_w q̈_i = τ_i − ρ_i' F_i`` and the chassis ``M ξ̇ = Gᵀ F``.
Rolling (no slip) is ``P q̇ = G ξ``. With ``K = G M⁻¹ Gᵀ`` the forces that give a rolling
acceleration are ``F = C P q̈``, ``C = K⁺`` (the chassis inertia seen at the contacts; for
three wheels ``C = G⁻ᵀ M G⁻¹``, for more the least-squares force split of a consistent motion),
so the motor torques are

    τ = A q̈,   A = J_w I + P C P   (the wheel inertia plus the reflected chassis inertia).

**The box inside the reachable set.** The motors reach ``|τ_i| ≤ τ_max`` and the floor carries
``|F_i| ≤ μ N_i``, ``N_i = m g / n`` (the kernel's Coulomb bound). The largest uniform box
``|q̈_i| ≤ a`` whose every point (every sign and size of the wheels' changes at once) stays
within both is

    a = min( τ_max / max_i Σ_j |A_ij| ,  min_i μ N_i / Σ_j |C_ij| ρ_j' ),

the torque limit against the inertia and the traction limit ``μ N_i / ρ_i'`` against the
reflected chassis inertia (per unit of rim factor), each in its worst wheel and direction: any
change in the box ``T·[−a, a]ⁿ`` can be driven with admissible torques and without slip, so
the box is honest for every command a strategy may choose. It is a lower bound: a change in a
favourable direction (e.g. pure rotation, whose wheels help each other) can be faster.
:func:`wheel_accel_limit` returns ``a`` per wheel.

What it leaves out: the speed loop's lag (the motors reach ``τ_max`` only when the speed error
asks for it, ``k_p`` per rad/s, :attr:`~omni_gym.sim.params.PhysicsParams.speed_loop_kp`), the
roller damping, and the walls. Pure numpy.
"""

from __future__ import annotations

import numpy as np

from omni_gym.model.robot import OmniRobot
from omni_gym.sim.params import PhysicsParams
from omni_gym.types import FloatArray

__all__ = ["reflected_inertia", "wheel_accel_limit", "wheel_accel_parts"]


def reflected_inertia(robot: OmniRobot, params: PhysicsParams) -> tuple[FloatArray, FloatArray]:
    """The matrices ``A = J_w I + P C P`` (kg·m²) and ``C = (G M⁻¹ Gᵀ)⁺`` (kg) of the module.

    Args:
        robot: The wheel geometry.
        params: The chassis mass and moment and the wheel inertia.

    Returns:
        ``(A, C)``, each ``(n, n)``: ``τ = A q̈`` and ``F = C P q̈`` for a rolling acceleration.
    """
    g = np.concatenate(
        [np.asarray(robot.constrained_directions), np.asarray(robot.moment_arms)[:, None]], axis=1
    )
    m_inv = np.diag([1.0 / params.mass_kg, 1.0 / params.mass_kg, 1.0 / params.chassis_moment_kg_m2])
    c = np.linalg.pinv(g @ m_inv @ g.T)
    rim = np.asarray(robot.rim_factors, dtype=np.float64)
    a = params.wheel_inertia_kg_m2 * np.eye(robot.n_wheels) + rim[:, None] * c * rim[None, :]
    return a, c


def wheel_accel_parts(robot: OmniRobot, params: PhysicsParams) -> tuple[float, float]:
    """The torque-limited and the traction-limited available acceleration (rad/s²).

    Args:
        robot: The wheel geometry.
        params: The physical parameters.

    Returns:
        ``(τ_max / max_i Σ_j |A_ij|, min_i μ N_i / Σ_j |C_ij| ρ_j')``; the available
        acceleration is the smaller.
    """
    a, c = reflected_inertia(robot, params)
    rim = np.asarray(robot.rim_factors, dtype=np.float64)
    normal = params.mass_kg * params.gravity_m_s2 / robot.n_wheels
    torque = params.motor_torque_limit_nm / float(np.abs(a).sum(axis=1).max())
    traction = params.friction_coefficient * normal / float((np.abs(c) @ rim).max())
    return torque, traction


def wheel_accel_limit(robot: OmniRobot, params: PhysicsParams) -> FloatArray:
    """Each wheel's available acceleration ``a_i`` (rad/s², shape ``(n,)``), see the module.

    Args:
        robot: The wheel geometry.
        params: The physical parameters.

    Returns:
        ``a_i = min(torque limit, traction limit)`` of :func:`wheel_accel_parts`, the same for
        every wheel (the largest uniform box every point of which the robot can drive).
    """
    return np.full(robot.n_wheels, min(wheel_accel_parts(robot, params)))
