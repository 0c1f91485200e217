"""Trained models on disk: finding the zip and its config, checking spaces, loading on the CPU."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym

from agents.agent_config import AgentConfig
from agents.config_checks import ConfigError
from agents.paths import resolve_path
from agents.sb3_introspection import ALGOS, algo_class
from agents.yaml_io import read_yaml

#: Env options that belong to the *agent* (its interface and its safety layer / base
#: controller), carried from a model's training config into every scenario it is evaluated on.
#: Everything else (reference, start, noise, mismatch, physics, rewards) is the scenario's.
INTERFACE_KEYS = (
    "lookahead_steps",
    "max_linear_speed_m_s",
    "max_angular_speed_rad_s",
    "residual_linear_speed_m_s",
    "residual_angular_speed_rad_s",
    "priority",
    "strategy",
    "k_r",
    "k_phi",
)
#: The env a bare model ``.zip`` (no ``config.yaml`` next to it) is evaluated on by default.
BARE_MODEL_ENV_ID = "OmniTrack-v0"


@dataclass(frozen=True)
class LoadedModel:
    """A trained model with the config it was trained with.

    Attributes:
        path: The ``.zip`` file.
        algo: ``PPO``, ``SAC`` or ``TD3``.
        env_id: The training env id.
        env_kwargs: The training env options.
        model: The stable-baselines3 model (``predict``), loaded on the CPU.
        observation_shape: The observation shape the model was trained on.
        config_path: Its ``config.yaml``, or None for a bare ``.zip`` (then ``env_id`` is
            :data:`BARE_MODEL_ENV_ID` and ``env_kwargs`` empty).
    """

    path: Path
    algo: str
    env_id: str
    env_kwargs: Mapping[str, Any]
    model: Any
    observation_shape: tuple[int, ...]
    config_path: Path | None = None

    def interface_kwargs(self) -> dict[str, Any]:
        """The training options that define the agent's interface (see INTERFACE_KEYS)."""
        return {k: self.env_kwargs[k] for k in INTERFACE_KEYS if k in self.env_kwargs}


def model_files(path: str | Path) -> tuple[Path, Path | None]:
    """The ``.zip`` and (if present) ``config.yaml`` of a model directory or zip path.

    Raises:
        FileNotFoundError: If no model is there.
    """
    p = resolve_path(path)
    if p.is_dir():
        zip_path = p / "model.zip"
        cfg_path: Path | None = p / "config.yaml"
    else:
        zip_path = p if p.suffix == ".zip" else p.with_suffix(".zip")
        cfg_path = zip_path.parent / "config.yaml"
    if not zip_path.is_file():
        raise FileNotFoundError(f"no model at {str(path)!r} (looked for {zip_path})")
    if cfg_path is not None and not cfg_path.is_file():
        cfg_path = None
    return zip_path, cfg_path


def _saved_data(zip_path: Path) -> dict[str, Any]:
    from stable_baselines3.common.save_util import load_from_zip_file

    data, _, _ = load_from_zip_file(zip_path, load_data=True, device="cpu")
    if data is None or "observation_space" not in data:
        raise ValueError(f"{zip_path} is not a stable-baselines3 model (no observation space)")
    return data


def saved_spaces(zip_path: Path) -> tuple[Any, Any]:
    """The observation and action spaces stored in an SB3 zip, without building the model."""
    data = _saved_data(zip_path)
    return data["observation_space"], data["action_space"]


def check_algo(zip_path: Path, algo: str) -> None:
    """Refuse a zip whose stored policy class is not one of ``algo``'s policies.

    Raises:
        ValueError: Naming the algorithm whose policy the zip holds (``... is a PPO model,
            not SAC``).
    """
    policy = _saved_data(zip_path).get("policy_class")

    def fits(name: str) -> bool:
        return isinstance(policy, type) and issubclass(
            policy, tuple(algo_class(name).policy_aliases.values())
        )

    if isinstance(policy, type) and not fits(algo):
        saved = next((name for name in ALGOS if fits(name)), policy.__name__)
        raise ValueError(f"{zip_path} is a {saved} model, not {algo}")


def check_spaces(zip_path: Path, env: gym.Env[Any, Any]) -> None:
    """Refuse a model whose spaces differ from the env's, naming both shapes.

    Raises:
        ValueError: On an observation or action space mismatch.
    """
    obs_space, act_space = saved_spaces(zip_path)
    env_obs, env_act = env.observation_space, env.action_space
    model_obs, want_obs = tuple(obs_space.shape or ()), tuple(env_obs.shape or ())
    if model_obs != want_obs:
        raise ValueError(
            f"model {zip_path} was trained on observations of shape {model_obs} but the env "
            f"gives shape {want_obs} (different lookahead_steps?); evaluate it with its "
            "training env options"
        )
    model_act, want_act = tuple(act_space.shape or ()), tuple(env_act.shape or ())
    if model_act != want_act:
        raise ValueError(
            f"model {zip_path} acts with shape {model_act} but the env expects shape {want_act}"
        )
    if obs_space != env_obs:
        raise ValueError(f"model {zip_path} observation space {obs_space} differs from {env_obs}")
    if act_space != env_act:
        raise ValueError(f"model {zip_path} action space {act_space} differs from {env_act}")


def load_model(
    path: str | Path,
    env: gym.Env[Any, Any] | None = None,
    algo: str | None = None,
) -> LoadedModel:
    """Load a trained model on the CPU, checking its spaces against ``env`` first.

    Args:
        path: A model directory (``model.zip`` + ``config.yaml``) or a ``.zip``.
        env: If given, the env the model will act in; a space mismatch is a ``ValueError``.
        algo: The algorithm of a bare zip without ``config.yaml`` (required then). With a
            ``config.yaml`` it may be given only if it agrees with the config's ``algo``.

    Returns:
        The model; a bare zip gets the env :data:`BARE_MODEL_ENV_ID` without options.

    Raises:
        FileNotFoundError: No model there.
        ValueError: Unknown algorithm, an ``algo`` that contradicts ``config.yaml`` or the
            zip's policy (:func:`check_algo`), or spaces that do not match ``env``.
    """
    zip_path, cfg_path = model_files(path)
    env_id, env_kwargs = BARE_MODEL_ENV_ID, {}
    if algo is not None:
        algo = algo.upper()
    if cfg_path is not None:
        cfg = AgentConfig.from_dict(read_yaml(cfg_path), str(cfg_path))
        if algo is not None and algo != cfg.algo:
            raise ConfigError(
                f"--algo {algo} contradicts the model's config {cfg_path} (algo: {cfg.algo}); "
                f"drop --algo or pass --algo {cfg.algo}"
            )
        algo = cfg.algo
        env_id, env_kwargs = cfg.env_id, dict(cfg.env_kwargs)
    if algo is None:
        raise ConfigError(f"no config.yaml next to {zip_path}: pass the algorithm (PPO/SAC/TD3)")
    check_algo(zip_path, algo)
    if env is not None:
        check_spaces(zip_path, env)
    model = algo_class(algo).load(zip_path, device="cpu")
    shape = tuple(int(d) for d in model.observation_space.shape)
    return LoadedModel(zip_path, algo, env_id, env_kwargs, model, shape, cfg_path)


__all__ = [
    "BARE_MODEL_ENV_ID",
    "INTERFACE_KEYS",
    "LoadedModel",
    "check_algo",
    "check_spaces",
    "load_model",
    "model_files",
    "saved_spaces",
]
