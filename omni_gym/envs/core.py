"""The tracking task of ``N`` robots: the one core behind the single and the vector envs.

A step is four calls the envs make in order: :meth:`~TrackingCore.wheel_command` (one compiled
call behind a layer of a scaling strategy; ``sns`` is the single layer per robot),
:meth:`~TrackingCore.advance`, the vector env's autoreset (:meth:`~TrackingCore.restart`) and
:meth:`~TrackingCore.sense`. Both envs run this code on the same arrays, so robot ``k`` of a
batch and a single env seeded alike agree bit for bit. The envs own the generators (``rngs``).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle
from collections.abc import Collection, Mapping, Sequence
from operator import itemgetter
from typing import Any

import numpy as np

from omni_gym.control.controller import TrackingController
from omni_gym.control.references import REF_COLUMNS, reference_point, reference_positions
from omni_gym.control.safety import SafetyLayer
from omni_gym.control.safety_kernels import quiet_overflow
from omni_gym.control.saturation import Task
from omni_gym.control.tracking_math import controller_operands
from omni_gym.control.trajectories import Trajectory
from omni_gym.delegation import ReadOut
from omni_gym.envs.command_math import (
    command_stacks,
    feedforward_rows,
    twist_wheel_commands,
    wheel_commands,
)
from omni_gym.envs.config import EnvConfig
from omni_gym.envs.episode_start import Episode, Reference, ResetPlan
from omni_gym.envs.spec import Mode, action_scales, env_spaces, physics_params
from omni_gym.envs.step_math import (
    S_COS,
    S_E_HEADING,
    S_E_POS,
    S_PHI,
    S_POSITION,
    S_RATE,
    S_REWARD,
    S_X,
    SENSED_ROWS,
    observe_start,
    post_step,
    step_constants,
)
from omni_gym.envs.wheel_box import accel_step, full_boxes, wheel_box
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.batch import BatchOmniPhysics, check_num_envs
from omni_gym.types import BoolArray, FloatArray, IntArray, ObsBatch

__all__ = ["MAX_REFERENCE_BYTES", "Sensed", "TrackingCore"]

#: Largest reference table a core may precompute (bytes), 4 GiB: 48 bytes per robot and step,
#: about twice that after a reset of random curves (measured), so ``episode_steps=1_000_000``
#: with ``num_envs=1024`` (49 GB) fails at once instead of exhausting the memory.
MAX_REFERENCE_BYTES = 4 * 2**30

_BOOL, _FLOAT32 = np.dtype(np.bool_), np.dtype(np.float32)
#: The speed step of a velocity-only layer (no box).
_NO_STEP = np.empty(0)
#: A certificate's commands and report: q̇, task names, scales, corrections, interventions, box.
_Report = tuple[FloatArray, tuple[str, ...], FloatArray, FloatArray, BoolArray, FloatArray | None]


@dataclasses.dataclass(slots=True)
class Sensed:
    """What :meth:`TrackingCore.sense` reports of a step, every array with the batch axis.

    ``rows`` is the kernel's ``sensed`` array (rows ``step_math.S_*``), of which ``e_pos``,
    ``e_heading``, ``terms`` (order of ``spec.REWARD_TERMS``) and ``reward`` are views.
    """

    terminated: BoolArray
    obs: ObsBatch
    applied: FloatArray
    measured_wheels: FloatArray
    clipped: BoolArray
    wall_contact: BoolArray
    slip: FloatArray
    rows: FloatArray
    torque_saturated: FloatArray

    e_pos = ReadOut[FloatArray](
        "rows", "The true position errors ``(N,)`` (m).", itemgetter(S_E_POS)
    )
    e_heading = ReadOut[FloatArray](
        "rows", "The true heading errors ``(N,)`` (rad).", itemgetter(S_E_HEADING)
    )
    terms = ReadOut[FloatArray](
        "rows", "The reward terms, rows ``(4, N)``.", itemgetter(slice(S_POSITION, S_RATE + 1))
    )
    reward = ReadOut[FloatArray](
        "rows", "The rewards ``(N,)``, the sums of the terms.", itemgetter(S_REWARD)
    )


class TrackingCore:
    """``N`` robots tracking their references: physics, reference, step math (module doc).

    Args:
        config: The validated env configuration.
        mode: ``"direct"``, ``"safe"`` or ``"residual"`` (what reaches the wheels).
        num_envs: Number of robots ``N``.

    Raises:
        ValueError: On a bad ``num_envs`` or physics parameter.
    """

    def __init__(self, config: EnvConfig, mode: Mode, num_envs: int) -> None:
        n_envs = check_num_envs(num_envs)
        steps = config.episode_steps + max(config.lookahead_steps) + 1
        need = n_envs * steps * REF_COLUMNS * np.dtype(np.float64).itemsize
        if need > MAX_REFERENCE_BYTES:
            raise ValueError(
                f"episode_steps={config.episode_steps} with num_envs={n_envs} would need "
                f"{need:,} bytes of precomputed references, more than MAX_REFERENCE_BYTES="
                f"{MAX_REFERENCE_BYTES:,} (4 GiB); use shorter episodes or fewer envs"
            )
        self.num_envs = n_envs
        self.mode: Mode = mode
        self.config = cfg = config
        self.true_robot: OmniRobot = cfg.true_robot()
        self.model_robot: OmniRobot = cfg.model_robot()
        self.physics_params = physics_params(cfg)
        self.physics = BatchOmniPhysics(self.true_robot, self.physics_params, n_envs)
        self.dt = self.physics_params.control_period_s
        self._n = n = self.true_robot.n_wheels
        self._limit = self.true_robot.wheel_speed_limit_rad_s
        self.observation_space, self.action_space = env_spaces(cfg, n)
        self._obs_dim = self.observation_space.shape[0]
        self._action_scale, self._residual_scale = action_scales(cfg)
        self._ik_rows = np.ascontiguousarray(self.model_robot.IK)  # the kernels' operand
        self.controller = TrackingController(
            self.model_robot, cfg.gains(), cfg.priority, cfg.strategy
        )
        self.safety_layer: SafetyLayer | None = None
        if mode != "direct":
            self.safety_layer = SafetyLayer(self.model_robot, cfg.priority, cfg.strategy)
        # The residual env's controller operands and task names.
        self._controller_operands = controller_operands(
            self.model_robot, self.controller.gains, cfg.priority == "position"
        )
        self._residual_names = (*self.controller.task_names, "residual")
        # The layer the kernels' static operands were made for, and they (_command_operands).
        self._operands_layer: SafetyLayer | None = None
        self._operands: tuple[FloatArray, FloatArray]
        # a_i T per wheel with the option wheel_accel_limit_rad_s2, else None (velocity only).
        self.accel_step = accel_step(cfg, self.true_robot, self.physics_params, mode)
        self._noise = cfg.pose_noise_std_m > 0.0 or cfg.heading_noise_std_rad > 0.0
        self._compiled_constants()
        # Per-robot state, with a leading batch axis. The references: columns references.REF_*.
        self.ref_steps = steps
        self._ref = np.zeros((n_envs, steps, REF_COLUMNS))
        self._bind_flat_views()
        self._row_base = np.arange(n_envs, dtype=np.int64) * steps
        self._trajectories: list[Trajectory | None] = [None] * n_envs
        self._step_count = np.zeros(n_envs, dtype=np.int64)
        self._one_step = np.ones(n_envs, dtype=np.int64)  # array + array: no scalar conversion
        self._prev_action = np.zeros((n_envs, 3))
        self._bias = np.zeros((n_envs, 2))
        # What the kernels last sensed, rows step_math.S_* (cos φ = 1 before any reset).
        self._sensed = np.zeros((SENSED_ROWS, n_envs))
        self._sensed[S_COS] = 1.0
        self._poses = np.zeros((n_envs, 3))
        self._wheels = np.zeros((n_envs, n))
        self._no_noise = np.zeros((0, 3))
        self._last_cmd = np.zeros((n_envs, n))
        self._has_cmd = np.zeros(n_envs, dtype=bool)
        self._all_stepped = np.ones(n_envs, dtype=bool)
        self._last_clipped = np.zeros(n_envs, dtype=bool)
        self.default_plan = ResetPlan.build(cfg, {}, self.physics_params, steps)

    # -------------------------------------------------------------------- read-outs
    obs_dim = ReadOut[int]("_obs_dim", "Length of one robot's observation.", int)
    sensor_noise = ReadOut[bool](
        "_noise", "Whether the sensor draws white noise (then :meth:`sense` needs the rngs).", bool
    )
    step_count = ReadOut[IntArray]("_step_count", "Steps of each robot's current episode (a copy).")

    def steps_of(self, i: int) -> int:
        """Steps of robot ``i``'s current episode."""
        return int(self._step_count[i])

    # Views of the latest sensed rows, which later calls replace, never write.
    e_pos = ReadOut[FloatArray](
        "_sensed",
        "Each robot's latest true position error (m); not changed by later calls.",
        itemgetter(S_E_POS),
    )
    e_heading = ReadOut[FloatArray](
        "_sensed",
        "Each robot's latest true heading error (rad); not changed by later calls.",
        itemgetter(S_E_HEADING),
    )

    @property
    def trajectories(self) -> tuple[Trajectory | None, ...]:
        """Each robot's current reference trajectory (None before its first episode)."""
        return tuple(self._trajectories)

    # -------------------------------------------------------------------- episodes
    def install_safety_layer(self, layer: SafetyLayer) -> None:
        """Certify every later command by ``layer``; a direct core becomes a safe one.

        Raises:
            ValueError: If ``layer`` is not a :class:`SafetyLayer` (``None`` included: a layer
                is replaced, never removed), its robot has another number of wheels, or, on a
                residual core, its priority is not the config's (the controller's tasks come in
                the config's order; make the env with the priority instead).
        """
        if not isinstance(layer, SafetyLayer):
            raise ValueError(f"the safety layer must be a SafetyLayer, got {type(layer).__name__}")
        if layer.robot.n_wheels != self._n:
            raise ValueError(
                f"the safety layer's robot has {layer.robot.n_wheels} wheels, the env's has "
                f"{self._n}"
            )
        if self.mode == "residual" and layer.priority != self.config.priority:
            raise ValueError(
                f"a residual env's safety layer must have its priority {self.config.priority!r} "
                f"(its controller's tasks come in that order), got {layer.priority!r}; make the "
                f"env with priority={layer.priority!r} instead"
            )
        self.safety_layer = layer
        if self.mode == "direct":
            self.mode = "safe"

    def plan(self, opts: dict[str, Any]) -> ResetPlan:
        """The reset plan of ``reset`` options (validated; the default one for none)."""
        if not opts:
            return self.default_plan
        return ResetPlan.build(self.config, opts, self.physics_params, self.ref_steps)

    @staticmethod
    def draw_episodes(
        idx: IntArray, plan: ResetPlan, rngs: dict[int, np.random.Generator]
    ) -> list[Episode]:
        """Each robot's reference, start and sensor bias; the generators are rewound on error."""
        states = {i: rng.bit_generator.state for i, rng in rngs.items()}
        try:
            return [plan.draw(rngs[i]) for i in idx.tolist()]
        except Exception:
            for i, rng in rngs.items():
                rng.bit_generator.state = states[i]
            raise

    def start_episodes(self, idx: IntArray, episodes: list[Episode]) -> None:
        """Install drawn episodes in robots ``idx`` and place them (no measurement yet)."""
        poses = np.empty((len(idx), 3))
        has_cmd = self._has_cmd = self._has_cmd.copy()
        for j, i in enumerate(idx.tolist()):  # an autoreset's one or two: cheaper than masks
            ref, pose, bias = episodes[j]
            self._trajectories[i] = ref.trajectory
            if self._installed[i] is not ref:  # a plan's shared reference may be in place
                self._ref[i] = ref.rows
                self._installed[i] = ref
            poses[j] = pose
            self._bias[i] = bias
            self._step_count[i] = 0
            self._prev_action[i] = 0.0
            has_cmd[i] = False
        self.physics.reset(idx, poses)

    def restart(self, idx: IntArray, rngs: dict[int, np.random.Generator]) -> None:
        """New default episodes for robots ``idx`` (an autoreset; measured by :meth:`sense`).

        Its draws are not rewound on an error: the step of an autoreset has moved the physics.
        """
        self.start_episodes(idx, [self.default_plan.draw(rngs[i]) for i in idx.tolist()])

    def observe_started(self, idx: IntArray, rngs: Sequence[np.random.Generator]) -> ObsBatch:
        """Sense robots ``idx`` just placed: their errors, measurement and observations.

        Args:
            idx: The robots (started by :meth:`start_episodes`).
            rngs: Their generators, in the order of ``idx`` (one sensor draw each).

        Returns:
            Their observations, ``(len(idx), obs_dim)`` float32.
        """
        self._poses = np.array(self.physics.poses, dtype=np.float64)
        self._wheels = np.array(self.physics.wheel_speeds, dtype=np.float64)
        k = len(idx)
        sensed = np.empty((SENSED_ROWS, k))
        obs = np.empty((k, self._obs_dim), dtype=np.float32)
        observe_start(
            self._poses[idx], self._bias[idx], self._noise_draws(rngs), self._wheels[idx],
            self._prev_action[idx], self._flat(idx), self._points_row, self._flat_ref,
            self._consts, sensed, obs,
        )  # fmt: skip
        # A new array: the previous step's info holds the rows of the last one.
        self._sensed = self._sensed.copy()
        self._sensed[: S_E_HEADING + 1, idx] = sensed[: S_E_HEADING + 1]
        return obs

    # -------------------------------------------------------------------- a step
    def wheel_command(
        self, a: FloatArray, skip: BoolArray | None = None
    ) -> tuple[FloatArray, dict[str, Any] | None]:
        """What reaches the actuators for actions ``a`` (N, 3) in ``[-1, 1]``, and the report.

        Args:
            a: The checked actions.
            skip: Robots whose action is ignored (being reset); ``None`` for none.

        Returns:
            The wheel commands (N, n) and, behind the safety layer, its batched report
            (``task_names``, one tuple for every robot, the arrays ``scales``, ``intervened``,
            ``correction``, and with a box its ``bounds`` ``(lo, hi)``).
        """
        if self.mode == "direct":
            cmd = np.empty((len(a), self._n))
            twist_wheel_commands(a, self._action_scale, self._ik_rows, cmd)
            return cmd, None
        layer = self.safety_layer
        assert layer is not None
        if layer.strategy != "sns":
            qdot, names, scales, correction, intervened, box = self._certify_compiled(a, layer)
        else:
            qdot, names, scales, correction, intervened, box = self._certify_sns(a, skip, layer)
        info = dict(task_names=names, scales=scales, intervened=intervened, correction=correction)
        if box is not None:
            info["bounds"] = box[:, 1:]
        return qdot, info

    def advance(self, cmd: FloatArray, a: FloatArray, resetting: BoolArray | None) -> FloatArray:
        """Step the physics with ``cmd`` (resetting robots get zeros) and count the step.

        Returns:
            The previous actions (for the command-rate term); ``a`` becomes the previous one.
        """
        # New step-count arrays: cheaper than an in-place add for a few robots, and adding an
        # array of ones costs half of adding the Python int 1 (no scalar conversion).
        if resetting is None:
            self.physics.step(cmd)
            self._step_count = self._step_count + self._one_step
        else:
            if not resetting.all():
                phys_cmd = cmd.copy()
                phys_cmd[resetting] = 0.0
                self.physics.step(phys_cmd)
            self._step_count = self._step_count + ~resetting
        prev = self._prev_action
        self._prev_action = a
        return prev

    def sense(
        self,
        cmd: FloatArray,
        a: FloatArray,
        prev: FloatArray,
        rngs: Sequence[np.random.Generator],
        stepped: BoolArray | None = None,
    ) -> Sensed:
        """Everything after the physics for every robot, in one compiled call.

        Args:
            cmd: This step's wheel commands (N, n).
            a: This step's actions (N, 3).
            prev: The previous actions, from :meth:`advance`.
            rngs: Every robot's generator (one sensor draw each, in robot order); may be
                empty without :attr:`sensor_noise`.
            stepped: The robots that were stepped (the others were just reset); ``None``: all.
        """
        phys = self.physics
        # The read-outs are fresh copies, kept and handed out as they are.
        self._poses = phys.poses
        self._wheels = wheels = phys.wheel_speeds
        sensed_shape, obs_shape, wheels_shape = self._out_shapes
        sensed = np.empty(sensed_shape)
        terminated = np.empty(self.num_envs, dtype=_BOOL)
        obs = np.empty(obs_shape, dtype=_FLOAT32)
        slip = np.empty(wheels_shape)
        wheel_rows, vel = phys.slip_operands()
        post_step(
            self._poses, self._bias, self._noise_draws(rngs), wheels, cmd, a, prev,
            self._prev_action, self._row_base, self._step_count, self._points_row,
            self._flat_ref, self._consts, wheel_rows, vel, sensed, terminated, obs, slip,
        )  # fmt: skip
        self._sensed, self._last_cmd = sensed, cmd
        self._last_clipped = clipped = phys.last_clipped
        # Shared, never written in place (start_episodes replaces it).
        self._has_cmd = self._all_stepped if stepped is None else stepped.copy()
        applied, torque = phys.last_applied_cmd, phys.torque_saturated_share
        return Sensed(
            terminated, obs, applied, wheels, clipped, phys.wall_contact, slip, sensed, torque
        )

    # -------------------------------------------------------------------- state
    def scene(self, i: int, mode: str) -> dict[str, Any]:
        """What a renderer draws for robot ``i`` (keys of ``OmniTrackEnv.scene``)."""
        k = int(self._step_count[i])
        pose = self._poses[i]
        point = reference_point(self._ref[i, k])
        path = reference_positions(self._ref[i, : self.config.episode_steps + 1])
        return {
            "pose": (float(pose[0]), float(pose[1]), float(pose[2])),
            "ref_pose": (float(point.position[0]), float(point.position[1]), point.heading),
            "ref_path": path.copy() if self._trajectories[i] is not None else np.zeros((0, 2)),
            "wheel_positions": self.true_robot.wheel_positions,
            "wheel_directions": self.true_robot.wheel_directions,
            "roller_directions": self.true_robot.roller_directions,
            "wheel_radii": self.true_robot.wheel_radii,
            "wheel_measured": self._wheels[i].copy(),
            "wheel_cmd": self._last_cmd[i].copy() if self._has_cmd[i] else None,
            "wheel_limit": self._limit,
            "chassis_radius_m": self.physics_params.chassis_radius_m,
            "chassis_box_m": self.physics_params.chassis_box_m,
            "arena_half_size_m": self.physics_params.arena_half_size_m,
            "t": k * self.dt,
            "e_pos": float(self._sensed[S_E_POS, i]),
            "e_heading": float(self._sensed[S_E_HEADING, i]),
            "clipped": bool(self._last_clipped[i]) if self._has_cmd[i] else False,
            "mode": mode,
            "step": k,
        }

    def episode_state(self) -> dict[str, Any]:
        """Deep copies of everything that changes during episodes, the physics as its pickle.

        ``"physics"`` is bytes, equal for equal physical states.
        """
        state = copy.deepcopy({name: getattr(self, name) for name in _EPISODE_STATE})
        state["physics"] = pickle.dumps(self.physics)
        return state

    def load_episode_state(
        self, state: Mapping[str, Any], others: Collection[str] = (), live: bool = False
    ) -> None:
        """Return to an :meth:`episode_state` (copied, so it can be loaded again).

        Args:
            state: The entries of :meth:`episode_state`, and perhaps some of ``others``.
            others: The caller's own keys ``state`` may hold (not read here).
            live: Whether the episodes go on (a step advances them), so a step count must be
                below ``episode_steps`` (the kernels read the references ahead of it).

        Raises:
            ValueError: If ``state`` lacks an entry, has an unknown one, or has one unlike this
                core's (another physics' pickle, an array of another shape or dtype, a step
                count outside ``[0, episode_steps]``, NaN or inf in a float array), naming it;
                nothing is changed then.
        """
        known = ("physics", *_EPISODE_STATE)
        missing = [name for name in known if name not in state]
        if missing:
            raise ValueError(f"episode state lacks {missing}")
        unknown = [key for key in state if key not in known and key not in others]
        if unknown:
            raise ValueError(f"episode state has unknown entries {unknown}")
        # Everything is built and checked before the first assignment.
        physics_type = type(self.physics)
        try:
            physics = pickle.loads(state["physics"])
        except Exception as err:  # whatever unpickling bad bytes raises
            raise ValueError(
                f"episode state entry 'physics' is not a pickled physics: {err!r}"
            ) from None
        if type(physics) is not physics_type:
            raise ValueError(
                f"episode state entry 'physics' must be a pickled {physics_type.__name__}, "
                f"got a {type(physics).__name__}"
            )
        values = {name: copy.deepcopy(state[name]) for name in _EPISODE_STATE}
        for name, value in values.items():
            _check_like(name, value, getattr(self, name))
            # The sensed pose and errors (not the rewards: huge weights may overflow them).
            rows = value[: S_E_HEADING + 1] if name == "_sensed" else value
            if isinstance(value, np.ndarray) and not np.isfinite(rows).all():
                raise ValueError(f"episode state entry {name!r} must be finite (no NaN or inf)")
        top, steps = self.config.episode_steps - live, values["_step_count"]
        if steps.min() < 0 or steps.max() > top:
            raise ValueError(
                f"episode state entry '_step_count' must be in [0, {top}]"
                f"{' (episodes going on)' if live else ''}, got {steps.tolist()}"
            )
        self.__dict__.update(values)
        self.physics = physics
        self._bind_flat_views()

    def __getstate__(self) -> dict[str, Any]:
        # The views would unpickle as copies, detached from the references they view.
        return {k: v for k, v in self.__dict__.items() if k not in _REFERENCE_VIEWS}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind_flat_views()
        self._compiled_constants()

    # -------------------------------------------------------------------- internals
    def _bind_flat_views(self) -> None:
        """The references' flat view (row ``k·steps + t``), no rows known to hold a reference."""
        self._flat_ref = self._ref.reshape(self.num_envs * self.ref_steps, REF_COLUMNS)
        self._installed: list[Reference | None] = [None] * self.num_envs

    def _compiled_constants(self) -> None:
        """The step kernels' constants, derived from the config, and their outputs' shapes."""
        n_envs = self.num_envs
        self._out_shapes = ((SENSED_ROWS, n_envs), (n_envs, self._obs_dim), (n_envs, self._n))
        self._points_row = np.array([0, *self.config.lookahead_steps], dtype=np.int64)
        self._consts = step_constants(self.config, self._limit)

    def _noise_draws(self, rngs: Sequence[np.random.Generator]) -> FloatArray:
        """One standard-normal sensor draw ``(3,)`` per generator, or ``(0, 3)`` for none."""
        if not self._noise:
            return self._no_noise
        return np.array([rng.normal(size=3) for rng in rngs]).reshape(-1, 3)

    # -------------------------------------------------------------------- behind the layer
    def _flat(self, idx: IntArray | None = None) -> IntArray:
        """Each robot's current row of the flat references (all, or those of ``idx``)."""
        if idx is None:
            return self._row_base + self._step_count
        return self._row_base[idx] + self._step_count[idx]

    def _certify_compiled(self, a: FloatArray, layer: SafetyLayer) -> _Report:
        """The certificate of a scaling strategy in one compiled call."""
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
        return qdot, names, scales, correction, intervened, None if step is None else box

    def _feedforwards(self) -> FloatArray:
        """Every robot's feed-forward twist (B, 3), the rows the safe kernel computes."""
        ff = np.empty((self.num_envs, 3))
        feedforward_rows(self._flat(), self._flat_ref, self._sensed, ff)
        return ff

    def _command_operands(self, layer: SafetyLayer) -> tuple[FloatArray, FloatArray]:
        """The kernels' static operands for ``layer`` (replaced, never changed in place)."""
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
            # Two arrays instead of a dozen values (a compiled call's dispatch grows with its
            # arguments): the wheel operands, columns command_math.W_*, and the scalar ones,
            # entries K_* (booleans as 1.0 / 0.0, the strategy code as a float).
            scalars = [*scale, *np.ravel(k_r), k_phi, position_first, limit, strategy, neumaier]
            self._operands = (
                np.column_stack((self._ik_rows, plv, pw)),
                np.array(scalars, dtype=np.float64),
            )
            self._operands_layer = layer
        return self._operands

    def _residual_stacks(self, a: FloatArray, layer: SafetyLayer) -> FloatArray:
        """The residual env's stacks (B, 5, n): the controller's four tasks and the residual."""
        ops = self._command_operands(layer)
        q: FloatArray = command_stacks(True, a, *ops, self._flat(), self._flat_ref, self._sensed)
        return q

    def _certify_sns(self, a: FloatArray, skip: BoolArray | None, layer: SafetyLayer) -> _Report:
        """``sns``: the single layer per robot (no batched SNS exists), in its box if any."""
        n = self.num_envs
        kw: list[dict[str, Any]] = [{}] * n
        box: FloatArray | None = None
        if self.accel_step is not None:
            limit = layer.robot.wheel_speed_limit_rad_s
            box = wheel_box(self._wheels, self.accel_step, limit)
            full = full_boxes(box, limit)  # velocity-only where the box is the whole ±q̇_max
            kw = [
                {} if full[b] else {"bounds": (box[b, 1], box[b, 2]), "current": box[b, 0]}
                for b in range(n)
            ]
        safe = self.mode == "safe"
        if safe:
            # The layer's own robot and priority, as the single env's layer.certify uses them
            # (a layer replaced with set_attr may differ from the config's).
            scaled, ff = a * self._action_scale, self._feedforwards()
        else:
            q = self._residual_stacks(a, layer)
            r = self.model_robot
        qdot, correction, intervened = np.zeros((n, self._n)), np.zeros(n), np.zeros(n, dtype=bool)
        names: tuple[str, ...] = ()
        scales: list[FloatArray] = []
        for i in range(n):
            if skip is not None and skip[i]:
                scales.append(np.zeros(0))
                continue
            if safe:
                qdot[i], report = layer.certify(scaled[i], ff[i], **kw[i])
            else:  # the controller's four tasks and the residual, as the single env builds them
                x, y, phi = self._sensed[S_X : S_PHI + 1, i].tolist()
                ref = reference_point(self._ref[i, int(self._step_count[i])])
                residual = Task(r.J, np.asarray(a[i]) * self._residual_scale, "residual", r.IK)
                tasks = [*self.controller.tasks((x, y, phi), ref), residual]
                qdot[i], report = layer.certify_contributions(
                    self._residual_names, q[i], tasks, **kw[i]
                )
            names = report.task_names
            scales.append(report.scales)
            correction[i] = report.correction_rad_s
            intervened[i] = report.intervened
        width = max(len(s) for s in scales)
        scale_arr = np.zeros((n, width))
        for i, s in enumerate(scales):
            scale_arr[i, : len(s)] = s
        return qdot, names, scale_arr, correction, intervened, box


def _check_like(name: str, value: Any, current: Any) -> None:
    """Refuse an episode state's entry unlike the core's (type, list length, array shape, dtype)."""
    arrays = isinstance(current, np.ndarray)
    if arrays:
        want = f"{current.dtype} array of shape {current.shape}"
        ok = type(value) is np.ndarray and value.shape == current.shape
        ok = ok and value.dtype == current.dtype
    else:
        is_list = isinstance(current, list)
        want = type(current).__name__ + (f" of {len(current)} entries" if is_list else "")
        ok = type(value) is type(current) and not (is_list and len(value) != len(current))
    if not ok:
        shown = arrays and isinstance(value, np.ndarray)
        got = f"{value.dtype} array of shape {value.shape}" if shown else repr(value)
        raise ValueError(f"episode state entry {name!r} must be a {want}, got {got}")


#: The attributes of :meth:`TrackingCore.episode_state`.
_EPISODE_STATE = (
    "_ref",
    "_trajectories",
    "_step_count",
    "_prev_action",
    "_bias",
    "_sensed",
    "_poses",
    "_wheels",
    "_last_cmd",
    "_has_cmd",
    "_last_clipped",
)

#: Views of the references and what their rows were copied from (rebound by unpickle and load).
_REFERENCE_VIEWS = ("_flat_ref", "_installed")
