"""RLlib sampling throughput, side by side: ``python -m omni_gym.bench.rllib`` (``rllib`` extra).

One RLlib ``SingleAgentEnvRunner`` (PPO's default RLModule, MLP [256, 256], exploring) samples
``--steps`` env steps of ``OmniTrackSafe-v0`` with ``--envs`` robots (64) in each of
:data:`MODES`; the modes are interleaved over ``--rounds`` rounds and the best round of each is
kept (the machines are shared and noisy). Ratios are against ``sync``, measured in the same run.

- ``sync``: ``"omni_gym:OmniTrackSafe-v0"``, RLlib's default ``gym_env_vectorize_mode="sync"``
  (a ``SyncVectorEnv`` of single envs), RLlib's default action handling.
- ``vector``: the same id with ``gym_env_vectorize_mode="vector_entry_point"``: one native
  vector env, with its full per-step info.
- ``vector_lean_info``: the env creator of :mod:`omni_gym.integrations.rllib`
  (``"OmniTrackSafe-v0"`` after ``register_rllib_envs()``): the native vector env whose info
  holds only each finished episode's metrics.
- ``vector_lean``: that, and ``normalize_actions=False, clip_actions=False`` (the env clips
  actions itself; RLlib's per-robot unsquash pass is skipped): what ``agents.rllib_train`` runs.

``--profile MODE`` also runs cProfile over one more sample of that mode and prints where the
time goes (the env, the RLModule, RLlib's connectors, its episode bookkeeping) and the functions
with the most own time. Torch runs one thread, as Ray gives each env-runner actor
(``OMP_NUM_THREADS=1``).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time
from collections.abc import Sequence
from typing import Any

#: Benchmark modes: (env, gym_env_vectorize_mode, RLlib normalizes / clips actions).
MODES: dict[str, tuple[str, str, bool]] = {
    "sync": ("omni_gym:OmniTrackSafe-v0", "sync", True),
    "vector": ("omni_gym:OmniTrackSafe-v0", "vector_entry_point", True),
    "vector_lean_info": ("OmniTrackSafe-v0", "vector_entry_point", True),
    "vector_lean": ("OmniTrackSafe-v0", "vector_entry_point", False),
}
#: Where a sample's time goes: label -> (file name part, function name) of a cProfile entry.
PROFILE_GROUPS: dict[str, tuple[str, str]] = {
    "env step as RLlib calls it (DictInfoToList, the env)": ("env_runner.py", "_try_env_step"),
    "  of which OmniTrackVectorEnv.step": ("omni_gym/envs/vector.py", "step"),
    "RLModule forward (torch)": ("torch_rl_module", "forward_exploration"),
    "RLlib connectors (env-to-module, module-to-env)": ("connector_pipeline_v2", "__call__"),
    "  of which env-to-module": ("env_to_module_pipeline", "__call__"),
    "episode bookkeeping (add_env_step)": ("single_agent_episode", "add_env_step"),
    "episode callbacks": ("single_agent_env_runner", "_make_on_episode_callback"),
}


def make_runner(mode: str, num_envs: int) -> Any:
    """A local RLlib env runner of ``mode`` (see :data:`MODES`)."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

    from omni_gym.integrations.rllib import EpisodeMetricsCallback, register_rllib_envs

    register_rllib_envs()
    env, vectorize_mode, normalize = MODES[mode]
    config = (
        PPOConfig()  # type: ignore[no-untyped-call,unused-ignore]
        .environment(env, normalize_actions=normalize, clip_actions=False)
        .env_runners(
            num_env_runners=0,
            num_envs_per_env_runner=num_envs,
            gym_env_vectorize_mode=vectorize_mode,
        )
        .callbacks(EpisodeMetricsCallback)
    )
    return SingleAgentEnvRunner(config=config)


def _sample_time(runner: Any, steps: int) -> float:
    start = time.perf_counter()
    runner.sample(num_timesteps=steps, explore=True)
    return time.perf_counter() - start


def profile(runner: Any, steps: int, top: int = 15) -> str:
    """Profile one sample: the groups of :data:`PROFILE_GROUPS` and the top own times."""
    prof = cProfile.Profile()
    prof.enable()
    runner.sample(num_timesteps=steps, explore=True)
    prof.disable()
    stats = pstats.Stats(prof)
    raw: dict[tuple[str, int, str], tuple[Any, ...]] = stats.stats  # type: ignore[attr-defined]
    total = max(ct for (_, _, name), (_, _, _, ct, _) in raw.items() if name == "sample")
    lines = [f"cProfile of one sample ({total:.2f} s under the profiler):"]
    for label, (file_part, func) in PROFILE_GROUPS.items():
        cum = sum(
            ct for (path, _, name), (_, _, _, ct, _) in raw.items()
            if name == func and file_part in path
        )  # fmt: skip
        lines.append(f"  {label:52s} {cum:6.2f} s  {100 * cum / total:5.1f} %")
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(top)
    lines.append(buf.getvalue())
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark; print a table of env-steps/s and ratios against ``sync``."""
    parser = argparse.ArgumentParser(prog="python -m omni_gym.bench.rllib", description=__doc__)
    parser.add_argument("--envs", type=int, default=64, help="robots per env runner (64)")
    parser.add_argument("--steps", type=int, default=8192, help="env steps per sample (8192)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (3)")
    parser.add_argument("--profile", choices=sorted(MODES), help="also profile this mode")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    runners = {mode: make_runner(mode, args.envs) for mode in MODES}
    for runner in runners.values():  # warm up: compile, first resets, caches
        runner.sample(num_timesteps=min(args.steps, 1024), explore=True)
    times: dict[str, list[float]] = {mode: [] for mode in MODES}
    for _ in range(args.rounds):
        for mode, runner in runners.items():
            times[mode].append(_sample_time(runner, args.steps))
    best = {mode: min(t) for mode, t in times.items()}
    print(f"RLlib sampling, OmniTrackSafe-v0, {args.envs} robots per runner, {args.steps} steps:")
    print(f"  {'mode':18s} {'best s':>7s} {'env-steps/s':>12s} {'vs sync':>8s}   all rounds (s)")
    for mode, t in best.items():
        rounds = ", ".join(f"{x:.2f}" for x in times[mode])
        print(f"  {mode:18s} {t:7.2f} {args.steps / t:12.0f} {best['sync'] / t:7.2f}x   {rounds}")
    if args.profile:
        print(profile(runners[args.profile], args.steps))
    for runner in runners.values():
        runner.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
