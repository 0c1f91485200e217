"""Check that every certified command lies in its box (issue 11), over many random steps.

For each env id behind the safety layer, strategy and priority: random actions in the env with
``wheel_accel_limit_rad_s2="auto"``; every step's ``info["wheel_cmd"]`` must lie in
``info["safety"]["bounds"]`` up to a relative tolerance of 1e-12. Prints one line per case and
the worst relative excess (``≤ 0`` inside the box).

Usage::

    python -m agents.box_check --steps 100000
"""

from __future__ import annotations

import argparse
import itertools
import time
from typing import Any

import gymnasium as gym
import numpy as np

import omni_gym  # noqa: F401  (registers the ids)
from omni_gym.control.controller import PRIORITIES
from omni_gym.control.saturation import STRATEGIES

#: The env ids whose commands pass the safety layer.
SAFE_IDS = ("OmniTrackSafe-v0", "OmniTrackResidual-v0")


def box_excess(
    env_id: str, strategy: str, priority: str, steps: int, seed: int = 0, **kwargs: Any
) -> float:
    """The largest relative excess of ``wheel_cmd`` beyond its box over ``steps`` random steps.

    The excess of wheel ``i`` is ``max(lo_i − c_i, c_i − hi_i) / max(1, |lo_i|, |hi_i|)``.

    Returns:
        The worst excess (``≤ 0`` when every command lies in its box).
    """
    env = gym.make(
        env_id, strategy=strategy, priority=priority, wheel_accel_limit_rad_s2="auto", **kwargs
    )
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    worst = -np.inf
    for _ in range(steps):
        action = rng.uniform(-1.0, 1.0, 3).astype(np.float32)
        _, _, terminated, truncated, info = env.step(action)
        lo, hi = info["safety"]["bounds"]
        cmd = info["wheel_cmd"]
        scale = np.maximum(1.0, np.maximum(np.abs(lo), np.abs(hi)))
        worst = max(worst, float(np.max(np.maximum(lo - cmd, cmd - hi) / scale)))
        if terminated or truncated:
            env.reset()
    env.close()
    return worst


def main(argv: list[str] | None = None) -> int:
    """Run every case; exit status 1 if some command left its box by more than 1e-12."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=100_000, help="steps per case")
    parser.add_argument("--robot", default="paper3")
    parser.add_argument("--env-ids", nargs="+", default=list(SAFE_IDS), choices=SAFE_IDS)
    args = parser.parse_args(argv)
    bad = False
    total = 0
    for env_id, strategy, priority in itertools.product(args.env_ids, STRATEGIES, PRIORITIES):
        start = time.perf_counter()
        worst = box_excess(env_id, strategy, priority, args.steps, robot=args.robot)
        total += args.steps
        bad = bad or worst > 1e-12
        print(
            f"{env_id} {strategy:8s} {priority:8s} steps={args.steps} worst excess={worst:.3e} "
            f"({time.perf_counter() - start:.0f} s)",
            flush=True,
        )
    print(f"{total} steps, {'some command left its box' if bad else 'every command in its box'}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
