"""Evaluate any policy with an SB3-style ``predict`` on a benchmark scenario.

:func:`evaluate` runs one episode per evaluation seed of a
:class:`~omni_gym.benchmark.scenarios.Scenario` and returns the per-episode metrics, their mean
and standard deviation, and, on request, the trajectories (for plots like the paper's Fig. 2).

Example:
    >>> from omni_gym.benchmark.policies import ClassicalPolicy
    >>> result = evaluate(ClassicalPolicy, "heading_error", "OmniTrack-v0", seeds=[0])
    >>> result.summary["peak_cmd_ratio"].mean <= 1.0
    True
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from omni_gym.benchmark.metrics import EpisodeMetrics, MeanStd, aggregate, episode_metrics
from omni_gym.benchmark.scenarios import Scenario, get_scenario
from omni_gym.types import FloatArray
from omni_gym.validation import is_integer


class Predictor(Protocol):
    """The stable-baselines3 ``predict`` interface."""

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[Any, Any]:
        """Action (and recurrent state) for an observation."""
        ...


#: A policy (a stable-baselines3 model, a ClassicalPolicy) or a factory ``env -> policy``.
PolicyLike = Predictor | Callable[[Any], Predictor]


@dataclass(frozen=True)
class EpisodeRecord:
    """The time series of one episode.

    Attributes:
        scenario: Scenario key.
        seed: Reset seed.
        t: Times (s), (T+1,), from the reset on.
        pose: True robot pose ``(x, y, φ)`` (T+1, 3).
        ref_pose: Reference pose ``(x_d, y_d, φ_d)`` (T+1, 3).
        e_pos: True position error (m), (T+1,).
        e_heading: True wrapped heading error (rad), (T+1,).
        wheel_cmd: Commanded wheel speeds (rad/s), (T, n), held over ``(t_k, t_{k+1}]``.
        wheel_measured: Measured wheel speeds after each step (rad/s), (T, n).
        wheel_limit: ``q̇_max`` (rad/s).
        priority: The env's high-priority task.
    """

    scenario: str
    seed: int
    t: FloatArray
    pose: FloatArray
    ref_pose: FloatArray
    e_pos: FloatArray
    e_heading: FloatArray
    wheel_cmd: FloatArray
    wheel_measured: FloatArray
    wheel_limit: float
    priority: str

    def as_dict(self) -> dict[str, Any]:
        """Plain data (lists), JSON-ready."""
        return {k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class EvaluationResult:
    """Per-episode metrics of one policy on one scenario, with their mean and std."""

    scenario: str
    env_id: str
    seeds: tuple[int, ...]
    episodes: list[EpisodeMetrics]
    summary: dict[str, MeanStd]
    records: list[EpisodeRecord] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """Plain data (JSON-ready), without the records."""
        return {
            "scenario": self.scenario,
            "env_id": self.env_id,
            "seeds": list(self.seeds),
            "episodes": [
                dict(seed=s, **m.as_dict()) for s, m in zip(self.seeds, self.episodes, strict=True)
            ],
            "mean": {k: v.mean for k, v in self.summary.items()},
            "std": {k: v.std for k, v in self.summary.items()},
        }


def _predictor(policy: PolicyLike, env: Any) -> Predictor:
    if hasattr(policy, "predict") and not isinstance(policy, type):
        return policy
    if callable(policy):
        built = policy(env)
        if not hasattr(built, "predict"):
            raise TypeError(f"the policy factory returned {type(built).__name__} without predict")
        return built
    raise TypeError(f"a policy needs a predict method, got {type(policy).__name__}")


def run_episode(
    env: Any,
    predictor: Predictor,
    seed: int,
    *,
    deterministic: bool = True,
    record: bool = False,
    scenario_key: str = "",
) -> tuple[EpisodeMetrics, EpisodeRecord | None]:
    """Run one episode of ``predictor`` in an ``OmniTrack`` env (or a wrapper) from its reset.

    ``env.reset(seed=seed)`` starts it, ``deterministic`` is passed to ``predict``, and with
    ``record`` the time series is returned too, as an :class:`EpisodeRecord` of ``scenario_key``.
    """
    base = env.unwrapped
    cfg = base.config
    obs, info0 = env.reset(seed=seed)
    infos: list[dict[str, Any]] = []
    rewards: list[float] = []
    state: Any = None
    start = np.ones((1,), dtype=bool)
    poses = [base.physics.pose] if record else []
    refs = [base.scene()["ref_pose"]] if record else []
    terminated = truncated = False
    while not (terminated or truncated):
        action, state = predictor.predict(
            obs, state=state, episode_start=start, deterministic=deterministic
        )
        start = np.zeros((1,), dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action)
        infos.append(info)
        rewards.append(float(reward))
        if record:
            poses.append(base.physics.pose)
            refs.append(base.scene()["ref_pose"])
    metrics = episode_metrics(
        infos,
        rewards,
        priority=cfg.priority,
        wheel_speed_limit_rad_s=cfg.wheel_limit,
        terminated=bool(terminated),
    )
    if not record:
        return metrics, None
    rec = EpisodeRecord(
        scenario=scenario_key,
        seed=int(seed),
        t=np.array([0.0] + [float(i["t"]) for i in infos]),
        pose=np.asarray(poses, dtype=np.float64),
        ref_pose=np.asarray(refs, dtype=np.float64),
        e_pos=np.array([float(info0["e_pos"])] + [float(i["e_pos"]) for i in infos]),
        e_heading=np.array([float(info0["e_heading"])] + [float(i["e_heading"]) for i in infos]),
        wheel_cmd=np.stack([np.asarray(i["wheel_cmd"], dtype=np.float64) for i in infos]),
        wheel_measured=np.stack([np.asarray(i["wheel_measured"], dtype=np.float64) for i in infos]),
        wheel_limit=float(cfg.wheel_limit),
        priority=str(cfg.priority),
    )
    return metrics, rec


def evaluate(
    policy: PolicyLike,
    scenario: Scenario | str,
    env_id: str = "OmniTrackSafe-v0",
    *,
    seeds: Sequence[int] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    deterministic: bool = True,
    record: bool = False,
    callback: Callable[[int, EpisodeMetrics], None] | None = None,
) -> EvaluationResult:
    """Evaluate a policy on a scenario, one episode per seed.

    Args:
        policy: A predictor or a factory ``env -> predictor``.
        scenario: A :class:`Scenario` or its name.
        env_id: The registered env id to run.
        seeds: Reset seeds (default: the scenario's ``eval_seeds``).
        env_kwargs: Env options on top of the scenario's (priority, strategy, ...).
        deterministic: Passed to ``predict``.
        record: Keep the time series of every episode in ``records``.
        callback: Called as ``callback(seed, metrics)`` after each episode (progress bars).

    Raises:
        ValueError: On an unknown scenario or env option, seeds that are not a sequence, or a
            seed that is not a non-negative integer (``1.7`` is refused, not run as seed 1).
    """
    sc = scenario if isinstance(scenario, Scenario) else get_scenario(scenario)
    key = sc.key
    given: object = seeds  # checked as what a caller may pass, not as annotated
    if given is not None and (isinstance(given, str) or not isinstance(given, Iterable)):
        raise ValueError(f"evaluate's seeds must be a sequence of integers, got {given!r}")
    run_seeds = tuple(seeds if seeds is not None else sc.eval_seeds)
    for s in run_seeds:
        if not is_integer(s) or s < 0:  # a float, even 1.0, is never rounded
            raise ValueError(f"evaluate's seeds must be non-negative integers, got {s!r}")
    if not run_seeds:
        raise ValueError("evaluate needs at least one seed")
    run_seeds = tuple(int(s) for s in run_seeds)
    env = sc.make_env(env_id, **dict(env_kwargs or {}))
    try:
        predictor = _predictor(policy, env)
        episodes: list[EpisodeMetrics] = []
        records: list[EpisodeRecord] = []
        for seed in run_seeds:
            metrics, rec = run_episode(
                env, predictor, seed, deterministic=deterministic, record=record, scenario_key=key
            )
            episodes.append(metrics)
            if rec is not None:
                records.append(rec)
            if callback is not None:
                callback(seed, metrics)
    finally:
        env.close()
    return EvaluationResult(key, env_id, run_seeds, episodes, aggregate(episodes), records)


__all__ = [
    "EpisodeRecord",
    "EvaluationResult",
    "PolicyLike",
    "Predictor",
    "evaluate",
    "run_episode",
]
