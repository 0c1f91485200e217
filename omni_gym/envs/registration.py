"""Registration of the environment ids with Gymnasium (imports nothing heavy)."""

from __future__ import annotations

import gymnasium as gym

#: The registered ids, reachable as ``gym.make(ID)`` after ``import omni_gym`` or as
#: ``gym.make("omni_gym:ID")``, and batched as
#: ``gym.make_vec(ID, num_envs=N, vectorization_mode="vector_entry_point")``.
ENV_IDS = ("OmniTrack-v0", "OmniTrackSafe-v0", "OmniTrackResidual-v0")


def register_envs() -> None:
    """Register the ids with Gymnasium (idempotent)."""
    for env_id in ENV_IDS:
        # ID X-v0 is omni_track.XEnv and vector.XVectorEnv (X: OmniTrack, OmniTrackSafe, ...).
        name = env_id.removesuffix("-v0")
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=f"omni_gym.envs.omni_track:{name}Env",
                vector_entry_point=f"omni_gym.envs.vector:{name}VectorEnv",
            )
