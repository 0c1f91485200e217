import math

import gymnasium as gym
import numpy as np
import pytest

import omni_gym  # noqa: F401
from omni_gym.benchmark.policies import ClassicalPolicy
from omni_gym.control.controller import Gains, TrackingController
from omni_gym.envs.registration import ENV_IDS


def test_policy_reproduces_the_controller_on_the_plain_env() -> None:
    env = gym.make("OmniTrack-v0").unwrapped
    policy = ClassicalPolicy(env, strategy="paper", priority="position")
    obs, _ = env.reset(seed=0)
    for _ in range(50):
        action, _ = policy.predict(obs)
        wanted = policy.wheel_speeds(obs)
        obs, _, _, _, info = env.step(action)
        # Float32 actions: the round trip twist -> IK is exact to float32 precision.
        np.testing.assert_allclose(info["wheel_cmd"], wanted, atol=1e-4)


def test_policy_passes_the_safety_layer_unchanged() -> None:
    env = gym.make("OmniTrackSafe-v0")
    policy = ClassicalPolicy(env)
    obs, _ = env.reset(seed=0)
    for _ in range(100):
        obs, _, _, _, info = env.step(policy.predict(obs)[0])
        assert info["safety"]["correction"] < 1e-3


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_policy_batches_like_sb3(env_id: str) -> None:
    env = gym.make(env_id)
    policy = ClassicalPolicy(env)
    obs, _ = env.reset(seed=0)
    batch = np.stack([obs, obs])
    actions, state = policy.predict(batch, state="s", episode_start=np.ones(2, bool))
    assert actions.shape == (2, 3) and actions.dtype == np.float32 and state == "s"
    np.testing.assert_array_equal(actions[0], policy.predict(obs)[0])
    assert env.action_space.contains(actions[0])


def test_evaluate_policy_scores_it() -> None:
    evaluation = pytest.importorskip("stable_baselines3.common.evaluation")
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(gym.make("OmniTrackSafe-v0", episode_steps=100))
    mean, _std = evaluation.evaluate_policy(ClassicalPolicy(env), env, n_eval_episodes=2)
    assert math.isfinite(mean) and mean > 0


def test_policy_rejects_bad_observations() -> None:
    policy = ClassicalPolicy(gym.make("OmniTrack-v0"))
    with pytest.raises(ValueError, match="shape"):
        policy.predict(np.zeros(5))
    with pytest.raises(ValueError, match="NaN"):
        policy.predict(np.full(23, np.nan))
    with pytest.raises(TypeError, match="OmniTrack"):
        ClassicalPolicy(gym.make("Pendulum-v1"))


def test_policy_refuses_an_unknown_strategy_or_priority_by_name() -> None:
    env = gym.make("OmniTrack-v0")
    with pytest.raises(ValueError, match="unknown strategy 'fancy'; valid strategies: clip"):
        ClassicalPolicy(env, strategy="fancy")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown priority 'speed'; valid priorities: position"):
        ClassicalPolicy(env, priority="speed")  # type: ignore[arg-type]


@pytest.mark.parametrize(("strategy", "priority"), [("paper", "heading"), ("sns", "position")])
def test_policy_from_the_observation_is_the_controller_at_the_true_state(
    strategy: str, priority: str
) -> None:
    """The policy's body-frame law equals the controller's at the env's pose and reference.

    An anisotropic ``K_r`` makes its rotation into the body frame, ``R(φ)ᵀ K_r R(φ)``, matter;
    the observation is float32, so the two agree to about 1e-6 rad/s (1e-5 for sns).
    """
    env = gym.make("OmniTrack-v0")
    base = env.unwrapped
    gains = Gains(K_r=np.array([[2.0, 0.6], [0.6, 0.8]]), K_phi=1.5)
    policy = ClassicalPolicy(env, strategy=strategy, priority=priority, gains=gains)
    controller = TrackingController(base.model_robot, gains, priority, strategy)
    obs, info = env.reset(seed=4)
    for _ in range(40):
        pose = base.core.physics.poses[0]
        ref = base.core.trajectories[0].sample(info["t"])
        wanted = controller.compute(pose, ref).wheel_speeds
        np.testing.assert_allclose(policy.wheel_speeds(obs), wanted, rtol=0, atol=1e-4)
        obs, _, _, _, info = env.step(policy.predict(obs)[0])
