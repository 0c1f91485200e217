"""The README's results are generated from committed files, and those files are reproducible."""

import copy
import difflib
import json
import re
import shutil
from pathlib import Path
from typing import Any

import pytest

from agents import leaderboard, readme
from agents.entries import evaluate_entry
from agents.leaderboard_config import load_leaderboard_config
from agents.leaderboard_tables import cell
from omni_gym.benchmark.scenarios import get_scenario

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
BOARD = ROOT / "docs" / "leaderboard.json"
BENCH = ROOT / "docs" / "bench.json"
REFERENCE = ROOT / "docs" / "reference_results.json"
#: Re-run on every commit: the baselines and one shipped model on the scenario whose README
#: rows were once stale (sensor noise), and one where the priorities differ most.
REPRODUCED_ENTRIES = ("paper/position", "sns/heading", "ppo_safe")
REPRODUCED_SCENARIOS = ("sensor_noise", "heading_error")


def _payload() -> dict[str, Any]:
    return json.loads(BOARD.read_text(encoding="utf-8"))


def _board(payload: dict[str, Any]) -> readme.Board:
    return readme.Board.from_payload(payload, "test")


def _result(payload: dict[str, Any], entry: str, scenario: str) -> dict[str, Any]:
    (r,) = (r for r in payload["results"] if r["entry"] == entry and r["scenario"] == scenario)
    return r  # type: ignore[no-any-return]


def test_readme_agrees_with_the_committed_results() -> None:
    old, new = readme.render_readme(README)
    diff = "".join(
        difflib.unified_diff(
            old.splitlines(True), new.splitlines(True), "README.md", "rendered from docs/*.json"
        )
    )
    assert old == new, f"README.md disagrees with docs/*.json (its results files):\n{diff}"


def _changed_digit(text: str, section: str) -> str:
    """``text`` with the first decimal of a section's first number changed (9 -> 8, else +1)."""
    marker = f"<!-- results:{section}:start -->"
    match = re.compile(r"\d\.(\d)").search(text, text.index(marker) + len(marker))
    assert match is not None
    digit = match.group(1)
    new = "8" if digit == "9" else str(int(digit) + 1)
    return text[: match.start(1)] + new + text[match.end(1) :]


@pytest.mark.parametrize("section", list(readme.SECTIONS))
def test_a_changed_number_in_the_readme_fails_the_check(
    tmp_path: Path, section: str, capsys: pytest.CaptureFixture[str]
) -> None:
    changed = tmp_path / "README.md"
    changed.write_text(_changed_digit(README.read_text(encoding="utf-8"), section))
    (tmp_path / "docs").mkdir()
    for f in (BOARD, BENCH, REFERENCE):
        shutil.copy(f, tmp_path / "docs" / f.name)
    (tmp_path / "models").symlink_to(ROOT / "models")
    old, new = readme.render_readme(changed)
    assert old != new
    assert readme.main(["--check", str(changed)]) == 1
    assert "differs from its results files" in capsys.readouterr().out
    # Rendering repairs it.
    assert readme.main([str(changed)]) == 0
    assert changed.read_text() == README.read_text(encoding="utf-8")


def test_the_findings_quote_the_numbers_of_the_file() -> None:
    payload = _payload()
    # The sentence about the unfiltered model quotes the table cells of its worst scenario.
    direct = [
        e["name"]
        for e in payload["entries"]
        if e["kind"] == "model" and e["env_id"] == readme.UNFILTERED_ENV
    ]
    assert direct == ["ppo_direct"]
    changed = copy.deepcopy(payload)
    r = _result(changed, "ppo_direct", "random_curve-v0")
    r["mean"]["clip_frac"] = 0.5
    r["episodes"][0]["peak_cmd_ratio"] = 2.5
    text = readme.findings_section(_board(changed))
    assert "clips on up to 50 % of steps (`random_curve-v0`" in text
    assert "commands up to 2.500 × q̇_max (`random_curve-v0`)" in text
    assert cell(r, "clip_frac", "pct") == "50 %"
    # A safe entry over the limit turns the safety claim into the measured numbers.
    assert "every learned entry has peak ‖q̇‖∞/q̇_max ≤ 1" in readme.findings_section(_board(payload))
    _result(changed, "ppo_safe", "paper_circle-v0")["episodes"][1]["peak_cmd_ratio"] = 1.25
    text = readme.findings_section(_board(changed))
    assert "≤ 1" not in text and "still reach a peak ‖q̇‖∞/q̇_max of 1.250" in text
    # A learned entry that beats the heading-priority entries on RMS heading is named.
    _result(changed, "sac_safe", "heading_error-v0")["mean"]["rms_heading_rad"] = 0.01
    assert "only here: `sac_safe` on `heading_error-v0`" in readme.findings_section(_board(changed))


def test_the_sensor_noise_rows_are_those_of_the_file() -> None:
    # The README once showed ppo_safe's sensor_noise final errors of an older run.
    payload = _payload()
    r = _result(payload, "ppo_safe", "sensor_noise-v0")
    noise_table = readme.details_section(_board(payload)).split("| sensor_noise-v0 |")[1]
    row = next(ln for ln in noise_table.splitlines() if ln.startswith("| ppo_safe |"))
    assert cell(r, "final_heading_rad", "sig") in row
    assert cell(r, "final_pos_m", "sig") in row
    assert row in README.read_text(encoding="utf-8")


def test_published_file_is_the_main_jobs_json_without_its_wall_time(tmp_path: Path) -> None:
    run = dict(_payload(), wall_time_s=123.4)
    results_json = tmp_path / "results" / "leaderboard.json"
    results_json.parent.mkdir()
    results_json.write_text(json.dumps(run))
    plot = tmp_path / "results" / "fig2_paper_circle.png"
    plot.write_bytes(b"\x89PNG")
    shutil.copy(README, tmp_path / "README.md")
    (tmp_path / "docs").mkdir()
    shutil.copy(BENCH, tmp_path / "docs" / "bench.json")
    shutil.copy(REFERENCE, tmp_path / "docs" / "reference_results.json")
    (tmp_path / "models").symlink_to(ROOT / "models")
    written = readme.publish_leaderboard(results_json, tmp_path / "README.md", [plot])
    assert written.read_text() == BOARD.read_text()  # the committed file, byte for byte
    assert (tmp_path / "docs" / "fig2_paper_circle.png").read_bytes() == b"\x89PNG"
    assert (tmp_path / "README.md").read_text() == README.read_text()


def test_leaderboard_readme_refuses_a_partial_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["--readme", str(README), "--scenarios", "sensor_noise", "--out", str(tmp_path)]
    assert leaderboard.main(argv) == 2
    assert "--readme publishes the whole leaderboard; drop --scenarios" in capsys.readouterr().err
    bare = tmp_path / "README.md"
    bare.write_text("# no markers\n")
    assert leaderboard.main(["--readme", str(bare), "--out", str(tmp_path)]) == 2
    assert "no markers for the results section(s) leaderboard" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [bare]  # refused before any episode ran


def test_marker_errors_are_clear() -> None:
    sections = {"a": "A", "b": "B"}
    good = "x\n<!-- results:a:start -->\nold\n<!-- results:a:end -->\n<!-- results:b:start -->"
    good += "<!-- results:b:end -->\ny\n"
    assert readme.replace_sections(good, sections) == (
        "x\n<!-- results:a:start -->\nA\n<!-- results:a:end -->\n<!-- results:b:start -->\nB\n"
        "<!-- results:b:end -->\ny\n"
    )
    with pytest.raises(ValueError, match="no markers for the results section"):
        readme.replace_sections("<!-- results:a:start --><!-- results:a:end -->", sections)
    with pytest.raises(ValueError, match="unknown results section 'c'"):
        readme.replace_sections(good + "<!-- results:c:start --><!-- results:c:end -->", sections)
    with pytest.raises(ValueError, match="unbalanced results markers"):
        readme.replace_sections(good + "<!-- results:a:start -->", sections)
    with pytest.raises(ValueError, match="is not followed by its end marker"):
        readme.replace_sections("<!-- results:a:start --><!-- results:b:end -->" + good, sections)
    with pytest.raises(ValueError, match="marked twice"):
        readme.replace_sections(good + "<!-- results:a:start --><!-- results:a:end -->", sections)


def test_a_bad_results_file_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "docs").mkdir()
    shutil.copy(README, tmp_path / "README.md")
    shutil.copy(BENCH, tmp_path / "docs" / "bench.json")
    assert readme.main(["--check", str(tmp_path / "README.md")]) == 2
    assert "results file" in capsys.readouterr().err
    (tmp_path / "docs" / "leaderboard.json").write_text('{"rows": []}')
    assert readme.main([str(tmp_path / "README.md")]) == 2
    assert "is not a leaderboard file" in capsys.readouterr().err
    quick = dict(json.loads(BENCH.read_text()), meta={"quick": True})
    (tmp_path / "quick.json").write_text(json.dumps(quick))
    argv = [str(tmp_path / "README.md"), "--bench", str(tmp_path / "quick.json")]
    assert readme.main(argv) == 2
    assert "--quick run" in capsys.readouterr().err


@pytest.mark.parametrize("scenario", REPRODUCED_SCENARIOS)
def test_entries_reproduce_the_committed_numbers(scenario: str) -> None:
    cfg = load_leaderboard_config(ROOT / "configs" / "leaderboard.yaml")
    payload = _payload()
    sc = get_scenario(scenario)
    for name in REPRODUCED_ENTRIES:
        got = evaluate_entry(cfg.entry(name), sc, deterministic=cfg.deterministic).as_dict()
        want = _result(payload, name, sc.key)
        # JSON keeps a float's repr, so equal means bit-identical.
        assert json.loads(json.dumps(got)) == {k: v for k, v in want.items() if k != "entry"}, name
