"""The compiled entry point of a kernel for fixed argument types: a call without numba's dispatch.

A call of a compiled kernel from Python first types every argument and looks the signature up
(numba's dispatcher), then unboxes the arguments and runs the machine code. For a kernel of
twenty arrays called ten times a control period with arguments of the same types every time
(:meth:`omni_gym.sim.batch.BatchOmniPhysics.step`'s walled substeps), the typing is about two
thirds of the call. :func:`entry_point` resolves it once: it returns the machine code's own
Python entry (numba's ``CompileResult.entry_point``) for the types of the given arguments,
compiling (or loading from the cache) that signature if needed. Interpreted
(``OMNI_GYM_JIT=0``), the kernel itself.

The caller must pass arguments of exactly those types to the entry point ever after (the same
dtypes, dimensions, layouts and flags): it does not check them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, cast

from omni_gym.compiler import JIT_ENABLED

__all__ = ["entry_point"]


def entry_point(kernel: Callable[..., Any], args: Sequence[Any]) -> Callable[..., Any]:
    """The compiled entry of ``kernel`` for the types of ``args`` (or ``kernel`` interpreted).

    Args:
        kernel: A kernel decorated with :data:`omni_gym.compiler.jit`.
        args: Arguments of the types the entry will be called with.

    Returns:
        A callable taking such arguments and returning what ``kernel`` returns.
    """
    if not JIT_ENABLED:
        return kernel
    dispatcher: Any = kernel
    types = tuple(dispatcher.typeof_pyval(a) for a in args)
    if types not in dispatcher.overloads:
        dispatcher.compile(types)
    return cast(Callable[..., Any], dispatcher.overloads[types].entry_point)
