"""Gymnasium environments of omni_gym."""

from omni_gym.envs.omni_track import OmniTrackEnv, OmniTrackResidualEnv, OmniTrackSafeEnv
from omni_gym.envs.registration import ENV_IDS

__all__ = ["ENV_IDS", "OmniTrackEnv", "OmniTrackResidualEnv", "OmniTrackSafeEnv"]
