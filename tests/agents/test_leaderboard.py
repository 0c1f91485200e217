import csv
import json
from pathlib import Path

import pytest
import yaml
from boards import classical, small_board

from agents import leaderboard
from agents.leaderboard_config import LeaderboardConfig
from omni_gym.benchmark.scenarios import get_scenario

SMALL = small_board(
    classical("paper/position"), classical("sns/heading"), fig2=["paper/position", "sns/heading"]
)


COLUMNS = [
    "entry",
    "env",
    "RMS pos [m]",
    "final pos [m]",
    "RMS heading [rad]",
    "final heading [rad]",
    "settling HP [s]",
    "settled",
    "peak ‖q̇‖∞/q̇max",
    "clipped steps",
    "safety active",
    "slipping steps",
    "torque-saturated",
    "Δq̇ direction error [rad]",
    "return",
]


@pytest.fixture(scope="module")
def small_board(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:  # type: ignore[type-arg]
    out = tmp_path_factory.mktemp("board")
    cfg_path = out / "board.yaml"
    cfg_path.write_text(yaml.safe_dump(SMALL))
    assert leaderboard.main(["--config", str(cfg_path), "--out", str(out), "--no-progress"]) == 0
    return out, json.loads((out / "leaderboard.json").read_text())


def test_small_leaderboard_table_has_the_right_columns(small_board: tuple[Path, dict]) -> None:  # type: ignore[type-arg]
    out, _ = small_board
    md = (out / "leaderboard.md").read_text()
    assert list(leaderboard.TABLE_HEADER) == COLUMNS
    header = "| " + " | ".join(COLUMNS) + " |"
    assert header in md
    lines = md.splitlines()
    start = lines.index(header)
    rows = [ln for ln in lines[start + 2 :] if ln.startswith("| ")]
    assert [r.split(" | ")[0] for r in rows[:2]] == ["| paper/position", "| sns/heading"]
    n = len(COLUMNS)
    assert all(r.count(" | ") == n - 1 for r in rows[:2])
    assert "± " in rows[0] and "## heading_error-v0" in md
    assert "## RMS position error [m]" in md


def test_small_leaderboard_results_parse(small_board: tuple[Path, dict]) -> None:  # type: ignore[type-arg]
    out, data = small_board
    assert [r["entry"] for r in data["results"]] == ["paper/position", "sns/heading"]
    for r in data["results"]:
        assert r["scenario"] == "heading_error-v0" and r["seeds"] == [5, 6]
        assert len(r["episodes"]) == 2
        assert r["mean"]["length"] == get_scenario("heading_error").episode_steps
        assert r["mean"]["peak_cmd_ratio"] <= 1.0 + 1e-6
    with (out / "leaderboard.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 and float(rows[0]["rms_pos_m_mean"]) == pytest.approx(
        data["results"][0]["mean"]["rms_pos_m"]
    )
    with (out / "episodes.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 4


def test_small_leaderboard_writes_the_plots(small_board: tuple[Path, dict]) -> None:  # type: ignore[type-arg]
    out, _ = small_board
    for name in ("fig2_heading_error.png", "rms_pos_m.png", "rms_heading_rad.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG", name


def test_priorities_differ_as_the_paper_says(small_board: tuple[Path, dict]) -> None:  # type: ignore[type-arg]
    # Heading first corrects a large heading error faster than position first.
    _, data = small_board
    pos, head = (r["mean"]["rms_heading_rad"] for r in data["results"])
    assert head < pos


def test_unknown_entry_or_missing_model_is_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg_path = tmp_path / "board.yaml"
    cfg_path.write_text(yaml.safe_dump(SMALL))
    assert leaderboard.main(["--config", str(cfg_path), "--entries", "nope"]) == 2
    assert "unknown entry 'nope'" in capsys.readouterr().err
    bad = dict(SMALL, entries=[*SMALL["entries"], {"name": "m", "kind": "model", "model": "x/y"}])
    cfg_path.write_text(yaml.safe_dump(bad))
    assert leaderboard.main(["--config", str(cfg_path), "--out", str(tmp_path)]) == 2
    assert "no model" in capsys.readouterr().err


@pytest.mark.slow
def test_two_jobs_give_the_same_results(tmp_path: Path) -> None:
    cfg = LeaderboardConfig.from_dict(SMALL, "small")
    a = leaderboard.run_leaderboard(cfg, tmp_path / "a", seeds=[5], plots=False, progress=False)
    b = leaderboard.run_leaderboard(
        cfg, tmp_path / "b", seeds=[5], jobs=2, plots=False, progress=False
    )
    assert (
        json.loads(a["json"].read_text())["results"] == json.loads(b["json"].read_text())["results"]
    )


@pytest.mark.slow
def test_default_leaderboard_runs_with_the_shipped_models(tmp_path: Path) -> None:
    assert leaderboard.main(["--out", str(tmp_path), "--seeds", "1000", "--no-progress"]) == 0
    data = json.loads((tmp_path / "leaderboard.json").read_text())
    assert {e["kind"] for e in data["entries"]} == {"classical", "model"}
    assert (tmp_path / "fig2_paper_circle.png").is_file()


def test_a_model_without_a_scenario_of_its_robot_is_left_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mecanum = {"name": "mecanum", "kind": "model", "model": "models/ppo_safe_mecanum4"}
    cfg = LeaderboardConfig.from_dict({**SMALL, "entries": [*SMALL["entries"], mecanum]}, "small")
    files = leaderboard.run_leaderboard(cfg, tmp_path, seeds=[5], plots=False, progress=False)
    payload = json.loads(files["json"].read_text())
    assert [e["name"] for e in payload["entries"]] == ["paper/position", "sns/heading"]
    assert "left out (no scenario of their robot among those chosen): mecanum" in (
        capsys.readouterr().err
    )
    alone = LeaderboardConfig.from_dict({**SMALL, "entries": [mecanum], "fig2": None}, "alone")
    with pytest.raises(ValueError, match="no entry runs on the scenarios heading_error"):
        leaderboard.run_leaderboard(alone, tmp_path / "b", seeds=[5], plots=False, progress=False)
