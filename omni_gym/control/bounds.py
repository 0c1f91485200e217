"""Per-wheel box bounds: every saturation strategy with limits ``lo ≤ q̇ ≤ hi`` (issue 11).

**The box.** In one control period ``T`` a wheel reaches only the speeds
``[lo_i, hi_i] = [max(−q̇_max, q̇_i − a_i T), min(q̇_max, q̇_i + a_i T)]`` around its current speed
``r_i = q̇_i`` (``a_i`` its available acceleration). Zero need not lie in the box (a wheel cannot
stop within one period), so "scale a task towards zero", what eqs. (3)-(8) do for ``±q̇_max``,
is not always feasible. The current speeds ``r`` always are. So the strategies scale the
*change* from ``r``: task ``j`` brings a change ``δ_j`` and the command is

    q̇ = r + Σ_j s_j δ_j,   s_j ∈ [0, 1],

whose box of changes ``[−L, U]``, ``L = r − lo ≥ 0``, ``U = hi − r ≥ 0``, contains 0. This is the
setting of the acceleration-level SNS of Flacco, De Luca and Khatib ("Control of redundant
robots under hard joint constraints: Saturation in the null space", IEEE T-RO 31(3), 2015,
Sec. V), where the joint accelerations lie in a box ``[Q̈_min, Q̈_max]`` (from joint position,
velocity and acceleration limits) and each task scales its *acceleration*, the change of its
task velocity; here ``δ = q̈ T``. With ``r = 0`` and ``[lo, hi] = [−c_1, c_1]``, ``δ_j = q̇_j``
and every formula below is the velocity-only one of eqs. (2)-(8), bit for bit (same operations).

**Which task carries the current speeds.** A task's change is the change of its own quantity:
its target minus its current value (the acceleration-level tasks). Consecutive tasks that share
a Jacobian (feed-forward and feedback of one quantity) form a group; the first task of each
lower group carries that quantity's current value, ``δ = q̇_j − J_g⁺J_g r``, and the top task
carries the rest of ``r``, ``δ_1 = q̇_1 − (r − Σ_g J_g⁺J_g r)``, so that the offsets sum to ``r``
and ``r + Σ δ_j = Σ q̇_j``: eq. (2) is recovered when nothing saturates. Dropping a lower task
(``s = 0``) keeps its quantity at its current value, which is what the wheels can do in one
period anyway. For the robot's position and heading tasks (``J_lv J_wᵀ = 0``, eq. 13) this is
the projection of ``r`` on each quantity; on a robot with more than three wheels the part of
``r`` that no twist produces (wheel fighting) goes to the top task, which removes it at full
scale. :func:`reference_changes` computes the changes.

**Per strategy** (the three properties of the paper: the command stays in the box, eq. (8);
priorities are preserved, a task's scale depends only on the higher tasks; eq. (2) when
nothing saturates):

- ``clip``: ``clip(r + Σ δ_j, lo, hi)``, the bare actuator in the box: in the box, eq. (2)
  when it fits, no priorities (as before).
- ``uniform``: the largest ``s ≤ 1`` with ``r + s Σ δ_j`` in the box, ``s = min(1, min_i
  room_i/|Δ_i|)`` with ``Δ = Σ δ_j`` and ``room_i = U_i`` or ``L_i`` by the sign of ``Δ_i``;
  ``s = 0`` (the command ``r``) is always feasible. It keeps the direction of the change.
- ``paper``: eq. (6) spends an ∞-norm capacity because ``±c_1`` is the ∞-ball of radius ``c_1``.
  The box of changes is the ball of radius ``u = max_i max(U_i, L_i)`` of the gauge
  ``‖x‖_B = max_i max(x_i u/U_i, −x_i u/L_i)`` (weights ≥ 1; a wheel without room in a direction
  has weight ∞ there), which is ``‖x‖∞`` for ``±c_1``. A gauge is convex and positively
  homogeneous, hence sub-additive, so the paper's proof carries over with ``‖·‖_B`` for ``‖·‖∞``:
  ``c_1 = u``, ``s_j = σ(‖δ_j‖_B, c_j)``, ``c_{j+1} = c_j − min(‖δ_j‖_B, c_j)`` give
  ``‖Σ s_j δ_j‖_B ≤ Σ s_j ‖δ_j‖_B ≤ c_1`` (eqs. 7-8), i.e. the command in the box; ``c_j`` depends
  on the higher tasks only; all ``s_j = 1`` when the tasks fit one after the other.
- ``margin``: task ``j`` gets the largest ``s_j ≤ 1`` with ``lo_i ≤ a_i + s_j δ_{j,i} ≤ hi_i`` on
  every wheel, ``a`` the accumulated command from ``a = r``: each step stays in the box, ``s_j``
  depends on the higher tasks only, and all scales are 1 when every partial sum fits. While the
  paper's scales are 1 both accumulate alike, and each wheel keeps at least the paper's share
  ``c_j/u`` of its rooms, so the scales are never below the paper's (up to an ulp: the gauge
  rounds twice; exactly for ``±c_1``).
- ``sns``: the acceleration-level SNS with its box: start from ``q̇ = r``, level ``k`` aims at
  ``J_k r + (fixed changes) + s·(scaled change)``, a saturated wheel is held at ``lo_i`` or
  ``hi_i``, and the task scaling factor is the largest ``s ≤ 1`` keeping every wheel in
  ``[lo_i, hi_i]`` (see :mod:`omni_gym.control.sns`). The hierarchy of projectors keeps the
  priorities, the first iteration executes an unsaturated level in full.

What it costs: ``paper`` and ``margin`` measure the tasks one by one, so in steady tracking,
where the current speeds already hold feed-forward plus feedback, the feed-forward's change back
(``v_ff − v_cur``) and the feedback's forth (``v_fb``) nearly cancel yet both are spent, as
eq. (6) spends capacity on tasks that cancel with ±q̇_max (see :mod:`omni_gym.control.safety`);
in a tight box ``paper`` then scales the feed-forward and drops the rest, and ``margin`` may end
beyond the quantity's target (a scaled change, then a full one). ``sns`` merges the two into one
level and has no such loss, and ``uniform`` and ``clip`` see only the total. Which split serves
tracking best in the box is for the leaderboard to show.

For redundant robots the changes of the robot's tasks are consistent, so the command is
consistent whenever ``r`` is (a box around an inconsistent ``r`` may contain no consistent speed
at all). The compiled strategies give ``r``'s inconsistent part to the top task, which removes
it at full scale; ``sns`` moves only consistently from ``r``, so it keeps that part.

This module validates the bounds and builds the changes; the strategies are the kernels of
:mod:`omni_gym.control.safety_kernels` and :mod:`omni_gym.control.sns`. Pure numpy.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from omni_gym.control.safety_kernels import reference_changes_compiled, symmetric_box
from omni_gym.control.tasks import Task, shared_jacobian_groups
from omni_gym.model.robot import OmniRobot
from omni_gym.types import FloatArray, IntArray
from omni_gym.validation import float_array

__all__ = [
    "carrier_arrays",
    "checked_box",
    "group_carriers",
    "reference_changes",
    "twist_task_carriers",
]


def _rows_of(value: ArrayLike, what: str, rows: int, n: int) -> FloatArray:
    arr = float_array(value, what)
    if arr.shape == (n,):
        arr = np.broadcast_to(arr, (rows, n))
    if arr.shape != (rows, n):
        shapes = f"({n},)" if rows == 1 else f"({n},) or ({rows}, {n})"
        raise ValueError(f"{what} must have shape {shapes}, got {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        b, i = np.argwhere(bad)[0]
        where = f"wheel {i}" if rows == 1 else f"row {b}, wheel {i}"
        raise ValueError(f"{what} must be finite, got {arr[b, i]} at {where}")
    return arr


def _where(rows: int, b: int, i: int) -> str:
    return f"wheel {i}" if rows == 1 else f"row {b}, wheel {i}"


def checked_box(
    bounds: tuple[ArrayLike, ArrayLike] | None,
    current: ArrayLike | None,
    limit: FloatArray,
    n: int,
) -> FloatArray:
    """The kernels' box ``(r, lo, hi)`` per row (B, 3, n), or ``ValueError`` naming the value.

    Args:
        bounds: ``(lo, hi)``, each (n,) or (B, n), with ``−limit ≤ lo ≤ hi ≤ limit``; None for
            the velocity-only box ``±limit``.
        current: The wheel speeds ``r`` the changes start from, (n,) or (B, n), inside the box;
            None for zero (which must then lie in the box).
        limit: Each row's wheel-speed limit ``q̇_max`` (or budget ``c_1``), (B,), validated.
        n: Number of wheels.

    Raises:
        ValueError: On a bound or current speed of the wrong shape, NaN or infinite, ``lo > hi``,
            a bound beyond ``±limit``, or ``r`` outside ``[lo, hi]``.
    """
    rows = limit.shape[0]
    box: FloatArray = symmetric_box(limit, n)
    if bounds is not None:
        if not isinstance(bounds, tuple | list) or len(bounds) != 2:
            raise ValueError("bounds must be a pair (lo, hi) of per-wheel speed bounds")
        box[:, 1] = _rows_of(bounds[0], "bounds lo", rows, n)
        box[:, 2] = _rows_of(bounds[1], "bounds hi", rows, n)
        for bad, text in (
            (box[:, 1] > box[:, 2], "lo > hi"),
            (box[:, 1] < -limit[:, None], "lo < -qdot_max"),
            (box[:, 2] > limit[:, None], "hi > qdot_max"),
        ):
            if bad.any():
                b, i = np.argwhere(bad)[0]
                raise ValueError(
                    f"bounds need -qdot_max <= lo <= hi <= qdot_max, got {text}: "
                    f"lo={box[b, 1, i]}, hi={box[b, 2, i]}, qdot_max={limit[b]} "
                    f"at {_where(rows, b, i)}"
                )
    if current is None:
        what = "0 (the default current wheel speed; pass current=)"
    else:
        box[:, 0] = _rows_of(current, "current", rows, n)
        what = "current wheel speed"
    outside = (box[:, 0] < box[:, 1]) | (box[:, 0] > box[:, 2])
    if outside.any():
        b, i = np.argwhere(outside)[0]
        raise ValueError(
            f"{what} {box[b, 0, i]} lies outside the bounds [{box[b, 1, i]}, {box[b, 2, i]}] "
            f"at {_where(rows, b, i)}"
        )
    return box


def reference_changes(
    q: FloatArray, current: FloatArray, carriers: Sequence[tuple[int, FloatArray]]
) -> FloatArray:
    """The tasks' changes from the current speeds ``r``: ``q̇_j`` minus the part ``r`` they carry.

    Args:
        q: Contributions ``q̇_j`` (B, T, n), highest priority first.
        current: ``r`` (B, n).
        carriers: ``(task index k, J_g⁺J_g)`` of the first task of every group below the top
            one: it carries ``J_g⁺J_g r``; task 0 carries the rest of ``r``.

    Returns:
        The changes ``δ_j`` (B, T, n); ``r + Σ_j δ_j = Σ_j q̇_j`` up to roundoff. Compiled, row by
        row: a stack's changes do not depend on the batch it comes in.
    """
    rows, _, n = q.shape
    index, proj = carrier_arrays(carriers, n)
    delta = np.empty((rows, q.shape[1], n))
    reference_changes_compiled(
        np.ascontiguousarray(q, dtype=np.float64),
        np.ascontiguousarray(
            current if np.shape(current) == (rows, n) else np.broadcast_to(current, (rows, n)),
            dtype=np.float64,
        ),
        index,
        proj,
        delta,
    )
    return delta


def carrier_arrays(
    carriers: Sequence[tuple[int, FloatArray]], n: int
) -> tuple[IntArray, FloatArray]:
    """The carriers as the kernels take them: task indices (K,) and projectors (K, n, n)."""
    index = np.array([k for k, _ in carriers], dtype=np.int64)
    proj = np.array([p for _, p in carriers], dtype=np.float64).reshape(len(carriers), n, n)
    return index, proj


def group_carriers(tasks: Sequence[Task]) -> list[tuple[int, FloatArray]]:
    """The carriers of :func:`reference_changes` for a task stack: each lower group's first task.

    Groups are consecutive tasks with an identical Jacobian; the first task of group ``g > 1``
    carries ``J_g⁺J_g r``.
    """
    return [
        (g[0], tasks[g[0]].pinv @ tasks[g[0]].jacobian) for g in shared_jacobian_groups(tasks)[1:]
    ]


def twist_task_carriers(robot: OmniRobot, position_first: bool) -> list[tuple[int, FloatArray]]:
    """The carriers of the four position and heading tasks (eqs. 30-33 or 36-39 order).

    Task 2, the first task of the second quantity, carries its current value, ``J_w⁺J_w r``
    position-first or ``J_lv⁺J_lv r`` heading-first; task 0 carries the rest of ``r``.
    """
    if position_first:
        return [(2, robot.J_w_pinv @ robot.J_w)]
    return [(2, robot.J_lv_pinv @ robot.J_lv)]
