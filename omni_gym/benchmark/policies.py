"""The classical controller as a policy with stable-baselines3's ``predict`` interface.

:class:`ClassicalPolicy` reads only the observation (see :class:`omni_gym.envs.OmniTrackEnv`),
rebuilds the four tasks of eqs. (30)-(33) / (36)-(39) in the body frame, saturates them with its
own strategy and returns the body twist of the saturated wheel speeds as the action. On
``OmniTrack-v0`` the env's pseudo-inverse then reproduces exactly those wheel speeds; on
``OmniTrackSafe-v0`` the safety layer sees the same tasks (same strategy and priority) and
passes the command unchanged, up to rounding; on
``OmniTrackResidual-v0`` the env's own controller does the work and the policy's residual is
zero. So ``stable_baselines3.common.evaluation.evaluate_policy`` scores it like any agent.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from omni_gym.control.controller import Gains, Priority, TrackingController, task_order
from omni_gym.control.references import reference_rows
from omni_gym.control.saturation import Strategy
from omni_gym.control.tracking_math import controller_operands, controller_terms
from omni_gym.model.robot import OmniRobot
from omni_gym.types import FloatArray

# The body frame's pose, heading and reference row for the law on a batch of one.
_ORIGIN = np.zeros((1, 3))
_HEADING_ZERO = (np.ones(1), np.zeros(1))
_ROW_ZERO = np.zeros(1, dtype=np.intp)


class ClassicalPolicy:
    """The prioritized tracking controller acting from observations.

    Args:
        env: The env (or a wrapper around one) whose observation layout, action scales and
            model robot the policy uses; its config gives the defaults below.
        strategy: Saturation strategy (default: the env's).
        priority: ``"position"`` or ``"heading"`` first (default: the env's).
        gains: ``K_r`` and ``K_φ`` (default: the env's).

    Example:
        >>> import gymnasium as gym
        >>> import omni_gym  # noqa: F401
        >>> env = gym.make("OmniTrack-v0")
        >>> policy = ClassicalPolicy(env, strategy="paper")
        >>> obs, _ = env.reset(seed=0)
        >>> action, _ = policy.predict(obs, deterministic=True)
        >>> action.shape, action.dtype
        ((3,), dtype('float32'))
    """

    def __init__(
        self,
        env: Any,
        strategy: Strategy | None = None,
        priority: Priority | None = None,
        gains: Gains | None = None,
    ) -> None:
        from omni_gym.envs.omni_track import POSITION_SCALE_M, OmniTrackEnv

        base = env.unwrapped
        if not isinstance(base, OmniTrackEnv):
            raise TypeError(f"ClassicalPolicy needs an OmniTrack env, got {type(base).__name__}")
        cfg = base.config
        self.strategy: Strategy = strategy if strategy is not None else cfg.strategy
        self.priority: Priority = priority if priority is not None else cfg.priority
        self.task_names = task_order(self.priority)
        self.gains = gains if gains is not None else cfg.gains()
        self.robot: OmniRobot = base.model_robot
        self.mode = base.mode
        self._obs_dim = int(np.prod(base.observation_space.shape or (0,)))
        self._v_scale = cfg.max_linear_speed_m_s
        self._w_scale = cfg.max_angular_speed_rad_s
        self._pos_scale = POSITION_SCALE_M
        self._action_scale = np.array([self._v_scale, self._v_scale, self._w_scale])
        # Actions are float32 (relative rounding ~6e-8): on the plain env, aim a hair below the
        # limit so that the rounded twist still maps to wheel speeds within it.
        factor = 1.0 - 1e-6 if self.mode == "direct" else 1.0
        law_robot = self.robot.with_limit(self.robot.wheel_speed_limit_rad_s * factor)
        self._controller = TrackingController(law_robot, self.gains, self.priority, self.strategy)
        self._operands = controller_operands(law_robot, self.gains, self.priority == "position")

    def predict(
        self,
        observation: NDArray[Any],
        state: Any = None,
        episode_start: NDArray[Any] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], Any]:
        """Actions for one observation (obs_dim,) or a batch (B, obs_dim), as in SB3.

        Returns:
            ``(action, state)``; the policy is stateless, ``state`` is passed through.
        """
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs[None, :] if single else obs
        if batch.ndim != 2 or batch.shape[1] != self._obs_dim:
            raise ValueError(
                f"observation must have shape ({self._obs_dim},) or (B, {self._obs_dim}), "
                f"got {obs.shape}"
            )
        if not np.all(np.isfinite(batch)):
            raise ValueError("observation has NaN or infinite entries")
        actions = np.stack([self._act(row) for row in batch]).astype(np.float32)
        return (actions[0] if single else actions), state

    def wheel_speeds(self, observation: NDArray[Any]) -> FloatArray:
        """The saturated wheel speeds the controller wants for one observation.

        The observation holds the errors and the reference's rates in the body frame, so the
        law of :mod:`~omni_gym.control.tracking_math` runs at heading 0 (the body frame) with
        ``K_r`` seen from it, ``R(φ)ᵀ K_r R(φ)``, and :meth:`TrackingController.saturated
        <omni_gym.control.controller.TrackingController.saturated>` saturates its tasks.
        """
        obs = np.asarray(observation, dtype=np.float64)
        c, s = obs[-2], obs[-1]
        rot = np.array([[c, -s], [s, c]])
        plv, pw, k_r, k_phi, first = self._operands
        ref = reference_rows(
            (obs[0:2] * self._pos_scale)[None],
            (obs[3:5] * self._v_scale)[None],
            np.array([obs[2] * math.pi]),
            np.array([obs[5] * self._w_scale]),
        )
        body_frame = (plv, pw, rot.T @ k_r @ rot, k_phi, first)
        terms = controller_terms(_ORIGIN, _HEADING_ZERO, _ROW_ZERO, ref, body_frame)
        return self._controller.saturated(terms).wheel_speeds

    def _act(self, obs: FloatArray) -> FloatArray:
        if self.mode == "residual":
            return np.zeros(3)
        twist = self.robot.forward_kinematics(self.wheel_speeds(obs))
        return np.asarray(np.clip(twist / self._action_scale, -1.0, 1.0))
