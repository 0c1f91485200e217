import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import omni_gym  # noqa: F401
from omni_gym.control.safety import SafetyLayer
from omni_gym.control.saturation import STRATEGIES, saturate_contributions
from omni_gym.envs.wrappers import SafetyWrapper
from omni_gym.model.robot import OmniRobot

ROBOT = OmniRobot.paper()
LIMIT = ROBOT.wheel_speed_limit_rad_s
twists = st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=3, max_size=3)


@settings(max_examples=200, deadline=None)
@given(
    cmd=twists,
    ff=twists,
    strategy=st.sampled_from(STRATEGIES),
    prio=st.sampled_from(["position", "heading"]),
)
def test_certified_command_never_exceeds_the_limit(cmd, ff, strategy, prio) -> None:
    q, report = SafetyLayer(ROBOT, prio, strategy).certify(cmd, ff)
    assert np.max(np.abs(q)) <= LIMIT * (1 + 1e-9)
    assert report.scales.shape == (4,)


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_a_command_that_fits_passes_unchanged(strategy: str) -> None:
    layer = SafetyLayer(ROBOT, "position", strategy)  # type: ignore[arg-type]
    cmd = np.array([0.1, -0.05, 0.3])
    q, report = layer.certify(cmd, feedforward=[0.05, 0.0, 0.1])
    np.testing.assert_allclose(q, ROBOT.inverse_kinematics(cmd), atol=1e-12)
    assert not report.intervened and report.correction_rad_s < 1e-9


def _twist_tasks(cmd: np.ndarray, ff: np.ndarray) -> list[np.ndarray]:
    """The layer's four tasks, position first (module docstring)."""
    return [
        ROBOT.J_lv_pinv @ ff[:2],
        ROBOT.J_lv_pinv @ (cmd[:2] - ff[:2]),
        ROBOT.J_w_pinv[:, 0] * ff[2],
        ROBOT.J_w_pinv[:, 0] * (cmd[2] - ff[2]),
    ]


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_when_a_fitting_command_passes_unchanged(strategy: str) -> None:
    """clip/uniform/sns: whenever the wheels fit; paper: whenever the tasks' ∞-norms fit."""
    layer = SafetyLayer(ROBOT, "position", strategy)  # type: ignore[arg-type]
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(3000):
        cmd = rng.uniform(-1.0, 1.0, 3) * (0.45, 0.45, 2.0)
        ff = rng.uniform(-1.0, 1.0, 3) * (0.2, 0.2, 0.5)
        wheels = ROBOT.inverse_kinematics(cmd)
        if strategy in ("clip", "uniform", "sns"):
            fits = np.max(np.abs(wheels)) <= LIMIT
        elif strategy == "paper":
            fits = sum(np.max(np.abs(t)) for t in _twist_tasks(cmd, ff)) <= LIMIT
        else:  # margin: each task inside the per-wheel margins the earlier ones leave
            total, fits = np.zeros(3), True
            for t in _twist_tasks(cmd, ff):
                total = total + t
                fits = fits and bool(np.max(np.abs(total)) <= LIMIT)
        if not fits:
            continue
        checked += 1
        q, report = layer.certify(cmd, feedforward=ff)
        np.testing.assert_allclose(q, wheels, atol=1e-9)
        assert np.all(report.scales == 1.0)
    assert checked > 100


def test_paper_can_scale_a_command_whose_wheels_fit() -> None:
    """The example of the module docstring: eq. (6) budgets by ∞-norms, not by the sum."""
    cmd = np.array([0.289, 0.205, 0.719])
    assert np.max(np.abs(ROBOT.inverse_kinematics(cmd))) < LIMIT
    _, report = SafetyLayer(ROBOT, "position", "paper").certify(cmd)
    assert report.intervened and report.scales[-1] == pytest.approx(0.5718, abs=1e-4)
    _, report_sns = SafetyLayer(ROBOT, "position", "sns").certify(cmd)
    assert not report_sns.intervened


@pytest.mark.parametrize("strategy", ["paper", "margin", "sns"])
def test_lower_priority_heading_never_corrupts_the_position_task(strategy: str) -> None:
    """A huge rotation demand must not change the realised linear velocity (eq. 13)."""
    layer = SafetyLayer(ROBOT, "position", strategy)  # type: ignore[arg-type]
    cmd = np.array([0.3, 0.1, 50.0])  # the translation fits, the rotation cannot
    q, report = layer.certify(cmd)
    twist = ROBOT.forward_kinematics(q)
    np.testing.assert_allclose(twist[:2], cmd[:2], atol=1e-9)
    assert report.intervened
    clip_twist = ROBOT.forward_kinematics(SafetyLayer(ROBOT, "position", "clip").certify(cmd)[0])
    assert np.linalg.norm(clip_twist[:2] - cmd[:2]) > 0.05  # clip bends the translation


def test_heading_priority_protects_the_rotation() -> None:
    layer = SafetyLayer(ROBOT, "heading", "paper")
    cmd = np.array([3.0, -2.0, 1.0])
    q, _ = layer.certify(cmd)
    assert ROBOT.forward_kinematics(q)[2] == pytest.approx(1.0)


def test_feedforward_keeps_priority_over_the_correction() -> None:
    layer = SafetyLayer(ROBOT, "position", "paper")
    ff = np.array([0.2, 0.0, 0.0])
    _q, report = layer.certify([3.0, 0.0, 0.0], ff)
    assert report.task_names[:2] == ("position_ff", "position_cmd")
    assert report.scales[0] == 1.0 and report.scales[1] < 1.0


def test_bad_commands_raise() -> None:
    layer = SafetyLayer(ROBOT)
    with pytest.raises(ValueError, match="must be finite"):
        layer.certify([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="shape"):
        layer.certify([0.0, 0.0])
    with pytest.raises(ValueError, match="unknown strategy"):
        SafetyLayer(ROBOT, strategy="magic")  # type: ignore[arg-type]


def test_wrapper_makes_the_plain_env_safe() -> None:
    env = SafetyWrapper(gym.make("OmniTrack-v0"), strategy="margin")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(300):
        _, _, term, trunc, info = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        assert np.max(np.abs(info["wheel_cmd"])) <= LIMIT * (1 + 1e-12)
        assert not info["clipped"] and "safety" in info
        if term or trunc:
            env.reset()


def test_wrapper_refuses_foreign_envs() -> None:
    with pytest.raises(TypeError, match="OmniTrack env"):
        SafetyWrapper(gym.make("Pendulum-v1"))


@pytest.mark.parametrize("strategy", ["paper", "margin", "uniform", "clip"])
def test_certify_contributions_equals_the_row_kernels_and_pythons_sum(strategy: str) -> None:
    """Compiled (paper, margin, where numba runs) or not, the report is the interpreted one."""
    robot = OmniRobot.paper()
    layer = SafetyLayer(robot, "position", strategy)  # type: ignore[arg-type]
    limit = robot.wheel_speed_limit_rad_s
    rng = np.random.default_rng(21)
    names = ("a", "b", "c", "d", "e")
    for k in range(1500):
        q = rng.normal(0.0, 4.0, (5, 3)) * rng.choice([0.001, 1.0, 10.0], (5, 1))
        if k % 10 == 0:
            q[rng.integers(5)] = 0.0
        qdot, report = layer.certify_contributions(names, q)
        expected = saturate_contributions(q, limit, strategy)  # type: ignore[arg-type]
        raw = [sum(col) for col in zip(*q.tolist(), strict=True)]
        gap = max(abs(a - b) for a, b in zip(expected.qdot.tolist(), raw, strict=True))
        assert qdot.tobytes() == expected.qdot.tobytes()
        assert report.scales.tobytes() == expected.scales.tobytes()
        assert report.raw_wheel_cmd.tobytes() == np.array(raw).tobytes()
        assert report.correction_rad_s == gap and report.task_names == names
    for bad, match in (
        (np.ones((2, 3, 1)), "2-D"),
        (np.full((2, 3), np.nan), r"qdots\[0\] has NaN"),
    ):
        with pytest.raises(ValueError, match=match):
            layer.certify_contributions(("a", "b"), bad)


def test_a_layer_pickled_by_the_previous_version_still_certifies() -> None:
    layer = SafetyLayer(OmniRobot.paper(), "position", "margin")
    state = dict(layer.__dict__)
    del state["_plv_rows"], state["_pw_row"]  # added since
    old = SafetyLayer.__new__(SafetyLayer)
    old.__setstate__(state)
    q_old, report_old = old.certify([1.5, -0.5, 6.0], [0.1, 0.0, 0.2])
    q_new, report_new = layer.certify([1.5, -0.5, 6.0], [0.1, 0.0, 0.2])
    assert q_old.tobytes() == q_new.tobytes()
    assert report_old.scales.tobytes() == report_new.scales.tobytes()
