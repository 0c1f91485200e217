import copy
import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import omni_gym  # noqa: F401  (registers the ids)
from omni_gym.benchmark.policies import ClassicalPolicy
from omni_gym.control.saturation import STRATEGIES
from omni_gym.envs.registration import ENV_IDS

LIMIT = 8.7


def rollout(env: gym.Env, seed: int, steps: int, action_seed: int = 1):
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(action_seed)
    out = [obs]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        out.append((obs, r, term, trunc, info["e_pos"], info["wheel_cmd"], info["wheel_measured"]))
        if term or trunc:
            obs, _ = env.reset()
    return out


def assert_same(a, b) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        if isinstance(x, tuple):
            for u, v in zip(x, y, strict=True):
                np.testing.assert_array_equal(u, v)
        else:
            np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env_passes_without_warnings(env_id: str) -> None:
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_check_env_passes_without_warnings(env_id: str) -> None:
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_checker.check_env(env.unwrapped, warn=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_gives_identical_rollouts(env_id: str) -> None:
    kwargs = {"pose_noise_std_m": 0.005, "pose_noise_bias_m": 0.015}
    a = rollout(gym.make(env_id, **kwargs), seed=3, steps=150)
    b = rollout(gym.make(env_id, **kwargs), seed=3, steps=150)
    assert_same(a, b)
    c = rollout(gym.make(env_id, **kwargs), seed=4, steps=150)
    assert not np.array_equal(a[0], c[0])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_pickles_and_snapshot_restores_identically(env_id: str) -> None:
    env = gym.make(env_id, pose_noise_std_m=0.01).unwrapped
    env.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(30):
        env.step(rng.uniform(-1, 1, 3).astype(np.float32))
    actions = rng.uniform(-1, 1, (40, 3)).astype(np.float32)
    snap = env.snapshot()
    clone = pickle.loads(pickle.dumps(env))
    first = [env.step(a)[:2] for a in actions]
    env.restore(snap)
    second = [env.step(a)[:2] for a in actions]
    third = [clone.step(a)[:2] for a in actions]
    for (o1, r1), (o2, r2), (o3, r3) in zip(first, second, third, strict=True):
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(o1, o3)
        assert r1 == r2 == r3


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reward_equals_the_sum_of_its_terms(env_id: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(2)
    for _ in range(50):
        _, reward, _, _, info = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        terms = info["reward_terms"]
        assert set(terms) == {"position", "heading", "clip", "command_rate"}
        assert reward == pytest.approx(sum(terms.values()), abs=1e-12)


def test_info_has_the_documented_telemetry() -> None:
    env = gym.make("OmniTrackSafe-v0")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.ones(3, dtype=np.float32))
    for key in ("e_pos", "e_heading", "wheel_cmd", "wheel_applied", "wheel_measured", "clipped"):
        assert key in info
    assert info["cost"] in (0.0, 1.0)
    assert set(info["safety"]) >= {"scales", "intervened", "correction"}
    assert info["safety"]["intervened"] and info["safety"]["correction"] > 0


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_safety_layer_never_commands_a_wheel_past_the_limit(strategy: str) -> None:
    """10⁵ random steps in all over the strategies and both priorities."""
    steps = 100_000 // (2 * len(STRATEGIES))
    for priority in ("position", "heading"):
        env = gym.make("OmniTrackSafe-v0", strategy=strategy, priority=priority)
        env.reset(seed=11)
        rng = np.random.default_rng(12)
        actions = rng.uniform(-1, 1, (steps, 3)).astype(np.float32)
        worst = 0.0
        for a in actions:
            _, _, term, trunc, info = env.step(a)
            worst = max(worst, float(np.max(np.abs(info["wheel_cmd"]))))
            assert not info["clipped"]
            if term or trunc:
                env.reset()
        assert worst <= LIMIT * (1 + 1e-12), (strategy, priority, worst)


def test_random_policy_without_the_layer_clips_and_cost_says_so() -> None:
    env = gym.make("OmniTrack-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    clipped = costs = 0
    for _ in range(500):
        _, _, term, trunc, info = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        clipped += info["clipped"]
        costs += info["cost"] == 1.0
        assert info["clipped"] == bool(np.max(np.abs(info["wheel_cmd"])) > LIMIT)
        if term or trunc:
            env.reset()
    assert clipped > 100
    assert costs >= clipped


def test_residual_env_with_zero_action_is_the_classical_controller() -> None:
    env = gym.make("OmniTrackResidual-v0")
    env.reset(seed=1)
    for _ in range(100):
        _, _, _, _, info = env.step(np.zeros(3, dtype=np.float32))
        assert info["safety"]["scales"][-1] == 1.0
        assert np.max(np.abs(info["wheel_cmd"])) <= LIMIT * (1 + 1e-12)
    assert info["e_pos"] < 0.1


def track(
    env_id: str, strategy: str, priority: str, steps: int = 600, pose=(0.0, 0.0, math.pi / 2)
):
    env = gym.make(env_id, strategy=strategy, priority=priority, episode_steps=steps)
    policy = ClassicalPolicy(env)
    obs, _ = env.reset(seed=0, options={"initial_pose": pose})
    e_pos, e_head, peak = [], [], 0.0
    for _ in range(steps):
        action, _ = policy.predict(obs)
        obs, _, term, _trunc, info = env.step(action)
        e_pos.append(info["e_pos"])
        e_head.append(abs(info["e_heading"]))
        peak = max(peak, float(np.max(np.abs(info["wheel_cmd"]))))
        assert not term
    return np.array(e_pos), np.array(e_head), peak


def settle_step(err: np.ndarray, frac: float = 0.1) -> int:
    above = np.nonzero(err > frac * err[0])[0]
    return int(above[-1] + 1) if above.size else 0


@pytest.mark.parametrize("env_id", ["OmniTrack-v0", "OmniTrackSafe-v0"])
def test_baseline_policy_tracks_the_paper_circle_on_the_pymunk_robot(env_id: str) -> None:
    pos_p, head_p, peak_p = track(env_id, "paper", "position")
    pos_h, head_h, peak_h = track(env_id, "paper", "heading")
    for peak in (peak_p, peak_h):
        assert peak <= LIMIT * (1 + 1e-12)
    for e_pos, e_head in ((pos_p, head_p), (pos_h, head_h)):
        assert e_pos[-100:].max() < 0.05  # converged (m)
        assert e_head[-100:].max() < 0.05  # converged (rad)
    # The high-priority task converges first.
    assert settle_step(pos_p) < settle_step(pos_h)
    assert settle_step(head_h) < settle_step(head_p)


def test_clip_instead_of_the_cascade_is_measurably_worse() -> None:
    """A large heading error with position first: clipping lets heading steal the wheels."""
    pose = (0.5, 0.0, 3.0)  # 0.5 m off, heading error of about -3 rad
    pos_paper, _, _ = track("OmniTrack-v0", "paper", "position", 100, pose)
    pos_clip, _, peak_clip = track("OmniTrack-v0", "clip", "position", 100, pose)
    rms = lambda e: float(np.sqrt(np.mean(e**2)))  # noqa: E731
    assert rms(pos_clip) > 1.2 * rms(pos_paper)
    assert peak_clip <= LIMIT  # the policy clips itself; the damage is to the priorities


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_actions_raise_and_leave_state_untouched(bad: float) -> None:
    env = gym.make("OmniTrack-v0").unwrapped
    env.reset(seed=0)
    before = env.snapshot()
    with pytest.raises(ValueError, match="must be finite"):
        env.step(np.array([0.0, bad, 0.0], dtype=np.float32))
    after = env.snapshot()
    assert after["physics"] == before["physics"] and after["step_count"] == before["step_count"]


def test_wrong_shape_action_raises() -> None:
    env = gym.make("OmniTrack-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        env.step(np.zeros(2, dtype=np.float32))


def test_out_of_range_actions_are_clipped_and_flagged() -> None:
    env = gym.make("OmniTrack-v0").unwrapped
    env.reset(seed=0)
    snap = env.snapshot()
    _, _, _, _, info_big = env.step(np.array([5.0, 0.0, 0.0], dtype=np.float32))
    env.restore(snap)
    _, _, _, _, info_one = env.step(np.array([1.0, 0.0, 0.0], dtype=np.float32))
    assert info_big["action_clipped"] and not info_one["action_clipped"]
    np.testing.assert_array_equal(info_big["wheel_cmd"], info_one["wheel_cmd"])


def test_random_soak_keeps_the_robot_in_the_arena_without_nan() -> None:
    env = gym.make("OmniTrack-v0").unwrapped
    env.reset(seed=7)
    rng = np.random.default_rng(7)
    inner = env.physics_params.arena_half_size_m - env.physics_params.chassis_radius_m
    actions = rng.uniform(-1, 1, (100_000, 3)).astype(np.float32)
    for a in actions:
        obs, reward, term, trunc, _ = env.step(a)
        assert np.all(np.isfinite(obs)) and math.isfinite(reward)
        x, y, _ = env.physics.pose
        assert abs(x) <= inner + 0.02 and abs(y) <= inner + 0.02
        if term or trunc:
            env.reset()


def test_unknown_kwarg_names_the_valid_ones() -> None:
    with pytest.raises(
        ValueError, match="unknown option 'stratgy'; valid options: robot, trajectory"
    ):
        gym.make("OmniTrack-v0", stratgy="paper")
    with pytest.raises(ValueError, match="unknown physics parameter 'mass'"):
        gym.make("OmniTrack-v0", physics={"mass": 3.0})
    with pytest.raises(ValueError, match="unknown strategy"):
        gym.make("OmniTrackSafe-v0", strategy="best")


def test_reset_options_pick_trajectory_and_offset() -> None:
    env = gym.make("OmniTrack-v0").unwrapped
    env.reset(seed=0, options={"trajectory": "figure_eight", "initial_pose": (0.5, 0.0, 0.0)})
    assert env.trajectory.name == "figure_eight"
    assert env.physics.pose[:2] == pytest.approx((0.5, 0.0))
    env.reset(seed=0, options={"initial_position_offset_m": (2.0, 2.0)})
    assert env.trajectory.name == "circle"  # back to the configured default
    _, info = env.reset(seed=1, options={"initial_position_offset_m": (2.0, 2.0)})
    assert info["e_pos"] == pytest.approx(2.0)
    with pytest.raises(ValueError, match="unknown reset option 'pose'"):
        env.reset(options={"pose": (0, 0, 0)})
    obs_space = env.observation_space
    env.reset(options={"trajectory": "random_curve"})
    assert env.observation_space == obs_space


def test_reset_trajectory_kwargs_update_the_configured_trajectorys_kwargs() -> None:
    """The configured trajectory keeps its configured kwargs unless an option names them."""
    env = gym.make("OmniTrack-v0", trajectory_kwargs={"radius_m": 0.5}).unwrapped
    env.reset(seed=0, options={"trajectory_kwargs": {"angular_speed_rad_s": 0.3}})
    assert (env.trajectory.radius_m, env.trajectory.angular_speed_rad_s) == (0.5, 0.3)
    env.reset(seed=0, options={"trajectory": "circle"})
    assert (env.trajectory.radius_m, env.trajectory.angular_speed_rad_s) == (0.5, 0.15)
    env.reset(seed=0, options={"trajectory": "figure_eight"})
    assert env.trajectory.amplitude_m == 1.0  # another trajectory: its own defaults
    env.reset(seed=0)
    assert env.trajectory.radius_m == 0.5
    with pytest.raises(ValueError, match="trajectory_kwargs must be a mapping, got 3"):
        env.reset(options={"trajectory_kwargs": 3})


def test_stepping_past_the_end_asks_for_a_reset() -> None:
    env = gym.make("OmniTrack-v0", episode_steps=3).unwrapped
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(3, dtype=np.float32))
    env.reset(seed=0)
    for _ in range(3):
        *_, truncated, _ = env.step(np.zeros(3, dtype=np.float32))
    assert truncated
    with pytest.raises(RuntimeError, match="episode has ended"):
        env.step(np.zeros(3, dtype=np.float32))
    env.reset()
    env.step(np.zeros(3, dtype=np.float32))


def test_spaces_are_float32_boxes() -> None:
    env = gym.make("OmniTrack-v0")
    assert env.action_space.dtype == np.float32 and env.action_space.shape == (3,)
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    assert env.observation_space.dtype == np.float32 and env.observation_space.shape == (23,)


def test_record_video_records_an_episode(tmp_path) -> None:
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(
        gym.make("OmniTrackSafe-v0", render_mode="rgb_array", episode_steps=20),
        video_folder=str(tmp_path / "videos"),
        episode_trigger=lambda episode: True,
        disable_logger=True,
    )
    env.reset(seed=0)
    done = False
    while not done:
        *_, terminated, truncated, _ = env.step(np.ones(3, dtype=np.float32))
        done = terminated or truncated
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_rgb_array_frame_changes_as_the_robot_moves() -> None:
    pytest.importorskip("pygame")  # the render extra
    env = gym.make("OmniTrack-v0", render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (600, 800, 3) and first.dtype == np.uint8
    for _ in range(10):
        env.step(np.array([1.0, 0.0, 0.0], dtype=np.float32))
    assert np.any(env.render() != first)


def _rollout(env, steps: int = 20) -> list[np.ndarray]:
    out = []
    for k in range(steps):
        obs, *_ = env.step(np.array([0.3, -0.2, 0.5 * math.sin(k)], dtype=np.float32))
        out.append(obs)
    return out


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"initial_pose": (100.0, 0.0, 0.0)}, "lies outside the arena"),
        ({"initial_pose": (0.0, float("nan"), 0.0)}, r"initial_pose must be finite \(no NaN"),
        ({"initial_pose": [True, 0, 0]}, r"initial_pose must be 3 real numbers, got \[True, 0"),
        ({"trajectory": "figure_eight", "initial_pose": (100.0, 0.0, 0.0)}, "outside the arena"),
        ({"initial_position_offset_m": (5.0, 6.0)}, "no start inside the arena"),
        ({"trajectory": "spiral"}, "unknown trajectory 'spiral'"),
        ({"initial_sigma": 1.0}, "unknown reset option 'initial_sigma'"),
    ],
)
@pytest.mark.parametrize("seed", [99, None])  # None: the failing draws use the env's generator
def test_a_failed_reset_changes_nothing(options, message, seed) -> None:
    env, twin = (gym.make("OmniTrack-v0", trajectory="random_curve").unwrapped for _ in range(2))
    for e in (env, twin):
        e.reset(seed=3)
        _rollout(e, 10)
    with pytest.raises(ValueError, match=message):
        env.reset(seed=seed, options=options)
    assert env.trajectory is not None and env.trajectory.name == "random_curve"
    for a, b in zip(_rollout(env), _rollout(twin), strict=True):
        np.testing.assert_array_equal(a, b)
    for e in (env, twin):  # the generator was not advanced either
        e.reset()
    np.testing.assert_array_equal(_rollout(env, 3)[-1], _rollout(twin, 3)[-1])


def test_reset_options_must_be_a_dict() -> None:
    env = gym.make("OmniTrack-v0").unwrapped
    with pytest.raises(ValueError, match="options must be a dict"):
        env.reset(seed=0, options="abc")  # type: ignore[arg-type]


def test_large_offsets_redraw_starts_that_would_hit_a_wall() -> None:
    env = gym.make("OmniTrack-v0", initial_position_offset_m=(2.0, 2.5)).unwrapped
    inner = env.physics_params.arena_half_size_m - env.physics_params.chassis_radius_m
    for seed in range(40):  # several of these seeds drew a start in the wall before
        _, info = env.reset(seed=seed)
        x, y, _ = env.physics.pose
        assert abs(x) <= inner and abs(y) <= inner
        assert 2.0 <= info["e_pos"] <= 2.5 + 1e-12
    impossible = gym.make("OmniTrack-v0", initial_position_offset_m=(5.0, 6.0)).unwrapped
    with pytest.raises(ValueError, match="no start inside the arena"):
        impossible.reset(seed=0)


@pytest.mark.parametrize(
    ("entry", "bad", "message"),
    [
        ("rng", "bad", r"snapshot entry 'rng' is not a state of a PCG64 generator .*'bad'"),
        ("rng", {}, r"snapshot entry 'rng' is not a state of a PCG64 generator .*\{\}"),
        ("rng", {"bit_generator": "PCG64"}, "snapshot entry 'rng' is not a state of a PCG64"),
        ("started", 1, "snapshot entry 'started' must be a bool, got 1"),
        ("done", "no", "snapshot entry 'done' must be a bool, got 'no'"),
        ("last_info", None, "snapshot entry 'last_info' must be a dict, got None"),
        ("physics", b"junk", "episode state entry 'physics' is not a pickled physics"),
        ("physics", pickle.dumps(3), "entry 'physics' must be a pickled BatchOmniPhysics"),
        ("_step_count", np.zeros(2, dtype=np.int64), "entry '_step_count' must be a int64 array"),
        ("_poses", [[0.0, 0.0, 0.0]], r"entry '_poses' must be a float64 array of shape \(1, 3\)"),
        ("_trajectories", [], "entry '_trajectories' must be a list of 1 entries"),
        # Out of range: 10**6 made the kernels read past the references (a segfault), -5 ran
        # another episode; at 400 a going-on episode would read one row past its table.
        ("_step_count", np.array([10**6]), r"'_step_count' must be in \[0, 399\].*\[1000000\]"),
        ("_step_count", np.array([-5]), r"'_step_count' must be in \[0, 399\] \(episodes going"),
        ("_step_count", np.array([400]), r"'_step_count' must be in \[0, 399\].*got \[400\]"),
        ("_ref", lambda v: np.where(v == v.max(), np.nan, v), "'_ref' must be finite"),
        ("_sensed", lambda v: np.full_like(v, np.nan), "'_sensed' must be finite"),
        ("_poses", np.array([[0.0, np.inf, 0.0]]), "'_poses' must be finite"),
        ("bogus", 1, r"episode state has unknown entries \['bogus'\]"),
    ],
)
def test_a_refused_restore_leaves_the_env_continuing_as_an_untouched_copy(
    entry: str, bad: object, message: str
) -> None:
    env = gym.make("OmniTrack-v0", pose_noise_std_m=0.01).unwrapped  # noise draws from the rng
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(5):
        env.step(rng.uniform(-1, 1, 3))
    snap = env.snapshot()
    for _ in range(5):
        env.step(rng.uniform(-1, 1, 3))
    untouched = copy.deepcopy(env)
    snap[entry] = bad(snap[entry]) if callable(bad) else bad
    with pytest.raises(ValueError, match=message):
        env.restore(snap)
    assert env.core.steps_of(0) == untouched.core.steps_of(0) == 10
    for a in rng.uniform(-1, 1, (20, 3)):
        got, want = env.step(a), untouched.step(a)
        assert got[0].tobytes() == want[0].tobytes() and got[1:4] == want[1:4]
        assert got[4]["wheel_cmd"].tobytes() == want[4]["wheel_cmd"].tobytes()


def test_restore_accepts_every_step_count_of_the_episode() -> None:
    env = gym.make("OmniTrack-v0", episode_steps=3).unwrapped
    env.reset(seed=0)
    snaps = [env.snapshot()] + [(env.step(np.zeros(3)), env.snapshot())[1] for _ in range(3)]
    assert snaps[-1]["done"] and snaps[-1]["step_count"] == 3  # truncated: 3 is accepted
    for snap in snaps:
        env.restore(snap)
        assert env.core.steps_of(0) == snap["step_count"]


def test_mode_is_read_only_and_follows_an_installed_layer() -> None:
    env = gym.make("OmniTrack-v0").unwrapped
    with pytest.raises(AttributeError, match="mode is read-only"):
        env.mode = "safe"
    assert env.mode == "direct"
    env.install_safety_layer(gym.make("OmniTrackSafe-v0").unwrapped.safety_layer)
    assert env.mode == "safe"


def test_restore_refuses_a_snapshot_from_another_mode_or_config() -> None:
    from omni_gym.envs.wrappers import SafetyWrapper

    env = gym.make("OmniTrack-v0")
    env.reset(seed=0)
    snap = env.unwrapped.snapshot()
    wrapped = SafetyWrapper(env)
    with pytest.raises(ValueError, match="mode 'direct'"):
        wrapped.unwrapped.restore(snap)
    *_, info = wrapped.step(np.ones(3, dtype=np.float32))  # the layer still acts
    assert np.max(np.abs(info["wheel_cmd"])) <= LIMIT * (1 + 1e-12)
    other = gym.make("OmniTrack-v0", episode_steps=50).unwrapped
    other.reset(seed=0)
    with pytest.raises(ValueError, match="another configuration"):
        other.restore(snap)


@pytest.mark.parametrize("bad", [[True, False, True], [1j, 0.0, 0.0], ["a", "b", "c"]])
def test_non_real_actions_are_refused(bad) -> None:
    env = gym.make("OmniTrack-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="real numbers"):
        env.step(bad)
