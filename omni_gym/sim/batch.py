"""Many omni robots at once: the batched physics behind the vector environments.

:class:`BatchOmniPhysics` simulates ``N`` robots with the equations of :mod:`omni_gym.sim.physics`
and exposes their state as numpy arrays with a leading batch axis. Robot ``k`` follows the same
trajectory as a single :class:`~omni_gym.sim.physics.OmniPhysics` given the same commands, bit for
bit: every substep (steps 1-9 of the :mod:`omni_gym.sim.physics` docstring) evaluates the same IEEE
operations in the same order, only on arrays.

:class:`LoopedBatchPhysics` is the reference implementation: one ``OmniPhysics`` per robot,
stepped in a Python loop. It is exact by construction and serves the equivalence tests.

:func:`bare_physics_rate` measures the limit of the bare pymunk part (one space, ``N`` chassis
bodies in their own arenas, no motors, traction or env logic), the yardstick of the benchmarks.
"""

from __future__ import annotations

import math
import pickle
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import pymunk
from numpy.typing import ArrayLike, NDArray

from omni_gym.model.robot import FloatArray, OmniRobot
from omni_gym.sim import kernel as physics_jit
from omni_gym.sim.physics import (
    _FAST_IO,
    BUMPER_FRICTION,
    COLLISION_BIAS,
    CONTACT_MARGIN_M,
    CONTACT_TOLERANCE_M,
    WALL_RADIUS_M,
    OmniPhysics,
    PhysicsParams,
    PhysicsState,
    _pymunk_substep_fast,
    _pymunk_substep_public,
    _states_after_pgs,
    add_arena_walls,
)
from omni_gym.validation import finite_vector, is_integer

__all__ = [
    "VECTORIZE_FROM",
    "BatchOmniPhysics",
    "LoopedBatchPhysics",
    "bare_physics_rate",
    "check_num_envs",
]

BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

#: Default of ``BatchOmniPhysics(vectorize_from=...)``: below this many robots the per-robot
#: scalar code is faster than numpy's per-call cost (measured crossover around 25-28).
VECTORIZE_FROM = 26


# numpy's C count_nonzero: the Python wrapper costs more than the count at these sizes.
_count_nonzero: Any = getattr(
    getattr(getattr(np, "_core", None), "_multiarray_umath", None),
    "count_nonzero",
    np.count_nonzero,
)


def check_num_envs(num_envs: int) -> int:
    """``num_envs`` as a positive ``int``, or ``ValueError`` (the batched physics and envs)."""
    if not is_integer(num_envs) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
    return int(num_envs)


def _float_rows(value: ArrayLike, rows: int, width: int, name: str) -> FloatArray:
    """``value`` as a float64 ``(rows, width)`` array, or ``ValueError`` naming ``name``."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be ({rows}, {width}) numbers: {exc}") from exc
    if arr.shape != (rows, width):
        raise ValueError(f"{name} must have shape ({rows}, {width}), got {arr.shape}")
    return arr


def _check_commands(wheel_cmd: ArrayLike, num_envs: int, n: int) -> FloatArray:
    """``wheel_cmd`` as a float64 ``(N, n)`` array, or ``ValueError`` naming the bad env."""
    cmd = _float_rows(wheel_cmd, num_envs, n, "wheel_cmd")
    finite = np.isfinite(cmd)
    if _count_nonzero(finite) == finite.size:
        return cmd
    bad = ~finite.all(axis=1)
    if bad.any():
        raise ValueError(f"wheel_cmd of env {int(np.argmax(bad))} has NaN or infinite values")
    return cmd


def _check_indices(indices: ArrayLike, num_envs: int) -> IntArray:
    idx = np.asarray(indices)
    if idx.size and not np.issubdtype(idx.dtype, np.integer):
        raise ValueError(f"indices must be integers, got dtype {idx.dtype}")
    idx = idx.astype(np.int64).reshape(-1)
    out = (idx < 0) | (idx >= num_envs)
    if out.any():
        raise ValueError(f"env index {int(idx[np.argmax(out)])} is out of range [0, {num_envs})")
    return idx


def _floats(a: ArrayLike) -> tuple[float, ...]:
    return tuple(float(v) for v in np.asarray(a, dtype=np.float64))


def _dot_rows(a: FloatArray, x: FloatArray, out: FloatArray, scratch: FloatArray | None) -> None:
    """``out[i] = A_i0·x[0] + A_i1·x[1] + …`` left to right, as the scalar code sums.

    Args:
        a: ``(n, n, S)`` coefficients with ``a[j, i] = A_ij`` (per robot, or one matrix
            repeated ``S`` times).
        x: ``(n, S)`` vectors, one column per robot.
        out: ``(n, S)`` destination.
        scratch: An ``(n, n, S)`` buffer, or ``None`` to allocate.
    """
    terms = np.multiply(a, x[:, None, :], out=scratch)  # terms[j, i] = A_ij x_j
    np.add(terms[0], terms[1], out=out)
    for j in range(2, x.shape[0]):
        np.add(out, terms[j], out=out)


class LoopedBatchPhysics:
    """``N`` independent :class:`OmniPhysics`, stepped one after the other (the reference).

    Args:
        robot: Wheel geometry and actuator limit, shared by every robot.
        params: Physical parameters, shared by every robot.
        num_envs: Number of robots ``N``.
    """

    def __init__(self, robot: OmniRobot, params: PhysicsParams, num_envs: int) -> None:
        self.num_envs = check_num_envs(num_envs)
        self.robot = robot
        self.params = params
        self._sims = [OmniPhysics(robot, params) for _ in range(self.num_envs)]

    def reset(
        self,
        indices: ArrayLike,
        poses: ArrayLike,
        twist_body: ArrayLike | None = None,
        wheel_speeds: ArrayLike | None = None,
    ) -> None:
        """Place robots ``indices`` at ``poses`` (k×3), at rest unless twists are given."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        p = np.asarray(poses, dtype=np.float64).reshape(len(idx), 3)
        tw = np.zeros((len(idx), 3)) if twist_body is None else np.asarray(twist_body, float)
        for j, i in enumerate(idx.tolist()):
            q = None if wheel_speeds is None else np.asarray(wheel_speeds, float)[j]
            self._sims[i].reset(p[j], tw[j], q)

    def step(self, wheel_cmd: ArrayLike) -> None:
        """Advance every robot one control period with commands ``wheel_cmd`` (N×n)."""
        cmd = _check_commands(wheel_cmd, self.num_envs, self.robot.n_wheels)
        for sim, row in zip(self._sims, cmd, strict=True):
            sim.step(row)

    @property
    def poses(self) -> FloatArray:
        """``(x, y, φ)`` of every robot, (N, 3)."""
        return np.array([s.pose for s in self._sims])

    @property
    def velocity_world(self) -> FloatArray:
        """World-frame linear velocities, (N, 2)."""
        return np.array([s.velocity_world for s in self._sims])

    @property
    def angular_velocity(self) -> FloatArray:
        """Angular velocities, (N,)."""
        return np.array([s.angular_velocity for s in self._sims])

    @property
    def twist_body(self) -> FloatArray:
        """Body twists ``(ᴮv_x, ᴮv_y, ω)``, (N, 3)."""
        return np.array([s.twist_body for s in self._sims])

    @property
    def wheel_speeds(self) -> FloatArray:
        """Measured wheel speeds, (N, n)."""
        return np.array([s.wheel_speeds for s in self._sims])

    @property
    def integral_torques_nm(self) -> FloatArray:
        """PI integrator states, (N, n)."""
        return np.array([s.integral_torques_nm for s in self._sims])

    @property
    def last_applied_cmd(self) -> FloatArray:
        """Last commands after the actuator clip, (N, n)."""
        return np.array([s.last_applied_cmd for s in self._sims])

    @property
    def last_clipped(self) -> BoolArray:
        """Whether each robot's actuator clipped in the last step, (N,)."""
        return np.array([s.last_clipped for s in self._sims], dtype=bool)

    @property
    def wall_contact(self) -> BoolArray:
        """Whether each chassis touched a wall in the last step, (N,)."""
        return np.array([s.wall_contact for s in self._sims], dtype=bool)

    def single(self, index: int) -> OmniPhysics:
        """The simulation of robot ``index``."""
        return self._sims[index]


class BatchOmniPhysics:
    """``N`` omni robots stepped together on numpy arrays, bit-identical to :class:`OmniPhysics`.

    The state of all robots is held in arrays with the robots on the last axis: pose and world
    velocity ``(3, N)``, wheel speeds, PI integrators and applied commands ``(n, N)``, and the
    per-robot flags. :meth:`step` runs the substep sequence of the :mod:`omni_gym.sim.physics`
    docstring on whole arrays:

    * Steps 1-4 (body frame, roller damping, motor predictor, contact speeds) for every robot,
      each formula with the IEEE operations of ``OmniPhysics._run_period_3`` in the same order
      (a dot product is ``a₀r₀ + a₁r₁ + a₂r₂`` left to right, never a BLAS matmul, which may
      fuse or reorder).
    * Steps 5-6a as vectorized active-set rounds. A round is one iteration of the single
      physics' ``_active_set`` for every unresolved robot at once: the pattern code
      ``Σ|s_i| 3^i`` of each robot gathers its inverse ``A_P⁻¹`` by fancy indexing, the wheel
      states are corrected with masks. The first round is, per robot, exactly what the single
      physics does first: the unconstrained solve of step 5 with ``K⁻¹`` when every wheel was
      rolling with a linear motor (then without any gather when that holds for all robots),
      the inline 6a solve with the previous pattern otherwise. Robots whose pattern is
      consistent leave the rounds; the rest continue (on all robots while most are
      unresolved, re-solving a resolved robot giving the same bits, then on compacted arrays)
      for up to ``2n + 2`` rounds. The rare robot still unresolved then is solved by the
      single physics' own scalar code (``_active_set_3`` / ``_active_set`` and the
      Gauss-Seidel ``_friction_solve`` of step 6b on a helper :class:`OmniPhysics`),
      restarted from the pattern the single physics would start from, so even that path is
      identical. Robots with more than
      :data:`~omni_gym.sim.physics.MAX_ACTIVE_SET_WHEELS` wheels take the scalar step 6b whenever
      step 5 is not within the limits, as the single physics does.
    * Steps 7-8 and the force of step 9 for every robot; then the pose update.

    Walls (step 9): the period's contact-free test of ``OmniPhysics.step`` is evaluated per
    robot. A free robot integrates in numpy with the float operations of pymunk's integrator for
    a free body (``x += v h``, then ``v += (0 + F/m) h``), exactly as the single fast path. A
    robot that may reach a wall is stepped through its own pymunk space, built by the single
    physics' ``_build_space`` (walls around the origin), created lazily after a reset, kept with
    its contact cache from period to period and synchronised from the arrays only when the
    previous period ran without pymunk, the same rules as ``OmniPhysics.reset`` /
    ``_sync_body``. Only the force write, ``space.step`` and the read-back are per robot.

    Why per-robot spaces and not one shared space with ``N`` bodies: bit-exactness against the
    single env. A shared space would differ in pymunk's broad phase, arbiter order and solver
    iteration over all contacts, and a free body's numbers would then come from a different
    code path; with per-robot spaces a robot near a wall sees precisely the calls the single
    physics makes, and a free robot (nearly all of them) needs no pymunk at all, because its
    integration is reproduced operation for operation.

    Compiled kernel (three wheels, numba available, ``compiled_kernel=True``, the default): the
    contact-free robots' periods run in one call of :func:`omni_gym.sim.kernel.step3_batch`,
    the single physics' compiled kernel in a loop over those robots, so they are bit-identical
    to the single env by construction; the robots that may reach a wall are stepped one by one
    by the single physics' own code on their pymunk spaces. ``vectorize_from`` is not used then.
    The numpy kernel described above is the fallback without numba and for other wheel counts.

    Small batches: below ``vectorize_from`` robots numpy's fixed cost per call outweighs the
    arithmetic, so :meth:`step` then runs each robot's whole ``OmniPhysics.step`` (actuator
    clip, contact-free test, period) on a helper :class:`OmniPhysics` (its state loaded from
    and stored back to the arrays, its pymunk space the robot's), which is exact by
    construction.

    Cost: the kernel is bound by numpy's per-call overhead (about 0.5-1 µs a call at a few
    hundred robots, ~100 calls a substep), so every array operation writes into a preallocated
    buffer, combines operands of the same shape and memory order (broadcasting, mixed orders
    and short inner loops cost more than the arithmetic) and avoids ``where=`` arguments and
    bool-to-float casts where an exact arithmetic form exists (each such rewrite is justified
    where it is made).

    Args:
        robot: Wheel geometry and actuator limit, shared by every robot.
        params: Physical parameters, shared by every robot.
        num_envs: Number of robots ``N``.
        vectorize_from: Use the vectorized numpy kernel from this many robots on (``None``:
            the module's :data:`VECTORIZE_FROM` at construction); 1 always vectorizes. Without
            effect while the compiled kernel runs.
        compiled_kernel: Use the compiled kernel where available (see above); ``False`` runs
            the numpy kernel (or the small-batch loop).

    Raises:
        ValueError: On a bad ``num_envs`` or the robot/params errors of :class:`OmniPhysics`.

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
        vectorize_from: int | None = None,
        compiled_kernel: bool = True,
    ) -> None:
        self.num_envs = nenv = check_num_envs(num_envs)
        #: Fewer robots than this are stepped one by one with the single physics' code.
        self.vectorize_from = VECTORIZE_FROM if vectorize_from is None else int(vectorize_from)
        self._loop_sims: list[OmniPhysics] = []
        # Validates; constants, scalar solvers, spaces; steps the walled robots of the
        # compiled path.
        helper = OmniPhysics(robot, params, compiled_kernel=compiled_kernel)
        self._compiled_kernel = bool(compiled_kernel)
        self._jit = helper._jit
        self.robot = robot
        self.params = params
        self._helper = helper
        c = helper.constants
        self._c = c
        n = self._n = c.n_wheels
        col = np.ascontiguousarray
        # Constants as (n, 1) / (3, 1) columns that broadcast against (N,) rows.
        self._dx = col(c.directions[:, 0:1])
        self._dy = col(c.directions[:, 1:2])
        self._kcols = [col(c.effective_mass_inverse[:, j : j + 1]) for j in range(n)]
        self._rcols = [col(c.twist_response[:, j : j + 1]) for j in range(n)]
        self._wcols = [col(c.chassis_response[:, j : j + 1]) for j in range(n)]
        dm = c.damping_matrix
        self._pow3 = (3 ** np.arange(n, dtype=np.int64)).reshape(n, 1)
        self._ops: FloatArray | None = None
        self._ops_first: FloatArray | None = None
        if c.active_set_inverse is not None:
            # ops[j, i, P] = (A_P⁻¹)_ij: gathering ops[:, :, codes] gives column j as (n, S).
            ops = col(np.transpose(np.asarray(c.active_set_inverse), (2, 1, 0)))
            first = ops.copy()
            # The first round of a robot whose wheels all rolled linearly is step 5 with K⁻¹.
            first[:, :, 0] = c.effective_mass_inverse.T
            self._ops, self._ops_first = ops, first
        self._dxs = _floats(c.directions[:, 0])
        self._dys = _floats(c.directions[:, 1])
        self._resp = tuple(_floats(row) for row in c.twist_response)
        self._kinv = tuple(_floats(row) for row in c.effective_mass_inverse)
        self._wmat = tuple(_floats(row) for row in c.chassis_response)
        self._max_rounds = 2 * n + 2
        self._pow3f = 3.0 ** np.arange(n)
        self._dq = c.drive_gain_rad_s_per_nm * c.torque_limit_nm
        self._dcols = (col(dm[:, 0:1]), col(dm[:, 1:2]))
        # Rounds after the first may run on all robots (re-solving resolved ones, which gives
        # the same bits) only if K⁻¹ and the all-rolling pattern's inverse are the same bits.
        self._full_rounds = self._ops is not None and bool(
            np.array_equal(
                c.effective_mass_inverse.view(np.int64),
                np.asarray(c.active_set_inverse)[0].view(np.int64),
            )
        )
        mh, ih = c.mass_kg / c.substep_s, c.moment_kg_m2 / c.substep_s
        self._force_gain = np.array([[mh], [mh], [ih]])
        self._inv_mass = np.array([[1.0 / c.mass_kg], [1.0 / c.mass_kg], [1.0 / c.moment_kg_m2]])
        # pymunk adds ``0.0 + F/m`` for the linear velocity and ``τ/I`` directly; ``-0.0 + x``
        # is ``x`` for every x (also -0.0), so one (3, N) expression reproduces both.
        self._zero_shift = np.array([[0.0], [0.0], [-0.0]])
        self._free_limit = params.arena_half_size_m - params.chassis_radius_m
        self._contact_limit = self._free_limit - CONTACT_TOLERANCE_M
        self._accel_bound = params.friction_coefficient * params.gravity_m_s2
        self._jit_limits = self._kernel_limits()
        self._pymunk_substep = _pymunk_substep_fast if _FAST_IO else _pymunk_substep_public
        # The state: rows are components, columns robots.
        self._pos = np.zeros((3, nenv))
        self._vel = np.zeros((3, nenv))
        # Per-substep inputs of the traction solve, stacked so that one take() compacts them:
        # contact speeds, wheel speeds (the state q̇), motor drives, predictors, wheel states.
        self._work = np.zeros((5, n, nenv))
        self._round_consts = (
            c.wheel_radius_m,
            c.wheel_compliance_linear,
            c.wheel_compliance_saturated,
            c.speed_loop_kp,
            c.torque_limit_nm,
            c.impulse_limit_n_s,
            self._dq,
        )
        self._outs = (np.zeros((4, n, nenv)), np.zeros((4, n, nenv)))
        self._rot = np.empty((2, nenv))
        self._twist = np.empty((3, nenv))
        self._bufs: dict[str, Any] = {name: np.empty(nenv) for name in ("bw",)}
        for name in ("err", "inc", "w1", "w2", "w3", "w4", "w5"):
            self._bufs[name] = np.empty((n, nenv))
        for name in ("b1", "wb1", "wb2", "wb3", "wb4", "wb5"):
            self._bufs[name] = np.empty((n, nenv), dtype=bool)
        self._bufs["tmp3"] = np.empty((3, nenv))
        self._bufs["gbuf"] = np.empty((2, n, nenv))
        self._bufs["rbuf"] = np.empty((n, 3, nenv))
        self._bufs["nn"] = np.empty((n, n, nenv))
        self._bufs["p1"] = np.empty((2, nenv))
        self._bufs["p2"] = np.empty((2, nenv))
        self._bufs["r34"] = np.empty((2, nenv))
        self._bufs["zf"] = np.empty((n, nenv))

        def repeat_t(mat: FloatArray) -> FloatArray:
            # (rows, cols) -> (cols, rows, N) with [j, i, k] = mat[i, j], as _dot_rows takes it.
            return np.ascontiguousarray(np.repeat(np.asarray(mat).T[:, :, None], nenv, axis=2))

        self._kinv_full = repeat_t(c.effective_mass_inverse)
        self._wmat_t = repeat_t(c.chassis_response)
        # (D₀₀, D₁₁) and (D₀₁, D₁₀) per robot, for step 2 on (2, N) rows.
        self._damp_diag = np.repeat(np.array([[dm[0, 0]], [dm[1, 1]]]), nenv, axis=1)
        self._damp_off = np.repeat(np.array([[dm[0, 1]], [dm[1, 0]]]), nenv, axis=1)
        self._resp_full = repeat_t(c.twist_response)  # (n, 3, N)
        self._gdirs = np.ascontiguousarray(
            np.repeat(np.asarray(c.directions).T[:, :, None], nenv, axis=2)
        )  # (2, n, N): d_x,i and d_y,i
        # Same-shape constants (broadcasting a column costs more than the arithmetic).
        self._force_gain = np.repeat(self._force_gain, nenv, axis=1)
        self._inv_mass = np.repeat(self._inv_mass, nenv, axis=1)
        self._zero_shift = np.repeat(self._zero_shift, nenv, axis=1)
        self._yi = np.zeros((n, nenv))
        self._u = np.zeros((n, nenv))
        self._clipped = np.zeros(nenv, dtype=bool)
        self._contact = np.zeros(nenv, dtype=bool)
        self._steps = np.zeros(nenv, dtype=np.int64)
        self._spaces: list[tuple[pymunk.Space, pymunk.Body] | None] = [None] * nenv
        self._dirty = np.ones(nenv, dtype=bool)
        self._zero_q = self._rolling_speeds((0.0, 0.0, 0.0))
        #: Counts of the last :meth:`step` (the numpy kernel only; zero for small batches and,
        #: but for ``substeps``, with the compiled kernel):
        #: robot-substeps, active-set rounds solved (robot-rounds), robot-substeps that needed
        #: more than one round, and those that needed the scalar solve (benchmark diagnostics).
        self.stats = {"substeps": 0, "rounds": 0, "multi_round": 0, "scalar": 0}

    @property
    def _q(self) -> FloatArray:
        """The wheel speeds, row 1 of the solve inputs (not a stored view: pickling keeps it)."""
        q: FloatArray = self._work[1]
        return q

    # --- reset ------------------------------------------------------------------------------

    def _rolling_speeds(self, twist: Sequence[float]) -> list[float]:
        """``IK @ twist`` as ``OmniPhysics.reset`` computes it."""
        return [float(v) for v in self.robot.IK @ np.asarray(twist)]

    def reset(
        self,
        indices: ArrayLike,
        poses: ArrayLike,
        twist_body: ArrayLike | None = None,
        wheel_speeds: ArrayLike | None = None,
    ) -> None:
        """Place robots ``indices`` as :meth:`OmniPhysics.reset` places one robot.

        Clears the motor loops, flags and step counts of those robots and drops their pymunk
        spaces (a fresh one is built when a robot next comes near a wall, so no contact
        history survives, as with the single physics' reset).

        Args:
            indices: The robots to reset, ``k`` integers in ``[0, N)`` (a repeated index takes
                its last row).
            poses: ``(k, 3)`` poses ``(x, y, φ)``; every chassis must lie inside the arena.
            twist_body: ``(k, 3)`` initial body twists; default at rest.
            wheel_speeds: ``(k, n)`` initial wheel speeds; default the rolling speeds of the
                twists (``IK @ twist``).

        Raises:
            ValueError: On bad indices, shapes or values, naming the env; nothing is reset then.
        """
        idx = _check_indices(indices, self.num_envs)
        k, n = len(idx), self._n

        p = _float_rows(poses, k, 3, "poses")
        tw = None if twist_body is None else _float_rows(twist_body, k, 3, "twist_body")
        qs = None if wheel_speeds is None else _float_rows(wheel_speeds, k, n, "wheel_speeds")
        lim = self._free_limit
        new = []
        for j, i in enumerate(idx.tolist()):
            try:
                x, y, a = finite_vector(p[j], 3, "pose")
                twist = [0.0, 0.0, 0.0] if tw is None else finite_vector(tw[j], 3, "twist_body")
                if qs is not None:
                    q = finite_vector(qs[j], n, "wheel_speeds")
                elif tw is None:
                    q = self._zero_q
                else:
                    q = self._rolling_speeds(twist)
                if abs(x) > lim or abs(y) > lim:
                    raise ValueError(
                        f"pose {(x, y)} puts the chassis (radius {self.params.chassis_radius_m} "
                        f"m) into a wall; |x| and |y| must be at most {lim} m"
                    )
            except ValueError as exc:
                raise ValueError(f"env {i}: {exc}") from exc
            ca, sa = math.cos(a), math.sin(a)
            vel = (ca * twist[0] - sa * twist[1], sa * twist[0] + ca * twist[1], twist[2])
            new.append((i, (x, y, a), vel, q))
        for i, pose, vel, q in new:
            self._pos[:, i] = pose
            self._vel[:, i] = vel
            self._q[:, i] = q
            self._spaces[i] = None
        self._yi[:, idx] = 0.0
        self._u[:, idx] = 0.0
        self._clipped[idx] = False
        self._contact[idx] = False
        self._steps[idx] = 0
        self._dirty[idx] = True

    # --- step -------------------------------------------------------------------------------

    def step(self, wheel_cmd: ArrayLike) -> None:
        """Advance every robot one control period (steps 1-9 of :mod:`omni_gym.sim.physics`).

        Args:
            wheel_cmd: ``(N, n)`` commanded wheel speeds (rad/s); the actuator clips each to
                ``±q̇_max``.

        Raises:
            ValueError: On a wrong shape, or NaN/inf in the command of some env (named); the
                state is then unchanged.
        """
        if self._jit is not None:
            self._step_compiled(_check_commands(wheel_cmd, self.num_envs, self._n))
            return
        if self.num_envs < self.vectorize_from:
            self._step_looped(_check_commands(wheel_cmd, self.num_envs, self._n))
            return
        # (n, N) rows, contiguous: mixed memory orders would make numpy's inner loops n long.
        cmd = np.ascontiguousarray(_check_commands(wheel_cmd, self.num_envs, self._n).T)
        lim = self._c.wheel_speed_limit_rad_s
        # The actuator clip, lim if v > lim else (-lim if v < -lim else v), as min/max.
        u = np.minimum(np.maximum(cmd, -lim), lim)
        self._clipped = np.logical_or.reduce(u != cmd, axis=0)
        self._u = u
        # The contact-free test of OmniPhysics.step, same operations per robot.
        period = self.params.control_period_s
        vel, pos = self._vel, self._pos
        reach = (np.abs(vel[0]) + np.abs(vel[1]) + self._accel_bound * period) * period
        near = np.maximum(np.abs(pos[0]), np.abs(pos[1])) + reach + CONTACT_MARGIN_M
        use_pymunk = near >= self._free_limit
        walled = np.flatnonzero(use_pymunk)
        for i in walled.tolist():
            self._sync_body(i)
        self._contact = np.zeros(self.num_envs, dtype=bool)
        self._run_period(walled)
        self._dirty = ~use_pymunk
        self._steps += 1

    def _kernel_limits(self) -> FloatArray:
        """``(q̇_max, T, μ g, contact margin, free limit)`` for the compiled kernel."""
        return np.array(
            [
                self.robot.wheel_speed_limit_rad_s,
                self.params.control_period_s,
                self._accel_bound,
                CONTACT_MARGIN_M,
                self._free_limit,
            ]
        )

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        # Pickles from before the compiled kernel lack these.
        self._compiled_kernel = state.get("_compiled_kernel", self._helper._compiled)
        self._jit_limits = self._kernel_limits()
        # Whether to run compiled is this process's choice (OMNI_GYM_JIT, numba installed); the
        # unpickled helper has made it.
        self._jit = self._helper._jit

    def _step_compiled(self, cmd: FloatArray) -> None:
        """:meth:`step` with the compiled kernel (three wheels, numba available).

        The actuator clip and the contact-free test as in :meth:`step`; the free robots' periods
        in one compiled call, the others one by one on their pymunk spaces by the single
        physics' code (:meth:`_step_walled`).

        Args:
            cmd: The validated ``(N, n)`` commands.
        """
        nenv = self.num_envs
        u = np.empty((self._n, nenv))
        clipped = np.empty(nenv, dtype=bool)
        use_pymunk = np.empty(nenv, dtype=bool)
        cmd = np.ascontiguousarray(cmd, dtype=np.float64)
        substeps = self.params.substeps
        pos, vel, q, yi, limits = self._pos, self._vel, self._q, self._yi, self._jit_limits
        physics_jit.step3_batch(
            self._jit, cmd, limits, pos, vel, q, yi, u, clipped, use_pymunk, substeps
        )
        self._u, self._clipped = u, clipped
        self._contact = np.zeros(nenv, dtype=bool)
        walled = np.flatnonzero(use_pymunk)
        if walled.size:
            self._step_walled(walled, cmd)
        self._dirty = ~use_pymunk
        self._steps += 1
        for key in self.stats:
            self.stats[key] = 0
        self.stats["substeps"] = substeps * nenv

    def _step_walled(self, walled: IntArray, cmd: FloatArray) -> None:
        """Robots ``walled`` one by one through ``OmniPhysics.step`` on their pymunk spaces.

        Each robot's state is loaded into the helper :class:`OmniPhysics`, whose ``step`` makes
        the same clip and contact-free test (so it steps pymunk, as the single env does), and is
        read back.

        Args:
            walled: The robots that may reach a wall in this period.
            cmd: The validated ``(N, n)`` commands.
        """
        sim = self._helper
        pos, vel, q, yi = self._pos, self._vel, self._q, self._yi
        for i in walled.tolist():
            self._sync_body(i)
            entry = self._spaces[i]
            assert entry is not None
            sim._space, sim._body = entry
            sim._body_dirty = False
            sim._x, sim._y, sim._a = pos[:, i].tolist()
            sim._vx, sim._vy, sim._w = vel[:, i].tolist()
            sim._q, sim._yi = q[:, i].tolist(), yi[:, i].tolist()
            sim.step(cmd[i])
            pos[:, i] = sim.pose
            vel[:, i] = (sim._vx, sim._vy, sim._w)
            q[:, i] = sim._q
            yi[:, i] = sim._yi
            self._contact[i] = sim._contact

    def _step_looped(self, cmd: FloatArray) -> None:
        """:meth:`step` robot by robot with the single physics' own code (small ``N``).

        Below :attr:`vectorize_from` robots numpy's per-call cost exceeds the arithmetic, so
        each robot's state is loaded into a helper :class:`OmniPhysics`, whose ``step`` clips
        the command, makes the contact-free test and runs the period; a robot that may reach
        a wall first gets its own pymunk space (built and synchronised by :meth:`_sync_body`
        exactly when the vectorized :meth:`step` does, the test being the same operations on
        the same floats). The state is read back into the arrays.

        Args:
            cmd: The validated ``(N, n)`` commands.
        """
        sims = self._loop_sims
        if not sims:
            sims.extend(
                OmniPhysics(self.robot, self.params, compiled_kernel=self._compiled_kernel)
                for _ in range(self.num_envs)
            )
        pos, vel = self._pos.T.tolist(), self._vel.T.tolist()
        qs, ys = self._q.T.tolist(), self._yi.T.tolist()
        period = self.params.control_period_s
        drift = self._accel_bound * period
        free = self._free_limit
        spaces, dirty = self._spaces, self._dirty
        for i, (sim, row) in enumerate(zip(sims, cmd, strict=True)):
            x, y, a = pos[i]
            vx, vy, w = vel[i]
            # OmniPhysics.step's contact-free test, to give the robot its space in time.
            if max(abs(x), abs(y)) + (abs(vx) + abs(vy) + drift) * period + CONTACT_MARGIN_M >= (
                free
            ):
                self._sync_body(i)
            entry = spaces[i]
            if entry is not None:
                sim._space, sim._body = entry
                sim._body_dirty = bool(dirty[i])
            sim._x, sim._y, sim._a = x, y, a
            sim._vx, sim._vy, sim._w = vx, vy, w
            sim._q, sim._yi = qs[i], ys[i]
            sim.step(row)
            dirty[i] = sim._body_dirty
        self._pos[...] = np.array([s.pose for s in sims]).T
        self._vel[...] = np.array([(s._vx, s._vy, s._w) for s in sims]).T
        self._q[...] = np.array([s._q for s in sims]).T
        self._yi[...] = np.array([s._yi for s in sims]).T
        self._u = np.array([s._u for s in sims], dtype=np.float64).T.copy()
        self._clipped = np.array([s._clipped for s in sims], dtype=bool)
        self._contact = np.array([s._contact for s in sims], dtype=bool)
        self._steps += 1
        for key in self.stats:
            self.stats[key] = 0

    def _sync_body(self, i: int) -> None:
        """``OmniPhysics._sync_body`` for robot ``i``, building its space first if needed."""
        entry = self._spaces[i]
        if entry is None:
            entry = self._spaces[i] = self._helper._build_space()
            self._dirty[i] = True
        if self._dirty[i]:
            body = entry[1]
            x, y, a = self._pos[:, i].tolist()
            vx, vy, w = self._vel[:, i].tolist()
            body.position = (x, y)
            body.angle = a
            body.velocity = (vx, vy)
            body.angular_velocity = w
            self._dirty[i] = False

    def _run_period(self, walled: IntArray) -> None:
        """The ``S`` substeps of one control period for every robot (module steps 1-9).

        Every array operation writes into a preallocated buffer and combines operands of the
        same shape (numpy's broadcasting and allocation cost more than the arithmetic at these
        sizes); each line keeps the IEEE operations of ``OmniPhysics._run_period_3``.
        """
        c = self._c
        n = self._n
        dt = c.substep_s
        b = c.wheel_distance_m
        dtj, ib = c.drive_gain_rad_s_per_nm, 1.0 / c.beta
        kp, kidt, tmax = c.speed_loop_kp, c.integral_gain_nm_per_rad_s, c.torque_limit_nm
        gdirs, resp = self._gdirs, self._resp_full
        gbuf, rbuf = self._bufs["gbuf"], self._bufs["rbuf"]
        mul, add, sub, cnz = np.multiply, np.add, np.subtract, _count_nonzero
        u, pos, vel, yi = self._u, self._pos, self._vel, self._yi
        work = self._work
        cc, q, m, t, s = work[0], work[1], work[2], work[3], work[4]
        s.fill(0.0)  # wheel states (step 6), carried from substep to substep within the period
        outs = self._outs
        outs[1][0].fill(0.0)  # the impulses before the first substep (Gauss-Seidel warm start)
        kpu = kp * u
        bufs = self._bufs
        bw, err, inc, b1 = bufs["bw"], bufs["err"], bufs["inc"], bufs["b1"]
        tmp3 = bufs["tmp3"]
        fgain, inv_mass, zshift = self._force_gain, self._inv_mass, self._zero_shift
        ca, sa = self._rot[0], self._rot[1]
        twist = self._twist
        bx, by = twist[0], twist[1]
        w = vel[2]
        walled_list = walled.tolist()
        spaces = self._spaces
        substep = self._pymunk_substep
        climit = self._contact_limit
        stats = self.stats
        for key in stats:
            stats[key] = 0
        # Same-shape operands (broadcasting costs more than the arithmetic): rot = (cos φ, sin φ)
        # against (v_x, v_y) and its reverse (v_y, v_x), the damping matrix by diagonals.
        rot, p1, p2, r34 = self._rot, bufs["p1"], bufs["p2"], bufs["r34"]
        vxy, vyx, r43 = vel[:2], vel[1::-1], r34[::-1]
        twist_xy, twist_yx = twist[:2], twist[1::-1]
        d_diag, d_off = self._damp_diag, self._damp_off
        lam_b = [o[0][:, None, :] for o in outs]
        phi = pos[2]
        zf = bufs["zf"]
        for k in range(self.params.substeps):
            out, prev = outs[k % 2], outs[(k + 1) % 2]
            # 1-2: body frame, implicit roller damping; twist = (ᴮv_x, ᴮv_y, ω).
            np.cos(phi, out=ca)
            np.sin(phi, out=sa)
            mul(rot, vxy, out=p1)  # (cos φ v_x, sin φ v_y)
            mul(rot, vyx, out=p2)  # (cos φ v_y, sin φ v_x)
            add(p1[0], p1[1], out=r34[0])  # r₀ = cos φ v_x + sin φ v_y
            sub(p2[0], p2[1], out=r34[1])  # r₁ = cos φ v_y − sin φ v_x
            mul(r34, d_diag, out=p1)  # (D₀₀ r₀, D₁₁ r₁)
            mul(r43, d_off, out=p2)  # (D₀₁ r₁, D₁₀ r₀)
            add(p1, p2, out=twist_xy)  # ᴮv = (D₀₀ r₀ + D₀₁ r₁, D₁₁ r₁ + D₁₀ r₀)
            np.copyto(twist[2], w)
            # 3-4: motor drive, implicit predictor, contact speed.
            mul(w, b, out=bw)
            gprod = mul(gdirs, twist[:2, None, :], out=gbuf)  # (d_x,i ᴮv_x, d_y,i ᴮv_y)
            add(gprod[0], gprod[1], out=cc)
            sub(cc, bw, out=cc)
            add(kpu, yi, out=m)
            mul(m, dtj, out=t)
            add(t, q, out=t)
            mul(t, ib, out=t)
            # 5-6: impulses within the torque and friction limits.
            self._solve(out, prev[0], twist)
            qn, sat = out[1], out[2]
            # 7: apply the impulses, (ᴮv, ω) += M⁻¹ Gᵀ λ (each sum left to right).
            terms = mul(resp, lam_b[k % 2], out=rbuf)  # terms[j] = column j · λ_j
            dv = add(terms[0], terms[1], out=tmp3)
            for j in range(2, n):
                add(dv, terms[j], out=dv)
            add(twist, dv, out=twist)
            # 8: PI integrator, conditional (a saturated motor does not wind up), clamped.
            sub(u, qn, out=err)
            mul(err, kidt, out=inc)
            if cnz(sat):
                # The motor winds up unless saturated in the error's direction, i.e. unless
                # sat = 2·[err > 0] − 1 (never for sat = 0). A skipped increment becomes ±0,
                # and y + ±0 = y since y is never −0.0 (it starts at +0.0, and a sum or the
                # clamp gives −0.0 only from −0.0).
                z = np.greater(err, 0.0, out=zf)
                add(z, z, out=z)
                sub(z, 1.0, out=z)
                mul(inc, np.not_equal(sat, z, out=b1), out=inc)
            add(yi, inc, out=yi)
            np.minimum(yi, tmax, out=yi)
            np.maximum(yi, -tmax, out=yi)
            np.copyto(q, qn)
            np.copyto(s, out[3])
            # 9: the velocity change as a world-frame force and torque; pose and contacts.
            mul(rot, twist_xy, out=p1)  # (cos φ ᴮv_x, sin φ ᴮv_y)
            mul(rot, twist_yx, out=p2)  # (cos φ ᴮv_y, sin φ ᴮv_x)
            sub(p1[0], p1[1], out=bx)  # cos φ ᴮv_x − sin φ ᴮv_y
            add(p2[1], p2[0], out=by)  # sin φ ᴮv_x + cos φ ᴮv_y
            sub(twist, vel, out=twist)
            mul(twist, fgain, out=twist)  # the force (F_x, F_y, τ)
            forces = twist[:, walled].T.tolist() if walled_list else []
            mul(vel, dt, out=tmp3)
            add(pos, tmp3, out=pos)
            mul(twist, inv_mass, out=twist)
            add(twist, zshift, out=twist)
            mul(twist, dt, out=twist)
            add(vel, twist, out=vel)
            if walled_list:
                states = []
                for i, (fx, fy, tq) in zip(walled_list, forces, strict=True):
                    entry = spaces[i]
                    assert entry is not None
                    states.append(substep(entry[0], entry[1], fx, fy, tq, dt))
                res = np.array(states).T
                pos[:, walled] = res[0:3]
                vel[:, walled] = res[3:6]
                hit = (np.abs(res[0]) > climit) | (np.abs(res[1]) > climit)
                self._contact[walled] |= hit
        stats["substeps"] = self.params.substeps * self.num_envs

    def _solve(self, out: FloatArray, lam_prev: FloatArray, twist: FloatArray) -> None:
        """Steps 5-6 for every robot, from ``self._work``: ``out = (λ, q̇⁺, motor sign, state)``.

        Round 1 for all robots, further active-set rounds while patterns change (on all robots
        while most are unresolved, then on the compacted unresolved ones), and the single
        physics' scalar solve for what is left (see the class docstring).

        Args:
            out: ``(4, n, N)`` destination.
            lam_prev: The previous substep's impulses (n, N), the Gauss-Seidel warm start where
                the single physics has no fresher one.
            twist: ``(ᴮv_x, ᴮv_y, ω)`` after damping, before traction (3, N).
        """
        c = self._c
        n, nenv = self._n, self.num_envs
        rho, cw, kp = c.wheel_radius_m, c.wheel_compliance_linear, c.speed_loop_kp
        tmax, lmax = c.torque_limit_nm, c.impulse_limit_n_s
        mul, sub, cnz = np.multiply, np.subtract, _count_nonzero
        work = self._work
        cc, m, t, s = work[0], work[2], work[3], work[4]
        stats = self.stats
        bufs = self._bufs
        nz = cnz(s)
        if nz == 0 or self._ops_first is None:
            # Step 5: K⁻¹ s for everyone, no gather.
            r, tau, over = bufs["w1"], bufs["w2"], bufs["wb1"]
            above, below = bufs["wb2"], bufs["wb3"]
            mul(t, rho, out=r)
            sub(r, cc, out=r)
            lam = out[0]
            _dot_rows(self._kinv_full, r, lam, bufs["nn"])
            lin = out[1]
            mul(lam, cw, out=lin)
            sub(t, lin, out=lin)
            mul(lin, kp, out=tau)
            sub(m, tau, out=tau)
            np.abs(lam, out=r)
            np.greater(r, lmax, out=over)
            np.greater(tau, tmax, out=above)
            np.less(tau, -tmax, out=below)
            out[2].fill(0.0)
            bad = cnz(above) + cnz(below) + cnz(over)
            if nz == 0 and bad == 0:
                out[3].fill(0.0)
                stats["rounds"] += nenv
                return
            # The first pattern (physics._first_state): saturate, else slide, else roll.
            gt = np.subtract(above, below, dtype=np.float64)
            out[3] = np.where(over & (gt == 0.0), np.copysign(2.0, lam), gt)
            pending = np.logical_or.reduce(out[3] != 0.0, axis=0)
            if nz:  # more wheels than the active-set solve supports: robots with a state
                pending |= np.logical_or.reduce(s != 0.0, axis=0)
        else:
            pending = self._round(work, self._ops_first, out, bufs)
        stats["rounds"] += nenv
        npend = cnz(pending)
        if npend == 0:
            return
        # For the scalar fallback (rare): the pattern the single physics' _active_set starts
        # from and the Gauss-Seidel warm start (see _scalar_solve). Views while only compacted
        # rounds run (they leave s and the unresolved robots' columns of out alone), copied
        # before a round on all robots overwrites them.
        first = (s, out[0], out[3])
        scalar: list[IntArray] = []
        ops = self._ops
        if ops is not None:
            stats["multi_round"] += npend
            last = self._max_rounds + 1
            idx: IntArray | None = None
            sub_in: FloatArray | None = None
            extra: BoolArray | None = None
            for rnd in range(2, last + 1):
                if idx is None and (npend * 2 < nenv or not self._full_rounds):
                    idx = pending.nonzero()[0]
                    sub_in = work.take(idx, axis=2)
                    sub_in[4] = out[3].take(idx, axis=1)
                if idx is None:
                    if rnd == last:
                        # Only robots whose round 1 was the unconstrained solve get this one.
                        extra = ~np.logical_or.reduce(first[0] != 0.0, axis=0)
                        scalar.append((pending & ~extra).nonzero()[0])
                    if first[0] is s:
                        first = (s.copy(), out[0].copy(), out[3].copy())
                    np.copyto(s, out[3])  # resolved robots keep their (consistent) pattern
                    pending = self._round(work, ops, out, bufs)
                    if extra is not None:
                        pending &= extra
                    npend = cnz(pending)
                    stats["rounds"] += nenv
                    if npend == 0:
                        break
                    continue
                assert sub_in is not None
                if rnd == last:
                    extra = ~np.logical_or.reduce(first[0][:, idx] != 0.0, axis=0)
                    scalar.append(idx[~extra])
                    keep = extra.nonzero()[0]
                    idx, sub_in = idx[keep], sub_in.take(keep, axis=2)
                    if idx.size == 0:
                        break
                sub_out = np.empty((4, n, idx.size))
                stats["rounds"] += int(idx.size)
                sub_pending = self._round(sub_in, ops, sub_out, {})
                if not cnz(sub_pending):
                    out[:, :, idx] = sub_out
                    idx = idx[:0]
                    break
                done = ~sub_pending
                out[:, :, idx[done]] = sub_out[:, :, done]
                keep = sub_pending.nonzero()[0]
                idx = idx[keep]
                if idx.size == 0:
                    break
                sub_in = sub_in.take(keep, axis=2)
                sub_in[4] = sub_out[3].take(keep, axis=1)
            if idx is None:
                idx = pending.nonzero()[0]
            scalar.append(idx)
        else:
            scalar.append(pending.nonzero()[0])
        left = scalar[0] if len(scalar) == 1 else np.concatenate(scalar)
        if left.size:
            stats["scalar"] += int(left.size)
            self._scalar_solve(left, first, lam_prev, twist, out)

    def _round(
        self, src: FloatArray, ops: FloatArray, dst: FloatArray, bufs: dict[str, Any]
    ) -> BoolArray:
        """One active-set iteration (step 6a) for ``S`` robots, written into ``dst``.

        The operations of ``OmniPhysics._active_set`` per robot: the right-hand side per wheel
        state, ``λ = A_P⁻¹ r`` left to right, then each wheel's speed, motor sign and the state
        its result is consistent with.

        Args:
            src: ``(5, n, S)``: contact speeds, wheel speeds, motor drives, linear predictors,
                wheel states (−2…2 as floats).
            ops: ``(n, n, 3ⁿ)`` inverses, ``ops[j, i, P] = (A_P⁻¹)_ij``.
            dst: ``(4, n, S)`` destination: ``λ``, ``q̇⁺``, motor signs, corrected states.
            bufs: Preallocated ``(n, S)`` scratch arrays by name, or ``{}`` to allocate.

        Returns:
            Whether each robot's pattern changed (it is not resolved yet), (S,).
        """
        rho, cw, cs, kp, tmax, lmax, dq = self._round_consts
        mul, add, sub, cnz = np.multiply, np.add, np.subtract, _count_nonzero
        get = bufs.get
        cc, q, m, t, s = src
        sabs = np.abs(s, out=get("w1"))
        inv = ops.take(
            np.dot(self._pow3f, sabs).astype(np.intp), axis=2, out=get("inv"), mode="wrap"
        )
        motor_sat = np.equal(sabs, 1.0, out=get("wb1"))
        slide = np.equal(sabs, 2.0, out=get("wb2"))
        n_slide = cnz(slide)
        qs = mul(s, dq, out=get("w2"))
        add(qs, q, out=qs)  # q̂_i = q̇_i ± h τ_max / J_w for a saturated motor
        r = np.where(motor_sat, qs, t)
        mul(r, rho, out=r)
        sub(r, cc, out=r)
        if n_slide:
            r = np.where(slide, s * (0.5 * lmax), r)  # ±λ_max
        lam = dst[0]
        _dot_rows(inv, r, lam, get("nn"))
        lin = mul(lam, cw, out=get("w3"))
        sub(t, lin, out=lin)
        tau = mul(lin, kp, out=get("w4"))
        sub(m, tau, out=tau)
        gt = np.subtract(
            np.greater(tau, tmax, out=get("wb3")),
            np.less(tau, -tmax, out=get("wb4")),
            dtype=np.float64,
        )
        # A linear motor takes the sign of its violation; a saturated one stays if still past
        # its limit, else is released (gt·s < 0 only when it fell back inside).
        prod = mul(gt, s, out=get("w5"))
        d3 = dst[3]
        new = mul(gt, np.greater_equal(prod, 0.0, out=get("wb5")), out=d3)
        if n_slide:
            sat = np.where(slide, gt, s)
            qg = sat * dq
            qg += q
            qg -= cs * lam
            qn = np.where(sat != 0.0, qg, lin)
            wl = np.empty_like(lam)
            _dot_rows(self._wmat_t[:, :, : lam.shape[1]], lam, wl, None)
            wl += cc
            slip = rho * qn
            slip -= wl
            holds = s * slip >= 0.0  # the rim still runs ahead in the impulse's direction
            new = np.where(slide, np.where(holds, s, sat), new)
            dst[2] = sat
        else:
            sub(qs, mul(lam, cs, out=get("w1")), out=qs)
            qn = np.where(motor_sat, qs, lin)
            dst[2] = s
        dst[1] = qn
        over = np.greater(np.abs(lam, out=get("w1")), lmax, out=get("wb1"))
        if cnz(over):
            rolls = over & (new == s)
            if n_slide:
                rolls &= ~slide
            new = np.where(rolls, np.copysign(2.0, lam), new)
        if new is not d3:
            d3[...] = new
        changed: BoolArray = np.logical_or.reduce(np.not_equal(new, s, out=get("wb2")), axis=0)
        return changed

    def _scalar_solve(
        self,
        idx: IntArray,
        first: tuple[FloatArray, FloatArray, FloatArray],
        lam_prev: FloatArray,
        twist: FloatArray,
        out: FloatArray,
    ) -> None:
        """Steps 6a/6b of robots ``idx`` with the single physics' scalar code, into ``out``.

        Args:
            idx: The robots.
            first: The wheel states before round 1, round 1's impulses and its corrected states.
            lam_prev: The previous substep's impulses.
            twist: ``(ᴮv_x, ᴮv_y, ω)`` after damping, before traction.
            out: ``(4, n, N)`` destination.
        """
        helper = self._helper
        lmax = self._c.impulse_limit_n_s
        work = self._work
        s0, lam1, new1 = first
        for i in idx.tolist():
            cc, q, m, t = (row.tolist() for row in work[:4, :, i])
            before = s0[:, i].tolist()
            # _active_set starts from the previous pattern, or after the unconstrained solve
            # from its correction.
            start = before if any(before) else new1[:, i].tolist()
            st = [int(v) for v in start]
            # Gauss-Seidel warm start: round 1's impulses, or the previous substep's where the
            # single physics skips the unconstrained/inline solve (a sliding wheel; any state
            # for n != 3, whose loop version has no inline 6a).
            stale = any(abs(v) == 2.0 for v in before) if self._n == 3 else any(before)
            warm = (lam_prev if stale else lam1)[:, i].tolist()
            res: tuple[Sequence[float], ...] | None
            if self._n == 3 and self._ops is not None:
                r3 = helper._active_set_3(*cc, *q, *m, *t, *st)
                res = None if r3 is None else (r3[0:3], r3[3:6], r3[6:9], r3[9:12])
            else:
                res = helper._active_set(cc, q, m, t, st)
            if res is None:
                bx, by, w = twist[:, i].tolist()
                lam, qn, sat = helper._friction_solve(bx, by, w, q, m, warm)
                res = (lam, qn, sat, _states_after_pgs(lam, sat, lmax))
            for row, values in enumerate(res):
                out[row, :, i] = np.asarray(values, dtype=np.float64)

    # --- read-outs ----------------------------------------------------------------------------

    @property
    def poses(self) -> FloatArray:
        """``(x, y, φ)`` of every robot, (N, 3); φ unwrapped."""
        return self._pos.T.copy()

    @property
    def velocity_world(self) -> FloatArray:
        """World-frame linear velocities ``(v_x, v_y)``, (N, 2)."""
        return self._vel[:2].T.copy()

    @property
    def angular_velocity(self) -> FloatArray:
        """Angular velocities ``ω``, (N,)."""
        return np.array(self._vel[2], dtype=np.float64)

    @property
    def twist_body(self) -> FloatArray:
        """Body twists ``(ᴮv_x, ᴮv_y, ω)``, (N, 3), as :attr:`OmniPhysics.twist_body`."""
        ca, sa = np.cos(self._pos[2]), np.sin(self._pos[2])
        vx, vy, w = self._vel
        twist: FloatArray = np.stack([ca * vx + sa * vy, ca * vy - sa * vx, w], axis=1)
        return twist

    @property
    def wheel_speeds(self) -> FloatArray:
        """Measured wheel speeds ``q̇``, (N, n)."""
        return self._q.T.copy()

    @property
    def integral_torques_nm(self) -> FloatArray:
        """PI integrator states ``y``, (N, n)."""
        return self._yi.T.copy()

    @property
    def last_applied_cmd(self) -> FloatArray:
        """Last commands after the actuator clip, (N, n)."""
        return self._u.T.copy()

    @property
    def last_clipped(self) -> BoolArray:
        """Whether each robot's actuator clipped in the last step, (N,)."""
        return self._clipped.copy()

    @property
    def wall_contact(self) -> BoolArray:
        """Whether each chassis touched a wall (within 1 mm) in the last step, (N,)."""
        return self._contact.copy()

    @property
    def steps(self) -> IntArray:
        """Control periods since each robot's reset, (N,)."""
        return self._steps.copy()

    def single(self, index: int) -> OmniPhysics:
        """A new :class:`OmniPhysics` in robot ``index``'s state (a copy, not a view).

        Stepping it with the same commands continues robot ``index``'s trajectory exactly.
        """
        i = int(index)
        if not 0 <= i < self.num_envs:
            raise ValueError(f"env index {i} is out of range [0, {self.num_envs})")
        entry = self._spaces[i]
        space = self._helper._build_space()[0] if entry is None else entry[0]
        x, y, a = self._pos[:, i].tolist()
        vx, vy, w = self._vel[:, i].tolist()
        state = PhysicsState(
            robot=self.robot,
            params=self.params,
            pose=(x, y, a),
            velocity_world=(vx, vy),
            angular_velocity=w,
            wheel_speeds=tuple(self._q[:, i].tolist()),
            integral_torques_nm=tuple(self._yi[:, i].tolist()),
            applied_cmd=tuple(self._u[:, i].tolist()),
            clipped=bool(self._clipped[i]),
            wall_contact=bool(self._contact[i]),
            steps=int(self._steps[i]),
            space_blob=pickle.dumps(space),
        )
        sim = OmniPhysics(self.robot, self.params)
        sim.restore(state)
        return sim


# --- the bare physics limit -------------------------------------------------------------------


def bare_physics_rate(robot: OmniRobot, params: PhysicsParams, num_envs: int, steps: int) -> float:
    """Robot-steps (control periods) per second of the bare pymunk part of ``num_envs`` robots.

    One pymunk space with ``num_envs`` chassis bodies (mass, moment and circle of
    :class:`~omni_gym.sim.physics.OmniPhysics`), each in its own arena of four thick wall segments,
    the arenas on a grid far enough apart not to touch. Every one of the ``params.substeps``
    substeps of a period writes all forces and torques with ``pymunk.batch``, calls
    ``space.step(h)`` and reads all positions, angles and velocities back with
    ``pymunk.batch`` (step 9 of :mod:`omni_gym.sim.physics` without steps 1-8): no motors, no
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
    import pymunk.batch as pb

    del robot
    nenv = check_num_envs(num_envs)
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
