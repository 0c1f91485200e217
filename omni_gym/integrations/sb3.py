"""The batched ``OmniTrack`` envs as a stable-baselines3 ``VecEnv`` (needs the ``train`` extra).

:class:`OmniTrackSB3VecEnv` lets ``PPO("MlpPolicy", venv)`` train on all robots at once with
SB3's semantics: a sub-env that ends is reset in the same ``step`` (its final observation in
``infos[i]["terminal_observation"]``, ``infos[i]["TimeLimit.truncated"]`` telling a time limit
from a termination); ``seed()`` and ``set_options()`` apply at the next ``reset()``. It
reproduces ``DummyVecEnv`` over single envs bit for bit, given the same seeds and actions.
Usage: :func:`make_sb3_vec_env`.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.vec_env import VecEnv, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from omni_gym.envs.vector import OmniTrackVectorEnv

#: Methods :meth:`OmniTrackSB3VecEnv.env_method` can call per sub-env.
PER_ENV_METHODS = ("get_wrapper_attr", "render", "reset", "scene")


class OmniTrackSB3VecEnv(VecEnv):
    """A stable-baselines3 ``VecEnv`` over a batched ``OmniTrack`` env.

    Args:
        env: The batched env, e.g. ``gym.make_vec("OmniTrack-v0", num_envs=64,
            vectorization_mode="vector_entry_point")``.

    ``get_attr`` / ``set_attr`` reach the single env's attributes (``np_random`` and
    ``trajectory`` per sub-env, the rest shared by the batch). ``render()`` shows sub-env 0.

    Raises:
        TypeError: If ``env`` is not an ``OmniTrackVectorEnv``.
    """

    def __init__(self, env: OmniTrackVectorEnv) -> None:
        base = getattr(env, "unwrapped", env)
        if not isinstance(base, OmniTrackVectorEnv):
            raise TypeError(f"expected an OmniTrackVectorEnv, got {type(env).__name__}")
        self.venv = base
        self.spec = base.spec
        self._actions: NDArray[Any] | None = None
        super().__init__(base.num_envs, base.single_observation_space, base.single_action_space)

    def reset(self) -> NDArray[np.float32]:
        """Reset every sub-env with the pending seeds and options (then forget them).

        Raises:
            ValueError: On a bad seed or option (of any sub-env); nothing is reset then, and
                the pending seeds and options are kept.
        """
        seeds = list(self._seeds)
        groups: dict[str, tuple[dict[str, Any], list[int]]] = {}
        for i, opts in enumerate(self._options):
            groups.setdefault(repr(sorted(opts.items())), (opts, []))[1].append(i)
        calls = []
        for opts, members in groups.values():
            options = dict(opts)
            if len(groups) > 1:  # all or nothing: every group is checked before one is reset
                options["reset_mask"] = np.isin(np.arange(self.num_envs), members)
                self.venv.check_reset(seed=seeds, options=options)
            calls.append((options, members))
        for options, members in calls:
            obs, info = self.venv.reset(seed=seeds, options=options)
            for i, d in zip(members, _split_info(info, members), strict=True):
                self.reset_infos[i] = d
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: NDArray[Any]) -> None:
        """Remember the actions of the next :meth:`step_wait`."""
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        """Step every sub-env; the ones that end are reset at once (SB3's convention)."""
        if self._actions is None:
            raise RuntimeError("step_async() must be called before step_wait()")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, info = self.venv.step(actions)
        dones = terminated | truncated
        infos = _split_info(info, list(range(self.num_envs)))
        for d, time_limit in zip(infos, (truncated & ~terminated).tolist(), strict=True):
            d["TimeLimit.truncated"] = time_limit
        if dones.any():
            ended = np.flatnonzero(dones).tolist()
            for i in ended:
                infos[i]["terminal_observation"] = obs[i].copy()
            reset_obs, reset_info = self.venv.reset(options={"reset_mask": dones})
            obs[dones] = reset_obs[dones]
            for i, d in zip(ended, _split_info(reset_info, ended), strict=True):
                self.reset_infos[i] = d
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        """Close the batched env."""
        self.venv.close()

    def get_images(self) -> Sequence[NDArray[np.uint8] | None]:
        """The frame of sub-env 0 (the batch renders one robot)."""
        if self.render_mode != "rgb_array":
            warnings.warn(
                f"The render mode is {self.render_mode}, but get_images() needs 'rgb_array'",
                stacklevel=2,
            )
            return [None]
        frames = self.venv.render()
        return [None] if frames is None else list(frames)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The single env's attribute ``attr_name`` of each sub-env in ``indices``."""
        values = self.venv.get_attr(attr_name)
        return [values[i] for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute of the sub-envs in ``indices`` (a shared one: of all of them).

        Raises:
            ValueError: If a shared attribute is set for only some sub-envs.
        """
        idx = self._indices(indices)
        if attr_name == "np_random":
            gens = list(self.venv.np_randoms)
            for i in idx:
                gens[i] = value
            self.venv.set_attr("np_random", gens)
            return
        if sorted(idx) != list(range(self.num_envs)):
            raise ValueError(
                f"{attr_name!r} is shared by the whole batch and cannot be set for sub-envs "
                f"{idx} only; pass indices=None"
            )
        self.venv.set_attr(attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call a per-sub-env method (:data:`PER_ENV_METHODS`) for each sub-env in ``indices``.

        ``reset`` resets those sub-envs (``seed`` and ``options`` as the single env takes them)
        and returns their ``(obs, info)``; ``render`` returns sub-env 0's frame and None for the
        others; ``scene`` and ``get_wrapper_attr`` are the single env's.

        Raises:
            AttributeError: For another method name.
            TypeError: If ``get_wrapper_attr`` is not given exactly the attribute's name.
        """
        idx = self._indices(indices)
        if method_name == "get_wrapper_attr":
            if len(method_args) != 1 or method_kwargs:
                raise TypeError("get_wrapper_attr takes one argument, the attribute's name")
            return self.get_attr(method_args[0], idx)
        if method_name == "scene":
            return [self.venv.scene(i) for i in idx]
        if method_name == "render":
            frames = self.venv.render() if 0 in idx else None
            return [frames[0] if frames is not None and i == 0 else None for i in idx]
        if method_name == "reset":
            return self._reset_some(idx, *method_args, **method_kwargs)
        raise AttributeError(
            f"the batched env has no per-env method {method_name!r}; "
            f"supported: {', '.join(PER_ENV_METHODS)}"
        )

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]], indices: VecEnvIndices = None
    ) -> list[bool]:
        """False for every sub-env: the batch has no per-env Gymnasium wrappers."""
        return [False for _ in self._indices(indices)]

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        idx = [int(i) for i in self._get_indices(indices)]
        for i in idx:
            if not 0 <= i < self.num_envs:
                raise IndexError(f"sub-env index {i} out of range [0, {self.num_envs})")
        return idx

    def _reset_some(
        self, idx: list[int], seed: int | None = None, options: dict[str, Any] | None = None
    ) -> list[tuple[NDArray[np.float32], dict[str, Any]]]:
        mask = np.isin(np.arange(self.num_envs), idx)
        seeds: list[int | None] = [seed] * self.num_envs
        obs, info = self.venv.reset(seed=seeds, options={**(options or {}), "reset_mask": mask})
        return [(obs[i], d) for i, d in zip(idx, _split_info(info, idx), strict=True)]


def _split_info(info: dict[str, Any], rows: list[int]) -> list[dict[str, Any]]:
    """Gymnasium's batched info (arrays and ``_key`` masks) as one dict per sub-env of ``rows``."""
    out: list[dict[str, Any]] = [{} for _ in rows]
    for key, value in info.items():
        if key.startswith("_"):
            continue
        mask = info.get("_" + key)
        if isinstance(value, dict):
            items: Any = _split_info(value, rows)
            picked: Sequence[int] = range(len(rows))  # subs: already in the order of rows
        else:
            arr = np.asarray(value)
            # Python scalars for 1-D numeric values, row views for the rest (as a single env's
            # info holds them).
            items = arr.tolist() if arr.ndim == 1 and arr.dtype != object else list(arr)
            picked = rows
        if mask is None or mask.all():  # every sub-env has the key: no per-env mask lookups
            for d, j in zip(out, picked, strict=True):
                d[key] = items[j]
            continue
        present = mask.tolist()
        for d, i, j in zip(out, rows, picked, strict=True):
            if present[i]:
                d[key] = items[j]
    return out


def make_sb3_vec_env(
    env_id: str, n_envs: int, seed: int | None = None, *, monitor: bool = True, **kwargs: Any
) -> VecEnv:
    """A batched ``OmniTrack`` env ready for stable-baselines3.

    Args:
        env_id: ``OmniTrack-v0``, ``OmniTrackSafe-v0`` or ``OmniTrackResidual-v0``.
        n_envs: Number of robots in the batch.
        seed: Seeds sub-env ``k`` with ``seed + k`` at the first reset (as SB3's
            ``make_vec_env``).
        monitor: Wrap the :class:`OmniTrackSB3VecEnv` in ``VecMonitor`` so episode returns
            reach SB3's logger.
        **kwargs: Options of the env (the fields of :class:`~omni_gym.envs.config.EnvConfig`,
            ``render_mode``).
    """
    env = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **kwargs)
    venv: VecEnv = OmniTrackSB3VecEnv(env)  # type: ignore[arg-type]
    if seed is not None:
        venv.seed(seed)
    if monitor:
        venv = VecMonitor(venv)
    return venv


__all__ = ["PER_ENV_METHODS", "OmniTrackSB3VecEnv", "make_sb3_vec_env"]
