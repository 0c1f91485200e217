"""The README's shipped-models table: every number from the models' own summary files."""

import json
import shutil
from pathlib import Path

import pytest

from agents import readme_models
from agents.config_checks import ConfigError

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"


def test_each_model_row_states_its_summarys_budget_and_wall_time() -> None:
    text = readme_models.models_section(MODELS)
    rows = [r for r in text.splitlines() if r.startswith("| `")]
    names = sorted(p.name for p in MODELS.iterdir() if (p / "model.zip").is_file())
    assert [r.split("`")[1] for r in rows] == names
    for row, name in zip(rows, names, strict=True):
        summary = json.loads((MODELS / name / "summary.json").read_text(encoding="utf-8"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[3] == f"{summary['total_timesteps']:,} steps"
        assert cells[4] == f"{summary['wall_time_s']:.0f}"
        assert cells[6].startswith(f"{summary['final_eval_return'][0]:.1f} ± ")


def test_the_mecanum_model_names_its_robot() -> None:
    text = readme_models.models_section(MODELS)
    (row,) = (r for r in text.splitlines() if r.startswith("| `ppo_safe_mecanum4`"))
    assert "robot mecanum4" in row


def test_a_model_without_its_summary_is_a_clear_error(tmp_path: Path) -> None:
    shutil.copytree(MODELS / "ppo_direct", tmp_path / "ppo_direct")
    (tmp_path / "ppo_direct" / "summary.json").unlink()
    with pytest.raises(ConfigError, match=r"summary\.json' does not exist"):
        readme_models.models_section(tmp_path)


def test_a_folder_without_models_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no shipped model"):
        readme_models.models_section(tmp_path)
