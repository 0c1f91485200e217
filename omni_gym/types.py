"""The array type aliases shared by the package: float64 inside, in SI units and radians."""

import numpy as np
from numpy.typing import NDArray

#: Any float64 array: states, wheel speeds, Jacobians.
FloatArray = NDArray[np.float64]
#: Float32 arrays at the observation boundary (Gymnasium's and stable-baselines3's convention).
Float32Array = NDArray[np.float32]
#: One observation, float32.
ObsArray = NDArray[np.float32]
#: A batch of observations ``(n_envs, obs_dim)``, float32.
ObsBatch = NDArray[np.float32]
#: Boolean masks (per robot, per wheel).
BoolArray = NDArray[np.bool_]
#: Integer index arrays.
IntArray = NDArray[np.int64]
#: An RGB frame ``(H, W, 3)``.
Frame = NDArray[np.uint8]

__all__ = ["BoolArray", "Float32Array", "FloatArray", "Frame", "IntArray", "ObsArray", "ObsBatch"]
