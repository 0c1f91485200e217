"""The tracking law's four tasks for a batch of robots, written once (eqs. 16-17, 30-33, 36-39).

For robot ``b`` at pose ``(x, y, φ)`` tracking ``r_d``, ``ṙ_d``, ``φ_d``, ``φ̇_d``, the errors are
``e_r = r_d − r`` (eq. 16, world frame) and ``e_φ = wrap(φ_d − φ)`` (eq. 17), and the tasks'
joint contributions

    J_lv⁺ R(φ)ᵀ ṙ_d,   J_lv⁺ R(φ)ᵀ K_r e_r,   J_w⁺ φ̇_d,   J_w⁺ K_φ e_φ

(the body-frame rotation of :mod:`omni_gym.control.controller`'s docstring), ordered
position-first (eqs. 30-33) or heading-first (eqs. 36-39) by :func:`task_rows`, the one
priority rule the safety layer's twist tasks share
(:func:`~omni_gym.control.safety_kernels.twist_tasks_compiled`).

:class:`~omni_gym.control.controller.TrackingController` is these functions on a batch of one,
the residual env (:mod:`omni_gym.envs.certification`) on every robot: :func:`controller_terms`
computes the elementwise part compiled (:func:`controller_operands`) and the matrix products
with ``np.matmul`` (numpy's BLAS fuses multiply-adds, so they stay numpy's to keep its bits);
:func:`controller_products` and :func:`controller_contributions` are its envs' views. With
``OMNI_GYM_JIT=0`` the same source runs interpreted, with the same IEEE operations.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from omni_gym.compiler import jit, jit_inline
from omni_gym.model.robot import OmniRobot
from omni_gym.types import FloatArray, IntArray

if TYPE_CHECKING:
    from omni_gym.control.controller import Gains

__all__ = [
    "ControllerTerms",
    "controller_contributions",
    "controller_operands",
    "controller_products",
    "controller_task_rows",
    "controller_tasks",
    "controller_terms",
    "task_rows",
    "wrap_angle",
    "wrap_angles",
]

TWO_PI = 2.0 * math.pi


@jit_inline
def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to ``[−π, π)``: ``(angle + π) mod 2π − π`` (the heading error, eq. 17).

    The float ``%`` is CPython's in both runs (numba reproduces it: C's ``fmod``, then a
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
    """The rows of a stack of four tasks that the position and the heading pair start at.

    Position first (eqs. 30-33): the position pair at rows 0, 1 and the heading pair at 2, 3;
    heading first (eqs. 36-39): the other way round. Each pair is its feed-forward, then the
    rest (the feedback, or the safety layer's command beyond the feed-forward).
    """
    return (0, 2) if position_first else (2, 0)


class ControllerTerms(NamedTuple):
    """The tracking law's terms for a batch of ``B`` robots (:func:`controller_terms`).

    Attributes:
        e_r: Position errors ``r_d − r`` (B, 2), world frame (eq. 16).
        e_phi: Heading errors ``wrap(φ_d − φ)`` (B,) (eq. 17).
        body: The position tasks' body-frame targets ``R(φ)ᵀ ṙ_d`` (``body[0]``) and
            ``R(φ)ᵀ K_r e_r`` (``body[1]``), (2, B, 2, 1).
        heading: The heading tasks' targets ``φ̇_d`` and ``K_φ e_φ`` (B, 2).
        q_pos: ``J_lv⁺`` times ``body`` (2, B, n, 1): the position contributions.
        q_head: ``J_w⁺ φ̇_d`` and ``J_w⁺ K_φ e_φ`` (B, 2, n): the heading contributions.
    """

    e_r: FloatArray
    e_phi: FloatArray
    body: FloatArray
    heading: FloatArray
    q_pos: FloatArray
    q_head: FloatArray


def controller_terms(
    pose: FloatArray,
    cos: FloatArray,
    sin: FloatArray,
    rows: IntArray,
    ref_pos: FloatArray,
    ref_vel: FloatArray,
    ref_heading: FloatArray,
    ref_rate: FloatArray,
    robot: OmniRobot,
    gains: Gains,
) -> ControllerTerms:
    """The tracking law's errors, task targets and contributions for a batch.

    :func:`controller_operands` (compiled) for the elementwise part, then the matrix products
    through ``np.matmul``: ``K_r e_r``, ``R(φ)ᵀ`` of it and of ``ṙ_d``, and ``J_lv⁺`` of both.

    Args:
        pose: Measured poses ``(x, y, φ)`` (B, 3).
        cos: ``cos φ`` (B,).
        sin: ``sin φ`` (B,).
        rows: Each robot's row in the reference arrays (B,).
        ref_pos: Reference positions ``r_d`` (R, 2), world frame.
        ref_vel: Reference velocities ``ṙ_d`` (R, 2), world frame.
        ref_heading: Reference headings ``φ_d`` (R,).
        ref_rate: Reference heading rates ``φ̇_d`` (R,).
        robot: The robot model the controller assumes.
        gains: ``K_r`` and ``K_φ``.
    """
    b = pose.shape[0]
    rot_t = np.empty((b, 2, 2))  # R(φ)ᵀ: world → body
    # The world-frame vectors R(φ)ᵀ turns, ṙ_d and K_r e_r, stacked (2, B, 2, 1): one np.matmul
    # turns both and one more maps both by J_lv⁺, each (2, 2)·(2, 1) and (n, 2)·(2, 1) product
    # still its own BLAS call on the same operands (numpy loops over the stacked axes).
    world = np.empty((2, b, 2, 1))
    e_r, e_phi, heading = np.empty((b, 2)), np.empty(b), np.empty((b, 2))
    q_head = np.empty((b, 2, robot.n_wheels))
    controller_operands(
        pose, cos, sin, rows, ref_pos, ref_vel, ref_heading, ref_rate, robot.J_w_pinv[:, 0],
        gains.K_phi, rot_t, e_r, world[0, :, :, 0], e_phi, heading, q_head,
    )  # fmt: skip
    np.matmul(gains.K_r_matrix, e_r[:, :, None], out=world[1])
    body = np.matmul(rot_t, world)
    return ControllerTerms(e_r, e_phi, body, heading, np.matmul(robot.J_lv_pinv, body), q_head)


def controller_products(
    pose: FloatArray,
    cos: FloatArray,
    sin: FloatArray,
    rows: IntArray,
    ref_pos: FloatArray,
    ref_vel: FloatArray,
    ref_heading: FloatArray,
    ref_rate: FloatArray,
    robot: OmniRobot,
    gains: Gains,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The tracking law's contributions for a batch, before they are ordered by priority.

    The arguments are :func:`controller_terms`'s.

    Returns:
        ``J_lv⁺ R(φ)ᵀ ṙ_d`` (B, n), ``J_lv⁺ R(φ)ᵀ K_r e_r`` (B, n) and the heading tasks
        ``J_w⁺ φ̇_d``, ``J_w⁺ K_φ e_φ`` (B, 2, n).
    """
    terms = controller_terms(
        pose, cos, sin, rows, ref_pos, ref_vel, ref_heading, ref_rate, robot, gains
    )
    return terms.q_pos[0, :, :, 0], terms.q_pos[1, :, :, 0], terms.q_head


def controller_contributions(
    pose: FloatArray,
    ref_position: FloatArray,
    ref_velocity: FloatArray,
    ref_heading: FloatArray,
    ref_rate: FloatArray,
    robot: OmniRobot,
    gains: Gains,
    position_first: bool = True,
    cos_sin: tuple[FloatArray, FloatArray] | None = None,
) -> FloatArray:
    """The tracking law's four tasks for a batch of robots, eqs. (30)-(33) or (36)-(39).

    :func:`controller_products` (robot ``b`` at reference row ``b``), ordered by
    :func:`controller_tasks`. :meth:`TrackingController.contributions
    <omni_gym.control.controller.TrackingController.contributions>` is this on a batch of one.

    Args:
        pose: Measured poses ``(x, y, φ)``, (B, 3).
        ref_position: ``r_d`` (B, 2), world frame.
        ref_velocity: ``ṙ_d`` (B, 2), world frame.
        ref_heading: ``φ_d`` (B,).
        ref_rate: ``φ̇_d`` (B,).
        robot: The robot model the controller assumes.
        gains: ``K_r`` and ``K_φ``.
        position_first: Eqs. (30)-(33) order, else (36)-(39).
        cos_sin: ``cos φ`` and ``sin φ`` if already computed (else ``math.cos``, ``math.sin``
            of each heading, the C library's, as the compiled kernels compute them).

    Returns:
        Contributions (B, 4, n).
    """
    b = pose.shape[0]
    if cos_sin is None:
        phi = pose[:, 2].tolist()
        cos_sin = np.array([math.cos(p) for p in phi]), np.array([math.sin(p) for p in phi])
    q_pos_ff, q_pos_fb, q_head = controller_products(
        pose, *cos_sin, np.arange(b), ref_position, ref_velocity, ref_heading, ref_rate,
        robot, gains,
    )  # fmt: skip
    out = np.empty((b, 4, robot.n_wheels))
    controller_tasks(q_pos_ff, q_pos_fb, q_head, position_first, out)
    return out


@jit
def controller_operands(
    pose: FloatArray,
    cos: FloatArray,
    sin: FloatArray,
    rows: IntArray,
    ref_pos: FloatArray,
    ref_vel: FloatArray,
    ref_heading: FloatArray,
    ref_rate: FloatArray,
    pw: FloatArray,
    k_phi: float,
    rot_t: FloatArray,
    e_r: FloatArray,
    ref_v: FloatArray,
    e_phi: FloatArray,
    heading: FloatArray,
    q_head: FloatArray,
) -> None:
    """The elementwise part of the tracking law for a batch: the operands of its products.

    For robot ``b`` at reference row ``rows[b]``: ``R(φ)ᵀ`` (``cos φ``, ``sin φ`` given), the
    position error ``e_r = r_d − r`` (eq. 16), the reference velocity ``ṙ_d``, the heading error
    ``e_φ = wrap(φ_d − φ)`` (eq. 17), the heading targets ``φ̇_d``, ``K_φ e_φ`` and the heading
    tasks ``J_w⁺ φ̇_d``, ``J_w⁺ (K_φ e_φ)`` (:func:`controller_terms` multiplies the rest).

    Args:
        pose: Measured poses ``(x, y, φ)`` (B, 3).
        cos: ``cos φ`` (B,).
        sin: ``sin φ`` (B,).
        rows: Each robot's row in the reference arrays (B,).
        ref_pos: Reference positions (R, 2), world frame.
        ref_vel: Reference velocities (R, 2), world frame.
        ref_heading: Reference headings (R,).
        ref_rate: Reference heading rates (R,).
        pw: ``J_w⁺`` as a vector (n,).
        k_phi: ``K_φ``.
        rot_t: Out: ``R(φ)ᵀ`` (B, 2, 2).
        e_r: Out: ``r_d − r`` (B, 2).
        ref_v: Out: ``ṙ_d`` (B, 2).
        e_phi: Out: ``wrap(φ_d − φ)`` (B,).
        heading: Out: ``φ̇_d`` and ``K_φ e_φ`` (B, 2).
        q_head: Out: the heading feed-forward and feedback contributions (B, 2, n).
    """
    for b in range(pose.shape[0]):
        k = rows[b]
        c, s = cos[b], sin[b]
        rot_t[b, 0, 0], rot_t[b, 0, 1], rot_t[b, 1, 0], rot_t[b, 1, 1] = c, s, -s, c
        e_r[b, 0], e_r[b, 1] = ref_pos[k, 0] - pose[b, 0], ref_pos[k, 1] - pose[b, 1]
        ref_v[b, 0], ref_v[b, 1] = ref_vel[k, 0], ref_vel[k, 1]
        e = wrap_angle(ref_heading[k] - pose[b, 2])
        ff, fb = ref_rate[k], k_phi * e
        e_phi[b], heading[b, 0], heading[b, 1] = e, ff, fb
        for i in range(pw.shape[0]):
            q_head[b, 0, i] = pw[i] * ff
            q_head[b, 1, i] = pw[i] * fb


@jit_inline
def controller_task_rows(
    q_pos_ff: FloatArray,
    q_pos_fb: FloatArray,
    q_head: FloatArray,
    position_first: bool,
    out: FloatArray,
) -> None:
    """The four tasks of every robot into ``out[b, 0:4]`` by :func:`task_rows` (eqs. 30-39)."""
    pos, head = task_rows(position_first)
    for b in range(out.shape[0]):
        for i in range(out.shape[2]):
            out[b, pos, i] = q_pos_ff[b, i]
            out[b, pos + 1, i] = q_pos_fb[b, i]
            out[b, head, i] = q_head[b, 0, i]
            out[b, head + 1, i] = q_head[b, 1, i]


@jit
def controller_tasks(
    q_pos_ff: FloatArray,
    q_pos_fb: FloatArray,
    q_head: FloatArray,
    position_first: bool,
    out: FloatArray,
) -> None:
    """:func:`controller_task_rows` for Python callers, ``out`` (B, 4, n)."""
    controller_task_rows(q_pos_ff, q_pos_fb, q_head, position_first, out)
