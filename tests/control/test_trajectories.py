import dataclasses
import warnings

import numpy as np
import pytest

from omni_gym.control.trajectories import (
    MAX_HARMONICS,
    TRAJECTORIES,
    Circle,
    FigureEight,
    FixedPoint,
    RandomCurve,
    RotatingCircle,
    RoundedSquare,
    make_trajectory,
)
from omni_gym.model.robot import OmniRobot

ALL = [
    Circle(),
    RotatingCircle(),
    FigureEight(),
    FixedPoint((0.5, -0.2), 0.3),
    RandomCurve(3),
]
#: C¹ only (the acceleration jumps at the corners), so checked with their own tolerance.
SQUARES = [RoundedSquare(), RoundedSquare(0.8, 0.03, -0.3, (0.5, -0.5), 1.0)]


def derivative_tolerance(traj) -> float:
    """1e-6; across a rounded square's acceleration jump Δa central differences err by h·Δa/2."""
    if isinstance(traj, RoundedSquare):
        return 1e-5 * (traj.speed_m_s**2 / traj.corner_radius_m) / 2 + 1e-7
    return 1e-6


@pytest.mark.parametrize("traj", ALL + SQUARES, ids=lambda t: t.name)
def test_velocities_are_the_derivatives_of_positions(traj) -> None:
    t = np.linspace(0.0, 30.0, 3001)
    ref = traj.sample_many(t)
    h = 1e-5
    plus, minus = traj.sample_many(t + h), traj.sample_many(t - h)
    atol = derivative_tolerance(traj)
    np.testing.assert_allclose((plus.position - minus.position) / (2 * h), ref.velocity, atol=atol)
    np.testing.assert_allclose(
        (plus.heading - minus.heading) / (2 * h), ref.heading_rate, atol=1e-6
    )


@pytest.mark.parametrize("traj", ALL + SQUARES, ids=lambda t: t.name)
def test_sample_agrees_with_sample_many(traj) -> None:
    one = traj.sample(2.5)
    many = traj.sample_many(np.array([2.5]))
    np.testing.assert_array_equal(one.position, many.position[0])
    np.testing.assert_array_equal(one.velocity, many.velocity[0])
    assert one.heading == many.heading[0] and one.heading_rate == many.heading_rate[0]


def test_circle_has_constant_heading_and_radius() -> None:
    ref = Circle(radius_m=1.5, center=(1.0, 2.0)).sample_many(np.linspace(0, 50, 500))
    np.testing.assert_allclose(np.hypot(ref.position[:, 0] - 1.0, ref.position[:, 1] - 2.0), 1.5)
    np.testing.assert_array_equal(ref.heading, 0.0)


def test_default_trajectories_satisfy_feasibility_eqs_28_29() -> None:
    robot = OmniRobot.paper()
    for traj in [*ALL, SQUARES[0]]:
        report = traj.feasibility(robot, 60.0)
        assert report.feasible, (traj.name, report)


def test_feasibility_report_flags_a_too_fast_reference() -> None:
    robot = OmniRobot.paper()
    fast = Circle(angular_speed_rad_s=0.5).feasibility(robot, 20.0)  # 0.5 m/s
    assert not fast.position_feasible
    spin = RotatingCircle(heading_rate_rad_s=2.0).feasibility(robot, 20.0)
    assert not spin.heading_feasible and spin.position_feasible
    # |J_w⁺ φ̇| = (b/ρ) φ̇ for the paper's geometry.
    assert spin.peak_heading_ff_rad_s == pytest.approx(2.0 * 0.2 / 0.05)


def test_random_curve_is_seeded_and_respects_peaks() -> None:
    t = np.linspace(0, 200, 20001)
    a, b, c = (
        RandomCurve(7).sample_many(t),
        RandomCurve(7).sample_many(t),
        RandomCurve(8).sample_many(t),
    )
    np.testing.assert_array_equal(a.position, b.position)
    assert not np.allclose(a.position, c.position)
    np.testing.assert_allclose(a.position[0], 0.0, atol=1e-12)
    assert np.max(np.hypot(a.velocity[:, 0], a.velocity[:, 1])) <= 0.2 * 1.001
    assert np.max(np.abs(a.position)) <= 1.5 * 1.001
    assert np.max(np.abs(a.heading_rate)) <= 0.3 * 1.001


def test_make_trajectory_by_name_and_errors() -> None:
    assert set(TRAJECTORIES) == {
        "circle",
        "circle_rotating",
        "figure_eight",
        "fixed_point",
        "random_curve",
        "rounded_square",
    }
    assert isinstance(make_trajectory("circle", radius_m=2.0), Circle)
    with pytest.raises(ValueError, match="unknown trajectory 'cirle'; valid trajectories: circle"):
        make_trajectory("cirle")
    with pytest.raises(ValueError, match=r"unknown option.*'radius'.*valid options: radius_m"):
        make_trajectory("circle", radius=2.0)


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: Circle(radius_m=0.0), "radius_m"),
        (lambda: Circle(angular_speed_rad_s=float("nan")), "angular_speed_rad_s"),
        (lambda: RandomCurve(seed=-1), "seed"),
        (lambda: FigureEight(amplitude_m=-1.0), "amplitude_m"),
        (lambda: FixedPoint((float("inf"), 0.0)), r"position\[0\] must be finite"),
        (lambda: Circle(center=(0.0, float("nan"))), r"center\[1\] must be finite"),
        (lambda: FigureEight(center=(float("inf"), 0.0)), r"center\[0\] must be finite"),
        (lambda: RoundedSquare(center=(0.0, float("-inf"))), r"center\[1\] must be finite"),
        (lambda: RoundedSquare(1.0, 1.5), r"corner_radius_m must be at most half_side_m \(1\.0\)"),
        (lambda: RoundedSquare(speed_m_s=float("nan")), "speed_m_s"),
    ],
)
def test_bad_parameters_raise(factory, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        factory()


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: Circle(radius_m=True), r"radius_m must be a real number, got True"),
        (lambda: Circle(phase_rad="1.5"), r"phase_rad must be a real number, got '1\.5'"),
        (lambda: FixedPoint((0.0, np.bool_(False))), r"position\[1\] must be a real number"),
        (lambda: RoundedSquare(speed_m_s="0.2"), r"speed_m_s must be a real number"),
        (lambda: RandomCurve(peak_speed_m_s=True), r"peak_speed_m_s must be a real number"),
        (lambda: Circle().sample("1.0"), r"t must be a real number"),
    ],
)
def test_bool_and_string_parameters_are_refused_naming_them(factory, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        factory()


@pytest.mark.parametrize("cls", [Circle, RotatingCircle, FigureEight, FixedPoint, RoundedSquare])
def test_point_parameters_are_declared_and_stored_as_float_pairs(cls) -> None:
    points = [f.name for f in dataclasses.fields(cls) if f.type == "tuple[float, float]"]
    assert points and tuple(points) == cls.POINTS
    traj = cls(**{name: (1, np.float32(2.5)) for name in points})
    for name in points:
        value = getattr(traj, name)
        assert value == (1.0, 2.5) and all(type(v) is float for v in value)


@pytest.mark.parametrize("point", [(1,), (1, 2, 3), 1.0, None, "12", np.zeros(3), np.zeros((2, 2))])
def test_points_that_are_not_pairs_are_refused_naming_them(point) -> None:
    with pytest.raises(ValueError, match=r"^center must be 2 finite numbers \(x, y\), got "):
        Circle(center=point)
    with pytest.raises(ValueError, match=r"^position must be 2 finite numbers \(x, y\), got "):
        FixedPoint(position=point)
    with pytest.raises(ValueError, match=r"^center must be 2 finite numbers \(x, y\), got "):
        make_trajectory("random_curve", center=point)


def test_n_harmonics_takes_numpy_integers_and_is_bounded() -> None:
    t = np.linspace(0.0, 50.0, 101)
    a, b = RandomCurve(n_harmonics=np.int64(4)), RandomCurve(n_harmonics=4)
    np.testing.assert_array_equal(a.sample_many(t).position, b.sample_many(t).position)
    RandomCurve(n_harmonics=MAX_HARMONICS)
    for bad in (0, MAX_HARMONICS + 1, 10**9, True, 2.0):
        with pytest.raises(
            ValueError, match=rf"n_harmonics must be an integer in \[1, 100\], got {bad!r}"
        ):
            RandomCurve(n_harmonics=bad)


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: Circle(radius_m=1e200, angular_speed_rad_s=1e200), r"^Circle\(radius_m=1e\+200, "),
        (lambda: FigureEight(amplitude_m=1e308, center=(1e308, 0.0)), r"amplitude_m=1e\+308"),
        (lambda: RoundedSquare(half_side_m=1e308), r"^RoundedSquare\(half_side_m=1e\+308"),
        (lambda: RandomCurve(peak_speed_m_s=1e308), r"^random_curve\(seed=0, peak_speed_m_s=1e\+3"),
    ],
)
def test_parameters_whose_reference_overflows_are_refused_naming_them(factory, match) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning on the way to the error either
        with pytest.raises(ValueError, match=match + r".* gives a reference that is not finite"):
            factory()


def test_bad_times_raise() -> None:
    with pytest.raises(ValueError, match="finite"):
        Circle().sample(float("nan"))
    with pytest.raises(ValueError, match="1-D"):
        Circle().sample_many(np.zeros((2, 2)))


def test_rounded_square_runs_on_its_square_and_accelerates_only_in_the_corners() -> None:
    sq = RoundedSquare(half_side_m=0.8, corner_radius_m=0.05, speed_m_s=0.25, center=(1.0, 0.0))
    lap = (8 * 0.75 + 2 * np.pi * 0.05) / 0.25
    t = np.linspace(0.0, lap, 20001)
    ref = sq.sample_many(t)
    np.testing.assert_allclose(np.hypot(*ref.velocity.T), 0.25, rtol=1e-12)
    x, y = ref.position[:, 0] - 1.0, ref.position[:, 1]
    assert np.max(np.maximum(np.abs(x), np.abs(y))) == pytest.approx(0.8, rel=1e-9)
    np.testing.assert_allclose(ref.position[0], ref.position[-1], atol=1e-12)  # one lap closes
    accel = np.hypot(*np.diff(ref.velocity, axis=0).T) / np.diff(t)
    assert accel.max() == pytest.approx(0.25**2 / 0.05, rel=1e-2)
    corner = (np.abs(x) > 0.75 + 1e-6) | (np.abs(y) > 0.75 + 1e-6)
    assert np.all(accel[~(corner[:-1] | corner[1:])] < 1e-6)  # straight sides: no acceleration
