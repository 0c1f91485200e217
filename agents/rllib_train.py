"""Train RLlib PPO on the native vector env: ``python -m agents.rllib_train CONFIG``.

Needs the ``rllib`` extra (``pip install -e ".[rllib]"``, in a virtualenv of its own: RLlib pins
gymnasium 1.2.2). Each env runner steps one
:class:`~omni_gym.envs.vector.OmniTrackVectorEnv` of ``num_envs_per_env_runner`` robots
(``gym_env_vectorize_mode="vector_entry_point"`` on the env creators of
:mod:`omni_gym.integrations.rllib`), not RLlib's default loop over single envs.

Every iteration prints and appends to ``OUT/progress.csv`` the env steps so far, RLlib's
``episode_return_mean`` and the benchmark's metrics of the episodes that ended
(``rms_pos_m``, ``rms_heading_rad``, ``clip_frac``, ``intervention_rate``, ...: means over
those episodes, as :func:`omni_gym.benchmark.metrics.episode_metrics` defines them). At the end
``OUT/summary.json`` holds the numbers of the last iteration in which episodes ended (with the
total env steps and time) and ``OUT/checkpoint`` the algorithm.

Example::

    python -m agents.rllib_train configs/rllib/ppo_safe.yaml --out runs/rllib_ppo_safe
    python -m agents.rllib_train configs/rllib/ppo_safe.yaml --set total_timesteps=16384
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from agents.cli import CLI_ERRORS, cli_error, set_torch_threads
from agents.config_checks import ConfigError
from agents.paths import check_output_dir, find_config
from agents.rllib_config import RLlibConfig
from agents.yaml_io import apply_overrides, config_parser, dump_yaml, read_yaml

#: The benchmark metrics a progress row shows (of ``omni_gym.benchmark.metrics.METRIC_NAMES``).
PROGRESS_METRICS = (
    "rms_pos_m",
    "rms_heading_rad",
    "final_pos_m",
    "clip_frac",
    "intervention_rate",
    "peak_cmd_ratio",
)
#: The columns of ``progress.csv``.
PROGRESS_COLUMNS = (
    "iteration",
    "env_steps",
    "time_s",
    "env_steps_per_s",
    "episodes",
    "episode_return_mean",
    *PROGRESS_METRICS,
)


def ppo_config(cfg: RLlibConfig) -> Any:
    """RLlib's ``PPOConfig`` of ``cfg``: the native vector env, our metrics callback.

    Actions go to the env as the policy samples them (``normalize_actions=False``,
    ``clip_actions=False``): the env clips them to ``[-1, 1]`` itself, as RLlib's clip would,
    and RLlib's per-robot unsquash / clip pass (a Python loop over the batch) is skipped.

    Raises:
        ConfigError: If RLlib refuses a ``model`` field or a ``hyperparameters`` keyword.
        RuntimeError: If RLlib cannot be imported.
    """
    try:
        from ray.rllib.algorithms.ppo import PPOConfig
        from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    except ImportError as exc:  # also ray[tune] alone: RLlib's dependencies are missing
        raise RuntimeError(
            f"RLlib is not usable here ({exc}); install the rllib extra into a virtualenv of "
            'its own: pip install torch==2.13.0 && pip install -e ".[rllib]"'
        ) from None

    from omni_gym.integrations.rllib import EpisodeMetricsCallback, register_rllib_envs

    register_rllib_envs()
    try:
        model = DefaultModelConfig(**cfg.model)
    except TypeError as exc:
        raise ConfigError(f"bad 'model': {exc}") from None
    config = (
        PPOConfig()
        .environment(
            cfg.env_id, env_config=dict(cfg.env_kwargs), normalize_actions=False, clip_actions=False
        )
        .env_runners(
            num_env_runners=cfg.num_env_runners,
            num_envs_per_env_runner=cfg.num_envs_per_env_runner,
            gym_env_vectorize_mode="vector_entry_point",
            rollout_fragment_length=cfg.rollout_fragment_length,
        )
        .rl_module(model_config=model)
        .callbacks(EpisodeMetricsCallback)
        .debugging(seed=cfg.seed)
    )
    hyper = {"train_batch_size_per_learner": cfg.steps_per_iteration, **cfg.hyperparameters}
    try:
        config.training(**hyper)
    except TypeError as exc:
        raise ConfigError(f"bad 'hyperparameters': {exc}") from None
    return config


def progress_row(result: Mapping[str, Any], iteration: int, elapsed_s: float) -> dict[str, Any]:
    """One ``progress.csv`` row from an RLlib training result (NaN where nothing ended yet)."""
    runners = result.get("env_runners", {})
    ours = runners.get("omni_gym", {})
    steps = int(
        result.get(
            "num_env_steps_sampled_lifetime", runners.get("num_env_steps_sampled_lifetime", 0)
        )
    )
    row: dict[str, Any] = {
        "iteration": iteration,
        "env_steps": steps,
        "time_s": round(elapsed_s, 2),
        "env_steps_per_s": round(steps / elapsed_s, 1) if elapsed_s > 0 else math.nan,
        "episodes": int(runners.get("num_episodes_lifetime", 0)),
        "episode_return_mean": float(runners.get("episode_return_mean", math.nan)),
    }
    for name in PROGRESS_METRICS:
        row[name] = float(ours.get(name, math.nan))
    return row


def last_reported(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The last row in which episodes ended, with the final env steps and time; else the last.

    The robots of a batch start together, so their episodes end in bursts, and an iteration may
    end none (its return is NaN).
    """
    for row in reversed(rows):
        if math.isfinite(row["episode_return_mean"]):
            return {**row, "env_steps": rows[-1]["env_steps"], "time_s": rows[-1]["time_s"]}
    return dict(rows[-1])


def _format(row: Mapping[str, Any]) -> str:
    return (
        f"iter {row['iteration']:3d}  steps {row['env_steps']:8d}  {row['time_s']:7.1f} s  "
        f"return {row['episode_return_mean']:7.1f}  rms_pos {row['rms_pos_m']:.4f} m  "
        f"rms_heading {row['rms_heading_rad']:.4f} rad  clip {row['clip_frac']:.3f}"
    )


def train(
    cfg: RLlibConfig, out: Path, *, address: str | None = None, quiet: bool = False
) -> dict[str, Any]:
    """Train until ``cfg.total_timesteps`` env steps; write ``out``'s files.

    Args:
        cfg: The config.
        out: The output folder.
        address: A Ray cluster to run on; ``None`` starts Ray on this machine (a new local
            instance, never one another program left running).
        quiet: No per-iteration lines.

    Returns:
        The summary (also in ``summary.json``, see :func:`last_reported`).
    """
    algo_config = ppo_config(cfg)
    import ray

    set_torch_threads(cfg.torch_threads)
    out.mkdir(parents=True, exist_ok=True)
    started_ray = not ray.is_initialized()
    if started_ray and address is None:
        cpus = cfg.num_env_runners + 1  # the driver samples (0 runners) and learns
        ray.init(address="local", num_cpus=cpus, include_dashboard=False, log_to_driver=False)
    elif started_ray:
        ray.init(address=address, log_to_driver=False)
    algo = algo_config.build_algo()
    rows: list[dict[str, Any]] = []
    start = time.perf_counter()
    try:
        with (out / "progress.csv").open("w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=PROGRESS_COLUMNS)
            writer.writeheader()
            while not rows or rows[-1]["env_steps"] < cfg.total_timesteps:
                result = algo.train()
                rows.append(progress_row(result, len(rows) + 1, time.perf_counter() - start))
                writer.writerow(rows[-1])
                fh.flush()
                if not quiet:
                    print(_format(rows[-1]), flush=True)
        algo.save_to_path(str((out / "checkpoint").resolve()))
    finally:
        algo.stop()
        if started_ray:
            ray.shutdown()
    summary = {**last_reported(rows), "env_id": cfg.env_id, "seed": cfg.seed}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return summary


def _parser() -> argparse.ArgumentParser:
    parser = config_parser(
        "python -m agents.rllib_train",
        "Train RLlib PPO on the native OmniTrack vector env (needs the rllib extra).",
        "YAML config, e.g. configs/rllib/ppo_safe.yaml",
        "override a config key (dotted for nested keys), e.g. total_timesteps=16384",
    )
    parser.add_argument("--out", default="runs/rllib", help="output folder (default runs/rllib)")
    parser.add_argument(
        "--address",
        help="an existing Ray cluster (e.g. ray://host:10001); default: Ray starts on this machine",
    )
    parser.add_argument("--quiet", action="store_true", help="no per-iteration lines")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """The program; returns the exit code (2 with one ``error:`` line on bad input)."""
    args = _parser().parse_args(argv)
    try:
        path = find_config(args.config)
        raw = apply_overrides(read_yaml(path), args.overrides)
        source = f"{path} with --set overrides" if args.overrides else str(path)
        cfg = RLlibConfig.from_dict(raw, source)
        out = check_output_dir(args.out, "--out")
        out.mkdir(parents=True, exist_ok=True)
        dump_yaml(raw, out / "config.yaml")
        summary = train(cfg, out, address=args.address, quiet=args.quiet)
    except CLI_ERRORS as exc:
        return cli_error(exc)
    print(
        f"done: {summary['env_steps']} env steps in {summary['time_s']} s, "
        f"episode_return_mean {summary['episode_return_mean']:.1f}, "
        f"rms_pos {summary['rms_pos_m']:.4f} m, rms_heading {summary['rms_heading_rad']:.4f} rad "
        f"-> {out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
