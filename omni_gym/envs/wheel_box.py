"""The wheels' reachable box of a control period and the safety layer's certificate in it.

With the option ``wheel_accel_limit_rad_s2`` (issue 11) each wheel reaches in one period ``T``
only ``[lo_i, hi_i] = [max(−q̇_max, r_i − a_i T), min(q̇_max, r_i + a_i T)]`` around its
measured speed ``r_i``. A measured speed beyond ``±q̇_max`` (a wheel spun up while sliding, or
the speed loop's overshoot) is clipped to the limit first, so that ``lo ≤ r ≤ hi`` always holds
(the command then brings such a wheel back towards the limit). A robot whose box is the whole
``±q̇_max`` on every wheel (``a_i T`` large against its speeds) is certified velocity-only, the
paper, so a huge acceleration limit gives the velocity-only results bit for bit. The layer's
(the model robot's) ``q̇_max`` is the one used, as :meth:`SafetyLayer.certify` uses it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from omni_gym.envs.config import EnvConfig
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.accel import wheel_accel_limit
from omni_gym.sim.params import PhysicsParams
from omni_gym.types import FloatArray

__all__ = ["accel_step", "box_kwargs", "wheel_box"]


def accel_step(cfg: EnvConfig, robot: OmniRobot, params: PhysicsParams) -> FloatArray | None:
    """Each wheel's speed change per period ``a_i T`` (rad/s, (n,)), None without the option."""
    option = cfg.wheel_accel_limit_rad_s2
    if option is None:
        return None
    if option == "auto":
        accel = wheel_accel_limit(robot, params)
    else:
        accel = np.full(robot.n_wheels, float(option))
    return accel * params.control_period_s


def wheel_box(speeds: FloatArray, step: FloatArray, limit: float) -> FloatArray:
    """The boxes ``(r, lo, hi)`` (N, 3, n) around the measured ``speeds`` (N, n), see the module."""
    r = np.clip(speeds, -limit, limit)
    return np.stack([r, np.maximum(-limit, r - step), np.minimum(limit, r + step)], axis=1)


def box_kwargs(box: FloatArray, limit: float) -> list[dict[str, Any]]:
    """Per robot, the certify keywords: none for a full box (velocity-only), else its box.

    Args:
        box: The boxes (N, 3, n) of :func:`wheel_box`.
        limit: ``q̇_max`` of the layer.

    Returns:
        ``{}`` or ``{"bounds": (lo, hi), "current": r}`` per robot.
    """
    full = np.all((box[:, 1] == -limit) & (box[:, 2] == limit), axis=1)
    return [
        {} if full[b] else {"bounds": (box[b, 1], box[b, 2]), "current": box[b, 0]}
        for b in range(box.shape[0])
    ]
