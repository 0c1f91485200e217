"""The references array: every reference point of a batch's episodes as one row of floats.

The envs keep the sampled references of all robots in one array, one row per point, columns
``REF_*``, which the compiled kernels take as one operand; this module owns the layout.
"""

from __future__ import annotations

import numpy as np

from omni_gym.compiler import jit_inline
from omni_gym.control.trajectories import ReferenceSample
from omni_gym.types import FloatArray

__all__ = [
    "REF_COLUMNS",
    "REF_HEADING",
    "REF_RATE",
    "REF_VX",
    "REF_VY",
    "REF_X",
    "REF_Y",
    "reference_columns",
    "reference_point",
    "reference_positions",
    "reference_rows",
]

#: Columns of the references array: position ``r_d``, velocity ``ṙ_d`` (world frame), heading
#: ``φ_d`` and heading rate ``φ̇_d``.
REF_X, REF_Y, REF_VX, REF_VY, REF_HEADING, REF_RATE = range(6)
#: Number of columns of the references array.
REF_COLUMNS = 6


def reference_rows(
    position: FloatArray, velocity: FloatArray, heading: FloatArray, rate: FloatArray
) -> FloatArray:
    """References ``r_d``, ``ṙ_d`` (R, 2), ``φ_d``, ``φ̇_d`` (R,) as rows (R, REF_COLUMNS)."""
    rows = np.empty((len(heading), REF_COLUMNS))
    rows[:, REF_X : REF_Y + 1] = position
    rows[:, REF_VX : REF_VY + 1] = velocity
    rows[:, REF_HEADING] = heading
    rows[:, REF_RATE] = rate
    return rows


def reference_point(row: FloatArray, t: float = 0.0) -> ReferenceSample:
    """The reference point in one row of the references array, as a sample at time ``t``."""
    return ReferenceSample(
        t, row[REF_X : REF_Y + 1], row[REF_VX : REF_VY + 1], float(row[REF_HEADING]),
        float(row[REF_RATE])
    )  # fmt: skip


def reference_positions(rows: FloatArray) -> FloatArray:
    """The positions ``r_d`` (R, 2) of rows of the references array (a view)."""
    return rows[:, REF_X : REF_Y + 1]


@jit_inline
def reference_columns(ref: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Views ``r_d``, ``ṙ_d`` (R, 2), ``φ_d``, ``φ̇_d`` (R,) of references (R, REF_COLUMNS)."""
    return (
        ref[:, REF_X : REF_Y + 1],
        ref[:, REF_VX : REF_VY + 1],
        ref[:, REF_HEADING],
        ref[:, REF_RATE],
    )
