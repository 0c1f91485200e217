"""Micro-benchmark of :class:`omni_gym.sim.physics.OmniPhysics` (µs per control step).

Run ``python -m omni_gym.bench.physics`` (add ``--lunar`` to compare with gymnasium's
``LunarLanderContinuous-v3``, which needs the box2d extra). Each scenario times blocks of
``--block`` steps after a reset (the reset is not timed) in CPU time of this process
(``time.process_time``) and reports the best of ``--repeat`` rounds, which filters out other
processes on a busy machine.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import numpy as np

from omni_gym.bench.measure import steps_per_second
from omni_gym.model.robot import FloatArray, OmniRobot
from omni_gym.sim.physics import OmniPhysics, PhysicsParams


def time_steps(
    phys: OmniPhysics,
    cmds: Sequence[FloatArray],
    pose: tuple[float, float, float],
    block: int,
    repeat: int,
) -> float:
    """Best-of-``repeat`` mean time of one :meth:`OmniPhysics.step` (µs)."""
    best = float("inf")
    for _ in range(repeat):
        total = 0.0
        for start in range(0, len(cmds), block):
            phys.reset(pose)
            t0 = time.process_time()
            for cmd in cmds[start : start + block]:
                phys.step(cmd)
            total += time.process_time() - t0
        best = min(best, total)
    return best / len(cmds) * 1e6


def time_lunar_lander(steps: int) -> float:
    """Mean time of one ``LunarLanderContinuous-v3`` step with random actions (µs, CPU time)."""
    import gymnasium as gym  # only for this comparison

    env = gym.make("LunarLanderContinuous-v3")
    try:
        return 1e6 / steps_per_second(env, steps, clock=time.process_time)
    finally:
        env.close()


def main(argv: Sequence[str] | None = None) -> dict[str, float]:
    """Run the benchmark and print µs per step (and per substep) for each scenario.

    Args:
        argv: Command-line arguments (``--steps``, ``--block``, ``--repeat``, ``--lunar``).

    Returns:
        Scenario name → µs per step.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="steps per scenario")
    parser.add_argument("--block", type=int, default=40, help="steps between resets")
    parser.add_argument("--repeat", type=int, default=5, help="rounds; the best is reported")
    parser.add_argument("--lunar", action="store_true", help="also time LunarLanderContinuous-v3")
    args = parser.parse_args(argv)

    robot = OmniRobot.paper()
    qmax = robot.wheel_speed_limit_rad_s
    rng = np.random.default_rng(0)
    n = args.steps
    push = robot.inverse_kinematics([0.0, 1.0, 0.0])
    scenarios: dict[str, tuple[list[FloatArray], tuple[float, float, float], int, bool]] = {
        "constant moderate command": ([np.array([2.0, -4.0, 2.5])] * n, (0.0, 0.0, 0.0), 40, True),
        "random-walk command": (
            list(np.clip(np.cumsum(rng.normal(0.0, 0.5, (n, 3)), axis=0), -qmax, qmax)),
            (0.0, 0.0, 0.0),
            args.block,
            True,
        ),
        "uniform random command (saturating)": (
            list(rng.uniform(-1.5 * qmax, 1.5 * qmax, (n, 3))),
            (0.0, 0.0, 0.0),
            args.block,
            True,
        ),
        "uniform random command, slippery floor μ=0.3": (
            list(rng.uniform(-1.5 * qmax, 1.5 * qmax, (n, 3))),
            (0.0, 0.0, 0.0),
            args.block,
            True,
        ),
        "pushing against a wall": (
            [push / np.max(np.abs(push)) * qmax] * n,
            (0.0, 2.6, 0.0),
            200,
            True,
        ),
        "constant moderate, pymunk every substep": (
            [np.array([2.0, -4.0, 2.5])] * n,
            (0.0, 0.0, 0.0),
            40,
            False,
        ),
    }
    substeps = PhysicsParams().substeps
    results: dict[str, float] = {}
    for name, (cmds, pose, block, fast_path) in scenarios.items():
        params = PhysicsParams(friction_coefficient=0.3) if "μ=0.3" in name else PhysicsParams()
        phys = OmniPhysics(robot, params, contact_free_fast_path=fast_path)
        us = time_steps(phys, cmds, pose, block, args.repeat)
        results[name] = us
        print(f"{name:42s} {us:7.1f} µs/step  {us / substeps:5.2f} µs/substep", flush=True)
    phys = OmniPhysics(robot)
    t0 = time.process_time()
    for _ in range(200):
        phys.reset((0.0, 0.0, 0.0))
    results["reset"] = (time.process_time() - t0) / 200 * 1e6
    print(f"{'reset':42s} {results['reset']:7.1f} µs")
    if args.lunar:
        lunar = time_lunar_lander(n)
        results["LunarLanderContinuous-v3"] = lunar
        print(f"{'LunarLanderContinuous-v3 (full env step)':42s} {lunar:7.1f} µs/step")
    return results


if __name__ == "__main__":
    main()
