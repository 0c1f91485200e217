"""The README's results, generated: its sections between markers, rendered from committed files.

Example::

    python -m agents.readme                 # rewrite README.md's sections from docs/*.json
    python -m agents.readme --check         # exit 1 if README.md differs from those files
    python -m agents.readme --bench results/bench.json   # publish a full bench run, then render

The results the README states come from three committed files next to it:
``docs/leaderboard.json`` (written by ``python -m agents.leaderboard --readme README.md``: the
main job's ``leaderboard.json`` without its wall time), ``docs/bench.json`` (the
``results/bench.json`` of one full ``python -m omni_gym.bench`` run) and
``docs/reference_results.json`` (a reference sweep, published by ``python -m
agents.reference_results``); the shipped-models
table is rendered from each ``models/*/`` folder's ``config.yaml`` and ``summary.json``, and the
scenario table from the scenario registry (:func:`omni_gym.benchmark.scenarios.scenario_table`). A
generated section sits between
``<!-- results:NAME:start -->`` and ``<!-- results:NAME:end -->``; everything else in the README
is left as it is. The sentences about results are written here from the numbers, with the
tables' own formatting, so the prose cannot disagree with the tables.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
import textwrap
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents import leaderboard_tables as tables
from agents.cli import CLI_ERRORS, cli_error
from agents.config_checks import ConfigError
from agents.readme_box import box_section
from agents.readme_models import MODELS_DIR, models_section
from agents.readme_robots import robots_section
from agents.reference_results import REFERENCE_FILE, reference_section
from agents.yaml_io import read_json
from omni_gym.benchmark.scenarios import scenario_table
from omni_gym.envs.config import EnvConfig

#: Where the committed results files lie, relative to the README's folder.
LEADERBOARD_FILE = Path("docs/leaderboard.json")
BENCH_FILE = Path("docs/bench.json")
#: The main job's plots the README shows, copied next to the results file on publishing.
PUBLISHED_PLOTS = ("fig2_paper_circle.png", "rms_pos_m.png", "rms_heading_rad.png")
#: The robot of a scenario whose options name none (the envs' default).
DEFAULT_ROBOT = str(EnvConfig().robot)
#: Line width of the generated prose (the README's own).
WIDTH = 96
MARKER = re.compile(r"<!-- results:([a-z_]+):(start|end) -->")

#: The entries and scenarios the README's prose talks about.
PAPER_GAINS_REFERENCE = "sns/position"  # the best classical entry with the paper's gains
TEACHER = "margin/position K4"  # the retuned controller the learned safe entries imitate
FINE_TUNED = "ppo_safe"  # PPO fine-tuned from that teacher
RESIDUAL = "ppo_residual"
MISMATCH = "calibration_mismatch-v0"
NOISE = "sensor_noise-v0"
#: The rows and columns of the README's mismatch / noise tables (plus every model entry).
DETAIL_CLASSICAL = ("sns/position", "sns/heading", "margin/position K4", "margin/heading K4")
DETAIL_COLUMNS = tables.DETAIL_COLUMNS[:4]
#: The env id on which a model's commands reach the wheels without the safety layer.
UNFILTERED_ENV = "OmniTrack-v0"
#: "As well as": within this fraction of the best learned entry's error.
AS_WELL = 0.02
#: Tolerance of "peak ≤ 1": the safety layer's bound up to floating-point rounding.
PEAK_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Board:
    """A published leaderboard (``docs/leaderboard.json``), indexed for the README's sections.

    Attributes:
        entries: The entries' records (name, kind, strategy, priority, env_kwargs, env_id, ...).
        scenarios: Scenario keys, in the file's order.
        results: Results (JSON form) by (entry name, scenario key).
        robots: The robot of each scenario, from its options in the file (``robot``; the envs'
            default robot where unset).
    """

    entries: tuple[Mapping[str, Any], ...]
    scenarios: tuple[str, ...]
    results: Mapping[tuple[str, str], tables.Result]
    robots: Mapping[str, str]

    @classmethod
    def from_payload(cls, payload: Any, source: str) -> Board:
        """Index a loaded ``leaderboard.json``.

        Raises:
            ValueError: If it lacks the keys of a leaderboard file, naming the source.
        """
        if not isinstance(payload, Mapping) or not all(
            k in payload for k in ("entries", "scenarios", "results")
        ):
            raise ValueError(f"{source} is not a leaderboard file (entries, scenarios, results)")
        old = [e["name"] for e in payload["entries"] if "env_kwargs" not in e]
        if old:
            raise ValueError(
                f"{source} has entries without env_kwargs ({', '.join(old)}): it was written "
                "by an older agents.leaderboard; run the main job again"
            )
        if not isinstance(payload["scenarios"], Mapping):
            raise ValueError(
                f"{source} lists its scenarios without their options: it was written by an "
                "older agents.leaderboard; run the main job again"
            )
        results = {(r["entry"], r["scenario"]): r for r in payload["results"]}
        robots = {
            key: _robot_name(spec.get("env_kwargs", {}).get("robot", DEFAULT_ROBOT))
            for key, spec in payload["scenarios"].items()
        }
        return cls(tuple(payload["entries"]), tuple(payload["scenarios"]), results, robots)

    @property
    def names(self) -> list[str]:
        """Entry names, in the file's order."""
        return [e["name"] for e in self.entries]

    def kind(self, *kinds: str) -> list[Mapping[str, Any]]:
        """The entries of these kinds (``classical``, ``model``)."""
        return [e for e in self.entries if e["kind"] in kinds]

    def result(self, entry: str, scenario: str) -> tables.Result:
        """One result.

        Raises:
            ValueError: If the file has no such result, naming what it has.
        """
        try:
            return self.results[(entry, scenario)]
        except KeyError:
            raise ValueError(
                f"the leaderboard file has no result for entry {entry!r} on {scenario!r}; "
                f"entries: {', '.join(self.names)}; scenarios: {', '.join(self.scenarios)}"
            ) from None

    def scenarios_of(self, entry: str) -> list[str]:
        """The scenarios ``entry`` ran on (a model runs only on its own robot's scenarios)."""
        return [s for s in self.scenarios if (entry, s) in self.results]

    def robot_groups(self) -> dict[str, list[str]]:
        """The scenarios by robot (a scenario's ``robot`` option; the paper's robot if unset)."""
        groups: dict[str, list[str]] = {}
        for s in self.scenarios:
            groups.setdefault(self.robots[s], []).append(s)
        return groups

    def mean(self, entry: str, scenario: str, metric: str) -> float:
        """The mean of ``metric`` over the result's episodes."""
        return float(self.result(entry, scenario)["mean"][metric])

    def pct_range(self, scenario: str, names: Sequence[str], metric: str) -> str:
        """The smallest and largest mean of ``metric`` over ``names``, as percentages."""
        values = [100 * self.mean(n, scenario, metric) for n in names]
        lo, hi = f"{min(values):.0f}", f"{max(values):.0f}"
        return f"{lo} %" if lo == hi else f"{lo}-{hi} %"

    def text(self, entry: str, scenario: str, metric: str) -> str:
        """The mean of ``metric`` as the tables print it (3 significant digits)."""
        return tables.number(self.mean(entry, scenario, metric))


def _robot_name(robot: Any) -> str:
    """A scenario's ``robot`` option as the README names it (a layout mapping: ``custom``)."""
    return robot if isinstance(robot, str) else "custom"


def _span(values: Sequence[str]) -> str:
    """``a-b`` for the smallest and largest of formatted numbers, or one number."""
    lo, hi = min(values, key=float), max(values, key=float)
    return lo if lo == hi else f"{lo}-{hi}"


def leaderboard_section(board: Board) -> str:
    """The overview tables of the RMS position and heading errors."""
    n_seeds = sorted({len(r["seeds"]) for r in board.results.values()})
    seeds = "/".join(map(str, n_seeds))
    intro = (
        f"Mean ± std over each scenario's {seeds} evaluation seeds (`python -m agents.leaderboard`;"
        " best per column in bold). Classical entries run the paper's controller (K_r = 1,"
        " K_φ = 2; the `K4` entries K_r = K_φ = 4) with the named strategy and priority on"
        " `OmniTrack-v0` (the `box` entries on `OmniTrackResidual-v0` with a zero residual,"
        " certified in the acceleration box); model entries run on the env they were trained"
        " on, on the scenarios of their robot. Full tables per"
        " scenario (final errors, settling time of the high-priority task, peak ‖q̇‖∞/q̇_max,"
        " clipped steps, safety-layer interventions, return) are in `results/leaderboard.md`"
        " after the main job."
    )
    lines = [textwrap.fill(intro, WIDTH)]
    for robot, scens in board.robot_groups().items():
        names = [n for n in board.names if set(board.scenarios_of(n)) & set(scens)]
        for title, metric in tables.OVERVIEW_METRICS:
            lines += ["", f"{title}, the scenarios on `{robot}`:", ""]
            lines += tables.overview_table(board.results, names, scens, metric)
    return "\n".join(lines)


def _safety_finding(board: Board) -> str:
    models = board.kind("model")
    filtered = [e["name"] for e in models if e["env_id"] != UNFILTERED_ENV]
    unfiltered = [e["name"] for e in models if e["env_id"] == UNFILTERED_ENV]
    runs = [board.result(n, s) for n in filtered for s in board.scenarios_of(n)]
    peak = max(tables.worst_peak(r) for r in runs)
    clipped = max(max(float(e["clip_frac"]) for e in r["episodes"]) for r in runs)
    if peak <= 1 + PEAK_TOLERANCE and clipped == 0:
        text = (
            "Behind the safety layer every learned entry has peak ‖q̇‖∞/q̇_max ≤ 1 and no "
            "clipped step on every scenario"
        )
    else:
        text = (
            f"Behind the safety layer the learned entries still reach a peak ‖q̇‖∞/q̇_max of "
            f"{peak:.3f} and clip on up to {100 * clipped:.0f} % of an episode's steps"
        )
    for name in unfiltered:
        ran = board.scenarios_of(name)
        by_clip = max(ran, key=lambda s: board.mean(name, s, "clip_frac"))
        by_peak = max(ran, key=lambda s: tables.worst_peak(board.result(name, s)))
        clip = tables.cell(board.result(name, by_clip), "clip_frac", "pct")
        peak_text = tables.cell(board.result(name, by_peak), "peak_cmd_ratio", "max")
        text += (
            f"; `{name}`, without it, clips on up to {clip} of steps (`{by_clip}`, mean over its "
            f"episodes) and commands up to {peak_text} × q̇_max (`{by_peak}`)"
        )
    return text + "."


def _mismatch_finding(board: Board) -> str:
    safe = [
        e["name"]
        for e in board.kind("model")
        if e["env_id"] == "OmniTrackSafe-v0" and MISMATCH in board.scenarios_of(e["name"])
    ]
    paper_gains = [
        e["name"]
        for e in board.kind("classical")
        if not {"k_r", "k_phi", "wheel_accel_limit_rad_s2"} & set(e["env_kwargs"])
    ]
    scen = (MISMATCH, NOISE)
    learned = [board.text(n, s, "rms_pos_m") for n in safe for s in scen]
    best = {s: min(paper_gains, key=lambda n: board.mean(n, s, "rms_pos_m")) for s in scen}
    best_names = sorted(set(best.values()))
    classical = [board.text(best[s], s, "rms_pos_m") for s in scen]
    teacher = [board.text(TEACHER, s, "rms_pos_m") for s in scen]
    beats = all(
        board.mean(n, s, "rms_pos_m") < board.mean(best[s], s, "rms_pos_m")
        for n in safe
        for s in scen
    )
    names = ", ".join(f"`{n}`" for n in safe)
    text = (
        f"The learned safe entries ({names}) {'beat' if beats else 'do not beat'} every "
        "classical entry with the paper's gains on RMS position under calibration mismatch and "
        f"sensor noise ({_span(learned)} m against {_span(classical)} m for "
        + ", ".join(f"`{n}`" for n in best_names)
        + f"){', but' if beats else ';'} the same controller with retuned gains (`{TEACHER}`, "
        f"K_r = K_φ = 4, the teacher they were warm-started from) reaches {_span(teacher)} m"
    )
    as_well = all(
        board.mean(TEACHER, s, "rms_pos_m")
        <= (1 + AS_WELL) * min(board.mean(n, s, "rms_pos_m") for n in safe)
        for s in scen
    )
    if beats and as_well:
        text += (
            f", as well as they do (within {100 * AS_WELL:.0f} %): the gain is mostly the "
            "gains, not the learning"
        )
    text += "."
    before = board.mean(TEACHER, MISMATCH, "rms_heading_rad")
    after = board.mean(FINE_TUNED, MISMATCH, "rms_heading_rad")
    change = "cut" if after < before else "raised"
    return (
        text + f" PPO's fine-tuning (`{FINE_TUNED}`) {change} the teacher's RMS heading under "
        f"mismatch from {tables.number(before)} to {tables.number(after)} rad."
    )


def _residual_finding(board: Board) -> str:
    residual = board.mean(RESIDUAL, MISMATCH, "final_heading_rad")
    others = [
        board.mean(n, MISMATCH, "final_heading_rad") for n in (TEACHER, PAPER_GAINS_REFERENCE)
    ]
    verb = "removes" if residual < 0.1 * min(others) else "reduces"
    return (
        f"The residual policy (`{RESIDUAL}`, on the `margin` cascade with K_r = 1, K_φ = 4) "
        f"{verb} the steady heading error the paper attributes to calibration "
        f"(`{MISMATCH}`): final heading {board.text(RESIDUAL, MISMATCH, 'final_heading_rad')} "
        f"rad against {board.text(TEACHER, MISMATCH, 'final_heading_rad')} for `{TEACHER}` "
        f"(the same K_φ) and {board.text(PAPER_GAINS_REFERENCE, MISMATCH, 'final_heading_rad')}"
        f" for the paper's gains (`{PAPER_GAINS_REFERENCE}`)."
    )


def _heading_finding(board: Board) -> str:
    heading_first = [e["name"] for e in board.kind("classical") if e["priority"] == "heading"]
    wins = [
        (e["name"], s)
        for e in board.kind("model")
        for s in board.scenarios_of(e["name"])
        if board.mean(e["name"], s, "rms_heading_rad")
        < min(board.mean(n, s, "rms_heading_rad") for n in heading_first)
    ]
    if not wins:
        return (
            "No learned entry beats the heading-priority classical entries on RMS heading, on "
            "any scenario: they all put position first."
        )
    listed = ", ".join(f"`{n}` on `{s}`" for n, s in wins)
    return (
        f"On RMS heading the learned entries, which put position first, beat every "
        f"heading-priority classical entry only here: {listed}."
    )


def findings_section(board: Board) -> str:
    """What the leaderboard shows, in sentences whose numbers come from the file."""
    findings = (_safety_finding, _mismatch_finding, _residual_finding, _heading_finding)
    bullets = [textwrap.fill(f"- {f(board)}", WIDTH, subsequent_indent="  ") for f in findings]
    return "What it shows, honestly:\n\n" + "\n".join(bullets)


def details_section(board: Board) -> str:
    """RMS and final errors under calibration mismatch and sensor noise, selected entries."""
    models = [e["name"] for e in board.kind("model") if MISMATCH in board.scenarios_of(e["name"])]
    names = [*DETAIL_CLASSICAL, *models]
    for name in names:
        board.result(name, MISMATCH)  # a clear error if the file lacks an entry
    blocks = []
    for scenario in (MISMATCH, NOISE):
        # The env column is left out: the overview tables above have it.
        blocks.append(
            "\n".join(tables.scenario_table(board.results, names, scenario, DETAIL_COLUMNS))
        )
    return "\n\n".join(blocks)


def bench_section(bench: Mapping[str, Any]) -> str:
    """The throughput table: one row per measurement of a bench run, as ratios.

    Raises:
        ValueError: If the file is not from a full run (``--quick`` is a smoke run).
    """
    if not isinstance(bench, Mapping) or "rows" not in bench or "meta" not in bench:
        raise ValueError("the bench file is not a results/bench.json (meta, rows)")
    if bench["meta"].get("quick"):
        raise ValueError("the bench file is from a --quick run, a smoke run, not a measurement")
    lines = [
        "| section | measured | reference | ratio | target |",
        "|---|---|---|---|---|",
    ]
    for r in bench["rows"]:
        if "% overhead" in r["unit"]:
            ratio = f"{r['ratio']:.1f} %"
        elif r["unit"] == "MiB":
            ratio = f"{r['value']:.0f} MiB of {r['reference_value']:.0f}"
        else:
            ratio = f"{r['ratio']:.2f}"
        met = {True: " (met)", False: " (NOT met)", None: ""}[r.get("met")]
        lines.append(
            f"| {r['section']} | {r['name']} | {r['reference']} | {ratio} | "
            f"{r.get('target', '')}{met} |"
        )
    return "\n".join(lines)


#: Section name -> (which file, renderer).
SECTIONS: dict[str, tuple[str, Callable[[Any], str]]] = {
    "leaderboard": ("leaderboard", leaderboard_section),
    "findings": ("leaderboard", findings_section),
    "details": ("leaderboard", details_section),
    "bench": ("bench", bench_section),
    "box": ("leaderboard", box_section),
    "robots": ("leaderboard", lambda board: robots_section(board, DEFAULT_ROBOT)),
    "models": ("models", models_section),
    "reference": ("reference", lambda src: reference_section(*src)),
    "scenarios": ("scenarios", lambda _: scenario_table()),
}


def render_sections(
    leaderboard_file: Path, bench_file: Path, reference_file: Path, models_dir: Path
) -> dict[str, str]:
    """Every generated section's text, from the three results files and the shipped models."""
    board = Board.from_payload(read_json(leaderboard_file), str(leaderboard_file))
    sources = {
        "leaderboard": board,
        "bench": read_json(bench_file),
        "models": models_dir,
        "reference": (read_json(reference_file), board),
        "scenarios": None,  # the scenario registry itself
    }
    return {name: render(sources[src]) for name, (src, render) in SECTIONS.items()}


def replace_sections(text: str, sections: Mapping[str, str], source: str = "README") -> str:
    """``text`` with each marked section's body replaced by its rendering.

    Raises:
        ValueError: On an unknown section name, a start without its end (or the reverse), a
            section marked twice, or a section of ``sections`` that ``text`` does not mark.
    """
    out: list[str] = []
    pos = 0
    seen: list[str] = []
    markers = list(MARKER.finditer(text))
    if len(markers) % 2:
        raise ValueError(f"{source}: unbalanced results markers (an odd number)")
    for start, end in zip(markers[::2], markers[1::2], strict=True):
        name = start.group(1)
        if start.group(2) != "start" or end.group(2) != "end" or end.group(1) != name:
            raise ValueError(
                f"{source}: results marker {start.group(0)!r} is not followed by its end marker "
                f"'<!-- results:{name}:end -->'"
            )
        if name not in sections:
            raise ValueError(
                f"{source}: unknown results section {name!r}; sections: {', '.join(sections)}"
            )
        if name in seen:
            raise ValueError(f"{source}: results section {name!r} is marked twice")
        seen.append(name)
        out += [text[pos : start.end()], "\n", sections[name], "\n"]
        pos = end.start()
    missing = [n for n in sections if n not in seen]
    if missing:
        raise ValueError(
            f"{source}: no markers for the results section(s) {', '.join(missing)} "
            f"(<!-- results:NAME:start --> ... <!-- results:NAME:end -->)"
        )
    return "".join(out) + text[pos:]


def render_readme(
    readme: Path,
    leaderboard_file: Path | None = None,
    bench_file: Path | None = None,
    reference_file: Path | None = None,
    models_dir: Path | None = None,
) -> tuple[str, str]:
    """The README's current text and the text it should have.

    Args:
        readme: The README.
        leaderboard_file: The leaderboard results (default ``docs/leaderboard.json`` next to
            the README).
        bench_file: The bench results (default ``docs/bench.json`` next to the README).
        reference_file: The reference sweep's results (default
            ``docs/reference_results.json`` next to the README).
        models_dir: The shipped models, each folder's ``config.yaml`` and ``summary.json``
            (default ``models/`` next to the README).
    """
    if not readme.is_file():
        raise ConfigError(f"README {str(readme)!r} does not exist")
    text = readme.read_text(encoding="utf-8")
    sections = render_sections(
        leaderboard_file or readme.parent / LEADERBOARD_FILE,
        bench_file or readme.parent / BENCH_FILE,
        reference_file or readme.parent / REFERENCE_FILE,
        models_dir or readme.parent / MODELS_DIR,
    )
    return text, replace_sections(text, sections, str(readme))


def update_readme(
    readme: Path, leaderboard_file: Path | None = None, bench_file: Path | None = None
) -> bool:
    """Rewrite the README's generated sections; returns whether its text changed."""
    old, new = render_readme(readme, leaderboard_file, bench_file)
    if new != old:
        readme.write_text(new, encoding="utf-8")
    return new != old


def publish_leaderboard(results_json: Path, readme: Path, plots: Sequence[Path] = ()) -> Path:
    """Commit-ready copy of a main-job run next to the README, then rewrite the README.

    Writes ``docs/leaderboard.json`` (the run's ``leaderboard.json`` without its wall time,
    so an unchanged leaderboard gives an unchanged file) and copies the README's plots.

    Returns:
        The written results file.
    """
    payload = json.loads(results_json.read_text(encoding="utf-8"))
    payload.pop("wall_time_s", None)
    target = readme.parent / LEADERBOARD_FILE
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(json.dumps(payload, indent=1) + "\n", encoding="utf-8")
    for plot in plots:
        if plot.name in PUBLISHED_PLOTS:
            shutil.copyfile(plot, target.parent / plot.name)
    update_readme(readme, target)
    return target


def publish_bench(bench_json: Path, readme: Path) -> Path:
    """Copy a full bench run's ``bench.json`` next to the README as ``docs/bench.json``.

    Raises:
        ValueError: If it is not a full run's file.
    """
    bench_section(read_json(bench_json))  # refuse a --quick or foreign file before copying
    target = readme.parent / BENCH_FILE
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(bench_json, target)
    return target


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(
        prog="python -m agents.readme",
        description="Render the README's results sections from the committed results files "
        f"({LEADERBOARD_FILE}, {BENCH_FILE}, {REFERENCE_FILE} next to it), without running "
        "anything.",
    )
    p.add_argument("readme", nargs="?", default="README.md", help="the README (README.md)")
    p.add_argument("--leaderboard", help=f"leaderboard results (default {LEADERBOARD_FILE})")
    p.add_argument(
        "--bench",
        help=f"first copy this full bench run's file (results/bench.json) to {BENCH_FILE}",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="change nothing; exit 1 if the README differs from the results files",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    """Render (or check) the README's results sections; returns the exit code.

    0: rendered, or (``--check``) up to date; 1: ``--check`` found a difference; 2: bad input.
    """
    args = build_parser().parse_args(argv)
    readme = Path(args.readme)
    leaderboard_file = Path(args.leaderboard) if args.leaderboard else None
    try:
        if args.check:
            if args.bench:
                raise ConfigError("--check changes nothing; it cannot publish --bench")
            old, new = render_readme(readme, leaderboard_file)
            if old != new:
                print(f"{readme} differs from its results files; run python -m agents.readme")
                return 1
            print(f"{readme} agrees with its results files")
            return 0
        if args.bench:
            print(f"wrote {publish_bench(Path(args.bench), readme)}")
        changed = update_readme(readme, leaderboard_file)
    except (*CLI_ERRORS, KeyError) as exc:
        return cli_error(exc)
    print(f"{'rewrote' if changed else 'unchanged:'} {readme}")
    return 0


__all__ = [
    "BENCH_FILE",
    "LEADERBOARD_FILE",
    "SECTIONS",
    "Board",
    "bench_section",
    "build_parser",
    "details_section",
    "findings_section",
    "leaderboard_section",
    "main",
    "publish_bench",
    "publish_leaderboard",
    "render_readme",
    "render_sections",
    "replace_sections",
    "update_readme",
]


if __name__ == "__main__":
    sys.exit(main())
