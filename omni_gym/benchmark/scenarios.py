"""Named, versioned benchmark scenarios with fixed evaluation seeds.

A :class:`Scenario` is an environment configuration (keyword arguments of the ``OmniTrack``
envs, validated by :meth:`omni_gym.envs.config.EnvConfig.from_kwargs`), an episode length and the
seeds it is evaluated on. It fixes the *task* (reference, starting state, sensor noise, model
mismatch); the *agent* side (env id, priority, strategy, action scales) is chosen by whoever
evaluates on it. A scenario never changes once published: a change gets a new ``version``.

Example:
    >>> from omni_gym.benchmark.scenarios import get_scenario
    >>> scenario = get_scenario("paper_circle")
    >>> scenario.key, scenario.eval_seeds
    ('paper_circle-v0', (1000, 1001, 1002, 1003, 1004))
    >>> scenario.config().wheel_speed_limit_rad_s
    8.7

The module imports gymnasium only inside :meth:`Scenario.make_env`.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from omni_gym.envs.config import EnvConfig

#: The paper's wheel-speed limit, Section V (rad/s).
PAPER_WHEEL_SPEED_LIMIT_RAD_S = 8.7
#: The evaluation seeds shared by the default scenarios.
DEFAULT_EVAL_SEEDS = (1000, 1001, 1002, 1003, 1004)
#: Figure-eight of ``figure_eight_fast``: half-width (m) and angular speed (rad/s). The speed is
#: chosen so that the peak position feed-forward wheel speed, the left side of eq. (28), is 0.90
#: of its bound ``q̇_max / 2`` (checked in ``tests/test_scenarios.py`` with
#: :meth:`omni_gym.control.trajectories.FigureEight.feasibility`); one lap takes 26.3 s.
FIGURE_EIGHT_FAST_AMPLITUDE_M = 0.6
FIGURE_EIGHT_FAST_SPEED_RAD_S = 0.2388
#: ``mecanum_figure_eight``: the same 0.6 m figure-eight on ``mecanum4``, at the speed whose peak
#: position feed-forward is again 0.90 of ``q̇_max / 2`` (6 rad/s for its 12 rad/s wheels); one
#: lap takes 27.9 s.
MECANUM_FIGURE_EIGHT_SPEED_RAD_S = 0.225
#: Friction coefficient of ``mecanum_low_grip`` (a dusty or polished floor).
LOW_GRIP_FRICTION = 0.3
#: Friction coefficient of ``low_grip`` (issue 11): below it the traction, not the motors,
#: limits the paper robot's wheel acceleration (20 rad/s² against the motors' 42, see
#: :mod:`omni_gym.sim.accel`).
PAPER_LOW_GRIP_FRICTION = 0.25
#: ``sharp_corners``: a square of half-side 0.8 m with corners of radius 2 cm at 0.2 m/s (peak
#: position feed-forward 4.0 rad/s, 92 % of eq. (28)'s ``q̇_max/2``). In a corner the reference
#: accelerates by ``v²/r_c = 2`` m/s² at once, a feed-forward change of about 2 rad/s per period
#: per wheel, as much as the paper robot's wheels gain in one period (``a T = 2.1`` rad/s).
SHARP_CORNERS_HALF_SIDE_M = 0.8
SHARP_CORNERS_RADIUS_M = 0.02
SHARP_CORNERS_SPEED_M_S = 0.2


@dataclass(frozen=True)
class Scenario:
    """One benchmark scenario.

    Attributes:
        name: Identifier (``snake_case``).
        version: Version tag, ``"v0"``, ``"v1"``, ...; bumped on any change.
        description: One sentence on what the scenario tests.
        env_kwargs: Env keyword arguments (every key a field of
            :class:`~omni_gym.envs.config.EnvConfig`), without ``episode_steps``.
        eval_seeds: The fixed seeds of ``env.reset(seed=...)``, one episode each.
        episode_steps: Episode length in control steps (0.05 s each by default).

    Raises:
        ValueError: On an invalid name, version, seed list, episode length or env option
            (the message of :class:`~omni_gym.envs.config.EnvConfig` names the bad key).
    """

    name: str
    version: str
    description: str
    env_kwargs: Mapping[str, Any]
    eval_seeds: tuple[int, ...] = DEFAULT_EVAL_SEEDS
    episode_steps: int = 400

    def __post_init__(self) -> None:
        if not self.name or not self.name.replace("_", "").isalnum():
            raise ValueError(f"scenario name must be snake_case, got {self.name!r}")
        if not (self.version.startswith("v") and self.version[1:].isdigit()):
            raise ValueError(f"scenario version must look like 'v0', got {self.version!r}")
        if not isinstance(self.env_kwargs, Mapping):
            raise ValueError(f"env_kwargs of {self.name!r} must be a mapping")
        if "episode_steps" in self.env_kwargs:
            raise ValueError(
                f"scenario {self.name!r}: give episode_steps as the scenario field, "
                "not inside env_kwargs"
            )
        seeds = tuple(self.eval_seeds)
        if not seeds or not all(
            isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds
        ):
            raise ValueError(
                f"eval_seeds of {self.name!r} must be non-negative integers, got {seeds!r}"
            )
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"eval_seeds of {self.name!r} repeat a seed: {seeds!r}")
        object.__setattr__(self, "eval_seeds", seeds)
        object.__setattr__(self, "env_kwargs", dict(self.env_kwargs))
        try:
            EnvConfig.from_kwargs(**self.kwargs())
        except ValueError as exc:
            raise ValueError(f"scenario {self.name!r}: {exc}") from None

    @property
    def key(self) -> str:
        """``name-version``, the identifier results are filed under."""
        return f"{self.name}-{self.version}"

    def kwargs(self, **overrides: Any) -> dict[str, Any]:
        """The env keyword arguments, ``episode_steps`` included, with ``overrides`` on top."""
        out: dict[str, Any] = copy.deepcopy(dict(self.env_kwargs))
        out["episode_steps"] = self.episode_steps
        out.update(overrides)
        return out

    def config(self, **overrides: Any) -> EnvConfig:
        """The validated :class:`~omni_gym.envs.config.EnvConfig` (with ``overrides``)."""
        return EnvConfig.from_kwargs(**self.kwargs(**overrides))

    def make_env(self, env_id: str = "OmniTrackSafe-v0", **overrides: Any) -> Any:
        """``gym.make(env_id, **kwargs)`` for this scenario.

        Args:
            env_id: A registered ``OmniTrack`` id.
            **overrides: Env options on top of the scenario's (e.g. ``priority``, ``strategy``,
                ``render_mode``).

        Returns:
            The env (a ``gymnasium.Env``).
        """
        import gymnasium as gym

        import omni_gym  # noqa: F401  (registers the ids)

        render_mode = overrides.pop("render_mode", None)
        kwargs = self.kwargs(**overrides)
        EnvConfig.from_kwargs(**kwargs)
        return gym.make(env_id, render_mode=render_mode, **kwargs)


def _scenarios() -> dict[str, Scenario]:
    half_pi = math.pi / 2.0
    paper_circle = {
        "trajectory": "circle",
        "wheel_speed_limit_rad_s": PAPER_WHEEL_SPEED_LIMIT_RAD_S,
        "initial_position_offset_m": (1.5, 1.5),
        "initial_heading_offset_rad": (half_pi, half_pi),
    }
    items = [
        Scenario(
            name="paper_circle",
            version="v0",
            description=(
                "The paper's experiment (Fig. 2): unit circle at 0.15 rad/s with constant "
                "heading, q̇_max = 8.7 rad/s, started 1.5 m off with a 90° heading error, so the "
                "feedback tasks saturate at the start."
            ),
            env_kwargs=paper_circle,
            episode_steps=600,
        ),
        Scenario(
            name="figure_eight_fast",
            version="v0",
            description=(
                "Figure-eight (0.6 m, one lap in 26 s) whose position feed-forward takes 90 % "
                "of the bound q̇_max/2 of eq. (28); little capacity is left for feedback."
            ),
            env_kwargs={
                "trajectory": "figure_eight",
                "trajectory_kwargs": {
                    "amplitude_m": FIGURE_EIGHT_FAST_AMPLITUDE_M,
                    "angular_speed_rad_s": FIGURE_EIGHT_FAST_SPEED_RAD_S,
                },
                "initial_position_offset_m": (0.1, 0.3),
                "initial_heading_offset_rad": (0.0, 0.3),
            },
            episode_steps=540,
        ),
        Scenario(
            name="heading_error",
            version="v0",
            description=(
                "Circle with a rotating heading (0.5 rad/s), started near the reference but "
                "2.5-3.0 rad off in heading: the heading tasks saturate."
            ),
            env_kwargs={
                "trajectory": "circle_rotating",
                "initial_position_offset_m": (0.0, 0.2),
                "initial_heading_offset_rad": (2.5, 3.0),
            },
        ),
        Scenario(
            name="calibration_mismatch",
            version="v0",
            description=(
                "Circle with a rotating heading; the controller's model has a wheel radius 4 % "
                "too large and a wheel distance 4 % too small, the cause the paper gives for "
                "its steady tracking error."
            ),
            env_kwargs={
                "trajectory": "circle_rotating",
                "model_wheel_radius_scale": 1.04,
                "model_wheel_distance_scale": 0.96,
                "initial_position_offset_m": (0.3, 1.0),
                "initial_heading_offset_rad": (0.0, half_pi),
            },
        ),
        Scenario(
            name="sensor_noise",
            version="v0",
            description=(
                "The paper's circle with its laser figures: white position noise σ = 5 mm, a "
                "constant bias up to ±15 mm per axis per episode, heading noise σ = 0.01 rad "
                "(our choice; the paper gives no figure)."
            ),
            env_kwargs={
                "trajectory": "circle",
                "pose_noise_std_m": 0.005,
                "pose_noise_bias_m": 0.015,
                "heading_noise_std_rad": 0.01,
                "initial_position_offset_m": (0.3, 1.0),
                "initial_heading_offset_rad": (0.0, half_pi),
            },
        ),
        Scenario(
            name="random_curve",
            version="v0",
            description=(
                "A smooth random curve (peak 0.2 m/s, 0.3 rad/s) drawn from the env's rng at "
                "each reset, so the seed fixes the curve."
            ),
            env_kwargs={
                "trajectory": "random_curve",
                "initial_position_offset_m": (0.2, 0.5),
                "initial_heading_offset_rad": (0.0, 0.5),
            },
        ),
        Scenario(
            name="mecanum_figure_eight",
            version="v0",
            description=(
                "The fast figure-eight on the mecanum4 robot: its position feed-forward takes "
                "90 % of the bound q̇_max/2 of eq. (28) for that robot's 12 rad/s wheels."
            ),
            env_kwargs={
                "robot": "mecanum4",
                "trajectory": "figure_eight",
                "trajectory_kwargs": {
                    "amplitude_m": FIGURE_EIGHT_FAST_AMPLITUDE_M,
                    "angular_speed_rad_s": MECANUM_FIGURE_EIGHT_SPEED_RAD_S,
                },
                "initial_position_offset_m": (0.1, 0.3),
                "initial_heading_offset_rad": (0.0, 0.3),
            },
            episode_steps=560,
        ),
        Scenario(
            name="omni4_heading_error",
            version="v0",
            description=(
                "heading_error on the four-wheel omni robot: started near the rotating-heading "
                "circle but 2.5-3.0 rad off in heading, so the heading tasks saturate."
            ),
            env_kwargs={
                "robot": "omni4",
                "trajectory": "circle_rotating",
                "initial_position_offset_m": (0.0, 0.2),
                "initial_heading_offset_rad": (2.5, 3.0),
            },
        ),
        Scenario(
            name="mecanum_low_grip",
            version="v0",
            description=(
                "The paper's circle and start (1.5 m off, 90° heading error) on mecanum4 on a "
                "floor with μ = 0.3: the wheels' grip, not only their speed, is scarce, and "
                "inconsistent (clipped) wheel speeds make the wheels fight and slip."
            ),
            env_kwargs={
                "robot": "mecanum4",
                "trajectory": "circle",
                "initial_position_offset_m": (1.5, 1.5),
                "initial_heading_offset_rad": (half_pi, half_pi),
                "physics": {"friction_coefficient": LOW_GRIP_FRICTION},
            },
            episode_steps=600,
        ),
        Scenario(
            name="sharp_corners",
            version="v0",
            description=(
                "A square with 2 cm corners at 0.2 m/s: each corner asks for 2 m/s² at once, "
                "about what the wheels can gain in one period, so the motors' torque limit, "
                "not the wheel-speed limit, distorts the command."
            ),
            env_kwargs={
                "trajectory": "rounded_square",
                "trajectory_kwargs": {
                    "half_side_m": SHARP_CORNERS_HALF_SIDE_M,
                    "corner_radius_m": SHARP_CORNERS_RADIUS_M,
                    "speed_m_s": SHARP_CORNERS_SPEED_M_S,
                },
                "initial_position_offset_m": (0.1, 0.3),
                "initial_heading_offset_rad": (0.0, 0.3),
            },
            episode_steps=640,
        ),
        Scenario(
            name="low_grip",
            version="v0",
            description=(
                "The paper's circle and start (1.5 m off, 90° heading error) on paper3 on a "
                "floor with μ = 0.25: the traction limits the wheels' acceleration to half "
                "of what the motors give, and a command beyond it makes the wheels slip."
            ),
            env_kwargs={
                **paper_circle,
                "physics": {"friction_coefficient": PAPER_LOW_GRIP_FRICTION},
            },
            episode_steps=600,
        ),
    ]
    return {s.name: s for s in items}


#: Every published scenario by name.
SCENARIOS: dict[str, Scenario] = _scenarios()
#: The scenarios of the leaderboard, in table order.
DEFAULT_SCENARIOS: tuple[str, ...] = tuple(SCENARIOS)


def get_scenario(name: str) -> Scenario:
    """A scenario by name (``"paper_circle"``) or by key (``"paper_circle-v0"``).

    Raises:
        ValueError: On an unknown name or version, listing the valid names.
    """
    base, _, version = name.partition("-")
    scenario = SCENARIOS.get(base)
    if scenario is None or (version and version != scenario.version):
        valid = ", ".join(f"{s.name} ({s.key})" for s in SCENARIOS.values())
        raise ValueError(f"unknown scenario {name!r}; valid scenarios: {valid}")
    return scenario


def scenario_table(names: tuple[str, ...] | list[str] | None = None) -> str:
    """The scenarios as a Markdown table (for the README).

    Args:
        names: Scenario names in row order (default: all).
    """
    rows = [get_scenario(n) for n in (names if names is not None else list(SCENARIOS))]
    lines = [
        "| scenario | steps | seeds | what it tests | env options |",
        "|---|---|---|---|---|",
    ]
    for s in rows:
        options = ", ".join(f"`{k}={_fmt(v)}`" for k, v in s.env_kwargs.items())
        seeds = f"{s.eval_seeds[0]}-{s.eval_seeds[-1]}" if _consecutive(s.eval_seeds) else ""
        seeds = seeds or ", ".join(map(str, s.eval_seeds))
        lines.append(f"| `{s.key}` | {s.episode_steps} | {seeds} | {s.description} | {options} |")
    return "\n".join(lines)


def _consecutive(seeds: tuple[int, ...]) -> bool:
    return len(seeds) > 1 and list(seeds) == list(range(seeds[0], seeds[0] + len(seeds)))


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, tuple | list):
        return "(" + ", ".join(_fmt(v) for v in value) + ")"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items()) + "}"
    return str(value)


__all__ = [
    "DEFAULT_SCENARIOS",
    "SCENARIOS",
    "Scenario",
    "get_scenario",
    "scenario_table",
]
