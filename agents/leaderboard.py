"""Run every leaderboard entry on every scenario over the seeds; write the leaderboard.

Example::

    python -m agents.leaderboard                      # configs/leaderboard.yaml -> results/
    python -m agents.leaderboard --entries paper/position ppo_safe --scenarios paper_circle

Writes to ``--out`` (default ``results/``): ``leaderboard.md`` (overview tables of the RMS
position and heading errors, then one table per scenario, mean ± std over seeds),
``leaderboard.json`` (everything, per episode), ``leaderboard.csv`` (one row per entry and
scenario), ``episodes.csv`` (one row per episode) and the plots: ``fig2_<scenario>.png`` (the
paper's Fig. 2 layout, one column per ``fig2.entries``, e.g. position vs heading priority) and
``rms_pos_m.png`` / ``rms_heading_rad.png`` (bars per scenario and entry).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from concurrent.futures import as_completed
from pathlib import Path
from typing import Any

from agents.cli import CLI_ERRORS, cli_error, non_negative_int, positive_int, set_torch_threads
from agents.csv_files import result_rows, write_csv
from agents.entries import evaluate_entry
from agents.leaderboard_config import EntryConfig, LeaderboardConfig, load_leaderboard_config
from agents.model_loading import LoadedModel, load_model
from agents.paths import check_output_dir, find_config, resolve_path
from agents.plots import fig2_plot, leaderboard_bars
from agents.ray_backend import BACKENDS, task_pool
from omni_gym import __version__
from omni_gym.benchmark.evaluation import EvaluationResult
from omni_gym.benchmark.scenarios import get_scenario

DEFAULT_CONFIG = "configs/leaderboard.yaml"
#: Columns of the per-scenario tables: (header, metric, format: "sig" = 3 significant digits,
#: "fix1"/"fix2" = fixed decimals, "pct" = percent of the mean, "max" = worst episode).
DETAIL_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("RMS pos [m]", "rms_pos_m", "sig"),
    ("final pos [m]", "final_pos_m", "sig"),
    ("RMS heading [rad]", "rms_heading_rad", "sig"),
    ("final heading [rad]", "final_heading_rad", "sig"),
    ("settling HP [s]", "settling_time_s", "fix2"),
    ("settled", "settled", "pct"),
    ("peak ‖q̇‖∞/q̇max", "peak_cmd_ratio", "max"),
    ("clipped steps", "clip_frac", "pct"),
    ("safety active", "intervention_rate", "pct"),
    ("return", "episode_return", "fix1"),
)
#: Header of the per-scenario tables.
TABLE_HEADER = ("entry", "env", *(c[0] for c in DETAIL_COLUMNS))


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(
        prog="python -m agents.leaderboard",
        description="Run the leaderboard entries on the scenarios and write the leaderboard.",
    )
    p.add_argument(
        "--config",
        default=DEFAULT_CONFIG,
        help=f"leaderboard YAML ({DEFAULT_CONFIG}); a relative path not found in the working "
        "directory is looked up in the repository",
    )
    p.add_argument("--out", default="results", help="output folder (results/); not a file")
    p.add_argument("--scenarios", nargs="+", help="only these scenarios")
    p.add_argument("--entries", nargs="+", help="only these entries")
    p.add_argument(
        "--seeds", nargs="+", type=non_negative_int, help="seeds (>= 0) for every scenario"
    )
    p.add_argument(
        "--jobs", type=positive_int, default=1, help="worker processes, >= 1 (default 1)"
    )
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="where --jobs run: local processes, or Ray tasks (embedded Ray with --jobs CPUs, "
        "or the cluster at --address / RAY_ADDRESS); the same files either way",
    )
    p.add_argument("--address", help="a running Ray cluster's address (--backend ray)")
    p.add_argument("--no-plots", action="store_true", help="skip the plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _num(x: float, kind: str = "sig") -> str:
    if kind == "fix1":
        return f"{x:.1f}"
    if kind == "fix2":
        return f"{x:.2f}"
    if abs(x) < 5e-5:  # below 0.05 mm / 0.05 mrad: print 0, not 1.8e-10
        return "0"
    return f"{x:#.3g}" if abs(x) >= 1e-3 else f"{x:.1e}"


def _cell(result: EvaluationResult, metric: str, kind: str) -> str:
    s = result.summary[metric]
    if kind == "pct":
        return f"{100 * s.mean:.0f} %"
    if kind == "max":
        return f"{max(m.peak_cmd_ratio for m in result.episodes):.3f}"
    return f"{_num(s.mean, kind)} ± {_num(s.std, kind)}"


def markdown(
    cfg: LeaderboardConfig,
    entries: Sequence[EntryConfig],
    scenarios: Sequence[str],
    results: dict[tuple[str, str], EvaluationResult],
    seeds_note: str,
) -> str:
    """The leaderboard as Markdown: overview tables, then one table per scenario."""
    keys = [get_scenario(s).key for s in scenarios]
    lines = [
        "# omni_gym leaderboard",
        "",
        f"omni_gym {__version__}; {len(entries)} entries × {len(scenarios)} scenarios; "
        f"{seeds_note}; mean ± std over episodes (peak ‖q̇‖∞/q̇max: the worst episode). "
        "Generated by `python -m agents.leaderboard`.",
        "",
    ]
    for title, metric in (
        ("RMS position error [m]", "rms_pos_m"),
        ("RMS heading error [rad]", "rms_heading_rad"),
    ):
        lines += [f"## {title}", "", "| entry | env | " + " | ".join(keys) + " |"]
        lines.append("|---|---|" + "---|" * len(keys))
        for e in entries:
            cells = []
            env_id = ""
            for s in scenarios:
                r = results.get((e.name, s))
                if r is None:
                    cells.append("–")
                    continue
                env_id = r.env_id
                ms = r.summary[metric]
                best = min(
                    results[(x.name, s)].summary[metric].mean
                    for x in entries
                    if (x.name, s) in results
                )
                text = f"{_num(ms.mean)} ± {_num(ms.std)}"
                cells.append(f"**{text}**" if ms.mean == best else text)
            lines.append(f"| {e.name} | {env_id} | " + " | ".join(cells) + " |")
        lines.append("")
    for s, key in zip(scenarios, keys, strict=True):
        sc = get_scenario(s)
        lines += [f"## {key}", "", sc.description, ""]
        lines.append("| " + " | ".join(TABLE_HEADER) + " |")
        lines.append("|" + "---|" * len(TABLE_HEADER))
        for e in entries:
            r = results.get((e.name, s))
            if r is None:
                continue
            cells = [_cell(r, metric, kind) for _, metric, kind in DETAIL_COLUMNS]
            lines.append(f"| {e.name} | {r.env_id} | " + " | ".join(cells) + " |")
        lines.append("")
    lines.append(
        "HP = the high-priority task (position or heading, the entry's priority); settling: the "
        "time after which its error stays below 5 cm / 0.05 rad (censored at the episode length; "
        "'settled' = share of episodes that settled); clipped steps: the actuator clipped a "
        "command; safety active: the safety layer changed the command."
    )
    return "\n".join(lines) + "\n"


def _job(
    entry: EntryConfig, scenario: str, seeds: tuple[int, ...] | None, deterministic: bool
) -> EvaluationResult:
    set_torch_threads(1)
    return evaluate_entry(entry, get_scenario(scenario), seeds=seeds, deterministic=deterministic)


def run_leaderboard(
    cfg: LeaderboardConfig,
    out: str | Path,
    *,
    scenarios: Sequence[str] | None = None,
    entry_names: Sequence[str] | None = None,
    seeds: Sequence[int] | None = None,
    jobs: int = 1,
    plots: bool = True,
    progress: bool = True,
    backend: str = "local",
    address: str | None = None,
) -> dict[str, Any]:
    """Run the leaderboard and write its files.

    Args:
        cfg: The leaderboard config.
        out: Output folder.
        scenarios: Subset of the config's scenarios (any scenario names).
        entry_names: Subset of the entries.
        seeds: Seeds for every scenario (default: the config's, else each scenario's).
        jobs: Worker processes (``backend="ray"``: CPUs of embedded Ray).
        plots: Write the plots.
        progress: Show a progress bar.
        backend: ``local`` or ``ray`` (:func:`agents.ray_backend.task_pool`): each entry ×
            scenario is one job, results gathered in the config's order either way.
        address: A Ray cluster (``ray``; default ``RAY_ADDRESS``, else embedded Ray).

    Returns:
        Paths of the written files by kind, and the Markdown text under ``"markdown"``.

    Raises:
        ValueError: On an unknown entry or scenario, a missing model, a model whose spaces
            do not fit its env, ``jobs < 1``, an ``address`` without the ray backend or an
            ``out`` that is not a folder.
    """
    from tqdm.auto import tqdm  # type: ignore[import-untyped,unused-ignore]

    if jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs}")
    if address is not None and backend != "ray":
        raise ValueError("--address needs --backend ray")
    outdir = check_output_dir(out, "--out")
    set_torch_threads(1)
    outdir.mkdir(parents=True, exist_ok=True)
    entries = [cfg.entry(n) for n in entry_names] if entry_names else list(cfg.entries)
    scen = list(scenarios) if scenarios else list(cfg.scenarios)
    for s in scen:
        get_scenario(s)
    run_seeds = tuple(seeds) if seeds else cfg.seeds
    models: dict[str, LoadedModel] = {}
    for e in entries:
        if e.kind == "model":
            assert e.model is not None
            if not resolve_path(e.model).exists():
                raise FileNotFoundError(f"entry {e.name!r}: no model at {e.model!r}")
            models[e.name] = load_model(e.model)
    n_episodes = sum(len(run_seeds or get_scenario(s).eval_seeds) for s in scen) * len(entries)
    results: dict[tuple[str, str], EvaluationResult] = {}
    start = time.perf_counter()
    bar = tqdm(total=n_episodes, desc="leaderboard", unit="ep", disable=not progress)
    if jobs <= 1 and backend == "local":
        for e in entries:
            for s in scen:
                bar.set_postfix_str(f"{e.name} / {s}")
                results[(e.name, s)] = evaluate_entry(
                    e,
                    get_scenario(s),
                    model=models.get(e.name),
                    seeds=run_seeds,
                    deterministic=cfg.deterministic,
                    callback=lambda *_: bar.update(1),
                )
    else:
        with task_pool(backend, jobs, address) as pool:
            futures = {
                pool.submit(_job, e, s, run_seeds, cfg.deterministic): (e.name, s)
                for e in entries
                for s in scen
            }
            for fut in as_completed(futures):
                res = fut.result()
                results[futures[fut]] = res
                bar.update(len(res.seeds))
    bar.close()
    wall = time.perf_counter() - start
    seeds_note = (
        f"seeds {', '.join(map(str, run_seeds))}"
        if run_seeds
        else "each scenario's evaluation seeds"
    )
    md = markdown(cfg, entries, scen, results, seeds_note)
    files: dict[str, Any] = {"markdown": md}
    files["md"] = outdir / "leaderboard.md"
    files["md"].write_text(md, encoding="utf-8")
    summary_rows = []
    episode_rows = []
    for e in entries:
        for s in scen:
            r = results[(e.name, s)]
            row: dict[str, Any] = {
                "entry": e.name,
                "scenario": r.scenario,
                "env_id": r.env_id,
                "episodes": len(r.seeds),
            }
            for k, v in r.summary.items():
                row[f"{k}_mean"] = v.mean
                row[f"{k}_std"] = v.std
            summary_rows.append(row)
            episode_rows += result_rows(e.name, r)
    files["csv"] = write_csv(summary_rows, outdir / "leaderboard.csv")
    files["episodes_csv"] = write_csv(episode_rows, outdir / "episodes.csv")
    payload = {
        "omni_gym_version": __version__,
        "wall_time_s": round(wall, 1),
        "scenarios": {
            get_scenario(s).key: {
                "description": get_scenario(s).description,
                "episode_steps": get_scenario(s).episode_steps,
                "eval_seeds": list(run_seeds or get_scenario(s).eval_seeds),
                "env_kwargs": get_scenario(s).kwargs(),
            }
            for s in scen
        },
        "entries": [
            {
                "name": e.name,
                "kind": e.kind,
                "strategy": e.strategy,
                "priority": e.priority,
                "model": e.model,
                "env_id": results[(e.name, scen[0])].env_id,
            }
            for e in entries
        ],
        "results": [
            dict(entry=e.name, **results[(e.name, s)].as_dict()) for e in entries for s in scen
        ],
    }
    files["json"] = outdir / "leaderboard.json"
    files["json"].write_text(json.dumps(payload, indent=1, default=_json_default), encoding="utf-8")
    if plots:
        files.update(_plots(cfg, entries, models, outdir, summary_rows))
    return files


def _json_default(value: Any) -> Any:
    if isinstance(value, tuple | set):
        return list(value)
    return str(value)


def _plots(
    cfg: LeaderboardConfig,
    entries: Sequence[EntryConfig],
    models: dict[str, LoadedModel],
    outdir: Path,
    summary_rows: list[dict[str, Any]],
) -> dict[str, Path]:
    files: dict[str, Path] = {}
    for metric, label in (
        ("rms_pos_m", "RMS position error [m]"),
        ("rms_heading_rad", "RMS heading error [rad]"),
    ):
        files[f"bars_{metric}"] = leaderboard_bars(
            summary_rows, metric, outdir / f"{metric}.png", label
        )
    fig = cfg.fig2
    names = [n for n in fig.entries if any(e.name == n for e in entries)] or [
        e.name for e in entries[:2]
    ]
    sc = get_scenario(fig.scenario)
    seed = fig.seed if fig.seed is not None else sc.eval_seeds[0]
    records = {}
    for n in names:
        e = cfg.entry(n)
        model = models.get(n) if e.kind == "model" else None
        if e.kind == "model" and model is None:
            assert e.model is not None
            model = load_model(e.model)
        res = evaluate_entry(
            e, sc, model=model, seeds=[seed], record=True, deterministic=cfg.deterministic
        )
        records[n] = res.records[0]
    files["fig2"] = fig2_plot(
        records, outdir / f"fig2_{sc.name}.png", title=f"{sc.key}: " + " vs ".join(names)
    )
    return files


def main(argv: list[str] | None = None) -> int:
    """Run the leaderboard from the command line; returns the exit code (2 on bad input).

    Bad input is a one-line ``error: ...`` on stderr (see :data:`agents.cli.CLI_ERRORS`).
    """
    args = build_parser().parse_args(argv)
    try:
        check_output_dir(args.out, "--out")
        cfg = load_leaderboard_config(find_config(args.config))
        files = run_leaderboard(
            cfg,
            args.out,
            scenarios=args.scenarios,
            entry_names=args.entries,
            seeds=args.seeds,
            jobs=args.jobs,
            plots=not args.no_plots,
            progress=not args.no_progress,
            backend=args.backend,
            address=args.address,
        )
    except CLI_ERRORS as exc:
        return cli_error(exc)
    print(files.pop("markdown"))
    print("wrote " + ", ".join(str(p) for p in files.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
