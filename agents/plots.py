"""Plots: the paper's Fig. 2 layout, learning curves, leaderboard bars (matplotlib, Agg)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from omni_gym.benchmark.evaluation import EpisodeRecord


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fig2_plot(records: Mapping[str, EpisodeRecord], path: str | Path, title: str = "") -> Path:
    """The paper's Fig. 2 layout, one column per run.

    Rows: trajectory against the reference; position errors ``x_d − x``, ``y_d − y`` over time;
    the heading error over time; commanded (dashed) and measured (solid) wheel speeds against
    the limits ``±q̇_max`` (thick lines).

    Args:
        records: Column title -> recorded episode.
        path: The PNG to write.
        title: Figure title.
    """
    plt = _plt()
    cols = len(records)
    fig, axes = plt.subplots(4, cols, figsize=(4.6 * cols, 12.5), squeeze=False)
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
    for j, (name, rec) in enumerate(records.items()):
        ax = axes[0, j]
        ax.plot(rec.ref_pose[:, 0], rec.ref_pose[:, 1], "k--", lw=1.2, label="reference")
        ax.plot(rec.pose[:, 0], rec.pose[:, 1], color="tab:blue", lw=1.5, label="robot")
        ax.plot(rec.pose[0, 0], rec.pose[0, 1], "o", color="tab:blue", ms=5)
        step = max(1, len(rec.t) // 12)
        for k in range(0, len(rec.t), step):  # heading arrows every ~1/12 of the run
            x, y, phi = rec.pose[k]
            ax.arrow(
                x,
                y,
                0.15 * np.cos(phi),
                0.15 * np.sin(phi),
                head_width=0.04,
                color="tab:blue",
                alpha=0.6,
            )
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{name}\n({rec.scenario}, seed {rec.seed})", fontsize=10)
        ax.legend(fontsize=8, loc="upper right")
        ax.grid(alpha=0.3)
        ax = axes[1, j]
        ex = rec.ref_pose[:, 0] - rec.pose[:, 0]
        ey = rec.ref_pose[:, 1] - rec.pose[:, 1]
        ax.plot(rec.t, ex, label="$x_d - x$")
        ax.plot(rec.t, ey, label="$y_d - y$")
        ax.plot(rec.t, rec.e_pos, "k", lw=0.8, alpha=0.6, label="$\\|e_r\\|$")
        ax.set_ylabel("position error [m]")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        ax = axes[2, j]
        ax.plot(rec.t, rec.e_heading, color="tab:purple")
        ax.set_ylabel("heading error [rad]")
        ax.grid(alpha=0.3)
        ax = axes[3, j]
        t_cmd = rec.t[1:]
        for i in range(rec.wheel_cmd.shape[1]):
            c = colors[i % len(colors)]
            ax.plot(t_cmd, rec.wheel_cmd[:, i], "--", color=c, lw=1.0, label=f"$\\dot q_{{d,{i}}}$")
            ax.plot(t_cmd, rec.wheel_measured[:, i], "-", color=c, lw=1.0, label=f"$\\dot q_{i}$")
        lim = rec.wheel_limit
        ax.axhline(lim, color="k", lw=2.5)
        ax.axhline(-lim, color="k", lw=2.5)
        ax.set_ylim(-1.25 * lim, 1.45 * lim)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("wheel speed [rad/s]")
        ax.legend(fontsize=6, ncol=6, loc="upper center", handlelength=1.5, columnspacing=0.8)
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    return _save(plt, fig, path)


def learning_curve_plot(
    timesteps: Sequence[float],
    mean: Sequence[float],
    std: Sequence[float],
    path: str | Path,
    title: str = "",
    reference: float | None = None,
) -> Path:
    """Mean evaluation return (± std over the episodes) against training steps.

    Args:
        timesteps: Training steps of the evaluations.
        mean: Mean return per evaluation.
        std: Standard deviation per evaluation.
        path: The PNG to write.
        title: Plot title.
        reference: The classical controller's mean return on the same episodes (dashed line).
    """
    plt = _plt()
    t, m, s = (np.asarray(v, dtype=float) for v in (timesteps, mean, std))
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.plot(t, m, "o-", ms=3, label="policy (deterministic)")
    ax.fill_between(t, m - s, m + s, alpha=0.2)
    if reference is not None:
        ax.axhline(reference, color="k", ls="--", lw=1.2, label="classical controller")
    return _save_curve(plt, fig, ax, path, "evaluation return", title or "learning curve")


def sweep_curves_plot(
    curves: Mapping[str, Mapping[str, Any]], path: str | Path, title: str = ""
) -> Path:
    """Evaluation return against environment steps of a sweep's grid points.

    Args:
        curves: Grid point -> ``{"steps", "mean", "low", "high", "seeds"}`` (the mean over the
            seeds and the band from the lowest to the highest seed).
        path: The PNG to write.
        title: Plot title.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, c in curves.items():
        (line,) = ax.plot(c["steps"], c["mean"], "o-", ms=3, label=f"{name} ({c['seeds']} seeds)")
        ax.fill_between(c["steps"], c["low"], c["high"], color=line.get_color(), alpha=0.2)
    ylabel = "evaluation return (mean, min-max over seeds)"
    return _save_curve(plt, fig, ax, path, ylabel, title or "learning curves")


def leaderboard_bars(
    rows: Sequence[Mapping[str, Any]], metric: str, path: str | Path, ylabel: str = ""
) -> Path:
    """Grouped bars of one metric's mean (± std): one group per scenario, one bar per entry."""
    plt = _plt()
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    entries = list(dict.fromkeys(r["entry"] for r in rows))
    by = {(r["scenario"], r["entry"]): r for r in rows}
    width = 0.8 / max(1, len(entries))
    fig, ax = plt.subplots(figsize=(max(7.0, 1.6 * len(scenarios) + 0.25 * len(entries)), 4.5))
    cmap = plt.get_cmap("tab20")
    for j, e in enumerate(entries):
        xs = [i + (j - (len(entries) - 1) / 2) * width for i in range(len(scenarios))]
        ms = [by[(s, e)][f"{metric}_mean"] if (s, e) in by else np.nan for s in scenarios]
        ss = [by[(s, e)][f"{metric}_std"] if (s, e) in by else np.nan for s in scenarios]
        ax.bar(xs, ms, width, yerr=ss, label=e, color=cmap(j % 20), capsize=1.5)
    ax.set_xticks(range(len(scenarios)))
    ax.set_xticklabels(scenarios, rotation=15, fontsize=8)
    ax.set_ylabel(ylabel or metric)
    ax.set_yscale("log")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=6, ncol=2, bbox_to_anchor=(1.01, 1.0), loc="upper left")
    return _save(plt, fig, path)


__all__ = ["fig2_plot", "leaderboard_bars", "learning_curve_plot", "sweep_curves_plot"]


def _save_curve(plt: Any, fig: Any, ax: Any, path: str | Path, ylabel: str, title: str) -> Path:
    """Label a curve against environment steps (legend, axes, title, grid) and save it."""
    ax.legend(fontsize=8, loc="lower right")
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    return _save(plt, fig, path)


def _save(plt: Any, fig: Any, path: str | Path) -> Path:
    """Lay out, write ``fig`` as a PNG (creating the folder) and close it."""
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out
