"""Prioritized velocity tasks, the results of saturating them (Section I, eq. 1), shared checks."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.lib.stride_tricks import as_strided
from numpy.typing import ArrayLike

from omni_gym.types import BoolArray, FloatArray
from omni_gym.validation import float_array

__all__ = [
    "STRATEGIES",
    "BatchSaturationResult",
    "SaturationResult",
    "Strategy",
    "Task",
    "check_finite",
    "check_finite_rows",
    "check_strategy",
    "checked_contributions",
    "pinv_rank",
    "shared_jacobian_groups",
]

Strategy = Literal["clip", "uniform", "paper", "margin", "sns"]
#: Every strategy name, in the order of :mod:`omni_gym.control.saturation`'s list.
STRATEGIES: tuple[Strategy, ...] = ("clip", "uniform", "paper", "margin", "sns")


def check_strategy(strategy: str) -> None:
    """``ValueError`` naming the valid strategies unless ``strategy`` is one of them."""
    if strategy not in STRATEGIES:
        raise ValueError(
            f"unknown strategy {strategy!r}; valid strategies: {', '.join(STRATEGIES)}"
        )


def _frozen(arr: FloatArray) -> FloatArray:
    """``arr`` if its data is read-only all the way down (as ``OmniRobot.J_lv``), else a copy.

    A caller's later writes must not change a validated task. The read-only copy keeps the
    strides, since matmul's rounding depends on the layout (a row view of ``Q.T``).
    """
    base: object = arr
    while isinstance(base, np.ndarray) and not base.flags.writeable:
        if base.base is None:
            return arr
        base = base.base  # a view: its data belongs to (and can be written through) its base
    out = arr.copy()
    if out.strides != arr.strides and all(s >= 0 and s % arr.itemsize == 0 for s in arr.strides):
        # copy the memory arr spans (strides >= 0: from its first element on), view it as arr
        last = sum((d - 1) * s for d, s in zip(arr.shape, arr.strides, strict=True))
        span = as_strided(arr, (last // arr.itemsize + 1,), (arr.itemsize,)).copy()
        out = as_strided(span, arr.shape, arr.strides)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Task:
    """A prioritized velocity task ``J q̇ = ẋ`` (Section I, eq. 1).

    The task keeps read-only copies of the arrays (the robot's read-only ones as they are), so
    later writes to the caller's arrays do not change it.

    Args:
        jacobian: Task Jacobian ``J`` (m×n), full row rank, ``m ≤ n``.
        target: Task-space velocity target ``ẋ`` (m,); a scalar is accepted when ``m = 1``.
        name: Used in error messages and diagnostics.
        jacobian_pinv: Precomputed right pseudo-inverse ``J⁺`` (n×m), eq. (22), e.g.
            ``OmniRobot.J_lv_pinv``; trusted (only its shape and finiteness are checked).

    Raises:
        ValueError: Naming the task, on inconsistent shapes, NaN or infinite entries, or (without
            ``jacobian_pinv``) a rank-deficient Jacobian.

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
        jac = float_array(self.jacobian, f"{label}: jacobian")
        if jac.ndim != 2 or 0 in jac.shape:
            raise ValueError(
                f"{label}: jacobian must be a non-empty 2-D (m, n) array, got {jac.shape}"
            )
        m, n = jac.shape
        if m > n:
            raise ValueError(f"{label}: jacobian has more rows than joints, shape {jac.shape}")
        target = float_array(self.target, f"{label}: target")
        if target.ndim == 0 and m == 1:
            target = target.reshape(1)
        if target.shape != (m,):
            raise ValueError(
                f"{label}: target must have shape ({m},) to match jacobian {jac.shape}, "
                f"got {target.shape}"
            )
        check_finite(jac, f"{label}: jacobian")
        check_finite(target, f"{label}: target")
        object.__setattr__(self, "jacobian", _frozen(jac))
        object.__setattr__(self, "target", _frozen(target))
        if self.jacobian_pinv is None:
            pinv, rank = pinv_rank(jac, max(m, n) * float(np.finfo(np.float64).eps), relative=True)
            if rank < m:
                raise ValueError(f"{label}: jacobian {jac.shape} is rank deficient (rank {rank})")
            pinv.setflags(write=False)  # computed here: no one else holds it
        else:
            pinv = float_array(self.jacobian_pinv, f"{label}: jacobian_pinv")
            if pinv.shape != (n, m):
                raise ValueError(
                    f"{label}: jacobian_pinv must have shape ({n}, {m}) for jacobian {jac.shape}, "
                    f"got {pinv.shape}"
                )
            check_finite(pinv, f"{label}: jacobian_pinv")
            pinv = _frozen(pinv)
            object.__setattr__(self, "jacobian_pinv", pinv)
        object.__setattr__(self, "_pinv", pinv)

    @property
    def n_joints(self) -> int:
        """Number of joints (wheels) ``n``."""
        return int(self.jacobian.shape[1])

    @property
    def pinv(self) -> FloatArray:
        """``J⁺`` (n×m): ``jacobian_pinv`` if given, else the Moore-Penrose inverse of ``J``."""
        return self._pinv

    @property
    def qdot(self) -> FloatArray:
        """Joint contribution ``q̇_j = J⁺ ẋ`` (n,), the term of eq. (2), e.g. eqs. (24)-(25)."""
        return np.asarray(self._pinv @ self.target, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class _StrategyOutput:
    """The fields of :class:`SaturationResult` and :class:`BatchSaturationResult`."""

    qdot: FloatArray
    scales: FloatArray
    capacities: FloatArray | None
    strategy: Strategy


@dataclass(frozen=True, eq=False)
class SaturationResult(_StrategyOutput):
    """Saturated command of one task stack.

    Attributes:
        qdot: Commanded joint (wheel) speeds (n,).
        scales: Scale applied to each task (N,), 1 = fully executed; ``clip`` reports ones.
        capacities: ``paper``: the capacities ``c_j`` of eq. (6). ``margin``: the smallest wheel
            margin ``min_i (c_1 − |a_i|)`` left before task ``j`` (``a`` = accumulated command),
            never below the paper's ``c_j``. ``None`` for the other strategies.
        strategy: The strategy that produced this result.
    """

    @property
    def saturated(self) -> bool:
        """Whether any task was scaled below 1."""
        return bool(np.any(self.scales < 1.0))


@dataclass(frozen=True, eq=False)
class BatchSaturationResult(_StrategyOutput):
    """Saturated commands of a batch of task stacks; row ``b`` is one :class:`SaturationResult`."""

    @property
    def saturated(self) -> BoolArray:
        """Per row, whether any task was scaled below 1 (B,)."""
        return np.asarray(np.any(self.scales < 1.0, axis=1))


def _all_finite(arr: FloatArray) -> bool:
    # For the few entries of a task, Python floats beat a numpy ufunc plus reduction.
    if arr.size <= 64:
        return all(map(math.isfinite, arr.ravel().tolist()))
    return bool(np.isfinite(arr).all())


def check_finite(arr: FloatArray, what: str) -> None:
    """``ValueError`` naming ``what`` and the kind of value if ``arr`` has NaN or inf."""
    if not _all_finite(arr):
        kind = "NaN" if np.isnan(arr).any() else "an infinite value"
        raise ValueError(f"{what} has {kind}")


def check_finite_rows(q: FloatArray, what: str) -> None:
    """:func:`check_finite` of a 2-D ``q``, naming the first bad row (``what[row]``)."""
    if not _all_finite(q):
        row = int(np.argmin(np.isfinite(q).all(axis=1)))
        check_finite(q[row], f"{what}[{row}]")


def checked_contributions(qdots: ArrayLike) -> FloatArray:
    """``qdots`` as a finite, non-empty (N tasks, n joints) float64 array, or ``ValueError``."""
    q = float_array(qdots, "qdots")
    if q.ndim != 2 or 0 in q.shape:
        raise ValueError(f"qdots must be a non-empty 2-D array (N tasks, n joints), got {q.shape}")
    check_finite_rows(q, "qdots")
    return q


def pinv_rank(matrix: FloatArray, tol: float, *, relative: bool = False) -> tuple[FloatArray, int]:
    """Pseudo-inverse and rank from one SVD; singular values ``≤ tol`` (× σ_1 if relative) are 0."""
    u, sv, vt = np.linalg.svd(matrix, full_matrices=False)
    if relative:
        tol *= float(sv[0]) if sv.size else 0.0
    keep = sv > tol
    inv = np.zeros_like(sv)
    np.divide(1.0, sv, out=inv, where=keep)
    return np.asarray((vt.T * inv) @ u.T, dtype=np.float64), int(keep.sum())


def shared_jacobian_groups(tasks: Sequence[Task]) -> list[list[int]]:
    """Indices of consecutive tasks with an identical Jacobian (one quantity), one list each."""
    groups = [[0]]
    for k in range(1, len(tasks)):
        a, b = tasks[groups[-1][0]].jacobian, tasks[k].jacobian
        if a is b or (a.shape == b.shape and np.array_equal(a, b)):
            groups[-1].append(k)
        else:
            groups.append([k])
    return groups
