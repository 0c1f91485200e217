"""Every strategy's results stay bit for bit those of the commit before box bounds (0a1c9f7).

The digests in ``golden_saturation.json`` cover ``saturate_contributions`` (clip, uniform,
paper, margin, with capacities), ``saturate`` with ``sns``, the safety layer and the classical
controller on ``paper3`` (all strategies, both priorities) and ``omni4`` (all but ``sns``, which
issue 10 changed on purpose), on the seeded inputs of ``golden_cases.py``: with the default
limits and with explicit bounds ``(−q̇_max, q̇_max)`` (the same kernel, issue 11). The interpreted
run (``OMNI_GYM_JIT=0``, ``tests/test_jit_fallback.py``) checks the same digests.
"""

from __future__ import annotations

from golden_cases import compute, digests, stored_digests


def test_default_results_are_bit_identical_to_today() -> None:
    now = digests(compute())
    stored = stored_digests()
    assert now.keys() == stored.keys()
    assert [k for k in stored if now[k] != stored[k]] == []


def test_explicit_velocity_bounds_are_bit_identical_to_today() -> None:
    now = digests(compute(bounds=True))
    stored = stored_digests()
    assert [k for k in stored if now[k] != stored[k]] == []
