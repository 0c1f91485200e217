"""The compiled kernel against the interpreted one: the same bits, period by period."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from omni_gym.model.robot import OmniRobot
from omni_gym.sim import kernel as physics_jit
from omni_gym.sim.physics import PGS_SWEEPS, OmniPhysics, PhysicsParams, _kernel_tables

ROBOT = OmniRobot.paper()
QMAX = ROBOT.wheel_speed_limit_rad_s

needs_jit = pytest.mark.skipif(not physics_jit.JIT_ENABLED, reason="numba kernel disabled")


def state(sim: OmniPhysics) -> bytes:
    """The whole dynamic state as raw bytes (``-0.0`` and ``0.0`` differ)."""
    values = [*sim.pose, *sim.velocity_world, sim.angular_velocity, *sim._q, *sim._yi]
    return np.array(values, dtype=np.float64).tobytes() + bytes([sim.wall_contact])


def test_sweeps_and_layout_agree_with_the_interpreted_kernel() -> None:
    assert physics_jit._PGS_SWEEPS == PGS_SWEEPS
    sim = OmniPhysics(ROBOT)
    assert sim._k3 is not None
    consts = _kernel_tables(ROBOT, sim.params).jit
    assert consts is not None
    assert consts.shape == (physics_jit.CONSTANTS_SIZE,)
    assert not consts.flags.writeable
    # W_ii, the saturated diagonals and the last active-set inverse where the kernel reads them.
    assert consts[44 + 4 * 2] == sim._w_mat[2][2]
    assert consts[56 + 2] == sim._diag_sat[2]
    assert consts[-1] == sim._ops3[-1][-1]
    with pytest.raises(ValueError, match="three-wheel"):
        physics_jit.kernel_constants(sim._k3[:-1], (), (), (), (), (), ())


@needs_jit
def test_numba_is_used_when_installed() -> None:
    assert OmniPhysics(ROBOT)._jit is not None
    assert OmniPhysics(ROBOT, compiled_kernel=False)._jit is None
    four = OmniRobot(wheel_angles_rad=(0.0, 1.5, 3.0, 4.5))
    assert OmniPhysics(four)._jit is None  # the compiled kernel is for three wheels


@needs_jit
@pytest.mark.parametrize("mu", [0.8, 0.05])  # rolling and saturating; sliding wheels
def test_compiled_periods_equal_interpreted_ones_bit_for_bit(mu: float) -> None:
    params = PhysicsParams(friction_coefficient=mu)
    compiled = OmniPhysics(ROBOT, params)
    interpreted = OmniPhysics(ROBOT, params, compiled_kernel=False)
    rng = np.random.default_rng(3)
    contacts = free = 0
    for k in range(6000):
        if k % 400 == 0:  # starts near the walls too, so both paths of step() run
            pose = (*rng.uniform(-2.6, 2.6, 2), rng.uniform(-4.0, 4.0))
            compiled.reset(pose)
            interpreted.reset(pose)
        cmd = rng.uniform(-2.0 * QMAX, 2.0 * QMAX, 3)
        if k % 7 == 0:
            cmd = rng.uniform(-0.2 * QMAX, 0.2 * QMAX, 3)  # within every limit
        compiled.step(cmd)
        interpreted.step(cmd)
        assert state(compiled) == state(interpreted), f"period {k}"
        contacts += compiled.wall_contact
        free += compiled._body_dirty  # the period ran without pymunk
    assert free > 3000
    if mu < 0.1:
        assert np.abs(compiled.wheel_slip_m_s).max() > 1e-3  # the wheels do slide


@needs_jit
def test_compiled_solvers_equal_the_interpreted_ones() -> None:
    """The active-set and Gauss-Seidel solves, called directly on random inputs (the
    Gauss-Seidel fallback is too rare to reach through whole periods)."""
    sim = OmniPhysics(ROBOT, PhysicsParams(friction_coefficient=0.1), compiled_kernel=False)
    consts = _kernel_tables(ROBOT, sim.params).jit
    rng = np.random.default_rng(4)
    lmax = sim.constants.impulse_limit_n_s
    unsettled = 0
    for _ in range(3000):
        cc = rng.normal(0.0, 0.3, 3).tolist()
        q = rng.uniform(-QMAX, QMAX, 3).tolist()
        m = rng.normal(0.0, 2.0 * sim.constants.torque_limit_nm, 3).tolist()
        t = rng.uniform(-QMAX, QMAX, 3).tolist()
        st = rng.integers(-2, 3, 3).tolist()
        ref = sim._active_set_3(*cc, *q, *m, *t, *st)
        got = physics_jit._active_set(consts, *cc, *q, *m, *t, *st)
        assert got[0] == (ref is not None)
        if ref is not None:
            assert tuple(got[1:]) == ref
        else:
            unsettled += 1
        bx, by, w = rng.normal(0.0, 0.5, 3).tolist()
        warm = rng.normal(0.0, 2.0 * lmax, 3).tolist()
        lam, qn, sat = sim._friction_solve(bx, by, w, q, m, warm)
        assert physics_jit._friction_solve(consts, bx, by, w, *q, *m, *warm) == (
            *lam,
            *qn,
            *sat,
        )
    assert unsettled > 0  # random patterns do exercise the fallback's trigger


def test_environment_variable_disables_the_compiled_kernel() -> None:
    code = (
        "from omni_gym.sim import kernel as j, physics as p; from omni_gym.model import robot as r;"
    )
    code += "print(j.JIT_ENABLED, p.OmniPhysics(r.OmniRobot.paper())._jit is None)"
    env = {**os.environ, "OMNI_GYM_JIT": "0"}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == ["False", "True"]


def test_pickles_from_before_the_compiled_kernel_still_load() -> None:
    sim = OmniPhysics(ROBOT)
    sim.reset((0.5, -0.5, 1.0))
    sim.step([5.0, -2.0, 9.0])
    saved = sim.__getstate__()
    del saved["_compiled"]  # what an OmniPhysics pickled before this option held
    old = OmniPhysics.__new__(OmniPhysics)
    old.__setstate__(saved)
    for _ in range(20):
        sim.step([4.0, 4.0, -4.0])
        old.step([4.0, 4.0, -4.0])
        assert state(old) == state(sim)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_diverging_state_raises_and_leaves_the_state(compiled: bool) -> None:
    sim = OmniPhysics(ROBOT, compiled_kernel=compiled)
    sim.reset((0.0, 0.0, 0.0), twist_body=(0.0, 0.0, 1e307))  # finite, but absurd
    with pytest.raises(ValueError):
        for _ in range(500):
            before = state(sim)
            sim.step([0.0, 0.0, 0.0])
    assert state(sim) == before
