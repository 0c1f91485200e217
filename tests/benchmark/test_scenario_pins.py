"""Every published scenario, pinned: its options, episode length and evaluation seeds, literally.

A scenario never changes once published (a change gets a new version), so any edit of a value
below must come with a version bump and a new entry here. The literals are written out rather
than derived from the module's constants, so that changing a constant fails too.
"""

from __future__ import annotations

from typing import Any

import pytest

from omni_gym.benchmark.scenarios import DEFAULT_SCENARIOS, SCENARIOS, get_scenario

HALF_PI = 1.5707963267948966
SEEDS = (1000, 1001, 1002, 1003, 1004)

PINNED: dict[str, dict[str, Any]] = {
    "paper_circle-v0": {
        "episode_steps": 600,
        "eval_seeds": SEEDS,
        "env_kwargs": {
            "trajectory": "circle",
            "wheel_speed_limit_rad_s": 8.7,
            "initial_position_offset_m": (1.5, 1.5),
            "initial_heading_offset_rad": (HALF_PI, HALF_PI),
        },
    },
    "figure_eight_fast-v0": {
        "episode_steps": 540,
        "eval_seeds": SEEDS,
        "env_kwargs": {
            "trajectory": "figure_eight",
            "trajectory_kwargs": {"amplitude_m": 0.6, "angular_speed_rad_s": 0.2388},
            "initial_position_offset_m": (0.1, 0.3),
            "initial_heading_offset_rad": (0.0, 0.3),
        },
    },
    "heading_error-v0": {
        "episode_steps": 400,
        "eval_seeds": SEEDS,
        "env_kwargs": {
            "trajectory": "circle_rotating",
            "initial_position_offset_m": (0.0, 0.2),
            "initial_heading_offset_rad": (2.5, 3.0),
        },
    },
    "calibration_mismatch-v0": {
        "episode_steps": 400,
        "eval_seeds": SEEDS,
        "env_kwargs": {
            "trajectory": "circle_rotating",
            "model_wheel_radius_scale": 1.04,
            "model_wheel_distance_scale": 0.96,
            "initial_position_offset_m": (0.3, 1.0),
            "initial_heading_offset_rad": (0.0, HALF_PI),
        },
    },
    "sensor_noise-v0": {
        "episode_steps": 400,
        "eval_seeds": SEEDS,
        "env_kwargs": {
            "trajectory": "circle",
            "pose_noise_std_m": 0.005,
            "pose_noise_bias_m": 0.015,
            "heading_noise_std_rad": 0.01,
            "initial_position_offset_m": (0.3, 1.0),
            "initial_heading_offset_rad": (0.0, HALF_PI),
        },
    },
    "random_curve-v0": {
        "episode_steps": 400,
        "eval_seeds": SEEDS,
        "env_kwargs": {
            "trajectory": "random_curve",
            "initial_position_offset_m": (0.2, 0.5),
            "initial_heading_offset_rad": (0.0, 0.5),
        },
    },
    "mecanum_figure_eight-v0": {
        "episode_steps": 560,
        "eval_seeds": SEEDS,
        "env_kwargs": {
            "robot": "mecanum4",
            "trajectory": "figure_eight",
            "trajectory_kwargs": {"amplitude_m": 0.6, "angular_speed_rad_s": 0.225},
            "initial_position_offset_m": (0.1, 0.3),
            "initial_heading_offset_rad": (0.0, 0.3),
        },
    },
    "omni4_heading_error-v0": {
        "episode_steps": 400,
        "eval_seeds": SEEDS,
        "env_kwargs": {
            "robot": "omni4",
            "trajectory": "circle_rotating",
            "initial_position_offset_m": (0.0, 0.2),
            "initial_heading_offset_rad": (2.5, 3.0),
        },
    },
    "mecanum_low_grip-v0": {
        "episode_steps": 600,
        "eval_seeds": SEEDS,
        "env_kwargs": {
            "robot": "mecanum4",
            "trajectory": "circle",
            "initial_position_offset_m": (1.5, 1.5),
            "initial_heading_offset_rad": (HALF_PI, HALF_PI),
            "physics": {"friction_coefficient": 0.3},
        },
    },
    "sharp_corners-v0": {
        "episode_steps": 640,
        "eval_seeds": SEEDS,
        "env_kwargs": {
            "trajectory": "rounded_square",
            "trajectory_kwargs": {"half_side_m": 0.8, "corner_radius_m": 0.02, "speed_m_s": 0.2},
            "initial_position_offset_m": (0.1, 0.3),
            "initial_heading_offset_rad": (0.0, 0.3),
        },
    },
    "low_grip-v0": {
        "episode_steps": 600,
        "eval_seeds": SEEDS,
        "env_kwargs": {
            "trajectory": "circle",
            "wheel_speed_limit_rad_s": 8.7,
            "initial_position_offset_m": (1.5, 1.5),
            "initial_heading_offset_rad": (HALF_PI, HALF_PI),
            "physics": {"friction_coefficient": 0.25},
        },
    },
}


def test_the_published_scenarios_are_exactly_the_pinned_ones() -> None:
    assert sorted(s.key for s in SCENARIOS.values()) == sorted(PINNED)
    assert [get_scenario(name).key for name in DEFAULT_SCENARIOS] == list(PINNED)


@pytest.mark.parametrize("key", list(PINNED))
def test_scenario_options_and_seeds_are_pinned(key: str) -> None:
    scenario = get_scenario(key)
    pinned = PINNED[key]
    assert scenario.eval_seeds == pinned["eval_seeds"]
    assert scenario.episode_steps == pinned["episode_steps"]
    assert dict(scenario.env_kwargs) == pinned["env_kwargs"]
    # Exactly, types included: 8.7 is not 8.70000001, (0.3, 1.0) is not [0.3, 1.0].
    for name, value in pinned["env_kwargs"].items():
        assert type(scenario.env_kwargs[name]) is type(value), name
        assert repr(scenario.env_kwargs[name]) == repr(value), name
    assert scenario.kwargs() == {**pinned["env_kwargs"], "episode_steps": pinned["episode_steps"]}
