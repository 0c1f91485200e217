"""Saturation on redundant robots (issue 10, point 3): consistent wheel speeds.

With more wheels than body degrees of freedom the command must lie in ``range(IK)``, or the
wheels fight. Every strategy but ``clip`` keeps ``‖(I − IK·IK⁺) q̇‖∞ ≤ 1e-9 q̇_max``; ``sns``
works on the body twist, not in the wheels' null space.
"""

from __future__ import annotations

import numpy as np
import pytest
from redundant_robots import (
    MECANUM_LIMIT,
    OMNI4,
    inconsistency,
    mecanum_ik,
    random_twists,
    twist_tasks,
    worst_through_layer,
)

from omni_gym.control.controller import TrackingController
from omni_gym.control.safety import SafetyLayer
from omni_gym.control.saturation import saturate, saturate_contributions
from omni_gym.control.trajectories import ReferenceSample
from omni_gym.model.robot import OmniRobot

CONSISTENT = ("uniform", "paper", "margin", "sns")


@pytest.mark.parametrize("strategy", CONSISTENT)
def test_every_strategy_but_clip_keeps_omni4_consistent_through_the_layer(strategy: str) -> None:
    assert worst_through_layer(OMNI4, strategy, 400) <= 1e-9


def test_clip_breaks_the_consistency_that_the_others_keep() -> None:
    assert worst_through_layer(OMNI4, "clip", 400) > 1e-3


@pytest.mark.parametrize("strategy", CONSISTENT)
@pytest.mark.parametrize("position_first", [True, False])
def test_mecanum_commands_are_consistent_for_every_strategy_but_clip(
    strategy: str, position_first: bool
) -> None:
    ik = mecanum_ik()
    rng = np.random.default_rng(11)
    cmd, ff = random_twists(rng, 300)
    for c, f in zip(cmd, ff, strict=True):
        tasks = twist_tasks(ik, c, f, position_first)
        if strategy == "sns":
            res = saturate(tasks, MECANUM_LIMIT, "sns", ik=ik)
        else:
            q = np.array([t.qdot for t in tasks])
            res = saturate_contributions(q, MECANUM_LIMIT, strategy)  # type: ignore[arg-type]
        assert np.abs(res.qdot).max() <= MECANUM_LIMIT
        assert inconsistency(ik, res.qdot) <= 1e-9 * MECANUM_LIMIT


def test_wheel_space_sns_would_make_the_wheels_fight() -> None:
    """Without ``ik``, SNS holds saturated wheels by null-space motion: inconsistent on omni4."""
    rng = np.random.default_rng(12)
    cmd, ff = random_twists(rng, 200)
    worst_joint, worst_twist = 0.0, 0.0
    for c, f in zip(cmd, ff, strict=True):
        tasks = twist_tasks(OMNI4.IK, c, f, True)
        joint = saturate(tasks, OMNI4.wheel_speed_limit_rad_s, "sns").qdot
        twist = saturate(tasks, OMNI4.wheel_speed_limit_rad_s, "sns", ik=OMNI4.IK).qdot
        worst_joint = max(worst_joint, inconsistency(OMNI4.IK, joint))
        worst_twist = max(worst_twist, inconsistency(OMNI4.IK, twist))
    assert worst_joint > 0.1 and worst_twist <= 1e-9 * OMNI4.wheel_speed_limit_rad_s


def test_twist_sns_executes_the_top_task_at_least_as_fully_as_margin() -> None:
    ik = mecanum_ik()
    rng = np.random.default_rng(13)
    cmd, ff = random_twists(rng, 300)
    gained = 0
    for c, f in zip(cmd, ff, strict=True):
        tasks = twist_tasks(ik, c, f, True)
        sns = saturate(tasks, MECANUM_LIMIT, "sns", ik=ik)
        margin = saturate(tasks, MECANUM_LIMIT, "margin")
        assert sns.scales[0] >= margin.scales[0] - 1e-12
        gained += int(sns.scales[0] > margin.scales[0] + 1e-6)
    assert gained > 0  # the twist freedom (rotation) does hold saturated wheels


def test_three_wheels_sns_with_ik_is_bit_identical_to_without() -> None:
    r = OmniRobot.paper()
    rng = np.random.default_rng(14)
    cmd, ff = random_twists(rng, 300)
    for c, f in zip(cmd, ff, strict=True):
        tasks = twist_tasks(r.IK, c, f, False)
        a = saturate(tasks, r.wheel_speed_limit_rad_s, "sns")
        b = saturate(tasks, r.wheel_speed_limit_rad_s, "sns", ik=r.IK)
        assert a.qdot.tobytes() == b.qdot.tobytes() and a.scales.tobytes() == b.scales.tobytes()


@pytest.mark.parametrize("strategy", CONSISTENT)
def test_the_classical_controller_is_consistent_on_omni4(strategy: str) -> None:
    ctrl = TrackingController(OMNI4, priority="heading", strategy=strategy)  # type: ignore[arg-type]
    rng = np.random.default_rng(15)
    for _ in range(200):
        pose = rng.normal(0.0, 1.0, 3)
        ref = ReferenceSample(
            0.0, pose[:2] + rng.normal(0.0, 1.0, 2), rng.normal(0.0, 2.0, 2), 1.0, 3.0
        )
        out = ctrl.compute(pose, ref)
        assert inconsistency(OMNI4.IK, out.wheel_speeds) <= 1e-9 * OMNI4.wheel_speed_limit_rad_s


def test_saturate_rejects_a_bad_ik() -> None:
    tasks = twist_tasks(OMNI4.IK, np.ones(3), np.zeros(3), True)
    with pytest.raises(ValueError, match=r"ik must have shape \(4, k\)"):
        saturate(tasks, 8.7, "sns", ik=np.ones((3, 3)))
    with pytest.raises(ValueError, match="ik has NaN"):
        saturate(tasks, 8.7, "sns", ik=np.full((4, 3), np.nan))


def test_the_layer_on_omni4_still_obeys_the_limit() -> None:
    layer = SafetyLayer(OMNI4, "position", "sns")
    q, report = layer.certify([3.0, -2.0, 9.0])
    assert np.abs(q).max() <= OMNI4.wheel_speed_limit_rad_s and report.intervened
