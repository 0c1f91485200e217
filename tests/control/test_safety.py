import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from saturation_reference import reference

import omni_gym  # noqa: F401
from omni_gym.control.safety import SafetyLayer
from omni_gym.control.saturation import STRATEGIES, Task, saturate
from omni_gym.envs.wheel_box import full_boxes, wheel_box
from omni_gym.envs.wrappers import SafetyWrapper
from omni_gym.model.catalog import robot_design
from omni_gym.model.robot import OmniRobot

ROBOT = OmniRobot.paper()
LIMIT = ROBOT.wheel_speed_limit_rad_s
twists = st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=3, max_size=3)


@settings(max_examples=200, deadline=None)
@given(
    cmd=twists,
    ff=twists,
    strategy=st.sampled_from(STRATEGIES),
    prio=st.sampled_from(["position", "heading"]),
)
def test_certified_command_never_exceeds_the_limit(cmd, ff, strategy, prio) -> None:
    q, report = SafetyLayer(ROBOT, prio, strategy).certify(cmd, ff)
    assert np.max(np.abs(q)) <= LIMIT * (1 + 1e-9)
    assert report.scales.shape == (4,)


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_a_command_that_fits_passes_unchanged(strategy: str) -> None:
    layer = SafetyLayer(ROBOT, "position", strategy)  # type: ignore[arg-type]
    cmd = np.array([0.1, -0.05, 0.3])
    q, report = layer.certify(cmd, feedforward=[0.05, 0.0, 0.1])
    np.testing.assert_allclose(q, ROBOT.inverse_kinematics(cmd), atol=1e-12)
    assert not report.intervened and report.correction_rad_s < 1e-9


def _twist_tasks(cmd: np.ndarray, ff: np.ndarray) -> list[np.ndarray]:
    """The layer's four tasks, position first (module docstring)."""
    return [
        ROBOT.J_lv_pinv @ ff[:2],
        ROBOT.J_lv_pinv @ (cmd[:2] - ff[:2]),
        ROBOT.J_w_pinv[:, 0] * ff[2],
        ROBOT.J_w_pinv[:, 0] * (cmd[2] - ff[2]),
    ]


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_when_a_fitting_command_passes_unchanged(strategy: str) -> None:
    """clip/uniform/sns: whenever the wheels fit; paper: whenever the tasks' ∞-norms fit."""
    layer = SafetyLayer(ROBOT, "position", strategy)  # type: ignore[arg-type]
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(3000):
        cmd = rng.uniform(-1.0, 1.0, 3) * (0.45, 0.45, 2.0)
        ff = rng.uniform(-1.0, 1.0, 3) * (0.2, 0.2, 0.5)
        wheels = ROBOT.inverse_kinematics(cmd)
        if strategy in ("clip", "uniform", "sns"):
            fits = np.max(np.abs(wheels)) <= LIMIT
        elif strategy == "paper":
            fits = sum(np.max(np.abs(t)) for t in _twist_tasks(cmd, ff)) <= LIMIT
        else:  # margin: each task inside the per-wheel margins the earlier ones leave
            total, fits = np.zeros(3), True
            for t in _twist_tasks(cmd, ff):
                total = total + t
                fits = fits and bool(np.max(np.abs(total)) <= LIMIT)
        if not fits:
            continue
        checked += 1
        q, report = layer.certify(cmd, feedforward=ff)
        np.testing.assert_allclose(q, wheels, atol=1e-9)
        assert np.all(report.scales == 1.0)
    assert checked > 100


def test_paper_can_scale_a_command_whose_wheels_fit() -> None:
    """The example of the module docstring: eq. (6) budgets by ∞-norms, not by the sum."""
    cmd = np.array([0.289, 0.205, 0.719])
    assert np.max(np.abs(ROBOT.inverse_kinematics(cmd))) < LIMIT
    _, report = SafetyLayer(ROBOT, "position", "paper").certify(cmd)
    assert report.intervened and report.scales[-1] == pytest.approx(0.5718, abs=1e-4)
    _, report_sns = SafetyLayer(ROBOT, "position", "sns").certify(cmd)
    assert not report_sns.intervened


@pytest.mark.parametrize("strategy", ["paper", "margin", "sns"])
def test_lower_priority_heading_never_corrupts_the_position_task(strategy: str) -> None:
    """A huge rotation demand must not change the realised linear velocity (eq. 13)."""
    layer = SafetyLayer(ROBOT, "position", strategy)  # type: ignore[arg-type]
    cmd = np.array([0.3, 0.1, 50.0])  # the translation fits, the rotation cannot
    q, report = layer.certify(cmd)
    twist = ROBOT.forward_kinematics(q)
    np.testing.assert_allclose(twist[:2], cmd[:2], atol=1e-9)
    assert report.intervened
    clip_twist = ROBOT.forward_kinematics(SafetyLayer(ROBOT, "position", "clip").certify(cmd)[0])
    assert np.linalg.norm(clip_twist[:2] - cmd[:2]) > 0.05  # clip bends the translation


def test_heading_priority_protects_the_rotation() -> None:
    layer = SafetyLayer(ROBOT, "heading", "paper")
    cmd = np.array([3.0, -2.0, 1.0])
    q, _ = layer.certify(cmd)
    assert ROBOT.forward_kinematics(q)[2] == pytest.approx(1.0)


def test_feedforward_keeps_priority_over_the_correction() -> None:
    layer = SafetyLayer(ROBOT, "position", "paper")
    ff = np.array([0.2, 0.0, 0.0])
    _q, report = layer.certify([3.0, 0.0, 0.0], ff)
    assert report.task_names[:2] == ("position_ff", "position_cmd")
    assert report.scales[0] == 1.0 and report.scales[1] < 1.0


def test_bad_commands_raise() -> None:
    layer = SafetyLayer(ROBOT)
    with pytest.raises(ValueError, match="must be finite"):
        layer.certify([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="shape"):
        layer.certify([0.0, 0.0])
    with pytest.raises(ValueError, match="commands must be an array of real numbers, got dtype"):
        layer.certify_batch([["1", "0", "0"]], np.zeros((1, 3)))
    with pytest.raises(ValueError, match="unknown strategy"):
        SafetyLayer(ROBOT, strategy="magic")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"robot must be an OmniRobot .* got str"):
        SafetyLayer("paper3")  # type: ignore[arg-type]


def test_wrapper_makes_the_plain_env_safe() -> None:
    env = SafetyWrapper(gym.make("OmniTrack-v0"), strategy="margin")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(300):
        _, _, term, trunc, info = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        assert np.max(np.abs(info["wheel_cmd"])) <= LIMIT * (1 + 1e-12)
        assert not info["clipped"] and "safety" in info
        if term or trunc:
            env.reset()


def test_wrapper_refuses_foreign_envs() -> None:
    with pytest.raises(TypeError, match="OmniTrack env"):
        SafetyWrapper(gym.make("Pendulum-v1"))


def _expected_report(rows: list[list[float]], qdot: list[float]) -> tuple[list[float], float, bool]:
    """Raw command (Python's ``sum`` of each wheel), correction and intervention, by hand."""
    raw = [sum(col) for col in zip(*rows, strict=True)]
    gap = max(abs(a - b) for a, b in zip(qdot, raw, strict=True))
    return raw, gap, gap > 1e-12 * LIMIT


@pytest.mark.parametrize("strategy", ["paper", "margin", "uniform", "clip"])
def test_certify_contributions_equals_the_reference_and_pythons_sum(strategy: str) -> None:
    layer = SafetyLayer(ROBOT, "position", strategy)  # type: ignore[arg-type]
    rng = np.random.default_rng(21)
    names = ("a", "b", "c", "d", "e")
    for k in range(1500):
        q = rng.normal(0.0, 4.0, (5, 3)) * rng.choice([0.001, 1.0, 10.0], (5, 1))
        if k % 10 == 0:
            q[rng.integers(5)] = 0.0
        qdot, report = layer.certify_contributions(names, q)
        expected, scales = reference(q.tolist(), LIMIT, strategy)
        raw, gap, intervened = _expected_report(q.tolist(), expected)
        assert qdot.tolist() == expected and report.scales.tolist() == scales
        assert report.raw_wheel_cmd.tolist() == raw and report.wheel_cmd.tolist() == expected
        assert report.correction_rad_s == gap and report.intervened == intervened
        assert report.task_names == names
    rows = zip(names, q, strict=True)
    tasks = [Task(ROBOT.J, ROBOT.J @ row, name, ROBOT.IK) for name, row in rows]
    qdot_with_tasks, _ = layer.certify_contributions(names, q, tasks)  # only sns uses them
    assert qdot_with_tasks.tolist() == qdot.tolist()
    for bad, match in (
        (np.ones((2, 3, 1)), "2-D"),
        (np.full((2, 3), np.nan), r"qdots\[0\] has NaN"),
    ):
        with pytest.raises(ValueError, match=match):
            layer.certify_contributions(("a", "b"), bad)


def _heading_first_rows(cmd: list[float], ff: list[float]) -> list[list[float]]:
    """The layer's four tasks by the module docstring's formulas, heading first."""
    fx, fy, fw = ff
    cx, cy, cw = cmd[0] - fx, cmd[1] - fy, cmd[2] - fw
    plv, pw = ROBOT.J_lv_pinv.tolist(), ROBOT.J_w_pinv[:, 0].tolist()
    return [
        [p * fw for p in pw],  # heading_ff = J_w⁺ φ̇_d
        [p * cw for p in pw],  # heading_cmd = J_w⁺ (ω_cmd − φ̇_d)
        [a * fx + b * fy for a, b in plv],  # position_ff = J_lv⁺ ᴮṙ_d
        [a * cx + b * cy for a, b in plv],  # position_cmd = J_lv⁺ (v_cmd − ᴮṙ_d)
    ]


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_heading_first_certificate_equals_the_reference(strategy: str) -> None:
    """Every strategy, heading first: tasks, command, scales and report as computed by hand.

    Where the two heading tasks fit by their ∞-norms, the prioritizing strategies execute them
    in full, whatever the translation asks (eqs. 36-39).
    """
    layer = SafetyLayer(ROBOT, "heading", strategy)  # type: ignore[arg-type]
    assert layer.task_names == ("heading_ff", "heading_cmd", "position_ff", "position_cmd")
    rng = np.random.default_rng(36)
    protected = 0
    for _ in range(60 if strategy == "sns" else 400):
        cmd = (rng.normal(0.0, 1.5, 3) * rng.choice([0.01, 1.0, 30.0])).tolist()
        ff = rng.normal(0.0, 0.5, 3).tolist()
        qdot, report = layer.certify(cmd, ff)
        rows = _heading_first_rows(cmd, ff)
        assert layer.twist_contributions(cmd, ff).tolist() == rows
        if strategy == "sns":
            r = ROBOT
            tasks = [
                Task(r.J_w, [ff[2]], "heading_ff", r.J_w_pinv),
                Task(r.J_w, [cmd[2] - ff[2]], "heading_cmd", r.J_w_pinv),
                Task(r.J_lv, ff[:2], "position_ff", r.J_lv_pinv),
                Task(r.J_lv, [cmd[0] - ff[0], cmd[1] - ff[1]], "position_cmd", r.J_lv_pinv),
            ]
            result = saturate(tasks, LIMIT, "sns")
            expected, scales = result.qdot.tolist(), result.scales.tolist()
        else:
            expected, scales = reference(rows, LIMIT, strategy)
        raw, gap, intervened = _expected_report(rows, expected)
        assert qdot.tolist() == expected and report.scales.tolist() == scales
        assert report.raw_wheel_cmd.tolist() == raw
        assert report.correction_rad_s == gap and report.intervened == intervened
        heading_fits = max(map(abs, rows[0])) + max(map(abs, rows[1])) <= LIMIT
        if strategy in ("paper", "margin", "sns") and heading_fits:
            protected += 1
            assert report.scales[:2].tolist() == [1.0, 1.0]
            assert ROBOT.forward_kinematics(qdot)[2] == pytest.approx(cmd[2], abs=1e-9)
    assert protected > 20 or strategy in ("clip", "uniform")


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_extra_tasks_rank_below_the_four_twist_tasks(strategy: str) -> None:
    """``certify(extra=...)`` is ``certify_contributions`` of the twist tasks and the extra."""
    layer = SafetyLayer(ROBOT, "position", strategy)  # type: ignore[arg-type]
    cmd, ff, residual = [0.4, -0.3, 2.0], [0.1, 0.05, 0.3], np.array([1.0, -0.5, 4.0])
    extra_task = Task(ROBOT.J, residual, "residual", ROBOT.IK)
    extra = [("residual", ROBOT.IK @ residual, extra_task)]
    qdot, report = layer.certify(cmd, ff, extra)
    rows = np.vstack([layer.twist_contributions(cmd, ff), ROBOT.IK @ residual])
    tasks = [
        Task(ROBOT.J_lv, ff[:2], "position_ff", ROBOT.J_lv_pinv),
        Task(ROBOT.J_lv, [cmd[0] - ff[0], cmd[1] - ff[1]], "position_cmd", ROBOT.J_lv_pinv),
        Task(ROBOT.J_w, [ff[2]], "heading_ff", ROBOT.J_w_pinv),
        Task(ROBOT.J_w, [cmd[2] - ff[2]], "heading_cmd", ROBOT.J_w_pinv),
        extra_task,
    ]
    names = (*layer.task_names, "residual")
    expected, expected_report = layer.certify_contributions(names, rows, tasks)
    assert report.task_names == names and qdot.tolist() == expected.tolist()
    assert report.scales.tolist() == expected_report.scales.tolist()
    assert report.raw_wheel_cmd.tolist() == expected_report.raw_wheel_cmd.tolist()
    with pytest.raises(ValueError, match=r"extra contributions must have shape \(1, 3\)"):
        layer.certify(cmd, ff, [("residual", np.zeros(4), extra_task)])
    if strategy == "sns":
        with pytest.raises(ValueError, match="needs a Task"):
            layer.certify(cmd, ff, [("residual", ROBOT.IK @ residual, None)])


@pytest.mark.parametrize("method", ["certify", "twist_contributions"])
def test_a_bad_twist_is_refused_naming_the_command_or_the_feedforward(method: str) -> None:
    layer = SafetyLayer(ROBOT, "heading", "paper")
    call = getattr(layer, method)
    good, nan = [0.1, 0.0, 0.2], [0.1, float("nan"), 0.2]
    with pytest.raises(ValueError, match=r"^command must be finite \(no NaN or inf\)"):
        call(nan, good)
    with pytest.raises(ValueError, match=r"^feedforward must be finite \(no NaN or inf\)"):
        call(good, nan)
    with pytest.raises(ValueError, match=r"^feedforward must have shape \(3,\), got shape \(2,\)"):
        call(good, [0.0, 0.0])


def test_batched_twist_split_equals_the_formulas_row_by_row() -> None:
    layer = SafetyLayer(ROBOT, "heading", "paper")
    rng = np.random.default_rng(5)
    cmd, ff = rng.normal(0.0, 2.0, (50, 3)), rng.normal(0.0, 0.5, (50, 3))
    q = layer.twist_contributions_batch(cmd, ff.T.copy().T)  # any memory layout
    assert q.shape == (50, 4, 3)
    for b in range(50):
        assert q[b].tolist() == _heading_first_rows(cmd[b].tolist(), ff[b].tolist())
    with pytest.raises(ValueError, match=r"must both have shape \(B, 3\)"):
        layer.twist_contributions_batch(cmd, ff[:, :2])
    with pytest.raises(ValueError, match="feedforwards has NaN"):
        layer.twist_contributions_batch(cmd, np.full((50, 3), np.nan))


@pytest.mark.parametrize("strategy", ["clip", "uniform", "paper", "margin"])
@pytest.mark.parametrize("robot", ["paper3", "mecanum4"])
def test_certify_stacks_certifies_each_row_as_certify_contributions_does(
    strategy: str, robot: str
) -> None:
    """A batch through ``certify_stacks`` gives each row what ``certify_contributions`` gives
    it alone, bit for bit: in its box, or velocity-only where ``full`` says so."""
    model = robot_design(robot).robot
    layer = SafetyLayer(model, "heading", strategy)  # type: ignore[arg-type]
    rng = np.random.default_rng(7)
    n, limit = model.n_wheels, model.wheel_speed_limit_rad_s
    twists = rng.normal(0.0, 0.6, (6, 5, 3)) * np.array([1.0, 1.0, 4.0])
    q = np.einsum("ij,btj->bti", model.IK, twists)
    box = wheel_box(rng.uniform(-1.2 * limit, 1.2 * limit, (6, n)), np.full(n, 2.0), limit)
    box[::3, 1], box[::3, 2] = -limit, limit  # rows 0 and 3: the whole ±q̇_max
    full = full_boxes(box, limit)
    assert full.tolist() == [True, False, False, True, False, False]
    qdot, scales, raw, correction, intervened = layer.certify_stacks(q, box, full=full)
    names = (*layer.task_names, "residual")
    for b in range(6):
        bounds = {} if full[b] else {"bounds": (box[b, 1], box[b, 2]), "current": box[b, 0]}
        want, report = layer.certify_contributions(names, q[b], **bounds)
        assert qdot[b].tobytes() == want.tobytes()
        assert scales[b].tobytes() == report.scales.tobytes()
        assert raw[b].tobytes() == report.raw_wheel_cmd.tobytes()
        assert correction[b] == report.correction_rad_s and intervened[b] == report.intervened
        assert np.all(box[b, 1] <= qdot[b]) and np.all(qdot[b] <= box[b, 2])


def test_certify_stacks_refuses_sns_and_names_a_bad_row() -> None:
    """``sns`` has no batched certificate; a non-finite contribution is named by its flat row."""
    q = np.zeros((2, 4, 3))
    with pytest.raises(ValueError, match="certify_stacks is for the scaling strategies"):
        SafetyLayer(ROBOT, "position", "sns").certify_stacks(q)
    q[1, 2, 0] = np.inf
    with pytest.raises(ValueError, match=r"qdots\[6\] has an infinite value"):
        SafetyLayer(ROBOT, "position", "paper").certify_stacks(q)
    with pytest.raises(
        ValueError, match=r"q must be non-empty stacks \(B, T, 3\), got shape \(4, 3\)"
    ):
        SafetyLayer(ROBOT, "position", "paper").certify_stacks(np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"q must be an array of real numbers, got dtype bool"):
        SafetyLayer(ROBOT, "position", "paper").certify_stacks(np.zeros((1, 4, 3), dtype=bool))


BOX = np.array([[[0.0, 0.0, 0.0], [-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]])  # r, lo, hi


@pytest.mark.parametrize(
    ("q", "box", "kwargs", "match"),
    [
        (
            np.ones((1, 4, 5)),
            None,
            {},
            r"q must be non-empty stacks \(B, T, 3\), got shape \(1, 4, 5\)",
        ),
        (np.ones((3, 4, 3)), BOX, {}, r"box must have shape \(3, 3, 3\), got \(1, 3, 3\)"),
        (np.ones((1, 4, 3)), BOX[:, [0, 2, 1]], {}, r"lo > hi: lo=1\.0, hi=-1\.0"),
        (np.ones((1, 4, 3)), BOX * 20.0, {}, r"got lo < -qdot_max: lo=-20\.0"),
        (np.ones((1, 1, 3)), BOX, {}, r"moving stacks must begin with the layer's four tasks"),
        (
            np.ones((1, 4, 3)),
            BOX,
            {"full": [1]},
            r"full must be a bool array of shape \(1,\), got int64",
        ),
        (np.ones((1, 4, 3)), BOX, {"full": np.ones(2, bool)}, r"shape \(1,\), got bool \(2,\)"),
    ],
)
def test_certify_stacks_refuses_stacks_and_boxes_of_the_wrong_form(
    q: np.ndarray, box: np.ndarray | None, kwargs: dict, match: str
) -> None:
    """The compiled kernels do not check bounds: the layer checks every shape and box first."""
    with pytest.raises(ValueError, match=match):
        SafetyLayer(ROBOT, "position", "paper").certify_stacks(q, box, **kwargs)


def test_certify_contributions_refuses_rows_and_wheels_that_do_not_match() -> None:
    layer = SafetyLayer(ROBOT, "position", "paper")
    with pytest.raises(ValueError, match=r"one column per wheel, \(4, 3\), got \(4, 5\)"):
        layer.certify_contributions(["a", "b", "c", "d"], np.ones((4, 5)))
    with pytest.raises(
        ValueError, match=r"one row per name and one column per wheel, \(2, 3\), got \(4, 3\)"
    ):
        layer.certify_contributions(["a", "b"], np.ones((4, 3)))


def test_a_change_from_the_current_speeds_that_overflows_is_named() -> None:
    """Finite contributions whose change from ``r`` overflows float64 (a limit of 1e308)."""
    layer = SafetyLayer(ROBOT.with_limit(1e308), "position", "paper")
    q = np.zeros((4, 3))
    q[0] = 1.5e308  # task 0 carries r's translation, -1e308 at wheel 0: 1.5e308 + 1e308 = inf
    with pytest.raises(ValueError, match=r"the tasks' changes from current\[0\] has an infinite"):
        layer.certify_contributions(
            [*layer.task_names], q, bounds=(np.full(3, -1e308), np.full(3, 1e308)),
            current=np.array([-1e308, 1e308, 0.0]),
        )  # fmt: skip


@pytest.mark.parametrize("strategy", ["paper", "sns"])
def test_every_strategy_refuses_non_finite_extras_and_tasks_that_do_not_match(
    strategy: str,
) -> None:
    layer = SafetyLayer(ROBOT, "position", strategy)  # type: ignore[arg-type]
    task = Task([[1.0, 0.0, 0.0]], 1.0, "a")
    with pytest.raises(ValueError, match=r"extra contributions\[0\] has NaN"):
        layer.certify([1.0, 0.0, 0.0], extra=[("e", np.array([np.nan, 0.0, 0.0]), task)])
    for tasks, match in (
        ([task], r"tasks must be one Task per name \(2\), got 1"),
        (
            [task, Task([[1.0, 0.0, 0.0, 0.0]], 1.0)],
            r"tasks\[1\] must be a Task on the robot's 3 wheels, got 4 joints",
        ),
        ([task, 5], r"tasks\[1\] must be a Task on the robot's 3 wheels, got int"),
    ):
        with pytest.raises(ValueError, match=match):
            layer.certify_contributions(["a", "b"], np.ones((2, 3)), tasks)
