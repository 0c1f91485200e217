"""Throughput of the batched physics: ``python -m omni_gym.bench.batch``.

Measures control periods (robot-steps) per second of
:class:`~omni_gym.sim.batch.BatchOmniPhysics` against
:class:`~omni_gym.sim.batch.LoopedBatchPhysics` (``N`` single physics in a loop) and against
:func:`~omni_gym.sim.batch.bare_physics_rate` (pymunk alone, no robot model) at the
same ``N``, in the same run, and prints a table of ratios. Each figure is the median of
``--rounds`` interleaved repeats, since the machines are shared and noisy. Two command profiles:
random saturating commands in ``[-1.5, 1.5]·q̇_max`` and moderate ones in ``[-0.5, 0.5]·q̇_max``,
a fresh draw every period; the robots start uniformly in the inner half of the arena.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable, Sequence

import numpy as np

from omni_gym.model.robot import OmniRobot
from omni_gym.sim.batch import BatchOmniPhysics, LoopedBatchPhysics, bare_physics_rate
from omni_gym.sim.physics import PhysicsParams

#: Command profiles: name and the command range as a fraction of ``q̇_max``.
PROFILES = (("saturating", 1.5), ("moderate", 0.5))


def _physics_rate(
    cls: type[BatchOmniPhysics] | type[LoopedBatchPhysics],
    robot: OmniRobot,
    params: PhysicsParams,
    num_envs: int,
    steps: int,
    scale: float,
    stats: dict[str, int] | None = None,
) -> float:
    """Robot-steps per second of ``cls.step`` with fresh random commands every period."""
    rng = np.random.default_rng(0)
    half = 0.5 * (params.arena_half_size_m - params.chassis_radius_m)
    poses = np.column_stack(
        [rng.uniform(-half, half, (num_envs, 2)), rng.uniform(-np.pi, np.pi, num_envs)]
    )
    sim = cls(robot, params, num_envs)
    sim.reset(np.arange(num_envs), poses)
    qmax = robot.wheel_speed_limit_rad_s
    cmds = rng.uniform(-scale * qmax, scale * qmax, (steps, num_envs, robot.n_wheels))
    counts = {"substeps": 0, "multi_round": 0, "scalar": 0}
    start = time.perf_counter()
    for k in range(steps):
        sim.step(cmds[k])
        if isinstance(sim, BatchOmniPhysics):
            for key in counts:
                counts[key] += sim.stats[key]
    elapsed = time.perf_counter() - start
    if stats is not None:
        stats.update(counts)
    return num_envs * steps / elapsed


def _median(fn: Callable[[], float], rounds: int) -> float:
    return statistics.median(fn() for _ in range(rounds))


def run(sizes: Sequence[int], periods: int, rounds: int) -> list[dict[str, float | str]]:
    """Measure every size and profile; returns one row per (N, profile).

    Args:
        sizes: Numbers of robots ``N``.
        periods: Robot-steps per measurement of the batched physics (divided by ``N``, at least
            20 periods); the looped reference takes a tenth of that.
        rounds: Interleaved repeats; the median is kept.
    """
    robot, params = OmniRobot.paper(), PhysicsParams()
    rows: list[dict[str, float | str]] = []
    for n in sizes:
        steps = max(20, periods // n)
        looped_steps = max(3, steps // 10)

        def bare_rate(n: int = n, s: int = steps) -> float:
            return bare_physics_rate(robot, params, n, s)

        bare = _median(bare_rate, rounds)
        for name, scale in PROFILES:
            counts: dict[str, int] = {}
            batch_rates: list[float] = []
            looped_rates: list[float] = []
            for _ in range(rounds):
                batch_rates.append(
                    _physics_rate(BatchOmniPhysics, robot, params, n, steps, scale, counts)
                )
                looped_rates.append(
                    _physics_rate(LoopedBatchPhysics, robot, params, n, looped_steps, scale)
                )
            batch = statistics.median(batch_rates)
            looped = statistics.median(looped_rates)
            substeps = max(1, counts["substeps"])
            rows.append(
                {
                    "N": n,
                    "commands": name,
                    "batch": batch,
                    "looped": looped,
                    "bare": bare,
                    "batch/looped": batch / looped,
                    "batch/bare": batch / bare,
                    "multi_round": counts["multi_round"] / substeps,
                    "scalar": counts["scalar"] / substeps,
                }
            )
    return rows


def format_table(rows: Sequence[dict[str, float | str]]) -> str:
    """The rows as a Markdown table (rates in robot-steps per second)."""
    head = (
        "| N | commands | batch steps/s | looped steps/s | bare pymunk steps/s "
        "| batch/looped | batch/bare | multi-round | scalar solve |"
    )
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        lines.append(
            f"| {r['N']} | {r['commands']} | {r['batch']:,.0f} | {r['looped']:,.0f} "
            f"| {r['bare']:,.0f} | {r['batch/looped']:.1f} | {r['batch/bare']:.2f} "
            f"| {r['multi_round']:.3f} | {r['scalar']:.5f} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 256, 1024])
    parser.add_argument("--periods", type=int, default=40_000, help="robot-steps per measurement")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved repeats (median)")
    parser.add_argument("--quick", action="store_true", help="a tenth of the work, one round")
    args = parser.parse_args(argv)
    periods, rounds = args.periods, args.rounds
    if args.quick:
        periods, rounds = max(1000, periods // 10), 1
    print(format_table(run(args.sizes, periods, rounds)))
    print(
        "\nmulti-round: fraction of robot-substeps whose wheel pattern changed in the first "
        "active-set round (solved by further vectorized rounds); scalar solve: fraction that "
        "needed the single physics' scalar solve."
    )


if __name__ == "__main__":
    main()
