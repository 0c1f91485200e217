"""The agent config: what :mod:`agents.train` trains (``configs/agents/*.yaml``).

Every key is checked on load. An unknown key is refused with the file and the valid keys
(``unknown key 'lerning_rate' in configs/agents/ppo_safe.yaml; valid keys: ...``), a bad value
with the key and what it must be. Hyperparameters are checked against the stable-baselines3
algorithm's constructor signature and policy options against its policy class
(:mod:`agents.sb3_introspection`), env options by :class:`omni_gym.envs.config.EnvConfig`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from agents.config_checks import (
    ConfigError,
    bad_value,
    check_bool,
    check_env_kwargs,
    check_int,
    check_known_keys,
    check_mapping,
    check_scenario_names,
    check_str,
)
from agents.sb3_introspection import (
    ALGOS,
    check_hyperparameter_ranges,
    check_hyperparameters,
    check_policy_kwargs,
)
from agents.yaml_io import apply_overrides, plain_data, read_yaml
from omni_gym.benchmark.scenarios import get_scenario
from omni_gym.envs.config import EnvConfig
from omni_gym.envs.registration import ENV_IDS

#: What ``bc_anchor_coef`` and ``bc_critic_steps`` need, in their error message.
_OFF_POLICY_WARM_START = "applies to SAC and TD3 with bc_warmstart_steps"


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
        check_known_keys(raw, cls.keys(), source)
        if "algo" not in raw:
            raise ConfigError(f"missing key 'algo' in {source}; valid algos: {', '.join(ALGOS)}")
        algo = check_str("algo", raw["algo"], source, ALGOS)
        env_id = check_str("env_id", raw.get("env_id", cls.env_id), source, ENV_IDS)
        policy = check_str("policy", raw.get("policy", cls.policy), source)
        policy_kwargs = check_mapping("policy_kwargs", raw.get("policy_kwargs"), source)
        check_policy_kwargs(algo, policy, policy_kwargs, source)
        sigma = raw.get("action_noise_sigma")
        if sigma is not None:
            if isinstance(sigma, bool) or not isinstance(sigma, int | float) or sigma <= 0:
                what = "must be a positive number or null"
                raise bad_value("action_noise_sigma", source, what, sigma)
            if algo == "PPO":
                raise bad_value("action_noise_sigma", source, "applies to SAC and TD3 only", sigma)
            sigma = float(sigma)
        device = check_device(raw.get("device", cls.device), source)
        bc_steps = check_int("bc_warmstart_steps", raw.get("bc_warmstart_steps", 0), source)
        anchor = raw.get("bc_anchor_coef", 0.0)
        if isinstance(anchor, bool) or not isinstance(anchor, int | float) or anchor < 0:
            raise bad_value("bc_anchor_coef", source, "must be a non-negative number", anchor)
        off_policy_warm_start = algo != "PPO" and bool(bc_steps)
        if anchor and not off_policy_warm_start:
            raise bad_value("bc_anchor_coef", source, _OFF_POLICY_WARM_START, anchor)
        critic_steps = check_int("bc_critic_steps", raw.get("bc_critic_steps", 0), source)
        if critic_steps and not off_policy_warm_start:
            raise bad_value("bc_critic_steps", source, _OFF_POLICY_WARM_START, critic_steps)
        n_envs = check_int("n_envs", raw.get("n_envs", 1), source, 1)
        vectorized = check_bool("vectorized", raw.get("vectorized", False), source)
        train_scenarios = check_scenario_names(
            "train_scenarios", raw.get("train_scenarios"), source
        )
        seed = check_int("seed", raw.get("seed", 0), source)
        if vectorized:
            check_vectorized(n_envs, seed, train_scenarios, source)
        hyperparameters = check_hyperparameters(
            algo, check_mapping("hyperparameters", raw.get("hyperparameters"), source), source
        )
        check_hyperparameter_ranges(algo, hyperparameters, n_envs, source)
        return cls(
            algo=algo,
            env_id=env_id,
            env_kwargs=check_env_kwargs("env_kwargs", raw.get("env_kwargs"), source),
            train_scenarios=train_scenarios,
            total_timesteps=check_int(
                "total_timesteps", raw.get("total_timesteps", 100_000), source, 1
            ),
            seed=seed,
            n_envs=n_envs,
            vectorized=vectorized,
            policy=policy,
            policy_kwargs=policy_kwargs,
            hyperparameters=hyperparameters,
            action_noise_sigma=sigma,
            bc_warmstart_steps=bc_steps,
            bc_warmstart_epochs=check_int(
                "bc_warmstart_epochs", raw.get("bc_warmstart_epochs", 20), source, 1
            ),
            bc_critic_steps=critic_steps,
            bc_anchor_coef=float(anchor),
            eval_freq=check_int("eval_freq", raw.get("eval_freq", 10_000), source),
            eval_episodes=check_int("eval_episodes", raw.get("eval_episodes", 5), source, 1),
            checkpoint_freq=check_int(
                "checkpoint_freq", raw.get("checkpoint_freq", 50_000), source
            ),
            device=device,
            torch_threads=check_int("torch_threads", raw.get("torch_threads", 1), source, 1),
            description=check_str("description", raw.get("description", ""), source),
        )

    def as_dict(self) -> dict[str, Any]:
        """Plain data for YAML (round-trips through :meth:`from_dict`)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = plain_data(value)
        return out

    def env_config(self) -> EnvConfig:
        """The env configuration (of the first training scenario, if any)."""
        base = get_scenario(self.train_scenarios[0]).kwargs() if self.train_scenarios else {}
        return EnvConfig.from_kwargs(**{**base, **self.env_kwargs})


def check_vectorized(n_envs: int, seed: int, train_scenarios: tuple[str, ...], source: str) -> None:
    """Refuse a vectorized config whose robots cannot be split or would replay eval episodes.

    Robot ``k`` of the concatenated batch is seeded ``seed + k`` (as ``agents.vec_env`` builds
    it); the robots of a scenario must not get one of that scenario's evaluation seeds.
    """
    if not train_scenarios:
        return
    if n_envs < len(train_scenarios):
        raise bad_value(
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
            raise bad_value(
                "seed",
                source,
                f"with vectorized: true seeds the {name!r} robots {start}..{start + size - 1}, "
                f"which include its evaluation seeds {hit}; choose another seed",
                seed,
            )
        start += size


def check_device(value: Any, source: str) -> str:
    """A torch device string (``cpu``, ``cuda``, ``cuda:1``, ``auto``, ...), checked by torch."""
    device = check_str("device", value, source)
    if device == "auto":
        return device
    import torch

    try:
        torch.device(device)
    except (RuntimeError, ValueError):
        what = "must be a torch device such as cpu, cuda or auto"
        raise bad_value("device", source, what, device) from None
    return device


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


__all__ = ["AgentConfig", "check_device", "check_vectorized", "load_agent_config"]
