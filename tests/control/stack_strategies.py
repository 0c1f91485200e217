"""Hypothesis strategies and small helpers shared by the saturation and SNS tests."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from omni_gym.control.saturation import Task
from omni_gym.model.robot import OmniRobot

PROPERTY = settings(max_examples=200, deadline=None)


def property_of(*strategies: st.SearchStrategy[Any]) -> Callable[[Any], Any]:
    """``@given(*strategies)`` under the :data:`PROPERTY` settings."""
    return lambda test: PROPERTY(given(*strategies)(test))


class Budget(NamedTuple):
    """A limit ``qdot_max``, the caller's ``c1`` (None: the default) and the ``c1`` in force."""

    qmax: float
    c1: float | None
    c: float


# Nasty floats (1e300, subnormals, 0) mixed with moderate ones, so both extreme magnitudes and
# partial saturation are common.
values = st.one_of(
    st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False),
    st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False),
)
limits = st.one_of(st.floats(1e-300, 1e300), st.floats(0.1, 20.0))


@st.composite
def stacks(draw: st.DrawFn, n_tasks: tuple[int, int] = (1, 5)) -> np.ndarray:
    n = draw(st.integers(3, 6))
    tasks = draw(st.integers(*n_tasks))
    q = draw(hnp.arrays(np.float64, (tasks, n), elements=values))
    for j in range(tasks):  # some all-zero tasks, to exercise the zero-norm convention
        if draw(st.integers(0, 9)) == 0:
            q[j] = 0.0
    return q


@st.composite
def budgets(draw: st.DrawFn) -> Budget:
    """A :class:`Budget`: ``c1`` None (the default, then ``qdot_max`` is in force) or a fraction."""
    qmax = draw(limits)
    if draw(st.booleans()):
        return Budget(qmax, None, qmax)
    c1 = qmax * draw(st.floats(0.0, 1.0))
    return Budget(qmax, c1, c1)


def inf_norm(x: np.ndarray) -> float:
    return float(np.abs(x).max())


@st.composite
def task_stacks(draw: st.DrawFn) -> list[Task]:
    """Tasks with random, well-conditioned, full-rank Jacobians; consecutive tasks may share one."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.integers(3, 6))
    tasks: list[Task] = []
    jac: np.ndarray | None = None
    for k in range(draw(st.integers(1, 5))):
        if jac is None or not draw(st.booleans()):
            m = draw(st.integers(1, min(3, n)))
            jac = rng.normal(size=(m, n))
            while np.linalg.cond(jac) > 1e3:
                jac = rng.normal(size=(m, n))
        target = draw(hnp.arrays(np.float64, (jac.shape[0],), elements=values))
        if draw(st.integers(0, 9)) == 0:
            target[:] = 0.0
        tasks.append(Task(jac, target, f"t{k}"))
    return tasks


def controller_tasks(
    r: OmniRobot, pos_ff: np.ndarray, pos_fb: np.ndarray, w_ff: float, w_fb: float
) -> list[Task]:
    return [
        Task(r.J_lv, pos_ff, "position_ff", r.J_lv_pinv),
        Task(r.J_lv, pos_fb, "position_fb", r.J_lv_pinv),
        Task(r.J_w, np.array([w_ff]), "heading_ff", r.J_w_pinv),
        Task(r.J_w, np.array([w_fb]), "heading_fb", r.J_w_pinv),
    ]
