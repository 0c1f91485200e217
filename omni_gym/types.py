"""The array type aliases shared by the package (one definition each)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["BoolArray", "FloatArray", "IntArray", "ObsArray"]

#: float64 arrays: every physical quantity inside the package.
FloatArray = NDArray[np.float64]
#: Boolean masks and flags.
BoolArray = NDArray[np.bool_]
#: Indices and counts.
IntArray = NDArray[np.int64]
#: Observations (float32, as the spaces declare them).
ObsArray = NDArray[np.float32]
