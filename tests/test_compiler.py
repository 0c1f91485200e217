"""omni_gym.compiler: the numba switch and its cache fallback."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from omni_gym.compiler import JIT_ENABLED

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
