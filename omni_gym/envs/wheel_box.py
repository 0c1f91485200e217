"""The wheels' reachable box of a control period, as the safety layer certifies in it.

With the option ``wheel_accel_limit_rad_s2`` each wheel reaches in one period ``T`` only
``[lo_i, hi_i] = [max(−q̇_max, r_i − a_i T), min(q̇_max, r_i + a_i T)]`` around its measured
speed ``r_i``, clipped to ``±q̇_max`` first so that ``lo ≤ r ≤ hi``. A robot whose box is the
whole ``±q̇_max`` on every wheel (:func:`full_boxes`) is certified velocity-only, the paper, so a
huge acceleration limit gives the velocity-only results bit for bit. The layer's (the model
robot's) ``q̇_max`` is the one used.
"""

from __future__ import annotations

import numpy as np

from omni_gym.compiler import jit
from omni_gym.envs.config import EnvConfig
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.accel import wheel_accel_limit
from omni_gym.sim.params import PhysicsParams
from omni_gym.types import BoolArray, FloatArray

__all__ = ["accel_step", "full_boxes", "wheel_box"]


def accel_step(
    cfg: EnvConfig, robot: OmniRobot, params: PhysicsParams, mode: str
) -> FloatArray | None:
    """Each wheel's speed change per period ``a_i T`` (rad/s, (n,)), None without the option.

    Raises:
        ValueError: With the option in the ``direct`` mode (``OmniTrack-v0``), which has no
            layer to certify in the box.
    """
    option = cfg.wheel_accel_limit_rad_s2
    if option is None:
        return None
    if mode == "direct":
        raise ValueError(
            "wheel_accel_limit_rad_s2 needs the safety layer (OmniTrackSafe-v0 or "
            "OmniTrackResidual-v0); OmniTrack-v0 sends its twist to the actuators unfiltered"
        )
    auto = option == "auto"
    accel = wheel_accel_limit(robot, params) if auto else np.full(robot.n_wheels, float(option))
    return accel * params.control_period_s


@jit
def wheel_box(speeds: FloatArray, step: FloatArray, limit: float) -> FloatArray:
    """The boxes ``(r, lo, hi)`` (N, 3, n) around the measured ``speeds`` (N, n), see the module."""
    rows, n = speeds.shape
    box = np.empty((rows, 3, n))
    for b in range(rows):
        for i in range(n):
            v = speeds[b, i]
            r = -limit if v < -limit else (limit if v > limit else v)
            lo, hi = r - step[i], r + step[i]
            box[b, 0, i] = r
            box[b, 1, i] = -limit if lo < -limit else lo
            box[b, 2, i] = limit if hi > limit else hi
    return box


@jit
def full_boxes(box: FloatArray, limit: float) -> BoolArray:
    """Per robot (N,), whether its box is the whole ``±q̇_max`` (certified velocity-only)."""
    rows, _, n = box.shape
    full = np.empty(rows, dtype=np.bool_)
    for b in range(rows):
        whole = True
        for i in range(n):
            whole = whole and box[b, 1, i] == -limit and box[b, 2, i] == limit
        full[b] = whole
    return full
