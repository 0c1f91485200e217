"""Batched math of the vector envs, to the last bit of the single env's scalar formulas.

Each function evaluates, on arrays with a leading batch axis, what the single
:class:`~omni_gym.envs.omni_track.OmniTrackEnv` and its controller compute for one robot, with
the same IEEE operations in the same order, so that robot ``k`` of the vector env follows the
single env bit for bit. The residual env's controller terms are matrix products
(``J_lv⁺ R(φ)ᵀ ṙ_d`` and so on) that the single env computes with ``@``, which BLAS evaluates with
fused multiply-adds; the batch uses ``np.matmul`` on stacks of the same operands, which makes the
same BLAS call per robot. (The single env's scalar formulas avoid what numpy cannot reproduce
cheaply: ``math.hypot`` and ``**``, i.e. C's ``pow``, are written as products and ``sqrt``;
``math.tanh`` is :func:`omni_gym.compiler.tanh_array`.)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from omni_gym.compiler import jit, jit_inline
from omni_gym.control.controller import Gains
from omni_gym.model.robot import OmniRobot

FloatArray = NDArray[np.float64]
Float32Array = NDArray[np.float32]
IntArray = NDArray[np.int64]

TWO_PI = 2.0 * math.pi


# ------------------------------------------------------------------------------------------
# Pure batched math
# ------------------------------------------------------------------------------------------


def wrap_angles(angle: FloatArray) -> FloatArray:
    """Wrap angles to ``[−π, π)`` with the float operations of the single env's ``_wrap``.

    Python's ``%`` on floats is C's ``fmod`` (exact) with the sign fixed up: a negative
    remainder gets ``+ 2π``, a zero one becomes ``+0.0``. ``r + [r < 0]·2π`` does both (adding
    ``0.0`` leaves every other value as it is), in cheaper calls than ``np.remainder``.
    """
    r = np.fmod(np.add(angle, math.pi, dtype=np.float64), TWO_PI)
    r = r + np.less(r, 0.0) * TWO_PI
    return np.asarray(r - math.pi, dtype=np.float64)


def controller_contributions(
    pose: FloatArray,
    ref_position: FloatArray,
    ref_velocity: FloatArray,
    ref_heading: FloatArray,
    ref_rate: FloatArray,
    robot: OmniRobot,
    gains: Gains,
    position_first: bool = True,
    cos_sin: tuple[FloatArray, FloatArray] | None = None,
) -> FloatArray:
    """The tracking law's four tasks for a batch of robots, eqs. (30)-(33) or (36)-(39).

    ``J_lv⁺ R(φ)ᵀ ṙ_d``, ``J_lv⁺ R(φ)ᵀ K_r e_r``, ``J_w⁺ φ̇_d`` and ``J_w⁺ K_φ e_φ`` (the body-frame
    rotation of the controller module's docstring), by priority. The matrix products go through
    ``np.matmul`` on stacks of the operands :meth:`TrackingController.contributions` multiplies,
    so every row equals it bit for bit.

    Args:
        pose: Measured poses ``(x, y, φ)``, (B, 3).
        ref_position: ``r_d`` (B, 2), world frame.
        ref_velocity: ``ṙ_d`` (B, 2), world frame.
        ref_heading: ``φ_d`` (B,).
        ref_rate: ``φ̇_d`` (B,).
        robot: The robot model the controller assumes.
        gains: ``K_r`` and ``K_φ``.
        position_first: Eqs. (30)-(33) order, else (36)-(39).
        cos_sin: ``cos φ`` and ``sin φ`` if already computed.

    Returns:
        Contributions (B, 4, n).
    """
    phi = pose[:, 2]
    c, s = (np.cos(phi), np.sin(phi)) if cos_sin is None else cos_sin
    rot_t = np.empty((len(phi), 2, 2))  # R(φ)ᵀ: world → body
    rot_t[:, 0, 0] = c
    rot_t[:, 0, 1] = s
    rot_t[:, 1, 0] = -s
    rot_t[:, 1, 1] = c
    e_r = ref_position - pose[:, :2]
    e_phi = wrap_angles(ref_heading - phi)
    plv = robot.J_lv_pinv
    pw = robot.J_w_pinv[:, 0]
    body_ff = np.matmul(rot_t, ref_velocity[:, :, None])
    body_fb = np.matmul(rot_t, np.matmul(gains.K_r_matrix, e_r[:, :, None]))
    q_pos_ff = np.matmul(plv, body_ff)[:, :, 0]
    q_pos_fb = np.matmul(plv, body_fb)[:, :, 0]
    q_head_ff = pw * ref_rate[:, None]
    q_head_fb = pw * (gains.K_phi * e_phi)[:, None]
    rows = (
        (q_pos_ff, q_pos_fb, q_head_ff, q_head_fb)
        if position_first
        else (q_head_ff, q_head_fb, q_pos_ff, q_pos_fb)
    )
    return np.stack(rows, axis=1)


@jit_inline
def _wrap_scalar(angle: float) -> float:
    """The single env's ``_wrap``: numba's float ``%`` is CPython's (``fmod``, sign fixed)."""
    return (angle + math.pi) % TWO_PI - math.pi


@jit_inline
def _observe_row(
    b: int,
    x: float,
    y: float,
    phi: float,
    cb: float,
    sb: float,
    k: int,
    wheels: FloatArray,
    prev: FloatArray,
    points: IntArray,
    ref_pos: FloatArray,
    ref_heading: FloatArray,
    ref_vel: FloatArray,
    ref_rate: FloatArray,
    scales: FloatArray,
    row: FloatArray,
    out: Float32Array,
) -> None:
    """Row ``b`` of :func:`observe_compiled` (``row`` is float64 scratch of the row's size)."""
    inv_p, inv_pi, inv_v, max_rate, inv_lim = scales[0], scales[1], scales[2], scales[3], scales[4]
    bound = np.float32(scales[5])
    n_pts = points.shape[0]
    nw = wheels.shape[1]
    col_w = 3 + 3 * n_pts
    for j in range(n_pts):
        p = k + points[j]
        ex, ey = ref_pos[p, 0] - x, ref_pos[p, 1] - y
        col = 0 if j == 0 else 3 + 3 * j
        row[col] = (cb * ex + sb * ey) * inv_p
        row[col + 1] = (-sb * ex + cb * ey) * inv_p
        row[col + 2] = _wrap_scalar(ref_heading[p] - phi) * inv_pi
    vx, vy = ref_vel[k, 0], ref_vel[k, 1]
    row[3] = (cb * vx + sb * vy) * inv_v
    row[4] = (-sb * vx + cb * vy) * inv_v
    row[5] = ref_rate[k] / max_rate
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
def observe_compiled(
    meas: FloatArray,
    c: FloatArray,
    s: FloatArray,
    wheels: FloatArray,
    prev: FloatArray,
    flat: IntArray,
    points: IntArray,
    ref_pos: FloatArray,
    ref_heading: FloatArray,
    ref_vel: FloatArray,
    ref_rate: FloatArray,
    scales: FloatArray,
    out: Float32Array,
) -> None:
    """The single env's observation of ``B`` robots into ``out`` (B, obs_dim), compiled.

    Row ``b`` holds, with the single env's float operations and order: the body-frame position
    error and the wrapped heading error at the reference point, the feed-forward velocities,
    the same errors at each look-ahead point, the wheel speeds, the previous action and
    ``(cos φ, sin φ)``, scaled, cast to float32 and clipped to ``±scales[5]``.

    Args:
        meas: Measured poses (B, 3).
        c: ``cos φ`` of the measured headings (B,).
        s: ``sin φ`` of the measured headings (B,).
        wheels: Measured wheel speeds (B, n).
        prev: Previous actions (B, 3).
        flat: Row of each robot's current reference point in the flat reference arrays (B,).
        points: Offsets ``0, l_1, …, l_L`` of the current and look-ahead points.
        ref_pos: Flat reference positions (R, 2).
        ref_heading: Flat reference headings (R,).
        ref_vel: Flat reference velocities (R, 2).
        ref_rate: Flat reference heading rates (R,).
        scales: ``(1/position scale, 1/π, 1/max speed, max angular speed, 1/q̇_max, bound)``.
        out: Destination, float32 (B, 6 + 3 L + n + 5).
    """
    row = np.empty(out.shape[1])
    for b in range(flat.shape[0]):
        _observe_row(
            b, meas[b, 0], meas[b, 1], meas[b, 2], c[b], s[b], flat[b], wheels, prev, points,
            ref_pos, ref_heading, ref_vel, ref_rate, scales, row, out,
        )  # fmt: skip


@jit
def post_step_compiled(
    poses: FloatArray,
    bias: FloatArray,
    noise: FloatArray,
    wheels: FloatArray,
    cmd: FloatArray,
    action: FloatArray,
    prev: FloatArray,
    flat: IntArray,
    points: IntArray,
    ref_pos: FloatArray,
    ref_heading: FloatArray,
    ref_vel: FloatArray,
    ref_rate: FloatArray,
    scales: FloatArray,
    reward_consts: FloatArray,
    measured: FloatArray,
    cs: FloatArray,
    errors: FloatArray,
    terms: FloatArray,
    reward: FloatArray,
    terminated: Any,
    obs: Float32Array,
    obs_prev: FloatArray,
) -> None:
    """Everything the single env computes after the physics, for ``B`` robots, compiled.

    Per robot, with the single env's operations and order: the measured pose (true pose plus
    ``noise`` (already scaled; empty for none) plus the bias) and its ``cos φ``, ``sin φ``
    (``math.cos``/``math.sin``, as the single env); the true errors ``‖r_d − r‖`` (as
    ``sqrt(ex² + ey²)``) and ``wrap(φ_d − φ)``; the four reward terms of the env docstring and
    their sum; termination; the observation (:func:`observe_compiled`).

    Args:
        poses: True poses (B, 3).
        bias: Sensor biases (B, 2).
        noise: Scaled pose noise (B, 3), or (0, 3) for none.
        wheels: Measured wheel speeds (B, n).
        cmd: Wheel commands of the step (B, n).
        action: This step's actions (B, 3).
        prev: The previous actions (B, 3).
        flat: Row of each robot's current reference point in the flat reference arrays (B,).
        points: Offsets of the current and look-ahead points.
        ref_pos: Flat reference positions (R, 2).
        ref_heading: Flat reference headings (R,).
        ref_vel: Flat reference velocities (R, 2).
        ref_rate: Flat reference heading rates (R,).
        scales: The observation's scales (see :func:`observe_compiled`).
        reward_consts: ``(w_p, w_h, w_clip, w_rate, position scale, heading scale, q̇_max,
            termination error)``.
        measured: Out: measured poses (B, 3).
        cs: Out: ``(cos φ, sin φ)`` of the measured headings (2, B).
        errors: Out: ``(e_pos, e_heading)`` (2, B).
        terms: Out: reward terms ``(position, heading, clip, command_rate)`` (4, B).
        reward: Out: their sum (B,).
        terminated: Out: ``e_pos`` beyond the termination error (B,), bool.
        obs: Out: observations, float32 (B, obs_dim).
        obs_prev: The previous actions the observations show (``action``, zero where a
            sub-env was just reset).
    """
    wp, wh, wc, wr = reward_consts[0], reward_consts[1], reward_consts[2], reward_consts[3]
    pscale, hscale, limit, max_err = (
        reward_consts[4], reward_consts[5], reward_consts[6], reward_consts[7],
    )  # fmt: skip
    has_noise = noise.shape[0] > 0
    row = np.empty(obs.shape[1])
    for b in range(flat.shape[0]):
        x, y, phi = poses[b, 0], poses[b, 1], poses[b, 2]
        k = flat[b]
        ex, ey = ref_pos[k, 0] - x, ref_pos[k, 1] - y
        e_pos = math.sqrt(ex * ex + ey * ey)
        e_head = _wrap_scalar(ref_heading[k] - phi)
        errors[0, b], errors[1, b] = e_pos, e_head
        mx, my, mphi = x, y, phi
        if has_noise:
            mx = mx + noise[b, 0]
            my = my + noise[b, 1]
            mphi = mphi + noise[b, 2]
        mx = mx + bias[b, 0]
        my = my + bias[b, 1]
        measured[b, 0], measured[b, 1], measured[b, 2] = mx, my, mphi
        cb, sb = math.cos(mphi), math.sin(mphi)
        cs[0, b], cs[1, b] = cb, sb
        peak = abs(cmd[b, 0])
        for i in range(1, cmd.shape[1]):
            v = abs(cmd[b, i])
            if v > peak:
                peak = v
        over = peak - limit
        excess = (over if over > 0.0 else 0.0) / limit
        d0 = action[b, 0] - prev[b, 0]
        d1 = action[b, 1] - prev[b, 1]
        d2 = action[b, 2] - prev[b, 2]
        da2 = d0 * d0 + d1 * d1 + d2 * d2
        t_pos = wp * (1.0 - math.tanh(e_pos / pscale))
        t_head = wh * (1.0 - math.tanh(abs(e_head) / hscale))
        t_clip = -wc * excess
        t_rate = -wr * da2 / 3.0
        terms[0, b], terms[1, b], terms[2, b], terms[3, b] = t_pos, t_head, t_clip, t_rate
        reward[b] = t_pos + t_head + t_clip + t_rate
        terminated[b] = e_pos > max_err
        _observe_row(
            b, mx, my, mphi, cb, sb, k, wheels, obs_prev, points, ref_pos, ref_heading, ref_vel,
            ref_rate, scales, row, obs,
        )  # fmt: skip
