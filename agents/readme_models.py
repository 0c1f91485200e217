"""The README's table of shipped models, rendered from each model's own committed files.

Every model folder in ``models/`` holds the resolved ``config.yaml`` it was trained from and the
``summary.json`` that ``agents.train`` wrote when it finished (budget, wall time, which model
was kept, its last evaluation and the classical controller's on the same episodes). The table
is written from those two files, so the README cannot state a budget or a wall time that the
run did not record.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from agents.config_checks import ConfigError
from agents.yaml_io import read_json, read_yaml

#: The shipped models, relative to the README's folder.
MODELS_DIR = Path("models")
#: The env options the table shows, in this order, with their printed names.
SHOWN_KWARGS = (("strategy", "strategy"), ("robot", "robot"), ("k_r", "K_r"), ("k_phi", "K_φ"))
#: Line width of the generated prose (the README's own).
WIDTH = 96
#: ``summary.json``'s ``chosen_model`` -> the table's words.
CHOSEN = {
    "final": "final",
    "best": "best evaluation",
    "warmstart": "warm start (training did not beat it)",
}


def model_records(models_dir: Path) -> list[tuple[str, Mapping[str, Any], Mapping[str, Any]]]:
    """(name, config, summary) of every model folder, by name.

    Raises:
        ConfigError: If the folder has no model, or a model lacks one of its files (naming it).
    """
    folders = sorted(p for p in models_dir.glob("*") if (p / "model.zip").is_file())
    if not folders:
        raise ConfigError(f"no shipped model (a folder with model.zip) in {str(models_dir)!r}")
    out = []
    for folder in folders:
        config = read_yaml(folder / "config.yaml")
        if not isinstance(config, Mapping):
            raise ConfigError(f"{str(folder / 'config.yaml')!r} is not a mapping")
        summary = read_json(folder / "summary.json")
        if not isinstance(summary, Mapping):
            raise ConfigError(f"{str(folder / 'summary.json')!r} is not a JSON object")
        out.append((folder.name, config, summary))
    return out


def _env(config: Mapping[str, Any]) -> str:
    kwargs = config.get("env_kwargs") or {}
    shown = [
        f"{label} {kwargs[key]:g}" if isinstance(kwargs[key], float) else f"{label} {kwargs[key]}"
        for key, label in SHOWN_KWARGS
        if key in kwargs
    ]
    return f"`{config['env_id']}`" + (f" ({', '.join(shown)})" if shown else "")


def _training(config: Mapping[str, Any], summary: Mapping[str, Any]) -> str:
    robots = summary.get("n_envs", config.get("n_envs", 1))
    how = "batched robots" if summary.get("vectorized") else "envs"
    warm = summary.get("bc_warmstart")
    start = f"{warm['steps']:,}-step behaviour-cloning warm start" if warm else "from scratch"
    return f"{summary['algo']}, {start}, {robots} {how}"


def _eval(summary: Mapping[str, Any]) -> str:
    (mean, std), (c_mean, c_std) = summary["final_eval_return"], summary["classical_eval_return"]
    return f"{mean:.1f} ± {std:.1f} (classical {c_mean:.1f} ± {c_std:.1f})"


def models_section(models_dir: Path) -> str:
    """The shipped-models table: env, training, budget, wall time, kept model, evaluation."""
    lines = [
        "| model | env | training | budget | wall time [s] | kept | last evaluation return |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, config, summary in model_records(models_dir):
        lines.append(
            f"| `{name}` | {_env(config)} | {_training(config, summary)} | "
            f"{summary['total_timesteps']:,} steps | {summary['wall_time_s']:.0f} | "
            f"{CHOSEN.get(summary['chosen_model'], summary['chosen_model'])} | {_eval(summary)} |"
        )
    note = (
        "*wall time*: the training run's own, on this project's 2-core machine (other jobs may "
        "have shared it); *last evaluation return*: mean ± std over the run's last periodic "
        "evaluation, with the classical controller's on the same episodes."
    )
    return "\n".join(lines) + "\n\n" + textwrap.fill(note, WIDTH)


__all__ = ["MODELS_DIR", "model_records", "models_section"]
