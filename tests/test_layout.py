"""The test tree itself: pytest's default import mode needs every test file name to be unique."""

from collections import Counter
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def test_no_two_test_files_share_a_name() -> None:
    names = Counter(p.name for p in TESTS.rglob("test_*.py"))
    shared = sorted(n for n, count in names.items() if count > 1)
    assert not shared, f"test files sharing a name (pytest cannot collect both): {shared}"
