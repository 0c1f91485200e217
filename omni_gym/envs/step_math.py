"""The env's per-step math, written once as compiled kernels over a batch of robots.

Sensed pose, true errors, reward terms, observation: each formula is one inlined function
holding its loop over the robots, called by :func:`post_step` and :func:`observe_start`; with
``OMNI_GYM_JIT=0`` the same IEEE operations run in the same order, so results depend neither on
the switch nor on the batch size. ``math.hypot`` and ``**`` are avoided (``‖e_r‖`` is
``sqrt(ex·ex + ey·ey)``, ``‖Δa‖²`` a sum of products): the first single env's operations,
whose numbers the leaderboard records.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from omni_gym.compiler import jit, jit_inline
from omni_gym.control.references import reference_columns
from omni_gym.control.tracking_math import wrap_angle
from omni_gym.envs.config import EnvConfig
from omni_gym.envs.spec import (
    HEADING_REWARD_SCALE_RAD,
    OBS_BOUND,
    POSITION_REWARD_SCALE_M,
    POSITION_SCALE_M,
)
from omni_gym.sim.periods import slip_rows
from omni_gym.types import Float32Array, FloatArray, IntArray

#: Entries of the constants array (:func:`step_constants`).
(
    C_INV_POSITION, C_INV_PI, C_INV_SPEED, C_MAX_RATE, C_INV_LIMIT, C_BOUND, C_W_POSITION,
    C_W_HEADING, C_W_CLIP, C_W_RATE, C_POSITION_SCALE, C_HEADING_SCALE, C_LIMIT, C_MAX_ERROR,
    C_NOISE_POSITION, C_NOISE_HEADING,
) = range(16)  # fmt: skip
#: Rows of the ``sensed`` array the kernels write (one column per robot): the sensed pose and
#: its ``cos φ``, ``sin φ``, the true errors, the four reward terms and their sum.
(
    S_X, S_Y, S_PHI, S_COS, S_SIN, S_E_POS, S_E_HEADING, S_POSITION, S_HEADING, S_CLIP, S_RATE,
    S_REWARD,
) = range(12)  # fmt: skip
#: Number of rows of ``sensed``.
SENSED_ROWS = 12

__all__ = [
    "SENSED_ROWS",
    "errors_rows",
    "measure_rows",
    "observe_rows",
    "observe_start",
    "post_step",
    "reward_rows",
    "step_constants",
]


@jit_inline
def world_to_body(c: float, s: float, x: float, y: float) -> tuple[float, float]:
    """The world-frame ``(x, y)`` in the body frame at heading ``φ`` (``c, s = cos φ, sin φ``)."""
    return c * x + s * y, -s * x + c * y


@jit_inline
def measure_rows(
    poses: FloatArray,
    bias: FloatArray,
    noise: FloatArray,
    consts: FloatArray,
    sensed: FloatArray,
) -> None:
    """Every robot's sensed pose (true pose, white noise, the episode's bias), ``cos φ``, ``sin φ``.

    ``noise``: standard-normal draws ``(B, 3)`` (scaled by the standard deviations of
    ``consts``), or ``(0, 3)`` for none. Robot ``b``'s go to column ``b`` of ``sensed``.
    """
    for b in range(poses.shape[0]):
        mx, my, mphi = poses[b, 0], poses[b, 1], poses[b, 2]
        if noise.shape[0] > 0:
            std_m, std_rad = consts[C_NOISE_POSITION], consts[C_NOISE_HEADING]
            mx = mx + std_m * noise[b, 0]
            my = my + std_m * noise[b, 1]
            mphi = mphi + std_rad * noise[b, 2]
        sensed[S_X, b] = mx + bias[b, 0]
        sensed[S_Y, b] = my + bias[b, 1]
        sensed[S_PHI, b] = mphi
        sensed[S_COS, b] = math.cos(mphi)
        sensed[S_SIN, b] = math.sin(mphi)


@jit_inline
def errors_rows(
    poses: FloatArray,
    flat: IntArray,
    ref_pos: FloatArray,
    ref_heading: FloatArray,
    sensed: FloatArray,
) -> None:
    """Every robot's true errors ``‖r_d − r‖``, ``wrap(φ_d − φ)`` at its point ``flat[b]``."""
    for b in range(flat.shape[0]):
        k = flat[b]
        ex, ey = ref_pos[k, 0] - poses[b, 0], ref_pos[k, 1] - poses[b, 1]
        sensed[S_E_POS, b] = math.sqrt(ex * ex + ey * ey)
        sensed[S_E_HEADING, b] = wrap_angle(ref_heading[k] - poses[b, 2])


@jit_inline
def reward_rows(
    cmd: FloatArray,
    action: FloatArray,
    prev: FloatArray,
    consts: FloatArray,
    sensed: FloatArray,
) -> None:
    """Every robot's named reward terms and their sum, from its errors in ``sensed``.

    ``(position, heading, clip, command_rate)``: ``w_p (1 − tanh(e_pos / s_p))``,
    ``w_h (1 − tanh(|e_φ| / s_h))``, ``−w_c max_i(|q̇_cmd,i| − q̇_max)⁺ / q̇_max`` and
    ``−w_r ‖a − a_prev‖² / 3``, summed in that order.
    """
    for b in range(cmd.shape[0]):
        peak = abs(cmd[b, 0])
        for i in range(1, cmd.shape[1]):
            peak = max(peak, abs(cmd[b, i]))
        limit = consts[C_LIMIT]
        excess = max(0.0, peak - limit) / limit
        d0 = action[b, 0] - prev[b, 0]
        d1 = action[b, 1] - prev[b, 1]
        d2 = action[b, 2] - prev[b, 2]
        da2 = d0 * d0 + d1 * d1 + d2 * d2
        e_pos, e_head = sensed[S_E_POS, b], sensed[S_E_HEADING, b]
        t_pos = consts[C_W_POSITION] * (1.0 - math.tanh(e_pos / consts[C_POSITION_SCALE]))
        t_head = consts[C_W_HEADING] * (1.0 - math.tanh(abs(e_head) / consts[C_HEADING_SCALE]))
        t_clip = -consts[C_W_CLIP] * excess
        t_rate = -consts[C_W_RATE] * da2 / 3.0
        sensed[S_POSITION, b], sensed[S_HEADING, b] = t_pos, t_head
        sensed[S_CLIP, b], sensed[S_RATE, b] = t_clip, t_rate
        sensed[S_REWARD, b] = t_pos + t_head + t_clip + t_rate


@jit_inline
def observe_rows(
    sensed: FloatArray,
    flat: IntArray,
    wheels: FloatArray,
    prev: FloatArray,
    points: IntArray,
    ref_pos: FloatArray,
    ref_heading: FloatArray,
    ref_vel: FloatArray,
    ref_rate: FloatArray,
    consts: FloatArray,
    row: FloatArray,
    out: Float32Array,
) -> None:
    """Every robot's observation, robot ``b``'s into ``out[b]`` (the env docstring's table).

    From its sensed pose at the points ``flat[b] + points[j]``; ``row`` is float64 scratch.
    """
    for b in range(flat.shape[0]):
        k = flat[b]
        x, y, phi = sensed[S_X, b], sensed[S_Y, b], sensed[S_PHI, b]
        cb, sb = sensed[S_COS, b], sensed[S_SIN, b]
        inv_p, inv_pi, inv_v = consts[C_INV_POSITION], consts[C_INV_PI], consts[C_INV_SPEED]
        bound = np.float32(consts[C_BOUND])
        n_pts = points.shape[0]
        nw = wheels.shape[1]
        col_w = 3 + 3 * n_pts
        for j in range(n_pts):
            p = k + points[j]
            bx, by = world_to_body(cb, sb, ref_pos[p, 0] - x, ref_pos[p, 1] - y)
            col = 0 if j == 0 else 3 + 3 * j
            row[col] = bx * inv_p
            row[col + 1] = by * inv_p
            row[col + 2] = wrap_angle(ref_heading[p] - phi) * inv_pi
        bx, by = world_to_body(cb, sb, ref_vel[k, 0], ref_vel[k, 1])
        row[3] = bx * inv_v
        row[4] = by * inv_v
        row[5] = ref_rate[k] / consts[C_MAX_RATE]
        inv_lim = consts[C_INV_LIMIT]
        for i in range(nw):
            row[col_w + i] = wheels[b, i] * inv_lim
        for i in range(3):
            row[col_w + nw + i] = prev[b, i]
        row[col_w + nw + 3] = cb
        row[col_w + nw + 4] = sb
        for i in range(out.shape[1]):
            v = np.float32(row[i])
            out[b, i] = max(min(v, bound), -bound)


@jit
def observe_start(
    poses: FloatArray,
    bias: FloatArray,
    noise: FloatArray,
    wheels: FloatArray,
    prev: FloatArray,
    flat: IntArray,
    points: IntArray,
    ref: FloatArray,
    consts: FloatArray,
    sensed: FloatArray,
    obs: Float32Array,
) -> None:
    """What a reset reports of ``B`` robots: sensed pose, true errors, observation.

    Args:
        poses: True poses (B, 3).
        bias: Sensor biases (B, 2).
        noise: Standard-normal sensor draws (B, 3), or (0, 3) for none.
        wheels: Measured wheel speeds (B, n).
        prev: Previous actions the observations show (B, 3).
        flat: Row of each robot's current reference point in the flat references (B,).
        points: Offsets ``0, l_1, …, l_L`` of the current and look-ahead points.
        ref: Flat references (R, REF_COLUMNS), columns ``REF_*``.
        consts: :func:`step_constants`.
        sensed: Out: rows ``S_X`` … ``S_E_HEADING`` (``(SENSED_ROWS, B)``; the reward rows
            are not written).
        obs: Out: observations, float32 (B, obs_dim).
    """
    row = np.empty(obs.shape[1])
    ref_pos, ref_vel, ref_heading, ref_rate = reference_columns(ref)
    measure_rows(poses, bias, noise, consts, sensed)
    errors_rows(poses, flat, ref_pos, ref_heading, sensed)
    observe_rows(
        sensed, flat, wheels, prev, points, ref_pos, ref_heading, ref_vel, ref_rate, consts,
        row, obs,
    )  # fmt: skip


@jit
def post_step(
    poses: FloatArray,
    bias: FloatArray,
    noise: FloatArray,
    wheels: FloatArray,
    cmd: FloatArray,
    action: FloatArray,
    prev: FloatArray,
    obs_prev: FloatArray,
    row_base: IntArray,
    steps: IntArray,
    points: IntArray,
    ref: FloatArray,
    consts: FloatArray,
    wheel_rows: FloatArray,
    vel: FloatArray,
    sensed: FloatArray,
    terminated: Any,
    obs: Float32Array,
    slip: FloatArray,
) -> None:
    """Everything an env computes after the physics, for ``B`` robots.

    :func:`errors_rows`, :func:`measure_rows`, :func:`reward_rows`, the termination (``e_pos``
    beyond ``consts[C_MAX_ERROR]``), :func:`observe_rows` and the physics' wheel slip
    (:func:`~omni_gym.sim.periods.slip_rows`).

    Args:
        poses: True poses (B, 3).
        bias: Sensor biases (B, 2).
        noise: Standard-normal sensor draws (B, 3), or (0, 3) for none.
        wheels: Measured wheel speeds (B, n).
        cmd: Wheel commands of the step (B, n).
        action: This step's actions (B, 3).
        prev: The previous actions (B, 3), for the command-rate term.
        obs_prev: The previous actions the observations show (zero where just reset).
        row_base: Row of each robot's first reference point in the flat references (B,).
        steps: Each robot's step count (B,), its current point's row ``row_base + steps``.
        points: Offsets of the current and look-ahead points.
        ref: Flat references (R, REF_COLUMNS), columns ``REF_*``.
        consts: :func:`step_constants`.
        wheel_rows: The physics' wheel rows (:meth:`~.BatchOmniPhysics.slip_operands`).
        vel: The true world velocities (B, 3) (likewise).
        sensed: Out: ``(SENSED_ROWS, B)``, rows ``S_*``.
        terminated: Out: whether ``e_pos`` exceeds the termination error (B,), bool.
        obs: Out: observations, float32 (B, obs_dim).
        slip: Out: every wheel's slip (B, n), m/s.
    """
    row = np.empty(obs.shape[1])
    flat = row_base + steps
    ref_pos, ref_vel, ref_heading, ref_rate = reference_columns(ref)
    max_err = consts[C_MAX_ERROR]
    errors_rows(poses, flat, ref_pos, ref_heading, sensed)
    measure_rows(poses, bias, noise, consts, sensed)
    # Without noise the sensed heading is the true one: its cos and sin serve the slip.
    trig = sensed[S_COS : S_SIN + 1] if noise.shape[0] == 0 else sensed[:0]
    slip_rows(wheel_rows, poses, vel, wheels, trig, slip)
    reward_rows(cmd, action, prev, consts, sensed)
    for b in range(flat.shape[0]):
        terminated[b] = sensed[S_E_POS, b] > max_err
    observe_rows(
        sensed, flat, wheels, obs_prev, points, ref_pos, ref_heading, ref_vel, ref_rate,
        consts, row, obs,
    )  # fmt: skip


def step_constants(cfg: EnvConfig, limit_rad_s: float) -> FloatArray:
    """The ``consts`` of the kernels (entries ``C_*``) for ``cfg`` and ``q̇_max`` ``limit_rad_s``.

    The observation's reciprocals are formed as the first single env formed them
    (``1 / scale``, then products), so its numbers stay those of the leaderboard.
    """
    w = cfg.reward_weights
    consts = np.empty(16)
    consts[C_INV_POSITION] = 1.0 / POSITION_SCALE_M
    consts[C_INV_PI] = 1.0 / math.pi
    consts[C_INV_SPEED] = 1.0 / cfg.max_linear_speed_m_s
    consts[C_MAX_RATE] = cfg.max_angular_speed_rad_s
    consts[C_INV_LIMIT] = 1.0 / limit_rad_s
    consts[C_BOUND] = OBS_BOUND
    consts[C_W_POSITION], consts[C_W_HEADING] = w.position, w.heading
    consts[C_W_CLIP], consts[C_W_RATE] = w.clip, w.command_rate
    consts[C_POSITION_SCALE] = POSITION_REWARD_SCALE_M
    consts[C_HEADING_SCALE] = HEADING_REWARD_SCALE_RAD
    consts[C_LIMIT] = limit_rad_s
    consts[C_MAX_ERROR] = cfg.max_position_error_m
    consts[C_NOISE_POSITION] = cfg.pose_noise_std_m
    consts[C_NOISE_HEADING] = cfg.heading_noise_std_rad
    return consts
