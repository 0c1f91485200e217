"""One :class:`~omni_gym.sim.physics.OmniPhysics` behind the batch API the core steps.

The single env's :class:`~omni_gym.envs.core.TrackingCore` is a batch of one robot. Its physics
could be :class:`~omni_gym.sim.batch.BatchOmniPhysics` with ``num_envs=1`` (the two are
bit-identical), but that class's per-call cost is its batch bookkeeping: measured 12.4 µs a
free control period against 5.8 µs for ``OmniPhysics.step``, about a fifth of a whole env step.
:class:`OneRobotPhysics` therefore gives the core the part of ``BatchOmniPhysics``' interface it
uses (``reset``, ``step``, the ``(1, …)`` read-outs) on one ``OmniPhysics``, which the single env
also exposes as its ``physics`` (pose, velocities, snapshots).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omni_gym.model.robot import OmniRobot
from omni_gym.sim.physics import OmniPhysics, PhysicsParams

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

__all__ = ["OneRobotPhysics"]


class OneRobotPhysics:
    """A batch of one robot: ``BatchOmniPhysics``' interface on an :class:`OmniPhysics`.

    Args:
        robot: Wheel geometry and actuator limit.
        params: Physical parameters.
        num_envs: Must be 1 (the signature of ``BatchOmniPhysics``).

    Raises:
        ValueError: If ``num_envs`` is not 1, or on the robot/params errors of
            :class:`OmniPhysics`.
    """

    def __init__(self, robot: OmniRobot, params: PhysicsParams, num_envs: int = 1) -> None:
        if num_envs != 1:
            raise ValueError(f"OneRobotPhysics holds one robot, got num_envs={num_envs!r}")
        self.num_envs = 1
        #: The robot's simulation (read and snapshot it directly).
        self.sim = OmniPhysics(robot, params)

    def reset(self, indices: ArrayLike, poses: ArrayLike) -> None:
        """Place the robot at ``poses[0]`` at rest (``indices`` must be ``[0]``).

        Raises:
            ValueError: On another index, or the pose errors of :meth:`OmniPhysics.reset`.
        """
        if np.asarray(indices).reshape(-1).tolist() != [0]:
            raise ValueError(f"OneRobotPhysics has only robot 0, got indices {indices!r}")
        x, y, phi = np.asarray(poses, dtype=np.float64).reshape(3).tolist()
        self.sim.reset((x, y, phi))

    def step(self, wheel_cmd: FloatArray) -> None:
        """Advance one control period with the commands ``wheel_cmd`` (1, n)."""
        self.sim.step(wheel_cmd[0])

    @property
    def poses(self) -> FloatArray:
        """``(x, y, φ)``, (1, 3)."""
        return np.array([self.sim.pose])

    @property
    def wheel_speeds(self) -> FloatArray:
        """Measured wheel speeds, (1, n) (a fresh array)."""
        return self.sim.wheel_speeds[None, :]

    @property
    def last_applied_cmd(self) -> FloatArray:
        """The last command after the actuator clip, (1, n) (a fresh array)."""
        return self.sim.last_applied_cmd[None, :]

    @property
    def last_clipped(self) -> BoolArray:
        """Whether the actuator clipped in the last step, (1,)."""
        return np.array([self.sim.last_clipped])

    @property
    def wall_contact(self) -> BoolArray:
        """Whether the chassis touched a wall in the last step, (1,)."""
        return np.array([self.sim.wall_contact])
