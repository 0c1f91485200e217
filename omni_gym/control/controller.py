"""The prioritized trajectory-tracking law of the paper, eqs. (23)-(39), as task stacks.

The unsaturated law (23)-(25) is

    q̇_d = J_lv⁺ ᴮ(ṙ_d + K_r e_r) + J_w⁺ (φ̇_d + K_φ e_φ),

split into four tasks ordered by priority: eqs. (30)-(33) with position first, or (36)-(39) with
heading first. The paper writes ``J_lv⁺ ṙ_d`` with ``ṙ_d`` in the world frame ⟨G⟩, but ``J_lv``
maps wheel speeds to the velocity in the body frame ⟨B⟩ (eq. 9), so the robot needs the world
vector rotated into its own frame: ``q̇_lv = J_lv⁺ R(φ)ᵀ (ṙ_d + K_r e_r)``. Then eq. (34) still
holds with ``e_r`` in the world frame, because ``R(φ)`` is orthogonal.

Saturated by any strategy of :mod:`omni_gym.control.saturation`; the law is
:mod:`omni_gym.control.tracking_math` on a batch of one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike

from omni_gym.control.bounds import checked_box, reference_changes, twist_task_carriers
from omni_gym.control.references import reference_rows
from omni_gym.control.saturation import (
    SaturationResult,
    Strategy,
    Task,
    saturate,
    saturate_contributions,
)
from omni_gym.control.tasks import check_strategy
from omni_gym.control.tracking_math import (
    ControllerTerms,
    controller_operands,
    controller_task_rows,
    controller_terms,
)
from omni_gym.control.trajectories import ReferenceSample
from omni_gym.model.robot import OmniRobot
from omni_gym.types import FloatArray

Priority = Literal["position", "heading"]
PRIORITIES: tuple[Priority, ...] = get_args(Priority)

#: Task names in the order of eqs. (30)-(33) (position first).
POSITION_FIRST = ("position_ff", "position_fb", "heading_ff", "heading_fb")
#: Task names in the order of eqs. (36)-(39) (heading first).
HEADING_FIRST = ("heading_ff", "heading_fb", "position_ff", "position_fb")
#: Largest gain accepted (1/s), for ``K_φ`` and the largest eigenvalue of ``K_r``: 1e6 1/s (a
#: time constant of a microsecond) is far faster than any wheeled robot's control period, and keeps
#: the tasks' wheel speeds and their sums finite (``K_r = 1e308`` overflows).
MAX_GAIN_PER_S = 1e6


def check_gain(name: str, gain: float) -> None:
    """``ValueError`` naming ``name`` if ``gain`` (1/s) exceeds :data:`MAX_GAIN_PER_S`."""
    if gain > MAX_GAIN_PER_S:
        raise ValueError(f"{name} must be at most {MAX_GAIN_PER_S:g} 1/s (a gain), got {gain!r}")


def task_order(priority: Priority) -> tuple[str, ...]:
    """Task names by decreasing priority for a priority choice; ``ValueError`` if unknown."""
    if priority in PRIORITIES:
        return POSITION_FIRST if priority == "position" else HEADING_FIRST
    raise ValueError(f"unknown priority {priority!r}; valid priorities: {', '.join(PRIORITIES)}")


@dataclass(frozen=True)
class Gains:
    """Gains of the tracking law (23)-(25).

    Args:
        K_r: Position gain, a symmetric positive definite 2×2 matrix (1/s); a scalar ``k``
            means ``k·I``.
        K_phi: Heading gain ``K_φ > 0`` (1/s).

    Raises:
        ValueError: If either is not as described or exceeds :data:`MAX_GAIN_PER_S` (``K_r``:
            its largest eigenvalue).
    """

    K_r: FloatArray | float = 1.0
    K_phi: float = 2.0

    def __post_init__(self) -> None:
        k = np.asarray(self.K_r, dtype=np.float64)
        if k.ndim == 0:
            k = float(k) * np.eye(2)
        if k.shape != (2, 2):
            raise ValueError(f"K_r must be a scalar or a 2x2 matrix, got shape {k.shape}")
        if not np.all(np.isfinite(k)):
            raise ValueError("K_r has NaN or infinite entries")
        if not np.allclose(k, k.T):
            raise ValueError(f"K_r must be symmetric, got {k.tolist()}")
        eigenvalues = np.linalg.eigvalsh(k)
        if eigenvalues[0] <= 0.0:
            raise ValueError(f"K_r must be positive definite, got {k.tolist()}")
        scalar = np.ndim(self.K_r) == 0
        check_gain(
            "K_r" if scalar else f"the largest eigenvalue of K_r {k.tolist()}",
            float(k[0, 0] if scalar else eigenvalues[-1]),
        )
        kphi = float(self.K_phi)
        if not math.isfinite(kphi) or kphi <= 0.0:
            raise ValueError(f"K_phi must be a finite positive number, got {self.K_phi}")
        check_gain("K_phi", kphi)
        k.setflags(write=False)
        object.__setattr__(self, "K_r", k)
        object.__setattr__(self, "K_phi", kphi)

    @property
    def K_r_matrix(self) -> FloatArray:
        """``K_r`` as a 2×2 array."""
        return np.asarray(self.K_r)


@dataclass(frozen=True)
class ControlOutput:
    """The controller's command and its diagnostics.

    Attributes:
        wheel_speeds: Commanded wheel speeds ``q̇_d`` (rad/s), shape (n,).
        task_names: Names of the tasks by decreasing priority.
        contributions: Each task's unscaled joint contribution ``q̇_j`` (N×n), eqs. (30)-(33)
            or (36)-(39).
        result: The saturation result (``scales`` per task, ``capacities`` for ``paper``).
        e_r: Position error ``r_d − r_c`` in the world frame (m), eq. (16).
        e_phi: Heading error ``φ_d − φ`` wrapped to ``[−π, π)`` (rad), eq. (17).
        bounds: The box ``(lo, hi)`` the command was certified in, (n,) each.
    """

    wheel_speeds: FloatArray
    task_names: tuple[str, ...]
    contributions: FloatArray
    result: SaturationResult
    e_r: FloatArray
    e_phi: float
    bounds: tuple[FloatArray, FloatArray] | None = None

    @property
    def scales(self) -> FloatArray:
        """Scale applied to each task (1 = fully executed)."""
        return self.result.scales

    @property
    def capacities(self) -> FloatArray | None:
        """Task capacities of eq. (6) (``paper`` strategy only)."""
        return self.result.capacities


class TrackingController:
    """Position-and-heading tracking with prioritized saturation handling.

    Args:
        robot: The robot model the controller assumes (its Jacobians and ``q̇_max``).
        gains: ``K_r`` and ``K_φ``.
        priority: ``"position"`` for eqs. (30)-(33), ``"heading"`` for eqs. (36)-(39).
        strategy: Saturation strategy, one of :data:`omni_gym.control.saturation.STRATEGIES`.

    Example:
        >>> from omni_gym.control.trajectories import Circle
        >>> ctrl = TrackingController(OmniRobot.paper(), priority="position", strategy="paper")
        >>> out = ctrl.compute((0.0, 0.0, 0.0), Circle().sample(0.0))
        >>> bool(np.max(np.abs(out.wheel_speeds)) <= 8.7)
        True
    """

    def __init__(
        self,
        robot: OmniRobot,
        gains: Gains | None = None,
        priority: Priority = "position",
        strategy: Strategy = "paper",
    ) -> None:
        check_strategy(strategy)
        self.robot = robot
        self.gains = gains if gains is not None else Gains()
        self.priority: Priority = priority
        self.task_names = task_order(priority)
        self.strategy: Strategy = strategy
        self._position_first = priority == "position"
        self._operands = controller_operands(robot, self.gains, self._position_first)

    def errors(self, pose: Sequence[float], ref: ReferenceSample) -> tuple[FloatArray, float]:
        """Position error (world frame, eq. 16) and wrapped heading error (eq. 17)."""
        return _errors(self._terms(pose, ref))

    def contributions(
        self, pose: Sequence[float], ref: ReferenceSample
    ) -> tuple[FloatArray, FloatArray, float]:
        """The tasks' contributions (4×n) by priority, eqs. (30)-(33) or (36)-(39), e_r, e_phi."""
        terms = self._terms(pose, ref)
        return self._contributions_of(terms), *_errors(terms)

    def tasks(self, pose: Sequence[float], ref: ReferenceSample) -> list[Task]:
        """The four tasks as :class:`~omni_gym.control.saturation.Task` objects, by priority.

        Task-space targets are body-frame: ``R(φ)ᵀ ṙ_d``, ``R(φ)ᵀ K_r e_r``, ``φ̇_d``, ``K_φ e_φ``.
        """
        return self._tasks_of(self._terms(pose, ref))

    def _contributions_of(self, terms: ControllerTerms) -> FloatArray:
        """The one robot's four contributions (4×n) by priority."""
        out = np.empty((1, 4, self.robot.n_wheels))
        controller_task_rows(terms.q_pos, terms.q_head, self._position_first, out)
        row: FloatArray = out[0]
        return row

    def _tasks_of(self, terms: ControllerTerms) -> list[Task]:
        """The one robot's four tasks by priority, with their body-frame targets."""
        body, heading = terms.body[0], terms.heading[0]
        r = self.robot
        by_name = {
            "position_ff": Task(r.J_lv, body[0], "position_ff", r.J_lv_pinv),
            "position_fb": Task(r.J_lv, body[1], "position_fb", r.J_lv_pinv),
            "heading_ff": Task(r.J_w, heading[0:1], "heading_ff", r.J_w_pinv),
            "heading_fb": Task(r.J_w, heading[1:2], "heading_fb", r.J_w_pinv),
        }
        return [by_name[name] for name in self.task_names]

    def _terms(self, pose: Sequence[float], ref: ReferenceSample) -> ControllerTerms:
        """The law's terms of one robot (:func:`~.tracking_math.controller_terms`)."""
        p = np.asarray(pose, dtype=np.float64)
        if p.shape != (3,):
            raise ValueError(f"pose must be (x, y, phi), got shape {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError(f"pose has NaN or infinite entries: {p.tolist()}")
        phi = float(p[2])
        return controller_terms(
            np.array([p]),
            (np.array([math.cos(phi)]), np.array([math.sin(phi)])),
            np.zeros(1, dtype=np.intp),
            reference_rows(
                np.asarray(ref.position, dtype=np.float64).reshape(1, 2),
                np.asarray(ref.velocity, dtype=np.float64).reshape(1, 2),
                np.array([ref.heading], dtype=np.float64),
                np.array([ref.heading_rate], dtype=np.float64),
            ),
            self._operands,
        )

    def compute(
        self,
        pose: Sequence[float],
        ref: ReferenceSample,
        *,
        bounds: tuple[ArrayLike, ArrayLike] | None = None,
        current: ArrayLike | None = None,
    ) -> ControlOutput:
        """Saturated wheel-speed command for the robot at ``pose`` tracking ``ref``.

        Args:
            pose: Measured ``(x, y, φ)`` in the world frame (m, m, rad).
            ref: The reference at the current time.
            bounds: The wheels' box ``(lo, hi)`` this period, each (n,), as in
                :func:`~omni_gym.control.saturation.saturate`; None for ``±q̇_max`` (the paper).
            current: The current wheel speeds (n,), inside the bounds, from which each task's
                change is scaled; None for zero.

        Returns:
            The command ``q̇_d`` of eq. (5) (or of the chosen strategy) with its diagnostics.

        Raises:
            ValueError: On a bad pose, or bad bounds or current speeds (naming the value).
        """
        return self.saturated(self._terms(pose, ref), bounds=bounds, current=current)

    def saturated(
        self,
        terms: ControllerTerms,
        *,
        bounds: tuple[ArrayLike, ArrayLike] | None = None,
        current: ArrayLike | None = None,
    ) -> ControlOutput:
        """:meth:`compute` from the law's terms of one robot, computed once for both uses.

        Args:
            terms: :func:`~omni_gym.control.tracking_math.controller_terms` of a batch of one,
                with this controller's operands (or its ``K_r`` seen from another frame, as
                :class:`~omni_gym.benchmark.policies.ClassicalPolicy` gives it).
            bounds: As in :meth:`compute`.
            current: As in :meth:`compute`.
        """
        contributions = self._contributions_of(terms)
        limit = self.robot.wheel_speed_limit_rad_s
        box = checked_box(bounds, current, np.array([limit]), self.robot.n_wheels)[0]
        if self.strategy == "sns":
            tasks = self._tasks_of(terms)
            result = saturate(tasks, limit, "sns", ik=self.robot.IK, bounds=bounds, current=current)
        elif current is None:
            result = saturate_contributions(contributions, limit, self.strategy, bounds=bounds)
        else:
            carriers = twist_task_carriers(self.robot, self._position_first)
            changes = reference_changes(contributions[None], box[None, 0], carriers)[0]
            result = saturate_contributions(
                changes, limit, self.strategy, bounds=bounds, current=box[0]
            )
        return ControlOutput(
            result.qdot, self.task_names, contributions, result, *_errors(terms), (box[1], box[2])
        )


def _errors(terms: ControllerTerms) -> tuple[FloatArray, float]:
    return terms.e_r[0], float(terms.e_phi[0])
