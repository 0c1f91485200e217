"""The tracking law's four tasks for a batch of robots, written once (eqs. 16-17, 30-33, 36-39).

For robot ``b`` at pose ``(x, y, φ)`` tracking ``r_d``, ``ṙ_d``, ``φ_d``, ``φ̇_d``, the errors are
``e_r = r_d − r`` (eq. 16, world frame) and ``e_φ = wrap(φ_d − φ)`` (eq. 17), and the tasks'
joint contributions

    J_lv⁺ R(φ)ᵀ ṙ_d,   J_lv⁺ R(φ)ᵀ K_r e_r,   J_w⁺ φ̇_d,   J_w⁺ K_φ e_φ

(the body-frame rotation of :mod:`omni_gym.control.controller`'s docstring), ordered
position-first (eqs. 30-33) or heading-first (eqs. 36-39) by :func:`task_rows`, the one
priority rule the safety layer's twist tasks share. The products round as ``np.matmul`` does,
as in the leaderboard's numbers (:func:`~omni_gym.compiler.blas_dot2`, ``docs/architecture.md``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from omni_gym.compiler import blas_dot2, jit, jit_inline
from omni_gym.control.references import (
    REF_HEADING,
    REF_RATE,
    REF_VX,
    REF_VY,
    REF_X,
    REF_Y,
    reference_rows,
)
from omni_gym.model.robot import OmniRobot
from omni_gym.types import FloatArray, IntArray

if TYPE_CHECKING:
    from omni_gym.control.controller import Gains

__all__ = [
    "ControllerOperands",
    "ControllerTerms",
    "controller_contributions",
    "controller_operands",
    "controller_rows",
    "controller_task_rows",
    "controller_terms",
    "task_rows",
    "wrap_angle",
    "wrap_angles",
]

TWO_PI = 2.0 * math.pi


@jit_inline
def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to ``[−π, π)``: ``(angle + π) mod 2π − π`` (the heading error, eq. 17).

    Compiled or not, the float ``%`` is CPython's (numba reproduces it: C's ``fmod``, then a
    negative remainder gets ``+ 2π`` and a zero one is ``+0.0``).
    """
    return (angle + math.pi) % TWO_PI - math.pi


@jit
def wrap_angles(angle: FloatArray) -> FloatArray:
    """:func:`wrap_angle` of every element of a 1-D array (a new array)."""
    out = np.empty(angle.shape[0])
    for i in range(angle.shape[0]):
        out[i] = wrap_angle(angle[i])
    return out


@jit_inline
def task_rows(position_first: bool) -> tuple[int, int]:
    """The rows the position and the heading pair start at in a stack of four tasks.

    Position first (eqs. 30-33): 0 and 2; heading first (eqs. 36-39): 2 and 0; each pair is its
    feed-forward, then the rest (feedback, or the command beyond it).
    """
    return (0, 2) if position_first else (2, 0)


class ControllerTerms(NamedTuple):
    """The tracking law's terms for a batch of ``B`` robots (:func:`controller_terms`).

    Attributes:
        e_r: Position errors ``r_d − r`` (B, 2), world frame (eq. 16).
        e_phi: Heading errors ``wrap(φ_d − φ)`` (B,) (eq. 17).
        body: The position tasks' body-frame targets ``R(φ)ᵀ ṙ_d`` (``body[:, 0]``) and
            ``R(φ)ᵀ K_r e_r`` (``body[:, 1]``), (B, 2, 2).
        heading: The heading tasks' targets ``φ̇_d`` and ``K_φ e_φ`` (B, 2).
        q_pos: ``J_lv⁺ R(φ)ᵀ ṙ_d`` and ``J_lv⁺ R(φ)ᵀ K_r e_r`` (B, 2, n): the position
            contributions.
        q_head: ``J_w⁺ φ̇_d`` and ``J_w⁺ K_φ e_φ`` (B, 2, n): the heading contributions.
    """

    e_r: FloatArray
    e_phi: FloatArray
    body: FloatArray
    heading: FloatArray
    q_pos: FloatArray
    q_head: FloatArray


#: What the compiled law needs of the robot and the gains (:func:`controller_operands`):
#: ``J_lv⁺`` (n, 2), ``J_w⁺`` as a vector (n,), ``K_r`` (2, 2), ``K_φ`` and the priority.
ControllerOperands = tuple[FloatArray, FloatArray, FloatArray, float, bool]


def controller_operands(robot: OmniRobot, gains: Gains, position_first: bool) -> ControllerOperands:
    """The robot's and gains' operands of the compiled law, C-contiguous float64."""
    return (
        np.ascontiguousarray(robot.J_lv_pinv, dtype=np.float64),
        np.ascontiguousarray(robot.J_w_pinv[:, 0], dtype=np.float64),
        np.ascontiguousarray(gains.K_r_matrix, dtype=np.float64),
        float(gains.K_phi),
        bool(position_first),
    )


def controller_terms(
    pose: FloatArray,
    cos_sin: tuple[FloatArray, FloatArray],
    rows: IntArray,
    ref: FloatArray,
    operands: ControllerOperands,
) -> ControllerTerms:
    """The tracking law's errors, task targets and contributions for a batch (one call).

    Robot ``b`` at pose ``(x, y, φ)`` (B, 3), with ``cos φ`` and ``sin φ`` (B,) each, tracks row
    ``rows[b]`` of the references ``ref`` (R, REF_COLUMNS).
    """
    b, n = pose.shape[0], operands[0].shape[0]
    terms = ControllerTerms(
        np.empty((b, 2)), np.empty(b), np.empty((b, 2, 2)), np.empty((b, 2)),
        np.empty((b, 2, n)), np.empty((b, 2, n))
    )  # fmt: skip
    controller_rows(pose, *cos_sin, rows, ref, operands, *terms)
    return terms


def controller_contributions(
    pose: FloatArray,
    ref_position: FloatArray,
    ref_velocity: FloatArray,
    ref_heading: FloatArray,
    ref_rate: FloatArray,
    robot: OmniRobot,
    gains: Gains,
    position_first: bool = True,
) -> FloatArray:
    """The tracking law's four tasks (B, 4, n) for a batch, eqs. (30)-(33) or (36)-(39).

    :func:`controller_terms` (robot ``b`` at pose ``pose[b]`` tracking reference ``b``, world
    frame, headings' cosines and sines by ``math.cos``, ``math.sin`` as the compiled kernels
    compute them) by :func:`controller_task_rows`.
    """
    b = pose.shape[0]
    phi = pose[:, 2].tolist()
    cos_sin = np.array([math.cos(p) for p in phi]), np.array([math.sin(p) for p in phi])
    ref = reference_rows(ref_position, ref_velocity, ref_heading, ref_rate)
    operands = controller_operands(robot, gains, position_first)
    terms = controller_terms(pose, cos_sin, np.arange(b), ref, operands)
    out = np.empty((b, 4, robot.n_wheels))
    controller_task_rows(terms.q_pos, terms.q_head, position_first, out)
    return out


@jit_inline
def controller_rows(
    pose: FloatArray,
    cos: FloatArray,
    sin: FloatArray,
    rows: IntArray,
    ref: FloatArray,
    operands: ControllerOperands,
    e_r: FloatArray,
    e_phi: FloatArray,
    body: FloatArray,
    heading: FloatArray,
    q_pos: FloatArray,
    q_head: FloatArray,
) -> None:
    """The tracking law of every robot of a batch into :func:`controller_terms`' outputs.

    ``R(φ)ᵀ`` has rows ``(cos φ, sin φ)`` and ``(−sin φ, cos φ)``.
    """
    plv, pw, k_r, k_phi = operands[0], operands[1], operands[2], operands[3]
    for b in range(pose.shape[0]):
        k = rows[b]
        c, s = cos[b], sin[b]
        ex, ey = ref[k, REF_X] - pose[b, 0], ref[k, REF_Y] - pose[b, 1]
        vx, vy = ref[k, REF_VX], ref[k, REF_VY]
        kx = blas_dot2(k_r[0, 0], k_r[0, 1], ex, ey)
        ky = blas_dot2(k_r[1, 0], k_r[1, 1], ex, ey)
        fx, fy = blas_dot2(c, s, vx, vy), blas_dot2(-s, c, vx, vy)
        gx, gy = blas_dot2(c, s, kx, ky), blas_dot2(-s, c, kx, ky)
        e = wrap_angle(ref[k, REF_HEADING] - pose[b, 2])
        ff, fb = ref[k, REF_RATE], k_phi * e
        e_r[b, 0], e_r[b, 1], e_phi[b] = ex, ey, e
        body[b, 0, 0], body[b, 0, 1], body[b, 1, 0], body[b, 1, 1] = fx, fy, gx, gy
        heading[b, 0], heading[b, 1] = ff, fb
        for i in range(pw.shape[0]):
            q_pos[b, 0, i] = blas_dot2(plv[i, 0], plv[i, 1], fx, fy)
            q_pos[b, 1, i] = blas_dot2(plv[i, 0], plv[i, 1], gx, gy)
            q_head[b, 0, i] = pw[i] * ff
            q_head[b, 1, i] = pw[i] * fb


@jit_inline
def controller_task_rows(
    q_pos: FloatArray, q_head: FloatArray, position_first: bool, out: FloatArray
) -> None:
    """Contributions ``q_pos``, ``q_head`` (B, 2, n) into ``out`` (B, 4, n) by :func:`task_rows`."""
    pos, head = task_rows(position_first)
    for b in range(out.shape[0]):
        for i in range(out.shape[2]):
            out[b, pos, i] = q_pos[b, 0, i]
            out[b, pos + 1, i] = q_pos[b, 1, i]
            out[b, head, i] = q_head[b, 0, i]
            out[b, head + 1, i] = q_head[b, 1, i]
