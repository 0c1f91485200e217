"""omni_gym.compiler: the numba switch and its cache fallback."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from omni_gym.compiler import JIT_ENABLED, blas_dot2, blas_dot3, fma, jit

PACKAGE = Path(__file__).resolve().parents[1] / "omni_gym"


@pytest.mark.skipif(not JIT_ENABLED, reason="numba kernels disabled")
def test_import_works_where_numba_cannot_cache(tmp_path: Path) -> None:
    """A read-only install without a writable cache directory compiles in memory instead."""
    copy = tmp_path / "omni_gym"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    for folder in [copy, *(p for p in copy.rglob("*") if p.is_dir())]:
        (folder / "__pycache__").write_text("not a folder")  # numba cannot cache next to it
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE")}
    env.update(HOME="/proc/nowhere", XDG_CACHE_HOME="/proc/nowhere", PYTHONPATH=str(tmp_path))
    code = (
        "import numpy as np, omni_gym.compiler as j, omni_gym.sim.physics as p;"
        "import omni_gym.model.robot as r;"
        "print(j.JIT_ENABLED);"
        "s = p.OmniPhysics(r.OmniRobot.paper()); s.step([3.0, 3.0, 3.0]); print(s.pose[2] < 0)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["True", "True"]


@pytest.mark.skipif(not JIT_ENABLED, reason="numba kernels disabled")
def test_an_edit_of_an_inlined_helpers_file_recompiles_its_callers(tmp_path: Path) -> None:
    """After an edit of :mod:`omni_gym.sim.traction` alone, ``free_periods`` runs the new code.

    numba's own check of ``periods.py``'s cache would pass (that file is unchanged), so without
    :func:`~omni_gym.compiler.drop_stale_caches` the second run would load the first run's
    machine code and repeat its pose.
    """
    copy = tmp_path / "omni_gym"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE")}
    env.update(PYTHONPATH=str(tmp_path))
    code = (
        "import omni_gym.sim.physics as p, omni_gym.model.robot as r;"
        "s = p.OmniPhysics(r.OmniRobot.paper()); s.step([3.0, -2.0, 1.0]); print(repr(s.pose[0]))"
    )

    def run() -> str:
        out = subprocess.run(
            [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True
        )
        assert out.returncode == 0, out.stderr[-2000:]
        return out.stdout.strip()

    before = run()
    assert list(copy.rglob("periods.free_periods-*.nbi")), "the first run cached nothing"
    traction = copy / "sim" / "traction.py"
    source = traction.read_text()
    force = "    fx = mh * ((ca * bx - sa * by) - vx)"
    assert force in source
    traction.write_text(source.replace(force, "    fx = 2.0 * mh * ((ca * bx - sa * by) - vx)"))
    assert run() != before


def test_drop_stale_caches_keeps_fresh_caches_and_drops_stale_ones(tmp_path: Path) -> None:
    """Caches survive while the sources stand still, and go when one changes.

    The package starts without a ``__pycache__`` folder, as under ``PYTHONDONTWRITEBYTECODE``,
    where an earlier version could not record the sources and so dropped the caches at every
    import.
    """
    from omni_gym.compiler import SOURCES_STAMP, drop_stale_caches

    package = tmp_path / "pkg"
    (package / "sub" / "__pycache__").mkdir(parents=True)
    source = package / "sub" / "kernels.py"
    source.write_text("x = 1\n")
    first = package / "sub" / "__pycache__" / "kernels.f-1.py311.nbi"
    first.write_text("old")
    assert drop_stale_caches(package)  # nothing recorded yet: drop and record
    assert not first.exists() and (package / "__pycache__" / SOURCES_STAMP).is_file()
    fresh = package / "sub" / "__pycache__" / "kernels.f-1.py311.nbc"
    fresh.write_text("compiled from the recorded sources")
    assert not drop_stale_caches(package)
    assert not drop_stale_caches(package)
    assert fresh.exists()
    stat = source.stat()
    os.utime(source, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000))
    assert drop_stale_caches(package)
    assert not fresh.exists()


@jit
def _fma_rows(x: np.ndarray, out: np.ndarray) -> None:
    for i in range(x.shape[0]):
        out[i] = fma(x[i, 0], x[i, 1], x[i, 2])


@jit
def _blas_rows(a: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    for b in range(a.shape[0]):
        for i in range(a.shape[1]):
            if a.shape[2] == 2:
                out[b, i] = blas_dot2(a[b, i, 0], a[b, i, 1], x[b, 0], x[b, 1])
            else:
                out[b, i] = blas_dot3(a[b, i, 0], a[b, i, 1], a[b, i, 2], x[b, 0], x[b, 1], x[b, 2])


def test_fma_rounds_once() -> None:
    """Python's exact fma, and the kernels' (``llvm.fma.f64``), on the same inputs."""
    assert fma(0.1, 10.0, -1.0) == 2.0**-54
    assert 0.1 * 10.0 - 1.0 == 0.0  # two roundings lose what one keeps
    assert math.copysign(1.0, fma(-0.0, 1.0, 0.0)) == 1.0  # -0 + 0 = +0
    assert math.copysign(1.0, fma(-0.0, 1.0, -0.0)) == -1.0
    assert math.copysign(1.0, fma(2.0, 3.0, -6.0)) == 1.0  # an exact zero is +0
    assert fma(1e308, 10.0, -math.inf) == -math.inf  # the exact product is finite
    assert fma(1e308, 10.0, 0.0) == math.inf
    assert math.isnan(fma(math.inf, 0.0, 1.0))
    rng = np.random.default_rng(3)
    x = rng.normal(0, 1, (20_000, 3)) * rng.choice([1e-300, 1e-5, 1.0, 1e5, 1e300], (20_000, 3))
    x[:2000] = rng.normal(0, 1, (2000, 3))
    x[:2000, 2] = -x[:2000, 0] * x[:2000, 1]  # cancellation: the product's rounding error
    x[2000:2100] = 0.0
    expected = np.array([fma(*row) for row in x.tolist()])
    got = np.empty(len(x))
    _fma_rows(x, got)
    assert got.tobytes() == expected.tobytes()


@pytest.mark.parametrize(("m", "k"), [(2, 2), (3, 2), (4, 2), (3, 3), (4, 3)])
def test_blas_dots_round_as_numpys_matmul(m: int, k: int) -> None:
    """Rows of two or three by a column, as the tracking law and the residual multiply them."""
    rng = np.random.default_rng(m * 10 + k)
    b = 100_000
    a = rng.normal(0, 1, (b, m, k)) * rng.choice([1e-3, 1.0, 1e3], (b, 1, 1))
    a[rng.random((b, m, k)) < 0.05] = 0.0
    x = rng.normal(0, 1, (b, k))
    x[rng.random((b, k)) < 0.05] = 0.0
    x[rng.random((b, k)) < 0.02] = -0.0
    got = np.empty((b, m))
    _blas_rows(a, x, got)
    assert got.tobytes() == np.matmul(a, x[:, :, None])[:, :, 0].tobytes()
