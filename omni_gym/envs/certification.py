"""What reaches the wheels behind the safety layer, for the core's batch of robots.

:class:`SafetyCommands` is the part of :class:`~omni_gym.envs.core.TrackingCore` that turns
the checked actions of ``OmniTrackSafe-v0`` and ``OmniTrackResidual-v0`` into certified wheel
commands and the layer's batched report (``task_names``, ``scales``, ``intervened``,
``correction``; with the acceleration box also ``bounds``). The common case, a velocity-only
layer with a scaling strategy, is one compiled call for the whole batch
(:func:`~omni_gym.envs.command_math.wheel_commands`; the residual env's after the
controller's products); in boxes
the stacks go through the layer's batched certificate
(:meth:`~omni_gym.control.safety.SafetyLayer.certify_stacks`) and ``sns`` through the single
layer per robot. It reads the core's arrays under their former names (``_measured``,
``_flat_ref``). The kernels' static operands (the layer's, the controller's, the scales) are two
arrays made once per layer (:func:`~omni_gym.envs.command_math.command_operands`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from omni_gym.control.controller import TrackingController
from omni_gym.control.references import reference_point
from omni_gym.control.safety import SafetyLayer, SafetyReport
from omni_gym.control.safety_kernels import quiet_overflow
from omni_gym.control.saturation import Task
from omni_gym.control.tracking_math import ControllerOperands
from omni_gym.envs.command_math import (
    command_operands,
    current_rows,
    feedforward_rows,
    residual_stack_rows,
    wheel_commands,
)
from omni_gym.envs.spec import Mode
from omni_gym.envs.step_math import S_PHI, S_X
from omni_gym.envs.wheel_box import box_kwargs, full_boxes, wheel_box, with_bounds
from omni_gym.model.robot import OmniRobot
from omni_gym.types import BoolArray, FloatArray, IntArray

__all__ = ["SafetyCommands"]

_BOOL = np.dtype(np.bool_)


class SafetyCommands:
    """The safe and residual modes' wheel commands of :class:`~omni_gym.envs.core.TrackingCore`.

    A base of the core, which sets every attribute declared here.
    """

    num_envs: int
    mode: Mode
    model_robot: OmniRobot
    controller: TrackingController
    safety_layer: SafetyLayer | None
    accel_step: FloatArray | None
    _n: int
    _action_scale: FloatArray
    _residual_scale: FloatArray
    _ik_model: FloatArray
    _ik_rows: FloatArray
    _position_first: bool
    #: The residual env's controller operands (the model robot's, the controller's gains, the
    #: configured priority) and task names, fixed at construction.
    _controller_operands: ControllerOperands
    _residual_names: tuple[str, ...]
    _sensed: FloatArray
    _wheels: FloatArray
    _step_count: IntArray
    _row_base: IntArray
    _ref: FloatArray
    _flat_ref: FloatArray
    #: The shapes of the sensed rows, the observations and the per-wheel arrays (N, n).
    _out_shapes: tuple[tuple[int, int], tuple[int, int], tuple[int, int]]
    #: The layer the static operands were made for, and they (:meth:`_command_operands`).
    _operands_layer: SafetyLayer | None = None
    _operands: tuple[FloatArray, FloatArray]

    # The names the certification code reads (rows of the core's sensed array).
    @property
    def _measured(self) -> FloatArray:
        rows: FloatArray = self._sensed[S_X : S_PHI + 1].T
        return rows

    def _flat(self, idx: IntArray | None) -> IntArray:
        if idx is None:
            return self._row_base + self._step_count
        return self._row_base[idx] + self._step_count[idx]

    def _wheel_command(
        self, a: FloatArray, skip: BoolArray | None
    ) -> tuple[FloatArray, dict[str, Any] | None]:
        """What reaches the actuators behind the safety layer, and its report (batched)."""
        layer = self.safety_layer
        assert layer is not None
        if self.accel_step is None and layer.strategy != "sns":
            return self._certify_compiled(a, layer)
        box: FloatArray | None = None
        kw: list[dict[str, Any]] = []  # sns: each robot's certify keywords in its box
        full: BoolArray | None = None
        if self.accel_step is not None:
            limit = layer.robot.wheel_speed_limit_rad_s
            box = wheel_box(self._wheels, self.accel_step, limit)
            full = full_boxes(box, limit)
            kw = box_kwargs(box, full) if layer.strategy == "sns" else []
        if self.mode == "safe":
            # The layer's own robot and priority, as the single env's layer.certify uses them
            # (a layer replaced with set_attr may differ from the config's).
            scaled = a * self._action_scale
            ff = self._feedforwards()
            if box is not None and not kw:
                q = layer.twist_contributions_batch(scaled, ff)
                return self._certify_in_boxes(layer.task_names, q, box, full)
            if kw:
                return with_bounds(
                    box,
                    self._certify_each(skip, lambda i: layer.certify(scaled[i], ff[i], **kw[i])),
                )
            return self._certify_each(skip, lambda i: layer.certify(scaled[i], ff[i]))  # sns
        names = self._residual_names
        q = self._residual_stacks(a, layer)
        if box is not None and not kw:
            return self._certify_in_boxes(names, q, box, full)
        if kw:
            sns = layer.strategy == "sns"
            return with_bounds(
                box,
                self._certify_each(
                    skip,
                    lambda i: layer.certify_contributions(
                        names, q[i], self._residual_tasks(i, a[i]) if sns else None, **kw[i]
                    ),
                ),
            )
        return self._certify_each(  # sns
            skip,
            lambda i: layer.certify_contributions(names, q[i], self._residual_tasks(i, a[i])),
        )

    def _certify_compiled(
        self, a: FloatArray, layer: SafetyLayer
    ) -> tuple[FloatArray, dict[str, Any]]:
        """A velocity-only certificate (scaling strategies) in one compiled call, and its report.

        One kernel for both modes (:func:`~omni_gym.envs.command_math.wheel_commands`): the
        safe env's splits the twists by the layer, the residual env's stacks the controller's
        tasks and the residual. It takes the operands, then the outputs ``qdot`` (B, n),
        ``scales`` (B, T), ``correction`` (B,) and ``intervened`` (B,), and returns whether
        every contribution was finite. When one was not, the layer's own checks of the stacks
        name it.
        """
        wheel_ops, ops = self._command_operands(layer)
        safe = self.mode == "safe"
        names = layer.task_names if safe else self._residual_names
        n = self.num_envs
        qdot, scales = np.empty(self._out_shapes[2]), np.empty((n, len(names)))
        correction, intervened = np.empty(n), np.empty(n, dtype=_BOOL)
        with quiet_overflow():  # a reused null context when compiled
            ok = wheel_commands(
                not safe, a, wheel_ops, ops, self._row_base, self._step_count, self._flat_ref,
                self._sensed, qdot, scales, correction, intervened,
            )  # fmt: skip
        if not ok:  # a non-finite contribution: the layer's own checks name it
            layer.certify_stacks(
                layer.twist_contributions_batch(a * self._action_scale, self._feedforwards())
                if safe
                else self._residual_stacks(a, layer)
            )
            raise AssertionError("the compiled certificate refused finite contributions")
        return qdot, self._safety_info(names, scales, correction, intervened)

    def _feedforwards(self) -> FloatArray:
        """Every robot's feed-forward twist (B, 3), the rows the safe kernel computes."""
        ff = np.empty((self.num_envs, 3))
        feedforward_rows(self._current_rows(), self._flat_ref, self._sensed, ff)
        return ff

    def _current_rows(self) -> IntArray:
        """Each robot's current row of the flat references (B,)."""
        rows: IntArray = current_rows(self._row_base, self._step_count)
        return rows

    def _command_operands(self, layer: SafetyLayer) -> tuple[FloatArray, FloatArray]:
        """The kernels' static operands for ``layer`` in this mode (made once per layer).

        The safe env splits twists with the layer's pseudo-inverses and priority, the residual
        env with the controller's; both certify with the layer's limit, strategy and sum. A
        layer is replaced (``install_safety_layer``, ``set_attr``), never changed in place, so
        its identity keys the operands.
        """
        if layer is not self._operands_layer:
            plv, pw, k_r, k_phi, position_first = self._controller_operands
            if layer.strategy == "sns":  # no compiled certificate: only the stacks are made
                limit, strategy, neumaier = layer.robot.wheel_speed_limit_rad_s, math.nan, False
            else:
                ops = layer.kernel_operands()
                limit, strategy, neumaier = ops[3], float(ops[4]), ops[5]
                if self.mode == "safe":
                    plv, pw, position_first = ops[0], ops[1], ops[2]
            scale = self._action_scale if self.mode == "safe" else self._residual_scale
            self._operands = command_operands(
                scale=scale, ik=self._ik_rows, plv=plv, pw=pw, k_r=k_r, k_phi=k_phi,
                position_first=position_first, limit=limit, strategy=strategy,
                neumaier=neumaier,
            )  # fmt: skip
            self._operands_layer = layer
        return self._operands

    def _residual_stacks(self, a: FloatArray, layer: SafetyLayer) -> FloatArray:
        """The residual env's stacks (B, 5, n): the controller's four tasks and the residual."""
        wheel_ops, ops = self._command_operands(layer)
        q = np.empty((self.num_envs, 5, self._n))
        residual_stack_rows(
            a, wheel_ops, ops, self._current_rows(), self._flat_ref, self._sensed, q
        )
        return q

    def _residual_tasks(self, i: int, action: FloatArray) -> list[Task]:
        """The residual env's five SNS tasks of sub-env ``i`` (as the single env builds them)."""
        k = int(self._step_count[i])
        m = self._measured[i]
        ref = reference_point(self._ref[i, k])
        pose = (float(m[0]), float(m[1]), float(m[2]))
        tasks = list(self.controller.tasks(pose, ref))
        r = self.model_robot
        residual = np.asarray(action) * self._residual_scale
        tasks.append(Task(r.J, residual, "residual", r.IK))
        return tasks

    def _certify_in_boxes(
        self, names: tuple[str, ...], q: FloatArray, box: FloatArray | None, full: BoolArray | None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """The layer's certificate of the stacks ``q`` in their boxes, and its report.

        Robots whose box is ``full`` (the whole ``±q̇_max``) are certified velocity-only.
        """
        assert self.safety_layer is not None
        layer = self.safety_layer
        qdot, scales, _, correction, intervened = layer.certify_stacks(q, box, full=full)
        return with_bounds(box, (qdot, self._safety_info(names, scales, correction, intervened)))

    def _certify_each(
        self, skip: BoolArray | None, certify: Callable[[int], tuple[FloatArray, SafetyReport]]
    ) -> tuple[FloatArray, dict[str, Any]]:
        """``sns``: the single layer per sub-env (no batched SNS exists)."""
        n = self.num_envs
        qdot = np.zeros((n, self._n))
        names: tuple[str, ...] = ()
        scales: list[FloatArray] = []
        correction = np.zeros(n)
        intervened = np.zeros(n, dtype=bool)
        for i in range(n):
            if skip is not None and skip[i]:
                scales.append(np.zeros(0))
                continue
            q_i, report = certify(i)
            qdot[i] = q_i
            names = report.task_names
            scales.append(report.scales)
            correction[i] = report.correction_rad_s
            intervened[i] = report.intervened
        width = max(len(s) for s in scales)
        scale_arr = np.zeros((n, width))
        for i, s in enumerate(scales):
            scale_arr[i, : len(s)] = s
        return qdot, self._safety_info(names, scale_arr, correction, intervened)

    def _safety_info(
        self,
        names: tuple[str, ...],
        scales: FloatArray,
        correction: FloatArray,
        intervened: BoolArray,
    ) -> dict[str, Any]:
        """The batched report; ``task_names`` is the one tuple every robot's tasks have."""
        return {
            "task_names": names,
            "scales": scales,
            "intervened": intervened,
            "correction": correction,
        }
