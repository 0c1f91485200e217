"""numba, where installed: the switch and the decorators the compiled kernels share.

Compiled and interpreted code give the same bits (``docs/architecture.md``, "One source per
formula" and "No implicit fused multiply-add"; ``math`` calls CPython's C library). Without
numba, or with ``OMNI_GYM_JIT=0`` set before ``omni_gym`` is imported, all runs interpreted.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
from collections.abc import Callable, Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any, cast

__all__ = [
    "JIT_ENABLED",
    "blas_dot2",
    "blas_dot3",
    "drop_stale_caches",
    "entry_point",
    "fma",
    "jit",
    "jit_inline",
]

#: The file beside the package's caches that records the sources they were compiled from.
SOURCES_STAMP = "numba-sources.sha256"

# Intel's SVML would vectorize loops of math functions with its own implementations, which are
# not the C library's to the last bit; numba reads this before it is first imported.
os.environ.setdefault("NUMBA_DISABLE_INTEL_SVML", "1")

numba: Any
try:  # pragma: no cover - exercised by whichever environment the tests run in
    import numba
except ImportError:  # pragma: no cover
    numba = None

#: Whether compiled kernels are used (numba importable and ``OMNI_GYM_JIT`` not ``"0"``).
JIT_ENABLED: bool = numba is not None and os.environ.get("OMNI_GYM_JIT", "1") != "0"


def drop_stale_caches(package: Path) -> bool:
    """Delete the numba caches under ``package`` if any of its sources changed since the last call.

    numba checks a cached function against its own file only. The path, size and modification
    time of every ``.py`` file (what numba records of one) are digested into
    :data:`SOURCES_STAMP` in the package's ``__pycache__``; a package whose ``__pycache__``
    cannot be written (a read-only install) is left alone.

    Returns:
        Whether caches were dropped (the digest differed or none was recorded).
    """
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        st = path.stat()
        digest.update(f"{path.relative_to(package)}:{st.st_size}:{st.st_mtime_ns};".encode())
    stamp = package / "__pycache__" / SOURCES_STAMP
    with contextlib.suppress(OSError):  # first run, or no cache folder yet (no bytecode)
        if stamp.read_text() == digest.hexdigest():
            return False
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


def _compiler(**options: Any) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Compile with numba without fast-math, cached on disk, else (no writable place) in memory."""

    def compile_(func: Callable[..., Any]) -> Callable[..., Any]:
        if not JIT_ENABLED:
            return func
        try:
            compiled = numba.njit(cache=True, fastmath=False, **options)(func)
        except RuntimeError:  # "cannot cache function ...: no locator available"
            compiled = numba.njit(cache=False, fastmath=False, **options)(func)
        return cast(Callable[..., Any], compiled)

    return compile_


#: numba's compiler without fast-math (no reordering, no FMA), cached on disk; or the identity.
jit = _compiler()
#: :data:`jit` for helpers that compiled callers inline (numba's ``inline="always"``; see
#: ``docs/architecture.md``, "Hot loops inside the helper"). Python calls one as any kernel.
jit_inline = _compiler(inline="always")


def fma(a: float, b: float, c: float) -> float:
    """``a·b + c`` with one rounding (IEEE 754 fusedMultiplyAdd), in Python floats.

    Interpreted, the exact value is formed with :class:`fractions.Fraction` and rounded once
    (to nearest, ties to even); compiled kernels call LLVM's ``llvm.fma.f64``, the same bits.
    Non-finite operands follow IEEE; an exact zero from non-zero terms is ``+0``.
    """
    a, b, c = float(a), float(b), float(c)
    if not (math.isfinite(a) and math.isfinite(b)) or a == 0.0 or b == 0.0:
        return a * b + c  # the product is exact (±0, ±inf or NaN)
    if not math.isfinite(c):
        return c
    exact = Fraction(a) * Fraction(b) + Fraction(c)
    if exact == 0:
        return 0.0
    try:
        return float(exact)  # int / int, correctly rounded
    except OverflowError:
        return math.inf if exact > 0 else -math.inf


if JIT_ENABLED:
    from llvmlite import ir  # type: ignore[import-untyped]
    from numba.core import types as _nb_types
    from numba.core.errors import TypingError
    from numba.extending import intrinsic, overload

    @intrinsic
    def _llvm_fma(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
        sig = _nb_types.float64(_nb_types.float64, _nb_types.float64, _nb_types.float64)

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            d = ir.DoubleType()
            fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
            return builder.call(fn, args)

        return sig, codegen

    @overload(fma, inline="always")
    def _fma_compiled(a: Any, b: Any, c: Any) -> Any:
        if not all(t == _nb_types.float64 for t in (a, b, c)):
            raise TypingError(f"fma takes three float64, got {a}, {b}, {c}")

        def impl(a: Any, b: Any, c: Any) -> Any:  # the typing signature's annotations
            return _llvm_fma(a, b, c)  # type: ignore[call-arg]  # typingctx is numba's

        return impl


@jit_inline
def blas_dot2(a0: float, a1: float, x0: float, x1: float) -> float:
    """``a0·x0 + a1·x1`` rounded as ``np.matmul`` of a row of two by a column (OpenBLAS's gemv).

    ``0 + fma(a0, x0, a1·x1)``: the second product, the first fused onto it, added to a zeroed
    output (so an exact zero is ``+0``). Found on numpy 2.4's scipy-openblas 0.3.31 (Haswell
    kernels, x86-64 with FMA); the tests compare it with ``np.matmul`` wherever they run.
    """
    return 0.0 + fma(a0, x0, a1 * x1)


@jit_inline
def blas_dot3(a0: float, a1: float, a2: float, x0: float, x1: float, x2: float) -> float:
    """``a0·x0 + a1·x1 + a2·x2`` rounded as ``np.matmul`` of a row of three by a column.

    :func:`blas_dot2` of the first two terms without its zero, the third fused onto it:
    ``0 + fma(a2, x2, fma(a0, x0, a1·x1))``.
    """
    return 0.0 + fma(a2, x2, fma(a0, x0, a1 * x1))


def entry_point(kernel: Callable[..., Any], args: Sequence[Any]) -> Callable[..., Any]:
    """The compiled entry of ``kernel`` for the types of ``args`` (or ``kernel`` interpreted).

    It skips the dispatcher's typing of every argument (two thirds of a walled substep's call)
    and checks nothing: the caller must pass arguments of exactly those types (dtypes,
    dimensions, layouts and flags) ever after.

    Args:
        kernel: A kernel decorated with :data:`omni_gym.compiler.jit`.
        args: Arguments of the types the entry will be called with.
    """
    if not JIT_ENABLED:
        return kernel
    dispatcher: Any = kernel
    types = tuple(dispatcher.typeof_pyval(a) for a in args)
    if types not in dispatcher.overloads:
        dispatcher.compile(types)
    return cast(Callable[..., Any], dispatcher.overloads[types].entry_point)
