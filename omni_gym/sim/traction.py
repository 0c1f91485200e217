"""The motor and traction substep of every robot, compiled once for any number of wheels.

A control period ``T`` holds the clipped command ``ū_i = clip(u_i, ±q̇_max)`` (the saturation of
the paper) over ``S`` substeps of ``h = T/S``, each as follows (the constants come from
:func:`omni_gym.sim.constants.kernel_constants`, addressed by name):

1. Body-frame velocity ``ᴮv = R(φ)ᵀ v``; ``ξ = (ᴮv, ω)``.
2. Roller damping, implicit: ``ξ ← D ξ``, ``D = (I₃ + h M⁻¹ c_r Σ_i E_iᵀ E_i)⁻¹``,
   ``E_i = (e_i, p_i × e_i)`` (``c_r`` =
   :attr:`~omni_gym.sim.params.PhysicsParams.roller_damping_n_s_m`, ``e_i`` the free roller
   direction). For omni wheels driving tangentially ``p_i × e_i = 0``: only ``ᴮv`` is damped.
3. Motor drive ``m_i = k_p ū_i + y_i`` (N·m) and implicit predictor
   ``q̃_i = (q̇_i + h m_i / J_w) / β``, ``β = 1 + h k_p / J_w``: the wheel speed at the end of the
   substep without traction, the P term backward-Euler (stable for any ``h``).
4. Slip ``s_i = ρ_i' q̃_i − g_i · ξ`` along the constrained direction ``a_i`` (m/s, rim ahead of
   the contact point), ``g_i = (a_i, p_i × a_i)``, rim factor ``ρ_i' = ρ_i |sin γ_i|``
   (:mod:`omni_gym.model.wheel`; for the paper's robot ``s_i = ρ q̃_i − (d_i·ᴮv − b ω)``).
5. Wheel-ground impulses ``λ = K⁻¹ s`` (N·s along ``a_i``; positive pushes the chassis along
   ``+a_i`` and brakes the wheel), ``K = diag(ρ_i'²/(J_w β)) + G M⁻¹ Gᵀ``, ``G`` (n×3) with rows
   ``g_i``, ``M = diag(m, m, I)``: the impulse that zeroes every slip at the end of the substep.
   Then ``q̇⁺_i = q̃_i − (ρ_i'/(J_w β)) λ_i`` and the motor torque is ``τ_i = m_i − k_p q̇⁺_i``.
6. If every ``|τ_i| ≤ τ_max`` and every ``|λ_i| ≤ λ_max = μ N_i h`` (Coulomb, ``N_i = m g/n``),
   step 5 is exact (the common case). Otherwise:

   a. Active sets (in :func:`traction_substeps`): each wheel rolls with its motor linear or at
      ``±τ_max`` (predictor ``q̂_i = q̇_i ± h τ_max / J_w``, diagonal ``ρ_i'²/J_w``), or slides
      with ``λ_i = ±λ_max``; a pattern is one solve with a precomputed ``A_P⁻¹`` (3ⁿ patterns).
      From the previous substep's, the pattern is corrected wheel by wheel (a motor past its
      limit saturates, one whose linear torque is back inside is released, a rolling wheel
      needing more than ``λ_max`` slides, a sliding one whose rim no longer runs ahead in the
      impulse's direction rolls) until it agrees with its own solution, which is then exact.
   b. If it does not settle within ``2n + 2`` solves, or the robot has more than
      :data:`~omni_gym.sim.constants.MAX_ACTIVE_SET_WHEELS` wheels: projected Gauss-Seidel
      (:func:`gauss_seidel_solve`).

   Either way ``|λ_i| ≤ λ_max`` (a wheel pushes with at most ``μ N_i``) and ``|τ_i| ≤ τ_max``.
7. Chassis ``(ᴮv, ω) += M⁻¹ Gᵀ λ``; wheels ``q̇_i ← q̇⁺_i``.
8. PI integrator with anti-windup: ``y_i += h k_i (ū_i − q̇⁺_i)`` unless the motor saturated in
   the direction of the error (conditional integration), then ``|y_i| ≤ τ_max``.
9. The world-frame force ``F = m (R(φ) ᴮv⁺ − v) / h`` and torque ``(I/h)(ω⁺ − ω)``. Near a wall
   pymunk integrates them with the contacts (:mod:`omni_gym.sim.world`). A period in which the
   chassis provably cannot reach a wall (travel ``≤ (|v_x| + |v_y| + μ g T) T``: the traction
   bounds the acceleration by ``μ g``, an isotropic uncoupled damping only brakes; other
   dampings take the energy bound of :func:`~omni_gym.sim.constants.kernel_constants`) runs
   here with the float operations of pymunk's free-body integrator (``x += v h``, then
   ``v += (0 + F/m) h``), bit for bit. Dot products run left to right, never through BLAS.
"""

from __future__ import annotations

import math

from omni_gym.compiler import jit_inline
from omni_gym.sim import constants as kc
from omni_gym.sim.constants import KernelConstants
from omni_gym.types import FloatArray, IntArray

__all__ = [
    "UNROLLED_WHEEL_COUNTS",
    "WORK_ROWS",
    "first_state",
    "gauss_seidel_solve",
    "traction_substeps",
]

#: Rows of a robot's work array (``n`` columns, one per wheel): the substep's inputs and results.
(
    WORK_M, WORK_T, WORK_CC, WORK_QN, WORK_LAM, WORK_R, WORK_LAM_TRY, WORK_QN_TRY, WORK_QP, WORK_QM,
) = range(10)  # fmt: skip
WORK_ROWS = 10
#: The wheel counts :func:`traction_substeps` compiles with a constant trip count (the
#: catalog's three- and four-wheel robots); any other count runs the same code with a variable.
UNROLLED_WHEEL_COUNTS = (3, 4)

#: The operands of a call of :func:`traction_substeps`, as :func:`_substeps_of` takes them.
SubstepArgs = tuple[
    KernelConstants, IntArray, IntArray, FloatArray, FloatArray, FloatArray, FloatArray,
    FloatArray, IntArray, FloatArray, IntArray, FloatArray, FloatArray, FloatArray, int, bool,
]  # fmt: skip


@jit_inline
def _dot(a: FloatArray, i: int, b: FloatArray, j: int, n: int) -> float:
    """``a[i] · b[j]`` over ``n`` entries, left to right (no array views: they cost a refcount)."""
    acc: float = a[i, 0] * b[j, 0]
    for m in range(1, n):
        acc += a[i, m] * b[j, m]
    return acc


@jit_inline
def first_state(lam: float, tau: float, lmax: float, tmax: float) -> int:
    """A wheel's state from a violated unconstrained solve (step 6a's first guess).

    A motor past its limit saturates first (lowering the impulse it needs), before sliding.

    Returns:
        ``±1`` motor at ``±τ_max``, ``±2`` sliding with ``λ = ±λ_max``, ``0`` rolling linearly.
    """
    if tau > tmax:
        return 1
    if tau < -tmax:
        return -1
    if lam > lmax:
        return 2
    if lam < -lmax:
        return -2
    return 0


@jit_inline
def gauss_seidel_solve(
    k: KernelConstants,
    bx: float,
    by: float,
    w: float,
    q: FloatArray,
    r: int,
    sat: IntArray,
    work: FloatArray,
    n: int,
) -> None:
    """Step 6b: projected Gauss-Seidel over the wheels with exact per-wheel solves.

    Args:
        k: The robot's kernel constants.
        bx: Body-frame chassis velocity x after damping, before traction (m/s).
        by: The same, y (m/s).
        w: Angular velocity before traction (rad/s).
        q: Wheel speeds ``(N, n)`` at the start of the substep (rad/s).
        r: The robot's row of ``q``.
        sat: Out: each motor's saturation sign.
        work: The substep's work array: the warm start in the impulse row (projected onto the
            Coulomb bounds first), the result in the impulse and wheel-speed rows.
        n: Wheels per robot.
    """
    s, wc, wmat = k.scalars, k.wheels, k.wmat
    dtj, ib = s[kc.DTJ], s[kc.IB]
    kp, lmax, tmax = s[kc.KP], s[kc.LMAX], s[kc.TMAX]
    for i in range(n):
        work[WORK_T, i] = (q[r, i] + dtj * work[WORK_M, i]) * ib
        work[WORK_LAM, i] = max(-lmax, min(lmax, work[WORK_LAM, i]))
    vbx = bx + _dot(wc, kc.W_AX, work, WORK_LAM, n)
    vby = by + _dot(wc, kc.W_AY, work, WORK_LAM, n)
    vw = w + _dot(wc, kc.W_AW, work, WORK_LAM, n)
    for _ in range(kc.PGS_SWEEPS):
        for i in range(n):
            li, ti = work[WORK_LAM, i], work[WORK_T, i]
            rho, cw = wc[kc.W_RIM, i], wc[kc.W_CW, i]
            # Contact speed without wheel i's own impulse.
            c_excl = (
                wc[kc.W_GX, i] * vbx + wc[kc.W_GY, i] * vby + wc[kc.W_GW, i] * vw - wmat[i, i] * li
            )
            new = (rho * ti - c_excl) / wc[kc.W_DIAG_LIN, i]
            torque = work[WORK_M, i] - kp * (ti - cw * new)
            if abs(torque) > tmax:  # the saturated motor's predictor q ± h τ_max / J_w
                q_sat = q[r, i] + dtj * math.copysign(tmax, torque)
                new = (rho * q_sat - c_excl) / wc[kc.W_DIAG_SAT, i]
            new = max(-lmax, min(lmax, new))
            delta = new - li
            if delta != 0.0:
                vbx += wc[kc.W_AX, i] * delta
                vby += wc[kc.W_AY, i] * delta
                vw += wc[kc.W_AW, i] * delta
                work[WORK_LAM, i] = new
    for i in range(n):
        li, cw, cs = work[WORK_LAM, i], wc[kc.W_CW, i], wc[kc.W_CS, i]
        q_lin = work[WORK_T, i] - cw * li
        torque = work[WORK_M, i] - kp * q_lin
        if abs(torque) > tmax:
            work[WORK_QN, i] = q[r, i] + dtj * math.copysign(tmax, torque) - cs * li
            sat[i] = 1 if torque > 0.0 else -1
        else:
            work[WORK_QN, i] = q_lin
            sat[i] = 0


@jit_inline
def traction_substeps(args: SubstepArgs) -> bool:
    """:func:`_substeps_of`, with ``n`` a constant for :data:`UNROLLED_WHEEL_COUNTS`.

    The compiler then unrolls every loop over the wheels (about a fifth of a free period's
    time); the bits do not depend on it. ``args`` (:data:`SubstepArgs`) and the result are
    described at :func:`_substeps_of`.
    """
    n = args[5].shape[1]  # the wheel speeds' width
    if n == UNROLLED_WHEEL_COUNTS[0]:
        return bool(_substeps_of(args, UNROLLED_WHEEL_COUNTS[0]))
    if n == UNROLLED_WHEEL_COUNTS[1]:
        return bool(_substeps_of(args, UNROLLED_WHEEL_COUNTS[1]))
    return bool(_substeps_of(args, n))


@jit_inline
def _substeps_of(args: SubstepArgs, n: int) -> bool:
    """Steps 1-8 and the force of step 9 for robots ``rows``, ``count`` substeps each.

    With ``integrate`` the robots cannot reach a wall: their whole period runs here, integrated
    as pymunk integrates a free body (:func:`omni_gym.sim.periods.free_periods`). Without, they
    take one substep whose force goes to ``forces`` (:func:`omni_gym.sim.periods.walled_substep`).
    Every loop and solve is written out here, not in helpers (``docs/architecture.md``, "Hot
    loops inside the helper": they would cost half a substep's time under saturating commands).

    Args:
        args: ``(k, rows, slots, pos, vel, q, yi, u, st, lam, sat, work, saturated, forces,
            count, integrate)``, one tuple:

        k: The robots' kernel constants.
        rows: The robots.
        slots: Their force records (read only without ``integrate``).
        pos: Poses ``(N, 3)``; written back for ``rows`` with ``integrate``.
        vel: World velocities ``(v_x, v_y, ω)``, ``(N, 3)``; likewise.
        q: Wheel speeds ``(N, n)`` (rad/s); the rows of ``rows`` are updated in place.
        yi: PI integrator states ``(N, n)`` (N·m); likewise.
        u: The clipped commands ``ū`` ``(N, n)`` (rad/s).
        st: Wheel states of step 6 ``(N, n)`` (:func:`first_state`'s codes; a sliding wheel
            that rolls again takes the motor mode it has at that impulse), carried from substep
            to substep (zero at a period's start), updated.
        lam: Last impulses ``(N, n)``, the Gauss-Seidel warm start (zero at a period's start),
            updated.
        sat: Scratch ``(n,)``: each motor's saturation sign (the last substep's, after).
        work: Scratch ``(WORK_ROWS, n)``; after the call it holds the last robot's last substep.
        saturated: ``(N,)``; entry ``r`` adds the wheel-substeps with the motor at ``±τ_max``.
        forces: Out without ``integrate``: the last substep's force ``(F_x, F_y)`` (N, world
            frame) and torque (N·m) of step 9 of robot ``rows[j]`` in record ``slots[j]``.
        count: Substeps to run (``≥ 1``).
        integrate: Write back the pose and velocity after the substeps (integrated as a free
            body), not the force.
        n: Wheels per robot (the arrays' width), a constant where
            :func:`traction_substeps` knows it.

    Returns:
        With ``integrate``, whether every robot's pose and velocity stayed finite (the robots
        after the first that did not are left unchanged); without, whether every force is
        finite.
    """
    k, rows, slots, pos, vel, q, yi, u, st, lam, sat, work, saturated, forces, count, integrate = (
        args
    )
    s, wc = k.scalars, k.wheels
    dtj, ib = s[kc.DTJ], s[kc.IB]
    kp, kidt, lmax, tmax = s[kc.KP], s[kc.KIDT], s[kc.LMAX], s[kc.TMAX]
    dt, m_inv, i_inv = s[kc.DT], s[kc.M_INV], s[kc.I_INV]
    dq, mh, ih = s[kc.DQ], s[kc.MH], s[kc.IH]
    kinv, ops, wmat = k.kinv, k.ops, k.wmat
    finite = True
    for j in range(rows.shape[0]):
        r = rows[j]
        px, py, a = pos[r, 0], pos[r, 1], pos[r, 2]
        vx, vy, w = vel[r, 0], vel[r, 1], vel[r, 2]
        for i in range(n):
            work[WORK_LAM, i] = lam[r, i]
        fx = fy = tq = 0.0
        n_sat = 0  # wheel-substeps at ±τ_max, added to saturated[r] once (exact: integers)
        for _ in range(count):
            ca, sa = math.cos(a), math.sin(a)
            bx, by, bw = ca * vx + sa * vy, ca * vy - sa * vx, w
            if s[kc.DAMP_COUPLED] == 0.0:
                bx, by = s[kc.D00] * bx + s[kc.D01] * by, s[kc.D10] * bx + s[kc.D11] * by
            else:
                bx, by, bw = (
                    s[kc.D00] * bx + s[kc.D01] * by + s[kc.D02] * w,
                    s[kc.D10] * bx + s[kc.D11] * by + s[kc.D12] * w,
                    s[kc.D20] * bx + s[kc.D21] * by + s[kc.D22] * w,
                )
            all_rolling = True
            for i in range(n):
                mi = kp * u[r, i] + yi[r, i]
                ti = (q[r, i] + dtj * mi) * ib
                ci = wc[kc.W_GX, i] * bx + wc[kc.W_GY, i] * by + wc[kc.W_GW, i] * bw
                work[WORK_M, i] = mi
                work[WORK_T, i] = ti
                work[WORK_CC, i] = ci
                work[WORK_R, i] = wc[kc.W_RIM, i] * ti - ci
                sat[i] = 0
                if st[r, i] != 0:
                    all_rolling = False
            solved = all_rolling
            if all_rolling:
                for i in range(n):
                    li = kinv[i, 0] * work[WORK_R, 0]
                    for m in range(1, n):
                        li += kinv[i, m] * work[WORK_R, m]
                    qn = work[WORK_T, i] - wc[kc.W_CW, i] * li
                    tau = work[WORK_M, i] - kp * qn
                    work[WORK_LAM, i] = li
                    work[WORK_QN, i] = qn
                    if not (-tmax <= tau <= tmax and -lmax <= li <= lmax):
                        solved = False
                if not solved:
                    for i in range(n):
                        tau = work[WORK_M, i] - kp * work[WORK_QN, i]
                        st[r, i] = first_state(work[WORK_LAM, i], tau, lmax, tmax)
            # Step 6a: active sets, from the previous substep's pattern or the first guess above.
            settled = solved
            if not solved and s[kc.ACTIVE_SET] != 0.0:
                for i in range(n):
                    work[WORK_QP, i] = q[r, i] + dq  # saturated-motor predictors q̂_i
                    work[WORK_QM, i] = q[r, i] - dq
                for _ in range(2 * n + 2):
                    code, pow3 = 0, 1
                    for i in range(n):
                        code += abs(st[r, i]) * pow3
                        pow3 *= 3
                    for i in range(n):
                        si = st[r, i]
                        if -1 <= si <= 1:  # the predictor of the wheel's motor mode
                            row = WORK_T if si == 0 else (WORK_QP if si > 0 else WORK_QM)
                            work[WORK_R, i] = wc[kc.W_RIM, i] * work[row, i] - work[WORK_CC, i]
                        else:
                            work[WORK_R, i] = lmax if si > 0 else -lmax
                    for i in range(n):
                        li = ops[code, i, 0] * work[WORK_R, 0]
                        for m in range(1, n):
                            li += ops[code, i, m] * work[WORK_R, m]
                        work[WORK_LAM_TRY, i] = li
                    changed = False
                    for i in range(n):
                        si, li = st[r, i], work[WORK_LAM_TRY, i]
                        ti, mi = work[WORK_T, i], work[WORK_M, i]
                        rho, cw, cs = wc[kc.W_RIM, i], wc[kc.W_CW, i], wc[kc.W_CS, i]
                        if si == 0:
                            ni = ti - cw * li
                            gi = 0
                            tau = mi - kp * ni
                            new = 1 if tau > tmax else (-1 if tau < -tmax else 0)
                        elif si == 1 or si == -1:
                            gi = si
                            ni = work[WORK_QP if si > 0 else WORK_QM, i] - cs * li
                            tau = mi - kp * (ti - cw * li)
                            new = si if (tau > tmax if si > 0 else tau < -tmax) else 0
                        else:
                            ni = ti - cw * li
                            tau = mi - kp * ni
                            gi = 1 if tau > tmax else (-1 if tau < -tmax else 0)
                            if gi != 0:
                                ni = work[WORK_QP if gi > 0 else WORK_QM, i] - cs * li
                            ci = wmat[i, 0] * work[WORK_LAM_TRY, 0]
                            for m in range(1, n):
                                ci += wmat[i, m] * work[WORK_LAM_TRY, m]
                            slip = rho * ni - (work[WORK_CC, i] + ci)
                            new = si if (slip >= 0.0 if si > 0 else slip <= 0.0) else gi
                        if new == si and -1 <= si <= 1:
                            if li > lmax:
                                new = 2
                            elif li < -lmax:
                                new = -2
                        if new != si:
                            st[r, i] = new
                            changed = True
                        work[WORK_QN_TRY, i] = ni
                        sat[i] = gi
                    if not changed:  # consistent: the exact solution
                        settled = True
                        for i in range(n):
                            work[WORK_LAM, i] = work[WORK_LAM_TRY, i]
                            work[WORK_QN, i] = work[WORK_QN_TRY, i]
                        break
            if not settled:  # step 6b
                gauss_seidel_solve(k, bx, by, bw, q, r, sat, work, n)
                for i in range(n):
                    li = work[WORK_LAM, i]
                    st[r, i] = (2 if li > 0.0 else -2) if abs(li) >= lmax else sat[i]
            # Step 7's M⁻¹ Gᵀ λ, its three dot products left to right in one loop.
            l0 = work[WORK_LAM, 0]
            dbx, dby, dbw = wc[kc.W_AX, 0] * l0, wc[kc.W_AY, 0] * l0, wc[kc.W_AW, 0] * l0
            for i in range(1, n):
                li = work[WORK_LAM, i]
                dbx += wc[kc.W_AX, i] * li
                dby += wc[kc.W_AY, i] * li
                dbw += wc[kc.W_AW, i] * li
            bx += dbx
            by += dby
            nw = bw + dbw
            clamp = False
            for i in range(n):
                qn = work[WORK_QN, i]
                err = u[r, i] - qn
                gi = sat[i]
                if gi != 0:
                    n_sat += 1
                y = yi[r, i]
                if gi == 0 or (err > 0.0) != (gi > 0):
                    y += kidt * err
                    yi[r, i] = y
                if not -tmax <= y <= tmax:
                    clamp = True
                q[r, i] = qn
            if clamp:
                for i in range(n):
                    yi[r, i] = max(-tmax, min(tmax, yi[r, i]))
            fx = mh * ((ca * bx - sa * by) - vx)
            fy = mh * ((sa * bx + ca * by) - vy)
            tq = ih * (nw - w)
            px += vx * dt
            py += vy * dt
            a += w * dt
            vx = vx + (0.0 + fx * m_inv) * dt
            vy = vy + (0.0 + fy * m_inv) * dt
            w = w + tq * i_inv * dt
        for i in range(n):
            lam[r, i] = work[WORK_LAM, i]
        saturated[r] += n_sat
        if integrate:
            pos[r, 0], pos[r, 1], pos[r, 2] = px, py, a
            vel[r, 0], vel[r, 1], vel[r, 2] = vx, vy, w
            if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(a)):
                return False
            if not (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(w)):
                return False
        else:
            slot = slots[j]
            forces[slot, 0], forces[slot, 1], forces[slot, 2] = fx, fy, tq
            if not (math.isfinite(fx) and math.isfinite(fy) and math.isfinite(tq)):
                finite = False
    return finite
