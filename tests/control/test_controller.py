import math

import numpy as np
import pytest

from omni_gym.control.controller import (
    HEADING_FIRST,
    MAX_GAIN_PER_S,
    POSITION_FIRST,
    Gains,
    TrackingController,
)
from omni_gym.control.saturation import STRATEGIES
from omni_gym.control.tracking_math import wrap_angle
from omni_gym.control.trajectories import Circle, ReferenceSample
from omni_gym.model.robot import OmniRobot

ROBOT = OmniRobot.paper()


def ref(px=1.0, py=0.5, vx=0.1, vy=-0.05, h=0.3, hr=0.2) -> ReferenceSample:
    return ReferenceSample(0.0, np.array([px, py]), np.array([vx, vy]), h, hr)


def rot(phi: float) -> np.ndarray:
    return np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])


def test_position_first_tasks_are_eqs_30_to_33_in_the_body_frame() -> None:
    gains = Gains(np.array([[1.5, 0.2], [0.2, 0.8]]), 2.5)
    ctrl = TrackingController(ROBOT, gains, "position")
    pose = (0.2, -0.1, 0.7)
    q, e_r, e_phi = ctrl.contributions(pose, ref())
    rt = rot(pose[2]).T
    np.testing.assert_allclose(e_r, [0.8, 0.6])
    assert e_phi == pytest.approx(0.3 - 0.7)
    np.testing.assert_allclose(q[0], ROBOT.J_lv_pinv @ rt @ [0.1, -0.05])  # (30)
    np.testing.assert_allclose(q[1], ROBOT.J_lv_pinv @ rt @ gains.K_r_matrix @ e_r)  # (31)
    np.testing.assert_allclose(q[2], ROBOT.J_w_pinv[:, 0] * 0.2)  # (32)
    np.testing.assert_allclose(q[3], ROBOT.J_w_pinv[:, 0] * 2.5 * e_phi)  # (33)
    assert ctrl.task_names == POSITION_FIRST


def test_heading_first_reorders_as_eqs_36_to_39() -> None:
    pos = TrackingController(ROBOT, priority="position").contributions((0, 0, 0.1), ref())[0]
    head = TrackingController(ROBOT, priority="heading").contributions((0, 0, 0.1), ref())[0]
    np.testing.assert_allclose(head, pos[[2, 3, 0, 1]])
    assert TrackingController(ROBOT, priority="heading").task_names == HEADING_FIRST


def test_unsaturated_law_realises_the_world_velocity_demand() -> None:
    """J_lv q̇ rotated back to the world is ṙ_d + K_r e_r; J_w q̇ is φ̇_d + K_φ e_φ (23)-(25)."""
    fast = OmniRobot.paper(wheel_speed_limit_rad_s=1e9)
    ctrl = TrackingController(fast, Gains(1.2, 1.7))
    pose = (0.3, 0.4, 2.0)
    out = ctrl.compute(pose, ref())
    twist = fast.forward_kinematics(out.wheel_speeds)
    np.testing.assert_allclose(rot(pose[2]) @ twist[:2], np.array([0.1, -0.05]) + 1.2 * out.e_r)
    assert twist[2] == pytest.approx(0.2 + 1.7 * out.e_phi)
    assert np.all(out.scales == 1.0)


def test_task_objects_agree_with_contributions() -> None:
    ctrl = TrackingController(ROBOT, priority="heading")
    pose = (-0.4, 0.2, -2.5)
    q, _, _ = ctrl.contributions(pose, ref())
    tasks = ctrl.tasks(pose, ref())
    assert [t.name for t in tasks] == list(HEADING_FIRST)
    np.testing.assert_allclose(np.stack([t.qdot for t in tasks]), q, atol=1e-12)


@pytest.mark.parametrize("strategy", STRATEGIES)
@pytest.mark.parametrize("priority", ["position", "heading"])
def test_every_strategy_gives_a_command_within_the_limit(strategy: str, priority: str) -> None:
    ctrl = TrackingController(ROBOT, priority=priority, strategy=strategy)  # type: ignore[arg-type]
    out = ctrl.compute((1.5, -1.0, 3.0), Circle().sample(1.0))
    assert np.max(np.abs(out.wheel_speeds)) <= ROBOT.wheel_speed_limit_rad_s * (1 + 1e-9)
    assert out.scales.shape == (4,)
    if strategy == "paper":
        assert out.capacities is not None and out.capacities[0] == ROBOT.wheel_speed_limit_rad_s


def test_heading_error_is_wrapped() -> None:
    ctrl = TrackingController(ROBOT)
    _, e_phi = ctrl.errors((0, 0, 3.0), ref(h=-3.0))
    assert e_phi == pytest.approx(-6.0 + 2 * math.pi)
    for a in np.linspace(-20, 20, 101):
        assert -math.pi <= wrap_angle(a) < math.pi
        assert math.isclose(math.cos(wrap_angle(a)), math.cos(a), abs_tol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"K_r": np.array([[1.0, 2.0], [0.0, 1.0]])}, "symmetric"),
        ({"K_r": np.array([[1.0, 0.0], [0.0, -1.0]])}, "positive definite"),
        ({"K_r": np.ones(3)}, "2x2"),
        ({"K_r": float("nan")}, "NaN"),
        ({"K_phi": 0.0}, "K_phi"),
        ({"K_r": 1e308}, r"K_r must be at most 1e\+06 1/s \(a gain\), got 1e\+308"),
        (
            {"K_r": np.array([[2e6, 0.0], [0.0, 1.0]])},
            r"the largest eigenvalue of K_r \[\[2000000.0, 0.0\], \[0.0, 1.0\]\] must be at most",
        ),
        ({"K_phi": 1.5e6}, r"K_phi must be at most 1e\+06 1/s \(a gain\), got 1500000.0"),
    ],
)
def test_bad_gains_raise(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Gains(**kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize("K_r", [MAX_GAIN_PER_S, np.array([[MAX_GAIN_PER_S, 0.0], [0.0, 1.0]])])
def test_the_largest_gains_allowed_give_finite_commands(K_r: float | np.ndarray) -> None:
    """Gains at :data:`MAX_GAIN_PER_S` construct, and the saturated command is finite."""
    gains = Gains(K_r, MAX_GAIN_PER_S)
    for strategy in STRATEGIES:
        out = TrackingController(ROBOT, gains, strategy=strategy).compute((0.0, 0.0, 0.0), ref())
        assert np.all(np.isfinite(out.wheel_speeds))
        assert np.all(np.isfinite(out.contributions))


def test_bad_configuration_and_pose_raise() -> None:
    with pytest.raises(ValueError, match="unknown strategy 'fancy'"):
        TrackingController(ROBOT, strategy="fancy")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown priority 'speed'"):
        TrackingController(ROBOT, priority="speed")  # type: ignore[arg-type]
    ctrl = TrackingController(ROBOT)
    for bad in (float("nan"), float("inf")):
        with pytest.raises(ValueError, match="pose has NaN or infinite entries"):
            ctrl.compute((0.0, bad, 0.0), ref())
    with pytest.raises(ValueError, match=r"pose must be \(x, y, phi\), got shape \(2,\)"):
        ctrl.compute((0.0, 0.0), ref())


def test_tasks_by_hand_with_a_heading_error_beyond_pi() -> None:
    """Eqs. (30)-(33) from the wheel rows ``ρ q̇_i = d_i·ᴮv − b ω`` with ``d_i = (sin α_i,
    −cos α_i)``, and ``e_φ = φ_d − φ`` wrapped into [−π, π) (−6.4 rad is −6.4 + 2π)."""
    rho, b = 0.05, 0.2
    alphas = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
    k_r, k_phi = 1.3, 2.2
    ctrl = TrackingController(ROBOT, Gains(k_r, k_phi), "position")
    pose = (0.4, -0.3, 3.5)
    sample = ref(px=-0.2, py=0.6, vx=0.07, vy=0.11, h=-2.9, hr=0.25)
    q, e_r, e_phi = ctrl.contributions(pose, sample)
    assert e_phi == pytest.approx(-6.4 + 2.0 * math.pi, rel=1e-12)
    np.testing.assert_allclose(e_r, [-0.6, 0.9], rtol=1e-12)
    c, s = math.cos(pose[2]), math.sin(pose[2])

    def body(vx: float, vy: float) -> tuple[float, float]:
        return c * vx + s * vy, -s * vx + c * vy  # R(φ)ᵀ

    def position(v: tuple[float, float]) -> list[float]:
        return [(math.sin(a) * v[0] - math.cos(a) * v[1]) / rho for a in alphas]

    def heading(w: float) -> list[float]:
        return [-b * w / rho] * 3

    expected = [
        position(body(0.07, 0.11)),  # (30)
        position(body(k_r * -0.6, k_r * 0.9)),  # (31)
        heading(0.25),  # (32)
        heading(k_phi * (-6.4 + 2.0 * math.pi)),  # (33)
    ]
    np.testing.assert_allclose(q, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    ("angle", "wrapped"),
    [
        (math.pi, -math.pi),
        (-math.pi, -math.pi),
        (4.0, 4.0 - 2.0 * math.pi),
        (-7.0, -7.0 + 2.0 * math.pi),
        (13.0, 13.0 - 4.0 * math.pi),
    ],
)
def test_wrap_angle_folds_into_the_half_open_interval(angle: float, wrapped: float) -> None:
    assert wrap_angle(angle) == pytest.approx(wrapped, abs=1e-12)
    assert -math.pi <= wrap_angle(angle) < math.pi
