"""The stable-baselines3 adapter of the batched envs."""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.utils import check_for_correct_spaces
from stable_baselines3.common.vec_env import DummyVecEnv, VecCheckNan, VecMonitor

import omni_gym  # noqa: F401
from omni_gym.envs.registration import ENV_IDS
from omni_gym.integrations.sb3 import OmniTrackSB3VecEnv, make_sb3_vec_env

SHORT = {"episode_steps": 25, "max_position_error_m": 0.9, "initial_position_offset_m": (0.5, 0.85)}


def assert_same(a: Any, b: Any, path: str = "") -> None:
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f"{path}: {set(a) ^ set(b)}"
        for key in a:
            assert_same(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=path)
    else:
        assert type(a) is type(b) and a == b, f"{path}: {a!r} != {b!r}"


def test_import_omni_gym_imports_neither_sb3_nor_torch() -> None:
    code = (
        "import omni_gym, sys; import omni_gym.envs.vector, omni_gym.integrations; "
        "assert 'stable_baselines3' not in sys.modules and 'torch' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_adapter_reproduces_dummy_vec_env_of_single_envs(env_id: str) -> None:
    """Observations, rewards, dones and infos (terminal_observation, TimeLimit.truncated)."""
    n = 4
    kwargs = {**SHORT, "pose_noise_std_m": 0.01}
    ours = make_sb3_vec_env(env_id, n, seed=3, monitor=False, **kwargs)
    ref = DummyVecEnv([lambda: gym.make(env_id, **kwargs) for _ in range(n)])
    ref.seed(3)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    assert_same(ours.reset_infos, ref.reset_infos)
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(70):
        actions = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
        if t < 20:
            actions[0] = (1.0, 1.0, 0.0)
        got, want = ours.step(actions), ref.step(actions)
        for x, y in zip(got[:3], want[:3], strict=True):
            assert x.dtype == y.dtype
            np.testing.assert_array_equal(x, y)
        for i, (a, b) in enumerate(zip(got[3], want[3], strict=True)):
            assert_same(a, b, f"step {t} env {i}")
        assert_same(ours.reset_infos, ref.reset_infos)
        ends += int(got[2].sum())
    assert ends >= n


def test_done_envs_report_their_final_observation_and_time_limit() -> None:
    venv = make_sb3_vec_env("OmniTrack-v0", 3, seed=0, monitor=False, episode_steps=5)
    batched = venv.venv  # type: ignore[attr-defined]
    venv.reset()
    zero = np.zeros((3, 3), dtype=np.float32)
    for _ in range(4):
        _, _, dones, infos = venv.step(zero)
        assert not dones.any() and not any(i["TimeLimit.truncated"] for i in infos)
    last_obs = batched._obs.copy()
    obs, _rewards, dones, infos = venv.step(zero)
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)
    for k, info in enumerate(infos):
        final = info["terminal_observation"]
        assert final.shape == (23,) and not np.array_equal(final, last_obs[k])
        assert not np.array_equal(final, obs[k])  # obs is already the reset one
    assert (batched.elapsed_steps == 0).all()
    assert all(i["t"] == 0.0 for i in venv.reset_infos)


def test_ppo_learns_on_the_adapter_with_sb3_checks() -> None:
    venv = make_sb3_vec_env("OmniTrackSafe-v0", 8, seed=0, **SHORT)
    assert isinstance(venv, VecMonitor)
    single = gym.make("OmniTrackSafe-v0")
    check_for_correct_spaces(venv, single.observation_space, single.action_space)
    checked = VecCheckNan(venv, raise_exception=True, check_inf=True)
    model = PPO("MlpPolicy", checked, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.set_logger(Logger(folder=None, output_formats=[]))  # no SB3-* folder in /tmp
    model.learn(total_timesteps=256)
    assert model.num_timesteps == 256
    assert len(model.ep_info_buffer) > 0  # VecMonitor saw episodes end
    with pytest.raises(ValueError, match="nan"):  # VecCheckNan's own check comes first
        checked.step(np.full((8, 3), np.nan, dtype=np.float32))
    bad = np.zeros((8, 3), dtype=np.float32)
    bad[5, 1] = np.nan
    with pytest.raises(ValueError, match=r"env 5.*(NaN|finite)"):  # the adapter's, unwrapped
        venv.venv.step(bad)  # type: ignore[attr-defined]


def test_seed_makes_resets_reproducible() -> None:
    a = make_sb3_vec_env("OmniTrack-v0", 3, monitor=False)
    b = make_sb3_vec_env("OmniTrack-v0", 3, monitor=False)
    assert a.seed(7) == [7, 8, 9]
    b.seed(7)
    first = a.reset()
    np.testing.assert_array_equal(first, b.reset())
    second = a.reset()  # seeds are used once, then the generators run on
    assert not np.array_equal(first, second)
    np.testing.assert_array_equal(second, b.reset())
    a.seed(1)
    b.set_options({"initial_pose": (0.5, 0.0, 0.0)})
    assert b.reset()[:, :2].tolist() != a.reset()[:, :2].tolist()
    assert b.get_attr("trajectory")[0].name == "circle"
    assert b.env_method("scene", indices=[1])[0]["pose"] == (0.5, 0.0, 0.0)


@pytest.mark.parametrize(
    ("bad", "message"),
    [  # a bad option, and a start that cannot be drawn (found by drawing)
        ({"bogus": 1}, "unknown reset option 'bogus'"),
        ({"initial_position_offset_m": (5.0, 6.0)}, "no start inside the arena"),
    ],
)
def test_a_failed_reset_with_options_per_env_resets_no_sub_env(bad: Any, message: str) -> None:
    venv, twin = (make_sb3_vec_env("OmniTrack-v0", 3, seed=1, monitor=False) for _ in range(2))
    rng = np.random.default_rng(0)
    for v in (venv, twin):
        v.reset()
    for a in rng.uniform(-1, 1, (5, 3, 3)).astype(np.float32):
        venv.step(a), twin.step(a)
    venv.set_options([{"initial_pose": (0.0, 0.0, 0.0)}, bad, {}])
    with pytest.raises(ValueError, match=message):  # sub-env 0 was reset before
        venv.reset()
    assert venv.venv.elapsed_steps.tolist() == [5, 5, 5]
    for a in rng.uniform(-1, 1, (5, 3, 3)).astype(np.float32):
        (*got, got_infos), (*want, want_infos) = venv.step(a), twin.step(a)
        for x, y in zip(got, want, strict=True):
            np.testing.assert_array_equal(x, y)
        for d, e in zip(got_infos, want_infos, strict=True):
            assert_same(d, e)
    for v in (venv, twin):  # the generators were not advanced either
        v.set_options([{"initial_pose": (0.0, 0.0, 0.0)}, {}, {}])
    assert_same(venv.reset(), twin.reset())


def test_attributes_methods_and_wrapping() -> None:
    venv = make_sb3_vec_env("OmniTrack-v0", 3, seed=0, monitor=False)
    assert isinstance(venv, OmniTrackSB3VecEnv)
    venv.reset()
    assert venv.get_attr("render_mode") == [None, None, None]
    assert venv.get_attr("observation_space", indices=[2]) == [venv.observation_space]
    assert len(venv.get_attr("np_random")) == 3
    assert venv.env_is_wrapped(Monitor) == [False, False, False]
    assert venv.env_method("get_wrapper_attr", "config", indices=0)[0].episode_steps == 400
    gen = np.random.default_rng(123)
    venv.set_attr("np_random", gen, indices=[1])
    assert venv.get_attr("np_random")[1] is gen
    venv.set_attr("render_mode", None)
    with pytest.raises(ValueError, match="shared by the whole batch"):
        venv.set_attr("render_mode", None, indices=[0])
    with pytest.raises(AttributeError, match="supported: get_wrapper_attr"):
        venv.env_method("seed", 1)
    with pytest.raises(TypeError, match="get_wrapper_attr takes one argument, the attribute's"):
        venv.env_method("get_wrapper_attr")  # was: IndexError
    obs, info = venv.env_method("reset", seed=5, indices=[2])[0]
    single = gym.make("OmniTrack-v0")
    expected, _ = single.reset(seed=5)
    np.testing.assert_array_equal(obs, expected)
    assert set(info) == {"t", "e_pos", "e_heading"}
    with pytest.raises(TypeError, match="OmniTrackVectorEnv"):
        OmniTrackSB3VecEnv(gym.make_vec("OmniTrack-v0", num_envs=2, vectorization_mode="sync"))  # type: ignore[arg-type]


def test_render_returns_sub_env_zero() -> None:
    pytest.importorskip("pygame")
    venv = make_sb3_vec_env("OmniTrack-v0", 2, seed=0, monitor=False, render_mode="rgb_array")
    venv.reset()
    frame = venv.render()
    assert frame is not None and frame.ndim == 3 and frame.dtype == np.uint8
    frames = venv.env_method("render")
    assert frames[0] is not None and frames[1] is None
    venv.close()
