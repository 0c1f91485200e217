"""The sweep config: what :mod:`agents.sweep` runs (``configs/sweeps/*.yaml``).

A sweep is the product of its base agent configs, its grid of overrides and its seeds; every
member is one ``agents.train`` run (a *trial*). Example::

    name: smoke
    configs:                       # base agent configs, each with its budget per trial
      - config: configs/agents/ppo_safe.yaml
        total_timesteps: 4096
        set: [bc_warmstart_steps=0] # overrides of this base only (keys as in --set)
    set: [n_envs=8]                 # overrides of every trial
    grid:                           # every combination of these values (keys as in --set)
      hyperparameters.learning_rate: [3.0e-4, 1.0e-3]
    seeds: [0, 1]
    evaluation:                     # each trial's final model, after training
      scenarios: [paper_circle]
      seeds: [1000, 1001]           # default: each scenario's evaluation seeds

Every trial's agent config is built and validated on load, so a bad key or value in any grid
point is refused before Ray starts, naming the trial; the trial then carries the resolved
config, so a worker (on another node too) needs no config files.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.agent_config import AgentConfig, load_agent_config
from agents.config_checks import (
    ConfigError,
    bad_value,
    check_int,
    check_known_keys,
    check_scenario_names,
    check_str,
)
from agents.paths import find_config
from agents.yaml_io import parse_override, read_yaml

#: The keys of a sweep config.
SWEEP_KEYS = ("name", "description", "configs", "set", "grid", "seeds", "evaluation")
#: The keys of one of its base configs.
BASE_KEYS = ("config", "total_timesteps", "set")
#: The keys of its final evaluation.
EVALUATION_KEYS = ("scenarios", "seeds")
#: Set by the sweep itself, so not allowed in ``set`` or ``grid``.
SWEEP_OWNED = ("seed", "total_timesteps")


@dataclass(frozen=True)
class TrialSpec:
    """One trial: a base agent config with overrides, a seed and a budget.

    Attributes:
        name: Unique name, also the run folder's (``<base>-<grid values>-seed<seed>``).
        point: The grid point (the name without the seed): trials differing only in the seed
            share it, and ``summary.md`` averages over them.
        base: The base agent config's path, as the sweep config names it.
        config: The resolved agent config (:meth:`AgentConfig.as_dict`), overrides applied.
        overrides: ``key=value`` overrides (``--set`` syntax), the sweep's, the base's, the grid
            point's, then ``seed`` and ``total_timesteps``, in that order.
        grid: The grid point's values by key (for the tables).
        seed: The seed.
        total_timesteps: The budget.
    """

    name: str
    point: str
    base: str
    config: Mapping[str, Any]
    overrides: tuple[str, ...]
    grid: Mapping[str, Any]
    seed: int
    total_timesteps: int

    def agent_config(self) -> AgentConfig:
        """The trial's agent config."""
        return AgentConfig.from_dict(self.config, f"trial {self.name!r}")

    def as_dict(self) -> dict[str, Any]:
        """Plain data (what Ray Tune passes to the trial; :meth:`from_dict` reads it)."""
        return {
            "name": self.name,
            "point": self.point,
            "base": self.base,
            "config": dict(self.config),
            "overrides": list(self.overrides),
            "grid": dict(self.grid),
            "seed": self.seed,
            "total_timesteps": self.total_timesteps,
        }

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> TrialSpec:
        """Read :meth:`as_dict`'s output."""
        return cls(
            name=str(raw["name"]),
            point=str(raw["point"]),
            base=str(raw["base"]),
            config=dict(raw["config"]),
            overrides=tuple(raw["overrides"]),
            grid=dict(raw["grid"]),
            seed=int(raw["seed"]),
            total_timesteps=int(raw["total_timesteps"]),
        )


@dataclass(frozen=True)
class SweepConfig:
    """A validated sweep config (see the module docstring).

    Attributes:
        name: The sweep's name (default output folder ``runs/sweeps/<name>``).
        description: Free text.
        trials: Every trial, bases outermost, then the grid (last key fastest), seeds innermost.
        eval_scenarios: Scenarios of each trial's final evaluation.
        eval_seeds: Their seeds (empty: each scenario's evaluation seeds).
    """

    name: str
    description: str
    trials: tuple[TrialSpec, ...]
    eval_scenarios: tuple[str, ...]
    eval_seeds: tuple[int, ...] = field(default=())

    def points(self) -> list[str]:
        """The grid points in trial order."""
        return list(dict.fromkeys(t.point for t in self.trials))


def _overrides(key: str, value: Any, source: str) -> list[str]:
    """A list of ``key=value`` strings, each parsed once to catch malformed ones early."""
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise bad_value(key, source, "must be a list of key=value strings", value)
    for text in value:
        path, _ = parse_override(text)
        if path[0] in SWEEP_OWNED:
            raise bad_value(key, source, f"may not set {path[0]} (the sweep sets it)", text)
    return list(value)


def _grid(value: Any, source: str) -> list[tuple[str, list[Any]]]:
    """The grid's keys with their lists of values."""
    if value is None:
        return []
    if not isinstance(value, Mapping):
        raise bad_value("grid", source, "must map override keys to lists of values", value)
    out = []
    for key, values in value.items():
        if str(key).split(".")[0] in SWEEP_OWNED:
            raise bad_value("grid", source, f"may not set {key} (the sweep sets it)", key)
        if not isinstance(values, list) or not values:
            raise bad_value(f"grid.{key}", source, "must be a non-empty list of values", values)
        out.append((str(key), list(values)))
    return out


def _label(value: Any) -> str:
    """A grid value as a short file-name-safe label."""
    text = value if isinstance(value, str) else repr(value)
    return re.sub(r"[^A-Za-z0-9.+-]+", "_", text).strip("_") or "_"


def _text(value: Any) -> str:
    """A grid value as ``--set`` text that parses back to the same value."""
    import yaml

    return (
        str(yaml.safe_dump(value, default_flow_style=True, width=10_000))
        .strip()
        .removesuffix("\n...")
    )


def parse_sweep_config(raw: Any, source: str) -> SweepConfig:
    """Validate a sweep mapping (as loaded from YAML) and expand its trials.

    Raises:
        ConfigError: Naming the bad key, grid point or value and the source.
    """
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{source} must hold a mapping of keys, got {type(raw).__name__}")
    check_known_keys(raw, SWEEP_KEYS, source)
    name = check_str("name", raw.get("name", Path(source).stem), source)
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise bad_value("name", source, "must be a file name (letters, digits, _ . -)", name)
    bases = raw.get("configs")
    if not isinstance(bases, list) or not bases:
        raise bad_value("configs", source, "must be a non-empty list of base configs", bases)
    common = _overrides("set", raw.get("set"), source)
    grid = _grid(raw.get("grid"), source)
    seeds = raw.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds:
        raise bad_value("seeds", source, "must be a non-empty list of integers >= 0", seeds)
    seeds = [check_int("seeds", s, source) for s in seeds]
    if len(set(seeds)) != len(seeds):
        raise bad_value("seeds", source, "repeats a seed", seeds)
    evaluation = raw.get("evaluation") or {}
    if not isinstance(evaluation, Mapping):
        raise bad_value("evaluation", source, "must be a mapping", evaluation)
    check_known_keys(evaluation, EVALUATION_KEYS, source, "evaluation.")
    scenarios = check_scenario_names(
        "evaluation.scenarios", evaluation.get("scenarios", ["paper_circle"]), source
    )
    eval_seeds = tuple(
        check_int("evaluation.seeds", s, source) for s in evaluation.get("seeds") or []
    )
    trials: list[TrialSpec] = []
    for j, base in enumerate(bases):
        where = f"configs[{j}]"
        if not isinstance(base, Mapping):
            raise bad_value(where, source, "must be a mapping with config, total_timesteps", base)
        check_known_keys(base, BASE_KEYS, source, f"{where}.")
        path = check_str(f"{where}.config", base.get("config"), source)
        budget = check_int(f"{where}.total_timesteps", base.get("total_timesteps"), source, 1)
        own = _overrides(f"{where}.set", base.get("set"), source)
        stem = Path(path).stem
        base_path = find_config(path)
        for values in itertools.product(*(v for _, v in grid)):
            point_grid = {k: v for (k, _), v in zip(grid, values, strict=True)}
            labels = [f"{k.split('.')[-1]}={_label(v)}" for k, v in point_grid.items()]
            point = "-".join([stem, *labels])
            for seed in seeds:
                overrides = (
                    *common,
                    *own,
                    *(f"{k}={_text(v)}" for k, v in point_grid.items()),
                    f"seed={seed}",
                    f"total_timesteps={budget}",
                )
                try:
                    cfg = load_agent_config(base_path, overrides)
                except ConfigError as exc:
                    raise ConfigError(f"{source}, trial {point}-seed{seed}: {exc}") from None
                trials.append(
                    TrialSpec(
                        name=f"{point}-seed{seed}",
                        point=point,
                        base=path,
                        config=cfg.as_dict(),
                        overrides=overrides,
                        grid=point_grid,
                        seed=seed,
                        total_timesteps=budget,
                    )
                )
    names = [t.name for t in trials]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ConfigError(f"{source}: trials would share a run folder: {', '.join(repeated)}")
    return SweepConfig(
        name=name,
        description=check_str("description", raw.get("description", ""), source),
        trials=tuple(trials),
        eval_scenarios=scenarios,
        eval_seeds=eval_seeds,
    )


def load_sweep_config(path: str | Path) -> SweepConfig:
    """Load and validate a sweep config file (see :func:`parse_sweep_config`).

    Raises:
        ConfigError: On a missing file, bad YAML, or a bad key or value.
    """
    p = find_config(path)
    return parse_sweep_config(read_yaml(p), str(p))


__all__ = [
    "SweepConfig",
    "TrialSpec",
    "load_sweep_config",
    "parse_sweep_config",
]
