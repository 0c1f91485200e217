"""The batched tracking law: the angle wrap, the priority rows, the tasks of eqs. (30)-(39)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_gym.control.controller import Gains, TrackingController
from omni_gym.control.references import reference_rows
from omni_gym.control.safety import SafetyLayer
from omni_gym.control.safety_kernels import twist_tasks_compiled
from omni_gym.control.tracking_math import (
    controller_contributions,
    controller_operands,
    controller_terms,
    task_rows,
    wrap_angle,
    wrap_angles,
)
from omni_gym.control.trajectories import ReferenceSample
from omni_gym.model.catalog import ROBOT_NAMES, robot_design
from omni_gym.model.robot import OmniRobot


def python_wrap(angle: float) -> float:
    """The angle wrap in Python floats: the reference of the compiled ``wrap_angle``."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def test_wrap_equals_pythons_float_arithmetic() -> None:
    rng = np.random.default_rng(1)
    angles = np.concatenate([rng.uniform(-50, 50, 100_000), [-math.pi, math.pi, 0.0, -0.0]])
    expected_wrap = np.array([python_wrap(v) for v in angles.tolist()])
    assert wrap_angles(angles).tobytes() == expected_wrap.tobytes()  # signed zeros included
    compiled = [wrap_angle(v) for v in angles.tolist()]  # the observation's wrap, one by one
    assert np.array(compiled).tobytes() == expected_wrap.tobytes()


def test_task_rows_put_the_priority_pair_first() -> None:
    assert tuple(task_rows(True)) == (0, 2)  # eqs. (30)-(33)
    assert tuple(task_rows(False)) == (2, 0)  # eqs. (36)-(39)


def scalar_contributions(
    robot: OmniRobot,
    gains: Gains,
    pose: tuple[float, float, float],
    ref: ReferenceSample,
    position_first: bool,
) -> np.ndarray:
    """The tracking law for one robot in plain numpy (the first controller's operations)."""
    x, y, phi = pose
    e_r = np.array([ref.position[0] - x, ref.position[1] - y])
    e_phi = python_wrap(ref.heading - phi)
    c, s = math.cos(phi), math.sin(phi)
    rot_t = np.array([[c, s], [-s, c]])
    pw = robot.J_w_pinv[:, 0]
    rows = [
        robot.J_lv_pinv @ (rot_t @ ref.velocity),
        robot.J_lv_pinv @ (rot_t @ (gains.K_r_matrix @ e_r)),
        pw * ref.heading_rate,
        pw * (gains.K_phi * e_phi),
    ]
    return np.stack(rows if position_first else rows[2:] + rows[:2])


@pytest.mark.parametrize("robot_name", ROBOT_NAMES)
@pytest.mark.parametrize("priority", ["position", "heading"])
def test_batched_law_equals_the_scalar_law_bit_for_bit(robot_name: str, priority: str) -> None:
    """A batch of 300, its rows one by one and the controller: the scalar code's bits."""
    rng = np.random.default_rng(2)
    robot = robot_design(robot_name).robot
    gains = Gains(np.array([[1.5, 0.2], [0.2, 0.8]]), 2.5)
    ctrl = TrackingController(robot, gains, priority)  # type: ignore[arg-type]
    first = priority == "position"
    b = 300
    pose = rng.normal(0, 2, (b, 3)) * rng.choice([1e-3, 1.0, 30.0], (b, 1))
    pos, vel = rng.normal(0, 1, (b, 2)), rng.normal(0, 1, (b, 2))
    head, rate = rng.normal(0, 3, b), rng.normal(0, 1, b)
    batch = controller_contributions(pose, pos, vel, head, rate, robot, gains, first)
    for i in range(b):
        ref = ReferenceSample(0.0, pos[i], vel[i], float(head[i]), float(rate[i]))
        p = (float(pose[i, 0]), float(pose[i, 1]), float(pose[i, 2]))
        expected = scalar_contributions(robot, gains, p, ref, first)
        one = controller_contributions(
            pose[i : i + 1], pos[i : i + 1], vel[i : i + 1], head[i : i + 1], rate[i : i + 1],
            robot, gains, first,
        )  # fmt: skip
        assert batch[i].tobytes() == expected.tobytes(), i
        assert one[0].tobytes() == expected.tobytes(), i
        rows, e_r, e_phi = ctrl.contributions(p, ref)
        assert rows.tobytes() == expected.tobytes(), i
        assert e_r.tolist() == [pos[i, 0] - p[0], pos[i, 1] - p[1]]
        assert e_phi == python_wrap(float(head[i]) - p[2])


@pytest.mark.parametrize("priority", ["position", "heading"])
def test_twist_tasks_equal_the_single_layer(priority: str) -> None:
    rng = np.random.default_rng(2)
    robot = OmniRobot.paper(wheel_radius_m=0.055)
    layer = SafetyLayer(robot, priority)  # type: ignore[arg-type]
    b = 300
    cmd, ff = rng.normal(0, 1, (b, 3)), rng.normal(0, 1, (b, 3))
    q = np.empty((b, 4, 3))
    plv, pw = np.ascontiguousarray(robot.J_lv_pinv), np.ascontiguousarray(robot.J_w_pinv[:, 0])
    twist_tasks_compiled(cmd, ff, plv, pw, priority == "position", q)
    for i in range(b):
        np.testing.assert_array_equal(q[i], layer.twist_contributions(cmd[i], ff[i]))


@pytest.mark.parametrize("robot_name", ROBOT_NAMES)
def test_compiled_products_equal_numpys_stacked_matmul(robot_name: str) -> None:
    """The law's products, compiled, against ``np.matmul`` on the stacks the envs once used.

    ``K_r e_r``, ``R(φ)ᵀ`` of it and of ``ṙ_d``, and ``J_lv⁺`` of both, each a BLAS product of
    numpy's (OpenBLAS fuses multiply-adds): 10⁵ robots with zeros, signed zeros and wide
    magnitudes, for two gains.
    """
    rng = np.random.default_rng(5)
    robot = robot_design(robot_name).robot
    b = 100_000
    for gains in (Gains(), Gains(np.array([[1.5, 0.2], [0.2, 0.8]]), 2.5)):
        pose = rng.normal(0, 2, (b, 3)) * rng.choice([1e-6, 1.0, 1e3], (b, 1))
        pose[rng.random(b) < 0.02, 2] = 0.0
        ref_pos = rng.normal(0, 2, (b, 2))
        ref_pos[rng.random(b) < 0.02] = pose[:1, :2]
        ref_pos[:100] = pose[:100, :2]  # zero position errors
        ref_vel = rng.normal(0, 1, (b, 2)) * rng.choice([0.0, 1e-3, 1.0, 30.0], (b, 1))
        ref_vel[rng.random((b, 2)) < 0.01] = -0.0
        c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        ops = controller_operands(robot, gains, True)
        ref = reference_rows(ref_pos, ref_vel, np.zeros(b), np.zeros(b))
        t = controller_terms(pose, (c, s), np.arange(b), ref, ops)
        rot_t = np.stack([np.stack([c, s], 1), np.stack([-s, c], 1)], 1)
        world = np.empty((2, b, 2, 1))
        world[0, :, :, 0] = ref_vel
        np.matmul(gains.K_r_matrix, (ref_pos - pose[:, :2])[:, :, None], out=world[1])
        body = np.matmul(rot_t, world)
        q_pos = np.matmul(robot.J_lv_pinv, body)
        assert t.body.tobytes() == np.moveaxis(body[..., 0], 0, 1).copy().tobytes()
        assert t.q_pos.tobytes() == np.moveaxis(q_pos[..., 0], 0, 1).copy().tobytes()
