"""The leaderboard's Markdown tables and numbers, from results in their JSON form.

A result is :meth:`omni_gym.benchmark.evaluation.EvaluationResult.as_dict` (``env_id``,
``seeds``, ``episodes``, ``mean``, ``std``), as ``leaderboard.json`` holds it. The leaderboard
(:mod:`agents.leaderboard`) and the README's generated sections (:mod:`agents.readme`) both
format through this module, so a number reads the same in both.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

#: A result in its JSON form, and results by (entry name, scenario key).
Result = Mapping[str, Any]
Results = Mapping[tuple[str, str], Result]

#: Every metric a table can show: its header and format ("sig" = 3 significant digits,
#: "fix1"/"fix2" = fixed decimals, "pct" = percent of the mean, "max" = worst episode).
METRIC_COLUMNS: dict[str, tuple[str, str]] = {
    "rms_pos_m": ("RMS pos [m]", "sig"),
    "final_pos_m": ("final pos [m]", "sig"),
    "rms_heading_rad": ("RMS heading [rad]", "sig"),
    "final_heading_rad": ("final heading [rad]", "sig"),
    "settling_time_s": ("settling HP [s]", "fix2"),
    "settled": ("settled", "pct"),
    "peak_cmd_ratio": ("peak ‖q̇‖∞/q̇max", "max"),
    "clip_frac": ("clipped steps", "pct"),
    "intervention_rate": ("safety active", "pct"),
    "slip_frac": ("slipping steps", "pct"),
    "torque_sat_frac": ("torque-saturated", "pct"),
    "direction_error_rad": ("Δq̇ direction error [rad]", "sig"),
    "episode_return": ("return", "fix1"),
}


def columns(*metrics: str) -> tuple[tuple[str, str, str], ...]:
    """The columns ``(header, metric, format)`` of a table of ``metrics``, in that order."""
    return tuple((METRIC_COLUMNS[m][0], m, METRIC_COLUMNS[m][1]) for m in metrics)


#: Columns of the per-scenario tables: every metric.
DETAIL_COLUMNS: tuple[tuple[str, str, str], ...] = columns(*METRIC_COLUMNS)
#: Header of the per-scenario tables.
TABLE_HEADER = ("entry", "env", *(c[0] for c in DETAIL_COLUMNS))
#: The overview tables: (title, metric), one row per entry and one column per scenario.
OVERVIEW_METRICS = (
    ("RMS position error [m]", "rms_pos_m"),
    ("RMS heading error [rad]", "rms_heading_rad"),
)


def number(x: float, kind: str = "sig") -> str:
    """A number as the tables print it (``kind`` as in :data:`DETAIL_COLUMNS`)."""
    if kind == "fix1":
        return f"{x:.1f}"
    if kind == "fix2":
        return f"{x:.2f}"
    if abs(x) < 5e-5:  # below 0.05 mm / 0.05 mrad: print 0, not 1.8e-10
        return "0"
    return f"{x:#.3g}" if abs(x) >= 1e-3 else f"{x:.1e}"


def worst_peak(result: Result) -> float:
    """The largest peak ‖q̇‖∞/q̇_max of the result's episodes."""
    return max(float(e["peak_cmd_ratio"]) for e in result["episodes"])


def cell(result: Result, metric: str, kind: str) -> str:
    """One table cell: mean ± std, a percentage of the mean, or the worst episode's peak."""
    if kind == "pct":
        return f"{100 * result['mean'][metric]:.0f} %"
    if kind == "max":
        return f"{worst_peak(result):.3f}"
    return f"{number(result['mean'][metric], kind)} ± {number(result['std'][metric], kind)}"


def overview_table(
    results: Results, entries: Sequence[str], scenarios: Sequence[str], metric: str
) -> list[str]:
    """Mean ± std of ``metric`` per entry (rows) and scenario key (columns); best in bold."""
    lines = [
        "| entry | env | " + " | ".join(scenarios) + " |",
        "|---|---|" + "---|" * len(scenarios),
    ]
    for name in entries:
        cells = []
        env_id = ""
        for s in scenarios:
            r = results.get((name, s))
            if r is None:
                cells.append("–")
                continue
            env_id = r["env_id"]
            best = min(results[(x, s)]["mean"][metric] for x in entries if (x, s) in results)
            text = cell(r, metric, "sig")
            cells.append(f"**{text}**" if r["mean"][metric] == best else text)
        lines.append(f"| {name} | {env_id} | " + " | ".join(cells) + " |")
    return lines


def detail_rows(
    results: Results,
    entries: Sequence[str],
    scenario: str,
    columns: Sequence[tuple[str, str, str]] = DETAIL_COLUMNS,
    *,
    env_column: bool = True,
) -> list[str]:
    """One row per entry that ran on ``scenario``: its name, its env, the ``columns``.

    No header; ``env_column=False`` leaves out the env.
    """
    rows = []
    for name in entries:
        r = results.get((name, scenario))
        if r is not None:
            cells = [name, *([r["env_id"]] if env_column else [])]
            cells += [cell(r, metric, kind) for _, metric, kind in columns]
            rows.append("| " + " | ".join(cells) + " |")
    return rows


def scenario_table(
    results: Results, entries: Sequence[str], scenario: str, columns: Sequence[tuple[str, str, str]]
) -> list[str]:
    """A Markdown table of ``entries`` on ``scenario``, named in its corner, without the env."""
    header = [f"| {scenario} | " + " | ".join(c[0] for c in columns) + " |"]
    header.append("|---|" + "---|" * len(columns))
    return header + detail_rows(results, entries, scenario, columns, env_column=False)


__all__ = [
    "DETAIL_COLUMNS",
    "METRIC_COLUMNS",
    "OVERVIEW_METRICS",
    "TABLE_HEADER",
    "Result",
    "Results",
    "cell",
    "columns",
    "detail_rows",
    "number",
    "overview_table",
    "scenario_table",
    "worst_peak",
]
