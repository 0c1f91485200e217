"""The leaderboard config: what :mod:`agents.leaderboard` runs (``configs/leaderboard.yaml``).

Entries (classical controllers with a strategy and priority, or trained models), scenarios,
seeds and the Fig.-2-style plot; every key is checked on load like the agent config's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from agents import config_checks as checks
from agents.config_checks import ConfigError
from agents.yaml_io import read_yaml
from omni_gym.benchmark.scenarios import DEFAULT_SCENARIOS
from omni_gym.control.controller import PRIORITIES
from omni_gym.control.saturation import STRATEGIES
from omni_gym.envs.registration import ENV_IDS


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
        checks.check_known_keys(raw, valid, source, "entries.")
        for key in ("name", "kind"):
            if key not in raw:
                raise ConfigError(f"missing key 'entries.{key}' in {source} (entry {raw!r})")
        name = checks.check_str("entries.name", raw["name"], source)
        kind = checks.check_str("entries.kind", raw["kind"], source, ("classical", "model"))
        strategy = raw.get("strategy")
        priority = raw.get("priority")
        if strategy is not None:
            checks.check_str("entries.strategy", strategy, source, STRATEGIES)
        if priority is not None:
            checks.check_str("entries.priority", priority, source, PRIORITIES)
        env_id = raw.get("env_id")
        if env_id is not None:
            checks.check_str("entries.env_id", env_id, source, ENV_IDS)
        model = raw.get("model")
        if kind == "classical" and (strategy is None or priority is None):
            raise ConfigError(f"classical entry {name!r} in {source} needs strategy and priority")
        if kind == "classical" and model is not None:
            raise ConfigError(f"classical entry {name!r} in {source} cannot have a model")
        if kind == "model":
            if model is None:
                raise ConfigError(f"model entry {name!r} in {source} needs 'model' (a path)")
            checks.check_str("entries.model", model, source)
        return cls(
            name=name,
            kind=kind,
            strategy=strategy,
            priority=priority,
            env_id=env_id,
            model=model,
            env_kwargs=checks.check_env_kwargs("entries.env_kwargs", raw.get("env_kwargs"), source),
            description=checks.check_str("entries.description", raw.get("description", ""), source),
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
        checks.check_known_keys(raw, [f.name for f in fields(cls)], source)
        raw_entries = raw.get("entries")
        if not isinstance(raw_entries, list) or not raw_entries:
            raise checks.bad_value(
                "entries", source, "must be a non-empty list of entries", raw_entries
            )
        entries = tuple(EntryConfig.from_dict(e, source) for e in raw_entries)
        names = [e.name for e in entries]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise checks.bad_value("entries", source, "entry names must be unique", dupes)
        scenarios = (
            checks.check_scenario_names("scenarios", raw.get("scenarios"), source)
            or DEFAULT_SCENARIOS
        )
        seeds = raw.get("seeds")
        if seeds is not None:
            if not isinstance(seeds, list) or not seeds:
                raise checks.bad_value(
                    "seeds", source, "must be a non-empty list of integers or null", seeds
                )
            seeds = tuple(checks.check_int("seeds", s, source) for s in seeds)
        deterministic = checks.check_bool("deterministic", raw.get("deterministic", True), source)
        fig = checks.check_mapping("fig2", raw.get("fig2"), source)
        checks.check_known_keys(fig, [f.name for f in fields(Fig2Config)], source, "fig2.")
        fig_scenario = checks.check_scenario_names(
            "fig2.scenario", [fig.get("scenario", "paper_circle")], source
        )
        fig_entries = fig.get("entries") or names[:2]
        if not isinstance(fig_entries, list | tuple) or any(e not in names for e in fig_entries):
            raise checks.bad_value(
                "fig2.entries", source, f"must be entry names ({', '.join(names)})", fig_entries
            )
        fig_seed = fig.get("seed")
        if fig_seed is not None:
            fig_seed = checks.check_int("fig2.seed", fig_seed, source)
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


def load_leaderboard_config(path: str | Path) -> LeaderboardConfig:
    """Load and validate a leaderboard config.

    Raises:
        ConfigError: Naming the bad key and the file.
    """
    return LeaderboardConfig.from_dict(read_yaml(path), str(path))


__all__ = ["EntryConfig", "Fig2Config", "LeaderboardConfig", "load_leaderboard_config"]
