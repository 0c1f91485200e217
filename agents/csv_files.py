"""CSV output: evaluation results as rows, rows as a file."""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any


def result_rows(entry_name: str, result: Any) -> list[dict[str, Any]]:
    """One flat row per episode of an evaluation result (for CSV)."""
    rows = []
    for seed, m in zip(result.seeds, result.episodes, strict=True):
        rows.append({"entry": entry_name, "scenario": result.scenario, "seed": seed, **m.as_dict()})
    return rows


def write_csv(
    rows: Sequence[Mapping[str, Any]], path: str | Path, fieldnames: Sequence[str] | None = None
) -> Path:
    """Write rows of equal keys as CSV (its folder is created).

    Args:
        rows: The rows.
        path: The file.
        fieldnames: The columns, written as a header even without rows; by default the first
            row's keys, and an empty file without rows.

    Returns:
        The file's path.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    columns = list(rows[0]) if fieldnames is None and rows else fieldnames
    with out.open("w", newline="", encoding="utf-8") as f:
        if columns is not None:
            w = csv.DictWriter(f, fieldnames=list(columns))
            w.writeheader()
            w.writerows(rows)
    return out


__all__ = [
    "result_rows",
    "write_csv",
]
