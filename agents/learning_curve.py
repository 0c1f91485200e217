"""The learning curve of a run: evaluation rows, the classical reference line, its files.

A row is ``{timesteps, mean_return, std_return, mean_length}``; the files are
``learning_curve.csv`` / ``.json`` (with the classical controller's mean return as a column)
and ``learning_curve.png``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from agents.agent_config import AgentConfig
from agents.csv_files import write_csv
from agents.plots import learning_curve_plot
from agents.training_envs import episode_env, make_training_env_fn


def curve_row(timesteps: float, mean: float, std: float, length: float) -> dict[str, float]:
    """One row of the curve: evaluation returns (mean, std) and mean episode length at a step."""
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
        teacher = ClassicalPolicy(episode_env(env))
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(teacher.predict(obs)[0])
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    env.close()
    return float(np.mean(returns)), float(np.std(returns))


def read_curve(run_dir: Path) -> list[dict[str, float]]:
    """The rows of the periodic evaluations (``EvalCallback``'s ``evaluations.npz``), if any."""
    path = run_dir / "evaluations.npz"
    if not path.is_file():
        return []
    data = np.load(path)
    rows = []
    for t, res, lengths in zip(data["timesteps"], data["results"], data["ep_lengths"], strict=True):
        rows.append(curve_row(t, np.mean(res), np.std(res), np.mean(lengths)))
    return rows


def write_curve(
    run_dir: Path,
    curve: list[dict[str, float]],
    title: str,
    reference: tuple[float, float] | None = None,
) -> None:
    """Write ``learning_curve.csv`` / ``.json`` and, if there are rows, ``learning_curve.png``.

    Args:
        run_dir: The run folder.
        curve: The rows (:func:`curve_row`).
        title: The plot's title.
        reference: The classical controller's (mean, std) return, a column and a line.
    """
    keys = ["timesteps", "mean_return", "std_return", "mean_length", "classical_mean_return"]
    rows = [{**r, "classical_mean_return": reference[0] if reference else None} for r in curve]
    write_csv(rows, run_dir / "learning_curve.csv", fieldnames=keys)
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


__all__ = [
    "classical_reference",
    "curve_row",
    "read_curve",
    "write_curve",
]
