"""Wheel geometry and kinematics of an omni-directional (Swedish-wheel) robot.

Pure numpy. Frames and signs follow ``DESIGN.md``. A robot is a set of :class:`Wheel` s (any
positions, drive directions, radii and roller angles, :mod:`omni_gym.model.wheel`); each gives
one row of the inverse-kinematics matrix ``IK`` (n×3) that maps the body twist ``(v_x, v_y, ω)``
to the wheel speeds that realise it without slip. The Jacobian of eqs. (9)-(10) is its
pseudo-inverse ``J = IK⁺`` (3×n), split into ``J_lv`` (2×n, eq. 12) and ``J_w`` (1×n, eq. 11).

The paper's robot (:meth:`OmniRobot.paper`) has three omni wheels at angles ``α_i`` = 0°, 120°,
240° and distance ``b`` from the centre, drive directions ``d_i = (sin α_i, −cos α_i)``, so that
``ρ·q̇_i = d_i · ᴮv − b·ω``: this reproduces eqs. (11)-(12) and ``J_lv @ J_w.T = 0`` (eq. 13).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike

from omni_gym.model.wheel import Wheel
from omni_gym.types import FloatArray as FloatArray  # explicit re-export: sim/ imports it here
from omni_gym.validation import check_positive

#: Wheel radius of the paper's Volksbot omni robot, Section V ("5cm radius").
PAPER_WHEEL_RADIUS_M = 0.05
#: Wheel-speed saturation of the paper's experiment, Section V (±8.7 rad/s, set in software).
PAPER_WHEEL_SPEED_LIMIT_RAD_S = 8.7
#: The paper does not give b; 0.2 m is a documented choice of ours, typical of a Volksbot-sized
#: (about 0.45 m across) three-wheel chassis.
PAPER_WHEEL_DISTANCE_M = 0.2
#: Wheel placement of the paper, Section III: three wheels 120° apart, the first at 0°.
PAPER_WHEEL_ANGLES_RAD = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
#: Largest condition number ``σ_max / σ_min`` of a layout's ``IK`` accepted (the catalog's robots
#: have 2.6 to 3.6; three drive directions parallel to within ``ε`` rad give about ``1/ε``).
#: :func:`right_pinv` inverts ``J Jᵀ``, whose condition number is the square: singular in float64
#: beyond about 5e7, about four significant digits left at 1e6.
MAX_LAYOUT_CONDITION = 1e6
#: Range of the singular values of ``IK`` accepted (the catalog's lie in 6.9 to 40): narrow
#: enough that the squares of those of ``J = IK⁺``, which :func:`right_pinv` forms, stay normal
#: float64 numbers (radii of 1e-300 m are well conditioned, but ``J Jᵀ`` underflows to zero).
LAYOUT_SINGULAR_VALUE_RANGE = (1e-100, 1e100)


def right_pinv(matrix: ArrayLike) -> FloatArray:
    """Right pseudo-inverse ``A⁺ = Aᵀ (A Aᵀ)⁻¹`` of a full-row-rank matrix, eq. (22).

    ``A`` is p×n with ``p ≤ n``; ``A⁺`` is n×p with ``A A⁺ = I_p``.

    Raises:
        ValueError: If the matrix is not 2-D, not finite, wider than tall in the wrong way, or
            rank deficient.
    """
    a = np.asarray(matrix, dtype=np.float64)
    if a.ndim != 2:
        raise ValueError(f"right_pinv needs a 2-D matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("right_pinv got a matrix with NaN or infinite entries")
    p, n = a.shape
    if p > n:
        raise ValueError(f"right_pinv needs p <= n rows, got shape {a.shape}")
    gram = a @ a.T
    if np.linalg.matrix_rank(gram) < p:
        raise ValueError(
            f"right_pinv needs a full-row-rank matrix; shape {a.shape} is rank deficient"
        )
    return np.asarray(a.T @ np.linalg.inv(gram), dtype=np.float64)


def _check_conditioning(ik: FloatArray) -> None:
    """Refuse a nearly singular ``IK`` (the two limits above on its singular values)."""
    sv = np.linalg.svd(ik, compute_uv=False)
    condition = float(sv[0] / sv[-1])
    lo, hi = LAYOUT_SINGULAR_VALUE_RANGE
    if condition > MAX_LAYOUT_CONDITION:
        reason = f"exceeds {MAX_LAYOUT_CONDITION:g}"
    elif not (lo <= sv[-1] and sv[0] <= hi):
        reason = f"singular values outside [{lo:g}, {hi:g}]: the Jacobians' squares leave float64"
    else:
        return
    raise ValueError(
        f"the wheel layout is (nearly) singular: its kinematics IK has singular values "
        f"{sv.tolist()}, condition number {condition:.6g} ({reason}); check the wheels' "
        "drive directions (parallel?), positions and radii"
    )


class PerWheel:
    """One :class:`Wheel` attribute of every wheel, as a new float64 array at each access."""

    def __init__(self, attr: str) -> None:
        self.attr = attr

    @overload
    def __get__(self, robot: None, owner: type | None = None) -> PerWheel: ...
    @overload
    def __get__(self, robot: OmniRobot, owner: type | None = None) -> FloatArray: ...
    def __get__(self, robot: OmniRobot | None, owner: type | None = None) -> PerWheel | FloatArray:
        if robot is None:  # read from the class: the descriptor itself, as for a property
            return self
        return np.array([getattr(w, self.attr) for w in robot.wheels], dtype=np.float64)


def _readonly(a: FloatArray) -> FloatArray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class OmniRobot:
    """Kinematic model of a robot on ``n ≥ 3`` Swedish wheels (omni or mecanum).

    Args:
        wheels: The wheels, in the order of the wheel-speed vectors.
        wheel_speed_limit_rad_s: Saturation ``q̇_max`` of every wheel's speed.

    Raises:
        ValueError: On fewer than three wheels, something that is not a :class:`Wheel`, a
            non-finite or non-positive limit, or a layout that cannot produce every body twist
            (rank-deficient or nearly singular kinematics, :data:`MAX_LAYOUT_CONDITION`).

    Example:
        >>> robot = OmniRobot.paper()
        >>> qdot = robot.inverse_kinematics([0.1, 0.0, 0.5])
        >>> bool(np.allclose(robot.forward_kinematics(qdot), [0.1, 0.0, 0.5]))
        True
    """

    wheels: tuple[Wheel, ...]
    wheel_speed_limit_rad_s: float = PAPER_WHEEL_SPEED_LIMIT_RAD_S
    #: Inverse-kinematics matrix (n×3): ``q̇ = IK @ (v_x, v_y, ω)`` in the body frame.
    IK: FloatArray = field(init=False, repr=False, compare=False)
    #: Full Jacobian (3×n), the pseudo-inverse of :attr:`IK`; rows ``[J_lv; J_w]``.
    J: FloatArray = field(init=False, repr=False, compare=False)
    #: Linear-velocity Jacobian (2×n), ``ᴮv_c = J_lv q̇``, eqs. (9) and (12).
    J_lv: FloatArray = field(init=False, repr=False, compare=False)
    #: Angular-velocity Jacobian (1×n), ``ω = J_w q̇``, eqs. (10) and (11).
    J_w: FloatArray = field(init=False, repr=False, compare=False)
    #: Right pseudo-inverse of :attr:`J_lv` (n×2), eq. (22).
    J_lv_pinv: FloatArray = field(init=False, repr=False, compare=False)
    #: Right pseudo-inverse of :attr:`J_w` (n×1), eq. (22).
    J_w_pinv: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        wheels = tuple(self.wheels) if isinstance(self.wheels, list | tuple) else None
        if wheels is None or not all(isinstance(w, Wheel) for w in wheels):
            raise ValueError(f"wheels must be a sequence of Wheel, got {self.wheels!r}")
        object.__setattr__(self, "wheels", wheels)
        if len(wheels) < 3:
            raise ValueError(f"an omni robot needs at least 3 wheels, got {len(wheels)}")
        check_positive(wheel_speed_limit_rad_s=self.wheel_speed_limit_rad_s)
        object.__setattr__(self, "wheel_speed_limit_rad_s", float(self.wheel_speed_limit_rad_s))
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):  # refused below
            ik = np.array(
                [(*w.constrained_direction, w.moment_arm_m) for w in wheels], dtype=np.float64
            ) / np.array([[w.rim_factor_m] for w in wheels])
        infinite = [i for i in range(len(wheels)) if not np.all(np.isfinite(ik[i]))]
        if infinite:
            raise ValueError(
                f"the wheel layout is (nearly) singular: the kinematics rows of wheel(s) "
                f"{infinite} are not finite (radius_m "
                f"{[wheels[i].radius_m for i in infinite]} too small), IK = {ik.tolist()}"
            )
        if np.linalg.matrix_rank(ik) < 3:
            raise ValueError(
                "this wheel layout cannot produce every body twist (rank-deficient "
                f"kinematics: singular values {np.linalg.svd(ik, compute_uv=False).tolist()})"
            )
        _check_conditioning(ik)
        j = _readonly(np.asarray(np.linalg.pinv(ik), dtype=np.float64))
        object.__setattr__(self, "IK", _readonly(ik))
        object.__setattr__(self, "J", j)
        object.__setattr__(self, "J_lv", j[:2])
        object.__setattr__(self, "J_w", j[2:])
        object.__setattr__(self, "J_lv_pinv", _readonly(right_pinv(j[:2])))
        object.__setattr__(self, "J_w_pinv", _readonly(right_pinv(j[2:])))

    @classmethod
    def circular(
        cls,
        wheel_angles_rad: tuple[float, ...] = PAPER_WHEEL_ANGLES_RAD,
        wheel_distance_m: float = PAPER_WHEEL_DISTANCE_M,
        wheel_radius_m: float = PAPER_WHEEL_RADIUS_M,
        wheel_speed_limit_rad_s: float = PAPER_WHEEL_SPEED_LIMIT_RAD_S,
    ) -> OmniRobot:
        """Omni wheels at ``b (cos α_i, sin α_i)``, driving along ``d_i = (sin α_i, −cos α_i)``.

        The paper's kind of robot: ``ρ·q̇_i = d_i · ᴮv − b·ω`` (up to roundoff in ``b``).

        Args:
            wheel_angles_rad: Angle ``α_i`` of each wheel around the centre (body frame,
                counter-clockwise from the body x axis).
            wheel_distance_m: Distance ``b`` of every wheel from the centre.
            wheel_radius_m: Wheel radius ``ρ``.
            wheel_speed_limit_rad_s: Saturation ``q̇_max`` of every wheel's speed.

        Raises:
            ValueError: On non-finite or non-positive lengths, or fewer than three angles.
        """
        check_positive(wheel_distance_m=wheel_distance_m, wheel_radius_m=wheel_radius_m)
        angles = tuple(float(a) for a in wheel_angles_rad)
        if not all(math.isfinite(a) for a in angles):
            raise ValueError(f"wheel_angles_rad must be finite, got {angles}")
        b = float(wheel_distance_m)
        wheels = tuple(
            Wheel((b * math.cos(a), b * math.sin(a)), (math.sin(a), -math.cos(a)), wheel_radius_m)
            for a in angles
        )
        return cls(wheels, wheel_speed_limit_rad_s)

    @classmethod
    def paper(cls, **overrides: Any) -> OmniRobot:
        """The robot of the paper's Section V (ρ = 0.05 m, wheels at 0°, 120°, 240°, 8.7 rad/s).

        Args:
            **overrides: Any argument of :meth:`circular`, e.g. ``wheel_distance_m=0.21``.
        """
        return cls.circular(**overrides)

    @property
    def n_wheels(self) -> int:
        """Number of wheels ``n``."""
        return len(self.wheels)

    #: Drive direction ``d_i`` of each wheel (n×2, body frame).
    wheel_directions = PerWheel("drive_direction")
    #: Roller axis ``a_i`` of each wheel (n×2): traction acts along it.
    constrained_directions = PerWheel("constrained_direction")
    #: Free direction ``e_i`` of each wheel (n×2): its rollers turn for motion along it.
    roller_directions = PerWheel("free_direction")
    #: Contact point ``p_i`` of each wheel (n×2, body frame, metres).
    wheel_positions = PerWheel("position_m")
    #: Radius ``ρ_i`` of each wheel (n, metres).
    wheel_radii = PerWheel("radius_m")
    #: ``ρ_i |sin γ_i|`` of each wheel (n, m): contact speed along ``a_i`` per rad/s.
    rim_factors = PerWheel("rim_factor_m")
    #: ``p_i × a_i`` of each wheel (n, m); ``−b`` for the paper's robot.
    moment_arms = PerWheel("moment_arm_m")
    #: ``p_i × e_i`` of each wheel (n, m); 0 for omni wheels driving tangentially.
    free_moment_arms = PerWheel("free_moment_arm_m")

    @property
    def reach_m(self) -> float:
        """The largest distance of a wheel's contact point from the centre (m)."""
        return float(max(math.hypot(*w.position_m) for w in self.wheels))

    def inverse_kinematics(self, twist: ArrayLike) -> FloatArray:
        """Wheel speeds (rad/s) that realise a body twist without slip.

        Args:
            twist: ``(v_x, v_y, ω)`` in the body frame (m/s, m/s, rad/s), shape ``(..., 3)``.

        Returns:
            Wheel speeds, shape ``(..., n)``.
        """
        t = np.asarray(twist, dtype=np.float64)
        if t.shape[-1:] != (3,):
            raise ValueError(f"twist must have shape (..., 3), got {t.shape}")
        return np.asarray(t @ self.IK.T, dtype=np.float64)

    def forward_kinematics(self, wheel_speeds: ArrayLike) -> FloatArray:
        """Body twist ``(v_x, v_y, ω)`` produced by wheel speeds, eqs. (9)-(10).

        Args:
            wheel_speeds: Wheel speeds (rad/s), shape ``(..., n)``.

        Returns:
            The body twist, shape ``(..., 3)``. For ``n > 3`` wheels this is the least-squares
            twist of possibly inconsistent wheel speeds.
        """
        q = np.asarray(wheel_speeds, dtype=np.float64)
        if q.shape[-1:] != (self.n_wheels,):
            raise ValueError(f"wheel_speeds must have shape (..., {self.n_wheels}), got {q.shape}")
        return np.asarray(q @ self.J.T, dtype=np.float64)

    def with_limit(self, wheel_speed_limit_rad_s: float) -> OmniRobot:
        """A copy of this robot with another wheel-speed limit."""
        return OmniRobot(self.wheels, wheel_speed_limit_rad_s)

    def scaled(self, position_scale: float, radius_scale: float) -> OmniRobot:
        """This robot with every wheel position and radius scaled (a calibration error)."""
        wheels = tuple(w.scaled(position_scale, radius_scale) for w in self.wheels)
        return OmniRobot(wheels, self.wheel_speed_limit_rad_s)
