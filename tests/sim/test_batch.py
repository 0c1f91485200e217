"""BatchOmniPhysics against N single OmniPhysics: bit for bit, state by state."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from omni_gym.model.robot import OmniRobot
from omni_gym.sim.batch import BatchOmniPhysics, LoopedBatchPhysics, bare_physics_rate
from omni_gym.sim.physics import OmniPhysics, PhysicsParams

ROBOT = OmniRobot.paper()
QMAX = ROBOT.wheel_speed_limit_rad_s
FOUR_WHEELS = OmniRobot(wheel_angles_rad=(0.3, 0.3 + math.pi / 2, 0.3 + math.pi, 0.3 - math.pi / 2))
#: The batch's kernels: compiled (numba), vectorized numpy, and the small-batch loop.
KERNELS: dict[str, dict[str, Any]] = {
    "compiled": {"compiled_kernel": True},
    "numpy": {"compiled_kernel": False, "vectorize_from": 1},
    "loop": {"compiled_kernel": False, "vectorize_from": 1000},
}
STATE = (
    "poses",
    "velocity_world",
    "angular_velocity",
    "twist_body",
    "wheel_speeds",
    "integral_torques_nm",
    "last_applied_cmd",
    "last_clipped",
    "wall_contact",
)


def snapshot(sim: Any) -> dict[str, bytes]:
    """Every observable state array as raw bytes (``-0.0`` and ``0.0`` differ)."""
    out = {}
    for name in STATE:
        arr = np.asarray(getattr(sim, name))
        out[name] = arr.dtype.str.encode() + str(arr.shape).encode() + arr.tobytes()
    return out


def assert_same(batch: BatchOmniPhysics, looped: LoopedBatchPhysics, when: str) -> None:
    a, b = snapshot(batch), snapshot(looped)
    for name in STATE:
        if a[name] != b[name]:
            x = np.asarray(getattr(batch, name), dtype=float)
            y = np.asarray(getattr(looped, name), dtype=float)
            bad = np.argwhere(x != y)
            raise AssertionError(
                f"{when}: {name} differs (max {np.max(np.abs(x - y)):.3g}) at {bad[:4].tolist()}"
            )


def random_poses(rng: np.random.Generator, k: int, reach: float) -> np.ndarray:
    return np.column_stack([rng.uniform(-reach, reach, (k, 2)), rng.uniform(-4.0, 4.0, k)])


def run_pair(
    robot: OmniRobot,
    params: PhysicsParams,
    n_envs: int,
    periods: int,
    commands: Any,
    *,
    seed: int = 0,
    reach: float = 2.0,
    reset_every: int = 0,
    kernel: str = "numpy",
) -> tuple[BatchOmniPhysics, LoopedBatchPhysics, int]:
    """Step both with the same commands, comparing every period; returns the contact count."""
    rng = np.random.default_rng(seed)
    batch = BatchOmniPhysics(robot, params, n_envs, **KERNELS[kernel])
    looped = LoopedBatchPhysics(robot, params, n_envs)
    poses = random_poses(rng, n_envs, reach)
    batch.reset(range(n_envs), poses)
    looped.reset(range(n_envs), poses)
    assert_same(batch, looped, "after reset")
    contacts = 0
    for k in range(periods):
        cmd = commands(rng, k)
        batch.step(cmd)
        looped.step(cmd)
        assert_same(batch, looped, f"period {k}")
        contacts += int(looped.wall_contact.sum())
        if reset_every and k % reset_every == reset_every - 1:
            idx = rng.choice(n_envs, size=max(1, n_envs // 3), replace=False)
            p = random_poses(rng, len(idx), 1.0)
            tw = rng.uniform(-0.5, 0.5, (len(idx), 3))
            batch.reset(idx, p, tw)
            looped.reset(idx, p, tw)
            assert_same(batch, looped, f"reset after period {k}")
    return batch, looped, contacts


def uniform_commands(n_envs: int, n_wheels: int, scale: float) -> Any:
    def draw(rng: np.random.Generator, k: int) -> np.ndarray:
        return rng.uniform(-scale * QMAX, scale * QMAX, (n_envs, n_wheels))

    return draw


@pytest.mark.parametrize("kernel", KERNELS)
def test_random_saturating_commands_bit_for_bit_with_partial_resets(kernel: str) -> None:
    n_envs = 12

    def draw(rng: np.random.Generator, k: int) -> np.ndarray:
        cmd = rng.uniform(-1.5 * QMAX, 1.5 * QMAX, (n_envs, 3))
        cmd[k % n_envs] *= 4.0  # one robot far past the limit
        cmd[(k + 5) % n_envs] = rng.uniform(-0.3 * QMAX, 0.3 * QMAX, 3)  # and one moderate
        return cmd

    batch, _, _ = run_pair(
        ROBOT, PhysicsParams(), n_envs, 1000, draw, reset_every=97, kernel=kernel
    )
    assert batch.last_clipped.any()


@pytest.mark.parametrize("kernel", ["numpy", "compiled"])
def test_sliding_wheels_small_friction_bit_for_bit(kernel: str) -> None:
    params = PhysicsParams(friction_coefficient=0.05)
    batch, _, _ = run_pair(params=params, robot=ROBOT, n_envs=8, periods=1000, seed=1,
                           commands=uniform_commands(8, 3, 3.0), kernel=kernel)  # fmt: skip
    if kernel == "numpy":
        assert batch.stats["multi_round"] > 0


def test_robots_driven_into_walls_bit_for_bit() -> None:
    n_envs = 8
    rng0 = np.random.default_rng(5)
    headings = rng0.uniform(-math.pi, math.pi, n_envs)
    # Wheel speeds of a fast translation towards each robot's wall direction (world frame
    # while the robot does not turn much), plus noise; commands well past the limit.
    dirs = np.stack([np.cos(headings), np.sin(headings), np.zeros(n_envs)], axis=1)
    base = np.array([ROBOT.IK @ d for d in dirs])
    base *= 1.6 * QMAX / np.max(np.abs(base), axis=1, keepdims=True)

    def draw(rng: np.random.Generator, k: int) -> np.ndarray:
        if (k // 60) % 2:
            return rng.uniform(-1.5 * QMAX, 1.5 * QMAX, (n_envs, 3))
        return base + rng.normal(0.0, 0.2 * QMAX, base.shape)

    for kernel in KERNELS:
        _, _, contacts = run_pair(
            ROBOT, PhysicsParams(), n_envs, 600, draw, seed=2, reach=2.4, kernel=kernel
        )
        assert contacts > 50


def test_walls_with_sliding_and_fresh_spaces_after_reset() -> None:
    n_envs = 6
    params = PhysicsParams(friction_coefficient=0.05)

    def draw(rng: np.random.Generator, k: int) -> np.ndarray:
        return np.tile(ROBOT.IK @ np.array([1.0, 0.3, 0.0]), (n_envs, 1)) * 3.0 + rng.normal(
            0.0, QMAX, (n_envs, 3)
        )

    for kernel in ("numpy", "compiled"):
        _, _, contacts = run_pair(
            ROBOT, params, n_envs, 400, draw, seed=3, reach=2.6, reset_every=50, kernel=kernel
        )
        assert contacts > 0


def test_four_wheels_bit_for_bit() -> None:
    for mu in (0.8, 0.05):
        params = PhysicsParams(friction_coefficient=mu)
        run_pair(FOUR_WHEELS, params, 6, 300, uniform_commands(6, 4, 1.5), seed=4)


def test_many_wheels_without_active_set_bit_for_bit() -> None:
    seven = OmniRobot(wheel_angles_rad=tuple(2.0 * math.pi * i / 7 for i in range(7)))
    run_pair(seven, PhysicsParams(), 3, 60, uniform_commands(3, 7, 1.5), seed=6)


@pytest.mark.parametrize("rounds", [0, 1, 2])
def test_scalar_fallback_gives_the_same_bits(rounds: int) -> None:
    """With the vectorized rounds cut short, every robot left unresolved takes the scalar
    solve, restarted where the single physics would start it."""
    n_envs = 6
    rng = np.random.default_rng(8)
    for params in (PhysicsParams(), PhysicsParams(friction_coefficient=0.05)):
        batch = BatchOmniPhysics(ROBOT, params, n_envs, **KERNELS["numpy"])
        batch._max_rounds = rounds
        looped = LoopedBatchPhysics(ROBOT, params, n_envs)
        poses = random_poses(rng, n_envs, 1.5)
        batch.reset(range(n_envs), poses)
        looped.reset(range(n_envs), poses)
        scalar = 0
        for k in range(80):
            cmd = rng.uniform(-2.0 * QMAX, 2.0 * QMAX, (n_envs, 3))
            batch.step(cmd)
            looped.step(cmd)
            scalar += batch.stats["scalar"]
            assert_same(batch, looped, f"period {k}")
        assert scalar > 0


@pytest.mark.parametrize("kernel", ["numpy", "compiled"])
def test_reset_matches_single_reset_with_twists_and_wheel_speeds(kernel: str) -> None:
    batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 4, **KERNELS[kernel])
    looped = LoopedBatchPhysics(ROBOT, PhysicsParams(), 4)
    poses = [[0.1, -0.2, 0.3], [1.0, 1.0, -2.0], [-1.5, 0.5, 7.0], [0.0, -0.0, -0.0]]
    twists = [[0.2, -0.1, 0.5], [0.0, 0.0, -0.0], [-0.3, 0.4, 1.0], [0.0, 0.0, 0.0]]
    for sim in (batch, looped):
        sim.reset(range(4), poses, twists)
    assert_same(batch, looped, "twists")
    wheels = np.arange(6, dtype=float).reshape(2, 3) - 2.5
    for sim in (batch, looped):
        sim.reset([3, 1], [[0.5, 0.5, 0.5], [-1.0, 2.0, 0.0]], [[0.1, 0.0, 0.0]] * 2, wheels)
    assert_same(batch, looped, "wheel speeds")
    batch.step(np.full((4, 3), 2.0))
    looped.step(np.full((4, 3), 2.0))
    assert_same(batch, looped, "step")
    assert batch.steps.tolist() == [1, 1, 1, 1]


@pytest.mark.parametrize("kernel", KERNELS)
def test_single_copy_continues_identically(kernel: str) -> None:
    batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 3, **KERNELS[kernel])
    rng = np.random.default_rng(9)
    batch.reset(range(3), [[2.6, 0.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 2.0, 0.0]])
    push = np.tile(ROBOT.IK @ np.array([1.0, 0.0, 0.0]) * 2.0, (3, 1))
    for _ in range(20):
        batch.step(push)
    assert batch.wall_contact[0]
    copy: OmniPhysics = batch.single(0)
    for _ in range(30):
        cmd = rng.uniform(-QMAX, QMAX, (3, 3))
        batch.step(cmd)
        copy.step(cmd[0])
        assert copy.pose == tuple(batch.poses[0].tolist())
        assert copy.wheel_speeds.tobytes() == batch.wheel_speeds[0].tobytes()
        assert copy.wall_contact == bool(batch.wall_contact[0])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_command_names_the_env_and_leaves_the_state(bad: float) -> None:
    batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 5)
    batch.reset(range(5), random_poses(np.random.default_rng(0), 5, 1.0))
    batch.step(np.ones((5, 3)))
    before = snapshot(batch)
    cmd = np.ones((5, 3))
    cmd[3, 1] = bad
    with pytest.raises(ValueError, match="env 3"):
        batch.step(cmd)
    assert snapshot(batch) == before
    for shape in [(5,), (4, 3), (5, 4)]:
        with pytest.raises(ValueError, match="shape"):
            batch.step(np.ones(shape))
    with pytest.raises(ValueError):
        batch.step([["a", "b", "c"]] * 5)
    assert snapshot(batch) == before


def test_bad_reset_names_the_env_and_changes_nothing() -> None:
    batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 4)
    batch.reset(range(4), np.zeros((4, 3)))
    batch.step(np.full((4, 3), 3.0))
    before = snapshot(batch)
    limit = PhysicsParams().arena_half_size_m - PhysicsParams().chassis_radius_m
    with pytest.raises(ValueError, match=r"env 2: .*into\s+a wall"):
        batch.reset([0, 2], [[0.0, 0.0, 0.0], [limit + 0.01, 0.0, 0.0]])
    with pytest.raises(ValueError, match="env 1"):
        batch.reset([1], [[0.0, math.nan, 0.0]])
    with pytest.raises(ValueError, match="env index 4"):
        batch.reset([4], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="shape"):
        batch.reset([0, 1], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="env 0"):
        batch.reset([0], [[0.0, 0.0, 0.0]], wheel_speeds=[[0.0, math.inf, 0.0]])
    assert snapshot(batch) == before
    with pytest.raises(ValueError, match="num_envs"):
        BatchOmniPhysics(ROBOT, PhysicsParams(), 0)


def test_bare_physics_rate_is_a_positive_rate() -> None:
    rate = bare_physics_rate(ROBOT, PhysicsParams(), 9, 3)
    assert math.isfinite(rate) and rate > 0.0


@pytest.mark.parametrize("kernel", KERNELS)
def test_pickled_copy_continues_bit_for_bit_near_walls(kernel: str) -> None:
    import pickle

    batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 4, **KERNELS[kernel])
    batch.reset(range(4), [[2.6, 0.0, 0.0], [0.0, -2.6, 1.0], [0.0, 0.0, 0.0], [1.0, 1.0, 2.0]])
    rng = np.random.default_rng(11)
    push = np.tile(ROBOT.IK @ np.array([1.0, -1.0, 0.0]) * 2.0, (4, 1))
    for _ in range(15):
        batch.step(push)
    assert batch.wall_contact.any()
    copy = pickle.loads(pickle.dumps(batch))
    for k in range(40):
        cmd = rng.uniform(-1.5 * QMAX, 1.5 * QMAX, (4, 3)) + (push if k % 2 else 0.0)
        batch.step(cmd)
        copy.step(cmd)
        assert snapshot(batch) == snapshot(copy)


def test_unpickled_batch_takes_the_kernel_choice_of_the_loading_process() -> None:
    import pickle

    batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 3)
    batch.reset(range(3), np.zeros((3, 3)))
    state = pickle.loads(pickle.dumps(batch.__dict__))  # a deep copy
    for name in ("_compiled_kernel", "_jit_limits"):  # absent in pickles of older versions
        del state[name]
    old = BatchOmniPhysics.__new__(BatchOmniPhysics)
    old.__setstate__(state)
    copy = pickle.loads(pickle.dumps(batch))
    for sim in (old, copy):
        assert sim._jit is sim._helper._jit  # decided by OMNI_GYM_JIT here, not in the pickle
    cmd = np.full((3, 3), 4.0)
    for sim in (batch, old, copy):
        sim.step(cmd)
    assert snapshot(old) == snapshot(batch) == snapshot(copy)
