"""The batched env's inputs: numpy seeds, ``call`` and the size of its references."""

from __future__ import annotations

import gc
import sys
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import omni_gym  # noqa: F401  (registers the ids)
from omni_gym.envs import core
from omni_gym.envs.vector import OmniTrackVectorEnv

NOISE = {"pose_noise_std_m": 0.01, "heading_noise_std_rad": 0.01}


def make_batched(n: int, **kwargs: Any) -> OmniTrackVectorEnv:
    envs = gym.make_vec(
        "OmniTrack-v0", num_envs=n, vectorization_mode="vector_entry_point", **kwargs
    )
    assert isinstance(envs, OmniTrackVectorEnv)
    return envs


def assert_same_state(a: OmniTrackVectorEnv, b: OmniTrackVectorEnv) -> None:
    for ga, gb in zip(a.np_randoms, b.np_randoms, strict=True):
        assert ga.bit_generator.state == gb.bit_generator.state


@pytest.mark.parametrize(
    ("seed", "same_as"),
    [
        (np.arange(5, 8), [5, 6, 7]),
        (np.array([9, 2, 4], dtype=np.uint16), [9, 2, 4]),
        (np.int64(5), 5),
        (np.array(5, dtype=np.int32), 5),  # a 0-d array: one seed, as its int
    ],
)
def test_numpy_seeds_reset_as_the_equal_python_seeds(seed: Any, same_as: Any) -> None:
    envs, twin = make_batched(3, **NOISE), make_batched(3, **NOISE)
    obs, info = envs.reset(seed=seed)
    want, want_info = twin.reset(seed=same_as)
    np.testing.assert_array_equal(obs, want)
    np.testing.assert_array_equal(info["e_pos"], want_info["e_pos"])
    assert_same_state(envs, twin)
    action = np.full((3, 3), 0.3, dtype=np.float32)
    np.testing.assert_array_equal(envs.step(action)[0], twin.step(action)[0])


@pytest.mark.parametrize(
    ("seed", "message"),
    [
        (
            np.array([1.0, 2.0, 3.0]),
            r"seed array must be integers of shape \(3,\), got dtype float64",
        ),
        (np.array([True, False, True]), "seed array must be integers of shape .* got dtype bool"),
        (np.arange(6).reshape(3, 2), r"seed array .* and shape \(3, 2\)"),
        (np.arange(2), "seed list must have num_envs=3 entries, got 2"),
        (np.array([4, -1, 2]), "seed of sub-env 1 must be a non-negative integer or None, got -1"),
    ],
)
def test_bad_seed_arrays_are_refused(seed: Any, message: str) -> None:
    envs = make_batched(3)
    with pytest.raises(ValueError, match=message):
        envs.reset(seed=seed)


def test_call_gives_one_entry_per_sub_env_as_sync_vector_env() -> None:
    envs = make_batched(3)
    envs.reset(seed=2)
    assert envs.call("config") == (envs.config,) * 3  # a value: returned, not called
    assert envs.call("np_random") == envs.np_randoms
    scenes = envs.call("scene")  # each sub-env's own
    for k in range(3):
        np.testing.assert_array_equal(scenes[k]["ref_pose"], envs.scene(k)["ref_pose"])
    zero = np.zeros((3, 3), dtype=np.float32)
    stepped = envs.call("step", actions=zero)  # a method of the batch: called once
    assert len(stepped) == 3 and stepped[0] is stepped[2]
    assert envs.elapsed_steps.tolist() == [1, 1, 1]
    with pytest.raises(AttributeError, match="no attribute 'no_such_method'"):
        envs.call("no_such_method", 1)


def test_a_batch_whose_references_exceed_the_limit_is_refused_at_construction() -> None:
    need = 1024 * (1_000_000 + 20 + 1) * 6 * 8
    with pytest.raises(
        ValueError,
        match=rf"episode_steps=1000000 with num_envs=1024 would need {need:,} bytes of "
        r"precomputed references, more than MAX_REFERENCE_BYTES=4,294,967,296 \(4 GiB\)",
    ):
        make_batched(1024, episode_steps=1_000_000)


def test_the_reference_limit_is_inclusive(monkeypatch: pytest.MonkeyPatch) -> None:
    table = make_batched(2, episode_steps=30, lookahead_steps=(2, 7)).core.ref_steps
    assert table == 30 + 7 + 1  # an episode's steps, the longest lookahead and one more
    monkeypatch.setattr(core, "MAX_REFERENCE_BYTES", 2 * table * 6 * 8)
    assert make_batched(2, episode_steps=30, lookahead_steps=(2, 7)).num_envs == 2
    with pytest.raises(ValueError, match="episode_steps=30 with num_envs=3 would need 5,472"):
        make_batched(3, episode_steps=30, lookahead_steps=(2, 7))
    with pytest.raises(ValueError, match="episode_steps=30 with num_envs=1 would need 6,288"):
        gym.make("OmniTrack-v0", episode_steps=30, lookahead_steps=(2, 100))


def test_a_refused_construction_leaves_nothing_for_the_garbage_collector() -> None:
    """gymnasium's ``VectorEnv.__del__`` closes a batch whose constructor raised; that is quiet."""
    unraisable: list[Any] = []
    hook, sys.unraisablehook = sys.unraisablehook, unraisable.append
    try:
        with pytest.raises(ValueError, match=r"episode_steps must be an integer in \[1, 1000000\]"):
            OmniTrackVectorEnv(2, episode_steps=-1)
        gc.collect()
    finally:
        sys.unraisablehook = hook
    assert unraisable == []
