"""``omni_gym.bench.measure``: rounds paired side by side, and the rows' targets."""

from __future__ import annotations

import itertools

import pytest

from omni_gym.bench.measure import Comparison, compare, interleaved_rounds, paired, row


def test_paired_takes_the_median_of_the_rounds_own_ratios() -> None:
    # The machine slows by half in round 2 for both measurements: each round's ratio is 3, but
    # the ratio of the separate medians pairs the candidate's 30 with the reference's 12.
    values, references = [30.0, 15.0, 36.0], [10.0, 5.0, 12.0]
    got = paired(values, references)
    assert got == Comparison(30.0, 10.0, 3.0)
    assert got.value / got.reference_value == 3.0
    drifting = paired([30.0, 16.0, 40.0], [10.0, 8.0, 12.0])
    assert drifting.ratio == 3.0  # rounds' ratios 3, 2, 3.33...
    assert drifting.value / drifting.reference_value == 3.0


def test_paired_and_the_separate_medians_differ_under_drift() -> None:
    got = paired([10.0, 20.0, 40.0], [10.0, 5.0, 40.0])  # ratios 1, 4, 1
    assert got.ratio == 1.0
    assert got.value / got.reference_value == 2.0


def test_paired_refuses_unpaired_rounds() -> None:
    with pytest.raises(ValueError, match=r"one reference per value, got 2 and 1"):
        paired([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match=r"one reference per value, got 0 and 0"):
        paired([], [])


def test_compare_runs_the_reference_then_the_candidate_in_each_round() -> None:
    calls: list[str] = []
    clock = itertools.count(1)

    def measure(name: str) -> float:
        calls.append(name)
        return float(next(clock))

    got = compare(lambda: measure("c"), lambda: measure("r"), 3)
    assert calls == ["r", "c"] * 3
    # Rounds (candidate, reference): (2, 1), (4, 3), (6, 5).
    assert got == Comparison(4.0, 3.0, 4.0 / 3.0)


def test_interleaved_rounds_warms_up_once_then_keeps_every_round() -> None:
    counts = {"a": itertools.count(), "b": itertools.count(100)}
    got = interleaved_rounds({k: (lambda k=k: float(next(counts[k]))) for k in counts}, 2)
    assert got == {"a": [1.0, 2.0], "b": [101.0, 102.0]}  # 0 and 100 were the warm-up


def test_a_rows_target_reads_the_paired_ratio_not_the_medians() -> None:
    # Medians 29 and 10 (2.9) but the rounds' ratios give 3: met.
    met = row("sb3", "a", "b", *Comparison(29.0, 10.0, 3.0), at_least=3)
    assert (met["value"], met["reference_value"], met["ratio"], met["met"]) == (
        29.0,
        10.0,
        3.0,
        True,
    )
    missed = row("sb3", "a", "b", *Comparison(31.0, 10.0, 2.99), at_least=3)
    assert (missed["ratio"], missed["met"]) == (2.99, False)
