"""The constants of the traction substep (:mod:`omni_gym.sim.traction`), precomputed.

:func:`traction_constants` turns a robot and its :class:`~omni_gym.sim.params.PhysicsParams`
into :class:`TractionConstants`: the body-frame matrices of the implicit motor, traction and
roller-damping substep (effective masses, their inverses for every active-set pattern, the
chassis response). :func:`kernel_constants` lays them out for the compiled kernel as a
:class:`KernelConstants` record of a few arrays, each entry addressed by a name defined here
(``s[DT]``, ``wheels[W_DX, i]``), never by a bare offset.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from omni_gym.model.robot import OmniRobot
from omni_gym.sim.params import PhysicsParams
from omni_gym.types import FloatArray

__all__ = [
    "CONTACT_MARGIN_M",
    "CONTACT_TOLERANCE_M",
    "MAX_ACTIVE_SET_WHEELS",
    "PGS_SWEEPS",
    "KernelConstants",
    "TractionConstants",
    "kernel_constants",
    "traction_constants",
]

#: Gauss-Seidel sweeps of the fallback traction solve (step 6b of :mod:`omni_gym.sim.physics`).
PGS_SWEEPS = 4
#: Robots with more wheels skip the active-set solve (it precomputes 3ⁿ matrices) for step 6b.
MAX_ACTIVE_SET_WHEELS = 6
#: Extra distance (m) kept between the chassis and a wall before a period runs without pymunk.
CONTACT_MARGIN_M = 0.01
#: A chassis closer than this to a wall face after a substep counts as touching it (m).
CONTACT_TOLERANCE_M = 1e-3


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


# --- The compiled kernel's record ----------------------------------------------------------------

# Names of the entries of KernelConstants.scalars (indices generated in this order).
(
    SUBSTEPS, DT, D00, D01, D10, D11, RHO, WB, DTJ, IB, CW, CS, DQ, KP, KIDT, LMAX, TMAX,
    MH, IH, M_INV, I_INV, QDOT_MAX, PERIOD, ACCEL_BOUND, CONTACT_MARGIN, FREE_LIMIT,
    CONTACT_LIMIT, ACTIVE_SET,
) = range(28)  # fmt: skip
N_SCALARS = 28
# Names of the rows of KernelConstants.wheels (one column per wheel).
W_DX, W_DY, W_AX, W_AY, W_AW, W_DIAG_LIN, W_DIAG_SAT = range(7)
N_WHEEL_ROWS = 7


class KernelConstants(NamedTuple):
    """What the compiled substep reads, as a record of arrays (numba passes it by reference).

    Attributes:
        scalars: The scalars, by the names above: substeps ``S``, substep ``h`` (``DT``), the
            damping matrix ``D`` (``D00`` … ``D11``), ``ρ`` (``RHO``), ``b`` (``WB``), ``h/J_w``
            (``DTJ``), ``1/β`` (``IB``), the compliances ``ρ/(J_w β)`` (``CW``) and ``ρ/J_w``
            (``CS``), ``h τ_max / J_w`` (``DQ``), ``k_p``, ``h k_i`` (``KIDT``), ``λ_max``,
            ``τ_max``, ``m/h`` (``MH``), ``I/h`` (``IH``), ``1/m``, ``1/I``, ``q̇_max``, the period
            ``T``, the acceleration bound ``μ g``, the contact margin, the free limit
            (``arena half size − chassis radius``), the contact limit (that minus the contact
            tolerance) and whether active-set tables exist (``ACTIVE_SET``, 1.0 or 0.0).
        wheels: Per-wheel rows ``(7, n)``: drive direction ``d_i`` (``W_DX``, ``W_DY``), the
            twist response ``M⁻¹ Gᵀ`` (``W_AX``, ``W_AY``, ``W_AW``) and the diagonals ``K_ii``
            (``W_DIAG_LIN``) and ``ρ²/J_w + W_ii`` (``W_DIAG_SAT``).
        kinv: ``K⁻¹`` ``(n, n)``.
        wmat: ``W = G M⁻¹ Gᵀ`` ``(n, n)``.
        ops: The active-set inverses ``A_P⁻¹`` ``(3ⁿ, n, n)`` (a single zero matrix without
            active-set tables).
    """

    scalars: FloatArray
    wheels: FloatArray
    kinv: FloatArray
    wmat: FloatArray
    ops: FloatArray


@functools.lru_cache(maxsize=64)
def kernel_constants(robot: OmniRobot, params: PhysicsParams) -> KernelConstants:
    """The compiled kernel's constants of a robot and parameters (computed once per pair).

    Args:
        robot: Wheel geometry and the actuator limit.
        params: Physical parameters.

    Returns:
        The record; its arrays are read-only.
    """
    c = traction_constants(robot, params)
    s = np.zeros(N_SCALARS)
    dm = c.damping_matrix
    s[SUBSTEPS] = params.substeps
    s[DT] = c.substep_s
    s[D00], s[D01], s[D10], s[D11] = dm[0, 0], dm[0, 1], dm[1, 0], dm[1, 1]
    s[RHO], s[WB] = c.wheel_radius_m, c.wheel_distance_m
    s[DTJ], s[IB] = c.drive_gain_rad_s_per_nm, 1.0 / c.beta
    s[CW], s[CS] = c.wheel_compliance_linear, c.wheel_compliance_saturated
    s[DQ] = c.drive_gain_rad_s_per_nm * c.torque_limit_nm
    s[KP], s[KIDT] = c.speed_loop_kp, c.integral_gain_nm_per_rad_s
    s[LMAX], s[TMAX] = c.impulse_limit_n_s, c.torque_limit_nm
    s[MH], s[IH] = c.mass_kg / c.substep_s, c.moment_kg_m2 / c.substep_s
    s[M_INV], s[I_INV] = 1.0 / c.mass_kg, 1.0 / c.moment_kg_m2
    s[QDOT_MAX] = c.wheel_speed_limit_rad_s
    s[PERIOD] = params.control_period_s
    s[ACCEL_BOUND] = params.friction_coefficient * params.gravity_m_s2
    s[CONTACT_MARGIN] = CONTACT_MARGIN_M
    s[FREE_LIMIT] = params.arena_half_size_m - params.chassis_radius_m
    s[CONTACT_LIMIT] = s[FREE_LIMIT] - CONTACT_TOLERANCE_M
    s[ACTIVE_SET] = 0.0 if c.active_set_inverse is None else 1.0
    wheels = np.zeros((N_WHEEL_ROWS, c.n_wheels))
    wheels[W_DX], wheels[W_DY] = c.directions[:, 0], c.directions[:, 1]
    wheels[W_AX], wheels[W_AY], wheels[W_AW] = c.twist_response
    wheels[W_DIAG_LIN], wheels[W_DIAG_SAT] = c.diagonal_linear, c.diagonal_saturated
    n = c.n_wheels
    ops = np.zeros((1, n, n)) if c.active_set_inverse is None else c.active_set_inverse
    return KernelConstants(
        scalars=_frozen(s),
        wheels=_frozen(wheels),
        kinv=_frozen(c.effective_mass_inverse),
        wmat=_frozen(c.chassis_response),
        ops=_frozen(ops),
    )
