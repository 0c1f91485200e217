"""omni_gym.sim.constants: the precomputed constants of the substep."""

from __future__ import annotations

import numpy as np

from omni_gym.model.robot import OmniRobot
from omni_gym.sim.constants import traction_constants
from omni_gym.sim.params import PhysicsParams

ROBOT = OmniRobot.paper()


def test_constants_are_consistent() -> None:
    c = traction_constants(ROBOT, PhysicsParams())
    np.testing.assert_allclose(
        c.effective_mass_matrix @ c.effective_mass_inverse, np.eye(3), atol=1e-12
    )
    assert c.active_set_inverse is not None
    np.testing.assert_array_equal(c.active_set_inverse[0], c.effective_mass_inverse)
    np.testing.assert_allclose(c.generalized_directions, ROBOT.IK * 0.05)
    assert not c.effective_mass_inverse.flags.writeable
