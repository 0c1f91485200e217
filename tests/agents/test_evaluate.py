import csv
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import omni_gym  # noqa: F401
from agents import evaluate, leaderboard, train
from agents.leaderboard_config import load_leaderboard_config
from agents.model_loading import load_model

SHIPPED = ("ppo_direct", "ppo_safe", "sac_safe", "ppo_residual", "ppo_safe_mecanum4")
#: Observation size of each shipped model: 20 + the wheels of the robot it was trained on.
OBS_SIZE = {"ppo_safe_mecanum4": 24}


@pytest.mark.parametrize("program", [train, evaluate, leaderboard])
def test_help_works(program: object, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit, match=r"^0$") as exc:
        program.main(["--help"])  # type: ignore[attr-defined]
    assert exc.value.code == 0
    assert "usage: python -m agents." in capsys.readouterr().out


def test_evaluate_writes_json_csv_and_a_plot(tmp_path: Path) -> None:
    out = tmp_path / "ev"
    argv = [
        "--classical",
        "paper:heading",
        "--scenarios",
        "heading_error",
        "--seeds",
        "1",
        "2",
        "--out",
        str(out),
        "--plot",
        "--set",
        "episode_steps=40",
    ]
    assert evaluate.main(argv) == 0
    data = json.loads((out / "metrics.json").read_text())
    (res,) = data["results"]
    assert data["entry"] == "paper/heading" and res["scenario"] == "heading_error-v0"
    assert [e["seed"] for e in res["episodes"]] == [1, 2]
    assert res["env_id"] == "OmniTrack-v0" and res["mean"]["length"] == 40
    with (out / "episodes.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 and {"rms_pos_m", "peak_cmd_ratio", "seed"} <= set(rows[0])
    with (out / "summary.csv").open() as f:
        (row,) = list(csv.DictReader(f))
    assert float(row["rms_pos_m_mean"]) == pytest.approx(res["mean"]["rms_pos_m"])
    png = out / "fig2_heading_error.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_evaluate_without_plot_writes_no_png(tmp_path: Path) -> None:
    argv = [
        "--classical",
        "sns:position",
        "--scenarios",
        "sensor_noise",
        "--seeds",
        "0",
        "--out",
        str(tmp_path),
        "--set",
        "episode_steps=10",
    ]
    assert evaluate.main(argv) == 0
    assert not list(tmp_path.glob("*.png"))


def test_video_without_moviepy_is_a_clear_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "moviepy" else real(name, *a)
    )
    argv = [
        "--classical",
        "paper:position",
        "--scenarios",
        "heading_error",
        "--seeds",
        "0",
        "--out",
        str(tmp_path),
        "--video",
        "--set",
        "episode_steps=5",
    ]
    assert evaluate.main(argv) == 0
    assert "moviepy" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--classical", "best:position"], "strategy"),
        (["--classical", "paper"], "STRATEGY:PRIORITY"),
        (["--classical", "paper:position", "--scenarios", "nope"], "unknown scenario"),
        (["--classical", "paper:position", "--set", "stratgy=x"], "stratgy"),
        (["--model", "no/such/model"], "no model"),
    ],
)
def test_evaluate_refuses_bad_arguments(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert evaluate.main(argv) == 2
    assert message in capsys.readouterr().err


def test_leaderboard_config_points_at_the_shipped_models(repo_root: Path) -> None:
    cfg = load_leaderboard_config(repo_root / "configs" / "leaderboard.yaml")
    models = {e.name: e.model for e in cfg.entries if e.kind == "model"}
    assert set(SHIPPED) <= set(models)
    for path in models.values():
        assert path is not None and (repo_root / path / "model.zip").is_file(), path


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_model_is_small_and_loads_on_the_cpu(repo_root: Path, name: str) -> None:
    from stable_baselines3 import PPO, SAC

    zip_path = repo_root / "models" / name / "model.zip"
    assert zip_path.stat().st_size < 400_000
    for f in ("config.yaml", "learning_curve.csv", "learning_curve.png"):
        assert (repo_root / "models" / name / f).is_file(), f
    cls = SAC if name.startswith("sac") else PPO
    model = cls.load(zip_path, device="cpu")
    assert model.observation_space.shape == (OBS_SIZE.get(name, 23),)


@pytest.mark.parametrize("name", [n for n in SHIPPED if n != "ppo_direct"])
def test_shipped_models_behind_the_safety_layer_never_command_past_the_limit(
    repo_root: Path, name: str
) -> None:
    lm = load_model(repo_root / "models" / name)
    assert lm.env_id in ("OmniTrackSafe-v0", "OmniTrackResidual-v0")
    # A hard start: the paper's circle 1.5 m off, where the policy's wishes exceed the wheels.
    env = gym.make(
        lm.env_id,
        **lm.interface_kwargs(),
        robot=lm.env_kwargs.get("robot", "paper3"),
        initial_position_offset_m=(1.5, 1.5),
        initial_heading_offset_rad=(1.5, 1.5),
        episode_steps=120,
    )
    load_model(repo_root / "models" / name, env=env)  # spaces match
    limit = env.unwrapped.config.wheel_limit
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        peak, done = 0.0, False
        while not done:
            action, _ = lm.model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            peak = max(peak, float(np.max(np.abs(info["wheel_cmd"]))))
            assert not info["clipped"]
            done = terminated or truncated
        assert peak <= limit * (1 + 1e-9)
