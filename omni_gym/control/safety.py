"""The safety layer: a learned policy's high-level command filtered by the capacity cascade.

A commanded body twist ``(v_x, v_y, ω)`` is split into prioritized tasks, in the spirit of
eqs. (30)-(33) / (36)-(39): the reference feed-forward of each quantity first, then the part of
the command beyond it (the policy's "correction")::

    position_ff  = J_lv⁺ ᴮṙ_d          position_cmd = J_lv⁺ (v_cmd − ᴮṙ_d)
    heading_ff   = J_w⁺ φ̇_d            heading_cmd  = J_w⁺ (ω_cmd − φ̇_d)

ordered position-first or heading-first, and saturated by a strategy of
:mod:`omni_gym.control.saturation` (default ``paper``, eqs. 5-6). Whatever the command, the
result obeys ``‖q̇‖∞ ≤ q̇_max`` (eq. 8) and a lower-priority task never takes capacity from a
higher one. When a command passes unchanged (eq. 2) depends on the strategy: ``clip``, ``uniform``
and ``sns`` pass every command whose wheel speeds fit; ``paper`` passes a command whose tasks fit
one after the other by their ∞-norms (eq. 6 spends capacity ``‖q̇_j‖∞`` per task), and
``margin`` one whose tasks fit one after the other wheel by wheel. So ``paper`` and ``margin``
can scale a command that fits only because its tasks partly cancel on a wheel (e.g. position
``(0.289, 0.205)`` m/s with rotation ``0.719`` rad/s and no feed-forward: the wheels need
6.97 rad/s < 8.7, yet ``paper`` scales the rotation to 0.57). Extra lower-priority tasks (the
residual of ``OmniTrackResidual-v0``) can be appended.

:class:`SafetyLayer` is the pure component (``certify(command) -> (wheel speeds, report)``, as in
safe-control-gym's ``certify_action``); :class:`~omni_gym.envs.wrappers.SafetyWrapper`
installs it in any ``OmniTrack`` environment.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omni_gym.compiler import JIT_ENABLED
from omni_gym.control.controller import Priority, task_order
from omni_gym.control.safety_kernels import (
    COMPILED_STRATEGIES,
    certify_compiled,
    twist_tasks_compiled,
)
from omni_gym.control.saturation import (
    STRATEGIES,
    SaturationResult,
    Strategy,
    Task,
    _check_finite_rows,
    _checked_contributions,
    saturate,
    saturate_contributions,
)
from omni_gym.model.robot import OmniRobot
from omni_gym.validation import finite_vector

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SafetyReport:
    """What the safety layer did to one command.

    Attributes:
        task_names: The tasks by decreasing priority.
        scales: The scale applied to each task (1 = executed in full).
        raw_wheel_cmd: The unfiltered command ``Σ q̇_j`` (eq. 2), rad/s.
        wheel_cmd: The certified command, rad/s, with ``‖·‖∞ ≤ q̇_max``.
        correction_rad_s: ``‖wheel_cmd − raw_wheel_cmd‖∞``, the size of the intervention.
        intervened: Whether the layer changed the command.
    """

    task_names: tuple[str, ...]
    scales: FloatArray
    raw_wheel_cmd: FloatArray
    wheel_cmd: FloatArray
    correction_rad_s: float
    intervened: bool

    def as_info(self) -> dict[str, Any]:
        """The report as the ``info["safety"]`` dict of the environments."""
        return {
            "task_names": self.task_names,
            "scales": self.scales,
            "intervened": self.intervened,
            "correction": self.correction_rad_s,
        }


class SafetyLayer:
    """Filters body-twist commands into wheel speeds that never exceed the limit.

    Args:
        robot: The robot model the layer assumes (Jacobians and ``q̇_max``).
        priority: ``"position"`` or ``"heading"`` first.
        strategy: Saturation strategy (``paper`` by default; ``clip`` is the unsafe baseline
            that keeps the bound but not the priorities).

    Example:
        >>> layer = SafetyLayer(OmniRobot.paper(), "position", "paper")
        >>> q, report = layer.certify([1.5, 0.0, 6.0])
        >>> bool(np.max(np.abs(q)) <= 8.7), report.intervened
        (True, True)
    """

    def __init__(
        self, robot: OmniRobot, priority: Priority = "position", strategy: Strategy = "paper"
    ) -> None:
        if strategy not in STRATEGIES:
            raise ValueError(
                f"unknown strategy {strategy!r}; valid strategies: {', '.join(STRATEGIES)}"
            )
        self.robot = robot
        self.priority: Priority = priority
        self.strategy: Strategy = strategy
        self.task_names = _twist_task_names(task_order(priority))
        self._position_first = priority == "position"
        self._limit = robot.wheel_speed_limit_rad_s
        # Plain-float copies of the pseudo-inverses: this runs every env step, and for a few
        # wheels Python arithmetic beats small-array numpy calls.
        self._plv = [tuple(row) for row in robot.J_lv_pinv.tolist()]
        self._pw = robot.J_w_pinv[:, 0].tolist()
        # The same as arrays, for the compiled certificate (omni_gym.control.safety_kernels).
        self._plv_rows = np.ascontiguousarray(robot.J_lv_pinv, dtype=np.float64)
        self._pw_row = np.ascontiguousarray(robot.J_w_pinv[:, 0], dtype=np.float64)

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        if "_plv_rows" not in state:  # pickles of an earlier version
            self._plv_rows = np.ascontiguousarray(self.robot.J_lv_pinv, dtype=np.float64)
            self._pw_row = np.ascontiguousarray(self.robot.J_w_pinv[:, 0], dtype=np.float64)

    def twist_contributions(
        self, command: ArrayLike, feedforward: ArrayLike = (0.0, 0.0, 0.0)
    ) -> FloatArray:
        """The four tasks' joint contributions (4×n) of a twist command, by priority."""
        return np.array(
            self._rows(_check_twist("command", command), _check_twist("feedforward", feedforward))
        )

    def _rows(
        self, cmd: tuple[float, float, float], ff: tuple[float, float, float]
    ) -> list[list[float]]:
        fx, fy, fw = ff
        cx, cy, cw = cmd[0] - fx, cmd[1] - fy, cmd[2] - fw
        pos_ff = [a * fx + b * fy for a, b in self._plv]
        pos_cmd = [a * cx + b * cy for a, b in self._plv]
        head_ff = [p * fw for p in self._pw]
        head_cmd = [p * cw for p in self._pw]
        if self._position_first:
            return [pos_ff, pos_cmd, head_ff, head_cmd]
        return [head_ff, head_cmd, pos_ff, pos_cmd]

    def certify(
        self,
        command: ArrayLike,
        feedforward: ArrayLike = (0.0, 0.0, 0.0),
        extra: Sequence[tuple[str, FloatArray, Task | None]] = (),
    ) -> tuple[FloatArray, SafetyReport]:
        """Certify a body-twist command.

        Args:
            command: Commanded body twist ``(v_x, v_y, ω)`` (m/s, m/s, rad/s).
            feedforward: The reference feed-forward twist in the body frame; the part of the
                command beyond it gets the lower priority within each quantity.
            extra: Further tasks below the four, each ``(name, contribution (n,), task)``;
                ``task`` (with its Jacobian) is needed for ``sns`` only.

        Returns:
            The certified wheel speeds and the report.
        """
        cmd = _check_twist("command", command)
        ff = _check_twist("feedforward", feedforward)
        if not extra and JIT_ENABLED and self.strategy in COMPILED_STRATEGIES:
            return self._certify_compiled(cmd, ff)
        rows = self._rows(cmd, ff)
        names = self.task_names
        if extra:
            rows += [np.asarray(c, dtype=np.float64).tolist() for _, c, _ in extra]
            names = names + tuple(name for name, _, _ in extra)
        if self.strategy == "sns":
            tasks = self._twist_tasks(cmd, ff) + [
                _require_task(name, task) for name, _, task in extra
            ]
            result = saturate(tasks, self._limit, strategy="sns")
        else:
            result = saturate_contributions(np.array(rows), self._limit, strategy=self.strategy)
        return result.qdot, self._report(names, rows, result)

    def _certify_compiled(
        self, cmd: tuple[float, float, float], ff: tuple[float, float, float]
    ) -> tuple[FloatArray, SafetyReport]:
        """:meth:`certify` of the four twist tasks, compiled (same bits)."""
        n = self._plv_rows.shape[0]
        q = np.empty((1, 4, n))
        twist_tasks_compiled(
            np.array([cmd]), np.array([ff]), self._plv_rows, self._pw_row, self._position_first, q
        )
        _check_finite_rows(q[0], "qdots")  # as saturate_contributions checks them
        return self._compiled_report(self.task_names, q)

    def _compiled_report(
        self, names: tuple[str, ...], q: FloatArray
    ) -> tuple[FloatArray, SafetyReport]:
        """Saturation, raw sum and correction of one finite stack ``q`` (1, T, n), compiled."""
        _, tasks, n = q.shape
        qdot, scales, raw = np.empty((1, n)), np.empty((1, tasks)), np.empty((1, n))
        correction, intervened = np.empty(1), np.empty(1, dtype=bool)
        code, neumaier = COMPILED_STRATEGIES[self.strategy], sys.version_info >= (3, 12)
        certify_compiled(q, self._limit, code, neumaier, qdot, scales, correction, intervened, raw)
        report = SafetyReport(
            names, scales[0], raw[0], qdot[0], float(correction[0]), bool(intervened[0])
        )
        return qdot[0], report

    def certify_contributions(
        self, names: Sequence[str], contributions: ArrayLike, tasks: Sequence[Task] | None = None
    ) -> tuple[FloatArray, SafetyReport]:
        """Certify arbitrary prioritized joint contributions (N×n); ``tasks`` for ``sns``."""
        q = np.asarray(contributions, dtype=np.float64)
        if self.strategy == "sns":
            if tasks is None:
                raise ValueError("the sns strategy needs the tasks with their Jacobians")
            result = saturate(list(tasks), self._limit, strategy="sns")
        elif JIT_ENABLED and self.strategy in COMPILED_STRATEGIES:
            q = _checked_contributions(q)  # saturate_contributions' checks
            return self._compiled_report(tuple(names), np.ascontiguousarray(q[None]))
        else:
            result = saturate_contributions(q, self._limit, strategy=self.strategy)
        return result.qdot, self._report(tuple(names), q.tolist(), result)

    def _twist_tasks(
        self, cmd: tuple[float, float, float], ff: tuple[float, float, float]
    ) -> list[Task]:
        r = self.robot
        by_name = {
            "position_ff": Task(r.J_lv, np.array(ff[:2]), "position_ff", r.J_lv_pinv),
            "position_cmd": Task(r.J_lv, np.array(cmd[:2]) - ff[:2], "position_cmd", r.J_lv_pinv),
            "heading_ff": Task(r.J_w, np.array(ff[2:]), "heading_ff", r.J_w_pinv),
            "heading_cmd": Task(r.J_w, np.array([cmd[2] - ff[2]]), "heading_cmd", r.J_w_pinv),
        }
        return [by_name[name] for name in self.task_names]

    def _report(
        self, names: tuple[str, ...], rows: list[list[float]], result: SaturationResult
    ) -> SafetyReport:
        raw = [sum(col) for col in zip(*rows, strict=True)]
        qdot = result.qdot
        correction = max(abs(a - b) for a, b in zip(qdot.tolist(), raw, strict=True))
        intervened = correction > 1e-12 * self._limit
        return SafetyReport(names, result.scales, np.array(raw), qdot, correction, intervened)


def _twist_task_names(controller_order: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(name.replace("_fb", "_cmd") for name in controller_order)


def _require_task(name: str, task: Task | None) -> Task:
    if task is None:
        raise ValueError(f"the sns strategy needs a Task (with its Jacobian) for {name!r}")
    return task


def _check_twist(name: str, twist: ArrayLike) -> tuple[float, float, float]:
    vx, vy, w = finite_vector(twist, 3, name)
    return vx, vy, w
