"""The pymunk world of one omni robot: chassis, velocity-saturated wheel motors, traction.

Top-down pymunk ``Space`` with zero gravity (``DESIGN.md``, "Physics"). SI units; frames and signs
as in :mod:`omni_gym.model.robot`: wheel ``i`` at angle ``α_i`` and distance ``b``, radius
``ρ``, drive direction ``d_i = (sin α_i, −cos α_i)`` and roller (free) direction
``e_i = (cos α_i, sin α_i)`` in the body frame B, so that a rolling wheel satisfies ``ρ·q̇_i =
d_i·ᴮv − b·ω``.

State: chassis pose ``(x, y, φ)`` and world velocity ``(v_x, v_y, ω)``; wheel speeds ``q̇_i``
(what the encoders measure); the PI integral torques ``y_i = k_i ∫ e_i dt`` of the speed loops.

One control period ``T`` (:meth:`OmniPhysics.step`): the actuator clips the command,
``ū_i = clip(u_i, ±q̇_max)`` (the saturation of the paper), held for the period. Then ``S``
substeps of ``h = T/S``, each the following sequence (every constant is in
:class:`TractionConstants`, so the batched version can run the same equations on arrays):

1. Body-frame velocity ``ᴮv = R(φ)ᵀ v``.
2. Roller damping, implicit: ``ᴮv ← D ᴮv`` with ``D = (I₂ + (h c_r/m) Σ_i e_i e_iᵀ)⁻¹``
   (``c_r`` = :attr:`PhysicsParams.roller_damping_n_s_m`; no torque, since ``e_i ∥ r_i``).
3. Motor drive ``m_i = k_p ū_i + y_i`` (N·m) and implicit predictor
   ``q̃_i = (q̇_i + h m_i / J_w) / β``, ``β = 1 + h k_p / J_w``: the wheel speed at the end of the
   substep with the P term taken backward-Euler (so the loop is stable for any ``h``) and no
   traction yet.
4. Slip ``s_i = ρ q̃_i − (d_i·ᴮv − b ω)`` (rim speed ahead of the contact point, m/s).
5. Wheel-ground impulses ``λ = K⁻¹ s`` (N·s, along ``d_i``, positive pushes the chassis along
   ``+d_i`` and brakes the wheel), ``K = (ρ²/(J_w β)) I_n + G M⁻¹ Gᵀ``, ``G`` the ``n×3`` matrix
   with rows ``g_i = (d_i, −b)`` and ``M = diag(m, m, I)``. This is the impulse that makes every
   slip zero at the end of the substep, coupling the wheels through the chassis; ``K`` is
   constant in the body frame (isotropic chassis), so ``K⁻¹`` is precomputed. The wheels then
   reach ``q̇⁺_i = q̃_i − (ρ/(J_w β)) λ_i`` with motor torque ``τ_i = m_i − k_p q̇⁺_i``.
6. If every ``|τ_i| ≤ τ_max`` and every ``|λ_i| ≤ λ_max = μ N_i h`` (Coulomb, ``N_i = m g/n``),
   step 5 is the exact solution (the common case). Otherwise:

   a. Active sets. Each wheel is rolling with its motor linear, rolling with its motor at
      ``±τ_max`` (a constant torque: predictor ``q̂_i = q̇_i ± h τ_max / J_w``, diagonal term
      ``ρ²/J_w``), or sliding with ``λ_i = ±λ_max``. For a given pattern the impulses are one
      linear solve with a precomputed inverse (3ⁿ patterns); the pattern is corrected wheel by
      wheel until it is consistent with its own solution, which is then exact. The first
      guess is the previous substep's pattern, so one solve is the usual cost.
   b. Fallback if the pattern does not settle within ``2n + 2`` solves (not observed in
      practice) or for more than :data:`MAX_ACTIVE_SET_WHEELS` wheels: projected Gauss-Seidel
      (:data:`PGS_SWEEPS` sweeps), each wheel solved exactly for its own ``λ_i`` given the
      others and projected onto ``[−λ_max, λ_max]``; ``K`` is strongly diagonally dominant
      (light wheels), so the residual slip of rolling wheels shrinks fast.

   Either way ``|λ_i| ≤ λ_max`` holds exactly, so a wheel can only push the chassis with
   ``μ N_i``, and the motors' torques stay within ``±τ_max``.
7. Chassis ``(ᴮv, ω) += M⁻¹ Gᵀ λ``; wheels ``q̇_i ← q̇⁺_i``.
8. PI integrator with anti-windup: ``y_i += h k_i (ū_i − q̇⁺_i)`` unless the motor saturated in
   the direction of the error (conditional integration), then ``|y_i| ≤ τ_max``.
9. The substep's velocity change, rotated to the world frame, goes to pymunk as a force
   ``F = m (R(φ) ᴮv⁺ − v) / h`` and torque ``(I/h)(ω⁺ − ω)``. ``space.step(h)`` moves the pose
   with the velocity from the start of the substep (``x += v h``, ``φ += ω h``), adds ``F h/m``
   and then resolves the wall contacts (static thick segments, inelastic). Because the contact
   solve comes after the traction, the wheels cannot push the chassis into a wall, and pymunk's
   positional correction (hidden state that pickling loses) is switched off (see
   :data:`COLLISION_BIAS`). A period in which the chassis provably cannot reach a wall (travel
   ``≤ (|v| + μ g T) T``, since the traction bounds the acceleration by ``μ g`` and the roller
   damping only brakes) does the same float operations without calling pymunk: bit-identical
   to pymunk's integrator for a free body (tested) and several times cheaper. For a three-wheel
   robot such a period runs compiled (:mod:`omni_gym.sim.kernel`, numba), the same
   operations in the same order, bit for bit (tested), about 20 times faster again.

Determinism: single-threaded pymunk, fixed substeps and fixed solver sweeps, so the same inputs
give bit-identical results; :meth:`OmniPhysics.snapshot` / :meth:`OmniPhysics.restore` and pickling
carry the full state, including pymunk's contact cache.
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pymunk
from numpy.typing import ArrayLike

from omni_gym.model.robot import FloatArray, OmniRobot
from omni_gym.sim import kernel as physics_jit
from omni_gym.sim.constants import (
    MAX_ACTIVE_SET_WHEELS,
    PGS_SWEEPS,
    TractionConstants,
    _kernel_tables,
    traction_constants,
)
from omni_gym.sim.params import (
    MAX_SUBSTEP_S,
    PhysicsParams,
    motor_torque_limit_from_rating,
    wheel_inertia_from_parts,
)
from omni_gym.validation import finite_vector as _finite_vector

__all__ = [
    "MAX_ACTIVE_SET_WHEELS",
    "MAX_SUBSTEP_S",
    "PGS_SWEEPS",
    "OmniPhysics",
    "PhysicsParams",
    "PhysicsState",
    "TractionConstants",
    "add_arena_walls",
    "motor_torque_limit_from_rating",
    "traction_constants",
    "wheel_inertia_from_parts",
]

# --- Geometry of the arena and contact handling (our choices) ---------------------------------

#: Radius of the static wall segments (m): thick walls, a robot cannot tunnel through 0.5 m.
WALL_RADIUS_M = 0.5
#: Friction coefficient of the chassis bumper against a wall (pymunk multiplies both shapes').
BUMPER_FRICTION = 0.5
#: Extra distance (m) kept between the chassis and a wall before a period runs without pymunk.
CONTACT_MARGIN_M = 0.01
#: A chassis closer than this to a wall face after a substep counts as touching it (m).
CONTACT_TOLERANCE_M = 1e-3
#: pymunk's ``collision_bias`` (overlap fraction left after 1 s): 1 disables its positional
#: correction. pymunk keeps that correction as a per-body bias velocity that its pickling does not
#: save, so with it a snapshot taken in contact would not continue bit-identically. Not needed:
#: the traction acts as a force, which pymunk applies after moving the pose and before solving
#: the contacts, so the wheels never push the chassis into a wall; an overlap only arises at
#: impact and is at most one substep's travel (under 3 mm at the robot's top speed).
COLLISION_BIAS = 1.0

# Chipmunk's C functions, which pymunk exposes as ``pymunk.cp``; the pymunk substep uses them
# directly when available (same calls, less wrapper overhead) and the public API otherwise.
_CP: Any = getattr(pymunk, "cp", None)
_FAST_IO = _CP is not None and all(
    hasattr(_CP, name)
    for name in (
        "cpBodySetForce",
        "cpBodySetTorque",
        "cpSpaceStep",
        "cpBodyGetPosition",
        "cpBodyGetVelocity",
        "cpBodyGetAngle",
        "cpBodyGetAngularVelocity",
    )
)


@dataclass(frozen=True)
class PhysicsState:
    """Full state of an :class:`OmniPhysics`, from :meth:`OmniPhysics.snapshot`.

    Attributes:
        robot: The robot the state belongs to.
        params: The parameters the state belongs to.
        pose: ``(x, y, φ)`` (m, m, rad; φ unwrapped).
        velocity_world: ``(v_x, v_y)`` (m/s, world frame).
        angular_velocity: ``ω`` (rad/s).
        wheel_speeds: ``q̇_i`` (rad/s).
        integral_torques_nm: PI integrator states ``y_i = k_i ∫ e_i`` (N·m).
        applied_cmd: Last command after the actuator clip (rad/s).
        clipped: Whether the actuator clipped in the last step.
        wall_contact: Whether the chassis touched a wall in the last step.
        steps: Control periods since :meth:`OmniPhysics.reset`.
        space_blob: The pickled pymunk space (bodies, shapes and its contact cache).
    """

    robot: OmniRobot
    params: PhysicsParams
    pose: tuple[float, float, float]
    velocity_world: tuple[float, float]
    angular_velocity: float
    wheel_speeds: tuple[float, ...]
    integral_torques_nm: tuple[float, ...]
    applied_cmd: tuple[float, ...]
    clipped: bool
    wall_contact: bool
    steps: int
    space_blob: bytes = field(repr=False)


class OmniPhysics:
    """pymunk simulation of one omni robot in a walled square arena.

    The equations are in the module docstring. The authoritative state is held in Python
    floats (so read-outs are cheap); the pymunk body is brought up to date before pymunk steps
    (near a wall) and when :attr:`space` is read.

    Args:
        robot: Wheel geometry, including the actuator limit ``q̇_max``.
        params: Physical parameters.
        contact_free_fast_path: Integrate contact-free periods in floats instead of calling
            pymunk (same numbers, faster). ``False`` steps pymunk every substep.
        compiled_kernel: Run contact-free periods of a three-wheel robot with the compiled
            kernel of :mod:`omni_gym.sim.kernel` when numba is available (same numbers, about
            20x faster). ``False`` always interprets.

    Raises:
        ValueError: If ``params.chassis_radius_m`` does not exceed ``robot.wheel_distance_m``.

    Example:
        >>> phys = OmniPhysics(OmniRobot.paper())
        >>> phys.reset((0.0, 0.0, 0.0))
        >>> for _ in range(20):
        ...     phys.step([3.0, 3.0, 3.0])
        >>> bool(phys.angular_velocity < 0.0)  # positive wheel speeds turn clockwise
        True
    """

    def __init__(
        self,
        robot: OmniRobot,
        params: PhysicsParams = PhysicsParams(),  # noqa: B008  (frozen, so sharing is safe)
        *,
        contact_free_fast_path: bool = True,
        compiled_kernel: bool = True,
    ) -> None:
        if not isinstance(robot, OmniRobot):
            raise ValueError(f"robot must be an OmniRobot, got {type(robot).__name__}")
        if not isinstance(params, PhysicsParams):
            raise ValueError(f"params must be a PhysicsParams, got {type(params).__name__}")
        if params.chassis_radius_m <= robot.wheel_distance_m:
            raise ValueError(
                f"chassis_radius_m ({params.chassis_radius_m}) must exceed the robot's "
                f"wheel_distance_m ({robot.wheel_distance_m}): the wheels must lie inside the "
                "chassis"
            )
        self._robot = robot
        self._params = params
        self._fast_path = bool(contact_free_fast_path)
        self._compiled = bool(compiled_kernel)
        self._build_kernel_constants()
        n = robot.n_wheels
        self._x = self._y = self._a = 0.0
        self._vx = self._vy = self._w = 0.0
        self._q: list[float] = [0.0] * n
        self._yi: list[float] = [0.0] * n
        self._u: tuple[float, ...] = (0.0,) * n
        self._clipped = False
        self._contact = False
        self._steps = 0
        self._space, self._body = self._build_space()
        self._body_dirty = True

    # --- construction -------------------------------------------------------------------------

    def _build_kernel_constants(self) -> None:
        p = self._params
        k = _kernel_tables(self._robot, p)
        self._c = k.constants
        self._dx, self._dy, self._kinv, self._resp = k.dx, k.dy, k.kinv, k.resp
        self._w_mat, self._w3, self._diag_lin, self._diag_sat = (
            k.w_mat,
            k.w3,
            k.diag_lin,
            k.diag_sat,
        )
        self._damp, self._ops, self._ops3 = k.damp, k.ops, k.ops3
        self._as_consts, self._force_consts, self._k3 = k.as_consts, k.force_consts, k.k3
        self._jit = k.jit if self._compiled and physics_jit.JIT_ENABLED else None
        # Distance a chassis centre may be from the origin along x or y without touching a wall.
        self._free_limit = p.arena_half_size_m - p.chassis_radius_m
        self._contact_limit = self._free_limit - CONTACT_TOLERANCE_M
        self._accel_bound = p.friction_coefficient * p.gravity_m_s2

    def _build_space(self) -> tuple[pymunk.Space, pymunk.Body]:
        p, c = self._params, self._c
        space = pymunk.Space()  # not threaded: one solver thread, deterministic
        space.gravity = (0.0, 0.0)
        space.collision_bias = COLLISION_BIAS
        body = pymunk.Body(c.mass_kg, c.moment_kg_m2)
        chassis = pymunk.Circle(body, p.chassis_radius_m)
        chassis.friction = BUMPER_FRICTION
        chassis.elasticity = 0.0
        space.add(body, chassis)
        add_arena_walls(space, p.arena_half_size_m)
        return space, body

    # --- public API ---------------------------------------------------------------------------

    @property
    def robot(self) -> OmniRobot:
        """The robot's kinematics."""
        return self._robot

    @property
    def params(self) -> PhysicsParams:
        """The physical parameters."""
        return self._params

    @property
    def constants(self) -> TractionConstants:
        """The precomputed constants of the substep equations."""
        return self._c

    @property
    def space(self) -> pymunk.Space:
        """The pymunk space (its body is synchronised only while pymunk steps; do not edit)."""
        self._sync_body()
        return self._space

    def reset(
        self,
        pose: Sequence[float],
        twist_body: Sequence[float] = (0.0, 0.0, 0.0),
        wheel_speeds: Sequence[float] | None = None,
    ) -> None:
        """Place the robot and clear the motor loops and the pymunk contact history.

        Args:
            pose: ``(x, y, φ)`` in the world frame (m, m, rad); the chassis must lie inside the
                arena.
            twist_body: Initial body twist ``(ᴮv_x, ᴮv_y, ω)`` (m/s, m/s, rad/s).
            wheel_speeds: Initial wheel speeds (rad/s); default: the rolling (no-slip) speeds of
                ``twist_body``, ``IK @ twist``.

        Raises:
            ValueError: On wrong shapes, non-finite values or a pose that overlaps a wall.
        """
        n = self._c.n_wheels
        x, y, a = _finite_vector(pose, 3, "pose")
        twist = _finite_vector(twist_body, 3, "twist_body")
        if wheel_speeds is None:
            q = [float(v) for v in self._robot.IK @ np.asarray(twist)]
        else:
            q = _finite_vector(wheel_speeds, n, "wheel_speeds")
        if abs(x) > self._free_limit or abs(y) > self._free_limit:
            raise ValueError(
                f"pose {(x, y)} puts the chassis (radius {self._params.chassis_radius_m} m) into "
                f"a wall; |x| and |y| must be at most {self._free_limit} m"
            )
        ca, sa = math.cos(a), math.sin(a)
        self._x, self._y, self._a = x, y, a
        self._vx = ca * twist[0] - sa * twist[1]
        self._vy = sa * twist[0] + ca * twist[1]
        self._w = twist[2]
        self._q = q
        self._yi = [0.0] * n
        self._u = (0.0,) * n
        self._clipped = False
        self._contact = False
        self._steps = 0
        self._space, self._body = self._build_space()  # a fresh space: no contact history
        self._body_dirty = True

    def step(self, wheel_cmd: ArrayLike) -> None:
        """Advance one control period with a wheel-speed command.

        Args:
            wheel_cmd: Commanded wheel speeds (rad/s), shape ``(n,)``. The actuator clips each to
                ``±q̇_max`` (see :attr:`last_applied_cmd`, :attr:`last_clipped`).

        Raises:
            ValueError: On a wrong shape or non-finite entries; the state is then unchanged.
        """
        cmd = _finite_vector(wheel_cmd, self._c.n_wheels, "wheel_cmd")
        lim = self._c.wheel_speed_limit_rad_s
        u = [lim if v > lim else (-lim if v < -lim else v) for v in cmd]
        self._clipped = u != cmd
        self._u = tuple(u)
        self._contact = False
        # Contact-free test (step 9): the chassis centre moves at most (|v| + μ g T) T in this
        # period (|v_x| + |v_y| bounds |v|); add a margin and compare with the nearest wall.
        period = self._params.control_period_s
        reach = (abs(self._vx) + abs(self._vy) + self._accel_bound * period) * period
        use_pymunk = (
            not self._fast_path
            or max(abs(self._x), abs(self._y)) + reach + CONTACT_MARGIN_M >= self._free_limit
        )
        if use_pymunk:
            self._sync_body()
        if self._jit is not None and not use_pymunk:
            self._run_period_compiled()
        elif self._k3 is not None:
            self._run_period_3(self._u, use_pymunk)
        else:
            self._run_period_n(self._u, use_pymunk)
        self._body_dirty = not use_pymunk
        self._steps += 1

    # --- read-outs ----------------------------------------------------------------------------

    @property
    def pose(self) -> tuple[float, float, float]:
        """``(x, y, φ)`` in the world frame (m, m, rad); φ is unwrapped (not folded to ±π)."""
        return (self._x, self._y, self._a)

    @property
    def velocity_world(self) -> tuple[float, float]:
        """Chassis velocity ``(v_x, v_y)`` in the world frame (m/s)."""
        return (self._vx, self._vy)

    @property
    def angular_velocity(self) -> float:
        """Chassis angular velocity ``ω`` (rad/s, counter-clockwise positive)."""
        return self._w

    @property
    def twist_body(self) -> FloatArray:
        """Body twist ``(ᴮv_x, ᴮv_y, ω)`` (m/s, m/s, rad/s)."""
        ca, sa = math.cos(self._a), math.sin(self._a)
        return np.array(
            [ca * self._vx + sa * self._vy, ca * self._vy - sa * self._vx, self._w],
            dtype=np.float64,
        )

    @property
    def wheel_speeds(self) -> FloatArray:
        """Measured (encoder) wheel speeds ``q̇_i`` (rad/s), shape ``(n,)``."""
        return np.array(self._q, dtype=np.float64)

    @property
    def wheel_slip_m_s(self) -> FloatArray:
        """Slip ``ρ q̇_i − (d_i·ᴮv − b ω)`` of each wheel (m/s); positive: rim runs ahead."""
        rho = self._c.wheel_radius_m
        contact = self._c.generalized_directions @ self.twist_body
        return np.asarray(rho * np.array(self._q) - contact, dtype=np.float64)

    @property
    def integral_torques_nm(self) -> FloatArray:
        """PI integrator states ``y_i`` (N·m), shape ``(n,)``."""
        return np.array(self._yi, dtype=np.float64)

    @property
    def last_applied_cmd(self) -> FloatArray:
        """The last command after the actuator's clip to ``±q̇_max`` (rad/s), shape ``(n,)``."""
        return np.array(self._u, dtype=np.float64)

    @property
    def last_clipped(self) -> bool:
        """Whether the actuator clipped any wheel of the last command."""
        return self._clipped

    @property
    def wall_contact(self) -> bool:
        """Whether the chassis touched a wall (within 1 mm) during the last step."""
        return self._contact

    @property
    def time_s(self) -> float:
        """Simulated time since :meth:`reset` (s)."""
        return self._steps * self._params.control_period_s

    # --- state --------------------------------------------------------------------------------

    def snapshot(self) -> PhysicsState:
        """The full state; :meth:`restore` of it continues bit-for-bit identically."""
        return PhysicsState(
            robot=self._robot,
            params=self._params,
            pose=(self._x, self._y, self._a),
            velocity_world=(self._vx, self._vy),
            angular_velocity=self._w,
            wheel_speeds=tuple(self._q),
            integral_torques_nm=tuple(self._yi),
            applied_cmd=self._u,
            clipped=self._clipped,
            wall_contact=self._contact,
            steps=self._steps,
            space_blob=pickle.dumps(self._space),
        )

    def restore(self, state: PhysicsState) -> None:
        """Return to a state taken by :meth:`snapshot` (of this or an identical simulation).

        Raises:
            ValueError: If the state belongs to another robot or other parameters.
        """
        if not isinstance(state, PhysicsState):
            raise ValueError(f"state must be a PhysicsState, got {type(state).__name__}")
        if state.robot != self._robot or state.params != self._params:
            raise ValueError("state belongs to a simulation with another robot or parameters")
        self._x, self._y, self._a = state.pose
        self._vx, self._vy = state.velocity_world
        self._w = state.angular_velocity
        self._q = list(state.wheel_speeds)
        self._yi = list(state.integral_torques_nm)
        self._u = state.applied_cmd
        self._clipped = state.clipped
        self._contact = state.wall_contact
        self._steps = state.steps
        self._space = pickle.loads(state.space_blob)
        self._body = _dynamic_body(self._space)
        self._body_dirty = True

    #: Attributes that make up the dynamic state; everything else is derived from robot/params.
    _STATE_ATTRS = (
        "_robot",
        "_params",
        "_fast_path",
        "_compiled",
        "_x",
        "_y",
        "_a",
        "_vx",
        "_vy",
        "_w",
        "_q",
        "_yi",
        "_u",
        "_clipped",
        "_contact",
        "_steps",
        "_space",
        "_body_dirty",
    )

    def __getstate__(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self._STATE_ATTRS}

    def __setstate__(self, state: dict[str, Any]) -> None:
        state.setdefault("_compiled", True)  # pickles from before the compiled kernel
        for name in self._STATE_ATTRS:
            setattr(self, name, state[name])
        # The constants are recomputed by the same code, hence to the same bits.
        self._build_kernel_constants()
        self._body = _dynamic_body(self._space)

    # --- internals ----------------------------------------------------------------------------

    def _sync_body(self) -> None:
        if self._body_dirty:
            body = self._body
            body.position = (self._x, self._y)
            body.angle = self._a
            body.velocity = (self._vx, self._vy)
            body.angular_velocity = self._w
            self._body_dirty = False

    def _run_period_compiled(self) -> None:
        """A contact-free period of a three-wheel robot by :mod:`omni_gym.sim.kernel`.

        The same operations as :meth:`_run_period_3` with ``use_pymunk=False``, compiled.
        """
        q0, q1, q2 = self._q
        y0, y1, y2 = self._yi
        u0, u1, u2 = self._u
        out = physics_jit.period3(
            self._jit, self._x, self._y, self._a, self._vx, self._vy, self._w,
            q0, q1, q2, y0, y1, y2, u0, u1, u2, self._params.substeps,
        )  # fmt: skip
        if not all(map(math.isfinite, out)):
            # The interpreted kernel stops at math.cos(inf); numba's returns NaN instead.
            raise ValueError(
                "the simulation diverged (non-finite state) from the state "
                f"{(self._x, self._y, self._a, self._vx, self._vy, self._w)}; it is unchanged"
            )
        self._x, self._y, self._a, self._vx, self._vy, self._w = out[:6]
        self._q = [out[6], out[7], out[8]]
        self._yi = [out[9], out[10], out[11]]

    def _run_period_3(self, u: tuple[float, ...], use_pymunk: bool) -> None:
        """Control period of a three-wheel robot: the substep sequence unrolled (hot path)."""
        assert self._k3 is not None
        (
            dt, d00, d01, d10, d11, rho, b,
            dx0, dy0, dx1, dy1, dx2, dy2,
            k00, k01, k02, k10, k11, k12, k20, k21, k22,
            ax0, ax1, ax2, ay0, ay1, ay2, aw0, aw1, aw2,
            dtj, ib, cw, kp, kidt, lmax, tmax,
        ) = self._k3  # fmt: skip
        u0, u1, u2 = u
        kpu0, kpu1, kpu2 = kp * u0, kp * u1, kp * u2
        q0, q1, q2 = self._q
        y0, y1, y2 = self._yi
        px, py, a = self._x, self._y, self._a
        vx, vy, w = self._vx, self._vy, self._w
        body, space = self._body, self._space
        pymunk_substep = _pymunk_substep_fast if _FAST_IO else _pymunk_substep_public
        mh, ih, m_inv, i_inv = self._force_consts
        contact = False
        climit = self._contact_limit
        cos, sin = math.cos, math.sin
        st0 = st1 = st2 = 0  # wheel states (step 6), carried from substep to substep
        ops3 = self._ops3
        dq, cs = self._as_consts[1], self._as_consts[3]
        l0 = l1 = l2 = 0.0  # the last impulses, the Gauss-Seidel warm start
        for _ in range(self._params.substeps):
            # 1-2: body frame, implicit roller damping.
            ca = cos(a)
            sa = sin(a)
            bx = ca * vx + sa * vy
            by = ca * vy - sa * vx
            bx, by = d00 * bx + d01 * by, d10 * bx + d11 * by
            bw = b * w
            # 3-4: motor drive, implicit predictor, contact speed.
            m0 = kpu0 + y0
            m1 = kpu1 + y1
            m2 = kpu2 + y2
            t0 = (q0 + dtj * m0) * ib
            t1 = (q1 + dtj * m1) * ib
            t2 = (q2 + dtj * m2) * ib
            c0 = dx0 * bx + dy0 * by - bw
            c1 = dx1 * bx + dy1 * by - bw
            c2 = dx2 * bx + dy2 * by - bw
            solved = False
            g0 = g1 = g2 = 0
            if st0 == 0 and st1 == 0 and st2 == 0:
                # 5: impulses that zero every slip.
                r0 = rho * t0 - c0
                r1 = rho * t1 - c1
                r2 = rho * t2 - c2
                l0 = k00 * r0 + k01 * r1 + k02 * r2
                l1 = k10 * r0 + k11 * r1 + k12 * r2
                l2 = k20 * r0 + k21 * r1 + k22 * r2
                n0 = t0 - cw * l0
                n1 = t1 - cw * l1
                n2 = t2 - cw * l2
                # 6: accept within the torque and friction limits, else a first wheel pattern.
                tau0 = m0 - kp * n0
                tau1 = m1 - kp * n1
                tau2 = m2 - kp * n2
                solved = (
                    -tmax <= tau0 <= tmax
                    and -tmax <= tau1 <= tmax
                    and -tmax <= tau2 <= tmax
                    and -lmax <= l0 <= lmax
                    and -lmax <= l1 <= lmax
                    and -lmax <= l2 <= lmax
                )
                if not solved:
                    st0 = _first_state(l0, tau0, lmax, tmax)
                    st1 = _first_state(l1, tau1, lmax, tmax)
                    st2 = _first_state(l2, tau2, lmax, tmax)
            elif -1 <= st0 <= 1 and -1 <= st1 <= 1 and -1 <= st2 <= 1 and ops3 is not None:
                # 6a inline for the common saturated case: all wheels rolling, the previous
                # substep's motor pattern; the first active-set iteration, same operations.
                a00, a01, a02, a10, a11, a12, a20, a21, a22 = ops3[
                    abs(st0) + 3 * abs(st1) + 9 * abs(st2)
                ]
                if st0 == 0:
                    e0, f0 = t0, cw
                else:
                    e0, f0 = (q0 + dq if st0 > 0 else q0 - dq), cs
                if st1 == 0:
                    e1, f1 = t1, cw
                else:
                    e1, f1 = (q1 + dq if st1 > 0 else q1 - dq), cs
                if st2 == 0:
                    e2, f2 = t2, cw
                else:
                    e2, f2 = (q2 + dq if st2 > 0 else q2 - dq), cs
                r0 = rho * e0 - c0
                r1 = rho * e1 - c1
                r2 = rho * e2 - c2
                l0 = a00 * r0 + a01 * r1 + a02 * r2
                l1 = a10 * r0 + a11 * r1 + a12 * r2
                l2 = a20 * r0 + a21 * r1 + a22 * r2
                n0 = e0 - f0 * l0
                n1 = e1 - f1 * l1
                n2 = e2 - f2 * l2
                # Consistent: linear motors within the limit, saturated ones still past it.
                tau0 = m0 - kp * (t0 - cw * l0)
                tau1 = m1 - kp * (t1 - cw * l1)
                tau2 = m2 - kp * (t2 - cw * l2)
                solved = (
                    (
                        -tmax <= tau0 <= tmax
                        if st0 == 0
                        else (tau0 > tmax if st0 > 0 else tau0 < -tmax)
                    )
                    and (
                        -tmax <= tau1 <= tmax
                        if st1 == 0
                        else (tau1 > tmax if st1 > 0 else tau1 < -tmax)
                    )
                    and (
                        -tmax <= tau2 <= tmax
                        if st2 == 0
                        else (tau2 > tmax if st2 > 0 else tau2 < -tmax)
                    )
                    and -lmax <= l0 <= lmax
                    and -lmax <= l1 <= lmax
                    and -lmax <= l2 <= lmax
                )
                g0, g1, g2 = st0, st1, st2
            if not solved:
                res = self._active_set_3(
                    c0, c1, c2, q0, q1, q2, m0, m1, m2, t0, t1, t2, st0, st1, st2
                )
                if res is not None:
                    l0, l1, l2, n0, n1, n2, g0, g1, g2, st0, st1, st2 = res
                else:
                    lam, qn, sat = self._friction_solve(
                        bx, by, w, [q0, q1, q2], [m0, m1, m2], [l0, l1, l2]
                    )
                    l0, l1, l2 = lam
                    n0, n1, n2 = qn
                    g0, g1, g2 = sat
                    st0, st1, st2 = _states_after_pgs(lam, sat, lmax)
            # 7: apply the impulses.
            bx += ax0 * l0 + ax1 * l1 + ax2 * l2
            by += ay0 * l0 + ay1 * l1 + ay2 * l2
            nw = w + (aw0 * l0 + aw1 * l1 + aw2 * l2)
            # 8: PI integrator, conditional (a saturated motor does not wind up), clamped.
            e0 = u0 - n0
            e1 = u1 - n1
            e2 = u2 - n2
            if g0 == 0 or (e0 > 0.0) != (g0 > 0):
                y0 += kidt * e0
            if g1 == 0 or (e1 > 0.0) != (g1 > 0):
                y1 += kidt * e1
            if g2 == 0 or (e2 > 0.0) != (g2 > 0):
                y2 += kidt * e2
            if not (-tmax <= y0 <= tmax and -tmax <= y1 <= tmax and -tmax <= y2 <= tmax):
                y0 = max(-tmax, min(tmax, y0))
                y1 = max(-tmax, min(tmax, y1))
                y2 = max(-tmax, min(tmax, y2))
            q0 = n0
            q1 = n1
            q2 = n2
            # 9: the velocity change as a world-frame force and torque; pose and contacts.
            fx = mh * ((ca * bx - sa * by) - vx)
            fy = mh * ((sa * bx + ca * by) - vy)
            tq = ih * (nw - w)
            if use_pymunk:
                px, py, a, vx, vy, w = pymunk_substep(space, body, fx, fy, tq, dt)
                if abs(px) > climit or abs(py) > climit:
                    contact = True
            else:  # pymunk's integrator for a free body, operation for operation
                px += vx * dt
                py += vy * dt
                a += w * dt
                vx = vx + (0.0 + fx * m_inv) * dt
                vy = vy + (0.0 + fy * m_inv) * dt
                w = w + tq * i_inv * dt
        self._q = [q0, q1, q2]
        self._yi = [y0, y1, y2]
        self._x, self._y, self._a = px, py, a
        self._vx, self._vy, self._w = vx, vy, w
        self._contact = contact

    def _active_set_3(
        self,
        c0: float,
        c1: float,
        c2: float,
        q0: float,
        q1: float,
        q2: float,
        m0: float,
        m1: float,
        m2: float,
        t0: float,
        t1: float,
        t2: float,
        st0: int,
        st1: int,
        st2: int,
    ) -> tuple[float, float, float, float, float, float, int, int, int, int, int, int] | None:
        """:meth:`_active_set` unrolled for three wheels (same operations in the same order).

        Returns:
            ``(λ_0..2, q̇⁺_0..2, motor signs 0..2, wheel states 0..2)`` or ``None``.
        """
        assert self._ops3 is not None
        rho, dq, cw, cs, kp, tmax, lmax = self._as_consts
        ops = self._ops3
        w00, w01, w02, w10, w11, w12, w20, w21, w22 = self._w3
        qp0, qp1, qp2 = q0 + dq, q1 + dq, q2 + dq  # saturated-motor predictors q̂_i
        qm0, qm1, qm2 = q0 - dq, q1 - dq, q2 - dq
        for _ in range(8):  # 2 n + 2
            a00, a01, a02, a10, a11, a12, a20, a21, a22 = ops[
                abs(st0) + 3 * abs(st1) + 9 * abs(st2)
            ]
            if st0 == 0:
                r0 = rho * t0 - c0
            elif st0 == 1:
                r0 = rho * qp0 - c0
            elif st0 == -1:
                r0 = rho * qm0 - c0
            else:
                r0 = lmax if st0 > 0 else -lmax
            if st1 == 0:
                r1 = rho * t1 - c1
            elif st1 == 1:
                r1 = rho * qp1 - c1
            elif st1 == -1:
                r1 = rho * qm1 - c1
            else:
                r1 = lmax if st1 > 0 else -lmax
            if st2 == 0:
                r2 = rho * t2 - c2
            elif st2 == 1:
                r2 = rho * qp2 - c2
            elif st2 == -1:
                r2 = rho * qm2 - c2
            else:
                r2 = lmax if st2 > 0 else -lmax
            l0 = a00 * r0 + a01 * r1 + a02 * r2
            l1 = a10 * r0 + a11 * r1 + a12 * r2
            l2 = a20 * r0 + a21 * r1 + a22 * r2
            changed = False
            # Wheel 0: its speed, motor sign and the state its result is consistent with.
            if st0 == 0:
                n0 = t0 - cw * l0
                g0 = 0
                tau = m0 - kp * n0
                new = 1 if tau > tmax else (-1 if tau < -tmax else 0)
            elif st0 == 1 or st0 == -1:
                g0 = st0
                n0 = (qp0 if st0 > 0 else qm0) - cs * l0
                tau = m0 - kp * (t0 - cw * l0)
                new = st0 if (tau > tmax if st0 > 0 else tau < -tmax) else 0
            else:
                n0 = t0 - cw * l0
                tau = m0 - kp * n0
                g0 = 1 if tau > tmax else (-1 if tau < -tmax else 0)
                if g0 != 0:
                    n0 = (qp0 if g0 > 0 else qm0) - cs * l0
                slip = rho * n0 - (c0 + (w00 * l0 + w01 * l1 + w02 * l2))
                new = st0 if (slip >= 0.0 if st0 > 0 else slip <= 0.0) else g0
            if new == st0 and -1 <= st0 <= 1:
                if l0 > lmax:
                    new = 2
                elif l0 < -lmax:
                    new = -2
            if new != st0:
                st0, changed = new, True
            # Wheel 1.
            if st1 == 0:
                n1 = t1 - cw * l1
                g1 = 0
                tau = m1 - kp * n1
                new = 1 if tau > tmax else (-1 if tau < -tmax else 0)
            elif st1 == 1 or st1 == -1:
                g1 = st1
                n1 = (qp1 if st1 > 0 else qm1) - cs * l1
                tau = m1 - kp * (t1 - cw * l1)
                new = st1 if (tau > tmax if st1 > 0 else tau < -tmax) else 0
            else:
                n1 = t1 - cw * l1
                tau = m1 - kp * n1
                g1 = 1 if tau > tmax else (-1 if tau < -tmax else 0)
                if g1 != 0:
                    n1 = (qp1 if g1 > 0 else qm1) - cs * l1
                slip = rho * n1 - (c1 + (w10 * l0 + w11 * l1 + w12 * l2))
                new = st1 if (slip >= 0.0 if st1 > 0 else slip <= 0.0) else g1
            if new == st1 and -1 <= st1 <= 1:
                if l1 > lmax:
                    new = 2
                elif l1 < -lmax:
                    new = -2
            if new != st1:
                st1, changed = new, True
            # Wheel 2.
            if st2 == 0:
                n2 = t2 - cw * l2
                g2 = 0
                tau = m2 - kp * n2
                new = 1 if tau > tmax else (-1 if tau < -tmax else 0)
            elif st2 == 1 or st2 == -1:
                g2 = st2
                n2 = (qp2 if st2 > 0 else qm2) - cs * l2
                tau = m2 - kp * (t2 - cw * l2)
                new = st2 if (tau > tmax if st2 > 0 else tau < -tmax) else 0
            else:
                n2 = t2 - cw * l2
                tau = m2 - kp * n2
                g2 = 1 if tau > tmax else (-1 if tau < -tmax else 0)
                if g2 != 0:
                    n2 = (qp2 if g2 > 0 else qm2) - cs * l2
                slip = rho * n2 - (c2 + (w20 * l0 + w21 * l1 + w22 * l2))
                new = st2 if (slip >= 0.0 if st2 > 0 else slip <= 0.0) else g2
            if new == st2 and -1 <= st2 <= 1:
                if l2 > lmax:
                    new = 2
                elif l2 < -lmax:
                    new = -2
            if new != st2:
                st2, changed = new, True
            if not changed:
                return l0, l1, l2, n0, n1, n2, g0, g1, g2, st0, st1, st2
        return None

    def _run_period_n(self, u: tuple[float, ...], use_pymunk: bool) -> None:
        """Control period of an n-wheel robot: the substep sequence with loops.

        Performs the same floating-point operations in the same order as
        :meth:`_run_period_3`, so both give identical results for three wheels (tested).
        """
        c = self._c
        n = c.n_wheels
        rn = range(n)
        dt = c.substep_s
        d00, d01, d10, d11 = self._damp
        rho, b = c.wheel_radius_m, c.wheel_distance_m
        dxs, dys, kinv, (axs, ays, aws) = self._dx, self._dy, self._kinv, self._resp
        dtj, ib, cw = c.drive_gain_rad_s_per_nm, 1.0 / c.beta, c.wheel_compliance_linear
        kp, kidt = c.speed_loop_kp, c.integral_gain_nm_per_rad_s
        lmax, tmax = c.impulse_limit_n_s, c.torque_limit_nm
        kpu = [kp * ui for ui in u]
        q, yi = list(self._q), list(self._yi)
        px, py, a = self._x, self._y, self._a
        vx, vy, w = self._vx, self._vy, self._w
        body, space = self._body, self._space
        pymunk_substep = _pymunk_substep_fast if _FAST_IO else _pymunk_substep_public
        mh, ih, m_inv, i_inv = self._force_consts
        contact = False
        climit = self._contact_limit
        st = [0] * n
        lam = [0.0] * n
        for _ in range(self._params.substeps):
            ca = math.cos(a)
            sa = math.sin(a)
            bx = ca * vx + sa * vy
            by = ca * vy - sa * vx
            bx, by = d00 * bx + d01 * by, d10 * bx + d11 * by
            bw = b * w
            m = [kpu[i] + yi[i] for i in rn]
            t = [(q[i] + dtj * m[i]) * ib for i in rn]
            cc = [dxs[i] * bx + dys[i] * by - bw for i in rn]
            solved = False
            sat = [0] * n
            if not any(st):
                r = [rho * t[i] - cc[i] for i in rn]
                lam = [_dot(kinv[i], r) for i in rn]
                qn = [t[i] - cw * lam[i] for i in rn]
                tau = [m[i] - kp * qn[i] for i in rn]
                solved = all(-tmax <= v <= tmax for v in tau) and all(
                    -lmax <= v <= lmax for v in lam
                )
                if not solved:
                    st = [_first_state(lam[i], tau[i], lmax, tmax) for i in rn]
            if not solved:
                res = self._active_set(cc, q, m, t, st)
                if res is not None:
                    lam, qn, sat, st = res
                else:
                    lam, qn, sat = self._friction_solve(bx, by, w, q, m, lam)
                    st = _states_after_pgs(lam, sat, lmax)
            bx += _dot(axs, lam)
            by += _dot(ays, lam)
            nw = w + _dot(aws, lam)
            for i in rn:
                err = u[i] - qn[i]
                if sat[i] == 0 or (err > 0.0) != (sat[i] > 0):
                    yi[i] += kidt * err
            if not all(-tmax <= v <= tmax for v in yi):
                yi = [max(-tmax, min(tmax, v)) for v in yi]
            q = qn
            fx = mh * ((ca * bx - sa * by) - vx)
            fy = mh * ((sa * bx + ca * by) - vy)
            tq = ih * (nw - w)
            if use_pymunk:
                px, py, a, vx, vy, w = pymunk_substep(space, body, fx, fy, tq, dt)
                if abs(px) > climit or abs(py) > climit:
                    contact = True
            else:
                px += vx * dt
                py += vy * dt
                a += w * dt
                vx = vx + (0.0 + fx * m_inv) * dt
                vy = vy + (0.0 + fy * m_inv) * dt
                w = w + tq * i_inv * dt
        self._q = q
        self._yi = yi
        self._x, self._y, self._a = px, py, a
        self._vx, self._vy, self._w = vx, vy, w
        self._contact = contact

    def _active_set(
        self,
        cc: Sequence[float],
        q: Sequence[float],
        m: Sequence[float],
        t: Sequence[float],
        st0: Sequence[int],
    ) -> tuple[list[float], list[float], list[int], list[int]] | None:
        """Step 6a: the exact solve with torque and Coulomb limits, by active sets.

        Each wheel is in one of five states: ``0`` rolling with its motor linear, ``±1`` rolling
        with its motor at ``±τ_max``, ``±2`` sliding with ``λ_i = ±λ_max``. For a given pattern
        the impulses are one linear solve with a precomputed inverse
        (:attr:`TractionConstants.active_set_inverse`); the pattern is then corrected wheel by
        wheel (a motor past its limit saturates, a saturated one whose linear torque is back
        inside is released, a rolling wheel needing more than ``λ_max`` slides, a sliding wheel
        whose rim no longer runs ahead in the impulse's direction rolls again, with its motor in
        the mode it has at that impulse) until it is consistent, i.e. the exact solution.

        Args:
            cc: Contact speeds ``d_i·ᴮv − b ω`` before traction (m/s).
            q: Wheel speeds at the start of the substep (rad/s).
            m: Motor drives ``k_p ū_i + y_i`` (N·m).
            t: Linear predictors ``q̃_i`` (rad/s).
            st0: Initial wheel states (the previous substep's, or from the unconstrained
                solve's violations).

        Returns:
            ``(λ, q̇⁺, motor signs, wheel states)``, or ``None`` if the pattern did not settle
            within ``2n + 2`` solves or ``n`` exceeds :data:`MAX_ACTIVE_SET_WHEELS` (then the
            Gauss-Seidel solve takes over).
        """
        ops = self._ops
        if ops is None:
            return None
        rho, dq, cw, cs, kp, tmax, lmax = self._as_consts
        wmat = self._w_mat
        n = len(q)
        rn = range(n)
        st = list(st0)
        qp = [qi + dq for qi in q]  # saturated-motor predictors q̂_i
        qm = [qi - dq for qi in q]
        for _ in range(2 * n + 2):
            inv = ops[sum(abs(st[i]) * 3**i for i in rn)]
            r = []
            for i in rn:
                s = st[i]
                if s == 0:
                    r.append(rho * t[i] - cc[i])
                elif s == 1:
                    r.append(rho * qp[i] - cc[i])
                elif s == -1:
                    r.append(rho * qm[i] - cc[i])
                else:
                    r.append(lmax if s > 0 else -lmax)
            lam = [_dot(inv[i], r) for i in rn]
            qn: list[float] = []
            sat: list[int] = []
            changed = False
            for i in rn:
                s, li = st[i], lam[i]
                if s == 0:
                    ni = t[i] - cw * li
                    gi = 0
                    tau = m[i] - kp * ni
                    new = 1 if tau > tmax else (-1 if tau < -tmax else 0)
                elif s == 1 or s == -1:
                    gi = s
                    ni = (qp[i] if s > 0 else qm[i]) - cs * li
                    tau = m[i] - kp * (t[i] - cw * li)
                    new = s if (tau > tmax if s > 0 else tau < -tmax) else 0
                else:
                    ni = t[i] - cw * li
                    tau = m[i] - kp * ni
                    gi = 1 if tau > tmax else (-1 if tau < -tmax else 0)
                    if gi != 0:
                        ni = (qp[i] if gi > 0 else qm[i]) - cs * li
                    slip = rho * ni - (cc[i] + _dot(wmat[i], lam))
                    new = s if (slip >= 0.0 if s > 0 else slip <= 0.0) else gi
                if new == s and -1 <= s <= 1:
                    if li > lmax:
                        new = 2
                    elif li < -lmax:
                        new = -2
                if new != s:
                    st[i], changed = new, True
                qn.append(ni)
                sat.append(gi)
            if not changed:
                return lam, qn, sat, st
        return None

    def _friction_solve(
        self,
        bx: float,
        by: float,
        w: float,
        q: Sequence[float],
        m: Sequence[float],
        lam0: Sequence[float],
    ) -> tuple[list[float], list[float], list[int]]:
        """Step 6b: projected Gauss-Seidel over the wheels with exact per-wheel solves.

        Used when some wheel slides (its impulse would exceed the Coulomb bound).

        Args:
            bx: Body-frame chassis velocity x after damping, before traction (m/s).
            by: The same, y (m/s).
            w: Angular velocity before traction (rad/s).
            q: Wheel speeds at the start of the substep (rad/s).
            m: Motor drives ``k_p ū_i + y_i`` (N·m).
            lam0: Warm start (N·s), projected onto the Coulomb bounds first.

        Returns:
            Impulses ``λ`` (N·s), wheel speeds after the substep (rad/s), and each motor's
            saturation (−1, 0 or +1).
        """
        c = self._c
        n = c.n_wheels
        rho, b = c.wheel_radius_m, c.wheel_distance_m
        dtj, ib = c.drive_gain_rad_s_per_nm, 1.0 / c.beta
        cw, cs = c.wheel_compliance_linear, c.wheel_compliance_saturated
        kp, lmax, tmax = c.speed_loop_kp, c.impulse_limit_n_s, c.torque_limit_nm
        dxs, dys, (axs, ays, aws) = self._dx, self._dy, self._resp
        wmat, dlin, dsat = self._w_mat, self._diag_lin, self._diag_sat
        t = [(q[i] + dtj * m[i]) * ib for i in range(n)]
        lam = [max(-lmax, min(lmax, v)) for v in lam0]
        vbx = bx + _dot(axs, lam)
        vby = by + _dot(ays, lam)
        vw = w + _dot(aws, lam)
        for _ in range(PGS_SWEEPS):
            for i in range(n):
                # Contact speed without wheel i's own impulse.
                c_excl = dxs[i] * vbx + dys[i] * vby - b * vw - wmat[i][i] * lam[i]
                new = (rho * t[i] - c_excl) / dlin[i]
                torque = m[i] - kp * (t[i] - cw * new)
                if torque > tmax:
                    new = (rho * (q[i] + dtj * tmax) - c_excl) / dsat[i]
                elif torque < -tmax:
                    new = (rho * (q[i] - dtj * tmax) - c_excl) / dsat[i]
                new = max(-lmax, min(lmax, new))
                delta = new - lam[i]
                if delta != 0.0:
                    vbx += axs[i] * delta
                    vby += ays[i] * delta
                    vw += aws[i] * delta
                    lam[i] = new
        qn: list[float] = []
        sat: list[int] = []
        for i in range(n):
            q_lin = t[i] - cw * lam[i]
            torque = m[i] - kp * q_lin
            if torque > tmax:
                qn.append(q[i] + dtj * tmax - cs * lam[i])
                sat.append(1)
            elif torque < -tmax:
                qn.append(q[i] - dtj * tmax - cs * lam[i])
                sat.append(-1)
            else:
                qn.append(q_lin)
                sat.append(0)
        return lam, qn, sat


def add_arena_walls(
    space: pymunk.Space, half_size_m: float, centre: tuple[float, float] = (0.0, 0.0)
) -> None:
    """Add the four static walls of a square arena (inner faces at ``centre ± half_size_m``).

    Thick segments (:data:`WALL_RADIUS_M`), inelastic, so a robot cannot tunnel through them.
    """
    cx, cy = centre
    o = half_size_m + WALL_RADIUS_M  # wall centre lines
    corners = ((cx - o, cy - o), (cx + o, cy - o), (cx + o, cy + o), (cx - o, cy + o))
    for i in range(4):
        wall = pymunk.Segment(space.static_body, corners[i], corners[(i + 1) % 4], WALL_RADIUS_M)
        wall.friction = 1.0
        wall.elasticity = 0.0
        space.add(wall)


def _pymunk_substep_public(
    space: pymunk.Space, body: pymunk.Body, fx: float, fy: float, torque: float, dt: float
) -> tuple[float, float, float, float, float, float]:
    """Apply the substep's force and torque, let pymunk step, read the chassis state back.

    pymunk moves the pose with the velocity from the start of the substep, adds the force's
    velocity change and then resolves the wall contacts, so the wheels cannot push the chassis
    into a wall.

    Returns:
        ``(x, y, φ, v_x, v_y, ω)`` after the substep.
    """
    body.force = (fx, fy)
    body.torque = torque
    space.step(dt)
    px, py = body.position
    vx, vy = body.velocity
    return px, py, body.angle, vx, vy, body.angular_velocity


def _pymunk_substep_fast(
    space: pymunk.Space, body: pymunk.Body, fx: float, fy: float, torque: float, dt: float
) -> tuple[float, float, float, float, float, float]:
    """:func:`_pymunk_substep_public` through Chipmunk's C functions (``pymunk.cp``).

    The same C calls the pymunk properties make, without their Python wrappers (about 2 µs
    instead of 5-7 µs a substep); ``Space.step``'s bookkeeping is for adding and removing
    objects or post-step callbacks during a step, which this module never does.
    """
    cpb, cps = body._body, space._space
    _CP.cpBodySetForce(cpb, (fx, fy))
    _CP.cpBodySetTorque(cpb, torque)
    _CP.cpSpaceStep(cps, dt)
    p = _CP.cpBodyGetPosition(cpb)
    v = _CP.cpBodyGetVelocity(cpb)
    return (
        p.x,
        p.y,
        _CP.cpBodyGetAngle(cpb),
        v.x,
        v.y,
        _CP.cpBodyGetAngularVelocity(cpb),
    )


def _first_state(lam: float, tau: float, lmax: float, tmax: float) -> int:
    """Initial wheel state from a violated unconstrained solve: saturate, slide, or roll.

    A motor past its limit saturates first (that lowers the impulse it needs); only then
    does a wheel whose impulse still exceeds the Coulomb bound slide.
    """
    if tau > tmax:
        return 1
    if tau < -tmax:
        return -1
    if lam > lmax:
        return 2
    if lam < -lmax:
        return -2
    return 0


def _states_after_pgs(lam: Sequence[float], sat: Sequence[int], lmax: float) -> list[int]:
    """Wheel states matching a Gauss-Seidel result, the next substep's first guess."""
    return [
        (2 if li > 0.0 else -2) if abs(li) >= lmax else gi for li, gi in zip(lam, sat, strict=True)
    ]


def _dot(row: Sequence[float], vec: Sequence[float]) -> float:
    """Left-to-right dot product, the same operation order as the unrolled three-wheel code."""
    acc = row[0] * vec[0]
    for i in range(1, len(row)):
        acc += row[i] * vec[i]
    return acc


def _dynamic_body(space: pymunk.Space) -> pymunk.Body:
    bodies = [b for b in space.bodies if b.body_type == pymunk.Body.DYNAMIC]
    if len(bodies) != 1:
        raise ValueError(f"expected one dynamic body in the pymunk space, found {len(bodies)}")
    return bodies[0]
