"""numba, where installed: the switch and the decorator the compiled kernels share.

The compiled kernels (:mod:`omni_gym.physics_jit`, :func:`tanh_array`) perform the same IEEE
operations in the same order as the interpreted code they replace: numba compiles without
fast-math, so LLVM may neither reorder nor fuse them (no FMA contraction), and ``math`` functions
call the same C library as CPython's. They are tested bit for bit against that code.

numba is optional: without it, or with the environment variable ``OMNI_GYM_JIT=0`` set before
``omni_gym`` is imported, everything runs interpreted (same numbers, slower). Compiled code is
cached next to the source (numba's ``cache=True``), so only the first process compiles (a few
seconds).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np

from omni_gym.robot import FloatArray

__all__ = ["JIT_ENABLED", "jit", "jit_inline", "tanh_array"]

numba: Any
try:  # pragma: no cover - exercised by whichever environment the tests run in
    import numba

    _HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    numba = None
    _HAVE_NUMBA = False

#: Whether compiled kernels are used (numba importable and ``OMNI_GYM_JIT`` not ``"0"``).
JIT_ENABLED: bool = _HAVE_NUMBA and os.environ.get("OMNI_GYM_JIT", "1") != "0"


def _identity(func: Callable[..., Any]) -> Callable[..., Any]:
    return func


#: numba's compiler without fast-math (no reordering, no FMA), cached on disk; or the identity.
jit: Callable[[Callable[..., Any]], Callable[..., Any]] = (
    numba.njit(cache=True, fastmath=False) if JIT_ENABLED else _identity
)
#: :data:`jit` for helpers that compiled callers inline (numba's ``inline="always"``): a call
#: between compiled functions passes every array as a reference-counted struct, which costs
#: more than a short helper's arithmetic. Source files of inlined helpers and their callers
#: must be the same, since numba's cache checks only the caller's file.
jit_inline: Callable[[Callable[..., Any]], Callable[..., Any]] = (
    numba.njit(cache=True, fastmath=False, inline="always") if JIT_ENABLED else _identity
)


@jit
def _tanh_into(x: FloatArray, out: FloatArray) -> None:
    for i in range(x.size):
        out[i] = math.tanh(x[i])


def tanh_array(x: FloatArray) -> FloatArray:
    """``math.tanh`` elementwise, to the last bit (numpy's SIMD ``tanh`` may differ from it).

    The C library's ``tanh`` in a compiled loop, or through ``map`` without numba.
    """
    flat = np.ascontiguousarray(x, dtype=np.float64).ravel()
    if not JIT_ENABLED:
        vals = map(math.tanh, flat.tolist())
        return np.fromiter(vals, dtype=np.float64, count=flat.size).reshape(np.shape(x))
    out = np.empty_like(flat)
    _tanh_into(flat, out)
    return out.reshape(np.shape(x))
