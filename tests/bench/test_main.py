"""``python -m omni_gym.bench``: the quick run works and writes parseable JSON."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from omni_gym.bench import main as bench
from omni_gym.bench.measure import row as bench_row


def test_quick_run_writes_json_with_every_section(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "bench.json"
    done = subprocess.run(
        [sys.executable, "-m", "omni_gym.bench", "--quick", "--json", str(out)],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    data = json.loads(out.read_text())
    assert data["meta"]["quick"] is True
    rows = data["rows"]
    sections = {r["section"] for r in rows}
    expected = {"vector", "bare", "safety", "sb3", "memory"}
    assert expected <= sections
    for r in rows:
        assert {"name", "reference", "value", "reference_value", "unit", "ratio"} <= set(r)
        assert r["value"] > 0 and r["reference_value"] > 0
    assert "| section |" in done.stdout
    memory = next(r for r in rows if r["section"] == "memory")
    assert memory["unit"] == "MiB" and memory["met"] is True


def test_only_selects_sections_and_bad_arguments_fail(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "b.json"
    assert bench.main(["--quick", "--only", "memory", "--json", str(out)]) == 0
    assert [r["section"] for r in json.loads(out.read_text())["rows"]] == ["memory"]
    capsys.readouterr()
    # argparse exits with status 2 and names the problem on stderr.
    with pytest.raises(SystemExit, match=r"^2$"):
        bench.main(["--only", "nope"])
    assert "invalid choice: 'nope'" in capsys.readouterr().err
    with pytest.raises(SystemExit, match=r"^2$"):
        bench.main(["--rounds", "0"])
    assert "--steps and --rounds must be positive" in capsys.readouterr().err


def test_format_rows_marks_targets() -> None:
    row = bench_row("vector", "a", "b", 60.0, 2.0, target=">= 30", met=True)
    assert row["ratio"] == 30.0 and row["steps_per_s"] == 60.0
    table = bench.format_rows([row])
    assert "30.00" in table and "(met)" in table


def test_a_row_at_least_k_times_its_reference_is_met_only_there() -> None:
    met = bench_row("s", "a", "b", 30.0, 10.0, at_least=3)
    assert (met["target"], met["met"], met["ratio"]) == (">= 3", True, 3.0)
    missed = bench_row("s", "a", "b", 29.0, 10.0, at_least=3)
    assert (missed["target"], missed["met"]) == (">= 3", False)
    untargeted = bench_row("s", "a", "b", 29.0, 10.0)
    assert (untargeted["target"], untargeted["met"]) == ("", None)
