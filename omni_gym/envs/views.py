"""What both env adapters read from their :class:`~omni_gym.envs.core.TrackingCore`.

:class:`CoreAttributes` exposes the configuration and the models as attributes of the env.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from omni_gym.control.controller import TrackingController
from omni_gym.envs.config import EnvConfig
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.physics import PhysicsParams

if TYPE_CHECKING:
    from omni_gym.envs.core import TrackingCore


__all__ = ["CoreAttributes"]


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
