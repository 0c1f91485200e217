import gymnasium as gym
import numpy as np
import pytest

import omni_gym  # noqa: F401  (registers the ids)
from omni_gym.envs.wrappers import SafetyWrapper


def test_a_residual_env_refuses_a_layer_of_another_priority() -> None:
    """The residual kernels order the controller's tasks by the config's priority, so a layer
    of another priority was silently ignored (the episode was the plain env's)."""
    env = gym.make("OmniTrackResidual-v0")
    layer = env.unwrapped.safety_layer
    with pytest.raises(ValueError, match=r"must have its priority 'position' .*got 'heading'"):
        SafetyWrapper(env, priority="heading")
    assert env.unwrapped.safety_layer is layer
    wrapped = SafetyWrapper(env, priority="position", strategy="uniform")  # the strategy acts
    wrapped.reset(seed=0)
    scales = wrapped.step(np.ones(3, dtype=np.float32))[4]["safety"]["scales"]
    assert np.all(scales == scales[0])
    heading = gym.make("OmniTrackResidual-v0", priority="heading")
    assert SafetyWrapper(heading, priority="heading").layer.priority == "heading"
