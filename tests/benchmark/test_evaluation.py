import json

import numpy as np
import pytest

from omni_gym.benchmark.evaluation import evaluate
from omni_gym.benchmark.policies import ClassicalPolicy
from omni_gym.benchmark.scenarios import Scenario, get_scenario

SHORT = Scenario(
    "short_circle",
    "v0",
    "a short paper circle for tests",
    get_scenario("paper_circle").env_kwargs,
    eval_seeds=(3, 4),
    episode_steps=60,
)


def test_evaluate_runs_every_seed_and_aggregates() -> None:
    res = evaluate(ClassicalPolicy, SHORT, "OmniTrack-v0", env_kwargs={"priority": "heading"})
    assert res.seeds == (3, 4) and len(res.episodes) == 2
    assert all(m.length == 60 for m in res.episodes)
    means = [m.rms_pos_m for m in res.episodes]
    assert res.summary["rms_pos_m"].mean == pytest.approx(np.mean(means))
    assert res.summary["peak_cmd_ratio"].mean <= 1.0 + 1e-6
    json.dumps(res.as_dict())  # JSON-ready
    assert res.records == []


def test_evaluate_is_deterministic_per_seed() -> None:
    a = evaluate(ClassicalPolicy, SHORT, "OmniTrackSafe-v0", seeds=[7])
    b = evaluate(ClassicalPolicy, SHORT, "OmniTrackSafe-v0", seeds=[7])
    assert a.episodes == b.episodes


def test_recorded_trajectory_matches_the_metrics() -> None:
    res = evaluate(ClassicalPolicy, SHORT, "OmniTrackSafe-v0", seeds=[3], record=True)
    rec = res.records[0]
    n = res.episodes[0].length
    assert rec.t.shape == (n + 1,) and rec.pose.shape == (n + 1, 3)
    assert rec.ref_pose.shape == (n + 1, 3) and rec.e_pos.shape == (n + 1,)
    assert rec.wheel_cmd.shape == (n, 3) and rec.wheel_measured.shape == (n, 3)
    # The recorded poses reproduce the reported errors.
    e = np.hypot(*(rec.ref_pose[:, :2] - rec.pose[:, :2]).T)
    np.testing.assert_allclose(e, rec.e_pos, atol=1e-9)
    assert np.sqrt(np.mean(rec.e_pos[1:] ** 2)) == pytest.approx(res.episodes[0].rms_pos_m)
    assert np.max(np.abs(rec.wheel_cmd)) / rec.wheel_limit == pytest.approx(
        res.episodes[0].peak_cmd_ratio
    )
    json.dumps(rec.as_dict())


def test_evaluate_accepts_a_predictor_and_refuses_non_policies() -> None:
    class Zero:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):  # type: ignore[no-untyped-def]
            return np.zeros(3, dtype=np.float32), state

    res = evaluate(Zero(), SHORT, "OmniTrackResidual-v0", seeds=[3])
    ref = evaluate(ClassicalPolicy, SHORT, "OmniTrackResidual-v0", seeds=[3])
    assert res.episodes == ref.episodes  # zero residual = the classical controller
    with pytest.raises(TypeError, match="a policy needs a predict method, got int"):
        evaluate(42, SHORT, "OmniTrack-v0", seeds=[3])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown scenario"):
        evaluate(Zero(), "nope", "OmniTrack-v0")


@pytest.mark.parametrize(
    ("seed", "shown"),
    [(1.7, "1.7"), (1.0, "1.0"), (True, "True"), ("3", "'3'"), (float("nan"), "nan"), (-1, "-1")],
)
def test_evaluate_names_a_seed_that_is_not_a_non_negative_integer(seed: object, shown: str) -> None:
    with pytest.raises(ValueError, match=rf"seeds must be non-negative integers, got {shown}$"):
        evaluate(ClassicalPolicy, SHORT, "OmniTrack-v0", seeds=[3, seed])


def test_evaluate_takes_numpy_integer_seeds_as_ints() -> None:
    res = evaluate(ClassicalPolicy, SHORT, "OmniTrack-v0", seeds=np.array([4], dtype=np.int32))
    assert res.seeds == (4,) and type(res.seeds[0]) is int
    assert res.episodes == evaluate(ClassicalPolicy, SHORT, "OmniTrack-v0", seeds=[4]).episodes


@pytest.mark.parametrize(("seeds", "shown"), [(5, "5"), ("12", "'12'"), (1.5, "1.5")])
def test_evaluate_refuses_seeds_that_are_not_a_sequence(seeds: object, shown: str) -> None:
    with pytest.raises(ValueError, match=rf"seeds must be a sequence of integers, got {shown}$"):
        evaluate(ClassicalPolicy, SHORT, "OmniTrack-v0", seeds=seeds)  # type: ignore[arg-type]


def test_evaluate_refuses_a_scenario_that_is_neither_a_scenario_nor_a_name() -> None:
    with pytest.raises(ValueError, match=r"a scenario name must be a string, got None$"):
        evaluate(ClassicalPolicy, None, "OmniTrack-v0")  # type: ignore[arg-type]
