"""omni_gym.control.saturation: sigma (eqs. 3-4), the cascade (eqs. 5-8), the other strategies."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from saturation_reference import margin, paper, reference
from stack_strategies import (
    Budget,
    budgets,
    controller_tasks,
    inf_norm,
    property_of,
    stacks,
    task_stacks,
    values,
)

from omni_gym.control.saturation import (
    STRATEGIES,
    Strategy,
    Task,
    saturate,
    saturate_batch,
    saturate_contributions,
    sigma,
)
from omni_gym.model.robot import OmniRobot

CONTRIBUTION_STRATEGIES: tuple[Strategy, ...] = ("clip", "uniform", "paper", "margin")
SCALING_STRATEGIES: tuple[Strategy, ...] = ("uniform", "paper", "margin")

# ---------------------------------------------------------------------------------------------
# sigma, eqs. (3)-(4)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("x", "c", "expected"),
    [
        (0.5, 1.0, 1.0),  # 0 < |x| < c
        (-0.5, 1.0, 1.0),
        (2.0, 1.0, 0.5),  # |x| >= c: c/|x|
        (-4.0, 1.0, 0.25),
        (1.0, 1.0, 1.0),  # boundary |x| = c: c/|x| = 1
        (-3.0, 3.0, 1.0),
        (0.0, 1.0, 0.0),  # x = 0
        (0.0, 0.0, 0.0),
        (5.0, 0.0, 0.0),  # eq. (4)
        (1e300, 1e-300, 0.0),  # underflows to 0, not NaN
    ],
)
def test_sigma_matches_eq3(x: float, c: float, expected: float) -> None:
    assert sigma(x, c) == expected


@property_of(st.floats(allow_nan=False, allow_infinity=False))
def test_sigma_zero_capacity_gives_zero_eq4(x: float) -> None:
    assert sigma(x, 0.0) == 0.0


@property_of(st.floats(0.0, 1e300))
def test_sigma_of_zero_is_zero(c: float) -> None:
    assert sigma(0.0, c) == 0.0


@property_of(st.floats(-1e300, 1e300), st.floats(0.0, 1e300))
def test_sigma_clips_x_to_capacity(x: float, c: float) -> None:
    s = sigma(x, c)
    assert 0.0 <= s <= 1.0
    assert abs(x) * s <= c * (1 + 1e-15) + abs(x) * 5e-324  # a subnormal s rounds coarsely
    if 0.0 < abs(x) <= c:
        assert s == 1.0


@pytest.mark.parametrize(
    ("x", "c", "match"),
    [(1.0, -1.0, "non-negative capacity"), (math.nan, 1.0, "finite"), (1.0, math.inf, "finite")],
)
def test_sigma_rejects_bad_arguments(x: float, c: float, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        sigma(x, c)


# ---------------------------------------------------------------------------------------------
# Properties of the contribution strategies
# ---------------------------------------------------------------------------------------------


@property_of(stacks(), budgets())
def test_every_strategy_obeys_eq8_and_stays_finite(q: np.ndarray, budget: Budget) -> None:
    qmax, c1, c = budget
    for strategy in CONTRIBUTION_STRATEGIES:
        res = saturate_contributions(q, qmax, strategy, c1=c1)
        assert res.strategy == strategy
        assert res.qdot.shape == (q.shape[1],)
        assert res.scales.shape == (q.shape[0],)
        assert np.isfinite(res.qdot).all() and np.isfinite(res.scales).all()
        assert inf_norm(res.qdot) <= c <= qmax  # eq. (8); clip obeys it too (it clips to c1)
        assert ((res.scales >= 0.0) & (res.scales <= 1.0)).all()
        if res.capacities is not None:
            assert np.isfinite(res.capacities).all()


@property_of(stacks(), budgets())
def test_paper_capacities_never_increase_and_zero_propagates(q: np.ndarray, budget: Budget) -> None:
    qmax, c1, c = budget
    res = saturate_contributions(q, qmax, "paper", c1=c1)
    caps = res.capacities
    assert caps is not None
    assert caps[0] == c
    assert (caps >= 0.0).all()
    assert (np.diff(caps) <= 0.0).all()
    zero = np.flatnonzero(caps == 0.0)
    if zero.size:
        assert (caps[zero[0] :] == 0.0).all()
        norms = np.abs(q).max(axis=1)
        dropped = (np.arange(len(caps)) >= zero[0]) & (norms > 0.0)
        assert (res.scales[dropped] == 0.0).all()


@property_of(stacks(), budgets())
def test_paper_is_the_cascade_of_eqs5_6(q: np.ndarray, budget: Budget) -> None:
    qmax, c1, c1_ = budget
    res = saturate_contributions(q, qmax, "paper", c1=c1)
    assert res.capacities is not None
    c = c1_
    for j, qj in enumerate(q):
        norm = inf_norm(qj)
        assert res.capacities[j] == c
        # Scale sigma(||q_j||, c_j) of eq. (5); a zero task is reported fully executed.
        assert res.scales[j] == (1.0 if norm == 0.0 else sigma(norm, c))
        c = c - min(norm, c)  # eq. (6), with an exact 0 after a scaled task
    if inf_norm(q) < 1e290:  # the weighted sum of eq. (5) can be formed without overflow
        # The implementation clamps roundoff to c1.
        expected = np.clip((res.scales[:, None] * q).sum(axis=0), -c1_, c1_)
        scale = float(np.abs(res.scales[:, None] * q).sum())
        assert np.allclose(res.qdot, expected, rtol=1e-12, atol=1e-12 * scale)


@property_of(stacks(), st.floats(1.0, 2.0))
def test_without_saturation_every_strategy_returns_the_plain_sum_eq2(
    q: np.ndarray, slack: float
) -> None:
    norms = np.abs(q).max(axis=1)
    qmax = float(norms.sum()) * slack * (1 + 1e-9)
    if not (0.0 < qmax < 1e307):
        return
    plain = q.sum(axis=0)
    for strategy in CONTRIBUTION_STRATEGIES:
        res = saturate_contributions(q, qmax, strategy)
        assert (res.scales == 1.0).all(), strategy
        assert not res.saturated
        assert np.allclose(res.qdot, plain, rtol=1e-12, atol=1e-15 * qmax), strategy


@property_of(stacks(), budgets(), st.floats(1.0, 10.0))
def test_top_task_is_unscaled_whenever_it_fits_alone(
    q: np.ndarray, budget: Budget, slack: float
) -> None:
    qmax = max(budget[0], min(inf_norm(q[0]) * slack, 1e300))
    for strategy in ("paper", "margin"):
        assert saturate_contributions(q, qmax, strategy).scales[0] == 1.0


@property_of(stacks(), budgets())
def test_margin_never_scales_a_task_more_than_paper(q: np.ndarray, budget: Budget) -> None:
    qmax, c1, _ = budget
    paper = saturate_contributions(q, qmax, "paper", c1=c1)
    margin = saturate_contributions(q, qmax, "margin", c1=c1)
    assert (margin.scales >= paper.scales).all()
    assert paper.capacities is not None and margin.capacities is not None
    assert (margin.capacities >= paper.capacities).all()


@property_of(stacks(), budgets())
def test_margin_gives_each_task_the_largest_scale_its_wheel_margins_allow(
    q: np.ndarray, budget: Budget
) -> None:
    qmax, c1, c = budget
    if not (inf_norm(q) < 1e290 and c > 1e-290):
        return
    res = saturate_contributions(q, qmax, "margin", c1=c1)
    prefix = np.cumsum(res.scales[:, None] * q, axis=0)  # accumulated command after each task
    slack = 1e-9 * c + 1e-12 * float(np.abs(q).sum())
    assert np.allclose(res.qdot, prefix[-1], rtol=0.0, atol=slack)  # a weighted sum, no clipping
    for j, s in enumerate(res.scales):
        assert inf_norm(prefix[j]) <= c + slack
        if s < 1.0:  # some wheel the task pushes on is at its limit: s cannot grow
            pushed = np.sign(q[j]) * prefix[j]
            assert (pushed[q[j] != 0.0] >= c - slack).any()


@property_of(stacks(), budgets())
def test_uniform_scales_every_task_alike_and_keeps_the_direction(
    q: np.ndarray, budget: Budget
) -> None:
    qmax, c1, _ = budget
    res = saturate_contributions(q, qmax, "uniform", c1=c1)
    assert (res.scales == res.scales[0]).all()
    if inf_norm(q) < 1e290:
        plain = q.sum(axis=0)
        scale = float(np.abs(q).sum())
        assert np.allclose(res.qdot, res.scales[0] * plain, rtol=1e-12, atol=1e-12 * scale)


@property_of(stacks(), budgets())
def test_clip_reports_unit_scales_and_clips_the_plain_sum(q: np.ndarray, budget: Budget) -> None:
    qmax, c1, c = budget
    res = saturate_contributions(q, qmax, "clip", c1=c1)
    assert (res.scales == 1.0).all() and res.capacities is None
    if inf_norm(q) < 1e290:
        assert np.allclose(res.qdot, np.clip(q.sum(axis=0), -c, c), rtol=1e-12, atol=0.0)


@st.composite
def batches(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(qdots (B, N, n), qdot_max (B,), c1 (B,) or None)."""
    rows, tasks, n = draw(st.integers(1, 4)), draw(st.integers(1, 5)), draw(st.integers(3, 6))
    q = draw(hnp.arrays(np.float64, (rows, tasks, n), elements=values))
    drawn = [draw(budgets()) for _ in range(rows)]
    qmax = np.array([b.qmax for b in drawn])
    if draw(st.booleans()):
        return q, qmax, None
    return q, qmax, np.array([b.c for b in drawn])


@property_of(stacks(), budgets())
def test_every_strategy_equals_the_readable_reference(q: np.ndarray, budget: Budget) -> None:
    """Command, scales and capacities as the reference computes them, value for value."""
    qmax, c1, c = budget
    stack = q.tolist()
    for strategy in CONTRIBUTION_STRATEGIES:
        qdot, scales = reference(stack, c, strategy)
        res = saturate_contributions(q, qmax, strategy, c1=c1)
        assert res.qdot.tolist() == qdot and res.scales.tolist() == scales, strategy
    for strategy, ref in (("paper", paper), ("margin", margin)):
        caps = saturate_contributions(q, qmax, strategy, c1=c1).capacities
        assert caps is not None and caps.tolist() == ref(stack, c)[2], strategy


@property_of(batches(), st.booleans())
def test_batch_rows_equal_the_readable_reference(
    batch_input: tuple[np.ndarray, np.ndarray, np.ndarray | None], scalar_limit: bool
) -> None:
    q, qmax, c1 = batch_input
    if scalar_limit:
        qmax, c1 = np.full(len(q), qmax[0]), None
    for strategy in CONTRIBUTION_STRATEGIES:
        batch = saturate_batch(q, float(qmax[0]) if scalar_limit else qmax, strategy, c1=c1)
        assert batch.qdot.shape == (len(q), q.shape[2]) and batch.scales.shape == q.shape[:2]
        assert (batch.capacities is None) == (strategy in ("clip", "uniform"))
        for b in range(len(q)):
            c = float(qmax[b]) if c1 is None else float(c1[b])
            qdot, scales = reference(q[b].tolist(), c, strategy)
            assert batch.qdot[b].tolist() == qdot and batch.scales[b].tolist() == scales
            if batch.capacities is not None:
                ref = paper if strategy == "paper" else margin
                assert batch.capacities[b].tolist() == ref(q[b].tolist(), c)[2]


def test_batch_is_vectorized_over_rows() -> None:
    rng = np.random.default_rng(0)
    q = rng.normal(size=(1000, 4, 3)) * 5.0
    res = saturate_batch(q, rng.uniform(1.0, 10.0, size=1000), "margin")
    assert res.qdot.shape == (1000, 3) and res.saturated.shape == (1000,)
    assert saturate_batch(np.zeros((0, 4, 3)), 8.7, "paper").qdot.shape == (0, 3)


# ---------------------------------------------------------------------------------------------
# Concrete examples
# ---------------------------------------------------------------------------------------------


def test_the_cascade_on_hand_computed_numbers() -> None:
    """Eqs. (5)-(6) by hand, c_1 = 2 (every number exact in binary).

    paper: ‖q̇_0‖∞ = 1 ≤ c_0 = 2, s_0 = 1, c_1 = 1; ‖q̇_1‖∞ = 2 > 1, s_1 = 1/2, c_2 = 0; the third
    task is dropped. margin: task 1 may use wheel 0's margin 2 − 0.5 = 1.5, s_1 = 3/4; task 2
    needs 3 on wheel 1, whose margin is 2 + 1 = 3: executed in full. uniform: Σ = (2.5, 2, −0.75),
    s = 2/2.5. clip: Σ clipped to ±2.
    """
    q = [[0.5, -1.0, 0.25], [2.0, 0.0, -1.0], [0.0, 3.0, 0.0]]
    res = saturate_contributions(q, 4.0, "paper", c1=2.0)
    assert res.scales.tolist() == [1.0, 0.5, 0.0]
    assert res.capacities is not None and res.capacities.tolist() == [2.0, 1.0, 0.0]
    assert res.qdot.tolist() == [1.5, -1.0, -0.25]
    res = saturate_contributions(q, 4.0, "margin", c1=2.0)
    assert res.scales.tolist() == [1.0, 0.75, 1.0]
    assert res.capacities is not None and res.capacities.tolist() == [2.0, 1.0, 0.0]
    assert res.qdot.tolist() == [2.0, 2.0, -0.5]
    res = saturate_contributions(q, 4.0, "uniform", c1=2.0)
    assert res.scales.tolist() == [0.8] * 3
    np.testing.assert_allclose(res.qdot, [2.0, 1.6, -0.6], rtol=1e-15)
    res = saturate_contributions(q, 4.0, "clip", c1=2.0)
    assert res.scales.tolist() == [1.0] * 3 and res.qdot.tolist() == [2.0, 2.0, -0.75]


def test_paper_drops_a_lower_task_that_margin_partly_executes() -> None:
    # Task 0 saturates wheel 0; wheels 1 and 2 keep all their headroom.
    q = [[2.0, 0.0, 0.0], [-0.5, 2.0, 0.0], [0.0, 0.0, 0.5]]
    paper = saturate_contributions(q, 1.0, "paper")
    assert paper.scales.tolist() == [0.5, 0.0, 0.0]
    assert paper.capacities is not None and paper.capacities.tolist() == [1.0, 0.0, 0.0]
    assert paper.qdot.tolist() == [1.0, 0.0, 0.0]
    margin = saturate_contributions(q, 1.0, "margin")
    # Wheel 1 limits task 1 to s = 1/2 (wheel 0 moves away from its limit); task 2 fits fully.
    assert margin.scales.tolist() == [0.5, 0.5, 1.0]
    assert np.allclose(margin.qdot, [0.75, 1.0, 0.5])
    assert margin.saturated and paper.saturated


def test_zero_task_is_reported_fully_executed() -> None:
    res = saturate_contributions([[3.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]], 1.0)
    assert res.scales.tolist() == [pytest.approx(1 / 3), 1.0, 0.0]
    assert saturate_contributions([[0.0, 0.0, 0.0]], 1.0).scales.tolist() == [1.0]


def test_clip_corrupts_the_direction_the_others_keep_it() -> None:
    q = [[3.0, 1.0, 0.0]]
    assert saturate_contributions(q, 1.0, "clip").qdot.tolist() == [1.0, 1.0, 0.0]
    for strategy in SCALING_STRATEGIES:
        assert np.allclose(saturate_contributions(q, 1.0, strategy).qdot, [1.0, 1 / 3, 0.0])


@pytest.mark.parametrize("strategy", CONTRIBUTION_STRATEGIES)
@pytest.mark.parametrize(
    ("q", "qmax"),
    [
        ([[1.7e308, -1.7e308, 1.7e308], [1.7e308, -1.7e308, -1.7e308]], 1.7e308),
        ([[1.7e308, -1.7e308, 1.7e308], [1.7e308, 1.7e308, 1e-300]], 5e-324),
        ([[5e-324, -5e-324, 0.0], [1e-310, 0.0, 0.0]], 1e300),
        ([[1e-300, 0.0, 0.0], [0.0, 1e300, 0.0]], 1e-300),
    ],
)
def test_extreme_magnitudes_stay_finite_and_bounded(
    strategy: Strategy, q: list[list[float]], qmax: float
) -> None:
    res = saturate_contributions(q, qmax, strategy)
    assert np.isfinite(res.qdot).all() and np.isfinite(res.scales).all()
    assert inf_norm(res.qdot) <= qmax
    assert res.qdot.tolist() == reference(q, qmax, strategy)[0]
    batch = saturate_batch([q], qmax, strategy)
    np.testing.assert_array_equal(batch.qdot[0], res.qdot)


def test_uniform_keeps_direction_when_the_plain_sum_overflows() -> None:
    q = [[1.5e308, 1.5e308, 0.0], [1.5e308, -1.5e308, 0.0]]
    res = saturate_contributions(q, 1.0, "uniform")
    assert np.allclose(res.qdot, [1.0, 0.0, 0.0])
    assert 0.0 < res.scales[0] < 1e-300


# ---------------------------------------------------------------------------------------------
# Tasks and saturate()
# ---------------------------------------------------------------------------------------------


@pytest.fixture
def robot() -> OmniRobot:
    return OmniRobot.paper()


def test_task_qdot_is_pinv_times_target(robot: OmniRobot) -> None:
    target = np.array([0.3, -0.2])
    with_pinv = Task(robot.J_lv, target, "p", robot.J_lv_pinv)
    without = Task(robot.J_lv, target, "p")
    assert np.allclose(with_pinv.qdot, robot.J_lv_pinv @ target)
    assert np.allclose(without.qdot, with_pinv.qdot)
    assert np.allclose(robot.J_lv @ with_pinv.qdot, target)
    assert Task(robot.J_w, 0.5).target.shape == (1,)


def test_task_keeps_read_only_copies_of_the_callers_arrays(robot: OmniRobot) -> None:
    jac, target, pinv = np.array([[1.0, 0.0, 0.0]]), np.array([2.0]), np.array([[1.0], [0], [0]])
    given, computed = Task(jac, target, "given", pinv), Task(jac, target, "computed")
    jac[0, 0], target[0], pinv[0, 0] = 5.0, math.nan, 7.0  # a loop reusing its buffers
    for task in (given, computed):
        assert task.jacobian.tolist() == [[1.0, 0.0, 0.0]] and task.qdot.tolist() == [2.0, 0, 0]
        for arr in (task.jacobian, task.target, task.pinv):
            with pytest.raises(ValueError, match="read-only"):
                arr[0] = 0.0
    assert jac.flags.writeable and target.flags.writeable  # the caller's arrays stay theirs
    shared = Task(robot.J_lv, [0.1, 0.2], "p", robot.J_lv_pinv)  # read-only: not copied
    assert shared.jacobian is robot.J_lv and shared.jacobian_pinv is robot.J_lv_pinv
    view = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0].T[:2]
    assert Task(view, [1.0, 2.0]).jacobian.strides == view.strides  # matmul rounds by layout


def test_tasks_built_from_one_reused_buffer_equal_fresh_ones(robot: OmniRobot) -> None:
    def build(reuse: bool) -> list[Task]:
        buf, tasks = np.empty((1, 3)), []
        for row, target in ((robot.J_w[0], 3.0), (robot.J_lv[0], 1.0)):
            buf[0] = row
            tasks.append(Task(buf if reuse else buf.copy(), target, f"t{len(tasks)}"))
        return tasks

    for strategy in ("paper", "sns"):
        fresh, reused = (saturate(build(r), 8.7, strategy, current=[1, -1, 0.5]) for r in (0, 1))
        assert fresh.qdot.tobytes() == reused.qdot.tobytes()
        assert fresh.scales.tobytes() == reused.scales.tobytes()


@property_of(task_stacks(), budgets())
def test_saturate_equals_saturate_contributions_of_task_qdots(
    tasks: list[Task], budget: Budget
) -> None:
    qmax, c1, _ = budget
    q = np.array([t.qdot for t in tasks])
    for strategy in CONTRIBUTION_STRATEGIES:
        a = saturate(tasks, qmax, strategy, c1=c1)
        b = saturate_contributions(q, qmax, strategy, c1=c1)
        np.testing.assert_array_equal(a.qdot, b.qdot)
        np.testing.assert_array_equal(a.scales, b.scales)


def test_saturate_with_precomputed_pinv_needs_no_decomposition(
    robot: OmniRobot, monkeypatch: pytest.MonkeyPatch
) -> None:
    def forbidden(*args: object, **kwargs: object) -> None:
        raise AssertionError("no decomposition expected")

    monkeypatch.setattr(np.linalg, "pinv", forbidden)
    monkeypatch.setattr(np.linalg, "svd", forbidden)
    tasks = controller_tasks(robot, np.array([0.5, 0.2]), np.array([0.3, 0.1]), 1.0, 2.0)
    for strategy in CONTRIBUTION_STRATEGIES:
        assert inf_norm(saturate(tasks, 8.7, strategy).qdot) <= 8.7


def test_saturate_survives_targets_whose_contribution_overflows(robot: OmniRobot) -> None:
    task = Task(robot.J_lv, np.array([1e308, -1e308]), "huge", robot.J_lv_pinv)
    with np.errstate(over="ignore"):
        assert not np.isfinite(task.qdot).all()
    for strategy in STRATEGIES:
        res = saturate([task], 8.7, strategy)
        assert np.isfinite(res.qdot).all() and inf_norm(res.qdot) <= 8.7
        assert inf_norm(res.qdot) > 8.0  # the wheel budget is used, not lost to underflow


# ---------------------------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------------------------

GOOD = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"strategy": "pape"}, r"unknown strategy 'pape'; valid strategies: clip, uniform, paper"),
        ({"qdot_max": -1.0}, r"qdot_max must be a finite positive number, got -1.0"),
        ({"qdot_max": 0.0}, r"qdot_max must be a finite positive number"),
        ({"qdot_max": math.inf}, r"qdot_max must be a finite positive number"),
        ({"qdot_max": math.nan}, r"qdot_max must be a finite positive number"),
        ({"c1": 2.0}, r"c1 must satisfy 0 <= c1 <= qdot_max"),
        ({"c1": -0.1}, r"c1 must satisfy 0 <= c1 <= qdot_max"),
        ({"c1": math.nan}, r"c1 must satisfy"),
        ({"qdots": [1.0, 2.0, 3.0]}, r"qdots must be a non-empty 2-D array"),
        ({"qdots": np.zeros((0, 3))}, r"qdots must be a non-empty 2-D array"),
        ({"qdots": [[1.0, math.nan, 0.0]]}, r"qdots\[0\] has NaN"),
        ({"qdots": [[1.0, 0.0, 0.0], [math.inf, 0, 0]]}, r"qdots\[1\] has an infinite value"),
        ({"qdots": [[1.0, 2.0], [3.0]]}, r"qdots must be a rectangular array"),
        (
            {"qdots": [[True, False, True]]},
            r"qdots must be an array of real numbers, got dtype bool",
        ),
        ({"qdots": [["1", "2", "3"]]}, r"qdots must be an array of real numbers, got dtype <U1"),
        ({"qdots": [[1j, 0.0, 0.0]]}, r"qdots must be an array of real numbers, got dtype complex"),
        ({"qdot_max": "8.7"}, r"qdot_max must be a finite positive number, got '8.7'"),
        ({"qdot_max": True}, r"qdot_max must be a finite positive number, got True"),
        ({"c1": "0.5"}, r"c1 must be a finite number, got '0.5'"),
        ({"strategy": "sns"}, r"'sns' needs the task Jacobians.*saturate\(\) with Task"),
    ],
)
def test_saturate_contributions_rejects_bad_input(kwargs: dict[str, object], match: str) -> None:
    args: dict[str, object] = {"qdots": GOOD, "qdot_max": 1.0, "strategy": "paper"} | kwargs
    with pytest.raises(ValueError, match=match):
        saturate_contributions(**args)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"qdots": np.zeros((2, 3))}, r"qdots must be a 3-D array"),
        ({"qdots": np.full((2, 1, 3), np.nan)}, r"qdots has NaN"),
        ({"qdot_max": [1.0, -2.0]}, r"qdot_max must be a finite positive number, got -2.0 \(row 1"),
        ({"qdot_max": [1.0, 2.0, 3.0]}, r"qdot_max must be a scalar or have shape \(2,\)"),
        ({"c1": [0.5, 3.0]}, r"c1 must satisfy 0 <= c1 <= qdot_max.*row 1"),
        ({"strategy": "sns"}, r"'sns' needs the task Jacobians"),
        ({"strategy": "nope"}, r"unknown strategy 'nope'"),
    ],
)
def test_saturate_batch_rejects_bad_input(kwargs: dict[str, object], match: str) -> None:
    args: dict[str, object] = {"qdots": np.ones((2, 2, 3)), "qdot_max": 2.0} | kwargs
    with pytest.raises(ValueError, match=match):
        saturate_batch(**args)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (([[1.0, 0.0, 0.0]], [math.nan], "heading_fb"), r"task 'heading_fb': target has NaN"),
        (([[1.0, 0.0, math.inf]], [1.0], "w"), r"task 'w': jacobian has an infinite value"),
        (([[1.0, 0.0, 0.0]], [1.0, 2.0], "w"), r"task 'w': target must have shape \(1,\)"),
        (([1.0, 0.0, 0.0], [1.0]), r"task: jacobian must be a non-empty 2-D"),
        ((np.ones((4, 3)), np.ones(4), "big"), r"task 'big': jacobian has more rows than joints"),
        ((np.ones((2, 3)), np.ones(2), "r"), r"task 'r': jacobian \(2, 3\) is rank deficient"),
        (
            ([[1.0, 0.0, 0.0]], [1.0], "p", np.ones((1, 3))),
            r"jacobian_pinv must have shape \(3, 1\)",
        ),
        (([[1.0, 0.0, 0.0]], [1.0], "p", [[1.0], [0.0], [math.nan]]), r"jacobian_pinv has NaN"),
    ],
)
def test_task_rejects_bad_input(args: tuple[object, ...], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Task(*args)  # type: ignore[arg-type]


def test_saturate_rejects_bad_task_stacks(robot: OmniRobot) -> None:
    with pytest.raises(ValueError, match="at least one task"):
        saturate([], 8.7)
    other = Task(np.ones((1, 4)), [1.0], "four")
    with pytest.raises(ValueError, match=r"tasks\[1\] \('four'\) has 4 joints, but tasks\[0\]"):
        saturate([Task(robot.J_w, [1.0], "w"), other], 8.7, "sns")
    with pytest.raises(ValueError, match=r"tasks\[0\] is not a Task"):
        saturate([[1.0, 0.0, 0.0]], 8.7)  # type: ignore[list-item]
    with pytest.raises(ValueError, match="unknown strategy 'SNS'"):
        saturate([Task(robot.J_w, [1.0])], 8.7, "SNS")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"qdot_max must be a finite positive number, got -1\.0"):
        saturate([Task(robot.J_w, [1.0])], -1.0)
