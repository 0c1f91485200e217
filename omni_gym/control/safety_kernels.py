"""The safety layer's certificate, compiled with numba (:mod:`omni_gym.compiler`).

:func:`twist_tasks_compiled` builds the four twist tasks of
:meth:`omni_gym.control.safety.SafetyLayer.twist_contributions` and :func:`certify_compiled`
saturates prioritized contributions with the ``paper`` cascade (eqs. 5-6) or ``margin`` and
reports the unfiltered sum and the correction, for a batch of stacks at once. Both perform the
operations of the interpreted code (``saturation._paper_rows`` / ``_margin_rows``, Python's
``sum``) in the same order, so each row equals it bit for bit (tested). The single safety layer
runs them with a batch of one, the vector envs with all robots.

The kernels do not validate (numba does not check bounds): callers pass C-contiguous float64
arrays of the documented shapes with at least one task and one wheel, and finite
contributions (the callers check them as ``saturate_contributions`` does).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from omni_gym.compiler import jit
from omni_gym.model.robot import FloatArray

__all__ = ["COMPILED_STRATEGIES", "certify_compiled", "twist_tasks_compiled"]

#: Strategy codes of :func:`certify_compiled`.
COMPILED_STRATEGIES = {"paper": 0, "margin": 1}


@jit
def twist_tasks_compiled(
    command: FloatArray,
    feedforward: FloatArray,
    plv: FloatArray,
    pw: FloatArray,
    position_first: bool,
    out: FloatArray,
) -> None:
    """:func:`twist_task_contributions` into ``out`` (B, 4, n), compiled, the same operations.

    Args:
        command: Commanded body twists (B, 3).
        feedforward: Feed-forward body twists (B, 3).
        plv: ``J_lv⁺`` (n, 2).
        pw: ``J_w⁺`` as a vector (n,).
        position_first: Position tasks first, else heading first.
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


@jit
def certify_compiled(
    q: FloatArray,
    limit: float,
    strategy: int,
    neumaier: bool,
    qdot: FloatArray,
    scales: FloatArray,
    correction: FloatArray,
    intervened: Any,
    raw: FloatArray,
) -> None:
    """The safety layer's batched certificate, compiled: saturation, raw sum, correction.

    Row ``b`` equals :meth:`omni_gym.control.safety.SafetyLayer.certify_contributions` of ``q[b]``
    bit for bit: the ``paper`` capacity cascade of eqs. (5)-(6) or the ``margin`` scaling with
    the operations of ``saturation._paper_rows`` / ``_margin_rows``, the unfiltered command
    ``Σ_j q̇_j`` as Python's ``sum`` adds it (as ``envs.batch_math.python_sum_over_tasks``),
    and the correction ``‖q̇ − Σ_j q̇_j‖∞``.

    Args:
        q: Contributions (B, T, n), highest priority first; finite.
        limit: ``q̇_max`` (the budget ``c_1``).
        strategy: :data:`COMPILED_STRATEGIES` code.
        neumaier: Python ≥ 3.12's compensated ``sum``.
        qdot: Out: certified commands (B, n).
        scales: Out: per-task scales (B, T).
        correction: Out: ``‖q̇ − Σ_j q̇_j‖∞`` (B,).
        intervened: Out: ``correction > 1e-12 q̇_max`` (B,), bool.
        raw: Out: the unfiltered commands ``Σ_j q̇_j`` (B, n).
    """
    n_tasks, n = q.shape[1], q.shape[2]
    acc = np.empty(n)
    upper = np.empty(n)
    lower = np.empty(n)
    c1 = limit
    for b in range(q.shape[0]):
        if strategy == 0:  # paper, eqs. (5)-(6)
            acc[:] = 0.0
            c = c1
            for j in range(n_tasks):
                mx = q[b, j, 0]
                mn = q[b, j, 0]
                for i in range(1, n):
                    v = q[b, j, i]
                    if v > mx:
                        mx = v
                    if v < mn:
                        mn = v
                norm = -mn if -mn > mx else mx
                if norm <= c:
                    s = 1.0
                    c -= norm
                    for i in range(n):
                        acc[i] = acc[i] + q[b, j, i]
                else:
                    s = c / norm
                    c = 0.0
                    for i in range(n):
                        acc[i] = acc[i] + s * q[b, j, i]
                scales[b, j] = s
            for i in range(n):
                v = acc[i]
                qdot[b, i] = -c1 if v < -c1 else (c1 if v > c1 else v)
        else:  # margin
            for i in range(n):
                upper[i] = c1
                lower[i] = c1
                acc[i] = 0.0
            for j in range(n_tasks):
                s = 1.0
                for i in range(n):
                    x = q[b, j, i]
                    if x > 0.0:
                        r = upper[i] / x
                        if r < s:
                            s = r
                    elif x < 0.0:
                        r = lower[i] / -x
                        if r < s:
                            s = r
                for i in range(n):
                    d = s * q[b, j, i]
                    a = acc[i] + d
                    acc[i] = -c1 if a < -c1 else (c1 if a > c1 else a)
                    up = upper[i] - d
                    upper[i] = up if up > 0.0 else 0.0
                    lo = lower[i] + d
                    lower[i] = lo if lo > 0.0 else 0.0
                scales[b, j] = s
            for i in range(n):
                qdot[b, i] = acc[i]
        worst = 0.0
        for i in range(n):
            total = 0.0 + q[b, 0, i]
            comp = 0.0
            for j in range(1, n_tasks):
                x = q[b, j, i]
                t = total + x
                if neumaier:
                    comp += (total - t) + x if abs(total) >= abs(x) else (x - t) + total
                total = t
            if neumaier and comp != 0.0 and math.isfinite(comp):
                total = total + comp
            raw[b, i] = total
            gap = abs(qdot[b, i] - total)
            if i == 0 or gap > worst:
                worst = gap
        correction[b] = worst
        intervened[b] = worst > 1e-12 * limit
