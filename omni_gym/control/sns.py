"""Saturation in the Null Space (Flacco, De Luca, Khatib), the ``sns`` strategy, for wheels.

The multi-task velocity-level algorithm of Flacco, De Luca and Khatib, "Control of redundant
robots under hard joint constraints: Saturation in the null space", IEEE T-RO 31(3), 2015
(single-task version: ICRA 2012). Level ``k`` (Jacobian ``J_k``, projector ``P_{k−1}`` onto the
motions the higher levels leave free) iterates: compute its command with the saturated joints
removed from the projector and held at their limits; stop if no joint exceeds its limit; else
keep the best task scale factor this saturation set allows, saturate the most critical joint,
and stop once the rank of ``J_k P̄_k`` drops. The next level uses the augmented projector
``P_k``. A rank-deficient ``J_k P_{k−1}`` is executed in the least-squares sense.

**Wheels are not joints.** The wheel speeds a robot can roll with are the consistent ones,
``q̇ = IK t`` (``t`` the body twist); with ``n > 3`` wheels the rest, ``ker IKᵀ``, is wheels
fighting each other. So SNS for wheels is SNS on the twist, least-norm in the metric of the
wheel speeds: since ``t ↦ IK t`` is an isometry onto ``range(IK)``, that is wheel-space SNS
started from ``P_0 = Π = IK IK⁺`` (:func:`consistent_projector`) instead of ``I``, consistent
by construction. For three wheels ``Π = I`` exactly, and the code takes ``P_0 = I`` itself.
Without ``IK`` every joint velocity counts as consistent: the manipulator case. Pure numpy;
:func:`omni_gym.control.saturation.saturate` validates the stack and calls :func:`saturate_sns`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from omni_gym.control.tasks import SaturationResult, Task, pinv_rank, shared_jacobian_groups
from omni_gym.types import BoolArray, FloatArray

__all__ = ["SNS_LIMIT_RTOL", "consistent_projector", "saturate_sns"]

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


@dataclass(frozen=True, eq=False)
class _Level:
    """One SNS priority level: a Jacobian and the projector ``P_{k−1}`` of the higher levels."""

    jacobian: FloatArray
    projector: FloatArray
    #: ``J⁺`` when ``P_{k−1} = I``, so that the unsaturated top level needs no decomposition.
    pinv: FloatArray | None
    #: Absolute rank tolerance, relative to ``‖J‖``: ``J P̄`` can be small without losing rank.
    rank_tol: float


@dataclass(frozen=True, eq=False)
class _Limits:
    """Per-joint bounds in units of ``2^e``, and the same widened by the relative tolerance."""

    lo: FloatArray
    hi: FloatArray
    lo_tol: FloatArray
    hi_tol: FloatArray

    @classmethod
    def of(cls, lo: FloatArray, hi: FloatArray) -> _Limits:
        # The tolerance u(1 + rtol) − u is exact (Sterbenz), so for the box ±c the widened
        # bounds are exactly ±c(1 + rtol), the velocity-only SNS's limit.
        u = max(float(np.abs(lo).max()), float(np.abs(hi).max()))
        tol = u * (1.0 + SNS_LIMIT_RTOL) - u
        return cls(lo, hi, lo - tol, hi + tol)

    def fits(self, q: FloatArray) -> bool:
        """Whether ``q`` lies within the widened bounds."""
        return bool(np.all(q <= self.hi_tol) and np.all(q >= self.lo_tol))


def saturate_sns(
    tasks: Sequence[Task],
    budget: float,
    consistent: FloatArray | None = None,
    box: FloatArray | None = None,
) -> SaturationResult:
    """Multi-task SNS with task scaling, shared-Jacobian tasks merged into one level each.

    Consecutive tasks with one Jacobian (feed-forward and feedback of a quantity) are one level
    whose target is their sum: the lowest sub-task is scaled first, a higher one only when even
    dropping the lower ones is infeasible. A scale ``s_k`` means ``J_k q̇ = s_k ẋ_k`` (1 for a
    zero target). A level infeasible even at ``s = 0`` is dropped (scales 0); one the higher
    levels leave no freedom (``J_k P_{k−1} = 0``) executes only its zero targets.

    Args:
        tasks: A validated stack, highest priority first.
        budget: The velocity budget ``c_1`` (every joint's limit), ``≥ 0``.
        consistent: ``Π`` (:func:`consistent_projector`), the first ``P_0``; None for ``I``.
        box: Rows ``r`` (the current speeds), ``lo``, ``hi`` (3, n), ``lo ≤ r ≤ hi`` within
            ``±budget``; None for ``±budget`` around 0. Level ``k`` aims at ``J_k r`` plus its
            sub-tasks' changes, the first one ``ẋ − J_k r``.

    Returns:
        The command (``‖qdot‖∞ ≤ budget``, inside the box) and one scale per task.
    """
    n = tasks[0].n_joints
    # Work in units of 2^e, the budget's binade (exact scaling), so that c is about 1.
    e = math.frexp(budget)[1]
    c = math.ldexp(budget, -e)
    if box is None:
        lim = _Limits.of(np.full(n, -c), np.full(n, c))
        qdot = np.zeros(n)
    else:
        lim = _Limits.of(np.ldexp(box[1], -e), np.ldexp(box[2], -e))
        qdot = np.ldexp(box[0], -e)
    scales = np.zeros(len(tasks))
    projector = np.eye(n) if consistent is None else consistent
    top = consistent is None  # P_0 = I: the top level needs no projection
    for group in shared_jacobian_groups(tasks):
        jac = tasks[group[0]].jacobian
        rank_tol = _RANK_RTOL * float(np.linalg.norm(jac))  # Frobenius: no SVD, ≤ √m ‖J‖₂
        level = _Level(jac, projector, tasks[group[0]].pinv if top else None, rank_tol)
        changes = [tasks[k].target for k in group]
        offset = None
        if box is not None:
            current = jac @ box[0]  # the quantity's current value J_k r
            changes[0] = changes[0] - current
            offset = np.ldexp(current, -e)
        if not top and np.linalg.norm(jac @ projector) <= level.rank_tol:
            # No freedom left by the higher levels: nothing of this level can be executed.
            scales[group] = [float(not np.any(x)) for x in changes]
            continue
        targets = [_sns_target(x, e) for x in changes]
        solved = _sns_group(level, targets, offset, qdot, lim)
        if solved is None:
            continue  # dropped: scales stay 0 and P_k = P_{k−1}
        qdot, group_scales = solved
        scales[group] = group_scales
        projector = _augmented_projector(level)
        top = False
    lo, hi = (-budget, budget) if box is None else (box[1], box[2])
    with np.errstate(over="ignore"):
        out = np.clip(np.ldexp(qdot, e), lo, hi)
    return SaturationResult(out, scales, None, "sns")


def consistent_projector(ik: FloatArray) -> FloatArray | None:
    """``Π = IK IK⁺`` (n×n, symmetric), the projector onto the consistent wheel speeds.

    None where a validated ``ik`` (n×k) has rank n (``Π = I`` exactly, e.g. three omni wheels).
    """
    pinv, rank = pinv_rank(ik, max(ik.shape) * float(np.finfo(np.float64).eps), relative=True)
    if rank >= ik.shape[0]:
        return None
    p = ik @ pinv
    return np.asarray(0.5 * (p + p.T), dtype=np.float64)


def _sns_target(target: FloatArray, e: int) -> tuple[FloatArray, int]:
    """``target`` in units of ``2^(e+shift)``, and ``shift``: 0 unless beyond ``2^_SNS_SPAN``.

    So its scale factor stays a normal float; the scale reported is that factor times ``2^-shift``.
    """
    shift = max(0, math.frexp(float(np.abs(target).max()))[1] - e - _SNS_SPAN)
    return np.ldexp(target, -(e + shift)), shift


def _sns_group(
    level: _Level,
    targets: list[tuple[FloatArray, int]],
    offset: FloatArray | None,
    q_prev: FloatArray,
    lim: _Limits,
) -> tuple[FloatArray, list[float]] | None:
    """One SNS level of sub-tasks: command and their scales, or None if infeasible even without.

    ``targets`` are :func:`_sns_target`'s, by priority; ``offset`` is ``J_k r`` (with a box).
    """
    zero = np.zeros_like(targets[0][0])
    start = zero if offset is None else offset
    active = [k for k, (x, _) in enumerate(targets) if np.any(x != 0.0)]
    if not active:
        solved = _sns_level(level, start, zero, q_prev, lim)
        return None if solved is None else (solved[0], [1.0] * len(targets))
    for pos in range(len(active) - 1, -1, -1):
        if any(targets[k][1] > 0 for k in active[:pos]):
            continue  # a target beyond 2^_SNS_SPAN budgets cannot be met in full
        fixed = sum((targets[k][0] for k in active[:pos]), start)  # in priority order
        x_scaled, shift = targets[active[pos]]
        solved = _sns_level(level, fixed, x_scaled, q_prev, lim)
        if solved is not None:
            scales = [1.0] * len(targets)
            scales[active[pos]] = math.ldexp(solved[1], -shift)
            for k in active[pos + 1 :]:
                scales[k] = 0.0
            return solved[0], scales
    return None


def _sns_level(
    level: _Level, x_fixed: FloatArray, x_scaled: FloatArray, q_prev: FloatArray, lim: _Limits
) -> tuple[FloatArray, float] | None:
    """SNS iteration of one level k (T-RO 2015): target ``x_fixed + s·x_scaled``, largest ``s ≤ 1``.

    The rank is compared with that of the unsaturated ``J_k P_{k−1}`` (``m_k`` in the paper at
    full rank). Returns the command and ``s``, or None if no saturation set admits ``s ∈ [0, 1]``.
    """
    n = q_prev.size
    saturated = np.zeros(n, dtype=bool)
    q_null = np.zeros(n)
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
        if lim.fits(q_full):
            return q_full, 1.0
        s, feasible, critical = _task_scaling_factor(a, b, q_full, saturated, lim)
        if feasible and (best is None or s > best[1]):
            candidate = b + s * a
            if lim.fits(candidate):
                best = (candidate, s)
        if critical < 0:
            break
        saturated[critical] = True
        over = q_full[critical] > lim.hi_tol[critical]
        q_null[critical] = lim.hi[critical] if over else lim.lo[critical]
    return best


def _sns_projection(
    level: _Level, saturated: BoolArray, q_null: FloatArray, q_prev: FloatArray
) -> tuple[FloatArray, FloatArray, int]:
    """``(J_k P̄_k)⁺``, the shift that puts the saturated joints at ``q̇_N``, ``rank(J_k P̄_k)``.

    ``P̄_k = (I − ((I − W_k) P_{k−1})⁺) P_{k−1}``; the shift moves in the higher levels' null space.
    """
    p = level.projector
    if not saturated.any():
        if level.pinv is not None:
            return level.pinv, np.zeros_like(q_prev), level.jacobian.shape[0]
        jp_pinv, rank = pinv_rank(level.jacobian @ p, level.rank_tol)
        return jp_pinv, np.zeros_like(q_prev), rank
    rows = p[saturated]  # (I − W_k) P_{k−1} without its zero rows
    rows_pinv, _ = pinv_rank(rows, _RANK_RTOL)
    p_bar = p - rows_pinv @ rows
    # P̂_k (q̇_N − q̇_{k−1}) of the paper is this shift minus its task-k part, which the caller's
    # (J P̄)⁺ (x − J q̇) term removes.
    shift = rows_pinv @ (q_null - q_prev)[saturated]
    jp_pinv, rank = pinv_rank(level.jacobian @ p_bar, level.rank_tol)
    return jp_pinv, shift, rank


def _task_scaling_factor(
    a: FloatArray, b: FloatArray, q_full: FloatArray, saturated: BoolArray, lim: _Limits
) -> tuple[float, bool, int]:
    """Largest ``s ∈ [0, 1]`` with ``lo_i ≤ a_i s + b_i ≤ hi_i`` on every joint; the critical one.

    The paper's getTaskScalingFactor: the critical joint is the unsaturated one over the limit
    at ``s = 1`` with the smallest bound on ``s`` (one that ``s`` cannot move makes the set
    infeasible and is the most critical). Returns ``(s, feasible, critical)``, ``critical = -1``
    if none can be saturated.
    """
    lo, hi = -math.inf, math.inf
    critical, critical_bound = -1, math.inf
    tiny = _DIRECTION_RTOL * float(np.abs(a).max())
    columns = (a, b, q_full, lim.lo, lim.hi, lim.lo_tol, lim.hi_tol)
    for i, (ai, bi, qi, low, high, low_tol, high_tol) in enumerate(
        zip(*(col.tolist() for col in columns), strict=True)
    ):
        if abs(ai) <= tiny:
            inside = low_tol <= bi <= high_tol
            bound_lo, bound_hi = -math.inf, (math.inf if inside else -math.inf)
        else:
            s1, s2 = (low - bi) / ai, (high - bi) / ai
            bound_lo, bound_hi = min(s1, s2), max(s1, s2)
        lo, hi = max(lo, bound_lo), min(hi, bound_hi)
        over = qi > high_tol or qi < low_tol
        if not saturated[i] and over and bound_hi < critical_bound:
            critical, critical_bound = i, bound_hi
    s = min(hi, 1.0)
    feasible = s >= max(lo, 0.0) - _SCALE_SLACK
    return max(s, 0.0), feasible, critical


def _augmented_projector(level: _Level) -> FloatArray:
    """``P_k = P_{k−1} − (J_k P_{k−1})⁺ J_k P_{k−1}``, the null space of levels 1..k."""
    jp = level.jacobian @ level.projector
    jp_pinv, _ = pinv_rank(jp, level.rank_tol)
    p = level.projector - jp_pinv @ jp
    return np.asarray(0.5 * (p + p.T), dtype=np.float64)  # keep it symmetric despite roundoff
