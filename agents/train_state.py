"""Checkpoints a run can continue from, and the hooks a caller gets during training.

A checkpoint of :func:`agents.train.train` is three files in the run's ``checkpoints/`` folder:
the model (``<algo>_<steps>_steps.zip``, stable-baselines3's ``CheckpointCallback`` naming), the
rest of the run's state (``<algo>_<steps>_steps.state.json``: the evaluations so far, the best
return, the untrained policy's evaluation, the warm start's losses, the elapsed time) and, if
there is one yet, the best model at that moment (``<algo>_<steps>_steps.best.zip``). With them
:func:`agents.train.train` continues the run (``resume=``) as if the process had not died,
except for what stable-baselines3 does not save: the envs restart their episodes, the random
streams restart, and SAC / TD3 start with an empty replay buffer.
"""

from __future__ import annotations

import json
import re
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

#: ``<prefix>_<steps>_steps.zip``: a checkpoint's model file.
_MODEL_NAME = re.compile(r"^(?P<prefix>.+)_(?P<steps>\d+)_steps\.zip$")


@dataclass
class TrainState:
    """What a run needs, besides its model, to continue from a checkpoint.

    Attributes:
        timesteps: Environment steps trained when the checkpoint was taken.
        elapsed_s: Training wall time so far (all attempts), seconds.
        initial: The untrained (or warm-started) policy's evaluation (mean, std), if any.
        bc_losses: The warm start's final losses, if there was one.
        eval_timesteps: Steps of the periodic evaluations so far.
        eval_results: Their episode returns.
        eval_lengths: Their episode lengths.
        best_mean_reward: The best mean evaluation return so far (None: no evaluation yet).
    """

    timesteps: int
    elapsed_s: float
    initial: list[float] | None = None
    bc_losses: dict[str, float] | None = None
    eval_timesteps: list[int] = field(default_factory=list)
    eval_results: list[list[float]] = field(default_factory=list)
    eval_lengths: list[list[int]] = field(default_factory=list)
    best_mean_reward: float | None = None

    def save(self, path: Path) -> None:
        """Write the state as JSON."""
        path.write_text(json.dumps(asdict(self), indent=1), encoding="utf-8")

    @classmethod
    def load(cls, path: Path) -> TrainState:
        """Read a state written by :meth:`save`.

        Raises:
            ValueError: If the file is not such a state.
        """
        try:
            raw = json.loads(path.read_text(encoding="utf-8"))
            return cls(**raw)
        except (json.JSONDecodeError, TypeError) as exc:
            raise ValueError(f"{path} is not a training checkpoint state: {exc}") from None


@dataclass(frozen=True)
class CheckpointFiles:
    """The files of one checkpoint (see the module docstring).

    Attributes:
        model: The model zip.
        state: The :class:`TrainState` JSON.
        best: The best model at that moment, or None if there was none.
    """

    model: Path
    state: Path
    best: Path | None

    @classmethod
    def for_model(cls, model: Path) -> CheckpointFiles:
        """The files that belong to checkpoint model ``model`` (best: only if it exists)."""
        stem = model.with_suffix("")
        best = stem.with_name(stem.name + ".best.zip")
        state = stem.with_name(stem.name + ".state.json")
        return cls(model, state, best if best.is_file() else None)

    def steps(self) -> int:
        """The environment steps in the model's name."""
        match = _MODEL_NAME.match(self.model.name)
        if match is None:
            raise ValueError(f"{self.model.name!r} is not named <prefix>_<steps>_steps.zip")
        return int(match["steps"])

    def copy_to(self, folder: Path) -> CheckpointFiles:
        """Copy the files into ``folder`` (created), keeping their names; return the copies."""
        folder.mkdir(parents=True, exist_ok=True)
        paths = [p for p in (self.model, self.state, self.best) if p is not None]
        for p in paths:
            if (folder / p.name).resolve() != p.resolve():
                shutil.copyfile(p, folder / p.name)
        return CheckpointFiles.for_model(folder / self.model.name)


def latest_checkpoint(folder: Path) -> CheckpointFiles | None:
    """The complete checkpoint (model and state) with the most steps in ``folder``, or None."""
    if not folder.is_dir():
        return None
    found = []
    for p in folder.iterdir():
        if _MODEL_NAME.match(p.name):  # not the .best.zip copies: they end in .best.zip
            files = CheckpointFiles.for_model(p)
            if files.state.is_file():
                found.append(files)
    return max(found, key=CheckpointFiles.steps, default=None)


class TrainReporter(Protocol):
    """Hooks :func:`agents.train.train` calls while it trains (e.g. to report to Ray Tune)."""

    def evaluation(self, timesteps: int, mean_return: float, std_return: float) -> None:
        """After each periodic evaluation."""

    def checkpoint(self, files: CheckpointFiles, timesteps: int) -> None:
        """After each checkpoint is written."""


def curve_arrays(state: TrainState) -> dict[str, Any]:
    """The evaluations of ``state`` as ``EvalCallback``'s ``evaluations.npz`` arrays."""
    import numpy as np

    return {
        "timesteps": np.asarray(state.eval_timesteps, dtype=np.int64),
        "results": np.asarray(state.eval_results, dtype=np.float64).reshape(
            len(state.eval_timesteps), -1
        ),
        "ep_lengths": np.asarray(state.eval_lengths, dtype=np.int64).reshape(
            len(state.eval_timesteps), -1
        ),
    }


__all__ = [
    "CheckpointFiles",
    "TrainReporter",
    "TrainState",
    "curve_arrays",
    "latest_checkpoint",
]
