"""Per-wheel box bounds: every saturation strategy with limits ``lo ≤ q̇ ≤ hi``.

**The box.** In one control period ``T`` a wheel reaches only
``[lo_i, hi_i] = [max(−q̇_max, q̇_i − a_i T), min(q̇_max, q̇_i + a_i T)]`` around its current speed
``r_i`` (``a_i`` its available acceleration). Zero need not lie in the box, so the strategies
scale each task's *change* ``δ_j`` from ``r``: ``q̇ = r + Σ_j s_j δ_j``, ``s_j ∈ [0, 1]``, in the
box of changes ``[−L, U]``, ``L = r − lo``, ``U = hi − r``: the acceleration-level SNS setting of
Flacco, De Luca and Khatib (IEEE T-RO 31(3), 2015, Sec. V), ``δ = q̈ T``. With ``r = 0`` and
``[lo, hi] = [−c_1, c_1]`` every formula is the velocity-only one of eqs. (2)-(8), bit for bit.

**Which task carries the current speeds.** Consecutive tasks that share a Jacobian form a
group; the first task of each lower group carries its quantity's current value,
``δ = q̇_j − J_g⁺J_g r``, and the top task the rest of ``r`` (on more than three wheels also the
wheel fighting, which it removes at full scale), so that ``r + Σ δ_j = Σ q̇_j``. Dropping a
lower task keeps its quantity at its current value.

**Per strategy** (the command stays in the box, eq. (8); eq. (2) when nothing saturates):

- ``clip``: ``clip(r + Σ δ_j, lo, hi)``, no priorities.
- ``uniform``: the largest ``s ≤ 1`` with ``r + s Σ δ_j`` in the box; keeps the direction.
- ``paper``: the box of changes is the ball of radius ``u = max_i max(U_i, L_i)`` of the gauge
  ``‖x‖_B = max_i max(x_i u/U_i, −x_i u/L_i)`` (``‖x‖∞`` for ``±c_1``); a gauge is sub-additive,
  so the paper's proof (eqs. 5-8) carries over with ``‖·‖_B`` for ``‖·‖∞`` and ``c_1 = u``.
- ``margin``: task ``j`` gets the largest ``s_j ≤ 1`` with ``lo_i ≤ a_i + s_j δ_{j,i} ≤ hi_i`` on
  every wheel (``a`` accumulated from ``r``); its scales are never below the paper's (up to an
  ulp; exactly for ``±c_1``).
- ``sns``: the acceleration-level SNS with its box (:mod:`omni_gym.control.sns`).

In steady tracking the feed-forward's change and the feedback's nearly cancel, yet ``paper`` and
``margin`` spend capacity on both: in a tight box ``paper`` scales the feed-forward and drops
the rest. This module validates the bounds and builds the changes.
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
        raise ValueError(f"{what} must be finite, got {arr[b, i]} at {_where(rows, b, i)}")
    return arr


def _where(rows: int, b: int, i: int) -> str:
    return f"wheel {i}" if rows == 1 else f"row {b}, wheel {i}"


def checked_box(
    bounds: tuple[ArrayLike, ArrayLike] | None, current: ArrayLike | None, limit: FloatArray, n: int
) -> FloatArray:
    """The kernels' box ``(r, lo, hi)`` per row (B, 3, n), or ``ValueError`` naming the value.

    Args:
        bounds: ``(lo, hi)``, each (n,) or (B, n), with ``−limit ≤ lo ≤ hi ≤ limit``; None for
            ``±limit``.
        current: The wheel speeds ``r`` the changes start from, (n,) or (B, n), inside the box;
            None for zero (which must then lie in the box).
        limit: Each row's validated wheel-speed limit ``q̇_max`` (or budget ``c_1``), (B,).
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
    """The tasks' changes from the current speeds ``r``: ``q̇_j`` minus the part of ``r`` they carry.

    Args:
        q: Contributions ``q̇_j`` (B, T, n), highest priority first.
        current: ``r`` (B, n).
        carriers: ``(task index k, J_g⁺J_g)`` of the first task of every group below the top
            one: it carries ``J_g⁺J_g r``; task 0 carries the rest of ``r``.

    Returns:
        The changes ``δ_j`` (B, T, n); ``r + Σ_j δ_j = Σ_j q̇_j`` up to roundoff.
    """
    rows, _, n = q.shape
    delta = np.empty((rows, q.shape[1], n))
    r = np.ascontiguousarray(np.broadcast_to(current, (rows, n)), dtype=np.float64)
    reference_changes_compiled(
        np.ascontiguousarray(q, dtype=np.float64), r, *carrier_arrays(carriers, n), delta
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
    """The carriers of :func:`reference_changes` for a task stack: each lower group's first task."""
    return [
        (g[0], tasks[g[0]].pinv @ tasks[g[0]].jacobian) for g in shared_jacobian_groups(tasks)[1:]
    ]


def twist_task_carriers(robot: OmniRobot, position_first: bool) -> list[tuple[int, FloatArray]]:
    """The carriers of the four position and heading tasks (eqs. 30-33 or 36-39 order).

    Task 2 carries ``J_w⁺J_w r`` position-first, ``J_lv⁺J_lv r`` heading-first.
    """
    return [(2, robot.J_w_pinv @ robot.J_w if position_first else robot.J_lv_pinv @ robot.J_lv)]
