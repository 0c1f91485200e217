"""Redundant test robots (four wheels) and the consistency measure of issue 10.

Run as a script for the consistency figures: the largest inconsistency per strategy over
10⁵ random commands through the safety layer on ``omni4`` (both priorities), and over as many
through the strategy functions on the mecanum IK (the layer needs an ``OmniRobot``, which has no
mecanum wheels yet)::

    PYTHONPATH=$PWD python tests/control/redundant_robots.py [count]
"""

from __future__ import annotations

import math
import sys

import numpy as np

from omni_gym.control.safety import SafetyLayer
from omni_gym.control.saturation import STRATEGIES, Task, saturate, saturate_contributions
from omni_gym.model.robot import OmniRobot, right_pinv

#: Four omni wheels in an X layout.
OMNI4 = OmniRobot(wheel_angles_rad=(math.pi / 4, 3 * math.pi / 4, 5 * math.pi / 4, 7 * math.pi / 4))
#: Mecanum chassis half-lengths (m), wheel radius (m) and speed limit (rad/s) of the test matrix.
MECANUM_LX, MECANUM_LY, MECANUM_R, MECANUM_LIMIT = 0.2, 0.15, 0.05, 10.0


def mecanum_ik(lx: float = MECANUM_LX, ly: float = MECANUM_LY, r: float = MECANUM_R) -> np.ndarray:
    """The standard mecanum relation ``ω_i = (v_x ∓ v_y ∓ (l_x + l_y) ω)/r`` (n×3).

    Wheel order front-left, front-right, rear-left, rear-right, 45° rollers.
    """
    k = lx + ly
    return np.array([[1.0, -1.0, -k], [1.0, 1.0, k], [1.0, 1.0, -k], [1.0, -1.0, k]]) / r


def inconsistency(ik: np.ndarray, qdot: np.ndarray) -> float:
    """``‖(I − IK·IK⁺) q̇‖∞``: the part of the wheel speeds that no body twist produces."""
    q = np.asarray(qdot, dtype=np.float64)
    return float(np.abs(q - q @ (ik @ np.linalg.pinv(ik)).T).max())


def twist_tasks(
    ik: np.ndarray, cmd: np.ndarray, ff: np.ndarray, position_first: bool
) -> list[Task]:
    """The safety layer's four twist tasks for any inverse kinematics, with their Jacobians."""
    j = np.linalg.pinv(ik)
    j_lv, j_w = j[:2], j[2:]
    p_lv, p_w = right_pinv(j_lv), right_pinv(j_w)
    pos = [
        Task(j_lv, ff[:2], "position_ff", p_lv),
        Task(j_lv, cmd[:2] - ff[:2], "position_cmd", p_lv),
    ]
    head = [Task(j_w, ff[2:], "heading_ff", p_w), Task(j_w, cmd[2:] - ff[2:], "heading_cmd", p_w)]
    return pos + head if position_first else head + pos


def random_twists(rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Commands from gentle to far beyond the wheels, and feed-forwards (count, 3) each."""
    scale = rng.choice([0.1, 0.5, 1.0, 2.0, 5.0], (count, 1))
    cmd = rng.normal(0.0, 1.0, (count, 3)) * scale * np.array([1.0, 1.0, 4.0])
    ff = rng.normal(0.0, 0.5, (count, 3)) * rng.integers(0, 2, (count, 1))
    return cmd, ff


def worst_through_layer(robot: OmniRobot, strategy: str, count: int, seed: int = 10) -> float:
    """Largest inconsistency / q̇_max over ``count`` random commands per priority."""
    rng = np.random.default_rng(seed)
    worst = 0.0
    for priority in ("position", "heading"):
        layer = SafetyLayer(robot, priority, strategy)  # type: ignore[arg-type]
        cmd, ff = random_twists(rng, count)
        for c, f in zip(cmd, ff, strict=True):
            qdot, _ = layer.certify(c, f)
            worst = max(worst, inconsistency(robot.IK, qdot))
    return worst / robot.wheel_speed_limit_rad_s


def worst_on_matrix(
    ik: np.ndarray, limit: float, strategy: str, count: int, seed: int = 20
) -> float:
    """Largest inconsistency / q̇_max of the strategy functions on the twist tasks of ``ik``."""
    rng = np.random.default_rng(seed)
    worst = 0.0
    for position_first in (True, False):
        cmd, ff = random_twists(rng, count)
        for c, f in zip(cmd, ff, strict=True):
            tasks = twist_tasks(ik, c, f, position_first)
            if strategy == "sns":
                qdot = saturate(tasks, limit, "sns", ik=ik).qdot
            else:
                q = np.array([t.qdot for t in tasks])
                qdot = saturate_contributions(q, limit, strategy).qdot  # type: ignore[arg-type]
            worst = max(worst, inconsistency(ik, qdot))
    return worst / limit


if __name__ == "__main__":
    n_cmd = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000
    for name in STRATEGIES:
        figure = worst_through_layer(OMNI4, name, n_cmd // 2)
        print(f"omni4 {name:8s} max ‖(I − IK IK⁺) q̇‖∞ / q̇_max = {figure:.3e} ({n_cmd} commands)")
    for name in STRATEGIES:
        figure = worst_on_matrix(mecanum_ik(), MECANUM_LIMIT, name, n_cmd // 2)
        print(f"mecanum {name:8s} max ‖(I − IK IK⁺) q̇‖∞ / q̇_max = {figure:.3e} ({n_cmd} commands)")
