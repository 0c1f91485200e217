"""The README's section on the acceleration box (issue 11), rendered from the leaderboard file.

On the box scenarios (``sharp_corners-v0``, ``low_grip-v0``) the leaderboard runs each strategy
of the cascade velocity-only (``paper/position``, on ``OmniTrack-v0``) and certified against the
wheels' reachable box of each period (``paper/position box``, ``wheel_accel_limit_rad_s2="auto"``
on the residual env with a zero residual). This module writes their comparison table and the
sentences about it, every number from ``docs/leaderboard.json``.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from typing import TYPE_CHECKING

from agents import leaderboard_tables as tables

if TYPE_CHECKING:  # agents.readme imports this module
    from agents.readme import Board

#: The scenarios that compare velocity-only with the box.
BOX_SCENARIOS = ("sharp_corners-v0", "low_grip-v0")
#: The strategies compared (those whose certificate the box extension keeps consistent).
BOX_STRATEGIES = ("paper", "margin", "sns")
#: The suffix of a box entry's name.
BOX_SUFFIX = " box"
#: The table's columns (:func:`tables.columns`).
BOX_COLUMNS = tables.columns(
    "rms_pos_m",
    "rms_heading_rad",
    "settling_time_s",
    "settled",
    "slip_frac",
    "torque_sat_frac",
    "direction_error_rad",
)
#: Line width of the generated prose (the README's own).
WIDTH = 96


def box_pairs(board: Board) -> list[tuple[str, str]]:
    """(velocity-only entry, box entry) for every strategy and priority the file has both of."""
    names = set(board.names)
    return [
        (e["name"], e["name"] + BOX_SUFFIX)
        for e in board.kind("classical")
        if e["strategy"] in BOX_STRATEGIES
        and not e["env_kwargs"]
        and e["name"] + BOX_SUFFIX in names
    ]


def box_table(board: Board, scenario: str, pairs: Sequence[tuple[str, str]]) -> list[str]:
    """One scenario's table: each velocity-only entry followed by its box entry."""
    names = [n for pair in pairs for n in pair]
    return tables.scenario_table(board.results, names, scenario, BOX_COLUMNS)


def _count(board: Board, scenario: str, pairs: Sequence[tuple[str, str]], metric: str) -> int:
    """How many pairs the box improves (lowers) ``metric`` in, on ``scenario``."""
    return sum(board.mean(b, scenario, metric) < board.mean(v, scenario, metric) for v, b in pairs)


def _scenario_finding(board: Board, scenario: str, pairs: Sequence[tuple[str, str]]) -> str:
    n = len(pairs)
    velocity = [v for v, _ in pairs]
    boxed = [b for _, b in pairs]
    pos = _count(board, scenario, pairs, "rms_pos_m")
    head = _count(board, scenario, pairs, "rms_heading_rad")
    direction = _count(board, scenario, pairs, "direction_error_rad")
    best_gain = min(
        pairs,
        key=lambda p: (
            board.mean(p[1], scenario, "rms_pos_m") / board.mean(p[0], scenario, "rms_pos_m")
        ),
    )
    worst_loss = max(
        pairs,
        key=lambda p: (
            board.mean(p[1], scenario, "rms_pos_m") / board.mean(p[0], scenario, "rms_pos_m")
        ),
    )
    unsettled = [b for b in boxed if board.mean(b, scenario, "settled") < 1.0]
    gains = board.mean(best_gain[1], scenario, "rms_pos_m") < board.mean(
        best_gain[0], scenario, "rms_pos_m"
    )
    text = (
        f"On `{scenario}` the box lowers the RMS position error for {pos} of the {n} "
        f"strategy/priority pairs and the RMS heading error for {head}; the "
        f"{'biggest gain' if gains else 'smallest loss'} is "
        f"`{best_gain[1]}` ({board.text(best_gain[1], scenario, 'rms_pos_m')} m against "
        f"{board.text(best_gain[0], scenario, 'rms_pos_m')} m velocity-only)"
    )
    if board.mean(worst_loss[1], scenario, "rms_pos_m") > board.mean(
        worst_loss[0], scenario, "rms_pos_m"
    ):
        text += (
            f", the biggest loss `{worst_loss[1]}` "
            f"({board.text(worst_loss[1], scenario, 'rms_pos_m')} m against "
            f"{board.text(worst_loss[0], scenario, 'rms_pos_m')} m)"
        )
    text += (
        f". Slipping steps: {board.pct_range(scenario, velocity, 'slip_frac')} velocity-only, "
        f"{board.pct_range(scenario, boxed, 'slip_frac')} in the box; torque-saturated "
        f"wheel-substeps: {board.pct_range(scenario, velocity, 'torque_sat_frac')} and "
        f"{board.pct_range(scenario, boxed, 'torque_sat_frac')}. The Δq̇ direction error is "
        f"smaller in the box for {direction} of the {n} pairs"
    )
    if unsettled:
        listed = ", ".join(
            f"`{b}` ({100 * board.mean(b, scenario, 'settled'):.0f} % of its episodes)"
            for b in unsettled
        )
        text += f"; in the box these settle in only part of the episodes: {listed}"
    return text + "."


def box_section(board: Board) -> str:
    """The box comparison: one table per box scenario and what it shows, from the file.

    Raises:
        ValueError: If the file has no velocity-only/box pair, or lacks a box scenario's
            result of one (naming it).
    """
    pairs = box_pairs(board)
    if not pairs:
        raise ValueError(
            "the leaderboard file has no pair of a classical entry and its box entry "
            f"('<name>{BOX_SUFFIX}'); entries: {', '.join(board.names)}"
        )
    for scenario in BOX_SCENARIOS:
        for v, b in pairs:
            board.result(v, scenario)
            board.result(b, scenario)
    n_seeds = sorted({len(board.result(b, s)["seeds"]) for _, b in pairs for s in BOX_SCENARIOS})
    intro = (
        f"Mean ± std over {'/'.join(map(str, n_seeds))} seeds; each entry velocity-only, then "
        f"the same strategy and priority in the box (`{BOX_SUFFIX.strip()}`). *settling HP*: "
        "time to settle of the high-priority task; *torque-saturated*: share of wheel-substeps "
        "with a motor at ±τ_max; *Δq̇ direction error*: angle between the realised and the "
        "commanded change of the wheel speeds, over the steps whose command changes."
    )
    blocks = [textwrap.fill(intro, WIDTH)]
    blocks += ["\n".join(box_table(board, s, pairs)) for s in BOX_SCENARIOS]
    bullets = [
        textwrap.fill(f"- {_scenario_finding(board, s, pairs)}", WIDTH, subsequent_indent="  ")
        for s in BOX_SCENARIOS
    ]
    blocks.append("What it shows, honestly:\n\n" + "\n".join(bullets))
    return "\n\n".join(blocks)


__all__ = [
    "BOX_COLUMNS",
    "BOX_SCENARIOS",
    "BOX_STRATEGIES",
    "BOX_SUFFIX",
    "box_pairs",
    "box_section",
    "box_table",
]
