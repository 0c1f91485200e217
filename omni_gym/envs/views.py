"""What both env adapters share: their core's read-only attributes, the renderer they draw with."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import gymnasium as gym

from omni_gym.control.controller import TrackingController
from omni_gym.delegation import Delegated
from omni_gym.envs.config import EnvConfig
from omni_gym.envs.spec import Mode
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.physics import PhysicsParams
from omni_gym.types import Frame

if TYPE_CHECKING:
    from omni_gym.envs.core import TrackingCore


__all__ = ["CoreAttributes"]


class CoreAttributes:
    """An env's configuration and models, read from its :class:`TrackingCore`, and its renderer."""

    core: TrackingCore
    metadata: dict[str, Any]
    render_mode: str | None
    _renderer: Any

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

    def _set_render_mode(self, render_mode: str | None) -> None:
        """Check and set ``render_mode`` (no renderer yet: it is made at the first ``render``)."""
        self._renderer = None  # first: gymnasium's __del__ closes an env whose __init__ raised
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"unknown render_mode {render_mode!r}; valid: {self.metadata['render_modes']}"
            )
        self.render_mode = render_mode

    def _frame(self) -> Frame | None:
        """Robot 0 drawn (see :mod:`.render`); None in ``human`` mode or without a render_mode."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from omni_gym.envs.render import Renderer

            self._renderer = Renderer(self.render_mode, fps=self.metadata["render_fps"])
        frame: Frame | None = self._renderer.draw(self.core.scene(0, self.mode))
        return frame

    def close_extras(self, **kwargs: Any) -> None:
        """Release the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        """The pickled state: everything but the renderer (a window or a surface)."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state
