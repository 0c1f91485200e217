r"""Train a stable-baselines3 agent from a YAML config.

Example::

    python -m agents.train configs/agents/ppo_safe.yaml --run-dir runs/ppo_safe
    python -m agents.train configs/agents/sac_safe.yaml --total-timesteps 5000 --seed 3 \\
        --set hyperparameters.learning_rate=1e-3 --set env_kwargs.priority=heading

The run folder gets the chosen model (``model.zip``: the better of the best evaluated one,
a behaviour-cloning warm start included, and the final one; ``summary.json``'s
``chosen_model`` says which), ``final_model.zip``, ``best_model.zip``, the resolved config
(``config.yaml``), the evaluation curve (``learning_curve.csv`` / ``.json`` / ``.png``),
``summary.json``, TensorBoard logs (``tb/``), checkpoints (``checkpoints/``) and the training
monitor files.
``--export-dir`` copies the shippable files (model, config, curve, summary) elsewhere.

With ``vectorized: true`` in the config (or ``--set vectorized=true``) the training env is the
batched env (:func:`omni_gym.integrations.sb3.make_sb3_vec_env`) with ``n_envs`` robots: one
batch per training scenario, the robots split evenly, concatenated into one SB3 ``VecEnv`` by
:class:`agents.vec_env.ConcatVecEnv` (``ppo_safe.yaml``: PPO at about 20k steps/s, against about
7k with 8 single envs; ``docs/training.md``). The periodic evaluations and the behaviour-cloning
warm start keep single envs.

A run folder that already holds a run (any of :data:`agents.run_folder.RUN_FILES`) is
refused, since the old evaluations, best model and checkpoints would mix into the new run;
``--overwrite`` deletes those files first (other files in the folder are left alone).

Each checkpoint also saves the run's state (:mod:`agents.train_state`), so that
:func:`train` can continue a run from its last checkpoint (``resume=``, what
:mod:`agents.sweep` does when a trial's process died); a ``reporter`` gets each evaluation and
checkpoint as it happens.

The warm start lives in :mod:`agents.warm_start`, the curve in :mod:`agents.learning_curve`,
the run folder's rules in :mod:`agents.run_folder`.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np

from agents.agent_config import AgentConfig, load_agent_config
from agents.cli import CLI_ERRORS, cli_error, set_torch_threads
from agents.learning_curve import classical_reference, curve_row, read_curve, write_curve
from agents.paths import check_output_dir, find_config
from agents.run_folder import export_shipped_files, prepare_run_dir
from agents.sb3_introspection import algo_class, sb3_policy_kwargs
from agents.train_state import CheckpointFiles, TrainReporter, TrainState, curve_arrays
from agents.training_envs import EVAL_SEED_OFFSET, make_training_env_fn
from agents.warm_start import behaviour_cloning
from agents.yaml_io import config_parser, dump_yaml


@dataclass
class TrainResult:
    """What a training run produced.

    Attributes:
        run_dir: The run folder.
        config: The resolved config.
        model: The final in-memory model.
        model_path: ``run_dir/model.zip`` (the chosen model).
        final_model_path: ``run_dir/final_model.zip``.
        curve: Rows ``{timesteps, mean_return, std_return, mean_length}`` of the evaluations.
        summary: The contents of ``summary.json``.
    """

    run_dir: Path
    config: AgentConfig
    model: Any
    model_path: Path
    final_model_path: Path
    curve: list[dict[str, float]]
    summary: dict[str, Any]


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = config_parser(
        "python -m agents.train",
        "Train a stable-baselines3 agent on an OmniTrack env from a YAML config.",
        "agent config, e.g. configs/agents/ppo_safe.yaml",
        "override a config key (dotted for nested keys, value parsed as YAML), repeatable: "
        "--set hyperparameters.learning_rate=1e-4 --set env_kwargs.priority=heading",
    )
    p.add_argument("--total-timesteps", type=int, help="override total_timesteps")
    p.add_argument("--seed", type=int, help="override seed")
    p.add_argument(
        "--run-dir",
        help="run folder (default: runs/<config name>-seed<seed>); refused if it already holds "
        "a run, unless --overwrite",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="if the run folder already holds a run, delete that run's files first (its "
        "models, evaluations, checkpoints, logs, curve and summary) instead of refusing",
    )
    p.add_argument("--export-dir", help="also copy the shippable files here (e.g. models/x)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _seeded_eval_callback(base: Any) -> Any:
    """An ``EvalCallback`` subclass that reseeds its env before every evaluation.

    Every evaluation then runs the same episodes (with a round-robin scenario mixture, each
    training scenario once per ``len(train_scenarios)`` episodes), so evaluation returns are
    comparable across the run and "best model" means best on a fixed set, not luckiest draw.
    A ``reporter`` (if any) gets each evaluation's mean and std return.
    """

    class SeededEvalCallback(base):  # type: ignore[misc]
        def __init__(
            self, eval_seed: int, reporter: TrainReporter | None, *args: Any, **kwargs: Any
        ) -> None:
            super().__init__(*args, **kwargs)
            self.eval_seed = eval_seed
            self.reporter = reporter

        def _on_step(self) -> bool:
            due = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
            if due:
                self.eval_env.seed(self.eval_seed)
            go_on = bool(super()._on_step())
            if due and self.reporter is not None:
                returns = self.evaluations_results[-1]
                self.reporter.evaluation(
                    self.num_timesteps, float(np.mean(returns)), float(np.std(returns))
                )
            return go_on

    return SeededEvalCallback


def _stateful_checkpoint_callback(base: Any) -> Any:
    """A ``CheckpointCallback`` subclass that also saves the run's state (``agents.train_state``).

    ``state_of(timesteps)`` gives the :class:`TrainState` at the moment of the checkpoint; the
    best model so far is copied next to it; a ``reporter`` (if any) gets the files.
    """

    class StatefulCheckpointCallback(base):  # type: ignore[misc]
        def __init__(
            self,
            state_of: Any,
            best_path: Path,
            reporter: TrainReporter | None,
            *args: Any,
            **kwargs: Any,
        ) -> None:
            super().__init__(*args, **kwargs)
            self.state_of = state_of
            self.best_path = best_path
            self.reporter = reporter

        def _on_step(self) -> bool:
            go_on = bool(super()._on_step())
            if self.n_calls % self.save_freq == 0:
                name = f"{self.name_prefix}_{self.num_timesteps}_steps"
                model_path = Path(self.save_path) / f"{name}.zip"
                state: TrainState = self.state_of(self.num_timesteps)
                state.save(model_path.with_name(f"{name}.state.json"))
                if self.best_path.is_file():
                    shutil.copyfile(self.best_path, model_path.with_name(f"{name}.best.zip"))
                if self.reporter is not None:
                    self.reporter.checkpoint(
                        CheckpointFiles.for_model(model_path), self.num_timesteps
                    )
            return go_on

    return StatefulCheckpointCallback


def _restore_run_files(out: Path, resume: CheckpointFiles) -> TrainState:
    """Put the run folder back to the state of checkpoint ``resume``; return that state.

    The evaluations and the best model that a dead attempt wrote after the checkpoint are
    replaced by those of the checkpoint, so the curve and "best" stay those of one run.
    """
    state = TrainState.load(resume.state)
    curve = out / "evaluations.npz"
    if state.eval_timesteps:
        np.savez(curve, **curve_arrays(state))
    elif curve.is_file():  # a checkpoint before the first evaluation
        curve.unlink()
    best = out / "best_model.zip"
    if resume.best is not None:
        shutil.copyfile(resume.best, best)
    elif best.is_file():
        best.unlink()
    return state


def make_training_vec_env(cfg: AgentConfig, monitor_dir: str | Path | None = None) -> Any:
    """The SB3 training env of ``cfg``, with episode statistics written to ``monitor_dir``.

    ``vectorized: true``: the batched env, one batch per training scenario, concatenated
    (:func:`agents.vec_env.make_vectorized_training_env`). Otherwise ``n_envs`` single envs (a
    scenario mixture each, if there are training scenarios) in a ``DummyVecEnv``.
    """
    if cfg.vectorized:
        from agents.vec_env import make_vectorized_training_env

        return make_vectorized_training_env(cfg, monitor_dir)
    from stable_baselines3.common.env_util import make_vec_env

    return make_vec_env(
        make_training_env_fn(cfg),
        n_envs=cfg.n_envs,
        seed=cfg.seed,
        monitor_dir=None if monitor_dir is None else str(monitor_dir),
    )


def train(
    cfg: AgentConfig,
    run_dir: str | Path,
    *,
    progress: bool = True,
    export_dir: str | Path | None = None,
    name: str = "",
    command: str = "",
    overwrite: bool = False,
    reporter: TrainReporter | None = None,
    resume: CheckpointFiles | None = None,
) -> TrainResult:
    """Train ``cfg`` into ``run_dir``.

    Args:
        cfg: The validated config.
        run_dir: The run folder (created).
        progress: Show SB3's progress bar (tqdm + rich).
        export_dir: Copy the shippable files here too.
        name: Run name for titles.
        command: The command line, recorded in ``summary.json``.
        overwrite: Delete a previous run in ``run_dir`` first (see :func:`prepare_run_dir`).
        reporter: Gets each periodic evaluation and checkpoint (:class:`TrainReporter`).
        resume: Continue the run in ``run_dir`` from this checkpoint (of the same config)
            instead of starting one: no warm start, the evaluations and best model of the
            checkpoint, training up to ``cfg.total_timesteps``.

    Raises:
        ConfigError: If ``run_dir`` already holds a run (without ``overwrite`` or ``resume``),
            or it or ``export_dir`` is not a folder; checked before anything is trained.
    """
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.noise import NormalActionNoise

    if export_dir is not None:
        check_output_dir(export_dir, "--export-dir")
    if resume is None:
        out = prepare_run_dir(run_dir, overwrite)
    else:
        out = check_output_dir(run_dir, "--run-dir")
    set_torch_threads(cfg.torch_threads)
    out.mkdir(parents=True, exist_ok=True)
    dump_yaml(cfg.as_dict(), out / "config.yaml")
    state = None if resume is None else _restore_run_files(out, resume)
    env = make_training_vec_env(cfg, out / "monitor")
    eval_seed = cfg.seed + EVAL_SEED_OFFSET
    eval_env = make_vec_env(make_training_env_fn(cfg, round_robin=True), n_envs=1, seed=eval_seed)
    extra: dict[str, Any] = {}
    if cfg.action_noise_sigma is not None:
        n_act = int(np.prod(env.action_space.shape or (1,)))
        extra["action_noise"] = NormalActionNoise(
            np.zeros(n_act), cfg.action_noise_sigma * np.ones(n_act)
        )
    if resume is None:
        model = algo_class(cfg.algo)(
            cfg.policy,
            env,
            policy_kwargs=sb3_policy_kwargs(cfg.policy_kwargs),
            tensorboard_log=str(out / "tb"),
            seed=cfg.seed,
            device=cfg.device,
            verbose=0,
            **dict(cfg.hyperparameters),
            **extra,
        )
    else:
        model = algo_class(cfg.algo).load(
            resume.model, env=env, device=cfg.device, tensorboard_log=str(out / "tb"), **extra
        )
    start = time.perf_counter()
    earlier_s = 0.0 if state is None else state.elapsed_s
    bc_losses = None if state is None else state.bc_losses
    if cfg.bc_warmstart_steps > 0 and state is None:
        bc_losses = behaviour_cloning(model, cfg, cfg.seed)
    initial: tuple[float, float] | None = None
    if state is not None:
        initial = None if state.initial is None else (state.initial[0], state.initial[1])
    elif cfg.eval_freq > 0:  # the curve's first point: the untrained (or warm-started) policy
        eval_env.seed(eval_seed)
        initial = cast(
            tuple[float, float],
            evaluate_policy(model, eval_env, n_eval_episodes=cfg.eval_episodes, deterministic=True),
        )
    callbacks: list[Any] = []
    eval_cb = None
    if cfg.eval_freq > 0:
        eval_cb = _seeded_eval_callback(EvalCallback)(
            eval_seed,
            reporter,
            eval_env,
            n_eval_episodes=cfg.eval_episodes,
            eval_freq=max(cfg.eval_freq // cfg.n_envs, 1),
            log_path=str(out),
            best_model_save_path=str(out),
            deterministic=True,
            verbose=0,
        )
        if state is not None:  # the evaluations of the run so far
            eval_cb.evaluations_timesteps = list(state.eval_timesteps)
            eval_cb.evaluations_results = [list(r) for r in state.eval_results]
            eval_cb.evaluations_length = [list(r) for r in state.eval_lengths]
            if state.best_mean_reward is not None:
                eval_cb.best_mean_reward = state.best_mean_reward
        elif initial is not None and bc_losses is not None:
            # The warm start competes for "best": fine-tuning must beat it to replace it.
            eval_cb.best_mean_reward = float(initial[0])
            model.save(out / "best_model.zip")
        callbacks.append(eval_cb)

    def state_of(timesteps: int) -> TrainState:
        """The run's state now, for a checkpoint."""
        saved = TrainState(timesteps, earlier_s + time.perf_counter() - start)
        saved.initial = None if initial is None else list(initial)
        saved.bc_losses = bc_losses
        if eval_cb is not None:
            saved.eval_timesteps = [int(t) for t in eval_cb.evaluations_timesteps]
            saved.eval_results = [[float(x) for x in r] for r in eval_cb.evaluations_results]
            saved.eval_lengths = [[int(x) for x in r] for r in eval_cb.evaluations_length]
            if np.isfinite(eval_cb.best_mean_reward):
                saved.best_mean_reward = float(eval_cb.best_mean_reward)
        return saved

    if cfg.checkpoint_freq > 0:
        callbacks.append(
            _stateful_checkpoint_callback(CheckpointCallback)(
                state_of,
                out / "best_model.zip",
                reporter,
                save_freq=max(cfg.checkpoint_freq // cfg.n_envs, 1),
                save_path=str(out / "checkpoints"),
                name_prefix=cfg.algo.lower(),
            )
        )
    with warnings.catch_warnings():
        # A vectorized training env (VecMonitor) and the single-env evaluation copy
        # (DummyVecEnv) differ in type on purpose: the episodes are the same envs.
        warnings.filterwarnings("ignore", message="Training and eval env are not of the same type")
        model.learn(
            # resumed: the steps left (SB3 adds them to the model's count)
            total_timesteps=cfg.total_timesteps - (0 if state is None else model.num_timesteps),
            callback=callbacks,
            progress_bar=progress,
            tb_log_name=cfg.algo,
            reset_num_timesteps=state is None,
        )
    wall = earlier_s + time.perf_counter() - start
    final_path = out / "final_model.zip"
    model.save(final_path)
    eval_env.seed(eval_seed)
    final_mean, final_std = cast(
        tuple[float, float],
        evaluate_policy(model, eval_env, n_eval_episodes=cfg.eval_episodes, deterministic=True),
    )
    curve = read_curve(out)
    if initial is not None:
        curve.insert(0, curve_row(0, initial[0], initial[1], float("nan")))
    if not curve or curve[-1]["timesteps"] < model.num_timesteps:
        curve.append(curve_row(model.num_timesteps, final_mean, final_std, float("nan")))
    reference = classical_reference(cfg, eval_seed, cfg.eval_episodes)
    best_path = out / "best_model.zip"
    best_mean = float(eval_cb.best_mean_reward) if eval_cb is not None else -np.inf
    use_best = best_path.is_file() and best_mean > float(final_mean)
    chosen = "best" if use_best else "final"
    warm_best = bc_losses is not None and initial is not None and best_mean == float(initial[0])
    if use_best and warm_best:  # no evaluation after the warm start beat it
        chosen = "warmstart"
    model_path = out / "model.zip"
    shutil.copyfile(best_path if use_best else final_path, model_path)
    title = f"{name or cfg.algo} on {cfg.env_id}"
    write_curve(out, curve, title, reference)
    summary: dict[str, Any] = {
        "name": name,
        "algo": cfg.algo,
        "env_id": cfg.env_id,
        "train_scenarios": list(cfg.train_scenarios),
        "n_envs": cfg.n_envs,
        "vectorized": cfg.vectorized,
        "total_timesteps": int(model.num_timesteps),
        "seed": cfg.seed,
        "wall_time_s": round(wall, 1),
        "steps_per_s": round(model.num_timesteps / wall, 1) if wall > 0 else None,
        "final_eval_return": [float(final_mean), float(final_std)],
        "best_eval_return": best_mean if np.isfinite(best_mean) else None,
        "classical_eval_return": list(reference),
        "chosen_model": chosen,
        "bc_warmstart": (
            {"steps": cfg.bc_warmstart_steps, "final_losses": bc_losses} if bc_losses else None
        ),
        "command": command,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1), encoding="utf-8")
    env.close()
    eval_env.close()
    if export_dir is not None:
        export_shipped_files(out, export_dir)
    return TrainResult(out, cfg, model, model_path, final_path, curve, summary)


def run(argv: Sequence[str] | None = None) -> TrainResult:
    """Parse ``argv``, train, and return the result (what :func:`main` does, minus printing).

    Raises:
        ConfigError: On a bad config or override, or a run folder that already holds a run.
    """
    args = build_parser().parse_args(argv)
    overrides = list(args.overrides)
    cfg = load_agent_config(find_config(args.config), overrides)
    if args.total_timesteps is not None or args.seed is not None:
        raw = cfg.as_dict()
        if args.total_timesteps is not None:
            raw["total_timesteps"] = args.total_timesteps
        if args.seed is not None:
            raw["seed"] = args.seed
        cfg = AgentConfig.from_dict(raw, "command-line options")
    name = Path(args.config).stem
    run_dir = Path(args.run_dir) if args.run_dir else Path("runs") / f"{name}-seed{cfg.seed}"
    command = "python -m agents.train " + " ".join(
        sys.argv[1:] if argv is None else [str(a) for a in argv]
    )
    return train(
        cfg,
        run_dir,
        progress=not args.no_progress,
        export_dir=args.export_dir,
        name=name,
        command=command,
        overwrite=args.overwrite,
    )


def main(argv: list[str] | None = None) -> int:
    """Train from the command line; returns the exit code (2 on bad input).

    Bad input (a config, an override, a folder, or a value that torch, stable-baselines3 or
    gymnasium refuses) is a one-line ``error: ...`` on stderr, not a traceback.
    """
    try:
        result = run(argv)
    except CLI_ERRORS as exc:
        return cli_error(exc)
    s = result.summary
    print(
        f"trained {s['algo']} on {s['env_id']} for {s['total_timesteps']} steps in "
        f"{s['wall_time_s']} s ({s['steps_per_s']} steps/s); final eval return "
        f"{s['final_eval_return'][0]:.1f} ± {s['final_eval_return'][1]:.1f}; "
        f"model: {result.model_path} ({s['chosen_model']})"
    )
    return 0


__all__ = [
    "TrainResult",
    "build_parser",
    "main",
    "make_training_vec_env",
    "prepare_run_dir",
    "run",
    "train",
]


if __name__ == "__main__":
    sys.exit(main())
