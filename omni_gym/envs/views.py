"""Read-only views the env adapters give of their :class:`~omni_gym.envs.core.TrackingCore`.

:class:`CoreAttributes` exposes the configuration and models on both envs;
:class:`RobotView` reads one robot of the batched physics as an
:class:`~omni_gym.sim.physics.OmniPhysics` is read (the single env's ``physics``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from omni_gym.control.controller import TrackingController
from omni_gym.envs.config import EnvConfig
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.batch import BatchOmniPhysics
from omni_gym.sim.physics import PhysicsParams

if TYPE_CHECKING:
    from omni_gym.envs.core import TrackingCore

FloatArray = NDArray[np.float64]

__all__ = ["CoreAttributes", "RobotView"]


class CoreAttributes:
    """An env's configuration and models, read from its :class:`TrackingCore` (both envs)."""

    core: TrackingCore

    @property
    def config(self) -> EnvConfig:
        """The validated configuration."""
        return self.core.config

    @property
    def true_robot(self) -> OmniRobot:
        """The simulated robot."""
        return self.core.true_robot

    @property
    def model_robot(self) -> OmniRobot:
        """The robot model the controller and the safety layer assume."""
        return self.core.model_robot

    @property
    def physics_params(self) -> PhysicsParams:
        """The physical parameters."""
        return self.core.physics_params

    @property
    def dt(self) -> float:
        """The control period (s)."""
        return self.core.dt

    @property
    def controller(self) -> TrackingController:
        """The classical controller (the residual env's first tasks)."""
        return self.core.controller


class RobotView:
    """One robot of a batched physics, read like an :class:`~omni_gym.sim.physics.OmniPhysics`.

    Read-only and live: every property reads the batch's current state of robot ``index``.

    Args:
        physics: The batched physics.
        index: The robot.
    """

    def __init__(self, physics: BatchOmniPhysics, index: int) -> None:
        self.batch = physics
        self.index = index

    @property
    def pose(self) -> tuple[float, float, float]:
        """``(x, y, φ)`` (m, m, rad)."""
        x, y, phi = self.batch.poses[self.index].tolist()
        return (x, y, phi)

    @property
    def velocity_world(self) -> tuple[float, float]:
        """World-frame linear velocity (m/s)."""
        vx, vy = self.batch.velocity_world[self.index].tolist()
        return (vx, vy)

    @property
    def angular_velocity(self) -> float:
        """Angular velocity (rad/s)."""
        return float(self.batch.angular_velocity[self.index])

    @property
    def twist_body(self) -> FloatArray:
        """Body twist ``(ᴮv_x, ᴮv_y, ω)``."""
        row: FloatArray = self.batch.twist_body[self.index]
        return row

    @property
    def wheel_speeds(self) -> FloatArray:
        """Measured wheel speeds (rad/s)."""
        row: FloatArray = self.batch.wheel_speeds[self.index]
        return row

    @property
    def integral_torques_nm(self) -> FloatArray:
        """PI integrator states (N m)."""
        row: FloatArray = self.batch.integral_torques_nm[self.index]
        return row

    @property
    def last_applied_cmd(self) -> FloatArray:
        """The last command after the actuator clip (rad/s)."""
        row: FloatArray = self.batch.last_applied_cmd[self.index]
        return row

    @property
    def last_clipped(self) -> bool:
        """Whether the actuator clipped in the last step."""
        return bool(self.batch.last_clipped[self.index])

    @property
    def wall_contact(self) -> bool:
        """Whether the chassis touched a wall in the last step."""
        return bool(self.batch.wall_contact[self.index])
