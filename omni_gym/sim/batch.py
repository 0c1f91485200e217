"""``N`` omni robots in one walled arena: the physics of every env, single or batched.

:class:`BatchOmniPhysics` holds the state of ``N`` robots in arrays (robots on the first axis)
and advances them one control period at a time; the steps of a period are in
``docs/architecture.md``. The single env and :class:`~omni_gym.sim.physics.OmniPhysics` are a
batch of one, so a single robot and robot ``k`` of a batch run the same code on the same numbers.
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from omni_gym.compiler import entry_point
from omni_gym.delegation import Delegated, ReadOut
from omni_gym.model.robot import OmniRobot
from omni_gym.sim import constants as kc
from omni_gym.sim import periods
from omni_gym.sim.params import PhysicsParams
from omni_gym.sim.world import ArenaWorld
from omni_gym.types import BoolArray, FloatArray, IntArray
from omni_gym.validation import float_array, is_integer

__all__ = ["BatchOmniPhysics", "check_num_envs"]


def check_num_envs(num_envs: int) -> int:
    """``num_envs`` as a positive ``int``, or ``ValueError`` (the batched physics and envs)."""
    if not is_integer(num_envs) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
    return int(num_envs)


_FLOAT64 = np.dtype(np.float64)
#: The body twist of a robot at rest, a reset's default.
_AT_REST = (0.0, 0.0, 0.0)
#: How far the outline of a starting chassis may move in one substep, in units of its
#: bounding radius (:meth:`BatchOmniPhysics.reset`).
MAX_START_TRAVEL = 0.2


def _float_rows(value: ArrayLike, rows: int, width: int, name: str) -> FloatArray:
    """``value`` as a real float64 ``(rows, width)`` array, or ``ValueError`` naming ``name``."""
    arr = float_array(value, name)
    if arr.shape != (rows, width):
        raise ValueError(f"{name} must have shape ({rows}, {width}), got {arr.shape}")
    return np.ascontiguousarray(arr)


def _check_indices(indices: ArrayLike, num_envs: int) -> IntArray:
    """``indices`` as a C-contiguous int64 vector in ``[0, num_envs)``, or ``ValueError``."""
    idx = np.asarray(indices)
    # The dtype's kind first: issubdtype costs more than the rest of a reset of one robot.
    if idx.size and idx.dtype.kind not in "iu" and not np.issubdtype(idx.dtype, np.integer):
        raise ValueError(f"indices must be integers, got dtype {idx.dtype}")
    if idx.dtype != np.int64 or idx.ndim != 1 or not idx.flags.c_contiguous:
        idx = np.ascontiguousarray(idx, dtype=np.int64).reshape(-1)
    # Python's min and max of the few indices of an autoreset cost less than numpy's masks.
    rows = idx.tolist()
    if rows and (min(rows) < 0 or max(rows) >= num_envs):
        bad = next(i for i in rows if not 0 <= i < num_envs)
        raise ValueError(f"env index {bad} is out of range [0, {num_envs})")
    return idx


class BatchOmniPhysics:
    """pymunk simulation of ``N`` omni robots (one robot model and parameters) in one arena.

    Each robot lives in its own copy of the arena: the chassis never collide with each other.
    The equations are in :mod:`omni_gym.sim.traction`; the pymunk part in
    :mod:`omni_gym.sim.world`. Determinism: single-threaded pymunk, fixed substeps and solver
    sweeps, so the same inputs give bit-identical results; pickling and ``copy.deepcopy`` carry
    the full state, pymunk's contact cache included.

    Args:
        robot: Wheel geometry and the actuator limit ``q̇_max``, shared by every robot.
        params: Physical parameters, shared by every robot.
        num_envs: Number of robots ``N``.
        contact_free_fast_path: Integrate periods that provably cannot reach a wall in the
            compiled kernel (the same float operations as pymunk's free-body integrator).
            ``False`` steps every robot through pymunk every substep (for checking that claim).

    Raises:
        ValueError: On a bad ``num_envs``, a robot or params of the wrong type, or a chassis
            that does not enclose the wheels.

    Example:
        >>> batch = BatchOmniPhysics(OmniRobot.paper(), PhysicsParams(), 4)
        >>> batch.reset(range(4), np.zeros((4, 3)))
        >>> batch.step(np.full((4, 3), 3.0))
        >>> batch.poses.shape
        (4, 3)
    """

    def __init__(
        self,
        robot: OmniRobot,
        params: PhysicsParams = PhysicsParams(),  # noqa: B008  (frozen, so sharing is safe)
        num_envs: int = 1,
        *,
        contact_free_fast_path: bool = True,
    ) -> None:
        if not isinstance(robot, OmniRobot):
            raise ValueError(f"robot must be an OmniRobot, got {type(robot).__name__}")
        if not isinstance(params, PhysicsParams):
            raise ValueError(f"params must be a PhysicsParams, got {type(params).__name__}")
        outside = [
            i for i, p in enumerate(robot.wheel_positions) if not params.chassis_contains(*p)
        ]
        if outside:
            shape = "chassis_radius_m" if params.chassis_box_m is None else "chassis_box_m"
            raise ValueError(
                f"wheel {outside[0]} at {tuple(robot.wheel_positions[outside[0]].tolist())} lies "
                f"outside the chassis ({shape} {getattr(params, shape)}): the wheels must lie "
                "inside the chassis"
            )
        self.num_envs = nenv = check_num_envs(num_envs)
        self.robot = robot
        self.params = params
        self.contact_free_fast_path = bool(contact_free_fast_path)
        self._derive()
        n = robot.n_wheels
        self._pos = np.zeros((nenv, 3))
        self._vel = np.zeros((nenv, 3))
        self._q = np.zeros((nenv, n))
        self._yi = np.zeros((nenv, n))
        self._u = np.zeros((nenv, n))
        # The next step writes these, then each pair swaps (no allocation per step).
        self._u_next = np.zeros((nenv, n))
        self._clipped_next = np.zeros(nenv, dtype=bool)
        self._saturated_next = np.zeros(nenv)
        self._contact_next = np.zeros(nenv, dtype=bool)
        self._walled = np.zeros(nenv, dtype=bool)  # scratch: robots near a wall this period
        self._backup = np.zeros((nenv, 6 + 2 * n))  # scratch: the state before the period
        self._clipped = np.zeros(nenv, dtype=bool)
        self._saturated = np.zeros(nenv)  # wheel-substeps at ±τ_max in the last period
        self._contact = np.zeros(nenv, dtype=bool)
        self._steps = np.zeros(nenv, dtype=np.int64)
        self._world = ArenaWorld(params, nenv)

    def _derive(self) -> None:
        """The constants, recomputed (by the same code, so to the same bits) after unpickling."""
        self._constants = kc.traction_constants(self.robot, self.params)
        self._kernel = kc.kernel_constants(self.robot, self.params)
        self._wheel_substeps = float(self.robot.n_wheels * int(self._kernel.scalars[kc.SUBSTEPS]))
        self._rest_speeds: list[float] = (self.robot.IK @ np.asarray(_AT_REST)).tolist()
        self._free_limit = float(self._kernel.scalars[kc.FREE_LIMIT])
        # The compiled entries, found at their first call.
        self._free_periods: Callable[..., int] | None = None
        self._walled_substep: Callable[..., bool] | None = None
        self._place_rows: Callable[..., int] | None = None

    # --- public API ---------------------------------------------------------------------------

    @property
    def constants(self) -> kc.TractionConstants:
        """The precomputed constants of the substep equations."""
        return self._constants

    n_wheels = Delegated[int]("robot", "Wheels per robot ``n``.")

    def reset(
        self,
        indices: ArrayLike,
        poses: ArrayLike,
        twist_body: ArrayLike | None = None,
        wheel_speeds: ArrayLike | None = None,
    ) -> None:
        """Place robots ``indices``; clear their motor loops, flags, step counts and contacts.

        Args:
            indices: The robots to reset, ``k`` integers in ``[0, N)`` (a repeated index takes
                its last row).
            poses: ``(k, 3)`` poses ``(x, y, φ)``; every chassis must lie inside the arena.
            twist_body: ``(k, 3)`` initial body twists ``(ᴮv_x, ᴮv_y, ω)``; default at rest. The
                chassis' outline may move at most :data:`MAX_START_TRAVEL` of its bounding radius
                per substep (10 m/s for the paper's robot).
            wheel_speeds: ``(k, n)`` initial wheel speeds; default the rolling (no-slip) speeds
                of the twists, ``IK @ twist``.

        Raises:
            ValueError: On bad indices, shapes or values (not real numbers, not finite, a
                chassis in a wall or too fast), naming the env; nothing is reset then.
        """
        idx = _check_indices(indices, self.num_envs)
        k, n = len(idx), self.n_wheels
        p = _float_rows(poses, k, 3, "poses")
        at_rest = twist_body is None
        tw = np.zeros((k, 3)) if twist_body is None else _float_rows(twist_body, k, 3, "twist_body")
        if wheel_speeds is not None:
            qs = _float_rows(wheel_speeds, k, n, "wheel_speeds")
        elif at_rest:
            qs = np.empty((k, n))
            qs[:] = self._rest_speeds
        else:  # the rolling speeds, IK @ twist, row by row (a non-finite twist is named below)
            with np.errstate(all="ignore"):
                qs = np.array([self.robot.IK @ np.asarray(row.tolist()) for row in tw])
            qs = qs.reshape(k, n)
        if not at_rest:
            self._check_start_speeds(idx, tw)
        lim = self._free_limit
        args = (
            idx, p, tw, qs, self._state(), self._u, self._clipped, self._saturated,
            self._contact, self._steps, lim, wheel_speeds is not None,
        )  # fmt: skip
        place = self._place_rows
        if place is None:  # every operand is a C-contiguous array of a fixed dtype and rank
            place = self._place_rows = entry_point(periods.place_rows, args)
        placed = place(*args)
        if placed != periods.PLACED:
            j, problem = divmod(placed, periods.PLACE_PROBLEMS)
            if problem == periods.PLACE_IN_WALL:
                x, y = p[j, :2].tolist()
                what = (
                    f"pose {(x, y)} puts the chassis (bounding radius "
                    f"{self.params.chassis_bounding_radius_m} m) into a wall; |x| and |y| "
                    f"must be at most {lim} m"
                )
            else:  # PLACE_BAD_POSE, PLACE_BAD_TWIST, PLACE_BAD_SPEEDS
                name, rows = (("pose", p), ("twist_body", tw), ("wheel_speeds", qs))[problem]
                what = f"{name} must be finite (no NaN or inf), got {rows[j].tolist()}"
            raise ValueError(f"env {int(idx[j])}: {what}")
        self._world.release(idx)  # no contact history survives a reset

    def _check_start_speeds(self, idx: IntArray, tw: FloatArray) -> None:
        """``ValueError`` naming the first finite twist whose substep travel is too long.

        pymunk moves the pose before it resolves a contact, so a faster chassis would end a
        substep deep in a wall, or beyond it; the wheels never drive it that fast.
        """
        rb = self.params.chassis_bounding_radius_m
        most = MAX_START_TRAVEL * rb / self.params.substep_s
        spin = 0.0 if self.params.chassis_box_m is None else rb
        with np.errstate(all="ignore"):
            speed = np.hypot(tw[:, 0], tw[:, 1]) + np.abs(tw[:, 2]) * spin
            fast = np.flatnonzero(np.isfinite(tw).all(axis=1) & (speed > most))
        if fast.size:
            j = int(fast[0])
            raise ValueError(
                f"env {int(idx[j])}: twist_body {tw[j].tolist()} moves the chassis' outline at "
                f"{float(speed[j]):g} m/s; a start may move it at most {most:g} m/s "
                f"({MAX_START_TRAVEL:g} of its bounding radius per substep)"
            )

    def step(self, wheel_cmd: ArrayLike) -> None:
        """Advance every robot one control period.

        Args:
            wheel_cmd: ``(N, n)`` commanded wheel speeds (rad/s); the actuator clips each to
                ``±q̇_max`` (see :attr:`last_applied_cmd`, :attr:`last_clipped`).

        Raises:
            ValueError: On a wrong shape or NaN/inf in some env's command (named), or if the
                simulation diverges; the robots' state is then unchanged (robots near a wall
                lose only their contact history).
        """
        cmd = wheel_cmd
        if not (
            type(cmd) is np.ndarray
            and cmd.dtype == _FLOAT64
            and cmd.shape == self._q.shape
            and cmd.flags.c_contiguous
        ):  # the envs' commands are such arrays already
            cmd = _float_rows(wheel_cmd, self.num_envs, self.n_wheels, "wheel_cmd")
        world = self._world
        u, clipped, contact = self._u_next, self._clipped_next, self._contact_next
        saturated, walled = self._saturated_next, self._walled
        args = (
            self._kernel, cmd, self._state(), u, clipped, walled, contact, self._backup,
            self.contact_free_fast_path, saturated,
        )  # fmt: skip
        free = self._free_periods
        if free is None:
            free = self._free_periods = entry_point(periods.free_periods, args)
        try:
            status = free(*args)
            if status > 0 or (status == 0 and world.occupied):
                world.follow(walled, self._pos, self._vel)  # the walled robots, and only they
            if status > 0 and not self._walled_period(u, contact, saturated):
                status = periods.STEP_DIVERGED
        except (ValueError, ArithmeticError) as exc:  # interpreted: math.cos(inf) and the like
            self._diverged(exc)
        if status <= periods.STEP_BAD_COMMAND:  # checked before anything changed
            bad = periods.STEP_BAD_COMMAND - status
            raise ValueError(f"wheel_cmd of env {bad} has NaN or infinite values")
        if status == periods.STEP_DIVERGED:
            self._diverged(None)
        self._u_next, self._u = self._u, u
        self._clipped_next, self._clipped = self._clipped, clipped
        self._saturated_next, self._saturated = self._saturated, saturated
        self._contact_next, self._contact = self._contact, contact
        # A new array: numpy's in-place add costs several times a new small array.
        self._steps = self._steps + 1

    def _walled_period(self, u: FloatArray, contact: BoolArray, saturated: FloatArray) -> bool:
        """The period of the robots near a wall, through pymunk; whether every force is finite."""
        world, k = self._world, self._kernel
        rows, slots, offsets, records, forces = world.index()
        st = np.zeros(self._q.shape, dtype=np.int64)
        lam = np.zeros(self._q.shape)
        state = self._state()
        args = (k, rows, slots, records, offsets, state, u, st, lam, forces, saturated, contact)
        call = self._walled_substep
        if call is None:
            call = self._walled_substep = entry_point(periods.walled_substep, (*args, False, True))
        return world.run_period(float(k.scalars[kc.DT]), int(k.scalars[kc.SUBSTEPS]), call, args)

    def _diverged(self, exc: BaseException | None) -> None:
        """Restore the state from before the period and raise (a diverging simulation)."""
        bad = [i for i in range(self.num_envs) if not np.isfinite(self._pos[i]).all()]
        first = bad[0] if bad else 0
        periods.restore_backup(self._backup, self._state())
        self._world.release(self._world.index().robots)
        raise ValueError(
            f"the simulation of env {first} diverged (non-finite state) from the state "
            f"pose {tuple(self._pos[first].tolist())}, velocity "
            f"{tuple(self._vel[first].tolist())}; it is unchanged"
        ) from exc

    def _state(self) -> periods.RobotState:
        """The state arrays, as the kernels take them."""
        return self._pos, self._vel, self._q, self._yi

    # --- read-outs (fresh copies, never views of the state) -----------------------------------

    poses = ReadOut[FloatArray]("_pos", "``(x, y, φ)`` of every robot, (N, 3); φ not folded to ±π.")

    velocity_world = ReadOut[FloatArray](
        "_vel", "World-frame linear velocities ``(v_x, v_y)``, (N, 2).", lambda v: v[:, :2].copy()
    )
    angular_velocity = ReadOut[FloatArray](
        "_vel", "Angular velocities ``ω`` (rad/s, CCW positive), (N,).", lambda v: v[:, 2].copy()
    )

    @property
    def twist_body(self) -> FloatArray:
        """Body twists ``(ᴮv_x, ᴮv_y, ω)``, (N, 3)."""
        out = np.empty((self.num_envs, 3))
        for i, ((_, _, a), (vx, vy, w)) in enumerate(zip(self._pos, self._vel, strict=True)):
            ca, sa = math.cos(a), math.sin(a)
            out[i] = (ca * vx + sa * vy, ca * vy - sa * vx, w)
        return out

    wheel_speeds = ReadOut[FloatArray](
        "_q", "Measured (encoder) wheel speeds ``q̇`` (rad/s), (N, n)."
    )

    @property
    def wheel_slip_m_s(self) -> FloatArray:
        """Slip ``ρ_i' q̇_i − g_i · ξ`` of every wheel (m/s), (N, n); positive: rim ahead of floor.

        At the contact, along the constrained direction (the paper's ``ρ q̇_i − (d_i·ᴮv − b ω)``).
        """
        slip = np.empty_like(self._q)
        no_trig = np.empty((0, self.num_envs))  # slip_rows computes cos φ, sin φ itself
        periods.slip_rows(self._kernel.wheels, self._pos, self._vel, self._q, no_trig, slip)
        return slip

    def slip_operands(self) -> tuple[FloatArray, FloatArray]:
        """The kernel's wheel rows and the world velocities ``(N, 3)``, for a compiled slip reader.

        The operands of :func:`~omni_gym.sim.periods.slip_rows` besides the poses and wheel
        speeds; the velocities are the state itself, not a copy: read it, never write it.
        """
        return self._kernel.wheels, self._vel

    integral_torques_nm = ReadOut[FloatArray]("_yi", "PI integrator states ``y`` (N·m), (N, n).")

    last_applied_cmd = ReadOut[FloatArray](
        "_u", "Last commands after the actuator clip to ``±q̇_max`` (rad/s), (N, n)."
    )

    last_clipped = ReadOut[BoolArray](
        "_clipped", "Whether each robot's actuator clipped a wheel in the last step, (N,)."
    )

    @property
    def torque_saturated_share(self) -> FloatArray:
        """Per robot, the share in ``[0, 1]`` of the last period's wheel-substeps at ``±τ_max``."""
        return self._saturated / self._wheel_substeps

    wall_contact = ReadOut[BoolArray](
        "_contact", "Whether each chassis touched a wall (within 1 mm) in the last step, (N,)."
    )

    steps = ReadOut[IntArray]("_steps", "Control periods since each robot's reset, (N,).")

    @property
    def world(self) -> ArenaWorld:
        """The shared pymunk world (its members' state equals the arrays'; do not edit)."""
        return self._world

    def extract(self, index: int) -> BatchOmniPhysics:
        """A batch of one in robot ``index``'s state, its pymunk contact cache included (a copy).

        Raises:
            ValueError: If ``index`` is out of range.
        """
        i = int(_check_indices([index], self.num_envs)[0])
        out = BatchOmniPhysics(
            self.robot, self.params, 1, contact_free_fast_path=self.contact_free_fast_path
        )
        names = ("_pos", "_vel", "_q", "_yi", "_u", "_clipped", "_saturated", "_contact", "_steps")
        for name in names:
            getattr(out, name)[0] = getattr(self, name)[i]
        out._world = self._world.extract(i)
        return out

    # --- pickling -----------------------------------------------------------------------------

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        del state["_constants"], state["_kernel"], state["_wheel_substeps"], state["_rest_speeds"]
        del state["_free_periods"], state["_walled_substep"], state["_place_rows"]
        del state["_free_limit"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._derive()

    def snapshot(self) -> bytes:
        """The full state as bytes; :meth:`restore` of them continues bit for bit."""
        return pickle.dumps(self)

    def restore(self, blob: bytes) -> None:
        """Return to a state taken by :meth:`snapshot` of a batch of the same robot and params.

        Raises:
            ValueError: If the state belongs to another robot, parameters or batch size.
        """
        other = pickle.loads(blob)
        if not isinstance(other, BatchOmniPhysics):
            raise ValueError(f"state must come from a BatchOmniPhysics, got {type(other).__name__}")
        mine = (self.robot, self.params, self.num_envs)
        if (other.robot, other.params, other.num_envs) != mine:
            raise ValueError(
                "state belongs to a simulation with another robot, parameters or batch size"
            )
        self.__dict__.update(other.__dict__)
