"""Ideal-actuator kinematic simulator: the reference model for the physics and the paper's claims.

The robot obeys eqs. (9)-(10) exactly: the wheels turn at the commanded speeds (after the
actuator's clip to ``±q̇_max``, which only matters for the ``clip`` strategy), and the body twist
is ``J q̇``. The command is held over each step (zero-order hold) and the pose is advanced by the
exact SE(2) exponential of the constant body twist, so the only discretisation is the hold.

Run ``python -m omni_gym.benchmark.kinematic`` for the comparison of the strategies on the
paper's circle.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from omni_gym.control.controller import PRIORITIES, Gains, Priority, TrackingController
from omni_gym.control.saturation import STRATEGIES, Strategy
from omni_gym.control.trajectories import Circle, Trajectory
from omni_gym.model.robot import OmniRobot
from omni_gym.types import FloatArray
from omni_gym.validation import check_positive, finite_vector


@dataclass(frozen=True)
class KinematicRollout:
    """A closed-loop run of controller and trajectory with ideal actuators.

    All arrays have a leading time axis of length ``T + 1`` (states) or ``T`` (commands).

    Attributes:
        t: Times of the states (s), (T+1,).
        pose: Robot pose ``(x, y, φ)`` (T+1, 3); ``φ`` is not wrapped.
        e_r: Position error in the world frame (m), (T+1, 2), eq. (16).
        e_phi: Wrapped heading error (rad), (T+1,), eq. (17).
        wheel_cmd: The controller's command ``q̇_d`` (rad/s), (T, n).
        wheel_applied: What the wheels turned at after the actuator's clip (rad/s), (T, n).
        twist_applied: The body twist those wheel speeds produce, ``J q̇`` (T, 3).
        ref_velocity: ``ṙ_d`` in the world frame at each command (T, 2).
        ref_heading_rate: ``φ̇_d`` at each command (T,).
        scales: Per-task scales, (T, N).
        task_names: Task names by priority.
        V1: ``½ e_rᵀ K_r e_r``, eq. (34), (T+1,).
        V2: ``½ K_φ e_φ²``, eq. (35), (T+1,).
    """

    t: FloatArray
    pose: FloatArray
    e_r: FloatArray
    e_phi: FloatArray
    wheel_cmd: FloatArray
    wheel_applied: FloatArray
    twist_applied: FloatArray
    ref_velocity: FloatArray
    ref_heading_rate: FloatArray
    scales: FloatArray
    task_names: tuple[str, ...]
    V1: FloatArray
    V2: FloatArray

    @property
    def position_error(self) -> FloatArray:
        """``‖e_r‖`` (m) at each state."""
        return np.asarray(np.hypot(self.e_r[:, 0], self.e_r[:, 1]))

    def position_feedback_direction_error(self, k_r: FloatArray) -> FloatArray:
        """Angle (rad) between the realised and the commanded position feedback, per command.

        The realised feedback is the world-frame velocity minus the feed-forward,
        ``R(φ) J_lv q̇ − ṙ_d``; the commanded one is ``K_r e_r``. A prioritized strategy may
        only *scale* it (angle 0); anything else corrupts the position task.
        """
        phi = self.pose[:-1, 2]
        c, s = np.cos(phi), np.sin(phi)
        vx, vy = self.twist_applied[:, 0], self.twist_applied[:, 1]
        real = np.stack([c * vx - s * vy, s * vx + c * vy], axis=1) - self.ref_velocity
        want = self.e_r[:-1] @ np.asarray(k_r).T
        cross = want[:, 0] * real[:, 1] - want[:, 1] * real[:, 0]
        dot = np.sum(want * real, axis=1)
        # math.atan2, not np.arctan2: numpy's AVX-512 arctan2 rounds otherwise than libm's.
        return np.abs([math.atan2(y, x) for y, x in zip(cross.tolist(), dot.tolist(), strict=True)])


def se2_step(pose: Sequence[float], twist_body: Sequence[float], dt: float) -> FloatArray:
    """Advance a pose by a constant body twist over ``dt``, exactly (SE(2) exponential).

    Args:
        pose: ``(x, y, φ)`` in the world frame.
        twist_body: ``(ᴮv_x, ᴮv_y, ω)``.
        dt: Duration (s).
    """
    x, y, phi = (float(v) for v in pose)
    vx, vy, w = (float(v) for v in twist_body)
    th = w * dt
    if abs(th) < 1e-9:
        a, b = dt * (1.0 - th * th / 6.0), dt * th / 2.0
    else:
        a, b = math.sin(th) / w, (1.0 - math.cos(th)) / w
    dx_b, dy_b = a * vx - b * vy, b * vx + a * vy
    c, s = math.cos(phi), math.sin(phi)
    return np.array([x + c * dx_b - s * dy_b, y + s * dx_b + c * dy_b, phi + th])


def simulate_kinematic(
    controller: TrackingController,
    trajectory: Trajectory,
    initial_pose: Sequence[float],
    duration_s: float,
    dt_s: float = 0.01,
    plant: OmniRobot | None = None,
) -> KinematicRollout:
    """Run the closed loop of ``controller`` on ``trajectory`` with ideal actuators.

    Args:
        controller: The tracking controller (its robot model computes the command).
        trajectory: The reference.
        initial_pose: Start pose ``(x, y, φ)``.
        duration_s: Simulated time (s).
        dt_s: Control period and hold time (s).
        plant: The robot actually driven (default: the controller's own model); a different one
            models calibration mismatch.

    Raises:
        ValueError: On a non-positive duration or step, or a pose that is not three finite
            real numbers (booleans and strings are refused).
    """
    check_positive(duration_s=duration_s, dt_s=dt_s)
    pose = np.array(finite_vector(initial_pose, 3, "initial_pose"))  # no bool or string
    robot = plant if plant is not None else controller.robot
    if robot.n_wheels != controller.robot.n_wheels:
        raise ValueError("plant and controller robot must have the same number of wheels")
    steps = round(duration_s / dt_s)
    limit = robot.wheel_speed_limit_rad_s
    names = controller.task_names
    n, n_tasks = robot.n_wheels, len(names)
    poses = np.empty((steps + 1, 3))
    e_r = np.empty((steps + 1, 2))
    e_phi = np.empty(steps + 1)
    cmd = np.empty((steps, n))
    applied = np.empty((steps, n))
    twist = np.empty((steps, 3))
    ref_vel = np.empty((steps, 2))
    ref_rate = np.empty(steps)
    scales = np.empty((steps, n_tasks))
    t = np.arange(steps + 1, dtype=np.float64) * dt_s
    poses[0] = pose
    for k in range(steps):
        ref = trajectory.sample(t[k])
        out = controller.compute(poses[k], ref)
        e_r[k], e_phi[k] = out.e_r, out.e_phi
        ref_vel[k], ref_rate[k] = ref.velocity, ref.heading_rate
        cmd[k] = out.wheel_speeds
        applied[k] = np.clip(out.wheel_speeds, -limit, limit)
        scales[k] = out.scales
        twist[k] = robot.forward_kinematics(applied[k])
        poses[k + 1] = se2_step(poses[k], twist[k], dt_s)
    e_r[steps], e_phi[steps] = controller.errors(poses[steps], trajectory.sample(t[steps]))
    k_r = controller.gains.K_r_matrix
    v1 = np.asarray(0.5 * np.einsum("ti,ij,tj->t", e_r, k_r, e_r), dtype=np.float64)
    v2 = np.asarray(0.5 * controller.gains.K_phi * e_phi**2, dtype=np.float64)
    return KinematicRollout(
        t, poses, e_r, e_phi, cmd, applied, twist, ref_vel, ref_rate, scales, names, v1, v2
    )


#: The paper's experiment in kinematic form: the circle with constant heading, started 2 m off
#: the reference (on the far side of the circle) with a 90° heading error, so that the position
#: feedback alone asks for several times the wheel-speed limit.
PAPER_INITIAL_POSE = (-1.0, 0.0, math.pi / 2)
PAPER_DURATION_S = 40.0


def compare_strategies(
    strategies: Sequence[Strategy] = STRATEGIES,
    priorities: Sequence[Priority] = PRIORITIES,
    duration_s: float = PAPER_DURATION_S,
    dt_s: float = 0.01,
) -> list[dict[str, float | str]]:
    """Kinematic comparison of every strategy and priority on the paper's circle.

    Returns:
        One row per (strategy, priority) with RMS and final errors, the worst increase of the
        high-priority Lyapunov function and the peak commanded ``‖q̇‖∞ / q̇_max``.
    """
    robot = OmniRobot.paper()
    limit = robot.wheel_speed_limit_rad_s
    rows: list[dict[str, float | str]] = []
    for priority in priorities:
        for strategy in strategies:
            ctrl = TrackingController(robot, Gains(), priority, strategy)
            roll = simulate_kinematic(ctrl, Circle(), PAPER_INITIAL_POSE, duration_s, dt_s)
            v_high = roll.V1 if priority == "position" else roll.V2
            fb_error = roll.position_feedback_direction_error(ctrl.gains.K_r_matrix)
            rows.append(
                {
                    "strategy": strategy,
                    "priority": priority,
                    "rms_pos_m": float(np.sqrt(np.mean(roll.position_error**2))),
                    "final_pos_m": float(roll.position_error[-1]),
                    "rms_heading_rad": float(np.sqrt(np.mean(roll.e_phi**2))),
                    "final_heading_rad": float(abs(roll.e_phi[-1])),
                    "max_rise_high_priority_V": float(max(0.0, np.max(np.diff(v_high)))),
                    "max_pos_fb_direction_error_deg": float(np.degrees(np.max(fb_error))),
                    "peak_cmd_ratio": float(np.max(np.abs(roll.wheel_cmd)) / limit),
                }
            )
    return rows


def format_table(rows: Sequence[dict[str, float | str]]) -> str:
    """Render rows of equal keys as a Markdown table (floats with 4 significant digits)."""
    if not rows:
        return ""
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for row in rows:
        cells = [f"{v:.4g}" if isinstance(v, float) else str(v) for v in row.values()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the kinematic strategy comparison on the paper's circle."""
    parser = argparse.ArgumentParser(
        prog="python -m omni_gym.benchmark.kinematic",
        description="Compare saturation strategies on the paper's circle with ideal actuators.",
    )
    parser.add_argument("--duration", type=float, default=PAPER_DURATION_S, help="seconds")
    parser.add_argument("--dt", type=float, default=0.01, help="control period, seconds")
    args = parser.parse_args(argv)
    rows = compare_strategies(duration_s=args.duration, dt_s=args.dt)
    print(format_table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
