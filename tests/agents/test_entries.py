"""Which scenarios an entry runs on: classical entries everywhere, models on their robot's."""

from __future__ import annotations

from pathlib import Path

import pytest

from agents.entries import runs_on
from agents.leaderboard_config import EntryConfig
from agents.model_loading import LoadedModel
from omni_gym.benchmark.scenarios import get_scenario


def fake_model(**env_kwargs: object) -> LoadedModel:
    return LoadedModel(Path("m.zip"), "PPO", "OmniTrackSafe-v0", env_kwargs, None, (24,))


@pytest.mark.parametrize("scenario", ["paper_circle", "mecanum_low_grip", "omni4_heading_error"])
def test_classical_entries_run_on_every_robot(scenario: str) -> None:
    entry = EntryConfig("paper/position", "classical", "paper", "position")
    assert runs_on(entry, get_scenario(scenario))


def test_a_model_runs_on_the_scenarios_of_its_robot_only() -> None:
    entry = EntryConfig("m", "model", model="models/m")
    paper_model, mecanum_model = fake_model(), fake_model(robot="mecanum4")
    assert runs_on(entry, get_scenario("paper_circle"), paper_model)
    assert not runs_on(entry, get_scenario("mecanum_low_grip"), paper_model)
    assert runs_on(entry, get_scenario("mecanum_low_grip"), mecanum_model)
    assert runs_on(entry, get_scenario("mecanum_figure_eight"), mecanum_model)
    assert not runs_on(entry, get_scenario("omni4_heading_error"), mecanum_model)
    assert not runs_on(entry, get_scenario("heading_error"), mecanum_model)
