"""The batched OmniTrack envs: vector-env semantics, bit-exact equivalence with single envs."""

from __future__ import annotations

import copy
import re
import sys
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

import omni_gym  # noqa: F401  (registers the ids)
from omni_gym.compiler import JIT_ENABLED
from omni_gym.control.safety import SafetyLayer
from omni_gym.control.safety_kernels import (
    COMPILED_STRATEGIES,
    certify_compiled,
    report_compiled,
    twist_tasks_compiled,
)
from omni_gym.control.saturation import saturate_contributions
from omni_gym.envs.registration import ENV_IDS
from omni_gym.envs.vector import (
    OmniTrackResidualVectorEnv,
    OmniTrackSafeVectorEnv,
    OmniTrackVectorEnv,
)
from omni_gym.model.robot import OmniRobot

NOISE = {"pose_noise_std_m": 0.01, "pose_noise_bias_m": 0.02, "heading_noise_std_rad": 0.01}
#: Short episodes that end by truncation and, for wild actions, by termination.
SHORT = {"episode_steps": 25, "max_position_error_m": 0.9, "initial_position_offset_m": (0.5, 0.85)}


@pytest.fixture(params=["default"])
def kernel(request: pytest.FixtureRequest) -> str:
    """The code path of a test: every batch size now runs the same compiled kernels."""
    return str(request.param)


def make_batched(env_id: str, n: int, **kwargs: Any) -> OmniTrackVectorEnv:
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    assert isinstance(envs, OmniTrackVectorEnv)
    return envs


def actions_for(n: int, steps: int, seed: int = 0, wild: float = 1.2) -> np.ndarray:
    """Random float32 actions, some out of range (clipped and flagged)."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-wild, wild, (steps, n, 3)).astype(np.float32)


def assert_info_equal(a: dict[str, Any], b: dict[str, Any], path: str = "") -> None:
    assert set(a) == set(b), f"{path}: keys differ: {sorted(set(a) ^ set(b))}"
    for key in a:
        x, y = a[key], b[key]
        if isinstance(x, dict):
            assert_info_equal(x, y, f"{path}{key}.")
            continue
        assert x.dtype == y.dtype and x.shape == y.shape, f"{path}{key}: {x.dtype}{x.shape}"
        if x.dtype == object:
            assert list(x) == list(y), f"{path}{key}"
        else:
            np.testing.assert_array_equal(x, y, err_msg=f"{path}{key}")
            assert x.tobytes() == y.tobytes(), f"{path}{key}: the bits differ (signed zeros?)"


# ------------------------------------------------------------------------------------------
# Construction, spaces, registration
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("env_id", "cls"),
    list(
        zip(
            ENV_IDS,
            (OmniTrackVectorEnv, OmniTrackSafeVectorEnv, OmniTrackResidualVectorEnv),
            strict=True,
        )
    ),
)
def test_make_vec_builds_the_native_vector_env(env_id: str, cls: type) -> None:
    envs = make_batched(env_id, 3)
    assert type(envs) is cls and isinstance(envs, VectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.spec is not None and envs.spec.id == env_id
    assert envs.num_envs == 3
    assert type(envs).metadata is not envs.metadata  # no writes into class-level metadata


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spaces_are_batched_float32_boxes_of_the_single_spaces(env_id: str) -> None:
    single = gym.make(env_id, lookahead_steps=(2, 4))
    envs = make_batched(env_id, 5, lookahead_steps=(2, 4))
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space == batch_space(single.observation_space, 5)
    assert envs.action_space == batch_space(single.action_space, 5)
    for space in (envs.observation_space, envs.action_space):
        assert isinstance(space, gym.spaces.Box) and space.dtype == np.float32
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (5, 20) and obs.dtype == np.float32 and obs.flags.c_contiguous
    assert envs.observation_space.contains(obs)
    obs, reward, terminated, truncated, _ = envs.step(envs.action_space.sample())
    assert envs.observation_space.contains(obs)
    assert reward.dtype == np.float64 and reward.shape == (5,)
    assert terminated.dtype == truncated.dtype == np.bool_


def test_options_are_validated_like_the_single_env() -> None:
    with pytest.raises(
        ValueError, match="unknown option 'stratgy'; valid options: robot, trajectory"
    ):
        make_batched("OmniTrack-v0", 2, stratgy="paper")
    with pytest.raises(ValueError, match="unknown physics parameter 'mass'"):
        make_batched("OmniTrack-v0", 2, physics={"mass": 3.0})
    with pytest.raises(ValueError, match="num_envs must be a positive integer"):
        OmniTrackVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="unknown render_mode 'human'"):
        OmniTrackVectorEnv(num_envs=2, render_mode="human")


# ------------------------------------------------------------------------------------------
# Equivalence with single envs (bit for bit, across resets)
# ------------------------------------------------------------------------------------------

ENV_OF_CASE = {
    "direct": "OmniTrack-v0",
    "safe": "OmniTrackSafe-v0",
    "residual": "OmniTrackResidual-v0",
}
BOX = {"wheel_accel_limit_rad_s2": "auto"}
HEADING = {"priority": "heading"}


def case(name: str, **kwargs: Any) -> Any:
    """A case named ``<env>-<what>``, its env one of :data:`ENV_OF_CASE`, its options ``SHORT``."""
    return pytest.param(ENV_OF_CASE[name.split("-")[0]], {**SHORT, **kwargs}, id=name)


EQUIVALENCE_CASES = [
    case("direct-noise", **NOISE),
    case("safe-paper-noise", **NOISE),
    case("residual-paper-noise", **NOISE),
    case("direct-random-curve", trajectory="random_curve"),
    case("safe-margin-heading", strategy="margin", **HEADING, trajectory="circle_rotating"),
    case("safe-uniform", strategy="uniform"),
    case("safe-clip", strategy="clip"),
    case("safe-sns-noise", **NOISE, strategy="sns"),
    case("residual-sns-mismatch", strategy="sns", **HEADING, model_wheel_radius_scale=1.1),
    case("residual-margin-random-curve", strategy="margin", trajectory="random_curve", k_r=2.0),
    case("residual-uniform-eight", strategy="uniform", trajectory="figure_eight"),
    case("safe-paper-box", strategy="paper", **BOX),
    case("safe-sns-omni4-box", strategy="sns", robot="omni4", wheel_accel_limit_rad_s2=30.0),
    case("residual-margin-mecanum4-box", strategy="margin", robot="mecanum4", **BOX),
    case("residual-sns-box", strategy="sns", **HEADING, **BOX),
]


@pytest.mark.parametrize(("env_id", "kwargs"), EQUIVALENCE_CASES)
def test_matches_sync_vector_env_of_single_envs_bit_for_bit(
    env_id: str, kwargs: dict[str, Any], kernel: str
) -> None:
    """Observations, rewards, flags and the whole info dict, across next-step autoresets."""
    n, steps = 4, 70
    batched = make_batched(env_id, n, **kwargs)
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", **kwargs)
    obs_b, info_b = batched.reset(seed=11)
    obs_s, info_s = sync.reset(seed=11)
    np.testing.assert_array_equal(obs_b, obs_s)
    assert_info_equal(info_b, info_s)
    ends = terminations = 0
    actions = actions_for(n, steps)
    actions[:25, 0] = (1.0, 1.0, 0.0)  # sub-env 0 drives off the reference
    for a in actions:
        out_b, out_s = batched.step(a), sync.step(a)
        for x, y in zip(out_b[:4], out_s[:4], strict=True):
            assert x.dtype == y.dtype
            np.testing.assert_array_equal(x, y)
        assert_info_equal(out_b[4], out_s[4])
        ends += int(np.sum(out_b[2] | out_b[3]))
        terminations += int(np.sum(out_b[2]))
    assert ends >= n  # every robot went through at least one autoreset
    # The controller holds the residual env's robot; the box's acceleration limit keeps the
    # robot from driving that far off within these steps.
    if env_id != "OmniTrackResidual-v0" and "wheel_accel_limit_rad_s2" not in kwargs:
        assert terminations > 0


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_robot_k_follows_the_single_env_seeded_s_plus_k(env_id: str, kernel: str) -> None:
    """The single envs driven by hand, with next-step autoreset replicated by calling reset()."""
    n, seed = 3, 40
    kwargs = {**SHORT, **NOISE}
    batched = make_batched(env_id, n, **kwargs)
    singles = [gym.make(env_id, **kwargs) for _ in range(n)]
    obs, _ = batched.reset(seed=seed)
    pending = [False] * n
    for k, env in enumerate(singles):
        o, _ = env.reset(seed=seed + k)
        np.testing.assert_array_equal(obs[k], o)
    worst = 0.0
    for a in actions_for(n, 60, seed=3):
        obs, reward, term, trunc, info = batched.step(a)
        for k, env in enumerate(singles):
            if pending[k]:
                o, i = env.reset()
                r, te, tr = 0.0, False, False
                assert not info.get("_wheel_cmd", np.zeros(n, dtype=bool))[k]
            else:
                o, r, te, tr, i = env.step(a[k])
                np.testing.assert_array_equal(info["wheel_cmd"][k], i["wheel_cmd"])
            pending[k] = te or tr
            np.testing.assert_array_equal(obs[k], o)
            assert (reward[k], term[k], trunc[k], info["e_pos"][k]) == (r, te, tr, i["e_pos"])
            worst = max(worst, abs(float(info["e_pos"][k]) - i["e_pos"]))
        for k, env in enumerate(singles):
            state = env.unwrapped.np_random.bit_generator.state
            assert batched.np_randoms[k].bit_generator.state == state
    assert worst == 0.0


def test_generators_are_the_single_envs_np_random() -> None:
    envs = make_batched("OmniTrack-v0", 3, **NOISE)
    envs.reset(seed=[5, None, 9])
    for k, s in ((0, 5), (2, 9)):
        single = gym.make("OmniTrack-v0", **NOISE)
        single.reset(seed=s)
        assert envs.np_randoms[k].bit_generator.state == single.np_random.bit_generator.state
    fresh, _ = seeding.np_random(5)
    assert envs.np_randoms[0].bit_generator.state != fresh.bit_generator.state  # draws consumed


# ------------------------------------------------------------------------------------------
# Seeding, determinism, autoreset
# ------------------------------------------------------------------------------------------


def rollout(envs: OmniTrackVectorEnv, seed: int, steps: int) -> list[np.ndarray]:
    obs, _ = envs.reset(seed=seed)
    out = [obs]
    for a in actions_for(envs.num_envs, steps):
        obs, reward, term, trunc, info = envs.step(a)
        out += [obs, reward, term, trunc, info["e_pos"], info.get("wheel_cmd", np.zeros(0))]
    return out


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_gives_identical_rollouts_and_another_seed_differs(env_id: str) -> None:
    a = rollout(make_batched(env_id, 3, **SHORT, **NOISE), seed=3, steps=40)
    b = rollout(make_batched(env_id, 3, **SHORT, **NOISE), seed=3, steps=40)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    c = rollout(make_batched(env_id, 3, **SHORT, **NOISE), seed=4, steps=40)
    assert not np.array_equal(a[0], c[0])
    # Sub-envs of one batch get different seeds, hence different starts.
    assert not np.array_equal(a[0][0], a[0][1])


def test_next_step_autoreset_ignores_the_action_and_returns_the_reset_observation() -> None:
    envs = make_batched("OmniTrack-v0", 3, episode_steps=4)
    envs.reset(seed=0)
    zero = np.zeros((3, 3), dtype=np.float32)
    for _t in range(4):
        _, _, term, trunc, _ = envs.step(zero)
    assert trunc.all() and not term.any()
    fresh = make_batched("OmniTrack-v0", 3, episode_steps=4)
    fresh.reset(seed=0)
    for _ in range(4):
        fresh.step(zero)
    expected_obs, expected_info = fresh.reset()  # what the autoreset must produce
    nan = np.full((3, 3), np.nan, dtype=np.float32)  # ignored, not even validated
    obs, reward, term, trunc, info = envs.step(nan)
    np.testing.assert_array_equal(obs, expected_obs)
    assert (reward == 0.0).all() and not term.any() and not trunc.any()
    assert set(info) == {"t", "_t", "e_pos", "_e_pos", "e_heading", "_e_heading"}
    assert_info_equal(info, expected_info)
    assert (envs.elapsed_steps == 0).all()
    obs, reward, term, trunc, info = envs.step(zero)  # a normal step again
    assert info["_wheel_cmd"].all() and (info["t"] == envs.dt).all()


def test_one_envs_termination_never_disturbs_its_neighbours() -> None:
    """Neighbours' trajectories equal a run in which no sub-env terminates."""
    n, steps = 4, 80
    kwargs = {"max_position_error_m": 1.2, "initial_position_offset_m": (0.3, 0.35), **NOISE}
    calm = actions_for(n, steps, seed=1) * 0.0
    calm[:, 1:] = actions_for(n - 1, steps, seed=2, wild=0.1)
    wild = calm.copy()
    wild[:, 0] = np.array([1.0, 1.0, 0.0], dtype=np.float32)  # sub-env 0 drives off
    runs = []
    for actions in (calm, wild):
        envs = make_batched("OmniTrack-v0", n, **kwargs)
        envs.reset(seed=21)
        runs.append([envs.step(a) for a in actions])
    calm_run, wild_run = runs
    assert not any(out[2][0] for out in calm_run)
    assert sum(bool(out[2][0]) for out in wild_run) >= 1  # terminated, then autoreset
    assert not any(out[2][1:].any() or out[3][1:].any() for out in calm_run)
    for a, b in zip(calm_run, wild_run, strict=True):
        np.testing.assert_array_equal(a[0][1:], b[0][1:])
        np.testing.assert_array_equal(a[1][1:], b[1][1:])
        np.testing.assert_array_equal(a[4]["e_pos"][1:], b[4]["e_pos"][1:])
        np.testing.assert_array_equal(a[4]["wheel_cmd"][1:], b[4]["wheel_cmd"][1:])


def test_reset_mask_resets_only_the_selected_sub_envs_with_the_options() -> None:
    envs = make_batched("OmniTrack-v0", 3)
    _obs0, _ = envs.reset(seed=0)
    for a in actions_for(3, 5):
        obs, *_ = envs.step(a)
    mask = np.array([False, True, False])
    new, info = envs.reset(options={"reset_mask": mask, "initial_pose": (0.5, 0.0, 0.0)})
    np.testing.assert_array_equal(new[[0, 2]], obs[[0, 2]])
    assert envs.scene(1)["pose"] == (0.5, 0.0, 0.0)
    assert list(info["_e_pos"]) == [False, True, False]
    assert info["e_pos"][1] == pytest.approx(0.5) and info["e_pos"][0] == 0.0
    assert list(envs.elapsed_steps) == [5, 0, 5]
    envs.reset(options={"trajectory": "figure_eight"})
    assert all(t is not None and t.name == "figure_eight" for t in envs.trajectories)
    with pytest.raises(ValueError, match="unknown reset option 'pose'"):
        envs.reset(options={"pose": (0, 0, 0)})
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"reset_mask": np.array([1, 0, 0])})
    with pytest.raises(ValueError, match="selects no sub-env"):
        envs.reset(options={"reset_mask": np.zeros(3, dtype=bool)})
    with pytest.raises(ValueError, match="3 entries"):
        envs.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="outside the arena"):
        envs.reset(options={"initial_pose": (9.0, 0.0, 0.0)})


def test_arrays_handed_out_are_not_changed_by_later_calls() -> None:
    envs = make_batched("OmniTrack-v0", 3, episode_steps=3)
    envs.reset(seed=0)
    for _ in range(3):
        obs, _, _, trunc, info = envs.step(np.zeros((3, 3), dtype=np.float32))
    kept = (obs.copy(), info["e_pos"].copy(), info["wheel_measured"].copy())
    envs.reset(options={"reset_mask": trunc.copy()})
    envs.step(np.ones((3, 3), dtype=np.float32))
    for before, now in zip(kept, (obs, info["e_pos"], info["wheel_measured"]), strict=True):
        np.testing.assert_array_equal(before, now)


def test_step_before_reset_raises() -> None:
    envs = make_batched("OmniTrack-v0", 2)
    with pytest.raises(RuntimeError, match="reset"):
        envs.step(np.zeros((2, 3), dtype=np.float32))
    envs.reset(seed=0, options={"reset_mask": np.array([True, False])})
    with pytest.raises(RuntimeError, match=r"never reset: \[1\]"):
        envs.step(np.zeros((2, 3), dtype=np.float32))


# ------------------------------------------------------------------------------------------
# Bad actions
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_names_the_env_and_leaves_the_state_untouched(bad: float) -> None:
    envs = make_batched("OmniTrackSafe-v0", 4, **NOISE)
    twin = make_batched("OmniTrackSafe-v0", 4, **NOISE)
    envs.reset(seed=2)
    twin.reset(seed=2)
    a = actions_for(4, 1)[0]
    broken = a.copy()
    broken[2, 1] = bad
    with pytest.raises(ValueError, match=r"action of env 2 has NaN or infinite components"):
        envs.step(broken)
    np.testing.assert_array_equal(envs.step(a)[0], twin.step(a)[0])


def test_wrong_shapes_raise_clear_errors() -> None:
    envs = make_batched("OmniTrack-v0", 3)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(3, 3\).*got \(3, 2\)"):
        envs.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"actions must have shape \(3, 3\).*got \(3,\)"):
        envs.step(np.zeros(3))
    ragged = [np.zeros(3), np.zeros(2), np.zeros(3)]
    with pytest.raises(ValueError, match=r"action of env 1 must have shape \(3,\), got \(2,\)"):
        envs.step(ragged)
    with pytest.raises(ValueError, match=r"action of env 0 is not an array of numbers"):
        envs.step([["a", "b", "c"], [0, 0, 0], [0, 0, 0]])
    with pytest.raises(ValueError, match=r"action of env 1 is not .*numbers: \[0, True, 0\]"):
        envs.step([[0, 0, 0], [0, True, 0], [0, 0, 0]])  # was: "got 3 rows"
    with pytest.raises(ValueError, match=r"actions must have shape \(3, 3\).*got \(\)$"):
        envs.step(0.5)  # was: "got (1,)"


def test_out_of_range_actions_are_clipped_and_flagged() -> None:
    envs = make_batched("OmniTrack-v0", 2)
    twin = make_batched("OmniTrack-v0", 2)
    envs.reset(seed=0)
    twin.reset(seed=0)
    big = np.array([[3.0, 0.0, 0.0], [0.5, 0.0, 0.0]], dtype=np.float32)
    _, _, _, _, info = envs.step(big)
    _, _, _, _, twin_info = twin.step(np.clip(big, -1, 1))
    assert list(info["action_clipped"]) == [True, False]
    np.testing.assert_array_equal(info["wheel_cmd"], twin_info["wheel_cmd"])


class _Tagged(np.ndarray):
    """An ndarray subclass: ``np.asarray`` of it is a view of its memory, not the array."""


#: Out-of-range actions of two sub-envs (the clip changes four components).
WILD = [[3.0, -2.0, 0.5], [0.1, 0.2, -1.5]]


def _callers_actions(kind: str) -> Any:
    """``WILD`` as an array-like whose memory ``np.asarray`` shares: the caller's buffer."""
    if kind == "subclass":
        return np.array(WILD).view(_Tagged)
    if kind == "matrix":
        return np.asmatrix(WILD)
    torch = pytest.importorskip("torch")
    return torch.tensor(WILD, dtype=torch.float64)


@pytest.mark.filterwarnings("ignore:the matrix subclass:PendingDeprecationWarning")
@pytest.mark.parametrize("kind", ["subclass", "matrix", "torch"])
def test_a_step_never_writes_into_the_callers_actions(kind: str) -> None:
    """Neither the clip nor an autoreset's zeroed rows write the caller's buffer, and each step
    equals the step of the same values as a plain array."""
    envs, plain = make_batched("OmniTrack-v0", 2, **SHORT), make_batched("OmniTrack-v0", 2, **SHORT)
    envs.reset(seed=0)
    plain.reset(seed=0)
    autoresets = 0
    for _ in range(SHORT["episode_steps"] + 1):  # the last step autoresets at least one env
        autoresets += int(envs._autoreset.sum())
        given = _callers_actions(kind)
        got, want = envs.step(given), plain.step(np.array(WILD))
        assert given.tolist() == WILD
        for x, y in zip(got[:4], want[:4], strict=True):
            assert x.dtype == y.dtype and x.tobytes() == y.tobytes()
        assert_info_equal(got[4], want[4])
    assert autoresets > 0


# ------------------------------------------------------------------------------------------
# Attributes, rendering
# ------------------------------------------------------------------------------------------


def test_get_and_set_attr() -> None:
    envs = make_batched("OmniTrack-v0", 3)
    envs.reset(seed=0)
    assert envs.get_attr("observation_space") == (envs.single_observation_space,) * 3
    assert envs.get_attr("config")[0] is envs.config
    assert len(set(map(id, envs.get_attr("np_random")))) == 3
    envs.set_attr("np_random", [np.random.default_rng(k) for k in range(3)])
    assert envs.np_randoms[1].bit_generator.state == np.random.default_rng(1).bit_generator.state
    with pytest.raises(ValueError, match="shared by the whole batch"):
        envs.set_attr("render_mode", [None, "rgb_array", None])
    with pytest.raises(AttributeError, match="no attribute 'no_such_attribute'"):
        envs.get_attr("no_such_attribute")


def test_rgb_array_renders_sub_env_zero() -> None:
    pytest.importorskip("pygame")
    envs = make_batched("OmniTrack-v0", 2, render_mode="rgb_array")
    envs.reset(seed=0)
    (first,) = envs.render() or ()
    for _ in range(10):
        envs.step(np.ones((2, 3), dtype=np.float32))
    (frame,) = envs.render() or ()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert not np.array_equal(first, frame)
    scene = envs.scene(0)
    single = gym.make("OmniTrack-v0").unwrapped
    single.reset(seed=0)
    assert set(scene) == set(single.scene())
    envs.close()


# ------------------------------------------------------------------------------------------
# The pure batched math against the single env's scalar code
# ------------------------------------------------------------------------------------------


def test_report_sum_equals_pythons_float_sum() -> None:
    rng = np.random.default_rng(1)
    q = rng.normal(0, 5, (5_000, 5, 3))
    expected = [[sum(col) for col in zip(*rows, strict=True)] for rows in q.tolist()]
    raw, gap, big = np.empty((5_000, 3)), np.empty(5_000), np.empty(5_000, dtype=bool)
    report_compiled(q, np.zeros((5_000, 3)), 1.0, sys.version_info >= (3, 12), raw, gap, big)
    np.testing.assert_array_equal(raw, expected)


def test_starts_near_walls_are_redrawn_as_in_the_single_env() -> None:
    """Large offsets: the redraws of a start that would hit a wall match the single env's."""
    n, seed = 6, 5  # seeds 5..10 include starts the first draw puts into a wall
    kwargs = {"initial_position_offset_m": (2.0, 2.5), "episode_steps": 4}
    batched = make_batched("OmniTrack-v0", n, **kwargs)
    singles = [gym.make("OmniTrack-v0", **kwargs) for _ in range(n)]
    obs, _ = batched.reset(seed=seed)
    for k, env in enumerate(singles):
        np.testing.assert_array_equal(obs[k], env.reset(seed=seed + k)[0])
    pending = [False] * n
    zero = np.zeros((n, 3), dtype=np.float32)
    for _ in range(12):  # through two autoresets, which draw again
        obs, _, term, trunc, _ = batched.step(zero)
        for k, env in enumerate(singles):
            o = env.reset()[0] if pending[k] else env.step(zero[k])[0]
            np.testing.assert_array_equal(obs[k], o)
            pending[k] = bool(term[k] or trunc[k])
    for k, env in enumerate(singles):
        state = env.unwrapped.np_random.bit_generator.state
        assert batched.np_randoms[k].bit_generator.state == state


@pytest.mark.parametrize(
    ("seed", "options", "message"),
    [
        ([5, 6, -1], None, "seed of sub-env 2 must be a non-negative integer or None, got -1"),
        (0, {"initial_pose": (100.0, 0.0, 0.0)}, "lies outside the arena"),
        (0, {"initial_pose": [True, 0, 0]}, r"initial_pose must be 3 real numbers, got \[True, 0"),
        (0, {"initial_position_offset_m": (5.0, 6.0)}, "no start inside the arena"),
        # draws from the running generators
        (None, {"initial_position_offset_m": (5.0, 6.0)}, "no start inside the arena"),
        (0, "abc", "options must be a dict, got 'abc'"),
    ],
)
def test_a_failed_reset_changes_nothing(seed: Any, options: Any, message: str) -> None:
    envs, twin = make_batched("OmniTrack-v0", 3), make_batched("OmniTrack-v0", 3)
    acts = actions_for(3, 8, seed=1)
    for e in (envs, twin):
        e.reset(seed=11)
        for a in acts[:4]:
            e.step(a)
    with pytest.raises(ValueError, match=message):
        envs.reset(seed=seed, options=options)
    for a in acts[4:]:
        got, want = envs.step(a), twin.step(a)
        np.testing.assert_array_equal(got[0], want[0])
    for k in range(3):
        assert envs.np_randoms[k].bit_generator.state == twin.np_randoms[k].bit_generator.state


@pytest.mark.skipif(not JIT_ENABLED, reason="numba kernels disabled")
@pytest.mark.parametrize("strategy", ["paper", "margin"])
@pytest.mark.parametrize("priority", ["position", "heading"])
def test_compiled_certificate_equals_the_single_safety_layer(strategy: str, priority: str) -> None:
    """Task contributions, saturation, raw sum and correction, row by row, bit for bit."""
    robot = OmniRobot.paper()
    layer = SafetyLayer(robot, priority, strategy)  # type: ignore[arg-type]
    rng = np.random.default_rng(12)
    rows = 2000
    cmd = rng.normal(0.0, 1.5, (rows, 3)) * rng.choice([0.01, 1.0, 30.0], (rows, 1))
    ff = rng.normal(0.0, 0.5, (rows, 3))
    cmd[:50] = 0.0  # zero tasks (the paper's scale-1 convention)
    ff[25:75] = 0.0
    q = np.empty((rows, 4, 3))
    plv = np.ascontiguousarray(robot.J_lv_pinv)
    pw = np.ascontiguousarray(robot.J_w_pinv[:, 0])
    twist_tasks_compiled(cmd, ff, plv, pw, priority == "position", q)
    qdot, scales = np.empty((rows, 3)), np.empty((rows, 4))
    correction, intervened = np.empty(rows), np.empty(rows, dtype=bool)
    code = COMPILED_STRATEGIES[strategy]
    limit = robot.wheel_speed_limit_rad_s
    neumaier = sys.version_info >= (3, 12)
    raw = np.empty((rows, 3))
    assert certify_compiled(q, limit, code, neumaier, qdot, scales, correction, intervened, raw)
    for b in range(rows):
        # The interpreted reference: Python-float task rows, the row kernels, Python's sum.
        tasks = layer.twist_contributions(cmd[b], ff[b])
        result = saturate_contributions(tasks, limit, strategy)  # type: ignore[arg-type]
        expected_raw = [sum(col) for col in zip(*tasks.tolist(), strict=True)]
        gaps = [abs(x - y) for x, y in zip(result.qdot.tolist(), expected_raw, strict=True)]
        assert q[b].tobytes() == tasks.tobytes(), b
        assert qdot[b].tobytes() == result.qdot.tobytes(), b
        assert scales[b].tobytes() == result.scales.tobytes(), b
        assert raw[b].tobytes() == np.array(expected_raw).tobytes(), b
        assert correction[b] == max(gaps) and intervened[b] == (max(gaps) > 1e-12 * limit)
        # The single layer (itself compiled here) reports the same.
        single_q, report = layer.certify(cmd[b], ff[b])
        assert single_q.tobytes() == result.qdot.tobytes() and report.correction_rad_s == max(gaps)
    assert intervened.any() and not intervened.all()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_pickled_copy_continues_bit_for_bit_across_autoresets(env_id: str) -> None:
    import pickle

    kwargs = {**SHORT, "trajectory": "random_curve"}  # every episode draws a new reference
    envs = make_batched(env_id, 4, **kwargs)
    envs.reset(seed=3)
    moves = actions_for(4, 120, seed=1, wild=3.0)
    for a in moves[:15]:
        envs.step(a)
    copies = [pickle.loads(pickle.dumps(envs)), copy.deepcopy(envs)]
    ends = 0
    for a in moves[15:]:
        want = envs.step(a)
        ends += int(np.sum(want[2] | want[3]))
        for twin in copies:
            got = twin.step(a)
            for x, y in zip(got[:4], want[:4], strict=True):
                assert np.asarray(x).tobytes() == np.asarray(y).tobytes()
    assert ends > 0  # the continuation crossed autoresets


def test_a_replaced_safety_layer_is_used() -> None:
    envs = make_batched("OmniTrackSafe-v0", 3, strategy="paper")
    envs.reset(seed=0)
    layer = SafetyLayer(envs.model_robot, "position", "uniform")
    envs.set_attr("safety_layer", layer)
    _, _, _, _, info = envs.step(np.ones((3, 3), dtype=np.float32))
    scales = info["safety"]["scales"]
    assert np.all(scales == scales[:, :1])  # uniform: one scale for every task


def test_a_replaced_layer_with_another_priority_acts_like_that_priority() -> None:
    replaced = make_batched("OmniTrackSafe-v0", 3, strategy="paper", priority="position")
    native = make_batched("OmniTrackSafe-v0", 3, strategy="paper", priority="heading")
    replaced.set_attr("safety_layer", SafetyLayer(replaced.model_robot, "heading", "paper"))
    replaced.reset(seed=4)
    native.reset(seed=4)
    for a in actions_for(3, 30, seed=2, wild=2.0):
        got, want = replaced.step(a), native.step(a)
        assert got[0].tobytes() == want[0].tobytes()
        assert got[4]["wheel_cmd"].tobytes() == want[4]["wheel_cmd"].tobytes()
        assert got[4]["safety"]["scales"].tobytes() == want[4]["safety"]["scales"].tobytes()


@pytest.mark.parametrize("accel", [None, "auto"])
def test_overflowing_contributions_raise_the_layers_error(accel: str | None) -> None:
    """Contributions that overflow: the compiled certificate refuses them and the layer's own
    check names the flat task row (robot 1's residual, row 5 + 4), with and without the box.

    The config bounds the gains and the action scales, and the env refuses actions beyond
    ``[-1, 1]``, so the core is handed an action of 1e308 directly."""
    envs = make_batched("OmniTrackResidual-v0", 2, strategy="paper", wheel_accel_limit_rad_s2=accel)
    envs.reset(seed=0)
    a = np.zeros((2, 3))
    a[1, 0] = 1e308
    with pytest.raises(ValueError, match=r"qdots\[9\] has an infinite value"):
        envs.core.wheel_command(a)


def test_the_compiled_certificate_refuses_a_non_finite_contribution_and_writes_nothing() -> None:
    q = np.ones((2, 4, 3))
    q[1, 3, 2] = np.nan
    qdot, scales, raw = np.full((2, 3), 7.0), np.full((2, 4), 7.0), np.full((2, 3), 7.0)
    correction, intervened = np.full(2, 7.0), np.zeros(2, dtype=bool)
    ok = certify_compiled(q, 8.7, COMPILED_STRATEGIES["paper"], False, qdot, scales, correction,
                          intervened, raw)  # fmt: skip
    assert ok is False
    assert (qdot == 7.0).all() and (scales == 7.0).all() and (raw == 7.0).all()
    assert (correction == 7.0).all() and not intervened.any()


def test_set_attr_refuses_unknown_and_read_only_names_and_a_bad_layer() -> None:
    envs = make_batched("OmniTrackSafe-v0", 2, **SHORT)
    layer = envs.safety_layer
    with pytest.raises(
        AttributeError, match="OmniTrackSafeVectorEnv has no attribute 'no_such' to set"
    ):
        envs.set_attr("no_such", 1)
    with pytest.raises(AttributeError, match="dt is read-only"):
        envs.set_attr("dt", 0.5)
    with pytest.raises(ValueError, match="the safety layer must be a SafetyLayer, got NoneType"):
        envs.set_attr("safety_layer", None)
    four = SafetyLayer(gym.make("OmniTrack-v0", robot="omni4").unwrapped.model_robot)
    with pytest.raises(ValueError, match="the safety layer's robot has 4 wheels, the env's has 3"):
        envs.set_attr("safety_layer", four)
    assert envs.safety_layer is layer and envs.dt == 0.05


def test_check_reset_raises_what_reset_would_and_changes_nothing() -> None:
    envs, twin = (make_batched("OmniTrack-v0", 3, trajectory="random_curve") for _ in range(2))
    for e in (envs, twin):
        e.reset(seed=1)
    mask = np.array([False, True, True])
    far = {"initial_position_offset_m": (5.0, 6.0), "reset_mask": mask}  # found by drawing
    with pytest.raises(ValueError, match="no start inside the arena"):
        envs.check_reset(options=far)
    with pytest.raises(ValueError, match="unknown reset option 'bogus'"):
        envs.check_reset(seed=4, options={"bogus": 1})
    envs.check_reset(options={"reset_mask": mask})  # valid: draws on copies only
    a = np.zeros((3, 3))
    assert envs.step(a)[0].tobytes() == twin.step(a)[0].tobytes()
    assert envs.reset()[0].tobytes() == twin.reset()[0].tobytes()


def test_random_curve_kwargs_are_refused_at_construction_as_by_the_single_env() -> None:
    kwargs: dict[str, Any] = {"trajectory": "random_curve", "trajectory_kwargs": {"n_harmonics": 0}}
    with pytest.raises(ValueError, match="n_harmonics") as single:
        gym.make("OmniTrack-v0", **kwargs)
    with pytest.raises(ValueError, match=f"^{re.escape(str(single.value))}$"):  # was at reset
        make_batched("OmniTrack-v0", 2, **kwargs)


def test_a_residual_batch_refuses_a_layer_of_another_priority() -> None:
    envs = make_batched("OmniTrackResidual-v0", 2, **SHORT)
    layer = envs.safety_layer
    heading = SafetyLayer(envs.model_robot, "heading", "paper")
    with pytest.raises(ValueError, match=r"must have its priority 'position' .*got 'heading'"):
        envs.set_attr("safety_layer", heading)  # was ignored: the kernels take the config's
    assert envs.safety_layer is layer


@pytest.mark.parametrize(
    "name",
    ["num_envs", "observation_space", "action_space", "single_observation_space",
     "single_action_space"],
)  # fmt: skip
def test_set_attr_refuses_what_the_batch_is_built_for(name: str) -> None:
    envs, twin = make_batched("OmniTrack-v0", 3), make_batched("OmniTrack-v0", 3)
    envs.reset(seed=0)
    with pytest.raises(AttributeError, match=f"^{name} is read-only$"):
        envs.set_attr(name, 7)  # num_envs=7 made every later step and reset fail
    assert envs.num_envs == 3 and envs.observation_space == twin.observation_space
    assert envs.get_attr(name) == twin.get_attr(name)
    envs.step(np.zeros((3, 3)))
    assert envs.reset(seed=0)[0].tobytes() == twin.reset(seed=0)[0].tobytes()


def test_set_attr_checks_render_mode_as_the_constructor_does() -> None:
    envs = make_batched("OmniTrack-v0", 2)
    for bad in ("human", "bogus"):  # "human" opened a window at render()
        with pytest.raises(
            ValueError, match=rf"unknown render_mode '{bad}'; valid: \['rgb_array'\]"
        ):
            envs.set_attr("render_mode", bad)
    assert envs.render_mode is None
    envs.set_attr("render_mode", "rgb_array")
    assert envs.render_mode == "rgb_array"
    envs.set_attr("render_mode", None)
    assert envs.render_mode is None


@pytest.mark.parametrize("value", ["direct", "bogus"])
def test_set_attr_refuses_mode_as_it_refuses_config_and_steps_stay_certified(value: str) -> None:
    envs = make_batched("OmniTrackSafe-v0", 2, **SHORT)
    envs.reset(seed=0)
    with pytest.raises(AttributeError, match="config is read-only"):
        envs.set_attr("config", envs.config)
    with pytest.raises(AttributeError, match="mode is read-only"):
        envs.set_attr("mode", value)
    assert envs.get_attr("mode") == ("safe", "safe")
    _, _, _, _, info = envs.step(np.full((2, 3), 1.0))
    assert info["_safety"].all()
    assert np.abs(info["wheel_cmd"]).max() <= envs.model_robot.wheel_speed_limit_rad_s


def test_a_layer_set_on_the_plain_batch_makes_it_safe_like_the_single_env() -> None:
    envs = make_batched("OmniTrack-v0", 2, **SHORT)
    single = gym.make("OmniTrack-v0", **SHORT).unwrapped
    layer = SafetyLayer(envs.model_robot, "position", "paper")
    envs.set_attr("safety_layer", layer)
    single.install_safety_layer(layer)
    envs.reset(seed=3)
    single.reset(seed=3)
    a = np.full((2, 3), 0.9, dtype=np.float32)
    _, _, _, _, info = envs.step(a)
    _, _, _, _, want = single.step(a[0])
    assert envs.mode == single.mode == "safe"
    assert np.abs(info["wheel_cmd"]).max() <= envs.model_robot.wheel_speed_limit_rad_s
    assert info["wheel_cmd"][0].tobytes() == want["wheel_cmd"].tobytes()
    assert info["safety"]["scales"][0].tobytes() == want["safety"]["scales"].tobytes()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_the_caller_owns_the_info_arrays(env_id: str) -> None:
    """Editing a step's info in place changes neither the env's state nor its later steps."""
    kwargs: dict[str, Any] = {**SHORT, "wheel_accel_limit_rad_s2": "auto"}
    if env_id == "OmniTrack-v0":
        kwargs.pop("wheel_accel_limit_rad_s2")
    edited, clean = make_batched(env_id, 2, **kwargs), make_batched(env_id, 2, **kwargs)
    edited.reset(seed=5)
    clean.reset(seed=5)
    for a in actions_for(2, 6, seed=1):
        got, want = edited.step(a), clean.step(a)
        for x, y in zip(got[:4], want[:4], strict=True):
            assert np.asarray(x).tobytes() == np.asarray(y).tobytes()
        for value in got[4].values():
            if isinstance(value, np.ndarray) and value.dtype.kind == "f":
                value[...] = 1e9
    assert edited.scene(0)["wheel_cmd"].tobytes() == clean.scene(0)["wheel_cmd"].tobytes()


@pytest.mark.parametrize("dtype", [bool, complex, "U3", object])
def test_actions_that_are_not_real_numbers_are_refused(dtype: Any) -> None:
    envs = make_batched("OmniTrack-v0", 2)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="actions must be an array of real numbers, got dtype"):
        envs.step(np.ones((2, 3)).astype(dtype))


def test_a_batch_that_rendered_pickles_and_continues_bit_for_bit() -> None:
    import pickle

    pytest.importorskip("pygame")
    envs = gym.make_vec(
        "OmniTrack-v0", num_envs=2, vectorization_mode="vector_entry_point",
        render_mode="rgb_array", **SHORT,
    )  # fmt: skip
    envs.reset(seed=2)
    frames = envs.render()
    assert frames is not None and frames[0].ndim == 3
    twin = pickle.loads(pickle.dumps(envs))
    for a in actions_for(2, 5, seed=3):
        for x, y in zip(twin.step(a)[:4], envs.step(a)[:4], strict=True):
            assert np.asarray(x).tobytes() == np.asarray(y).tobytes()
    envs.close()
    twin.close()
