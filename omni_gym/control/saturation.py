"""Saturation strategies for prioritized joint-velocity tasks, Section II of the paper.

Tasks are joint-velocity contributions ``q̇_j`` (n wheels) by decreasing priority. A strategy
replaces the plain sum ``Σ_j q̇_j`` of eq. (2) by a command with ``‖q̇‖∞ ≤ c_1 ≤ q̇_max`` (eq. 8;
``c1`` the budget of eq. 6, default ``q̇_max``) and reports each task's scale (1 = in full):

- ``clip``: plain sum, each wheel clipped to ``±c_1``; the only one that corrupts the direction.
- ``uniform``: plain sum scaled by ``min(1, c_1/‖Σ q̇_j‖∞)``, one scale for every task (Section I).
- ``paper``: the capacity cascade of eqs. (3)-(6), exactly as written.
- ``margin``: prioritized scaling against each wheel's remaining margin instead of an ∞-norm
  capacity; its scales are never below the paper's.
- ``sns``: Saturation in the Null Space (Flacco, De Luca, Khatib 2012/2015), with task
  scaling; it needs task Jacobians (:mod:`omni_gym.control.sns`).

All are positively homogeneous, ``f(λq̇, λc_1) = λ f(q̇, c_1)``, which exact power-of-two scaling
uses to stay finite for every finite input. Every strategy also takes per-wheel box bounds
around the current speeds (:mod:`omni_gym.control.bounds`). This module validates and
dispatches; the arithmetic is in :mod:`omni_gym.control.safety_kernels` and ``sns``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from omni_gym.control.bounds import checked_box, group_carriers, reference_changes
from omni_gym.control.safety_kernels import COMPILED_STRATEGIES, quiet_overflow, saturate_compiled
from omni_gym.control.sns import SNS_LIMIT_RTOL, consistent_projector, saturate_sns
from omni_gym.control.tasks import (
    STRATEGIES,
    BatchSaturationResult,
    SaturationResult,
    Strategy,
    Task,
    check_finite,
    check_strategy,
    checked_contributions,
)
from omni_gym.types import FloatArray
from omni_gym.validation import check_positive, float_array, is_real_number

__all__ = [
    "SNS_LIMIT_RTOL",
    "STRATEGIES",
    "BatchSaturationResult",
    "SaturationResult",
    "Strategy",
    "Task",
    "saturate",
    "saturate_batch",
    "saturate_contributions",
    "sigma",
]


def sigma(x: float, c: float) -> float:
    """Scale factor ``σ(x, c)`` of eq. (3), with ``σ(x, 0) = 0`` for every ``x`` (eq. 4).

    Returns:
        0 if ``x = 0``; 1 if ``0 < |x| < c``; ``c/|x|`` otherwise (``c ≥ 0`` the capacity).

    Raises:
        ValueError: If an argument is not finite or ``c < 0``.

    Example:
        >>> sigma(2.0, 1.0), sigma(0.5, 1.0), sigma(3.0, 0.0)
        (0.5, 1.0, 0.0)
    """
    x, c = float(x), float(c)
    if not (math.isfinite(x) and math.isfinite(c)):
        raise ValueError(f"sigma needs finite arguments, got x={x}, c={c}")
    if c < 0.0:
        raise ValueError(f"sigma needs a non-negative capacity c, got {c}")
    ax = abs(x)
    if ax == 0.0:
        return 0.0
    return 1.0 if ax < c else c / ax


def saturate(
    tasks: Sequence[Task],
    qdot_max: float,
    strategy: Strategy = "paper",
    *,
    c1: float | None = None,
    ik: ArrayLike | None = None,
    bounds: tuple[ArrayLike, ArrayLike] | None = None,
    current: ArrayLike | None = None,
) -> SaturationResult:
    """Saturate a stack of tasks: :func:`saturate_contributions` of ``q̇_j = J_j⁺ ẋ_j``, or SNS.

    Args:
        tasks: The tasks, highest priority first; all with the same number of joints.
        qdot_max: Wheel-speed limit ``q̇_max > 0``.
        strategy: One of :data:`STRATEGIES`.
        c1: Velocity budget ``c_1`` of eq. (6), ``0 ≤ c1 ≤ qdot_max``; default ``qdot_max``.
        ik: The robot's inverse kinematics (n×3, :attr:`~omni_gym.model.robot.OmniRobot.IK`):
            ``sns`` then moves only within ``range(IK)``; None: every joint velocity does.
        bounds: Per-wheel bounds ``(lo, hi)``, each (n,), ``−qdot_max ≤ lo ≤ hi ≤ qdot_max``
            (:mod:`omni_gym.control.bounds`); None for ``±c1``. Not with ``c1``.
        current: The current wheel speeds ``r`` (n,) inside the bounds, from which each task's
            change is scaled; None for zero.

    Returns:
        The command (``‖qdot‖∞ ≤ c1``, in ``[lo, hi]`` with bounds) and the per-task scales.

    Raises:
        ValueError: On an empty stack, tasks of different sizes, a bad limit, budget, strategy
            or ``ik``.
    """
    check_strategy(strategy)
    budget = _check_budget(qdot_max, c1)
    _check_tasks(tasks)
    n = tasks[0].n_joints
    box = _single_box(budget, c1, bounds, current, n)
    if strategy == "sns":
        consistent = None if ik is None else consistent_projector(_check_ik(ik, n))
        boxed = bounds is not None or current is not None
        return saturate_sns(tasks, budget, consistent, box if boxed else None)
    with np.errstate(over="ignore"):  # handled below
        q = np.array([task.qdot for task in tasks], dtype=np.float64)
    if not np.isfinite(q).all():
        return _saturate_overflowing_tasks(tasks, box, strategy)
    if current is not None:
        q = reference_changes(q[None], box[None, 0], group_carriers(tasks))[0]
        check_finite(q, "the tasks' changes from current")
    return _saturate_stack(q, box, strategy)


def saturate_contributions(
    qdots: ArrayLike,
    qdot_max: float,
    strategy: Strategy = "paper",
    *,
    c1: float | None = None,
    bounds: tuple[ArrayLike, ArrayLike] | None = None,
    current: ArrayLike | None = None,
) -> SaturationResult:
    """Saturate joint contributions ``q̇_j`` (N, n), by decreasing priority (eqs. 2-8).

    The arguments are :func:`saturate`'s (``c1`` the budget of eq. (6)), the contributions being
    the changes from ``current`` (``sns`` needs :func:`saturate`). ``paper`` follows eqs. (5)-(6):
    ``s_j = σ(‖q̇_j‖∞, c_j)``, ``c_{j+1} = c_j − min(‖q̇_j‖∞, c_j)`` (equal to eq. (6), and exactly
    0 after a scaled task). An all-zero task is reported with scale 1, although eq. (3) gives
    ``σ(0, c) = 0``; the command is the same.

    Returns:
        The command, ``‖qdot‖∞ ≤ c1`` (eq. 8; in ``[lo, hi]`` with bounds), and the scales.

    Raises:
        ValueError: On a non-(N, n) or non-finite ``qdots``, a bad limit, budget, strategy,
            bounds or current speeds (naming the value).

    Example:
        >>> r = saturate_contributions([[2.0, 0.0, 0.0], [0.0, 0.5, 0.0]], 1.0, "paper")
        >>> r.qdot.tolist(), r.scales.tolist(), r.capacities.tolist()
        ([1.0, 0.0, 0.0], [0.5, 0.0], [1.0, 0.0])
        >>> r = saturate_contributions([[2.0, 0.0, 0.0], [0.0, 0.5, 0.0]], 1.0, "margin")
        >>> r.scales.tolist()
        [0.5, 1.0]
    """
    _check_scaling_strategy(strategy)
    budget = _check_budget(qdot_max, c1)
    q = checked_contributions(qdots)
    return _saturate_stack(q, _single_box(budget, c1, bounds, current, q.shape[1]), strategy)


def saturate_batch(
    qdots: ArrayLike,
    qdot_max: float | ArrayLike,
    strategy: Strategy = "paper",
    *,
    c1: float | ArrayLike | None = None,
    bounds: tuple[ArrayLike, ArrayLike] | None = None,
    current: ArrayLike | None = None,
) -> BatchSaturationResult:
    """Saturate a batch of task stacks (B, N, n) in one compiled call.

    Row ``b`` equals ``saturate_contributions(qdots[b], qdot_max[b], strategy, c1=c1[b])`` (or
    with ``bounds=(lo[b], hi[b]), current=current[b]``). ``qdot_max`` and ``c1`` are scalars or
    (B,); ``bounds`` (each) and ``current`` (n,) or (B, n).

    Returns:
        Commands (B, n), scales (B, N), and for ``paper``/``margin`` capacities (B, N).

    Raises:
        ValueError: As :func:`saturate_contributions`, per row.
    """
    _check_scaling_strategy(strategy)
    q = float_array(qdots, "qdots")
    if q.ndim != 3 or 0 in q.shape[1:]:
        raise ValueError(
            f"qdots must be a 3-D array (B rows, N tasks, n joints) with N, n >= 1, got {q.shape}"
        )
    check_finite(q, "qdots")
    limit = _batch_parameter(qdot_max, q.shape[0], "qdot_max")
    ok = np.isfinite(limit) & (limit > 0.0)
    if not ok.all():
        bad = int(np.argmin(ok))
        raise ValueError(
            f"qdot_max must be a finite positive number, got {float(limit[bad])} (row {bad})"
        )
    _check_c1_or_bounds(c1, bounds)
    budget = limit
    if c1 is not None:
        budget = _batch_parameter(c1, q.shape[0], "c1")
        ok = np.isfinite(budget) & (budget >= 0.0) & (budget <= limit)
        if not ok.all():
            bad = int(np.argmin(ok))
            raise ValueError(
                f"c1 must satisfy 0 <= c1 <= qdot_max (eq. 6), got c1={float(budget[bad])} with "
                f"qdot_max={float(limit[bad])} (row {bad})"
            )
    return _saturate_kernel(q, checked_box(bounds, current, budget, q.shape[2]), strategy)


def _check_scaling_strategy(strategy: str) -> None:
    check_strategy(strategy)
    if strategy == "sns":
        raise ValueError(
            "strategy 'sns' needs the task Jacobians to move saturated joints into the null "
            "space; use saturate() with Task objects"
        )


def _check_budget(qdot_max: float, c1: float | None) -> float:
    """The budget ``c_1`` of eq. (6), ``0 ≤ c_1 ≤ q̇_max`` (default ``q̇_max``), both checked."""
    check_positive(qdot_max=qdot_max)  # a real number: not a string, not a bool
    limit = float(qdot_max)
    if c1 is None:
        return limit
    if not is_real_number(c1):
        raise ValueError(f"c1 must be a finite number, got {c1!r}")
    budget = float(c1)
    if not (math.isfinite(budget) and 0.0 <= budget <= limit):
        raise ValueError(
            f"c1 must satisfy 0 <= c1 <= qdot_max (eq. 6), got c1={budget} with qdot_max={limit}"
        )
    return budget


def _check_c1_or_bounds(c1: object, bounds: object) -> None:
    if c1 is not None and bounds is not None:
        raise ValueError("pass either c1 (the symmetric budget) or bounds, not both")


def _single_box(
    budget: float,
    c1: float | None,
    bounds: tuple[ArrayLike, ArrayLike] | None,
    current: ArrayLike | None,
    n: int,
) -> FloatArray:
    """The box (3, n) of one stack: ``±budget`` around 0 by default."""
    _check_c1_or_bounds(c1, bounds)
    box: FloatArray = checked_box(bounds, current, np.array([budget]), n)[0]
    return box


def _check_ik(ik: ArrayLike, n: int) -> FloatArray:
    arr = float_array(ik, "ik")
    if arr.ndim != 2 or arr.shape[0] != n or not 1 <= arr.shape[1] <= n:
        raise ValueError(f"ik must have shape ({n}, k) with 1 <= k <= {n}, got {arr.shape}")
    check_finite(arr, "ik")
    return arr


def _batch_parameter(value: float | ArrayLike, rows: int, name: str) -> FloatArray:
    arr = float_array(value, name)
    if arr.ndim == 0:
        arr = np.full(rows, float(arr))
    if arr.shape != (rows,):
        raise ValueError(f"{name} must be a scalar or have shape ({rows},), got {arr.shape}")
    return arr


def _check_tasks(tasks: Sequence[Task]) -> None:
    if len(tasks) == 0:
        raise ValueError("saturate needs at least one task")
    for k, task in enumerate(tasks):
        if not isinstance(task, Task):
            raise ValueError(f"tasks[{k}] is not a Task, got {type(task).__name__}")
    n = tasks[0].n_joints
    for k, task in enumerate(tasks):
        if task.n_joints != n:
            raise ValueError(
                f"tasks[{k}] ({task.name!r}) has {task.n_joints} joints, "
                f"but tasks[0] ({tasks[0].name!r}) has {n}"
            )


def _saturate_kernel(q: FloatArray, box: FloatArray, strategy: Strategy) -> BatchSaturationResult:
    """``saturate_compiled`` of finite stacks ``q``."""
    rows, tasks, n = q.shape
    qdot, scales, caps = np.empty((rows, n)), np.empty((rows, tasks)), np.empty((rows, tasks))
    with quiet_overflow():
        code = COMPILED_STRATEGIES[strategy]
        saturate_compiled(np.ascontiguousarray(q), box, code, qdot, scales, caps)
    return BatchSaturationResult(
        qdot, scales, caps if strategy in ("paper", "margin") else None, strategy
    )


def _saturate_stack(q: FloatArray, box: FloatArray, strategy: Strategy) -> SaturationResult:
    """One finite stack ``q`` (N, n) in its box (3, n), as a batch of one."""
    res = _saturate_kernel(q[None], box[None], strategy)
    caps = None if res.capacities is None else res.capacities[0]
    return SaturationResult(res.qdot[0], res.scales[0], caps, strategy)


def _saturate_overflowing_tasks(
    tasks: Sequence[Task], box: FloatArray, strategy: Strategy
) -> SaturationResult:
    """Tasks whose ``J⁺ẋ`` overflows float64: solved at an exact power-of-two scale, scaled back."""
    e = math.frexp(max(float(np.abs(t.target).max()) for t in tasks))[1]
    q = np.array([t.pinv @ np.ldexp(t.target, -e) for t in tasks], dtype=np.float64)
    if not np.isfinite(q).all():
        raise ValueError("a task's joint contribution J⁺ẋ overflows float64")
    scaled = np.ldexp(box, -e)
    if np.any(scaled[0]):
        q = reference_changes(q[None], scaled[None, 0], group_carriers(tasks))[0]
    res = _saturate_stack(q, scaled, strategy)
    budget = float(np.abs(box[1:]).max())
    with np.errstate(over="ignore"):
        qd = np.clip(np.ldexp(res.qdot, e), box[1], box[2])
        caps = None if res.capacities is None else np.minimum(np.ldexp(res.capacities, e), budget)
    return SaturationResult(qd, res.scales, caps, strategy)
