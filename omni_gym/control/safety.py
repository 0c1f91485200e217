"""The safety layer: a learned policy's body-twist command filtered by the capacity cascade.

A command ``(v_x, v_y, ω)`` is split into prioritized tasks, as in eqs. (30)-(33) / (36)-(39):
each quantity's reference feed-forward first, then the rest of the command (the correction)::

    position_ff  = J_lv⁺ ᴮṙ_d          position_cmd = J_lv⁺ (v_cmd − ᴮṙ_d)
    heading_ff   = J_w⁺ φ̇_d            heading_cmd  = J_w⁺ (ω_cmd − φ̇_d)

ordered position-first or heading-first, and saturated by a strategy of
:mod:`omni_gym.control.saturation` (default ``paper``, eqs. 5-6): ``‖q̇‖∞ ≤ q̇_max`` (eq. 8) and a
lower-priority task never takes capacity from a higher one. ``clip``, ``uniform`` and ``sns``
pass unchanged (eq. 2) every command whose wheel speeds fit; ``paper`` only one whose tasks fit
one after the other by their ∞-norms (eq. 6), ``margin`` wheel by wheel, so these two may scale
a command that fits only because its tasks partly cancel on a wheel.

With ``bounds=(lo, hi)`` (the wheels' reachable box this period) and the ``current`` speeds,
each task's change from the current speeds is scaled (:mod:`omni_gym.control.bounds`); without,
the box is ``±q̇_max``. :class:`~omni_gym.envs.wrappers.SafetyWrapper` installs the layer in an env.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from omni_gym.control.bounds import (
    carrier_arrays,
    checked_box,
    reference_changes,
    twist_task_carriers,
)
from omni_gym.control.controller import Priority, task_order
from omni_gym.control.safety_kernels import (
    COMPILED_STRATEGIES,
    certify_compiled,
    certify_stacks_compiled,
    quiet_overflow,
    report_compiled,
    twist_tasks_compiled,
)
from omni_gym.control.saturation import Strategy, Task, saturate
from omni_gym.control.tasks import (
    check_finite,
    check_finite_rows,
    check_strategy,
    checked_contributions,
)
from omni_gym.model.robot import OmniRobot
from omni_gym.types import BoolArray, FloatArray, IntArray
from omni_gym.validation import finite_vector, float_array

#: Python ≥ 3.12's ``sum`` compensates its rounding; the report's raw sum adds as it does.
_NEUMAIER_SUM = sys.version_info >= (3, 12)

#: What :meth:`SafetyLayer.certify_stacks` returns: ``(qdot, scales, raw, correction, intervened)``.
CertifiedStacks = tuple[FloatArray, FloatArray, FloatArray, FloatArray, BoolArray]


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
        bounds: The per-wheel box ``(lo, hi)`` the command was certified against, rad/s
            (``±q̇_max`` without bounds); ``wheel_cmd`` lies inside it.
    """

    task_names: tuple[str, ...]
    scales: FloatArray
    raw_wheel_cmd: FloatArray
    wheel_cmd: FloatArray
    correction_rad_s: float
    intervened: bool
    bounds: tuple[FloatArray, FloatArray] | None = None


@dataclass(frozen=True)
class BatchSafetyReport:
    """What the safety layer did to a batch of commands; row ``b`` is one :class:`SafetyReport`."""

    task_names: tuple[str, ...]
    scales: FloatArray
    raw_wheel_cmd: FloatArray
    wheel_cmd: FloatArray
    correction_rad_s: FloatArray
    intervened: BoolArray
    bounds: tuple[FloatArray, FloatArray]


class SafetyLayer:
    """Filters body-twist commands into wheel speeds that never exceed the robot's limit.

    ``clip`` keeps the bound but not the priorities.

    Raises:
        ValueError: If ``robot`` is not an :class:`OmniRobot`, or on an unknown strategy or
            priority.

    Example:
        >>> layer = SafetyLayer(OmniRobot.paper(), "position", "paper")
        >>> q, report = layer.certify([1.5, 0.0, 6.0])
        >>> bool(np.max(np.abs(q)) <= 8.7), report.intervened
        (True, True)
    """

    def __init__(
        self, robot: OmniRobot, priority: Priority = "position", strategy: Strategy = "paper"
    ) -> None:
        if not isinstance(robot, OmniRobot):
            raise ValueError(
                f"robot must be an OmniRobot (e.g. OmniRobot.paper(), or an env's model_robot), "
                f"got {type(robot).__name__}"
            )
        check_strategy(strategy)
        self.robot = robot
        self.priority: Priority = priority
        self.strategy: Strategy = strategy
        self.task_names = tuple(name.replace("_fb", "_cmd") for name in task_order(priority))
        self._position_first = priority == "position"
        self._limit = robot.wheel_speed_limit_rad_s
        self._plv_rows = np.ascontiguousarray(robot.J_lv_pinv, dtype=np.float64)
        self._pw_row = np.ascontiguousarray(robot.J_w_pinv[:, 0], dtype=np.float64)
        self._carrier_operands = carrier_arrays(self.carriers(), robot.n_wheels)

    def kernel_operands(self) -> tuple[FloatArray, FloatArray, bool, float, int, bool]:
        """``(J_lv⁺ (n, 2), J_w⁺ (n,), position first, q̇_max, strategy code, Neumaier sum)``.

        The operands of ``twist_tasks_compiled`` and ``certify_compiled`` for this layer.

        Raises:
            ValueError: For ``sns``, which the kernels do not implement.
        """
        if self.strategy == "sns":
            raise ValueError("the compiled certificate is for the scaling strategies, not sns")
        return (
            self._plv_rows, self._pw_row, self._position_first, self._limit,
            COMPILED_STRATEGIES[self.strategy], _NEUMAIER_SUM
        )  # fmt: skip

    def twist_contributions(
        self, command: ArrayLike, feedforward: ArrayLike = (0.0, 0.0, 0.0)
    ) -> FloatArray:
        """The four tasks' joint contributions (4×n) of a twist command, by priority."""
        q: FloatArray = self._twist(command, feedforward)[2][0]
        return q

    def _twist(
        self, command: ArrayLike, feedforward: ArrayLike
    ) -> tuple[list[float], list[float], FloatArray]:
        """The validated twists and their four tasks (1, 4, n)."""
        cmd = finite_vector(command, 3, "command")
        ff = finite_vector(feedforward, 3, "feedforward")
        return cmd, ff, self._twist_rows(np.array([cmd]), np.array([ff]))

    def twist_contributions_batch(self, commands: ArrayLike, feedforwards: ArrayLike) -> FloatArray:
        """:meth:`twist_contributions` of a batch of twists (B, 3) each: (B, 4, n).

        Raises:
            ValueError: Unless both are finite arrays of the same shape (B, 3).
        """
        cmd = float_array(commands, "commands")
        ff = float_array(feedforwards, "feedforwards")
        if cmd.ndim != 2 or cmd.shape[1] != 3 or ff.shape != cmd.shape:
            raise ValueError(
                f"commands and feedforwards must both have shape (B, 3), got {cmd.shape} "
                f"and {ff.shape}"
            )
        check_finite(cmd, "commands")
        check_finite(ff, "feedforwards")
        return self._twist_rows(np.ascontiguousarray(cmd), np.ascontiguousarray(ff))

    def _twist_rows(self, cmd: FloatArray, ff: FloatArray) -> FloatArray:
        """The four twist tasks (B, 4, n) of validated, C-contiguous twists (B, 3)."""
        q = np.empty((cmd.shape[0], 4, self._plv_rows.shape[0]))
        twist_tasks_compiled(cmd, ff, self._plv_rows, self._pw_row, self._position_first, q)
        return q

    def certify(
        self,
        command: ArrayLike,
        feedforward: ArrayLike = (0.0, 0.0, 0.0),
        extra: Sequence[tuple[str, FloatArray, Task | None]] = (),
        *,
        bounds: tuple[ArrayLike, ArrayLike] | None = None,
        current: ArrayLike | None = None,
    ) -> tuple[FloatArray, SafetyReport]:
        """Certify a body-twist command.

        Args:
            command: Commanded body twist ``(v_x, v_y, ω)`` (m/s, m/s, rad/s).
            feedforward: The reference feed-forward twist in the body frame (higher priority
                than the rest of the command within each quantity).
            extra: Further tasks below the four, each ``(name, contribution (n,), task)``;
                ``task`` (with its Jacobian) is needed for ``sns`` only.
            bounds: Per-wheel ``(lo, hi)``, each (n,), ``−q̇_max ≤ lo ≤ hi ≤ q̇_max``; None for
                ``±q̇_max`` (the paper).
            current: The current wheel speeds (n,), inside the bounds; None for zero. The
                first position and heading tasks carry them (:meth:`carriers`).

        Returns:
            The certified wheel speeds and the report.

        Raises:
            ValueError: On a command or feed-forward that is not 3 finite numbers, extra
                contributions of the wrong size or not finite, a missing SNS task,
                contributions that overflow float64, or bad bounds.
        """
        cmd, ff, q = self._twist(command, feedforward)
        names = self.task_names
        if extra:
            n = q.shape[2]
            rows = float_array([c for _, c, _ in extra], "extra contributions")
            if rows.shape != (len(extra), n):
                raise ValueError(
                    f"extra contributions must have shape ({len(extra)}, {n}), got {rows.shape}"
                )
            check_finite_rows(rows, "extra contributions")
            q = np.concatenate([q, rows[None]], axis=1)
            names = names + tuple(name for name, _, _ in extra)
        box = self._box(bounds, current)
        tasks = None
        if self.strategy == "sns":
            for name, _, task in extra:
                if task is None:
                    raise ValueError(
                        f"the sns strategy needs a Task (with its Jacobian) for {name!r}"
                    )
            tasks = self._twist_tasks(cmd, ff) + [t for _, _, t in extra if t is not None]
        return self._certify(names, q, tasks, box, current is not None)

    def certify_batch(
        self,
        commands: ArrayLike,
        feedforwards: ArrayLike,
        *,
        bounds: tuple[ArrayLike, ArrayLike] | None = None,
        current: ArrayLike | None = None,
    ) -> tuple[FloatArray, BatchSafetyReport]:
        """:meth:`certify` of twists (B, 3); ``bounds`` (each) and ``current`` (n,) or (B, n).

        Returns:
            The certified wheel speeds (B, n) and the report; row ``b`` equals
            ``certify(commands[b], feedforwards[b], bounds=(lo[b], hi[b]), current=current[b])``.

        Raises:
            ValueError: As :meth:`twist_contributions_batch`, or on bad bounds (naming the row
                and wheel).
        """
        q = self.twist_contributions_batch(commands, feedforwards)
        rows, n_tasks, n = q.shape
        box = checked_box(bounds, current, np.full(rows, self._limit), n)
        if self.strategy == "sns":
            cmd, ff = np.asarray(commands, np.float64), np.asarray(feedforwards, np.float64)
            reports = [
                self.certify(cmd[b], ff[b], bounds=(box[b, 1], box[b, 2]),
                             current=None if current is None else box[b, 0])[1]
                for b in range(rows)
            ]  # fmt: skip
            qdot = np.array([r.wheel_cmd for r in reports]).reshape(rows, n)
            scales = np.array([r.scales for r in reports]).reshape(rows, n_tasks)
            raw = np.array([r.raw_wheel_cmd for r in reports]).reshape(rows, n)
            correction = np.array([r.correction_rad_s for r in reports])
            intervened = np.array([r.intervened for r in reports], dtype=bool)
        else:
            qdot, scales, raw, correction, intervened = self._stacks(
                q, box, current is not None, None
            )
        report = BatchSafetyReport(
            self.task_names, scales, raw, qdot, correction, intervened,
            (box[:, 1].copy(), box[:, 2].copy())
        )  # fmt: skip
        return qdot, report

    def certify_contributions(
        self,
        names: Sequence[str],
        contributions: ArrayLike,
        tasks: Sequence[Task] | None = None,
        *,
        bounds: tuple[ArrayLike, ArrayLike] | None = None,
        current: ArrayLike | None = None,
    ) -> tuple[FloatArray, SafetyReport]:
        """Certify arbitrary prioritized joint contributions (N×n); ``tasks`` for ``sns``.

        ``bounds`` and ``current`` as in :meth:`certify`; with ``current`` the first four rows
        must be this layer's four tasks in the order of
        :func:`~omni_gym.control.controller.task_order` (they carry the current speeds).

        Raises:
            ValueError: On contributions that are not a finite non-empty (N, n) array with one
                row per name and one column per wheel, ``sns`` without ``tasks``, ``tasks`` that
                are not one Task per name on the robot's wheels, fewer than four rows with
                ``current``, or bad bounds.
        """
        if self.strategy == "sns" and tasks is None:
            raise ValueError("the sns strategy needs the tasks with their Jacobians")
        q = checked_contributions(contributions)
        names = tuple(names)
        if q.shape[1] != self.robot.n_wheels or len(names) != q.shape[0]:
            raise ValueError(
                f"contributions must have one row per name and one column per wheel, "
                f"({len(names)}, {self.robot.n_wheels}), got {q.shape}"
            )
        if tasks is not None:
            self._check_tasks(names, tasks)
        if current is not None and q.shape[0] < 4:
            raise ValueError(
                f"with current wheel speeds the first four contributions must be the layer's "
                f"four tasks {self.task_names}, got {q.shape[0]} rows"
            )
        box = self._box(bounds, current)
        return self._certify(names, np.ascontiguousarray(q[None]), tasks, box, current is not None)

    def _check_tasks(self, names: tuple[str, ...], tasks: Sequence[Task]) -> None:
        """``ValueError`` unless ``tasks`` are one Task per name on this robot's wheels."""
        if len(tasks) != len(names):
            raise ValueError(f"tasks must be one Task per name ({len(names)}), got {len(tasks)}")
        n = self.robot.n_wheels
        for k, task in enumerate(tasks):
            if not isinstance(task, Task) or task.n_joints != n:
                got = f"{task.n_joints} joints" if isinstance(task, Task) else type(task).__name__
                raise ValueError(f"tasks[{k}] must be a Task on the robot's {n} wheels, got {got}")

    def certify_stacks(
        self,
        q: FloatArray,
        box: FloatArray | None = None,
        *,
        moving: bool = True,
        full: BoolArray | None = None,
    ) -> CertifiedStacks:
        """The certificate of stacks of contributions for the scaling strategies, one compiled call.

        Args:
            q: The stacks (B, T, n), highest priority first; with ``moving`` the first four rows
                of each are this layer's tasks (:meth:`carriers`).
            box: The boxes ``(r, lo, hi)`` (B, 3, n), ``−q̇_max ≤ lo ≤ r ≤ hi ≤ q̇_max``; None
                for ``±q̇_max`` on every row (velocity only, eq. 8).
            moving: Whether each task's change from the current speeds ``r`` is scaled (the
                tasks carry ``r``); otherwise the changes are from zero.
            full: Rows (B,) certified in ``±q̇_max`` although they have a box; None: no row.

        Returns:
            ``(qdot (B, n), scales (B, T), raw (B, n), correction (B,), intervened (B,))``.

        Raises:
            ValueError: For ``sns``; on ``q`` not a non-empty (B, T, n) real array, an invalid
                box (naming row and wheel), moving stacks of fewer than four tasks, ``full`` not
                a (B,) bool array, or non-finite contributions or changes from the current
                speeds (naming the flat task row ``b·T + t``).
        """
        if self.strategy == "sns":
            raise ValueError("certify_stacks is for the scaling strategies; sns certifies per row")
        q = np.ascontiguousarray(float_array(q, "q"))
        n = self.robot.n_wheels
        if q.ndim != 3 or 0 in q.shape or q.shape[2] != n:
            raise ValueError(f"q must be non-empty stacks (B, T, {n}), got shape {q.shape}")
        rows = q.shape[0]
        if box is not None:
            box = float_array(box, "box")
            if box.shape != (rows, 3, n):
                raise ValueError(f"box must have shape ({rows}, 3, {n}), got {box.shape}")
            box = checked_box((box[:, 1], box[:, 2]), box[:, 0], np.full(rows, self._limit), n)
            if moving and q.shape[1] < 4:
                raise ValueError(
                    f"moving stacks must begin with the layer's four tasks {self.task_names}, "
                    f"got {q.shape[1]} rows"
                )
        if full is not None:
            full = np.asarray(full)
            if full.dtype != np.bool_ or full.shape != (rows,):
                raise ValueError(
                    f"full must be a bool array of shape ({rows},), got {full.dtype} {full.shape}"
                )
        return self._stacks(q, box, moving, full)

    def _stacks(
        self, q: FloatArray, box: FloatArray | None, moving: bool, full: BoolArray | None
    ) -> CertifiedStacks:
        """:meth:`certify_stacks` of validated arguments (C-contiguous ``q``)."""
        rows, tasks, n = q.shape
        qdot, scales, raw = np.empty((rows, n)), np.empty((rows, tasks)), np.empty((rows, n))
        correction, intervened = np.empty(rows), np.empty(rows, dtype=np.bool_)
        code = COMPILED_STRATEGIES[self.strategy]
        with quiet_overflow():
            if box is None:
                bad = 0 if certify_compiled(
                    q, self._limit, code, _NEUMAIER_SUM, qdot, scales, correction, intervened, raw
                ) else 1  # fmt: skip
            else:
                full = np.zeros(rows, dtype=np.bool_) if full is None else full
                index, proj = self.carrier_operands()
                bad = certify_stacks_compiled(
                    q, np.ascontiguousarray(box), full, moving, index, proj, self._limit, code,
                    _NEUMAIER_SUM, qdot, scales, raw, correction, intervened
                )  # fmt: skip
        if bad:  # the kernel found a non-finite value: name its flat task row
            what, rows_q = "qdots", q
            if bad == 2:
                assert box is not None and full is not None
                what = "the tasks' changes from current"
                rows_q = reference_changes(q, box[:, 0], self.carriers())
                rows_q[full] = q[full]
            check_finite_rows(rows_q.reshape(rows * tasks, n), what)
            raise AssertionError("the compiled certificate refused finite stacks")
        return qdot, scales, raw, correction, intervened

    def _box(
        self, bounds: tuple[ArrayLike, ArrayLike] | None, current: ArrayLike | None
    ) -> FloatArray | None:
        """The validated box (3, n) around the current speeds, or None for ``±q̇_max``."""
        if bounds is None and current is None:
            return None
        box: FloatArray = checked_box(
            bounds, current, np.array([self._limit]), self.robot.n_wheels
        )[0]
        return box

    def carriers(self) -> list[tuple[int, FloatArray]]:
        """Which task carries which part of the current speeds (:func:`twist_task_carriers`)."""
        return twist_task_carriers(self.robot, self._position_first)

    def carrier_operands(self) -> tuple[IntArray, FloatArray]:
        """:meth:`carriers` as the kernels take them: task indices (K,), projectors (K, n, n)."""
        return self._carrier_operands

    def _certify(
        self,
        names: tuple[str, ...],
        q: FloatArray,
        tasks: Sequence[Task] | None,
        box: FloatArray | None,
        moving: bool,
    ) -> tuple[FloatArray, SafetyReport]:
        """Saturation and report of one stack ``q`` (1, T, n) in ``box`` (None: ``±q̇_max``)."""
        n = q.shape[2]
        if self.strategy != "sns":
            qdot, scales, raw, correction, intervened = self._stacks(
                q, None if box is None else box[None], moving, None
            )
        else:
            assert tasks is not None  # certify builds them, certify_contributions demands them
            raw, correction, intervened = np.empty((1, n)), np.empty(1), np.empty(1, np.bool_)
            lo_hi = None if box is None else (box[1], box[2])
            r = box[0] if moving and box is not None else None
            with quiet_overflow():
                result = saturate(
                    list(tasks), self._limit, "sns", ik=self.robot.IK, bounds=lo_hi, current=r
                )
                qdot, scales = result.qdot[None], result.scales[None]
                report_compiled(q, qdot, self._limit, _NEUMAIER_SUM, raw, correction, intervened)
        lo, hi = (
            (np.full(n, -self._limit), np.full(n, self._limit)) if box is None else (box[1], box[2])
        )
        report = SafetyReport(
            names, scales[0], raw[0], qdot[0], float(correction[0]), bool(intervened[0]), (lo, hi)
        )
        return qdot[0], report

    def _twist_tasks(self, cmd: list[float], ff: list[float]) -> list[Task]:
        """The four twist tasks with their Jacobians (for ``sns``), by priority."""
        r = self.robot
        by_name = {
            "position_ff": Task(r.J_lv, np.array(ff[:2]), "position_ff", r.J_lv_pinv),
            "position_cmd": Task(r.J_lv, np.array(cmd[:2]) - ff[:2], "position_cmd", r.J_lv_pinv),
            "heading_ff": Task(r.J_w, np.array(ff[2:]), "heading_ff", r.J_w_pinv),
            "heading_cmd": Task(r.J_w, np.array([cmd[2] - ff[2]]), "heading_cmd", r.J_w_pinv),
        }
        return [by_name[name] for name in self.task_names]
