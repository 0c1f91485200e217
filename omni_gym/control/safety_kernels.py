"""The saturation strategies and the safety layer's certificate, compiled with numba.

Every strategy but ``sns`` (:mod:`omni_gym.control.sns`), for any ``T`` tasks and ``n`` wheels,
over stacks of changes ``δ`` (B, T, n), highest priority first, each in a per-wheel box
``lo ≤ q̇ ≤ hi`` around the current speeds ``r``: the command is ``r + Σ_j s_j δ_j``
(derivations: :mod:`omni_gym.control.bounds`). For the box ``±c_1`` around ``r = 0`` these are
the IEEE operations of eqs. (2)-(8), so the same bits. The kernels do not validate: callers pass
C-contiguous float64 arrays of the documented shapes, with at least one task and one wheel,
finite changes and boxes ``lo ≤ r ≤ hi`` (:func:`omni_gym.control.bounds.checked_box`).
"""

from __future__ import annotations

import math
from contextlib import AbstractContextManager, nullcontext
from typing import Any

import numpy as np

from omni_gym.compiler import JIT_ENABLED, jit, jit_inline
from omni_gym.control.tracking_math import task_rows
from omni_gym.types import BoolArray, FloatArray, IntArray

__all__ = [
    "COMPILED_STRATEGIES",
    "certify_compiled",
    "certify_stacks_compiled",
    "quiet_overflow",
    "reference_changes_compiled",
    "report_compiled",
    "saturate_compiled",
    "symmetric_box",
    "twist_tasks_compiled",
]

CLIP, UNIFORM, PAPER, MARGIN = 0, 1, 2, 3
#: Strategy codes of the kernels (every strategy but ``sns``).
COMPILED_STRATEGIES = {"clip": CLIP, "uniform": UNIFORM, "paper": PAPER, "margin": MARGIN}
#: One stack's outputs: the command ``q̇`` (n,), per task the scale ``s_j`` and capacity (T,).
StackOut = tuple[FloatArray, FloatArray, FloatArray]


#: One reusable null context costs less than a new one per call.
_COMPILED_QUIET = nullcontext()


def quiet_overflow() -> AbstractContextManager[Any]:
    """A context for calling the kernels: interpreted, it silences their intended overflows."""
    return _COMPILED_QUIET if JIT_ENABLED else np.errstate(over="ignore")


@jit_inline
def _clamp_box(v: float, lo: float, hi: float) -> float:
    """``v`` clipped to ``[lo, hi]``; a ``v`` inside keeps its sign of zero."""
    return lo if v < lo else (hi if v > hi else v)


@jit_inline
def _offset(base: float, x: float) -> float:
    """``base + x``, and ``x`` itself (its sign of zero too) where ``base`` is zero."""
    return x if base == 0.0 else base + x


@jit_inline
def _inf_norm(x: FloatArray) -> float:
    """``max(max(x), −min(x))`` with Python's ties (the first extreme wins): ``‖x‖∞``."""
    mx: float = x[0]
    mn: float = x[0]
    for i in range(1, x.shape[0]):
        v = x[i]
        if v > mx:
            mx = v
        if v < mn:
            mn = v
    return -mn if -mn > mx else mx


@jit_inline
def _minimum(x: FloatArray) -> float:
    """``min(x)`` with Python's ties."""
    m: float = x[0]
    for i in range(1, x.shape[0]):
        if x[i] < m:
            m = x[i]
    return m


# Rows of a stack's box (3, n) and of the kernels' scratch (5, n). The helpers index these 2-D
# arrays directly instead of taking row views, which numba would build on every call.
R, LO, HI = 0, 1, 2
UP, DN, W_UP, W_DN, ACC = 0, 1, 2, 3, 4


@jit_inline
def _rooms(box: FloatArray, work: FloatArray) -> float:
    """Each wheel's rooms ``U_i = hi_i − r_i``, ``L_i = r_i − lo_i``; returns ``u = max(U, L)``."""
    u = 0.0
    for i in range(box.shape[1]):
        up = box[HI, i] - box[R, i]
        dn = box[R, i] - box[LO, i]
        work[UP, i] = up
        work[DN, i] = dn
        if up > u:
            u = up
        if dn > u:
            u = dn
    return u


@jit_inline
def _weights(unit: float, work: FloatArray) -> bool:
    """``w_i = u/room_i`` (≥ 1; inf without room); returns whether all are 1."""
    ones = True
    for i in range(work.shape[1]):
        up, dn = work[UP, i], work[DN, i]
        if up != unit or dn != unit:
            ones = False
        work[W_UP, i] = 1.0 if up == unit else (unit / up if up > 0.0 else math.inf)
        work[W_DN, i] = 1.0 if dn == unit else (unit / dn if dn > 0.0 else math.inf)
    return ones


@jit_inline
def _gauge(x: FloatArray, j: int, work: FloatArray, ones: bool) -> float:
    """``‖x_j‖_B = max_i (x_ji w⁺_i if x_ji > 0, −x_ji w⁻_i if x_ji < 0)``; ``‖x_j‖∞`` if ``ones``.

    A change fits the box of changes ``[−L, U]`` iff its gauge is ``≤ u``.
    """
    g = 0.0
    for i in range(x.shape[1]):
        v = x[j, i]
        if v > 0.0:
            m = v if ones else v * work[W_UP, i]
        elif v < 0.0:
            m = -v if ones else -v * work[W_DN, i]
        else:
            m = 0.0
        if m > g:
            g = m
    return g


@jit_inline
def _plain_sum(q: FloatArray, e: int, work: FloatArray) -> None:
    """The plain sum ``Σ_j δ_j·2^−e`` of eq. (2) into ``work[ACC]``, task by task (exact)."""
    for i in range(q.shape[1]):
        work[ACC, i] = q[0, i] if e == 0 else math.ldexp(q[0, i], -e)
    for j in range(1, q.shape[0]):
        for i in range(q.shape[1]):
            work[ACC, i] = work[ACC, i] + (q[j, i] if e == 0 else math.ldexp(q[j, i], -e))


@jit_inline
def _uniform(
    q: FloatArray, unit: float, ones: bool, box: FloatArray, qdot: FloatArray, work: FloatArray
) -> float:
    """``uniform``: ``r + s Σ δ_j``, ``s = min(1, u/‖Σ δ_j‖_B)`` (Section I); returns ``s``."""
    n = q.shape[1]
    _plain_sum(q, 0, work)
    g = _gauge(work, ACC, work, ones)
    if g <= unit:
        for i in range(n):
            qdot[i] = _offset(box[R, i], work[ACC, i])
        return 1.0
    # An infinite gauge of a finite sum is a wheel without room in the sum's direction: s = 0.
    if g < math.inf or _inf_norm(work[ACC]) < math.inf:
        s: float = unit / g
        for i in range(n):
            qdot[i] = _clamp_box(_offset(box[R, i], s * work[ACC, i]), box[LO, i], box[HI, i])
        return s
    # The sum overflows float64 (finite addends give ±inf, never NaN). Every strategy is
    # positively homogeneous, so add at the exact power-of-two scale of the largest entry.
    big = _inf_norm(q[0])
    for j in range(1, q.shape[0]):
        nj = _inf_norm(q[j])
        if nj > big:
            big = nj
    e = math.frexp(big)[1]
    _plain_sum(q, e, work)
    g = _gauge(work, ACC, work, ones)
    r: float = math.ldexp(unit, -e) / g
    for i in range(n):
        qdot[i] = _clamp_box(_offset(box[R, i], work[ACC, i] / g * unit), box[LO, i], box[HI, i])
    return 1.0 if r > 1.0 else r


@jit_inline
def _paper(
    q: FloatArray, unit: float, ones: bool, box: FloatArray, out: StackOut, work: FloatArray
) -> None:
    """``paper``: ``s_j = σ(‖δ_j‖_B, c_j)`` (eqs. 3, 5), ``c_{j+1} = c_j − min(‖δ_j‖_B, c_j)``.

    The capacity cascade of eqs. (5)-(6) in the box gauge, ``c_1 = u``; eq. (8) in the box.
    """
    qdot, scales, caps = out
    n = q.shape[1]
    for i in range(n):
        work[ACC, i] = box[R, i]
    c = unit
    for j in range(q.shape[0]):
        norm = _gauge(q, j, work, ones)
        caps[j] = c
        # norm <= c covers σ = 1 (eq. 3 gives c/|x| = 1 at |x| = c) and the zero-task convention.
        if norm <= c:
            s = 1.0
            c = c - norm
            for i in range(n):
                work[ACC, i] = work[ACC, i] + q[j, i]
        else:
            s = c / norm
            c = 0.0  # c − ‖δ_j‖·σ, without the 1e-17 residue of the product
            for i in range(n):
                work[ACC, i] = work[ACC, i] + s * q[j, i]
        scales[j] = s
    for i in range(n):
        qdot[i] = _clamp_box(work[ACC, i], box[LO, i], box[HI, i])


@jit_inline
def _margin(q: FloatArray, box: FloatArray, out: StackOut, work: FloatArray) -> None:
    """``margin``: the largest ``s_j ≤ 1`` with ``lo_i ≤ a_i + s_j δ_{j,i} ≤ hi_i`` per wheel.

    The rooms are updated in place, not recomputed from ``a``, so that each update rounds no
    lower than the paper's capacity update: the scales are at least the paper's for ``±c_1``.
    """
    qdot, scales, caps = out
    n = q.shape[1]
    for i in range(n):
        qdot[i] = box[R, i]  # the accumulated command a
    for j in range(q.shape[0]):
        lo_min, up_min = _minimum(work[DN]), _minimum(work[UP])
        caps[j] = lo_min if lo_min < up_min else up_min
        s = 1.0
        for i in range(n):
            x = q[j, i]
            if x > 0.0:
                r = work[UP, i] / x
                if r < s:
                    s = r
            elif x < 0.0:
                r = work[DN, i] / -x
                if r < s:
                    s = r
        for i in range(n):
            d = s * q[j, i]
            qdot[i] = _clamp_box(qdot[i] + d, box[LO, i], box[HI, i])
            up = work[UP, i] - d
            work[UP, i] = up if up > 0.0 else 0.0  # roundoff may leave -1 ulp
            low = work[DN, i] + d
            work[DN, i] = low if low > 0.0 else 0.0
        scales[j] = s


@jit_inline
def _saturate_stack(
    q: FloatArray, box: FloatArray, strategy: int, out: StackOut, work: FloatArray
) -> None:
    """One stack of changes ``q`` (T, n) in ``box`` (3, n) by ``strategy``; ``work`` (5, n)."""
    if strategy == MARGIN:
        _rooms(box, work)
        _margin(q, box, out, work)
        return
    qdot, scales, caps = out
    if strategy == CLIP:
        _plain_sum(q, 0, work)
        for i in range(q.shape[1]):
            # an overflowed ±inf clips to the bound
            qdot[i] = _clamp_box(_offset(box[R, i], work[ACC, i]), box[LO, i], box[HI, i])
        s = 1.0  # clip scales no task
    else:
        unit = _rooms(box, work)
        ones = _weights(unit, work)
        if strategy == PAPER:
            _paper(q, unit, ones, box, out, work)
            return
        s = _uniform(q, unit, ones, box, qdot, work)
    for j in range(q.shape[0]):
        scales[j] = s
        caps[j] = math.nan  # no capacities


@jit_inline
def _python_sum(q: FloatArray, i: int, neumaier: bool) -> float:
    """``sum(q[:, i])`` as Python's ``sum`` adds floats (``neumaier``: 3.12's compensation)."""
    total: float = 0.0 + q[0, i]
    comp = 0.0
    for j in range(1, q.shape[0]):
        x = q[j, i]
        t = total + x
        if neumaier:
            comp += (total - t) + x if abs(total) >= abs(x) else (x - t) + total
        total = t
    if neumaier and comp != 0.0 and math.isfinite(comp):
        total = total + comp
    return total


@jit
def saturate_compiled(
    q: FloatArray,
    box: FloatArray,
    strategy: int,
    qdot: FloatArray,
    scales: FloatArray,
    caps: FloatArray,
) -> None:
    """Saturate each stack of changes ``q[b]`` from ``r = box[b, 0]`` into ``[lo, hi]`` (eq. 8).

    Args:
        q: Changes ``δ_j`` (B, T, n), highest priority first; finite.
        box: Per stack the reference ``r``, ``lo`` and ``hi`` (B, 3, n), ``lo ≤ r ≤ hi``.
        strategy: A :data:`COMPILED_STRATEGIES` code.
        qdot: Out: commands (B, n).
        scales: Out: per-task scales (B, T).
        caps: Out (B, T): ``paper``: the capacities ``c_j`` of eq. (6) in units of the box's
            largest room; ``margin``: the smallest wheel room left before each task; NaN for
            ``clip`` and ``uniform``.
    """
    work = np.empty((5, q.shape[2]))
    for b in range(q.shape[0]):
        _saturate_stack(q[b], box[b], strategy, (qdot[b], scales[b], caps[b]), work)


@jit
def symmetric_box(c1: FloatArray, n: int) -> FloatArray:
    """The box ``±c_1`` around ``r = 0`` of every row, (B, 3, n): the velocity-only limits."""
    box = np.empty((c1.shape[0], 3, n))
    for b in range(c1.shape[0]):
        box[b, 0], box[b, 1], box[b, 2] = 0.0, -c1[b], c1[b]
    return box


@jit
def report_compiled(
    q: FloatArray,
    qdot: FloatArray,
    limit: float,
    neumaier: bool,
    raw: FloatArray,
    correction: FloatArray,
    intervened: BoolArray,
) -> None:
    """The safety layer's report of commands ``qdot`` (B, n) certified from stacks ``q`` (B, T, n).

    Writes ``raw = Σ_j q̇_j`` (B, n) as Python's ``sum`` adds them (``neumaier``: 3.12's),
    ``correction = ‖qdot − raw‖∞`` (B,) and ``intervened = correction > 1e-12 limit`` (B,).
    """
    for b in range(q.shape[0]):
        qb = q[b]
        worst = 0.0
        for i in range(qb.shape[1]):
            raw[b, i] = _python_sum(qb, i, neumaier)
            gap = abs(qdot[b, i] - raw[b, i])
            if i == 0 or gap > worst:
                worst = gap
        correction[b] = worst
        intervened[b] = worst > 1e-12 * limit


@jit
def certify_compiled(
    q: FloatArray,
    limit: float,
    strategy: int,
    neumaier: bool,
    qdot: FloatArray,
    scales: FloatArray,
    correction: FloatArray,
    intervened: BoolArray,
    raw: FloatArray,
) -> bool:
    """:func:`certify_stacks_compiled` of ``q`` in ``±limit`` around 0 (eq. 8), envs' order.

    Returns:
        Whether every contribution was finite; if not, nothing was written.
    """
    rows, n = q.shape[0], q.shape[2]
    bad = certify_stacks_compiled(
        q, np.empty((rows, 3, n)), np.ones(rows, dtype=np.bool_), False, np.empty(0, np.int64),
        np.empty((0, n, n)), limit, strategy, neumaier, qdot, scales, raw, correction, intervened
    )  # fmt: skip
    return bool(bad == 0)


@jit
def certify_stacks_compiled(
    q: FloatArray,
    box: FloatArray,
    full: BoolArray,
    moving: bool,
    index: IntArray,
    proj: FloatArray,
    limit: float,
    strategy: int,
    neumaier: bool,
    qdot: FloatArray,
    scales: FloatArray,
    raw: FloatArray,
    correction: FloatArray,
    intervened: BoolArray,
) -> int:
    """The safety layer's certificate of stacks in per-wheel boxes, the full boxes velocity-only.

    Row ``b`` of the contributions ``q`` (B, T, n) with ``full[b]`` is certified in ``±limit``
    around 0 (eq. 8), any other in ``box[b]`` (``r``, ``lo``, ``hi``): with ``moving`` its changes
    from ``r`` (tasks ``index`` (K,) carrying ``proj`` (K, n, n) of it), else the contributions,
    are saturated by ``strategy`` into ``qdot`` (B, n) and ``scales`` (B, T); then
    :func:`report_compiled`. Row by row: a row's bits do not depend on its batch.

    Returns:
        0 when certified; 1 if a contribution was not finite, 2 if a change from the current
        speeds of a row not ``full`` was not (then nothing was certified).
    """
    rows, tasks, n = q.shape
    for b in range(rows):
        for j in range(tasks):
            for i in range(n):
                if not math.isfinite(q[b, j, i]):
                    return 1
    changes, work = q.copy(), box.copy()
    if moving:
        reference_changes_compiled(q, np.ascontiguousarray(box[:, 0]), index, proj, changes)
    for b in range(rows):
        if full[b]:
            changes[b] = q[b]
            work[b, 0], work[b, 1], work[b, 2] = 0.0, -limit, limit
            continue
        for j in range(tasks):
            for i in range(n):
                if not math.isfinite(changes[b, j, i]):
                    return 2
    saturate_compiled(changes, work, strategy, qdot, scales, np.empty(scales.shape))
    report_compiled(q, qdot, limit, neumaier, raw, correction, intervened)
    return 0


@jit
def reference_changes_compiled(
    q: FloatArray, current: FloatArray, index: IntArray, proj: FloatArray, out: FloatArray
) -> None:
    """``bounds.reference_changes`` of ``q`` from ``r = current`` (B, n) into ``out`` (B, T, n).

    ``q`` minus ``proj[c] r`` at task ``index[c]``, minus the rest of ``r`` at task 0.
    """
    n = q.shape[2]
    for b in range(q.shape[0]):
        for j in range(q.shape[1]):
            for i in range(n):
                out[b, j, i] = q[b, j, i]
        for i in range(n):
            rest = current[b, i]
            for c in range(index.shape[0]):
                part = 0.0
                for m in range(n):
                    part += proj[c, i, m] * current[b, m]
                out[b, index[c], i] -= part
                rest -= part
            out[b, 0, i] -= rest


@jit
def twist_tasks_compiled(
    command: FloatArray,
    feedforward: FloatArray,
    plv: FloatArray,
    pw: FloatArray,
    position_first: bool,
    out: FloatArray,
) -> None:
    """The safety layer's four twist tasks (B, 4, n) into ``out``, in the rows of ``task_rows``.

    Of body twists ``command`` and ``feedforward`` (B, 3), with ``plv = J_lv⁺`` (n, 2) and
    ``pw = J_w⁺`` (n,); position tasks first (eqs. 30-33) or heading first (36-39).
    """
    pos, head = task_rows(position_first)
    for b in range(command.shape[0]):
        fx, fy, fw = feedforward[b, 0], feedforward[b, 1], feedforward[b, 2]
        cx, cy, cw = command[b, 0] - fx, command[b, 1] - fy, command[b, 2] - fw
        for i in range(plv.shape[0]):
            out[b, pos, i] = plv[i, 0] * fx + plv[i, 1] * fy
            out[b, pos + 1, i] = plv[i, 0] * cx + plv[i, 1] * cy
            out[b, head, i] = pw[i] * fw
            out[b, head + 1, i] = pw[i] * cw
