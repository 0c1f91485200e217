"""Physical parameters of the simulated omni robot: the paper's motor data and our choices.

Everything the physics needs besides the wheel geometry (:class:`~omni_gym.model.robot.OmniRobot`).
The defaults derive from the paper's Section V (8 kg, three 90 W / 24 V motors with a 1:5.6 gear)
and the stated assumptions where the paper gives no figure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from omni_gym.validation import check_positive, is_integer, is_real_number

__all__ = [
    "DEFAULT_WHEEL_INERTIA_KG_M2",
    "MAX_SUBSTEP_S",
    "PAPER_MOTOR_TORQUE_LIMIT_NM",
    "PhysicsParams",
    "motor_torque_limit_from_rating",
    "wheel_inertia_from_parts",
]

# --- Paper data (Section V) -------------------------------------------------------------------

#: Robot mass, paper Section V ("about 8Kg").
PAPER_MASS_KG = 8.0
#: Rated power of each of the three DC motors, paper Section V ("90 Watts").
PAPER_MOTOR_POWER_W = 90.0
#: Rated voltage of the motors, paper Section V ("24 volt").
PAPER_MOTOR_VOLTAGE_V = 24.0
#: Gear ratio motor : wheel, paper Section V ("1 : 5,6").
PAPER_GEAR_RATIO = 5.6

# --- Assumptions (not in the paper; typical of a 90 W, 24 V ironless brushed DC motor) --------

#: Assumed motor speed constant (rpm per volt); a 24 V winding of a 90 W motor of this class
#: runs at roughly 7000 rpm without load.
ASSUMED_SPEED_CONSTANT_RPM_PER_V = 290.0
#: Assumed nominal (rated-power) speed as a fraction of the no-load speed.
ASSUMED_NOMINAL_SPEED_FRACTION = 0.9
#: Assumed efficiency of the single-stage 1:5.6 gear.
ASSUMED_GEAR_EFFICIENCY = 0.9
#: Assumed rotor inertia of the motor (kg·m², i.e. about 65 g·cm²).
ASSUMED_ROTOR_INERTIA_KG_M2 = 6.5e-6
#: Assumed mass of one 5 cm plastic omni wheel with its rollers (kg).
ASSUMED_WHEEL_MASS_KG = 0.25

#: Longest substep accepted (s): a substep's travel is how far the chassis can overlap a wall at
#: impact (pymunk resolves contacts after moving the pose); 10 ms at 1 m/s is 1 cm.
MAX_SUBSTEP_S = 0.01


def motor_torque_limit_from_rating(
    power_w: float,
    voltage_v: float,
    gear_ratio: float,
    *,
    speed_constant_rpm_per_v: float = ASSUMED_SPEED_CONSTANT_RPM_PER_V,
    nominal_speed_fraction: float = ASSUMED_NOMINAL_SPEED_FRACTION,
    gear_efficiency: float = ASSUMED_GEAR_EFFICIENCY,
) -> float:
    """Continuous torque limit at the wheel (N·m) from a DC motor's rating.

    ``τ = P / ω_nominal · gear_ratio · efficiency`` with ``ω_nominal = k_n · V · f`` (motor side,
    in rad/s). The paper's 90 W, 24 V, 1:5.6 motors with the assumed ``k_n = 290`` rpm/V,
    ``f = 0.9`` and 90 % gear efficiency give about 0.69 N·m per wheel (13.8 N at ρ = 5 cm).

    Args:
        power_w: Rated motor power (W), paper: 90 W.
        voltage_v: Rated voltage (V), paper: 24 V.
        gear_ratio: Motor revolutions per wheel revolution, paper: 5.6.
        speed_constant_rpm_per_v: Motor speed constant (rpm/V), an assumption.
        nominal_speed_fraction: Nominal speed as a fraction of the no-load speed, an assumption.
        gear_efficiency: Gear efficiency in ``(0, 1]``, an assumption.

    Raises:
        ValueError: On non-finite or non-positive inputs, or a fraction/efficiency above 1.
    """
    fractions = {
        "nominal_speed_fraction": nominal_speed_fraction,
        "gear_efficiency": gear_efficiency,
    }
    check_positive(
        power_w=power_w,
        voltage_v=voltage_v,
        gear_ratio=gear_ratio,
        speed_constant_rpm_per_v=speed_constant_rpm_per_v,
        **fractions,
    )
    for name, value in fractions.items():
        if value > 1.0:
            raise ValueError(f"{name} must be at most 1, got {value!r}")
    nominal_speed_rad_s = speed_constant_rpm_per_v * voltage_v * nominal_speed_fraction
    nominal_speed_rad_s *= 2.0 * math.pi / 60.0
    return float(power_w / nominal_speed_rad_s * gear_ratio * gear_efficiency)


def wheel_inertia_from_parts(
    wheel_mass_kg: float = ASSUMED_WHEEL_MASS_KG,
    wheel_radius_m: float = 0.05,
    rotor_inertia_kg_m2: float = ASSUMED_ROTOR_INERTIA_KG_M2,
    gear_ratio: float = PAPER_GEAR_RATIO,
) -> float:
    """Inertia of one wheel about its axle including the reflected motor rotor (kg·m²).

    ``J_w = ½ m_w ρ² + J_rotor · gear²`` (the wheel as a uniform disk); the defaults (module
    constants) give ``3.1e-4 + 2.0e-4 ≈ 5.2e-4`` kg·m².

    Args:
        wheel_mass_kg: Mass of the wheel with rollers (kg).
        wheel_radius_m: Wheel radius ρ (m), paper: 0.05 m.
        rotor_inertia_kg_m2: Motor rotor inertia (kg·m²).
        gear_ratio: Motor revolutions per wheel revolution, paper: 5.6.

    Raises:
        ValueError: On non-finite or non-positive inputs.
    """
    check_positive(
        wheel_mass_kg=wheel_mass_kg,
        wheel_radius_m=wheel_radius_m,
        rotor_inertia_kg_m2=rotor_inertia_kg_m2,
        gear_ratio=gear_ratio,
    )
    return float(0.5 * wheel_mass_kg * wheel_radius_m**2 + rotor_inertia_kg_m2 * gear_ratio**2)


#: Torque limit at the wheel derived from the paper's motors (N·m), about 0.69.
PAPER_MOTOR_TORQUE_LIMIT_NM = motor_torque_limit_from_rating(
    PAPER_MOTOR_POWER_W, PAPER_MOTOR_VOLTAGE_V, PAPER_GEAR_RATIO
)
#: Wheel plus reflected rotor inertia (kg·m²), about 5.2e-4.
DEFAULT_WHEEL_INERTIA_KG_M2 = wheel_inertia_from_parts()


#: The fields that may be zero; every other number must be positive.
_NON_NEGATIVE_FIELDS = ("speed_loop_ki", "roller_damping_n_s_m")


@dataclass(frozen=True)
class PhysicsParams:
    """Physical parameters of the simulated robot and arena (SI units).

    Args:
        mass_kg: Chassis mass ``m`` (kg); paper Section V, "about 8Kg".
        chassis_radius_m: Radius of the chassis collision circle (m), must enclose the
            wheels; 0.25 m is our choice for a Volksbot-sized base (the chassis moment is that of
            a uniform disk, ``I = ½ m r²``). Unused when ``chassis_box_m`` is given.
        chassis_box_m: Half-length and half-width ``(a, c)`` of a rectangular chassis (m,
            along the body x and y axes), a pymunk ``Poly``, moment ``I = m (a² + c²)/3``;
            ``None`` (the default) for the circle.
        wheel_inertia_kg_m2: Wheel plus reflected rotor inertia ``J_w`` (kg·m²); default
            :func:`wheel_inertia_from_parts`, about 5.2e-4.
        motor_torque_limit_nm: Torque limit ``τ_max`` at the wheel (N·m); default
            :func:`motor_torque_limit_from_rating` of the paper's motors, about 0.69.
        speed_loop_kp: Proportional gain ``k_p`` of the wheel-speed loop (N·m per rad/s), our
            choice for the paper's TMC200 PID board (its gains are not published): with the
            chassis reflected to one wheel (0.006-0.014 kg·m²) the loop's time constant is
            7-17 ms, and a torque-limited step overshoots by under 2 %.
        speed_loop_ki: Integral gain ``k_i`` (N·m per rad), our choice: integral time
            ``k_p/k_i = 0.2`` s, modest like the board's (the paper blames part of its steady
            tracking error on "the limited size of the integral gain"); 0 gives a pure P loop.
        friction_coefficient: Wheel-floor Coulomb coefficient ``μ`` (plastic wheels), 0.8.
        roller_damping_n_s_m: Viscous resistance ``c_r`` of one wheel's free rollers across its
            drive direction (N·s/m), a small value of our choice.
        gravity_m_s2: Gravitational acceleration ``g`` for the wheel loads ``N_i = m g / n``.
        arena_half_size_m: The arena is ``[-h, h]²`` with static walls (m).
        control_period_s: Duration ``T`` of one :meth:`OmniPhysics.step` (s), one env step.
        substeps: Fixed number of physics substeps per control period.

    Raises:
        ValueError: Naming the field, on a non-numeric, non-finite, non-positive (negative for
            ``speed_loop_ki`` and ``roller_damping_n_s_m``) value, ``substeps`` not an integer
            in ``[1, 10000]``, or an arena no larger than the chassis.
    """

    mass_kg: float = PAPER_MASS_KG
    chassis_radius_m: float = 0.25
    chassis_box_m: tuple[float, float] | None = None
    wheel_inertia_kg_m2: float = DEFAULT_WHEEL_INERTIA_KG_M2
    motor_torque_limit_nm: float = PAPER_MOTOR_TORQUE_LIMIT_NM
    speed_loop_kp: float = 0.8
    speed_loop_ki: float = 4.0
    friction_coefficient: float = 0.8
    roller_damping_n_s_m: float = 0.5
    gravity_m_s2: float = 9.81
    arena_half_size_m: float = 3.0
    control_period_s: float = 0.05
    substeps: int = 10

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name in ("substeps", "chassis_box_m"):
                continue
            value = getattr(self, f.name)
            if not is_real_number(value) or not math.isfinite(value):
                raise ValueError(f"{f.name} must be a finite number, got {value!r}")
            value = float(value)
            sign = "non-negative" if f.name in _NON_NEGATIVE_FIELDS else "positive"
            if value < 0.0 or (value == 0.0 and sign == "positive"):
                raise ValueError(f"{f.name} must be {sign}, got {value!r}")
            object.__setattr__(self, f.name, value)
        substeps = self.substeps
        if not is_integer(substeps):
            raise ValueError(f"substeps must be an integer, got {substeps!r}")
        if not 1 <= substeps <= 10_000:
            raise ValueError(f"substeps must be in [1, 10000], got {substeps!r}")
        object.__setattr__(self, "substeps", int(substeps))
        if self.substep_s > MAX_SUBSTEP_S:
            raise ValueError(
                f"control_period_s / substeps = {self.substep_s:g} s exceeds {MAX_SUBSTEP_S} s: "
                "the wall contact needs short substeps (the chassis may move at most one "
                f"substep's travel into a wall); use substeps >= "
                f"{math.ceil(self.control_period_s / MAX_SUBSTEP_S)}"
            )
        if self.chassis_box_m is not None:
            box = self.chassis_box_m
            if not isinstance(box, tuple | list) or len(box) != 2:
                raise ValueError(
                    f"chassis_box_m must be a (half_length, half_width) pair, got {box!r}"
                )
            for value in box:
                if not is_real_number(value) or not math.isfinite(value) or value <= 0.0:
                    raise ValueError(f"chassis_box_m must be two positive numbers, got {box!r}")
            object.__setattr__(self, "chassis_box_m", (float(box[0]), float(box[1])))
        if self.arena_half_size_m <= self.chassis_bounding_radius_m:
            raise ValueError(
                f"arena_half_size_m ({self.arena_half_size_m}) must exceed the chassis' bounding "
                f"radius ({self.chassis_bounding_radius_m}): the chassis would not fit in the arena"
            )

    @property
    def chassis_bounding_radius_m(self) -> float:
        """Radius of the smallest circle about the centre that holds the chassis (m)."""
        if self.chassis_box_m is None:
            return self.chassis_radius_m
        return math.hypot(*self.chassis_box_m)

    @property
    def chassis_moment_kg_m2(self) -> float:
        """The chassis' moment of inertia: ``½ m r²`` (disk) or ``m (a² + c²)/3`` (box)."""
        if self.chassis_box_m is None:
            return 0.5 * self.mass_kg * self.chassis_radius_m**2
        a, c = self.chassis_box_m
        return self.mass_kg * (a * a + c * c) / 3.0

    def chassis_contains(self, x: float, y: float) -> bool:
        """Whether the body-frame point ``(x, y)`` lies strictly inside the chassis."""
        if self.chassis_box_m is None:
            return math.hypot(x, y) < self.chassis_radius_m
        return abs(x) < self.chassis_box_m[0] and abs(y) < self.chassis_box_m[1]

    @property
    def substep_s(self) -> float:
        """Substep length ``h = T / substeps`` (s)."""
        return self.control_period_s / self.substeps
