"""The wheels' available acceleration ``a_i`` from the motors, the inertias and the traction.

In one control period ``T`` wheel ``i`` reaches the speeds
``[max(−q̇_max, q̇_i − a_i T), min(q̇_max, q̇_i + a_i T)]``, for wheels that roll (the traction
substep of :mod:`omni_gym.sim.traction`, in continuous time).

**Dynamics.** With ``ξ = (ᴮv, ω)``, ``G`` (n×3, rows ``g_i = (a_i, p_i × a_i)``), the rim
factors ``P = diag(ρ_i')``, ``M = diag(m, m, I)`` and the wheel-ground forces ``F`` along
``a_i``: ``J_w q̈_i = τ_i − ρ_i' F_i``, ``M ξ̇ = Gᵀ F`` and rolling is ``P q̇ = G ξ``. With
``K = G M⁻¹ Gᵀ`` the forces of a rolling acceleration are ``F = C P q̈``, ``C = K⁺`` (for more
than three wheels the least-squares force split), so the motor torques are

    τ = A q̈,   A = J_w I + P C P   (the wheel inertia plus the reflected chassis inertia).

**The box inside the reachable set.** With ``|τ_i| ≤ τ_max`` and ``|F_i| ≤ μ N_i``,
``N_i = m g / n`` (the kernel's Coulomb bound), the largest uniform box ``|q̈_i| ≤ a`` every
point of which stays within both is

    a = min( τ_max / max_i Σ_j |A_ij| ,  min_i μ N_i / Σ_j |C_ij| ρ_j' ),

so every change in ``T·[−a, a]ⁿ`` can be driven with admissible torques and without slip. It
is a lower bound (a favourable direction, e.g. pure rotation, can be faster), and it leaves out
the speed loop's lag, the roller damping and the walls. Pure numpy.
"""

from __future__ import annotations

import numpy as np

from omni_gym.model.robot import OmniRobot
from omni_gym.sim.constants import chassis_response
from omni_gym.sim.params import PhysicsParams
from omni_gym.types import FloatArray

__all__ = ["reflected_inertia", "wheel_accel_limit", "wheel_accel_parts"]


def reflected_inertia(robot: OmniRobot, params: PhysicsParams) -> tuple[FloatArray, FloatArray]:
    """``(A, C)``, ``A = J_w I + P C P`` (kg·m²) and ``C = (G M⁻¹ Gᵀ)⁺`` (kg), each ``(n, n)``.

    For a rolling acceleration ``τ = A q̈`` and ``F = C P q̈`` (module docstring).
    """
    c = np.asarray(np.linalg.pinv(chassis_response(robot, params)[2]), dtype=np.float64)
    rim = np.asarray(robot.rim_factors, dtype=np.float64)
    a = params.wheel_inertia_kg_m2 * np.eye(robot.n_wheels) + rim[:, None] * c * rim[None, :]
    return a, c


def wheel_accel_parts(robot: OmniRobot, params: PhysicsParams) -> tuple[float, float]:
    """The torque-limited and the traction-limited available acceleration (rad/s²).

    ``(τ_max / max_i Σ_j |A_ij|, min_i μ N_i / Σ_j |C_ij| ρ_j')``; the available one is the smaller.
    """
    a, c = reflected_inertia(robot, params)
    rim = np.asarray(robot.rim_factors, dtype=np.float64)
    normal = params.mass_kg * params.gravity_m_s2 / robot.n_wheels
    torque = params.motor_torque_limit_nm / float(np.abs(a).sum(axis=1).max())
    traction = params.friction_coefficient * normal / float((np.abs(c) @ rim).max())
    return torque, traction


def wheel_accel_limit(robot: OmniRobot, params: PhysicsParams) -> FloatArray:
    """Each wheel's available acceleration ``a_i`` (rad/s², shape ``(n,)``), see the module.

    The smaller of :func:`wheel_accel_parts`, the same for every wheel (the largest uniform box
    every point of which the robot can drive).
    """
    return np.full(robot.n_wheels, min(wheel_accel_parts(robot, params)))
