import math

import numpy as np
import pytest

from omni_gym.benchmark.kinematic import (
    PAPER_INITIAL_POSE,
    compare_strategies,
    format_table,
    main,
    se2_step,
    simulate_kinematic,
)
from omni_gym.control.controller import Gains, TrackingController
from omni_gym.control.trajectories import Circle
from omni_gym.model.robot import OmniRobot

ROBOT = OmniRobot.paper()
DURATION = 40.0
DT = 0.01


def run(priority: str, strategy: str, robot: OmniRobot = ROBOT, pose=PAPER_INITIAL_POSE):
    ctrl = TrackingController(robot, Gains(1.0, 2.0), priority, strategy)  # type: ignore[arg-type]
    return simulate_kinematic(ctrl, Circle(), pose, DURATION, DT)


def first_time_monotone(v: np.ndarray, tol: float) -> int | None:
    """Index after which v never increases by more than tol, or None."""
    rises = np.nonzero(np.diff(v) > tol)[0]
    return 0 if rises.size == 0 else int(rises[-1] + 1)


def test_the_paper_case_saturates_the_wheels() -> None:
    ctrl = TrackingController(ROBOT, Gains(1.0, 2.0), "position", "paper")
    q, _, _ = ctrl.contributions(PAPER_INITIAL_POSE, Circle().sample(0.0))
    assert np.max(np.abs(q[1])) > 3 * ROBOT.wheel_speed_limit_rad_s  # feedback alone
    roll = run("position", "paper")
    assert np.min(roll.scales[:, 1]) < 0.3 and np.all(roll.scales[:50, 3] == 0.0)


@pytest.mark.parametrize("strategy", ["paper", "margin", "sns"])
@pytest.mark.parametrize(
    ("priority", "high", "low"), [("position", "V1", "V2"), ("heading", "V2", "V1")]
)
def test_the_high_priority_lyapunov_function_never_increases_and_the_low_one_after_finite_time(
    priority: str, high: str, low: str, strategy: str
) -> None:
    # V1 (position) and V2 (heading) of eqs. (30)-(39): the high-priority one is non-increasing
    # from the start; the low-priority one converges after a finite time t* (eq. 35).
    roll = run(priority, strategy)
    v_high, v_low = getattr(roll, high), getattr(roll, low)
    assert np.max(np.abs(roll.wheel_cmd)) <= ROBOT.wheel_speed_limit_rad_s * (1 + 1e-12)
    assert np.max(np.diff(v_high)) <= 1e-9 * v_high[0]
    k_star = first_time_monotone(v_low, 1e-9 * v_low[0])
    assert k_star is not None and roll.t[k_star] < DURATION / 2
    assert roll.position_error[-1] < 1e-3
    assert abs(roll.e_phi[-1]) < 1e-3


def test_high_priority_task_converges_first() -> None:
    pos_first, head_first = run("position", "paper"), run("heading", "paper")

    def settle(err: np.ndarray) -> float:
        above = np.nonzero(err > 0.05 * err[0])[0]
        return float(pos_first.t[above[-1] + 1])

    assert settle(pos_first.position_error) < settle(head_first.position_error)
    assert settle(np.abs(head_first.e_phi)) < settle(np.abs(pos_first.e_phi))


def test_without_saturation_errors_decay_at_the_rates_of_eq_26() -> None:
    fast = OmniRobot.paper(wheel_speed_limit_rad_s=1e6)
    k_r, k_phi = 1.0, 2.0
    ctrl = TrackingController(fast, Gains(k_r, k_phi), "position", "paper")
    roll = simulate_kinematic(ctrl, Circle(), PAPER_INITIAL_POSE, 5.0, 0.001)
    assert np.all(roll.scales == 1.0)
    t = roll.t
    # ‖e_r‖ = ‖e_r(0)‖ e^{−K_r t} and |e_φ| = |e_φ(0)| e^{−K_φ t} solve V̇ of eq. (26).
    rate_r = -np.polyfit(t, np.log(roll.position_error), 1)[0]
    rate_phi = -np.polyfit(t, np.log(np.abs(roll.e_phi)), 1)[0]
    assert rate_r == pytest.approx(k_r, rel=0.01)
    assert rate_phi == pytest.approx(k_phi, rel=0.01)
    # V̇ = −e_rᵀ K_r K_r e_r − (K_φ e_φ)² (eq. 26), checked by finite differences.
    vdot = np.diff(roll.V1 + roll.V2) / 0.001
    e_mid = 0.5 * (roll.e_r[1:] + roll.e_r[:-1])
    phi_mid = 0.5 * (roll.e_phi[1:] + roll.e_phi[:-1])
    predicted = -(k_r**2) * np.sum(e_mid**2, axis=1) - (k_phi * phi_mid) ** 2
    np.testing.assert_allclose(vdot, predicted, rtol=0.01, atol=1e-6)


@pytest.mark.parametrize("pose", [PAPER_INITIAL_POSE, (0.0, 0.0, math.pi)])
def test_clip_visibly_corrupts_the_high_priority_task(pose) -> None:
    """The cascade only scales the position feedback; clipping bends its direction."""
    k_r = Gains(1.0, 2.0).K_r_matrix
    paper = run("position", "paper", pose=pose).position_feedback_direction_error(k_r)
    clip = run("position", "clip", pose=pose).position_feedback_direction_error(k_r)
    assert np.max(paper) < 1e-6
    assert np.degrees(np.max(clip)) > 10.0


def test_clip_steals_capacity_from_the_high_priority_heading() -> None:
    """Heading first: the heading feedback fits alone, so the cascade executes it in full."""
    paper, clip = run("heading", "paper"), run("heading", "clip")
    k_phi = 2.0
    ratios = []
    for roll in (paper, clip):
        e = roll.e_phi[:-1]
        realised = roll.twist_applied[:, 2] - roll.ref_heading_rate
        fits = (np.abs(ROBOT.J_w_pinv[0, 0] * k_phi * e) < 8.7) & (np.abs(e) > 1e-3)
        ratios.append(realised[fits] / (k_phi * e[fits]))
    np.testing.assert_allclose(ratios[0], 1.0, atol=1e-9)
    assert np.min(ratios[1]) < 0.9


def test_se2_step_is_exact_for_a_constant_twist() -> None:
    # Driving forward while turning traces a circle of radius v/ω.
    v, w = 0.3, 0.6
    pose = np.array([0.0, 0.0, 0.0])
    for _ in range(100):
        pose = se2_step(pose, (v, 0.0, w), 0.05)
    t = 5.0
    expected = [v / w * math.sin(w * t), v / w * (1 - math.cos(w * t)), w * t]
    np.testing.assert_allclose(pose, expected, atol=1e-12)


def test_calibration_mismatch_leaves_a_residual_error() -> None:
    plant = OmniRobot.paper(wheel_radius_m=0.05 * 0.95, wheel_distance_m=0.2 * 1.05)
    ctrl = TrackingController(ROBOT, Gains(1.0, 2.0), "position", "paper")
    roll = simulate_kinematic(ctrl, Circle(), PAPER_INITIAL_POSE, DURATION, DT, plant=plant)
    exact = run("position", "paper")
    assert roll.position_error[-1] > 10 * exact.position_error[-1]


def test_bad_simulation_arguments_raise() -> None:
    ctrl = TrackingController(ROBOT)
    with pytest.raises(ValueError, match="duration_s"):
        simulate_kinematic(ctrl, Circle(), (0, 0, 0), -1.0)
    with pytest.raises(ValueError, match="dt_s"):
        simulate_kinematic(ctrl, Circle(), (0, 0, 0), 1.0, float("nan"))
    with pytest.raises(ValueError, match=r"initial_pose must have shape \(3,\), got shape \(2,\)"):
        simulate_kinematic(ctrl, Circle(), (0, 0), 1.0)
    for pose in ((True, 0.0, 0.0), ("1.0", 0.0, 0.0)):  # numpy read them as 1.0
        with pytest.raises(ValueError, match=r"initial_pose must be 3 real numbers, got"):
            simulate_kinematic(ctrl, Circle(), pose, 1.0)
    with pytest.raises(ValueError, match=r"initial_pose must be finite \(no NaN or inf\)"):
        simulate_kinematic(ctrl, Circle(), (0.0, math.inf, 0.0), 1.0)


def test_comparison_table_and_main(capsys: pytest.CaptureFixture[str]) -> None:
    rows = compare_strategies(duration_s=5.0, dt_s=0.05)
    assert len(rows) == 10
    table = format_table(rows)
    assert table.splitlines()[0].startswith("| strategy | priority | rms_pos_m")
    assert main(["--duration", "2", "--dt", "0.05"]) == 0
    assert "| sns | heading |" in capsys.readouterr().out


def test_feedback_direction_error_has_libm_bits_on_every_cpu() -> None:
    """Each angle is libm's ``atan2`` of the cross and dot products, bit for bit.

    numpy's ``arctan2`` takes a SIMD path on AVX-512 CPUs that rounds some values otherwise.
    """
    k_r = Gains(1.0, 2.0).K_r_matrix
    roll = run("position", "clip")
    got = roll.position_feedback_direction_error(k_r)
    want = roll.e_r[:-1] @ np.asarray(k_r).T
    c, s = np.cos(roll.pose[:-1, 2]), np.sin(roll.pose[:-1, 2])
    vx, vy = roll.twist_applied[:, 0], roll.twist_applied[:, 1]
    real_x = c * vx - s * vy - roll.ref_velocity[:, 0]
    real_y = s * vx + c * vy - roll.ref_velocity[:, 1]
    expected = [
        abs(math.atan2(w[0] * ry - w[1] * rx, w[0] * rx + w[1] * ry))
        for w, rx, ry in zip(want.tolist(), real_x.tolist(), real_y.tolist(), strict=True)
    ]
    assert got.tolist() == expected
