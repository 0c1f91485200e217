"""The saturation strategies and the safety layer's certificate, compiled with numba.

Each strategy but ``sns`` (:mod:`omni_gym.control.sns`) is written here once, for any number of
tasks ``T`` and wheels ``n``, over a batch of stacks ``q`` (B, T, n), highest priority first:

- ``clip``: the plain sum of eq. (2), each wheel clipped to ``±c_1``;
- ``uniform``: the plain sum scaled by ``min(1, c_1/‖Σ q̇_j‖∞)`` (Section I);
- ``paper``: the capacity cascade, ``s_j = σ(‖q̇_j‖∞, c_j)`` (eqs. 3, 5) and
  ``c_{j+1} = c_j − min(‖q̇_j‖∞, c_j)`` (eq. 6);
- ``margin``: task ``j`` gets the largest ``s_j ≤ 1`` with ``|a_i + s_j q̇_{j,i}| ≤ c_1`` on every
  wheel (``a`` = the accumulated command).

:func:`saturate_compiled` runs a strategy, :func:`report_compiled` adds the safety layer's
report (the unfiltered sum as Python's ``sum`` adds it, the correction, whether it intervened),
:func:`certify_compiled` does both in one pass, and :func:`twist_tasks_compiled` splits twist
commands into the safety layer's four tasks. :mod:`omni_gym.control.saturation` and
:class:`omni_gym.control.safety.SafetyLayer` call them with a batch of one, the vector envs with
every robot. With ``OMNI_GYM_JIT=0`` the same source runs interpreted (same bits: numba compiles
without fast-math, so it keeps every IEEE operation and its order).

The kernels do not validate (numba does not check bounds): callers pass C-contiguous float64
arrays of the documented shapes with at least one task and one wheel, finite contributions and
budgets ``0 ≤ c_1``.
"""

from __future__ import annotations

import math
from contextlib import AbstractContextManager, nullcontext
from typing import Any

import numpy as np

from omni_gym.compiler import JIT_ENABLED, jit, jit_inline
from omni_gym.types import BoolArray, FloatArray

__all__ = [
    "COMPILED_STRATEGIES",
    "certify_compiled",
    "quiet_overflow",
    "report_compiled",
    "saturate_compiled",
    "twist_tasks_compiled",
]

CLIP, UNIFORM, PAPER, MARGIN = 0, 1, 2, 3
#: Strategy codes of the kernels (every strategy but ``sns``).
COMPILED_STRATEGIES = {"clip": CLIP, "uniform": UNIFORM, "paper": PAPER, "margin": MARGIN}


#: Compiled kernels need no context; one reusable null context costs less than a new one per call.
_COMPILED_QUIET = nullcontext()


def quiet_overflow() -> AbstractContextManager[Any]:
    """A context for calling the kernels: interpreted, it silences numpy's overflow warnings.

    Interpreted (``OMNI_GYM_JIT=0``), the kernels compute on numpy scalars, which warn where a
    margin ratio or a plain sum overflows to inf, as the kernels intend; compiled ones never warn.
    """
    return _COMPILED_QUIET if JIT_ENABLED else np.errstate(over="ignore")


@jit_inline
def _clamp(v: float, c: float) -> float:
    """``v`` clipped to ``[−c, c]``; a ``v`` inside keeps its sign of zero."""
    return -c if v < -c else (c if v > c else v)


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


@jit_inline
def _plain_sum(q: FloatArray, e: int, total: FloatArray) -> None:
    """The plain sum ``Σ_j q̇_j·2^−e`` of eq. (2) into ``total``, task by task (exact scaling)."""
    for i in range(q.shape[1]):
        total[i] = q[0, i] if e == 0 else math.ldexp(q[0, i], -e)
    for j in range(1, q.shape[0]):
        for i in range(q.shape[1]):
            total[i] = total[i] + (q[j, i] if e == 0 else math.ldexp(q[j, i], -e))


@jit_inline
def _uniform(q: FloatArray, c1: float, qdot: FloatArray, total: FloatArray) -> float:
    """``uniform``: the plain sum scaled by ``min(1, c_1/‖Σ q̇_j‖∞)``; returns the scale."""
    _plain_sum(q, 0, total)
    norm = _inf_norm(total)
    if norm <= c1:
        for i in range(q.shape[1]):
            qdot[i] = total[i]
        return 1.0
    if norm < math.inf:
        s: float = c1 / norm
        for i in range(q.shape[1]):
            qdot[i] = _clamp(s * total[i], c1)
        return s
    # The sum overflows float64 (finite addends give ±inf, never NaN). Every strategy is
    # positively homogeneous, so add at the exact power-of-two scale of the largest entry.
    big = _inf_norm(q[0])
    for j in range(1, q.shape[0]):
        nj = _inf_norm(q[j])
        if nj > big:
            big = nj
    e = math.frexp(big)[1]
    _plain_sum(q, e, total)
    norm = _inf_norm(total)
    r: float = math.ldexp(c1, -e) / norm
    for i in range(q.shape[1]):
        qdot[i] = _clamp(total[i] / norm * c1, c1)
    return 1.0 if r > 1.0 else r


@jit_inline
def _paper(
    q: FloatArray,
    c1: float,
    qdot: FloatArray,
    scales: FloatArray,
    caps: FloatArray,
    acc: FloatArray,
) -> None:
    """``paper``: the capacity cascade of eqs. (5)-(6); the command obeys eq. (8)."""
    for i in range(q.shape[1]):
        acc[i] = 0.0
    c = c1
    for j in range(q.shape[0]):
        norm = _inf_norm(q[j])
        caps[j] = c
        # norm <= c covers σ = 1 (eq. 3 gives c/|x| = 1 at |x| = c) and the zero-task convention.
        if norm <= c:
            s = 1.0
            c = c - norm
            for i in range(q.shape[1]):
                acc[i] = acc[i] + q[j, i]
        else:
            s = c / norm
            c = 0.0  # c − ‖q̇_j‖∞·σ, without the 1e-17 residue of the product
            for i in range(q.shape[1]):
                acc[i] = acc[i] + s * q[j, i]
        scales[j] = s
    for i in range(q.shape[1]):
        qdot[i] = _clamp(acc[i], c1)


@jit_inline
def _margin(
    q: FloatArray,
    c1: float,
    qdot: FloatArray,
    scales: FloatArray,
    caps: FloatArray,
    upper: FloatArray,
    lower: FloatArray,
) -> None:
    """``margin``: prioritized scaling against every wheel's remaining margin.

    The upper and lower margins ``c_1 ∓ a_i`` are updated in place rather than recomputed from
    ``a``: each update then rounds no lower than the paper's capacity update, so the scales are at
    least the paper's in floating point too, not only in exact arithmetic.
    """
    n = q.shape[1]
    for i in range(n):
        upper[i] = c1
        lower[i] = c1
        qdot[i] = 0.0  # the accumulated command a
    for j in range(q.shape[0]):
        lo_min, up_min = _minimum(lower), _minimum(upper)
        caps[j] = lo_min if lo_min < up_min else up_min
        s = 1.0
        for i in range(n):
            x = q[j, i]
            if x > 0.0:
                r = upper[i] / x
                if r < s:
                    s = r
            elif x < 0.0:
                r = lower[i] / -x
                if r < s:
                    s = r
        for i in range(n):
            d = s * q[j, i]
            qdot[i] = _clamp(qdot[i] + d, c1)
            up = upper[i] - d
            upper[i] = up if up > 0.0 else 0.0  # roundoff may leave -1 ulp
            lo = lower[i] + d
            lower[i] = lo if lo > 0.0 else 0.0
        scales[j] = s


@jit_inline
def _saturate_stack(
    q: FloatArray,
    c1: float,
    strategy: int,
    qdot: FloatArray,
    scales: FloatArray,
    caps: FloatArray,
    work: FloatArray,
) -> None:
    """One stack ``q`` (T, n) by ``strategy``; ``work`` is (2, n) scratch."""
    if strategy == PAPER:
        _paper(q, c1, qdot, scales, caps, work[0])
    elif strategy == MARGIN:
        _margin(q, c1, qdot, scales, caps, work[0], work[1])
    else:
        if strategy == CLIP:
            _plain_sum(q, 0, work[0])
            for i in range(q.shape[1]):
                qdot[i] = _clamp(work[0, i], c1)  # an overflowed ±inf clips to ±c_1
            s = 1.0  # clip scales no task
        else:
            s = _uniform(q, c1, qdot, work[0])
        for j in range(q.shape[0]):
            scales[j] = s
            caps[j] = math.nan  # no capacities


@jit_inline
def _python_sum(q: FloatArray, i: int, neumaier: bool) -> float:
    """``sum(q[:, i])`` exactly as Python's built-in ``sum`` adds floats.

    It starts from the integer 0 and, from Python 3.12 on (``neumaier``), compensates the
    rounding (Neumaier), adding the compensation only if it is finite and non-zero.
    """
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


@jit_inline
def _report_stack(q: FloatArray, qdot: FloatArray, neumaier: bool, raw: FloatArray) -> float:
    """The unfiltered command ``Σ_j q̇_j`` into ``raw``; returns ``‖qdot − raw‖∞``."""
    worst = 0.0
    for i in range(q.shape[1]):
        raw[i] = _python_sum(q, i, neumaier)
        gap = abs(qdot[i] - raw[i])
        if i == 0 or gap > worst:
            worst = gap
    return worst


@jit
def saturate_compiled(
    q: FloatArray,
    c1: FloatArray,
    strategy: int,
    qdot: FloatArray,
    scales: FloatArray,
    caps: FloatArray,
) -> None:
    """Saturate each stack ``q[b]`` by a strategy (eq. 8: ``‖qdot[b]‖∞ ≤ c1[b]``).

    Args:
        q: Contributions (B, T, n), highest priority first; finite.
        c1: Budgets ``c_1 ≥ 0`` (B,).
        strategy: A :data:`COMPILED_STRATEGIES` code.
        qdot: Out: commands (B, n).
        scales: Out: per-task scales (B, T).
        caps: Out: ``paper``: the capacities ``c_j`` of eq. (6); ``margin``: the smallest wheel
            margin before each task; NaN for ``clip`` and ``uniform`` (B, T).
    """
    work = np.empty((2, q.shape[2]))
    for b in range(q.shape[0]):
        _saturate_stack(q[b], c1[b], strategy, qdot[b], scales[b], caps[b], work)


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
    """The safety layer's report of commands ``qdot`` (B, n) certified from stacks ``q``.

    Args:
        q: Contributions (B, T, n).
        qdot: The certified commands (B, n).
        limit: ``q̇_max``.
        neumaier: Python ≥ 3.12's compensated ``sum``.
        raw: Out: the unfiltered commands ``Σ_j q̇_j`` as Python's ``sum`` adds them (B, n).
        correction: Out: ``‖qdot − raw‖∞`` (B,).
        intervened: Out: ``correction > 1e-12 q̇_max`` (B,).
    """
    for b in range(q.shape[0]):
        correction[b] = _report_stack(q[b], qdot[b], neumaier, raw[b])
        intervened[b] = correction[b] > 1e-12 * limit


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
) -> None:
    """The safety layer's certificate of a batch of stacks.

    :func:`saturate_compiled` with ``c_1 = q̇_max``, then :func:`report_compiled`.

    Args:
        q: Contributions (B, T, n), highest priority first; finite.
        limit: ``q̇_max`` (the budget ``c_1``).
        strategy: A :data:`COMPILED_STRATEGIES` code.
        neumaier: Python ≥ 3.12's compensated ``sum``.
        qdot: Out: certified commands (B, n).
        scales: Out: per-task scales (B, T).
        correction: Out: ``‖q̇ − Σ_j q̇_j‖∞`` (B,).
        intervened: Out: ``correction > 1e-12 q̇_max`` (B,), bool.
        raw: Out: the unfiltered commands ``Σ_j q̇_j`` (B, n).
    """
    caps = np.empty(scales.shape)
    saturate_compiled(q, np.full(q.shape[0], limit), strategy, qdot, scales, caps)
    report_compiled(q, qdot, limit, neumaier, raw, correction, intervened)


@jit
def twist_tasks_compiled(
    command: FloatArray,
    feedforward: FloatArray,
    plv: FloatArray,
    pw: FloatArray,
    position_first: bool,
    out: FloatArray,
) -> None:
    """The safety layer's four twist tasks into ``out`` (B, 4, n), by priority.

    ``position_ff = J_lv⁺ ᴮṙ_d``, ``position_cmd = J_lv⁺ (v_cmd − ᴮṙ_d)``, ``heading_ff = J_w⁺ φ̇_d``
    and ``heading_cmd = J_w⁺ (ω_cmd − φ̇_d)`` (see :mod:`omni_gym.control.safety`).

    Args:
        command: Commanded body twists ``(v_x, v_y, ω)`` (B, 3).
        feedforward: Feed-forward body twists (B, 3).
        plv: ``J_lv⁺`` (n, 2).
        pw: ``J_w⁺`` as a vector (n,).
        position_first: Position tasks first (eqs. 30-33 order), else heading first (36-39).
        out: Destination (B, 4, n).
    """
    first, second = (0, 2) if position_first else (2, 0)
    for b in range(command.shape[0]):
        fx, fy, fw = feedforward[b, 0], feedforward[b, 1], feedforward[b, 2]
        cx, cy, cw = command[b, 0] - fx, command[b, 1] - fy, command[b, 2] - fw
        for i in range(plv.shape[0]):
            out[b, first, i] = plv[i, 0] * fx + plv[i, 1] * fy
            out[b, first + 1, i] = plv[i, 0] * cx + plv[i, 1] * cy
            out[b, second, i] = pw[i] * fw
            out[b, second + 1, i] = pw[i] * cw
