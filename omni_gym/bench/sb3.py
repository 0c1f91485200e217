"""The ``sb3`` section of the throughput benchmark: PPO training throughput, side by side.

See :mod:`omni_gym.bench.main` for what the section measures and its target.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from omni_gym.bench.measure import Budget, Row, interleaved_rounds, paired, row

__all__ = ["SB3_SETTINGS", "bench_sb3", "null_vec_env"]


#: PPO settings of the ``sb3`` section: ``(label, batch_size, n_epochs, has the target)``. The
#: first are the batch size and epochs of the shipped vectorized configs
#: (``configs/agents/ppo_safe.yaml``, ``ppo_residual.yaml``; the bench trains ``OmniTrack-v0``
#: with PPO's other defaults), the second SB3's default ``n_epochs`` with a small batch, where
#: PPO's own update leaves an env almost no room (see the ceiling rows).
SB3_SETTINGS = (
    ("batch 1024, 5 epochs", 1024, 5, True),
    ("batch 256, 10 epochs", 256, 10, False),
)


def bench_sb3(budget: Budget) -> list[Row]:
    """PPO training throughput on the batched adapter against Dummy/SubprocVecEnv."""
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.logger import Logger
        from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

        from omni_gym.integrations.sb3 import make_sb3_vec_env
    except ImportError as err:
        print(f"skipping the sb3 section: {err}", file=sys.stderr)
        return []
    torch.set_num_threads(1)
    if budget.quick:
        batched_envs, single_envs, rollout = 16, 2, 256
    else:
        batched_envs, single_envs, rollout = 64, 8, 16384
    env_id = "OmniTrack-v0"

    def learn_rate(
        make: Callable[[], VecEnv], n_envs: int, batch_size: int, epochs: int
    ) -> Callable[[], float]:
        def measure() -> float:
            venv = make()
            model = PPO(
                "MlpPolicy",
                venv,
                n_steps=rollout // n_envs,
                batch_size=batch_size,
                n_epochs=epochs,
                seed=0,
                device="cpu",
                verbose=0,
            )
            model.set_logger(Logger(folder=None, output_formats=[]))  # no SB3-* folder in /tmp
            start = time.perf_counter()
            model.learn(total_timesteps=rollout)
            elapsed = time.perf_counter() - start
            venv.close()
            return model.num_timesteps / elapsed

        return measure

    probe = make_sb3_vec_env(env_id, 1)
    spaces = (probe.observation_space, probe.action_space)
    probe.close()
    rows = []
    # --quick: one setting (both would shrink to the same smoke run).
    for _, batch, epochs, has_target in SB3_SETTINGS[:1] if budget.quick else SB3_SETTINGS:
        batch_size = min(batch, rollout)
        n_epochs = 1 if budget.quick else epochs
        setting = f"batch {batch_size}, {n_epochs} epoch{'s' if n_epochs > 1 else ''}"
        runs = {
            "batched": learn_rate(
                lambda: make_sb3_vec_env(env_id, batched_envs, seed=0),
                batched_envs, batch_size, n_epochs,
            ),
            "dummy": learn_rate(
                lambda: make_vec_env(env_id, n_envs=single_envs, seed=0, vec_env_cls=DummyVecEnv),
                single_envs, batch_size, n_epochs,
            ),
            "null": learn_rate(
                lambda: null_vec_env(VecEnv, batched_envs, *spaces),
                batched_envs, batch_size, n_epochs,
            ),
        }  # fmt: skip
        if has_target:
            runs["subproc"] = learn_rate(
                # "omni_gym:" makes each worker import (and so register) the package: a worker
                # does not re-import a package's __main__.
                lambda: make_vec_env(
                    f"omni_gym:{env_id}", n_envs=single_envs, seed=0, vec_env_cls=SubprocVecEnv
                ),
                single_envs, batch_size, n_epochs,
            )  # fmt: skip
        print(f"  sb3 ({setting}): {', '.join(runs)}", file=sys.stderr, flush=True)
        rate = interleaved_rounds(runs, budget.rounds)
        label = f"PPO ({setting}) on OmniTrackSB3VecEnv ({batched_envs} robots)"
        dummy_name = f"PPO ({setting}) on DummyVecEnv ({single_envs} envs)"
        rows.append(
            row("sb3", label, dummy_name, *paired(rate["batched"], rate["dummy"]),
                at_least=3 if has_target else None)
        )  # fmt: skip
        if has_target:
            subproc_name = f"PPO ({setting}) on SubprocVecEnv ({single_envs} envs)"
            rows.append(row("sb3", label, subproc_name, *paired(rate["batched"], rate["subproc"])))
        # The ceiling: PPO alone (an env that costs nothing), against the same DummyVecEnv
        # measurements. No env can make PPO train faster than this, so it bounds the ratio.
        null_name = f"PPO ({setting}) on a zero-cost VecEnv ({batched_envs} envs, the ceiling)"
        rows.append(row("sb3", null_name, dummy_name, *paired(rate["null"], rate["dummy"])))
    return rows


def null_vec_env(base: type, n_envs: int, observation_space: Any, action_space: Any) -> Any:
    """A stable-baselines3 ``VecEnv`` whose step costs (almost) nothing: PPO's own ceiling.

    Observations are zeros, rewards zero, and every env ends its episode each 400 steps (the
    default episode length), so PPO's bookkeeping of episode ends is exercised as with ours.
    """

    class NullVecEnv(base):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__(n_envs, observation_space, action_space)
            self._obs = np.zeros((n_envs, *observation_space.shape), dtype=np.float32)
            self._t = 0

        def reset(self) -> Any:
            self._t = 0
            return self._obs.copy()

        def step_async(self, actions: Any) -> None:
            self._t += 1

        def step_wait(self) -> Any:
            done = self._t % 400 == 0
            dones = np.full(n_envs, done)
            infos: list[dict[str, Any]] = [
                {"terminal_observation": self._obs[0], "TimeLimit.truncated": True} if done else {}
                for _ in range(n_envs)
            ]
            return self._obs.copy(), np.zeros(n_envs, dtype=np.float32), dones, infos

        def close(self) -> None:
            pass

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [None] * n_envs

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            pass

        def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any) -> Any:
            return [None] * n_envs

        def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list[bool]:
            return [False] * n_envs

    return NullVecEnv()
