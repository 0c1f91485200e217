"""The pymunk world of a batch: one space, the arena's walls, the chassis of robots near a wall.

pymunk is the rigid-body engine and contact solver (DESIGN.md, "Physics"). The chassis are
filtered from each other and touch only the static walls, of infinite mass, so a robot's motion
does not depend on which other robots share the space.

pymunk's positional correction is off (:data:`COLLISION_BIAS`): its per-body bias velocity is
lost by pickling, and it is not needed, since the traction is a force, which pymunk applies
after moving the pose and before solving the contacts; an overlap only arises at impact and is
at most one substep's travel.
"""

from __future__ import annotations

import functools
import pickle
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import pymunk
import pymunk.batch as pmb

from omni_gym.sim.params import PhysicsParams
from omni_gym.types import BoolArray, FloatArray, IntArray

__all__ = ["BUMPER_FRICTION", "COLLISION_BIAS", "WALL_RADIUS_M", "ArenaWorld", "add_arena_walls"]

#: Radius of the static wall segments (m): thick walls, a robot cannot tunnel through 0.5 m.
WALL_RADIUS_M = 0.5
#: Friction coefficient of the chassis bumper against a wall (pymunk multiplies both shapes').
BUMPER_FRICTION = 0.5
#: pymunk's ``collision_bias`` (overlap fraction left after 1 s): 1 disables its positional
#: correction (see the module docstring).
COLLISION_BIAS = 1.0
#: The shape-filter group of every chassis: shapes of one group never collide with each other.
_CHASSIS_GROUP = 1

#: The fields of a state record: position, angle, velocity and angular velocity.
_FIELDS = (
    pmb.BodyFields.POSITION,
    pmb.BodyFields.ANGLE,
    pmb.BodyFields.VELOCITY,
    pmb.BodyFields.ANGULAR_VELOCITY,
)
_STATE = _FIELDS[0] | _FIELDS[1] | _FIELDS[2] | _FIELDS[3]
_FORCES = pmb.BodyFields.FORCE | pmb.BodyFields.TORQUE
#: The re-index's read: each body's id (the integer records) and its state records.
_INDEX = _STATE | pmb.BodyFields.BODY_ID


@functools.cache
def _state_layout() -> tuple[int, tuple[int, ...]]:
    """pymunk.batch's state record: its stride and where its four fields start (checked once)."""
    flayout = pmb.get_body_layout(_FORCES)
    if (flayout[pmb.BodyFields.FORCE], flayout[pmb.BodyFields.TORQUE]) != ((0, 2), (2, 1)):
        raise RuntimeError("pymunk.batch's force layout is not (F_x, F_y, torque)")
    slayout, ilayout = pmb.get_body_layout(_STATE), pmb.get_body_layout(_INDEX)
    alike = [ilayout[f] for f in _FIELDS] == [slayout[f] for f in _FIELDS]
    if not alike or (ilayout.float_stride, ilayout.int_stride) != (slayout.float_stride, 1):
        raise RuntimeError("pymunk.batch's records with body ids differ from those without")
    return slayout.float_stride, tuple(slayout[f][0] for f in _FIELDS)


def add_arena_walls(
    space: pymunk.Space, half_size_m: float, centre: tuple[float, float] = (0.0, 0.0)
) -> None:
    """Add the four static, inelastic walls of a square arena (inner faces at ``centre ± h``)."""
    cx, cy = centre
    o = half_size_m + WALL_RADIUS_M  # wall centre lines
    corners = ((cx - o, cy - o), (cx + o, cy - o), (cx + o, cy + o), (cx - o, cy + o))
    for i in range(4):
        wall = pymunk.Segment(space.static_body, corners[i], corners[(i + 1) % 4], WALL_RADIUS_M)
        wall.friction = 1.0
        wall.elasticity = 0.0
        space.add(wall)


class MemberIndex(NamedTuple):
    """The members of an :class:`ArenaWorld` and their ``pymunk.batch`` records.

    Attributes:
        robots: The robots whose chassis are in the space, in pymunk's body order.
        slots: Each one's record in that order.
        offsets: Where position, angle, velocity and angular velocity start in a state record.
        states: The state records :meth:`ArenaWorld.run_period` reads, one per body (a view of
            pymunk's own array, which holds each later read of the same bodies in place).
        forces: The records it applies: ``(F_x, F_y, τ)`` of the body in each slot.
    """

    robots: IntArray
    slots: IntArray
    offsets: IntArray
    states: FloatArray
    forces: FloatArray


class ArenaWorld:
    """The shared pymunk space of ``N`` robots in one walled square arena.

    The batch physics' arrays hold the authoritative state; a robot's chassis joins the space
    when it may reach a wall and leaves it when it is free again (both :meth:`follow`) or is
    reset (:meth:`release`); while a member, its state in the space equals the arrays' bit for bit.

    Args:
        params: The arena, the chassis' shape (a circle, or a box: a pymunk ``Poly``) and mass.
        num_envs: Number of robots ``N``.
    """

    def __init__(self, params: PhysicsParams, num_envs: int) -> None:
        space = pymunk.Space()  # not threaded: one solver thread, deterministic
        space.gravity = (0.0, 0.0)
        space.collision_bias = COLLISION_BIAS
        add_arena_walls(space, params.arena_half_size_m)
        self.space = space
        mass, moment = params.mass_kg, params.chassis_moment_kg_m2
        self._params = (params.chassis_radius_m, params.chassis_box_m, mass, moment)
        # The chassis of each member (None for the others), and of none, out of the space.
        self._bodies: list[pymunk.Body | None] = [None] * num_envs
        self._spare: list[pymunk.Body] = []
        self._robot_of_id: dict[int, int] = {}  # each member's pymunk body id: its robot
        self._member = np.zeros(num_envs, dtype=bool)
        self._count = 0  # of members
        self._make_buffers()
        self._reindex()

    def index(self) -> MemberIndex:
        """The members and their records, re-indexed first if a release changed the bodies."""
        if self._stale:
            self._reindex()
        return self._index

    @property
    def occupied(self) -> bool:
        """Whether any chassis is in the space (without re-indexing)."""
        return self._count > 0

    def follow(self, walled: BoolArray, pos: FloatArray, vel: FloatArray) -> None:
        """Make the members the robots ``walled``, re-indexing once if they (or a release) changed.

        The members not ``walled`` leave first (with their contact history), then the new ones
        join with their state from ``pos`` and ``vel`` ``(N, 3)``, each in robot order.
        """
        if walled.tobytes() == self._member.tobytes():  # costs less than an array comparison
            if self._stale:  # after a release
                self._reindex()
            return
        change = np.flatnonzero(walled != self._member)  # the whole batch in one array operation
        member = self._member[change]
        self._remove(change[member].tolist())
        for r in change[~member].tolist():
            body = self._spare.pop() if self._spare else self._new_body()
            self._bodies[r] = body
            self._robot_of_id[body.id] = r
            x, y, a = pos[r].tolist()
            vx, vy, w = vel[r].tolist()
            body.position, body.angle = (x, y), a
            body.velocity, body.angular_velocity = (vx, vy), w
            self.space.add(body, *body.shapes)
            self._member[r] = True
        self._reindex()

    def _new_body(self) -> pymunk.Body:
        """A chassis, out of the space: a body and its bumper shape."""
        radius, box, mass, moment = self._params
        body = pymunk.Body(mass, moment)
        chassis: pymunk.Shape
        if box is None:
            chassis = pymunk.Circle(body, radius)
        else:
            chassis = pymunk.Poly.create_box(body, (2.0 * box[0], 2.0 * box[1]))
        chassis.friction = BUMPER_FRICTION
        chassis.elasticity = 0.0
        chassis.filter = pymunk.ShapeFilter(group=_CHASSIS_GROUP)
        return body

    def release(self, robots: IntArray) -> None:
        """Take the chassis of ``robots`` out of the space (with their contact history).

        Non-members are skipped; the space is re-indexed when next needed.
        """
        if self._count and self._remove(robots.tolist()):  # (no members: nothing to take out)
            self._stale = True

    def _remove(self, robots: list[int]) -> bool:
        """Take the chassis of the members ``robots`` out of the space; whether there were any.

        Each becomes a spare for any robot that joins: out of the space, a body keeps nothing the
        join does not set (pymunk clears the forces, the contact history leaves with the shape).
        """
        changed = False
        bodies = self._bodies
        for r in robots:
            body = bodies[r]
            if body is not None:  # a repeated index is out already
                self.space.remove(body, *body.shapes)
                del self._robot_of_id[body.id]
                self._spare.append(body)
                bodies[r] = None
                self._member[r] = False
                self._count -= 1
                changed = True
        return changed

    def run_period(
        self, dt: float, substeps: int, substep: Callable[..., bool], args: tuple[Any, ...]
    ) -> bool:
        """``substeps`` steps of the space by ``dt``, each between two calls of ``substep``.

        ``substep(*args, read, drive)`` first only drives (``read=False``): it writes
        :attr:`MemberIndex.forces` (``args`` hold the current :meth:`index`). Each step applies
        them, steps the space and reads :attr:`MemberIndex.states`; the next call reads them back
        and drives the next step, the last only reads (``drive=False``).

        Returns:
            ``False`` as soon as a call of ``substep`` returns it (a non-finite force).
        """
        if not substep(*args, False, True):
            return False
        space, forces, out = self.space, self._forces_in, self._state_out
        set_bodies, get_bodies, space_step = pmb.set_space_bodies, pmb.get_space_bodies, space.step
        drive, last = (*args, True, True), (*args, True, False)
        for s in range(substeps, 0, -1):
            set_bodies(space, _FORCES, forces)
            space_step(dt)
            out.clear()  # keeps pymunk's array, already as long as the records need (_reindex)
            get_bodies(space, _STATE, out)
            if not substep(*(drive if s > 1 else last)):
                return False
        return True

    def extract(self, robot: int) -> ArenaWorld:
        """A world of one robot: a copy of robot ``robot``'s chassis with its contact history."""
        out: ArenaWorld = pickle.loads(pickle.dumps(self))
        out.release(
            np.array([r for r in out.index().robots.tolist() if r != robot], dtype=np.int64)
        )
        out._bodies = [out._bodies[robot]]
        out._spare = []
        out._robot_of_id = {body.id: 0 for body in out._bodies if body is not None}
        out._member = out._member[robot : robot + 1].copy()
        out._reindex()
        return out

    def _make_buffers(self) -> None:
        """The world's ``pymunk.batch`` buffers, made once: pymunk never frees one's arrays."""
        self._forces_in = pmb.Buffer()
        self._state_out = pmb.Buffer()
        self._force_buffer = np.zeros((0, 3))  # grown by _reindex, then the forces' records
        self._stride, offsets = _state_layout()
        self._offsets = np.array(offsets, dtype=np.int64)

    def _reindex(self) -> None:
        """Map pymunk's body order (which adding and removing change) to robot indices."""
        self._stale = False
        robot_of_id = self._robot_of_id  # the members' bodies only
        self._count = len(robot_of_id)
        # pymunk's own arrays grow only while too short, so after this read the float array
        # holds every later read of the same bodies' records in place: one view serves them.
        out = self._state_out
        out.clear()
        pmb.get_space_bodies(self.space, _INDEX, out)
        records = np.frombuffer(out.float_buf(), dtype=np.float64).reshape(-1, self._stride)
        order = memoryview(out.int_buf()).cast("P").tolist()
        slots = [slot for slot, i in enumerate(order) if i in robot_of_id]
        robots = [robot_of_id[order[slot]] for slot in slots]
        bodies = len(order)  # one force record per body; the buffer only grows
        if bodies > len(self._force_buffer):
            self._force_buffer = np.zeros((2 * bodies, 3))
            self._forces_in.set_float_buf(self._force_buffer)
        forces = self._force_buffer[:bodies]
        forces.fill(0.0)
        self._index = MemberIndex(
            np.array(robots, dtype=np.int64),
            np.array(slots, dtype=np.int64),
            self._offsets,
            records,
            forces,
        )

    def __getstate__(self) -> dict[str, Any]:
        return dict(space=self.space, bodies=self._bodies, member=self._member, params=self._params)

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.space = state["space"]
        self._member = state["member"]
        self._bodies = [
            body if m else None for body, m in zip(state["bodies"], self._member, strict=True)
        ]
        self._spare = []
        self._robot_of_id = {body.id: r for r, body in enumerate(self._bodies) if body is not None}
        self._params = state["params"]
        self._make_buffers()
        self._reindex()  # body ids are addresses: new after unpickling
