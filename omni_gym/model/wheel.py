"""One Swedish wheel: where it sits, which way it drives, its radius and its rollers.

A wheel at ``p_i`` (body frame) with drive direction ``d_i`` (the direction its contact point
moves when it turns forwards without slip), radius ``ρ_i`` and rollers whose axes make the angle
``γ_i`` with the wheel's axle ``n_i = R(90°) d_i``. The rollers turn freely about their axes, so
the contact point may move freely across them, along the *free direction* ``e_i``; along the
roller axis, the *constrained direction*

    a_i = cos γ_i · n_i + sin γ_i · d_i   (turned so that ``d_i · a_i > 0``),

the contact point moves only as the wheel turns it: with the contact velocity
``v + ω × p_i`` of the body twist ``(v, ω)``,

    a_i · (v + ω × p_i) = ρ_i |sin γ_i| q̇_i.

This is the wheel's row of the inverse kinematics,
``q̇_i = (a_ix v_x + a_iy v_y + (p_i × a_i) ω) / (ρ_i |sin γ_i|)``. An omni wheel has
``γ = 90°`` (rollers across the axle), so ``a_i = d_i``: the paper's eqs. (11)-(12); a mecanum
wheel has ``γ = ±45°``. Rollers parallel to the axle (``γ = 0``) transmit no traction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from omni_gym.validation import finite_vector, is_real_number

__all__ = ["MIN_ROLLER_SIN", "OMNI_ROLLER_ANGLE_RAD", "Wheel"]

#: Roller angle of an omni wheel: rollers perpendicular to the axle.
OMNI_ROLLER_ANGLE_RAD = math.pi / 2
#: Smallest ``|sin γ|`` accepted: below it (γ within 1° of the axle) a wheel transmits almost no
#: traction and its kinematics row blows up.
MIN_ROLLER_SIN = math.sin(math.radians(1.0))
#: ``cos γ`` or ``sin γ`` below this is taken as exactly zero, so that an omni wheel's
#: constrained direction is its drive direction bit for bit (``cos(π/2)`` is 6e-17 in floats).
_TRIG_ZERO = 1e-15
#: A free moment arm below this (m) is roundoff of zero.
_ARM_ZERO_M = 1e-12
#: A drive direction's length may differ from 1 by this much (it is normalised otherwise exactly).
_UNIT_RTOL = 1e-9


def _scalar(value: Any, name: str) -> float:
    """A finite real number as a float, or ``ValueError`` naming it (strings and bools refused)."""
    if not is_real_number(value) or not math.isfinite(value):
        raise ValueError(f"wheel {name} must be a finite number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Wheel:
    """A Swedish wheel of a robot (module docstring for the frames and the kinematics).

    Args:
        position_m: Contact point ``p_i`` in the body frame (m).
        drive_direction: Unit vector ``d_i`` in the body frame along which the contact point
            moves when the wheel turns forwards (a vector of length 1 ± 1e-9; normalised).
        radius_m: Wheel radius ``ρ_i`` (m).
        roller_angle_rad: Angle ``γ_i`` between the roller axes and the wheel's axle: ``π/2``
            for an omni wheel, ``±π/4`` for a mecanum wheel (the sign is the rollers' hand).

    Raises:
        ValueError: On non-finite values, a non-positive radius, a drive direction that is not
            a unit vector, or rollers within 1° of the axle.
    """

    position_m: tuple[float, float]
    drive_direction: tuple[float, float]
    radius_m: float
    roller_angle_rad: float = OMNI_ROLLER_ANGLE_RAD

    def __post_init__(self) -> None:
        px, py = finite_vector(self.position_m, 2, "wheel position_m")
        dx, dy = finite_vector(self.drive_direction, 2, "wheel drive_direction")
        norm = math.hypot(dx, dy)
        if abs(norm - 1.0) > _UNIT_RTOL:
            raise ValueError(
                f"wheel drive_direction must be a unit vector, got {(dx, dy)} of length {norm}"
            )
        if norm != 1.0:
            dx, dy = dx / norm, dy / norm
        for name in ("radius_m", "roller_angle_rad"):
            _scalar(getattr(self, name), name)
        if self.radius_m <= 0.0:
            raise ValueError(f"wheel radius_m must be positive, got {self.radius_m!r}")
        if abs(math.sin(self.roller_angle_rad)) < MIN_ROLLER_SIN:
            raise ValueError(
                f"wheel roller_angle_rad {self.roller_angle_rad!r} puts the rollers within 1° of "
                "the axle: such a wheel transmits no traction"
            )
        object.__setattr__(self, "position_m", (px, py))
        object.__setattr__(self, "drive_direction", (dx, dy))
        object.__setattr__(self, "radius_m", float(self.radius_m))
        object.__setattr__(self, "roller_angle_rad", float(self.roller_angle_rad))

    @classmethod
    def from_degrees(
        cls,
        position_m: Any,
        drive_direction: Any,
        radius_m: Any,
        roller_angle_deg: Any = 90.0,
    ) -> Wheel:
        """The wheel of a layout mapping: the constructor's arguments, the roller angle in degrees.

        ``math.radians(90)``, an omni wheel, is :data:`OMNI_ROLLER_ANGLE_RAD` to the bit.

        Raises:
            ValueError: As the constructor, and on a roller angle that is not a finite real
                number (``"45"`` or ``True`` is refused), naming ``roller_angle_deg``.
        """
        deg = _scalar(roller_angle_deg, "roller_angle_deg")
        return cls(position_m, drive_direction, radius_m, math.radians(deg))

    def _roller_trig(self) -> tuple[float, float]:
        """``(sign(sin γ) cos γ, |sin γ|)``, roundoff-level values made exact (0 and 1)."""
        c, s = math.cos(self.roller_angle_rad), math.sin(self.roller_angle_rad)
        sign = 1.0 if s > 0.0 else -1.0
        c = 0.0 if abs(c) < _TRIG_ZERO else c
        return sign * c, 1.0 if abs(abs(s) - 1.0) < _TRIG_ZERO else abs(s)

    @property
    def constrained_direction(self) -> tuple[float, float]:
        """The roller axis ``a_i`` (unit, ``d_i · a_i > 0``): traction acts along it."""
        c, s = self._roller_trig()
        dx, dy = self.drive_direction
        if c == 0.0:
            return dx, dy
        # a = c·n + s·d with n = R(90°) d = (−d_y, d_x); c carries the sign of sin γ.
        return s * dx - c * dy, s * dy + c * dx

    @property
    def free_direction(self) -> tuple[float, float]:
        """``e_i = R(90°) a_i``: the contact point moves freely along it (the rollers turn)."""
        ax, ay = self.constrained_direction
        return -ay, ax

    @property
    def rim_factor_m(self) -> float:
        """``ρ_i |sin γ_i|``: contact speed along ``a_i`` per unit wheel speed (m per rad)."""
        return self.radius_m * self._roller_trig()[1]

    @property
    def moment_arm_m(self) -> float:
        """``p_i × a_i`` (m): the contact speed along ``a_i`` per unit body rotation rate."""
        (px, py), (ax, ay) = self.position_m, self.constrained_direction
        return px * ay - py * ax

    @property
    def free_moment_arm_m(self) -> float:
        """``p_i × e_i`` (m): the contact speed along ``e_i`` per unit body rotation rate.

        Zero for an omni wheel driving tangentially (``e_i ∥ p_i``); an arm below 1e-12 m is
        returned as exactly zero, so that such a robot's roller damping does not couple.
        """
        (px, py), (ex, ey) = self.position_m, self.free_direction
        arm = px * ey - py * ex
        return 0.0 if abs(arm) < _ARM_ZERO_M else arm

    def scaled(self, position_scale: float, radius_scale: float) -> Wheel:
        """The same wheel with its position and radius scaled (a calibration error)."""
        px, py = self.position_m
        return Wheel(
            (px * position_scale, py * position_scale),
            self.drive_direction,
            self.radius_m * radius_scale,
            self.roller_angle_rad,
        )
