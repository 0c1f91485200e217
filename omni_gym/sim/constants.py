"""The constants of the traction substep (steps 1-9 of :mod:`omni_gym.sim.physics`), precomputed.

:func:`traction_constants` turns a robot and its :class:`~omni_gym.sim.params.PhysicsParams`
into :class:`TractionConstants`: the body-frame matrices of the implicit motor, traction and
roller-damping substep (effective masses, their inverses for every active-set pattern, the
chassis response). ``_kernel_tables`` lays them out as Python floats for the interpreted
kernels and as one vector for the compiled one (:mod:`omni_gym.sim.kernel`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from omni_gym.model.robot import FloatArray, OmniRobot
from omni_gym.sim import kernel as physics_jit
from omni_gym.sim.params import PhysicsParams

__all__ = [
    "MAX_ACTIVE_SET_WHEELS",
    "PGS_SWEEPS",
    "TractionConstants",
    "traction_constants",
]

#: Gauss-Seidel sweeps of the fallback traction solve (step 6b of :mod:`omni_gym.sim.physics`).
PGS_SWEEPS = 4
#: Robots with more wheels skip the active-set solve (it precomputes 3ⁿ matrices) for step 6b.
MAX_ACTIVE_SET_WHEELS = 6


@dataclass(frozen=True)
class TractionConstants:
    """Constants of the per-substep equations (module docstring), in the body frame.

    Everything the substep needs, computed once by :func:`traction_constants`; arrays are
    read-only float64, so a batched implementation can use them directly.

    Attributes:
        n_wheels: Number of wheels ``n``.
        substep_s: Substep ``h`` (s).
        wheel_radius_m: ``ρ`` (m).
        wheel_distance_m: ``b`` (m).
        mass_kg: ``m`` (kg).
        moment_kg_m2: Chassis moment ``I = ½ m r²`` (kg·m²).
        directions: Drive directions ``d_i`` (n×2).
        roller_directions: Free roller directions ``e_i`` (n×2).
        generalized_directions: ``G`` (n×3), rows ``(d_i, −b)``: contact speeds are ``G ξ``.
        twist_response: ``M⁻¹ Gᵀ`` (3×n): the chassis twist change per unit impulse (1/kg, …).
        chassis_response: ``W = G M⁻¹ Gᵀ`` (n×n, 1/kg).
        damping_matrix: ``D`` (2×2), the implicit roller damping of step 2.
        beta: ``β = 1 + h k_p / J_w`` of the implicit P term.
        drive_gain_rad_s_per_nm: ``h / J_w`` (rad/s per N·m).
        wheel_compliance_linear: ``ρ / (J_w β)``: wheel-speed change per unit impulse with the
            motor in its linear range (rad/s per N·s).
        wheel_compliance_saturated: ``ρ / J_w``: the same with the torque saturated.
        effective_mass_matrix: ``K = ρ·(ρ/(J_w β)) I + W`` (n×n): slip change per unit impulse.
        effective_mass_inverse: ``K⁻¹`` (n×n, N·s per m/s).
        active_set_inverse: ``A_P⁻¹`` for every wheel pattern ``P`` of step 6a (3ⁿ×n×n), or
            ``None`` for more than :data:`MAX_ACTIVE_SET_WHEELS` wheels. Index
            ``Σ_i k_i 3^i`` with ``k_i = 0`` rolling, motor linear (row of ``K``), ``1`` rolling,
            motor saturated (diagonal ``ρ²/J_w`` instead of ``ρ²/(J_w β)``), ``2`` sliding
            (unit row: ``λ_i`` given). Index 0 is ``K⁻¹``.
        diagonal_linear: ``K_ii`` (n), for the Gauss-Seidel solve.
        diagonal_saturated: ``ρ²/J_w + W_ii`` (n), the same with the torque saturated.
        impulse_limit_n_s: Coulomb bound ``λ_max = μ m g h / n`` (N·s).
        torque_limit_nm: ``τ_max`` (N·m).
        speed_loop_kp: ``k_p`` (N·m per rad/s).
        integral_gain_nm_per_rad_s: ``h k_i`` (N·m per rad/s), the integrator increment gain.
        wheel_speed_limit_rad_s: ``q̇_max`` (rad/s).
    """

    n_wheels: int
    substep_s: float
    wheel_radius_m: float
    wheel_distance_m: float
    mass_kg: float
    moment_kg_m2: float
    directions: FloatArray = field(repr=False)
    roller_directions: FloatArray = field(repr=False)
    generalized_directions: FloatArray = field(repr=False)
    twist_response: FloatArray = field(repr=False)
    chassis_response: FloatArray = field(repr=False)
    damping_matrix: FloatArray = field(repr=False)
    beta: float
    drive_gain_rad_s_per_nm: float
    wheel_compliance_linear: float
    wheel_compliance_saturated: float
    effective_mass_matrix: FloatArray = field(repr=False)
    effective_mass_inverse: FloatArray = field(repr=False)
    active_set_inverse: FloatArray | None = field(repr=False)
    diagonal_linear: FloatArray = field(repr=False)
    diagonal_saturated: FloatArray = field(repr=False)
    impulse_limit_n_s: float
    torque_limit_nm: float
    speed_loop_kp: float
    integral_gain_nm_per_rad_s: float
    wheel_speed_limit_rad_s: float


def _frozen(a: ArrayLike) -> FloatArray:
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


def traction_constants(robot: OmniRobot, params: PhysicsParams) -> TractionConstants:
    """Precompute the constants of the substep equations for a robot and parameters.

    Args:
        robot: Wheel geometry.
        params: Physical parameters.

    Returns:
        The constants; see :class:`TractionConstants`.
    """
    n = robot.n_wheels
    h = params.substep_s
    rho, b = robot.wheel_radius_m, robot.wheel_distance_m
    m = params.mass_kg
    moment = 0.5 * m * params.chassis_radius_m**2
    jw, kp = params.wheel_inertia_kg_m2, params.speed_loop_kp
    d = np.array(robot.wheel_directions, dtype=np.float64)
    angles = np.asarray(robot.wheel_angles_rad)
    e = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    g = np.concatenate([d, np.full((n, 1), -b)], axis=1)
    m_inv = np.diag([1.0 / m, 1.0 / m, 1.0 / moment])
    twist_response = m_inv @ g.T
    w = g @ twist_response
    damping = np.linalg.inv(np.eye(2) + (h * params.roller_damping_n_s_m / m) * (e.T @ e))
    beta = 1.0 + h * kp / jw
    c_lin = rho / (jw * beta)
    c_sat = rho / jw
    k = rho * c_lin * np.eye(n) + w
    active_set_inverse = None
    if n <= MAX_ACTIVE_SET_WHEELS:
        # Wheel classes of every pattern, k[P, i] = (P // 3^i) % 3.
        k_cls = (np.arange(3**n)[:, None] // 3 ** np.arange(n)[None, :]) % 3
        a_mats = np.empty((3**n, n, n))
        for index, cls in enumerate(k_cls):
            a_mats[index] = np.diag(rho * np.where(cls == 1, c_sat, c_lin)) + w
            a_mats[index][cls == 2] = np.eye(n)[cls == 2]
        active_set_inverse = _frozen(np.linalg.inv(a_mats))
    return TractionConstants(
        n_wheels=n,
        substep_s=h,
        wheel_radius_m=rho,
        wheel_distance_m=b,
        mass_kg=m,
        moment_kg_m2=moment,
        directions=_frozen(d),
        roller_directions=_frozen(e),
        generalized_directions=_frozen(g),
        twist_response=_frozen(twist_response),
        chassis_response=_frozen(w),
        damping_matrix=_frozen(damping),
        beta=beta,
        drive_gain_rad_s_per_nm=h / jw,
        wheel_compliance_linear=c_lin,
        wheel_compliance_saturated=c_sat,
        effective_mass_matrix=_frozen(k),
        effective_mass_inverse=_frozen(np.linalg.inv(k)),
        active_set_inverse=active_set_inverse,
        diagonal_linear=_frozen(np.diag(k)),
        diagonal_saturated=_frozen(rho * c_sat + np.diag(w)),
        impulse_limit_n_s=params.friction_coefficient * m * params.gravity_m_s2 * h / n,
        torque_limit_nm=params.motor_torque_limit_nm,
        speed_loop_kp=kp,
        integral_gain_nm_per_rad_s=h * params.speed_loop_ki,
        wheel_speed_limit_rad_s=robot.wheel_speed_limit_rad_s,
    )


F3 = tuple[float, ...]


@dataclass(frozen=True)
class _KernelTables:
    """:class:`TractionConstants` as Python floats and tuples for the scalar kernels."""

    constants: TractionConstants
    dx: F3
    dy: F3
    kinv: tuple[F3, ...]
    resp: tuple[F3, ...]
    w_mat: tuple[F3, ...]
    w3: F3
    diag_lin: F3
    diag_sat: F3
    damp: tuple[float, float, float, float]
    ops: tuple[tuple[F3, ...], ...] | None
    ops3: tuple[F3, ...] | None
    as_consts: tuple[float, float, float, float, float, float, float]
    force_consts: tuple[float, float, float, float]
    k3: F3 | None
    jit: FloatArray | None


def _floats(a: FloatArray) -> F3:
    return tuple(float(v) for v in a)


@functools.lru_cache(maxsize=64)
def _kernel_tables(robot: OmniRobot, params: PhysicsParams) -> _KernelTables:
    """The kernels' constants, computed once per (robot, params) pair."""
    c = traction_constants(robot, params)
    dx, dy = _floats(c.directions[:, 0]), _floats(c.directions[:, 1])
    kinv = tuple(_floats(row) for row in c.effective_mass_inverse)
    resp = tuple(_floats(row) for row in c.twist_response)
    w_mat = tuple(_floats(row) for row in c.chassis_response)
    dm = c.damping_matrix
    damp = (float(dm[0, 0]), float(dm[0, 1]), float(dm[1, 0]), float(dm[1, 1]))
    ops = ops3 = None
    if c.active_set_inverse is not None:
        ops = tuple(tuple(_floats(row) for row in mat) for mat in c.active_set_inverse)
        ops3 = tuple(tuple(v for row in mat for v in row) for mat in ops)
    k3 = None
    if c.n_wheels == 3:
        k3 = (
            c.substep_s,
            *damp,
            c.wheel_radius_m,
            c.wheel_distance_m,
            dx[0],
            dy[0],
            dx[1],
            dy[1],
            dx[2],
            dy[2],
            *kinv[0],
            *kinv[1],
            *kinv[2],
            *resp[0],
            *resp[1],
            *resp[2],
            c.drive_gain_rad_s_per_nm,
            1.0 / c.beta,
            c.wheel_compliance_linear,
            c.speed_loop_kp,
            c.integral_gain_nm_per_rad_s,
            c.impulse_limit_n_s,
            c.torque_limit_nm,
        )
    as_consts = (
        c.wheel_radius_m,
        c.drive_gain_rad_s_per_nm * c.torque_limit_nm,
        c.wheel_compliance_linear,
        c.wheel_compliance_saturated,
        c.speed_loop_kp,
        c.torque_limit_nm,
        c.impulse_limit_n_s,
    )
    # Velocity change -> force (m/h, I/h), and pymunk's inverse mass and moment.
    force_consts = (
        c.mass_kg / c.substep_s,
        c.moment_kg_m2 / c.substep_s,
        1.0 / c.mass_kg,
        1.0 / c.moment_kg_m2,
    )
    w3 = tuple(v for row in w_mat for v in row)
    diag_lin, diag_sat = _floats(c.diagonal_linear), _floats(c.diagonal_saturated)
    jit = None
    if k3 is not None and ops3 is not None:
        jit = physics_jit.kernel_constants(
            k3, as_consts, force_consts, w3, diag_lin, diag_sat, ops3
        )
    return _KernelTables(
        constants=c,
        dx=dx,
        dy=dy,
        kinv=kinv,
        resp=resp,
        w_mat=w_mat,
        w3=w3,
        diag_lin=diag_lin,
        diag_sat=diag_sat,
        damp=damp,
        ops=ops,
        ops3=ops3,
        as_consts=as_consts,
        force_consts=force_consts,
        k3=k3,
        jit=jit,
    )
