"""Evaluate a classical entry or a trained model on benchmark scenarios.

Example::

    python -m agents.evaluate --classical paper:heading --scenarios paper_circle --plot
    python -m agents.evaluate --model models/ppo_safe --out results/eval/ppo_safe --plot

Writes ``metrics.json`` (per scenario: every episode, mean and std), ``episodes.csv`` (one row
per episode) and ``summary.csv`` (one row per scenario, means and stds) to ``--out``; with
``--plot`` a Fig.-2-style PNG per scenario (``fig2_<scenario>.png``, first seed); with
``--video`` an MP4 of the first seed per scenario (``videos/``, needs moviepy).

The env: ``--env-id`` if given, else a model's training env from its ``config.yaml``; a
classical entry and a bare model ``.zip`` without ``config.yaml`` (which also needs ``--algo``)
run on ``OmniTrack-v0``. The env used is printed first.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from agents.cli import CLI_ERRORS, cli_error, non_negative_int, set_torch_threads
from agents.config_checks import ConfigError
from agents.csv_files import result_rows, write_csv
from agents.entries import entry_env, entry_policy, evaluate_entry
from agents.leaderboard_config import EntryConfig
from agents.model_loading import BARE_MODEL_ENV_ID, LoadedModel, load_model
from agents.paths import check_output_dir
from agents.plots import fig2_plot
from agents.yaml_io import add_overrides_argument, parse_override
from omni_gym.benchmark.evaluation import EvaluationResult, run_episode
from omni_gym.benchmark.metrics import METRIC_NAMES
from omni_gym.benchmark.scenarios import DEFAULT_SCENARIOS, Scenario, get_scenario


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(
        prog="python -m agents.evaluate",
        description="Evaluate a classical controller entry or a trained model on scenarios.",
    )
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument(
        "--classical",
        metavar="STRATEGY:PRIORITY",
        help="the paper's controller, e.g. paper:position, sns:heading, clip:position",
    )
    what.add_argument("--model", help="a model directory (model.zip + config.yaml) or a .zip")
    p.add_argument(
        "--algo",
        help="algorithm of a bare .zip without config.yaml (PPO/SAC/TD3); with a config.yaml "
        "it must match the config's algo",
    )
    p.add_argument(
        "--env-id",
        help=f"env id (default: a model's training env from its config.yaml; {BARE_MODEL_ENV_ID}"
        " for a classical entry or a bare .zip without config.yaml)",
    )
    p.add_argument("--scenarios", nargs="+", default=list(DEFAULT_SCENARIOS), help="scenario names")
    p.add_argument(
        "--seeds",
        nargs="+",
        type=non_negative_int,
        help="reset seeds, integers >= 0 (default: the scenario's)",
    )
    add_overrides_argument(
        p,
        "env option on top of the scenario's, e.g. --set strategy=margin",
        dest="env_overrides",
        metavar="OPTION=VALUE",
    )
    p.add_argument("--name", help="entry name in the outputs (default: from the arguments)")
    p.add_argument("--out", help="output folder (default: results/eval/<name>); not a file")
    p.add_argument("--stochastic", action="store_true", help="sample actions (learned models)")
    p.add_argument("--plot", action="store_true", help="write a Fig.-2-style PNG per scenario")
    p.add_argument("--video", action="store_true", help="record an MP4 per scenario (moviepy)")
    return p


def _entry(args: argparse.Namespace) -> EntryConfig:
    env_kwargs: dict[str, Any] = {}
    for text in args.env_overrides:
        path, value = parse_override(text)
        if len(path) != 1:
            raise ConfigError(f"--set {text!r}: env options are not nested")
        env_kwargs[path[0]] = value
    if args.classical:
        strategy, sep, priority = args.classical.partition(":")
        if not sep:
            raise ConfigError(f"--classical {args.classical!r} must look like STRATEGY:PRIORITY")
        raw: dict[str, Any] = {
            "name": args.name or f"{strategy}/{priority}",
            "kind": "classical",
            "strategy": strategy,
            "priority": priority,
        }
    else:
        raw = {"name": args.name or Path(args.model).stem, "kind": "model", "model": args.model}
    if args.env_id:
        raw["env_id"] = args.env_id
    raw["env_kwargs"] = env_kwargs
    return EntryConfig.from_dict(raw, "the command line")


def record_video(
    entry: EntryConfig,
    scenario: Scenario,
    model: LoadedModel | None,
    seed: int,
    folder: Path,
    deterministic: bool = True,
) -> Path | None:
    """Record one episode as an MP4 with ``gymnasium.wrappers.RecordVideo``.

    Returns:
        The video folder, or None (with a message) if moviepy is not installed.
    """
    if importlib.util.find_spec("moviepy") is None:
        print(
            "video skipped: gymnasium's RecordVideo needs moviepy, which is not installed "
            "(pip install 'omni_gym[render]' or pip install moviepy)",
            file=sys.stderr,
        )
        return None
    from gymnasium.wrappers import RecordVideo

    env_id, overrides = entry_env(entry, scenario, model)
    env = scenario.make_env(env_id, render_mode="rgb_array", **overrides)
    prefix = f"{entry.name.replace('/', '_')}-{scenario.name}-seed{seed}"
    video = RecordVideo(env, str(folder), episode_trigger=lambda _: True, name_prefix=prefix)
    factory = entry_policy(entry, model)
    run_episode(video, factory(env), seed, deterministic=deterministic)
    video.close()  # type: ignore[no-untyped-call,unused-ignore]
    return folder


def write_results(
    name: str, results: Sequence[EvaluationResult], out: Path
) -> tuple[Path, Path, Path]:
    """Write ``metrics.json``, ``episodes.csv`` and ``summary.csv`` of an entry's results."""
    out.mkdir(parents=True, exist_ok=True)
    payload = {"entry": name, "results": [r.as_dict() for r in results]}
    json_path = out / "metrics.json"
    json_path.write_text(json.dumps(payload, indent=1), encoding="utf-8")
    episodes = [row for r in results for row in result_rows(name, r)]
    csv_path = write_csv(episodes, out / "episodes.csv")
    summary = []
    for r in results:
        row: dict[str, Any] = {"entry": name, "scenario": r.scenario, "episodes": len(r.seeds)}
        for k in METRIC_NAMES:
            row[f"{k}_mean"] = r.summary[k].mean
            row[f"{k}_std"] = r.summary[k].std
        summary.append(row)
    summary_path = write_csv(summary, out / "summary.csv")
    return json_path, csv_path, summary_path


def _env_note(entry: EntryConfig, model: LoadedModel | None) -> str:
    """Which env the entry runs on, and why."""
    if entry.env_id:
        return f"env {entry.env_id} (--env-id)"
    if model is None:
        return f"env {BARE_MODEL_ENV_ID} (classical entry)"
    if model.config_path is None:
        return (
            f"env {model.env_id} (bare .zip without config.yaml: the default; "
            "pass --env-id for another)"
        )
    return f"env {model.env_id} (the model's training env, from {model.config_path})"


def main(argv: list[str] | None = None) -> int:
    """Evaluate from the command line; returns the exit code (2 on bad arguments).

    Bad input is a one-line ``error: ...`` on stderr (see :data:`agents.cli.CLI_ERRORS`).
    """
    args = build_parser().parse_args(argv)
    try:
        return _main(args)
    except CLI_ERRORS as exc:
        return cli_error(exc)


def _main(args: argparse.Namespace) -> int:
    """Evaluate the parsed arguments (errors propagate to :func:`main`)."""
    entry = _entry(args)
    scenarios = [get_scenario(s) for s in args.scenarios]
    out = Path(args.out) if args.out else Path("results") / "eval" / entry.name.replace("/", "_")
    check_output_dir(out, "--out")
    set_torch_threads(1)
    model = None
    if entry.kind == "model":
        assert entry.model is not None
        model = load_model(entry.model, algo=args.algo)
    print(f"{entry.name}: {_env_note(entry, model)}")
    results = []
    for sc in scenarios:
        res = evaluate_entry(
            entry,
            sc,
            model=model,
            seeds=args.seeds,
            deterministic=not args.stochastic,
            record=args.plot,
        )
        results.append(res)
        s = res.summary
        print(
            f"{entry.name} on {res.scenario} ({res.env_id}, {len(res.seeds)} episodes): "
            f"RMS pos {s['rms_pos_m'].format()} m, RMS heading {s['rms_heading_rad'].format()} "
            f"rad, peak |q̇|/q̇max {s['peak_cmd_ratio'].mean:.3f}, clip {s['clip_frac'].mean:.1%}, "
            f"return {s['episode_return'].format()}"
        )
        if args.plot and res.records:
            path = fig2_plot(
                {entry.name: res.records[0]},
                out / f"fig2_{sc.name}.png",
                title=f"{entry.name} on {sc.key}",
            )
            print(f"plot: {path}")
        if args.video:
            seed = args.seeds[0] if args.seeds else sc.eval_seeds[0]
            folder = record_video(entry, sc, model, seed, out / "videos", not args.stochastic)
            if folder is not None:
                print(f"video: {folder}")
    paths = write_results(entry.name, results, out)
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
