"""Reference results: a finished sweep is published into files the README and docs render from."""

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents import reference_results as ref
from agents.config_checks import ConfigError
from agents.readme import Board
from agents.yaml_io import dump_yaml

ROOT = Path(__file__).resolve().parents[2]
BOARD_FILE = ROOT / "docs" / "leaderboard.json"
SCENARIOS = ("paper_circle-v0", "sensor_noise-v0")


def _board() -> Board:
    return Board.from_payload(json.loads(BOARD_FILE.read_text(encoding="utf-8")), "test")


def _fake_sweep(root: Path, unfinished: str | None = None) -> Path:
    """A sweep folder of 2 algorithms x 2 seeds on OmniTrack-v0, with made-up results."""
    trials: dict[str, Any] = {}
    rng = np.random.default_rng(0)
    for algo in ("PPO", "SAC"):
        for seed in (0, 1):
            name = f"{algo.lower()}-seed{seed}"
            point = f"{algo.lower()}_scratch-env_id=OmniTrack-v0"
            trials[name] = {
                "point": point,
                "config": {"algo": algo, "env_id": "OmniTrack-v0"},
                "seed": seed,
                "total_timesteps": 1000,
            }
            run = root / "trials" / name
            run.mkdir(parents=True)
            (run / "sweep_trial.json").write_text(
                json.dumps({"attempts": [{"started_unix": 100.0 + seed}]})
            )
            if name == unfinished:
                continue
            per = {
                s: {
                    "rms_pos_m": float(rng.uniform(0.1, 1)),
                    "rms_heading_rad": float(rng.uniform(0.1, 1)),
                    "episode_return": float(rng.uniform(0, 500)),
                }
                for s in SCENARIOS
            }
            result = {
                "trial": name,
                "env_steps": 1000,
                "wall_time_s": 10.0,
                "trial_time_s": 20.0 + seed,
                "final_eval_return": 1.0 + seed,
                "eval_return": float(np.mean([p["episode_return"] for p in per.values()])),
                "rms_pos_m": float(np.mean([p["rms_pos_m"] for p in per.values()])),
                "rms_heading_rad": float(np.mean([p["rms_heading_rad"] for p in per.values()])),
                "attempts": 1,
                "scenarios": per,
            }
            (run / "sweep_result.json").write_text(json.dumps(result))
    dump_yaml({"name": "fake", "trials": trials}, root / "sweep.yaml")
    return root


def test_collect_keeps_every_trial_and_the_sweeps_span(tmp_path: Path) -> None:
    payload = ref.collect(_fake_sweep(tmp_path), "configs/sweeps/fake.yaml")
    assert payload["sweep"] == "fake"
    assert [t["algo"] for t in payload["trials"]] == ["PPO", "PPO", "SAC", "SAC"]
    assert ref.points(payload) == [
        "ppo_scratch-env_id=OmniTrack-v0",
        "sac_scratch-env_id=OmniTrack-v0",
    ]
    # first start 100.0, last end 101.0 + 21.0
    assert payload["sweep_time_s"] == pytest.approx(22.0)


def test_an_unfinished_trial_is_refused_by_name(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"trial 'sac-seed1' .* has not finished"):
        ref.collect(_fake_sweep(tmp_path, unfinished="sac-seed1"), "x.yaml")
    with pytest.raises(ConfigError, match="is not a sweep folder"):
        ref.collect(tmp_path / "nothing", "x.yaml")


def test_tables_are_mean_and_std_over_the_seeds(tmp_path: Path) -> None:
    payload = ref.collect(_fake_sweep(tmp_path), "x.yaml")
    board = _board()
    ppo = [t for t in payload["trials"] if t["algo"] == "PPO"]
    values = [t["scenarios"]["sensor_noise-v0"]["rms_pos_m"] for t in ppo]
    expected = f"{np.mean(values):#.3g} ± {np.std(values):#.3g}"
    rows = ref.scenario_table(payload, board, "rms_pos_m", lower=True)
    assert rows[0] == "| entry | paper_circle-v0 | sensor_noise-v0 |"
    assert rows[2].startswith("| PPO on OmniTrack-v0 | ") and rows[2].endswith(f"{expected} |")
    classical = board.mean(ref.CLASSICAL, "paper_circle-v0", "rms_pos_m")
    assert f"{classical:#.3g}" in rows[4]
    pooled = ref.pooled_table(payload)
    assert pooled[2].startswith("| PPO on OmniTrack-v0 | 2 | 1,000 | 10 | 1.5 ± 0.5 |")


def test_findings_compare_the_best_agent_with_the_classical_entry(tmp_path: Path) -> None:
    payload = ref.collect(_fake_sweep(tmp_path), "x.yaml")
    board = _board()
    (text, spread) = ref.findings(payload, board)
    pos = {
        p: np.mean([ref.point_mean(payload, p, s, "rms_pos_m") for s in SCENARIOS])
        for p in ref.points(payload)
    }
    best = min(pos, key=lambda p: pos[p])
    algo = "PPO" if best.startswith("ppo") else "SAC"
    assert f"is {algo}:" in text
    beats = sum(
        ref.point_mean(payload, best, s, "rms_pos_m") < board.mean(ref.CLASSICAL, s, "rms_pos_m")
        for s in SCENARIOS
    )
    assert f"on {beats} of 2 scenarios" in text
    assert spread.startswith("Seeds matter")


def test_publish_writes_the_committed_files_and_the_readme(tmp_path: Path) -> None:
    sweep = _fake_sweep(tmp_path / "sweep")
    (sweep / "learning_curves.png").write_bytes(b"\x89PNG")
    site = tmp_path / "site"
    (site / "docs").mkdir(parents=True)
    for f in ("leaderboard.json", "bench.json"):
        (site / "docs" / f).write_bytes((ROOT / "docs" / f).read_bytes())
    (site / "models").symlink_to(ROOT / "models")
    (site / "README.md").write_text((ROOT / "README.md").read_text(encoding="utf-8"))
    written = ref.publish(sweep, site / "README.md", "configs/sweeps/fake.yaml")
    assert [p.relative_to(site).as_posix() for p in written] == [
        "docs/reference_results.json",
        "docs/reference/learning_curves.png",
        "docs/reference_results.md",
    ]
    payload = json.loads((site / ref.REFERENCE_FILE).read_text())
    readme = (site / "README.md").read_text()
    assert ref.reference_section(payload, _board()) in readme
    assert "python -m agents.sweep configs/sweeps/fake.yaml" in " ".join(readme.split())


def test_the_committed_doc_agrees_with_the_committed_results() -> None:
    payload = json.loads((ROOT / ref.REFERENCE_FILE).read_text(encoding="utf-8"))
    doc = (ROOT / ref.REFERENCE_DOC).read_text(encoding="utf-8")
    assert doc == ref.reference_markdown(payload, _board()), (
        "docs/reference_results.md disagrees with docs/reference_results.json; run python -m "
        "agents.reference_results on the sweep, or python -m agents.reference_results --help"
    )
