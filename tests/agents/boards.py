"""Small leaderboard configurations shared by the leaderboard and sweep tests."""

from __future__ import annotations

from typing import Any


def classical(name: str) -> dict[str, str]:
    """The classical entry named ``<strategy>/<priority>``."""
    strategy, priority = name.split("/")
    return {"name": name, "kind": "classical", "strategy": strategy, "priority": priority}


def small_board(*entries: dict[str, str], fig2: list[str]) -> dict[str, Any]:
    """A board of ``entries`` on the scenario ``heading_error`` with seeds 5 and 6."""
    return {
        "scenarios": ["heading_error"],
        "seeds": [5, 6],
        "fig2": {"scenario": "heading_error", "entries": fig2},
        "entries": list(entries),
    }
