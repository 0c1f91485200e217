import gymnasium as gym
import numpy as np
import pytest

import omni_gym  # noqa: F401  (registers the ids)
from omni_gym.control.controller import MAX_GAIN_PER_S
from omni_gym.envs.config import EnvConfig, RewardWeights


def test_defaults_are_valid_and_round_trip() -> None:
    cfg = EnvConfig()
    assert EnvConfig.from_kwargs(**cfg.as_dict()) == cfg


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"stratgy": "paper"}, "unknown option 'stratgy'; valid options: robot, trajectory, "),
        ({"trajectory": "square"}, "unknown trajectory 'square'"),
        ({"trajectory_kwargs": {"radius": 1}}, "unknown option.*'radius'"),
        ({"priority": "speed"}, "unknown priority"),
        ({"strategy": "fast"}, "unknown strategy"),
        ({"k_r": -1.0}, "k_r must be positive"),
        ({"k_phi": float("nan")}, "k_phi must be finite"),
        ({"episode_steps": 0}, "episode_steps"),
        ({"episode_steps": 2.5}, "episode_steps"),
        ({"initial_position_offset_m": (2.0, 1.0)}, "low <= high"),
        ({"initial_heading_offset_rad": (0.0, 4.0)}, r"\[0, pi\]"),
        ({"pose_noise_std_m": -0.1}, "pose_noise_std_m"),
        ({"wheel_speed_limit_rad_s": 0.0}, "wheel_speed_limit_rad_s"),
        ({"lookahead_steps": (0, 5)}, "lookahead_steps"),
        ({"reward_weights": {"pos": 1.0}}, "unknown reward weight 'pos'"),
        ({"reward_weights": {"clip": -1.0}}, "reward_weights.clip"),
        ({"k_r": "1"}, "k_r must be a number"),
        ({"k_r": True}, "k_r must be a number"),
        ({"episode_steps": 10**12}, r"episode_steps must be an integer in \[1, 1000000\]"),
        ({"lookahead_steps": ()}, "non-empty sequence of positive integers"),
        ({"lookahead_steps": 5}, "lookahead_steps must be a sequence"),
        ({"lookahead_steps": "5"}, "lookahead_steps must be a sequence"),
        ({"trajectory": ["circle"]}, "unknown trajectory"),
        ({"model_wheel_radius_scale": 1e300}, r"model_wheel_radius_scale must lie in \[0.5, 2.0\]"),
        ({"model_wheel_distance_scale": 0.1}, "model_wheel_distance_scale must lie in"),
        ({"max_linear_speed_m_s": 1e308}, r"max_linear_speed_m_s must be at most 1e\+06"),
        ({"residual_angular_speed_rad_s": 2e6}, "residual_angular_speed_rad_s must be at most"),
        ({"k_r": 1e308}, r"k_r must be at most 1e\+06 1/s \(a gain\), got 1e\+308"),
        ({"k_phi": 2e6}, r"k_phi must be at most 1e\+06 1/s \(a gain\), got 2000000.0"),
        ({"robot": "mecanum"}, "unknown robot 'mecanum'; valid robots: paper3, omni4, mecanum4"),
        ({"robot": 4}, "robot must be a name or a mapping"),
        ({"robot": {"wheels": []}}, "robot 'wheels' must be a non-empty list"),
        ({"robot": {"wheels": [{}], "mass": 3}}, "unknown robot key 'mass'"),
        (
            {"robot": {"wheels": [{"position_m": [0, 0]}]}},
            "wheel 0 lacks drive_direction, radius_m",
        ),
        (
            {
                "robot": {
                    "wheels": [{"position_m": [0, 0], "drive_direction": [1, 0], "radius_m": 0.05}]
                    * 3
                }
            },
            "cannot produce every body twist",
        ),
        (
            {
                "robot": {
                    "wheels": [{"position_m": [0, 0], "drive_direction": [2, 0], "radius_m": 0.05}]
                    * 3
                }
            },
            "drive_direction must be a unit vector",
        ),
    ],
)
def test_bad_options_are_refused_with_a_message_naming_them(kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        EnvConfig.from_kwargs(**kwargs)


def test_the_residual_env_refuses_a_gain_above_the_bound_at_construction() -> None:
    """``k_r = 1e308`` used to construct and reset, then fail in every step."""
    with pytest.raises(ValueError, match=r"k_r must be at most 1e\+06 1/s \(a gain\)"):
        gym.make("OmniTrackResidual-v0", k_r=1e308)


def test_the_largest_gains_allowed_construct_and_step_finitely() -> None:
    """``k_r = k_phi = MAX_GAIN_PER_S`` is accepted by the residual env (whose controller uses
    the gains), and full-scale actions step to finite observations, rewards and commands."""
    env = gym.make("OmniTrackResidual-v0", k_r=MAX_GAIN_PER_S, k_phi=MAX_GAIN_PER_S)
    try:
        env.reset(seed=0)
        for action in (np.ones(3), -np.ones(3), np.zeros(3)):
            obs, reward, _, _, info = env.step(action.astype(np.float32))
            assert np.all(np.isfinite(obs))
            assert np.isfinite(reward)
            assert np.all(np.isfinite(info["wheel_cmd"]))
    finally:
        env.close()


def test_mismatch_changes_only_the_model_robot() -> None:
    cfg = EnvConfig(model_wheel_radius_scale=1.03, model_wheel_distance_scale=0.97)
    np.testing.assert_array_equal(cfg.true_robot().wheel_radii, 0.05)
    np.testing.assert_allclose(cfg.model_robot().wheel_radii, 0.05 * 1.03)
    np.testing.assert_allclose(np.hypot(*cfg.model_robot().wheel_positions.T), 0.2 * 0.97)


def test_reward_weights_from_mapping() -> None:
    cfg = EnvConfig.from_kwargs(reward_weights={"clip": 2.0})
    assert cfg.reward_weights == RewardWeights(clip=2.0)


def test_numpy_scalars_are_accepted_as_plain_numbers() -> None:
    cfg = EnvConfig.from_kwargs(
        k_r=np.float32(1.5), episode_steps=np.int64(7), lookahead_steps=(np.int64(2), 3)
    )
    assert cfg.k_r == 1.5 and type(cfg.k_r) is float
    assert cfg.episode_steps == 7 and type(cfg.episode_steps) is int
    assert cfg.lookahead_steps == (2, 3) and all(type(k) is int for k in cfg.lookahead_steps)
