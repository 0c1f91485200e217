"""The batch drivers of the substep: whole free periods, the walled substeps, pymunk's read-back.

:mod:`omni_gym.sim.traction` holds one robot's substeps; this module runs them over a batch of
robots ``(N, n)`` for :class:`~omni_gym.sim.batch.BatchOmniPhysics`, and places, restores and
reads (the wheel slip) its state. Compiled like the substep (:mod:`omni_gym.compiler`).
"""

from __future__ import annotations

import math

import numpy as np

from omni_gym.compiler import jit, jit_inline
from omni_gym.sim import constants as kc
from omni_gym.sim.constants import KernelConstants
from omni_gym.sim.traction import WORK_ROWS, traction_substeps
from omni_gym.types import BoolArray, FloatArray, IntArray

__all__ = [
    "PLACED",
    "PLACE_BAD_POSE",
    "PLACE_BAD_SPEEDS",
    "PLACE_BAD_TWIST",
    "PLACE_IN_WALL",
    "PLACE_PROBLEMS",
    "STEP_BAD_COMMAND",
    "STEP_DIVERGED",
    "RobotState",
    "free_periods",
    "place_rows",
    "restore_backup",
    "slip_rows",
    "walled_substep",
]


#: The batch's state: poses ``(N, 3)``, world velocities ``(v_x, v_y, ω)`` ``(N, 3)``, wheel
#: speeds ``(N, n)`` and PI integrator states ``(N, n)``.
RobotState = tuple[FloatArray, FloatArray, FloatArray, FloatArray]

#: :func:`free_periods` status: some robot's state diverged (the caller restores the backup).
STEP_DIVERGED = -1
#: :func:`place_rows`: every robot placed.
PLACED = -1
#: :func:`place_rows`'s problems with a row ``j``, returned as ``PLACE_PROBLEMS * j + problem``:
#: a non-finite pose, twist or wheel speed, a chassis in a wall.
PLACE_BAD_POSE, PLACE_BAD_TWIST, PLACE_BAD_SPEEDS, PLACE_IN_WALL = range(4)
PLACE_PROBLEMS = 4
#: :func:`free_periods` status ``STEP_BAD_COMMAND - r``: robot ``r``'s command is not finite
#: (nothing was changed).
STEP_BAD_COMMAND = -2


@jit
def free_periods(
    k: KernelConstants,
    cmd: FloatArray,
    state: RobotState,
    u: FloatArray,
    clipped: BoolArray,
    walled: BoolArray,
    contact: BoolArray,
    backup: FloatArray,
    contact_free_fast_path: bool,
    saturated: FloatArray,
) -> int:
    """Every robot's actuator clip and contact-free test, and the whole period of the free ones.

    A robot that cannot reach a wall runs its ``S`` substeps with pymunk's free-body integration.

    Args:
        k: The robots' kernel constants (called through :func:`~omni_gym.compiler.entry_point`).
        cmd: Commanded wheel speeds ``(N, n)`` (rad/s).
        state: Updated for the free robots.
        u: Out: the clipped commands.
        clipped: Out: whether the actuator clipped a wheel.
        walled: Out: whether the robot may reach a wall (it is left for pymunk).
        contact: Out: cleared (the walled period sets it).
        backup: Out ``(N, 6 + 2n)``: the state before the period, for :func:`restore_backup`.
        contact_free_fast_path: ``False`` leaves every robot for pymunk.
        saturated: Out: the free period's wheel-substeps with the motor at ``±τ_max``
            (:func:`walled_substep` adds the walled ones').

    Returns:
        The number of robots left for pymunk (``≥ 0``); :data:`STEP_DIVERGED` if some free
        robot's state became non-finite; ``STEP_BAD_COMMAND - r`` if robot ``r``'s command is
        NaN or infinite (checked before anything changes).
    """
    s = k.scalars
    pos, vel, q, yi = state
    n = q.shape[1]
    for r in range(cmd.shape[0]):
        for i in range(n):
            if not math.isfinite(cmd[r, i]):
                return STEP_BAD_COMMAND - r
    lim, period = s[kc.QDOT_MAX], s[kc.PERIOD]
    substeps = int(s[kc.SUBSTEPS])
    free = np.empty(cmd.shape[0], dtype=np.int64)
    n_free = 0
    for r in range(cmd.shape[0]):
        for j in range(3):
            backup[r, j] = pos[r, j]
            backup[r, 3 + j] = vel[r, j]
        contact[r] = False
        saturated[r] = 0.0
        any_clip = False
        for i in range(n):
            backup[r, 6 + i] = q[r, i]
            backup[r, 6 + n + i] = yi[r, i]
            v = cmd[r, i]
            ui = lim if v > lim else (-lim if v < -lim else v)
            any_clip = any_clip or ui != v
            u[r, i] = ui
        clipped[r] = any_clip
        vx, vy, w = vel[r, 0], vel[r, 1], vel[r, 2]
        if s[kc.SPIN_WEIGHT] == 0.0:
            reach = (abs(vx) + abs(vy) + s[kc.ACCEL_BOUND] * period) * period
        else:
            speed = math.sqrt(vx * vx + vy * vy + s[kc.SPIN_WEIGHT] * w * w)
            reach = (speed + s[kc.SPIN_ACCEL_BOUND] * period) * period
        near = max(abs(pos[r, 0]), abs(pos[r, 1])) + reach + s[kc.CONTACT_MARGIN]
        walled[r] = near >= s[kc.FREE_LIMIT] or not contact_free_fast_path
        if not walled[r]:
            free[n_free] = r
            n_free += 1
    # Every robot's backup is taken before any robot moves, so a divergence restores all.
    st = np.zeros((cmd.shape[0], n), dtype=np.int64)
    lam = np.zeros((cmd.shape[0], n))
    sat = np.zeros(n, dtype=np.int64)
    work = np.zeros((WORK_ROWS, n))
    if not traction_substeps(
        (k, free[:n_free], free[:0], pos, vel, q, yi, u, st, lam, sat, work, saturated,
         backup[:0], substeps, True)
    ):  # fmt: skip
        return STEP_DIVERGED
    return len(cmd) - n_free


@jit
def restore_backup(backup: FloatArray, state: RobotState) -> None:
    """Put back the state :func:`free_periods` saved in ``backup``."""
    pos, vel, q, yi = state
    n = q.shape[1]
    for r in range(pos.shape[0]):
        for j in range(3):
            pos[r, j] = backup[r, j]
            vel[r, j] = backup[r, 3 + j]
        for i in range(n):
            q[r, i] = backup[r, 6 + i]
            yi[r, i] = backup[r, 6 + n + i]


@jit
def place_rows(
    rows: IntArray,
    poses: FloatArray,
    twists: FloatArray,
    speeds: FloatArray,
    state: RobotState,
    u: FloatArray,
    clipped: BoolArray,
    saturated: FloatArray,
    contact: BoolArray,
    steps: IntArray,
    limit: float,
    check_speeds: bool,
) -> int:
    """Place robots ``rows`` (a reset), in one call, if every row is valid.

    Every row ``j`` is checked, in order, for a finite pose ``(x, y, φ)``, body twist and wheel
    speeds (these if ``check_speeds``) and a chassis clear of the walls (``|x|, |y| ≤ limit``);
    on the first problem nothing changes. Then robot ``rows[j]`` gets its pose, the world
    velocity of its twist and its wheel speeds, and zeroed integrators, ``u``, flags and step
    count. A repeated robot takes its last row.

    Returns:
        :data:`PLACED`, or ``PLACE_PROBLEMS * j + p`` for the first row ``j`` with problem
        ``p`` (:data:`PLACE_BAD_POSE`, :data:`PLACE_BAD_TWIST`, :data:`PLACE_BAD_SPEEDS`,
        :data:`PLACE_IN_WALL`).
    """
    pos, vel, q, yi = state
    n = q.shape[1]
    for j in range(rows.shape[0]):
        for m in range(3):
            if not math.isfinite(poses[j, m]):
                return PLACE_PROBLEMS * j + PLACE_BAD_POSE
        for m in range(3):
            if not math.isfinite(twists[j, m]):
                return PLACE_PROBLEMS * j + PLACE_BAD_TWIST
        if check_speeds:
            for i in range(n):
                if not math.isfinite(speeds[j, i]):
                    return PLACE_PROBLEMS * j + PLACE_BAD_SPEEDS
        if abs(poses[j, 0]) > limit or abs(poses[j, 1]) > limit:
            return PLACE_PROBLEMS * j + PLACE_IN_WALL
    for j in range(rows.shape[0]):
        r = rows[j]
        a = poses[j, 2]
        ca, sa = math.cos(a), math.sin(a)
        tx, ty = twists[j, 0], twists[j, 1]
        pos[r, 0], pos[r, 1], pos[r, 2] = poses[j, 0], poses[j, 1], a
        vel[r, 0], vel[r, 1], vel[r, 2] = ca * tx - sa * ty, sa * tx + ca * ty, twists[j, 2]
        for i in range(n):
            q[r, i] = speeds[j, i]
            yi[r, i] = 0.0
            u[r, i] = 0.0
        clipped[r] = False
        saturated[r] = 0.0
        contact[r] = False
        steps[r] = 0
    return PLACED


@jit
def walled_substep(
    k: KernelConstants,
    rows: IntArray,
    slots: IntArray,
    records: FloatArray,
    offsets: IntArray,
    state: RobotState,
    u: FloatArray,
    st: IntArray,
    lam: FloatArray,
    forces: FloatArray,
    saturated: FloatArray,
    contact: BoolArray,
    read: bool,
    drive: bool,
) -> bool:
    """One substep of the robots ``rows`` near a wall: pymunk's last read back, the next driven.

    Each step of :meth:`~omni_gym.sim.world.ArenaWorld.run_period` lies between two calls (the
    first only drives, ``read=False``; the last only reads, ``drive=False``). Reading copies
    pymunk's state records into the arrays and flags the chassis within the contact tolerance
    of a wall; driving computes steps 1-8 and the force of step 9. The operands are those of
    :func:`~omni_gym.sim.traction.traction_substeps`, with pymunk's state ``records`` (one row
    per body, ``slots[j]`` that of robot ``rows[j]``) and their field ``offsets``
    (:class:`~omni_gym.sim.world.MemberIndex`).

    Returns:
        Whether every force is finite (``True`` without ``drive``).
    """
    s = k.scalars
    pos, vel, q, yi = state
    if read:
        climit, box = s[kc.CONTACT_LIMIT], s[kc.CHASSIS_BOX] != 0.0
        p, a, v, w = offsets[0], offsets[1], offsets[2], offsets[3]
        for j in range(rows.shape[0]):
            r, o = rows[j], slots[j]
            x, y, phi = records[o, p], records[o, p + 1], records[o, a]
            pos[r, 0], pos[r, 1], pos[r, 2] = x, y, phi
            vel[r, 0], vel[r, 1], vel[r, 2] = records[o, v], records[o, v + 1], records[o, w]
            if box:
                # The box's extent along the world axes at heading φ.
                c, sn = abs(math.cos(phi)), abs(math.sin(phi))
                ex = s[kc.BOX_A] * c + s[kc.BOX_C] * sn
                ey = s[kc.BOX_A] * sn + s[kc.BOX_C] * c
                if abs(x) + ex > s[kc.WALL_LIMIT] or abs(y) + ey > s[kc.WALL_LIMIT]:
                    contact[r] = True
            elif abs(x) > climit or abs(y) > climit:
                contact[r] = True
    if not drive:
        return True
    sat = np.zeros(q.shape[1], dtype=np.int64)
    work = np.zeros((WORK_ROWS, q.shape[1]))
    finite: bool = traction_substeps(
        (k, rows, slots, pos, vel, q, yi, u, st, lam, sat, work, saturated, forces, 1, False)
    )
    return finite


@jit_inline
def slip_rows(
    wheels: FloatArray,
    pos: FloatArray,
    vel: FloatArray,
    q: FloatArray,
    trig: FloatArray,
    out: FloatArray,
) -> None:
    """Every wheel's slip ``ρ_i' q̇_i − g_i · ξ`` (m/s, step 4 without the predictor) into ``out``.

    Inlined by the envs' post-step kernel; :attr:`BatchOmniPhysics.wheel_slip_m_s` calls it.

    Args:
        wheels: ``KernelConstants.wheels`` (the array alone: numba types a record in Python on
            every call, which costs more than this kernel's arithmetic).
        pos: Poses ``(N, 3)``.
        vel: World velocities ``(N, 3)``.
        q: Wheel speeds ``(N, n)``.
        trig: ``cos φ`` and ``sin φ`` of every heading as rows ``(2, N)``, where the caller
            has them already (to the bit those of ``pos[:, 2]``), or ``(0, N)``: computed here.
        out: Out ``(N, n)``.
    """
    n = q.shape[1]
    for r in range(pos.shape[0]):
        if trig.shape[0] > 0:
            ca, sa = trig[0, r], trig[1, r]
        else:
            ca, sa = math.cos(pos[r, 2]), math.sin(pos[r, 2])
        vx, vy, w = vel[r, 0], vel[r, 1], vel[r, 2]
        bx, by = ca * vx + sa * vy, ca * vy - sa * vx
        for i in range(n):
            contact = wheels[kc.W_GX, i] * bx + wheels[kc.W_GY, i] * by + wheels[kc.W_GW, i] * w
            out[r, i] = wheels[kc.W_RIM, i] * q[r, i] - contact
