"""Typed, validated YAML configuration of the agents and the leaderboard.

Two kinds of files live in ``configs/``:

- ``configs/agents/*.yaml``: one :class:`AgentConfig` (algorithm, environment, budget,
  hyperparameters), loaded by :func:`load_agent_config`;
- ``configs/leaderboard.yaml``: one :class:`LeaderboardConfig` (entries and scenarios), loaded
  by :func:`load_leaderboard_config`.

Every key is checked on load. An unknown key is refused with the file and the valid keys
(``unknown key 'lerning_rate' in configs/agents/ppo_safe.yaml; valid keys: ...``), a bad value
with the key and what it must be. Hyperparameters are checked against the stable-baselines3
algorithm's constructor signature, policy options against its policy class, env options by
:class:`omni_gym.envs.config.EnvConfig`.
"""

from __future__ import annotations

import copy
import inspect
import math
import re
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from omni_gym.benchmark.scenarios import DEFAULT_SCENARIOS, get_scenario
from omni_gym.control.controller import PRIORITIES
from omni_gym.control.saturation import STRATEGIES
from omni_gym.envs.config import EnvConfig
from omni_gym.envs.registration import ENV_IDS

#: The supported stable-baselines3 algorithms.
ALGOS = ("PPO", "SAC", "TD3")
#: Algorithm constructor arguments set by the config's own fields, not by ``hyperparameters``.
_MANAGED_ALGO_ARGS = frozenset(
    {
        "self",
        "policy",
        "env",
        "policy_kwargs",
        "tensorboard_log",
        "verbose",
        "seed",
        "device",
        "_init_setup_model",
        "action_noise",
        "rollout_buffer_class",
        "replay_buffer_class",
    }
)
#: Policy constructor arguments that cannot come from YAML.
_MANAGED_POLICY_ARGS = frozenset(
    {
        "self",
        "observation_space",
        "action_space",
        "lr_schedule",
        "features_extractor_class",
        "optimizer_class",
    }
)
#: ``policy_kwargs.activation_fn`` names.
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")


class _Loader(yaml.SafeLoader):  # type: ignore[misc,unused-ignore]
    """PyYAML's safe loader, also reading ``1e-4`` as a float (YAML 1.2, unlike PyYAML's 1.1)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def load_yaml_text(text: str) -> Any:
    """Parse YAML text (safe; ``1e-4`` is a float)."""
    return yaml.load(text, Loader=_Loader)


class ConfigError(ValueError):
    """A configuration file or override is invalid (the message names the key and source)."""


def algo_class(name: str) -> Any:
    """The stable-baselines3 class of an algorithm name (imports stable-baselines3).

    Raises:
        ConfigError: On an unknown name.
    """
    if name not in ALGOS:
        raise ConfigError(f"unknown algo {name!r}; valid algos: {', '.join(ALGOS)}")
    import stable_baselines3

    return getattr(stable_baselines3, name)


def _unknown(keys: Any, valid: Sequence[str], source: str, prefix: str = "") -> None:
    unknown = [k for k in keys if k not in valid]
    if unknown:
        names = ", ".join(repr(prefix + str(k)) for k in unknown)
        word = "keys" if len(unknown) > 1 else "key"
        raise ConfigError(f"unknown {word} {names} in {source}; valid keys: {', '.join(valid)}")


def _bad(key: str, source: str, what: str, value: Any) -> ConfigError:
    return ConfigError(f"bad value for {key!r} in {source}: {what}, got {value!r}")


def _int(key: str, value: Any, source: str, minimum: int = 0) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise _bad(key, source, f"must be an integer >= {minimum}", value)
    return value


def _str(key: str, value: Any, source: str, choices: Sequence[str] | None = None) -> str:
    if not isinstance(value, str) or (choices is not None and value not in choices):
        what = "must be a string" if choices is None else f"must be one of {', '.join(choices)}"
        raise _bad(key, source, what, value)
    return value


def _mapping(key: str, value: Any, source: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise _bad(key, source, "must be a mapping", value)
    return dict(value)


def _matches(value: Any, annotation: Any) -> bool:
    """Whether a YAML value fits a constructor annotation (only YAML-expressible types)."""
    if annotation is inspect.Parameter.empty or isinstance(annotation, typing.ForwardRef | str):
        return True
    if annotation is None or annotation is type(None):
        return value is None
    if annotation is bool:
        return isinstance(value, bool)
    if annotation is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if annotation is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if annotation is str:
        return isinstance(value, str)
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        return any(_matches(value, a) for a in args)
    if origin is tuple:
        return (
            isinstance(value, list | tuple)
            and len(value) == len(args)
            and all(_matches(v, a) for v, a in zip(value, args, strict=True))
        )
    if origin is dict:
        return isinstance(value, Mapping)
    if origin is list:
        return isinstance(value, list)
    return False  # callables, classes, torch objects: not from YAML


def _signature(cls: Any, managed: frozenset[str]) -> dict[str, inspect.Parameter]:
    params = inspect.signature(cls.__init__).parameters
    return {
        k: p for k, p in params.items() if k not in managed and p.kind is p.POSITIONAL_OR_KEYWORD
    }


def check_hyperparameters(algo: str, values: Mapping[str, Any], source: str) -> dict[str, Any]:
    """Validate ``hyperparameters`` against the algorithm's constructor signature.

    Raises:
        ConfigError: Naming an unknown key (with the valid ones) or a value of the wrong type.
    """
    params = _signature(algo_class(algo), _MANAGED_ALGO_ARGS)
    _unknown(values, list(params), source, "hyperparameters.")
    out: dict[str, Any] = {}
    for key, value in values.items():
        annotation = params[key].annotation
        if not _matches(value, annotation):
            raise _bad(f"hyperparameters.{key}", source, f"must be {_type_name(annotation)}", value)
        if annotation is float and isinstance(value, int):
            value = float(value)
        out[key] = tuple(value) if isinstance(value, list) and key == "train_freq" else value
    return out


#: Numeric ranges of hyperparameters that stable-baselines3 accepts silently but that are wrong:
#: key -> (low, high, low inclusive, high inclusive); None: unbounded on that side.
HYPERPARAMETER_RANGES: dict[str, tuple[float | None, float | None, bool, bool]] = {
    "learning_rate": (0.0, None, False, False),
    "gamma": (0.0, 1.0, False, True),
    "gae_lambda": (0.0, 1.0, True, True),
    "clip_range": (0.0, None, False, False),
    "clip_range_vf": (0.0, None, False, False),
    "batch_size": (2, None, True, False),
    "n_steps": (1, None, True, False),
    "n_epochs": (1, None, True, False),
    "buffer_size": (1, None, True, False),
    "learning_starts": (0, None, True, False),
    "tau": (0.0, 1.0, False, True),
    "ent_coef": (0.0, None, True, False),
    "vf_coef": (0.0, None, True, False),
    "max_grad_norm": (0.0, None, False, False),
    "target_kl": (0.0, None, False, False),
    "policy_delay": (1, None, True, False),
    "target_policy_noise": (0.0, None, True, False),
    "target_noise_clip": (0.0, None, True, False),
}


def _range_text(low: float | None, high: float | None, low_in: bool, high_in: bool) -> str:
    if high is None:
        return f"must be {'>=' if low_in else '>'} {low}"
    return f"must be in {'[' if low_in else '('}{low}, {high}{']' if high_in else ')'}"


def check_hyperparameter_ranges(
    algo: str, values: Mapping[str, Any], n_envs: int, source: str
) -> None:
    """Refuse hyperparameter values out of range that stable-baselines3 would accept silently.

    Checks the numeric ranges of :data:`HYPERPARAMETER_RANGES` (non-numeric values such as
    SAC's ``ent_coef: auto`` are left to the type check), and for PPO that ``batch_size``
    divides the rollout size ``n_steps * n_envs`` (the algorithm's defaults where not given).

    Args:
        algo: ``PPO``, ``SAC`` or ``TD3``.
        values: The type-checked hyperparameters.
        n_envs: Parallel training envs (PPO's rollout holds ``n_steps * n_envs`` steps).
        source: Where they came from, for error messages.

    Raises:
        ConfigError: Naming the key and its valid range.
    """
    for key, value in values.items():
        if key not in HYPERPARAMETER_RANGES:
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue
        low, high, low_in, high_in = HYPERPARAMETER_RANGES[key]
        ok = math.isfinite(value)
        if low is not None:
            ok = ok and (value >= low if low_in else value > low)
        if high is not None:
            ok = ok and (value <= high if high_in else value < high)
        if not ok:
            what = _range_text(low, high, low_in, high_in)
            raise _bad(f"hyperparameters.{key}", source, what, value)
    if algo == "PPO":
        params = _signature(algo_class(algo), _MANAGED_ALGO_ARGS)
        n_steps = values.get("n_steps", params["n_steps"].default)
        batch_size = values.get("batch_size", params["batch_size"].default)
        rollout = n_steps * n_envs
        if rollout % batch_size:
            raise _bad(
                "hyperparameters.batch_size",
                source,
                f"must divide the rollout size n_steps * n_envs = {n_steps} * {n_envs} = {rollout}",
                batch_size,
            )


def check_policy_kwargs(algo: str, policy: str, values: Mapping[str, Any], source: str) -> None:
    """Validate ``policy_kwargs`` against the policy class's constructor signature.

    Raises:
        ConfigError: Naming an unknown key or a bad ``net_arch`` / ``activation_fn``.
    """
    cls = algo_class(algo)
    aliases = getattr(cls, "policy_aliases", {})
    if policy not in aliases:
        raise _bad("policy", source, f"must be one of {', '.join(aliases)}", policy)
    params = _signature(aliases[policy], _MANAGED_POLICY_ARGS)
    _unknown(values, list(params), source, "policy_kwargs.")
    for key, value in values.items():
        name = f"policy_kwargs.{key}"
        if key == "activation_fn":
            _str(name, value, source, ACTIVATIONS)
        elif key == "net_arch":
            _check_net_arch(name, value, source)
        elif not _matches(value, _default_type(params[key])):
            raise _bad(name, source, f"must be like {params[key].default!r}", value)


def _default_type(param: inspect.Parameter) -> Any:
    default = param.default
    if default is None or default is inspect.Parameter.empty:
        return inspect.Parameter.empty
    return float if isinstance(default, float) else type(default)


def _check_net_arch(name: str, value: Any, source: str) -> None:
    def layers(v: Any) -> bool:
        return isinstance(v, list) and all(
            isinstance(x, int) and not isinstance(x, bool) and x > 0 for x in v
        )

    if layers(value):
        return
    pi_vf_qf = isinstance(value, Mapping) and value and set(value) <= {"pi", "vf", "qf"}
    if pi_vf_qf and all(layers(v) for v in value.values()):
        return
    raise _bad(name, source, "must be a list of layer sizes or a mapping of pi/vf/qf lists", value)


def _type_name(annotation: Any) -> str:
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation).replace("collections.abc.", "").replace("typing.", "")


def _device(value: Any, source: str) -> str:
    """A torch device string (``cpu``, ``cuda``, ``cuda:1``, ``auto``, ...), checked by torch."""
    device = _str("device", value, source)
    if device == "auto":
        return device
    import torch

    try:
        torch.device(device)
    except (RuntimeError, ValueError):
        what = "must be a torch device such as cpu, cuda or auto"
        raise _bad("device", source, what, device) from None
    return device


def _env_kwargs(key: str, value: Any, source: str) -> dict[str, Any]:
    kwargs = _mapping(key, value, source)
    try:
        EnvConfig.from_kwargs(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"bad value for {key!r} in {source}: {exc}") from None
    return kwargs


def _scenario_names(key: str, value: Any, source: str) -> tuple[str, ...]:
    if value is None:
        return ()
    if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
        raise _bad(key, source, "must be a list of scenario names", value)
    for name in value:
        try:
            get_scenario(name)
        except ValueError as exc:
            raise ConfigError(f"bad value for {key!r} in {source}: {exc}") from None
    return tuple(value)


@dataclass(frozen=True)
class AgentConfig:
    """Everything :mod:`agents.train` needs to train one agent.

    Attributes:
        algo: ``PPO``, ``SAC`` or ``TD3``.
        env_id: The registered env id (``OmniTrack-v0``, ``OmniTrackSafe-v0``,
            ``OmniTrackResidual-v0``).
        env_kwargs: Env options (every key a field of :class:`omni_gym.envs.config.EnvConfig`); on
            top of each training scenario's when ``train_scenarios`` is given.
        train_scenarios: If not empty, each training episode draws one of these scenarios
            uniformly (with training seeds, never the scenarios' evaluation seeds).
        total_timesteps: Environment steps to train for.
        seed: Seed of the algorithm and the training envs.
        n_envs: Parallel training envs (in one process); with ``vectorized``, robots of the
            batched env (split as evenly as possible among ``train_scenarios``).
        vectorized: Train on the batched env (:mod:`omni_gym.integrations.sb3`, one batch per
            training scenario, concatenated: :mod:`agents.vec_env`) instead of ``n_envs``
            single envs in a ``DummyVecEnv``: about 15x the PPO throughput. Each robot then keeps
            its scenario for the whole run (the single-env mixture draws one per episode);
            robot ``k`` is seeded ``seed + k``, which must avoid the scenarios' evaluation
            seeds. Evaluation and the warm start still use single envs.
        policy: Policy alias (``MlpPolicy``).
        policy_kwargs: Policy options: ``net_arch``, ``activation_fn`` (a name), ...
        hyperparameters: Constructor arguments of the algorithm (checked against its signature).
        action_noise_sigma: Std of Gaussian exploration noise for SAC/TD3 (None: none).
        bc_warmstart_steps: Behaviour-cloning warm start: before training, imitate the
            classical controller (the env's strategy and priority) on this many teacher steps
            (0: none) and fit the critic to the teacher's discounted returns (PPO: the value
            net; SAC/TD3: the Q-nets on the executed actions, whose transitions also pre-fill
            the replay buffer).
        bc_warmstart_epochs: Passes over the teacher data.
        bc_critic_steps: SAC/TD3 with a warm start: gradient steps of the algorithm's own
            critic update, the actor frozen, on the pre-filled buffer before training starts,
            so that the Monte-Carlo fit becomes consistent with its TD targets (0: none).
        bc_anchor_coef: SAC/TD3 with a warm start: weight of a penalty on the actor for leaving
            the warm-started policy during training (the mean-squared difference of their
            deterministic actions on replay batches, added to every actor update; 0: none).
            Without it the critic's extrapolation to untried actions wrecks the imitated
            policy within a few thousand steps.
        eval_freq: Evaluate every this many environment steps (0: never).
        eval_episodes: Episodes per evaluation.
        checkpoint_freq: Save a checkpoint every this many environment steps (0: never).
        device: Torch device, ``cpu`` by default.
        torch_threads: ``torch.set_num_threads`` (1 is fastest for small MLPs here).
        description: Free text.
    """

    algo: str
    env_id: str = "OmniTrackSafe-v0"
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    train_scenarios: tuple[str, ...] = ()
    total_timesteps: int = 100_000
    seed: int = 0
    n_envs: int = 1
    vectorized: bool = False
    policy: str = "MlpPolicy"
    policy_kwargs: Mapping[str, Any] = field(default_factory=dict)
    hyperparameters: Mapping[str, Any] = field(default_factory=dict)
    action_noise_sigma: float | None = None
    bc_warmstart_steps: int = 0
    bc_warmstart_epochs: int = 20
    bc_critic_steps: int = 0
    bc_anchor_coef: float = 0.0
    eval_freq: int = 10_000
    eval_episodes: int = 5
    checkpoint_freq: int = 50_000
    device: str = "cpu"
    torch_threads: int = 1
    description: str = ""

    @classmethod
    def keys(cls) -> list[str]:
        """The valid top-level keys."""
        return [f.name for f in fields(cls)]

    @classmethod
    def from_dict(cls, raw: Any, source: str = "<dict>") -> AgentConfig:
        """Validate a plain mapping (as loaded from YAML).

        Args:
            raw: The mapping.
            source: Where it came from, for error messages.

        Raises:
            ConfigError: Naming the bad key and the source.
        """
        if not isinstance(raw, Mapping):
            raise ConfigError(f"{source} must hold a mapping of keys, got {type(raw).__name__}")
        _unknown(raw, cls.keys(), source)
        if "algo" not in raw:
            raise ConfigError(f"missing key 'algo' in {source}; valid algos: {', '.join(ALGOS)}")
        algo = _str("algo", raw["algo"], source, ALGOS)
        env_id = _str("env_id", raw.get("env_id", cls.env_id), source, ENV_IDS)
        policy = _str("policy", raw.get("policy", cls.policy), source)
        policy_kwargs = _mapping("policy_kwargs", raw.get("policy_kwargs"), source)
        check_policy_kwargs(algo, policy, policy_kwargs, source)
        sigma = raw.get("action_noise_sigma")
        if sigma is not None:
            if isinstance(sigma, bool) or not isinstance(sigma, int | float) or sigma <= 0:
                raise _bad("action_noise_sigma", source, "must be a positive number or null", sigma)
            if algo == "PPO":
                raise _bad("action_noise_sigma", source, "applies to SAC and TD3 only", sigma)
            sigma = float(sigma)
        device = _device(raw.get("device", cls.device), source)
        bc_steps = _int("bc_warmstart_steps", raw.get("bc_warmstart_steps", 0), source)
        anchor = raw.get("bc_anchor_coef", 0.0)
        if isinstance(anchor, bool) or not isinstance(anchor, int | float) or anchor < 0:
            raise _bad("bc_anchor_coef", source, "must be a non-negative number", anchor)
        if anchor and (algo == "PPO" or not bc_steps):
            raise _bad(
                "bc_anchor_coef", source, "applies to SAC and TD3 with bc_warmstart_steps", anchor
            )
        critic_steps = _int("bc_critic_steps", raw.get("bc_critic_steps", 0), source)
        if critic_steps and (algo == "PPO" or not bc_steps):
            raise _bad(
                "bc_critic_steps",
                source,
                "applies to SAC and TD3 with bc_warmstart_steps",
                critic_steps,
            )
        n_envs = _int("n_envs", raw.get("n_envs", 1), source, 1)
        vectorized = raw.get("vectorized", False)
        if not isinstance(vectorized, bool):
            raise _bad("vectorized", source, "must be true or false", vectorized)
        train_scenarios = _scenario_names("train_scenarios", raw.get("train_scenarios"), source)
        seed = _int("seed", raw.get("seed", 0), source)
        if vectorized:
            _check_vectorized(n_envs, seed, train_scenarios, source)
        hyperparameters = check_hyperparameters(
            algo, _mapping("hyperparameters", raw.get("hyperparameters"), source), source
        )
        check_hyperparameter_ranges(algo, hyperparameters, n_envs, source)
        return cls(
            algo=algo,
            env_id=env_id,
            env_kwargs=_env_kwargs("env_kwargs", raw.get("env_kwargs"), source),
            train_scenarios=train_scenarios,
            total_timesteps=_int("total_timesteps", raw.get("total_timesteps", 100_000), source, 1),
            seed=seed,
            n_envs=n_envs,
            vectorized=vectorized,
            policy=policy,
            policy_kwargs=policy_kwargs,
            hyperparameters=hyperparameters,
            action_noise_sigma=sigma,
            bc_warmstart_steps=bc_steps,
            bc_warmstart_epochs=_int(
                "bc_warmstart_epochs", raw.get("bc_warmstart_epochs", 20), source, 1
            ),
            bc_critic_steps=critic_steps,
            bc_anchor_coef=float(anchor),
            eval_freq=_int("eval_freq", raw.get("eval_freq", 10_000), source),
            eval_episodes=_int("eval_episodes", raw.get("eval_episodes", 5), source, 1),
            checkpoint_freq=_int("checkpoint_freq", raw.get("checkpoint_freq", 50_000), source),
            device=device,
            torch_threads=_int("torch_threads", raw.get("torch_threads", 1), source, 1),
            description=_str("description", raw.get("description", ""), source),
        )

    def as_dict(self) -> dict[str, Any]:
        """Plain data for YAML (round-trips through :meth:`from_dict`)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = _plain(value)
        return out

    def env_config(self) -> EnvConfig:
        """The env configuration (of the first training scenario, if any)."""
        base = get_scenario(self.train_scenarios[0]).kwargs() if self.train_scenarios else {}
        return EnvConfig.from_kwargs(**{**base, **self.env_kwargs})


def _check_vectorized(
    n_envs: int, seed: int, train_scenarios: tuple[str, ...], source: str
) -> None:
    """Refuse a vectorized config whose robots cannot be split or would replay eval episodes.

    Robot ``k`` of the concatenated batch is seeded ``seed + k`` (as ``agents.vec_env`` builds
    it); the robots of a scenario must not get one of that scenario's evaluation seeds.
    """
    if not train_scenarios:
        return
    if n_envs < len(train_scenarios):
        raise _bad(
            "n_envs",
            source,
            f"with vectorized: true must be at least the number of train_scenarios "
            f"({len(train_scenarios)}), one batch per scenario",
            n_envs,
        )
    base, extra = divmod(n_envs, len(train_scenarios))
    start = seed
    for j, name in enumerate(train_scenarios):
        size = base + (1 if j < extra else 0)
        hit = sorted(set(range(start, start + size)) & set(get_scenario(name).eval_seeds))
        if hit:
            raise _bad(
                "seed",
                source,
                f"with vectorized: true seeds the {name!r} robots {start}..{start + size - 1}, "
                f"which include its evaluation seeds {hit}; choose another seed",
                seed,
            )
        start += size


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


@dataclass(frozen=True)
class EntryConfig:
    """One leaderboard entry.

    Attributes:
        name: Row name in the table.
        kind: ``classical`` (the paper's controller with a strategy and priority) or ``model``
            (a trained stable-baselines3 model).
        strategy: Saturation strategy (classical entries).
        priority: ``position`` or ``heading`` (classical entries; for models: an override of
            the training priority, else the training one).
        env_id: Env id (classical default ``OmniTrack-v0``; models: their training env).
        model: Path of a model directory (``model.zip`` + ``config.yaml``) or ``.zip``.
        env_kwargs: Further env options (interface options only, e.g. ``strategy``).
        description: Free text.
    """

    name: str
    kind: str
    strategy: str | None = None
    priority: str | None = None
    env_id: str | None = None
    model: str | None = None
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    description: str = ""

    @classmethod
    def from_dict(cls, raw: Any, source: str) -> EntryConfig:
        """Validate one entry mapping.

        Raises:
            ConfigError: Naming the bad key and the source.
        """
        if not isinstance(raw, Mapping):
            raise ConfigError(f"each entry in {source} must be a mapping, got {raw!r}")
        valid = [f.name for f in fields(cls)]
        _unknown(raw, valid, source, "entries.")
        for key in ("name", "kind"):
            if key not in raw:
                raise ConfigError(f"missing key 'entries.{key}' in {source} (entry {raw!r})")
        name = _str("entries.name", raw["name"], source)
        kind = _str("entries.kind", raw["kind"], source, ("classical", "model"))
        strategy = raw.get("strategy")
        priority = raw.get("priority")
        if strategy is not None:
            _str("entries.strategy", strategy, source, STRATEGIES)
        if priority is not None:
            _str("entries.priority", priority, source, PRIORITIES)
        env_id = raw.get("env_id")
        if env_id is not None:
            _str("entries.env_id", env_id, source, ENV_IDS)
        model = raw.get("model")
        if kind == "classical" and (strategy is None or priority is None):
            raise ConfigError(f"classical entry {name!r} in {source} needs strategy and priority")
        if kind == "classical" and model is not None:
            raise ConfigError(f"classical entry {name!r} in {source} cannot have a model")
        if kind == "model":
            if model is None:
                raise ConfigError(f"model entry {name!r} in {source} needs 'model' (a path)")
            _str("entries.model", model, source)
        return cls(
            name=name,
            kind=kind,
            strategy=strategy,
            priority=priority,
            env_id=env_id,
            model=model,
            env_kwargs=_env_kwargs("entries.env_kwargs", raw.get("env_kwargs"), source),
            description=_str("entries.description", raw.get("description", ""), source),
        )


@dataclass(frozen=True)
class Fig2Config:
    """The Fig.-2-style comparison plot of the leaderboard.

    Attributes:
        scenario: Scenario to plot.
        seed: The episode's seed (default: the scenario's first evaluation seed).
        entries: Entry names, one column each (default: the first two entries).
    """

    scenario: str = "paper_circle"
    seed: int | None = None
    entries: tuple[str, ...] = ()


@dataclass(frozen=True)
class LeaderboardConfig:
    """What :mod:`agents.leaderboard` runs.

    Attributes:
        entries: The entries (rows).
        scenarios: Scenario names (default: :data:`omni_gym.benchmark.scenarios.DEFAULT_SCENARIOS`).
        seeds: Reset seeds for every scenario (default: each scenario's evaluation seeds).
        deterministic: Deterministic actions for learned entries.
        fig2: The Fig.-2-style plot.
    """

    entries: tuple[EntryConfig, ...]
    scenarios: tuple[str, ...] = DEFAULT_SCENARIOS
    seeds: tuple[int, ...] | None = None
    deterministic: bool = True
    fig2: Fig2Config = field(default_factory=Fig2Config)

    @classmethod
    def from_dict(cls, raw: Any, source: str = "<dict>") -> LeaderboardConfig:
        """Validate a plain mapping (as loaded from YAML).

        Raises:
            ConfigError: Naming the bad key and the source.
        """
        if not isinstance(raw, Mapping):
            raise ConfigError(f"{source} must hold a mapping of keys, got {type(raw).__name__}")
        _unknown(raw, [f.name for f in fields(cls)], source)
        raw_entries = raw.get("entries")
        if not isinstance(raw_entries, list) or not raw_entries:
            raise _bad("entries", source, "must be a non-empty list of entries", raw_entries)
        entries = tuple(EntryConfig.from_dict(e, source) for e in raw_entries)
        names = [e.name for e in entries]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise _bad("entries", source, "entry names must be unique", dupes)
        scenarios = _scenario_names("scenarios", raw.get("scenarios"), source) or DEFAULT_SCENARIOS
        seeds = raw.get("seeds")
        if seeds is not None:
            if not isinstance(seeds, list) or not seeds:
                raise _bad("seeds", source, "must be a non-empty list of integers or null", seeds)
            seeds = tuple(_int("seeds", s, source) for s in seeds)
        deterministic = raw.get("deterministic", True)
        if not isinstance(deterministic, bool):
            raise _bad("deterministic", source, "must be true or false", deterministic)
        fig = _mapping("fig2", raw.get("fig2"), source)
        _unknown(fig, [f.name for f in fields(Fig2Config)], source, "fig2.")
        fig_scenario = _scenario_names(
            "fig2.scenario", [fig.get("scenario", "paper_circle")], source
        )
        fig_entries = fig.get("entries") or names[:2]
        if not isinstance(fig_entries, list | tuple) or any(e not in names for e in fig_entries):
            raise _bad(
                "fig2.entries", source, f"must be entry names ({', '.join(names)})", fig_entries
            )
        fig_seed = fig.get("seed")
        if fig_seed is not None:
            fig_seed = _int("fig2.seed", fig_seed, source)
        return cls(
            entries=entries,
            scenarios=scenarios,
            seeds=seeds,
            deterministic=deterministic,
            fig2=Fig2Config(fig_scenario[0], fig_seed, tuple(fig_entries)),
        )

    def entry(self, name: str) -> EntryConfig:
        """The entry of that name.

        Raises:
            ValueError: On an unknown name, listing the valid ones.
        """
        for e in self.entries:
            if e.name == name:
                return e
        raise ValueError(
            f"unknown entry {name!r}; entries: {', '.join(e.name for e in self.entries)}"
        )


def read_yaml(path: str | Path) -> Any:
    """Read one YAML file.

    Raises:
        ConfigError: If the file is missing or not valid YAML.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file {str(p)!r} does not exist")
    try:
        return load_yaml_text(p.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p} is not valid YAML: {exc}") from None


def parse_override(text: str) -> tuple[list[str], Any]:
    """Parse a ``--set`` override ``key.sub=value`` (the value is parsed as YAML).

    Raises:
        ConfigError: Without ``=`` or with an empty key.
    """
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"override {text!r} must look like key=value (e.g. seed=3)")
    try:
        parsed = load_yaml_text(value)
    except yaml.YAMLError:
        parsed = value
    return [k.strip() for k in key.split(".")], parsed


def apply_overrides(raw: Mapping[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """A copy of ``raw`` with each ``key.sub=value`` override set.

    Raises:
        ConfigError: On a malformed override or one that descends into a non-mapping.
    """
    out = copy.deepcopy(dict(raw))
    for text in overrides:
        path, value = parse_override(text)
        node: dict[str, Any] = out
        for part in path[:-1]:
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            if not isinstance(child, dict):
                raise ConfigError(f"override {text!r}: {part!r} is not a mapping")
            node = child
        node[path[-1]] = value
    return out


def load_agent_config(path: str | Path, overrides: Sequence[str] = ()) -> AgentConfig:
    """Load and validate an agent config, then apply ``--set`` overrides.

    Raises:
        ConfigError: Naming the bad key and whether it came from the file or an override.
    """
    raw = read_yaml(path)
    cfg = AgentConfig.from_dict(raw, str(path))
    if not overrides:
        return cfg
    return AgentConfig.from_dict(apply_overrides(raw, overrides), f"--set overrides of {path}")


def load_leaderboard_config(path: str | Path) -> LeaderboardConfig:
    """Load and validate a leaderboard config.

    Raises:
        ConfigError: Naming the bad key and the file.
    """
    return LeaderboardConfig.from_dict(read_yaml(path), str(path))


def dump_yaml(data: Any, path: str | Path) -> None:
    """Write plain data as YAML (keys in insertion order)."""
    Path(path).write_text(yaml.safe_dump(_plain(data), sort_keys=False), encoding="utf-8")


__all__ = [
    "ALGOS",
    "HYPERPARAMETER_RANGES",
    "AgentConfig",
    "ConfigError",
    "EntryConfig",
    "Fig2Config",
    "LeaderboardConfig",
    "algo_class",
    "apply_overrides",
    "check_hyperparameter_ranges",
    "dump_yaml",
    "load_agent_config",
    "load_leaderboard_config",
    "parse_override",
    "read_yaml",
]
