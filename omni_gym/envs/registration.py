"""Registration of the environment ids with Gymnasium (imports nothing heavy)."""

from __future__ import annotations

import gymnasium as gym

#: The registered ids, reachable as ``gym.make(ID)`` after ``import omni_gym`` or as
#: ``gym.make("omni_gym:ID")``.
ENV_IDS = ("OmniTrack-v0", "OmniTrackSafe-v0", "OmniTrackResidual-v0")


def register_envs() -> None:
    """Register the ids with Gymnasium (idempotent), each with its batched implementation.

    ``OmniTrack<Kind>-v0`` is ``omni_track:OmniTrack<Kind>Env``, and for ``gym.make_vec(ID,
    num_envs=N, vectorization_mode="vector_entry_point")`` ``vector:OmniTrack<Kind>VectorEnv``.
    """
    for env_id in ENV_IDS:
        if env_id not in gym.registry:
            name = env_id.removesuffix("-v0")
            gym.register(
                id=env_id,
                entry_point=f"omni_gym.envs.omni_track:{name}Env",
                vector_entry_point=f"omni_gym.envs.vector:{name}VectorEnv",
            )
