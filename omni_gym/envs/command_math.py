"""What reaches the wheels, written once as compiled kernels over a batch of robots.

``OmniTrack-v0``'s ``IK·twist`` (:func:`twist_wheel_commands`), and the safe and residual envs'
stacks of contributions (:func:`command_stacks`) certified by the layer in the same call
(:func:`wheel_commands`): a call's dispatch costs more than a few robots' arithmetic.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from omni_gym.compiler import blas_dot3, jit, jit_inline
from omni_gym.control.references import REF_RATE, REF_VX, REF_VY
from omni_gym.control.safety_kernels import (
    certify_compiled,
    certify_stacks_compiled,
    twist_tasks_compiled,
)
from omni_gym.control.tracking_math import controller_rows, controller_task_rows
from omni_gym.envs.step_math import S_COS, S_PHI, S_SIN, S_X, world_to_body
from omni_gym.envs.wheel_box import full_boxes, wheel_box
from omni_gym.types import FloatArray, IntArray

#: Columns of the wheel operands of the safe and residual kernels (one row per wheel): the model
#: robot's IK row, the ``J_lv⁺`` row and the ``J_w⁺`` entry of the twist split (the safety
#: layer's in the safe env, the controller's in the residual env).
W_IK_X, W_IK_Y, W_IK_W, W_PLV_X, W_PLV_Y, W_PW = range(6)
#: Entries of the scalar operands (likewise): the action's scale ``(v_x, v_y, ω)``, the
#: controller's ``K_r`` by rows and ``K_φ``, the twist split's priority (1.0: position first),
#: and the layer's ``q̇_max``, strategy code (NaN for ``sns``) and Neumaier flag (1.0 / 0.0).
(
    K_SCALE_X, K_SCALE_Y, K_SCALE_W, K_R_XX, K_R_XY, K_R_YX, K_R_YY, K_PHI, K_POSITION_FIRST,
    K_LIMIT, K_STRATEGY, K_NEUMAIER,
) = range(12)  # fmt: skip

__all__ = ["command_stacks", "feedforward_rows", "twist_wheel_commands", "wheel_commands"]


@jit
def twist_wheel_commands(
    action: FloatArray, scale: FloatArray, ik: FloatArray, out: FloatArray
) -> None:
    """``OmniTrack-v0``'s wheel commands: ``IK · (a ⊙ scale)`` summed left to right, per robot.

    Args:
        action: Actions in ``[-1, 1]`` (B, 3).
        scale: What an action of 1 commands, ``(v_x, v_y, ω)``.
        ik: The model robot's inverse kinematics (n, 3), C-contiguous.
        out: Destination (B, n).
    """
    for b in range(action.shape[0]):
        vx, vy, w = action[b, 0] * scale[0], action[b, 1] * scale[1], action[b, 2] * scale[2]
        for i in range(ik.shape[0]):
            out[b, i] = ik[i, 0] * vx + ik[i, 1] * vy + ik[i, 2] * w


@jit_inline
def feedforward_rows(rows: IntArray, ref: FloatArray, sensed: FloatArray, out: FloatArray) -> None:
    """Every robot's feed-forward twist into ``out[b]``: at its point ``rows[b]`` of ``ref``.

    The reference velocity in the body frame of the sensed heading, and the heading rate.
    """
    for b in range(out.shape[0]):
        k = rows[b]
        fx, fy = world_to_body(sensed[S_COS, b], sensed[S_SIN, b], ref[k, REF_VX], ref[k, REF_VY])
        out[b, 0], out[b, 1], out[b, 2] = fx, fy, ref[k, REF_RATE]


@jit_inline
def command_stacks(
    residual: bool,
    action: FloatArray,
    wheel_ops: FloatArray,
    ops: FloatArray,
    rows: IntArray,
    ref: FloatArray,
    sensed: FloatArray,
) -> FloatArray:
    """The safe or residual env's stacks of contributions, highest priority first.

    ``OmniTrackSafe-v0``'s (B, 4, n): the commanded twist ``a ⊙ scale`` and the feed-forward
    (:func:`feedforward_rows`) split by the layer
    (:func:`~omni_gym.control.safety_kernels.twist_tasks_compiled`).
    ``OmniTrackResidual-v0``'s (B, 5, n): the tracking law's tasks by priority at the sensed
    pose (:func:`~omni_gym.control.tracking_math.controller_rows`, ``controller_task_rows``),
    then the residual ``IK (a ⊙ scale)``, rounded as ``np.matmul`` rounds it (``blas_dot3``).

    Args:
        residual: The residual env's stacks (else the safe env's).
        action: Actions in ``[-1, 1]`` (B, 3).
        wheel_ops: The wheel operands, columns ``W_*``.
        ops: The scalar operands, entries ``K_*``.
        rows: Each robot's current row of the flat references (B,).
        ref: Flat references (R, REF_COLUMNS), columns ``REF_*``.
        sensed: The last sensed rows (the pose and its ``cos φ``, ``sin φ`` are read).
    """
    b, n = action.shape[0], wheel_ops.shape[0]
    position_first = ops[K_POSITION_FIRST] != 0.0
    plv, pw = wheel_ops[:, W_PLV_X : W_PLV_Y + 1], wheel_ops[:, W_PW]
    if not residual:
        feedforward, command, q = np.empty((b, 3)), np.empty((b, 3)), np.empty((b, 4, n))
        for j in range(b):
            for i in range(3):
                command[j, i] = action[j, i] * ops[K_SCALE_X + i]
        feedforward_rows(rows, ref, sensed, feedforward)
        twist_tasks_compiled(command, feedforward, plv, pw, position_first, q)
        return q
    k_r = ops[K_R_XX : K_R_YY + 1].reshape(2, 2)
    controller = (plv, pw, k_r, float(ops[K_PHI]), position_first)
    e_r, e_phi, body, heading = np.empty((b, 2)), np.empty(b), np.empty((b, 2, 2)), np.empty((b, 2))
    q_pos, q_head, q = np.empty((b, 2, n)), np.empty((b, 2, n)), np.empty((b, 5, n))
    controller_rows(
        sensed[S_X : S_PHI + 1].T, sensed[S_COS], sensed[S_SIN], rows, ref, controller, e_r,
        e_phi, body, heading, q_pos, q_head,
    )  # fmt: skip
    controller_task_rows(q_pos, q_head, position_first, q)
    for j in range(b):
        r0 = action[j, 0] * ops[K_SCALE_X]
        r1 = action[j, 1] * ops[K_SCALE_Y]
        r2 = action[j, 2] * ops[K_SCALE_W]
        for i in range(n):
            q[j, 4, i] = blas_dot3(
                wheel_ops[i, W_IK_X], wheel_ops[i, W_IK_Y], wheel_ops[i, W_IK_W], r0, r1, r2
            )
    return q


@jit
def wheel_commands(
    residual: bool,
    action: FloatArray,
    wheel_ops: FloatArray,
    ops: FloatArray,
    carriers: IntArray,
    projectors: FloatArray,
    row_base: IntArray,
    steps: IntArray,
    ref: FloatArray,
    sensed: FloatArray,
    speeds: FloatArray,
    speed_step: FloatArray,
    box: FloatArray,
    qdot: FloatArray,
    scales: FloatArray,
    correction: FloatArray,
    intervened: Any,
) -> int:
    """The safe or residual env's certified wheel commands, for ``B`` robots in one call.

    The stacks of :func:`command_stacks`, then the layer's certificate of them: velocity-only
    (:func:`~omni_gym.control.safety_kernels.certify_compiled`) when ``speed_step`` is empty;
    else in each robot's box of the period around its measured wheel speeds
    (:func:`~omni_gym.envs.wheel_box.wheel_box`), the robots whose box is the whole ``±q̇_max``
    velocity-only (:func:`~omni_gym.control.safety_kernels.certify_stacks_compiled`).

    Args:
        residual: The residual env's commands (else the safe env's).
        action: Actions in ``[-1, 1]`` (B, 3).
        wheel_ops: The wheel operands, columns ``W_*``.
        ops: The scalar operands, entries ``K_*``.
        carriers: The layer's carrying tasks (K,) (``SafetyLayer.carrier_operands``).
        projectors: Their projectors (K, n, n) (likewise).
        row_base: Row of each robot's first reference point in the flat references (B,).
        steps: Each robot's step count (B,).
        ref: Flat references (R, REF_COLUMNS).
        sensed: The last sensed rows.
        speeds: The measured wheel speeds (B, n).
        speed_step: Each wheel's speed change per period ``a_i T`` (n,), or (0,) for none.
        box: Out: the boxes ``(r, lo, hi)`` (B, 3, n); not written without ``speed_step``.
        qdot: Out: the certified commands (B, n).
        scales: Out: per-task scales (B, 4 or 5).
        correction: Out: the corrections (B,).
        intervened: Out: whether the layer changed the command (B,), bool.

    Returns:
        0 when certified; otherwise a non-finite value stopped the certificate (1: a
        contribution, 2: a change from the current speeds), and the caller names it with the
        layer's own checks of the stacks.
    """
    b, n = action.shape[0], wheel_ops.shape[0]
    q = command_stacks(residual, action, wheel_ops, ops, row_base + steps, ref, sensed)
    limit, strategy, neumaier = ops[K_LIMIT], int(ops[K_STRATEGY]), ops[K_NEUMAIER] != 0.0
    raw = np.empty((b, n))  # the intermediates live here: arguments cost more to pass
    if speed_step.shape[0] == 0:
        ok = certify_compiled(
            q, limit, strategy, neumaier, qdot, scales, correction, intervened, raw
        )
        return 0 if ok else 1
    box[:] = wheel_box(speeds, speed_step, limit)
    bad: int = certify_stacks_compiled(
        q, box, full_boxes(box, limit), True, carriers, projectors, limit, strategy, neumaier,
        qdot, scales, raw, correction, intervened,
    )  # fmt: skip
    return bad
