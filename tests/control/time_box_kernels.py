"""Kernel time of the velocity-only path before and after box bounds, in one run.

Not a test: a measurement for the record (issue 11: the symmetric default must not get slower).
Give it the kernels module of the commit before boxes::

    git show 0a1c9f7:omni_gym/control/safety_kernels.py > /tmp/old_safety_kernels.py
    PYTHONPATH=$PWD python tests/control/time_box_kernels.py /tmp/old_safety_kernels.py

It times ``certify_compiled`` (what the envs call: batches of 1 and 256 robots, four tasks, three
wheels; the new one builds the box ``±q̇_max`` inside) and ``saturate_compiled`` (the kernel
alone, the new one given the box) of both modules, interleaved, best of many short runs, and
prints new/old.
"""

from __future__ import annotations

import importlib
import os
import sys
import timeit
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

from omni_gym.control import safety_kernels as new


def _load(path: str) -> object:
    """Import the file as a module of its own name (numba's cache needs an importable one)."""
    folder, name = os.path.split(os.path.abspath(path))
    sys.path.insert(0, folder)
    return importlib.import_module(name.removesuffix(".py"))


def _best(call: Callable[[], object], number: int, repeats: int) -> float:
    """Best time per call over many short runs: on a shared machine the short ones run alone."""
    call()  # compile
    return min(timeit.timeit(call, number=number) / number for _ in range(repeats))


def main(path: str) -> None:
    old: Any = _load(path)
    rng = np.random.default_rng(0)
    for rows in (1, 256):
        q = np.ascontiguousarray(rng.normal(0.0, 6.0, (rows, 4, 3)))
        qdot, scales, caps, raw = (np.empty((rows, k)) for k in (3, 4, 4, 3))
        corr, flag = np.empty(rows), np.empty(rows, dtype=bool)
        c1 = np.full(rows, 8.7)
        box = new.symmetric_box(c1, 3)
        number = 200 if rows == 1 else 10
        for name, code in new.COMPILED_STRATEGIES.items():
            cert = (code, True, qdot, scales, corr, flag, raw)
            pairs = {
                "certify_compiled": (
                    partial(old.certify_compiled, q, 8.7, *cert),
                    partial(new.certify_compiled, q, 8.7, *cert),
                ),
                "saturate_compiled": (
                    partial(old.saturate_compiled, q, c1, code, qdot, scales, caps),
                    partial(new.saturate_compiled, q, box, code, qdot, scales, caps),
                ),
            }
            for what, (f_old, f_new) in pairs.items():
                t_old, t_new = float("inf"), float("inf")
                for _ in range(3):  # interleaved, so both see the same load
                    t_old = min(t_old, _best(f_old, number, 200))
                    t_new = min(t_new, _best(f_new, number, 200))
                print(
                    f"B={rows:3d} {name:8s} {what:17s} old {t_old * 1e6:7.2f} us  "
                    f"new {t_new * 1e6:7.2f} us  new/old {t_new / t_old:5.2f}"
                )


if __name__ == "__main__":
    main(sys.argv[1])
