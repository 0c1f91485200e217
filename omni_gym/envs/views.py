"""What both env adapters read from their :class:`~omni_gym.envs.core.TrackingCore`.

:class:`CoreAttributes` exposes the configuration and the models as read-only attributes of the
env, each the core's attribute of the same name.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from omni_gym.control.controller import TrackingController
from omni_gym.delegation import Delegated
from omni_gym.envs.config import EnvConfig
from omni_gym.envs.spec import Mode
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.physics import PhysicsParams

if TYPE_CHECKING:
    from omni_gym.envs.core import TrackingCore


__all__ = ["CoreAttributes"]


class CoreAttributes:
    """An env's configuration and models, read from its :class:`TrackingCore` (both envs)."""

    core: TrackingCore

    config = Delegated[EnvConfig]("core", "The validated configuration.")
    mode = Delegated[Mode](
        "core",
        "What reaches the wheels: ``direct``, ``safe`` or ``residual`` (a direct env with a "
        "safety layer installed is ``safe``).",
    )
    true_robot = Delegated[OmniRobot]("core", "The simulated robot.")
    model_robot = Delegated[OmniRobot](
        "core", "The robot model the controller and the safety layer assume."
    )
    physics_params = Delegated[PhysicsParams]("core", "The physical parameters.")
    dt = Delegated[float]("core", "The control period (s).")
    controller = Delegated[TrackingController](
        "core", "The classical controller (the residual env's first tasks)."
    )
