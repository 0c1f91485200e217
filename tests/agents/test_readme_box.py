"""The README's box section: every velocity-only entry beside its box entry, from the file."""

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from agents import readme_box
from agents.readme import Board

ROOT = Path(__file__).resolve().parents[2]


def _payload() -> dict[str, Any]:
    return json.loads((ROOT / "docs" / "leaderboard.json").read_text(encoding="utf-8"))


def test_each_strategy_and_priority_is_paired_with_its_box_entry() -> None:
    board = Board.from_payload(_payload(), "test")
    pairs = readme_box.box_pairs(board)
    assert {v for v, _ in pairs} == {
        f"{s}/{p}" for s in readme_box.BOX_STRATEGIES for p in ("position", "heading")
    }
    assert all(b == v + " box" for v, b in pairs)


def test_the_table_shows_the_files_numbers() -> None:
    board = Board.from_payload(_payload(), "test")
    pairs = readme_box.box_pairs(board)
    rows = readme_box.box_table(board, "low_grip-v0", pairs)
    assert len(rows) == 2 + 2 * len(pairs)
    r = board.result("margin/position box", "low_grip-v0")
    rms = f"{r['mean']['rms_pos_m']:#.3g} ± {r['std']['rms_pos_m']:#.3g}"
    (row,) = (x for x in rows if x.startswith("| margin/position box |"))
    assert row.split(" | ")[1] == rms


def test_the_findings_count_the_pairs_the_box_improves() -> None:
    board = Board.from_payload(_payload(), "test")
    pairs = readme_box.box_pairs(board)
    text = readme_box.box_section(board)
    for scenario in readme_box.BOX_SCENARIOS:
        better = sum(
            board.mean(b, scenario, "rms_pos_m") < board.mean(v, scenario, "rms_pos_m")
            for v, b in pairs
        )
        assert (
            f"On `{scenario}` the box lowers the RMS position error for {better} of the "
            f"{len(pairs)}" in " ".join(text.split())
        )


def test_a_file_without_box_entries_is_a_clear_error() -> None:
    payload = copy.deepcopy(_payload())
    payload["entries"] = [e for e in payload["entries"] if not e["name"].endswith(" box")]
    with pytest.raises(ValueError, match="no pair of a classical entry and its box entry"):
        readme_box.box_section(Board.from_payload(payload, "test"))
