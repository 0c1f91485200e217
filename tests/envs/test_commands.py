"""The safe and residual envs' wheel commands against the safety layer's public API.

The envs compute their commands in one compiled call each (``envs/command_math.py``). Here the
expectation is built from the documented parts instead: the commanded twist ``a ⊙ scale``, the
feed-forward twist (the reference velocity at the current step in the body frame of the sensed
heading, and the reference heading rate), the controller's four tasks
(:meth:`TrackingController.contributions`) and the residual ``IK (a ⊙ residual scale)``, each
certified by :class:`SafetyLayer` itself. A random curve makes every reference entry change
from step to step, so an entry read at the wrong step fails.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_gym.envs.omni_track import OmniTrackResidualEnv, OmniTrackSafeEnv

KWARGS = {"trajectory": "random_curve", "initial_position_offset_m": (0.1, 0.3)}
STEPS = 12
#: Every scaling strategy under both priorities.
LAYERS = pytest.mark.parametrize(
    "layer_kwargs",
    [
        {"strategy": strategy, "priority": priority}
        for strategy in ("clip", "uniform", "paper", "margin")
        for priority in ("position", "heading")
    ],
    ids=lambda kw: f"{kw['strategy']}-{kw['priority']}",
)


def actions(seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (STEPS, 3)).astype(np.float32)


@LAYERS
def test_safe_env_commands_the_layers_certificate_of_the_scaled_twist(layer_kwargs: dict) -> None:
    env = OmniTrackSafeEnv(**layer_kwargs, **KWARGS)
    env.reset(seed=7)
    cfg, layer, traj = env.config, env.safety_layer, env.trajectory
    assert layer is not None
    speed, rate = cfg.max_linear_speed_m_s, cfg.max_angular_speed_rad_s
    scale = np.array([speed, speed, rate])
    for k, a in enumerate(actions(3)):
        phi = env.physics.pose[2]  # no sensor noise: the sensed heading
        ref = traj.sample(k * env.dt)
        c, s = math.cos(phi), math.sin(phi)
        vx, vy = ref.velocity
        feedforward = (c * vx + s * vy, -s * vx + c * vy, ref.heading_rate)
        want, report = layer.certify(a.astype(np.float64) * scale, feedforward)
        _, _, terminated, truncated, info = env.step(a)
        np.testing.assert_allclose(info["wheel_cmd"], want, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(info["safety"]["scales"], report.scales, rtol=0.0, atol=1e-12)
        assert not (terminated or truncated)


@LAYERS
def test_residual_env_commands_the_layers_certificate_of_the_controller_and_the_residual(
    layer_kwargs: dict,
) -> None:
    env = OmniTrackResidualEnv(**layer_kwargs, **KWARGS)
    env.reset(seed=7)
    cfg, layer, traj, robot = env.config, env.safety_layer, env.trajectory, env.model_robot
    assert layer is not None
    speed, rate = cfg.residual_linear_speed_m_s, cfg.residual_angular_speed_rad_s
    scale = np.array([speed, speed, rate])
    for k, a in enumerate(actions(4)):
        ref = traj.sample(k * env.dt)
        tasks, _, _ = env.controller.contributions(env.physics.pose, ref)
        residual = robot.IK @ (a.astype(np.float64) * scale)
        names = [*layer.task_names, "residual"]
        want, report = layer.certify_contributions(names, np.vstack([tasks, residual]))
        _, _, terminated, truncated, info = env.step(a)
        np.testing.assert_allclose(info["wheel_cmd"], want, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(info["safety"]["scales"], report.scales, rtol=0.0, atol=1e-12)
        assert not (terminated or truncated)
