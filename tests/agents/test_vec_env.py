"""The concatenating VecEnv and vectorized training (``vectorized: true``)."""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

import omni_gym  # noqa: F401
from agents import train
from agents.agent_config import AgentConfig
from agents.config_checks import ConfigError
from agents.model_loading import load_model
from agents.sb3_introspection import algo_class
from agents.vec_env import ConcatVecEnv, make_vectorized_training_env, split_envs
from omni_gym.benchmark.scenarios import get_scenario
from omni_gym.integrations.sb3 import make_sb3_vec_env

ENV_ID = "OmniTrackSafe-v0"
# Two members with different options, short episodes so that resets happen within the test.
MEMBERS = [
    (2, get_scenario("sensor_noise").kwargs(episode_steps=7)),
    (3, get_scenario("calibration_mismatch").kwargs(episode_steps=5)),
]


def _concat() -> ConcatVecEnv:
    return ConcatVecEnv([make_sb3_vec_env(ENV_ID, n, monitor=False, **kw) for n, kw in MEMBERS])


def _dummy() -> DummyVecEnv:
    fns = [lambda kw=kw: gym.make(ENV_ID, **kw) for n, kw in MEMBERS for _ in range(n)]
    return DummyVecEnv(fns)


def test_split_envs() -> None:
    assert split_envs(8, 3) == [3, 3, 2]
    assert split_envs(6, 6) == [1] * 6
    with pytest.raises(ValueError, match="cannot be split"):
        split_envs(2, 3)


def test_concatenation_matches_single_envs_bit_for_bit() -> None:
    venv, ref = _concat(), _dummy()
    assert venv.num_envs == ref.num_envs == 5
    assert venv.seed(11) == ref.seed(11) == list(range(11, 16))
    np.testing.assert_array_equal(venv.reset(), ref.reset())
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(16):  # several episode ends in both members
        actions = rng.uniform(-1, 1, (5, 3)).astype(np.float32)
        venv.step_async(actions)
        obs, rew, done, infos = venv.step_wait()
        obs_r, rew_r, done_r, infos_r = ref.step(actions)
        np.testing.assert_array_equal(obs, obs_r)
        np.testing.assert_array_equal(rew, rew_r)
        np.testing.assert_array_equal(done, done_r)
        for i in np.flatnonzero(done):
            ended += 1
            np.testing.assert_array_equal(
                infos[i]["terminal_observation"], infos_r[i]["terminal_observation"]
            )
            assert infos[i]["TimeLimit.truncated"] == infos_r[i]["TimeLimit.truncated"]
    assert ended >= 5
    venv.close()
    ref.close()


def test_attributes_and_methods_route_global_indices() -> None:
    venv = _concat()
    venv.seed(0)
    venv.reset()
    # Global sub-env 3 is member 1's sub-env 1; results come in the order asked for.
    assert venv.get_attr("render_mode", [4, 0]) == [None, None]
    gens = venv.get_attr("np_random", [3, 0])
    assert gens[0] is venv.venvs[1].get_attr("np_random", [1])[0]
    assert gens[1] is venv.venvs[0].get_attr("np_random", [0])[0]
    new = np.random.default_rng(123)
    venv.set_attr("np_random", new, [3])
    assert venv.venvs[1].get_attr("np_random", [1])[0] is new
    assert venv.get_attr("np_random", 3)[0] is new
    scenes = venv.env_method("scene", indices=[4, 1])
    assert len(scenes) == 2 and all(isinstance(s, dict) for s in scenes)
    (obs, _info), *_ = venv.env_method("reset", indices=[2], seed=5)
    single = gym.make(ENV_ID, **MEMBERS[1][1])
    np.testing.assert_array_equal(obs, single.reset(seed=5)[0])
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 5
    with pytest.raises(IndexError, match="out of range"):
        venv.get_attr("np_random", [5])
    venv.close()


def test_members_with_other_spaces_are_refused() -> None:
    a = make_sb3_vec_env(ENV_ID, 1, monitor=False)
    b = make_sb3_vec_env(ENV_ID, 1, monitor=False, lookahead_steps=(5,))
    with pytest.raises(ValueError, match="observation space"):
        ConcatVecEnv([a, b])
    with pytest.raises(ValueError, match="at least one"):
        ConcatVecEnv([])


def test_vectorized_training_env_splits_the_robots_among_the_scenarios(tmp_path: Path) -> None:
    cfg = AgentConfig.from_dict(
        {
            "algo": "PPO",
            "env_id": ENV_ID,
            "vectorized": True,
            "n_envs": 5,
            "train_scenarios": ["sensor_noise", "calibration_mismatch"],
        }
    )
    venv = make_vectorized_training_env(cfg, tmp_path / "monitor")
    assert isinstance(venv, VecMonitor) and isinstance(venv.venv, ConcatVecEnv)
    assert [v.num_envs for v in venv.venv.venvs] == [3, 2]
    scales = [v.get_attr("config")[0].model_wheel_radius_scale for v in venv.venv.venvs]
    assert scales == [1.0, 1.04]
    assert venv.reset().shape == (5, 23)
    venv.close()
    assert (tmp_path / "monitor" / "monitor.csv").is_file()


@pytest.mark.parametrize(
    ("raw", "needle"),
    [
        ({"vectorized": "yes"}, r"'vectorized'"),
        ({"vectorized": True, "n_envs": 1}, r"'n_envs'.*number of train_scenarios"),
        ({"vectorized": True, "n_envs": 4, "seed": 999}, r"'seed'.*evaluation seeds"),
    ],
)
def test_bad_vectorized_configs_are_refused(raw: dict[str, object], needle: str) -> None:
    base = {"algo": "PPO", "train_scenarios": ["sensor_noise", "calibration_mismatch"]}
    with pytest.raises(ConfigError, match=needle):
        AgentConfig.from_dict({**base, **raw})


def test_vectorized_ppo_trains_saves_and_reloads(tmp_path: Path, repo_root: Path) -> None:
    argv = [
        str(repo_root / "configs" / "agents" / "ppo_safe.yaml"),
        "--run-dir",
        str(tmp_path / "run"),
        "--total-timesteps",
        "256",
        "--seed",
        "2",
        "--no-progress",
        "--set",
        "vectorized=true",
        "--set",
        "n_envs=4",
        "--set",
        "train_scenarios=[calibration_mismatch, sensor_noise]",
        "--set",
        "env_kwargs.episode_steps=20",
        "--set",
        "bc_warmstart_steps=100",
        "--set",
        "bc_warmstart_epochs=2",
        "--set",
        "hyperparameters.n_steps=32",
        "--set",
        "hyperparameters.batch_size=64",
        "--set",
        "hyperparameters.n_epochs=2",
        "--set",
        "eval_freq=128",
        "--set",
        "eval_episodes=1",
        "--set",
        "checkpoint_freq=0",
    ]
    result = train.run(argv)
    summary = json.loads((result.run_dir / "summary.json").read_text())
    assert summary["vectorized"] is True and summary["total_timesteps"] >= 256
    assert (result.run_dir / "monitor" / "monitor.csv").is_file()
    env = gym.make(ENV_ID)
    obs = np.stack([env.reset(seed=s)[0] for s in range(8)])
    loaded = algo_class("PPO").load(result.final_model_path, device="cpu")
    np.testing.assert_array_equal(
        result.model.predict(obs, deterministic=True)[0],
        loaded.predict(obs, deterministic=True)[0],
    )
    assert load_model(result.run_dir, env=env).algo == "PPO"
