"""Typed, validated configuration of the environments: every option is an EnvConfig field.

An unknown key is an error that lists the valid ones (``unknown option 'stratgy'; valid ...``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from omni_gym.control.controller import Gains, Priority, check_gain, task_order
from omni_gym.control.saturation import Strategy
from omni_gym.control.tasks import check_strategy
from omni_gym.control.trajectories import TRAJECTORIES, Trajectory, make_trajectory
from omni_gym.model.catalog import RobotDesign, robot_design
from omni_gym.model.robot import OmniRobot
from omni_gym.validation import is_integer, is_real_number


def check_keys(given: Mapping[str, Any], valid: list[str] | tuple[str, ...], what: str) -> None:
    """Raise ``ValueError`` naming the unknown keys of ``given`` and the valid ones.

    Args:
        given: The mapping a user passed.
        valid: The accepted keys.
        what: What the keys configure, for the message (e.g. ``"option"``).
    """
    unknown = sorted(set(given) - set(valid))
    if unknown:
        names = ", ".join(repr(k) for k in unknown)
        plural = "s" if len(unknown) > 1 else ""
        raise ValueError(f"unknown {what}{plural} {names}; valid {what}s: {', '.join(valid)}")


#: Longest episode accepted (steps): the reference of an episode is precomputed.
MAX_EPISODE_STEPS = 1_000_000
#: Accepted range of the controller's model scales (:data:`_MODEL_SCALES`).
MODEL_SCALE_RANGE = (0.5, 2.0)
_MODEL_SCALES = ("model_wheel_radius_scale", "model_wheel_distance_scale")
_GAINS = ("k_r", "k_phi")
#: Largest action scale accepted (m/s or rad/s): far beyond any wheeled robot, and small enough
#: that a full-scale action's wheel commands and the safety layer's sums of them stay finite.
MAX_ACTION_SCALE = 1e6
#: The action scales, bounded by :data:`MAX_ACTION_SCALE`.
ACTION_SCALES = (
    "max_linear_speed_m_s",
    "max_angular_speed_rad_s",
    "residual_linear_speed_m_s",
    "residual_angular_speed_rad_s",
)


def _finite(name: str, value: Any, *, positive: bool = False, non_negative: bool = False) -> float:
    if not is_real_number(value):
        raise ValueError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if positive and v <= 0.0:
        raise ValueError(f"{name} must be positive, got {value!r}")
    if non_negative and v < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


def _range(name: str, value: Any) -> tuple[float, float]:
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (low, high) pair, got {value!r}") from None
    lo_f = _finite(f"{name}[0]", lo, non_negative=True)
    hi_f = _finite(f"{name}[1]", hi, non_negative=True)
    if lo_f > hi_f:
        raise ValueError(f"{name} must have low <= high, got {value!r}")
    return lo_f, hi_f


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the named reward terms (see the env docstring)."""

    position: float = 1.0
    heading: float = 0.5
    clip: float = 1.0
    command_rate: float = 0.05

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _finite(f"reward_weights.{f.name}", getattr(self, f.name), non_negative=True)


@dataclass(frozen=True)
class EnvConfig:
    """Every option of the ``OmniTrack`` environments, validated on construction.

    Attributes:
        robot: The robot: a name (``paper3``, the paper's, ``omni4``, ``mecanum4``) or a layout
            mapping (:mod:`omni_gym.model.catalog`); its chassis, mass and motors are physics
            defaults that ``physics`` overrides.
        trajectory: Reference name (``circle``, ``circle_rotating``, ``figure_eight``,
            ``fixed_point``, ``random_curve``).
        trajectory_kwargs: Constructor arguments of the reference. For ``random_curve`` without
            a ``seed`` the curve is drawn anew from the env's ``np_random`` at every reset.
        priority: ``position`` (eqs. 30-33) or ``heading`` (eqs. 36-39) first.
        strategy: Saturation strategy of the safety layer / residual controller.
        k_r: Position gain ``K_r`` (1/s, scalar: ``k·I``), eq. (24); at most
            :data:`omni_gym.control.controller.MAX_GAIN_PER_S`.
        k_phi: Heading gain ``K_φ`` (1/s), eq. (25); at most the same bound.
        episode_steps: Steps until truncation (one step = ``control_period_s``).
        initial_position_offset_m: Range of the start's distance from the reference (m); the
            direction is uniform.
        initial_heading_offset_rad: Range of the start's heading error magnitude (rad); the sign
            is random.
        pose_noise_std_m: Standard deviation of the white position-sensor noise (m).
        pose_noise_bias_m: Systematic position-sensor error; each episode draws a constant bias
            uniformly in ``±pose_noise_bias_m`` per axis (m).
        heading_noise_std_rad: Standard deviation of the white heading-sensor noise (rad).
        model_wheel_radius_scale: Wheel radius the controller assumes / the true one
            (calibration mismatch, Section V).
        model_wheel_distance_scale: Wheel distance the controller assumes / the true one.
        wheel_speed_limit_rad_s: Actuator saturation ``q̇_max`` (rad/s); ``None`` (default) is the
            robot's own (8.7 for ``paper3``, Section V).
        max_linear_speed_m_s: Action scale: ``a = ±1`` commands this body speed per axis (each
            action scale is at most :data:`MAX_ACTION_SCALE`).
        max_angular_speed_rad_s: Action scale of the rotation rate.
        residual_linear_speed_m_s: Action scale of the residual env's linear part.
        residual_angular_speed_rad_s: Action scale of the residual env's rotation.
        max_position_error_m: Termination when the true position error exceeds this.
        lookahead_steps: Future reference samples in the observation, in steps ahead.
        reward_weights: Weights of the reward terms.
        physics: Overrides of :class:`omni_gym.sim.physics.PhysicsParams` fields.
        wheel_accel_limit_rad_s2: The wheels' available acceleration ``a_i`` (rad/s²): ``None``
            (default) for velocity limits only (the paper), ``"auto"`` for the physics' own
            (:func:`omni_gym.sim.accel.wheel_accel_limit`), or a positive number. With it the
            safety layer (safe and residual modes) certifies in the box
            ``[max(−q̇_max, r_i − a_i T), min(q̇_max, r_i + a_i T)]`` around the measured wheel
            speeds ``r`` (clipped to ``±q̇_max``; :mod:`omni_gym.envs.wheel_box`).
    """

    robot: str | Mapping[str, Any] = "paper3"
    trajectory: str = "circle"
    trajectory_kwargs: Mapping[str, Any] = field(default_factory=dict)
    priority: Priority = "position"
    strategy: Strategy = "paper"
    k_r: float = 1.0
    k_phi: float = 2.0
    episode_steps: int = 400
    initial_position_offset_m: tuple[float, float] = (0.3, 1.0)
    initial_heading_offset_rad: tuple[float, float] = (0.0, math.pi / 2)
    pose_noise_std_m: float = 0.0
    pose_noise_bias_m: float = 0.0
    heading_noise_std_rad: float = 0.0
    model_wheel_radius_scale: float = 1.0
    model_wheel_distance_scale: float = 1.0
    wheel_speed_limit_rad_s: float | None = None
    max_linear_speed_m_s: float = 1.5
    max_angular_speed_rad_s: float = 2.0 * math.pi
    residual_linear_speed_m_s: float = 0.5
    residual_angular_speed_rad_s: float = 2.0
    max_position_error_m: float = 2.5
    lookahead_steps: tuple[int, ...] = (5, 10, 20)
    reward_weights: RewardWeights = field(default_factory=RewardWeights)
    physics: Mapping[str, Any] = field(default_factory=dict)
    wheel_accel_limit_rad_s2: float | str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.trajectory, str) or self.trajectory not in TRAJECTORIES:
            raise ValueError(
                f"unknown trajectory {self.trajectory!r}; "
                f"valid trajectories: {', '.join(TRAJECTORIES)}"
            )
        if not isinstance(self.trajectory_kwargs, Mapping):
            raise ValueError(f"trajectory_kwargs must be a mapping, got {self.trajectory_kwargs!r}")
        object.__setattr__(self, "trajectory_kwargs", dict(self.trajectory_kwargs))
        if self.trajectory != "random_curve" or "seed" in self.trajectory_kwargs:
            make_trajectory(self.trajectory, **self.trajectory_kwargs)  # validates the kwargs
        task_order(self.priority)  # validates the priority
        check_strategy(self.strategy)
        for name in (*_GAINS, *_MODEL_SCALES, *ACTION_SCALES, "max_position_error_m"):
            object.__setattr__(self, name, _finite(name, getattr(self, name), positive=True))
        for name in _GAINS:
            check_gain(name, getattr(self, name))
        for name in ACTION_SCALES:
            if getattr(self, name) > MAX_ACTION_SCALE:
                raise ValueError(
                    f"{name} must be at most {MAX_ACTION_SCALE:g} (an action scale, m/s or "
                    f"rad/s), got {getattr(self, name)!r}"
                )
        if self.wheel_speed_limit_rad_s is not None:
            limit = _finite("wheel_speed_limit_rad_s", self.wheel_speed_limit_rad_s, positive=True)
            object.__setattr__(self, "wheel_speed_limit_rad_s", limit)
        accel = self.wheel_accel_limit_rad_s2
        if isinstance(accel, str):
            if accel != "auto":
                raise ValueError(
                    f"wheel_accel_limit_rad_s2 must be None, 'auto' or a positive number, "
                    f"got {accel!r}"
                )
        elif accel is not None:
            accel = _finite("wheel_accel_limit_rad_s2", accel, positive=True)
            object.__setattr__(self, "wheel_accel_limit_rad_s2", accel)
        if isinstance(self.robot, Mapping):
            object.__setattr__(self, "robot", dict(self.robot))
        robot_design(self.robot)  # validates the name or the layout
        for name in _MODEL_SCALES:
            lo, hi = MODEL_SCALE_RANGE
            if not lo <= getattr(self, name) <= hi:
                raise ValueError(
                    f"{name} must lie in [{lo}, {hi}] (a calibration error, not another robot), "
                    f"got {getattr(self, name)!r}"
                )
        for name in ("pose_noise_std_m", "pose_noise_bias_m", "heading_noise_std_rad"):
            object.__setattr__(self, name, _finite(name, getattr(self, name), non_negative=True))
        steps = self.episode_steps
        if not is_integer(steps) or not 1 <= steps <= MAX_EPISODE_STEPS:
            raise ValueError(
                f"episode_steps must be an integer in [1, {MAX_EPISODE_STEPS}], got {steps!r}"
            )
        object.__setattr__(self, "episode_steps", int(steps))
        for name in ("initial_position_offset_m", "initial_heading_offset_rad"):
            object.__setattr__(self, name, _range(name, getattr(self, name)))
        if self.initial_heading_offset_rad[1] > math.pi:
            raise ValueError(
                f"initial_heading_offset_rad must lie in [0, pi], got "
                f"{self.initial_heading_offset_rad!r}"
            )
        raw = self.lookahead_steps
        if not isinstance(raw, tuple | list | np.ndarray):  # no str, mapping or set
            raise ValueError(
                f"lookahead_steps must be a sequence of positive integers, got {raw!r}"
            )
        look = tuple(raw)
        if not look or not all(is_integer(k) and 1 <= k <= MAX_EPISODE_STEPS for k in look):
            raise ValueError(
                f"lookahead_steps must be a non-empty sequence of positive integers, got {raw!r}"
            )
        object.__setattr__(self, "lookahead_steps", tuple(int(k) for k in look))
        weights = self.reward_weights
        if isinstance(weights, Mapping):
            check_keys(
                weights, [f.name for f in dataclasses.fields(RewardWeights)], "reward weight"
            )
            weights = RewardWeights(**weights)
        if not isinstance(weights, RewardWeights):
            raise ValueError(f"reward_weights must be a mapping, got {weights!r}")
        object.__setattr__(self, "reward_weights", weights)
        if not isinstance(self.physics, Mapping):
            raise ValueError(
                f"physics must be a mapping of PhysicsParams fields, got {self.physics!r}"
            )
        object.__setattr__(self, "physics", dict(self.physics))

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> EnvConfig:
        """Build a config from env constructor kwargs, refusing unknown keys.

        Raises:
            ValueError: On an unknown key (naming the valid ones) or an invalid value.
        """
        check_keys(kwargs, cls.option_names(), "option")
        return cls(**kwargs)

    @classmethod
    def option_names(cls) -> list[str]:
        """The valid option names."""
        return [f.name for f in dataclasses.fields(cls)]

    def replace(self, **changes: Any) -> EnvConfig:
        """A copy with some options changed (validated like the constructor)."""
        check_keys(changes, self.option_names(), "option")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """Plain-data form (for JSON/YAML and ``gym.make`` kwargs)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["reward_weights"] = dataclasses.asdict(self.reward_weights)
        out["trajectory_kwargs"] = dict(self.trajectory_kwargs)
        out["physics"] = dict(self.physics)
        return out

    def gains(self) -> Gains:
        """The controller gains ``K_r = k_r·I`` and ``K_φ``."""
        return Gains(self.k_r, self.k_phi)

    def robot_design(self) -> RobotDesign:
        """The robot of option ``robot`` (geometry, limit and its physics defaults)."""
        return robot_design(self.robot)

    def true_robot(self) -> OmniRobot:
        """The simulated robot: option ``robot``, with this config's wheel-speed limit if set."""
        robot = self.robot_design().robot
        if self.wheel_speed_limit_rad_s is None:
            return robot
        return robot.with_limit(self.wheel_speed_limit_rad_s)

    def model_robot(self) -> OmniRobot:
        """The robot the controller assumes (calibration mismatch applied)."""
        return self.true_robot().scaled(
            self.model_wheel_distance_scale, self.model_wheel_radius_scale
        )

    @property
    def wheel_limit(self) -> float:
        """The wheel-speed limit ``q̇_max`` in force (rad/s): the option, or the robot's own."""
        return self.true_robot().wheel_speed_limit_rad_s

    def make_trajectory(self, seed: int | None = None) -> Trajectory:
        """The reference; ``seed`` fills in a missing ``random_curve`` seed."""
        kwargs = dict(self.trajectory_kwargs)
        if self.trajectory == "random_curve" and "seed" not in kwargs:
            kwargs["seed"] = 0 if seed is None else seed
        return make_trajectory(self.trajectory, **kwargs)


__all__ = ["EnvConfig", "RewardWeights", "check_keys"]
