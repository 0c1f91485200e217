"""The ``OmniTrack`` family of Gymnasium environments (single robot)."""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from omni_gym.control.controller import TrackingController
from omni_gym.control.safety import SafetyLayer, SafetyReport
from omni_gym.control.saturation import Task
from omni_gym.control.trajectories import Trajectory
from omni_gym.envs.config import EnvConfig, check_keys
from omni_gym.envs.episode_start import (
    draw_start_pose,
    episode_configs,
    given_start_pose,
    reset_options,
)
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.physics import OmniPhysics, PhysicsParams
from omni_gym.validation import finite_vector

FloatArray = NDArray[np.float64]
ObsArray = NDArray[np.float32]
Mode = Literal["direct", "safe", "residual"]

#: Normalisation of positions in the observation (m).
POSITION_SCALE_M = 1.0
#: Bound of every observation component after normalisation.
OBS_BOUND = 10.0
#: Length scale of the position reward term (m) and of the heading term (rad).
POSITION_REWARD_SCALE_M = 0.5
HEADING_REWARD_SCALE_RAD = 0.5
#: Reset options accepted by :meth:`OmniTrackEnv.reset`.
TWO_PI = 2.0 * math.pi


def _wrap(angle: float) -> float:
    return (angle + math.pi) % TWO_PI - math.pi


class OmniTrackEnv(gym.Env[ObsArray, ObsArray]):
    """A three-wheeled omni robot tracks a position-and-heading reference under wheel saturation.

    The robot is the paper's Volksbot omni (ρ = 0.05 m, wheels at 0°, 120°, 240°, q̇_max =
    8.7 rad/s) simulated in pymunk (:mod:`omni_gym.sim.physics`): chassis dynamics, PI wheel-speed
    loops with torque limits, wheel-floor traction bounded by friction, arena walls. Every motor
    clips its commanded speed to ``±q̇_max``: that saturation is what the benchmark is about.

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
    ``n = 3`` wheels, 23 by default. Everything is computed from the *measured* pose (sensor noise
    included) and expressed in the body frame:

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
    full-scale actions cost up to about 5 a step; random actions about 4): a policy that clips
    that hard could gain by terminating early, one that stops clipping cannot. Behind the safety
    layer (``OmniTrackSafe-v0``, ``OmniTrackResidual-v0``) the ``clip`` term is always 0. The
    leaderboard ranks by the metrics, not by the return.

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
    ``clipped`` (the actuator clipped), ``wall_contact``, ``cost`` (1.0 when the actuator
    clipped or the robot touched a wall, else 0.0), ``action_clipped``, ``reward_terms``, and
    behind the safety layer ``safety`` (``scales`` per task, ``task_names``, ``intervened``,
    ``correction`` = ``‖q̇_cert − q̇_raw‖∞`` in rad/s).

    ## Arguments

    Every field of :class:`omni_gym.envs.config.EnvConfig` is a keyword argument (trajectory,
    priority, strategy, gains, episode length, initial offset, sensor noise, model mismatch,
    physics parameters, ...); an unknown one raises ``ValueError`` listing the valid ones.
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
    mode: Mode = "direct"

    def __init__(self, render_mode: str | None = None, **options: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"unknown render_mode {render_mode!r}; valid: {self.metadata['render_modes']}"
            )
        self.render_mode = render_mode
        self.config = EnvConfig.from_kwargs(**options)
        cfg = self.config
        self.true_robot: OmniRobot = cfg.true_robot()
        self.model_robot: OmniRobot = cfg.model_robot()
        self.physics_params = _physics_params(cfg)
        self.physics = OmniPhysics(self.true_robot, self.physics_params)
        self.dt = self.physics_params.control_period_s
        n = self.true_robot.n_wheels
        self._n = n
        self._limit = self.true_robot.wheel_speed_limit_rad_s
        self._lookahead = cfg.lookahead_steps
        self._max_look = max(self._lookahead)
        self.observation_space, self.action_space = env_spaces(cfg, n)
        self._action_scale, self._residual_scale = action_scales(cfg)
        self._ik_model = self.model_robot.IK
        self.controller = TrackingController(
            self.model_robot, cfg.gains(), cfg.priority, cfg.strategy
        )
        self._safety: SafetyLayer | None = None
        if self.mode != "direct":
            self._safety = SafetyLayer(self.model_robot, cfg.priority, cfg.strategy)
        self._trajectory = cfg.make_trajectory()
        self._renderer: Any = None
        self._ref: dict[str, FloatArray] = {}
        self._ref_list: dict[str, list[Any]] = {}
        self._ik_rows = [tuple(row) for row in self._ik_model.tolist()]
        self._step_count = 0
        self._done = False
        self._prev_action: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._bias = (0.0, 0.0)
        self._measured = (0.0, 0.0, 0.0)
        self._last_info: dict[str, Any] = {}

    # ------------------------------------------------------------------ configuration hooks
    def install_safety_layer(self, layer: SafetyLayer) -> None:
        """Certify every later action by ``layer`` (see :class:`.wrappers.SafetyWrapper`)."""
        if layer.robot.n_wheels != self._n:
            raise ValueError("the safety layer's robot has a different number of wheels")
        self._safety = layer
        if self.mode == "direct":
            self.mode = "safe"

    @property
    def safety_layer(self) -> SafetyLayer | None:
        """The installed safety layer, if any."""
        return self._safety

    @property
    def trajectory(self) -> Any:
        """The current reference trajectory."""
        return self._trajectory

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsArray, dict[str, Any]]:
        """Start an episode.

        Args:
            seed: Seeds the env's ``np_random`` (initial offset, sensor noise, random curves).
            options: For this episode only: ``trajectory`` (a name) and ``trajectory_kwargs``,
                ``initial_pose`` ``(x, y, φ)``, or the ranges ``initial_position_offset_m`` and
                ``initial_heading_offset_rad``. Unknown keys raise ``ValueError``.
        """
        opts = reset_options(options)
        cfg = self.config
        cfg_t, cfg_p = episode_configs(cfg, opts)
        # Nothing changes until every draw and check has passed: a failed reset leaves the env
        # (generator included) as it was.
        saved_rng, saved_seed = self._np_random, self._np_random_seed
        saved_state = saved_rng.bit_generator.state if saved_rng is not None else None
        try:
            super().reset(seed=seed)
            rng = self.np_random
            curve_seed = int(rng.integers(0, 2**31 - 1))
            trajectory = cfg_t.make_trajectory(seed=curve_seed)
            ref = self._precompute_reference(trajectory)
            pose = self._initial_pose(opts, cfg_p, ref)
        except Exception:
            self._np_random, self._np_random_seed = saved_rng, saved_seed
            if saved_rng is not None and saved_state is not None:
                saved_rng.bit_generator.state = saved_state
            raise
        self._trajectory = trajectory
        self._ref = ref
        self._ref_list = {key: value.tolist() for key, value in ref.items()}
        self.physics.reset(pose)
        b = cfg.pose_noise_bias_m
        self._bias = (float(rng.uniform(-b, b)), float(rng.uniform(-b, b))) if b > 0 else (0.0, 0.0)
        self._step_count = 0
        self._done = False
        self._prev_action = (0.0, 0.0, 0.0)
        self._measured = self._measure()
        e_pos, e_head = self._true_errors()
        self._last_info = {"t": 0.0, "e_pos": e_pos, "e_heading": e_head}
        if self._renderer is not None:
            self._renderer.reset()
        if self.render_mode == "human":
            self.render()
        return self._observation(), dict(self._last_info)

    def step(self, action: ObsArray) -> tuple[ObsArray, float, bool, bool, dict[str, Any]]:
        """Advance one control period (``control_period_s``, default 0.05 s)."""
        if self._done or not self._ref:
            if not self._ref:
                raise RuntimeError("call reset() before step()")
            raise RuntimeError("the episode has ended (terminated or truncated); call reset()")
        a, action_clipped = self._check_action(action)
        wheel_cmd, report = self._wheel_command(a)
        phys = self.physics
        phys.step(wheel_cmd)
        self._step_count = k = self._step_count + 1
        self._measured = self._measure()
        e_pos, e_head = self._true_errors()
        measured = phys.wheel_speeds
        clipped = phys.last_clipped
        wall = phys.wall_contact
        terms = self._reward_terms(e_pos, e_head, wheel_cmd, a)
        reward = terms["position"] + terms["heading"] + terms["clip"] + terms["command_rate"]
        self._prev_action = a
        cfg = self.config
        terminated = e_pos > cfg.max_position_error_m
        truncated = k >= cfg.episode_steps and not terminated
        self._done = terminated or truncated
        info: dict[str, Any] = {
            "t": k * self.dt,
            "e_pos": e_pos,
            "e_heading": e_head,
            "wheel_cmd": wheel_cmd,
            "wheel_applied": phys.last_applied_cmd,
            "wheel_measured": measured,
            "clipped": clipped,
            "wall_contact": wall,
            "cost": 1.0 if (clipped or wall) else 0.0,
            "action_clipped": action_clipped,
            "reward_terms": terms,
        }
        if report is not None:
            info["safety"] = report.as_info()
        self._last_info = info
        if self.render_mode == "human":
            self.render()
        return self._observation(measured), reward, terminated, truncated, info

    def render(self) -> NDArray[np.uint8] | None:
        """Draw the arena, reference, robot and telemetry (see :mod:`omni_gym.envs.render`)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from omni_gym.envs.render import Renderer

            self._renderer = Renderer(self.render_mode, fps=self.metadata["render_fps"])
        frame: NDArray[np.uint8] | None = self._renderer.draw(self.scene())
        return frame

    def close(self) -> None:
        """Release the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def scene(self) -> dict[str, Any]:
        """What a renderer draws, in SI units (no pixels here).

        Keys: ``pose`` (true x, y, φ), ``ref_pose`` (x, y, φ_d now), ``ref_path`` (K×2, the
        whole episode's reference positions), ``wheel_positions`` (n×2, body frame),
        ``wheel_measured`` and ``wheel_cmd`` (n, rad/s; ``wheel_cmd`` is None before the first
        step), ``wheel_limit`` (rad/s), ``chassis_radius_m``, ``arena_half_size_m``, ``t`` (s),
        ``e_pos`` (m), ``e_heading`` (rad), ``clipped``, ``mode``, ``step``.
        """
        k = min(self._step_count, len(self._ref["pos"]) - 1) if self._ref else 0
        info = self._last_info
        return {
            "pose": self.physics.pose,
            "ref_pose": (
                (
                    float(self._ref["pos"][k, 0]),
                    float(self._ref["pos"][k, 1]),
                    float(self._ref["heading"][k]),
                )
                if self._ref
                else (0.0, 0.0, 0.0)
            ),
            "ref_path": self._ref["pos"][: self.config.episode_steps + 1]
            if self._ref
            else np.zeros((0, 2)),
            "wheel_positions": self.true_robot.wheel_positions,
            "wheel_measured": np.asarray(self.physics.wheel_speeds, dtype=np.float64),
            "wheel_cmd": info.get("wheel_cmd"),
            "wheel_limit": self._limit,
            "chassis_radius_m": self.physics_params.chassis_radius_m,
            "arena_half_size_m": self.physics_params.arena_half_size_m,
            "t": self._step_count * self.dt,
            "e_pos": info.get("e_pos", 0.0),
            "e_heading": info.get("e_heading", 0.0),
            "clipped": bool(info.get("clipped", False)),
            "mode": self.mode,
            "step": self._step_count,
        }

    # ------------------------------------------------------------------ snapshot / pickle
    def snapshot(self) -> dict[str, Any]:
        """Full state of the episode (physics, reference, RNG, counters)."""
        return copy.deepcopy(
            {
                "physics": self.physics.snapshot(),
                "ref": self._ref,
                "ref_list": self._ref_list,
                "trajectory": self._trajectory,
                "step_count": self._step_count,
                "done": self._done,
                "prev_action": self._prev_action,
                "bias": self._bias,
                "measured": self._measured,
                "last_info": self._last_info,
                "rng": self.np_random.bit_generator.state,
                "mode": self.mode,
                "safety": self._safety,
                "config": self.config,
            }
        )

    def restore(self, snapshot: dict[str, Any]) -> None:
        """Return to a state from :meth:`snapshot`; the continuation is bit-identical.

        Raises:
            ValueError: If the snapshot comes from an env with another configuration, mode or
                safety layer (e.g. taken before a :class:`~omni_gym.envs.wrappers.SafetyWrapper` was
                installed); nothing is changed then.
        """
        if not isinstance(snapshot, Mapping) or "physics" not in snapshot:
            raise ValueError("snapshot must be a dict returned by snapshot()")
        if snapshot.get("config") != self.config:
            raise ValueError("snapshot was taken in an env with another configuration")
        if snapshot["mode"] != self.mode or _layer_key(snapshot["safety"]) != _layer_key(
            self._safety
        ):
            raise ValueError(
                f"snapshot was taken in mode {snapshot['mode']!r} with safety layer "
                f"{_layer_key(snapshot['safety'])}, this env is in mode {self.mode!r} with "
                f"{_layer_key(self._safety)}"
            )
        s = copy.deepcopy(dict(snapshot))
        self.physics.restore(s["physics"])
        self._ref = s["ref"]
        self._ref_list = s["ref_list"]
        self._trajectory = s["trajectory"]
        self._step_count = s["step_count"]
        self._done = s["done"]
        self._prev_action = s["prev_action"]
        self._bias = s["bias"]
        self._measured = s["measured"]
        self._last_info = s["last_info"]
        self.np_random.bit_generator.state = s["rng"]

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    # ------------------------------------------------------------------ internals
    def _check_action(self, action: Any) -> tuple[tuple[float, float, float], bool]:
        a0, a1, a2 = finite_vector(action, 3, "action")
        clipped = abs(a0) > 1.0 or abs(a1) > 1.0 or abs(a2) > 1.0
        if clipped:
            a0, a1, a2 = (min(1.0, max(-1.0, v)) for v in (a0, a1, a2))
        return (a0, a1, a2), clipped

    def _wheel_command(
        self, a: tuple[float, float, float]
    ) -> tuple[FloatArray, SafetyReport | None]:
        k = self._step_count
        sv, sw = self.config.max_linear_speed_m_s, self.config.max_angular_speed_rad_s
        if self.mode == "direct":
            vx, vy, w = a[0] * sv, a[1] * sv, a[2] * sw
            return np.array([r0 * vx + r1 * vy + r2 * w for r0, r1, r2 in self._ik_rows]), None
        layer = self._safety
        assert layer is not None
        x, y, phi = self._measured
        if self.mode == "safe":
            c, s = math.cos(phi), math.sin(phi)
            rvx, rvy = self._ref_list["vel"][k]
            ff = (c * rvx + s * rvy, -s * rvx + c * rvy, self._ref_list["rate"][k])
            return layer.certify((a[0] * sv, a[1] * sv, a[2] * sw), ff)
        ref = _sample_at(self._ref, k)
        contributions, _, _ = self.controller.contributions((x, y, phi), ref)
        residual = np.asarray(a) * self._residual_scale
        q_res = self.model_robot.IK @ residual
        names = (*self.controller.task_names, "residual")
        tasks = None
        if layer.strategy == "sns":
            tasks = [*self.controller.tasks((x, y, phi), ref)]
            tasks.append(Task(self.model_robot.J, residual, "residual", self.model_robot.IK))
        return layer.certify_contributions(names, np.vstack([contributions, q_res[None, :]]), tasks)

    def _precompute_reference(self, trajectory: Trajectory) -> dict[str, FloatArray]:
        steps = self.config.episode_steps + self._max_look + 1
        ref = trajectory.sample_many(np.arange(steps) * self.dt)
        return {
            "pos": ref.position,
            "vel": ref.velocity,
            "heading": ref.heading,
            "rate": ref.heading_rate,
        }

    def _initial_pose(
        self, opts: dict[str, Any], cfg: EnvConfig, ref: dict[str, FloatArray]
    ) -> tuple[float, float, float]:
        """The episode's start: ``options["initial_pose"]`` or a draw around the reference."""
        inner = self.physics_params.arena_half_size_m - self.physics_params.chassis_radius_m
        if "initial_pose" in opts:
            return given_start_pose(opts["initial_pose"], inner)
        r0 = ref["pos"][0]
        return draw_start_pose(
            self.np_random, (float(r0[0]), float(r0[1])), float(ref["heading"][0]), cfg, inner
        )

    def _measure(self) -> tuple[float, float, float]:
        x, y, phi = self.physics.pose
        cfg = self.config
        if cfg.pose_noise_std_m > 0.0 or cfg.heading_noise_std_rad > 0.0:
            n = self.np_random.normal(size=3)
            x += cfg.pose_noise_std_m * float(n[0])
            y += cfg.pose_noise_std_m * float(n[1])
            phi += cfg.heading_noise_std_rad * float(n[2])
        return x + self._bias[0], y + self._bias[1], phi

    def _true_errors(self) -> tuple[float, float]:
        x, y, phi = self.physics.pose
        k = self._step_count
        rx, ry = self._ref_list["pos"][k]
        ex, ey = rx - x, ry - y
        # sqrt(ex² + ey²) with plain products: the vector env's numpy gives the same bits.
        return math.sqrt(ex * ex + ey * ey), _wrap(self._ref_list["heading"][k] - phi)

    def _reward_terms(
        self, e_pos: float, e_head: float, wheel_cmd: FloatArray, a: tuple[float, float, float]
    ) -> dict[str, float]:
        w = self.config.reward_weights
        peak = max(map(abs, wheel_cmd.tolist()))
        excess = max(0.0, peak - self._limit) / self._limit
        p = self._prev_action
        d0, d1, d2 = a[0] - p[0], a[1] - p[1], a[2] - p[2]
        da2 = d0 * d0 + d1 * d1 + d2 * d2  # products, not ** (C's pow), for the vector env
        return {
            "position": w.position * (1.0 - math.tanh(e_pos / POSITION_REWARD_SCALE_M)),
            "heading": w.heading * (1.0 - math.tanh(abs(e_head) / HEADING_REWARD_SCALE_RAD)),
            "clip": -w.clip * excess,
            "command_rate": -w.command_rate * da2 / 3.0,
        }

    def _observation(self, wheel_speeds: FloatArray | None = None) -> ObsArray:
        x, y, phi = self._measured
        c, s = math.cos(phi), math.sin(phi)
        k = self._step_count
        ref = self._ref_list
        pos, head = ref["pos"], ref["heading"]
        inv_v = 1.0 / self.config.max_linear_speed_m_s
        inv_p = 1.0 / POSITION_SCALE_M
        inv_pi = 1.0 / math.pi
        rx, ry = pos[k]
        ex, ey = rx - x, ry - y
        vx, vy = ref["vel"][k]
        obs = [
            (c * ex + s * ey) * inv_p,
            (-s * ex + c * ey) * inv_p,
            _wrap(head[k] - phi) * inv_pi,
            (c * vx + s * vy) * inv_v,
            (-s * vx + c * vy) * inv_v,
            ref["rate"][k] / self.config.max_angular_speed_rad_s,
        ]
        for j in self._lookahead:
            rx, ry = pos[k + j]
            ex, ey = rx - x, ry - y
            obs += ((c * ex + s * ey) * inv_p, (-s * ex + c * ey) * inv_p)
            obs.append(_wrap(head[k + j] - phi) * inv_pi)
        inv_lim = 1.0 / self._limit
        if wheel_speeds is None:
            wheel_speeds = self.physics.wheel_speeds
        obs += [q * inv_lim for q in wheel_speeds.tolist()]
        obs += self._prev_action
        obs += (c, s)
        out = np.array(obs, dtype=np.float32)
        if max(obs) > OBS_BOUND or min(obs) < -OBS_BOUND:  # rare: skip the clip call otherwise
            np.clip(out, -OBS_BOUND, OBS_BOUND, out=out)
        return out


class OmniTrackSafeEnv(OmniTrackEnv):
    """``OmniTrack`` with the safety layer between the action and the wheels.

    The action twist is split into the reference feed-forward and the policy's correction of
    each quantity, ordered by ``priority`` and saturated by ``strategy`` (default ``paper``):
    no wheel is ever commanded past ``q̇_max``, and a lower-priority task never takes capacity
    from a higher one. See :class:`OmniTrackEnv` for spaces, reward and info.
    """

    mode: Mode = "safe"


class OmniTrackResidualEnv(OmniTrackEnv):
    """``OmniTrack`` where the action is a residual on top of the classical controller.

    The controller's four tasks (eqs. 30-33 or 36-39) keep their priorities; the action,
    scaled by ``residual_linear_speed_m_s`` / ``residual_angular_speed_rad_s``, enters as the
    lowest-priority fifth task, so a zero action reproduces the classical controller and no
    residual can corrupt it. See :class:`OmniTrackEnv` for spaces, reward and info.

    With ``strategy="sns"`` the residual never acts on a three-wheel robot: the position and
    heading tasks together have rank 3, so SNS leaves the fifth task no null space and reports
    its scale as 0. The scaling strategies (``paper``, ``margin``, ``uniform``) give it what
    wheel capacity the higher tasks leave.
    """

    mode: Mode = "residual"


def env_spaces(
    cfg: EnvConfig, n_wheels: int
) -> tuple[spaces.Box[np.float32], spaces.Box[np.float32]]:
    """The observation space (see the table of :class:`OmniTrackEnv`) and the action space."""
    obs_dim = 11 + 3 * len(cfg.lookahead_steps) + n_wheels
    return (
        spaces.Box(-OBS_BOUND, OBS_BOUND, (obs_dim,), np.float32),
        spaces.Box(-1.0, 1.0, (3,), np.float32),
    )


def action_scales(cfg: EnvConfig) -> tuple[FloatArray, FloatArray]:
    """What an action of 1 commands: the twist ``(v_x, v_y, ω)`` and the residual twist."""
    v, w = cfg.max_linear_speed_m_s, cfg.max_angular_speed_rad_s
    rv, rw = cfg.residual_linear_speed_m_s, cfg.residual_angular_speed_rad_s
    return np.array([v, v, w]), np.array([rv, rv, rw])


def _layer_key(layer: SafetyLayer | None) -> tuple[Any, ...] | None:
    """What identifies a safety layer's behaviour: robot, priority, strategy."""
    if layer is None:
        return None
    return (layer.robot, layer.priority, layer.strategy)


def _sample_at(ref: dict[str, FloatArray], k: int) -> Any:
    from omni_gym.control.trajectories import ReferenceSample

    return ReferenceSample(
        0.0, ref["pos"][k], ref["vel"][k], float(ref["heading"][k]), float(ref["rate"][k])
    )


def _physics_params(cfg: EnvConfig) -> PhysicsParams:
    import dataclasses

    valid = [f.name for f in dataclasses.fields(PhysicsParams)]
    check_keys(cfg.physics, valid, "physics parameter")
    return PhysicsParams(**cfg.physics)
