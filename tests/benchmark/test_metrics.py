import math
from typing import Any

import numpy as np
import pytest

from omni_gym.benchmark.metrics import (
    METRIC_NAMES,
    EpisodeMetrics,
    aggregate,
    episode_metrics,
    settling_time,
)

LIMIT = 8.7


def _info(
    k: int,
    e_pos: float,
    e_head: float,
    cmd: list[float],
    clipped: bool = False,
    intervened: bool | None = None,
) -> dict[str, Any]:
    info: dict[str, Any] = {
        "t": 0.05 * (k + 1),
        "e_pos": e_pos,
        "e_heading": e_head,
        "wheel_cmd": np.array(cmd),
        "clipped": clipped,
    }
    if intervened is not None:
        info["safety"] = {"intervened": intervened, "scales": np.ones(4)}
    return info


def _episode(with_safety: bool = True) -> tuple[list[dict[str, Any]], list[float]]:
    # Position errors 0.4, 0.2, 0.1, 0.04, 0.06, 0.03, 0.02, 0.01: the last exit from the
    # 5 cm band is step 5 (0.06 m at t = 0.25 s), so position settles at t = 0.30 s.
    e_pos = [0.4, 0.2, 0.1, 0.04, 0.06, 0.03, 0.02, 0.01]
    # Heading errors (signed): |e| < 0.05 from step 3 on (t = 0.15 s).
    e_head = [-1.0, 0.5, 0.049, -0.01, 0.02, -0.03, 0.0, 0.001]
    cmds = [
        [10.0, -3.0, 0.0],  # past the limit: ratio 10 / 8.7
        [-8.7, 1.0, 2.0],
        [4.35, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [1.0, 1.0, 1.0],
        [0.0, -2.0, 0.0],
        [0.0, 0.0, 0.5],
        [0.0, 0.0, 0.0],
    ]
    clipped = [True, False, False, False, False, False, False, False]
    intervened = [True, True, False, False, True, False, False, False]
    infos = [
        _info(k, p, h, c, cl, iv if with_safety else None)
        for k, (p, h, c, cl, iv) in enumerate(
            zip(e_pos, e_head, cmds, clipped, intervened, strict=True)
        )
    ]
    return infos, [1.0, 0.5, 0.25, 0.0, -0.5, 1.0, 1.0, 1.0]


def test_metrics_of_a_hand_built_episode() -> None:
    infos, rewards = _episode()
    m = episode_metrics(infos, rewards, priority="position", wheel_speed_limit_rad_s=LIMIT)
    e_pos = np.array([0.4, 0.2, 0.1, 0.04, 0.06, 0.03, 0.02, 0.01])
    e_head = np.array([1.0, 0.5, 0.049, 0.01, 0.02, 0.03, 0.0, 0.001])
    assert m.length == 8 and m.duration_s == pytest.approx(0.4)
    assert m.episode_return == pytest.approx(4.25)
    assert m.rms_pos_m == pytest.approx(math.sqrt(np.mean(e_pos**2)))
    assert m.final_pos_m == pytest.approx(0.01)
    assert m.rms_heading_rad == pytest.approx(math.sqrt(np.mean(e_head**2)))
    assert m.final_heading_rad == pytest.approx(0.001)
    assert m.settling_time_pos_s == pytest.approx(0.30)
    assert m.settling_time_heading_s == pytest.approx(0.15)
    assert m.settling_time_s == pytest.approx(0.30) and m.settled
    assert m.peak_cmd_ratio == pytest.approx(10.0 / LIMIT)
    assert m.over_limit_frac == pytest.approx(1 / 8)  # -8.7 exactly at the limit is not past it
    assert m.clip_frac == pytest.approx(1 / 8)
    assert m.intervention_rate == pytest.approx(3 / 8)
    assert not m.terminated


def test_settling_time_follows_the_priority() -> None:
    infos, rewards = _episode()
    m = episode_metrics(infos, rewards, priority="heading", wheel_speed_limit_rad_s=LIMIT)
    assert m.settling_time_s == pytest.approx(0.15) and m.settled


def test_intervention_rate_is_zero_without_a_safety_layer() -> None:
    infos, rewards = _episode(with_safety=False)
    m = episode_metrics(
        infos, rewards, priority="position", wheel_speed_limit_rad_s=LIMIT, terminated=True
    )
    assert m.intervention_rate == 0.0 and m.terminated


def test_thresholds_are_configurable() -> None:
    infos, rewards = _episode()
    m = episode_metrics(
        infos,
        rewards,
        priority="position",
        wheel_speed_limit_rad_s=LIMIT,
        position_threshold_m=0.15,
    )
    assert m.settling_time_s == pytest.approx(0.15)  # 0.2 at step 2 is the last exit


def test_settling_time_edge_cases() -> None:
    t = [0.05, 0.10, 0.15]
    assert settling_time(t, [0.01, 0.02, 0.0], 0.05) == (0.05, True)  # inside from the start
    assert settling_time(t, [0.01, 0.02, 0.3], 0.05) == (0.15, False)  # leaves at the end
    assert settling_time(t, [0.3, float("nan"), 0.01], 0.05) == (0.15, True)  # NaN is outside
    assert settling_time(t, [0.05, -0.01, 0.01], 0.05) == (0.10, True)  # the band is open
    with pytest.raises(ValueError, match=r"equal, non-zero length, got \(0,\) and \(0,\)"):
        settling_time([], [], 0.05)
    with pytest.raises(ValueError, match=r"equal, non-zero length, got \(3,\) and \(2,\)"):
        settling_time(t, [0.0, 0.0], 0.05)
    with pytest.raises(ValueError, match=r"threshold must be a positive number, got 0\.0"):
        settling_time(t, [0.0, 0.0, 0.0], 0.0)


def test_bad_inputs_are_refused() -> None:
    infos, rewards = _episode()
    with pytest.raises(ValueError, match="priority"):
        episode_metrics(infos, rewards, priority="speed", wheel_speed_limit_rad_s=LIMIT)
    with pytest.raises(ValueError, match="rewards"):
        episode_metrics(infos, rewards[:-1], priority="position", wheel_speed_limit_rad_s=LIMIT)
    with pytest.raises(ValueError, match="at least one step"):
        episode_metrics([], [], priority="position", wheel_speed_limit_rad_s=LIMIT)
    with pytest.raises(ValueError, match="'wheel_cmd'"):
        bad = [{k: v for k, v in i.items() if k != "wheel_cmd"} for i in infos]
        episode_metrics(bad, rewards, priority="position", wheel_speed_limit_rad_s=LIMIT)
    with pytest.raises(ValueError, match="wheel_speed_limit"):
        episode_metrics(infos, rewards, priority="position", wheel_speed_limit_rad_s=0.0)


def test_aggregate_gives_mean_and_std_of_every_metric() -> None:
    infos, rewards = _episode()
    a = episode_metrics(infos, rewards, priority="position", wheel_speed_limit_rad_s=LIMIT)
    b = episode_metrics(
        infos, [0.0] * 8, priority="heading", wheel_speed_limit_rad_s=LIMIT, terminated=True
    )
    agg = aggregate([a, b])
    assert set(agg) == set(METRIC_NAMES)
    assert agg["episode_return"].mean == pytest.approx(4.25 / 2)
    assert agg["episode_return"].std == pytest.approx(4.25 / 2)
    assert agg["terminated"].mean == pytest.approx(0.5)
    assert agg["settling_time_s"].mean == pytest.approx((0.30 + 0.15) / 2)
    assert agg["rms_pos_m"].std == pytest.approx(0.0)
    assert agg["peak_cmd_ratio"].format(3) == "1.15 ± 0"
    with pytest.raises(ValueError, match="aggregate needs at least one episode"):
        aggregate([])


def test_metrics_are_plain_data() -> None:
    infos, rewards = _episode()
    m = episode_metrics(infos, rewards, priority="position", wheel_speed_limit_rad_s=LIMIT)
    d = m.as_dict()
    assert list(d) == list(METRIC_NAMES)
    assert all(isinstance(v, int | float | bool) for v in d.values())
    assert EpisodeMetrics(**d) == m


def test_slip_frac_counts_steps_with_a_wheel_slipping_over_1_cm_per_s() -> None:
    from omni_gym.benchmark.metrics import SLIP_THRESHOLD_M_S, episode_metrics

    assert SLIP_THRESHOLD_M_S == 0.01
    slips = [[0.0, 0.002, -0.003], [0.0, -0.02, 0.0], [0.011, 0.0, 0.0], [0.0, 0.0, 0.0099]]
    infos = [
        {"t": 0.05 * (k + 1), "e_pos": 0.1, "e_heading": 0.0, "wheel_cmd": np.zeros(3),
         "clipped": False, "wheel_slip": np.array(s)}
        for k, s in enumerate(slips)
    ]  # fmt: skip
    m = episode_metrics(infos, [0.0] * 4, priority="position", wheel_speed_limit_rad_s=8.7)
    assert m.slip_frac == 0.5
    for info in infos:
        del info["wheel_slip"]
    m = episode_metrics(infos, [0.0] * 4, priority="position", wheel_speed_limit_rad_s=8.7)
    assert np.isnan(m.slip_frac)


def test_torque_sat_frac_is_the_mean_share_and_nan_without_the_key() -> None:
    from omni_gym.benchmark.metrics import episode_metrics

    infos = [
        {"t": 0.05 * (k + 1), "e_pos": 0.1, "e_heading": 0.0, "wheel_cmd": np.zeros(3),
         "clipped": False, "torque_saturated": s}
        for k, s in enumerate([0.0, 0.5, 1.0, 0.1])
    ]  # fmt: skip
    m = episode_metrics(infos, [0.0] * 4, priority="position", wheel_speed_limit_rad_s=8.7)
    assert m.torque_sat_frac == pytest.approx(0.4)
    for info in infos:
        del info["torque_saturated"]
    m = episode_metrics(infos, [0.0] * 4, priority="position", wheel_speed_limit_rad_s=8.7)
    assert np.isnan(m.torque_sat_frac)


def test_direction_error_is_the_angle_between_asked_and_realised_changes() -> None:
    from omni_gym.benchmark.metrics import direction_error

    def info(cmd: list[float], meas: list[float]) -> dict[str, object]:
        return {"wheel_cmd": np.array(cmd), "wheel_measured": np.array(meas)}

    infos = [
        info([1.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        # asked (2, 0, 0) from (0, 0, 0), realised (1, 1, 0): 45°
        info([2.0, 0.0, 0.0], [1.0, 1.0, 0.0]),
        # the command does not change: not counted, whatever the wheels do
        info([2.0, 0.0, 0.0], [0.0, 5.0, 0.0]),
        # asked (0, -5, 1) from (0, 5, 0), realised (0, -1, 0) scaled: angle of (0,-5,1),(0,-1,0)
        info([0.0, 0.0, 1.0], [0.0, 4.0, 0.0]),
    ]
    expected = (np.pi / 4 + np.arccos(5 / np.sqrt(26))) / 2
    assert direction_error(infos) == pytest.approx(expected, rel=1e-12)
    assert np.isnan(direction_error(infos[:1]))
    assert np.isnan(direction_error([{"wheel_cmd": np.zeros(3)}] * 3))


def test_direction_error_has_libm_bits_on_every_cpu() -> None:
    """Each step's angle is libm's ``acos`` of its cosine, bit for bit.

    numpy's ``arccos`` takes a SIMD path on AVX-512 CPUs that rounds about one value in ten
    otherwise; the leaderboard's numbers must not depend on the CPU that computed them. Each
    episode here has one counted step, so its metric is that step's angle.
    """
    from omni_gym.benchmark.metrics import direction_error

    rng = np.random.default_rng(7)
    for _ in range(100):
        m0, c1, m1 = rng.uniform(-5.0, 5.0, 3), rng.uniform(-5.0, 5.0, 3), rng.uniform(-5.0, 5.0, 3)
        infos = [{"wheel_cmd": m0, "wheel_measured": m0}, {"wheel_cmd": c1, "wheel_measured": m1}]
        asked, done = (c1 - m0).tolist(), (m1 - m0).tolist()
        dot = asked[0] * done[0] + asked[1] * done[1] + asked[2] * done[2]
        norms = math.sqrt(sum(x * x for x in asked)) * math.sqrt(sum(x * x for x in done))
        assert direction_error(infos) == math.acos(min(1.0, max(-1.0, dot / norms)))
