"""RLlib: the env creators, the metrics wrapper of the native vector env, PPO on it.

Runs where the ``rllib`` extra is installed (``.ci/run`` makes a virtualenv of its own for it:
RLlib pins gymnasium 1.2.2); anywhere else, also with ray installed without RLlib's
dependencies, the module is skipped.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

try:  # ray[tune] alone imports, but RLlib then lacks its dependencies (dm_tree, ...)
    from ray.rllib.algorithms.ppo import PPOConfig  # noqa: F401
except Exception as exc:  # any failure to import RLlib means: not installed here
    pytest.skip(f"RLlib is not usable here: {exc}", allow_module_level=True)

import torch

from agents import rllib_train
from agents.config_checks import ConfigError
from agents.rllib_config import RLlibConfig
from omni_gym.benchmark.metrics import METRIC_NAMES, episode_metrics
from omni_gym.envs.registration import ENV_IDS
from omni_gym.envs.vector import OmniTrackVectorEnv
from omni_gym.integrations.rllib import (
    METRICS_KEY,
    EpisodeMetricsVectorEnv,
    env_creator,
    make_env,
    register_rllib_envs,
)

SHORT = {"episode_steps": 12, "max_position_error_m": 0.9, "initial_position_offset_m": (0.5, 0.85)}
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def _one_torch_thread() -> None:
    torch.set_num_threads(1)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_creators_make_working_single_and_batched_envs(env_id: str) -> None:
    assert env_id in register_rllib_envs()
    create = env_creator(env_id)
    single = create({"episode_steps": 5})
    assert single.spec is not None and single.spec.id == env_id
    obs, _ = single.reset(seed=0)
    assert single.observation_space.contains(obs)
    obs, reward, *_ = single.step(single.action_space.sample())
    assert single.observation_space.contains(obs) and math.isfinite(reward)

    batch = create({"episode_steps": 5, "num_envs": 3})  # what RLlib passes in vector mode
    assert isinstance(batch, EpisodeMetricsVectorEnv)
    base = batch.unwrapped
    assert isinstance(base, OmniTrackVectorEnv) and base.num_envs == 3
    assert base.spec is not None and base.spec.id == env_id
    assert type(base).__name__ == env_id.replace("-v0", "VectorEnv")
    obs, info = batch.reset(seed=0)
    assert obs.shape == (3, 23) and info == {}
    obs, reward, *_ = batch.step(batch.action_space.sample())
    assert obs.shape == (3, 23) and reward.shape == (3,) and np.isfinite(reward).all()


def test_unknown_id_and_info_mode_are_refused() -> None:
    with pytest.raises(ValueError, match="unknown env id 'OmniTrack-v9'; valid ids: OmniTrack-v0"):
        env_creator("OmniTrack-v9")
    with pytest.raises(ValueError, match="unknown info_mode 'all'; valid: metrics, full"):
        make_env("OmniTrack-v0", {"num_envs": 2, "info_mode": "all"})
    with pytest.raises(ValueError, match="unknown option 'stratgy'"):
        make_env("OmniTrackSafe-v0", {"num_envs": 2, "stratgy": "paper"})
    single = gym.make("OmniTrack-v0")
    with pytest.raises(TypeError, match="expected an OmniTrackVectorEnv, got SyncVectorEnv"):
        EpisodeMetricsVectorEnv(gym.vector.SyncVectorEnv([lambda: single]))


def _single_env_episodes(
    env_id: str, seed: int, actions: list[np.ndarray], steps: int
) -> list[tuple[list[dict[str, Any]], list[float], bool]]:
    """Robot ``k`` of the batch as a single env with seed ``seed + k``: its episodes' steps."""
    env = gym.make(env_id, **SHORT)
    env.reset(seed=seed)
    episodes: list[tuple[list[dict[str, Any]], list[float], bool]] = []
    infos: list[dict[str, Any]] = []
    rewards: list[float] = []
    t = 0
    while t < steps:
        _, r, terminated, truncated, info = env.step(actions[t])
        infos.append(info)
        rewards.append(float(r))
        t += 1
        if terminated or truncated:
            episodes.append((infos, rewards, bool(terminated)))
            infos, rewards = [], []
            env.reset()
            t += 1  # the batch spends this step on its next-step autoreset
    return episodes


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reported_metrics_are_episode_metrics_of_the_robots_own_steps(env_id: str) -> None:
    n, seed, steps = 3, 7, 40
    env = make_env(env_id, {**SHORT, "num_envs": n, "info_mode": "full"})
    env.reset(seed=seed)
    rng = np.random.default_rng(1)
    actions = [rng.uniform(-1.2, 1.2, (n, 3)).astype(np.float32) for _ in range(steps)]
    reported: list[list[dict[str, float]]] = [[] for _ in range(n)]
    for a in actions:
        *_, terminated, truncated, info = env.step(a)
        ended = terminated | truncated
        assert "e_pos" in info  # full mode passes the env's info on
        if METRICS_KEY not in info:
            assert not ended.any()
            continue
        np.testing.assert_array_equal(info["_" + METRICS_KEY], ended)
        for k in np.flatnonzero(ended):
            reported[k].append({name: info[METRICS_KEY][name][k] for name in METRIC_NAMES})
    limit = env.unwrapped.config.wheel_limit
    priority = env.unwrapped.config.priority
    for k in range(n):
        robot_actions = [a[k] for a in actions]
        episodes = _single_env_episodes(env_id, seed + k, robot_actions, steps)
        assert len(episodes) == len(reported[k]) >= 2  # the autoreset episode is checked too
        for (infos, rewards, terminated), got in zip(episodes, reported[k], strict=True):
            want = episode_metrics(
                infos,
                rewards,
                priority=priority,
                wheel_speed_limit_rad_s=limit,
                terminated=terminated,
            ).as_dict()
            assert got == pytest.approx({name: float(want[name]) for name in METRIC_NAMES})


def test_lean_info_is_empty_except_at_episode_ends() -> None:
    env = make_env("OmniTrackSafe-v0", {**SHORT, "num_envs": 2})
    env.reset(seed=0)
    seen_end = False
    for _ in range(30):
        *_, terminated, truncated, info = env.step(np.zeros((2, 3)))
        ended = terminated | truncated
        assert set(info) == ({METRICS_KEY, "_" + METRICS_KEY} if ended.any() else set())
        seen_end |= bool(ended.any())
    assert seen_end


def test_records_of_finished_episodes_are_forgotten() -> None:
    env = make_env("OmniTrack-v0", {**SHORT, "num_envs": 2})
    env.reset(seed=0)
    for _ in range(100):
        env.step(np.zeros((2, 3)))
    assert env.buffered_steps <= SHORT["episode_steps"] + 1


def _tiny(**extra: Any) -> dict[str, Any]:
    return {
        "env_id": "OmniTrackSafe-v0",
        "env_kwargs": {"episode_steps": 8},
        "total_timesteps": 64,
        "num_envs_per_env_runner": 4,
        "rollout_fragment_length": 16,
        "model": {"fcnet_hiddens": [8], "vf_share_layers": False},
        "hyperparameters": {"minibatch_size": 32, "num_epochs": 1},
        **extra,
    }


def test_ppo_config_samples_from_the_native_vector_env() -> None:
    cfg = RLlibConfig.from_dict(_tiny(), "test")
    config = rllib_train.ppo_config(cfg)
    assert config.gym_env_vectorize_mode == "vector_entry_point"
    assert config.num_envs_per_env_runner == 4
    assert config.train_batch_size_per_learner == 64
    from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

    runner = SingleAgentEnvRunner(config=config)
    try:
        assert isinstance(runner.env.env, EpisodeMetricsVectorEnv)  # inside RLlib's DictInfoToList
        assert isinstance(runner.env.unwrapped, OmniTrackVectorEnv)
        assert runner.env.unwrapped.num_envs == 4
        episodes = runner.sample(num_timesteps=64, explore=True)
        assert sum(len(e) for e in episodes) == 64
        metrics = runner.get_metrics()
        assert math.isfinite(metrics["episode_return_mean"])
        assert set(METRIC_NAMES) <= set(metrics[METRICS_KEY])
        assert 0.0 <= metrics[METRICS_KEY]["clip_frac"] <= 1.0
    finally:
        runner.stop()


def test_bad_model_or_hyperparameter_names_the_key() -> None:
    cfg = RLlibConfig.from_dict(_tiny(model={"fcnet_hidens": [8]}), "test")
    with pytest.raises(ConfigError, match=r"bad 'model'.*fcnet_hidens"):
        rllib_train.ppo_config(cfg)
    cfg = RLlibConfig.from_dict(_tiny(hyperparameters={"learning_rate": 1e-3}), "test")
    with pytest.raises(ConfigError, match=r"bad 'hyperparameters'.*learning_rate"):
        rllib_train.ppo_config(cfg)


def test_program_trains_one_iteration_and_reports_return_and_metrics(tmp_path: Path) -> None:
    out = tmp_path / "run"
    argv = [str(REPO / "configs" / "rllib" / "ppo_safe.yaml"), "--out", str(out), "--quiet"]
    for key, value in [
        ("total_timesteps", 64),
        ("num_envs_per_env_runner", 4),
        ("rollout_fragment_length", 16),
        ("env_kwargs.episode_steps", 8),
        ("hyperparameters.minibatch_size", 32),
        ("hyperparameters.num_epochs", 1),
    ]:
        argv += ["--set", f"{key}={value}"]
    assert rllib_train.main(argv) == 0
    with (out / "progress.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 1 and int(rows[0]["env_steps"]) >= 64
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert math.isfinite(summary["episode_return_mean"])
    for name in rllib_train.PROGRESS_METRICS:
        assert math.isfinite(summary[name]), name
    assert summary["rms_pos_m"] > 0.0
    assert (out / "checkpoint").is_dir() and (out / "config.yaml").is_file()
