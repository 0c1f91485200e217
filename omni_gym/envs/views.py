"""What both env adapters read from their :class:`~omni_gym.envs.core.TrackingCore`.

:class:`CoreAttributes` exposes the configuration and the models as read-only attributes of the
env, each the core's attribute of the same name.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Generic, TypeVar, overload

from omni_gym.control.controller import TrackingController
from omni_gym.envs.config import EnvConfig
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.physics import PhysicsParams

if TYPE_CHECKING:
    from omni_gym.envs.core import TrackingCore


__all__ = ["CoreAttributes"]

_T = TypeVar("_T")


class _FromCore(Generic[_T]):
    """A read-only attribute of the env: its core's attribute of the same name."""

    def __init__(self, doc: str) -> None:
        self.__doc__ = doc
        self._name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self._name = name

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> _FromCore[_T]: ...
    @overload
    def __get__(self, obj: CoreAttributes, owner: type | None = None) -> _T: ...
    def __get__(self, obj: CoreAttributes | None, owner: type | None = None) -> Any:
        return self if obj is None else getattr(obj.core, self._name)


class CoreAttributes:
    """An env's configuration and models, read from its :class:`TrackingCore` (both envs)."""

    core: TrackingCore

    config = _FromCore[EnvConfig]("The validated configuration.")
    true_robot = _FromCore[OmniRobot]("The simulated robot.")
    model_robot = _FromCore[OmniRobot](
        "The robot model the controller and the safety layer assume."
    )
    physics_params = _FromCore[PhysicsParams]("The physical parameters.")
    dt = _FromCore[float]("The control period (s).")
    controller = _FromCore[TrackingController](
        "The classical controller (the residual env's first tasks)."
    )
