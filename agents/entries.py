"""Leaderboard entries as something to run: their env, their policy, their evaluation."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym

import omni_gym  # noqa: F401  (registers the env ids)
from agents.leaderboard_config import EntryConfig
from agents.model_loading import LoadedModel, check_spaces, load_model
from omni_gym.benchmark.evaluation import EvaluationResult
from omni_gym.benchmark.policies import ClassicalPolicy
from omni_gym.benchmark.scenarios import Scenario
from omni_gym.envs.config import EnvConfig


def entry_env(
    entry: EntryConfig, scenario: Scenario, model: LoadedModel | None = None
) -> tuple[str, dict[str, Any]]:
    """The env id and the options (on top of the scenario's) an entry runs with.

    Classical entries run on ``OmniTrack-v0`` (unless ``env_id`` says otherwise) with their
    strategy and priority; model entries run on their training env with their training
    interface options (:data:`agents.model_loading.INTERFACE_KEYS`); then the entry's own
    ``env_kwargs``.
    """
    overrides: dict[str, Any] = {}
    if entry.kind == "classical":
        env_id = entry.env_id or "OmniTrack-v0"
        overrides.update(strategy=entry.strategy, priority=entry.priority)
    else:
        assert model is not None
        env_id = entry.env_id or model.env_id
        overrides.update(model.interface_kwargs())
        if entry.priority is not None:
            overrides["priority"] = entry.priority
        if entry.strategy is not None:
            overrides["strategy"] = entry.strategy
    overrides.update(entry.env_kwargs)
    EnvConfig.from_kwargs(**scenario.kwargs(**overrides))
    return env_id, overrides


def runs_on(entry: EntryConfig, scenario: Scenario, model: LoadedModel | None = None) -> bool:
    """Whether an entry is evaluated on a scenario.

    A classical entry runs on every scenario: the controller works on every robot. A model
    runs only on the scenarios of the robot it was trained on (its observations and the
    dynamics it learned are that robot's).
    """
    if entry.kind == "classical" or model is None:
        return True
    trained = EnvConfig.from_kwargs(robot=model.env_kwargs.get("robot", "paper3")).true_robot()
    return scenario.config().true_robot().wheels == trained.wheels


def entry_policy(entry: EntryConfig, model: LoadedModel | None) -> Any:
    """A policy (or a factory ``env -> policy``) for an entry."""
    if entry.kind == "classical":
        strategy, priority = entry.strategy, entry.priority

        def factory(env: gym.Env[Any, Any]) -> ClassicalPolicy:
            return ClassicalPolicy(env, strategy=strategy, priority=priority)  # type: ignore[arg-type]

        return factory
    assert model is not None
    loaded = model

    def model_factory(env: gym.Env[Any, Any]) -> Any:
        check_spaces(loaded.path, env)
        return loaded.model  # a stable-baselines3 model is a predictor itself

    return model_factory


def evaluate_entry(
    entry: EntryConfig,
    scenario: Scenario,
    *,
    model: LoadedModel | None = None,
    seeds: Sequence[int] | None = None,
    deterministic: bool = True,
    record: bool = False,
    callback: Callable[[int, Any], None] | None = None,
) -> EvaluationResult:
    """Evaluate one entry on one scenario (see :func:`omni_gym.benchmark.evaluation.evaluate`).

    Args:
        entry: The entry.
        scenario: The scenario.
        model: The loaded model of a model entry (loaded here if None).
        seeds: Reset seeds (default: the scenario's evaluation seeds).
        deterministic: Deterministic actions.
        record: Keep the time series.
        callback: Called after each episode with ``(seed, metrics)``.

    Returns:
        The :class:`omni_gym.benchmark.evaluation.EvaluationResult`.
    """
    from omni_gym.benchmark.evaluation import evaluate

    if entry.kind == "model" and model is None:
        assert entry.model is not None
        model = load_model(entry.model)
    env_id, overrides = entry_env(entry, scenario, model)
    return evaluate(
        entry_policy(entry, model),
        scenario,
        env_id,
        seeds=seeds,
        env_kwargs=overrides,
        deterministic=deterministic,
        record=record,
        callback=callback,
    )


__all__ = [
    "entry_env",
    "entry_policy",
    "evaluate_entry",
]
