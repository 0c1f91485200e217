"""The contact-free control period of a three-wheel robot, compiled with numba.

Where the time of :meth:`omni_gym.sim.physics.OmniPhysics.step` goes: the substep sequence of the
:mod:`omni_gym.sim.physics` docstring is a few hundred floating-point operations on scalars, and
CPython spends about 3 µs interpreting each substep, ten per control period. This module
compiles exactly that sequence, for the periods in which the chassis provably cannot reach a
wall (no pymunk call is needed then), so it runs at machine speed.

Bit-identity: the kernel is a line-by-line transcription of ``OmniPhysics._run_period_3``
(with ``_active_set_3``, ``_first_state``, ``_friction_solve`` and ``_states_after_pgs``),
the same IEEE operations in the same order. numba compiles without fast-math, so LLVM may
neither reorder nor fuse them (no FMA contraction), and ``math.cos`` / ``math.sin`` call the
same C library functions as CPython's. The tests compare the compiled and interpreted kernels
bit for bit on random saturating, sliding and wall-bound episodes.

Without numba, or with ``OMNI_GYM_JIT=0`` (see :mod:`omni_gym.compiler`), the physics runs its
interpreted kernel instead.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from omni_gym import compiler as _jit_module
from omni_gym.model.robot import FloatArray

__all__ = ["JIT_ENABLED", "kernel_constants", "period3", "step3_batch"]

JIT_ENABLED = _jit_module.JIT_ENABLED
_jit = _jit_module.jit
_jit_inline = _jit_module.jit_inline

#: Gauss-Seidel sweeps of step 6b; equal to :data:`omni_gym.sim.physics.PGS_SWEEPS` (tested).
_PGS_SWEEPS = 4

# Layout of the constants vector (see kernel_constants).
_N_SCALARS = 59
_OPS = _N_SCALARS  # 27 patterns x 9 entries of A_P⁻¹, row-major, from here on
CONSTANTS_SIZE = _N_SCALARS + 27 * 9


def kernel_constants(
    k3: tuple[float, ...],
    as_consts: tuple[float, ...],
    force_consts: tuple[float, ...],
    w3: tuple[float, ...],
    diag_lin: tuple[float, ...],
    diag_sat: tuple[float, ...],
    ops3: tuple[tuple[float, ...], ...],
) -> FloatArray:
    """Pack the three-wheel kernel tables of :mod:`omni_gym.sim.physics` into one float64 vector.

    Layout: ``k3`` (38 entries, the order ``OmniPhysics._run_period_3`` unpacks), then
    ``dq = h τ_max / J_w`` and the saturated compliance ``c_s``, the force constants
    ``(m/h, I/h, 1/m, 1/I)``, ``W`` (9, row-major), ``K_ii`` (3), the saturated diagonals (3)
    and the 27 active-set inverses (9 each, row-major). One argument is cheaper to pass to a
    compiled function than many.
    """
    if len(k3) != 38 or len(ops3) != 27:
        raise ValueError("kernel_constants takes the tables of a three-wheel robot")
    scalars = [*k3, as_consts[1], as_consts[3], *force_consts, *w3, *diag_lin, *diag_sat]
    if len(scalars) != _N_SCALARS:
        raise ValueError(f"expected {_N_SCALARS} scalar constants, got {len(scalars)}")
    out = np.array([*scalars, *(v for mat in ops3 for v in mat)], dtype=np.float64)
    out.setflags(write=False)
    return out


@_jit
def _first_state(lam: float, tau: float, lmax: float, tmax: float) -> int:
    if tau > tmax:
        return 1
    if tau < -tmax:
        return -1
    if lam > lmax:
        return 2
    if lam < -lmax:
        return -2
    return 0


@_jit
def _wheel_round(
    st: int,
    li: float,
    ti: float,
    mi: float,
    qpi: float,
    qmi: float,
    ci: float,
    wl: float,
    rho: float,
    cw: float,
    cs: float,
    kp: float,
    tmax: float,
    lmax: float,
) -> tuple[float, int, int]:
    """One wheel of an active-set iteration: ``(q̇⁺_i, motor sign, new state)``.

    ``wl`` is ``W_i · λ`` (only used for a sliding wheel). Same branches as
    ``OmniPhysics._active_set_3``.
    """
    if st == 0:
        ni = ti - cw * li
        gi = 0
        tau = mi - kp * ni
        new = 1 if tau > tmax else (-1 if tau < -tmax else 0)
    elif st == 1 or st == -1:
        gi = st
        ni = (qpi if st > 0 else qmi) - cs * li
        tau = mi - kp * (ti - cw * li)
        new = st if (tau > tmax if st > 0 else tau < -tmax) else 0
    else:
        ni = ti - cw * li
        tau = mi - kp * ni
        gi = 1 if tau > tmax else (-1 if tau < -tmax else 0)
        if gi != 0:
            ni = (qpi if gi > 0 else qmi) - cs * li
        slip = rho * ni - (ci + wl)
        new = st if (slip >= 0.0 if st > 0 else slip <= 0.0) else gi
    if new == st and -1 <= st <= 1:
        if li > lmax:
            new = 2
        elif li < -lmax:
            new = -2
    return ni, gi, new


@_jit
def _rhs(st: int, ti: float, qpi: float, qmi: float, ci: float, rho: float, lmax: float) -> float:
    if st == 0:
        return rho * ti - ci
    if st == 1:
        return rho * qpi - ci
    if st == -1:
        return rho * qmi - ci
    return lmax if st > 0 else -lmax


@_jit
def _active_set(
    k: FloatArray,
    c0: float,
    c1: float,
    c2: float,
    q0: float,
    q1: float,
    q2: float,
    m0: float,
    m1: float,
    m2: float,
    t0: float,
    t1: float,
    t2: float,
    st0: int,
    st1: int,
    st2: int,
) -> tuple[bool, float, float, float, float, float, float, int, int, int, int, int, int]:
    """``OmniPhysics._active_set_3``; the flag is ``False`` where that returns ``None``."""
    rho, dq, cw, cs = k[5], k[38], k[33], k[39]
    kp, tmax, lmax = k[34], k[37], k[36]
    w00, w01, w02, w10, w11, w12, w20, w21, w22 = (
        k[44], k[45], k[46], k[47], k[48], k[49], k[50], k[51], k[52],
    )  # fmt: skip
    qp0, qp1, qp2 = q0 + dq, q1 + dq, q2 + dq
    qm0, qm1, qm2 = q0 - dq, q1 - dq, q2 - dq
    l0 = l1 = l2 = n0 = n1 = n2 = 0.0
    g0 = g1 = g2 = 0
    for _ in range(8):  # 2 n + 2
        base = _OPS + 9 * (abs(st0) + 3 * abs(st1) + 9 * abs(st2))
        r0 = _rhs(st0, t0, qp0, qm0, c0, rho, lmax)
        r1 = _rhs(st1, t1, qp1, qm1, c1, rho, lmax)
        r2 = _rhs(st2, t2, qp2, qm2, c2, rho, lmax)
        l0 = k[base] * r0 + k[base + 1] * r1 + k[base + 2] * r2
        l1 = k[base + 3] * r0 + k[base + 4] * r1 + k[base + 5] * r2
        l2 = k[base + 6] * r0 + k[base + 7] * r1 + k[base + 8] * r2
        changed = False
        n0, g0, new = _wheel_round(
            st0, l0, t0, m0, qp0, qm0, c0, w00 * l0 + w01 * l1 + w02 * l2,
            rho, cw, cs, kp, tmax, lmax,
        )  # fmt: skip
        if new != st0:
            st0, changed = new, True
        n1, g1, new = _wheel_round(
            st1, l1, t1, m1, qp1, qm1, c1, w10 * l0 + w11 * l1 + w12 * l2,
            rho, cw, cs, kp, tmax, lmax,
        )  # fmt: skip
        if new != st1:
            st1, changed = new, True
        n2, g2, new = _wheel_round(
            st2, l2, t2, m2, qp2, qm2, c2, w20 * l0 + w21 * l1 + w22 * l2,
            rho, cw, cs, kp, tmax, lmax,
        )  # fmt: skip
        if new != st2:
            st2, changed = new, True
        if not changed:
            return True, l0, l1, l2, n0, n1, n2, g0, g1, g2, st0, st1, st2
    return False, l0, l1, l2, n0, n1, n2, g0, g1, g2, st0, st1, st2


@_jit
def _pgs_wheel(
    i: int,
    k: FloatArray,
    vbx: float,
    vby: float,
    vw: float,
    li: float,
    qi: float,
    mi: float,
    ti: float,
) -> float:
    """One wheel's exact impulse given the others (``OmniPhysics._friction_solve``)."""
    rho, b, dtj, cw, kp = k[5], k[6], k[31], k[33], k[34]
    lmax: float = k[36]
    tmax: float = k[37]
    c_excl = k[7 + 2 * i] * vbx + k[8 + 2 * i] * vby - b * vw - k[44 + 4 * i] * li
    new: float = (rho * ti - c_excl) / k[53 + i]
    torque = mi - kp * (ti - cw * new)
    if torque > tmax:
        new = (rho * (qi + dtj * tmax) - c_excl) / k[56 + i]
    elif torque < -tmax:
        new = (rho * (qi - dtj * tmax) - c_excl) / k[56 + i]
    return max(-lmax, min(lmax, new))


@_jit
def _pgs_speed(k: FloatArray, li: float, qi: float, mi: float, ti: float) -> tuple[float, int]:
    dtj, cw, cs, kp, tmax = k[31], k[33], k[39], k[34], k[37]
    q_lin = ti - cw * li
    torque = mi - kp * q_lin
    if torque > tmax:
        return qi + dtj * tmax - cs * li, 1
    if torque < -tmax:
        return qi - dtj * tmax - cs * li, -1
    return q_lin, 0


@_jit
def _friction_solve(
    k: FloatArray,
    bx: float,
    by: float,
    w: float,
    q0: float,
    q1: float,
    q2: float,
    m0: float,
    m1: float,
    m2: float,
    l0: float,
    l1: float,
    l2: float,
) -> tuple[float, float, float, float, float, float, int, int, int]:
    """``OmniPhysics._friction_solve`` for three wheels: ``(λ, q̇⁺, motor signs)``."""
    dtj, ib, lmax = k[31], k[32], k[36]
    ax0, ax1, ax2, ay0, ay1, ay2, aw0, aw1, aw2 = (
        k[22], k[23], k[24], k[25], k[26], k[27], k[28], k[29], k[30],
    )  # fmt: skip
    t0 = (q0 + dtj * m0) * ib
    t1 = (q1 + dtj * m1) * ib
    t2 = (q2 + dtj * m2) * ib
    l0 = max(-lmax, min(lmax, l0))
    l1 = max(-lmax, min(lmax, l1))
    l2 = max(-lmax, min(lmax, l2))
    vbx = bx + (ax0 * l0 + ax1 * l1 + ax2 * l2)
    vby = by + (ay0 * l0 + ay1 * l1 + ay2 * l2)
    vw = w + (aw0 * l0 + aw1 * l1 + aw2 * l2)
    lam = np.array([l0, l1, l2])
    qs, ms, ts = (q0, q1, q2), (m0, m1, m2), (t0, t1, t2)
    for _ in range(_PGS_SWEEPS):
        for i in range(3):
            new = _pgs_wheel(i, k, vbx, vby, vw, lam[i], qs[i], ms[i], ts[i])
            delta = new - lam[i]
            if delta != 0.0:
                vbx += k[22 + i] * delta  # (M⁻¹ Gᵀ)_x,i
                vby += k[25 + i] * delta
                vw += k[28 + i] * delta
                lam[i] = new
    l0, l1, l2 = lam[0], lam[1], lam[2]
    n0, g0 = _pgs_speed(k, l0, q0, m0, t0)
    n1, g1 = _pgs_speed(k, l1, q1, m1, t1)
    n2, g2 = _pgs_speed(k, l2, q2, m2, t2)
    return l0, l1, l2, n0, n1, n2, g0, g1, g2


@_jit
def _pgs_state(li: float, gi: int, lmax: float) -> int:
    if abs(li) >= lmax:
        return 2 if li > 0.0 else -2
    return gi


@_jit_inline
def _period(
    k: FloatArray,
    px: float,
    py: float,
    a: float,
    vx: float,
    vy: float,
    w: float,
    q0: float,
    q1: float,
    q2: float,
    y0: float,
    y1: float,
    y2: float,
    u0: float,
    u1: float,
    u2: float,
    substeps: int,
) -> tuple[float, float, float, float, float, float, float, float, float, float, float, float]:
    """One contact-free control period (``OmniPhysics._run_period_3`` without pymunk)."""
    dt, d00, d01, d10, d11, rho, b = k[0], k[1], k[2], k[3], k[4], k[5], k[6]
    dx0, dy0, dx1, dy1, dx2, dy2 = k[7], k[8], k[9], k[10], k[11], k[12]
    k00, k01, k02, k10, k11, k12, k20, k21, k22 = (
        k[13], k[14], k[15], k[16], k[17], k[18], k[19], k[20], k[21],
    )  # fmt: skip
    ax0, ax1, ax2, ay0, ay1, ay2, aw0, aw1, aw2 = (
        k[22], k[23], k[24], k[25], k[26], k[27], k[28], k[29], k[30],
    )  # fmt: skip
    dtj, ib, cw, kp, kidt, lmax, tmax = k[31], k[32], k[33], k[34], k[35], k[36], k[37]
    dq, cs, mh, ih, m_inv, i_inv = k[38], k[39], k[40], k[41], k[42], k[43]
    kpu0, kpu1, kpu2 = kp * u0, kp * u1, kp * u2
    st0 = st1 = st2 = 0
    l0 = l1 = l2 = 0.0
    for _ in range(substeps):
        ca = math.cos(a)
        sa = math.sin(a)
        bx = ca * vx + sa * vy
        by = ca * vy - sa * vx
        bx, by = d00 * bx + d01 * by, d10 * bx + d11 * by
        bw = b * w
        m0 = kpu0 + y0
        m1 = kpu1 + y1
        m2 = kpu2 + y2
        t0 = (q0 + dtj * m0) * ib
        t1 = (q1 + dtj * m1) * ib
        t2 = (q2 + dtj * m2) * ib
        c0 = dx0 * bx + dy0 * by - bw
        c1 = dx1 * bx + dy1 * by - bw
        c2 = dx2 * bx + dy2 * by - bw
        solved = False
        g0 = g1 = g2 = 0
        n0 = n1 = n2 = 0.0
        if st0 == 0 and st1 == 0 and st2 == 0:
            r0 = rho * t0 - c0
            r1 = rho * t1 - c1
            r2 = rho * t2 - c2
            l0 = k00 * r0 + k01 * r1 + k02 * r2
            l1 = k10 * r0 + k11 * r1 + k12 * r2
            l2 = k20 * r0 + k21 * r1 + k22 * r2
            n0 = t0 - cw * l0
            n1 = t1 - cw * l1
            n2 = t2 - cw * l2
            tau0 = m0 - kp * n0
            tau1 = m1 - kp * n1
            tau2 = m2 - kp * n2
            solved = (
                -tmax <= tau0 <= tmax
                and -tmax <= tau1 <= tmax
                and -tmax <= tau2 <= tmax
                and -lmax <= l0 <= lmax
                and -lmax <= l1 <= lmax
                and -lmax <= l2 <= lmax
            )
            if not solved:
                st0 = _first_state(l0, tau0, lmax, tmax)
                st1 = _first_state(l1, tau1, lmax, tmax)
                st2 = _first_state(l2, tau2, lmax, tmax)
        elif -1 <= st0 <= 1 and -1 <= st1 <= 1 and -1 <= st2 <= 1:
            base = _OPS + 9 * (abs(st0) + 3 * abs(st1) + 9 * abs(st2))
            if st0 == 0:
                e0, f0 = t0, cw
            else:
                e0, f0 = (q0 + dq if st0 > 0 else q0 - dq), cs
            if st1 == 0:
                e1, f1 = t1, cw
            else:
                e1, f1 = (q1 + dq if st1 > 0 else q1 - dq), cs
            if st2 == 0:
                e2, f2 = t2, cw
            else:
                e2, f2 = (q2 + dq if st2 > 0 else q2 - dq), cs
            r0 = rho * e0 - c0
            r1 = rho * e1 - c1
            r2 = rho * e2 - c2
            l0 = k[base] * r0 + k[base + 1] * r1 + k[base + 2] * r2
            l1 = k[base + 3] * r0 + k[base + 4] * r1 + k[base + 5] * r2
            l2 = k[base + 6] * r0 + k[base + 7] * r1 + k[base + 8] * r2
            n0 = e0 - f0 * l0
            n1 = e1 - f1 * l1
            n2 = e2 - f2 * l2
            tau0 = m0 - kp * (t0 - cw * l0)
            tau1 = m1 - kp * (t1 - cw * l1)
            tau2 = m2 - kp * (t2 - cw * l2)
            solved = (
                (-tmax <= tau0 <= tmax if st0 == 0 else (tau0 > tmax if st0 > 0 else tau0 < -tmax))
                and (
                    -tmax <= tau1 <= tmax
                    if st1 == 0
                    else (tau1 > tmax if st1 > 0 else tau1 < -tmax)
                )
                and (
                    -tmax <= tau2 <= tmax
                    if st2 == 0
                    else (tau2 > tmax if st2 > 0 else tau2 < -tmax)
                )
                and -lmax <= l0 <= lmax
                and -lmax <= l1 <= lmax
                and -lmax <= l2 <= lmax
            )
            g0, g1, g2 = st0, st1, st2
        if not solved:
            ok, a0, a1, a2, b0, b1, b2, h0, h1, h2, s0, s1, s2 = _active_set(
                k, c0, c1, c2, q0, q1, q2, m0, m1, m2, t0, t1, t2, st0, st1, st2
            )
            if ok:
                l0, l1, l2, n0, n1, n2, g0, g1, g2 = a0, a1, a2, b0, b1, b2, h0, h1, h2
                st0, st1, st2 = s0, s1, s2
            else:
                l0, l1, l2, n0, n1, n2, g0, g1, g2 = _friction_solve(
                    k, bx, by, w, q0, q1, q2, m0, m1, m2, l0, l1, l2
                )
                st0 = _pgs_state(l0, g0, lmax)
                st1 = _pgs_state(l1, g1, lmax)
                st2 = _pgs_state(l2, g2, lmax)
        bx += ax0 * l0 + ax1 * l1 + ax2 * l2
        by += ay0 * l0 + ay1 * l1 + ay2 * l2
        nw = w + (aw0 * l0 + aw1 * l1 + aw2 * l2)
        e0 = u0 - n0
        e1 = u1 - n1
        e2 = u2 - n2
        if g0 == 0 or (e0 > 0.0) != (g0 > 0):
            y0 += kidt * e0
        if g1 == 0 or (e1 > 0.0) != (g1 > 0):
            y1 += kidt * e1
        if g2 == 0 or (e2 > 0.0) != (g2 > 0):
            y2 += kidt * e2
        if not (-tmax <= y0 <= tmax and -tmax <= y1 <= tmax and -tmax <= y2 <= tmax):
            y0 = max(-tmax, min(tmax, y0))
            y1 = max(-tmax, min(tmax, y1))
            y2 = max(-tmax, min(tmax, y2))
        q0 = n0
        q1 = n1
        q2 = n2
        fx = mh * ((ca * bx - sa * by) - vx)
        fy = mh * ((sa * bx + ca * by) - vy)
        tq = ih * (nw - w)
        px += vx * dt
        py += vy * dt
        a += w * dt
        vx = vx + (0.0 + fx * m_inv) * dt
        vy = vy + (0.0 + fy * m_inv) * dt
        w = w + tq * i_inv * dt
    return px, py, a, vx, vy, w, q0, q1, q2, y0, y1, y2


@_jit
def _step3_batch(
    k: FloatArray,
    cmd: FloatArray,
    limits: FloatArray,
    pos: FloatArray,
    vel: FloatArray,
    q: FloatArray,
    yi: FloatArray,
    u: FloatArray,
    clipped: Any,
    walled: Any,
    substeps: int,
) -> int:
    """``BatchOmniPhysics.step`` of every robot that cannot reach a wall in this period.

    For each robot: the actuator clip of ``OmniPhysics.step`` (into ``u``, ``clipped``), its
    contact-free test (into ``walled``), and for a free robot the compiled period, in place.

    Args:
        k: :func:`kernel_constants`.
        cmd: Commands (N, 3).
        limits: ``(q̇_max, T, μ g, contact margin, free limit)``.
        pos: Poses (3, N), updated for the free robots (as are the next three).
        vel: World velocities (3, N).
        q: Wheel speeds (3, N).
        yi: PI integrators (3, N).
        u: Out: the clipped commands (3, N).
        clipped: Out: whether the actuator clipped (N,), bool.
        walled: Out: whether the robot may reach a wall and must be stepped with pymunk (N,).
        substeps: Substeps per period.

    Returns:
        The number of walled robots.
    """
    lim, period, accel, margin, free_limit = limits[0], limits[1], limits[2], limits[3], limits[4]
    n_walled = 0
    for i in range(cmd.shape[0]):
        any_clip = False
        for j in range(3):
            v = cmd[i, j]
            uj = lim if v > lim else (-lim if v < -lim else v)
            any_clip = any_clip or uj != v
            u[j, i] = uj
        clipped[i] = any_clip
        x, y, vx, vy = pos[0, i], pos[1, i], vel[0, i], vel[1, i]
        reach = (abs(vx) + abs(vy) + accel * period) * period
        near = max(abs(x), abs(y)) + reach + margin >= free_limit
        walled[i] = near
        if near:
            n_walled += 1
            continue
        out = _period(
            k, x, y, pos[2, i], vx, vy, vel[2, i], q[0, i], q[1, i], q[2, i],
            yi[0, i], yi[1, i], yi[2, i], u[0, i], u[1, i], u[2, i], substeps,
        )  # fmt: skip
        pos[0, i], pos[1, i], pos[2, i] = out[0], out[1], out[2]
        vel[0, i], vel[1, i], vel[2, i] = out[3], out[4], out[5]
        q[0, i], q[1, i], q[2, i] = out[6], out[7], out[8]
        yi[0, i], yi[1, i], yi[2, i] = out[9], out[10], out[11]
    return n_walled


#: ``step3_batch(constants, cmd, limits, pos, vel, q, yi, u, clipped, walled, substeps)``: the
#: clip, the contact-free test and the free robots' periods of a batch (see ``_step3_batch``).
step3_batch: Callable[..., int] = _step3_batch
#: ``period3(constants, x, y, φ, v_x, v_y, ω, q̇₀..₂, y₀..₂, ū₀..₂, substeps)``: one robot's
#: contact-free period, returning the new ``(x, y, φ, v_x, v_y, ω, q̇₀..₂, y₀..₂)``.
period3: Callable[..., tuple[float, ...]] = _period
