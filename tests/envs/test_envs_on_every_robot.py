"""The envs on every robot: spaces, checkers, single == batched, pickling, seeding, SB3."""

from __future__ import annotations

import pickle
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import omni_gym  # noqa: F401
from omni_gym.envs.registration import ENV_IDS
from omni_gym.model.catalog import ROBOT_NAMES

FOUR_WHEELED = ("omni4", "mecanum4")
CUSTOM = {
    "wheels": [
        {"position_m": [0.2, 0.0], "drive_direction": [0.0, 1.0], "radius_m": 0.04},
        {"position_m": [0.0, 0.2], "drive_direction": [-1.0, 0.0], "radius_m": 0.04},
        {"position_m": [-0.2, 0.0], "drive_direction": [0.0, -1.0], "radius_m": 0.04},
        {"position_m": [0.0, -0.2], "drive_direction": [1.0, 0.0], "radius_m": 0.04},
        {"position_m": [0.14, 0.14], "drive_direction": [-0.6, 0.8], "radius_m": 0.04},
    ],
    "wheel_speed_limit_rad_s": 10.0,
    "chassis_radius_m": 0.3,
}


@pytest.mark.parametrize("robot", ROBOT_NAMES)
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spaces_follow_the_number_of_wheels(env_id: str, robot: str) -> None:
    env = gym.make(env_id, robot=robot)
    n = env.unwrapped.true_robot.n_wheels
    assert env.observation_space.shape == (20 + n,)
    assert env.action_space.shape == (3,)
    obs, _ = env.reset(seed=0)
    _, _, _, _, info = env.step(env.action_space.sample())
    assert obs.shape == (20 + n,)
    for key in ("wheel_cmd", "wheel_applied", "wheel_measured", "wheel_slip"):
        assert np.asarray(info[key]).shape == (n,)


@pytest.mark.parametrize("robot", [*FOUR_WHEELED, "custom"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_checkers_pass_on_every_robot(env_id: str, robot: str) -> None:
    spec: Any = CUSTOM if robot == "custom" else robot
    env = gym.make(env_id, robot=spec)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_checker.check_env(gym.make(env_id, robot=spec).unwrapped, warn=True)


def rollout(env: Any, seed: int, steps: int) -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        obs, reward, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        out += [np.asarray(obs), np.asarray(reward), np.asarray(info["wheel_slip"])]
        if np.any(term) or np.any(trunc):
            break
    return out


@pytest.mark.parametrize("robot", FOUR_WHEELED)
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_batched_equals_single_envs_bit_for_bit(env_id: str, robot: str) -> None:
    kwargs = {"robot": robot, "episode_steps": 40}
    batched = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", **kwargs)
    sync = gym.make_vec(env_id, num_envs=3, vectorization_mode="sync", **kwargs)
    for x, y in zip(rollout(batched, 5, 60), rollout(sync, 5, 60), strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("robot", FOUR_WHEELED)
def test_same_seed_same_episode_and_a_pickle_continues(robot: str) -> None:
    a = rollout(gym.make("OmniTrackSafe-v0", robot=robot), 3, 80)
    b = rollout(gym.make("OmniTrackSafe-v0", robot=robot), 3, 80)
    for x, y in zip(a, b, strict=True):
        assert x.tobytes() == y.tobytes()
    env = gym.make("OmniTrackSafe-v0", robot=robot).unwrapped
    env.reset(seed=1)
    for _ in range(20):
        env.step(np.array([0.8, -0.4, 0.6], dtype=np.float32))
    twin = pickle.loads(pickle.dumps(env))
    for _ in range(20):
        want, got = env.step(np.ones(3, np.float32)), twin.step(np.ones(3, np.float32))
        assert want[0].tobytes() == got[0].tobytes() and want[1] == got[1]


def test_the_robots_physics_defaults_and_the_users_overrides() -> None:
    env = gym.make("OmniTrack-v0", robot="mecanum4").unwrapped
    assert env.physics_params.chassis_box_m == (0.29, 0.19)
    assert env.physics_params.mass_kg == 20.0
    env = gym.make("OmniTrack-v0", robot="mecanum4", physics={"mass_kg": 18.0}).unwrapped
    assert env.physics_params.mass_kg == 18.0 and env.physics_params.chassis_box_m is not None
    env = gym.make("OmniTrack-v0", robot="mecanum4", physics={"chassis_radius_m": 0.4}).unwrapped
    assert env.physics_params.chassis_box_m is None
    assert env.true_robot.wheel_speed_limit_rad_s == 12.0
    env = gym.make("OmniTrack-v0", robot="mecanum4", wheel_speed_limit_rad_s=10.0).unwrapped
    assert env.true_robot.wheel_speed_limit_rad_s == 10.0


@pytest.mark.parametrize("robot", ROBOT_NAMES)
def test_true_and_model_robot_expose_the_kinematics(robot: str) -> None:
    env = gym.make("OmniTrack-v0", robot=robot, model_wheel_radius_scale=1.02).unwrapped
    twist = np.array([0.1, -0.2, 0.3])
    for r in (env.true_robot, env.model_robot):
        np.testing.assert_allclose(r.forward_kinematics(r.inverse_kinematics(twist)), twist)
    ratio = env.true_robot.inverse_kinematics(twist) / env.model_robot.inverse_kinematics(twist)
    np.testing.assert_allclose(ratio, 1.02, rtol=1e-12)


def test_the_sb3_adapter_runs_a_four_wheel_robot() -> None:
    sb3 = pytest.importorskip("omni_gym.integrations.sb3")
    venv = sb3.make_sb3_vec_env("OmniTrackSafe-v0", n_envs=4, seed=0, robot="mecanum4")
    obs = venv.reset()
    assert obs.shape == (4, 24)
    venv.step_async(np.zeros((4, 3), np.float32))
    obs, _, _, infos = venv.step_wait()
    assert obs.shape == (4, 24) and np.asarray(infos[0]["wheel_slip"]).shape == (4,)


def test_a_bad_robot_is_refused_before_anything_is_built() -> None:
    with pytest.raises(ValueError, match="unknown robot 'tank'; valid robots: paper3, omni4"):
        gym.make("OmniTrack-v0", robot="tank")
    bad = {**CUSTOM, "wheels": CUSTOM["wheels"][:2]}
    with pytest.raises(ValueError, match="at least 3 wheels"):
        gym.make("OmniTrackSafe-v0", robot=bad)
    with pytest.raises(ValueError, match="outside the chassis"):
        gym.make("OmniTrack-v0", robot={**CUSTOM, "chassis_radius_m": 0.1})
