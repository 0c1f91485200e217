"""Where the programs find configs and models: as given, the working directory, shipped files."""

from pathlib import Path

import pytest

from agents.config_checks import ConfigError
from agents.paths import REPO_ROOT, find_config, is_checkout, resolve_path, shipped_path


def test_the_working_directory_comes_before_the_shipped_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "configs").mkdir()
    (tmp_path / "configs" / "leaderboard.yaml").write_text("entries: []\n")
    assert find_config("configs/leaderboard.yaml") == Path("configs/leaderboard.yaml")
    assert find_config("configs/leaderboard.yaml").resolve() == (
        tmp_path / "configs" / "leaderboard.yaml"
    )


def test_an_explicit_path_is_taken_as_given(tmp_path: Path) -> None:
    mine = tmp_path / "mine.yaml"
    mine.write_text("entries: []\n")
    assert find_config(mine) == mine
    with pytest.raises(ConfigError, match=r"config file '.*/nope.yaml' does not exist"):
        find_config(tmp_path / "nope.yaml")


def test_from_an_empty_folder_the_shipped_files_are_found(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert is_checkout()  # the tests run from the repository
    assert find_config("configs/leaderboard.yaml") == REPO_ROOT / "configs" / "leaderboard.yaml"
    assert resolve_path("models/ppo_safe") == REPO_ROOT / "models" / "ppo_safe"
    assert shipped_path("configs/agents/ppo_safe.yaml") == (
        REPO_ROOT / "configs" / "agents" / "ppo_safe.yaml"
    )


def test_only_the_shipped_folders_are_looked_up(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert shipped_path("pyproject.toml") is None  # at the root, but not a shipped folder
    assert shipped_path("agents/paths.py") is None
    assert shipped_path("configs") is None  # a folder itself, not a file in it
    assert shipped_path(REPO_ROOT / "configs" / "leaderboard.yaml") is None  # absolute
    assert resolve_path("pyproject.toml") == Path("pyproject.toml")  # unchanged: not found


def test_a_missing_config_names_every_place_looked_in(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError) as info:
        find_config("configs/nope.yaml")
    message = str(info.value)
    assert message.startswith("config file 'configs/nope.yaml' not found in the working directory")
    for place in (str(tmp_path), "the installed package data", "shipped_configs", str(REPO_ROOT)):
        assert place in message, (place, message)
    with pytest.raises(ConfigError, match=r"'elsewhere/x.yaml' not found in the working directory"):
        find_config("elsewhere/x.yaml")
