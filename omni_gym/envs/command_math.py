"""What reaches the wheels, written once as compiled kernels over a batch of robots.

The single env (a batch of one) and the vector env compute their wheel commands with these
through :class:`~omni_gym.envs.core.TrackingCore`: ``OmniTrack-v0``'s ``IK·twist``
(:func:`twist_wheel_commands`), ``OmniTrackSafe-v0``'s feed-forward twists
(:func:`feedforward_rows`) and, behind a velocity-only layer with a scaling strategy, the whole
certified command in one call (:func:`safe_wheel_commands`), and ``OmniTrackResidual-v0``'s
stack of the controller's four tasks and the residual (:func:`residual_stack_rows`, the
tracking law and the residual's products included), certified in the same call
(:func:`residual_wheel_commands`). A compiled call costs a dispatch that grows
with its arguments, more than the arithmetic of a few robots, so each env's command is one
call where it can be. With ``OMNI_GYM_JIT=0`` the same source runs interpreted, same bits.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from omni_gym.compiler import blas_dot3, jit, jit_inline
from omni_gym.control.safety_kernels import certify_finite_compiled, certify_twists_compiled
from omni_gym.control.tracking_math import controller_rows, controller_task_rows
from omni_gym.envs.step_math import S_COS, S_PHI, S_SIN, S_X, world_to_body
from omni_gym.types import FloatArray, IntArray

__all__ = [
    "feedforward_rows",
    "residual_stack_rows",
    "residual_wheel_commands",
    "safe_wheel_commands",
    "twist_wheel_commands",
]


@jit
def twist_wheel_commands(
    action: FloatArray, scale: FloatArray, ik: FloatArray, out: FloatArray
) -> None:
    """``OmniTrack-v0``'s wheel commands: ``IK · (a ⊙ scale)`` per robot, into ``out`` (B, n).

    Each wheel's speed is the dot product of its IK row with the scaled twist, summed left to
    right (the actuators clip it later).

    Args:
        action: Actions in ``[-1, 1]`` (B, 3).
        scale: What an action of 1 commands, ``(v_x, v_y, ω)``.
        ik: The model robot's inverse kinematics (n, 3), C-contiguous.
        out: Destination (B, n).
    """
    for b in range(action.shape[0]):
        vx, vy, w = (
            action[b, 0] * scale[0],
            action[b, 1] * scale[1],
            action[b, 2] * scale[2],
        )
        for i in range(ik.shape[0]):
            out[b, i] = ik[i, 0] * vx + ik[i, 1] * vy + ik[i, 2] * w


@jit_inline
def feedforward_rows(
    row_base: IntArray,
    steps: IntArray,
    ref_vel: FloatArray,
    ref_rate: FloatArray,
    sensed: FloatArray,
    out: FloatArray,
) -> None:
    """Every robot's feed-forward twist, robot ``b``'s into ``out[b]``.

    Its reference velocity at the current point (row ``row_base[b] + steps[b]`` of the flat
    references) in the body frame of its sensed heading (:func:`world_to_body` with ``cos φ``,
    ``sin φ`` of ``sensed``), and the reference heading rate there.
    """
    for b in range(out.shape[0]):
        k = row_base[b] + steps[b]
        fx, fy = world_to_body(sensed[S_COS, b], sensed[S_SIN, b], ref_vel[k, 0], ref_vel[k, 1])
        out[b, 0], out[b, 1], out[b, 2] = fx, fy, ref_rate[k]


@jit
def safe_wheel_commands(
    action: FloatArray,
    scale: FloatArray,
    row_base: IntArray,
    steps: IntArray,
    ref_vel: FloatArray,
    ref_rate: FloatArray,
    sensed: FloatArray,
    layer: Any,
    qdot: FloatArray,
    scales: FloatArray,
    correction: FloatArray,
    intervened: Any,
) -> bool:
    """``OmniTrackSafe-v0``'s wheel commands behind a velocity-only layer, for ``B`` robots.

    Each robot's commanded twist ``a ⊙ scale`` and feed-forward twist (its reference velocity
    at the current point in the body frame of its sensed heading, :func:`world_to_body`, and
    the reference heading rate), then the layer's twist split and certificate
    (:func:`~omni_gym.control.safety_kernels.certify_twists_compiled`).

    Args:
        action: Actions in ``[-1, 1]`` (B, 3).
        scale: What an action of 1 commands, ``(v_x, v_y, ω)``.
        row_base: Row of each robot's first reference point in the flat references (B,).
        steps: Each robot's step count (B,).
        ref_vel: Flat reference velocities (R, 2).
        ref_rate: Flat reference heading rates (R,).
        sensed: The last sensed rows (``S_COS``, ``S_SIN`` are read).
        layer: The layer's :meth:`~omni_gym.control.safety.SafetyLayer.kernel_operands`.
        qdot: Out: the certified commands (B, n).
        scales: Out: per-task scales (B, 4).
        correction: Out: the corrections (B,).
        intervened: Out: whether the layer changed the command (B,), bool.

    Returns:
        Whether every contribution was finite (if not, nothing was written; the caller names
        the bad value with the layer's own checks).
    """
    plv, pw, position_first, limit, strategy, neumaier = layer
    # The intermediates live in the kernel (arguments cost more to pass than to allocate here).
    feedforward = np.empty((action.shape[0], 3))
    q = np.empty((action.shape[0], 4, plv.shape[0]))
    raw = np.empty((action.shape[0], plv.shape[0]))
    command = np.empty((action.shape[0], 3))
    for b in range(action.shape[0]):
        for j in range(3):
            command[b, j] = action[b, j] * scale[j]
    feedforward_rows(row_base, steps, ref_vel, ref_rate, sensed, feedforward)
    ok: bool = certify_twists_compiled(
        command, feedforward, plv, pw, position_first, limit, strategy, neumaier, q, qdot,
        scales, correction, intervened, raw,
    )  # fmt: skip
    return ok


@jit_inline
def residual_stack_rows(
    action: FloatArray,
    residual_scale: FloatArray,
    ik: FloatArray,
    row_base: IntArray,
    steps: IntArray,
    ref_pos: FloatArray,
    ref_vel: FloatArray,
    ref_heading: FloatArray,
    ref_rate: FloatArray,
    sensed: FloatArray,
    controller: Any,
    out: FloatArray,
) -> None:
    """``OmniTrackResidual-v0``'s stacks (B, 5, n): the controller's four tasks, the residual.

    The tracking law at each robot's sensed pose and current reference point
    (:func:`~omni_gym.control.tracking_math.controller_rows`), its tasks by priority
    (:func:`~omni_gym.control.tracking_math.controller_task_rows`), then the residual's
    contribution ``IK (a ⊙ scale)`` at the lowest priority, rounded as ``np.matmul`` rounds it
    (:func:`~omni_gym.compiler.blas_dot3`).

    Args:
        action: Actions in ``[-1, 1]`` (B, 3).
        residual_scale: What an action of 1 adds to the twist, ``(v_x, v_y, ω)``.
        ik: The model robot's inverse kinematics (n, 3), C-contiguous.
        row_base: Row of each robot's first reference point in the flat references (B,).
        steps: Each robot's step count (B,).
        ref_pos: Flat reference positions (R, 2).
        ref_vel: Flat reference velocities (R, 2).
        ref_heading: Flat reference headings (R,).
        ref_rate: Flat reference heading rates (R,).
        sensed: The last sensed rows (the pose and its ``cos φ``, ``sin φ`` are read).
        controller: :func:`~omni_gym.control.tracking_math.controller_operands`.
        out: Out: the stacks (B, 5, n).
    """
    b, n = action.shape[0], ik.shape[0]
    rows = np.empty(b, dtype=np.int64)
    for j in range(b):
        rows[j] = row_base[j] + steps[j]
    e_r, e_phi, body, heading = np.empty((b, 2)), np.empty(b), np.empty((b, 2, 2)), np.empty((b, 2))
    q_pos, q_head = np.empty((b, 2, n)), np.empty((b, 2, n))
    controller_rows(
        sensed[S_X : S_PHI + 1].T, sensed[S_COS], sensed[S_SIN], rows, ref_pos, ref_vel,
        ref_heading, ref_rate, controller, e_r, e_phi, body, heading, q_pos, q_head,
    )  # fmt: skip
    controller_task_rows(q_pos, q_head, controller[4], out)
    for j in range(b):
        r0 = action[j, 0] * residual_scale[0]
        r1 = action[j, 1] * residual_scale[1]
        r2 = action[j, 2] * residual_scale[2]
        for i in range(n):
            out[j, 4, i] = blas_dot3(ik[i, 0], ik[i, 1], ik[i, 2], r0, r1, r2)


@jit
def residual_wheel_commands(
    action: FloatArray,
    residual_scale: FloatArray,
    ik: FloatArray,
    row_base: IntArray,
    steps: IntArray,
    ref_pos: FloatArray,
    ref_vel: FloatArray,
    ref_heading: FloatArray,
    ref_rate: FloatArray,
    sensed: FloatArray,
    controller: Any,
    layer: Any,
    qdot: FloatArray,
    scales: FloatArray,
    correction: FloatArray,
    intervened: Any,
) -> bool:
    """``OmniTrackResidual-v0``'s wheel commands behind a velocity-only layer, for ``B`` robots.

    :func:`residual_stack_rows`, then the layer's velocity-only certificate of the stacks
    (:func:`~omni_gym.control.safety_kernels.certify_finite_compiled`), in one call.

    Args:
        action: Actions in ``[-1, 1]`` (B, 3).
        residual_scale: What an action of 1 adds to the twist.
        ik: The model robot's inverse kinematics (n, 3), C-contiguous.
        row_base: Row of each robot's first reference point in the flat references (B,).
        steps: Each robot's step count (B,).
        ref_pos: Flat reference positions (R, 2).
        ref_vel: Flat reference velocities (R, 2).
        ref_heading: Flat reference headings (R,).
        ref_rate: Flat reference heading rates (R,).
        sensed: The last sensed rows.
        controller: :func:`~omni_gym.control.tracking_math.controller_operands`.
        layer: The layer's :meth:`~omni_gym.control.safety.SafetyLayer.kernel_operands`.
        qdot: Out: the certified commands (B, n).
        scales: Out: per-task scales (B, 5).
        correction: Out: the corrections (B,).
        intervened: Out: whether the layer changed the command (B,), bool.

    Returns:
        Whether every contribution was finite (if not, nothing was written; the caller names
        the bad value with the layer's own check of :func:`residual_stack_rows`).
    """
    limit, strategy, neumaier = layer[3], layer[4], layer[5]
    q = np.empty((action.shape[0], 5, ik.shape[0]))
    raw = np.empty((action.shape[0], ik.shape[0]))
    residual_stack_rows(
        action, residual_scale, ik, row_base, steps, ref_pos, ref_vel, ref_heading, ref_rate,
        sensed, controller, q,
    )  # fmt: skip
    ok: bool = certify_finite_compiled(
        q, limit, strategy, neumaier, qdot, scales, correction, intervened, raw
    )
    return ok
