"""Named, versioned benchmark scenarios with fixed evaluation seeds.

A :class:`Scenario` is an environment configuration (keyword arguments of the ``OmniTrack``
envs, validated by :meth:`omni_gym.envs.config.EnvConfig.from_kwargs`), an episode length and the
seeds it is evaluated on. It fixes the *task* (reference, starting state, sensor noise, model
mismatch); the *agent* side (env id, priority, strategy, action scales) is chosen by whoever
evaluates on it. A scenario never changes once published: a change gets a new ``version``.

The published scenarios are data: ``scenarios.yaml``, read once at import by
:func:`load_scenarios` (its comments say how each scenario's numbers were chosen).

Example:
    >>> from omni_gym.benchmark.scenarios import get_scenario
    >>> scenario = get_scenario("paper_circle")
    >>> scenario.key, scenario.eval_seeds
    ('paper_circle-v0', (1000, 1001, 1002, 1003, 1004))
    >>> scenario.config().wheel_speed_limit_rad_s
    8.7
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, fields
from importlib import resources
from typing import Any

import yaml

from omni_gym.envs.config import EnvConfig
from omni_gym.validation import is_integer

#: The evaluation seeds shared by the default scenarios.
DEFAULT_EVAL_SEEDS = (1000, 1001, 1002, 1003, 1004)
#: The file of the published scenarios, beside this module.
SCENARIOS_FILE = "scenarios.yaml"


@dataclass(frozen=True)
class Scenario:
    """One benchmark scenario.

    Attributes:
        name: Identifier (``snake_case``).
        version: Version tag, ``"v0"``, ``"v1"``, ...; bumped on any change.
        description: One sentence on what the scenario tests.
        env_kwargs: Env keyword arguments (every key a field of
            :class:`~omni_gym.envs.config.EnvConfig`), without ``episode_steps``.
        eval_seeds: The fixed seeds of ``env.reset(seed=...)``, one episode each.
        episode_steps: Episode length in control steps (0.05 s each by default).

    Raises:
        ValueError: On an invalid name, version, seed list, episode length or env option
            (the message of :class:`~omni_gym.envs.config.EnvConfig` names the bad key).
    """

    name: str
    version: str
    description: str
    env_kwargs: Mapping[str, Any]
    eval_seeds: tuple[int, ...] = DEFAULT_EVAL_SEEDS
    episode_steps: int = 400

    def __post_init__(self) -> None:
        if not self.name or not self.name.replace("_", "").isalnum():
            raise ValueError(f"scenario name must be snake_case, got {self.name!r}")
        if not (self.version.startswith("v") and self.version[1:].isdigit()):
            raise ValueError(f"scenario version must look like 'v0', got {self.version!r}")
        if not isinstance(self.env_kwargs, Mapping):
            raise ValueError(f"env_kwargs of {self.name!r} must be a mapping")
        if "episode_steps" in self.env_kwargs:
            raise ValueError(
                f"scenario {self.name!r}: give episode_steps as the scenario field, "
                "not inside env_kwargs"
            )
        seeds: tuple[Any, ...] = tuple(self.eval_seeds)
        if not seeds or not all(is_integer(s) and s >= 0 for s in seeds):
            raise ValueError(
                f"eval_seeds of {self.name!r} must be non-negative integers, got {seeds!r}"
            )
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"eval_seeds of {self.name!r} repeat a seed: {seeds!r}")
        object.__setattr__(self, "eval_seeds", tuple(int(s) for s in seeds))
        object.__setattr__(self, "env_kwargs", dict(self.env_kwargs))
        try:
            EnvConfig.from_kwargs(**self.kwargs())
        except ValueError as exc:
            raise ValueError(f"scenario {self.name!r}: {exc}") from None

    @property
    def key(self) -> str:
        """``name-version``, the identifier results are filed under."""
        return f"{self.name}-{self.version}"

    def kwargs(self, **overrides: Any) -> dict[str, Any]:
        """The env keyword arguments, ``episode_steps`` included, with ``overrides`` on top."""
        out: dict[str, Any] = copy.deepcopy(dict(self.env_kwargs))
        out["episode_steps"] = self.episode_steps
        out.update(overrides)
        return out

    def config(self, **overrides: Any) -> EnvConfig:
        """The validated :class:`~omni_gym.envs.config.EnvConfig` (with ``overrides``)."""
        return EnvConfig.from_kwargs(**self.kwargs(**overrides))

    def make_env(self, env_id: str = "OmniTrackSafe-v0", **overrides: Any) -> Any:
        """``gym.make(env_id, **kwargs)`` for this scenario (gymnasium is imported only here).

        Args:
            env_id: A registered ``OmniTrack`` id.
            **overrides: Env options on top of the scenario's (e.g. ``priority``, ``strategy``,
                ``render_mode``).
        """
        import gymnasium as gym

        import omni_gym  # noqa: F401  (registers the ids)

        render_mode = overrides.pop("render_mode", None)
        kwargs = self.kwargs(**overrides)
        EnvConfig.from_kwargs(**kwargs)
        return gym.make(env_id, render_mode=render_mode, **kwargs)


def _as_tuples(value: Any) -> Any:
    """``value`` with every list (YAML sequence) turned into a tuple, recursively."""
    if isinstance(value, list):
        return tuple(_as_tuples(v) for v in value)
    if isinstance(value, dict):
        return {k: _as_tuples(v) for k, v in value.items()}
    return value


def load_scenarios(text: str) -> dict[str, Scenario]:
    """The scenarios of a YAML document, by name, in the document's order.

    Each top-level key is a scenario name; its mapping gives the other fields of
    :class:`Scenario`. Sequences become tuples.

    Raises:
        ValueError: On a document that is not a mapping of mappings, a field that
            :class:`Scenario` does not have, or an invalid scenario.
    """
    data = yaml.safe_load(text)
    if not isinstance(data, dict):
        raise ValueError("a scenarios file must map scenario names to their fields")
    known = {f.name for f in fields(Scenario)} - {"name"}
    out: dict[str, Scenario] = {}
    for name, entry in data.items():
        if not isinstance(entry, dict):
            raise ValueError(f"scenario {name!r} must be a mapping of its fields")
        unknown = sorted(set(entry) - known)
        if unknown:
            raise ValueError(
                f"scenario {name!r}: unknown field(s) {', '.join(unknown)}; "
                f"valid fields: {', '.join(sorted(known))}"
            )
        out[name] = Scenario(name=name, **_as_tuples(entry))
    return out


#: Every published scenario by name.
SCENARIOS: dict[str, Scenario] = load_scenarios(
    resources.files("omni_gym.benchmark").joinpath(SCENARIOS_FILE).read_text(encoding="utf-8")
)
#: The scenarios of the leaderboard, in table order.
DEFAULT_SCENARIOS: tuple[str, ...] = tuple(SCENARIOS)


def get_scenario(name: str) -> Scenario:
    """A scenario by name (``"paper_circle"``) or by key (``"paper_circle-v0"``).

    Raises:
        ValueError: On an unknown name or version, listing the valid names, or a name that is
            not a string.
    """
    if not isinstance(name, str):
        raise ValueError(f"a scenario name must be a string, got {name!r}")
    base, _, version = name.partition("-")
    scenario = SCENARIOS.get(base)
    if scenario is None or (version and version != scenario.version):
        valid = ", ".join(f"{s.name} ({s.key})" for s in SCENARIOS.values())
        raise ValueError(f"unknown scenario {name!r}; valid scenarios: {valid}")
    return scenario


def scenario_table(names: tuple[str, ...] | list[str] | None = None) -> str:
    """The scenarios ``names`` in row order (default: all) as a Markdown table (for the README)."""
    lines = ["| scenario | steps | seeds | what it tests | env options |", "|---|---|---|---|---|"]
    for s in (get_scenario(n) for n in (names if names is not None else list(SCENARIOS))):
        options = ", ".join(f"`{k}={_fmt(v)}`" for k, v in s.env_kwargs.items())
        seeds = _seeds_text(s.eval_seeds)
        lines.append(f"| `{s.key}` | {s.episode_steps} | {seeds} | {s.description} | {options} |")
    return "\n".join(lines)


def _seeds_text(seeds: tuple[int, ...]) -> str:
    """``"1000-1004"`` for consecutive seeds, else the list."""
    if len(seeds) > 1 and list(seeds) == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(map(str, seeds))


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, tuple | list):
        return "(" + ", ".join(_fmt(v) for v in value) + ")"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items()) + "}"
    return str(value)


__all__ = [
    "DEFAULT_SCENARIOS",
    "SCENARIOS",
    "Scenario",
    "get_scenario",
    "load_scenarios",
    "scenario_table",
]
