"""The YAML config of :mod:`agents.rllib_train` (RLlib PPO on the native vector env).

A config names the env and its options, the budget, the env runners and RLlib's PPO settings:

.. code-block:: yaml

    env_id: OmniTrackSafe-v0
    env_kwargs: {strategy: margin, priority: position}
    total_timesteps: 400000        # env steps (all robots) before training stops
    seed: 0
    num_env_runners: 0             # 0: the driver samples itself; N: N Ray actors
    num_envs_per_env_runner: 64    # robots per runner, one native vector env
    rollout_fragment_length: 128   # steps per robot per sample (64 x 128 = 8192)
    torch_threads: 1
    model: {fcnet_hiddens: [64, 64], fcnet_activation: tanh, vf_share_layers: false}
    hyperparameters: {lr: 3.0e-4, train_batch_size_per_learner: 8192, minibatch_size: 1024}

``model`` holds fields of RLlib's ``DefaultModelConfig`` and ``hyperparameters`` keywords of
``PPOConfig.training``; RLlib checks both when the program builds the algorithm (this module
imports no ray). Every other key is checked here; an unknown one names the valid ones.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from agents.config_checks import (
    ConfigError,
    bad_value,
    check_env_kwargs,
    check_int,
    check_known_keys,
    check_mapping,
    check_str,
)
from omni_gym.envs.registration import ENV_IDS


@dataclass(frozen=True)
class RLlibConfig:
    """A validated :mod:`agents.rllib_train` config (see the module docstring)."""

    env_id: str
    total_timesteps: int
    description: str = ""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    num_env_runners: int = 0
    num_envs_per_env_runner: int = 64
    rollout_fragment_length: int = 128
    torch_threads: int = 1
    model: dict[str, Any] = field(default_factory=dict)
    hyperparameters: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, raw: Any, source: str) -> RLlibConfig:
        """Check a parsed YAML config.

        Args:
            raw: The parsed YAML (a mapping).
            source: Where it came from, for the messages (a path, ``--set overrides of ...``).

        Raises:
            ConfigError: On a missing, unknown or bad key, naming it and ``source``.
        """
        if not isinstance(raw, Mapping):
            raise ConfigError(f"{source} must hold a mapping of config keys, got {raw!r}")
        check_known_keys(raw, KEYS, source)
        for key in ("env_id", "total_timesteps"):
            if key not in raw:
                raise ConfigError(f"missing key {key!r} in {source}")
        description = raw.get("description", "")
        if not isinstance(description, str):
            raise bad_value("description", source, "must be a string", description)
        return cls(
            env_id=check_str("env_id", raw["env_id"], source, ENV_IDS),
            total_timesteps=check_int("total_timesteps", raw["total_timesteps"], source, 1),
            description=description,
            env_kwargs=check_env_kwargs("env_kwargs", raw.get("env_kwargs"), source),
            seed=check_int("seed", raw.get("seed", 0), source),
            num_env_runners=check_int("num_env_runners", raw.get("num_env_runners", 0), source),
            num_envs_per_env_runner=check_int(
                "num_envs_per_env_runner", raw.get("num_envs_per_env_runner", 64), source, 1
            ),
            rollout_fragment_length=check_int(
                "rollout_fragment_length", raw.get("rollout_fragment_length", 128), source, 1
            ),
            torch_threads=check_int("torch_threads", raw.get("torch_threads", 1), source, 1),
            model=check_mapping("model", raw.get("model"), source),
            hyperparameters=check_mapping("hyperparameters", raw.get("hyperparameters"), source),
        )

    @property
    def steps_per_iteration(self) -> int:
        """Env steps one iteration samples (all runners; the driver samples if there are none)."""
        runners = max(self.num_env_runners, 1)
        return runners * self.num_envs_per_env_runner * self.rollout_fragment_length


#: The keys of a config file.
KEYS = (
    "description",
    "env_id",
    "env_kwargs",
    "total_timesteps",
    "seed",
    "num_env_runners",
    "num_envs_per_env_runner",
    "rollout_fragment_length",
    "torch_threads",
    "model",
    "hyperparameters",
)

__all__ = ["KEYS", "RLlibConfig"]
