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
    "chassis_response",
    "inverse_mass",
    "kernel_constants",
    "traction_constants",
]

#: Gauss-Seidel sweeps of the fallback traction solve (step 6b of :mod:`omni_gym.sim.traction`).
PGS_SWEEPS = 4
#: Robots with more wheels skip the active-set solve (it precomputes 3ⁿ matrices) for step 6b.
MAX_ACTIVE_SET_WHEELS = 6
#: Extra distance (m) kept between the chassis and a wall before a period runs without pymunk.
CONTACT_MARGIN_M = 0.01
#: Entries of the damping matrix below this are roundoff of zero for the free-period test: an
#: isotropic, uncoupled damping then keeps the |v_x| + |v_y| bound (its error, a relative 1e-14
#: of the travel, is far below the contact margin).
_DAMPING_ROUNDOFF = 1e-14
#: A chassis closer than this to a wall face after a substep counts as touching it (m).
CONTACT_TOLERANCE_M = 1e-3


@dataclass(frozen=True)
class TractionConstants:
    """Constants of the substep equations, in the body frame; arrays are read-only float64.

    Attributes:
        n_wheels: Number of wheels ``n``.
        substep_s: Substep ``h`` (s).
        mass_kg: ``m`` (kg).
        moment_kg_m2: Chassis moment ``I`` (kg·m², :attr:`PhysicsParams.chassis_moment_kg_m2`).
        directions: Constrained directions ``a_i`` (n×2), along which traction acts (``d_i``
            for omni wheels).
        rim_factors: ``ρ_i' = ρ_i |sin γ_i|`` (n, m): contact speed along ``a_i`` per rad/s.
        generalized_directions: ``G`` (n×3), rows ``(a_i, p_i × a_i)``: contact speeds along
            ``a_i`` are ``G ξ`` (rows ``(d_i, −b)`` for the paper's robot).
        twist_response: ``M⁻¹ Gᵀ`` (3×n): the chassis twist change per unit impulse (1/kg, …).
        chassis_response: ``W = G M⁻¹ Gᵀ`` (n×n, 1/kg).
        damping_matrix: ``D`` (3×3), the implicit roller damping of step 2.
        damping_couples: Whether ``D`` couples translation and rotation (some ``p_i × e_i ≠ 0``).
        beta: ``β = 1 + h k_p / J_w`` of the implicit P term.
        drive_gain_rad_s_per_nm: ``h / J_w`` (rad/s per N·m).
        wheel_compliance_linear: ``c_i = ρ_i' / (J_w β)`` (n): wheel-speed change per unit
            impulse with the motor in its linear range.
        wheel_compliance_saturated: ``ρ_i' / J_w`` (n): the same with the torque saturated.
        effective_mass_matrix: ``K = diag(ρ_i' c_i) + W`` (n×n): slip change per unit impulse.
        effective_mass_inverse: ``K⁻¹`` (n×n, N·s per m/s).
        active_set_inverse: ``A_P⁻¹`` for every wheel pattern ``P`` of step 6a (3ⁿ×n×n), or
            ``None`` for more than :data:`MAX_ACTIVE_SET_WHEELS` wheels. Index
            ``Σ_i k_i 3^i`` with ``k_i = 0`` rolling, motor linear (row of ``K``), ``1`` rolling,
            motor saturated (diagonal ``ρ_i'²/J_w`` instead of ``ρ_i'²/(J_w β)``), ``2`` sliding
            (unit row: ``λ_i`` given). Index 0 is ``K⁻¹``.
        diagonal_linear: ``K_ii`` (n), for the Gauss-Seidel solve.
        diagonal_saturated: ``ρ_i'²/J_w + W_ii`` (n), the same with the torque saturated.
        impulse_limit_n_s: Coulomb bound ``λ_max = μ m g h / n`` (N·s).
        torque_limit_nm: ``τ_max`` (N·m).
        speed_loop_kp: ``k_p`` (N·m per rad/s).
        integral_gain_nm_per_rad_s: ``h k_i`` (N·m per rad/s), the integrator increment gain.
        wheel_speed_limit_rad_s: ``q̇_max`` (rad/s).
    """

    n_wheels: int
    substep_s: float
    mass_kg: float
    moment_kg_m2: float
    directions: FloatArray = field(repr=False)
    rim_factors: FloatArray = field(repr=False)
    generalized_directions: FloatArray = field(repr=False)
    twist_response: FloatArray = field(repr=False)
    chassis_response: FloatArray = field(repr=False)
    damping_matrix: FloatArray = field(repr=False)
    damping_couples: bool
    beta: float
    drive_gain_rad_s_per_nm: float
    wheel_compliance_linear: FloatArray = field(repr=False)
    wheel_compliance_saturated: FloatArray = field(repr=False)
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
    """``a`` as a new read-only float64 array."""
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


def inverse_mass(params: PhysicsParams) -> FloatArray:
    """The chassis' ``M⁻¹ = diag(1/m, 1/m, 1/I)`` (3×3; 1/kg, 1/kg, 1/(kg·m²))."""
    m = params.mass_kg
    return np.diag([1.0 / m, 1.0 / m, 1.0 / params.chassis_moment_kg_m2])


def chassis_response(
    robot: OmniRobot, params: PhysicsParams
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``G`` (n×3, rows ``(a_i, p_i × a_i)``), ``M⁻¹ Gᵀ`` (3×n) and ``W = G M⁻¹ Gᵀ`` (n×n, 1/kg).

    The one source of these for the substep and :func:`omni_gym.sim.accel.reflected_inertia`.
    """
    a = np.array(robot.constrained_directions, dtype=np.float64)
    g = np.concatenate([a, np.array(robot.moment_arms)[:, None]], axis=1)
    twist_response = inverse_mass(params) @ g.T
    return g, twist_response, g @ twist_response


def _damping(robot: OmniRobot, params: PhysicsParams) -> tuple[FloatArray, bool]:
    """The roller damping ``D`` of step 2, and whether it couples translation and rotation.

    Without free moment arms (``p_i × e_i = 0``) ``D`` is ``(I₂ + (h c_r/m) Σ e_i e_iᵀ)⁻¹ ⊕ 1``.
    """
    h, m, cr = params.substep_s, params.mass_kg, params.roller_damping_n_s_m
    e = np.array(robot.roller_directions, dtype=np.float64)
    f = np.array(robot.free_moment_arms, dtype=np.float64)
    out = np.eye(3)
    if not f.any():
        out[:2, :2] = np.linalg.inv(np.eye(2) + (h * cr / m) * (e.T @ e))
        return out, False
    rows = np.concatenate([e, f[:, None]], axis=1)
    coupled = np.linalg.inv(np.eye(3) + h * cr * (inverse_mass(params) @ (rows.T @ rows)))
    return np.asarray(coupled, dtype=np.float64), True


def traction_constants(robot: OmniRobot, params: PhysicsParams) -> TractionConstants:
    """The constants of the substep equations of a robot and parameters."""
    n, h, m = robot.n_wheels, params.substep_s, params.mass_kg
    moment = params.chassis_moment_kg_m2
    jw, kp = params.wheel_inertia_kg_m2, params.speed_loop_kp
    rim = np.array(robot.rim_factors, dtype=np.float64)
    g, twist_response, w = chassis_response(robot, params)
    damping, couples = _damping(robot, params)
    beta = 1.0 + h * kp / jw
    c_lin = rim / (jw * beta)
    c_sat = rim / jw
    k = np.diag(rim * c_lin) + w
    active_set_inverse = None
    if n <= MAX_ACTIVE_SET_WHEELS:
        # Wheel classes of every pattern, k[P, i] = (P // 3^i) % 3.
        k_cls = (np.arange(3**n)[:, None] // 3 ** np.arange(n)[None, :]) % 3
        a_mats = np.empty((3**n, n, n))
        for index, cls in enumerate(k_cls):
            a_mats[index] = np.diag(rim * np.where(cls == 1, c_sat, c_lin)) + w
            a_mats[index][cls == 2] = np.eye(n)[cls == 2]
        active_set_inverse = _frozen(np.linalg.inv(a_mats))
    return TractionConstants(
        n_wheels=n,
        substep_s=h,
        mass_kg=m,
        moment_kg_m2=moment,
        directions=_frozen(g[:, :2]),
        rim_factors=_frozen(rim),
        generalized_directions=_frozen(g),
        twist_response=_frozen(twist_response),
        chassis_response=_frozen(w),
        damping_matrix=_frozen(damping),
        damping_couples=couples,
        beta=beta,
        drive_gain_rad_s_per_nm=h / jw,
        wheel_compliance_linear=_frozen(c_lin),
        wheel_compliance_saturated=_frozen(c_sat),
        effective_mass_matrix=_frozen(k),
        effective_mass_inverse=_frozen(np.linalg.inv(k)),
        active_set_inverse=active_set_inverse,
        diagonal_linear=_frozen(np.diag(k)),
        diagonal_saturated=_frozen(rim * c_sat + np.diag(w)),
        impulse_limit_n_s=params.friction_coefficient * m * params.gravity_m_s2 * h / n,
        torque_limit_nm=params.motor_torque_limit_nm,
        speed_loop_kp=kp,
        integral_gain_nm_per_rad_s=h * params.speed_loop_ki,
        wheel_speed_limit_rad_s=robot.wheel_speed_limit_rad_s,
    )


# --- The compiled kernel's record ----------------------------------------------------------------

# Names of the entries of KernelConstants.scalars (indices generated in this order).
(
    SUBSTEPS, DT, D00, D01, D02, D10, D11, D12, D20, D21, D22, DAMP_COUPLED, DTJ, IB, DQ, KP,
    KIDT, LMAX, TMAX, MH, IH, M_INV, I_INV, QDOT_MAX, PERIOD, ACCEL_BOUND, SPIN_WEIGHT,
    SPIN_ACCEL_BOUND, CONTACT_MARGIN, FREE_LIMIT, CONTACT_LIMIT, CHASSIS_BOX, BOX_A, BOX_C,
    WALL_LIMIT, ACTIVE_SET,
) = range(36)  # fmt: skip
N_SCALARS = 36
# Names of the rows of KernelConstants.wheels (one column per wheel).
(
    W_GX, W_GY, W_GW, W_RIM, W_CW, W_CS, W_AX, W_AY, W_AW, W_DIAG_LIN, W_DIAG_SAT,
) = range(11)  # fmt: skip
N_WHEEL_ROWS = 11


class KernelConstants(NamedTuple):
    """What the compiled kernels read, as a record of arrays (numba passes it by reference).

    Attributes:
        scalars: The scalars by the names above, each set by :func:`kernel_constants`: ``S``,
            ``h`` (``DT``), ``D`` (``D00`` … ``D22``) and whether it couples (``DAMP_COUPLED``),
            the substep's products (``DTJ`` ``h/J_w``, ``IB`` ``1/β``, ``DQ`` ``h τ_max / J_w``,
            ``KIDT`` ``h k_i``, ``MH`` ``m/h``, ``IH`` ``I/h``, …), the free-period test's
            bounds (``SPIN_WEIGHT`` ``I/m`` for a coupled or anisotropic damping, else 0), the
            wall limits and the flags ``CHASSIS_BOX`` and ``ACTIVE_SET`` (1.0 or 0.0).
        wheels: Per-wheel rows ``(11, n)`` by the ``W_`` names: ``G`` (``W_GX`` … ``W_GW``),
            ``ρ_i'``, ``ρ_i'/(J_w β)`` (``W_CW``), ``ρ_i'/J_w`` (``W_CS``), ``M⁻¹ Gᵀ`` (``W_AX``
            … ``W_AW``), ``K_ii`` and ``ρ_i'²/J_w + W_ii``.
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
    """The compiled kernel's read-only constants of a robot and parameters (cached per pair)."""
    c = traction_constants(robot, params)
    s = np.zeros(N_SCALARS)
    dm = c.damping_matrix
    s[SUBSTEPS] = params.substeps
    s[DT] = c.substep_s
    s[D00 : D22 + 1] = dm.ravel()  # D00 ... D22 in row-major order
    s[DAMP_COUPLED] = 1.0 if c.damping_couples else 0.0
    s[DTJ], s[IB] = c.drive_gain_rad_s_per_nm, 1.0 / c.beta
    s[DQ] = c.drive_gain_rad_s_per_nm * c.torque_limit_nm
    s[KP], s[KIDT] = c.speed_loop_kp, c.integral_gain_nm_per_rad_s
    s[LMAX], s[TMAX] = c.impulse_limit_n_s, c.torque_limit_nm
    s[MH], s[IH] = c.mass_kg / c.substep_s, c.moment_kg_m2 / c.substep_s
    s[M_INV], s[I_INV] = 1.0 / c.mass_kg, 1.0 / c.moment_kg_m2
    s[QDOT_MAX] = c.wheel_speed_limit_rad_s
    s[PERIOD] = params.control_period_s
    s[ACCEL_BOUND] = params.friction_coefficient * params.gravity_m_s2
    # A symmetric layout (mecanum4) cancels the coupling Σ f_i e_i and damps every linear
    # direction alike; roundoff-level entries count as zero here.
    tol = _DAMPING_ROUNDOFF
    isotropic = abs(dm[0, 1]) <= tol and abs(dm[1, 0]) <= tol and abs(dm[0, 0] - dm[1, 1]) <= tol
    spin = max(abs(dm[0, 2]), abs(dm[1, 2]), abs(dm[2, 0]), abs(dm[2, 1]))
    if spin > tol or not isotropic:
        # Such a damping may turn the velocity or trade spin for speed, so the free-period test
        # bounds the speed by energy: the damping never raises ½m|v|² + ½Iω², so never
        # S = √(|v|² + (I/m) ω²); the traction raises |v| by at most μ g per second and ω by at
        # most μ m g r / I (r the wheels' reach), so S by at most μ g (1 + r √(m/I)).
        s[SPIN_WEIGHT] = c.moment_kg_m2 / c.mass_kg
        s[SPIN_ACCEL_BOUND] = s[ACCEL_BOUND] * (
            1.0 + robot.reach_m * np.sqrt(c.mass_kg / c.moment_kg_m2)
        )
    s[CONTACT_MARGIN] = CONTACT_MARGIN_M
    s[FREE_LIMIT] = params.arena_half_size_m - params.chassis_bounding_radius_m
    s[CONTACT_LIMIT] = s[FREE_LIMIT] - CONTACT_TOLERANCE_M
    if params.chassis_box_m is not None:
        s[CHASSIS_BOX] = 1.0
        s[BOX_A], s[BOX_C] = params.chassis_box_m
    s[WALL_LIMIT] = params.arena_half_size_m - CONTACT_TOLERANCE_M
    s[ACTIVE_SET] = 0.0 if c.active_set_inverse is None else 1.0
    wheels = np.zeros((N_WHEEL_ROWS, c.n_wheels))
    g = c.generalized_directions
    wheels[W_GX], wheels[W_GY], wheels[W_GW] = g[:, 0], g[:, 1], g[:, 2]
    wheels[W_RIM] = c.rim_factors
    wheels[W_CW], wheels[W_CS] = c.wheel_compliance_linear, c.wheel_compliance_saturated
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
