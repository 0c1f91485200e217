"""The README's robots section: the four-wheel robots' scenarios, every number from the file."""

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from agents import readme_robots
from agents.readme import DEFAULT_ROBOT, Board

ROOT = Path(__file__).resolve().parents[2]


def _payload() -> dict[str, Any]:
    return json.loads((ROOT / "docs" / "leaderboard.json").read_text(encoding="utf-8"))


def test_the_scenarios_of_the_other_robots_are_listed_with_their_robot() -> None:
    board = Board.from_payload(_payload(), "test")
    got = dict(readme_robots.robot_scenarios(board, DEFAULT_ROBOT))
    assert got == {
        "mecanum_figure_eight-v0": "mecanum4",
        "mecanum_low_grip-v0": "mecanum4",
        "omni4_heading_error-v0": "omni4",
    }


def test_a_table_has_the_velocity_only_entries_and_the_robots_own_model() -> None:
    board = Board.from_payload(_payload(), "test")
    rows = readme_robots.robot_table(board, "mecanum_low_grip-v0")
    names = [r.split(" | ")[0].strip("| ") for r in rows[2:]]
    assert names == [*readme_robots.velocity_only(board), "ppo_safe_mecanum4"]
    assert not any(n.endswith(" box") for n in names)
    (clip,) = (r for r in rows if r.startswith("| clip/position |"))
    slip = board.mean("clip/position", "mecanum_low_grip-v0", "slip_frac")
    assert clip.split(" | ")[5] == f"{100 * slip:.0f} %"
    omni4 = readme_robots.robot_table(board, "omni4_heading_error-v0")
    assert not any("ppo_safe_mecanum4" in r for r in omni4)  # a model runs on its robot only


def test_the_slip_finding_compares_clip_with_the_consistent_strategies() -> None:
    board = Board.from_payload(_payload(), "test")
    text = " ".join(readme_robots.robots_section(board, DEFAULT_ROBOT).split())
    clip = 100 * board.mean("clip/position", "mecanum_low_grip-v0", "slip_frac")
    assert (
        f"On `mecanum_low_grip-v0` the wheels slip on {clip:.0f} % of the steps with `clip`" in text
    )


def test_a_file_without_other_robots_is_a_clear_error() -> None:
    payload = copy.deepcopy(_payload())
    keep = ("paper_circle-v0",)
    payload["scenarios"] = {k: v for k, v in payload["scenarios"].items() if k in keep}
    payload["results"] = [r for r in payload["results"] if r["scenario"] in keep]
    with pytest.raises(ValueError, match="no scenario on a robot other than 'paper3'"):
        readme_robots.robots_section(Board.from_payload(payload, "test"), DEFAULT_ROBOT)
