"""numba, where installed: the switch and the decorator the compiled kernels share.

The compiled kernels (:mod:`omni_gym.sim.traction` and the others) perform the same IEEE
operations in the same order as the interpreted code they replace: numba compiles without
fast-math, so LLVM may neither reorder nor fuse them (no FMA contraction), and ``math`` functions
call the same C library as CPython's. They are tested bit for bit against that code.

numba is optional: without it, or with the environment variable ``OMNI_GYM_JIT=0`` set before
``omni_gym`` is imported, everything runs interpreted (same numbers, slower). Compiled code is
cached next to the source (numba's ``cache=True``), so only the first process compiles (a few
seconds).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, cast

__all__ = ["JIT_ENABLED", "jit", "jit_inline"]

# Intel's SVML would vectorize loops of math functions with its own implementations, which are
# not the C library's to the last bit; numba reads this before it is first imported.
os.environ.setdefault("NUMBA_DISABLE_INTEL_SVML", "1")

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


def _compiler(**options: Any) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Compile with numba without fast-math, cached on disk where numba finds a writable place.

    Without one (a read-only install and no writable cache directory) numba refuses
    ``cache=True`` when the function is decorated; the function is then compiled in memory at
    its first call in every process instead.
    """

    def compile_(func: Callable[..., Any]) -> Callable[..., Any]:
        if not JIT_ENABLED:
            return func
        compiled: Callable[..., Any]
        try:
            compiled = numba.njit(cache=True, fastmath=False, **options)(func)
        except RuntimeError:  # "cannot cache function ...: no locator available"
            compiled = numba.njit(cache=False, fastmath=False, **options)(func)
        return cast(Callable[..., Any], compiled)

    return compile_


#: numba's compiler without fast-math (no reordering, no FMA), cached on disk; or the identity.
jit = _compiler()
#: :data:`jit` for helpers that compiled callers inline (numba's ``inline="always"``): a call
#: between compiled functions passes every array as a reference-counted struct, which costs
#: more than a short helper's arithmetic. An inlined call still binds its array arguments anew
#: (an atomic reference-count increment and decrement each), so a helper that a hot loop calls
#: holds that loop itself (:func:`omni_gym.sim.traction.traction_substeps`). Source files of
#: inlined helpers and their callers must be the same, since numba's cache checks only the
#: caller's file.
jit_inline = _compiler(inline="always")
