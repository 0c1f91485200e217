"""BatchOmniPhysics against N single OmniPhysics: bit for bit, state by state.

The robots of a batch share one pymunk space near the walls, each single robot has its own: the
comparison shows that sharing the space couples nothing.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import pytest

from omni_gym.bench.batch import LoopedPhysics, bare_physics_rate
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.batch import BatchOmniPhysics
from omni_gym.sim.physics import OmniPhysics, PhysicsParams

ROBOT = OmniRobot.paper()
QMAX = ROBOT.wheel_speed_limit_rad_s
FOUR_WHEELS = OmniRobot.circular(
    wheel_angles_rad=(0.3, 0.3 + math.pi / 2, 0.3 + math.pi, 0.3 - math.pi / 2)
)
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


class Singles:
    """``N`` single robots, each its own world, with the batch's read-outs."""

    def __init__(self, robot: OmniRobot, params: PhysicsParams, n_envs: int) -> None:
        self.looped = LoopedPhysics(robot, params, n_envs)
        self.sims = self.looped.sims

    def reset(self, idx: Any, poses: Any, twists: Any = None, wheels: Any = None) -> None:
        for j, i in enumerate(np.asarray(list(idx)).tolist()):
            self.sims[i].reset(
                poses[j],
                (0.0, 0.0, 0.0) if twists is None else twists[j],
                None if wheels is None else wheels[j],
            )

    def step(self, cmd: Any) -> None:
        self.looped.step(cmd)

    def __getattr__(self, name: str) -> Any:
        single = {"poses": "pose", "last_applied_cmd": "last_applied_cmd"}.get(name, name)
        return np.array([np.asarray(getattr(s, single)) for s in self.sims])


def snapshot(sim: Any) -> dict[str, bytes]:
    """Every observable state array as raw bytes (``-0.0`` and ``0.0`` differ)."""
    out = {}
    for name in STATE:
        arr = np.asarray(getattr(sim, name))
        out[name] = arr.dtype.str.encode() + str(arr.shape).encode() + arr.tobytes()
    return out


def assert_same(batch: BatchOmniPhysics, looped: Singles, when: str) -> None:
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
) -> tuple[BatchOmniPhysics, Singles, int]:
    """Step both with the same commands, comparing every period; returns the contact count."""
    rng = np.random.default_rng(seed)
    batch = BatchOmniPhysics(robot, params, n_envs)
    looped = Singles(robot, params, n_envs)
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


def test_random_saturating_commands_bit_for_bit_with_partial_resets() -> None:
    n_envs = 12

    def draw(rng: np.random.Generator, k: int) -> np.ndarray:
        cmd = rng.uniform(-1.5 * QMAX, 1.5 * QMAX, (n_envs, 3))
        cmd[k % n_envs] *= 4.0  # one robot far past the limit
        cmd[(k + 5) % n_envs] = rng.uniform(-0.3 * QMAX, 0.3 * QMAX, 3)  # and one moderate
        return cmd

    batch, _, _ = run_pair(ROBOT, PhysicsParams(), n_envs, 1000, draw, reset_every=97)
    assert batch.last_clipped.any()


def test_sliding_wheels_small_friction_bit_for_bit() -> None:
    params = PhysicsParams(friction_coefficient=0.05)
    run_pair(ROBOT, params, 8, 1000, uniform_commands(8, 3, 3.0), seed=1)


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

    _, _, contacts = run_pair(ROBOT, PhysicsParams(), n_envs, 600, draw, seed=2, reach=2.4)
    assert contacts > 50


def test_walls_with_sliding_and_fresh_spaces_after_reset() -> None:
    n_envs = 6
    params = PhysicsParams(friction_coefficient=0.05)

    def draw(rng: np.random.Generator, k: int) -> np.ndarray:
        return np.tile(ROBOT.IK @ np.array([1.0, 0.3, 0.0]), (n_envs, 1)) * 3.0 + rng.normal(
            0.0, QMAX, (n_envs, 3)
        )

    _, _, contacts = run_pair(ROBOT, params, n_envs, 400, draw, seed=3, reach=2.6, reset_every=50)
    assert contacts > 0


def test_four_wheels_bit_for_bit() -> None:
    for mu in (0.8, 0.05):
        params = PhysicsParams(friction_coefficient=mu)
        run_pair(FOUR_WHEELS, params, 6, 300, uniform_commands(6, 4, 1.5), seed=4)


def test_many_wheels_without_active_set_bit_for_bit() -> None:
    seven = OmniRobot.circular(wheel_angles_rad=tuple(2.0 * math.pi * i / 7 for i in range(7)))
    run_pair(seven, PhysicsParams(), 3, 60, uniform_commands(3, 7, 1.5), seed=6)


def test_reset_matches_single_reset_with_twists_and_wheel_speeds() -> None:
    batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 4)
    looped = Singles(ROBOT, PhysicsParams(), 4)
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


def test_single_copy_continues_identically() -> None:
    batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 3)
    rng = np.random.default_rng(9)
    batch.reset(range(3), [[2.6, 0.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 2.0, 0.0]])
    push = np.tile(ROBOT.IK @ np.array([1.0, 0.0, 0.0]) * 2.0, (3, 1))
    for _ in range(20):
        batch.step(push)
    assert batch.wall_contact[0]
    copy = OmniPhysics.from_batch(batch, 0)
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
    with pytest.raises(ValueError, match="numbers"):
        batch.step([["a", "b", "c"]] * 5)
    with pytest.raises(
        ValueError, match="wheel_cmd must be an array of real numbers, got dtype bool"
    ):
        batch.step(np.ones((5, 3), dtype=bool))
    assert snapshot(batch) == before


def test_bad_reset_names_the_env_and_changes_nothing() -> None:
    batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 4)
    batch.reset(range(4), np.zeros((4, 3)))
    batch.step(np.full((4, 3), 3.0))
    before = snapshot(batch)
    limit = PhysicsParams().arena_half_size_m - PhysicsParams().chassis_radius_m
    with pytest.raises(ValueError, match=r"env 2: .*into\s+a wall"):
        batch.reset([0, 2], [[0.0, 0.0, 0.0], [limit + 0.01, 0.0, 0.0]])
    with pytest.raises(ValueError, match=r"env 1: pose must be finite \(no NaN or inf\)"):
        batch.reset([1], [[0.0, math.nan, 0.0]])
    with warnings.catch_warnings():  # the message only: no RuntimeWarning of the IK product
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match=r"env 3: twist_body must be finite"):
            batch.reset([1, 3], np.zeros((2, 3)), twist_body=[[0.0] * 3, [math.inf, 0.0, 0.0]])
    with pytest.raises(
        ValueError,
        match=r"env 3: twist_body \[6.0, 9.0, 9.0\] moves the chassis' outline at 10.8167 "
        r"m/s; a start may move it at most 10 m/s",
    ):
        batch.reset([1, 3], np.zeros((2, 3)), twist_body=[[9.9, 0.0, 0.0], [6.0, 9.0, 9.0]])
    with pytest.raises(
        ValueError, match="twist_body must be an array of real numbers, got dtype complex128"
    ):
        batch.reset([1], np.zeros((1, 3)), twist_body=np.ones((1, 3), dtype=complex))
    with pytest.raises(ValueError, match="poses must be an array of real numbers, got dtype bool"):
        batch.reset([1], np.zeros((1, 3), dtype=bool))
    with pytest.raises(ValueError, match="env index 4"):
        batch.reset([4], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="shape"):
        batch.reset([0, 1], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match=r"env 0: wheel_speeds must be finite"):
        batch.reset([0], [[0.0, 0.0, 0.0]], wheel_speeds=[[0.0, math.inf, 0.0]])
    assert snapshot(batch) == before
    with pytest.raises(ValueError, match="num_envs"):
        BatchOmniPhysics(ROBOT, PhysicsParams(), 0)


def test_a_box_chassis_start_counts_its_spin_a_round_one_does_not() -> None:
    """A box's corners move at ‖v‖ + |ω| r_b; a spinning circle's outline does not move."""
    round_batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 1)
    round_batch.reset([0], np.zeros((1, 3)), twist_body=[[0.0, 0.0, 1e3]])  # accepted
    params = PhysicsParams(chassis_box_m=(0.3, 0.25))
    box = BatchOmniPhysics(ROBOT, params, 1)
    fastest = 0.2 * params.chassis_bounding_radius_m / params.substep_s
    omega = fastest / params.chassis_bounding_radius_m
    box.reset([0], np.zeros((1, 3)), twist_body=[[0.0, 0.0, 0.99 * omega]])
    with pytest.raises(ValueError, match=r"env 0: twist_body .* moves the chassis' outline"):
        box.reset([0], np.zeros((1, 3)), twist_body=[[0.0, 0.0, 1.01 * omega]])


def test_bare_physics_rate_is_a_positive_rate() -> None:
    rate = bare_physics_rate(ROBOT, PhysicsParams(), 9, 3)
    assert math.isfinite(rate) and rate > 0.0


def test_pickled_copy_continues_bit_for_bit_near_walls() -> None:
    import pickle

    batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 4)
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


def test_a_robot_does_not_depend_on_which_others_share_the_space() -> None:
    """Robot 0 near a corner gives the same bits alone and among 15 others at walls."""
    rng = np.random.default_rng(12)
    corner = [2.65, 2.6, 0.4]
    push = ROBOT.IK @ np.array([1.0, 1.0, 0.2]) * 2.0
    alone = BatchOmniPhysics(ROBOT, PhysicsParams(), 1)
    crowd = BatchOmniPhysics(ROBOT, PhysicsParams(), 16)
    alone.reset([0], [corner])
    crowd.reset(range(16), [corner, *random_poses(rng, 15, 2.7).tolist()])
    contacts = 0
    for k in range(200):
        cmd = rng.uniform(-1.5 * QMAX, 1.5 * QMAX, (16, 3))
        if k % 50 < 30:
            cmd[0] = push
        alone.step(cmd[:1])
        crowd.step(cmd)
        contacts += int(crowd.wall_contact.sum())
        assert alone.poses[0].tobytes() == crowd.poses[0].tobytes(), k
        assert alone.wheel_speeds[0].tobytes() == crowd.wheel_speeds[0].tobytes(), k
    assert contacts > 100 and len(crowd.world.index().robots) > 1


def test_contact_free_periods_equal_pymunk_integration_bit_for_bit() -> None:
    """The compiled free flight is pymunk's free-body integrator, operation for operation."""
    rng = np.random.default_rng(13)
    fast = BatchOmniPhysics(ROBOT, PhysicsParams(), 6)
    slow = BatchOmniPhysics(ROBOT, PhysicsParams(), 6, contact_free_fast_path=False)
    poses = random_poses(rng, 6, 1.5)
    fast.reset(range(6), poses)
    slow.reset(range(6), poses)
    for _ in range(60):
        cmd = rng.uniform(-1.5 * QMAX, 1.5 * QMAX, (6, 3))
        fast.step(cmd)
        slow.step(cmd)
        assert snapshot(fast) == snapshot(slow)
    assert len(slow.world.index().robots) == 6 and len(fast.world.index().robots) == 0


def test_the_state_records_view_follows_pymunk_as_members_come_and_go() -> None:
    """``world.index().states`` (one view per change of the members) is pymunk's latest read."""
    import pymunk.batch as pmb

    fields = (
        pmb.BodyFields.POSITION
        | pmb.BodyFields.ANGLE
        | pmb.BodyFields.VELOCITY
        | pmb.BodyFields.ANGULAR_VELOCITY
    )
    rng = np.random.default_rng(14)
    batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 10)
    batch.reset(range(10), np.column_stack([rng.uniform(-2.5, 2.5, (10, 2)), np.zeros(10)]))
    sizes = set()
    for k in range(300):
        if k % 100 == 0:  # a fast translation in a new direction each
            ang = rng.uniform(-math.pi, math.pi, 10)
            cmd = np.array([ROBOT.IK @ np.array([math.cos(a), math.sin(a), 0.0]) for a in ang])
            cmd *= 3.0
        batch.step(cmd)
        fresh = pmb.Buffer()
        pmb.get_space_bodies(batch.world.space, fields, fresh)
        assert batch.world.index().states.tobytes() == bytes(fresh.float_buf()), k
        sizes.add(len(batch.world.index().robots))
    assert len(sizes) > 3


def test_a_diverging_robot_leaves_every_robot_of_the_batch_unchanged() -> None:
    """Robot 0 diverges: the robots after it in the loop are restored to this step's start too."""
    batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 3)
    batch.reset(
        [0, 1, 2],
        [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (-1.0, 0.0, 0.0)],
        twist_body=[(0.0, 0.0, 1e307), (0.3, 0.0, 0.0), (0.0, 0.3, 0.5)],  # robot 0: absurd
    )
    cmd = np.ones((3, ROBOT.n_wheels))
    with pytest.raises(ValueError, match="the simulation of env 0 diverged"):
        for _ in range(500):
            before = (batch.poses, batch.velocity_world, batch.wheel_speeds)
            batch.step(cmd)
    after = (batch.poses, batch.velocity_world, batch.wheel_speeds)
    for was, now in zip(before, after, strict=True):
        assert np.array_equal(was, now)
    assert not np.array_equal(before[0][1], (1.0, 0.0, 0.0))  # robot 1 had moved: a real check


def test_a_reset_clears_the_motor_loops_flags_and_counts_of_its_robots_only() -> None:
    batch = BatchOmniPhysics(ROBOT, PhysicsParams(), 3)
    batch.reset([0, 1, 2], [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (-1.0, 0.0, 0.0)])
    batch.step(np.full((3, ROBOT.n_wheels), 2.0 * ROBOT.wheel_speed_limit_rad_s))  # clipped
    batch.step(np.full((3, ROBOT.n_wheels), 2.0 * ROBOT.wheel_speed_limit_rad_s))
    kept = (
        batch.last_applied_cmd[1],
        batch.integral_torques_nm[1],
        batch.torque_saturated_share[1],
    )
    assert batch.last_clipped.all() and (batch.steps == 2).all()
    assert (batch.last_applied_cmd != 0.0).all() and (batch.integral_torques_nm != 0.0).all()
    assert (batch.torque_saturated_share > 0.0).all()
    batch.reset([0, 2], [(0.5, 0.5, 0.0), (-0.5, 0.5, 0.0)])
    for r in (0, 2):
        assert not batch.last_applied_cmd[r].any() and not batch.integral_torques_nm[r].any()
        assert not batch.last_clipped[r] and not batch.wall_contact[r]
        assert batch.steps[r] == 0 and batch.torque_saturated_share[r] == 0.0
    assert np.array_equal(batch.last_applied_cmd[1], kept[0])
    assert np.array_equal(batch.integral_torques_nm[1], kept[1])
    assert batch.torque_saturated_share[1] == kept[2] and batch.steps[1] == 2


def test_the_state_read_outs_are_copies_the_caller_owns() -> None:
    batch = BatchOmniPhysics(OmniRobot.paper(), PhysicsParams(), 2)
    batch.reset(np.arange(2), np.array([[0.1, 0.2, 0.3], [-0.4, 0.5, 1.0]]))
    batch.step(np.full((2, 3), 20.0))  # clips: every read-out has something in it
    for name in (
        "poses", "velocity_world", "angular_velocity", "wheel_speeds", "integral_torques_nm",
        "last_applied_cmd", "last_clipped", "wall_contact", "steps",
    ):  # fmt: skip
        before = getattr(batch, name)
        getattr(batch, name)[...] = 7
        np.testing.assert_array_equal(getattr(batch, name), before, err_msg=name)
