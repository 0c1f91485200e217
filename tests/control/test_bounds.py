"""Every strategy with per-wheel box bounds ``lo ≤ q̇ ≤ hi`` (issue 11, point 2).

The box is ``[max(−q̇_max, r − aT), min(q̇_max, r + aT)]`` around the current speeds ``r``;
zero need not lie in it. Checked: the command stays in the box (eq. 8), a lower-priority task
never lowers a higher one's scale (paper, margin, sns), eq. (2) when nothing saturates, the
velocity-only box ``±q̇_max`` gives today's bits, and bad bounds raise without changing state.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from redundant_robots import OMNI4, inconsistency, mecanum_ik, twist_tasks

from omni_gym.control.bounds import checked_box, reference_changes, twist_task_carriers
from omni_gym.control.controller import TrackingController
from omni_gym.control.safety import SafetyLayer
from omni_gym.control.saturation import (
    STRATEGIES,
    Task,
    saturate,
    saturate_batch,
    saturate_contributions,
)
from omni_gym.control.trajectories import ReferenceSample
from omni_gym.model.robot import OmniRobot

PAPER3 = OmniRobot.paper()
ROBOTS = (PAPER3, OMNI4)
COMPILED = ("clip", "uniform", "paper", "margin")
PRIORITIZING = ("paper", "margin", "sns")


def random_box(
    rng: np.random.Generator, n: int, limit: float, current: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(r, lo, hi)``: the box one period's acceleration allows around ``r`` (often without 0)."""
    r = rng.uniform(-limit, limit, n) if current is None else np.clip(current, -limit, limit)
    if current is None and rng.integers(5) == 0:
        r[rng.integers(n)] = limit * rng.choice([-1.0, 1.0])  # a wheel at its limit
    reach = limit * rng.choice([0.0, 0.01, 0.1, 0.5, 3.0], n)
    return r, np.maximum(-limit, r - reach), np.minimum(limit, r + reach)


def inside(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """``lo ≤ q ≤ hi`` with a relative tolerance of 1e-12."""
    return bool(np.all(q >= lo - 1e-12 * np.abs(lo)) and np.all(q <= hi + 1e-12 * np.abs(hi)))


def random_stack(rng: np.random.Generator, tasks: int, n: int) -> np.ndarray:
    return rng.normal(0.0, 4.0, (tasks, n)) * rng.choice([0.01, 0.3, 1.0, 5.0], (tasks, 1))


# ------------------------------------------------------------------ the velocity-only box


def test_zero_current_speeds_in_the_velocity_box_change_nothing() -> None:
    rng = np.random.default_rng(1)
    for _ in range(300):
        q = random_stack(rng, int(rng.integers(1, 6)), 4)
        for s in COMPILED:
            a = saturate_contributions(q, 8.7, s)  # type: ignore[arg-type]
            b = saturate_contributions(
                q, 8.7, s, bounds=(-np.full(4, 8.7), np.full(4, 8.7)), current=np.zeros(4)
            )  # type: ignore[arg-type]
            assert a.qdot.tobytes() == b.qdot.tobytes() and a.scales.tobytes() == b.scales.tobytes()


# ------------------------------------------------------------------ eq. (8) in the box


@pytest.mark.parametrize("strategy", COMPILED)
def test_every_compiled_strategy_stays_in_the_box(strategy: str) -> None:
    rng = np.random.default_rng(2)
    for _ in range(2000):
        n = int(rng.integers(3, 7))
        limit = float(rng.choice([0.5, 8.7, 30.0]))
        r, lo, hi = random_box(rng, n, limit)
        res = saturate_contributions(
            random_stack(rng, int(rng.integers(1, 6)), n),
            limit,
            strategy,
            bounds=(lo, hi),
            current=r,  # type: ignore[arg-type]
        )
        assert inside(res.qdot, lo, hi)
        assert np.all((res.scales >= 0.0) & (res.scales <= 1.0))


def test_sns_stays_in_the_box_on_random_task_stacks() -> None:
    rng = np.random.default_rng(3)
    for _ in range(400):
        n = int(rng.integers(3, 6))
        tasks = []
        for k in range(int(rng.integers(1, 4))):
            m = int(rng.integers(1, min(3, n) + 1))
            tasks.append(Task(rng.normal(size=(m, n)), rng.normal(0.0, 5.0, m), f"t{k}"))
        r, lo, hi = random_box(rng, n, 8.7)
        res = saturate(tasks, 8.7, "sns", bounds=(lo, hi), current=r)
        assert inside(res.qdot, lo, hi)
        assert np.all((res.scales >= 0.0) & (res.scales <= 1.0))


@pytest.mark.parametrize("robot", ROBOTS, ids=["paper3", "omni4"])
@pytest.mark.parametrize("priority", ["position", "heading"])
@pytest.mark.parametrize("strategy", STRATEGIES)
def test_the_layer_and_the_controller_certify_into_the_box(
    robot: OmniRobot, priority: str, strategy: str
) -> None:
    rng = np.random.default_rng(4)
    limit = robot.wheel_speed_limit_rad_s
    layer = SafetyLayer(robot, priority, strategy)  # type: ignore[arg-type]
    ctrl = TrackingController(robot, priority=priority, strategy=strategy)  # type: ignore[arg-type]
    for _ in range(150):
        r, lo, hi = random_box(rng, robot.n_wheels, limit)
        cmd = rng.normal(0.0, 1.5, 3) * np.array([1.0, 1.0, 4.0])
        qdot, report = layer.certify(cmd, rng.normal(0.0, 0.3, 3), bounds=(lo, hi), current=r)
        assert inside(qdot, lo, hi)
        assert np.array_equal(report.bounds[0], lo) and np.array_equal(report.bounds[1], hi)
        pose = rng.normal(0.0, 1.0, 3)
        ref = ReferenceSample(
            0.0, pose[:2] + rng.normal(0.0, 0.5, 2), rng.normal(0, 1, 2), 0.5, 2.0
        )
        out = ctrl.compute(pose, ref, bounds=(lo, hi), current=r)
        assert inside(out.wheel_speeds, lo, hi)
        assert out.bounds is not None and np.array_equal(out.bounds[0], lo)


def test_without_room_the_command_stays_at_the_current_speeds() -> None:
    r = np.array([8.0, -3.0, 5.0])
    for s in (*COMPILED, "sns"):
        layer = SafetyLayer(PAPER3, "position", s)  # type: ignore[arg-type]
        qdot, _ = layer.certify([1.0, -1.0, 2.0], bounds=(r, r), current=r)
        assert np.array_equal(qdot, r)
    res = saturate_contributions(
        [[1.0, 2.0, 0.0], [0.0, 0.0, 0.0]], 8.7, "paper", bounds=(r, r), current=r
    )
    assert res.scales.tolist() == [0.0, 1.0]  # nothing of the change fits; a zero change does


# ------------------------------------------------------------------ priorities


@pytest.mark.parametrize("strategy", ["paper", "margin"])
def test_a_lower_task_never_lowers_a_higher_ones_scale_compiled(strategy: str) -> None:
    rng = np.random.default_rng(5)
    for _ in range(2000):
        n = int(rng.integers(3, 7))
        r, lo, hi = random_box(rng, n, 8.7)
        q = random_stack(rng, int(rng.integers(2, 6)), n)
        full = saturate_contributions(q, 8.7, strategy, bounds=(lo, hi), current=r)  # type: ignore[arg-type]
        for k in range(1, len(q)):
            part = saturate_contributions(q[:k], 8.7, strategy, bounds=(lo, hi), current=r)  # type: ignore[arg-type]
            assert np.all(full.scales[:k] >= part.scales)


def test_a_lower_task_never_lowers_a_higher_ones_scale_sns() -> None:
    rng = np.random.default_rng(6)
    ik = mecanum_ik()
    for _ in range(300):
        r, lo, hi = random_box(rng, 4, 10.0, current=ik @ rng.normal(0.0, 0.1, 3))
        tasks = twist_tasks(
            ik, rng.normal(0.0, 1.5, 3), rng.normal(0.0, 0.5, 3), bool(rng.integers(2))
        )
        extra = Task(np.linalg.pinv(ik), rng.normal(0.0, 1.0, 3), "residual", ik)
        stack = [*tasks, extra]
        full = saturate(stack, 10.0, "sns", ik=ik, bounds=(lo, hi), current=r)
        for k in range(1, len(stack)):
            part = saturate(stack[:k], 10.0, "sns", ik=ik, bounds=(lo, hi), current=r)
            assert np.all(full.scales[:k] >= part.scales - 1e-12)


@pytest.mark.parametrize("strategy", PRIORITIZING)
def test_an_extra_task_never_lowers_the_twist_tasks_scales_in_the_layer(strategy: str) -> None:
    rng = np.random.default_rng(7)
    layer = SafetyLayer(PAPER3, "heading", strategy)  # type: ignore[arg-type]
    r_task = Task(PAPER3.J, np.zeros(3), "residual", PAPER3.IK)
    excluded = 0
    for _ in range(300):
        r, lo, hi = random_box(rng, 3, 8.7)
        excluded += int(np.any((lo > 0.0) | (hi < 0.0)))
        cmd, ff = rng.normal(0.0, 1.5, 3), rng.normal(0.0, 0.3, 3)
        extra_twist = rng.normal(0.0, 1.0, 3)
        task = Task(r_task.jacobian, extra_twist, "residual", PAPER3.IK)
        _, alone = layer.certify(cmd, ff, bounds=(lo, hi), current=r)
        _, more = layer.certify(
            cmd, ff, [("residual", PAPER3.IK @ extra_twist, task)], bounds=(lo, hi), current=r
        )
        assert np.all(more.scales[:4] >= alone.scales - 1e-12)
    assert excluded > 100  # most boxes exclude zero


def test_margin_scales_are_never_below_the_papers_in_the_box() -> None:
    rng = np.random.default_rng(8)
    for _ in range(2000):
        n = int(rng.integers(3, 7))
        r, lo, hi = random_box(rng, n, 8.7)
        q = random_stack(rng, int(rng.integers(1, 6)), n)
        paper = saturate_contributions(q, 8.7, "paper", bounds=(lo, hi), current=r)
        margin = saturate_contributions(q, 8.7, "margin", bounds=(lo, hi), current=r)
        # the box gauge rounds twice (u/room, then u/gauge): equal up to an ulp
        assert np.all(margin.scales >= paper.scales * (1.0 - 1e-14))


# ------------------------------------------------------------------ eq. (2)


@pytest.mark.parametrize("strategy", [*COMPILED, "sns"])
@pytest.mark.parametrize("priority", ["position", "heading"])
def test_eq2_when_nothing_saturates(strategy: str, priority: str) -> None:
    """Changes that fit execute in full: ``q̇ = Σ q̇_j``, the plain sum, zero in the box or not.

    "Fit" is each strategy's own test: the total change for ``clip``, ``uniform`` and ``sns``;
    the tasks' changes one after the other for ``paper`` (their box gauges add up to at most the
    capacity ``u``, as eq. (6) spends it) and ``margin`` (every partial sum in the box).
    """
    rng = np.random.default_rng(9)
    layer = SafetyLayer(OMNI4, priority, strategy)  # type: ignore[arg-type]
    limit = OMNI4.wheel_speed_limit_rad_s
    fitting = 0
    for _ in range(300):
        r = OMNI4.IK @ rng.normal(0.0, 0.1, 3)  # consistent current speeds
        cmd = OMNI4.forward_kinematics(r) + rng.normal(0.0, 0.03, 3)
        q = layer.twist_contributions(cmd)
        raw = q.sum(axis=0)
        reach = rng.choice([1.0, 3.0, 8.0])
        lo = np.maximum(np.minimum(r, raw) - reach, -limit)
        hi = np.minimum(np.maximum(r, raw) + reach, limit)
        if rng.integers(2):  # exclude zero where the box allows it
            lo = np.where(np.minimum(r, raw) > 0.0, np.maximum(lo, 0.5 * np.minimum(r, raw)), lo)
            hi = np.where(np.maximum(r, raw) < 0.0, np.minimum(hi, 0.5 * np.maximum(r, raw)), hi)
        delta = reference_changes(q[None], r[None], layer.carriers())[0]
        up, dn = hi - r, r - lo
        u = max(up.max(), dn.max())
        partial = r + np.cumsum(delta, axis=0)
        fits = {
            "paper": sum(max(np.max(d * u / up), np.max(-d * u / dn)) for d in delta) <= u,
            "margin": bool(np.all((partial >= lo) & (partial <= hi))),
        }.get(strategy, True)
        if not fits:
            continue
        fitting += 1
        qdot, report = layer.certify(cmd, bounds=(lo, hi), current=r)
        assert np.allclose(qdot, report.raw_wheel_cmd, rtol=0.0, atol=1e-12)
        assert np.all(report.scales == 1.0)
    assert fitting >= 60


def test_scaling_a_change_moves_the_command_from_the_current_speeds() -> None:
    """Zero is not reachable: uniform scales the change, keeping its direction from ``r``."""
    r = np.array([6.0, 6.0, 6.0])
    lo, hi = r - 1.0, np.minimum(r + 1.0, 8.7)
    q = np.array([[-12.0, -6.0, 0.0]])
    res = saturate_contributions(q, 8.7, "uniform", bounds=(lo, hi), current=r)
    assert res.scales.tolist() == [1.0 / 12.0]
    assert np.allclose(res.qdot, r + q[0] / 12.0)


@pytest.mark.parametrize("strategy", [*COMPILED, "sns"])
def test_a_consistent_current_speed_keeps_omni4_consistent_in_the_box(strategy: str) -> None:
    rng = np.random.default_rng(10)
    layer = SafetyLayer(OMNI4, "position", strategy)  # type: ignore[arg-type]
    worst = 0.0
    for _ in range(300):
        r, lo, hi = random_box(rng, 4, 8.7, current=OMNI4.IK @ rng.normal(0.0, 0.05, 3))
        qdot, _ = layer.certify(rng.normal(0.0, 1.5, 3), bounds=(lo, hi), current=r)
        worst = max(worst, inconsistency(OMNI4.IK, qdot))
    if strategy == "clip":
        assert worst > 1e-3
    else:
        assert worst <= 1e-9 * 8.7


def test_the_changes_add_up_to_the_plain_sum() -> None:
    rng = np.random.default_rng(11)
    for robot, first in ((PAPER3, True), (OMNI4, False)):
        layer = SafetyLayer(robot, "position" if first else "heading", "paper")
        q = layer.twist_contributions(rng.normal(size=3), rng.normal(size=3))
        r = rng.normal(0.0, 3.0, robot.n_wheels)
        delta = reference_changes(q[None], r[None], twist_task_carriers(robot, first))[0]
        assert np.allclose(r + delta.sum(axis=0), q.sum(axis=0), rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("first", [True, False])
def test_the_second_quantitys_first_task_carries_its_current_value(first: bool) -> None:
    """Task 2 carries the second quantity's current value, task 0 the rest of ``r``.

    Position first: ``δ_2 = q̇_2 − J_w⁺J_w r`` and ``δ_0 = q̇_0 − J_lv⁺J_lv r`` on the paper's
    robot (whose two projectors add up to the identity); heading first the other way round.
    """
    rng = np.random.default_rng(13)
    q, r = rng.normal(size=(1, 4, 3)), rng.normal(0.0, 3.0, (1, 3))
    heading = PAPER3.J_w_pinv @ PAPER3.J_w @ r[0]
    position = PAPER3.J_lv_pinv @ PAPER3.J_lv @ r[0]
    second, rest = (heading, position) if first else (position, heading)
    delta = reference_changes(q, r, twist_task_carriers(PAPER3, first))[0]
    np.testing.assert_allclose(delta[2], q[0, 2] - second, rtol=0, atol=1e-12)
    np.testing.assert_allclose(delta[0], q[0, 0] - rest, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(delta[[1, 3]], q[0, [1, 3]])


def test_batch_rows_equal_single_stacks_with_their_own_bounds() -> None:
    rng = np.random.default_rng(12)
    q = rng.normal(0.0, 5.0, (64, 4, 3))
    boxes = [random_box(rng, 3, 8.7) for _ in range(64)]
    r, lo, hi = (np.array([b[k] for b in boxes]) for k in range(3))
    for s in COMPILED:
        batch = saturate_batch(q, 8.7, s, bounds=(lo, hi), current=r)  # type: ignore[arg-type]
        for b in range(64):
            one = saturate_contributions(q[b], 8.7, s, bounds=(lo[b], hi[b]), current=r[b])  # type: ignore[arg-type]
            assert batch.qdot[b].tobytes() == one.qdot.tobytes()
            assert batch.scales[b].tobytes() == one.scales.tobytes()


# ------------------------------------------------------------------ bad input

N3 = np.zeros(3)


@pytest.mark.parametrize(
    ("bounds", "current", "match"),
    [
        ((np.ones(3), np.zeros(3)), None, r"lo > hi: lo=1.0, hi=0.0, qdot_max=8.7 at wheel 0"),
        (
            (np.array([0, np.nan, 0]), np.ones(3)),
            None,
            r"bounds lo must be finite, got nan at wheel 1",
        ),
        (
            (-np.ones(3), np.array([1, 1, np.inf])),
            None,
            r"bounds hi must be finite, got inf at wheel 2",
        ),
        ((-np.ones(4), np.ones(4)), None, r"bounds lo must have shape \(3,\), got \(4,\)"),
        ((-np.ones(3), np.full(3, 9.0)), None, r"hi > qdot_max: lo=-1.0, hi=9.0"),
        (
            (np.ones(3), np.full(3, 2.0)),
            None,
            r"0 \(the default current wheel speed; pass current=\) 0.0 lies outside",
        ),
        (
            (-np.ones(3), np.ones(3)),
            np.array([0.0, 2.0, 0.0]),
            r"current wheel speed 2.0 lies outside the bounds \[-1.0, 1.0\] at wheel 1",
        ),
        (
            (-np.ones(3), np.ones(3)),
            np.array([0.0, np.nan, 0.0]),
            r"current must be finite, got nan at wheel 1",
        ),
        (np.ones(3), None, r"bounds must be a pair \(lo, hi\)"),
    ],
)
def test_bad_bounds_raise_a_named_error_and_change_no_state(
    bounds: object, current: object, match: str
) -> None:
    for s in STRATEGIES:
        layer = SafetyLayer(PAPER3, "position", s)  # type: ignore[arg-type]
        ctrl = TrackingController(PAPER3, strategy=s)  # type: ignore[arg-type]
        before = layer.certify([0.3, 0.1, 1.0])
        state = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in vars(layer).items()}
        with pytest.raises(ValueError, match=match):
            layer.certify([0.3, 0.1, 1.0], bounds=bounds, current=current)  # type: ignore[arg-type]
        with pytest.raises(ValueError, match=match):
            ctrl.compute(
                (0.0, 0.0, 0.0),
                ReferenceSample(0.0, np.ones(2), np.ones(2), 1.0, 1.0),
                bounds=bounds,
                current=current,
            )  # type: ignore[arg-type]
        if s != "sns":
            with pytest.raises(ValueError, match=match):
                saturate_contributions(np.ones((2, 3)), 8.7, s, bounds=bounds, current=current)  # type: ignore[arg-type]
        assert vars(layer).keys() == state.keys()
        assert all(
            np.array_equal(vars(layer)[k], v) for k, v in state.items() if isinstance(v, np.ndarray)
        )
        after = layer.certify([0.3, 0.1, 1.0])
        assert after[0].tobytes() == before[0].tobytes()


def test_batch_bounds_name_the_row_and_c1_excludes_bounds() -> None:
    lo, hi = -np.ones((2, 3)), np.ones((2, 3))
    hi[1, 2] = -2.0
    with pytest.raises(
        ValueError, match=r"lo > hi: lo=-1.0, hi=-2.0, qdot_max=8.7 at row 1, wheel 2"
    ):
        saturate_batch(np.ones((2, 1, 3)), 8.7, "paper", bounds=(lo, hi))
    with pytest.raises(ValueError, match=r"bounds lo must have shape \(3,\) or \(2, 3\)"):
        saturate_batch(np.ones((2, 1, 3)), 8.7, "paper", bounds=(np.ones((3, 3)), hi))
    with pytest.raises(ValueError, match="pass either c1"):
        saturate_contributions(
            np.ones((1, 3)), 8.7, "paper", c1=1.0, bounds=(-np.ones(3), np.ones(3))
        )
    with pytest.raises(ValueError, match="first four contributions must be the layer's"):
        SafetyLayer(PAPER3).certify_contributions(("a",), np.ones((1, 3)), current=np.zeros(3))


def test_checked_box_is_the_velocity_box_by_default() -> None:
    box = checked_box(None, None, np.array([8.7, 2.0]), 3)
    assert box.shape == (2, 3, 3)
    assert box[:, 0].tolist() == [[0.0] * 3] * 2 and box[1, 1].tolist() == [-2.0] * 3
    assert math.isclose(box[0, 2, 0], 8.7)


@pytest.mark.parametrize("strategy", STRATEGIES)
@pytest.mark.parametrize("priority", ["position", "heading"])
def test_batched_certificate_rows_equal_single_certificates(strategy: str, priority: str) -> None:
    rng = np.random.default_rng(13)
    layer = SafetyLayer(OMNI4, priority, strategy)  # type: ignore[arg-type]
    rows = 32
    cmd = rng.normal(0.0, 1.5, (rows, 3)) * np.array([1.0, 1.0, 4.0])
    ff = rng.normal(0.0, 0.3, (rows, 3))
    boxes = [random_box(rng, 4, 8.7) for _ in range(rows)]
    r, lo, hi = (np.array([b[k] for b in boxes]) for k in range(3))
    qdot, report = layer.certify_batch(cmd, ff, bounds=(lo, hi), current=r)
    plain, plain_report = layer.certify_batch(cmd, ff)
    for b in range(rows):
        one, rep = layer.certify(cmd[b], ff[b], bounds=(lo[b], hi[b]), current=r[b])
        assert qdot[b].tobytes() == one.tobytes()
        assert report.scales[b].tobytes() == rep.scales.tobytes()
        assert report.correction_rad_s[b] == rep.correction_rad_s
        assert inside(qdot[b], lo[b], hi[b])
        alone, rep0 = layer.certify(cmd[b], ff[b])
        assert plain[b].tobytes() == alone.tobytes()
        assert plain_report.intervened[b] == rep0.intervened
    assert np.array_equal(report.bounds[0], lo) and np.array_equal(
        plain_report.bounds[1], np.full((rows, 4), 8.7)
    )
    shared, _ = layer.certify_batch(cmd, ff, bounds=(lo[0], hi[0]), current=r[0])
    assert shared[0].tobytes() == qdot[0].tobytes()
    with pytest.raises(ValueError, match=r"lo > hi: .* at row 3, wheel 1"):
        bad = hi.copy()
        bad[3, 1] = lo[3, 1] - 1.0
        layer.certify_batch(cmd, ff, bounds=(lo, bad), current=r)
