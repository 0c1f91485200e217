"""Registration of the environment ids with Gymnasium (imports nothing heavy)."""

from __future__ import annotations

import gymnasium as gym

#: The registered ids, reachable as ``gym.make(ID)`` after ``import omni_gym`` or as
#: ``gym.make("omni_gym:ID")``.
ENV_IDS = ("OmniTrack-v0", "OmniTrackSafe-v0", "OmniTrackResidual-v0")

_ENTRY_POINTS = {
    "OmniTrack-v0": "omni_gym.envs.omni_track:OmniTrackEnv",
    "OmniTrackSafe-v0": "omni_gym.envs.omni_track:OmniTrackSafeEnv",
    "OmniTrackResidual-v0": "omni_gym.envs.omni_track:OmniTrackResidualEnv",
}

#: The batched implementations, for
#: ``gym.make_vec(ID, num_envs=N, vectorization_mode="vector_entry_point")``.
_VECTOR_ENTRY_POINTS = {
    "OmniTrack-v0": "omni_gym.envs.vector:OmniTrackVectorEnv",
    "OmniTrackSafe-v0": "omni_gym.envs.vector:OmniTrackSafeVectorEnv",
    "OmniTrackResidual-v0": "omni_gym.envs.vector:OmniTrackResidualVectorEnv",
}


def register_envs() -> None:
    """Register the ids with Gymnasium (idempotent)."""
    for env_id, entry_point in _ENTRY_POINTS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=entry_point,
                vector_entry_point=_VECTOR_ENTRY_POINTS[env_id],
            )
