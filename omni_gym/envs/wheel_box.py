"""The wheels' reachable box of a control period and the safety layer's certificate in it.

With the option ``wheel_accel_limit_rad_s2`` (issue 11) each wheel reaches in one period ``T``
only ``[lo_i, hi_i] = [max(−q̇_max, r_i − a_i T), min(q̇_max, r_i + a_i T)]`` around its
measured speed ``r_i``. A measured speed beyond ``±q̇_max`` (a wheel spun up while sliding, or
the speed loop's overshoot) is clipped to the limit first, so that ``lo ≤ r ≤ hi`` always holds
(the command then brings such a wheel back towards the limit). A robot whose box is the whole
``±q̇_max`` on every wheel (``a_i T`` large against its speeds) is certified velocity-only, the
paper, so a huge acceleration limit gives the velocity-only results bit for bit. The layer's
(the model robot's) ``q̇_max`` is the one used, as :meth:`SafetyLayer.certify` uses it.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

from omni_gym.control.bounds import reference_changes
from omni_gym.control.safety import SafetyLayer
from omni_gym.control.safety_kernels import (
    COMPILED_STRATEGIES,
    certify_box_compiled,
    certify_compiled,
)
from omni_gym.control.tasks import check_finite
from omni_gym.envs.config import EnvConfig
from omni_gym.model.robot import OmniRobot
from omni_gym.sim.accel import wheel_accel_limit
from omni_gym.sim.params import PhysicsParams
from omni_gym.types import BoolArray, FloatArray

#: A batch's certificate: ``(qdot (B, n), scales (B, T), correction (B,), intervened (B,))``.
CertifiedRows = tuple[FloatArray, FloatArray, FloatArray, BoolArray]

__all__ = [
    "CertifiedRows",
    "accel_step",
    "box_kwargs",
    "certify_boxes",
    "certify_mixed",
    "certify_velocity_only",
    "full_boxes",
    "wheel_box",
    "with_bounds",
]


def accel_step(
    cfg: EnvConfig, robot: OmniRobot, params: PhysicsParams, mode: str
) -> FloatArray | None:
    """Each wheel's speed change per period ``a_i T`` (rad/s, (n,)), None without the option.

    Raises:
        ValueError: With the option in the ``direct`` mode (``OmniTrack-v0``), which has no
            layer to certify in the box.
    """
    option = cfg.wheel_accel_limit_rad_s2
    if option is None:
        return None
    if mode == "direct":
        raise ValueError(
            "wheel_accel_limit_rad_s2 needs the safety layer (OmniTrackSafe-v0 or "
            "OmniTrackResidual-v0); OmniTrack-v0 sends its twist to the actuators unfiltered"
        )
    if option == "auto":
        accel = wheel_accel_limit(robot, params)
    else:
        accel = np.full(robot.n_wheels, float(option))
    return accel * params.control_period_s


def wheel_box(speeds: FloatArray, step: FloatArray, limit: float) -> FloatArray:
    """The boxes ``(r, lo, hi)`` (N, 3, n) around the measured ``speeds`` (N, n), see the module."""
    r = np.clip(speeds, -limit, limit)
    return np.stack([r, np.maximum(-limit, r - step), np.minimum(limit, r + step)], axis=1)


def full_boxes(box: FloatArray, limit: float) -> BoolArray:
    """Per robot (N,), whether its box is the whole ``±q̇_max`` (certified velocity-only)."""
    full: BoolArray = np.all((box[:, 1] == -limit) & (box[:, 2] == limit), axis=1)
    return full


def box_kwargs(box: FloatArray, full: BoolArray) -> list[dict[str, Any]]:
    """Per robot, the certify keywords: none for a full box (velocity-only), else its box.

    Args:
        box: The boxes (N, 3, n) of :func:`wheel_box`.
        full: :func:`full_boxes`.

    Returns:
        ``{}`` or ``{"bounds": (lo, hi), "current": r}`` per robot.
    """
    return [
        {} if full[b] else {"bounds": (box[b, 1], box[b, 2]), "current": box[b, 0]}
        for b in range(box.shape[0])
    ]


def certify_boxes(layer: SafetyLayer, q: FloatArray, box: FloatArray) -> CertifiedRows:
    """The layer's certificate of the stacks ``q`` (B, T, n) in their boxes (B, 3, n), batched.

    What :meth:`SafetyLayer.certify_contributions` does with ``bounds`` and ``current`` for one
    stack (the first four rows the layer's tasks, which carry the current speeds), for every row
    in one compiled call; the kernels run row by row, so a row's bits do not depend on the
    batch. Not for ``sns`` (its layer runs per row).

    Returns:
        ``(qdot (B, n), scales (B, T), correction (B,), intervened (B,))``.
    """
    rows, tasks, n = q.shape
    q = np.ascontiguousarray(q)
    changes = reference_changes(q, box[:, 0], layer.carriers())
    check_finite(changes, "the tasks' changes from current")
    qdot, scales, raw = np.empty((rows, n)), np.empty((rows, tasks)), np.empty((rows, n))
    correction, intervened = np.empty(rows), np.empty(rows, dtype=np.bool_)
    certify_box_compiled(
        q, changes, np.ascontiguousarray(box), layer.robot.wheel_speed_limit_rad_s,
        COMPILED_STRATEGIES[layer.strategy], sys.version_info >= (3, 12),
        qdot, scales, raw, correction, intervened,
    )  # fmt: skip
    return qdot, scales, correction, intervened


def with_bounds(
    box: FloatArray | None, certified: tuple[FloatArray, dict[str, Any]]
) -> tuple[FloatArray, dict[str, Any]]:
    """The env's certificate with the boxes ``(lo, hi)`` (N, 2, n) in its report."""
    assert box is not None
    certified[1]["bounds"] = box[:, 1:]
    return certified


def certify_velocity_only(layer: SafetyLayer, q: FloatArray) -> CertifiedRows:
    """The layer's velocity-only certificate (``±q̇_max``) of the stacks ``q`` (B, T, n), batched.

    :meth:`SafetyLayer.certify_contributions` without bounds for every row, in one compiled
    call; not for ``sns``. The layer's ``q̇_max`` is used, as ``layer.certify`` uses it.

    Returns:
        ``(qdot (B, n), scales (B, T), correction (B,), intervened (B,))``.
    """
    check_finite(q, "qdots")  # saturate_batch's check
    rows, tasks, n = q.shape
    qdot, scales = np.empty((rows, n)), np.empty((rows, tasks))
    correction, intervened = np.empty(rows), np.empty(rows, dtype=np.bool_)
    certify_compiled(
        np.ascontiguousarray(q), layer.robot.wheel_speed_limit_rad_s,
        COMPILED_STRATEGIES[layer.strategy], sys.version_info >= (3, 12),
        qdot, scales, correction, intervened, np.empty((rows, n)),
    )  # fmt: skip
    return qdot, scales, correction, intervened


def certify_mixed(
    layer: SafetyLayer,
    q: FloatArray,
    box: FloatArray | None,
    full: BoolArray | None,
) -> CertifiedRows:
    """The robots with a full box get the velocity-only certificate, the others the box's.

    Each robot's stack is certified once, by the kernel its box calls for; the kernels run row
    by row, so a robot's bits do not depend on which others share the call.

    Args:
        layer: The safety layer (not ``sns``).
        q: The stacks (N, T, n).
        box: The boxes (N, 3, n).
        full: :func:`full_boxes`.

    Returns:
        ``(qdot (N, n), scales (N, T), correction (N,), intervened (N,))``.
    """
    assert box is not None and full is not None
    if full.all():
        return certify_velocity_only(layer, q)
    if not full.any():
        return certify_boxes(layer, q, box)
    rows, tasks, n = q.shape
    out: CertifiedRows = (
        np.empty((rows, n)),
        np.empty((rows, tasks)),
        np.empty(rows),
        np.empty(rows, dtype=np.bool_),
    )
    for pick, part in (
        (np.flatnonzero(full), certify_velocity_only(layer, q[full])),
        (np.flatnonzero(~full), certify_boxes(layer, q[~full], box[~full])),
    ):
        for whole, values in zip(out, part, strict=True):
            whole[pick] = values
    return out
