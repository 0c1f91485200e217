r"""Run a grid of ``agents.train`` trials on Ray Tune; write their table, summary and curves.

Example::

    python -m agents.sweep configs/sweeps/smoke.yaml --cpus 2          # embedded Ray
    python -m agents.sweep configs/sweeps/smoke.yaml --address head:6379  # a running cluster
    python -m agents.sweep configs/sweeps/smoke.yaml --resume          # continue it

The config (:mod:`agents.sweep_config`) names base agent configs with a budget, a grid of
overrides (keys as in ``agents.train --set``) and seeds. Each trial is one Tune trial of one
CPU that trains into a normal run folder, ``<out>/trials/<trial>/`` (:mod:`agents.sweep_trial`),
so up to ``--cpus`` (or the cluster's CPUs) trials run at once.

Into ``--out`` (default ``runs/sweeps/<name>``) go ``sweep.yaml`` (the trials, resolved),
``sweep.csv``, ``summary.md``, ``learning_curves.png`` and ``curves/`` (:mod:`agents.sweep_report`),
``trials/`` and Tune's own records (``tune/``).

Failures: a trial whose process dies is retried up to ``--max-failures`` times from the last
checkpoint Tune holds for it (Tune's ``FailureConfig``), and the retry is reported as it
happens, in ``sweep.csv`` (``attempts``) and in ``summary.md``. A trial that still fails is a
row with status ``error``, never dropped. ``--resume`` continues an interrupted sweep in the
same folder: finished trials are skipped, the others continue from their last checkpoint.

Ray is imported only when a sweep runs (``pip install 'omni_gym[sweep]'``).
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from pathlib import Path
from typing import Any

from agents.cli import CLI_ERRORS, cli_error, positive_int
from agents.config_checks import ConfigError
from agents.paths import check_output_dir
from agents.ray_backend import import_ray, init_ray
from agents.sweep_config import SweepConfig, load_sweep_config
from agents.sweep_report import write_reports
from agents.sweep_trial import CRASH_ONCE_ENV, RESULT_FILE, run_trial
from agents.yaml_io import dump_yaml, read_yaml

#: Retries of a trial whose process died (Tune's ``FailureConfig.max_failures``).
DEFAULT_MAX_FAILURES = 2


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(
        prog="python -m agents.sweep",
        description="Run a grid of agents.train trials on Ray Tune (embedded or a cluster).",
    )
    p.add_argument("config", help="sweep config, e.g. configs/sweeps/smoke.yaml")
    p.add_argument("--out", help="output folder (default: runs/sweeps/<name>)")
    p.add_argument(
        "--cpus",
        type=positive_int,
        help="CPUs of embedded Ray, one trial each (default: all of this machine's)",
    )
    p.add_argument(
        "--address",
        help="run on the Ray cluster at this address instead of embedded Ray (default: "
        "RAY_ADDRESS if set); its nodes must have omni_gym installed and see --out",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the sweep in --out: skip finished trials, continue the others from "
        "their last checkpoint",
    )
    p.add_argument(
        "--max-failures",
        type=int,
        default=DEFAULT_MAX_FAILURES,
        help=f"retries of a trial whose process died ({DEFAULT_MAX_FAILURES})",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress lines")
    return p


def prepare_sweep_dir(cfg: SweepConfig, out: Path, resume: bool) -> None:
    """Check the sweep folder: a new sweep needs a fresh one, ``--resume`` the same sweep.

    Raises:
        ConfigError: If a new sweep would mix with an old one, or ``--resume`` finds none or a
            different one.
    """
    check_output_dir(out, "--out")
    saved = out / "sweep.yaml"
    trials = {t.name: t.as_dict() for t in cfg.trials}
    if resume:
        if not saved.is_file():
            raise ConfigError(f"--resume: {str(out)!r} holds no sweep (no sweep.yaml)")
        if read_yaml(saved).get("trials") != trials:
            raise ConfigError(
                f"--resume: the sweep in {str(out)!r} has other trials than {cfg.name!r}; "
                "resume it with its own config, or choose another --out"
            )
        return
    if saved.exists() or (out / "trials").exists():
        raise ConfigError(
            f"{str(out)!r} already holds a sweep: pass --resume to continue it, or choose "
            "another --out"
        )
    out.mkdir(parents=True, exist_ok=True)
    dump_yaml({"name": cfg.name, "trials": trials}, saved)


def _progress_callback(total: int, quiet: bool) -> Any:
    """A Tune callback printing one line per trial event (start, evaluation, retry, end)."""
    from ray import tune

    class Progress(tune.Callback):  # type: ignore[misc]
        def __init__(self) -> None:
            self.finished = 0
            self.start = time.perf_counter()

        def say(self, text: str) -> None:
            if not quiet:
                print(f"[sweep {time.perf_counter() - self.start:6.0f} s] {text}", flush=True)

        def on_trial_start(
            self, iteration: int, trials: list[Any], trial: Any, **info: Any
        ) -> None:
            self.say(f"{trial.config['trial']}: started")

        def on_trial_result(
            self, iteration: int, trials: list[Any], trial: Any, result: dict[str, Any], **info: Any
        ) -> None:
            if result.get("report") == "evaluation":
                self.say(
                    f"{trial.config['trial']}: {result['env_steps']} steps, "
                    f"eval return {result['eval_return']:.1f}"
                )

        def on_trial_recover(
            self, iteration: int, trials: list[Any], trial: Any, **info: Any
        ) -> None:
            self.say(
                f"{trial.config['trial']}: its process died; retrying from its last checkpoint "
                f"(failure {trial.num_failures} of at most {trial.max_failures})"
            )

        def on_trial_error(
            self, iteration: int, trials: list[Any], trial: Any, **info: Any
        ) -> None:
            self.say(f"{trial.config['trial']}: FAILED after {trial.num_failures} failures")

        def on_trial_complete(
            self, iteration: int, trials: list[Any], trial: Any, **info: Any
        ) -> None:
            self.finished += 1
            last = trial.last_result or {}
            self.say(
                f"{trial.config['trial']}: finished ({self.finished}/{total}), eval return "
                f"{last.get('eval_return', float('nan')):.1f}, RMS pos "
                f"{last.get('rms_pos_m', float('nan')):.4f} m"
            )

    return Progress()


def run_sweep(
    cfg: SweepConfig,
    out: str | Path,
    *,
    cpus: int | None = None,
    address: str | None = None,
    resume: bool = False,
    max_failures: int = DEFAULT_MAX_FAILURES,
    progress: bool = True,
) -> dict[str, Path]:
    """Run the sweep's trials on Ray Tune and write its outputs.

    Args:
        cfg: The sweep.
        out: The sweep folder.
        cpus: CPUs of embedded Ray (one trial each).
        address: A running Ray cluster (default ``RAY_ADDRESS``, else embedded Ray).
        resume: Continue the sweep in ``out`` (finished trials are skipped).
        max_failures: Retries of a trial whose process died.
        progress: Print a line per trial event.

    Returns:
        The written files by kind (:func:`agents.sweep_report.write_reports`).

    Raises:
        ConfigError: On a sweep folder that does not fit (see :func:`prepare_sweep_dir`).
    """
    outdir = Path(out).resolve()
    prepare_sweep_dir(cfg, outdir, resume)
    import_ray()
    from ray import tune

    todo = [t for t in cfg.trials if not (outdir / "trials" / t.name / RESULT_FILE).is_file()]
    if progress and len(todo) < len(cfg.trials):
        print(f"[sweep] {len(cfg.trials) - len(todo)} finished trials skipped", flush=True)
    statuses: dict[str, str] = {}
    if todo:
        init_ray(address, cpus)
        shared = {
            "trials": {t.name: t.as_dict() for t in cfg.trials},
            "out": str(outdir),
            "evaluation": {"scenarios": list(cfg.eval_scenarios), "seeds": list(cfg.eval_seeds)},
            "crash_once": os.environ.get(CRASH_ONCE_ENV, ""),
        }
        trainable = tune.with_resources(tune.with_parameters(run_trial, sweep=shared), {"cpu": 1})
        runs = len(list((outdir / "tune").glob("run-*"))) if (outdir / "tune").is_dir() else 0
        tuner = tune.Tuner(
            trainable,
            param_space={"trial": tune.grid_search([t.name for t in todo])},
            tune_config=tune.TuneConfig(
                # A worker process runs one trial after another: the imports and the compiled
                # kernels are loaded once per process, not per trial (each trial seeds itself).
                reuse_actors=True,
                trial_name_creator=lambda trial: str(trial.config["trial"]),
                trial_dirname_creator=lambda trial: str(trial.config["trial"]),
            ),
            run_config=tune.RunConfig(
                name=f"run-{runs + 1}",
                storage_path=str(outdir / "tune"),
                failure_config=tune.FailureConfig(max_failures=max_failures),
                # every checkpoint is kept (a few small files): with num_to_keep Tune would
                # snapshot its whole experiment state at each of them
                checkpoint_config=tune.CheckpointConfig(num_to_keep=None),
                callbacks=[_progress_callback(len(todo), not progress)],
                verbose=0,
            ),
        )
        results = tuner.fit()
        for r in results:
            if r.error is not None:
                statuses[str(r.config["trial"])] = "error"
    return write_reports(cfg, outdir, statuses)


def main(argv: list[str] | None = None) -> int:
    """Run a sweep from the command line; returns the exit code (2 on bad input).

    Bad input is a one-line ``error: ...`` on stderr (see :data:`agents.cli.CLI_ERRORS`);
    1 if a trial failed.
    """
    args = build_parser().parse_args(argv)
    try:
        cfg = load_sweep_config(args.config)
        out = Path(args.out) if args.out else Path("runs") / "sweeps" / cfg.name
        files = run_sweep(
            cfg,
            out,
            cpus=args.cpus,
            address=args.address,
            resume=args.resume,
            max_failures=args.max_failures,
            progress=not args.no_progress,
        )
    except CLI_ERRORS as exc:
        return cli_error(exc)
    print(files["summary"].read_text(encoding="utf-8"))
    print("wrote " + ", ".join(str(p) for p in files.values()))
    with files["csv"].open(encoding="utf-8") as f:
        failed = [r["trial"] for r in csv.DictReader(f) if r["status"] != "finished"]
    return 1 if failed else 0


def _entry() -> None:
    sys.exit(main())


if __name__ == "__main__":
    _entry()


__all__ = ["DEFAULT_MAX_FAILURES", "build_parser", "main", "prepare_sweep_dir", "run_sweep"]
