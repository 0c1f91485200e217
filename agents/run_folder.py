"""The run folder of :mod:`agents.train`: what a run writes, refusing to mix runs, exporting."""

from __future__ import annotations

import shutil
from pathlib import Path

from agents.config_checks import ConfigError
from agents.paths import check_output_dir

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


def export_shipped_files(run_dir: Path, export_dir: str | Path) -> None:
    """Copy the run's :data:`SHIPPED_FILES` that exist into ``export_dir`` (created)."""
    dest = Path(export_dir)
    dest.mkdir(parents=True, exist_ok=True)
    for f in SHIPPED_FILES:
        if (run_dir / f).is_file():
            shutil.copyfile(run_dir / f, dest / f)


__all__ = [
    "RUN_FILES",
    "SHIPPED_FILES",
    "export_shipped_files",
    "prepare_run_dir",
]
