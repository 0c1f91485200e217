import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import omni_gym  # noqa: F401
from agents import train, warm_start
from agents.model_loading import load_model
from agents.run_folder import SHIPPED_FILES
from agents.sb3_introspection import algo_class
from agents.train_state import CheckpointFiles, TrainState, latest_checkpoint
from agents.yaml_io import read_yaml

# A few hundred steps of each algorithm, on 20-step episodes, evaluated twice, one checkpoint.
TINY = {
    "PPO": [
        "bc_warmstart_steps=100",
        "bc_warmstart_epochs=2",
        "hyperparameters.n_steps=64",
        "hyperparameters.batch_size=32",
        "hyperparameters.n_epochs=2",
        "n_envs=2",
    ],
    "SAC": [  # its config warm-starts: a tiny warm start, critic-only phase and anchor
        "bc_warmstart_steps=100",
        "bc_warmstart_epochs=2",
        "bc_critic_steps=20",
        "hyperparameters.learning_starts=50",
        "hyperparameters.batch_size=32",
        "hyperparameters.buffer_size=1000",
    ],
    "TD3": [
        "hyperparameters.learning_starts=50",
        "hyperparameters.batch_size=32",
        "hyperparameters.buffer_size=1000",
    ],
}
CONFIGS = {"PPO": "ppo_safe.yaml", "SAC": "sac_safe.yaml", "TD3": "td3_safe.yaml"}
STEPS = {"PPO": 256, "SAC": 150, "TD3": 150}


def _argv(repo_root: Path, algo: str, run_dir: Path, *extra: str) -> list[str]:
    argv = [
        str(repo_root / "configs" / "agents" / CONFIGS[algo]),
        "--run-dir",
        str(run_dir),
        "--total-timesteps",
        str(STEPS[algo]),
        "--seed",
        "3",
        "--no-progress",
        "--set",
        "env_kwargs.episode_steps=20",
        "--set",
        "eval_freq=64",
        "--set",
        "eval_episodes=1",
        "--set",
        "checkpoint_freq=100",
        "--set",
        "train_scenarios=[paper_circle, sensor_noise]",
    ]
    for o in TINY[algo]:
        argv += ["--set", o]
    return argv + list(extra)


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory: pytest.TempPathFactory, repo_root: Path) -> train.TrainResult:
    run_dir = tmp_path_factory.mktemp("ppo") / "run"
    return train.run(_argv(repo_root, "PPO", run_dir, "--set", "env_kwargs.lookahead_steps=[5]"))


def _observations(env_id: str, n: int = 16, **kwargs: object) -> np.ndarray:
    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=0)
    out = [obs]
    for _ in range(n - 1):
        obs, *_ = env.step(env.action_space.sample())
        out.append(obs)
    return np.stack(out)


@pytest.mark.parametrize("algo", ["SAC", "TD3"])
def test_each_algorithm_trains_from_its_config_and_reloads(
    tmp_path: Path, repo_root: Path, algo: str
) -> None:
    result = train.run(_argv(repo_root, algo, tmp_path / "run"))
    _check_run(result, algo, _observations("OmniTrackSafe-v0"))


def test_ppo_trains_from_its_config_and_reloads(ppo_run: train.TrainResult) -> None:
    _check_run(ppo_run, "PPO", _observations("OmniTrackSafe-v0", lookahead_steps=(5,)))


def _check_run(result: train.TrainResult, algo: str, obs: np.ndarray) -> None:
    run = result.run_dir
    for f in (
        "model.zip",
        "final_model.zip",
        "config.yaml",
        "learning_curve.csv",
        "learning_curve.json",
        "learning_curve.png",
        "summary.json",
    ):
        assert (run / f).is_file(), f
    assert any((run / "tb").rglob("events.out.tfevents*")), "no TensorBoard log"
    assert any((run / "checkpoints").glob("*.zip")), "no checkpoint"
    resolved = read_yaml(run / "config.yaml")
    assert resolved["algo"] == algo and resolved["seed"] == 3
    assert resolved["total_timesteps"] == STEPS[algo]
    curve = json.loads((run / "learning_curve.json").read_text())
    assert len(curve) >= 2 and curve[-1]["timesteps"] >= STEPS[algo]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["algo"] == algo and summary["total_timesteps"] >= STEPS[algo]
    # The saved final model predicts exactly what the in-memory one does.
    loaded = algo_class(algo).load(result.final_model_path, device="cpu")
    a_mem, _ = result.model.predict(obs, deterministic=True)
    a_disk, _ = loaded.predict(obs, deterministic=True)
    np.testing.assert_array_equal(a_mem, a_disk)
    # And the run folder loads through the helper used by evaluate / leaderboard.
    lm = load_model(run)
    assert lm.algo == algo and lm.env_id == "OmniTrackSafe-v0"


def test_model_with_other_spaces_is_refused_naming_both_shapes(
    ppo_run: train.TrainResult,
) -> None:
    env = gym.make("OmniTrackSafe-v0")  # default lookahead: 23 observations, the model has 17
    with pytest.raises(ValueError, match=r"shape \(17,\).*shape \(23,\)"):
        load_model(ppo_run.run_dir, env=env)
    env_ok = gym.make("OmniTrackSafe-v0", lookahead_steps=(5,))
    assert load_model(ppo_run.run_dir, env=env_ok).observation_shape == (17,)


def test_main_returns_zero_and_exports(
    tmp_path: Path, repo_root: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = _argv(repo_root, "PPO", tmp_path / "run", "--export-dir", str(tmp_path / "ship"))
    argv[argv.index("--total-timesteps") + 1] = "128"
    assert train.main(argv) == 0
    assert "trained PPO" in capsys.readouterr().out
    for f in SHIPPED_FILES:
        assert (tmp_path / "ship" / f).is_file(), f
    assert load_model(tmp_path / "ship").algo == "PPO"


def test_main_refuses_a_bad_override(
    tmp_path: Path, repo_root: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = _argv(repo_root, "PPO", tmp_path / "run", "--set", "hyperparameters.lerning_rate=1")
    assert train.main(argv) == 2
    assert "unknown key 'hyperparameters.lerning_rate'" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit, match=r"^0$") as exc:
        train.main(["--help"])
    assert exc.value.code == 0
    assert "--total-timesteps" in capsys.readouterr().out


def test_scenario_mixture_is_seeded_and_round_robin_covers_every_member() -> None:
    from agents.agent_config import AgentConfig
    from agents.training_envs import ScenarioMixtureEnv, make_training_env_fn

    cfg = AgentConfig.from_dict(
        {"algo": "PPO", "train_scenarios": ["paper_circle", "heading_error", "random_curve"]}
    )
    env = make_training_env_fn(cfg, round_robin=True)()
    assert isinstance(env, ScenarioMixtureEnv)
    members = []
    for k in range(6):
        _, info = env.reset(seed=4) if k == 0 else env.reset()
        members.append(info["mixture_member"])
    assert members == [0, 1, 2, 0, 1, 2]
    assert env.active.unwrapped.config.trajectory == "random_curve"  # the last member
    mixed = make_training_env_fn(cfg)()
    first = [mixed.reset(seed=9)[1]["mixture_member"]] + [
        mixed.reset()[1]["mixture_member"] for _ in range(9)
    ]
    again = [mixed.reset(seed=9)[1]["mixture_member"]] + [
        mixed.reset()[1]["mixture_member"] for _ in range(9)
    ]
    assert first == again and len(set(first)) > 1


def test_behaviour_cloning_warm_start_imitates_the_classical_controller() -> None:
    from agents.agent_config import AgentConfig
    from omni_gym.benchmark.policies import ClassicalPolicy

    cfg = AgentConfig.from_dict(
        {
            "algo": "PPO",
            "env_id": "OmniTrackSafe-v0",
            "env_kwargs": {"episode_steps": 100},
            "bc_warmstart_steps": 3000,
            "bc_warmstart_epochs": 30,
            "policy_kwargs": {"net_arch": [64, 64]},
        }
    )
    env = gym.make("OmniTrackSafe-v0", episode_steps=100)
    model = algo_class("PPO")("MlpPolicy", env, seed=0, device="cpu")
    teacher = ClassicalPolicy(env)
    obs = _observations("OmniTrackSafe-v0", 64, episode_steps=100)
    want = teacher.predict(obs)[0]
    before = np.abs(model.predict(obs, deterministic=True)[0] - want).mean()
    losses = warm_start.behaviour_cloning(model, cfg, seed=0)
    after = np.abs(model.predict(obs, deterministic=True)[0] - want).mean()
    assert after < 0.05 < before and losses["policy"] < 1e-2


@pytest.mark.parametrize("algo", ["SAC", "TD3"])
def test_off_policy_warm_start_imitates_the_teacher_and_fills_the_buffer(algo: str) -> None:
    import torch

    from agents.agent_config import AgentConfig
    from omni_gym.benchmark.policies import ClassicalPolicy

    cfg = AgentConfig.from_dict(
        {
            "algo": algo,
            "env_id": "OmniTrackSafe-v0",
            "env_kwargs": {"episode_steps": 100},
            "bc_warmstart_steps": 2000,
            "bc_warmstart_epochs": 25,
            "hyperparameters": {"buffer_size": 5000},
        }
    )
    env = gym.make("OmniTrackSafe-v0", episode_steps=100)
    model = algo_class(algo)("MlpPolicy", env, seed=0, device="cpu", buffer_size=5000)
    obs = _observations("OmniTrackSafe-v0", 64, episode_steps=100)
    want = ClassicalPolicy(env).predict(obs)[0]
    before = np.abs(model.predict(obs, deterministic=True)[0] - want).mean()
    losses = warm_start.behaviour_cloning(model, cfg, seed=0)
    after = np.abs(model.predict(obs, deterministic=True)[0] - want).mean()
    assert after < 0.05 < before and losses["policy"] < 1e-2
    data = warm_start.collect_teacher_transitions(cfg, 2000, float(model.gamma), seed=0)  # the same
    # The teacher's transitions are in the replay buffer: 20 episodes, each ending in a time-limit
    # truncation flagged as such (not a termination).
    buf = model.replay_buffer
    assert buf.size() == 2000
    assert buf.dones[:2000].sum() == 20 and buf.timeouts[:2000].sum() == 20
    np.testing.assert_array_equal(buf.actions[:2000, 0], data.action)
    # The critics fit the teacher's returns (explaining > 90 % of their second moment; the rest
    # is mostly the time-to-go a Q-net cannot see) and the targets are synchronised.
    assert losses["value"] < 0.1 * float(np.mean(data.returns**2))
    for p, q in zip(model.critic.parameters(), model.critic_target.parameters(), strict=True):
        assert torch.equal(p, q)
    if algo == "TD3":
        for p, q in zip(model.actor.parameters(), model.actor_target.parameters(), strict=True):
            assert torch.equal(p, q)


def test_warm_start_is_a_candidate_model_and_is_kept_when_fine_tuning_is_worse(
    tmp_path: Path, repo_root: Path
) -> None:
    # A learning rate this large wrecks the actor: the run ships the warm-started policy.
    result = train.run(
        _argv(
            repo_root,
            "SAC",
            tmp_path / "run",
            "--set",
            "bc_warmstart_steps=400",
            "--set",
            "bc_warmstart_epochs=30",
            "--set",
            "bc_critic_steps=20",
            "--set",
            "bc_anchor_coef=0",
            "--set",
            "hyperparameters.learning_rate=0.5",
        )
    )
    summary, curve = result.summary, result.curve
    assert summary["bc_warmstart"]["steps"] == 400
    assert summary["chosen_model"] == "warmstart"
    assert summary["best_eval_return"] == curve[0]["mean_return"] > curve[-1]["mean_return"]
    # model.zip is the warm start (best_model.zip), not the final model.
    shipped = (result.run_dir / "model.zip").read_bytes()
    assert shipped == (result.run_dir / "best_model.zip").read_bytes()


class _Recorder:
    def __init__(self) -> None:
        self.evaluations: list[int] = []
        self.checkpoints: list[tuple[int, CheckpointFiles]] = []

    def evaluation(self, timesteps: int, mean_return: float, std_return: float) -> None:
        assert np.isfinite(mean_return) and std_return >= 0
        self.evaluations.append(timesteps)

    def checkpoint(self, files: CheckpointFiles, timesteps: int) -> None:
        self.checkpoints.append((timesteps, files))


def test_a_run_continues_from_a_checkpoint_with_the_evaluations_before_it(
    ppo_run: train.TrainResult, tmp_path: Path
) -> None:
    import shutil

    run = tmp_path / "run"
    shutil.copytree(ppo_run.run_dir, run)
    first = CheckpointFiles.for_model(run / "checkpoints" / "ppo_100_steps.zip")
    assert latest_checkpoint(run / "checkpoints").steps() == 200  # the newest complete one
    state = TrainState.load(first.state)
    assert state.timesteps == 100 and state.eval_timesteps == [64]
    assert state.initial is not None and state.bc_losses is not None  # warm-started
    rec = _Recorder()
    result = train.train(ppo_run.config, run, progress=False, reporter=rec, resume=first)
    assert result.summary["total_timesteps"] >= ppo_run.config.total_timesteps
    assert result.summary["bc_warmstart"]["final_losses"] == state.bc_losses
    curve = [r["timesteps"] for r in result.curve]
    assert curve[:2] == [0.0, 64.0]  # the initial evaluation and the one before the checkpoint
    assert result.curve[0]["mean_return"] == state.initial[0]
    assert rec.evaluations and min(rec.evaluations) > 100
    assert curve[2 : 2 + len(rec.evaluations)] == [float(t) for t in rec.evaluations]
    assert [t for t, _ in rec.checkpoints] and all(
        f.model.is_file() and f.state.is_file() and TrainState.load(f.state).timesteps == t
        for t, f in rec.checkpoints
    )


def test_a_checkpoint_state_that_is_not_one_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "ppo_8_steps.state.json"
    bad.write_text('{"steps": 3}')
    with pytest.raises(ValueError, match=r"is not a training checkpoint state"):
        TrainState.load(bad)


def test_an_off_policy_run_continues_from_a_checkpoint_taken_before_any_evaluation(
    tmp_path: Path, repo_root: Path
) -> None:
    first = train.run(_argv(repo_root, "TD3", tmp_path / "run", "--set", "eval_freq=0"))
    ckpt = CheckpointFiles.for_model(tmp_path / "run" / "checkpoints" / "td3_100_steps.zip")
    assert TrainState.load(ckpt.state).eval_timesteps == []
    result = train.train(first.config, tmp_path / "run", progress=False, resume=ckpt)
    assert result.model.num_timesteps >= first.config.total_timesteps
    assert result.model.action_noise is not None  # TD3's exploration noise survives the reload
    assert [r["timesteps"] for r in result.curve] == [float(result.model.num_timesteps)]
    assert not (tmp_path / "run" / "evaluations.npz").exists()
