"""The ``OmniTrack`` environments batched: a :class:`~.core.TrackingCore` of ``N`` robots.

Per-sub-env seeds, ``reset_mask``, next-step autoreset, the batched ``info``, attribute access.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any, ClassVar, cast

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from omni_gym.compiler import jit
from omni_gym.control.safety import SafetyLayer
from omni_gym.control.trajectories import Trajectory
from omni_gym.delegation import Delegated
from omni_gym.envs.config import EnvConfig
from omni_gym.envs.core import TrackingCore
from omni_gym.envs.episode_start import Episode, reset_options
from omni_gym.envs.spec import REWARD_TERMS, Mode
from omni_gym.envs.views import CoreAttributes
from omni_gym.sim.batch import BatchOmniPhysics
from omni_gym.types import BoolArray, FloatArray, IntArray, ObsBatch
from omni_gym.validation import all_real, float_array, is_integer

#: What :meth:`OmniTrackVectorEnv.step` returns.
StepResult = tuple[ObsBatch, FloatArray, BoolArray, BoolArray, dict[str, Any]]
#: Seeds accepted by :meth:`OmniTrackVectorEnv.reset`: an integer (numpy's too), one per sub-env
#: (a sequence, or a 1-D integer array), or ``None``.
Seeds = int | np.integer[Any] | Sequence[int | None] | NDArray[np.integer[Any]] | None

#: Generators by sub-env.
_Rngs = dict[int, np.random.Generator]
#: Attributes :meth:`OmniTrackVectorEnv.set_attr` refuses: the batch is built for them.
_FIXED = ("num_envs", "observation_space", "action_space", "single_observation_space",
          "single_action_space")  # fmt: skip
#: ``reset`` option that picks the sub-environments to reset (as in ``SyncVectorEnv``).
RESET_MASK = "reset_mask"


@jit
def clip_actions(a: FloatArray, ignored: BoolArray, clipped: BoolArray) -> int:
    """Clip the actions ``a`` ``(N, d)`` to ``[-1, 1]`` in place; ``ignored`` rows become zeros.

    ``clipped`` ``(N,)`` receives whether a component of the row lay outside ``[-1, 1]``.

    Returns:
        The first stepped row with a non-finite component (nothing changed then), or ``-1``.
    """
    for r in range(a.shape[0]):
        if not ignored[r]:
            for j in range(a.shape[1]):
                if not math.isfinite(a[r, j]):
                    return r
    for r in range(a.shape[0]):
        out = False
        for j in range(a.shape[1]):
            if ignored[r]:
                a[r, j] = 0.0
            elif a[r, j] > 1.0:
                a[r, j] = 1.0
                out = True
            elif a[r, j] < -1.0:
                a[r, j] = -1.0
                out = True
        clipped[r] = out
    return -1


class OmniTrackVectorEnv(CoreAttributes, VectorEnv[ObsBatch, ObsBatch, NDArray[Any]]):
    """``num_envs`` copies of ``OmniTrack-v0`` simulated and computed as one batch.

    Sub-env ``k`` is the single :class:`~omni_gym.envs.omni_track.OmniTrackEnv` (its spaces,
    reward, info keys and options), and with the same seed and actions it follows the same
    trajectory to the last bit. ``single_observation_space`` / ``single_action_space`` are the
    single env's, ``observation_space`` / ``action_space`` those with a leading axis ``N``; the
    info is Gymnasium's dict of batched arrays, each key ``k`` with a mask ``_k`` of the
    sub-envs that report it (nested dicts for ``reward_terms`` and ``safety``).

    Autoreset (``AutoresetMode.NEXT_STEP``): when sub-env ``k`` terminates or truncates at step
    ``t``, step ``t`` returns its final observation, reward and flags; at step ``t + 1`` its
    action is ignored (not even validated), it is reset (its generator continues) and returns
    its reset observation, reward 0, ``terminated = truncated = False`` and the reset's info
    (``t``, ``e_pos``, ``e_heading``; the step-only keys masked out).

    Seeding: ``reset(seed=s)`` seeds sub-env ``k`` with ``s + k`` as ``SyncVectorEnv`` does
    (:attr:`np_randoms`: ``gymnasium.utils.seeding.np_random(s + k)``), drawn in the single
    env's order (curve seed, initial offset, sensor bias, one sensor-noise vector per measurement).

    Arguments: ``num_envs`` and the single env's keywords (:meth:`reset` adds ``reset_mask``);
    ``render_mode="rgb_array"`` renders sub-env 0 as a one-frame tuple (no ``"human"``). A
    batch whose references would exceed :data:`~omni_gym.envs.core.MAX_REFERENCE_BYTES` is
    refused with a ``ValueError``.

    Example:
        >>> import gymnasium as gym
        >>> import omni_gym  # noqa: F401
        >>> envs = gym.make_vec("OmniTrack-v0", num_envs=4, vectorization_mode="vector_entry_point")
        >>> obs, info = envs.reset(seed=0)
        >>> obs.shape, obs.dtype
        ((4, 23), dtype('float32'))
        >>> obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        >>> reward.shape, info["wheel_cmd"].shape
        ((4,), (4, 3))
    """

    metadata: dict[str, Any] = {  # noqa: RUF012  (copied per instance in __init__)
        "render_modes": ["rgb_array"],
        "render_fps": 20,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    #: The mode a new env is built in (read it as :attr:`mode`, which its core holds).
    _MODE: ClassVar[Mode] = "direct"

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **options: Any) -> None:
        self._set_render_mode(render_mode)
        config = EnvConfig.from_kwargs(**options)
        config.make_trajectory()  # checks a random_curve's kwargs without a seed, as the single env
        self.core = core = TrackingCore(config, self._MODE, num_envs)
        self.metadata = dict(type(self).metadata)
        self.num_envs = n_envs = core.num_envs
        self.single_observation_space = core.observation_space
        self.single_action_space = core.action_space
        self.observation_space = batch_space(self.single_observation_space, n_envs)
        self.action_space = batch_space(self.single_action_space, n_envs)
        self._rngs: list[np.random.Generator | None] = [None] * n_envs
        self._obs = np.zeros((n_envs, core.obs_dim), dtype=np.float32)
        self._autoreset = np.zeros(n_envs, dtype=bool)
        self._all_true = np.ones(n_envs, dtype=bool)  # copied for every info mask
        self._was_reset = np.zeros(n_envs, dtype=bool)
        self._all_were_reset = False  # whether every sub-env has been reset once

    # -------------------------------------------------------------------- properties
    physics = Delegated[BatchOmniPhysics]("core", "The batched physics of every sub-env's robot.")

    @property
    def safety_layer(self) -> SafetyLayer | None:
        """The safety layer (``None`` for ``OmniTrack-v0``); ``set_attr`` may replace it."""
        return self.core.safety_layer

    @safety_layer.setter
    def safety_layer(self, layer: SafetyLayer) -> None:
        self.core.install_safety_layer(layer)  # checks it; a direct batch becomes safe

    @property
    def np_randoms(self) -> tuple[np.random.Generator, ...]:
        """Each sub-env's generator (the single env's ``np_random``); unseeded ones start now."""
        return tuple(self._rng(i) for i in range(self.num_envs))

    trajectories = Delegated[tuple[Trajectory | None, ...]](
        "core", "Each sub-env's current reference trajectory (None before its first reset)."
    )

    @property
    def elapsed_steps(self) -> IntArray:
        """Steps of each sub-env's current episode (a copy)."""
        return self.core.step_count

    # -------------------------------------------------------------------- gymnasium API
    def reset(
        self, *, seed: Seeds = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsBatch, dict[str, Any]]:
        """Reset all sub-envs, or those of ``options["reset_mask"]``.

        Args:
            seed: ``s`` seeds sub-env ``k`` with ``s + k``; a list (or a 1-D integer array) gives
                each its seed (``None``: keep the generator); ``None`` keeps every generator.
            options: The single env's reset options (for every reset sub-env) and
                ``reset_mask``, a bool array of shape ``(num_envs,)``.

        Returns:
            Every sub-env's observation (the others' latest) and the reset sub-envs' info.

        Raises:
            ValueError: On a bad seed list, mask or option; nothing is reset then.
        """
        idx, fresh, rngs, episodes = self._draw(seed, options, dry=False)
        core = self.core
        for i, rng in fresh.items():
            self._rngs[i] = rng
        core.start_episodes(idx, episodes)
        self._renderer_reset(idx)
        self._was_reset[idx] = True
        self._all_were_reset = bool(self._was_reset.all())
        self._autoreset[idx] = False
        obs = self._obs.copy()  # arrays handed out earlier stay as they were
        obs[idx] = core.observe_started(idx, [rngs[i] for i in idx.tolist()])
        self._obs = obs
        mask_out = np.zeros(self.num_envs, dtype=bool)
        mask_out[idx] = True
        info: dict[str, Any] = {}
        for key, value in (("t", 0.0), ("e_pos", core.e_pos), ("e_heading", core.e_heading)):
            self._put(info, key, np.where(mask_out, value, 0.0), mask_out)
        return self._obs.copy(), info

    def check_reset(self, *, seed: Seeds = None, options: dict[str, Any] | None = None) -> None:
        """Raise what :meth:`reset` with these arguments would raise, and change nothing.

        The episodes are drawn on copies of the generators, so a start that cannot be drawn
        is found too (the SB3 adapter checks every group of options before it resets one).

        Raises:
            ValueError: As :meth:`reset`.
        """
        self._draw(seed, options, dry=True)

    def step(self, actions: Any) -> StepResult:
        """Advance every sub-env one control period (next-step autoreset, see the class doc).

        Args:
            actions: ``(num_envs, 3)`` actions in ``[-1, 1]`` (out-of-range ones are clipped and
                flagged in ``info["action_clipped"]``).

        Raises:
            ValueError: On a wrong shape or a NaN/infinite action of a sub-env that is stepped,
                naming the sub-env; the state is then unchanged.
            RuntimeError: Before every sub-env has been reset once.
        """
        if not self._all_were_reset:
            missing = np.flatnonzero(~self._was_reset).tolist()
            raise RuntimeError(f"call reset() before step() (sub-envs never reset: {missing})")
        core = self.core
        resetting = self._autoreset
        a, action_clipped = self._check_actions(actions, resetting)
        n_reset = np.count_nonzero(resetting)
        active = ~resetting
        skip = resetting if n_reset else None
        cmd, safety = core.wheel_command(a, skip)
        prev = core.advance(cmd, a, skip)
        reset_rows: list[int] = []  # an autoreset's few rows, indexed one by one below
        if n_reset:
            idx = np.flatnonzero(resetting).astype(np.int64)
            reset_rows = idx.tolist()
            core.restart(idx, {i: self._rng(i) for i in reset_rows})
            self._renderer_reset(idx)
        rngs = self.np_randoms if core.sensor_noise else ()
        out = core.sense(cmd, a, prev, rngs, active if n_reset else None)
        reward, terminated = out.reward, out.terminated
        steps = core.step_count  # a copy
        truncated = (steps >= self.config.episode_steps) & ~terminated
        for i in reset_rows:
            reward[i] = 0.0
            terminated[i] = truncated[i] = False
        obs = out.obs
        self._obs = obs.copy()
        self._autoreset = terminated | truncated

        info: dict[str, Any] = {}
        self._put(info, "t", steps * self.dt, None)
        self._put(info, "e_pos", out.e_pos, None)
        self._put(info, "e_heading", out.e_heading, None)
        if n_reset < self.num_envs:
            mask = active if n_reset else None
            rows_out = reset_rows if n_reset else None
            cost = np.where(out.clipped | out.wall_contact, 1.0, 0.0)
            # fresh: made for this step and held by nothing else, so zeroed in place; the
            # commands, measured wheel speeds and clip flags are also the core's (copied).
            for key, value, fresh in (
                ("wheel_cmd", cmd, False),
                ("wheel_applied", out.applied, True),
                ("wheel_measured", out.measured_wheels, False),
                ("wheel_slip", out.slip, True),
                ("torque_saturated", out.torque_saturated, True),
                ("clipped", out.clipped, False),
                ("wall_contact", out.wall_contact, True),
                ("cost", cost, True),
                ("action_clipped", action_clipped, True),
            ):
                self._put(info, key, value, mask, rows_out, fresh)
            if rows_out is None:  # views of the core's rows, as the other unmasked values
                terms = dict(zip(REWARD_TERMS, out.terms, strict=True))
            else:  # one copy of the four rows, zeroed at once
                block = np.array(out.terms)
                for i in rows_out:
                    block[:, i] = 0.0
                terms = dict(zip(REWARD_TERMS, block, strict=True))
            self._put(info, "reward_terms", terms, mask, None, rows_out is not None)
            if safety is not None:
                names = np.empty(self.num_envs, dtype=object)
                names.fill(safety["task_names"])
                self._put(info, "safety", {**safety, "task_names": names}, mask, rows_out)
        return obs, reward, terminated, truncated, info

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        """Draw sub-env 0 (see :mod:`.render`); a one-frame tuple in ``rgb_array`` mode."""
        frame = self._frame()
        return None if frame is None else (frame,)

    def scene(self, index: int = 0) -> dict[str, Any]:
        """What a renderer draws for sub-env ``index`` (the single env's ``scene()`` keys)."""
        i = int(index)
        if not 0 <= i < self.num_envs:
            raise ValueError(f"index must be in [0, {self.num_envs}), got {index!r}")
        return self.core.scene(i, self.mode)

    # -------------------------------------------------------------------- attribute access
    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Each sub-env's value of a single-env attribute (as ``SyncVectorEnv.get_attr``).

        ``np_random`` and ``trajectory`` are per sub-env, ``observation_space`` /
        ``action_space`` are the single spaces; anything else is shared by the batch.

        Raises:
            AttributeError: If neither the single env nor this batch has the attribute.
        """
        if name in ("np_random", "trajectory"):
            return self.np_randoms if name == "np_random" else self.trajectories
        if name in ("observation_space", "action_space"):
            name = "single_" + name
        return (getattr(self, name),) * self.num_envs

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Each sub-env's ``name`` called with the arguments, or its value if not callable.

        As ``SyncVectorEnv.call``, on :meth:`get_attr`'s values (``scene``: each sub-env's
        :meth:`scene`); a value shared by the batch is called once, its result every entry.

        Raises:
            AttributeError: If neither the single env nor this batch has the attribute.
        """
        if name == "scene":
            return tuple(self.scene(i, *args, **kwargs) for i in range(self.num_envs))
        values = self.get_attr(name)  # held: the ids below stay theirs
        done: dict[int, Any] = {}  # id of a value -> its result, so a shared one runs once
        for value in values:
            if id(value) not in done:
                done[id(value)] = value(*args, **kwargs) if callable(value) else value
        return tuple(done[id(value)] for value in values)

    def set_attr(self, name: str, values: Any) -> None:
        """Set an attribute: ``np_random`` per sub-env (a sequence), any other for the batch.

        Raises:
            AttributeError: On a name the env does not have, or a read-only one (``dt``,
                ``config``, ``mode``, the robots, ``num_envs``, the spaces, ...).
            ValueError: If a shared attribute gets different values per sub-env, on a bad
                ``safety_layer`` (:meth:`.core.TrackingCore.install_safety_layer`), or on a
                ``render_mode`` not in ``metadata["render_modes"]`` (nor ``None``).
        """
        if not hasattr(self, name):
            raise AttributeError(f"{type(self).__name__} has no attribute {name!r} to set")
        if name in _FIXED:
            raise AttributeError(f"{name} is read-only")
        if name == "np_random":
            gens = list(values) if isinstance(values, list | tuple) else [values] * self.num_envs
            if len(gens) != self.num_envs or not all(
                isinstance(g, np.random.Generator) for g in gens
            ):
                raise ValueError(f"np_random needs {self.num_envs} numpy Generators")
            self._rngs = list(gens)
            return
        if isinstance(values, list | tuple):
            if len(values) != self.num_envs or any(v is not values[0] for v in values):
                raise ValueError(
                    f"{name!r} is shared by the whole batch; give one value, not one per env"
                )
            values = values[0]
        modes = self.metadata["render_modes"]
        if name == "render_mode" and not (values is None or values in modes):
            raise ValueError(f"unknown render_mode {values!r}; valid: {modes}")
        setattr(self, name, values)

    # -------------------------------------------------------------------- internals
    def _rng(self, i: int) -> np.random.Generator:
        rng = self._rngs[i]
        if rng is None:
            rng = self._rngs[i] = seeding.np_random()[0]
        return rng

    def _draw(
        self, seed: Seeds, options: dict[str, Any] | None, dry: bool
    ) -> tuple[IntArray, _Rngs, _Rngs, list[Episode]]:
        """:meth:`reset`'s sub-envs, new generators, generators and drawn episodes.

        New generators are made, and every episode drawn, before anything changes: a failed
        reset leaves every sub-env (its generator included) as it was. ``dry``: the draws
        advance copies of the generators.
        """
        seeds = self._seed_list(seed)
        opts = reset_options(options)
        mask = opts.pop(RESET_MASK, None)
        if mask is None:
            idx = np.arange(self.num_envs, dtype=np.int64)
        else:
            idx = np.flatnonzero(self._check_mask(mask)).astype(np.int64)
        plan = self.core.plan(opts)
        fresh = {i: seeding.np_random(seeds[i])[0] for i in idx.tolist() if seeds[i] is not None}
        rngs = {i: fresh[i] if i in fresh else self._rng(i) for i in idx.tolist()}
        if dry:
            rngs = copy.deepcopy(rngs)
        return idx, fresh, rngs, self.core.draw_episodes(idx, plan, rngs)

    def _seed_list(self, seed: Seeds) -> list[int | None]:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, np.ndarray):  # a 1-D one is a list of Python ints, a 0-d one an int
            if seed.dtype.kind not in "iu" or seed.ndim > 1:
                raise ValueError(
                    f"a seed array must be integers of shape ({n},), got dtype {seed.dtype} "
                    f"and shape {seed.shape}"
                )
            seed = seed.tolist()
        if is_integer(seed):
            if seed < 0:
                raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
            return [int(seed) + i for i in range(n)]
        if isinstance(seed, Sequence) and not isinstance(cast(object, seed), str):
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed list must have num_envs={n} entries, got {len(seeds)}")
            for k, s in enumerate(seeds):
                if s is not None and not (is_integer(s) and s >= 0):
                    raise ValueError(
                        f"seed of sub-env {k} must be a non-negative integer or None, got {s!r}"
                    )
            return [None if s is None else int(s) for s in seeds]
        raise ValueError(
            f"seed must be an int, a list or integer array of num_envs ints, or None, got {seed!r}"
        )

    def _check_mask(self, mask: Any) -> BoolArray:
        m = np.asarray(mask)
        if m.dtype != np.bool_ or m.shape != (self.num_envs,):
            raise ValueError(
                f"options['reset_mask'] must be a bool array of shape ({self.num_envs},), "
                f"got dtype {m.dtype} and shape {m.shape}"
            )
        if not m.any():
            raise ValueError("options['reset_mask'] selects no sub-env")
        return m

    def _check_actions(self, actions: Any, ignored: BoolArray) -> tuple[FloatArray, BoolArray]:
        """The actions, a float64 ``(N, 3)`` copy in the box (``ignored`` rows 0); clip flags."""
        n = self.num_envs
        try:
            raw = float_array(actions, "actions")  # real numbers only
        except ValueError:
            if isinstance(actions, Sequence):  # rows of the user's: name the first bad one
                raise ValueError(self._shape_problem(actions)) from None
            raise
        # The clip writes into ``a``: copy ``raw`` unless the conversion made a new array.
        fresh = isinstance(actions, list | tuple) or not (
            raw is actions or np.may_share_memory(raw, actions)
        )
        if raw.shape != (n, 3):  # the user's shape (ascontiguousarray makes a scalar 1-D)
            raise ValueError(
                f"actions must have shape ({n}, 3), one (v_x, v_y, omega) per env; got {raw.shape}"
            )
        a = np.ascontiguousarray(raw) if fresh else np.array(raw, order="C")
        clipped = np.empty(n, dtype=bool)
        bad = clip_actions(a, ignored, clipped)
        if bad >= 0:
            raise ValueError(
                f"action of env {bad} has NaN or infinite components: {a[bad].tolist()}"
            )
        return a, clipped

    def _shape_problem(self, actions: Sequence[Any]) -> str:
        """Which sub-env's action is malformed in a ragged batch or one of other values."""
        n = self.num_envs
        if len(actions) == n:
            for i, row in enumerate(actions):
                try:
                    values = np.asarray(row)
                except (TypeError, ValueError):
                    values = np.asarray(None)
                if values.dtype.kind not in "iuf" or not all_real(row):  # a bool among ints
                    return f"action of env {i} is not an array of numbers: {row!r}"
                if values.shape != (3,):
                    return f"action of env {i} must have shape (3,), got {values.shape}"
        count = len(actions)
        return f"actions must be ({n}, 3) numbers, one (v_x, v_y, omega) per env; got {count} rows"

    def _renderer_reset(self, idx: IntArray) -> None:
        """A new episode of sub-env 0 (the one rendered) starts a new drawing."""
        if self._renderer is not None and idx.size and idx[0] == 0:
            self._renderer.reset()

    def _put(
        self,
        info: dict[str, Any],
        key: str,
        value: Any,
        mask: BoolArray | None,
        rows_out: list[int] | None = None,
        fresh: bool = False,
    ) -> None:
        """Add a batched value (a dict: each entry) and its ``_key`` mask (None: all) to ``info``.

        ``rows_out``: the masked-out rows to zero (or set to None), ``None`` if ``value`` is zero
        there already. The value is copied unless ``fresh`` (of this step, held by nothing else).
        """
        if isinstance(value, dict):
            arr: Any = {}
            for name, entry in value.items():
                self._put(arr, name, entry, mask, rows_out, fresh)
        else:
            arr = value if fresh else np.array(value)  # the caller owns what it gets
            if rows_out:
                fill = None if arr.dtype == object else 0
                for i in rows_out:
                    arr[i] = fill
        info[key] = arr
        info["_" + key] = (self._all_true if mask is None else mask).copy()


class OmniTrackSafeVectorEnv(OmniTrackVectorEnv):
    """``OmniTrackSafe-v0`` batched (:class:`~omni_gym.envs.omni_track.OmniTrackSafeEnv`).

    Every strategy but ``sns`` (the single layer per sub-env) certifies all sub-envs at once.
    """

    _MODE: ClassVar[Mode] = "safe"


class OmniTrackResidualVectorEnv(OmniTrackVectorEnv):
    """``OmniTrackResidual-v0`` batched (:class:`~omni_gym.envs.omni_track.OmniTrackResidualEnv`).

    The controller's four tasks (eqs. 30-33 or 36-39) are computed for all sub-envs at once.
    """

    _MODE: ClassVar[Mode] = "residual"


__all__ = ["OmniTrackResidualVectorEnv", "OmniTrackSafeVectorEnv", "OmniTrackVectorEnv"]
