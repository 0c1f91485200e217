r"""Reference results from scratch: publish a reference sweep, render its tables and findings.

Example::

    python -m agents.sweep configs/sweeps/reference.yaml --cpus 2 --out runs/sweeps/reference
    python -m agents.reference_results runs/sweeps/reference     # publish it, rewrite the README

A reference sweep (``configs/sweeps/reference.yaml``) trains PPO, SAC and TD3 from scratch on
``OmniTrack-v0`` and ``OmniTrackSafe-v0`` over seeds, and evaluates each trial's chosen model on
the leaderboard scenarios (:mod:`agents.sweep_trial`). Publishing copies what the README needs
into committed files next to it:

- ``docs/reference_results.json``: the sweep's trials (identity, budget, times, the training
  run's last evaluation, the pooled and per-scenario evaluation means);
- ``docs/reference/learning_curves.png``: the sweep's learning curves (mean over seeds, band
  from the lowest to the highest seed);
- ``docs/reference_results.md``: the tables, rendered from that file and from
  ``docs/leaderboard.json`` (the classical entries on the same scenarios and seeds);

and the README's ``reference`` section is rendered from the same two files
(:mod:`agents.readme`), so neither can disagree with them. Mean ± std are over the seeds of a
grid point (``ddof=0``, as the leaderboard's and ``summary.md``'s).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from agents import leaderboard_tables as tables
from agents.cli import CLI_ERRORS, cli_error
from agents.config_checks import ConfigError
from agents.sweep_trial import ATTEMPTS_FILE, RESULT_FILE
from agents.yaml_io import read_json, read_yaml

if TYPE_CHECKING:  # agents.readme imports this module
    from agents.readme import Board

#: The committed files, relative to the README's folder.
REFERENCE_FILE = Path("docs/reference_results.json")
REFERENCE_DOC = Path("docs/reference_results.md")
REFERENCE_CURVES = Path("docs/reference/learning_curves.png")
#: The classical entry of ``ClassicalPolicy``'s defaults (the paper's gains, strategy and
#: priority), the one the issue's from-scratch trial was measured against.
CLASSICAL = "paper/position"
#: The pooled metrics: (header, key, format as in :data:`tables.DETAIL_COLUMNS`).
POOLED_COLUMNS = (
    ("final training eval return", "final_eval_return", "fix1"),
    ("return", "eval_return", "fix1"),
    ("RMS pos [m]", "rms_pos_m", "sig"),
    ("RMS heading [rad]", "rms_heading_rad", "sig"),
)
#: The per-scenario tables: (title, metric of the evaluation, lower is better).
SCENARIO_METRICS = (
    ("RMS position error [m]", "rms_pos_m", True),
    ("RMS heading error [rad]", "rms_heading_rad", True),
    ("Return", "episode_return", False),
)
#: Line width of the generated prose (the README's own).
WIDTH = 96
#: The trial keys kept in the published file.
TRIAL_KEYS = (
    "trial",
    "env_steps",
    "wall_time_s",
    "trial_time_s",
    "final_eval_return",
    "eval_return",
    "rms_pos_m",
    "rms_heading_rad",
    "attempts",
    "scenarios",
)


def collect(sweep_dir: Path, config: str) -> dict[str, Any]:
    """The publishable record of a finished reference sweep.

    Args:
        sweep_dir: The sweep's ``--out`` folder (``sweep.yaml``, ``trials/``).
        config: The sweep config's path as a user runs it (recorded for the docs).

    Raises:
        ConfigError: If the folder is not a sweep's, or a trial has not finished (naming it).
    """
    resolved = read_yaml(sweep_dir / "sweep.yaml") if (sweep_dir / "sweep.yaml").is_file() else None
    if not isinstance(resolved, Mapping) or "trials" not in resolved:
        raise ConfigError(f"{str(sweep_dir)!r} is not a sweep folder (no sweep.yaml with trials)")
    trials = []
    starts, ends = [], []
    for name, spec in resolved["trials"].items():
        result = read_json(sweep_dir / "trials" / name / RESULT_FILE, missing_ok=True)
        if result is None:
            raise ConfigError(
                f"trial {name!r} of {str(sweep_dir)!r} has not finished; run the sweep with "
                "--resume first"
            )
        attempts = read_json(sweep_dir / "trials" / name / ATTEMPTS_FILE, missing_ok=True) or {}
        first = attempts.get("attempts", [{}])[0].get("started_unix")
        if first is not None:
            starts.append(float(first))
            ends.append(float(first) + float(result["trial_time_s"]))
        trials.append(
            {
                "point": spec["point"],
                "algo": spec["config"]["algo"],
                "env_id": spec["config"]["env_id"],
                "seed": spec["seed"],
                "total_timesteps": spec["total_timesteps"],
                **{k: result[k] for k in TRIAL_KEYS},
            }
        )
    return {
        "sweep": resolved.get("name", sweep_dir.name),
        "config": config,
        "sweep_time_s": round(max(ends) - min(starts), 1) if starts else None,
        "trials": trials,
    }


def points(payload: Mapping[str, Any]) -> list[str]:
    """The grid points, in the file's order."""
    return list(dict.fromkeys(t["point"] for t in payload["trials"]))


def _trials(payload: Mapping[str, Any], point: str) -> list[Mapping[str, Any]]:
    return [t for t in payload["trials"] if t["point"] == point]


def _label(payload: Mapping[str, Any], point: str) -> str:
    """``PPO on OmniTrack-v0``."""
    t = _trials(payload, point)[0]
    return f"{t['algo']} on {t['env_id']}"


def _stats(values: Sequence[float]) -> tuple[float, float]:
    return float(np.mean(values)), float(np.std(values))


def _cell(values: Sequence[float], kind: str) -> str:
    m, s = _stats(values)
    return f"{tables.number(m, kind)} ± {tables.number(s, kind)}"


def point_mean(payload: Mapping[str, Any], point: str, scenario: str, metric: str) -> float:
    """The mean over a point's seeds of one scenario's evaluation mean."""
    return _stats([t["scenarios"][scenario][metric] for t in _trials(payload, point)])[0]


def scenarios(payload: Mapping[str, Any]) -> list[str]:
    """The evaluation scenarios, in the file's order."""
    return list(payload["trials"][0]["scenarios"])


def pooled_table(payload: Mapping[str, Any]) -> list[str]:
    """One row per grid point: budget, training time and the pooled evaluation, mean ± std."""
    head = ["grid point", "seeds", "env steps", "training time [s]"]
    head += [h for h, _, _ in POOLED_COLUMNS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for point in points(payload):
        ts = _trials(payload, point)
        cells = [
            _label(payload, point),
            str(len(ts)),
            f"{ts[0]['total_timesteps']:,}",
            f"{np.mean([t['wall_time_s'] for t in ts]):.0f}",
        ]
        cells += [_cell([t[key] for t in ts], kind) for _, key, kind in POOLED_COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _best_classical(board: Board, scenario: str, metric: str, lower: bool) -> str:
    names = [e["name"] for e in board.kind("classical") if (e["name"], scenario) in board.results]
    pick = min if lower else max
    return pick(names, key=lambda n: board.mean(n, scenario, metric))


def scenario_table(payload: Mapping[str, Any], board: Board, metric: str, lower: bool) -> list[str]:
    """Grid points and two classical entries (rows) against the scenarios (columns)."""
    scens = scenarios(payload)
    lines = ["| entry | " + " | ".join(scens) + " |", "|---|" + "---|" * len(scens)]
    kind = "fix1" if metric == "episode_return" else "sig"
    for point in points(payload):
        cells = [
            _cell([t["scenarios"][s][metric] for t in _trials(payload, point)], kind) for s in scens
        ]
        lines.append(f"| {_label(payload, point)} | " + " | ".join(cells) + " |")
    cells = [tables.cell(board.result(CLASSICAL, s), metric, kind) for s in scens]
    lines.append(f"| classical `{CLASSICAL}` | " + " | ".join(cells) + " |")
    best = []
    for s in scens:
        name = _best_classical(board, s, metric, lower)
        best.append(f"{tables.cell(board.result(name, s), metric, kind)} (`{name}`)")
    lines.append("| best classical entry | " + " | ".join(best) + " |")
    return lines


def _ratio_text(ratio: float) -> str:
    return f"{ratio:.2f} ×"


def findings(payload: Mapping[str, Any], board: Board) -> list[str]:
    """What learning from scratch reaches against the classical entries, from the numbers."""
    scens = scenarios(payload)
    out = []
    for env_id in dict.fromkeys(t["env_id"] for t in payload["trials"]):
        mine = [p for p in points(payload) if _trials(payload, p)[0]["env_id"] == env_id]
        best = min(
            mine,
            key=lambda p: np.mean([point_mean(payload, p, s, "rms_pos_m") for s in scens]),
        )
        ratios = {
            s: point_mean(payload, best, s, "rms_pos_m") / board.mean(CLASSICAL, s, "rms_pos_m")
            for s in scens
        }
        beats = [s for s in scens if ratios[s] < 1.0]
        worst = max(scens, key=lambda s: ratios[s])
        head = {
            s: point_mean(payload, best, s, "rms_heading_rad")
            / board.mean(CLASSICAL, s, "rms_heading_rad")
            for s in scens
        }
        text = (
            f"On `{env_id}` the best from-scratch agent on RMS position (mean over the "
            f"scenarios) is {_trials(payload, best)[0]['algo']}: its RMS position error is "
            f"{_ratio_text(min(ratios.values()))} to {_ratio_text(max(ratios.values()))} that of "
            f"the classical `{CLASSICAL}` (lower than it on {len(beats)} of {len(scens)} "
            f"scenarios{': ' + ', '.join(f'`{s}`' for s in beats) if beats else ''}), and its "
            f"RMS heading error {_ratio_text(min(head.values()))} to "
            f"{_ratio_text(max(head.values()))}. It falls shortest on `{worst}`."
        )
        out.append(text)
    spread = max(
        points(payload),
        key=lambda p: _stats([t["eval_return"] for t in _trials(payload, p)])[1],
    )
    m, s = _stats([t["eval_return"] for t in _trials(payload, spread)])
    out.append(
        f"Seeds matter: the widest spread of the pooled evaluation return is "
        f"{_label(payload, spread)}'s, {m:.1f} ± {s:.1f}."
    )
    return out


def _intro(payload: Mapping[str, Any]) -> str:
    ts = payload["trials"]
    seeds = sorted({t["seed"] for t in ts})
    minutes = (
        f" in {payload['sweep_time_s'] / 60:.0f} minutes on this project's 2-core machine"
        if payload.get("sweep_time_s")
        else ""
    )
    return (
        f"From scratch (no warm start), {len(points(payload))} grid points × seeds "
        f"{', '.join(map(str, seeds))}: `python -m agents.sweep {payload['config']} --cpus 2` "
        f"ran its {len(ts)} trials{minutes}. Each trial's chosen model is evaluated on "
        f"{len(scenarios(payload))} of the leaderboard's scenarios (those of the tables) with "
        "their evaluation seeds; the classical rows are those of `docs/leaderboard.json` on the "
        "same scenarios and seeds. Mean ± std: for the agents over the training seeds (of each "
        "trial's mean over its episodes), for the classical rows over the episodes."
    )


def reference_section(payload: Mapping[str, Any], board: Board) -> str:
    """The README's section: the pooled table and the findings."""
    blocks = [textwrap.fill(_intro(payload), WIDTH), "\n".join(pooled_table(payload))]
    bullets = [
        textwrap.fill(f"- {f}", WIDTH, subsequent_indent="  ") for f in findings(payload, board)
    ]
    blocks.append("What it shows, honestly:\n\n" + "\n".join(bullets))
    blocks.append(
        f"Per scenario against the classical entries: [`{REFERENCE_DOC}`]({REFERENCE_DOC}); "
        f"learning curves: [`{REFERENCE_CURVES}`]({REFERENCE_CURVES})."
    )
    return "\n\n".join(blocks)


def reference_markdown(payload: Mapping[str, Any], board: Board) -> str:
    """``docs/reference_results.md``, rendered from the two results files."""
    lines = [
        "# Reference results from scratch",
        "",
        "<!-- generated by python -m agents.reference_results; do not edit -->",
        "",
        textwrap.fill(_intro(payload), WIDTH),
        "",
        *pooled_table(payload),
        "",
        "*final training eval return*: the training run's last periodic evaluation (on its "
        "training scenarios); the other columns: the chosen model on the leaderboard scenarios, "
        "pooled over their episodes.",
        "",
        f"![learning curves]({REFERENCE_CURVES.relative_to('docs')})",
        "",
    ]
    for title, metric, lower in SCENARIO_METRICS:
        lines += [f"## {title}", "", *scenario_table(payload, board, metric, lower), ""]
    lines += ["## What it shows", ""]
    lines += [
        textwrap.fill(f"- {f}", WIDTH, subsequent_indent="  ") for f in findings(payload, board)
    ]
    lines += ["", "## Trials", ""]
    head = ["trial", "env steps", "training time [s]", "attempts", "return", "RMS pos [m]"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for t in payload["trials"]:
        lines.append(
            f"| {t['trial']} | {t['env_steps']:,} | {t['wall_time_s']:.0f} | {t['attempts']} | "
            f"{t['eval_return']:.1f} | {tables.number(t['rms_pos_m'])} |"
        )
    return "\n".join(lines) + "\n"


def publish(sweep_dir: Path, readme: Path, config: str) -> list[Path]:
    """Write the committed files of a finished sweep next to the README; rewrite the README.

    Returns:
        The written files.
    """
    from agents.readme import LEADERBOARD_FILE, Board, update_readme

    payload = collect(sweep_dir, config)
    base = readme.parent
    board = Board.from_payload(read_json(base / LEADERBOARD_FILE), str(LEADERBOARD_FILE))
    for s in scenarios(payload):
        board.result(CLASSICAL, s)  # a clear error before anything is written
    target = base / REFERENCE_FILE
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(json.dumps(payload, indent=1) + "\n", encoding="utf-8")
    written = [target]
    curves = sweep_dir / "learning_curves.png"
    if curves.is_file():
        (base / REFERENCE_CURVES).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(curves, base / REFERENCE_CURVES)
        written.append(base / REFERENCE_CURVES)
    doc = base / REFERENCE_DOC
    doc.write_text(reference_markdown(payload, board), encoding="utf-8")
    written.append(doc)
    update_readme(readme)
    return written


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(
        prog="python -m agents.reference_results",
        description="Publish a finished reference sweep next to the README "
        f"({REFERENCE_FILE}, {REFERENCE_DOC}, {REFERENCE_CURVES}) and rewrite the README.",
    )
    p.add_argument("sweep_dir", help="the sweep's --out folder, e.g. runs/sweeps/reference")
    p.add_argument("--readme", default="README.md", help="the README (README.md)")
    p.add_argument(
        "--config",
        default="configs/sweeps/reference.yaml",
        help="the sweep config as the docs name it (configs/sweeps/reference.yaml)",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    """Publish; returns the exit code (2 on bad input)."""
    args = build_parser().parse_args(argv)
    try:
        written = publish(Path(args.sweep_dir), Path(args.readme), args.config)
    except (*CLI_ERRORS, KeyError) as exc:
        return cli_error(exc)
    print("wrote " + ", ".join(map(str, written)))
    return 0


__all__ = [
    "CLASSICAL",
    "REFERENCE_CURVES",
    "REFERENCE_DOC",
    "REFERENCE_FILE",
    "build_parser",
    "collect",
    "findings",
    "main",
    "point_mean",
    "points",
    "pooled_table",
    "publish",
    "reference_markdown",
    "reference_section",
    "scenario_table",
    "scenarios",
]


if __name__ == "__main__":
    sys.exit(main())
