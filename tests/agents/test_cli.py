"""The programs' command-line contract: run folders, one-line errors, defaults, packaging."""

import json
import re
import shutil
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

from agents import evaluate, leaderboard, train
from agents.agent_config import AgentConfig, load_agent_config
from agents.config_checks import ConfigError
from agents.model_loading import BARE_MODEL_ENV_ID, load_model
from agents.paths import find_config
from agents.run_folder import prepare_run_dir

# A PPO run of 64 steps on 10-step episodes, evaluated once: seconds, not minutes.
TINY_PPO = [
    "--total-timesteps",
    "64",
    "--seed",
    "1",
    "--no-progress",
    "--set",
    "n_envs=1",
    "--set",
    "vectorized=false",  # the shipped config trains vectorized on 8 scenario batches
    "--set",
    "env_kwargs.episode_steps=10",
    "--set",
    "eval_freq=32",
    "--set",
    "eval_episodes=1",
    "--set",
    "checkpoint_freq=0",
    "--set",
    "bc_warmstart_steps=0",
    "--set",
    "hyperparameters.n_steps=32",
    "--set",
    "hyperparameters.batch_size=16",
    "--set",
    "hyperparameters.n_epochs=1",
]
SMALL_BOARD = {
    "scenarios": ["heading_error"],
    "seeds": [5],
    "fig2": {"scenario": "heading_error", "entries": ["paper/position"]},
    "entries": [
        {"name": "paper/position", "kind": "classical", "strategy": "paper", "priority": "position"}
    ],
}
CLASSICAL = ["--classical", "paper:position", "--scenarios", "heading_error", "--seeds", "0"]
SHORT = ["--set", "episode_steps=5"]


def _ppo_argv(repo_root: Path, run_dir: Path, *extra: str) -> list[str]:
    config = str(repo_root / "configs" / "agents" / "ppo_safe.yaml")
    return [config, "--run-dir", str(run_dir), *TINY_PPO, *extra]


def _one_line_error(err: str, *needles: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


def _exit_code(main: Callable[[list[str]], int], argv: list[str]) -> int:
    """``main(argv)``'s exit code, also when argparse exits (parse-time refusals)."""
    try:
        return main(argv)
    except SystemExit as exc:
        assert isinstance(exc.code, int)
        return exc.code


def _board(tmp_path: Path) -> Path:
    path = tmp_path / "board.yaml"
    path.write_text(yaml.safe_dump(SMALL_BOARD))
    return path


# --- 1. a run folder that already holds a run ---------------------------------------------


def _fake_old_run(run_dir: Path) -> None:
    (run_dir / "checkpoints").mkdir(parents=True)
    (run_dir / "checkpoints" / "ppo_999_steps.zip").write_bytes(b"old")
    (run_dir / "best_model.zip").write_bytes(b"old")
    np.savez(
        run_dir / "evaluations.npz",
        timesteps=np.array([999_999]),
        results=np.array([[123.0]]),
        ep_lengths=np.array([[7]]),
    )
    (run_dir / "notes.txt").write_text("mine")


def test_run_folder_holding_a_run_is_refused_without_overwrite(
    tmp_path: Path, repo_root: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run_dir = tmp_path / "run"
    _fake_old_run(run_dir)
    assert train.main(_ppo_argv(repo_root, run_dir)) == 2
    _one_line_error(capsys.readouterr().err, "already holds a run", "--overwrite")
    assert (run_dir / "best_model.zip").read_bytes() == b"old"  # nothing touched
    assert not (run_dir / "config.yaml").exists()


def test_overwrite_empties_the_old_run_so_nothing_of_it_mixes_in(
    tmp_path: Path, repo_root: Path
) -> None:
    run_dir = tmp_path / "run"
    _fake_old_run(run_dir)
    result = train.run(_ppo_argv(repo_root, run_dir, "--overwrite"))
    assert all(row["timesteps"] <= 64 for row in result.curve), result.curve
    curve = json.loads((run_dir / "learning_curve.json").read_text())
    assert all(row["timesteps"] <= 64 for row in curve)
    assert not (run_dir / "checkpoints" / "ppo_999_steps.zip").exists()
    assert (run_dir / "best_model.zip").read_bytes() != b"old"
    assert (run_dir / "notes.txt").read_text() == "mine"  # not a run file: left alone
    # The folder now holds the new run: refused again without --overwrite.
    with pytest.raises(ConfigError, match="already holds a run"):
        prepare_run_dir(run_dir)


def test_train_help_documents_overwrite(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit, match=r"^0$"):  # argparse exits 0 after the help
        train.main(["--help"])
    out = capsys.readouterr().out
    assert "--overwrite" in out and "already holds" in out


# --- 2. one-line errors, exit code 2 --------------------------------------------------------


@pytest.mark.parametrize(
    ("override", "needles"),
    [
        ("hyperparameters.learning_rate=-1", ("hyperparameters.learning_rate", "> 0")),
        ("device=tpu", ("'device'", "tpu")),
        ("hyperparameters.gamma=5", ("hyperparameters.gamma", "(0.0, 1.0]")),
    ],
)
def test_train_refuses_bad_values_in_one_line(
    tmp_path: Path,
    repo_root: Path,
    capsys: pytest.CaptureFixture[str],
    override: str,
    needles: tuple[str, ...],
) -> None:
    assert train.main(_ppo_argv(repo_root, tmp_path / "run", "--set", override)) == 2
    _one_line_error(capsys.readouterr().err, *needles)
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    ("algo", "hyperparameters", "n_envs", "needles"),
    [
        ("PPO", {"clip_range": 0}, 1, ("hyperparameters.clip_range", "> 0")),
        ("PPO", {"clip_range": -0.2}, 1, ("hyperparameters.clip_range",)),
        ("PPO", {"batch_size": 1, "n_steps": 8}, 1, ("hyperparameters.batch_size", ">= 2")),
        ("SAC", {"batch_size": 1}, 1, ("hyperparameters.batch_size", ">= 2")),
        ("PPO", {"batch_size": 100, "n_steps": 256}, 8, ("batch_size", "256 * 8 = 2048")),
        ("PPO", {"batch_size": 100}, 1, ("batch_size", "2048 * 1 = 2048")),  # default n_steps
        ("PPO", {"gamma": 0}, 1, ("hyperparameters.gamma", "(0.0, 1.0]")),
        ("SAC", {"gamma": 1.5}, 1, ("hyperparameters.gamma",)),
        ("TD3", {"learning_rate": 0}, 1, ("hyperparameters.learning_rate",)),
        ("SAC", {"tau": 2}, 1, ("hyperparameters.tau", "(0.0, 1.0]")),
        ("PPO", {"gae_lambda": 1.5}, 1, ("hyperparameters.gae_lambda", "[0.0, 1.0]")),
    ],
)
def test_silently_accepted_bad_hyperparameters_are_refused_naming_the_key(
    algo: str, hyperparameters: dict[str, object], n_envs: int, needles: tuple[str, ...]
) -> None:
    raw = {"algo": algo, "n_envs": n_envs, "hyperparameters": hyperparameters}
    with pytest.raises(ConfigError, match=re.escape(needles[0])) as exc:
        AgentConfig.from_dict(raw, "cfg.yaml")
    for needle in needles:
        assert needle in str(exc.value)
    assert "cfg.yaml" in str(exc.value)


def test_sound_hyperparameters_are_still_accepted() -> None:
    AgentConfig.from_dict({"algo": "PPO", "n_envs": 2, "hyperparameters": {"batch_size": 64}})
    AgentConfig.from_dict({"algo": "PPO", "hyperparameters": {"gamma": 1, "clip_range": 0.1}})
    AgentConfig.from_dict({"algo": "SAC", "hyperparameters": {"ent_coef": "auto"}})
    AgentConfig.from_dict({"algo": "TD3", "device": "auto"})


@pytest.mark.parametrize("option", ["--run-dir", "--export-dir"])
def test_train_refuses_a_file_as_its_folder_up_front(
    tmp_path: Path,
    repo_root: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    option: str,
) -> None:
    file = tmp_path / "a_file"
    file.write_text("keep")
    monkeypatch.setattr(train, "behaviour_cloning", _must_not_train)
    monkeypatch.setattr(train, "set_torch_threads", _must_not_train)
    argv = _ppo_argv(repo_root, tmp_path / "run", option, str(file))
    assert train.main(argv) == 2
    _one_line_error(capsys.readouterr().err, option, "a_file", "not a folder")
    assert file.read_text() == "keep"


def _must_not_train(*args: object) -> None:
    raise AssertionError("training started before the output folder was checked")


@pytest.mark.parametrize(
    "program",
    [
        (evaluate.main, [*CLASSICAL, "--seeds", "-1"]),
        (leaderboard.main, ["--seeds", "-1"]),
        (leaderboard.main, ["--jobs", "0"]),
        (leaderboard.main, ["--jobs", "-2"]),
        (leaderboard.main, ["--jobs", "two"]),
    ],
)
def test_bad_seeds_and_jobs_are_refused_at_parse_time(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    program: tuple[Callable[[list[str]], int], list[str]],
) -> None:
    main, argv = program
    if main is leaderboard.main:
        argv = [*argv, "--config", str(_board(tmp_path)), "--out", str(tmp_path / "o")]
    else:
        argv = [*argv, *SHORT, "--out", str(tmp_path / "o")]
    assert _exit_code(main, argv) == 2
    err = capsys.readouterr().err
    assert "error: argument --" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_out_that_is_a_file_is_refused_before_running(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    file = tmp_path / "a_file"
    file.write_text("keep")
    monkeypatch.setattr(evaluate, "evaluate_entry", _must_not_train)
    assert evaluate.main([*CLASSICAL, *SHORT, "--out", str(file)]) == 2
    _one_line_error(capsys.readouterr().err, "--out", "not a folder")
    monkeypatch.setattr(leaderboard, "evaluate_entry", _must_not_train)
    assert leaderboard.main(["--config", str(_board(tmp_path)), "--out", str(file)]) == 2
    _one_line_error(capsys.readouterr().err, "--out", "not a folder")
    assert file.read_text() == "keep"


@pytest.mark.parametrize(
    "exc",
    [gym.error.Error("seed must be >= 0"), OSError("disk full"), RuntimeError("torch says no")],
)
def test_evaluate_and_leaderboard_report_gymnasium_and_os_errors_in_one_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    exc: Exception,
) -> None:
    def fail(*args: object, **kwargs: object) -> None:
        raise exc

    monkeypatch.setattr(evaluate, "evaluate_entry", fail)
    assert evaluate.main([*CLASSICAL, *SHORT, "--out", str(tmp_path / "e")]) == 2
    _one_line_error(capsys.readouterr().err, str(exc))
    monkeypatch.setattr(leaderboard, "evaluate_entry", fail)
    argv = ["--config", str(_board(tmp_path)), "--out", str(tmp_path / "b"), "--no-progress"]
    assert leaderboard.main(argv) == 2
    _one_line_error(capsys.readouterr().err, str(exc))


def test_train_reports_library_errors_in_one_line(
    tmp_path: Path,
    repo_root: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def fail(*args: object, **kwargs: object) -> None:
        raise RuntimeError("Expected one of cpu, cuda\ndevice type at start of device string")

    monkeypatch.setattr(train, "make_training_env_fn", fail)
    assert train.main(_ppo_argv(repo_root, tmp_path / "run")) == 2
    _one_line_error(capsys.readouterr().err, "device type at start")


# --- 3. --algo against a model's config.yaml --------------------------------------------------


def test_algo_contradicting_the_models_config_is_refused_naming_both(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert evaluate.main(["--model", "models/ppo_safe", "--algo", "SAC", *CLASSICAL[2:]]) == 2
    _one_line_error(capsys.readouterr().err, "SAC", "PPO", "config.yaml")
    with pytest.raises(ConfigError, match=r"TD3.*PPO"):
        load_model("models/ppo_safe", algo="TD3")
    assert load_model("models/ppo_safe", algo="ppo").algo == "PPO"  # agreeing: fine


def test_a_model_loaded_as_another_algo_is_refused_naming_both(
    tmp_path: Path, repo_root: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bare = tmp_path / "ppo.zip"
    shutil.copyfile(repo_root / "models" / "ppo_safe" / "model.zip", bare)
    assert evaluate.main(["--model", str(bare), "--algo", "SAC", *CLASSICAL[2:]]) == 2
    _one_line_error(capsys.readouterr().err, f"{bare} is a PPO model, not SAC")
    folder = tmp_path / "says_sac"  # a config.yaml naming another algo than its zip
    folder.mkdir()
    shutil.copyfile(bare, folder / "model.zip")
    (folder / "config.yaml").write_text("algo: SAC\nenv_id: OmniTrackSafe-v0\n")
    with pytest.raises(ValueError, match=r"model\.zip is a PPO model, not SAC$"):
        load_model(folder)
    sac = tmp_path / "sac.zip"
    shutil.copyfile(repo_root / "models" / "sac_safe" / "model.zip", sac)
    with pytest.raises(ValueError, match=r"sac\.zip is a SAC model, not TD3$"):
        load_model(sac, algo="TD3")
    assert load_model(repo_root / "models" / "sac_safe").algo == "SAC"


# --- 4. the env of a bare .zip ----------------------------------------------------------------


def test_bare_zip_runs_on_the_documented_default_env_and_says_so(
    tmp_path: Path, repo_root: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bare = tmp_path / "bare" / "ppo.zip"
    bare.parent.mkdir()
    shutil.copyfile(repo_root / "models" / "ppo_safe" / "model.zip", bare)
    out = tmp_path / "out"
    argv = ["--model", str(bare), "--algo", "PPO", *CLASSICAL[2:], *SHORT, "--out", str(out)]
    assert evaluate.main(argv) == 0
    stdout = capsys.readouterr().out
    assert BARE_MODEL_ENV_ID == "OmniTrack-v0"
    assert "env OmniTrack-v0 (bare .zip without config.yaml" in stdout
    (res,) = json.loads((out / "metrics.json").read_text())["results"]
    assert res["env_id"] == "OmniTrack-v0"
    lm = load_model(bare, algo="PPO")
    assert lm.env_id == "OmniTrack-v0" and lm.config_path is None


def test_evaluate_prints_the_env_of_a_model_with_config_and_the_help_agrees(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["--model", "models/ppo_safe", *CLASSICAL[2:], *SHORT, "--out", str(tmp_path)]
    assert evaluate.main(argv) == 0
    assert "env OmniTrackSafe-v0 (the model's training env" in capsys.readouterr().out
    with pytest.raises(SystemExit, match=r"^0$"):
        evaluate.main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "OmniTrack-v0 for a classical entry or a bare .zip without config.yaml" in text


# --- 5. packaging and paths from another folder ------------------------------------------------


def test_default_configs_are_found_from_another_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    # train: the repo-relative config is read (and the override validated), not "not found".
    argv = ["configs/agents/ppo_safe.yaml", "--set", "hyperparameters.lerning_rate=1"]
    assert train.main(argv) == 2
    _one_line_error(capsys.readouterr().err, "unknown key 'hyperparameters.lerning_rate'")
    assert load_agent_config(find_config("configs/agents/ppo_safe.yaml")).algo == "PPO"
    # leaderboard: its default configs/leaderboard.yaml.
    argv = ["--entries", "paper/position", "--scenarios", "heading_error", "--seeds", "1"]
    assert leaderboard.main([*argv, "--no-plots", "--no-progress", "--out", "o"]) == 0
    assert (tmp_path / "o" / "leaderboard.md").is_file()
    capsys.readouterr()
    # A config in neither place: a clear error naming both places.
    assert leaderboard.main(["--config", "configs/nope.yaml"]) == 2
    _one_line_error(capsys.readouterr().err, "configs/nope.yaml", str(tmp_path), "repository")
