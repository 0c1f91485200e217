"""The single training envs of an agent config: one env, or a mixture of its training scenarios."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

import omni_gym  # noqa: F401  (registers the env ids)
from agents.agent_config import AgentConfig
from omni_gym.benchmark.scenarios import get_scenario

#: Seed offset of the training envs' evaluation copy (EvalCallback), away from training seeds.
EVAL_SEED_OFFSET = 10_000


class ScenarioMixtureEnv(gym.Env[Any, Any]):
    """Draws one of several envs (same spaces) per episode: training on a scenario mix.

    Each reset picks a member uniformly with the mixture's own generator and resets it with a
    seed drawn from that generator, so a seeded mixture is reproducible.

    Args:
        envs: The member envs; their observation and action spaces must be equal.
        round_robin: Take the members in turn (from the first, after every seeded reset)
            instead of at random: an evaluation of ``len(envs)`` episodes then covers each once.
    """

    def __init__(self, envs: Sequence[gym.Env[Any, Any]], round_robin: bool = False) -> None:
        if not envs:
            raise ValueError("a mixture needs at least one env")
        first = envs[0]
        for e in envs[1:]:
            if e.observation_space != first.observation_space:
                raise ValueError(
                    f"mixture members differ in observation space: {first.observation_space} "
                    f"vs {e.observation_space}"
                )
        self.envs = list(envs)
        self.observation_space = first.observation_space
        self.action_space = first.action_space
        self._active = first
        self._rng = np.random.default_rng()
        self._round_robin = round_robin
        self._episode = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Pick a member and reset it."""
        super().reset(seed=seed)
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            self._episode = 0
        if self._round_robin:
            k = self._episode % len(self.envs)
        else:
            k = int(self._rng.integers(len(self.envs)))
        self._episode += 1
        self._active = self.envs[k]
        obs, info = self._active.reset(seed=int(self._rng.integers(2**31 - 1)), options=options)
        return obs, {**info, "mixture_member": k}

    @property
    def active(self) -> gym.Env[Any, Any]:
        """The member of the current episode."""
        return self._active

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the active member."""
        obs, reward, terminated, truncated, info = self._active.step(action)
        return obs, float(reward), terminated, truncated, info

    def close(self) -> None:
        """Close every member."""
        for e in self.envs:
            e.close()


def episode_env(env: gym.Env[Any, Any]) -> gym.Env[Any, Any]:
    """The env of the current episode: a mixture's active member, else ``env`` itself.

    The classical controller needs it: it reads the robot model of the env it drives.
    """
    return env.active if isinstance(env, ScenarioMixtureEnv) else env


def training_env_kwargs(cfg: AgentConfig) -> list[dict[str, Any]]:
    """The env kwargs of each training member (one per training scenario, or just one)."""
    if not cfg.train_scenarios:
        return [dict(cfg.env_kwargs)]
    return [get_scenario(name).kwargs(**cfg.env_kwargs) for name in cfg.train_scenarios]


def make_training_env_fn(
    cfg: AgentConfig, round_robin: bool = False
) -> Callable[[], gym.Env[Any, Any]]:
    """A thunk building one training env of ``cfg`` (a mixture if it has training scenarios).

    Args:
        cfg: The agent config.
        round_robin: Mixture members in turn (for evaluation) instead of at random.
    """
    members = training_env_kwargs(cfg)

    def make() -> gym.Env[Any, Any]:
        envs = [gym.make(cfg.env_id, **kw) for kw in members]
        return envs[0] if len(envs) == 1 else ScenarioMixtureEnv(envs, round_robin)

    return make


__all__ = [
    "EVAL_SEED_OFFSET",
    "ScenarioMixtureEnv",
    "episode_env",
    "make_training_env_fn",
    "training_env_kwargs",
]
