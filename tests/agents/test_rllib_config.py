"""The config of agents.rllib_train (no RLlib needed) and the program where RLlib is missing."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from agents import rllib_train
from agents.config_checks import ConfigError
from agents.rllib_config import RLlibConfig
from agents.yaml_io import read_yaml


def test_shipped_config_is_valid_and_samples_8192_steps_per_iteration(repo_root: Path) -> None:
    path = repo_root / "configs" / "rllib" / "ppo_safe.yaml"
    cfg = RLlibConfig.from_dict(read_yaml(path), str(path))
    assert cfg.env_id == "OmniTrackSafe-v0" and cfg.num_envs_per_env_runner == 64
    assert cfg.steps_per_iteration == 8192


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        ({"env_id": "OmniTrackSafe-v0"}, "missing key 'total_timesteps' in src"),
        (
            {"env_id": "OmniTrackSafe-v0", "total_timesteps": 8, "num_envs": 4},
            "unknown key 'num_envs' in src; valid keys: description, env_id",
        ),
        (
            {"env_id": "OmniTrack-v9", "total_timesteps": 8},
            "bad value for 'env_id' in src: must be one of OmniTrack-v0",
        ),
        (
            {"env_id": "OmniTrack-v0", "total_timesteps": 0},
            "bad value for 'total_timesteps' in src: must be an integer >= 1, got 0",
        ),
        (
            {"env_id": "OmniTrack-v0", "total_timesteps": 8, "env_kwargs": {"stratgy": "x"}},
            "bad value for 'env_kwargs' in src: unknown option 'stratgy'",
        ),
        (
            {"env_id": "OmniTrack-v0", "total_timesteps": 8, "num_envs_per_env_runner": 0},
            "bad value for 'num_envs_per_env_runner' in src: must be an integer >= 1",
        ),
        ([1, 2], "src must hold a mapping of config keys"),
    ],
)
def test_bad_config_names_key_and_source(raw: object, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        RLlibConfig.from_dict(raw, "src")


def test_summary_is_the_last_iteration_in_which_episodes_ended() -> None:
    nan = math.nan
    rows = [
        {"iteration": 1, "env_steps": 10, "time_s": 1.0, "episode_return_mean": 5.0},
        {"iteration": 2, "env_steps": 20, "time_s": 2.0, "episode_return_mean": nan},
    ]
    assert rllib_train.last_reported(rows) == {
        "iteration": 1, "env_steps": 20, "time_s": 2.0, "episode_return_mean": 5.0
    }  # fmt: skip
    none_ended = [rows[1]]
    assert rllib_train.last_reported(none_ended)["iteration"] == 2


def test_program_without_rllib_says_how_to_install_it(
    repo_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    try:
        from ray.rllib.algorithms.ppo import PPOConfig  # noqa: F401
    except Exception:
        pass
    else:
        pytest.skip("RLlib is installed here (tests/integrations/test_rllib.py runs it)")
    config = str(repo_root / "configs" / "rllib" / "ppo_safe.yaml")
    assert rllib_train.main([config, "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: RLlib is not usable here") and "[rllib]" in err
