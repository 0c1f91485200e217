"""The README's section on the robot families (issue 10), rendered from the leaderboard file.

The scenarios on the four-wheel robots (``mecanum_figure_eight-v0``, ``omni4_heading_error-v0``,
``mecanum_low_grip-v0``) run every classical strategy and the model trained on that robot. With
four wheels for three chassis velocities, wheel speeds outside the range of the inverse
kinematics make the wheels fight, which shows as slip; the per-wheel ``clip`` is the one
strategy that produces such commands. This module writes those scenarios' tables and what they
show, every number from ``docs/leaderboard.json``.
"""

from __future__ import annotations

import textwrap
from typing import TYPE_CHECKING

from agents import leaderboard_tables as tables

if TYPE_CHECKING:  # agents.readme imports this module
    from agents.readme import Board

#: The table's columns (:func:`tables.columns`).
ROBOT_COLUMNS = tables.columns(
    "rms_pos_m", "final_pos_m", "rms_heading_rad", "clip_frac", "slip_frac", "episode_return"
)
#: The one strategy whose wheel speeds may leave the range of the inverse kinematics.
INCONSISTENT = "clip"
#: Line width of the generated prose (the README's own).
WIDTH = 96


def velocity_only(board: Board) -> list[str]:
    """The classical entries with the paper's velocity limits only (no acceleration box)."""
    return [
        e["name"]
        for e in board.kind("classical")
        if "wheel_accel_limit_rad_s2" not in e["env_kwargs"]
    ]


def robot_scenarios(board: Board, default: str) -> list[tuple[str, str]]:
    """(scenario, robot) of every scenario that is not on the ``default`` robot."""
    return [
        (s, robot)
        for robot, scens in board.robot_groups().items()
        if robot != default
        for s in scens
    ]


def robot_table(board: Board, scenario: str) -> list[str]:
    """One scenario's table: the velocity-only classical entries and the models that ran."""
    models = [e["name"] for e in board.kind("model") if scenario in board.scenarios_of(e["name"])]
    names = [*velocity_only(board), *models]
    return tables.scenario_table(board.results, names, scenario, ROBOT_COLUMNS)


def _slip_finding(board: Board, scenario: str) -> str:
    classical = velocity_only(board)
    strategy = {e["name"]: e["strategy"] for e in board.kind("classical")}
    clip = [n for n in classical if strategy[n] == INCONSISTENT]
    consistent = [n for n in classical if strategy[n] != INCONSISTENT]
    final = max(board.mean(n, scenario, "final_pos_m") for n in classical)
    return (
        f"On `{scenario}` the wheels slip on {board.pct_range(scenario, clip, 'slip_frac')} of "
        f"the steps with `{INCONSISTENT}` (which clips on "
        f"{board.pct_range(scenario, clip, 'clip_frac')}), against "
        f"{board.pct_range(scenario, consistent, 'slip_frac')} with the consistent strategies; "
        f"every classical entry ends within {tables.number(final)} m of the reference."
    )


def _model_finding(board: Board, scenario: str, model: str) -> str:
    classical = velocity_only(board)
    best = min(classical, key=lambda n: board.mean(n, scenario, "rms_pos_m"))
    mine = board.mean(model, scenario, "rms_pos_m")
    rank = sum(board.mean(n, scenario, "rms_pos_m") < mine for n in classical)
    return (
        f"`{model}` on `{scenario}`: RMS position {board.text(model, scenario, 'rms_pos_m')} m, "
        f"{rank} of {len(classical)} classical entries lower (best `{best}`, "
        f"{board.text(best, scenario, 'rms_pos_m')} m); slipping steps "
        f"{tables.cell(board.result(model, scenario), 'slip_frac', 'pct')}."
    )


def robots_section(board: Board, default: str) -> str:
    """The other robots' scenarios: one table each and what they show, from the file.

    Raises:
        ValueError: If the file has no scenario on a robot other than ``default``.
    """
    scens = robot_scenarios(board, default)
    if not scens:
        raise ValueError(f"the leaderboard file has no scenario on a robot other than {default!r}")
    intro = (
        "Mean ± std over each scenario's evaluation seeds; the classical entries velocity-only "
        "(the `box` entries are in the section on torque and traction limits), and the model "
        "trained on the scenario's robot. *slipping steps*: share of steps with a wheel "
        "slipping more than 1 cm/s at its contact."
    )
    blocks = [textwrap.fill(intro, WIDTH)]
    blocks += ["\n".join(robot_table(board, s)) for s, _ in scens]
    bullets = [_slip_finding(board, s) for s, _ in scens]
    for e in board.kind("model"):
        bullets += [
            _model_finding(board, s, e["name"])
            for s, _ in scens
            if s in board.scenarios_of(e["name"])
        ]
    listed = [textwrap.fill(f"- {b}", WIDTH, subsequent_indent="  ") for b in bullets]
    blocks.append("What it shows, honestly:\n\n" + "\n".join(listed))
    return "\n\n".join(blocks)


__all__ = ["ROBOT_COLUMNS", "robot_scenarios", "robot_table", "robots_section", "velocity_only"]
