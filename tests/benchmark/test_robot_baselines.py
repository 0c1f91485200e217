"""The classical baseline on every robot, and the robot scenarios."""

from __future__ import annotations

import gymnasium as gym
import pytest

import omni_gym  # noqa: F401
from omni_gym.benchmark.evaluation import run_episode
from omni_gym.benchmark.policies import ClassicalPolicy
from omni_gym.model.catalog import ROBOT_NAMES


@pytest.mark.parametrize("strategy", ["paper", "margin", "sns"])
@pytest.mark.parametrize("robot", ROBOT_NAMES)
def test_the_classical_baseline_ends_on_the_default_reference(robot: str, strategy: str) -> None:
    """Default trajectory (the circle), default start: final position error below 5 cm."""
    env = gym.make("OmniTrack-v0", robot=robot, strategy=strategy)
    policy = ClassicalPolicy(env, strategy=strategy)
    metrics, _ = run_episode(env, policy, seed=1000)
    assert not metrics.terminated
    assert metrics.final_pos_m < 0.05
    assert metrics.peak_cmd_ratio <= 1.0 + 1e-9  # the cascade kept every wheel within q̇_max
