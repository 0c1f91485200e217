"""Saturation strategies for prioritized joint-velocity tasks, Section II of the paper.

A *task* is a joint-velocity contribution ``q̇_j`` (n wheels); tasks are ordered by decreasing
priority (task 0 first). Without saturation the command is the plain sum of eq. (2),
``q̇_d = Σ_j q̇_j``; a strategy replaces it by a command with ``‖q̇_d‖∞ ≤ c_1 ≤ q̇_max`` (eq. 8)
and reports, per task, the scale it actually applied (1 = fully executed):

- ``clip``: plain sum, each wheel clipped to ``±c_1`` (a bare actuator); the only strategy that
  corrupts the direction of the command.
- ``uniform``: plain sum scaled by ``min(1, c_1/‖Σ q̇_j‖∞)``, one scale for every task (Section I).
- ``paper``: the capacity cascade of eqs. (3)-(6), exactly as written.
- ``margin``: prioritized scaling against each wheel's *remaining* margin instead of an ∞-norm
  capacity; it keeps the headroom ``paper`` throws away, and its scales are never below the paper's.
- ``sns``: Saturation in the Null Space (Flacco, De Luca, Khatib 2012/2015), multi-task, with task
  scaling; it needs task Jacobians, see :func:`saturate`.

``c_1`` (argument ``c1``, default ``q̇_max``) is the velocity budget of eq. (6); every strategy uses
it as its wheel limit. All strategies are positively homogeneous, ``f(λq̇, λc_1) = λ f(q̇, c_1)``,
which the implementation exploits (with exact power-of-two factors) to stay finite for every finite
input, from 1e-300 to 1e308.

SNS, as implemented here: the multi-task velocity-level algorithm of Flacco, De Luca and Khatib,
"Control of redundant robots under hard joint constraints: Saturation in the null space", IEEE
T-RO 31(3), 2015 (single-task version: ICRA 2012), with the symmetric bounds ``±c_1`` as the only
joint limits. Level ``k`` (Jacobian ``J_k``, projector ``P_{k−1}`` onto the null space of the
higher levels) iterates: compute its command with the saturated joints removed from the projector
and held at their limits by null-space motion; stop if no joint exceeds its limit; else record the
task scale factor this saturation set allows (keeping the best one), saturate the most critical
joint, and stop with the best scale once the rank of ``J_k P̄_k`` drops. The next level uses the
augmented projector ``P_k``. Consecutive tasks with an identical Jacobian are merged into one level
(details in :func:`saturate`). A level whose ``J_k P_{k−1}`` is rank deficient (more task rows
than free joints) is executed in the least-squares sense; its scale refers to the commanded target.

Pure numpy: no pymunk, no gymnasium. :func:`saturate_contributions` is the hot path of the
environments; for a handful of wheels it runs on Python floats, which beats small-array numpy.
:func:`saturate_batch` performs the same arithmetic, vectorized over a batch, so its rows equal the
single-row results.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

Strategy = Literal["clip", "uniform", "paper", "margin", "sns"]
#: Every strategy name, in the order of the list above.
STRATEGIES: tuple[Strategy, ...] = ("clip", "uniform", "paper", "margin", "sns")

#: SNS may exceed the limit by this relative amount before it counts as a violation; the final
#: command is clamped to the limit, so the overshoot that reaches the wheels is pure roundoff.
SNS_LIMIT_RTOL = 1e-9
#: Singular values below this fraction of ``‖J‖`` (or of 1 for projectors) count as zero in SNS.
_RANK_RTOL = 1e-10
#: In SNS a joint whose task direction is below this fraction of the largest one is unaffected by
#: the scale factor (it is saturated, or pinned by higher-priority tasks).
_DIRECTION_RTOL = 1e-12
#: Slack on the SNS scale interval, so that a one-point interval survives roundoff.
_SCALE_SLACK = 1e-12
#: SNS stores targets at most ``2^_SNS_SPAN`` times the budget (see :func:`_sns_target`), far
#: from overflow, and with scale factors far from subnormal numbers.
_SNS_SPAN = 900

Rows = list[list[float]]
_RowResult = tuple[list[float], list[float], list[float] | None]


def sigma(x: float, c: float) -> float:
    """Scale factor ``σ(x, c)`` of eq. (3), with ``σ(x, 0) = 0`` for every ``x`` (eq. 4).

    ``x·σ(x, c)`` is ``x`` clipped to ``[-c, c]``; note ``σ(0, c) = 0`` (eq. 3, first case).

    Args:
        x: The value to scale, e.g. a task's ``‖q̇_j‖∞``.
        c: Its capacity, ``c ≥ 0``.

    Returns:
        0 if ``x = 0``; 1 if ``0 < |x| < c``; ``c/|x|`` otherwise.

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
    if ax < c:
        return 1.0
    return c / ax


# --------------------------------------------------------------------------------------------
# Tasks and results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Task:
    """A prioritized velocity task ``J q̇ = ẋ`` (Section I, eq. 1).

    Args:
        jacobian: Task Jacobian ``J`` (m×n), full row rank, ``m ≤ n``.
        target: Task-space velocity target ``ẋ`` (m,); a scalar is accepted when ``m = 1``.
        name: Used in error messages and diagnostics.
        jacobian_pinv: Precomputed right pseudo-inverse ``J⁺`` (n×m), eq. (22), so that building a
            task every control step does not cost a decomposition. Trusted: only its shape and
            finiteness are checked, it must satisfy ``J J⁺ = I`` (the Moore-Penrose inverse, e.g.
            :attr:`omni_gym.model.robot.OmniRobot.J_lv_pinv`).

    Raises:
        ValueError: On inconsistent shapes, NaN or infinite entries, or (without ``jacobian_pinv``)
            a rank-deficient Jacobian; the message names the task and the problem.

    Example:
        >>> task = Task(np.array([[1.0, 0.0, 0.0]]), 2.0, "x")
        >>> task.qdot.tolist()
        [2.0, 0.0, 0.0]
    """

    jacobian: FloatArray
    target: FloatArray
    name: str = ""
    jacobian_pinv: FloatArray | None = None
    _pinv: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        label = f"task {self.name!r}" if self.name else "task"
        jac = _float_array(self.jacobian, f"{label}: jacobian")
        if jac.ndim != 2 or 0 in jac.shape:
            raise ValueError(
                f"{label}: jacobian must be a non-empty 2-D (m, n) array, got {jac.shape}"
            )
        m, n = jac.shape
        if m > n:
            raise ValueError(f"{label}: jacobian has more rows than joints, shape {jac.shape}")
        target = _float_array(self.target, f"{label}: target")
        if target.ndim == 0 and m == 1:
            target = target.reshape(1)
        if target.shape != (m,):
            raise ValueError(
                f"{label}: target must have shape ({m},) to match jacobian {jac.shape}, "
                f"got {target.shape}"
            )
        _check_finite(jac, f"{label}: jacobian")
        _check_finite(target, f"{label}: target")
        object.__setattr__(self, "jacobian", jac)
        object.__setattr__(self, "target", target)
        object.__setattr__(self, "_pinv", self._checked_pinv(label, jac))

    def _checked_pinv(self, label: str, jac: FloatArray) -> FloatArray:
        m, n = jac.shape
        if self.jacobian_pinv is None:
            pinv, rank = _pinv_rank(jac, max(m, n) * float(np.finfo(np.float64).eps), relative=True)
            if rank < m:
                raise ValueError(f"{label}: jacobian {jac.shape} is rank deficient (rank {rank})")
            return pinv
        pinv = _float_array(self.jacobian_pinv, f"{label}: jacobian_pinv")
        if pinv.shape != (n, m):
            raise ValueError(
                f"{label}: jacobian_pinv must have shape ({n}, {m}) for jacobian {jac.shape}, "
                f"got {pinv.shape}"
            )
        _check_finite(pinv, f"{label}: jacobian_pinv")
        object.__setattr__(self, "jacobian_pinv", pinv)
        return pinv

    @property
    def n_joints(self) -> int:
        """Number of joints (wheels) ``n``."""
        return int(self.jacobian.shape[1])

    @property
    def qdot(self) -> FloatArray:
        """Joint contribution ``q̇_j = J⁺ ẋ`` (n,), the term of eq. (2), e.g. eqs. (24)-(25)."""
        return np.asarray(self._pinv @ self.target, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class SaturationResult:
    """Saturated command of one task stack.

    Attributes:
        qdot: Commanded joint (wheel) speeds (n,).
        scales: Scale applied to each task (N,), 1 = fully executed. ``clip`` applies no per-task
            scale and reports ones: its distortion shows in ``qdot`` differing from the plain sum.
        capacities: ``paper``: the capacities ``c_j`` of eq. (6). ``margin``: the smallest wheel
            margin ``min_i (c_1 − |a_i|)`` left before task ``j`` (``a`` = accumulated command),
            which is never below the paper's ``c_j``. ``None`` for the other strategies.
        strategy: The strategy that produced this result.
    """

    qdot: FloatArray
    scales: FloatArray
    capacities: FloatArray | None
    strategy: Strategy

    @property
    def saturated(self) -> bool:
        """Whether any task was scaled below 1."""
        return bool(np.any(self.scales < 1.0))


@dataclass(frozen=True, eq=False)
class BatchSaturationResult:
    """Saturated commands of a batch of task stacks; row ``b`` is one :class:`SaturationResult`.

    Attributes:
        qdot: Commanded joint speeds (B, n).
        scales: Per-task scales (B, N).
        capacities: (B, N) for ``paper`` and ``margin`` (see :class:`SaturationResult`), else None.
        strategy: The strategy that produced this result.
    """

    qdot: FloatArray
    scales: FloatArray
    capacities: FloatArray | None
    strategy: Strategy

    @property
    def saturated(self) -> NDArray[np.bool_]:
        """Per row, whether any task was scaled below 1 (B,)."""
        return np.asarray(np.any(self.scales < 1.0, axis=1))


# --------------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------------


def saturate(
    tasks: Sequence[Task],
    qdot_max: float,
    strategy: Strategy = "paper",
    *,
    c1: float | None = None,
) -> SaturationResult:
    """Saturate a stack of tasks, ordered by decreasing priority.

    For every strategy but ``sns`` this is :func:`saturate_contributions` applied to the
    contributions ``q̇_j = J_j⁺ ẋ_j`` (no decomposition when the tasks carry ``jacobian_pinv``).

    ``sns`` is the multi-task Saturation in the Null Space of Flacco, De Luca and Khatib (IEEE
    T-RO 31(3), 2015; velocity level, with task scaling), see the module docstring. Consecutive
    tasks with an identical Jacobian (feedforward and feedback of one quantity) cannot be stacked
    there, since the second one has no null space left to act in; they are merged into one SNS
    level whose target is their sum, keeping their priority inside the level: the lowest sub-task is
    scaled first (the largest scale with the higher ones in full), and a higher one only when even
    dropping the lower ones is infeasible. Scales are reported per original task. A task with a
    zero target counts as fully executed unless its level had to be dropped. In ``sns`` a scale
    ``s_k`` means ``J_k q̇ = s_k ẋ_k``; a level that cannot hold even ``s = 0`` given the higher
    levels is dropped (scale 0, its Jacobian does not constrain the lower levels), and so is one
    left without any freedom by them (``J_k P_{k−1} = 0``, e.g. a full-twist residual below the
    position and heading tasks of a three-wheel robot).

    Args:
        tasks: The tasks, highest priority first; all with the same number of joints.
        qdot_max: Wheel-speed limit ``q̇_max > 0``.
        strategy: One of :data:`STRATEGIES`.
        c1: Velocity budget ``c_1`` of eq. (6), ``0 ≤ c1 ≤ qdot_max``; default ``qdot_max``.

    Returns:
        The command, ``‖qdot‖∞ ≤ c1`` for every strategy, and the per-task scales.

    Raises:
        ValueError: On an empty stack, tasks of different sizes, a bad limit, budget or strategy.
    """
    _check_strategy(strategy)
    limit = _check_qdot_max(qdot_max)
    budget = _check_c1(c1, limit)
    _check_tasks(tasks)
    if strategy == "sns":
        return _saturate_sns(tasks, budget)
    with np.errstate(over="ignore"):  # handled below
        q = np.array([task.qdot for task in tasks], dtype=np.float64)
    if _all_finite(q):
        return _saturate_rows(q, budget, strategy)
    return _saturate_overflowing_tasks(tasks, budget, strategy)


def saturate_contributions(
    qdots: ArrayLike,
    qdot_max: float,
    strategy: Strategy = "paper",
    *,
    c1: float | None = None,
) -> SaturationResult:
    """Saturate joint contributions ``q̇_j``, ordered by decreasing priority (eqs. 2-8).

    ``paper`` follows eqs. (5)-(6): ``s_j = σ(‖q̇_j‖∞, c_j)``, ``c_{j+1} = c_j − min(‖q̇_j‖∞, c_j)``
    (equal to eq. (6), and exactly 0 after a scaled task). A task with an all-zero contribution is
    reported with scale 1 (nothing to execute), although eq. (3) gives ``σ(0, c) = 0``; the command
    is the same either way. ``margin`` keeps the accumulated command ``a`` and gives task ``j`` the
    largest ``s_j ≤ 1`` with ``|a_i + s_j q̇_{j,i}| ≤ c_1`` on every wheel; its scales are never
    below the paper's.

    Args:
        qdots: Contributions (N, n), highest priority first.
        qdot_max: Wheel-speed limit ``q̇_max > 0``.
        strategy: Any of :data:`STRATEGIES` but ``sns`` (which needs Jacobians, use
            :func:`saturate`).
        c1: Velocity budget ``c_1`` of eq. (6), ``0 ≤ c1 ≤ qdot_max``; default ``qdot_max``.

    Returns:
        The command, ``‖qdot‖∞ ≤ c1 ≤ qdot_max`` for every strategy (eq. 8), and the scales.

    Raises:
        ValueError: On a non-(N, n) or non-finite ``qdots``, a bad limit, budget or strategy.

    Example:
        >>> r = saturate_contributions([[2.0, 0.0, 0.0], [0.0, 0.5, 0.0]], 1.0, "paper")
        >>> r.qdot.tolist(), r.scales.tolist(), r.capacities.tolist()
        ([1.0, 0.0, 0.0], [0.5, 0.0], [1.0, 0.0])
        >>> r = saturate_contributions([[2.0, 0.0, 0.0], [0.0, 0.5, 0.0]], 1.0, "margin")
        >>> r.scales.tolist()
        [0.5, 1.0]
    """
    _check_strategy(strategy)
    if strategy == "sns":
        raise ValueError(_SNS_NEEDS_JACOBIANS)
    limit = _check_qdot_max(qdot_max)
    budget = _check_c1(c1, limit)
    return _saturate_rows(_checked_contributions(qdots), budget, strategy)


def saturate_batch(
    qdots: ArrayLike,
    qdot_max: float | ArrayLike,
    strategy: Strategy = "paper",
    *,
    c1: float | ArrayLike | None = None,
) -> BatchSaturationResult:
    """Saturate a batch of task stacks at once, vectorized over the batch.

    Row ``b`` equals ``saturate_contributions(qdots[b], qdot_max[b], strategy, c1=c1[b])``: the
    arithmetic is the same, operation by operation.

    Args:
        qdots: Contributions (B, N, n), highest priority first along axis 1.
        qdot_max: Wheel-speed limit, a scalar or one per row (B,).
        strategy: ``clip``, ``uniform``, ``paper`` or ``margin``.
        c1: Budget ``c_1`` of eq. (6), a scalar or (B,), ``0 ≤ c1 ≤ qdot_max``; default
            ``qdot_max``.

    Returns:
        Commands (B, n), scales (B, N), and for ``paper``/``margin`` capacities (B, N).

    Raises:
        ValueError: As :func:`saturate_contributions`, per row.
    """
    _check_strategy(strategy)
    if strategy == "sns":
        raise ValueError(_SNS_NEEDS_JACOBIANS)
    q = _float_array(qdots, "qdots")
    if q.ndim != 3 or 0 in q.shape[1:]:
        raise ValueError(
            f"qdots must be a 3-D array (B rows, N tasks, n joints) with N, n >= 1, got {q.shape}"
        )
    _check_finite(q, "qdots")
    limit = _batch_parameter(qdot_max, q.shape[0], "qdot_max")
    ok = np.isfinite(limit) & (limit > 0.0)
    if not ok.all():
        bad = int(np.argmin(ok))
        raise ValueError(
            f"qdot_max must be a finite positive number, got {float(limit[bad])} (row {bad})"
        )
    budget = limit if c1 is None else _batch_budget(c1, limit)
    qd, scales, caps = _BATCH_KERNELS[strategy](q, budget)
    return BatchSaturationResult(qd, scales, caps, strategy)


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------

_SNS_NEEDS_JACOBIANS = (
    "strategy 'sns' needs the task Jacobians to move saturated joints into the null space; "
    "use saturate() with Task objects"
)


def _check_strategy(strategy: str) -> None:
    if strategy not in STRATEGIES:
        raise ValueError(
            f"unknown strategy {strategy!r}; valid strategies: {', '.join(STRATEGIES)}"
        )


def _check_qdot_max(qdot_max: float) -> float:
    try:
        limit = float(qdot_max)
    except (TypeError, ValueError):
        raise ValueError(f"qdot_max must be a finite positive number, got {qdot_max!r}") from None
    if not (math.isfinite(limit) and limit > 0.0):
        raise ValueError(f"qdot_max must be a finite positive number, got {limit}")
    return limit


def _check_c1(c1: float | None, limit: float) -> float:
    """Budget ``c_1`` of eq. (6): ``0 ≤ c_1 ≤ q̇_max``."""
    if c1 is None:
        return limit
    try:
        budget = float(c1)
    except (TypeError, ValueError):
        raise ValueError(f"c1 must be a finite number, got {c1!r}") from None
    if not (math.isfinite(budget) and 0.0 <= budget <= limit):
        raise ValueError(
            f"c1 must satisfy 0 <= c1 <= qdot_max (eq. 6), got c1={budget} with qdot_max={limit}"
        )
    return budget


def _batch_parameter(value: float | ArrayLike, rows: int, name: str) -> FloatArray:
    arr = _float_array(value, name)
    if arr.ndim == 0:
        arr = np.full(rows, float(arr))
    if arr.shape != (rows,):
        raise ValueError(f"{name} must be a scalar or have shape ({rows},), got {arr.shape}")
    return arr


def _batch_budget(c1: float | ArrayLike, limit: FloatArray) -> FloatArray:
    budget = _batch_parameter(c1, limit.shape[0], "c1")
    ok = np.isfinite(budget) & (budget >= 0.0) & (budget <= limit)
    if not ok.all():
        bad = int(np.argmin(ok))
        raise ValueError(
            f"c1 must satisfy 0 <= c1 <= qdot_max (eq. 6), got c1={float(budget[bad])} with "
            f"qdot_max={float(limit[bad])} (row {bad})"
        )
    return budget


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


def _checked_contributions(qdots: ArrayLike) -> FloatArray:
    """``qdots`` as a finite, non-empty (N tasks, n joints) float64 array, or ``ValueError``."""
    q = _float_array(qdots, "qdots")
    if q.ndim != 2 or 0 in q.shape:
        raise ValueError(f"qdots must be a non-empty 2-D array (N tasks, n joints), got {q.shape}")
    _check_finite_rows(q, "qdots")
    return q


def _float_array(value: ArrayLike | float | None, what: str) -> FloatArray:
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a rectangular array of numbers") from None


def _all_finite(arr: FloatArray) -> bool:
    # For the few entries of a task, Python floats beat a numpy ufunc plus reduction.
    if arr.size <= 64:
        return all(map(math.isfinite, arr.ravel().tolist()))
    return bool(np.isfinite(arr).all())


def _check_finite(arr: FloatArray, what: str) -> None:
    if not _all_finite(arr):
        kind = "NaN" if np.isnan(arr).any() else "an infinite value"
        raise ValueError(f"{what} has {kind}")


def _check_finite_rows(q: FloatArray, what: str) -> None:
    if not _all_finite(q):
        row = int(np.argmin(np.isfinite(q).all(axis=1)))
        _check_finite(q[row], f"{what}[{row}]")


# --------------------------------------------------------------------------------------------
# Single-stack kernels, on Python floats (faster than numpy for a few wheels)
# --------------------------------------------------------------------------------------------


def _saturate_rows(q: FloatArray, budget: float, strategy: Strategy) -> SaturationResult:
    qd, scales, caps = _ROW_KERNELS[strategy](q.tolist(), budget)
    # Lists of Python floats always become float64 arrays.
    return SaturationResult(
        np.array(qd), np.array(scales), None if caps is None else np.array(caps), strategy
    )


def _plain_sum(rows: Rows) -> list[float]:
    """Plain sum of eq. (2), task by task (the batch kernels add in the same order)."""
    total = list(rows[0])
    for q in rows[1:]:
        total = [t + x for t, x in zip(total, q, strict=True)]
    return total


def _clamp(values: list[float], c: float) -> list[float]:
    return [-c if v < -c else (c if v > c else v) for v in values]


def _clip_rows(rows: Rows, c1: float) -> _RowResult:
    """Plain sum (eq. 2), each wheel clipped to ``±c_1``: what a bare actuator does."""
    # A sum that overflows is ±inf, never NaN (finite addends), and clips to ±c_1.
    return _clamp(_plain_sum(rows), c1), [1.0] * len(rows), None


def _uniform_rows(rows: Rows, c1: float) -> _RowResult:
    """Plain sum scaled by ``min(1, c_1/‖Σ q̇_j‖∞)``, Section I."""
    total = _plain_sum(rows)
    norm = max(max(total), -min(total))
    if norm <= c1:
        return total, [1.0] * len(rows), None
    if norm < math.inf:
        s = c1 / norm
        return _clamp([s * t for t in total], c1), [s] * len(rows), None
    s, qd = _uniform_overflowing(rows, c1)
    return qd, [s] * len(rows), None


def _uniform_overflowing(rows: Rows, c1: float) -> tuple[float, list[float]]:
    """Uniform scaling of a sum beyond float64's range: add at a power-of-two scale."""
    e = math.frexp(max(max(max(q), -min(q)) for q in rows))[1]
    total = _plain_sum([[math.ldexp(x, -e) for x in q] for q in rows])
    norm = max(max(total), -min(total))
    s = min(math.ldexp(c1, -e) / norm, 1.0)
    return s, _clamp([t / norm * c1 for t in total], c1)


def _paper_rows(rows: Rows, c1: float) -> _RowResult:
    """Capacity cascade, eqs. (5)-(6); the command obeys eq. (8)."""
    acc = [0.0] * len(rows[0])
    scales: list[float] = []
    caps: list[float] = []
    c = c1
    for q in rows:
        norm = max(max(q), -min(q))
        caps.append(c)
        # norm <= c covers σ = 1 (eq. 3 gives c/|x| = 1 at |x| = c) and the zero-task convention.
        if norm <= c:
            s = 1.0
            c -= norm
            acc = [a + x for a, x in zip(acc, q, strict=True)]
        else:
            s = c / norm
            c = 0.0  # c − ‖q̇_j‖∞·σ, without the 1e-17 residue of the product
            acc = [a + s * x for a, x in zip(acc, q, strict=True)]
        scales.append(s)
    return _clamp(acc, c1), scales, caps


def _margin_rows(rows: Rows, c1: float) -> _RowResult:
    """Prioritized scaling against every wheel's remaining margin.

    The upper and lower margins ``c_1 ∓ a_i`` are updated in place rather than recomputed from
    ``a``: each update then rounds no lower than the paper's capacity update, so the scales are at
    least the paper's in floating point too, not only in exact arithmetic.
    """
    wheels = range(len(rows[0]))
    upper, lower, acc = [c1] * len(wheels), [c1] * len(wheels), [0.0] * len(wheels)
    scales: list[float] = []
    caps: list[float] = []
    for q in rows:
        caps.append(min(min(upper), min(lower)))
        s = 1.0
        for i in wheels:
            x = q[i]
            if x > 0.0:
                r = upper[i] / x
                if r < s:
                    s = r
            elif x < 0.0:
                r = lower[i] / -x
                if r < s:
                    s = r
        for i in wheels:
            d = s * q[i]
            a = acc[i] + d
            acc[i] = -c1 if a < -c1 else (c1 if a > c1 else a)
            up = upper[i] - d
            upper[i] = up if up > 0.0 else 0.0  # roundoff may leave -1 ulp
            lo = lower[i] + d
            lower[i] = lo if lo > 0.0 else 0.0
        scales.append(s)
    return acc, scales, caps


_ROW_KERNELS: dict[str, Callable[[Rows, float], _RowResult]] = {
    "clip": _clip_rows,
    "uniform": _uniform_rows,
    "paper": _paper_rows,
    "margin": _margin_rows,
}


def _saturate_overflowing_tasks(
    tasks: Sequence[Task], budget: float, strategy: Strategy
) -> SaturationResult:
    """Tasks whose ``J⁺ẋ`` overflows float64.

    The strategies are positively homogeneous, so solve at an exact power-of-two scale and scale
    back.
    """
    e = math.frexp(max(float(np.abs(t.target).max()) for t in tasks))[1]
    q = np.array([t._pinv @ np.ldexp(t.target, -e) for t in tasks], dtype=np.float64)
    if not np.isfinite(q).all():
        raise ValueError("a task's joint contribution J⁺ẋ overflows float64")
    res = _saturate_rows(q, math.ldexp(budget, -e), strategy)
    with np.errstate(over="ignore"):
        qd = np.clip(np.ldexp(res.qdot, e), -budget, budget)
        caps = None if res.capacities is None else np.minimum(np.ldexp(res.capacities, e), budget)
    return SaturationResult(qd, res.scales, caps, strategy)


# --------------------------------------------------------------------------------------------
# Batch kernels: the arithmetic of the row kernels, vectorized over axis 0
# --------------------------------------------------------------------------------------------

_BatchResult = tuple[FloatArray, FloatArray, FloatArray | None]


def _batch_sum(q: FloatArray) -> FloatArray:
    total = q[:, 0].copy()
    for j in range(1, q.shape[1]):
        total += q[:, j]
    return total


def _clip_batch(q: FloatArray, c1: FloatArray) -> _BatchResult:
    with np.errstate(over="ignore"):
        total = _batch_sum(q)
    qd = np.clip(total, -c1[:, None], c1[:, None])
    return qd, np.ones(q.shape[:2]), None


def _uniform_batch(q: FloatArray, c1: FloatArray) -> _BatchResult:
    with np.errstate(over="ignore", invalid="ignore"):
        total = _batch_sum(q)
        norm = np.abs(total).max(axis=1)
    over = norm > c1
    s = np.ones_like(norm)
    np.divide(c1, norm, out=s, where=over)
    with np.errstate(invalid="ignore"):  # 0·inf in overflowed rows, replaced below
        scaled = np.clip(s[:, None] * total, -c1[:, None], c1[:, None])
    qd = np.where(over[:, None], scaled, total)
    huge = ~np.isfinite(norm)
    if huge.any():
        s[huge], qd[huge] = _uniform_overflowing_batch(q[huge], c1[huge])
    return qd, np.repeat(s[:, None], q.shape[1], axis=1), None


def _uniform_overflowing_batch(q: FloatArray, c1: FloatArray) -> tuple[FloatArray, FloatArray]:
    e = np.frexp(np.abs(q).max(axis=(1, 2)))[1]
    total = _batch_sum(np.ldexp(q, -e[:, None, None]))
    norm = np.abs(total).max(axis=1)
    s = np.minimum(np.ldexp(c1, -e) / norm, 1.0)
    qd = np.clip(total / norm[:, None] * c1[:, None], -c1[:, None], c1[:, None])
    return s, qd


def _task_major(q: FloatArray) -> FloatArray:
    """``q`` (B, N, n) as (N, n, B), contiguous: each task's wheel is one row over the batch.

    Reductions over the few wheels then run along a long contiguous axis, which numpy does
    several times faster than along a short last axis.
    """
    return np.ascontiguousarray(q.transpose(1, 2, 0))


def _batch_major(*arrays: FloatArray) -> tuple[FloatArray, ...]:
    """The kernels' (…, B) results back as contiguous (B, …) arrays."""
    return tuple(np.ascontiguousarray(a.T) for a in arrays)


def _paper_batch(q: FloatArray, c1: FloatArray) -> _BatchResult:
    qt = _task_major(q)
    tasks, n, rows = qt.shape
    norms = np.abs(qt).max(axis=1)  # ‖q̇_j‖∞, (N, B)
    scales = np.ones((tasks, rows))
    caps = np.empty((tasks, rows))
    acc = np.zeros((n, rows))
    c = c1.copy()
    for j in range(tasks):
        nj = norms[j]
        caps[j] = c
        over = nj > c
        if over.any():
            np.divide(c, nj, out=scales[j], where=over)  # eq. (5)
            c = np.where(over, 0.0, c - nj)  # eq. (6)
        else:
            c = c - nj
        acc = acc + scales[j] * qt[j]
    qd, sc, cp = _batch_major(np.clip(acc, -c1, c1), scales, caps)
    return qd, sc, cp


def _margin_batch(q: FloatArray, c1: FloatArray) -> _BatchResult:
    qt = _task_major(q)
    tasks, n, rows = qt.shape
    upper = np.repeat(c1[None, :], n, axis=0)  # per-wheel margins, (n, B)
    lower = upper.copy()
    acc = np.zeros((n, rows))
    scales = np.empty((tasks, rows))
    caps = np.empty((tasks, rows))
    ratio = np.empty((n, rows))
    for j in range(tasks):
        qj = qt[j]
        caps[j] = np.minimum(upper.min(axis=0), lower.min(axis=0))
        ratio.fill(np.inf)
        with np.errstate(over="ignore"):
            np.divide(upper, qj, out=ratio, where=qj > 0.0)
            np.divide(lower, -qj, out=ratio, where=qj < 0.0)
        s = np.minimum(ratio.min(axis=0), 1.0)
        step = s * qj
        acc = np.clip(acc + step, -c1, c1)
        with np.errstate(over="ignore"):
            upper = np.maximum(upper - step, 0.0)
            lower = np.maximum(lower + step, 0.0)
        scales[j] = s
    qd, sc, cp = _batch_major(acc, scales, caps)
    return qd, sc, cp


_BATCH_KERNELS: dict[str, Callable[[FloatArray, FloatArray], _BatchResult]] = {
    "clip": _clip_batch,
    "uniform": _uniform_batch,
    "paper": _paper_batch,
    "margin": _margin_batch,
}


# --------------------------------------------------------------------------------------------
# Saturation in the Null Space (Flacco, De Luca, Khatib, IEEE T-RO 31(3), 2015)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Level:
    """One SNS priority level: a Jacobian and the projector ``P_{k−1}`` of the higher levels."""

    jacobian: FloatArray
    projector: FloatArray
    #: ``J⁺`` when ``P_{k−1} = I``, so that the unsaturated top level needs no decomposition.
    pinv: FloatArray | None
    #: Absolute rank tolerance, relative to ``‖J‖``: ``J P̄`` can be small without losing rank.
    rank_tol: float


def _saturate_sns(tasks: Sequence[Task], budget: float) -> SaturationResult:
    """Multi-task SNS with task scaling, shared-Jacobian tasks merged into one level each."""
    n = tasks[0].n_joints
    # Work in units of 2^e, the budget's binade (exact scaling), so that c is about 1.
    e = math.frexp(budget)[1]
    c = math.ldexp(budget, -e)
    scales = np.zeros(len(tasks))
    qdot = np.zeros(n)
    projector = np.eye(n)
    top = True
    for group in _shared_jacobian_groups(tasks):
        jac = tasks[group[0]].jacobian
        level = _Level(
            jac,
            projector,
            tasks[group[0]]._pinv if top else None,
            _RANK_RTOL * float(np.linalg.norm(jac)),  # Frobenius: no SVD, within √m of ‖J‖₂
        )
        if not top and np.linalg.norm(jac @ projector) <= level.rank_tol:
            # No freedom left by the higher levels: nothing of this level can be executed.
            scales[group] = [float(not np.any(tasks[k].target)) for k in group]
            continue
        targets = [_sns_target(tasks[k].target, e) for k in group]
        solved = _sns_group(level, targets, qdot, c)
        if solved is None:
            continue  # dropped: scales stay 0 and P_k = P_{k−1}
        qdot, group_scales = solved
        scales[group] = group_scales
        projector = _augmented_projector(level)
        top = False
    with np.errstate(over="ignore"):
        out = np.clip(np.ldexp(qdot, e), -budget, budget)
    return SaturationResult(out, scales, None, "sns")


def _sns_target(target: FloatArray, e: int) -> tuple[FloatArray, int]:
    """A target in units of ``2^e``, and its extra exponent ``shift``.

    A target beyond ``2^_SNS_SPAN`` budgets is stored as ``target·2^-(e+shift)`` (``shift > 0``)
    instead, so that the scale factor SNS computes for it stays a normal float; the scale it
    reports is that factor times ``2^-shift``, below ``2^-_SNS_SPAN`` anyway.
    """
    shift = max(0, math.frexp(float(np.abs(target).max()))[1] - e - _SNS_SPAN)
    return np.ldexp(target, -(e + shift)), shift


def _shared_jacobian_groups(tasks: Sequence[Task]) -> list[list[int]]:
    """Indices of consecutive tasks with an identical Jacobian, one list per SNS level."""
    groups = [[0]]
    for k in range(1, len(tasks)):
        a, b = tasks[groups[-1][0]].jacobian, tasks[k].jacobian
        if a is b or (a.shape == b.shape and np.array_equal(a, b)):
            groups[-1].append(k)
        else:
            groups.append([k])
    return groups


def _sns_group(
    level: _Level, targets: list[tuple[FloatArray, int]], q_prev: FloatArray, c: float
) -> tuple[FloatArray, list[float]] | None:
    """One SNS level made of sub-tasks sharing its Jacobian, scaled lowest sub-task first.

    Args:
        level: The level's Jacobian and projector.
        targets: Per sub-task, by priority, the target and its extra exponent (:func:`_sns_target`).
        q_prev: The command of the higher levels.
        c: The budget.

    Returns:
        The command after this level and one scale per sub-task, or None if the level is
        infeasible even with every sub-task dropped.
    """
    zero = np.zeros_like(targets[0][0])
    active = [k for k, (x, _) in enumerate(targets) if np.any(x != 0.0)]
    if not active:
        solved = _sns_level(level, zero, zero, q_prev, c)
        return None if solved is None else (solved[0], [1.0] * len(targets))
    for pos in range(len(active) - 1, -1, -1):
        if any(targets[k][1] > 0 for k in active[:pos]):
            continue  # a target beyond 2^_SNS_SPAN budgets cannot be met in full
        fixed = zero
        for k in active[:pos]:
            fixed = fixed + targets[k][0]
        x_scaled, shift = targets[active[pos]]
        solved = _sns_level(level, fixed, x_scaled, q_prev, c)
        if solved is not None:
            scales = [1.0] * len(targets)
            scales[active[pos]] = math.ldexp(solved[1], -shift)
            for k in active[pos + 1 :]:
                scales[k] = 0.0
            return solved[0], scales
    return None


def _sns_level(
    level: _Level, x_fixed: FloatArray, x_scaled: FloatArray, q_prev: FloatArray, c: float
) -> tuple[FloatArray, float] | None:
    """SNS iteration of one priority level k, T-RO 2015 (multi-task algorithm, velocity level).

    Target ``x_fixed + s·x_scaled``, ``s ∈ [0, 1]`` as large as possible. Starting with no joint
    saturated, repeat: compute the level's command ``q̇_k`` with the saturated joints removed from
    the projector ``P̄_k`` and held at their limits (``q̇_N``) by motion in the null space of the
    higher levels; stop if it fits; else record the task scale factor this saturation set allows
    (keeping the best, ``s*``), saturate the most critical joint, and stop when the rank of
    ``J_k P̄_k`` drops (then ``s*`` is the answer). The rank is compared with that of the
    unsaturated ``J_k P_{k−1}`` (``m_k`` in the paper when the level is full rank).

    Returns:
        The command and the scale, or None if no saturation set admits an ``s ∈ [0, 1]``.
    """
    n = q_prev.size
    saturated = np.zeros(n, dtype=bool)
    q_null = np.zeros(n)
    limit = c * (1.0 + SNS_LIMIT_RTOL)
    best: tuple[FloatArray, float] | None = None
    full_rank = -1
    for _ in range(n + 1):
        jp_pinv, shift, rank = _sns_projection(level, saturated, q_null, q_prev)
        if full_rank < 0:
            full_rank = rank
        elif rank < full_rank:
            break
        base = q_prev + shift
        b = base + jp_pinv @ (x_fixed - level.jacobian @ base)  # the command at s = 0
        a = jp_pinv @ x_scaled  # its change per unit of s
        q_full = a + b
        if np.abs(q_full).max() <= limit:
            return q_full, 1.0
        s, feasible, critical = _task_scaling_factor(a, b, q_full, saturated, c, limit)
        if feasible and (best is None or s > best[1]):
            candidate = b + s * a
            if np.abs(candidate).max() <= limit:
                best = (candidate, s)
        if critical < 0:
            break
        saturated[critical] = True
        q_null[critical] = math.copysign(c, q_full[critical])
    return best


def _sns_projection(
    level: _Level, saturated: BoolArray, q_null: FloatArray, q_prev: FloatArray
) -> tuple[FloatArray, FloatArray, int]:
    """Projection pieces of one SNS iteration.

    Returns:
        ``(J_k P̄_k)⁺`` with ``P̄_k = (I − ((I − W_k) P_{k−1})⁺) P_{k−1}``, the motion in the null
        space of the higher levels that puts the saturated joints at ``q̇_N``, and the rank of
        ``J_k P̄_k``.
    """
    p = level.projector
    if not saturated.any():
        if level.pinv is not None:
            return level.pinv, np.zeros_like(q_prev), level.jacobian.shape[0]
        jp_pinv, rank = _pinv_rank(level.jacobian @ p, level.rank_tol)
        return jp_pinv, np.zeros_like(q_prev), rank
    rows = p[saturated]  # (I − W_k) P_{k−1} without its zero rows
    rows_pinv, _ = _pinv_rank(rows, _RANK_RTOL)
    p_bar = p - rows_pinv @ rows
    # P̂_k (q̇_N − q̇_{k−1}) of the paper is this shift minus its task-k part, which the caller's
    # (J P̄)⁺ (x − J q̇) term removes.
    shift = rows_pinv @ (q_null - q_prev)[saturated]
    jp_pinv, rank = _pinv_rank(level.jacobian @ p_bar, level.rank_tol)
    return jp_pinv, shift, rank


def _task_scaling_factor(
    a: FloatArray,
    b: FloatArray,
    q_full: FloatArray,
    saturated: BoolArray,
    c: float,
    limit: float,
) -> tuple[float, bool, int]:
    """Largest ``s ∈ [0, 1]`` with ``|a_i s + b_i| ≤ c`` for all joints, and the critical joint.

    Generalizes the paper's getTaskScalingFactor: the most critical joint is the unsaturated
    joint, among those over the limit at ``s = 1``, whose bound on ``s`` is smallest; a joint that
    ``s`` cannot move but is over the limit makes the set infeasible and is the most critical.

    Returns:
        ``(s, feasible, critical)``, ``critical = -1`` if no joint can be saturated.
    """
    lo, hi = -math.inf, math.inf
    critical, critical_bound = -1, math.inf
    tiny = _DIRECTION_RTOL * float(np.abs(a).max())
    for i, (ai, bi, qi, sat) in enumerate(
        zip(a.tolist(), b.tolist(), q_full.tolist(), saturated.tolist(), strict=True)
    ):
        if abs(ai) <= tiny:
            bound_lo, bound_hi = -math.inf, (math.inf if abs(bi) <= limit else -math.inf)
        else:
            s1, s2 = (-c - bi) / ai, (c - bi) / ai
            bound_lo, bound_hi = min(s1, s2), max(s1, s2)
        lo, hi = max(lo, bound_lo), min(hi, bound_hi)
        if not sat and abs(qi) > limit and bound_hi < critical_bound:
            critical, critical_bound = i, bound_hi
    s = min(hi, 1.0)
    feasible = s >= max(lo, 0.0) - _SCALE_SLACK
    return max(s, 0.0), feasible, critical


def _augmented_projector(level: _Level) -> FloatArray:
    """``P_k = P_{k−1} − (J_k P_{k−1})⁺ J_k P_{k−1}``, the null space of levels 1..k."""
    jp = level.jacobian @ level.projector
    jp_pinv, _ = _pinv_rank(jp, level.rank_tol)
    p = level.projector - jp_pinv @ jp
    return np.asarray(0.5 * (p + p.T), dtype=np.float64)  # keep it symmetric despite roundoff


def _pinv_rank(matrix: FloatArray, tol: float, *, relative: bool = False) -> tuple[FloatArray, int]:
    """Moore-Penrose pseudo-inverse and rank from one SVD.

    Singular values ``≤ tol`` (times the largest one if ``relative``) count as zero.
    """
    u, sv, vt = np.linalg.svd(matrix, full_matrices=False)
    if relative:
        tol *= float(sv[0]) if sv.size else 0.0
    keep = sv > tol
    inv = np.zeros_like(sv)
    np.divide(1.0, sv, out=inv, where=keep)
    return np.asarray((vt.T * inv) @ u.T, dtype=np.float64), int(keep.sum())
