"""What reaches the wheels behind the safety layer, for the core's batch of robots.

:class:`SafetyCommands`, a base of :class:`~omni_gym.envs.core.TrackingCore`, turns the checked
actions of ``OmniTrackSafe-v0`` and ``OmniTrackResidual-v0`` into certified wheel commands and
the layer's batched report. Every scaling strategy is one compiled call for the whole batch
(:func:`~omni_gym.envs.command_math.wheel_commands`); ``sns`` goes through the single layer per
robot.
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
    command_stacks,
    feedforward_rows,
    wheel_commands,
)
from omni_gym.envs.spec import Mode
from omni_gym.envs.step_math import S_PHI, S_X
from omni_gym.envs.wheel_box import box_kwargs, full_boxes, wheel_box, with_bounds
from omni_gym.model.robot import OmniRobot
from omni_gym.types import BoolArray, FloatArray, IntArray

__all__ = ["SafetyCommands"]

_BOOL = np.dtype(np.bool_)
#: The speed step of a velocity-only layer (no box).
_NO_STEP = np.empty(0)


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
    _ik_rows: FloatArray
    #: The residual env's controller operands and task names, fixed at construction.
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

    def _flat(self, idx: IntArray | None = None) -> IntArray:
        """Each robot's current row of the flat references (all, or those of ``idx``)."""
        if idx is None:
            return self._row_base + self._step_count
        return self._row_base[idx] + self._step_count[idx]

    def _wheel_command(
        self, a: FloatArray, skip: BoolArray | None
    ) -> tuple[FloatArray, dict[str, Any] | None]:
        """What reaches the actuators behind the safety layer, and its report (batched)."""
        layer = self.safety_layer
        assert layer is not None
        if layer.strategy != "sns":
            return self._certify_compiled(a, layer)
        # sns: the single layer per robot, in the robot's box of the period if there is one.
        kw: list[dict[str, Any]] = [{}] * self.num_envs
        box: FloatArray | None = None
        if self.accel_step is not None:
            limit = layer.robot.wheel_speed_limit_rad_s
            box = wheel_box(self._wheels, self.accel_step, limit)
            kw = box_kwargs(box, full_boxes(box, limit))
        if self.mode == "safe":
            # The layer's own robot and priority, as the single env's layer.certify uses them
            # (a layer replaced with set_attr may differ from the config's).
            scaled = a * self._action_scale
            ff = self._feedforwards()
            certified = self._certify_each(skip, lambda i: layer.certify(scaled[i], ff[i], **kw[i]))
        else:
            names = self._residual_names
            q = self._residual_stacks(a, layer)
            certified = self._certify_each(
                skip,
                lambda i: layer.certify_contributions(
                    names, q[i], self._residual_tasks(i, a[i]), **kw[i]
                ),
            )
        return certified if box is None else with_bounds(box, certified)

    def _certify_compiled(
        self, a: FloatArray, layer: SafetyLayer
    ) -> tuple[FloatArray, dict[str, Any]]:
        """The certificate of a scaling strategy in one compiled call, and its report."""
        wheel_ops, ops = self._command_operands(layer)
        safe = self.mode == "safe"
        names = layer.task_names if safe else self._residual_names
        n, step = self.num_envs, self.accel_step
        qdot, scales = np.empty(self._out_shapes[2]), np.empty((n, len(names)))
        correction, intervened = np.empty(n), np.empty(n, dtype=_BOOL)
        box = np.empty((n, 3, 0 if step is None else self._n))
        with quiet_overflow():  # a reused null context when compiled
            bad = wheel_commands(
                not safe, a, wheel_ops, ops, *layer.carrier_operands(), self._row_base,
                self._step_count, self._flat_ref, self._sensed, self._wheels,
                _NO_STEP if step is None else step, box, qdot, scales, correction, intervened,
            )  # fmt: skip
        if bad:  # a non-finite contribution: the layer's own checks name it
            layer.certify_stacks(
                layer.twist_contributions_batch(a * self._action_scale, self._feedforwards())
                if safe
                else self._residual_stacks(a, layer),
                None if step is None else box,
                full=None if step is None else full_boxes(box, layer.robot.wheel_speed_limit_rad_s),
            )
            raise AssertionError("the compiled certificate refused finite contributions")
        certified = qdot, self._safety_info(names, scales, correction, intervened)
        return certified if step is None else with_bounds(box, certified)

    def _feedforwards(self) -> FloatArray:
        """Every robot's feed-forward twist (B, 3), the rows the safe kernel computes."""
        ff = np.empty((self.num_envs, 3))
        feedforward_rows(self._flat(), self._flat_ref, self._sensed, ff)
        return ff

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
        q: FloatArray = command_stacks(
            True, a, wheel_ops, ops, self._flat(), self._flat_ref, self._sensed
        )
        return q

    def _residual_tasks(self, i: int, action: FloatArray) -> list[Task]:
        """The residual env's five SNS tasks of sub-env ``i`` (as the single env builds them)."""
        x, y, phi = self._sensed[S_X : S_PHI + 1, i].tolist()
        ref = reference_point(self._ref[i, int(self._step_count[i])])
        r = self.model_robot
        residual = Task(r.J, np.asarray(action) * self._residual_scale, "residual", r.IK)
        return [*self.controller.tasks((x, y, phi), ref), residual]

    def _certify_each(
        self, skip: BoolArray | None, certify: Callable[[int], tuple[FloatArray, SafetyReport]]
    ) -> tuple[FloatArray, dict[str, Any]]:
        """``sns``: the single layer per sub-env (no batched SNS exists)."""
        n = self.num_envs
        qdot, correction, intervened = np.zeros((n, self._n)), np.zeros(n), np.zeros(n, dtype=bool)
        names: tuple[str, ...] = ()
        scales: list[FloatArray] = []
        for i in range(n):
            if skip is not None and skip[i]:
                scales.append(np.zeros(0))
                continue
            qdot[i], report = certify(i)
            names = report.task_names
            scales.append(report.scales)
            correction[i] = report.correction_rad_s
            intervened[i] = report.intervened
        width = max(len(s) for s in scales)
        scale_arr = np.zeros((n, width))
        for i, s in enumerate(scales):
            scale_arr[i, : len(s)] = s
        return qdot, self._safety_info(names, scale_arr, correction, intervened)

    @staticmethod
    def _safety_info(
        names: tuple[str, ...], scales: FloatArray, correction: FloatArray, intervened: BoolArray
    ) -> dict[str, Any]:
        """The batched report; ``task_names`` is the one tuple every robot's tasks have."""
        return dict(task_names=names, scales=scales, intervened=intervened, correction=correction)
