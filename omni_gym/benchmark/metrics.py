"""Per-episode metrics of the benchmark, from the step ``info`` dicts; pure numpy.

:func:`episode_metrics` reads what the ``OmniTrack`` envs report every step (``t``, ``e_pos``,
``e_heading``, ``wheel_cmd``, ``clipped`` and, behind the safety layer, ``safety``; see the
``OmniTrackEnv`` docstring) and the rewards, and returns an :class:`EpisodeMetrics`.
:func:`aggregate` gives mean and standard deviation over episodes.

Definitions (``e_k`` the true error after step ``k``, ``t_k`` its time):

- ``rms_pos_m`` / ``rms_heading_rad``: ``sqrt(mean_k e_k²)`` over the steps.
- ``final_pos_m`` / ``final_heading_rad``: ``|e|`` after the last step.
- ``settling_time_s``: of the *high-priority* task (``position`` or ``heading``), the first
  time ``t_k`` from which on every later error stays below the threshold
  (:data:`POSITION_SETTLING_THRESHOLD_M` = 5 cm, :data:`HEADING_SETTLING_THRESHOLD_RAD` =
  0.05 rad). If the error is below it from the first step on, ``t_1``; if it is still above it
  after the last step, the episode never settled: ``settled`` is False and the value is the
  episode's duration ``t_K`` (censored, so means stay finite). ``settling_time_pos_s`` and
  ``settling_time_heading_s`` are the same for each task regardless of the priority.
- ``peak_cmd_ratio``: ``max_k ‖q̇_cmd,k‖∞ / q̇_max`` of ``info["wheel_cmd"]`` (what reached the
  actuators); above 1 means a wheel was commanded past its limit.
- ``clip_frac``: fraction of steps with ``info["clipped"]`` (the actuator clipped).
- ``intervention_rate``: fraction of steps with ``info["safety"]["intervened"]`` (0 without a
  safety layer).
- ``slip_frac``: fraction of steps in which some wheel slips faster than
  :data:`SLIP_THRESHOLD_M_S` (1 cm/s) over the floor, ``max_i |info["wheel_slip"]_i|``; NaN
  when the infos carry no ``wheel_slip``.
- ``torque_sat_frac``: mean over the steps of ``info["torque_saturated"]``, the share of the
  period's wheel-substeps with the motor at ``±τ_max``; NaN when the infos carry none.
- ``direction_error_rad``: how the motors distort the direction of a commanded change. At step
  ``k ≥ 1`` the command asks the wheels to change by ``δc_k = q̇_cmd,k − q̇_k−1`` (``q̇`` the
  measured speeds, ``info["wheel_measured"]``) and they change by ``δm_k = q̇_k − q̇_k−1``; the
  metric is the mean angle ``arccos(δc·δm / (‖δc‖ ‖δm‖))`` over the steps in which the command
  changes (``‖q̇_cmd,k − q̇_cmd,k−1‖ >`` :data:`COMMAND_CHANGE_THRESHOLD_RAD_S`) and both changes
  exceed that threshold; NaN when no step qualifies or the infos carry no ``wheel_measured``.
- ``episode_return``: sum of the rewards; ``length``: number of steps; ``terminated``: the episode
  ended early (position error past ``max_position_error_m``).

Example:
    >>> import numpy as np
    >>> infos = [
    ...     {"t": 0.05 * (k + 1), "e_pos": e, "e_heading": 0.0, "wheel_cmd": np.full(3, 4.35),
    ...      "clipped": False}
    ...     for k, e in enumerate([0.3, 0.1, 0.04, 0.02])
    ... ]
    >>> m = episode_metrics(infos, [1.0] * 4, priority="position", wheel_speed_limit_rad_s=8.7)
    >>> round(m.settling_time_s, 2), m.settled, m.peak_cmd_ratio
    (0.15, True, 0.5)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from omni_gym.types import FloatArray

#: Band of the position task's settling time (m).
POSITION_SETTLING_THRESHOLD_M = 0.05
#: Band of the heading task's settling time (rad).
HEADING_SETTLING_THRESHOLD_RAD = 0.05
#: Relative tolerance above ``q̇_max`` before a command counts as past the limit (float32 actions).
LIMIT_TOLERANCE = 1e-6
PRIORITY_NAMES = ("position", "heading")
#: A wheel slipping faster than this over the floor (m/s) counts in ``slip_frac``; a rolling
#: wheel's slip at the end of a period is a few mm/s at most (the chassis turns during a substep).
SLIP_THRESHOLD_M_S = 0.01
#: A command change (rad/s, ∞-norm over the wheels) below this is no change for
#: ``direction_error_rad``: the angle of a vanishing change is noise.
COMMAND_CHANGE_THRESHOLD_RAD_S = 1e-3


@dataclass(frozen=True)
class EpisodeMetrics:
    """The metrics of one episode (see the module docstring for the definitions)."""

    episode_return: float
    length: int
    duration_s: float
    terminated: bool
    rms_pos_m: float
    final_pos_m: float
    rms_heading_rad: float
    final_heading_rad: float
    settling_time_s: float
    settled: bool
    settling_time_pos_s: float
    settling_time_heading_s: float
    peak_cmd_ratio: float
    over_limit_frac: float
    clip_frac: float
    intervention_rate: float
    slip_frac: float
    torque_sat_frac: float
    direction_error_rad: float

    def as_dict(self) -> dict[str, float | int | bool]:
        """Plain data (JSON-ready)."""
        return asdict(self)


#: Names of the numeric fields aggregated by :func:`aggregate`, in table order.
METRIC_NAMES: tuple[str, ...] = tuple(f.name for f in fields(EpisodeMetrics))


@dataclass(frozen=True)
class MeanStd:
    """Mean and (population) standard deviation of one metric over episodes."""

    mean: float
    std: float

    def format(self, digits: int = 3) -> str:
        """``"mean ± std"`` with ``digits`` significant digits."""
        return f"{self.mean:.{digits}g} ± {self.std:.{digits}g}"


def settling_time(
    times: Sequence[float] | FloatArray,
    errors: Sequence[float] | FloatArray,
    threshold: float,
) -> tuple[float, bool]:
    """First time from which on ``|error|`` stays below ``threshold``.

    Args:
        times: Sample times (s), increasing.
        errors: Errors at those times (signed or not).
        threshold: The band (same unit as the errors), positive.

    Returns:
        ``(time, settled)``. Not settled (the last sample is outside the band): the last time.

    Raises:
        ValueError: On empty or mismatched inputs or a non-positive threshold.
    """
    t = np.asarray(times, dtype=np.float64)
    e = np.abs(np.asarray(errors, dtype=np.float64))
    if t.ndim != 1 or t.shape != e.shape or t.size == 0:
        raise ValueError(
            f"times and errors must be 1-D of equal, non-zero length, got {t.shape} and {e.shape}"
        )
    if not (math.isfinite(threshold) and threshold > 0.0):
        raise ValueError(f"threshold must be a positive number, got {threshold}")
    outside = np.flatnonzero(~(e < threshold))  # NaN counts as outside
    if outside.size == 0:
        return float(t[0]), True
    last = int(outside[-1])
    if last == t.size - 1:
        return float(t[-1]), False
    return float(t[last + 1]), True


def episode_metrics(
    infos: Sequence[Mapping[str, Any]],
    rewards: Sequence[float] | FloatArray,
    *,
    priority: str,
    wheel_speed_limit_rad_s: float,
    terminated: bool = False,
    position_threshold_m: float = POSITION_SETTLING_THRESHOLD_M,
    heading_threshold_rad: float = HEADING_SETTLING_THRESHOLD_RAD,
) -> EpisodeMetrics:
    """Metrics of one episode from its step infos and rewards.

    Args:
        infos: The ``info`` dict of every ``step`` (not the one of ``reset``), in order.
        rewards: The reward of every step.
        priority: The high-priority task, ``"position"`` or ``"heading"``.
        wheel_speed_limit_rad_s: ``q̇_max`` (rad/s).
        terminated: Whether the episode ended by termination.
        position_threshold_m: Settling band of the position error.
        heading_threshold_rad: Settling band of the heading error.

    Raises:
        ValueError: On an empty episode, a length mismatch, an unknown priority, a missing info
            key or a non-positive limit.
    """
    if priority not in PRIORITY_NAMES:
        raise ValueError(f"unknown priority {priority!r}; valid priorities: position, heading")
    if not (math.isfinite(wheel_speed_limit_rad_s) and wheel_speed_limit_rad_s > 0.0):
        raise ValueError(f"wheel_speed_limit_rad_s must be positive, got {wheel_speed_limit_rad_s}")
    n = len(infos)
    r = np.asarray(rewards, dtype=np.float64)
    if n == 0:
        raise ValueError("an episode needs at least one step")
    if r.shape != (n,):
        raise ValueError(f"got {n} infos but rewards of shape {r.shape}")
    for key in ("t", "e_pos", "e_heading", "wheel_cmd", "clipped"):
        if key not in infos[0]:
            raise ValueError(f"step info lacks {key!r}; keys present: {', '.join(infos[0])}")
    t = np.array([float(i["t"]) for i in infos])
    e_pos = np.array([float(i["e_pos"]) for i in infos])
    e_head = np.abs(np.array([float(i["e_heading"]) for i in infos]))
    peaks = np.array([float(np.max(np.abs(np.asarray(i["wheel_cmd"])))) for i in infos])
    clipped = np.array([bool(i["clipped"]) for i in infos])
    intervened = np.array([bool(i.get("safety", {}).get("intervened", False)) for i in infos])
    slip_frac = torque_sat_frac = math.nan
    if "wheel_slip" in infos[0]:
        slip = [float(np.max(np.abs(np.asarray(i["wheel_slip"])))) for i in infos]
        slip_frac = float(np.mean(np.array(slip) > SLIP_THRESHOLD_M_S))
    if "torque_saturated" in infos[0]:
        torque_sat_frac = float(np.mean([float(i["torque_saturated"]) for i in infos]))
    ts_pos, settled_pos = settling_time(t, e_pos, position_threshold_m)
    ts_head, settled_head = settling_time(t, e_head, heading_threshold_rad)
    high_pos = priority == "position"
    ratio = peaks / wheel_speed_limit_rad_s
    return EpisodeMetrics(
        episode_return=float(np.sum(r)),
        length=n,
        duration_s=float(t[-1]),
        terminated=bool(terminated),
        rms_pos_m=float(np.sqrt(np.mean(e_pos**2))),
        final_pos_m=float(e_pos[-1]),
        rms_heading_rad=float(np.sqrt(np.mean(e_head**2))),
        final_heading_rad=float(e_head[-1]),
        settling_time_s=ts_pos if high_pos else ts_head,
        settled=settled_pos if high_pos else settled_head,
        settling_time_pos_s=ts_pos,
        settling_time_heading_s=ts_head,
        peak_cmd_ratio=float(np.max(ratio)),
        over_limit_frac=float(np.mean(ratio > 1.0 + LIMIT_TOLERANCE)),
        clip_frac=float(np.mean(clipped)),
        intervention_rate=float(np.mean(intervened)),
        slip_frac=slip_frac,
        torque_sat_frac=torque_sat_frac,
        direction_error_rad=direction_error(infos),
    )


def direction_error(infos: Sequence[Mapping[str, Any]]) -> float:
    """``direction_error_rad`` of the module docstring (NaN without ``wheel_measured``)."""
    if "wheel_measured" not in infos[0] or len(infos) < 2:
        return math.nan
    cmd = np.array([np.asarray(i["wheel_cmd"], dtype=np.float64) for i in infos])
    meas = np.array([np.asarray(i["wheel_measured"], dtype=np.float64) for i in infos])
    asked = cmd[1:] - meas[:-1]
    done = meas[1:] - meas[:-1]
    eps = COMMAND_CHANGE_THRESHOLD_RAD_S
    changed = np.max(np.abs(cmd[1:] - cmd[:-1]), axis=1) > eps
    use = changed & (np.max(np.abs(asked), axis=1) > eps) & (np.max(np.abs(done), axis=1) > eps)
    if not use.any():
        return math.nan
    a, d = asked[use], done[use]
    cos = np.sum(a * d, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(d, axis=1))
    # math.acos, not np.arccos: numpy's AVX-512 arccos rounds otherwise than libm's, which made
    # the last bits of the leaderboard depend on the CPU.
    return float(np.mean([math.acos(c) for c in np.clip(cos, -1.0, 1.0).tolist()]))


def aggregate(episodes: Sequence[EpisodeMetrics]) -> dict[str, MeanStd]:
    """Mean and standard deviation of every metric over episodes (booleans as fractions).

    Raises:
        ValueError: On an empty sequence.
    """
    if not episodes:
        raise ValueError("aggregate needs at least one episode")
    columns = {name: np.array([float(getattr(m, name)) for m in episodes]) for name in METRIC_NAMES}
    return {name: MeanStd(float(np.mean(v)), float(np.std(v))) for name, v in columns.items()}


__all__ = [
    "COMMAND_CHANGE_THRESHOLD_RAD_S",
    "HEADING_SETTLING_THRESHOLD_RAD",
    "METRIC_NAMES",
    "POSITION_SETTLING_THRESHOLD_M",
    "EpisodeMetrics",
    "MeanStd",
    "aggregate",
    "direction_error",
    "episode_metrics",
    "settling_time",
]
