"""Wrappers around the ``OmniTrack`` environments."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np  # noqa: F401  (used by the doctest)

from omni_gym.control.controller import Priority
from omni_gym.control.safety import SafetyLayer
from omni_gym.control.saturation import Strategy
from omni_gym.envs.omni_track import OmniTrackEnv

__all__ = ["SafetyWrapper"]


class SafetyWrapper(gym.Wrapper[Any, Any, Any, Any]):
    """Puts the safety layer between the action and the wheels of any ``OmniTrack`` env.

    The wrapped env's actions are then certified by :class:`SafetyLayer` (with the env's
    assumed robot model) before they reach the actuators; ``info["safety"]`` reports the
    per-task scales, whether the layer intervened and the correction's size.

    Args:
        env: An ``OmniTrack-v0`` env (or a wrapper around one).
        priority: Task priority (default: the env's configured priority; a residual env
            takes only its own, the order of its controller's tasks).
        strategy: Saturation strategy (default: the env's configured strategy).

    Raises:
        TypeError: If ``env`` is not an ``OmniTrack`` env.
        ValueError: On a bad ``priority`` or ``strategy``, or another ``priority`` than a
            residual env's (:meth:`~omni_gym.envs.core.TrackingCore.install_safety_layer`).

    Example:
        >>> import gymnasium as gym
        >>> import omni_gym  # noqa: F401  (registers the envs)
        >>> env = SafetyWrapper(gym.make("OmniTrack-v0"))
        >>> _ = env.reset(seed=0)
        >>> _, _, _, _, info = env.step(np.ones(3, dtype=np.float32))
        >>> bool(np.max(np.abs(info["wheel_cmd"])) <= 8.7), "safety" in info
        (True, True)
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        priority: Priority | None = None,
        strategy: Strategy | None = None,
    ) -> None:
        super().__init__(env)
        base = env.unwrapped
        if not isinstance(base, OmniTrackEnv):
            raise TypeError(f"SafetyWrapper needs an OmniTrack env, got {type(base).__name__}")
        cfg = base.config
        self.layer = SafetyLayer(
            base.model_robot,
            priority if priority is not None else cfg.priority,
            strategy if strategy is not None else cfg.strategy,
        )
        base.install_safety_layer(self.layer)
