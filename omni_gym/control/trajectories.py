"""Reference trajectories with analytic derivatives.

A reference gives, at time ``t``, the desired position ``r_d`` (world frame, m), its velocity
``ṙ_d`` (m/s), the desired heading ``φ_d`` (rad) and its rate ``φ̇_d`` (rad/s): what the
tracking law (23)-(25) needs. Every trajectory can report its peak feed-forward wheel speeds
against the feasibility conditions (28)-(29), which require each feed-forward term alone to stay
below half the wheel-speed limit.
"""

from __future__ import annotations

import inspect
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from omni_gym.model.robot import OmniRobot
from omni_gym.types import FloatArray
from omni_gym.validation import is_integer, is_real_number

#: Most sinusoids per coordinate of a :class:`RandomCurve` (the defaults use 3; building one
#: scans 12001 instants per harmonic, under half a second for 100, minutes for thousands).
MAX_HARMONICS = 100
#: The instants at which a new trajectory's reference is checked to be finite (s).
_CHECK_TIMES = np.linspace(0.0, 600.0, 241)


@dataclass(frozen=True)
class ReferenceSample:
    """The reference at one instant.

    Attributes:
        t: Time (s).
        position: ``r_d`` in the world frame (m), shape (2,).
        velocity: ``ṙ_d`` in the world frame (m/s), shape (2,).
        heading: ``φ_d`` (rad), not wrapped.
        heading_rate: ``φ̇_d`` (rad/s).
    """

    t: float
    position: FloatArray
    velocity: FloatArray
    heading: float
    heading_rate: float


@dataclass(frozen=True)
class ReferenceArrays:
    """The reference sampled at many instants (arrays with a leading time axis)."""

    t: FloatArray
    position: FloatArray
    velocity: FloatArray
    heading: FloatArray
    heading_rate: FloatArray


@dataclass(frozen=True)
class FeasibilityReport:
    """Peak feed-forward wheel speeds against conditions (28)-(29).

    Attributes:
        peak_position_ff_rad_s: ``max_t ‖J_lv⁺ ᴮṙ_d(t)‖∞``, the left side of eq. (28), with
            ``ᴮṙ_d = R(φ_d)ᵀ ṙ_d`` (the velocity in the body frame of a robot on the reference).
        peak_heading_ff_rad_s: ``max_t ‖J_w⁺ φ̇_d(t)‖∞``, the left side of eq. (29).
        half_limit_rad_s: ``q̇_max / 2``, the right side of both.
    """

    peak_position_ff_rad_s: float
    peak_heading_ff_rad_s: float
    half_limit_rad_s: float

    @property
    def position_feasible(self) -> bool:
        """Whether eq. (28) holds."""
        return self.peak_position_ff_rad_s < self.half_limit_rad_s

    @property
    def heading_feasible(self) -> bool:
        """Whether eq. (29) holds."""
        return self.peak_heading_ff_rad_s < self.half_limit_rad_s

    @property
    def feasible(self) -> bool:
        """Whether both feasibility conditions (28)-(29) hold."""
        return self.position_feasible and self.heading_feasible


def _check_finite(name: str, value: float) -> float:
    if not is_real_number(value):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value}")
    return v


def _check_positive(name: str, value: float) -> float:
    v = _check_finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be positive, got {value}")
    return v


def _check_point(name: str, point: object) -> tuple[float, float]:
    if not (isinstance(point, list | tuple) and len(point) == 2) and not (
        isinstance(point, np.ndarray) and point.shape == (2,)
    ):
        raise ValueError(f"{name} must be 2 finite numbers (x, y), got {point!r}")
    return (_check_finite(f"{name}[0]", point[0]), _check_finite(f"{name}[1]", point[1]))


def _linear_heading(heading: float, rate: float, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``φ_d(t) = φ0 + φ̇ t`` and its constant rate ``φ̇``, at times ``t``."""
    return heading + rate * t, np.full_like(t, rate)


class Trajectory(ABC):
    """A reference trajectory: position and heading with analytic first derivatives.

    The concrete trajectories are dataclasses of their parameters, which :meth:`__post_init__`
    stores as floats: finite reals (no bool or string), two in ``POINTS``, positive in ``POSITIVE``.
    Parameters whose reference overflows float64 within 600 s are refused (``ValueError``).
    """

    #: Registry name, used by :func:`make_trajectory` and env configs.
    name: ClassVar[str] = ""
    #: The parameters that are points ``(x, y)`` in the world frame (m), and those positive.
    POINTS: ClassVar[tuple[str, ...]] = ("center",)
    POSITIVE: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if f.name in self.POINTS:
                value = _check_point(f.name, value)
            elif f.name in self.POSITIVE:
                value = _check_positive(f.name, value)
            else:
                value = _check_finite(f.name, value)
            setattr(self, f.name, value)
        self._check_reference(repr(self))

    def _check_reference(self, params: str) -> None:
        """``ValueError`` naming ``params`` if the reference overflows float64 within 600 s."""
        with np.errstate(over="ignore", invalid="ignore"):  # the overflow is the error
            finite = all(np.isfinite(a).all() for a in self._evaluate(_CHECK_TIMES))
        if not finite:
            raise ValueError(
                f"{params} gives a reference that is not finite (its parameters' products "
                "overflow float64)"
            )

    @abstractmethod
    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Position (T,2), velocity (T,2), heading (T,), heading rate (T,) at times ``t`` (T,)."""

    def sample(self, t: float) -> ReferenceSample:
        """The reference at time ``t`` (s)."""
        tt = _check_finite("t", t)
        p, v, h, hr = self._evaluate(np.array([tt]))
        return ReferenceSample(tt, p[0], v[0], float(h[0]), float(hr[0]))

    def sample_many(self, t: ArrayLike) -> ReferenceArrays:
        """The reference at each time of a 1-D array ``t`` (s)."""
        tt = np.asarray(t, dtype=np.float64)
        if tt.ndim != 1:
            raise ValueError(f"t must be a 1-D array of times, got shape {tt.shape}")
        if not np.all(np.isfinite(tt)):
            raise ValueError("t has NaN or infinite times")
        p, v, h, hr = self._evaluate(tt)
        return ReferenceArrays(tt, p, v, h, hr)

    def feasibility(
        self, robot: OmniRobot, duration_s: float, dt_s: float = 0.01
    ) -> FeasibilityReport:
        """Peak feed-forward wheel speeds over ``[0, duration_s]`` against eqs. (28)-(29).

        Args:
            robot: The robot whose Jacobians and limit apply.
            duration_s: Length of the window to scan (s).
            dt_s: Sampling step of the scan (s).
        """
        duration = _check_positive("duration_s", duration_s)
        dt = _check_positive("dt_s", dt_s)
        ref = self.sample_many(np.arange(0.0, duration + 0.5 * dt, dt))
        c, s = np.cos(ref.heading), np.sin(ref.heading)
        v_body = np.stack(
            [c * ref.velocity[:, 0] + s * ref.velocity[:, 1],
             -s * ref.velocity[:, 0] + c * ref.velocity[:, 1]],
            axis=1
        )  # fmt: skip
        q_pos = v_body @ robot.J_lv_pinv.T
        q_head = ref.heading_rate[:, None] * robot.J_w_pinv.T
        return FeasibilityReport(
            float(np.max(np.abs(q_pos))),
            float(np.max(np.abs(q_head))),
            0.5 * robot.wheel_speed_limit_rad_s,
        )


@dataclass(eq=False)
class Circle(Trajectory):
    """A circle traversed at constant speed, with constant or linearly rotating heading.

    ``r_d(t) = c + R (cos(θ0 + Ωt), sin(θ0 + Ωt))`` and ``φ_d(t) = φ0 + φ̇ t``. The paper's
    Fig. 2 experiment uses a circle with constant heading (``heading_rate_rad_s = 0``).

    Args:
        radius_m: Circle radius ``R``.
        angular_speed_rad_s: Angular rate ``Ω`` around the centre (positive: counter-clockwise).
        center: Centre ``c`` in the world frame.
        phase_rad: Start angle ``θ0``.
        heading_rad: Heading ``φ0`` at ``t = 0``.
        heading_rate_rad_s: Constant heading rate ``φ̇``.
    """

    name = "circle"
    POSITIVE = ("radius_m",)

    radius_m: float = 1.0
    angular_speed_rad_s: float = 0.15
    center: tuple[float, float] = (0.0, 0.0)
    phase_rad: float = 0.0
    heading_rad: float = 0.0
    heading_rate_rad_s: float = 0.0

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        r, w = self.radius_m, self.angular_speed_rad_s
        theta = self.phase_rad + w * t
        c, s = np.cos(theta), np.sin(theta)
        pos = np.stack([self.center[0] + r * c, self.center[1] + r * s], axis=1)
        vel = np.stack([-r * w * s, r * w * c], axis=1)
        return pos, vel, *_linear_heading(self.heading_rad, self.heading_rate_rad_s, t)


@dataclass(eq=False)
class RotatingCircle(Circle):
    """The circle with a heading that rotates at a constant rate (default 0.5 rad/s)."""

    name = "circle_rotating"

    heading_rate_rad_s: float = 0.5


@dataclass(eq=False)
class FigureEight(Trajectory):
    """A figure-eight (lemniscate of Gerono) with heading along or fixed.

    ``r_d(t) = c + (A sin Ωt, (A/2) sin 2Ωt)``; the heading is constant ``φ0`` or, with
    ``heading_rate_rad_s``, rotates at that constant rate.

    Args:
        amplitude_m: Half-width ``A`` of the eight.
        angular_speed_rad_s: ``Ω``; one lap takes ``2π/Ω`` seconds.
        center: Centre in the world frame.
        heading_rad: Heading at ``t = 0``.
        heading_rate_rad_s: Constant heading rate.
    """

    name = "figure_eight"
    POSITIVE = ("amplitude_m",)

    amplitude_m: float = 1.0
    angular_speed_rad_s: float = 0.15
    center: tuple[float, float] = (0.0, 0.0)
    heading_rad: float = 0.0
    heading_rate_rad_s: float = 0.0

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        a, w = self.amplitude_m, self.angular_speed_rad_s
        pos = np.stack(
            [self.center[0] + a * np.sin(w * t), self.center[1] + 0.5 * a * np.sin(2 * w * t)],
            axis=1,
        )
        vel = np.stack([a * w * np.cos(w * t), a * w * np.cos(2 * w * t)], axis=1)
        return pos, vel, *_linear_heading(self.heading_rad, self.heading_rate_rad_s, t)


@dataclass(eq=False)
class FixedPoint(Trajectory):
    """Regulation to a fixed pose: ``ṙ_d = 0`` and ``φ̇_d = 0``.

    Args:
        position: Target position in the world frame (m).
        heading_rad: Target heading (rad).
    """

    name = "fixed_point"
    POINTS = ("position",)

    position: tuple[float, float] = (0.0, 0.0)
    heading_rad: float = 0.0

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        n = t.shape[0]
        pos = np.tile(np.asarray(self.position, dtype=np.float64), (n, 1))
        return pos, np.zeros((n, 2)), np.full(n, self.heading_rad), np.zeros(n)


class RandomCurve(Trajectory):
    """A seeded random smooth curve: a sum of sinusoids in x, y and heading.

    Each coordinate is ``Σ_k a_k sin(ω_k t + ψ_k)`` with ``n_harmonics`` random frequencies in
    ``[0.5, 1.5]·base_frequency_rad_s``, the amplitudes rescaled to the requested peaks (up to
    the sampling of the scan), which keeps eqs. (28)-(29) controllable; a curve that would leave
    the square ``[−max_extent_m, max_extent_m]²`` around its centre within ``extent_horizon_s``
    shrinks in x-y (and in speed) to fit the arena.

    Args:
        seed: Seed of the curve's shape; the same seed gives the same curve.
        peak_speed_m_s: Largest ``‖ṙ_d‖`` over ``extent_horizon_s``.
        peak_heading_rate_rad_s: Largest ``|φ̇_d|``.
        n_harmonics: Sinusoids per coordinate, at most :data:`MAX_HARMONICS`.
        base_frequency_rad_s: Typical angular frequency of the harmonics.
        center: Offset of the curve in the world frame.
        max_extent_m: Half-width of the square the curve stays in.
        extent_horizon_s: Time window over which the peaks and the extent are scanned.
    """

    name = "random_curve"

    @np.errstate(over="ignore", invalid="ignore")  # an overflow is refused by _check_reference
    def __init__(
        self,
        seed: int = 0,
        peak_speed_m_s: float = 0.2,
        peak_heading_rate_rad_s: float = 0.3,
        n_harmonics: int = 3,
        base_frequency_rad_s: float = 0.2,
        center: tuple[float, float] = (0.0, 0.0),
        max_extent_m: float = 1.5,
        extent_horizon_s: float = 600.0,
    ) -> None:
        if not is_integer(seed) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        if not is_integer(n_harmonics) or not 1 <= n_harmonics <= MAX_HARMONICS:
            raise ValueError(
                f"n_harmonics must be an integer in [1, {MAX_HARMONICS}], got {n_harmonics!r}"
            )
        self.seed = int(seed)
        self.peak_speed_m_s = _check_positive("peak_speed_m_s", peak_speed_m_s)
        self.peak_heading_rate_rad_s = _check_finite(
            "peak_heading_rate_rad_s", peak_heading_rate_rad_s
        )
        if self.peak_heading_rate_rad_s < 0.0:
            raise ValueError(f"peak_heading_rate_rad_s must be >= 0, got {peak_heading_rate_rad_s}")
        w0 = _check_positive("base_frequency_rad_s", base_frequency_rad_s)
        self.center = _check_point("center", center)
        rng = np.random.default_rng(self.seed)
        self._freq = w0 * rng.uniform(0.5, 1.5, size=(3, n_harmonics))
        self._phase = rng.uniform(-math.pi, math.pi, size=(3, n_harmonics))
        amp = rng.uniform(0.5, 1.0, size=(3, n_harmonics))
        # Scale the amplitudes so the scanned peaks equal the requested ones.
        scan = np.linspace(0.0, _check_positive("extent_horizon_s", extent_horizon_s), 12001)
        d = self._derivatives(amp, scan)
        amp[:2] *= self.peak_speed_m_s / float(np.max(np.hypot(d[0], d[1])))
        amp[2] *= self.peak_heading_rate_rad_s / float(np.max(np.abs(d[2])))
        self._amp = amp
        extent = _check_positive("max_extent_m", max_extent_m)
        peak = float(np.max(np.abs(self._evaluate(scan)[0] - np.asarray(self.center))))
        if peak > extent:
            amp[:2] *= extent / peak
        self._check_reference(
            f"random_curve(seed={seed!r}, peak_speed_m_s={peak_speed_m_s!r}, "
            f"peak_heading_rate_rad_s={peak_heading_rate_rad_s!r}, "
            f"base_frequency_rad_s={base_frequency_rad_s!r}, center={center!r})"
        )

    def _derivatives(self, amp: FloatArray, t: FloatArray) -> FloatArray:
        arg = self._freq[:, :, None] * t[None, None, :] + self._phase[:, :, None]
        return np.asarray(np.sum(amp[:, :, None] * self._freq[:, :, None] * np.cos(arg), axis=1))

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        arg = self._freq[:, :, None] * t[None, None, :] + self._phase[:, :, None]
        # Minus the value at t = 0: the curve starts at its centre.
        value0 = np.sum(self._amp * np.sin(self._phase), axis=1)
        value = np.sum(self._amp[:, :, None] * np.sin(arg), axis=1) - value0[:, None]
        rate = self._derivatives(self._amp, t)
        pos = np.stack([self.center[0] + value[0], self.center[1] + value[1]], axis=1)
        return pos, np.stack([rate[0], rate[1]], axis=1), value[2], rate[2]


@dataclass(eq=False)
class RoundedSquare(Trajectory):
    """A square with rounded corners, driven at constant speed with constant heading.

    The square of side ``2h`` around ``c`` with quarter-circle corners of radius ``r_c``: four
    straight sides of length ``2(h − r_c)`` and four arcs, counter-clockwise from the middle of
    the right side, arc length ``s = v t`` (one lap ``8(h − r_c) + 2π r_c``). On the sides the
    reference has no acceleration, on the corners ``v²/r_c``, switched on and off at once: a
    step the wheels can follow only as fast as their acceleration allows.

    Args:
        half_side_m: Half the side ``h``.
        corner_radius_m: Corner radius ``r_c`` in ``(0, h]`` (``h``: a circle).
        speed_m_s: Path speed ``v``.
        center: Centre ``c`` in the world frame.
        heading_rad: The constant heading.
    """

    name = "rounded_square"
    POSITIVE = ("half_side_m", "corner_radius_m")

    half_side_m: float = 1.0
    corner_radius_m: float = 0.15
    speed_m_s: float = 0.2
    center: tuple[float, float] = (0.0, 0.0)
    heading_rad: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.corner_radius_m > self.half_side_m:
            raise ValueError(
                f"corner_radius_m must be at most half_side_m ({self.half_side_m}), got "
                f"{self.corner_radius_m!r}"
            )

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        h, rc, v = self.half_side_m, self.corner_radius_m, self.speed_m_s
        side = 2.0 * (h - rc)
        quarter = side + 0.5 * np.pi * rc  # one side and one corner
        s = np.mod(v * t + 0.5 * side, 4.0 * quarter)  # t = 0: the middle of the right side
        k = np.floor(s / quarter)
        u = s - k * quarter
        on_side = u < side
        theta = np.where(on_side, 0.0, (u - side) / rc)
        # Quadrant k = 0 (right side, then the upper-right corner), rotated by k·π/2.
        lx = np.where(on_side, h, (h - rc) + rc * np.cos(theta))
        ly = np.where(on_side, -(h - rc) + u, (h - rc) + rc * np.sin(theta))
        direction = 1.0 if v >= 0.0 else -1.0
        lvx = np.where(on_side, 0.0, -abs(v) * np.sin(theta)) * direction
        lvy = np.where(on_side, abs(v), abs(v) * np.cos(theta)) * direction
        c, sn = np.cos(0.5 * np.pi * k), np.sin(0.5 * np.pi * k)
        pos = np.stack([self.center[0] + c * lx - sn * ly, self.center[1] + sn * lx + c * ly], 1)
        vel = np.stack([c * lvx - sn * lvy, sn * lvx + c * lvy], axis=1)
        return pos, vel, np.full_like(t, self.heading_rad), np.zeros_like(t)


TRAJECTORIES: dict[str, type[Trajectory]] = {
    cls.name: cls
    for cls in (Circle, RotatingCircle, FigureEight, FixedPoint, RandomCurve, RoundedSquare)
}


def make_trajectory(name: str, **kwargs: Any) -> Trajectory:
    """Build a trajectory by its registry name.

    Args:
        name: A key of :data:`TRAJECTORIES`.
        **kwargs: Constructor arguments of that trajectory.

    Raises:
        ValueError: On an unknown name or an argument the trajectory does not take.
    """
    if name not in TRAJECTORIES:
        raise ValueError(
            f"unknown trajectory {name!r}; valid trajectories: {', '.join(TRAJECTORIES)}"
        )
    cls = TRAJECTORIES[name]
    params = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    unknown = sorted(set(kwargs) - set(params))
    if unknown:
        raise ValueError(
            f"unknown option(s) {', '.join(map(repr, unknown))} for trajectory {name!r}; "
            f"valid options: {', '.join(params)}"
        )
    return cls(**kwargs)
