"""omni_gym.sim.traction: the substep's solves against their defining conditions."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from omni_gym.compiler import JIT_ENABLED
from omni_gym.model.robot import OmniRobot
from omni_gym.sim import constants as kc
from omni_gym.sim.batch import BatchOmniPhysics
from omni_gym.sim.constants import kernel_constants, traction_constants
from omni_gym.sim.params import PhysicsParams
from omni_gym.sim.physics import OmniPhysics
from omni_gym.sim.traction import (
    WORK_CC,
    WORK_LAM,
    WORK_M,
    WORK_QN,
    WORK_ROWS,
    WORK_T,
    gauss_seidel_solve,
    traction_substeps,
)

ROOT = Path(__file__).resolve().parents[2]
ROBOT = OmniRobot.paper()
QMAX = ROBOT.wheel_speed_limit_rad_s
FOUR = OmniRobot.circular(
    wheel_angles_rad=(0.3, 0.3 + math.pi / 2, 0.3 + math.pi, 0.3 - math.pi / 2)
)


def draw_state(
    rng: np.random.Generator, robot: OmniRobot
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A robot's state: world twist at heading 0, wheel speeds, commands, PI integrators."""
    n = robot.n_wheels
    twist = np.array([*rng.normal(0.0, 0.3, 2), rng.normal(0.0, 1.0)])
    q = rng.uniform(-10.0, 10.0, n)
    u = rng.uniform(-QMAX, QMAX, n)
    yi = rng.uniform(-0.5, 0.5, n)
    return twist, q, u, yi


def exact_solve(
    robot: OmniRobot,
    params: PhysicsParams,
    twist: np.ndarray,
    q: np.ndarray,
    u: np.ndarray,
    yi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One substep from rest of the wheel states; its impulses, speeds, states, signs and work.

    The work array keeps the solve's inputs (motor drives, predictors, contact speeds), so the
    conditions the solution must meet can be checked against them.
    """
    k = kernel_constants(robot, params)
    n = robot.n_wheels
    st = np.zeros((1, n), dtype=np.int64)
    sat = np.zeros(n, dtype=np.int64)
    work = np.zeros((WORK_ROWS, n))
    q_after, yi_after = q[None].copy(), yi[None].copy()
    row = np.zeros(1, dtype=np.int64)
    traction_substeps(
        (k, row, row, np.zeros((1, 3)), twist[None].copy(), q_after, yi_after, u[None], st,
         np.zeros((1, n)), sat, work, np.zeros(1), np.zeros((1, 3)), 1, False)
    )  # fmt: skip
    return work[WORK_LAM].copy(), q_after[0], st[0], sat, work


@pytest.mark.parametrize("mu", [0.8, 0.3, 0.05])
@pytest.mark.parametrize("robot", [ROBOT, FOUR], ids=["three", "four"])
def test_active_set_solution_satisfies_the_contact_and_motor_conditions(
    mu: float, robot: OmniRobot
) -> None:
    """Rolling wheels end without slip within Coulomb's bound; sliding ones sit at ±λ_max with
    the slip along the impulse; linear motors lie within ±τ_max, saturated ones beyond it."""
    params = PhysicsParams(friction_coefficient=mu)
    c = traction_constants(robot, params)
    rho, lmax, tmax = c.rim_factors, c.impulse_limit_n_s, c.torque_limit_nm
    rng = np.random.default_rng(5)
    seen = set()
    for _ in range(300):
        twist, q, u, yi = draw_state(rng, robot)
        lam, qn, st, sat, work = exact_solve(robot, params, twist, q, u, yi)
        slip = rho * qn - (work[WORK_CC] + c.chassis_response @ lam)
        tau_lin = work[WORK_M] - c.speed_loop_kp * (work[WORK_T] - c.wheel_compliance_linear * lam)
        for i in range(robot.n_wheels):
            seen.add(int(st[i]))
            if abs(st[i]) == 2:
                assert lam[i] == math.copysign(lmax, st[i])
                assert slip[i] * st[i] >= -1e-12
            else:
                assert abs(slip[i]) <= 1e-9 and abs(lam[i]) <= lmax * (1 + 1e-12)
            if sat[i] == 0:
                assert abs(tau_lin[i]) <= tmax * (1 + 1e-12)
            else:
                assert tau_lin[i] * sat[i] >= tmax * (1 - 1e-12)
                expected = q[i] + sat[i] * c.drive_gain_rad_s_per_nm * tmax
                assert qn[i] == pytest.approx(expected - c.wheel_compliance_saturated * lam[i])
    assert {1, -1} <= seen  # the draws leave the unconstrained solve: motors saturate
    if mu == 0.05:
        assert {2, -2} <= seen  # the draws do exercise sliding


@pytest.mark.parametrize("mu", [0.8, 0.3, 0.05])
def test_gauss_seidel_fallback_agrees_with_the_exact_active_set_solve(mu: float) -> None:
    params = PhysicsParams(friction_coefficient=mu)
    c = traction_constants(ROBOT, params)
    k = kernel_constants(ROBOT, params)
    rng = np.random.default_rng(5)
    s = k.scalars
    assert s[kc.DAMP_COUPLED] == 0.0  # the paper's robot: the damping leaves ω alone
    for _ in range(300):
        twist, q, u, yi = draw_state(rng, ROBOT)
        lam, qn, _, sat, work = exact_solve(ROBOT, params, twist, q, u, yi)
        vx, vy, w = twist.tolist()  # heading 0: the body frame is the world frame
        bx, by = s[kc.D00] * vx + s[kc.D01] * vy, s[kc.D10] * vx + s[kc.D11] * vy
        work[WORK_LAM] = 0.0
        gs_sat = np.zeros(3, dtype=np.int64)
        gauss_seidel_solve(k, bx, by, w, q[None], 0, gs_sat, work, 3)
        assert np.all(np.abs(work[WORK_LAM]) <= c.impulse_limit_n_s)
        np.testing.assert_allclose(work[WORK_LAM], lam, rtol=0, atol=1e-4 * c.impulse_limit_n_s)
        np.testing.assert_allclose(work[WORK_QN], qn, rtol=0, atol=1e-4)
        assert gs_sat.tolist() == sat.tolist()


def test_kernel_record_holds_the_traction_constants_by_name() -> None:
    params = PhysicsParams(friction_coefficient=0.4, substeps=7)
    c = traction_constants(FOUR, params)
    k = kernel_constants(FOUR, params)
    s = k.scalars
    assert s.shape == (kc.N_SCALARS,) and k.wheels.shape == (kc.N_WHEEL_ROWS, 4)
    assert s[kc.SUBSTEPS] == 7 and s[kc.DT] == params.control_period_s / 7
    assert s[kc.LMAX] == c.impulse_limit_n_s and s[kc.TMAX] == c.torque_limit_nm
    assert s[kc.IB] == 1.0 / c.beta and s[kc.DQ] == c.drive_gain_rad_s_per_nm * c.torque_limit_nm
    assert s[kc.FREE_LIMIT] == params.arena_half_size_m - params.chassis_radius_m
    assert s[kc.ACCEL_BOUND] == params.friction_coefficient * params.gravity_m_s2
    assert s[kc.ACTIVE_SET] == 1.0 and s[kc.QDOT_MAX] == FOUR.wheel_speed_limit_rad_s
    np.testing.assert_array_equal(k.wheels[kc.W_GX], c.directions[:, 0])
    np.testing.assert_array_equal(k.wheels[kc.W_GW], c.generalized_directions[:, 2])
    np.testing.assert_array_equal(k.wheels[kc.W_AW], c.twist_response[2])
    np.testing.assert_array_equal(k.wheels[kc.W_DIAG_SAT], c.diagonal_saturated)
    np.testing.assert_array_equal(k.ops, c.active_set_inverse)
    assert not k.scalars.flags.writeable


@pytest.mark.parametrize("mu", [0.02, 0.1, 0.3])
def test_no_wheel_pushes_the_chassis_with_more_than_its_coulomb_bound(mu: float) -> None:
    """Step 6: every wheel's impulse obeys ``|λ_i| ≤ λ_max = μ (m g / n) h``, whatever solve
    the substep takes.

    With one substep per period and no roller damping the impulses are all that changes the
    chassis twist, ``Δ(ᴮv, ω) = M⁻¹ Gᵀ λ`` (step 7, ``g_i = (d_i, −b)``, ``M = diag(m, m, I)``,
    ``I = ½ m r²``), so each period's ``λ`` is recovered here from the reported velocities, with
    the paper's geometry (``b = 0.2`` m, ``α_i = 0, 2π/3, 4π/3``, ``d_i = (sin α_i, −cos α_i)``
    of :mod:`omni_gym.model.robot`).
    """
    params = PhysicsParams(
        friction_coefficient=mu, roller_damping_n_s_m=0.0, control_period_s=0.005, substeps=1
    )
    h, m = params.substep_s, params.mass_kg
    moment = 0.5 * m * params.chassis_radius_m**2
    b = 0.2
    alphas = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
    response = np.array([[math.sin(a) / m, -math.cos(a) / m, -b / moment] for a in alphas]).T
    lmax = mu * (m * params.gravity_m_s2 / 3.0) * h
    phys = OmniPhysics(ROBOT, params)
    phys.reset((0.0, 0.0, 0.3))
    rng = np.random.default_rng(3)
    peak = 0.0
    for k in range(200):
        phi = phys.pose[2]
        v0, w0 = np.array(phys.velocity_world), phys.angular_velocity
        # Steps, ramps and holds: linear motors, saturated ones, rolling and sliding wheels.
        cmd = rng.uniform(-QMAX, QMAX, 3) * (0.1 if k % 3 else 1.0)
        phys.step(cmd)
        dv = np.array(phys.velocity_world) - v0
        c, s = math.cos(phi), math.sin(phi)
        twist_change = [c * dv[0] + s * dv[1], -s * dv[0] + c * dv[1], phys.angular_velocity - w0]
        lam = np.linalg.solve(response, twist_change)
        assert np.all(np.abs(lam) <= lmax * (1.0 + 1e-6)), (k, lam / lmax)
        peak = max(peak, float(np.max(np.abs(lam))))
    assert peak >= 0.999 * lmax  # the bound is reached, so it is tested


@pytest.mark.parametrize("fast_path", [True, False])
def test_wall_contact_flags_a_chassis_within_one_millimetre_of_a_wall(fast_path: bool) -> None:
    """``wall_contact``: the chassis touched a wall, within 1 mm, in the last step.

    Resting robots (zero command: no force acts) at hand-placed gaps from each of the four wall
    faces ``±(arena half size − chassis radius)``: a gap of 0.5 mm counts as contact, one of
    2 mm does not, nor does the centre of the arena.
    """
    params = PhysicsParams()
    face = params.arena_half_size_m - params.chassis_radius_m
    touching, apart = face - 0.0005, face - 0.002
    poses = [
        (touching, 0.0, 0.0), (-touching, 0.3, 1.0), (0.2, touching, 2.0), (-0.4, -touching, 0.0),
        (apart, 0.0, 0.0), (-apart, 0.3, 1.0), (0.2, apart, 2.0), (-0.4, -apart, 0.0),
        (0.0, 0.0, 0.0),
    ]  # fmt: skip
    expected = [True] * 4 + [False] * 5
    batch = BatchOmniPhysics(ROBOT, params, len(poses), contact_free_fast_path=fast_path)
    batch.reset(range(len(poses)), np.array(poses))
    for _ in range(3):
        batch.step(np.zeros((len(poses), 3)))
        assert batch.wall_contact.tolist() == expected
    np.testing.assert_array_equal(batch.poses, np.array(poses))  # nothing moved


#: A trajectory with walls, sliding and saturation, printed as hex floats.
TRAJECTORY = """
import numpy as np
from omni_gym.compiler import JIT_ENABLED
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.batch import BatchOmniPhysics
from omni_gym.sim.params import PhysicsParams
rng = np.random.default_rng(4)
for robot in (OmniRobot.paper(), OmniRobot.circular(wheel_angles_rad=(0.3, 1.9, 3.4, 5.0))):
    for mu in (0.8, 0.05):
        b = BatchOmniPhysics(robot, PhysicsParams(friction_coefficient=mu), 5)
        b.reset(range(5), np.column_stack([rng.uniform(-2.7, 2.7, (5, 2)), np.zeros(5)]))
        for _ in range(60):
            b.step(rng.uniform(-15.0, 15.0, (5, robot.n_wheels)))
        print(JIT_ENABLED, b.poses.tobytes().hex(), b.wheel_speeds.tobytes().hex())
"""


def run_trajectory(jit: str) -> list[str]:
    env = {**os.environ, "OMNI_GYM_JIT": jit, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-c", TRAJECTORY], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout.splitlines()


@pytest.mark.skipif(not JIT_ENABLED, reason="numba kernels disabled in this run")
def test_interpreted_source_gives_the_compiled_bits() -> None:
    """With ``OMNI_GYM_JIT=0`` the same source runs in Python, and gives the same numbers."""
    compiled, interpreted = run_trajectory("1"), run_trajectory("0")
    assert [line.split()[0] for line in compiled] == ["True"] * 4
    assert [line.split()[0] for line in interpreted] == ["False"] * 4
    assert [line.split()[1:] for line in compiled] == [line.split()[1:] for line in interpreted]
