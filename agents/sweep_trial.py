"""One trial of :mod:`agents.sweep`: what runs in a Ray Tune worker process.

The trial trains its agent config into its run folder with :func:`agents.train.train` (a
normal run folder: model, config, curve, checkpoints, summary), reporting each evaluation and
checkpoint to Tune, then evaluates the chosen model (``model.zip``) on the sweep's evaluation
scenarios. It adds two files to the run folder:

- ``sweep_trial.json``: every attempt (Ray node id, host name, process id, start time, the
  steps it resumed from), so a retried trial and where it ran are on record;
- ``sweep_result.json``: the trial's result (written last: a folder with it is finished).

Where a trial starts from: a finished run folder is not trained again; a retry after the
trial's process died starts from the last checkpoint Tune holds (``tune.get_checkpoint``); a
trial of an interrupted sweep (``--resume``) from the last checkpoint in its run folder;
otherwise from scratch.
"""

from __future__ import annotations

import json
import os
import socket
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents.sweep_config import TrialSpec
from agents.train_state import CheckpointFiles, latest_checkpoint
from agents.yaml_io import read_json

#: Attempts of a trial and where they ran.
ATTEMPTS_FILE = "sweep_trial.json"
#: A finished trial's result.
RESULT_FILE = "sweep_result.json"
#: Test hook: a trial whose name equals this variable's value exits its process (code 3) right
#: after its first checkpoint, on its first attempt only, as a crash would.
CRASH_ONCE_ENV = "OMNI_GYM_SWEEP_CRASH_ONCE"
#: The metrics of ``sweep_result.json`` (and ``sweep.csv``), besides the trial's identity.
RESULT_METRICS = ("final_eval_return", "eval_return", "rms_pos_m", "rms_heading_rad")


def record_attempt(run_dir: Path, spec: TrialSpec, resumed_from: int | None) -> int:
    """Append this attempt (node, host, pid, time) to ``sweep_trial.json``; its number (1, ...)."""
    from ray import get_runtime_context

    path = run_dir / ATTEMPTS_FILE
    record = read_json(path, missing_ok=True) or {"trial": spec.name, "attempts": []}
    record["attempts"].append(
        {
            "node_id": get_runtime_context().get_node_id(),
            "hostname": socket.gethostname(),
            "pid": os.getpid(),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "started_unix": time.time(),
            "resumed_from_steps": resumed_from,
        }
    )
    run_dir.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1), encoding="utf-8")
    return len(record["attempts"])


class TuneReporter:
    """Reports a training run's evaluations and checkpoints to Ray Tune (``agents.train_state``).

    Args:
        spec: The trial.
        crash: Exit the process after the first checkpoint (the :data:`CRASH_ONCE_ENV` hook).
    """

    def __init__(self, spec: TrialSpec, crash: bool = False) -> None:
        self.spec = spec
        self.crash = crash
        self.last: dict[str, Any] = {"env_steps": 0}

    def evaluation(self, timesteps: int, mean_return: float, std_return: float) -> None:
        """Report an evaluation (Tune's progress table shows it)."""
        from ray import tune

        self.last = {"env_steps": timesteps, "eval_return": mean_return, "eval_std": std_return}
        tune.report({**self.last, "report": "evaluation"})

    def checkpoint(self, files: CheckpointFiles, timesteps: int) -> None:
        """Hand the checkpoint to Tune, which keeps it for a retry of the trial."""
        from ray import tune

        with tempfile.TemporaryDirectory() as tmp:
            files.copy_to(Path(tmp))
            metrics = {**self.last, "env_steps": timesteps, "report": "checkpoint"}
            tune.report(metrics, checkpoint=tune.Checkpoint.from_directory(tmp))
        if self.crash:
            os._exit(3)


def tune_checkpoint(run_dir: Path) -> CheckpointFiles | None:
    """The last checkpoint Tune holds for this trial, copied into the run folder, or None."""
    from ray import tune

    held = tune.get_checkpoint()
    if held is None:
        return None
    with held.as_directory() as folder:
        model = next(Path(folder).glob("*_steps.zip"))
        return CheckpointFiles.for_model(model).copy_to(run_dir / "checkpoints")


def evaluate_trial(run_dir: Path, scenarios: tuple[str, ...], seeds: tuple[int, ...]) -> Any:
    """Evaluate the run's chosen model on the scenarios: (per-scenario summaries, pooled means)."""
    from agents.entries import evaluate_entry
    from agents.leaderboard_config import EntryConfig
    from agents.model_loading import load_model
    from omni_gym.benchmark.scenarios import get_scenario

    entry = EntryConfig.from_dict(
        {"name": run_dir.name, "kind": "model", "model": str(run_dir)}, "the sweep"
    )
    model = load_model(run_dir)
    per_scenario = {}
    episodes = []
    for name in scenarios:
        res = evaluate_entry(entry, get_scenario(name), model=model, seeds=seeds or None)
        per_scenario[res.scenario] = {k: v.mean for k, v in res.summary.items()}
        episodes += res.episodes
    pooled = {
        "eval_return": float(np.mean([m.episode_return for m in episodes])),
        "rms_pos_m": float(np.mean([m.rms_pos_m for m in episodes])),
        "rms_heading_rad": float(np.mean([m.rms_heading_rad for m in episodes])),
    }
    return per_scenario, pooled


def run_trial(param: dict[str, Any], sweep: dict[str, Any]) -> None:
    """The Tune trainable: train one trial into its run folder and evaluate it.

    Args:
        param: Tune's config of the trial: ``{"trial": name}`` (one value of the grid search,
            so Tune's tables show the name, not the whole config).
        sweep: What every trial shares (``tune.with_parameters``): ``{"trials": {name:
            TrialSpec.as_dict()}, "out": sweep folder, "evaluation": {"scenarios": [...],
            "seeds": [...]}, "crash_once": a trial name or ""}``.
    """
    import logging

    from ray import tune

    from agents.cli import set_torch_threads
    from agents.train import train

    logging.getLogger("ray.train").setLevel(logging.WARNING)  # not a line per checkpoint

    spec = TrialSpec.from_dict(sweep["trials"][param["trial"]])
    run_dir = Path(sweep["out"]) / "trials" / spec.name
    done = read_json(run_dir / RESULT_FILE, missing_ok=True)
    if done is not None:  # finished earlier: report its result, train nothing
        tune.report({"report": "result", **{k: done[k] for k in ("env_steps", *RESULT_METRICS)}})
        return
    resume = tune_checkpoint(run_dir) or latest_checkpoint(run_dir / "checkpoints")
    attempt = record_attempt(run_dir, spec, None if resume is None else resume.steps())
    crash = sweep.get("crash_once") == spec.name and attempt == 1
    set_torch_threads(1)
    result = train(
        spec.agent_config(),
        run_dir,
        progress=False,
        name=spec.point,
        command=f"python -m agents.sweep (trial {spec.name})",
        overwrite=resume is None,
        reporter=TuneReporter(spec, crash),
        resume=resume,
    )
    evaluation = sweep["evaluation"]
    per_scenario, pooled = evaluate_trial(
        run_dir, tuple(evaluation["scenarios"]), tuple(evaluation["seeds"])
    )
    record = read_json(run_dir / ATTEMPTS_FILE, missing_ok=True)
    summary = result.summary
    payload = {
        "trial": spec.name,
        "env_steps": summary["total_timesteps"],
        "wall_time_s": summary["wall_time_s"],
        "trial_time_s": round(time.time() - record["attempts"][0]["started_unix"], 1),
        "final_eval_return": summary["final_eval_return"][0],
        **pooled,
        "attempts": len(record["attempts"]),
        "scenarios": per_scenario,
    }
    (run_dir / RESULT_FILE).write_text(json.dumps(payload, indent=1), encoding="utf-8")
    tune.report({"report": "result", **{k: payload[k] for k in ("env_steps", *RESULT_METRICS)}})


__all__ = [
    "ATTEMPTS_FILE",
    "CRASH_ONCE_ENV",
    "RESULT_FILE",
    "RESULT_METRICS",
    "TuneReporter",
    "evaluate_trial",
    "record_attempt",
    "run_trial",
    "tune_checkpoint",
]
