import ast
import math
import re
from pathlib import Path

import numpy as np
import pytest

import omni_gym
from omni_gym.benchmark.scenarios import (
    DEFAULT_SCENARIOS,
    SCENARIOS,
    Scenario,
    get_scenario,
    load_scenarios,
    scenario_table,
)
from omni_gym.control.trajectories import FigureEight
from omni_gym.envs.config import EnvConfig
from omni_gym.model.robot import OmniRobot

REQUIRED = (
    "paper_circle",
    "figure_eight_fast",
    "heading_error",
    "calibration_mismatch",
    "sensor_noise",
    "random_curve",
)


def test_required_scenarios_exist_and_are_the_default_set() -> None:
    assert set(REQUIRED) <= set(SCENARIOS)
    assert set(DEFAULT_SCENARIOS) <= set(SCENARIOS)
    assert set(REQUIRED) <= set(DEFAULT_SCENARIOS)


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_every_scenario_is_a_valid_env_config_with_fixed_seeds(name: str) -> None:
    s = SCENARIOS[name]
    cfg = EnvConfig.from_kwargs(**s.kwargs())
    assert cfg.episode_steps == s.episode_steps
    assert s.key == f"{name}-{s.version}" and s.version.startswith("v")
    assert len(s.eval_seeds) >= 5 and len(set(s.eval_seeds)) == len(s.eval_seeds)
    assert s.description


def test_get_scenario_by_name_and_key_and_refuses_unknown_names() -> None:
    assert get_scenario("paper_circle") is get_scenario("paper_circle-v0")
    with pytest.raises(ValueError, match=r"valid scenarios: .*paper_circle"):
        get_scenario("paper_circl")
    with pytest.raises(ValueError, match="unknown scenario 'paper_circle-v9'"):
        get_scenario("paper_circle-v9")
    for bad in (None, 3, ("paper_circle",)):
        with pytest.raises(
            ValueError, match=re.escape(f"a scenario name must be a string, got {bad!r}")
        ):
            get_scenario(bad)  # type: ignore[arg-type]


def test_scenario_refuses_bad_options_naming_them() -> None:
    with pytest.raises(ValueError, match="'stratgy'"):
        Scenario("x", "v0", "d", {"stratgy": "paper"})
    with pytest.raises(ValueError, match="episode_steps"):
        Scenario("x", "v0", "d", {"episode_steps": 10})
    with pytest.raises(ValueError, match="version"):
        Scenario("x", "zero", "d", {})
    with pytest.raises(ValueError, match="eval_seeds"):
        Scenario("x", "v0", "d", {}, eval_seeds=(1, 1))
    with pytest.raises(ValueError, match="pose_noise_std_m"):
        Scenario("x", "v0", "d", {"pose_noise_std_m": -1.0})


def test_scenario_eval_seeds_take_numpy_integers_as_python_ints() -> None:
    scenario = Scenario("x", "v0", "d", {}, eval_seeds=(np.int64(3), np.uint8(4), 5))
    assert scenario.eval_seeds == (3, 4, 5)
    assert all(type(seed) is int for seed in scenario.eval_seeds)


@pytest.mark.parametrize("bad", [True, np.bool_(True), 3.0, -1, np.int64(-2), "3"])
def test_scenario_eval_seeds_refuse_bools_floats_and_negatives(bad) -> None:
    with pytest.raises(ValueError, match=r"eval_seeds of 'x' must be non-negative integers"):
        Scenario("x", "v0", "d", {}, eval_seeds=(1, bad))


def test_load_scenarios_reads_sequences_as_tuples_and_defaults_the_rest() -> None:
    text = "a: {version: v1, description: d, env_kwargs: {initial_position_offset_m: [0.1, 0.2]}}"
    scenario = load_scenarios(text)["a"]
    assert scenario.key == "a-v1" and scenario.episode_steps == 400
    assert scenario.env_kwargs["initial_position_offset_m"] == (0.1, 0.2)
    assert scenario.eval_seeds == (1000, 1001, 1002, 1003, 1004)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("- a\n- b\n", "must map scenario names to their fields"),
        ("a: 3\n", "scenario 'a' must be a mapping of its fields"),
        ("a:\n  version: v0\n  description: d\n  env_kwargs: {}\n  episode_step: 9\n",
         "scenario 'a': unknown field\\(s\\) episode_step; valid fields: description"),
        ("a:\n  version: v0\n  description: d\n  env_kwargs: {pose_noise_std_m: -1.0}\n",
         "pose_noise_std_m"),
    ],
)  # fmt: skip
def test_load_scenarios_names_what_is_wrong(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        load_scenarios(text)


def test_kwargs_are_a_copy_and_overrides_apply() -> None:
    s = get_scenario("figure_eight_fast")
    kw = s.kwargs(priority="heading")
    kw["trajectory_kwargs"]["amplitude_m"] = 99.0
    assert s.kwargs()["trajectory_kwargs"]["amplitude_m"] == 0.6
    assert kw["priority"] == "heading" and s.config(priority="heading").priority == "heading"


@pytest.mark.parametrize("priority", ["position", "heading"])
def test_paper_circle_saturates_the_high_priority_feedback_at_the_start(priority: str) -> None:
    # The residual env with a zero action is the classical controller; its safety report gives
    # the scale of each of the four tasks (eqs. 30-33 / 36-39) at the first step.
    s = get_scenario("paper_circle")
    env = s.make_env("OmniTrackResidual-v0", priority=priority)
    for seed in s.eval_seeds:
        env.reset(seed=seed)
        _, _, _, _, info = env.step(np.zeros(3, dtype=np.float32))
        names = list(info["safety"]["task_names"])
        scales = np.asarray(info["safety"]["scales"])
        fb = "position_fb" if priority == "position" else "heading_fb"
        assert scales[names.index(fb)] < 1.0
        assert info["safety"]["intervened"]
    assert s.config().wheel_speed_limit_rad_s == 8.7
    assert s.config().initial_position_offset_m == (1.5, 1.5)


def test_paper_circle_has_constant_heading_and_unit_circle() -> None:
    cfg = get_scenario("paper_circle").config()
    traj = cfg.make_trajectory()
    ref = traj.sample_many(np.linspace(0.0, 30.0, 301))
    np.testing.assert_allclose(ref.heading_rate, 0.0)
    np.testing.assert_allclose(np.hypot(ref.position[:, 0], ref.position[:, 1]), 1.0)


def test_figure_eight_fast_uses_90_percent_of_the_feasibility_bound() -> None:
    robot = OmniRobot.paper()
    cfg = get_scenario("figure_eight_fast").config()
    traj = FigureEight(**cfg.trajectory_kwargs)
    lap = 2.0 * math.pi / cfg.trajectory_kwargs["angular_speed_rad_s"]
    report = traj.feasibility(robot, lap, dt_s=0.001)
    assert report.feasible
    assert report.peak_position_ff_rad_s / report.half_limit_rad_s == pytest.approx(0.9, abs=0.005)
    assert get_scenario("figure_eight_fast").episode_steps * 0.05 >= lap  # one full lap


@pytest.mark.parametrize(
    ("name", "robot_name"),
    [("figure_eight_fast", "paper3"), ("mecanum_figure_eight", "mecanum4")],
)
def test_fast_figure_eights_use_90_percent_of_their_robots_feasibility_bound(
    name: str, robot_name: str
) -> None:
    cfg = get_scenario(name).config()
    assert cfg.robot_design().name == robot_name
    speed = cfg.trajectory_kwargs["angular_speed_rad_s"]
    lap = 2.0 * math.pi / speed
    report = FigureEight(**cfg.trajectory_kwargs).feasibility(cfg.true_robot(), lap, dt_s=0.001)
    assert report.peak_position_ff_rad_s / report.half_limit_rad_s == pytest.approx(0.9, abs=0.005)
    assert get_scenario(name).episode_steps * 0.05 >= lap


def test_robot_scenarios_run_on_their_robots() -> None:
    low = get_scenario("mecanum_low_grip")
    assert low.config().true_robot().n_wheels == 4
    assert dict(low.make_env().unwrapped.physics_params.__dict__)["friction_coefficient"] == 0.3
    assert get_scenario("omni4_heading_error").config().robot_design().name == "omni4"


def test_heading_error_starts_far_off_in_heading() -> None:
    s = get_scenario("heading_error")
    env = s.make_env("OmniTrack-v0")
    for seed in s.eval_seeds:
        _, info = env.reset(seed=seed)
        assert 2.5 <= abs(info["e_heading"]) <= 3.0 + 1e-9


def test_calibration_mismatch_gives_the_controller_a_wrong_model() -> None:
    cfg = get_scenario("calibration_mismatch").config()
    true, model = cfg.true_robot(), cfg.model_robot()
    np.testing.assert_allclose(model.wheel_radii / true.wheel_radii, 1.04)
    np.testing.assert_allclose(model.wheel_positions, 0.96 * true.wheel_positions, atol=1e-15)


def test_sensor_noise_uses_the_papers_laser_figures() -> None:
    cfg = get_scenario("sensor_noise").config()
    assert (cfg.pose_noise_std_m, cfg.pose_noise_bias_m) == (0.005, 0.015)
    assert 0.0 < cfg.heading_noise_std_rad <= 0.02


def test_random_curve_is_fixed_by_the_seed() -> None:
    s = get_scenario("random_curve")
    env = s.make_env("OmniTrack-v0")

    def path(seed: int) -> np.ndarray:
        env.reset(seed=seed)
        return np.array(env.unwrapped.scene()["ref_path"])

    a, b = path(s.eval_seeds[0]), path(s.eval_seeds[1])
    np.testing.assert_array_equal(a, path(s.eval_seeds[0]))
    assert not np.allclose(a, b)
    assert "seed" not in s.env_kwargs.get("trajectory_kwargs", {})


def test_make_env_applies_overrides_and_the_episode_length() -> None:
    s = get_scenario("sensor_noise")
    env = s.make_env("OmniTrackSafe-v0", strategy="margin")
    assert env.unwrapped.config.strategy == "margin"
    assert env.unwrapped.config.episode_steps == s.episode_steps
    with pytest.raises(ValueError, match="'stratgy'"):
        s.make_env("OmniTrack-v0", stratgy="paper")


def test_scenario_table_lists_every_scenario() -> None:
    table = scenario_table()
    lines = table.splitlines()
    assert lines[0].startswith("| scenario |") and lines[1].startswith("|---")
    assert len(lines) == 2 + len(SCENARIOS)
    for s in SCENARIOS.values():
        assert f"`{s.key}`" in table
    n_cols = lines[0].count("|")
    assert all(line.count("|") == n_cols for line in lines)


def test_scenario_table_gives_each_scenarios_evaluation_seeds() -> None:
    rows = scenario_table().splitlines()[2:]
    assert "| 1000-1004 |" in rows[list(SCENARIOS).index("paper_circle")]
    for s, row in zip(SCENARIOS.values(), rows, strict=True):
        text = row.split("|")[3].strip()
        if "-" in text:
            first, last = map(int, text.split("-"))
            seeds = tuple(range(first, last + 1))
        else:
            seeds = tuple(int(x) for x in text.split(", "))
        assert seeds == s.eval_seeds, s.key


def test_scenarios_and_metrics_modules_import_neither_gymnasium_nor_pymunk_at_top_level() -> None:
    root = Path(omni_gym.__file__).parent / "benchmark"
    for mod in ("metrics.py", "scenarios.py", "evaluation.py"):
        tree = ast.parse((root / mod).read_text())
        top = [n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)]
        names = [a.name for n in top if isinstance(n, ast.Import) for a in n.names]
        names += [n.module or "" for n in top if isinstance(n, ast.ImportFrom)]
        assert not any(n.split(".")[0] in ("gymnasium", "pymunk") for n in names), (mod, names)


def test_heading_error_rotates_its_heading_at_half_a_radian_per_second() -> None:
    # As its description says: the rotating-heading circle's default rate.
    ref = get_scenario("heading_error").config().make_trajectory().sample_many([0.0, 10.0])
    np.testing.assert_allclose(ref.heading_rate, 0.5)
    assert ref.heading[1] - ref.heading[0] == pytest.approx(5.0)
