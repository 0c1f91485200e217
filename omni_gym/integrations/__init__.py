"""Adapters to optional packages; each submodule imports its package, this package does not.

:mod:`~omni_gym.integrations.sb3`: the batched env as a stable-baselines3 ``VecEnv`` (the
``train`` extra); :mod:`~omni_gym.integrations.rllib`: the envs registered with Ray RLlib,
batched, with the benchmark's episode metrics as RLlib metrics (the ``rllib`` extra).
"""
