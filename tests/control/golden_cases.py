"""Seeded inputs for the bit-for-bit regression of the saturation strategies.

``tests/control/golden_saturation.json`` holds, per block of outputs (one strategy, priority and
robot, one output field), the SHA-256 of the bytes every strategy returned for these inputs on the
commit before box bounds existed (0a1c9f7, compiled and with ``OMNI_GYM_JIT=0``, which agreed).
``test_golden.py`` recomputes them with the default bounds ``±q̇_max`` and with explicit
``bounds=(−q̇_max, q̇_max)`` and compares the bits. Run this module as a script to write
the file again from the current code (only where that is the point: it defines "today").
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from omni_gym.model.robot import OmniRobot

DATA = Path(__file__).resolve().parent / "golden_saturation.json"
STRATEGIES = ("clip", "uniform", "paper", "margin", "sns")
COMPILED = ("clip", "uniform", "paper", "margin")
PRIORITIES = ("position", "heading")
ROBOTS = {
    "paper3": OmniRobot.paper(),
    # sns on omni4 changed on purpose (issue 10: no wheel-space null space), so not in the file.
    "omni4": OmniRobot(wheel_angles_rad=tuple(math.pi / 4 + k * math.pi / 2 for k in range(4))),
}


def contribution_cases(count: int = 300) -> Iterator[tuple[np.ndarray, float, float | None]]:
    """Stacks (T, n) of mixed magnitudes, a limit, and a budget ``c_1`` (None = the limit)."""
    rng = np.random.default_rng(20261217)
    for k in range(count):
        n, t = int(rng.integers(3, 7)), int(rng.integers(1, 6))
        q = rng.normal(0.0, 6.0, (t, n)) * rng.choice([1e-3, 0.3, 1.0, 4.0, 1e6], (t, 1))
        if k % 7 == 0:
            q[rng.integers(t)] = 0.0
        qmax = float(rng.choice([0.5, 8.7, 20.0, 1e-200]))
        c1 = None if k % 3 else qmax * float(rng.uniform(0.0, 1.0))
        yield q, qmax, c1


def twist_cases(count: int = 150) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Body-twist commands and feed-forwards, from gentle to far beyond the wheels."""
    rng = np.random.default_rng(1217)
    for k in range(count):
        scale = float(rng.choice([0.1, 0.5, 1.5, 4.0]))
        cmd = rng.normal(0.0, 1.0, 3) * np.array([scale, scale, 4.0 * scale])
        ff = rng.normal(0.0, 0.5, 3) * (k % 4 != 0)
        yield cmd, ff


def pose_cases(count: int = 150) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """Pose, reference position, reference velocity and heading rate for the controller."""
    rng = np.random.default_rng(171217)
    for _ in range(count):
        pose = rng.normal(0.0, 1.0, 3) * np.array([1.0, 1.0, 3.0])
        ref_pos = pose[:2] + rng.normal(0.0, float(rng.choice([0.01, 0.3, 2.0])), 2)
        ref_vel = rng.normal(0.0, float(rng.choice([0.1, 0.6, 2.0])), 2)
        rate = float(rng.normal(0.0, 2.0))
        yield pose, ref_pos, ref_vel, rate


def compute(**bounds_kw: Any) -> dict[str, np.ndarray]:
    """Every output, keyed by case; ``bounds_kw`` is passed to every call that accepts it."""
    from omni_gym.control.controller import TrackingController
    from omni_gym.control.safety import SafetyLayer
    from omni_gym.control.saturation import Task, saturate, saturate_contributions
    from omni_gym.control.trajectories import ReferenceSample

    def kw(qmax: float, n: int) -> dict[str, Any]:
        if not bounds_kw:
            return {}
        return {"bounds": (np.full(n, -qmax), np.full(n, qmax))}

    out: dict[str, np.ndarray] = {}
    for k, (q, qmax, c1) in enumerate(contribution_cases()):
        for s in COMPILED:
            extra = {} if c1 is not None else kw(qmax, q.shape[1])
            r = saturate_contributions(q, qmax, s, c1=c1, **extra)  # type: ignore[arg-type]
            out[f"contrib/{k}/{s}/qdot"], out[f"contrib/{k}/{s}/scales"] = r.qdot, r.scales
            if r.capacities is not None:
                out[f"contrib/{k}/{s}/caps"] = r.capacities
        if q.shape[0] <= 3:
            jac = np.linalg.qr(np.random.default_rng(k).normal(size=(q.shape[1], 3)))[0].T
            tasks = [Task(jac[: j % 3 + 1], q[j, : j % 3 + 1], f"t{j}") for j in range(len(q))]
            extra = {} if c1 is not None else kw(qmax, q.shape[1])
            r = saturate(tasks, qmax, "sns", c1=c1, **extra)
            out[f"sns/{k}/qdot"], out[f"sns/{k}/scales"] = r.qdot, r.scales
    for name, robot in ROBOTS.items():
        n = robot.n_wheels
        lim = robot.wheel_speed_limit_rad_s
        for prio in PRIORITIES:
            for s in STRATEGIES if name == "paper3" else COMPILED:
                layer = SafetyLayer(robot, prio, s)  # type: ignore[arg-type]
                ctrl = TrackingController(robot, priority=prio, strategy=s)  # type: ignore[arg-type]
                key = f"{name}/{prio}/{s}"
                for k, (cmd, ff) in enumerate(twist_cases()):
                    qd, rep = layer.certify(cmd, ff, **kw(lim, n))
                    out[f"layer/{key}/{k}/qdot"], out[f"layer/{key}/{k}/scales"] = qd, rep.scales
                    out[f"layer/{key}/{k}/raw"] = rep.raw_wheel_cmd
                    out[f"layer/{key}/{k}/corr"] = np.array([rep.correction_rad_s])
                for k, (pose, rp, rv, rate) in enumerate(pose_cases()):
                    ref = ReferenceSample(0.0, rp, rv, float(pose[2]) + 0.3, rate)
                    res = ctrl.compute(pose, ref, **kw(lim, n))
                    out[f"ctrl/{key}/{k}/qdot"] = res.wheel_speeds
                    out[f"ctrl/{key}/{k}/scales"] = res.scales
    return out


def digests(outputs: dict[str, np.ndarray]) -> dict[str, str]:
    """SHA-256 per block: the outputs whose key differs only in the case number, in case order."""
    blocks: dict[str, Any] = {}
    for key, arr in outputs.items():  # insertion order is case order within a block
        block = re.sub(r"/\d+/", "/", key)
        blocks.setdefault(block, hashlib.sha256()).update(np.ascontiguousarray(arr).tobytes())
    return {block: h.hexdigest() for block, h in blocks.items()}


def stored_digests() -> dict[str, str]:
    """The digests of the file (today's results)."""
    loaded: dict[str, str] = json.loads(DATA.read_text())
    return loaded


if __name__ == "__main__":
    if sys.argv[1:] == ["write"]:
        DATA.write_text(json.dumps(digests(compute()), indent=0, sort_keys=True) + "\n")
    else:
        now = digests(compute(**({"bounds": True} if sys.argv[1:] == ["bounds"] else {})))
        bad = [k for k, v in stored_digests().items() if now.get(k) != v]
        print(f"{len(now)} blocks, {len(bad)} differ", bad[:5])
