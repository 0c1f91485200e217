"""The ``OmniTrack`` family of Gymnasium environments (single robot): a batch of one.

:class:`OmniTrackEnv` is the Gymnasium ``Env`` adapter of a
:class:`~omni_gym.envs.core.TrackingCore` of one robot: it owns the generator (``np_random``),
checks the action, ends episodes (no autoreset) and reports a scalar ``info``; the core computes
the step as the vector env's does.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from omni_gym.control.safety import SafetyLayer
from omni_gym.control.trajectories import Trajectory
from omni_gym.delegation import Delegated
from omni_gym.envs.config import EnvConfig
from omni_gym.envs.core import TrackingCore
from omni_gym.envs.episode_start import reset_options
from omni_gym.envs.spec import (
    HEADING_REWARD_SCALE_RAD,
    OBS_BOUND,
    POSITION_REWARD_SCALE_M,
    POSITION_SCALE_M,
    REWARD_TERMS,
    Mode,
    action_scales,
    env_spaces,
)
from omni_gym.envs.step_math import (
    S_CLIP,
    S_E_HEADING,
    S_E_POS,
    S_HEADING,
    S_POSITION,
    S_RATE,
    S_REWARD,
)
from omni_gym.envs.views import CoreAttributes
from omni_gym.sim.physics import OmniPhysics
from omni_gym.types import FloatArray, ObsArray
from omni_gym.validation import finite_vector

__all__ = [
    "HEADING_REWARD_SCALE_RAD",
    "OBS_BOUND",
    "POSITION_REWARD_SCALE_M",
    "POSITION_SCALE_M",
    "Mode",
    "OmniTrackEnv",
    "OmniTrackResidualEnv",
    "OmniTrackSafeEnv",
    "action_scales",
    "env_spaces",
]

#: The one robot of the single env's core.
_ONLY = np.zeros(1, dtype=np.int64)
#: The reward terms' names, in the order of the sensed rows ``S_POSITION`` … ``S_RATE`` (a
#: dict display of them costs a third of ``dict(zip(...))`` in every step).
_POSITION, _HEADING, _CLIP, _RATE = REWARD_TERMS


class OmniTrackEnv(CoreAttributes, gym.Env[ObsArray, ObsArray]):
    """An omni-directional robot tracks a position-and-heading reference under wheel saturation.

    By default the robot is the paper's three-wheel Volksbot omni (ρ = 0.05 m, wheels at 0°,
    120°, 240°, q̇_max = 8.7 rad/s); ``robot="omni4"`` (four omni wheels, X layout),
    ``robot="mecanum4"`` (four mecanum wheels on a box chassis) or a layout mapping choose
    another (:mod:`omni_gym.model.catalog`). It is simulated in pymunk (:mod:`omni_gym.sim`):
    chassis dynamics, PI wheel-speed loops with torque limits, wheel-floor traction bounded by
    friction, arena walls. Every motor clips its commanded speed to ``±q̇_max``: that saturation
    is what the benchmark is about.

    ## Action Space

    ``Box(-1, 1, (3,), float32)``: a body-frame twist ``(v_x, v_y, ω)`` scaled by
    ``max_linear_speed_m_s`` (default 1.5 m/s) and ``max_angular_speed_rad_s`` (default 2π
    rad/s), about three times what the wheels can deliver (≈ 0.5 m/s, ≈ 2.2 rad/s), so that
    saturation is real. What reaches the wheels depends on the id:

    - ``OmniTrack-v0``: ``IK·twist`` (the pseudo-inverse of ``J``); the actuators clip each
      wheel.
    - ``OmniTrackSafe-v0``: the safety layer (:mod:`omni_gym.control.safety`), tasks by
      priority through the strategy.
    - ``OmniTrackResidual-v0``: the classical controller's four tasks first, the action as a
      residual twist (scaled by ``residual_*``) at the lowest priority.

    NaN or infinite components raise ``ValueError``; finite out-of-range actions are clipped to
    the box and flagged in ``info["action_clipped"]``.

    ## Observation Space

    ``Box(-10, 10, (11 + 3L + n,), float32)`` with ``L = len(lookahead_steps)`` (default 3) and
    ``n`` wheels (3 for the default robot), 23 by default. Everything is computed from the
    *measured* pose (sensor noise included) and expressed in the body frame:

    | index | meaning | unit / normalisation |
    |---|---|---|
    | 0-1 | position error ``R(φ)ᵀ(r_d − r)`` | m / 1 m |
    | 2 | heading error ``φ_d − φ`` wrapped to [−π, π) | rad / π |
    | 3-4 | reference velocity ``R(φ)ᵀ ṙ_d`` | m/s / ``max_linear_speed_m_s`` |
    | 5 | reference heading rate ``φ̇_d`` | rad/s / ``max_angular_speed_rad_s`` |
    | 6 … 5+3L | per look-ahead k: ``R(φ)ᵀ(r_d(t+kΔt) − r)``, ``φ_d(t+kΔt) − φ`` | m, rad / π |
    | next n | measured wheel speeds | rad/s / q̇_max |
    | next 3 | previous action | as the action |
    | last 2 | ``cos φ``, ``sin φ`` of the measured heading | – |

    Components are clipped to ±10 (never reached before termination).

    ## Rewards

    The reward is the sum of the named terms in ``info["reward_terms"]``:

    - ``position``: ``w_p (1 − tanh(‖e_r‖ / 0.5 m))`` with the true position error,
    - ``heading``: ``w_h (1 − tanh(|e_φ| / 0.5 rad))``,
    - ``clip``: ``−w_c max_i(|q̇_cmd,i| − q̇_max)⁺ / q̇_max``, the actuator's clipping,
    - ``command_rate``: ``−w_r ‖a_t − a_{t−1}‖² / 3``.

    Default weights ``(1.0, 0.5, 1.0, 0.05)``; staying on the reference earns up to 1.5 a step,
    which termination forfeits. Only the ``clip`` term is unbounded below (on ``OmniTrack-v0``,
    full-scale actions cost 5.3 to 6.6 a step, uniformly random ones about 2.7 on average): a
    policy that clips that hard could gain by terminating early, one that stops clipping cannot.
    Behind the safety layer (``OmniTrackSafe-v0``, ``OmniTrackResidual-v0``) the ``clip`` term
    is always 0. The leaderboard ranks by the metrics, not by the return.

    ## Starting State

    The reference starts at ``t = 0``; the robot starts at rest at a distance drawn from
    ``initial_position_offset_m`` (uniform direction) and a heading error drawn from
    ``initial_heading_offset_rad`` (random sign), or at ``options["initial_pose"]``. A drawn
    start that would put the chassis into a wall is drawn again, so the start is uniform over
    the offsets that fit; a range with none that fits raises ``ValueError`` at ``reset``. A
    failed ``reset`` changes nothing, the generator included.

    ## Episode End

    Terminated when the true position error exceeds ``max_position_error_m`` (2.5 m);
    truncated after ``episode_steps`` (400 steps of 0.05 s = 20 s).

    ## Info

    Every step: ``t`` (s), ``e_pos`` (m), ``e_heading`` (rad), ``wheel_cmd`` (what reached the
    actuators, rad/s), ``wheel_applied`` (after the actuator's clip), ``wheel_measured``,
    ``wheel_slip`` (m/s per wheel: the rim speed ahead of the floor at the contact, along the
    wheel's constrained direction; zero while a wheel rolls), ``torque_saturated`` (the share
    of wheel-substeps of the period with the motor at ``±τ_max``, in ``[0, 1]``),
    ``clipped`` (the actuator clipped), ``wall_contact``, ``cost`` (1.0 when the actuator
    clipped or the robot touched a wall, else 0.0), ``action_clipped``, ``reward_terms``, and
    behind the safety layer ``safety`` (``scales`` per task, ``task_names``, ``intervened``,
    ``correction`` = ``‖q̇_cert − q̇_raw‖∞`` in rad/s; with ``wheel_accel_limit_rad_s2`` also
    ``bounds``, the box ``(lo, hi)`` the command was certified against, which holds
    ``wheel_cmd``).

    ## Arguments

    Every field of :class:`omni_gym.envs.config.EnvConfig` is a keyword argument (robot,
    trajectory, priority, strategy, gains, episode length, initial offset, sensor noise, model
    mismatch, physics parameters, ...); an unknown one raises ``ValueError`` listing the valid
    ones.
    ``render_mode`` is ``None``, ``"rgb_array"`` or ``"human"``.

    ## Version History

    - v0: initial release.

    Example:
        >>> import gymnasium as gym
        >>> import omni_gym  # noqa: F401
        >>> env = gym.make("OmniTrack-v0")
        >>> obs, info = env.reset(seed=0)
        >>> obs.shape
        (23,)
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}  # noqa: RUF012
    #: The mode a new env is built in (read it as :attr:`mode`, which its core holds).
    _MODE: ClassVar[Mode] = "direct"

    def __init__(self, render_mode: str | None = None, **options: Any) -> None:
        self._set_render_mode(render_mode)
        config = EnvConfig.from_kwargs(**options)
        self.core = core = TrackingCore(config, self._MODE, 1)
        self.observation_space, self.action_space = core.observation_space, core.action_space
        self._configured_trajectory = config.make_trajectory()
        self._started = False
        self._done = False
        self._last_info: dict[str, Any] = {}

    # ------------------------------------------------------------------ configuration hooks
    def install_safety_layer(self, layer: SafetyLayer) -> None:
        """Certify every later action by ``layer`` (see :class:`.wrappers.SafetyWrapper`).

        Raises:
            ValueError: As :meth:`TrackingCore.install_safety_layer
                <omni_gym.envs.core.TrackingCore.install_safety_layer>`.
        """
        self.core.install_safety_layer(layer)

    safety_layer = Delegated[SafetyLayer | None]("core", "The installed safety layer, if any.")

    @property
    def trajectory(self) -> Trajectory:
        """The current reference trajectory (before the first reset: the configured one)."""
        current = self.core.trajectories[0]
        return self._configured_trajectory if current is None else current

    @property
    def physics(self) -> OmniPhysics:
        """The robot's simulation (pose, velocities, wheel speeds, actuator flags, snapshots)."""
        return OmniPhysics.view(self.core.physics)

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsArray, dict[str, Any]]:
        """Start an episode.

        Args:
            seed: Seeds the env's ``np_random`` (initial offset, sensor noise, random curves).
            options: For this episode only: ``trajectory`` (a name) and ``trajectory_kwargs``
                (which update the configured kwargs of the configured trajectory; another
                trajectory starts from its defaults), ``initial_pose`` ``(x, y, φ)``, or the
                ranges ``initial_position_offset_m`` and ``initial_heading_offset_rad``.
                Unknown keys raise ``ValueError``.
        """
        core = self.core
        plan = core.plan(reset_options(options))
        # A failed reset leaves the env as it was: draw_episodes rewinds the generator it drew
        # from, and a seed's new generator is dropped here.
        saved_rng, saved_seed = self._np_random, self._np_random_seed
        try:
            super().reset(seed=seed)
            episodes = core.draw_episodes(_ONLY, plan, {0: self.np_random})
        except Exception:
            self._np_random, self._np_random_seed = saved_rng, saved_seed
            raise
        core.start_episodes(_ONLY, episodes)
        obs = core.observe_started(_ONLY, (self.np_random,))[0]
        self._started = True
        self._done = False
        self._last_info = {
            "t": 0.0,
            "e_pos": float(core.e_pos[0]),
            "e_heading": float(core.e_heading[0]),
        }
        if self._renderer is not None:
            self._renderer.reset()
        if self.render_mode == "human":
            self.render()
        return obs, dict(self._last_info)

    def step(self, action: ObsArray) -> tuple[ObsArray, float, bool, bool, dict[str, Any]]:
        """Advance one control period (``control_period_s``, default 0.05 s)."""
        if self._done or not self._started:
            if not self._started:
                raise RuntimeError("call reset() before step()")
            raise RuntimeError("the episode has ended (terminated or truncated); call reset()")
        a, action_clipped = self._check_action(action)
        core = self.core
        cmd, safety = core.wheel_command(a)
        prev = core.advance(cmd, a, None)
        out = core.sense(cmd, a, prev, (self.np_random,) if core.sensor_noise else ())
        # The robot's column of sensed values and item()s as Python floats and bools, at once.
        col = out.rows.ravel().tolist()
        k = core.steps_of(0)
        terminated: bool = out.terminated.item()
        truncated = k >= core.config.episode_steps and not terminated
        self._done = terminated or truncated
        clipped: bool = out.clipped.item()
        wall: bool = out.wall_contact.item()
        info: dict[str, Any] = {
            "t": k * core.dt,
            "e_pos": col[S_E_POS],
            "e_heading": col[S_E_HEADING],
            "wheel_cmd": cmd[0],
            "wheel_applied": out.applied[0],
            "wheel_measured": out.measured_wheels[0],
            "wheel_slip": out.slip[0],
            "torque_saturated": out.torque_saturated.item(),
            "clipped": clipped,
            "wall_contact": wall,
            "cost": 1.0 if (clipped or wall) else 0.0,
            "action_clipped": action_clipped,
            "reward_terms": {
                _POSITION: col[S_POSITION],
                _HEADING: col[S_HEADING],
                _CLIP: col[S_CLIP],
                _RATE: col[S_RATE],
            },
        }
        if safety is not None:
            info["safety"] = {
                "task_names": safety["task_names"],
                "scales": safety["scales"][0],
                "intervened": safety["intervened"].item(),
                "correction": safety["correction"].item(),
            }
            if "bounds" in safety:  # (2, n): lo, hi = info["safety"]["bounds"]
                info["safety"]["bounds"] = safety["bounds"][0]
        self._last_info = info
        if self.render_mode == "human":
            self.render()
        return out.obs[0], col[S_REWARD], terminated, truncated, info

    def render(self) -> NDArray[np.uint8] | None:
        """Draw the arena, reference, robot and telemetry (see :mod:`omni_gym.envs.render`)."""
        return self._frame()

    def close(self) -> None:
        """Release the renderer."""
        self.close_extras()

    def scene(self) -> dict[str, Any]:
        """What a renderer draws, in SI units (no pixels here).

        Keys: ``pose`` (true x, y, φ), ``ref_pose`` (x, y, φ_d now), ``ref_path`` (K×2, the
        whole episode's reference positions), ``wheel_positions``, ``wheel_directions`` (drive
        ``d_i``) and ``roller_directions`` (free ``e_i``; n×2, body frame), ``wheel_radii`` (n,
        m), ``wheel_measured`` and ``wheel_cmd`` (n, rad/s; ``wheel_cmd`` is None before the
        first step), ``wheel_limit`` (rad/s), ``chassis_radius_m``, ``chassis_box_m`` (half-length
        and half-width, None for a circle), ``arena_half_size_m``, ``t`` (s),
        ``e_pos`` (m), ``e_heading`` (rad), ``clipped``, ``mode``, ``step``.
        """
        return self.core.scene(0, self.mode)

    # ------------------------------------------------------------------ snapshot / pickle
    def snapshot(self) -> dict[str, Any]:
        """Full state of the episode (physics, reference, RNG, counters).

        ``snapshot()["physics"]`` is the physics' pickle (bytes, so two snapshots compare
        equal exactly when the physical states do); ``"step_count"`` the episode's steps.
        """
        return {
            **self.core.episode_state(),
            "step_count": int(self.core.step_count[0]),
            "started": self._started,
            "done": self._done,
            "last_info": copy.deepcopy(self._last_info),
            "rng": copy.deepcopy(self.np_random.bit_generator.state),
            "mode": self.mode,
            "safety": copy.deepcopy(self.safety_layer),
            "config": self.config,
        }

    def restore(self, snapshot: dict[str, Any]) -> None:
        """Return to a state from :meth:`snapshot`; the continuation is bit-identical.

        Call it on the unwrapped env. A fresh env from ``gym.make`` needs one ``reset()``
        through its wrappers first: gymnasium's ``OrderEnforcing`` wrapper refuses a ``step``
        before the first ``reset``, and a restore does not pass through it.

        Raises:
            ValueError: If the snapshot comes from an env with another configuration, mode or
                safety layer (e.g. taken before a :class:`~omni_gym.envs.wrappers.SafetyWrapper` was
                installed), or has an entry that no snapshot of this env has (naming it); every
                entry is checked, and the generator's state tried on a scratch generator,
                before anything changes, so nothing is changed then.
        """
        keys = ("physics", "config", "mode", "safety", "started", "done", "last_info", "rng")
        if not isinstance(snapshot, Mapping) or any(key not in snapshot for key in keys):
            raise ValueError("snapshot must be a dict returned by snapshot()")
        if snapshot.get("config") != self.config:
            raise ValueError("snapshot was taken in an env with another configuration")
        theirs, ours = _layer_key(snapshot["safety"]), _layer_key(self.safety_layer)
        if snapshot["mode"] != self.mode or theirs != ours:
            raise ValueError(
                f"snapshot was taken in mode {snapshot['mode']!r} with safety layer {theirs}, "
                f"this env is in mode {self.mode!r} with {ours}"
            )
        for key, kind in (("started", bool), ("done", bool), ("last_info", dict)):
            if not isinstance(snapshot[key], kind):
                raise ValueError(
                    f"snapshot entry {key!r} must be a {kind.__name__}, got {snapshot[key]!r}"
                )
        last_info = copy.deepcopy(snapshot["last_info"])
        generator = self.np_random.bit_generator
        scratch = copy.deepcopy(generator)
        try:
            scratch.state = copy.deepcopy(snapshot["rng"])
        except (TypeError, ValueError, KeyError, OverflowError) as err:
            raise ValueError(
                f"snapshot entry 'rng' is not a state of a {type(generator).__name__} "
                f"generator ({err!s}), got {snapshot['rng']!r}"
            ) from None
        self.core.load_episode_state(dict(snapshot))  # checks all its entries first
        self._started = snapshot["started"]
        self._done = snapshot["done"]
        self._last_info = last_info
        generator.state = scratch.state

    # ------------------------------------------------------------------ internals
    def _check_action(self, action: Any) -> tuple[FloatArray, bool]:
        """The action as a (1, 3) batch in the box, and whether it had to be clipped."""
        values = finite_vector(action, 3, "action")
        a0, a1, a2 = values
        clipped = abs(a0) > 1.0 or abs(a1) > 1.0 or abs(a2) > 1.0
        if clipped:
            values = [min(1.0, max(-1.0, v)) for v in values]
        out = np.empty((1, 3))  # three item writes cost less than np.array of a nested list
        out[0, 0], out[0, 1], out[0, 2] = values
        return out, clipped


class OmniTrackSafeEnv(OmniTrackEnv):
    """``OmniTrack`` with the safety layer between the action and the wheels.

    The action twist is split into the reference feed-forward and the policy's correction of
    each quantity, ordered by ``priority`` and saturated by ``strategy`` (default ``paper``):
    no wheel is ever commanded past ``q̇_max``, and a lower-priority task never takes capacity
    from a higher one. See :class:`OmniTrackEnv` for spaces, reward and info.
    """

    _MODE: ClassVar[Mode] = "safe"


class OmniTrackResidualEnv(OmniTrackEnv):
    """``OmniTrack`` where the action is a residual on top of the classical controller.

    The controller's four tasks (eqs. 30-33 or 36-39) keep their priorities; the action,
    scaled by ``residual_linear_speed_m_s`` / ``residual_angular_speed_rad_s``, enters as the
    lowest-priority fifth task, so a zero action reproduces the classical controller and no
    residual can corrupt it. See :class:`OmniTrackEnv` for spaces, reward and info.

    With ``strategy="sns"`` on a three-wheel robot the position and heading tasks together have
    rank 3, so while both are executed SNS drops the fifth task (scale 0); when a higher level
    is dropped, the residual is solved in the least-squares sense in the freedom left
    (:mod:`omni_gym.control.sns`). The scaling strategies give it what wheel capacity the higher
    tasks leave.
    """

    _MODE: ClassVar[Mode] = "residual"


def _layer_key(layer: SafetyLayer | None) -> tuple[Any, ...] | None:
    """What identifies a safety layer's behaviour: robot, priority, strategy."""
    if layer is None:
        return None
    return (layer.robot, layer.priority, layer.strategy)
