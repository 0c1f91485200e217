"""The named robots of the benchmark, and robots described by a mapping.

Three robots ship, each a documented, realistic choice:

========== ================================================= =========== ========= ==========
name       wheels                                            chassis     mass      ``q̇_max``
========== ================================================= =========== ========= ==========
paper3     3 omni, ρ = 5 cm, 120° apart at b = 0.2 m         circle 25 cm 8 kg     8.7 rad/s
omni4      4 omni, ρ = 5 cm, X layout (45°, 135°, …) b = 0.2 circle 25 cm 10 kg    8.7 rad/s
mecanum4   4 mecanum 45°, ρ = 5 cm, l_x = 0.235, l_y = 0.15  box 58×38 cm 20 kg    12 rad/s
========== ================================================= =========== ========= ==========

``paper3`` is the paper's Volksbot (Section V; ``b`` is our choice, see
:data:`~omni_gym.model.robot.PAPER_WHEEL_DISTANCE_M`). ``omni4`` puts four of the paper's wheels
and motors on the same chassis, 2 kg heavier for the fourth motor. ``mecanum4`` is a base of
the size of common research and warehouse platforms (a 58 × 38 cm box, 47 cm wheelbase, 30 cm
track, 100 mm mecanum wheels, 20 kg, like a KUKA youBot base), with stronger motors limited to
12 rad/s (0.6 m/s) and 1.2 N·m at the wheel: 34 N along the roller axis (``τ/(ρ sin 45°)``),
just under the grip ``μ m g / 4`` = 39 N of the default floor (μ = 0.8), so that there the
motors, not the grip, limit the acceleration; at μ = 0.3 the grip (15 N) does.

The mecanum wheels are ordered front-left, front-right, rear-left, rear-right (x forward, y
left), every one driving along +x when it turns forwards, with the rollers' hands chosen so that
the standard relation holds (tested):

    ω_FL = (v_x − v_y − (l_x + l_y) ω) / ρ      ω_FR = (v_x + v_y + (l_x + l_y) ω) / ρ
    ω_RL = (v_x + v_y − (l_x + l_y) ω) / ρ      ω_RR = (v_x − v_y + (l_x + l_y) ω) / ρ

Any other layout is a mapping, validated (:func:`robot_design`)::

    {"wheels": [{"position_m": [0.2, 0.1], "drive_direction": [1, 0], "radius_m": 0.05,
                 "roller_angle_deg": 45}, ...],
     "wheel_speed_limit_rad_s": 10.0,
     "chassis_radius_m": 0.3}            # or "chassis_box_m": [half_length, half_width]
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from omni_gym.model.robot import (
    PAPER_WHEEL_DISTANCE_M,
    PAPER_WHEEL_RADIUS_M,
    PAPER_WHEEL_SPEED_LIMIT_RAD_S,
    OmniRobot,
)
from omni_gym.model.wheel import Wheel

__all__ = ["ROBOT_NAMES", "RobotDesign", "robot_design"]


@dataclass(frozen=True)
class RobotDesign:
    """A robot: its wheels and limit, and the physics that differ from the paper's defaults.

    Attributes:
        name: The robot's name (``"custom"`` for a mapping).
        robot: The wheel layout and the wheel-speed limit.
        physics: Overrides of :class:`~omni_gym.sim.params.PhysicsParams` fields (chassis
            shape, mass, motors); the env's own ``physics`` option overrides these in turn.
        description: One line for tables.
    """

    name: str
    robot: OmniRobot
    physics: Mapping[str, Any] = field(default_factory=dict)
    description: str = ""


MECANUM4_HALF_LENGTH_M = 0.235
MECANUM4_HALF_TRACK_M = 0.15


def _paper3() -> RobotDesign:
    description = "the paper's Volksbot: 3 omni wheels, 120° apart"
    return RobotDesign("paper3", OmniRobot.paper(), {}, description)


def _omni4() -> RobotDesign:
    angles = tuple(math.pi / 4 + k * math.pi / 2 for k in range(4))
    return RobotDesign(
        "omni4",
        OmniRobot.circular(angles, PAPER_WHEEL_DISTANCE_M, PAPER_WHEEL_RADIUS_M),
        {"mass_kg": 10.0},
        "4 omni wheels in an X layout",
    )


def _mecanum4() -> RobotDesign:
    lx, ly, rho = MECANUM4_HALF_LENGTH_M, MECANUM4_HALF_TRACK_M, PAPER_WHEEL_RADIUS_M
    hand = math.pi / 4
    corners = (((lx, ly), -hand), ((lx, -ly), hand), ((-lx, ly), hand), ((-lx, -ly), -hand))
    wheels = tuple(Wheel(p, (1.0, 0.0), rho, gamma) for p, gamma in corners)
    return RobotDesign(
        "mecanum4",
        OmniRobot(wheels, 12.0),
        {"mass_kg": 20.0, "chassis_box_m": (0.29, 0.19), "motor_torque_limit_nm": 1.2},
        "4 mecanum wheels (45° rollers) on a rectangular chassis",
    )


_BUILDERS = {"paper3": _paper3, "omni4": _omni4, "mecanum4": _mecanum4}
#: The named robots, in the order of the tables.
ROBOT_NAMES: tuple[str, ...] = tuple(_BUILDERS)

#: A wheel mapping's keys: the arguments of :meth:`Wheel.from_degrees`.
_WHEEL_KEYS = ("position_m", "drive_direction", "radius_m", "roller_angle_deg")
_LAYOUT_KEYS = ("wheels", "wheel_speed_limit_rad_s", "chassis_radius_m", "chassis_box_m", "name")


def _unknown(given: Mapping[str, Any], valid: tuple[str, ...], what: str) -> None:
    unknown = sorted(set(given) - set(valid))
    if unknown:
        raise ValueError(
            f"unknown {what} key {', '.join(map(repr, unknown))}; valid keys: {', '.join(valid)}"
        )


def _wheel(index: int, spec: Any) -> Wheel:
    if not isinstance(spec, Mapping):
        raise ValueError(f"robot wheel {index} must be a mapping, got {spec!r}")
    _unknown(spec, _WHEEL_KEYS, f"robot wheel {index}")
    missing = [k for k in ("position_m", "drive_direction", "radius_m") if k not in spec]
    if missing:
        raise ValueError(f"robot wheel {index} lacks {', '.join(missing)}")
    try:
        return Wheel.from_degrees(**{key: spec[key] for key in _WHEEL_KEYS if key in spec})
    except (TypeError, ValueError) as exc:
        raise ValueError(f"robot wheel {index}: {exc}") from exc


def _layout(spec: Mapping[str, Any]) -> RobotDesign:
    _unknown(spec, _LAYOUT_KEYS, "robot")
    raw = spec.get("wheels")
    if not isinstance(raw, list | tuple) or not raw:
        raise ValueError(f"robot 'wheels' must be a non-empty list of wheel mappings, got {raw!r}")
    wheels = tuple(_wheel(i, w) for i, w in enumerate(raw))
    robot = OmniRobot(wheels, spec.get("wheel_speed_limit_rad_s", PAPER_WHEEL_SPEED_LIMIT_RAD_S))
    physics = {key: spec[key] for key in ("chassis_radius_m", "chassis_box_m") if key in spec}
    if len(physics) == 2:
        raise ValueError("a robot has either chassis_radius_m (a circle) or chassis_box_m (a box)")
    name = spec.get("name", "custom")
    if not isinstance(name, str):
        raise ValueError(f"robot name must be a string, got {name!r}")
    return RobotDesign(name, robot, physics, f"{robot.n_wheels} wheels, custom layout")


def robot_design(spec: str | Mapping[str, Any] | RobotDesign) -> RobotDesign:
    """The robot a name or a mapping describes (module docstring).

    Args:
        spec: A name of :data:`ROBOT_NAMES`, a layout mapping, or a design (returned as is).

    Raises:
        ValueError: On an unknown name (listing the valid ones), unknown or missing keys, bad
            values, or a layout that cannot produce every body twist.
    """
    if isinstance(spec, RobotDesign):
        return spec
    if isinstance(spec, str):
        if spec not in _BUILDERS:
            raise ValueError(f"unknown robot {spec!r}; valid robots: {', '.join(ROBOT_NAMES)}")
        return _BUILDERS[spec]()
    if isinstance(spec, Mapping):
        return _layout(spec)
    raise ValueError(f"robot must be a name or a mapping, got {spec!r}")
