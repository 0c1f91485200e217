"""Vectorized training envs: the batched ``OmniTrack`` envs for stable-baselines3.

:func:`make_vectorized_training_env` builds the training env of a config with
``vectorized: true``: one batched env (:func:`omni_gym.integrations.sb3.make_sb3_vec_env`) per
training scenario, the ``n_envs`` robots split among them (:func:`split_envs`), joined into one
SB3 ``VecEnv`` by :class:`ConcatVecEnv`, inside one ``VecMonitor``.

Global sub-env ``k`` of a :class:`ConcatVecEnv` is local sub-env ``k - offset[j]`` of member
``j``; ``seed(s)`` seeds global sub-env ``k`` with ``s + k`` (as SB3's ``make_vec_env``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from agents.agent_config import AgentConfig
from agents.training_envs import training_env_kwargs


def split_envs(n_envs: int, n_members: int) -> list[int]:
    """Split ``n_envs`` robots among ``n_members`` members as evenly as possible.

    The first ``n_envs % n_members`` members get one robot more.

    Raises:
        ValueError: If there are fewer robots than members (a member would get none).
    """
    if n_members < 1:
        raise ValueError(f"need at least one member, got {n_members}")
    if n_envs < n_members:
        raise ValueError(
            f"n_envs = {n_envs} robots cannot be split among {n_members} training scenarios: "
            "every scenario needs at least one"
        )
    base, extra = divmod(n_envs, n_members)
    return [base + (1 if j < extra else 0) for j in range(n_members)]


class ConcatVecEnv(VecEnv):
    """Several SB3 ``VecEnv`` with the same spaces, as one ``VecEnv`` of all their sub-envs.

    Args:
        venvs: The members (e.g. one batched env per training scenario), not wrapped in
            ``VecMonitor`` (wrap the concatenation instead, so episode statistics are counted
            once).

    ``step_async`` / ``step_wait`` split the actions among the members and step them all;
    ``reset`` resets all of them (with the seeds and options set by :meth:`seed` /
    :meth:`set_options`, forwarded to the members); ``get_attr``, ``set_attr``,
    ``env_method`` and ``env_is_wrapped`` take global indices and route each to its member,
    results in the order of the indices.

    Raises:
        ValueError: If there are no members or their spaces differ.
    """

    def __init__(self, venvs: Sequence[VecEnv]) -> None:
        if not venvs:
            raise ValueError("ConcatVecEnv needs at least one VecEnv")
        first = venvs[0]
        for j, v in enumerate(venvs[1:], start=1):
            if v.observation_space != first.observation_space:
                raise ValueError(
                    f"member {j} observation space {v.observation_space} differs from member "
                    f"0's {first.observation_space}"
                )
            if v.action_space != first.action_space:
                raise ValueError(
                    f"member {j} action space {v.action_space} differs from member 0's "
                    f"{first.action_space}"
                )
        self.venvs = list(venvs)
        sizes = [v.num_envs for v in self.venvs]
        #: Global index of each member's first sub-env (and the total at the end).
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        # Global index -> (member, local index).
        self._where = [(j, i) for j, n in enumerate(sizes) for i in range(n)]
        super().__init__(int(sum(sizes)), first.observation_space, first.action_space)

    # ------------------------------------------------------------------ VecEnv API
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed global sub-env ``k`` with ``seed + k`` at the next reset (random if None)."""
        if seed is None:
            seed = int(np.random.randint(0, np.iinfo(np.uint32).max, dtype=np.uint32))
        out: list[int | None] = []
        for j, v in enumerate(self.venvs):
            got = v.seed(seed + int(self.offsets[j]))
            out += list(got) if got is not None else [None] * v.num_envs
        self._seeds = [seed + k for k in range(self.num_envs)]
        return out

    def set_options(self, options: list[dict[str, Any]] | dict[str, Any] | None = None) -> None:
        """Options of the next reset: one dict for all sub-envs or one per global sub-env."""
        super().set_options(options)
        if len(self._options) != self.num_envs:
            raise ValueError(f"expected {self.num_envs} option dicts, got {len(self._options)}")
        for j, v in enumerate(self.venvs):
            v.set_options(self._options[self.offsets[j] : self.offsets[j + 1]])

    def reset(self) -> np.ndarray[Any, Any]:
        """Reset every member (pending seeds and options apply, then are forgotten)."""
        obs = [np.asarray(v.reset()) for v in self.venvs]
        self.reset_infos = [d for v in self.venvs for d in v.reset_infos]
        self._reset_seeds()
        self._reset_options()
        return np.concatenate(obs)

    def step_async(self, actions: np.ndarray[Any, Any]) -> None:
        """Hand each member its slice of ``actions``."""
        actions = np.asarray(actions)
        if len(actions) != self.num_envs:
            raise ValueError(f"expected {self.num_envs} actions, got {len(actions)}")
        for j, v in enumerate(self.venvs):
            v.step_async(actions[self.offsets[j] : self.offsets[j + 1]])

    def step_wait(self) -> VecEnvStepReturn:
        """Step every member and concatenate observations, rewards, dones and infos."""
        results = [v.step_wait() for v in self.venvs]
        obs = np.concatenate([np.asarray(r[0]) for r in results])
        rewards = np.concatenate([np.asarray(r[1]) for r in results])
        dones = np.concatenate([np.asarray(r[2]) for r in results])
        infos = [d for r in results for d in r[3]]
        self.reset_infos = [d for v in self.venvs for d in v.reset_infos]
        return obs, rewards, dones, infos

    def close(self) -> None:
        """Close every member."""
        for v in self.venvs:
            v.close()

    def get_images(self) -> Sequence[np.ndarray[Any, Any] | None]:
        """The frames of every member, concatenated."""
        return [img for v in self.venvs for img in v.get_images()]

    # ------------------------------------------------------------------ attributes, methods
    def _groups(self, indices: VecEnvIndices) -> list[tuple[int, list[int], list[int]]]:
        """``(member, local indices, positions in the request)`` per member, in member order."""
        idx = [int(i) for i in self._get_indices(indices)]
        groups: dict[int, tuple[list[int], list[int]]] = {}
        for pos, k in enumerate(idx):
            if not 0 <= k < self.num_envs:
                raise IndexError(f"sub-env index {k} out of range [0, {self.num_envs})")
            j, i = self._where[k]
            local, where = groups.setdefault(j, ([], []))
            local.append(i)
            where.append(pos)
        return [(j, *groups[j]) for j in sorted(groups)]

    def _gather(self, indices: VecEnvIndices, call: Any) -> list[Any]:
        groups = self._groups(indices)
        n = sum(len(g[1]) for g in groups)
        out: list[Any] = [None] * n
        for j, local, where in groups:
            for pos, value in zip(where, call(self.venvs[j], local), strict=True):
                out[pos] = value
        return out

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Attribute ``attr_name`` of each sub-env in ``indices`` (global), in that order."""
        if not hasattr(self, "venvs"):  # VecEnv.__init__ asks for render_mode
            raise AttributeError(attr_name)
        return self._gather(indices, lambda v, local: v.get_attr(attr_name, local))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute of the sub-envs in ``indices`` (global), member by member."""
        for j, local, _ in self._groups(indices):
            self.venvs[j].set_attr(attr_name, value, local)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call a method of each sub-env in ``indices`` (global), results in that order."""
        return self._gather(
            indices,
            lambda v, local: v.env_method(
                method_name, *method_args, indices=local, **method_kwargs
            ),
        )

    def env_is_wrapped(self, wrapper_class: Any, indices: VecEnvIndices = None) -> list[bool]:
        """Whether each sub-env in ``indices`` (global) is wrapped in ``wrapper_class``."""
        return self._gather(indices, lambda v, local: v.env_is_wrapped(wrapper_class, local))


def vectorized_members(cfg: AgentConfig) -> list[tuple[str, int, dict[str, Any]]]:
    """``(name, robots, env kwargs)`` of each batched member of a vectorized config.

    One member per training scenario (the scenario's options under ``env_kwargs``), or a
    single one (``env_kwargs``) without training scenarios; ``n_envs`` split by
    :func:`split_envs`.
    """
    kwargs = training_env_kwargs(cfg)
    names = list(cfg.train_scenarios) or ["env_kwargs"]
    sizes = split_envs(cfg.n_envs, len(kwargs))
    return list(zip(names, sizes, kwargs, strict=True))


def make_vectorized_training_env(cfg: AgentConfig, monitor_dir: str | Path | None = None) -> VecEnv:
    """The training env of a ``vectorized`` config: batched members in one ``VecMonitor``.

    Args:
        cfg: The config; ``n_envs`` robots, split among its training scenarios.
        monitor_dir: If given, the ``VecMonitor`` writes ``monitor.csv`` there (created).

    Global sub-env ``k`` is seeded ``cfg.seed + k`` (SB3 reseeds with the algorithm's seed).
    """
    from omni_gym.integrations.sb3 import make_sb3_vec_env

    members = [
        make_sb3_vec_env(cfg.env_id, n, monitor=False, **kw) for _, n, kw in vectorized_members(cfg)
    ]
    venv: VecEnv = members[0] if len(members) == 1 else ConcatVecEnv(members)
    venv.seed(cfg.seed)
    filename = None
    if monitor_dir is not None:
        Path(monitor_dir).mkdir(parents=True, exist_ok=True)
        filename = str(Path(monitor_dir) / "monitor.csv")
    return VecMonitor(venv, filename=filename)


__all__ = ["ConcatVecEnv", "make_vectorized_training_env", "split_envs", "vectorized_members"]
