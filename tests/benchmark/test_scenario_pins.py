"""Every published scenario, pinned: its options, episode length and evaluation seeds, literally.

The pins are ``scenario_pins.yaml`` beside this file. A scenario never changes once published (a
change gets a new version), so any edit of ``omni_gym/benchmark/scenarios.yaml`` must come with a
version bump and a new pin. The pins are literals, not read from the scenarios file, so changing
a value there fails here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from omni_gym.benchmark.scenarios import DEFAULT_SCENARIOS, SCENARIOS, get_scenario


class _TupleLoader(yaml.SafeLoader):
    """A YAML loader that builds every sequence as a tuple."""


_TupleLoader.add_constructor(
    "tag:yaml.org,2002:seq", lambda loader, node: tuple(loader.construct_sequence(node, deep=True))
)
PINNED: dict[str, dict[str, Any]] = yaml.load(
    (Path(__file__).parent / "scenario_pins.yaml").read_text(encoding="utf-8"), _TupleLoader
)


def test_the_published_scenarios_are_exactly_the_pinned_ones() -> None:
    assert sorted(s.key for s in SCENARIOS.values()) == sorted(PINNED)
    assert [get_scenario(name).key for name in DEFAULT_SCENARIOS] == list(PINNED)


@pytest.mark.parametrize("key", list(PINNED))
def test_scenario_options_and_seeds_are_pinned(key: str) -> None:
    scenario = get_scenario(key)
    pinned = PINNED[key]
    assert scenario.eval_seeds == pinned["eval_seeds"]
    assert scenario.episode_steps == pinned["episode_steps"]
    assert dict(scenario.env_kwargs) == pinned["env_kwargs"]
    # Exactly, types included: 8.7 is not 8.70000001, (0.3, 1.0) is not [0.3, 1.0].
    for name, value in pinned["env_kwargs"].items():
        assert type(scenario.env_kwargs[name]) is type(value), name
        assert repr(scenario.env_kwargs[name]) == repr(value), name
    assert scenario.kwargs() == {**pinned["env_kwargs"], "episode_steps": pinned["episode_steps"]}
