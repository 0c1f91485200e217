"""Reward terms and observation against the formulas of the ``OmniTrackEnv`` docstring.

The expectations are computed here, by hand, from the documented formulas (the reference of
:class:`omni_gym.control.trajectories.Circle`, the wheel rows ``ρ q̇_i = d_i·ᴮv − b ω`` of
``DESIGN.md``, the observation table and the reward terms of the env docstring) and the pose and
wheel speeds the physics reports. Nothing here calls the env's own reward, wrap or observation
code, so a change to any of them (a scale, a sign, a missing wrap) fails.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from omni_gym.envs.omni_track import OmniTrackEnv
from omni_gym.envs.vector import OmniTrackVectorEnv

# The documented constants, written out (env docstring and DESIGN.md).
RHO, B, LIMIT = 0.05, 0.2, 8.7
ALPHAS = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
MAX_V, MAX_W = 1.5, 2.0 * math.pi
W_POS, W_HEAD, W_CLIP, W_RATE = 1.0, 0.5, 1.0, 0.05
REWARD_POS_SCALE, REWARD_HEAD_SCALE = 0.5, 0.5
DT = 0.05
LOOKAHEAD = (5, 10, 20)

# A circle with a rotating heading, so that every reference entry of the observation is nonzero.
CIRCLE = {"radius_m": 0.8, "angular_speed_rad_s": 0.2, "phase_rad": 0.4, "heading_rate_rad_s": 0.3}
KWARGS: dict[str, Any] = {"trajectory": "circle", "trajectory_kwargs": CIRCLE}
#: Start poses whose heading error ``φ_d(0) − φ`` lies beyond ±π, so that only the wrap brings
#: it into [−π, π): ``0 − 4.2`` wraps to ``2π − 4.2 ≈ 2.08``, ``0 + 3.9`` to ``3.9 − 2π ≈ −2.38``.
START_POSES = ((0.6, -0.3, 4.2), (-0.5, 0.4, -3.9))


def reference(t: float) -> tuple[float, float, float, float, float]:
    """``(x_d, y_d, ẋ_d, ẏ_d, φ_d)`` at ``t`` from Circle's docstring (``φ̇_d`` is constant)."""
    r, w = CIRCLE["radius_m"], CIRCLE["angular_speed_rad_s"]
    th = CIRCLE["phase_rad"] + w * t
    phi = CIRCLE["heading_rate_rad_s"] * t
    return r * math.cos(th), r * math.sin(th), -r * w * math.sin(th), r * w * math.cos(th), phi


def wrap(angle: float) -> float:
    """``angle`` folded into [−π, π) by whole turns, written independently of the package."""
    turns = math.floor((angle + math.pi) / (2.0 * math.pi))
    return angle - turns * 2.0 * math.pi


def wheel_command(action: tuple[float, float, float]) -> np.ndarray:
    """``OmniTrack-v0``'s wheel command: the scaled twist through ``ρ q̇_i = d_i·v − b ω``."""
    vx, vy, w = action[0] * MAX_V, action[1] * MAX_V, action[2] * MAX_W
    return np.array([(math.sin(a) * vx - math.cos(a) * vy - B * w) / RHO for a in ALPHAS])


def expected_observation(
    pose: tuple[float, float, float],
    step: int,
    wheels: np.ndarray,
    prev_action: tuple[float, float, float],
) -> np.ndarray:
    """The observation table of the env docstring, entry by entry."""
    x, y, phi = pose
    c, s = math.cos(phi), math.sin(phi)

    def errors(k: int) -> list[float]:
        xd, yd, _, _, phid = reference(k * DT)
        ex, ey = xd - x, yd - y
        return [c * ex + s * ey, -s * ex + c * ey, wrap(phid - phi) / math.pi]

    _, _, vxd, vyd, _ = reference(step * DT)
    obs = errors(step)
    obs += [(c * vxd + s * vyd) / MAX_V, (-s * vxd + c * vyd) / MAX_V]
    obs.append(CIRCLE["heading_rate_rad_s"] / MAX_W)
    for j in LOOKAHEAD:
        obs += errors(step + j)
    obs += [q / LIMIT for q in wheels]
    obs += list(prev_action)
    obs += [c, s]
    return np.clip(np.array(obs), -10.0, 10.0)


def expected_terms(
    pose: tuple[float, float, float],
    step: int,
    cmd: np.ndarray,
    action: tuple[float, float, float],
    prev_action: tuple[float, float, float],
) -> dict[str, float]:
    """The four reward terms of the env docstring."""
    xd, yd, _, _, phid = reference(step * DT)
    e_pos = math.hypot(xd - pose[0], yd - pose[1])
    e_head = wrap(phid - pose[2])
    excess = max(0.0, float(np.max(np.abs(cmd))) - LIMIT)
    rate = sum((a - p) ** 2 for a, p in zip(action, prev_action, strict=True))
    return {
        "position": W_POS * (1.0 - math.tanh(e_pos / REWARD_POS_SCALE)),
        "heading": W_HEAD * (1.0 - math.tanh(abs(e_head) / REWARD_HEAD_SCALE)),
        "clip": -W_CLIP * excess / LIMIT,
        "command_rate": -W_RATE * rate / 3.0,
    }


def assert_observation(obs: np.ndarray, expected: np.ndarray) -> None:
    assert obs.dtype == np.float32
    assert obs.shape == expected.shape == (11 + 3 * len(LOOKAHEAD) + 3,)
    np.testing.assert_allclose(obs, expected.astype(np.float32), rtol=1e-6, atol=1e-6)


def assert_terms(terms: dict[str, Any], expected: dict[str, float]) -> None:
    assert set(terms) == set(expected)
    for name, value in expected.items():
        assert float(terms[name]) == pytest.approx(value, rel=1e-9, abs=1e-12), name


#: Two steps: the first command clips the actuators (ω = 0.5·2π needs |q̇| ≈ 13 > 8.7), the
#: second changes the action, so the command-rate term sees a nonzero difference.
ACTIONS = ((0.3, -0.2, 0.5), (-0.6, 0.4, -0.1))


def test_expected_values_exercise_every_formula() -> None:
    """The fixed inputs reach every branch the formulas have (guards the test itself)."""
    for pose in START_POSES:
        raw = reference(0.0)[4] - pose[2]
        assert abs(raw) > math.pi and abs(wrap(raw)) < math.pi
    assert np.max(np.abs(wheel_command(ACTIONS[0]))) > LIMIT
    assert wrap(math.pi) == -math.pi and wrap(-math.pi) == -math.pi


@pytest.mark.parametrize("pose", START_POSES)
def test_single_env_reset_observation_from_the_documented_table(
    pose: tuple[float, float, float],
) -> None:
    env = OmniTrackEnv(**KWARGS)
    obs, info = env.reset(seed=3, options={"initial_pose": pose})
    assert_observation(obs, expected_observation(pose, 0, np.zeros(3), (0.0, 0.0, 0.0)))
    xd, yd, _, _, phid = reference(0.0)
    assert info["e_pos"] == pytest.approx(math.hypot(xd - pose[0], yd - pose[1]), rel=1e-12)
    assert info["e_heading"] == pytest.approx(wrap(phid - pose[2]), rel=1e-12)


@pytest.mark.parametrize("pose", START_POSES)
def test_single_env_step_reward_terms_and_observation_by_hand(
    pose: tuple[float, float, float],
) -> None:
    env = OmniTrackEnv(**KWARGS)
    env.reset(seed=3, options={"initial_pose": pose})
    prev = (0.0, 0.0, 0.0)
    for k, action in enumerate(ACTIONS, start=1):
        obs, reward, terminated, truncated, info = env.step(np.array(action, dtype=np.float32))
        # float32 actions: the env works with the float32 values it was given.
        a = tuple(float(np.float32(v)) for v in action)
        cmd = wheel_command(a)
        np.testing.assert_allclose(info["wheel_cmd"], cmd, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(info["wheel_applied"], np.clip(cmd, -LIMIT, LIMIT), rtol=1e-12)
        assert info["clipped"] == bool(np.max(np.abs(cmd)) > LIMIT)
        now = env.physics.pose
        terms = expected_terms(now, k, cmd, a, prev)
        assert_terms(info["reward_terms"], terms)
        assert reward == pytest.approx(sum(terms.values()), rel=1e-9, abs=1e-12)
        assert abs(info["e_heading"]) <= math.pi
        assert_observation(obs, expected_observation(now, k, info["wheel_measured"], a))
        assert not terminated and not truncated
        prev = a
    assert info["reward_terms"]["command_rate"] < 0.0


@pytest.mark.parametrize("num_envs", [2, 7])
def test_vector_env_reward_terms_and_observation_by_hand(num_envs: int) -> None:
    """Every sub-env of the batched env, its scalar and batched paths, against the formulas."""
    env = OmniTrackVectorEnv(num_envs=num_envs, **KWARGS)
    for pose in START_POSES:
        obs, _ = env.reset(seed=5, options={"initial_pose": pose})
        for i in range(num_envs):
            assert_observation(obs[i], expected_observation(pose, 0, np.zeros(3), (0.0,) * 3))
        rng = np.random.default_rng(0)
        prev = np.zeros((num_envs, 3))
        for k in (1, 2):
            actions = rng.uniform(-1.0, 1.0, (num_envs, 3)).astype(np.float32)
            actions[0] = ACTIONS[k - 1]  # one clipping sub-env in every batch
            obs, reward, _, _, info = env.step(actions)
            poses = np.asarray(env.physics.poses)
            for i in range(num_envs):
                a = tuple(float(v) for v in actions[i])
                cmd = wheel_command(a)
                np.testing.assert_allclose(info["wheel_cmd"][i], cmd, rtol=1e-12, atol=1e-12)
                pose_i = (float(poses[i, 0]), float(poses[i, 1]), float(poses[i, 2]))
                terms = expected_terms(pose_i, k, cmd, a, tuple(prev[i]))
                rt = info["reward_terms"]
                assert_terms({n: v[i] for n, v in rt.items() if not n.startswith("_")}, terms)
                assert reward[i] == pytest.approx(sum(terms.values()), rel=1e-9, abs=1e-12)
                expected = expected_observation(pose_i, k, info["wheel_measured"][i], a)
                assert_observation(obs[i], expected)
            prev = actions.astype(np.float64)


def test_reward_weights_scale_their_terms() -> None:
    """Each documented weight multiplies its own term and no other."""
    weights = {"position": 2.0, "heading": 3.0, "clip": 0.5, "command_rate": 4.0}
    base = OmniTrackEnv(**KWARGS)
    weighted = OmniTrackEnv(**KWARGS, reward_weights=weights)
    pose = START_POSES[0]
    for env in (base, weighted):
        env.reset(seed=1, options={"initial_pose": pose})
    action = np.array(ACTIONS[0], dtype=np.float32)
    t0 = base.step(action)[4]["reward_terms"]
    t1 = weighted.step(action)[4]["reward_terms"]
    defaults = {"position": W_POS, "heading": W_HEAD, "clip": W_CLIP, "command_rate": W_RATE}
    for name, w in weights.items():
        assert t0[name] != 0.0
        assert t1[name] == pytest.approx(t0[name] * w / defaults[name], rel=1e-12), name


def test_position_noise_moves_the_observed_position_and_not_the_heading() -> None:
    """``pose_noise_std_m`` perturbs the sensed position only, ``heading_noise_std_rad`` φ only."""
    quiet = OmniTrackEnv()
    noisy = OmniTrackEnv(pose_noise_std_m=0.05)
    a, _ = quiet.reset(seed=4)
    b, _ = noisy.reset(seed=4)
    for _ in range(5):
        assert a[2] == b[2]  # the heading error: φ_d − φ, φ sensed without noise
        assert np.abs(a[:2] - b[:2]).max() > 1e-4
        a = quiet.step(np.full(3, 0.3, np.float32))[0]
        b = noisy.step(np.full(3, 0.3, np.float32))[0]
