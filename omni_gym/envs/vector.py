"""The ``OmniTrack`` environments batched: ``N`` robots in one physics, numpy throughout.

:class:`OmniTrackVectorEnv` (and its ``Safe`` / ``Residual`` variants) is a native
:class:`gymnasium.vector.VectorEnv`: all robots live in one
:class:`~omni_gym.sim.batch.BatchOmniPhysics`, and the motors' command, the safety layer, the
classical controller, the observations, rewards and terminations are computed for every robot at
once on arrays with a leading batch axis. It serves
``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` for the three ids.

Robot ``k`` follows, bit for bit, the trajectory of a single :class:`OmniTrackEnv` reset with
seed ``s + k``: every formula is the single env's, evaluated with the same IEEE operations in the
same order (:mod:`omni_gym.envs.step_math` holds the batched math and says where that needs
care; ``tests/envs/test_vector.py`` checks it across resets for every id). The only per-robot
work of a step is the sensor-noise draws (each robot has its own generator) and the ``sns``
strategy (which has no batched implementation); batches of fewer than :data:`SCALAR_BELOW`
sub-envs compute their observations, errors and rewards per sub-env with the single env's
scalar formulas (numpy's per-call cost exceeds the arithmetic there), and the physics below
:data:`~omni_gym.sim.batch.VECTORIZE_FROM` robots runs per robot too.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from omni_gym.compiler import JIT_ENABLED, cos_sin_array, tanh_array
from omni_gym.control.controller import TrackingController
from omni_gym.control.safety import SafetyLayer, SafetyReport
from omni_gym.control.safety_kernels import COMPILED_STRATEGIES, certify_compiled
from omni_gym.control.saturation import Task
from omni_gym.control.tasks import check_finite
from omni_gym.control.trajectories import ReferenceSample, Trajectory
from omni_gym.envs.config import EnvConfig
from omni_gym.envs.episode_start import (
    draw_start_pose,
    episode_configs,
    given_start_pose,
    reset_options,
)
from omni_gym.envs.omni_track import (
    HEADING_REWARD_SCALE_RAD,
    OBS_BOUND,
    POSITION_REWARD_SCALE_M,
    POSITION_SCALE_M,
    Mode,
    _physics_params,
    _wrap,
    action_scales,
    env_spaces,
)
from omni_gym.envs.step_math import (
    controller_contributions,
    observe_compiled,
    post_step_compiled,
    wrap_angles,
)
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.batch import BatchOmniPhysics, check_num_envs
from omni_gym.sim.physics import PhysicsParams
from omni_gym.validation import is_integer

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]
ObsBatch = NDArray[np.float32]
#: What :meth:`OmniTrackVectorEnv.step` returns.
StepResult = tuple[ObsBatch, FloatArray, BoolArray, BoolArray, dict[str, Any]]
#: Seeds accepted by :meth:`OmniTrackVectorEnv.reset`.
Seeds = int | Sequence[int | None] | None

#: ``reset`` option that picks the sub-environments to reset (as in ``SyncVectorEnv``).
RESET_MASK = "reset_mask"
#: Observations, errors and rewards of fewer sub-envs than this are computed per sub-env with
#: the single env's scalar formulas (Python floats): each numpy call costs more than a robot's
#: whole observation at that size (measured crossover about 6).
SCALAR_BELOW = 6


# ------------------------------------------------------------------------------------------
# Episode starts (the single env's reset draws, in its order)
# ------------------------------------------------------------------------------------------


@dataclass
class _Reference:
    """A reference sampled at every step of an episode (plus the look-ahead)."""

    trajectory: Trajectory
    position: FloatArray
    velocity: FloatArray
    heading: FloatArray
    rate: FloatArray


@dataclass
class _ResetPlan:
    """What ``reset`` options ask of an episode, validated before any random draw.

    The draws of :meth:`draw` are the single env's, in its order: the curve seed, the initial
    offset (distance, direction, heading magnitude, sign), the sensor bias. A reference that does
    not depend on the curve seed is sampled once and shared.
    """

    trajectory_config: EnvConfig
    offset_config: EnvConfig
    initial_pose: tuple[float, float, float] | None
    steps: int
    dt: float
    inner_m: float
    _shared: _Reference | None = field(default=None, repr=False)

    @classmethod
    def build(
        cls, cfg: EnvConfig, opts: dict[str, Any], params: PhysicsParams, steps: int
    ) -> _ResetPlan:
        cfg_t, cfg_p = episode_configs(cfg, opts)
        inner = params.arena_half_size_m - params.chassis_radius_m
        pose: tuple[float, float, float] | None = None
        if "initial_pose" in opts:
            pose = given_start_pose(opts["initial_pose"], inner)
        return cls(cfg_t, cfg_p, pose, steps, params.control_period_s, inner)

    @property
    def deterministic(self) -> bool:
        """Whether the reference ignores the drawn curve seed."""
        cfg = self.trajectory_config
        return cfg.trajectory != "random_curve" or "seed" in cfg.trajectory_kwargs

    def draw(
        self, rng: np.random.Generator
    ) -> tuple[_Reference, tuple[float, float, float], tuple[float, float]]:
        """The reference, initial pose and sensor bias of a new episode."""
        curve_seed = int(rng.integers(0, 2**31 - 1))
        ref = self._shared
        if ref is None:
            trajectory = self.trajectory_config.make_trajectory(seed=curve_seed)
            sample = trajectory.sample_many(np.arange(self.steps) * self.dt)
            ref = _Reference(
                trajectory, sample.position, sample.velocity, sample.heading, sample.heading_rate
            )
            if self.deterministic:
                self._shared = ref
        if self.initial_pose is not None:
            pose = self.initial_pose
        else:
            r0 = ref.position[0]
            pose = draw_start_pose(
                rng,
                (float(r0[0]), float(r0[1])),
                float(ref.heading[0]),
                self.offset_config,
                self.inner_m,
            )
        b = self.offset_config.pose_noise_bias_m
        bias = (float(rng.uniform(-b, b)), float(rng.uniform(-b, b))) if b > 0 else (0.0, 0.0)
        return ref, pose, bias


# ------------------------------------------------------------------------------------------
# The vector env
# ------------------------------------------------------------------------------------------


class OmniTrackVectorEnv(VectorEnv[ObsBatch, ObsBatch, NDArray[Any]]):
    """``num_envs`` copies of ``OmniTrack-v0`` simulated and computed as one batch.

    Each sub-environment ``k`` is the single :class:`~omni_gym.envs.omni_track.OmniTrackEnv`
    (same spaces, reward, info, options; see its docstring), and with the same seed and
    actions it follows the same trajectory to the last bit.

    ## Spaces

    ``single_observation_space`` / ``single_action_space`` are the single env's float32 Boxes;
    ``observation_space`` is ``Box(-10, 10, (N, 23), float32)`` and ``action_space``
    ``Box(-1, 1, (N, 3), float32)``.

    ## Autoreset (``AutoresetMode.NEXT_STEP``)

    When sub-env ``k`` terminates or truncates at step ``t``, step ``t`` returns its final
    observation, reward and ``terminated``/``truncated``. At step ``t + 1`` its action is ignored
    (not even validated), it is reset (without a new seed: its generator continues) and that
    step returns its reset observation with reward 0, ``terminated = truncated = False`` and
    the reset's info (``t``, ``e_pos``, ``e_heading``; the step-only keys are masked out). Its
    neighbours are not disturbed.

    ## Seeding

    ``reset(seed=s)`` seeds sub-env ``k`` with ``s + k``, as ``SyncVectorEnv`` does (a list
    gives one seed per sub-env, ``None`` keeps the generators running). Sub-env ``k``'s
    generator (:attr:`np_randoms`) is ``gymnasium.utils.seeding.np_random(s + k)``, drawn in the
    single env's order: curve seed, initial offset, sensor bias at a reset, one sensor-noise
    vector per measurement.

    ## Info

    As Gymnasium's vector envs give it: a dict of arrays with a leading batch axis, each key
    ``k`` with a boolean mask ``_k`` of the sub-envs that report it, nested dicts for
    ``reward_terms`` and ``safety``; the keys are the single env's.

    ## Arguments

    ``num_envs`` and every keyword of the single env (the fields of
    :class:`~omni_gym.envs.config.EnvConfig`, validated the same way). ``reset`` takes the single
    env's options for all reset sub-envs, plus ``reset_mask`` (a bool array of shape ``(N,)``)
    to reset only some. ``render_mode="rgb_array"`` renders sub-env 0 (:meth:`render` returns a
    one-frame tuple); ``"human"`` is not supported.

    Example:
        >>> import gymnasium as gym
        >>> import omni_gym  # noqa: F401
        >>> envs = gym.make_vec("OmniTrack-v0", num_envs=4, vectorization_mode="vector_entry_point")
        >>> obs, info = envs.reset(seed=0)
        >>> obs.shape, obs.dtype
        ((4, 23), dtype('float32'))
        >>> obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        >>> reward.shape, info["wheel_cmd"].shape
        ((4,), (4, 3))
    """

    metadata: dict[str, Any] = {  # noqa: RUF012  (copied per instance in __init__)
        "render_modes": ["rgb_array"],
        "render_fps": 20,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    mode: Mode = "direct"

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **options: Any) -> None:
        n_envs = check_num_envs(num_envs)
        render_modes = type(self).metadata["render_modes"]
        if render_mode is not None and render_mode not in render_modes:
            raise ValueError(f"unknown render_mode {render_mode!r}; valid: {render_modes}")
        self.metadata = dict(type(self).metadata)
        self.render_mode = render_mode
        self.num_envs = n_envs
        self.config = cfg = EnvConfig.from_kwargs(**options)
        self.true_robot: OmniRobot = cfg.true_robot()
        self.model_robot: OmniRobot = cfg.model_robot()
        self.physics_params = _physics_params(cfg)
        self.physics = BatchOmniPhysics(self.true_robot, self.physics_params, n_envs)
        self.dt = self.physics_params.control_period_s
        n = self.true_robot.n_wheels
        self._n = n
        self._limit = self.true_robot.wheel_speed_limit_rad_s
        self._look = np.asarray(cfg.lookahead_steps, dtype=np.int64)
        n_look = len(self._look)
        self.single_observation_space, self.single_action_space = env_spaces(cfg, n)
        self._obs_dim = obs_dim = self.single_observation_space.shape[0]
        self.observation_space = batch_space(self.single_observation_space, n_envs)
        self.action_space = batch_space(self.single_action_space, n_envs)
        self._action_scale, self._residual_scale = action_scales(cfg)
        self._ik_model = self.model_robot.IK
        self._ik_cols = [np.ascontiguousarray(self._ik_model[:, j : j + 1]) for j in range(3)]
        self.controller = TrackingController(
            self.model_robot, cfg.gains(), cfg.priority, cfg.strategy
        )
        self.safety_layer: SafetyLayer | None = None
        if self.mode != "direct":
            self.safety_layer = SafetyLayer(self.model_robot, cfg.priority, cfg.strategy)
        self._position_first = cfg.priority == "position"
        self._noise = cfg.pose_noise_std_m > 0.0 or cfg.heading_noise_std_rad > 0.0
        # Constants of the observation, as the single env computes them.
        self._inv_v = 1.0 / cfg.max_linear_speed_m_s
        self._inv_p = 1.0 / POSITION_SCALE_M
        self._inv_pi = 1.0 / math.pi
        self._inv_lim = 1.0 / self._limit
        self._col_wheels = 6 + 3 * n_look
        #: Offsets of the observed reference points from step k: 0 and the look-ahead steps.
        self._points = np.concatenate([[0], self._look]).astype(np.int64)[:, None]
        self._compiled_constants()
        # Per-env state, with a leading batch axis.
        self._ref_steps = steps = cfg.episode_steps + int(self._look.max()) + 1
        self._ref_pos = np.zeros((n_envs, steps, 2))
        self._ref_vel = np.zeros((n_envs, steps, 2))
        self._ref_heading = np.zeros((n_envs, steps))
        self._ref_rate = np.zeros((n_envs, steps))
        # Flat views: row k·steps + t is env k at step t (one gather instead of a 2-D one).
        self._bind_flat_views()
        self._row_base = np.arange(n_envs, dtype=np.int64) * steps
        self._trajectories: list[Trajectory | None] = [None] * n_envs
        self._rngs: list[np.random.Generator | None] = [None] * n_envs
        self._step_count = np.zeros(n_envs, dtype=np.int64)
        self._prev_action = np.zeros((n_envs, 3))
        self._bias = np.zeros((n_envs, 2))
        self._measured = np.zeros((n_envs, 3))
        self._cos = np.ones(n_envs)
        self._sin = np.zeros(n_envs)
        self._poses = np.zeros((n_envs, 3))
        self._wheels = np.zeros((n_envs, n))
        self._e_pos = np.zeros(n_envs)
        self._e_heading = np.zeros(n_envs)
        self._obs = np.zeros((n_envs, obs_dim), dtype=np.float32)
        self._autoreset = np.zeros(n_envs, dtype=bool)
        self._all_true = np.ones(n_envs, dtype=bool)  # copied for every info mask
        self._was_reset = np.zeros(n_envs, dtype=bool)
        self._last_cmd = np.zeros((n_envs, n))
        self._has_cmd = np.zeros(n_envs, dtype=bool)
        self._last_clipped = np.zeros(n_envs, dtype=bool)
        self._default_plan = _ResetPlan.build(cfg, {}, self.physics_params, steps)
        self._renderer: Any = None

    # -------------------------------------------------------------------- properties
    @property
    def np_randoms(self) -> tuple[np.random.Generator, ...]:
        """Each sub-env's generator (the single env's ``np_random``); unseeded ones start now."""
        return tuple(self._rng(i) for i in range(self.num_envs))

    @property
    def trajectories(self) -> tuple[Trajectory | None, ...]:
        """Each sub-env's current reference trajectory (None before its first reset)."""
        return tuple(self._trajectories)

    @property
    def elapsed_steps(self) -> IntArray:
        """Steps of each sub-env's current episode (a copy)."""
        return self._step_count.copy()

    # -------------------------------------------------------------------- gymnasium API
    def reset(
        self, *, seed: Seeds = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsBatch, dict[str, Any]]:
        """Reset all sub-envs, or those of ``options["reset_mask"]``.

        Args:
            seed: ``s`` seeds sub-env ``k`` with ``s + k``; a list gives each its seed (``None``
                entries keep the generator); ``None`` keeps every generator.
            options: The single env's reset options (applied to every reset sub-env) and
                ``reset_mask``, a bool array of shape ``(num_envs,)``.

        Returns:
            The observations of all sub-envs (the others' are their latest) and the reset
            sub-envs' info.

        Raises:
            ValueError: On a bad seed list, mask or option; nothing is reset then.
        """
        seeds = self._seed_list(seed)
        opts = reset_options(options)
        mask = opts.pop(RESET_MASK, None)
        if mask is None:
            idx = np.arange(self.num_envs, dtype=np.int64)
        else:
            idx = np.flatnonzero(self._check_mask(mask)).astype(np.int64)
        plan = (
            self._default_plan
            if not opts
            else _ResetPlan.build(self.config, opts, self.physics_params, self._ref_steps)
        )
        # New generators are made, and every episode drawn, before anything changes: a failed
        # reset leaves every sub-env (its generator included) as it was.
        fresh = {i: seeding.np_random(seeds[i])[0] for i in idx.tolist() if seeds[i] is not None}
        rngs = {i: fresh[i] if i in fresh else self._rng(i) for i in idx.tolist()}
        episodes = self._draw_episodes(idx, plan, rngs)
        for i, rng in fresh.items():
            self._rngs[i] = rng
        self._start_episodes(idx, episodes)
        self._was_reset[idx] = True
        self._autoreset[idx] = False
        self._poses = np.array(self.physics.poses, dtype=np.float64)
        self._wheels = np.array(self.physics.wheel_speeds, dtype=np.float64)
        self._measure(idx)
        self._true_errors(idx)
        obs = self._obs.copy()  # arrays handed out earlier stay as they were
        obs[idx] = self._observe(idx)
        self._obs = obs
        mask_out = np.zeros(self.num_envs, dtype=bool)
        mask_out[idx] = True
        info: dict[str, Any] = {}
        zeros = np.zeros(self.num_envs)
        self._put(info, "t", zeros, mask_out)
        self._put(info, "e_pos", np.where(mask_out, self._e_pos, 0.0), mask_out)
        self._put(info, "e_heading", np.where(mask_out, self._e_heading, 0.0), mask_out)
        return self._obs.copy(), info

    def step(self, actions: Any) -> StepResult:
        """Advance every sub-env one control period (next-step autoreset, see the class doc).

        Args:
            actions: ``(num_envs, 3)`` actions in ``[-1, 1]`` (out-of-range ones are clipped and
                flagged in ``info["action_clipped"]``).

        Raises:
            ValueError: On a wrong shape or a NaN/infinite action of a sub-env that is stepped,
                naming the sub-env; the state is then unchanged.
            RuntimeError: Before every sub-env has been reset once.
        """
        if not self._was_reset.all():
            missing = np.flatnonzero(~self._was_reset).tolist()
            raise RuntimeError(f"call reset() before step() (sub-envs never reset: {missing})")
        resetting = self._autoreset
        a, action_clipped = self._check_actions(actions, resetting)
        n_reset = int(resetting.sum())
        active = ~resetting
        if n_reset:
            a[resetting] = 0.0
            action_clipped[resetting] = False
        cmd, safety = self._wheel_command(a, resetting if n_reset else None)
        if n_reset < self.num_envs:
            if n_reset:
                phys_cmd = cmd.copy()
                phys_cmd[resetting] = 0.0
                self.physics.step(phys_cmd)
            else:
                self.physics.step(cmd)
        prev = self._prev_action
        self._prev_action = a
        self._step_count += active
        if n_reset:
            self._reset_envs(np.flatnonzero(resetting).astype(np.int64), self._default_plan)
        # BatchOmniPhysics' read-outs are fresh copies, never views of the state it updates.
        phys = self.physics
        self._poses = np.asarray(phys.poses, dtype=np.float64)
        self._wheels = wheels = np.asarray(phys.wheel_speeds, dtype=np.float64)
        applied = np.asarray(phys.last_applied_cmd, dtype=np.float64)
        clipped = np.asarray(phys.last_clipped, dtype=bool)
        wall = np.asarray(phys.wall_contact, dtype=bool)
        if JIT_ENABLED:
            e_pos, e_head, terms, reward, terminated, obs = self._post_step_compiled(cmd, a, prev)
        else:
            self._measure(None)
            e_pos, e_head = self._true_errors(None)
            terms = self._reward_terms(e_pos, e_head, cmd, a, prev)
            reward = terms["position"] + terms["heading"] + terms["clip"] + terms["command_rate"]
            terminated = e_pos > self.config.max_position_error_m
            obs = self._observe(None)
        truncated = (self._step_count >= self.config.episode_steps) & ~terminated
        if n_reset:
            reward[resetting] = 0.0
            terminated &= active
            truncated &= active
        self._obs = obs.copy()
        self._autoreset = terminated | truncated
        self._last_cmd = cmd
        self._last_clipped = clipped
        self._has_cmd = active.copy()

        mask_all = self._all_true
        info: dict[str, Any] = {}
        self._put(info, "t", self._step_count * self.dt, mask_all)
        self._put(info, "e_pos", e_pos, mask_all)
        self._put(info, "e_heading", e_head, mask_all)
        if n_reset < self.num_envs:
            mask = active if n_reset else None
            cost = np.where(clipped | wall, 1.0, 0.0)
            for key, value in (
                ("wheel_cmd", cmd),
                ("wheel_applied", applied),
                ("wheel_measured", wheels),
                ("clipped", clipped),
                ("wall_contact", wall),
                ("cost", cost),
                ("action_clipped", action_clipped),
            ):
                self._put(info, key, value, mask)
            self._put_dict(info, "reward_terms", terms, mask)
            if safety is not None:
                self._put_dict(info, "safety", safety, mask)
        return obs, reward, terminated, truncated, info

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        """Draw sub-env 0 (see :mod:`.render`); a one-frame tuple in ``rgb_array`` mode."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from omni_gym.envs.render import Renderer

            self._renderer = Renderer(self.render_mode, fps=self.metadata["render_fps"])
        frame: NDArray[np.uint8] = self._renderer.draw(self.scene(0))
        return (frame,)

    def close_extras(self, **kwargs: Any) -> None:
        """Release the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def scene(self, index: int = 0) -> dict[str, Any]:
        """What a renderer draws for sub-env ``index`` (the single env's ``scene()`` keys)."""
        i = int(index)
        if not 0 <= i < self.num_envs:
            raise ValueError(f"index must be in [0, {self.num_envs}), got {index!r}")
        k = int(self._step_count[i])
        pose = self._poses[i]
        return {
            "pose": (float(pose[0]), float(pose[1]), float(pose[2])),
            "ref_pose": (
                float(self._ref_pos[i, k, 0]),
                float(self._ref_pos[i, k, 1]),
                float(self._ref_heading[i, k]),
            ),
            "ref_path": self._ref_pos[i, : self.config.episode_steps + 1].copy(),
            "wheel_positions": self.true_robot.wheel_positions,
            "wheel_measured": self._wheels[i].copy(),
            "wheel_cmd": self._last_cmd[i].copy() if self._has_cmd[i] else None,
            "wheel_limit": self._limit,
            "chassis_radius_m": self.physics_params.chassis_radius_m,
            "arena_half_size_m": self.physics_params.arena_half_size_m,
            "t": k * self.dt,
            "e_pos": float(self._e_pos[i]),
            "e_heading": float(self._e_heading[i]),
            "clipped": bool(self._last_clipped[i]) if self._has_cmd[i] else False,
            "mode": self.mode,
            "step": k,
        }

    # -------------------------------------------------------------------- attribute access
    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Each sub-env's value of a single-env attribute (as ``SyncVectorEnv.get_attr``).

        ``np_random`` and ``trajectory`` are per sub-env, ``observation_space`` /
        ``action_space`` are the single spaces; anything else is shared by the batch.

        Raises:
            AttributeError: If neither the single env nor this batch has the attribute.
        """
        if name == "np_random":
            return self.np_randoms
        if name == "trajectory":
            return self.trajectories
        if name == "observation_space":
            return (self.single_observation_space,) * self.num_envs
        if name == "action_space":
            return (self.single_action_space,) * self.num_envs
        return (getattr(self, name),) * self.num_envs

    def set_attr(self, name: str, values: Any) -> None:
        """Set an attribute: ``np_random`` per sub-env (a sequence), any other for the batch.

        Raises:
            ValueError: If a shared attribute gets different values per sub-env.
        """
        if name == "np_random":
            gens = list(values) if isinstance(values, list | tuple) else [values] * self.num_envs
            if len(gens) != self.num_envs or not all(
                isinstance(g, np.random.Generator) for g in gens
            ):
                raise ValueError(f"np_random needs {self.num_envs} numpy Generators")
            self._rngs = list(gens)
            return
        if isinstance(values, list | tuple):
            if len(values) != self.num_envs or any(v is not values[0] for v in values):
                raise ValueError(
                    f"{name!r} is shared by the whole batch; give one value, not one per env"
                )
            values = values[0]
        setattr(self, name, values)

    # -------------------------------------------------------------------- internals
    def _rng(self, i: int) -> np.random.Generator:
        rng = self._rngs[i]
        if rng is None:
            rng = self._rngs[i] = seeding.np_random()[0]
        return rng

    def _seed_list(self, seed: Seeds) -> list[int | None]:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if is_integer(seed):
            if seed < 0:
                raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
            return [int(seed) + i for i in range(n)]
        if isinstance(seed, Sequence) and not isinstance(cast(object, seed), str):
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed list must have num_envs={n} entries, got {len(seeds)}")
            for k, s in enumerate(seeds):
                ok = s is None or is_integer(s)
                if not ok or (s is not None and s < 0):
                    raise ValueError(
                        f"seed of sub-env {k} must be a non-negative integer or None, got {s!r}"
                    )
            return [None if s is None else int(s) for s in seeds]
        raise ValueError(f"seed must be an int, a list of num_envs ints or None, got {seed!r}")

    def _check_mask(self, mask: Any) -> BoolArray:
        m = np.asarray(mask)
        if m.dtype != np.bool_ or m.shape != (self.num_envs,):
            raise ValueError(
                f"options['reset_mask'] must be a bool array of shape ({self.num_envs},), "
                f"got dtype {m.dtype} and shape {m.shape}"
            )
        if not m.any():
            raise ValueError("options['reset_mask'] selects no sub-env")
        return m

    def _check_actions(self, actions: Any, ignored: BoolArray) -> tuple[FloatArray, BoolArray]:
        n = self.num_envs
        try:
            a = np.array(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(self._shape_problem(actions)) from None
        if a.shape != (n, 3):
            raise ValueError(
                f"actions must have shape ({n}, 3), one (v_x, v_y, omega) per env; got {a.shape}"
            )
        finite_all = np.isfinite(a)
        if not finite_all.all():
            finite = np.logical_and.reduce(finite_all, axis=1)
            bad = ~finite & ~ignored
            if bad.any():
                i = int(np.argmax(bad))
                raise ValueError(
                    f"action of env {i} has NaN or infinite components: {a[i].tolist()}"
                )
            a[~finite] = 0.0
        outside = np.abs(a) > 1.0
        # Per row, as column ORs (a reduction along the 3-long axis costs several times more).
        clipped: BoolArray = outside[:, 0] | outside[:, 1]
        clipped |= outside[:, 2]
        if outside.any():
            np.clip(a, -1.0, 1.0, out=a)
        return a, clipped

    def _shape_problem(self, actions: Any) -> str:
        """Which sub-env's action is malformed in a ragged batch."""
        n = self.num_envs
        if isinstance(actions, Sequence) and len(actions) == n:
            for i, row in enumerate(actions):
                try:
                    shape = np.shape(np.asarray(row, dtype=np.float64))
                except (TypeError, ValueError):
                    return f"action of env {i} is not an array of numbers: {row!r}"
                if shape != (3,):
                    return f"action of env {i} must have shape (3,), got {shape}"
        count = len(actions) if isinstance(actions, Sequence) else "?"
        return f"actions must be ({n}, 3) numbers, one (v_x, v_y, omega) per env; got {count} rows"

    def _reset_envs(self, idx: IntArray, plan: _ResetPlan) -> None:
        """Draw new episodes for sub-envs ``idx`` and place their robots (no measurement yet)."""
        rngs = {i: self._rng(i) for i in idx.tolist()}
        self._start_episodes(idx, self._draw_episodes(idx, plan, rngs))

    @staticmethod
    def _draw_episodes(
        idx: IntArray, plan: _ResetPlan, rngs: dict[int, np.random.Generator]
    ) -> list[tuple[_Reference, tuple[float, float, float], tuple[float, float]]]:
        """Each sub-env's reference, start and sensor bias; the generators are rewound on error."""
        states = {i: rng.bit_generator.state for i, rng in rngs.items()}
        try:
            return [plan.draw(rngs[i]) for i in idx.tolist()]
        except Exception:
            for i, rng in rngs.items():
                rng.bit_generator.state = states[i]
            raise

    def _start_episodes(
        self,
        idx: IntArray,
        episodes: list[tuple[_Reference, tuple[float, float, float], tuple[float, float]]],
    ) -> None:
        """Install drawn episodes in sub-envs ``idx`` and place their robots."""
        poses = np.empty((len(idx), 3))
        for j, i in enumerate(idx.tolist()):
            ref, pose, bias = episodes[j]
            self._trajectories[i] = ref.trajectory
            self._ref_pos[i] = ref.position
            self._ref_vel[i] = ref.velocity
            self._ref_heading[i] = ref.heading
            self._ref_rate[i] = ref.rate
            poses[j] = pose
            self._bias[i] = bias
        self.physics.reset(idx, poses)
        self._step_count[idx] = 0
        self._prev_action[idx] = 0.0
        self._has_cmd[idx] = False
        if self._renderer is not None and idx.size and idx[0] == 0:
            self._renderer.reset()

    def _bind_flat_views(self) -> None:
        """Flat views of the references: row ``k·steps + t`` is sub-env ``k`` at step ``t``."""
        rows = self.num_envs * self._ref_steps
        self._flat_pos = self._ref_pos.reshape(rows, 2)
        self._flat_vel = self._ref_vel.reshape(rows, 2)
        self._flat_heading = self._ref_heading.reshape(rows)
        self._flat_rate = self._ref_rate.reshape(rows)

    def _compiled_constants(self) -> None:
        """The constants of :meth:`_post_step_compiled`, derived from the config."""
        cfg = self.config
        self._points_row = np.ascontiguousarray(self._points[:, 0])
        w = cfg.reward_weights
        self._reward_consts = np.array(
            [
                w.position, w.heading, w.clip, w.command_rate, POSITION_REWARD_SCALE_M,
                HEADING_REWARD_SCALE_RAD, self._limit, cfg.max_position_error_m,
            ]
        )  # fmt: skip
        self._obs_scales = np.array(
            [
                self._inv_p, self._inv_pi, self._inv_v, cfg.max_angular_speed_rad_s,
                self._inv_lim, OBS_BOUND,
            ]
        )  # fmt: skip

    def __getstate__(self) -> dict[str, Any]:
        # The flat views would unpickle as copies, detached from the references they view.
        state = self.__dict__.copy()
        for name in ("_flat_pos", "_flat_vel", "_flat_heading", "_flat_rate"):
            del state[name]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state.pop("_compiled_certify", None)  # an attribute in pickles of an earlier version
        self.__dict__.update(state)
        self._bind_flat_views()
        self._compiled_constants()

    def _post_step_compiled(
        self, cmd: FloatArray, a: FloatArray, prev: FloatArray
    ) -> tuple[FloatArray, FloatArray, dict[str, FloatArray], FloatArray, BoolArray, ObsBatch]:
        """Everything after the physics for every sub-env, in one compiled call.

        :meth:`_measure`, :meth:`_true_errors`, :meth:`_reward_terms`, the reward, the
        termination and :meth:`_observe` with the same operations
        (:func:`~omni_gym.envs.step_math.post_step_compiled`).

        Returns:
            ``(e_pos, e_heading, reward terms, reward, terminated, observations)``.
        """
        n = self.num_envs
        noise = self._noise_rows(None)
        measured, cs, errors = np.empty((n, 3)), np.empty((2, n)), np.empty((2, n))
        terms, reward = np.empty((4, n)), np.empty(n)
        terminated = np.empty(n, dtype=bool)
        obs = np.empty((n, self._obs_dim), dtype=np.float32)
        post_step_compiled(
            self._poses, self._bias, noise, self._wheels, np.ascontiguousarray(cmd), a, prev,
            self._flat(None), self._points_row, self._flat_pos, self._flat_heading,
            self._flat_vel, self._flat_rate, self._obs_scales, self._reward_consts,
            measured, cs, errors, terms, reward, terminated, obs,
            self._prev_action,
        )  # fmt: skip
        self._measured, self._cos, self._sin = measured, cs[0], cs[1]
        self._e_pos, self._e_heading = errors[0], errors[1]
        names = ("position", "heading", "clip", "command_rate")
        return errors[0], errors[1], dict(zip(names, terms, strict=True)), reward, terminated, obs

    def _noise_rows(self, idx: IntArray | None) -> FloatArray:
        """The scaled pose noise of this step (one draw per sub-env), or ``(0, 3)`` for none."""
        if not self._noise:
            return np.zeros((0, 3))
        rows = range(self.num_envs) if idx is None else idx.tolist()
        noise = np.array([self._rng(i).normal(size=3) for i in rows]).reshape(-1, 3)
        cfg = self.config
        scaled = np.empty_like(noise)
        scaled[:, 0] = cfg.pose_noise_std_m * noise[:, 0]
        scaled[:, 1] = cfg.pose_noise_std_m * noise[:, 1]
        scaled[:, 2] = cfg.heading_noise_std_rad * noise[:, 2]
        return scaled

    def _measure(self, idx: IntArray | None) -> None:
        """The sensed poses: true pose plus white noise (one draw per sub-env) plus bias."""
        poses = self._poses if idx is None else self._poses[idx]
        bias = self._bias if idx is None else self._bias[idx]
        x, y, phi = poses[:, 0], poses[:, 1], poses[:, 2]
        if self._noise:
            noise = self._noise_rows(idx)
            x = x + noise[:, 0]
            y = y + noise[:, 1]
            phi = phi + noise[:, 2]
        measured = np.empty((len(poses), 3))
        np.add(x, bias[:, 0], out=measured[:, 0])
        np.add(y, bias[:, 1], out=measured[:, 1])
        measured[:, 2] = phi
        c, s = cos_sin_array(phi)  # math.cos / math.sin, as the single env
        if idx is None:
            self._measured, self._cos, self._sin = measured, c, s
        else:
            self._measured[idx], self._cos[idx], self._sin[idx] = measured, c, s

    def _flat(self, idx: IntArray | None) -> IntArray:
        if idx is None:
            return self._row_base + self._step_count
        return self._row_base[idx] + self._step_count[idx]

    def _true_errors(self, idx: IntArray | None) -> tuple[FloatArray, FloatArray]:
        flat = self._flat(idx)
        poses = self._poses if idx is None else self._poses[idx]
        ref = self._flat_pos.take(flat, axis=0)  # take: far cheaper than [flat] on 2-D rows
        head = self._flat_heading.take(flat)
        if len(flat) < SCALAR_BELOW:  # the single env's formulas
            pairs = [
                (math.sqrt((rx - x) * (rx - x) + (ry - y) * (ry - y)), _wrap(h - phi))
                for (rx, ry), h, (x, y, phi) in zip(
                    ref.tolist(), head.tolist(), poses.tolist(), strict=True
                )
            ]
            e_pos = np.array([p[0] for p in pairs], dtype=np.float64)
            e_head = np.array([p[1] for p in pairs], dtype=np.float64)
        else:
            ex, ey = ref[:, 0] - poses[:, 0], ref[:, 1] - poses[:, 1]
            e_pos = np.sqrt(ex * ex + ey * ey)
            e_head = wrap_angles(head - poses[:, 2])
        if idx is None:
            self._e_pos, self._e_heading = e_pos, e_head
        else:  # copies: the previous step's info may hold these arrays
            self._e_pos, self._e_heading = self._e_pos.copy(), self._e_heading.copy()
            self._e_pos[idx], self._e_heading[idx] = e_pos, e_head
        return e_pos, e_head

    def _observe(self, idx: IntArray | None) -> ObsBatch:
        """The single env's observation (see its docstring) for sub-envs ``idx`` (all: None).

        Built component by component in a ``(obs_dim, B)`` array (contiguous rows, and the
        current reference point with the look-ahead points as one ``(1 + L, B)`` block), each
        element with the single env's float operations, then cast and transposed once.
        """
        if idx is None:
            meas, c, s = self._measured, self._cos, self._sin
            wheels, prev = self._wheels, self._prev_action
        else:
            meas, c, s = self._measured[idx], self._cos[idx], self._sin[idx]
            wheels, prev = self._wheels[idx], self._prev_action[idx]
        flat = self._flat(idx)
        if JIT_ENABLED:
            obs = np.empty((len(flat), self._obs_dim), dtype=np.float32)
            observe_compiled(
                meas, c, s, wheels, prev, flat, self._points_row, self._flat_pos,
                self._flat_heading, self._flat_vel, self._flat_rate, self._obs_scales, obs,
            )  # fmt: skip
            return obs
        if len(flat) < SCALAR_BELOW:
            return self._observe_scalar(flat, meas, c, s, wheels, prev)
        nb, n_look, nw = len(flat), len(self._look), self._n
        x, y, phi = meas[:, 0], meas[:, 1], meas[:, 2]
        inv_p, inv_pi, inv_v = self._inv_p, self._inv_pi, self._inv_v
        rows = np.empty((self._obs_dim, nb))
        # Reference point k and the look-ahead points k + j: (1 + L, B) rows.
        points = self._points + flat
        pos = self._flat_pos.take(points, axis=0)
        ex, ey = pos[:, :, 0] - x, pos[:, :, 1] - y
        neg_s = -s
        tri = np.empty((1 + n_look, 3, nb))
        np.multiply(c * ex + s * ey, inv_p, out=tri[:, 0])
        np.multiply(neg_s * ex + c * ey, inv_p, out=tri[:, 1])
        np.multiply(wrap_angles(self._flat_heading.take(points) - phi), inv_pi, out=tri[:, 2])
        rows[0:3] = tri[0]
        w = self._col_wheels
        rows[6:w] = tri[1:].reshape(3 * n_look, nb)
        vel = self._flat_vel.take(flat, axis=0)
        vx, vy = vel[:, 0], vel[:, 1]
        np.multiply(c * vx + s * vy, inv_v, out=rows[3])
        np.multiply(neg_s * vx + c * vy, inv_v, out=rows[4])
        np.divide(self._flat_rate.take(flat), self.config.max_angular_speed_rad_s, out=rows[5])
        np.multiply(wheels.T, self._inv_lim, out=rows[w : w + nw])
        rows[w + nw : w + nw + 3] = prev.T
        rows[-2] = c
        rows[-1] = s
        obs = rows.T.astype(np.float32, order="C")
        np.minimum(obs, OBS_BOUND, out=obs)  # np.clip's bounds, two ufunc calls
        np.maximum(obs, -OBS_BOUND, out=obs)
        return obs

    def _observe_scalar(
        self,
        flat: IntArray,
        meas: FloatArray,
        c: FloatArray,
        s: FloatArray,
        wheels: FloatArray,
        prev: FloatArray,
    ) -> ObsBatch:
        """:meth:`_observe` for a few sub-envs: the single env's ``_observation``, row by row."""
        inv_p, inv_pi, inv_v = self._inv_p, self._inv_pi, self._inv_v
        inv_lim, max_rate = self._inv_lim, self.config.max_angular_speed_rad_s
        points = self._points + flat
        pos = self._flat_pos.take(points, axis=0).tolist()  # [point][sub-env] -> (x, y)
        head = self._flat_heading.take(points).tolist()
        vel = self._flat_vel.take(flat, axis=0).tolist()
        rate = self._flat_rate.take(flat).tolist()
        rows = []
        for b, ((x, y, phi), cb, sb, qs, pa) in enumerate(
            zip(meas.tolist(), c.tolist(), s.tolist(), wheels.tolist(), prev.tolist(), strict=True)
        ):
            obs: list[float] = []
            for j in range(len(pos)):
                rx, ry = pos[j][b]
                ex, ey = rx - x, ry - y
                obs += ((cb * ex + sb * ey) * inv_p, (-sb * ex + cb * ey) * inv_p)
                obs.append(_wrap(head[j][b] - phi) * inv_pi)
                if j == 0:
                    vx, vy = vel[b]
                    obs += ((cb * vx + sb * vy) * inv_v, (-sb * vx + cb * vy) * inv_v)
                    obs.append(rate[b] / max_rate)
            obs += [q * inv_lim for q in qs]
            obs += pa
            obs += (cb, sb)
            rows.append(obs)
        out = np.array(rows, dtype=np.float32).reshape(len(rows), self._obs_dim)
        np.minimum(out, OBS_BOUND, out=out)
        np.maximum(out, -OBS_BOUND, out=out)
        return out

    def _wheel_command(
        self, a: FloatArray, skip: BoolArray | None
    ) -> tuple[FloatArray, dict[str, Any] | None]:
        """What reaches the actuators, and the safety layer's report (batched)."""
        scaled = a * self._action_scale
        if self.mode == "direct":
            # IK·twist per sub-env: (n, 1) columns against (B,) rows (long inner loops).
            ik = self._ik_cols
            vx, vy, w = scaled.T
            return np.ascontiguousarray((ik[0] * vx + ik[1] * vy + ik[2] * w).T), None
        layer = self.safety_layer
        assert layer is not None
        flat = self._flat(None)
        if self.mode == "safe":
            c, s = self._cos, self._sin
            vx, vy = self._flat_vel.take(flat, axis=0).T
            ff_t = np.empty((3, len(flat)))  # the feed-forward twists, (3, B); ff is (B, 3)
            np.add(c * vx, s * vy, out=ff_t[0])
            np.add(-s * vx, c * vy, out=ff_t[1])
            self._flat_rate.take(flat, out=ff_t[2])
            ff = ff_t.T
            if layer.strategy == "sns":
                return self._certify_each(skip, lambda i: layer.certify(scaled[i], ff[i]))
            # The layer's own robot and priority, as the single env's layer.certify uses them
            # (a layer replaced with set_attr may differ from the config's).
            q = layer.twist_contributions_batch(scaled, ff)
            return self._certify_batch(layer.task_names, q)
        contributions = controller_contributions(
            self._measured,
            self._flat_pos[flat],
            self._flat_vel[flat],
            self._flat_heading[flat],
            self._flat_rate[flat],
            self.model_robot,
            self.controller.gains,
            self._position_first,
            (self._cos, self._sin),
        )
        residual = a * self._residual_scale
        q_res = np.matmul(self._ik_model, residual[:, :, None])[:, :, 0]
        q = np.concatenate([contributions, q_res[:, None, :]], axis=1)
        names = (*self.controller.task_names, "residual")
        if layer.strategy == "sns":
            return self._certify_each(
                skip,
                lambda i: layer.certify_contributions(names, q[i], self._residual_tasks(i, a[i])),
            )
        return self._certify_batch(names, q)

    def _residual_tasks(self, i: int, action: FloatArray) -> list[Task]:
        """The residual env's five SNS tasks of sub-env ``i`` (as the single env builds them)."""
        k = int(self._step_count[i])
        m = self._measured[i]
        ref = ReferenceSample(
            0.0,
            self._ref_pos[i, k],
            self._ref_vel[i, k],
            float(self._ref_heading[i, k]),
            float(self._ref_rate[i, k]),
        )
        pose = (float(m[0]), float(m[1]), float(m[2]))
        tasks = list(self.controller.tasks(pose, ref))
        r = self.model_robot
        residual = np.asarray(action) * self._residual_scale
        tasks.append(Task(r.J, residual, "residual", r.IK))
        return tasks

    def _certify_batch(
        self, names: tuple[str, ...], q: FloatArray
    ) -> tuple[FloatArray, dict[str, Any]]:
        layer = self.safety_layer
        assert layer is not None
        limit = layer.robot.wheel_speed_limit_rad_s  # the layer's, as layer.certify uses it
        check_finite(q, "qdots")  # saturate_batch's check
        rows, tasks = q.shape[0], q.shape[1]
        qdot, scales = np.empty((rows, self._n)), np.empty((rows, tasks))
        correction, intervened = np.empty(rows), np.empty(rows, dtype=bool)
        certify_compiled(
            np.ascontiguousarray(q), limit, COMPILED_STRATEGIES[layer.strategy],
            sys.version_info >= (3, 12), qdot, scales, correction, intervened,
            np.empty((rows, self._n)),
        )  # fmt: skip
        return qdot, self._safety_info(names, scales, correction, intervened)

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
        task_names = np.empty(self.num_envs, dtype=object)
        task_names.fill(names)
        return {
            "task_names": task_names,
            "scales": scales,
            "intervened": intervened,
            "correction": correction,
        }

    def _reward_terms(
        self,
        e_pos: FloatArray,
        e_head: FloatArray,
        wheel_cmd: FloatArray,
        a: FloatArray,
        prev: FloatArray,
    ) -> dict[str, FloatArray]:
        """The single env's named reward terms (see its docstring), batched."""
        w = self.config.reward_weights
        limit = self._limit
        if self.num_envs < SCALAR_BELOW:  # the single env's formulas, sub-env by sub-env
            terms: list[tuple[float, float, float, float]] = []
            for ep, eh, cmd, (a0, a1, a2), (p0, p1, p2) in zip(
                e_pos.tolist(),
                e_head.tolist(),
                wheel_cmd.tolist(),
                a.tolist(),
                prev.tolist(),
                strict=True,
            ):
                excess = max(0.0, max(map(abs, cmd)) - limit) / limit
                d0, d1, d2 = a0 - p0, a1 - p1, a2 - p2
                da2 = d0 * d0 + d1 * d1 + d2 * d2
                terms.append(
                    (
                        w.position * (1.0 - math.tanh(ep / POSITION_REWARD_SCALE_M)),
                        w.heading * (1.0 - math.tanh(abs(eh) / HEADING_REWARD_SCALE_RAD)),
                        -w.clip * excess,
                        -w.command_rate * da2 / 3.0,
                    )
                )
            cols = np.array(terms, dtype=np.float64).reshape(len(terms), 4).T
            return {
                "position": cols[0].copy(),
                "heading": cols[1].copy(),
                "clip": cols[2].copy(),
                "command_rate": cols[3].copy(),
            }
        mag = np.abs(wheel_cmd)
        peak = mag[:, 0]
        for j in range(1, mag.shape[1]):  # max over the wheels, cheaper than .max(axis=1)
            peak = np.maximum(peak, mag[:, j])
        excess = np.maximum(0.0, peak - limit) / limit
        d = a - prev
        sq = d * d
        da2 = sq[:, 0] + sq[:, 1] + sq[:, 2]
        n = self.num_envs
        scaled = [e_pos / POSITION_REWARD_SCALE_M, np.abs(e_head) / HEADING_REWARD_SCALE_RAD]
        th = tanh_array(np.concatenate(scaled))
        return {
            "position": w.position * (1.0 - th[:n]),
            "heading": w.heading * (1.0 - th[n:]),
            "clip": -w.clip * excess,
            "command_rate": -w.command_rate * da2 / 3.0,
        }

    def _put(self, info: dict[str, Any], key: str, value: Any, mask: BoolArray | None) -> None:
        """Add a batched value and its ``_key`` mask; masked-out rows are zero (or None)."""
        if mask is None:
            info[key] = np.asarray(value)
            info["_" + key] = self._all_true.copy()
            return
        arr = np.array(value)
        if mask is self._all_true:  # nothing to zero
            info[key] = arr
            info["_" + key] = mask.copy()
            return
        if arr.dtype == object:
            arr[~mask] = None
        else:
            arr[~mask] = 0
        info[key] = arr
        info["_" + key] = mask.copy()

    def _put_dict(
        self, info: dict[str, Any], key: str, values: dict[str, Any], mask: BoolArray | None
    ) -> None:
        sub: dict[str, Any] = {}
        for name, value in values.items():
            self._put(sub, name, value, mask)
        info[key] = sub
        info["_" + key] = (self._all_true if mask is None else mask).copy()


class OmniTrackSafeVectorEnv(OmniTrackVectorEnv):
    """``OmniTrackSafe-v0`` batched: the safety layer, batched, between actions and wheels.

    The twist-task split of :class:`~omni_gym.control.safety.SafetyLayer` and the saturation
    (:func:`~omni_gym.control.safety_kernels.certify_compiled` for ``clip``/``uniform``/
    ``paper``/``margin``; ``sns`` runs the single layer per sub-env) act on all sub-envs at
    once. See :class:`OmniTrackVectorEnv` for autoreset, seeding and info.
    """

    mode: Mode = "safe"


class OmniTrackResidualVectorEnv(OmniTrackVectorEnv):
    """``OmniTrackResidual-v0`` batched: the classical controller's tasks and the residual.

    The controller's four contributions (eqs. 30-33 or 36-39, :func:`controller_contributions`)
    are computed for all sub-envs at once; the residual is the lowest-priority fifth task. See
    :class:`OmniTrackVectorEnv` for autoreset, seeding and info.
    """

    mode: Mode = "residual"


__all__ = [
    "OmniTrackResidualVectorEnv",
    "OmniTrackSafeVectorEnv",
    "OmniTrackVectorEnv",
    "controller_contributions",
    "wrap_angles",
]
