"""The safety layer's task order and capacity cascade, computed by hand from the paper.

The four twist tasks of :class:`omni_gym.control.safety.SafetyLayer` are the wheel rows
``ρ q̇_i = d_i·v − b ω`` (``DESIGN.md``; for the paper's geometry the columns of ``IK`` are
orthogonal, so ``J_lv⁺`` and ``J_w⁺`` are ``IK``'s columns) applied to the feed-forward twist and
to the command beyond it, ordered position first (eqs. 30-33) or heading first (eqs. 36-39). The
``paper`` strategy is the cascade of eqs. (3), (5) and (6), written out below. Both of the
layer's paths are checked: the compiled certificate (four tasks) and the interpreted one (taken
when further tasks are appended).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_gym.control.safety import SafetyLayer
from omni_gym.model.robot import OmniRobot

RHO, B, LIMIT = 0.05, 0.2, 8.7
ALPHAS = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
ROBOT = OmniRobot.paper()

FEEDFORWARD = (0.1, 0.05, 0.3)
#: Saturating in both quantities: the heading command alone needs b·2.7/ρ = 10.8 rad/s.
COMMAND = (0.6, -0.4, 3.0)


def position_row(vx: float, vy: float) -> list[float]:
    return [(math.sin(a) * vx - math.cos(a) * vy) / RHO for a in ALPHAS]


def heading_row(w: float) -> list[float]:
    return [-B * w / RHO for _ in ALPHAS]


def hand_tasks(priority: str) -> tuple[list[str], np.ndarray]:
    fx, fy, fw = FEEDFORWARD
    cx, cy, cw = (c - f for c, f in zip(COMMAND, FEEDFORWARD, strict=True))
    tasks = {
        "position_ff": position_row(fx, fy),
        "position_cmd": position_row(cx, cy),
        "heading_ff": heading_row(fw),
        "heading_cmd": heading_row(cw),
    }
    if priority == "position":
        names = ["position_ff", "position_cmd", "heading_ff", "heading_cmd"]
    else:
        names = ["heading_ff", "heading_cmd", "position_ff", "position_cmd"]
    return names, np.array([tasks[n] for n in names])


def sigma(x: float, c: float) -> float:
    """Eq. (3)."""
    if x == 0.0:
        return 0.0
    return 1.0 if abs(x) < c else c / abs(x)


def paper_cascade(rows: np.ndarray, c1: float) -> tuple[np.ndarray, list[float]]:
    """Eqs. (5)-(6): each task scaled against the capacity the higher ones leave."""
    c, out, scales = c1, np.zeros(rows.shape[1]), []
    for q in rows:
        norm = float(np.max(np.abs(q)))
        s = sigma(norm, c)
        out = out + s * q
        scales.append(s)
        c = c - norm * s
    return out, scales


@pytest.mark.parametrize("priority", ["position", "heading"])
def test_twist_tasks_are_the_wheel_rows_in_priority_order(priority: str) -> None:
    layer = SafetyLayer(ROBOT, priority, "paper")
    names, rows = hand_tasks(priority)
    assert list(layer.task_names) == names
    np.testing.assert_allclose(
        layer.twist_contributions(COMMAND, FEEDFORWARD), rows, rtol=1e-12, atol=1e-12
    )


@pytest.mark.parametrize("path", ["compiled", "interpreted"])
@pytest.mark.parametrize("priority", ["position", "heading"])
def test_paper_strategy_is_the_cascade_of_eqs_5_6(priority: str, path: str) -> None:
    layer = SafetyLayer(ROBOT, priority, "paper")
    names, rows = hand_tasks(priority)
    expected_q, expected_scales = paper_cascade(rows, LIMIT)
    # A further all-zero task takes the interpreted path and, by eq. (3), gets scale 0.
    extra = [("idle", np.zeros(3), None)] if path == "interpreted" else []
    q, report = layer.certify(COMMAND, FEEDFORWARD, extra)
    np.testing.assert_allclose(q, expected_q, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(report.scales[:4], expected_scales, rtol=1e-12)
    np.testing.assert_allclose(report.raw_wheel_cmd, rows.sum(axis=0), rtol=1e-12, atol=1e-12)
    assert list(report.task_names[:4]) == names
    assert report.intervened
    assert np.max(np.abs(q)) <= LIMIT * (1.0 + 1e-12)


def test_the_priorities_give_different_commands() -> None:
    """Guards the fixed command: the order decides which quantity keeps its capacity."""
    (q_pos, s_pos), (q_head, s_head) = (
        paper_cascade(hand_tasks(p)[1], LIMIT) for p in ("position", "heading")
    )
    assert s_head[:2] == [1.0, pytest.approx(7.5 / 10.8)] and s_head[2:] == [0.0, 0.0]
    assert s_pos[0] == 1.0 and s_pos[1] < 1.0 and s_pos[2:] == [0.0, 0.0]
    assert np.max(np.abs(q_pos - q_head)) > 1.0


@pytest.mark.parametrize("priority", ["position", "heading"])
def test_the_first_quantity_moves_the_robot_and_the_second_is_dropped(priority: str) -> None:
    """By forward kinematics: the high-priority quantity gets its feed-forward plus the scaled
    command, the low-priority one nothing (its capacity is 0 once a task above is scaled)."""
    q, _ = SafetyLayer(ROBOT, priority, "paper").certify(COMMAND, FEEDFORWARD)
    twist = ROBOT.forward_kinematics(q)
    _, scales = paper_cascade(hand_tasks(priority)[1], LIMIT)
    kept = (2,) if priority == "heading" else (0, 1)
    for axis in range(3):
        want = 0.0
        if axis in kept:
            want = FEEDFORWARD[axis] + scales[1] * (COMMAND[axis] - FEEDFORWARD[axis])
        assert twist[axis] == pytest.approx(want, rel=1e-12, abs=1e-12), axis
