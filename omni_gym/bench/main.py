"""Throughput benchmark: ``python -m omni_gym.bench``.

Every figure is a ratio against a reference measured in the same run, side by side, so that
the shared, noisy machines still give comparable numbers. Each measurement is repeated
``--rounds`` times, interleaved with its reference; a row shows the two medians and the median
of the rounds' own ratios (:func:`omni_gym.bench.measure.paired`). Rates are env steps
per second (a batched step of ``N`` robots counts ``N``), with next-step autoresets included.

Sections (``--only`` picks some):

- ``single``: each single env (random actions, default settings) against Gymnasium's
  ``LunarLanderContinuous-v3`` (Box2D). Target: ratio ≥ 1.5 for each.
- ``vector``: the batched env (``vectorization_mode="vector_entry_point"``) at ``N`` = 1, 16,
  256, 1024 against ``gymnasium.vector.SyncVectorEnv`` of ``N`` single envs (which gets fewer
  steps at large ``N``), and the three ids at ``N`` = 256. Target: ≥ 30 at ``N`` = 256.
- ``robots``: the same for ``robot="omni4"`` and ``robot="mecanum4"`` at ``N`` = 256.
  Target: ≥ 25 for ``mecanum4``.
- ``bare``: the batched env against the bare physics limit at the same ``N``: one pymunk space
  with the same bodies, each in its own walled arena, and the same substeps, bodies read and
  written with ``pymunk.batch`` and stepped, no motors, traction or env logic
  (:func:`omni_gym.bench.batch.bare_physics_rate`). Target: ≥ 0.7 at ``N`` = 256.
- ``safety``: the batched ``OmniTrackSafe-v0`` against the batched ``OmniTrack-v0`` at the same
  ``N`` (256): the layer's cost as a percentage of a step. Target: ≤ 10 %.
- ``sb3``: stable-baselines3 PPO training throughput (env steps per second of wall time in
  ``learn``, rollouts and updates) on :class:`~omni_gym.integrations.sb3.OmniTrackSB3VecEnv`
  with 64 robots (``n_steps`` 256) against ``DummyVecEnv`` (and ``SubprocVecEnv``) of 8 single
  envs (``n_steps`` 2048): same rollout size (16384), other hyperparameters default, one torch
  thread; for each of :data:`omni_gym.bench.sb3.SB3_SETTINGS` (``batch_size``, ``n_epochs``).
  Target: ≥ 3 against ``DummyVecEnv`` with the settings of the shipped vectorized configs
  (batch 1024, 5 epochs).
  A ceiling row per setting runs PPO on a ``VecEnv`` that costs nothing: PPO's own limit, which
  bounds the ratio (with batch 256 and 10 epochs it is about 2 on these machines, so no env
  could meet the target there). Needs the ``train`` extra.
- ``drift``: the batched ``OmniTrack-v0`` at ``N`` = 256 from reset under 8 rows of uniformly
  random actions repeated in turn, so that every robot drifts (to the walls, as an untrained
  policy's constant action does): the rate over 400 steps against the rate over the first 50 of
  them, in the same run. Target: ≥ 0.6.
- ``wheels``: the physics of 256 four-wheel robots (omni wheels in an X) against 256 of the
  paper's three-wheel robots, under random saturating commands: both run the same compiled
  kernel, so the ratio is about 1 (a four-wheel substep has a third more wheels to solve).
- ``memory``: peak resident memory of a fresh process that builds the batched env with 1024
  robots and steps it (``resource.getrusage``), against a 1 GiB budget. Target: ratio < 1.

``--quick`` shrinks every count for a smoke run (seconds, not minutes).
"""

from __future__ import annotations

import argparse
import functools
import json
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import omni_gym  # noqa: F401  (registers the ids)
from omni_gym.bench.measure import (
    Budget,
    Comparison,
    Row,
    compare,
    make_batched,
    make_sync,
    median_rate,
    paired,
    row,
    vector_rate,
)
from omni_gym.bench.sb3 import bench_sb3
from omni_gym.envs.registration import ENV_IDS

#: The Box2D reference env of the single-env section.
REFERENCE_ENV_ID = "LunarLanderContinuous-v3"
#: Robot counts of the ``vector`` section.
VECTOR_SIZES = (1, 16, 256, 1024)
#: The size at which the targets of ``vector``, ``bare`` and ``safety`` are set.
TARGET_N = 256
#: Memory budget of the ``memory`` section (MiB) and its robot count.
MEMORY_BUDGET_MIB = 1024.0
MEMORY_N = 1024

# ------------------------------------------------------------------------------------------
# Sections
# ------------------------------------------------------------------------------------------


def bench_single(budget: Budget) -> list[Row]:
    """The single envs against ``LunarLanderContinuous-v3``."""
    steps, rounds = budget.steps, budget.rounds
    try:
        reference = median_rate(lambda: gym.make(REFERENCE_ENV_ID), steps)
    except gym.error.DependencyNotInstalled as err:  # Box2D is an optional extra
        print(f"skipping the single-env section: {err}", file=sys.stderr)
        return []
    rows = []
    for env_id in ENV_IDS:
        candidate = median_rate(functools.partial(gym.make, env_id), steps)
        rows.append(
            row(
                "single",
                env_id,
                REFERENCE_ENV_ID,
                *compare(candidate, reference, rounds),
                at_least=1.5,
            )
        )
    return rows


def batched_against_sync(budget: Budget, env_id: str, n: int, **kwargs: Any) -> Comparison:
    """Env steps per second of the batched env against ``SyncVectorEnv``, side by side."""
    batched = vector_rate(make_batched(env_id, n, **kwargs), budget.batched_steps(n))
    sync_env = make_sync(env_id, n, **kwargs)
    try:
        return compare(batched, vector_rate(sync_env, budget.sync_steps(n)), budget.rounds)
    finally:
        sync_env.close()


def bench_vector(budget: Budget) -> list[Row]:
    """The batched env against ``SyncVectorEnv`` of single envs, at several ``N``."""
    sizes = (1, 16) if budget.quick else VECTOR_SIZES
    n_ids = 16 if budget.quick else TARGET_N
    cases = [("OmniTrack-v0", n) for n in sizes]
    cases += [(env_id, n_ids) for env_id in ENV_IDS if (env_id, n_ids) not in cases]
    rows = []
    for env_id, n in cases:
        print(f"  vector {env_id} N={n}", file=sys.stderr, flush=True)
        rows.append(
            row(
                "vector",
                f"{env_id} batched N={n}",
                f"SyncVectorEnv N={n}",
                *batched_against_sync(budget, env_id, n),
                at_least=30 if n == TARGET_N else None,
            )
        )
    return rows


#: The batched-against-sync targets of the robots section, per robot (issue: mecanum4 >= 25).
ROBOT_TARGETS = {"omni4": None, "mecanum4": 25.0}


def bench_robots(budget: Budget) -> list[Row]:
    """The batched env of the four-wheel robots against ``SyncVectorEnv``, side by side."""
    n = 16 if budget.quick else TARGET_N
    rows = []
    for robot, goal in ROBOT_TARGETS.items():
        print(f"  robots {robot} N={n}", file=sys.stderr, flush=True)
        rows.append(
            row(
                "robots",
                f"OmniTrack-v0 robot={robot} batched N={n}",
                f"SyncVectorEnv N={n}",
                *batched_against_sync(budget, "OmniTrack-v0", n, robot=robot),
                at_least=goal,
            )
        )
    return rows


def bench_bare(budget: Budget) -> list[Row]:
    """The batched env against the bare pymunk limit at the same ``N``."""
    sizes = (16,) if budget.quick else (TARGET_N, 1024)
    from omni_gym.bench.batch import bare_physics_rate

    rows = []
    for n in sizes:
        print(f"  bare N={n}", file=sys.stderr, flush=True)
        envs = make_batched("OmniTrack-v0", n)
        steps = budget.batched_steps(n)
        batched = vector_rate(envs, steps)
        unwrapped: Any = envs.unwrapped
        robot, params = unwrapped.true_robot, unwrapped.physics_params

        def bare(robot: Any = robot, params: Any = params, n: int = n, steps: int = steps) -> float:
            return bare_physics_rate(robot, params, n, steps)

        rows.append(
            row(
                "bare",
                f"OmniTrack-v0 batched N={n}",
                f"bare pymunk N={n}",
                *compare(batched, bare, budget.rounds),
                at_least=0.7 if n == TARGET_N else None,
            )
        )
    return rows


def bench_safety(budget: Budget) -> list[Row]:
    """The batched safe env's step against the batched plain env's, as a % overhead."""
    n = 16 if budget.quick else TARGET_N
    steps = budget.batched_steps(n)
    rows = []
    # (strategy, wheel_accel_limit_rad_s2, target in %): velocity bounds only, and the
    # acceleration box around the measured wheel speeds (issue 11: at most 15 %).
    cases: tuple[tuple[str, str | None, float | None], ...] = (
        (("paper", None, 10.0),)
        if budget.quick
        else (("paper", None, 10.0), ("margin", None, None), ("paper", "auto", 15.0))
    )
    for strategy, accel, goal in cases:
        box = "" if accel is None else f", box {accel}"
        print(f"  safety N={n} strategy={strategy}{box}", file=sys.stderr, flush=True)
        plain = vector_rate(make_batched("OmniTrack-v0", n), steps)
        safe = vector_rate(
            make_batched("OmniTrackSafe-v0", n, strategy=strategy, wheel_accel_limit_rad_s2=accel),
            steps,
        )
        rate, ref_rate, ratio = compare(safe, plain, budget.rounds)
        overhead = 100.0 * (1.0 / ratio - 1.0)  # the median round's overhead
        target = "" if goal is None else f"<= {goal:g} %"
        rows.append(
            row(
                "safety",
                f"OmniTrackSafe-v0 ({strategy}{box}) batched N={n}",
                f"OmniTrack-v0 batched N={n}",
                rate,
                ref_rate,
                ratio=overhead,
                unit="steps/s; ratio = % overhead",
                target=target,
                met=None if goal is None else overhead <= goal,
            )
        )
    return rows


_MEMORY_PROBE = """
import resource, sys
import numpy as np, gymnasium as gym
import omni_gym  # noqa: F401
n, steps = int(sys.argv[1]), int(sys.argv[2])
envs = gym.make_vec("OmniTrack-v0", num_envs=n, vectorization_mode="vector_entry_point")
envs.reset(seed=0)
rng = np.random.default_rng(0)
for _ in range(steps):
    envs.step(rng.uniform(-1, 1, (n, 3)).astype(np.float32))
# VmHWM is this program's own peak; ru_maxrss also counts the parent's pages at fork time.
try:
    with open("/proc/self/status") as f:
        hwm = [line for line in f if line.startswith("VmHWM:")]
    print(int(hwm[0].split()[1]) if hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
except OSError:
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def peak_rss_mib(num_envs: int, steps: int) -> float:
    """Peak resident memory (MiB) of a fresh process that builds and steps the batched env.

    The probe reports its ``VmHWM`` (Linux) or else ``resource.getrusage``'s ``ru_maxrss``, in
    KiB; ``ru_maxrss`` alone would include the benchmark's own pages inherited at fork.
    """
    out = subprocess.run(
        [sys.executable, "-c", _MEMORY_PROBE, str(num_envs), str(steps)],
        check=True,
        capture_output=True,
        text=True,
    )
    kib = float(out.stdout.strip().splitlines()[-1])  # Linux reports KiB
    return kib / 1024.0


def bench_memory(budget: Budget) -> list[Row]:
    """Peak RSS of the batched env at ``N`` = 1024 against the 1 GiB budget."""
    n = 64 if budget.quick else MEMORY_N
    print(f"  memory N={n}", file=sys.stderr, flush=True)
    rss = peak_rss_mib(n, 3 if budget.quick else 20)
    return [
        row(
            "memory",
            f"peak RSS, OmniTrack-v0 batched N={n}",
            "budget 1 GiB",
            rss,
            MEMORY_BUDGET_MIB,
            unit="MiB",
            target="< 1",
            met=rss < MEMORY_BUDGET_MIB,
        )
    ]


#: Steps of the ``drift`` section: the whole run, and the start it is compared with.
DRIFT_STEPS, DRIFT_START = 400, 50


def drift_rates(n: int, steps: int, start: int, seed: int) -> tuple[float, float]:
    """Env steps per second of a fresh batched env over ``steps`` and over its first ``start``.

    The actions are 8 rows of uniformly random actions drawn once, repeated in turn.
    """
    envs = make_batched("OmniTrack-v0", n)
    envs.reset(seed=seed)
    shape: tuple[int, ...] = (8, *np.shape(envs.action_space.sample()))
    rows = np.random.default_rng(seed).uniform(-1.0, 1.0, shape).astype(np.float32)
    times = []
    for k in range(steps):
        tic = time.perf_counter()
        envs.step(rows[k % 8])
        times.append(time.perf_counter() - tic)
    envs.close()
    return n * steps / sum(times), n * start / sum(times[:start])


def bench_drift(budget: Budget) -> list[Row]:
    """The batched env's rate over a run in which the robots drift to the walls."""
    n = 16 if budget.quick else TARGET_N
    steps, start = (20, 5) if budget.quick else (DRIFT_STEPS, DRIFT_START)
    print(f"  drift N={n}", file=sys.stderr, flush=True)
    drift_rates(n, steps, start, seed=100)  # warm-up: compiles or loads the walled kernels too
    runs = [drift_rates(n, steps, start, seed=k) for k in range(budget.rounds)]
    return [
        row(
            "drift",
            f"OmniTrack-v0 batched N={n}, {steps} steps from reset, 8 action rows repeated",
            f"its first {start} steps",
            *paired([r[0] for r in runs], [r[1] for r in runs]),
            at_least=0.6,
        )
    ]


def bench_wheels(budget: Budget) -> list[Row]:
    """Batched physics of four-wheel robots against three-wheel ones (the same kernel)."""
    from omni_gym.bench.batch import physics_rate
    from omni_gym.model.catalog import robot_design
    from omni_gym.model.robot import OmniRobot
    from omni_gym.sim.params import PhysicsParams

    n = 16 if budget.quick else TARGET_N
    steps = budget.batched_steps(n)
    three = robot_design("paper3").robot
    four = robot_design("omni4").robot
    print(f"  wheels N={n}", file=sys.stderr, flush=True)

    def rate(robot: OmniRobot) -> Callable[[], float]:
        return functools.partial(physics_rate, robot, PhysicsParams(), n, steps, 1.5)

    return [
        row(
            "wheels",
            f"BatchOmniPhysics N={n}, four omni wheels (X)",
            f"BatchOmniPhysics N={n}, the paper's three wheels",
            *compare(rate(four), rate(three), budget.rounds),
        )
    ]


SECTIONS: dict[str, Callable[[Budget], list[Row]]] = {
    "single": bench_single,
    "vector": bench_vector,
    "robots": bench_robots,
    "bare": bench_bare,
    "safety": bench_safety,
    "sb3": bench_sb3,
    "drift": bench_drift,
    "wheels": bench_wheels,
    "memory": bench_memory,
}


def format_rows(rows: Sequence[Row]) -> str:
    """The results as a Markdown table."""
    lines = [
        "| section | measured | reference | value | reference value | unit | ratio | target |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        met = {True: " (met)", False: " (NOT met)", None: ""}[r.get("met")]
        lines.append(
            f"| {r['section']} | {r['name']} | {r['reference']} | {r['value']:,.0f} | "
            f"{r['reference_value']:,.0f} | {r['unit']} | {r['ratio']:.2f} | "
            f"{r.get('target', '')}{met} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, print the table of ratios and write it as JSON."""
    parser = argparse.ArgumentParser(
        prog="python -m omni_gym.bench",
        description="Throughput of omni_gym against references measured in the same run.",
    )
    parser.add_argument("--steps", type=int, default=5000, help="steps per measurement")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved repeats (median)")
    parser.add_argument(
        "--only", nargs="*", choices=sorted(SECTIONS), default=None, help="sections to run"
    )
    parser.add_argument("--json", type=Path, default=Path("results/bench.json"), help="output")
    parser.add_argument(
        "--quick", action="store_true", help="tiny counts: a smoke run, not a measurement"
    )
    args = parser.parse_args(argv)
    if args.steps < 1 or args.rounds < 1:
        parser.error("--steps and --rounds must be positive")
    budget = Budget(min(args.steps, 40), 1, True) if args.quick else Budget(args.steps, args.rounds)
    rows: list[Row] = []
    for name in args.only or list(SECTIONS):
        print(f"running section {name!r} ...", file=sys.stderr, flush=True)
        rows += SECTIONS[name](budget)
    print(format_rows(rows))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    meta = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        "quick": budget.quick,
        "steps": budget.steps,
        "rounds": budget.rounds,
    }
    args.json.write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    print(f"wrote {args.json}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
