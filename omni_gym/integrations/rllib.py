"""The ``OmniTrack`` envs for RLlib: env creators on the native vector env (needs ``rllib``).

With ``gym_env_vectorize_mode="vector_entry_point"`` an env runner gets its
``num_envs_per_env_runner`` robots as one :class:`~omni_gym.envs.vector.OmniTrackVectorEnv` in
:class:`EpisodeMetricsVectorEnv`; in RLlib's ``sync`` mode, single envs. See ``docs/rllib.md``.

Why the wrapper: RLlib turns the batched ``info`` into one dict per robot per step and stores
each, which with the full info costs more than the step itself. The wrapper reports only each
finished episode's benchmark metrics (:func:`omni_gym.benchmark.metrics.episode_metrics`), which
:class:`EpisodeMetricsCallback` logs to ``result["env_runners"]["omni_gym"]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal, cast

import gymnasium as gym
import numpy as np
from gymnasium.vector import VectorEnv, VectorWrapper
from ray.rllib.callbacks.callbacks import RLlibCallback
from ray.tune.registry import register_env

from omni_gym.benchmark.metrics import METRIC_NAMES, episode_metrics
from omni_gym.envs.registration import ENV_IDS, register_envs
from omni_gym.envs.vector import OmniTrackVectorEnv
from omni_gym.types import BoolArray, FloatArray

#: Info key of a robot's episode metrics, at the step its episode ends.
METRICS_KEY = "omni_gym"
#: What the wrapped vector env reports per step: ``"metrics"`` (only :data:`METRICS_KEY` at an
#: episode's end) or ``"full"`` (the env's info as well).
InfoMode = Literal["metrics", "full"]
INFO_MODES: tuple[InfoMode, ...] = ("metrics", "full")
#: Env-config key of the wrapper's info mode (the other keys are the env's options).
INFO_MODE_KEY = "info_mode"
#: The step-info entries :func:`episode_metrics` reads (besides ``safety``, behind the layer).
_METRIC_INFO_KEYS = (
    "t",
    "e_pos",
    "e_heading",
    "wheel_cmd",
    "clipped",
    "wheel_slip",
    "torque_saturated",
    "wheel_measured",
)


class EpisodeMetricsVectorEnv(VectorWrapper):
    """A batched ``OmniTrack`` env whose info holds each finished episode's benchmark metrics.

    Args:
        env: ``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``.
        info_mode: ``"metrics"`` (an empty info but at episode ends) or ``"full"``.

    At the step where robot ``k`` terminates or truncates, ``info[METRICS_KEY]`` holds, per
    name of :data:`~omni_gym.benchmark.metrics.METRIC_NAMES`, an ``(N,)`` array whose row ``k``
    is that episode's metric, and ``info["_" + METRICS_KEY]`` marks the robots that ended.
    Observations, rewards and the ends are the env's (next-step autoreset).

    Raises:
        TypeError: If ``env`` is not an ``OmniTrackVectorEnv``.
        ValueError: On an unknown ``info_mode``.
    """

    def __init__(self, env: VectorEnv[Any, Any, Any], info_mode: InfoMode = "metrics") -> None:
        base = env.unwrapped
        if not isinstance(base, OmniTrackVectorEnv):
            raise TypeError(f"expected an OmniTrackVectorEnv, got {type(base).__name__}")
        if info_mode not in INFO_MODES:
            raise ValueError(f"unknown info_mode {info_mode!r}; valid: {', '.join(INFO_MODES)}")
        super().__init__(env)
        self.info_mode: InfoMode = info_mode
        self._priority: str = base.config.priority
        self._limit = base.config.wheel_limit
        self._safe = base.safety_layer is not None
        # The batched step infos since the oldest ongoing episode began; record j is step
        # number ``self._first + j``.
        self._records: list[dict[str, Any]] = []
        self._rewards: list[FloatArray] = []
        self._first = 0
        self._start = np.zeros(self.num_envs, dtype=np.int64)  # each episode's first step number
        self._ended = np.zeros(self.num_envs, dtype=bool)  # ended last step: autoreset at this one
        self._clock = 0  # step number of the next step

    @property
    def buffered_steps(self) -> int:
        """How many batched step records are kept (since the oldest ongoing episode began)."""
        return len(self._records)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset as the env does; the reset robots' episodes start again."""
        obs, info = self.env.reset(seed=cast(Any, seed), options=options)
        mask = (options or {}).get("reset_mask")
        rows = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        self._start[rows] = self._clock
        self._ended[rows] = False
        self._trim()
        return obs, (info if self.info_mode == "full" else {})

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """Step every robot; robots whose episode ended report its metrics."""
        obs, reward, terminated, truncated, info = self.env.step(actions)
        self._clock += 1
        # A robot reset by this step (next-step autoreset) begins its episode at the next one.
        self._start[self._ended] = self._clock
        self._records.append({key: info[key] for key in _METRIC_INFO_KEYS if key in info})
        if self._safe and "safety" in info:
            self._records[-1]["intervened"] = info["safety"]["intervened"]
        self._rewards.append(np.asarray(reward, dtype=np.float64))
        ended: BoolArray = np.asarray(terminated | truncated, dtype=bool)
        out: dict[str, Any] = dict(info) if self.info_mode == "full" else {}
        if ended.any():
            out[METRICS_KEY], out["_" + METRICS_KEY] = self._metrics(ended, terminated)
        self._ended = ended
        self._trim()
        return obs, reward, terminated, truncated, out

    def _metrics(
        self, ended: BoolArray, terminated: Any
    ) -> tuple[dict[str, FloatArray], BoolArray]:
        """The metrics of the episodes that ended at the last recorded step, one row per robot."""
        values = {name: np.zeros(self.num_envs) for name in METRIC_NAMES}
        for k in np.flatnonzero(ended).tolist():
            lo = int(self._start[k]) - self._first
            infos = [self._row_info(rec, k) for rec in self._records[lo:]]
            rewards = [float(r[k]) for r in self._rewards[lo:]]
            m = episode_metrics(
                infos,
                rewards,
                priority=self._priority,
                wheel_speed_limit_rad_s=self._limit,
                terminated=bool(terminated[k]),
            ).as_dict()
            for name in METRIC_NAMES:
                values[name][k] = float(m[name])
        return values, ended.copy()

    def _row_info(self, record: Mapping[str, Any], k: int) -> dict[str, Any]:
        """Robot ``k``'s entries of one batched step record, as a single env's info."""
        info: dict[str, Any] = {key: record[key][k] for key in _METRIC_INFO_KEYS if key in record}
        if "intervened" in record:
            info["safety"] = {"intervened": record["intervened"][k]}
        return info

    def _trim(self) -> None:
        """Forget the records older than every ongoing episode."""
        drop = int(self._start.min()) - self._first
        if drop > 0:
            del self._records[:drop]
            del self._rewards[:drop]
            self._first += drop


def make_env(env_id: str, env_config: Mapping[str, Any] | None = None) -> Any:
    """The env an RLlib env runner asks for: a batch with ``num_envs`` in ``env_config``.

    Args:
        env_id: One of :data:`~omni_gym.envs.registration.ENV_IDS`.
        env_config: The env's options (fields of :class:`~omni_gym.envs.config.EnvConfig`),
            :data:`INFO_MODE_KEY` for the batch's wrapper, and ``num_envs``, which RLlib adds in
            ``vector_entry_point`` mode. RLlib's ``EnvContext`` works as it is.

    Returns:
        :class:`EpisodeMetricsVectorEnv` over the native vector env if ``num_envs`` is given,
        else the single env (``gym.make``).

    Raises:
        ValueError: On an unknown id (the env validates its options itself).
    """
    if env_id not in ENV_IDS:
        raise ValueError(f"unknown env id {env_id!r}; valid ids: {', '.join(ENV_IDS)}")
    register_envs()
    options = dict(env_config or {})
    info_mode = options.pop(INFO_MODE_KEY, "metrics")
    num_envs = options.pop("num_envs", None)
    if num_envs is None:
        return gym.make(env_id, **options)
    vec = gym.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **options
    )
    return EpisodeMetricsVectorEnv(vec, info_mode)


def env_creator(env_id: str) -> Any:
    """RLlib's env creator of ``env_id`` (``env_config -> env``, see :func:`make_env`)."""
    if env_id not in ENV_IDS:
        raise ValueError(f"unknown env id {env_id!r}; valid ids: {', '.join(ENV_IDS)}")

    def create(env_config: Mapping[str, Any]) -> Any:
        return make_env(env_id, env_config)

    create.__name__ = f"create_{env_id.replace('-', '_')}"
    return create


def register_rllib_envs() -> tuple[str, ...]:
    """Register an RLlib env creator for each id under the id's name, and return the names."""
    for env_id in ENV_IDS:
        register_env(env_id, env_creator(env_id))
    return ENV_IDS


class EpisodeMetricsCallback(RLlibCallback):  # type: ignore[misc,unused-ignore]
    """Logs each finished episode's benchmark metrics under ``env_runners/omni_gym/<name>``.

    Reads ``info[METRICS_KEY]`` of the episode's last step, as
    :class:`EpisodeMetricsVectorEnv` reports it; the logged values are means over the episodes
    of an iteration.
    """

    def on_episode_end(self, *, episode: Any, metrics_logger: Any = None, **kwargs: Any) -> None:
        """Log the metrics of ``episode`` (nothing if its env reports none)."""
        metrics = episode.get_infos(-1).get(METRICS_KEY)
        if metrics is None or metrics_logger is None:
            return
        for name in METRIC_NAMES:
            metrics_logger.log_value((METRICS_KEY, name), float(metrics[name]), reduce="mean")


__all__ = [
    "INFO_MODES",
    "INFO_MODE_KEY",
    "METRICS_KEY",
    "EpisodeMetricsCallback",
    "EpisodeMetricsVectorEnv",
    "InfoMode",
    "env_creator",
    "make_env",
    "register_rllib_envs",
]
