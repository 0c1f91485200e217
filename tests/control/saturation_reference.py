"""A readable reference of the contribution strategies, on Python floats, one stack at a time.

Written from the paper (eqs. 2-8) and DESIGN.md, independently of omni_gym's compiled kernel,
so that the tests can compare the kernel with it value for value. It adds and multiplies in
the order the definitions read (task by task, wheel by wheel), which is also the order the
kernel keeps, so finite results agree exactly.
"""

from __future__ import annotations

import math
from functools import reduce

Stack = list[list[float]]


def _inf_norm(v: list[float]) -> float:
    return max(abs(x) for x in v)


def _clamp(v: list[float], c: float) -> list[float]:
    return [min(max(x, -c), c) for x in v]


def plain_sum(q: Stack) -> list[float]:
    """Eq. (2): ``Σ_j q̇_j``, adding task after task."""
    return reduce(lambda acc, row: [a + x for a, x in zip(acc, row, strict=True)], q)


def clip(q: Stack, c1: float) -> tuple[list[float], list[float]]:
    """What a bare actuator does: the plain sum, each wheel clipped to ``±c_1``."""
    return _clamp(plain_sum(q), c1), [1.0] * len(q)


def uniform(q: Stack, c1: float) -> tuple[list[float], list[float]]:
    """Section I: the plain sum scaled by ``min(1, c_1/‖Σ q̇_j‖∞)``, one scale for all tasks."""
    total = plain_sum(q)
    norm = _inf_norm(total)
    if norm == math.inf:  # add at the power-of-two scale of the largest entry (exact)
        e = math.frexp(max(_inf_norm(row) for row in q))[1]
        total = plain_sum([[math.ldexp(x, -e) for x in row] for row in q])
        norm = _inf_norm(total)
        s = min(math.ldexp(c1, -e) / norm, 1.0)
        return _clamp([t / norm * c1 for t in total], c1), [s] * len(q)
    if norm <= c1:
        return total, [1.0] * len(q)
    s = c1 / norm
    return _clamp([s * t for t in total], c1), [s] * len(q)


def paper(q: Stack, c1: float) -> tuple[list[float], list[float], list[float]]:
    """The capacity cascade: ``s_j = σ(‖q̇_j‖∞, c_j)`` (eqs. 3, 5), ``c_{j+1}`` by eq. (6).

    A zero task counts as executed (scale 1) rather than ``σ(0, c) = 0``; the command is the same.
    """
    acc = [0.0] * len(q[0])
    scales, caps = [], []
    c = c1
    for row in q:
        norm = _inf_norm(row)
        caps.append(c)
        s = 1.0 if norm <= c else c / norm
        c = c - norm if norm <= c else 0.0  # c_j − min(‖q̇_j‖∞, c_j)
        acc = [a + s * x for a, x in zip(acc, row, strict=True)]
        scales.append(s)
    return _clamp(acc, c1), scales, caps


def margin(q: Stack, c1: float) -> tuple[list[float], list[float], list[float]]:
    """Each task gets the largest ``s ≤ 1`` with ``|a_i + s q̇_{j,i}| ≤ c_1`` on every wheel.

    The margins ``c_1 − a_i`` (upper) and ``c_1 + a_i`` (lower) are carried along.
    """
    n = len(q[0])
    acc, upper, lower = [0.0] * n, [c1] * n, [c1] * n
    scales, caps = [], []
    for row in q:
        caps.append(min(upper + lower))
        bounds = [upper[i] / x for i, x in enumerate(row) if x > 0.0]
        bounds += [lower[i] / -x for i, x in enumerate(row) if x < 0.0]
        s = min([1.0, *bounds])
        for i, x in enumerate(row):
            d = s * x
            acc[i] = min(max(acc[i] + d, -c1), c1)
            upper[i] = max(upper[i] - d, 0.0)
            lower[i] = max(lower[i] + d, 0.0)
        scales.append(s)
    return acc, scales, caps


def reference(q: Stack, c1: float, strategy: str) -> tuple[list[float], list[float]]:
    """``(command, scales)`` of ``strategy`` (``clip``, ``uniform``, ``paper`` or ``margin``)."""
    result = {"clip": clip, "uniform": uniform, "paper": paper, "margin": margin}[strategy](q, c1)
    return result[0], result[1]
