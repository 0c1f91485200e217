"""omni_gym.control.sns: Saturation in the Null Space (Flacco, De Luca, Khatib), via saturate()."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import strategies as st
from stack_strategies import (
    Budget,
    budgets,
    controller_tasks,
    inf_norm,
    property_of,
    task_stacks,
)

from omni_gym.control.saturation import Task, saturate
from omni_gym.model.robot import OmniRobot


@pytest.fixture
def robot() -> OmniRobot:
    return OmniRobot.paper()


def shared_groups(tasks: list[Task]) -> list[list[int]]:
    groups = [[0]]
    for k in range(1, len(tasks)):
        if np.array_equal(tasks[k].jacobian, tasks[groups[-1][0]].jacobian):
            groups[-1].append(k)
        else:
            groups.append([k])
    return groups


def y_velocity(r: OmniRobot, wheel_norm: float) -> np.ndarray:
    """Body velocity along y whose J_lv⁺ contribution has ∞-norm ``wheel_norm``.

    J_lv⁺ maps it to wheel speeds ∝ (-2, 1, 1): SNS can shift them along the null space
    (1, 1, 1) of J_lv, so up to an ∞-norm of 4/3 q̇_max is feasible without scaling.
    """
    v = np.array([0.0, 1.0])
    return v * wheel_norm / inf_norm(r.J_lv_pinv @ v)


@property_of(task_stacks(), budgets())
def test_sns_obeys_the_limit_and_executes_the_top_task_at_least_as_fully_as_margin(
    tasks: list[Task], budget: Budget
) -> None:
    qmax, c1, c = budget
    sns = saturate(tasks, qmax, "sns", c1=c1)
    margin = saturate(tasks, qmax, "margin", c1=c1)
    assert sns.strategy == "sns" and sns.capacities is None
    assert np.isfinite(sns.qdot).all() and np.isfinite(sns.scales).all()
    assert inf_norm(sns.qdot) <= c
    assert ((sns.scales >= 0.0) & (sns.scales <= 1.0)).all()
    assert sns.scales[0] >= margin.scales[0] - 1e-12
    # The top level executes exactly its scaled target, J q̇ = Σ s_k ẋ_k over its merged tasks.
    group = shared_groups(tasks)[0]
    jac = tasks[0].jacobian
    subnormal = any(0.0 < sns.scales[k] < 1e-300 for k in group)  # such an s is imprecise
    if max(inf_norm(tasks[k].target) for k in group) < 1e290 and c > 1e-290 and not subnormal:
        terms = [sns.scales[k] * tasks[k].target for k in group]
        expected = sum(terms)
        # Roundoff of the wheel speeds, of the targets when they cancel each other, and of the
        # null-space projection of lower levels with targets far beyond the limit.
        lower = max(inf_norm(t.qdot) for t in tasks)
        jac_size = float(np.abs(jac).sum())
        tol = (1e-7 * c + 1e-15 * lower) * jac_size + 1e-12 * float(np.abs(terms).sum())
        assert np.allclose(jac @ sns.qdot, expected, rtol=1e-7, atol=tol)


@property_of(task_stacks(), st.floats(1.0, 10.0))
def test_sns_top_task_is_unscaled_whenever_it_fits_alone(tasks: list[Task], slack: float) -> None:
    qmax = inf_norm(tasks[0].qdot) * slack
    if not 1e-300 < qmax < 1e300:  # a subnormal J⁺ẋ is too imprecise to tell what fits
        return
    res = saturate(tasks, qmax, "sns")
    assert res.scales[0] == 1.0


@property_of(st.integers(0, 2**32 - 1), st.integers(3, 6), st.floats(1.0, 2.0))
def test_sns_without_saturation_executes_every_decoupled_task(
    seed: int, n: int, slack: float
) -> None:
    # Orthogonal rows split among tasks: J_j J_k⁺ = 0, so the prioritized solution is eq. (2).
    rng = np.random.default_rng(seed)
    basis = np.linalg.qr(rng.normal(size=(n, n)))[0]
    sizes: list[int] = []
    while sum(sizes) < n and len(sizes) < 5:
        sizes.append(int(rng.integers(1, min(3, n - sum(sizes)) + 1)))
    blocks = np.split(basis, np.cumsum(sizes))[: len(sizes)]
    if len(blocks) > 1 and rng.integers(2):
        blocks = blocks[:-1]  # leave some redundancy unused
    tasks = [Task(b * rng.uniform(0.1, 10.0), rng.normal(size=len(b))) for b in blocks]
    q = np.array([t.qdot for t in tasks])
    qmax = float(np.abs(q).max(axis=1).sum()) * slack
    res = saturate(tasks, qmax, "sns")
    assert (res.scales == 1.0).all()
    assert np.allclose(res.qdot, q.sum(axis=0), rtol=1e-9, atol=1e-12 * qmax)


def test_sns_meets_the_position_task_in_full_where_paper_and_margin_scale_it(
    robot: OmniRobot,
) -> None:
    qmax = robot.wheel_speed_limit_rad_s
    target = y_velocity(robot, 1.2 * qmax)  # saturates wheel 0 alone
    task = Task(robot.J_lv, target, "position", robot.J_lv_pinv)
    for strategy in ("paper", "margin"):
        assert saturate([task], qmax, strategy).scales[0] == pytest.approx(1 / 1.2)
    sns = saturate([task], qmax, "sns")
    assert sns.scales.tolist() == [1.0]
    assert not sns.saturated
    assert np.allclose(robot.J_lv @ sns.qdot, target)
    assert inf_norm(sns.qdot) <= qmax
    # The null space of J_lv is rotation: SNS spins the robot to keep every wheel in range.
    assert abs(float((robot.J_w @ sns.qdot)[0])) > 0.1


def test_sns_merges_shared_jacobian_tasks_feedforward_before_feedback(
    robot: OmniRobot,
) -> None:
    qmax = robot.wheel_speed_limit_rad_s
    ff, fb = y_velocity(robot, 0.5 * qmax), y_velocity(robot, 1.5 * qmax)
    tasks = controller_tasks(robot, ff, fb, 0.1, 0.2)
    sns = saturate(tasks, qmax, "sns")
    # ff in full; fb up to the null-space limit 4/3 q̇_max: 0.5 + 1.5 s = 4/3.
    assert sns.scales[0] == 1.0
    assert sns.scales[1] == pytest.approx(5 / 9)
    assert np.allclose(robot.J_lv @ sns.qdot, ff + sns.scales[1] * fb)
    assert inf_norm(sns.qdot) <= qmax
    for strategy in ("paper", "margin"):
        res = saturate(tasks, qmax, strategy)
        assert res.scales[0] == 1.0 and res.scales[1] < sns.scales[1]
    # All wheels are at a limit: the heading level cannot hold any scale and is dropped.
    assert np.allclose(np.abs(sns.qdot), qmax)
    assert sns.scales[2:].tolist() == [0.0, 0.0]


def test_sns_scales_feedforward_only_when_even_dropping_feedback_is_infeasible(
    robot: OmniRobot,
) -> None:
    qmax = robot.wheel_speed_limit_rad_s
    ff, fb = y_velocity(robot, 1.5 * qmax), y_velocity(robot, 0.2 * qmax)
    sns = saturate(controller_tasks(robot, ff, fb, 0.0, 0.0), qmax, "sns")
    margin = saturate(controller_tasks(robot, ff, fb, 0.0, 0.0), qmax, "margin")
    assert sns.scales[1] == 0.0
    assert sns.scales[0] == pytest.approx(8 / 9)  # 1.5 s = 4/3
    assert sns.scales[0] > margin.scales[0] == pytest.approx(2 / 3)
    assert np.allclose(robot.J_lv @ sns.qdot, sns.scales[0] * ff)


def test_sns_executes_both_groups_when_they_fit(robot: OmniRobot) -> None:
    qmax = robot.wheel_speed_limit_rad_s
    ff, fb = y_velocity(robot, 0.2 * qmax), y_velocity(robot, 0.1 * qmax)
    tasks = controller_tasks(robot, ff, fb, 0.3, -0.1)
    sns = saturate(tasks, qmax, "sns")
    assert sns.scales.tolist() == [1.0] * 4
    assert np.allclose(sns.qdot, sum(t.qdot for t in tasks))
    assert np.allclose(robot.J @ sns.qdot, [*(ff + fb), 0.2])


def test_sns_reports_a_level_without_freedom_as_not_executed(robot: OmniRobot) -> None:
    qmax = robot.wheel_speed_limit_rad_s
    tasks = controller_tasks(robot, np.array([0.1, 0.0]), np.zeros(2), 0.2, 0.0)
    residual = Task(robot.J, np.array([0.05, 0.05, 0.1]), "residual", robot.IK)
    sns = saturate([*tasks, residual], qmax, "sns")
    # Position and heading use all three wheels' freedom: the residual cannot act.
    assert sns.scales.tolist() == [1.0, 1.0, 1.0, 1.0, 0.0]
    assert np.allclose(sns.qdot, sum(t.qdot for t in tasks))
    assert saturate([*tasks, residual], qmax, "margin").scales.tolist() == [1.0] * 5


def test_sns_scales_the_heading_feedback_first(robot: OmniRobot) -> None:
    qmax = robot.wheel_speed_limit_rad_s
    w_unit = inf_norm(robot.J_w_pinv @ np.ones(1))  # wheel speed per rad/s of rotation
    tasks = controller_tasks(robot, np.zeros(2), np.zeros(2), 0.5 * qmax / w_unit, qmax / w_unit)
    sns = saturate(tasks, qmax, "sns")
    assert sns.scales.tolist() == [1.0, 1.0, 1.0, pytest.approx(0.5)]
    assert inf_norm(sns.qdot) == pytest.approx(qmax)
