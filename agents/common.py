"""Helpers shared by the programs: env factories, model loading, entries as policies."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import omni_gym  # noqa: F401  (registers the env ids)
from agents.config import AgentConfig, ConfigError, EntryConfig, algo_class, read_yaml
from omni_gym.benchmark.evaluation import EvaluationResult
from omni_gym.benchmark.policies import ClassicalPolicy
from omni_gym.benchmark.scenarios import Scenario, get_scenario
from omni_gym.envs.config import EnvConfig

#: The repository root (``agents/..``): relative model paths are also looked up here.
REPO_ROOT = Path(__file__).resolve().parents[1]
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
#: Seed offset of the training envs' evaluation copy (EvalCallback), away from training seeds.
EVAL_SEED_OFFSET = 10_000
#: The env a bare model ``.zip`` (no ``config.yaml`` next to it) is evaluated on by default.
BARE_MODEL_ENV_ID = "OmniTrack-v0"


def set_torch_threads(n: int) -> None:
    """``torch.set_num_threads(n)`` (1 is fastest for small MLPs on this machine)."""
    import torch

    torch.set_num_threads(n)


def resolve_path(path: str | Path) -> Path:
    """``path`` as given if it exists, else relative to the repository root."""
    p = Path(path)
    if p.exists() or p.is_absolute():
        return p
    alt = REPO_ROOT / p
    return alt if alt.exists() else p


def find_config(path: str | Path) -> Path:
    """A config file as given, else relative to the repository root (see :func:`resolve_path`).

    So the default ``configs/...`` paths work from any working directory.

    Raises:
        ConfigError: If it is in neither place, naming both.
    """
    p = resolve_path(path)
    if p.is_file():
        return p
    if Path(path).is_absolute():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    raise ConfigError(
        f"config file {str(path)!r} not found in the working directory ({Path.cwd()}) "
        f"nor in the repository ({REPO_ROOT})"
    )


#: What the programs report as a one-line ``error:`` (exit code 2) instead of a traceback: bad
#: configs and arguments, and what torch, stable-baselines3, gymnasium or the file system refuse.
CLI_ERRORS: tuple[type[BaseException], ...] = (ValueError, RuntimeError, OSError, gym.error.Error)


def cli_error(exc: BaseException) -> int:
    """Print ``exc`` as one ``error: ...`` line on stderr and return the exit code 2."""
    import sys

    text = " ".join(str(exc).split()) or type(exc).__name__
    print(f"error: {text}", file=sys.stderr)
    return 2


def check_output_dir(path: str | Path, option: str) -> Path:
    """Refuse an output folder that cannot be one, before any work is done.

    Args:
        path: The folder (it need not exist yet).
        option: The command-line option it came from, for the message (``--out``).

    Raises:
        ConfigError: If ``path`` or one of its existing ancestors is not a folder.
    """
    p = Path(path)
    for q in (p, *p.parents):
        if q.exists():
            if not q.is_dir():
                what = "is a file" if q == p else f"is under {q}, which is a file"
                raise ConfigError(f"{option} {str(p)!r} {what}, not a folder")
            break
    return p


def _int_at_least(text: str, minimum: int, too_small: str) -> int:
    """``text`` as an integer >= ``minimum``; ``too_small`` (with ``{value}``) says otherwise."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(too_small.format(value=value))
    return value


def non_negative_int(text: str) -> int:
    """An argparse type: an integer >= 0 (reset seeds)."""
    return _int_at_least(text, 0, "{value} is negative; seeds must be integers >= 0")


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1 (worker processes)."""
    return _int_at_least(text, 1, "{value} must be an integer >= 1")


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


def saved_spaces(zip_path: Path) -> tuple[Any, Any]:
    """The observation and action spaces stored in an SB3 zip, without building the model."""
    from stable_baselines3.common.save_util import load_from_zip_file

    data, _, _ = load_from_zip_file(zip_path, load_data=True, device="cpu")
    if data is None or "observation_space" not in data:
        raise ValueError(f"{zip_path} is not a stable-baselines3 model (no observation space)")
    return data["observation_space"], data["action_space"]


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
        ValueError: Unknown algorithm, an ``algo`` that contradicts ``config.yaml``, or spaces
            that do not match ``env``.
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
    if env is not None:
        check_spaces(zip_path, env)
    model = algo_class(algo).load(zip_path, device="cpu")
    shape = tuple(int(d) for d in model.observation_space.shape)
    return LoadedModel(zip_path, algo, env_id, env_kwargs, model, shape, cfg_path)


def entry_env(
    entry: EntryConfig, scenario: Scenario, model: LoadedModel | None = None
) -> tuple[str, dict[str, Any]]:
    """The env id and the options (on top of the scenario's) an entry runs with.

    Classical entries run on ``OmniTrack-v0`` (unless ``env_id`` says otherwise) with their
    strategy and priority; model entries run on their training env with their training
    interface options (:data:`INTERFACE_KEYS`); then the entry's own ``env_kwargs``.
    """
    overrides: dict[str, Any] = {}
    if entry.kind == "classical":
        env_id = entry.env_id or "OmniTrack-v0"
        overrides.update(strategy=entry.strategy, priority=entry.priority)
    else:
        assert model is not None
        env_id = entry.env_id or model.env_id
        overrides.update(model.interface_kwargs())
        if entry.priority is not None:
            overrides["priority"] = entry.priority
        if entry.strategy is not None:
            overrides["strategy"] = entry.strategy
    overrides.update(entry.env_kwargs)
    EnvConfig.from_kwargs(**scenario.kwargs(**overrides))
    return env_id, overrides


class ModelPolicy:
    """A loaded model as a predictor (the SB3 ``predict`` interface)."""

    def __init__(self, model: Any) -> None:
        self.model = model

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[Any, Any]:
        """The model's action."""
        action, state = self.model.predict(
            observation, state=state, episode_start=episode_start, deterministic=deterministic
        )
        return action, state


def entry_policy(entry: EntryConfig, model: LoadedModel | None) -> Any:
    """A policy (or a factory ``env -> policy``) for an entry."""
    if entry.kind == "classical":
        strategy, priority = entry.strategy, entry.priority

        def factory(env: gym.Env[Any, Any]) -> ClassicalPolicy:
            return ClassicalPolicy(env, strategy=strategy, priority=priority)  # type: ignore[arg-type]

        return factory
    assert model is not None
    loaded = model

    def model_factory(env: gym.Env[Any, Any]) -> ModelPolicy:
        check_spaces(loaded.path, env)
        return ModelPolicy(loaded.model)

    return model_factory


def fmt_mean_std(mean: float, std: float, digits: int = 3) -> str:
    """``mean ± std`` in ``digits`` significant digits (``nan`` stays ``nan``)."""
    if not (math.isfinite(mean) and math.isfinite(std)):
        return f"{mean} ± {std}"
    return f"{mean:.{digits}g} ± {std:.{digits}g}"


def evaluate_entry(
    entry: EntryConfig,
    scenario: Scenario,
    *,
    model: LoadedModel | None = None,
    seeds: Sequence[int] | None = None,
    deterministic: bool = True,
    record: bool = False,
    callback: Callable[[int, Any], None] | None = None,
) -> EvaluationResult:
    """Evaluate one entry on one scenario (see :func:`omni_gym.benchmark.evaluation.evaluate`).

    Args:
        entry: The entry.
        scenario: The scenario.
        model: The loaded model of a model entry (loaded here if None).
        seeds: Reset seeds (default: the scenario's evaluation seeds).
        deterministic: Deterministic actions.
        record: Keep the time series.
        callback: Called after each episode with ``(seed, metrics)``.

    Returns:
        The :class:`omni_gym.benchmark.evaluation.EvaluationResult`.
    """
    from omni_gym.benchmark.evaluation import evaluate

    if entry.kind == "model" and model is None:
        assert entry.model is not None
        model = load_model(entry.model)
    env_id, overrides = entry_env(entry, scenario, model)
    return evaluate(
        entry_policy(entry, model),
        scenario,
        env_id,
        seeds=seeds,
        env_kwargs=overrides,
        deterministic=deterministic,
        record=record,
        callback=callback,
    )


def result_rows(entry_name: str, result: Any) -> list[dict[str, Any]]:
    """One flat row per episode of an evaluation result (for CSV)."""
    rows = []
    for seed, m in zip(result.seeds, result.episodes, strict=True):
        rows.append({"entry": entry_name, "scenario": result.scenario, "seed": seed, **m.as_dict()})
    return rows


def write_csv(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Write rows of equal keys as CSV."""
    import csv

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", newline="", encoding="utf-8") as f:
        if rows:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return out


__all__ = [
    "BARE_MODEL_ENV_ID",
    "CLI_ERRORS",
    "INTERFACE_KEYS",
    "REPO_ROOT",
    "LoadedModel",
    "ModelPolicy",
    "ScenarioMixtureEnv",
    "check_output_dir",
    "check_spaces",
    "cli_error",
    "entry_env",
    "entry_policy",
    "evaluate_entry",
    "find_config",
    "load_model",
    "make_training_env_fn",
    "model_files",
    "non_negative_int",
    "positive_int",
    "resolve_path",
    "result_rows",
    "saved_spaces",
    "set_torch_threads",
    "training_env_kwargs",
    "write_csv",
]
