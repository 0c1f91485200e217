"""The env option ``wheel_accel_limit_rad_s2``: the box around the wheels, certified against."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest

import omni_gym  # noqa: F401  (registers the ids)
from agents.box_check import SAFE_IDS, box_excess
from omni_gym.control.controller import PRIORITIES
from omni_gym.control.saturation import STRATEGIES
from omni_gym.envs.config import EnvConfig
from omni_gym.model.catalog import robot_design
from omni_gym.sim.accel import wheel_accel_limit
from omni_gym.sim.params import PhysicsParams

OPTION = "wheel_accel_limit_rad_s2"


@pytest.mark.parametrize(
    ("value", "match"),
    [
        (-1.0, r"wheel_accel_limit_rad_s2 must be positive, got -1\.0"),
        (0.0, r"wheel_accel_limit_rad_s2 must be positive, got 0\.0"),
        (float("nan"), "wheel_accel_limit_rad_s2 must be finite, got nan"),
        (float("inf"), "wheel_accel_limit_rad_s2 must be finite, got inf"),
        ("fast", "wheel_accel_limit_rad_s2 must be None, 'auto' or a positive number, got 'fast'"),
        ([1.0], r"wheel_accel_limit_rad_s2 must be a number, got \[1\.0\]"),
    ],
)
def test_bad_values_are_refused_by_name_and_change_nothing(value: object, match: str) -> None:
    cfg = EnvConfig(**{OPTION: 20.0})
    with pytest.raises(ValueError, match=match):
        cfg.replace(**{OPTION: value})
    assert cfg.wheel_accel_limit_rad_s2 == 20.0
    with pytest.raises(ValueError, match=match):
        gym.make("OmniTrackSafe-v0", **{OPTION: value})


def test_the_plain_env_has_no_layer_to_certify_in_the_box() -> None:
    with pytest.raises(ValueError, match="wheel_accel_limit_rad_s2 needs the safety layer"):
        gym.make("OmniTrack-v0", **{OPTION: "auto"})
    with pytest.raises(ValueError, match="wheel_accel_limit_rad_s2 needs the safety layer"):
        gym.make_vec("OmniTrack-v0", 2, vectorization_mode="vector_entry_point", **{OPTION: 9.0})


def test_without_the_option_there_is_no_box_and_the_saturation_share_is_reported() -> None:
    env = gym.make("OmniTrackSafe-v0")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.ones(3, dtype=np.float32))
    assert "bounds" not in info["safety"]
    assert 0.0 < info["torque_saturated"] <= 1.0  # a full-speed start saturates the motors


@pytest.mark.parametrize("robot", ["paper3", "omni4", "mecanum4"])
def test_the_box_is_a_t_around_the_measured_speeds_and_holds_the_command(robot: str) -> None:
    design = robot_design(robot)
    params = PhysicsParams(**dict(design.physics))
    step = wheel_accel_limit(design.robot, params) * params.control_period_s
    limit = design.robot.wheel_speed_limit_rad_s
    env = gym.make("OmniTrackResidual-v0", robot=robot, **{OPTION: "auto"})
    env.reset(seed=1)
    measured = env.unwrapped.core.physics.wheel_speeds[0]  # type: ignore[attr-defined]
    rng = np.random.default_rng(1)
    for _ in range(30):
        _, _, _, _, info = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        lo, hi = info["safety"]["bounds"]
        r = np.clip(measured, -limit, limit)
        np.testing.assert_array_equal(lo, np.maximum(-limit, r - step))
        np.testing.assert_array_equal(hi, np.minimum(limit, r + step))
        assert np.all(lo <= info["wheel_cmd"]) and np.all(info["wheel_cmd"] <= hi)
        measured = info["wheel_measured"]


@pytest.mark.parametrize(
    ("env_id", "strategy", "priority"), list(itertools.product(SAFE_IDS, STRATEGIES, PRIORITIES))
)
def test_every_command_lies_in_its_box(env_id: str, strategy: str, priority: str) -> None:
    """Random actions, every strategy and priority: ``wheel_cmd`` in the box (rel. 1e-12).

    10⁵ steps per case: ``python -m agents.box_check --steps 100000``; here 150 per case.
    """
    assert box_excess(env_id, strategy, priority, 150, seed=3, episode_steps=60) <= 1e-12


@pytest.mark.parametrize("robot", ["omni4", "mecanum4"])
def test_every_command_lies_in_its_box_on_the_other_robots(robot: str) -> None:
    for env_id, strategy in itertools.product(SAFE_IDS, ("paper", "sns")):
        assert box_excess(env_id, strategy, "position", 60, seed=4, robot=robot) <= 1e-12


@pytest.mark.parametrize(("env_id", "strategy"), list(itertools.product(SAFE_IDS, STRATEGIES)))
def test_a_huge_acceleration_gives_the_velocity_only_results_bit_for_bit(
    env_id: str, strategy: str
) -> None:
    """With ``a T ≥ 2 q̇_max`` the box is ``±q̇_max``: the paper's certificate, bit for bit."""
    plain = gym.make(env_id, strategy=strategy, priority="heading")
    boxed = gym.make(env_id, strategy=strategy, priority="heading", **{OPTION: 1e9})
    obs_p, _ = plain.reset(seed=5)
    obs_b, _ = boxed.reset(seed=5)
    rng = np.random.default_rng(5)
    for _ in range(40):
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        obs_p, r_p, _, _, info_p = plain.step(a)
        obs_b, r_b, _, _, info_b = boxed.step(a)
        assert obs_p.tobytes() == obs_b.tobytes() and r_p == r_b
        assert info_p["wheel_cmd"].tobytes() == info_b["wheel_cmd"].tobytes()
        assert info_p["safety"]["scales"].tobytes() == info_b["safety"]["scales"].tobytes()
        lo, hi = info_b["safety"]["bounds"]
        assert np.all(lo == -8.7) and np.all(hi == 8.7)


@pytest.mark.parametrize("robot", ["paper3", "mecanum4"])
def test_uniform_scales_the_change_from_the_measured_speeds_into_the_box(robot: str) -> None:
    """``uniform`` in the box, by hand for every robot of a batch (:mod:`omni_gym.control.bounds`).

    ``r`` the measured speeds clipped to ``±q̇_max``, ``Δ = J_lv⁺ v + J_w⁺ ω − r`` the change to
    the commanded twist ``a ⊙ scale``, and the command ``r + s Δ`` with the largest ``s ≤ 1``
    that keeps every wheel in ``[lo, hi]``.
    """
    v, w = 1.5, 6.0
    envs = gym.make_vec(
        "OmniTrackSafe-v0", num_envs=5, vectorization_mode="vector_entry_point", robot=robot,
        strategy="uniform", max_linear_speed_m_s=v, max_angular_speed_rad_s=w, **{OPTION: "auto"},
    )  # fmt: skip
    model = robot_design(robot).robot
    split = np.hstack([model.J_lv_pinv, model.J_w_pinv])
    limit = model.wheel_speed_limit_rad_s
    envs.reset(seed=6)
    rng = np.random.default_rng(6)
    scaled_steps = 0
    for _ in range(40):
        a = rng.uniform(-1, 1, (5, 3)).astype(np.float32)
        r = np.clip(envs.core.physics.wheel_speeds, -limit, limit)  # type: ignore[attr-defined]
        _, _, _, _, info = envs.step(a)
        lo, hi = info["safety"]["bounds"][:, 0], info["safety"]["bounds"][:, 1]
        for b in range(5):
            change = split @ (a[b] * np.array([v, v, w])) - r[b]
            room = np.where(change > 0, hi[b] - r[b], r[b] - lo[b])
            moving = change != 0
            s = min(1.0, float(np.min(room[moving] / np.abs(change[moving]), initial=np.inf)))
            scaled_steps += s < 1.0
            np.testing.assert_allclose(
                info["wheel_cmd"][b], r[b] + s * change, rtol=0, atol=1e-12 * limit
            )
    assert scaled_steps > 20  # the box scaled most commands
