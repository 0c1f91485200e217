"""The measuring of the throughput benchmark: budgets, rates, side-by-side ratios, result rows.

Every section of :mod:`omni_gym.bench.main` measures a candidate and its reference with these,
alternately within each round. A row's ratio is the median of the rounds' own ratios
(:func:`paired`): each round's two measurements run one after the other, so a slower spell of
a shared machine slows both, where a ratio of separate medians could pair a fast round of one
with a slow round of the other.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

__all__ = [
    "Budget",
    "Comparison",
    "Row",
    "compare",
    "interleaved_rounds",
    "make_batched",
    "make_sync",
    "median_rate",
    "paired",
    "row",
    "steps_per_second",
    "vector_rate",
]

#: One result row of ``results/bench.json``.
Row = dict[str, Any]


class Comparison(NamedTuple):
    """A candidate against its reference over the rounds of one run (:func:`paired`)."""

    value: float
    """The candidate's median rate."""
    reference_value: float
    """The reference's median rate."""
    ratio: float
    """The median of the rounds' ratios ``value_k / reference_value_k``."""


def paired(values: Sequence[float], references: Sequence[float]) -> Comparison:
    """The medians of ``values`` and ``references`` and the median of their ratios, round by round.

    Raises:
        ValueError: If the two have other lengths or none.
    """
    if len(values) != len(references) or not values:
        raise ValueError(
            f"paired needs one reference per value, got {len(values)} and {len(references)}"
        )
    ratios = [v / r for v, r in zip(values, references, strict=True)]
    return Comparison(
        statistics.median(values), statistics.median(references), statistics.median(ratios)
    )


@dataclass(frozen=True)
class Budget:
    """Step counts of one run (``--steps``, ``--rounds``, ``--quick``)."""

    steps: int
    rounds: int
    quick: bool = False

    def batched_steps(self, n: int) -> int:
        """Batched steps per measurement at ``n`` robots.

        About ``4·steps`` env steps, and outside ``--quick`` at least one default episode (400
        steps), so that every measurement includes the step in which robots that started
        together reset together.
        """
        steps = max(3, min(self.steps, 4 * self.steps // n))
        return steps if self.quick else max(steps, 400)

    def sync_steps(self, n: int) -> int:
        """``SyncVectorEnv`` steps per measurement: fewer, it is slow at large ``n``."""
        return max(2, self.steps // n)


def steps_per_second(
    env: gym.Env[Any, Any],
    steps: int,
    seed: int = 0,
    clock: Callable[[], float] = time.perf_counter,
) -> float:
    """Steps per second of ``env`` under uniformly random actions, resets included.

    Args:
        env: The environment (made with ``gym.make``, so wrappers count as they do for users).
        steps: Number of ``step`` calls timed.
        seed: Seed of the env and of the action sampler.
        clock: The clock (wall time; ``time.process_time`` ignores other processes).
    """
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    start = clock()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return steps / (clock() - start)


def median_rate(make: Callable[[], gym.Env[Any, Any]], steps: int) -> Callable[[], float]:
    """A measurement of a single env's steps per second (made once, warmed up here)."""
    env = make()
    steps_per_second(env, min(steps, 500))  # warm-up: imports, caches, first reset

    def measure() -> float:
        return steps_per_second(env, steps)

    return measure


def vector_rate(envs: gym.vector.VectorEnv[Any, Any, Any], steps: int) -> Callable[[], float]:
    """A measurement of a vector env's env steps per second (it keeps running between calls).

    The env is reset once here; each call times ``steps`` batched steps under uniformly random
    actions (drawn before the clock starts), autoresets included.
    """
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    shape = envs.action_space.shape
    assert shape is not None

    def measure() -> float:
        actions = rng.uniform(-1.0, 1.0, (steps, *shape)).astype(np.float32)
        start = time.perf_counter()
        for a in actions:
            envs.step(a)
        return steps * envs.num_envs / (time.perf_counter() - start)

    measure()  # warm-up
    return measure


def compare(
    candidate: Callable[[], float], reference: Callable[[], float], rounds: int
) -> Comparison:
    """A candidate against its reference, measured one after the other in each round."""
    cand, ref = [], []
    for _ in range(rounds):
        ref.append(reference())
        cand.append(candidate())
    return paired(cand, ref)


def row(
    section: str,
    name: str,
    reference: str,
    value: float,
    reference_value: float,
    ratio: float | None = None,
    *,
    unit: str = "steps/s",
    target: str = "",
    met: bool | None = None,
    at_least: float | None = None,
) -> Row:
    """One result row: a measurement against its reference (``ratio`` defaults to their ratio).

    A :class:`Comparison` unpacks into ``value, reference_value, ratio``. ``at_least=k`` sets
    the usual target, ``ratio >= k`` (``target`` reads ``">= k"``, ``met`` is computed);
    otherwise ``target`` and ``met`` are as given.
    """
    if ratio is None:
        ratio = value / reference_value
    if at_least is not None:
        target, met = f">= {at_least:g}", bool(ratio >= at_least)
    out: Row = {
        "section": section,
        "name": name,
        "reference": reference,
        "value": value,
        "reference_value": reference_value,
        "unit": unit,
        "ratio": ratio,
        "target": target,
        "met": met,
    }
    if unit == "steps/s":  # the single section's original keys
        out["steps_per_s"] = value
        out["reference_steps_per_s"] = reference_value
    return out


def make_batched(env_id: str, n: int, **kwargs: Any) -> gym.vector.VectorEnv[Any, Any, Any]:
    """The batched env of ``n`` robots (``vectorization_mode="vector_entry_point"``)."""
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def make_sync(env_id: str, n: int, **kwargs: Any) -> gym.vector.VectorEnv[Any, Any, Any]:
    """``gymnasium.vector.SyncVectorEnv`` of ``n`` single envs."""
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", **kwargs)


def interleaved_rounds(runs: dict[str, Callable[[], float]], rounds: int) -> dict[str, list[float]]:
    """Each measurement's rates over ``rounds`` rounds, run in turn within each round.

    A first round that nobody keeps warms up what the first runs pay once (imports, caches).
    Two lists of the result pair round by round (:func:`paired`).
    """
    for measure in runs.values():
        measure()
    rates: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(rounds):
        for name, measure in runs.items():
            rates[name].append(measure())
    return rates
