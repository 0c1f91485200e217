"""Throughput of the batched physics: ``python -m omni_gym.bench.batch``.

Measures control periods (robot-steps) per second of
:class:`~omni_gym.sim.batch.BatchOmniPhysics` against ``N`` single
:class:`~omni_gym.sim.physics.OmniPhysics` stepped in a loop and against
:func:`bare_physics_rate` (pymunk alone, no robot model) at the same ``N``, in the same run, and
prints a table of ratios. Each figure is the median of ``--rounds`` interleaved repeats, since
the machines are shared and noisy. Two command profiles: random saturating commands in
``[-1.5, 1.5]·q̇_max`` and moderate ones in ``[-0.5, 0.5]·q̇_max``, a fresh draw every period;
the robots start uniformly in the inner half of the arena.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Callable, Sequence

import numpy as np
import pymunk
import pymunk.batch as pb
from numpy.typing import ArrayLike

from omni_gym.model.robot import OmniRobot
from omni_gym.sim.batch import BatchOmniPhysics
from omni_gym.sim.physics import OmniPhysics, PhysicsParams
from omni_gym.sim.world import BUMPER_FRICTION, COLLISION_BIAS, WALL_RADIUS_M, add_arena_walls

#: Command profiles: name and the command range as a fraction of ``q̇_max``.
PROFILES = (("saturating", 1.5), ("moderate", 0.5))


class LoopedPhysics:
    """``N`` single robots stepped one after the other: the reference of the batched physics."""

    def __init__(self, robot: OmniRobot, params: PhysicsParams, num_envs: int) -> None:
        self.sims = [OmniPhysics(robot, params) for _ in range(num_envs)]

    def reset(self, indices: ArrayLike, poses: ArrayLike) -> None:
        """Place robots ``indices`` at ``poses``."""
        for i, pose in zip(np.asarray(indices).tolist(), np.asarray(poses), strict=True):
            self.sims[i].reset(pose)

    def step(self, wheel_cmd: ArrayLike) -> None:
        """Step every robot with its row of ``wheel_cmd``."""
        for sim, cmd in zip(self.sims, np.asarray(wheel_cmd), strict=True):
            sim.step(cmd)


def physics_rate(
    robot: OmniRobot,
    params: PhysicsParams,
    num_envs: int,
    steps: int,
    scale: float,
    cls: type[BatchOmniPhysics] | type[LoopedPhysics] = BatchOmniPhysics,
) -> float:
    """Robot-steps per second of ``cls.step`` with fresh random commands every period.

    Commands are uniform in ``±scale·q̇_max``; the robots start in the inner half of the arena.
    """
    rng = np.random.default_rng(0)
    half = 0.5 * (params.arena_half_size_m - params.chassis_radius_m)
    poses = np.column_stack(
        [rng.uniform(-half, half, (num_envs, 2)), rng.uniform(-np.pi, np.pi, num_envs)]
    )
    sim = cls(robot, params, num_envs)
    sim.reset(np.arange(num_envs), poses)
    qmax = robot.wheel_speed_limit_rad_s
    cmds = rng.uniform(-scale * qmax, scale * qmax, (steps, num_envs, robot.n_wheels))
    start = time.perf_counter()
    for k in range(steps):
        sim.step(cmds[k])
    return num_envs * steps / (time.perf_counter() - start)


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
            batch_rates: list[float] = []
            looped_rates: list[float] = []
            for _ in range(rounds):
                batch_rates.append(physics_rate(robot, params, n, steps, scale))
                looped_rates.append(
                    physics_rate(robot, params, n, looped_steps, scale, LoopedPhysics)
                )
            batch = statistics.median(batch_rates)
            looped = statistics.median(looped_rates)
            rows.append(
                {
                    "N": n,
                    "commands": name,
                    "batch": batch,
                    "looped": looped,
                    "bare": bare,
                    "batch/looped": batch / looped,
                    "batch/bare": batch / bare,
                }
            )
    return rows


def format_table(rows: Sequence[dict[str, float | str]]) -> str:
    """The rows as a Markdown table (rates in robot-steps per second)."""
    head = (
        "| N | commands | batch steps/s | looped steps/s | bare pymunk steps/s "
        "| batch/looped | batch/bare |"
    )
    lines = [head, "|" + "---|" * 7]
    for r in rows:
        lines.append(
            f"| {r['N']} | {r['commands']} | {r['batch']:,.0f} | {r['looped']:,.0f} "
            f"| {r['bare']:,.0f} | {r['batch/looped']:.1f} | {r['batch/bare']:.2f} |"
        )
    return "\n".join(lines)


def bare_physics_rate(robot: OmniRobot, params: PhysicsParams, num_envs: int, steps: int) -> float:
    """Robot-steps (control periods) per second of the bare pymunk part of ``num_envs`` robots.

    One pymunk space with ``num_envs`` chassis bodies (mass, moment and circle of
    :class:`~omni_gym.sim.physics.OmniPhysics`), each in its own arena of four thick wall segments,
    the arenas on a grid far enough apart not to touch. Every one of the ``params.substeps``
    substeps of a period writes all forces and torques with ``pymunk.batch``, calls
    ``space.step(h)`` and reads all positions, angles and velocities back with
    ``pymunk.batch`` (step 9 of :mod:`omni_gym.sim.traction` without steps 1-8): no motors, no
    traction, no env logic. Bodies start in the middle half of their arenas with a small random
    force (σ = 5 N) whose sign flips at 0.5 s and then every second, so they swing back and
    forth by a few centimetres to half a metre without reaching a wall, as free robots do:
    contacts would make pymunk, and so the yardstick, slower.

    Args:
        robot: The robot (only its identity; the chassis comes from ``params``).
        params: Mass, chassis radius, arena size, period and substeps.
        num_envs: Number of bodies ``N``.
        steps: Control periods timed.

    Returns:
        ``num_envs * steps`` divided by the elapsed wall time.
    """
    del robot
    nenv = int(num_envs)
    space = pymunk.Space()
    space.gravity = (0.0, 0.0)
    space.collision_bias = COLLISION_BIAS
    mass = params.mass_kg
    moment = 0.5 * mass * params.chassis_radius_m**2
    rng = np.random.default_rng(0)
    o = params.arena_half_size_m + WALL_RADIUS_M
    pitch = 2.0 * o + 4.0 * WALL_RADIUS_M  # wall centre lines 2 wall thicknesses apart
    side = math.ceil(math.sqrt(nenv))
    half = params.arena_half_size_m - params.chassis_radius_m
    for k in range(nenv):
        cx, cy = (k % side) * pitch, (k // side) * pitch
        body = pymunk.Body(mass, moment)
        body.position = (cx + rng.uniform(-half, half) * 0.5, cy + rng.uniform(-half, half) * 0.5)
        shape = pymunk.Circle(body, params.chassis_radius_m)
        shape.friction = BUMPER_FRICTION
        shape.elasticity = 0.0
        space.add(body, shape)
        add_arena_walls(space, params.arena_half_size_m, (cx, cy))
    write = pb.BodyFields.FORCE | pb.BodyFields.TORQUE
    read = (
        pb.BodyFields.POSITION
        | pb.BodyFields.ANGLE
        | pb.BodyFields.VELOCITY
        | pb.BodyFields.ANGULAR_VELOCITY
    )
    out = pb.Buffer()
    pb.get_space_bodies(space, pb.BodyFields.BODY_ID, out)
    records = len(memoryview(out.int_buf()).cast("P"))
    forces = np.zeros((records, pb.get_body_layout(write).float_stride))
    forces[:, :2] = rng.normal(0.0, 5.0, (records, 2))
    inp = pb.Buffer()
    inp.set_float_buf(forces)
    h = params.control_period_s / params.substeps
    state = np.zeros((0, 0))
    # Flips at 0.5 s, 1.5 s, 2.5 s, ...: the velocity swings between ±v, the body between its
    # start and at most a·(0.5 s)² away (half a metre for the largest forces drawn).
    flip = max(1, round(1.0 / params.control_period_s))
    start = time.perf_counter()
    for k in range(steps):
        if (k + flip // 2) % flip == 0:
            forces[:, :2] *= -1.0
            inp.set_float_buf(forces)
        for _ in range(params.substeps):
            pb.set_space_bodies(space, write, inp)
            space.step(h)
            out.clear()
            pb.get_space_bodies(space, read, out)
            state = np.frombuffer(out.float_buf(), dtype=np.float64).reshape(records, -1)
    elapsed = time.perf_counter() - start
    assert state.shape[0] == records
    return nenv * steps / elapsed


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


if __name__ == "__main__":
    main()
