"""The episode-start draw shared by the single and the batched envs."""

import math

import numpy as np
import pytest

from omni_gym.envs.config import EnvConfig
from omni_gym.envs.episode_start import START_DRAWS, draw_start_pose, given_start_pose

INNER = 2.75


def test_a_start_that_fits_takes_one_draw_in_the_documented_order() -> None:
    cfg = EnvConfig(initial_position_offset_m=(0.3, 1.0), initial_heading_offset_rad=(0.1, 0.2))
    pose = draw_start_pose(np.random.default_rng(5), (1.0, 0.0), 0.5, cfg, INNER)
    rng = np.random.default_rng(5)
    d, theta, h = rng.uniform(0.3, 1.0), rng.uniform(-math.pi, math.pi), rng.uniform(0.1, 0.2)
    sign = 1.0 if rng.random() < 0.5 else -1.0
    assert pose == (1.0 + d * math.cos(theta), d * math.sin(theta), 0.5 + sign * h)


def test_starts_in_the_wall_are_redrawn_so_every_start_fits() -> None:
    cfg = EnvConfig(initial_position_offset_m=(2.0, 2.5))
    rng = np.random.default_rng(0)
    poses = np.array([draw_start_pose(rng, (1.0, 0.0), 0.0, cfg, INNER) for _ in range(500)])
    assert np.all(np.abs(poses[:, :2]) <= INNER)
    dist = np.hypot(poses[:, 0] - 1.0, poses[:, 1])
    assert np.all((dist >= 2.0) & (dist <= 2.5))
    assert np.mean(poses[:, 0] < 1.0) > 0.6  # the wall at +x is avoided, not the free side


def test_no_start_that_fits_is_a_clear_error() -> None:
    cfg = EnvConfig(initial_position_offset_m=(5.0, 6.0))
    with pytest.raises(ValueError, match=f"no start inside the arena.*{START_DRAWS} draws"):
        draw_start_pose(np.random.default_rng(0), (1.0, 0.0), 0.0, cfg, INNER)


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        ((0.0, 1.0), r"initial_pose must have shape \(3,\), got shape \(2,\)"),
        ((0.0, float("nan"), 0.0), r"initial_pose must be finite \(no NaN or inf\)"),
        ("abc", "initial_pose must be 3 real numbers, got 'abc'"),
        (None, "initial_pose must be 3 real numbers, got None"),
        ([True, 0, 0], r"initial_pose must be 3 real numbers, got \[True, 0, 0\]"),
        ((0.0, 1j, 0.0), "initial_pose must be 3 real numbers"),
        (np.array([True, False, False]), "initial_pose must be 3 real numbers"),
        ([0.0, [1.0, 2.0], 0.0], "initial_pose must be 3 real numbers"),
        ((3.0, 0, 0), "lies outside the arena"),
        ((0.5, 0.5, 1e17), r"initial_pose heading must lie in ±1e\+06 rad"),
    ],
)
def test_given_start_pose_is_validated(bad, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        given_start_pose(bad, INNER)
    assert given_start_pose((0.5, -0.5, 3.0), INNER) == (0.5, -0.5, 3.0)
    assert given_start_pose((0.5, -0.5, -1e6), INNER) == (0.5, -0.5, -1e6)
