"""One omni robot in a walled arena: a batch of one of :mod:`omni_gym.sim.batch`.

SI units; frames and signs as in :mod:`omni_gym.model.robot`. State: chassis pose ``(x, y, φ)``
and world velocity ``(v_x, v_y, ω)``; wheel speeds ``q̇_i`` (what the encoders measure); the PI
integral torques ``y_i = k_i ∫ e_i dt`` of the speed loops.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from numpy.typing import ArrayLike

from omni_gym.delegation import Delegated
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.batch import BatchOmniPhysics
from omni_gym.sim.constants import TractionConstants
from omni_gym.sim.params import (
    MAX_SUBSTEP_S,
    PhysicsParams,
    motor_torque_limit_from_rating,
    wheel_inertia_from_parts,
)
from omni_gym.types import BoolArray, FloatArray
from omni_gym.validation import finite_vector

__all__ = [
    "MAX_SUBSTEP_S",
    "OmniPhysics",
    "PhysicsParams",
    "PhysicsState",
    "motor_torque_limit_from_rating",
    "wheel_inertia_from_parts",
]


@dataclass(frozen=True)
class PhysicsState:
    """Full state of an :class:`OmniPhysics`, from :meth:`OmniPhysics.snapshot`.

    Attributes:
        robot: The robot the state belongs to.
        params: The parameters the state belongs to.
        blob: The pickled simulation (arrays and the pymunk space with its contact cache).
    """

    robot: OmniRobot
    params: PhysicsParams
    blob: bytes = field(repr=False)


def _row0(value: FloatArray) -> FloatArray:
    row: FloatArray = value[0]
    return row


def _float0(value: FloatArray) -> float:
    return float(value[0])


def _bool0(value: BoolArray) -> bool:
    return bool(value[0])


class OmniPhysics:
    """pymunk simulation of one omni robot in a walled square arena.

    Args:
        robot: Wheel geometry, including the actuator limit ``q̇_max``.
        params: Physical parameters.
        contact_free_fast_path: Integrate contact-free periods in the compiled kernel (the same
            numbers as pymunk's free-body integrator); ``False`` steps pymunk every substep.

    Raises:
        ValueError: If a wheel lies outside the chassis (``params``).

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
    ) -> None:
        self._batch = BatchOmniPhysics(
            robot, params, 1, contact_free_fast_path=contact_free_fast_path
        )

    @classmethod
    def from_batch(cls, batch: BatchOmniPhysics, index: int) -> OmniPhysics:
        """A single robot in the state of robot ``index`` of ``batch`` (a copy, not a view)."""
        return cls.view(batch.extract(index))

    @classmethod
    def view(cls, batch: BatchOmniPhysics) -> OmniPhysics:
        """The single-robot interface on a batch of one (a view: it shares the batch's state).

        Raises:
            ValueError: If ``batch`` holds more than one robot.
        """
        if batch.num_envs != 1:
            raise ValueError(f"a view needs a batch of one robot, got {batch.num_envs}")
        out = cls.__new__(cls)
        out._batch = batch
        return out

    robot = Delegated[OmniRobot]("_batch", "The robot's kinematics.")
    params = Delegated[PhysicsParams]("_batch", "The physical parameters.")
    constants = Delegated[TractionConstants]("_batch", "The substep equations' constants.")

    @property
    def batch(self) -> BatchOmniPhysics:
        """The batch of one that simulates this robot."""
        return self._batch

    def reset(
        self,
        pose: Sequence[float],
        twist_body: Sequence[float] = (0.0, 0.0, 0.0),
        wheel_speeds: Sequence[float] | None = None,
    ) -> None:
        """Place the robot and clear the motor loops and the pymunk contact history.

        Args:
            pose: ``(x, y, φ)`` (m, m, rad); the chassis must lie inside the arena.
            twist_body: Initial body twist ``(ᴮv_x, ᴮv_y, ω)`` (m/s, m/s, rad/s).
            wheel_speeds: Initial wheel speeds (rad/s); default the rolling speeds ``IK @ twist``.

        Raises:
            ValueError: On wrong shapes, non-finite values or a pose that overlaps a wall.
        """
        p = [finite_vector(pose, 3, "pose")]
        t = [finite_vector(twist_body, 3, "twist_body")]
        n = self._batch.n_wheels
        q = None if wheel_speeds is None else [finite_vector(wheel_speeds, n, "wheel_speeds")]
        try:
            self._batch.reset([0], p, t, q)
        except ValueError as exc:
            raise ValueError(str(exc).removeprefix("env 0: ")) from None

    def step(self, wheel_cmd: ArrayLike) -> None:
        """Advance one control period with a wheel-speed command.

        Args:
            wheel_cmd: Commanded wheel speeds ``(n,)`` (rad/s), clipped to ``±q̇_max``.

        Raises:
            ValueError: On a wrong shape or non-finite entries, or if the simulation diverges;
                the state is then unchanged.
        """
        cmd = finite_vector(wheel_cmd, self._batch.n_wheels, "wheel_cmd")
        try:
            self._batch.step([cmd])
        except ValueError as exc:
            raise ValueError(str(exc).replace("of env 0 ", "")) from exc

    # --- read-outs ----------------------------------------------------------------------------

    @property
    def pose(self) -> tuple[float, float, float]:
        """``(x, y, φ)`` in the world frame (m, m, rad); φ is unwrapped (not folded to ±π)."""
        x, y, a = self._batch.poses[0].tolist()
        return (x, y, a)

    @property
    def velocity_world(self) -> tuple[float, float]:
        """Chassis velocity ``(v_x, v_y)`` in the world frame (m/s)."""
        vx, vy = self._batch.velocity_world[0].tolist()
        return (vx, vy)

    # Row 0 of the batch's read-out of the same name.
    angular_velocity = Delegated("batch", "Angular velocity ``ω`` (rad/s, CCW positive).", _float0)
    twist_body = Delegated("batch", "Body twist ``(ᴮv_x, ᴮv_y, ω)`` (m/s, m/s, rad/s).", _row0)
    wheel_speeds = Delegated("batch", "Measured (encoder) wheel speeds ``q̇_i`` (rad/s).", _row0)
    wheel_slip_m_s = Delegated(
        "batch", "Slip ``ρ_i' q̇_i − g_i · ξ`` of each wheel (m/s); positive: rim runs ahead.", _row0
    )
    torque_saturated_share = Delegated(
        "batch", "Share of wheel-substeps of the last period with the motor at ``±τ_max``.", _float0
    )
    integral_torques_nm = Delegated("batch", "PI integrator states ``y_i`` (N·m).", _row0)
    last_applied_cmd = Delegated(
        "batch", "The last command after the actuator's clip to ``±q̇_max`` (rad/s).", _row0
    )
    last_clipped = Delegated("batch", "Whether the actuator clipped a wheel last step.", _bool0)
    wall_contact = Delegated(
        "batch", "Whether the chassis touched a wall (within 1 mm) during the last step.", _bool0
    )

    @property
    def time_s(self) -> float:
        """Simulated time since :meth:`reset` (s)."""
        return int(self._batch.steps[0]) * self.params.control_period_s

    # --- state --------------------------------------------------------------------------------

    def snapshot(self) -> PhysicsState:
        """The full state; :meth:`restore` of it continues bit-for-bit identically."""
        return PhysicsState(self.robot, self.params, self._batch.snapshot())

    def restore(self, state: PhysicsState) -> None:
        """Return to a state taken by :meth:`snapshot` (of this or an identical simulation).

        Raises:
            ValueError: If the state belongs to another robot or other parameters.
        """
        if not isinstance(state, PhysicsState):
            raise ValueError(f"state must be a PhysicsState, got {type(state).__name__}")
        if state.robot != self.robot or state.params != self.params:
            raise ValueError("state belongs to a simulation with another robot or parameters")
        self._batch.restore(state.blob)
