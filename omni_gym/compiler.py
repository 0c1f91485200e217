"""numba, where installed: the switch and the decorator the compiled kernels share.

The compiled kernels (:mod:`omni_gym.sim.traction` and the others) perform the same IEEE
operations in the same order as the interpreted code they replace: numba compiles without
fast-math, so LLVM may neither reorder nor fuse them (no FMA contraction), and ``math`` functions
call the same C library as CPython's. They are tested bit for bit against that code.

numba is optional: without it, or with the environment variable ``OMNI_GYM_JIT=0`` set before
``omni_gym`` is imported, everything runs interpreted (same numbers, slower). Compiled code is
cached next to the source (numba's ``cache=True``), so only the first process compiles (a few
seconds). numba checks a cached function against its own source file only, so a kernel that
inlines or calls a helper of another file would keep stale machine code after an edit of that
file; the caches of the whole package are therefore dropped whenever any of its sources changed
(:func:`drop_stale_caches`).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

__all__ = ["JIT_ENABLED", "drop_stale_caches", "jit", "jit_inline"]

#: The file beside the package's caches that records the sources they were compiled from.
SOURCES_STAMP = "numba-sources.sha256"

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


def drop_stale_caches(package: Path) -> bool:
    """Delete the numba caches under ``package`` if any of its sources changed since the last call.

    The sources are recorded by the path, size and modification time of every ``.py`` file
    (what numba records of one), digested into :data:`SOURCES_STAMP` in the package's
    ``__pycache__``. A package whose ``__pycache__`` cannot be written (a read-only install,
    where numba caches elsewhere or in memory) is left alone.

    Args:
        package: The package's folder.

    Returns:
        Whether caches were dropped (the digest differed or none was recorded).
    """
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        st = path.stat()
        digest.update(f"{path.relative_to(package)}:{st.st_size}:{st.st_mtime_ns};".encode())
    stamp = package / "__pycache__" / SOURCES_STAMP
    try:
        if stamp.read_text() == digest.hexdigest():
            return False
    except OSError:
        pass  # first run, or no cache folder yet (Python may not write bytecode)
    try:
        stamp.parent.mkdir(exist_ok=True)
        if not os.access(stamp.parent, os.W_OK):
            return False  # nothing could record the sources: leave the caches be
        for cached in [*package.rglob("*.nbi"), *package.rglob("*.nbc")]:
            cached.unlink(missing_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:
        return False
    return True


if JIT_ENABLED:
    drop_stale_caches(Path(__file__).resolve().parent)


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
#: holds that loop itself (:func:`omni_gym.sim.traction.traction_substeps`). Helpers may live
#: in other files than their callers: :func:`drop_stale_caches` keeps the callers' caches fresh.
jit_inline = _compiler(inline="always")
