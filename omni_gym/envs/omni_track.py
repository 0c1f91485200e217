"""The ``OmniTrack`` Gymnasium environments of one robot: a :class:`~.core.TrackingCore` of one.

The env owns the generator (``np_random``), checks the action, ends episodes (no autoreset)
and reports a scalar ``info``; the core computes the step as the vector env's does.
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

    The paper's three-wheel Volksbot omni by default (ρ = 0.05 m, wheels at 0°, 120°, 240°,
    q̇_max = 8.7 rad/s), or ``robot="omni4"``, ``"mecanum4"`` or a layout mapping
    (:mod:`omni_gym.model.catalog`), in pymunk (:mod:`omni_gym.sim`): PI wheel-speed loops with
    torque limits, friction-bounded traction, walls. Every motor clips its commanded speed to
    ``±q̇_max``: that saturation is what the benchmark is about.

    ## Action Space

    ``Box(-1, 1, (3,), float32)``: a body-frame twist ``(v_x, v_y, ω)`` scaled by
    ``max_linear_speed_m_s`` (default 1.5 m/s) and ``max_angular_speed_rad_s`` (default 2π
    rad/s), about three times what the wheels deliver (≈ 0.5 m/s, ≈ 2.2 rad/s). It reaches the
    wheels as ``IK·twist`` (the pseudo-inverse of ``J``; the actuators clip each wheel) on
    ``OmniTrack-v0``, through the safety layer on ``OmniTrackSafe-v0``
    (:class:`OmniTrackSafeEnv`), as a residual task on ``OmniTrackResidual-v0``
    (:class:`OmniTrackResidualEnv`). NaN or infinite components raise ``ValueError``; finite
    out-of-range actions are clipped and flagged in ``info["action_clipped"]``.

    ## Observation Space

    ``Box(-10, 10, (11 + 3L + n,), float32)`` with ``L = len(lookahead_steps)`` (default 3) and
    ``n`` wheels, 23 by default; from the *measured* pose (sensor noise included), in the body
    frame, each component clipped to ±10 (never reached before termination):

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

    ## Rewards

    The sum of the terms in ``info["reward_terms"]`` (default weights ``(1.0, 0.5, 1.0, 0.05)``):

    - ``position``: ``w_p (1 − tanh(‖e_r‖ / 0.5 m))`` with the true position error,
    - ``heading``: ``w_h (1 − tanh(|e_φ| / 0.5 rad))``,
    - ``clip``: ``−w_c max_i(|q̇_cmd,i| − q̇_max)⁺ / q̇_max``, the actuator's clipping,
    - ``command_rate``: ``−w_r ‖a_t − a_{t−1}‖² / 3``.

    Tracking earns up to 1.5 a step, which termination forfeits; only ``clip`` is unbounded below
    (full-scale actions cost 5.3 to 6.6 a step on ``OmniTrack-v0``), and is 0 behind the safety
    layer. The leaderboard ranks by the metrics, not by the return.

    ## Starting State

    At rest, ``initial_position_offset_m`` from the reference's ``t = 0`` point (uniform
    direction) with a heading error from ``initial_heading_offset_rad`` (random sign), or at
    ``options["initial_pose"]``; a start inside a wall is drawn again, and a range where none
    fits raises ``ValueError``. A failed ``reset`` changes nothing, the generator included.

    ## Episode End

    Terminated when the true position error exceeds ``max_position_error_m`` (2.5 m);
    truncated after ``episode_steps`` (400 steps of 0.05 s = 20 s).

    ## Info

    Every step: ``t`` (s), ``e_pos`` (m), ``e_heading`` (rad), ``wheel_cmd`` (what reached the
    actuators, rad/s), ``wheel_applied`` (after the actuator's clip), ``wheel_measured``,
    ``wheel_slip`` (m/s per wheel: the rim speed ahead of the floor along the wheel's
    constrained direction; zero while it rolls), ``torque_saturated`` (the share of the
    period's wheel-substeps at ``±τ_max``), ``clipped`` (the actuator clipped),
    ``wall_contact``, ``cost`` (1.0 if clipped or touching a wall, else 0.0),
    ``action_clipped``, ``reward_terms``, and behind the safety layer ``safety`` (``scales``
    per task, ``task_names``, ``intervened``, ``correction`` = ``‖q̇_cert − q̇_raw‖∞`` in rad/s;
    with ``wheel_accel_limit_rad_s2`` also ``bounds``, the box ``(lo, hi)`` the command was
    certified against, which holds ``wheel_cmd``). ``reset`` gives ``t``, ``e_pos``,
    ``e_heading``.

    ## Arguments

    ``render_mode`` (``None``, ``"rgb_array"`` or ``"human"``) and every field of
    :class:`omni_gym.envs.config.EnvConfig` as a keyword; an unknown one raises ``ValueError``
    listing the valid ones.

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
        """Certify every later action by ``layer`` (see ``TrackingCore.install_safety_layer``)."""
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
                (updating the configured ones for the configured trajectory; another starts
                from its defaults), ``initial_pose`` ``(x, y, φ)``, or the ranges
                ``initial_position_offset_m`` and ``initial_heading_offset_rad``. Unknown keys
                raise ``ValueError``.
        """
        core = self.core
        plan = core.plan(reset_options(options))
        # A failed reset changes nothing: draw_episodes rewinds its generator; a new one is dropped.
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
        e_pos, e_heading = float(core.e_pos[0]), float(core.e_heading[0])
        self._last_info = {"t": 0.0, "e_pos": e_pos, "e_heading": e_heading}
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

        ``"physics"`` is the physics' pickle (bytes: equal exactly when the physical states
        are); ``"step_count"`` the episode's steps.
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

        Call it on the unwrapped env; a fresh env from ``gym.make`` needs one ``reset()``
        through its wrappers first (``OrderEnforcing`` refuses a ``step`` before it).

        Raises:
            ValueError: If the snapshot comes from an env with another configuration, mode or
                safety layer (e.g. taken before a :class:`~omni_gym.envs.wrappers.SafetyWrapper`
                was installed), has an entry no snapshot of this env has, or one out of range
                (a step count outside the episode, NaN or inf; naming it); nothing is changed
                then.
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
        live = snapshot["started"] and not snapshot["done"]  # the core checks all its entries
        self.core.load_episode_state(dict(snapshot), (*keys, "step_count"), live)
        self._started, self._done = snapshot["started"], snapshot["done"]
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

    The twist is split into the reference feed-forward and the policy's correction of each
    quantity, ordered by ``priority`` and saturated by ``strategy`` (default ``paper``): no wheel
    is commanded past ``q̇_max``, and a lower-priority task never takes capacity from a higher
    one. Spaces, reward and info: :class:`OmniTrackEnv`.
    """

    _MODE: ClassVar[Mode] = "safe"


class OmniTrackResidualEnv(OmniTrackEnv):
    """``OmniTrack`` where the action is a residual on top of the classical controller.

    The controller's four tasks (eqs. 30-33 or 36-39) keep their priorities; the action, scaled
    by ``residual_linear_speed_m_s`` / ``residual_angular_speed_rad_s``, is the lowest-priority
    fifth task, so a zero action reproduces the classical controller and no residual can corrupt
    it; it gets the wheel capacity the higher tasks leave. With ``strategy="sns"`` on a
    three-wheel robot SNS drops it (scale 0) while the position and heading tasks (rank 3
    together) are both executed; when a higher level is dropped, it solves the residual in the
    least-squares sense in the freedom left (:mod:`omni_gym.control.sns`). Spaces, reward and
    info: :class:`OmniTrackEnv`.
    """

    _MODE: ClassVar[Mode] = "residual"


def _layer_key(layer: SafetyLayer | None) -> tuple[Any, ...] | None:
    """What identifies a safety layer's behaviour: robot, priority, strategy."""
    if layer is None:
        return None
    return (layer.robot, layer.priority, layer.strategy)
