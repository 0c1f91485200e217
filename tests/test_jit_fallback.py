"""Without numba's kernels (``OMNI_GYM_JIT=0``) the interpreted paths give the same bits."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from omni_gym.compiler import JIT_ENABLED

ROOT = Path(__file__).resolve().parents[1]
#: The test files that compare the batched physics and envs with the single ones bit for bit,
#: and the safety layer's properties.
EQUIVALENCE_TESTS = (
    "tests/sim/test_batch.py",
    "tests/sim/test_energy.py",
    "tests/sim/test_speed_loop.py",
    "tests/envs/test_vector.py",
    "tests/integrations/test_sb3.py",
    "tests/control/test_safety.py",
    "tests/control/test_golden.py",
)


@pytest.mark.skipif(not JIT_ENABLED, reason="this run already is the interpreted one")
def test_interpreted_fallback_passes_the_equivalence_tests() -> None:
    env = {**os.environ, "OMNI_GYM_JIT": "0"}
    cmd = [sys.executable, "-m", "pytest", "-o", "addopts=", "-q", "-x", "-p", "no:cacheprovider"]
    result = subprocess.run(
        [*cmd, *EQUIVALENCE_TESTS], cwd=ROOT, env=env, capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]
    assert " passed" in result.stdout
