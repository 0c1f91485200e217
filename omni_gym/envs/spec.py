"""What an ``OmniTrack`` env is, for one robot: spaces, scales, constants, physics parameters.

Shared by the single and the vector env and by their :class:`~omni_gym.envs.core.TrackingCore`.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np
from gymnasium import spaces

from omni_gym.envs.config import EnvConfig, check_keys
from omni_gym.sim.physics import PhysicsParams
from omni_gym.types import FloatArray

#: What reaches the wheels: ``IK·twist`` (direct), the safety layer (safe), or the classical
#: controller's tasks with the action as a residual task (residual).
Mode = Literal["direct", "safe", "residual"]

#: Normalisation of positions in the observation (m).
POSITION_SCALE_M = 1.0
#: Bound of every observation component after normalisation.
OBS_BOUND = 10.0
#: Length scale of the position reward term (m) and of the heading term (rad).
POSITION_REWARD_SCALE_M = 0.5
HEADING_REWARD_SCALE_RAD = 0.5
#: Names of the reward terms, in the order of their sum.
REWARD_TERMS = ("position", "heading", "clip", "command_rate")

__all__ = [
    "HEADING_REWARD_SCALE_RAD",
    "OBS_BOUND",
    "POSITION_REWARD_SCALE_M",
    "POSITION_SCALE_M",
    "REWARD_TERMS",
    "Mode",
    "action_scales",
    "env_spaces",
    "physics_params",
]


def env_spaces(
    cfg: EnvConfig, n_wheels: int
) -> tuple[spaces.Box[np.float32], spaces.Box[np.float32]]:
    """The observation space and the action space of one robot.

    The observation's components are the table of :class:`~omni_gym.envs.omni_track.OmniTrackEnv`.
    """
    obs_dim = 11 + 3 * len(cfg.lookahead_steps) + n_wheels
    return (
        spaces.Box(-OBS_BOUND, OBS_BOUND, (obs_dim,), np.float32),
        spaces.Box(-1.0, 1.0, (3,), np.float32),
    )


def action_scales(cfg: EnvConfig) -> tuple[FloatArray, FloatArray]:
    """What an action of 1 commands: the twist ``(v_x, v_y, ω)`` and the residual twist."""
    v, w = cfg.max_linear_speed_m_s, cfg.max_angular_speed_rad_s
    rv, rw = cfg.residual_linear_speed_m_s, cfg.residual_angular_speed_rad_s
    return np.array([v, v, w]), np.array([rv, rv, rw])


def physics_params(cfg: EnvConfig) -> PhysicsParams:
    """The robot's physics defaults, then the configuration's overrides (keys validated)."""
    valid = [f.name for f in dataclasses.fields(PhysicsParams)]
    check_keys(cfg.physics, valid, "physics parameter")
    merged = {**cfg.robot_design().physics, **cfg.physics}
    if "chassis_radius_m" in cfg.physics and "chassis_box_m" not in cfg.physics:
        merged.pop("chassis_box_m", None)  # the user asked for a circle
    return PhysicsParams(**merged)
