"""Where an episode starts: :class:`ResetPlan`, the draw the single and the batched envs share."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from omni_gym.control.references import reference_point, reference_rows
from omni_gym.control.trajectories import Trajectory
from omni_gym.envs.config import EnvConfig, check_keys
from omni_gym.sim.physics import PhysicsParams
from omni_gym.types import FloatArray
from omni_gym.validation import finite_vector

#: The options ``reset`` accepts (single and batched envs; the batch adds ``reset_mask``).
RESET_OPTIONS = (
    "trajectory",
    "trajectory_kwargs",
    "initial_pose",
    "initial_position_offset_m",
    "initial_heading_offset_rad",
)

#: Draws of a random start before giving up (see :func:`draw_start_pose`).
START_DRAWS = 100

Pose = tuple[float, float, float]


def reset_options(options: Any) -> dict[str, Any]:
    """``reset``'s ``options`` as a fresh dict (``None``: no options).

    Raises:
        ValueError: If ``options`` is neither ``None`` nor a mapping.
    """
    if options is not None and not isinstance(options, Mapping):
        raise ValueError(f"options must be a dict, got {options!r}")
    return dict(options or {})


#: Largest ``|φ|`` of a given start pose (rad): float64 resolves 1e-10 rad there, enough for
#: any step's rotation; at 1e17 rad a step's rotation is lost entirely.
MAX_START_HEADING_RAD = 1e6


def given_start_pose(value: Any, inner_m: float) -> Pose:
    """``options["initial_pose"]`` ``(x, y, φ)`` validated, ``inner_m`` the arena's inner half size.

    Raises:
        ValueError: If it is not three finite real numbers (no bool:
            :func:`~omni_gym.validation.finite_vector`), has a heading beyond
            :data:`MAX_START_HEADING_RAD`, or puts the chassis into a wall.
    """
    x, y, phi = finite_vector(value, 3, "initial_pose")  # no bool, string or complex
    if abs(phi) > MAX_START_HEADING_RAD:
        raise ValueError(
            f"initial_pose heading must lie in ±{MAX_START_HEADING_RAD:g} rad (a float heading "
            f"that large cannot resolve a step's rotation), got {phi!r}"
        )
    if abs(x) > inner_m or abs(y) > inner_m:
        raise ValueError(
            f"initial pose {(x, y, phi)} lies outside the arena (|x|, |y| <= {inner_m:.3f} m)"
        )
    return x, y, phi


def draw_start_pose(
    rng: np.random.Generator,
    position0: tuple[float, float],
    heading0: float,
    cfg: EnvConfig,
    inner_m: float,
) -> Pose:
    """A random start around the reference's first sample.

    The distance from ``cfg.initial_position_offset_m`` and a uniform direction, drawn again
    (up to :data:`START_DRAWS` times) while the chassis would be in a wall; then the heading
    error's magnitude from ``cfg.initial_heading_offset_rad`` and its sign.

    Args:
        rng: The env's generator (advanced by the draws).
        position0: The reference position at ``t = 0`` (m).
        heading0: The reference heading at ``t = 0`` (rad).
        cfg: The configuration with the offset ranges.
        inner_m: Largest ``|x|`` and ``|y|`` of the chassis centre inside the arena (m).

    Raises:
        ValueError: If no draw fits in the arena (the offset range is too large).
    """
    x0, y0 = position0
    for _ in range(START_DRAWS):
        d = float(rng.uniform(*cfg.initial_position_offset_m))
        theta = float(rng.uniform(-math.pi, math.pi))
        x = x0 + d * math.cos(theta)
        y = y0 + d * math.sin(theta)
        if abs(x) <= inner_m and abs(y) <= inner_m:
            break
    else:
        raise ValueError(
            f"no start inside the arena (|x|, |y| <= {inner_m:.3f} m) in {START_DRAWS} draws: "
            f"initial_position_offset_m={cfg.initial_position_offset_m} is too large for a "
            f"reference starting at {(x0, y0)}"
        )
    h = float(rng.uniform(*cfg.initial_heading_offset_rad))
    sign = 1.0 if rng.random() < 0.5 else -1.0
    return (x, y, heading0 + sign * h)


@dataclass
class Reference:
    """A reference sampled at every step of an episode (plus the look-ahead)."""

    trajectory: Trajectory
    #: The samples as rows of the references array (steps, ``references.REF_COLUMNS``).
    rows: FloatArray


@dataclass
class ResetPlan:
    """What ``reset`` options ask of an episode, validated before any random draw (single or batch).

    :meth:`draw` draws, in this order: the curve seed, the initial offset (distance, direction,
    heading magnitude, sign), the sensor bias. A reference independent of the seed is shared.
    """

    trajectory_config: EnvConfig
    offset_config: EnvConfig
    initial_pose: Pose | None
    steps: int
    dt: float
    inner_m: float
    _shared: Reference | None = field(default=None, repr=False)

    @classmethod
    def build(
        cls, cfg: EnvConfig, opts: dict[str, Any], params: PhysicsParams, steps: int
    ) -> ResetPlan:
        """The plan of reset options ``opts`` for references of ``steps`` samples.

        Raises:
            ValueError: On an unknown option (naming the valid ones) or an invalid value.
        """
        check_keys(opts, RESET_OPTIONS, "reset option")
        cfg_t = cfg
        if "trajectory" in opts or "trajectory_kwargs" in opts:
            # The kwargs given update the configured ones while the trajectory stays the
            # configured one; another trajectory starts from its own defaults.
            name = opts.get("trajectory", cfg.trajectory)
            given = opts.get("trajectory_kwargs", {})
            update = name == cfg.trajectory and isinstance(given, Mapping)  # the config checks it
            kwargs = {**cfg.trajectory_kwargs, **given} if update else given
            cfg_t = cfg.replace(trajectory=name, trajectory_kwargs=kwargs)
        offsets = ("initial_position_offset_m", "initial_heading_offset_rad")
        cfg_p = cfg.replace(**{k: opts[k] for k in offsets if k in opts})
        inner = params.arena_half_size_m - params.chassis_radius_m
        pose = given_start_pose(opts["initial_pose"], inner) if "initial_pose" in opts else None
        return cls(cfg_t, cfg_p, pose, steps, params.control_period_s, inner)

    def draw(self, rng: np.random.Generator) -> Episode:
        """The reference, initial pose and sensor bias of a new episode."""
        curve_seed = int(rng.integers(0, 2**31 - 1))
        ref = self._shared
        if ref is None:
            trajectory = self.trajectory_config.make_trajectory(seed=curve_seed)
            sample = trajectory.sample_many(np.arange(self.steps) * self.dt)
            rows = reference_rows(
                sample.position, sample.velocity, sample.heading, sample.heading_rate
            )
            ref = Reference(trajectory, rows)
            cfg = self.trajectory_config
            if cfg.trajectory != "random_curve" or "seed" in cfg.trajectory_kwargs:
                self._shared = ref  # the reference ignores the drawn curve seed
        if self.initial_pose is not None:
            pose = self.initial_pose
        else:
            first = reference_point(ref.rows[0])
            x0, y0 = first.position.tolist()
            pose = draw_start_pose(rng, (x0, y0), first.heading, self.offset_config, self.inner_m)
        b = self.offset_config.pose_noise_bias_m
        bias = (float(rng.uniform(-b, b)), float(rng.uniform(-b, b))) if b > 0 else (0.0, 0.0)
        return ref, pose, bias


#: A drawn episode: its reference, the start pose and the sensor bias.
Episode = tuple[Reference, Pose, tuple[float, float]]


__all__ = [
    "RESET_OPTIONS",
    "START_DRAWS",
    "Episode",
    "Reference",
    "ResetPlan",
    "draw_start_pose",
    "given_start_pose",
    "reset_options",
]
