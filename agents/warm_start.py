"""Behaviour-cloning warm start: imitate the classical controller before training.

The teacher is :class:`omni_gym.benchmark.policies.ClassicalPolicy` with the env's strategy
and priority. :func:`behaviour_cloning` fits PPO's policy mean and value net to the teacher's
actions and returns; for SAC and TD3 (:func:`behaviour_cloning_off_policy`) it fits the actor
and the Q-nets, pre-fills the replay buffer with the teacher's transitions, optionally trains
the critic alone (``bc_critic_steps``) and anchors the actor to the warm start
(``bc_anchor_coef``, :func:`anchor_actor`). Configured by the ``bc_*`` keys of
:class:`agents.agent_config.AgentConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.agent_config import AgentConfig
from agents.training_envs import episode_env, make_training_env_fn

#: Std of the noise added to the teacher's executed actions in the behaviour-cloning data.
TEACHER_NOISE = 0.05
#: Exploration std (before the tanh) a behaviour-cloned SAC actor starts with.
BC_SAC_STD = 0.05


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
        teacher = ClassicalPolicy(episode_env(env))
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
    prefill_replay_buffer(model, data)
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
        train_critic_only(model, cfg.bc_critic_steps)
    if cfg.bc_anchor_coef > 0:
        anchor_actor(model, cfg.algo, cfg.bc_anchor_coef)
    return losses


def train_critic_only(model: Any, steps: int) -> None:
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


def deterministic_action(actor: Any, algo: str, obs: Any) -> Any:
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
            target = deterministic_action(reference, algo, obs)
        loss = torch.nn.functional.mse_loss(deterministic_action(model.actor, algo, obs), target)
        (coef * loss).backward()  # type: ignore[no-untyped-call,unused-ignore]
        return plain_step(*args, **kwargs)

    optimizer.step = step


def prefill_replay_buffer(model: Any, data: TeacherData) -> None:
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


__all__ = [
    "BC_SAC_STD",
    "TEACHER_NOISE",
    "TeacherData",
    "anchor_actor",
    "behaviour_cloning",
    "behaviour_cloning_off_policy",
    "collect_teacher_data",
    "collect_teacher_transitions",
    "deterministic_action",
    "prefill_replay_buffer",
    "train_critic_only",
]
