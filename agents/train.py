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

A run folder that already holds a run (any of :data:`RUN_FILES`) is refused, since the old
evaluations, best model and checkpoints would mix into the new run; ``--overwrite`` deletes
those files first (other files in the folder are left alone).
"""

from __future__ import annotations

import argparse
import csv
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

from agents.common import (
    CLI_ERRORS,
    EVAL_SEED_OFFSET,
    ScenarioMixtureEnv,
    check_output_dir,
    cli_error,
    find_config,
    make_training_env_fn,
    set_torch_threads,
)
from agents.config import AgentConfig, ConfigError, algo_class, dump_yaml, load_agent_config
from agents.plots import learning_curve_plot

#: Std of the noise added to the teacher's executed actions in the behaviour-cloning data.
TEACHER_NOISE = 0.05
#: Exploration std (before the tanh) a behaviour-cloned SAC actor starts with.
BC_SAC_STD = 0.05
#: Files ``--export-dir`` copies.
SHIPPED_FILES = (
    "model.zip",
    "config.yaml",
    "learning_curve.csv",
    "learning_curve.json",
    "learning_curve.png",
    "summary.json",
)
#: Everything a run writes into its folder: a folder holding any of these holds a run.
RUN_FILES = (
    *SHIPPED_FILES,
    "final_model.zip",
    "best_model.zip",
    "evaluations.npz",
    "checkpoints",
    "monitor",
    "tb",
)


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
    p = argparse.ArgumentParser(
        prog="python -m agents.train",
        description="Train a stable-baselines3 agent on an OmniTrack env from a YAML config.",
    )
    p.add_argument("config", help="agent config, e.g. configs/agents/ppo_safe.yaml")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config key (dotted for nested keys, value parsed as YAML), repeatable: "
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


def _policy_kwargs(cfg: AgentConfig) -> dict[str, Any]:
    import torch

    out = dict(cfg.policy_kwargs)
    if "activation_fn" in out:
        out["activation_fn"] = {
            "tanh": torch.nn.Tanh,
            "relu": torch.nn.ReLU,
            "elu": torch.nn.ELU,
            "leaky_relu": torch.nn.LeakyReLU,
        }[out["activation_fn"]]
    if isinstance(out.get("net_arch"), dict):
        out["net_arch"] = dict(out["net_arch"])
    return out


def prepare_run_dir(run_dir: str | Path, overwrite: bool = False) -> Path:
    """Check (and with ``overwrite`` clear) a run folder before training into it.

    Args:
        run_dir: The run folder (it need not exist).
        overwrite: Delete the files of a previous run in it (:data:`RUN_FILES`) instead of
            refusing.

    Returns:
        The folder (not created here).

    Raises:
        ConfigError: If it is not a folder, or holds a run and ``overwrite`` is false.
    """
    out = check_output_dir(run_dir, "--run-dir")
    if not out.is_dir():
        return out
    old = [out / f for f in RUN_FILES if (out / f).exists()]
    if not old:
        return out
    if not overwrite:
        names = ", ".join(p.name for p in old)
        raise ConfigError(
            f"run folder {str(out)!r} already holds a run ({names}); its evaluations, best model "
            "and checkpoints would mix into the new run: pass --overwrite to delete them, or "
            "choose another --run-dir"
        )
    for p in old:
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()
    return out


def _row(timesteps: float, mean: float, std: float, length: float) -> dict[str, float]:
    return {
        "timesteps": float(timesteps),
        "mean_return": float(mean),
        "std_return": float(std),
        "mean_length": float(length),
    }


def classical_reference(cfg: AgentConfig, seed: int, episodes: int) -> tuple[float, float]:
    """Return (mean, std) of the classical controller on the evaluation episodes of a run.

    The same episodes as the periodic evaluations (round-robin scenario mixture reset with
    ``seed``), the controller with the env's strategy and priority: the reference line of the
    learning curve.
    """
    from omni_gym.benchmark.policies import ClassicalPolicy

    env = make_training_env_fn(cfg, round_robin=True)()
    returns = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed) if k == 0 else env.reset()
        teacher = ClassicalPolicy(env.active if isinstance(env, ScenarioMixtureEnv) else env)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(teacher.predict(obs)[0])
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    env.close()
    return float(np.mean(returns)), float(np.std(returns))


def _read_curve(run_dir: Path) -> list[dict[str, float]]:
    path = run_dir / "evaluations.npz"
    if not path.is_file():
        return []
    data = np.load(path)
    rows = []
    for t, res, lengths in zip(data["timesteps"], data["results"], data["ep_lengths"], strict=True):
        rows.append(_row(t, np.mean(res), np.std(res), np.mean(lengths)))
    return rows


def _write_curve(
    run_dir: Path,
    curve: list[dict[str, float]],
    title: str,
    reference: tuple[float, float] | None = None,
) -> None:
    keys = ["timesteps", "mean_return", "std_return", "mean_length", "classical_mean_return"]
    rows = [{**r, "classical_mean_return": reference[0] if reference else None} for r in curve]
    with (run_dir / "learning_curve.csv").open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    (run_dir / "learning_curve.json").write_text(json.dumps(rows, indent=1), encoding="utf-8")
    if curve:
        learning_curve_plot(
            [r["timesteps"] for r in curve],
            [r["mean_return"] for r in curve],
            [r["std_return"] for r in curve],
            run_dir / "learning_curve.png",
            title,
            reference=reference[0] if reference else None,
        )


@dataclass
class TeacherData:
    """Transitions of the (slightly perturbed) classical controller on the training envs.

    Attributes:
        obs: Observations, ``(N, obs_dim)``.
        teacher_action: The teacher's (noise-free) actions, the imitation targets.
        action: The executed actions (teacher + ``TEACHER_NOISE``, clipped to the box).
        reward: Rewards of the executed actions.
        next_obs: The observations after each step (the true last one at an episode end).
        terminated: Episode terminated after the step.
        truncated: Episode truncated (time limit) after the step.
        returns: Discounted rewards-to-go within each episode.
    """

    obs: np.ndarray[Any, Any]
    teacher_action: np.ndarray[Any, Any]
    action: np.ndarray[Any, Any]
    reward: np.ndarray[Any, Any]
    next_obs: np.ndarray[Any, Any]
    terminated: np.ndarray[Any, Any]
    truncated: np.ndarray[Any, Any]
    returns: np.ndarray[Any, Any]


def collect_teacher_transitions(
    cfg: AgentConfig, steps: int, gamma: float, seed: int
) -> TeacherData:
    """Run the classical controller on the training envs and record its transitions.

    The teacher is :class:`omni_gym.benchmark.policies.ClassicalPolicy` with the env's strategy and
    priority (and, in a scenario mixture, the active member's model robot); the env executes
    its action plus Gaussian noise (``TEACHER_NOISE``) so the data covers states next to its
    path. The returns are the discounted rewards-to-go (``gamma``) within each episode.
    """
    from omni_gym.benchmark.policies import ClassicalPolicy

    env = make_training_env_fn(cfg)()
    cols: dict[str, list[Any]] = {k: [] for k in TeacherData.__dataclass_fields__}
    rng = np.random.default_rng(seed)
    while len(cols["obs"]) < steps:
        obs, _ = env.reset(seed=int(rng.integers(2**31 - 1)))
        teacher = ClassicalPolicy(env.active if isinstance(env, ScenarioMixtureEnv) else env)
        rewards: list[float] = []
        done = False
        while not done:
            action, _ = teacher.predict(obs)
            # Execute a slightly perturbed action, to visit states next to the teacher's path.
            noisy = np.clip(action + rng.normal(0.0, TEACHER_NOISE, action.shape), -1.0, 1.0)
            noisy = noisy.astype(np.float32)
            next_obs, reward, terminated, truncated, _ = env.step(noisy)
            for key, value in (
                ("obs", obs),
                ("teacher_action", action),
                ("action", noisy),
                ("reward", float(reward)),
                ("next_obs", next_obs),
                ("terminated", bool(terminated)),
                ("truncated", bool(truncated and not terminated)),
            ):
                cols[key].append(value)
            rewards.append(float(reward))
            obs = next_obs
            done = terminated or truncated
        g, rets = 0.0, []
        for r in reversed(rewards):
            g = r + gamma * g
            rets.append(g)
        cols["returns"] += rets[::-1]
    env.close()
    n = min(steps, len(cols["obs"]))
    dtypes = {"terminated": np.bool_, "truncated": np.bool_}
    return TeacherData(
        **{k: np.asarray(v[:n], dtype=dtypes.get(k, np.float32)) for k, v in cols.items()}
    )


def collect_teacher_data(
    cfg: AgentConfig, steps: int, gamma: float, seed: int
) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any], np.ndarray[Any, Any]]:
    """Observations, teacher actions and returns of :func:`collect_teacher_transitions`."""
    data = collect_teacher_transitions(cfg, steps, gamma, seed)
    return data.obs, data.teacher_action, data.returns


def behaviour_cloning(model: Any, cfg: AgentConfig, seed: int) -> dict[str, float]:
    """Warm-start a model by imitating the classical controller (see ``bc_warmstart_steps``).

    PPO: fits the policy mean to the teacher's actions and the value net to its discounted
    returns, so that PPO starts from the classical controller with a consistent critic instead
    of from noise. SAC / TD3: see :func:`behaviour_cloning_off_policy`.

    Returns:
        The final losses ``{"policy": ..., "value": ...}``.
    """
    if cfg.algo != "PPO":
        return behaviour_cloning_off_policy(model, cfg, seed)
    import torch

    obs, act, ret = collect_teacher_data(cfg, cfg.bc_warmstart_steps, float(model.gamma), seed)
    policy = model.policy
    opt = torch.optim.Adam(policy.parameters(), lr=1e-3)
    o, a, r = (torch.as_tensor(x) for x in (obs, act, ret))
    gen = torch.Generator().manual_seed(seed)
    losses = {"policy": float("nan"), "value": float("nan")}
    policy.set_training_mode(True)
    for _ in range(cfg.bc_warmstart_epochs):
        perm = torch.randperm(len(o), generator=gen)
        for i in range(0, len(o), 256):
            idx = perm[i : i + 256]
            mean = policy.get_distribution(o[idx]).distribution.mean
            loss_pi = torch.nn.functional.mse_loss(mean, a[idx])
            loss_v = torch.nn.functional.mse_loss(policy.predict_values(o[idx]).flatten(), r[idx])
            loss = loss_pi + 1e-3 * loss_v  # returns are O(100): keep the critic from dominating
            opt.zero_grad()
            loss.backward()  # type: ignore[no-untyped-call,unused-ignore]
            opt.step()
            losses = {"policy": loss_pi.item(), "value": loss_v.item()}
    policy.set_training_mode(False)
    return losses


def behaviour_cloning_off_policy(model: Any, cfg: AgentConfig, seed: int) -> dict[str, float]:
    """Warm-start a SAC or TD3 model from the classical controller.

    - Actor: its deterministic action (SAC: ``tanh`` of the Gaussian mean; TD3: the actor's
      output) is fitted to the teacher's actions; SAC's log-std to ``log(BC_SAC_STD)``, so
      exploration starts small, next to the teacher.
    - Critics: every Q-net is fitted to the discounted returns of the executed (perturbed)
      teacher actions, a Monte-Carlo estimate of the teacher's Q; the target nets are copied.
    - Replay buffer: pre-filled with the teacher's transitions (time-limit truncations flagged
      as such), so the first gradient steps see good data rather than random actions.
    - ``bc_critic_steps`` updates of the critic alone on that buffer (TD targets), then, with
      ``bc_anchor_coef``, the actor is anchored to the warm start (:func:`anchor_actor`).

    Returns:
        The final losses ``{"policy": ..., "value": ...}`` (value: mean over the Q-nets).
    """
    import torch

    data = collect_teacher_transitions(cfg, cfg.bc_warmstart_steps, float(model.gamma), seed)
    _prefill_replay_buffer(model, data)
    actor, critic = model.actor, model.critic
    opt_pi = torch.optim.Adam(actor.parameters(), lr=1e-3)
    opt_q = torch.optim.Adam(critic.parameters(), lr=1e-3)
    o, a, ax, r = (
        torch.as_tensor(x) for x in (data.obs, data.teacher_action, data.action, data.returns)
    )
    target_log_std = float(np.log(BC_SAC_STD))
    gen = torch.Generator().manual_seed(seed)
    losses = {"policy": float("nan"), "value": float("nan")}
    model.policy.set_training_mode(True)
    for _ in range(cfg.bc_warmstart_epochs):
        perm = torch.randperm(len(o), generator=gen)
        for i in range(0, len(o), 256):
            idx = perm[i : i + 256]
            if cfg.algo == "SAC":
                mean, log_std, _ = actor.get_action_dist_params(o[idx])
                loss_pi = torch.nn.functional.mse_loss(torch.tanh(mean), a[idx])
                loss_std = torch.nn.functional.mse_loss(
                    log_std, torch.full_like(log_std, target_log_std)
                )
                loss_a = loss_pi + 1e-2 * loss_std
            else:
                loss_pi = torch.nn.functional.mse_loss(actor(o[idx]), a[idx])
                loss_a = loss_pi
            opt_pi.zero_grad()
            loss_a.backward()  # type: ignore[no-untyped-call,unused-ignore]
            opt_pi.step()
            qs = critic(o[idx], ax[idx])
            loss_q = sum(torch.nn.functional.mse_loss(q.flatten(), r[idx]) for q in qs) / len(qs)
            opt_q.zero_grad()
            loss_q.backward()  # type: ignore[union-attr,no-untyped-call,unused-ignore]
            opt_q.step()
            losses = {"policy": loss_pi.item(), "value": loss_q.item()}  # type: ignore[union-attr]
    model.policy.set_training_mode(False)
    model.critic_target.load_state_dict(critic.state_dict())
    if hasattr(model, "actor_target"):  # TD3
        model.actor_target.load_state_dict(actor.state_dict())
    if cfg.bc_critic_steps > 0:
        _train_critic_only(model, cfg.bc_critic_steps)
    if cfg.bc_anchor_coef > 0:
        anchor_actor(model, cfg.algo, cfg.bc_anchor_coef)
    return losses


def _train_critic_only(model: Any, steps: int) -> None:
    """Run the algorithm's own update ``steps`` times with the actor frozen.

    The actor optimizer then sees no gradients and skips it; the target nets follow by Polyak
    averaging as usual.
    """
    from stable_baselines3.common.logger import Logger

    actor_params = list(model.actor.parameters())
    for param in actor_params:
        param.requires_grad_(False)
    had_logger = hasattr(model, "_logger")
    if not had_logger:  # before learn(): a silent logger, learn() installs the real one
        model._logger = Logger(folder=None, output_formats=[])
    try:
        model.train(gradient_steps=steps, batch_size=model.batch_size)
    finally:
        for param in actor_params:
            param.requires_grad_(True)
        if not had_logger:
            del model._logger


def _deterministic_action(actor: Any, algo: str, obs: Any) -> Any:
    import torch

    if algo == "SAC":
        return torch.tanh(actor.get_action_dist_params(obs)[0])
    return actor(obs)


def anchor_actor(model: Any, algo: str, coef: float, batch_size: int = 256) -> None:
    """Keep an off-policy actor near its current (warm-started) policy while it trains.

    Wraps the actor optimizer's ``step``: before each actor update it adds the gradient of
    ``coef · mean ‖a(s) − a_0(s)‖²`` over a replay batch, ``a`` the actor's deterministic
    action and ``a_0`` that of a frozen copy taken now (the TD3+BC idea, with the warm start
    as the reference). Nothing is saved with the model: a reloaded one is a plain SAC / TD3.
    """
    import copy

    import torch

    reference = copy.deepcopy(model.actor)
    for param in reference.parameters():
        param.requires_grad_(False)
    optimizer = model.actor.optimizer
    plain_step = optimizer.step

    def step(*args: Any, **kwargs: Any) -> Any:
        obs = model.replay_buffer.sample(batch_size).observations
        with torch.no_grad():
            target = _deterministic_action(reference, algo, obs)
        loss = torch.nn.functional.mse_loss(_deterministic_action(model.actor, algo, obs), target)
        (coef * loss).backward()  # type: ignore[no-untyped-call,unused-ignore]
        return plain_step(*args, **kwargs)

    optimizer.step = step


def _prefill_replay_buffer(model: Any, data: TeacherData) -> None:
    """Add the teacher's transitions to an off-policy model's replay buffer."""
    n_envs = int(model.n_envs)
    n = (len(data.obs) // n_envs) * n_envs
    done = data.terminated | data.truncated
    for i in range(0, n, n_envs):
        sl = slice(i, i + n_envs)
        model.replay_buffer.add(
            data.obs[sl],
            data.next_obs[sl],
            data.action[sl],
            data.reward[sl],
            done[sl],
            [{"TimeLimit.truncated": bool(t)} for t in data.truncated[sl]],
        )


def _seeded_eval_callback(base: Any) -> Any:
    """An ``EvalCallback`` subclass that reseeds its env before every evaluation.

    Every evaluation then runs the same episodes (with a round-robin scenario mixture, each
    training scenario once per ``len(train_scenarios)`` episodes), so evaluation returns are
    comparable across the run and "best model" means best on a fixed set, not luckiest draw.
    """

    class SeededEvalCallback(base):  # type: ignore[misc]
        def __init__(self, eval_seed: int, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.eval_seed = eval_seed

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.seed(self.eval_seed)
            return bool(super()._on_step())

    return SeededEvalCallback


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

    Raises:
        ConfigError: If ``run_dir`` already holds a run (without ``overwrite``), or it or
            ``export_dir`` is not a folder; checked before anything is trained.
    """
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.noise import NormalActionNoise

    if export_dir is not None:
        check_output_dir(export_dir, "--export-dir")
    out = prepare_run_dir(run_dir, overwrite)
    set_torch_threads(cfg.torch_threads)
    out.mkdir(parents=True, exist_ok=True)
    dump_yaml(cfg.as_dict(), out / "config.yaml")
    env = make_training_vec_env(cfg, out / "monitor")
    eval_seed = cfg.seed + EVAL_SEED_OFFSET
    eval_env = make_vec_env(make_training_env_fn(cfg, round_robin=True), n_envs=1, seed=eval_seed)
    extra: dict[str, Any] = {}
    if cfg.action_noise_sigma is not None:
        n_act = int(np.prod(env.action_space.shape or (1,)))
        extra["action_noise"] = NormalActionNoise(
            np.zeros(n_act), cfg.action_noise_sigma * np.ones(n_act)
        )
    model = algo_class(cfg.algo)(
        cfg.policy,
        env,
        policy_kwargs=_policy_kwargs(cfg),
        tensorboard_log=str(out / "tb"),
        seed=cfg.seed,
        device=cfg.device,
        verbose=0,
        **dict(cfg.hyperparameters),
        **extra,
    )
    start = time.perf_counter()
    bc_losses = None
    if cfg.bc_warmstart_steps > 0:
        bc_losses = behaviour_cloning(model, cfg, cfg.seed)
    initial: tuple[float, float] | None = None
    if cfg.eval_freq > 0:  # the curve's first point: the untrained (or warm-started) policy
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
            eval_env,
            n_eval_episodes=cfg.eval_episodes,
            eval_freq=max(cfg.eval_freq // cfg.n_envs, 1),
            log_path=str(out),
            best_model_save_path=str(out),
            deterministic=True,
            verbose=0,
        )
        if initial is not None and bc_losses is not None:
            # The warm start competes for "best": fine-tuning must beat it to replace it.
            eval_cb.best_mean_reward = float(initial[0])
            model.save(out / "best_model.zip")
        callbacks.append(eval_cb)
    if cfg.checkpoint_freq > 0:
        callbacks.append(
            CheckpointCallback(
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
            total_timesteps=cfg.total_timesteps,
            callback=callbacks,
            progress_bar=progress,
            tb_log_name=cfg.algo,
        )
    wall = time.perf_counter() - start
    final_path = out / "final_model.zip"
    model.save(final_path)
    eval_env.seed(eval_seed)
    final_mean, final_std = cast(
        tuple[float, float],
        evaluate_policy(model, eval_env, n_eval_episodes=cfg.eval_episodes, deterministic=True),
    )
    curve = _read_curve(out)
    if initial is not None:
        curve.insert(0, _row(0, initial[0], initial[1], float("nan")))
    if not curve or curve[-1]["timesteps"] < model.num_timesteps:
        curve.append(_row(model.num_timesteps, final_mean, final_std, float("nan")))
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
    _write_curve(out, curve, title, reference)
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
        dest = Path(export_dir)
        dest.mkdir(parents=True, exist_ok=True)
        for f in SHIPPED_FILES:
            if (out / f).is_file():
                shutil.copyfile(out / f, dest / f)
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


if __name__ == "__main__":
    sys.exit(main())
