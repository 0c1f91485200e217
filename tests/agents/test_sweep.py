"""agents.sweep on Ray Tune: embedded, a retried trial, --resume, a two-node cluster; and the
leaderboard's ray backend. One embedded Ray session (2 CPUs) serves the module until the last
test, which replaces it by a two-node cluster."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from boards import classical, small_board

pytest.importorskip("ray")

from agents import leaderboard, sweep
from agents.config_checks import ConfigError
from agents.ray_backend import task_pool
from agents.sweep_config import SweepConfig, parse_sweep_config
from agents.sweep_trial import ATTEMPTS_FILE, CRASH_ONCE_ENV, RESULT_FILE
from agents.yaml_io import read_yaml

#: The numbers a trial's result must reproduce exactly on another node.
NUMBERS = ("env_steps", "final_eval_return", "eval_return", "rms_pos_m", "rms_heading_rad")


def smoke(repo_root: Path, **change: object) -> SweepConfig:
    """configs/sweeps/smoke.yaml (2 learning rates x 2 seeds), shrunk to test size."""
    raw = read_yaml(repo_root / "configs" / "sweeps" / "smoke.yaml")
    raw["configs"][0]["total_timesteps"] = 1024
    raw["set"] += ["eval_freq=512", "checkpoint_freq=512", "eval_episodes=1"]
    raw["evaluation"]["seeds"] = [1000]
    raw.update(change)
    return parse_sweep_config(raw, "smoke (test size)")


def rows(out: Path) -> dict[str, dict[str, str]]:
    with (out / "sweep.csv").open() as f:
        return {r["trial"]: r for r in csv.DictReader(f)}


@pytest.fixture(scope="module")
def ray_local():  # type: ignore[no-untyped-def]
    import ray

    ray.shutdown()
    ray.init(num_cpus=2, include_dashboard=False, logging_level="warning")
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def local_sweep(ray_local, repo_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:  # type: ignore[no-untyped-def]
    out = tmp_path_factory.mktemp("local")
    sweep.run_sweep(smoke(repo_root), out, progress=False)
    return out


def test_sweep_of_2_configs_x_2_seeds_writes_run_folders_table_summary_and_curves(
    local_sweep: Path,
) -> None:
    table = rows(local_sweep)
    assert len(table) == 4
    assert {r["status"] for r in table.values()} == {"finished"}
    assert {r["seed"] for r in table.values()} == {"0", "1"}
    assert {r["hyperparameters.learning_rate"] for r in table.values()} == {"0.0003", "0.001"}
    for name, r in table.items():
        run = local_sweep / "trials" / name
        for f in ("model.zip", "config.yaml", "summary.json", "learning_curve.json"):
            assert (run / f).is_file(), f
        summary = json.loads((run / "summary.json").read_text())
        assert summary["total_timesteps"] == int(r["env_steps"]) == 1024
        assert float(r["final_eval_return"]) == summary["final_eval_return"][0]
        assert float(r["rms_pos_m"]) > 0 and float(r["rms_heading_rad"]) > 0
        assert r["attempts"] == "1" and r["node_id"]
    md = (local_sweep / "summary.md").read_text()
    lines = [ln for ln in md.splitlines() if ln.startswith("| ppo_safe-")]
    assert len(lines) == 2 and all("| 2/2 |" in ln and " ± " in ln for ln in lines)
    assert "Continued from a checkpoint" not in md and "Not finished" not in md
    assert (local_sweep / "learning_curves.png").stat().st_size > 0
    assert len(list((local_sweep / "curves").glob("*.png"))) == 2


def test_a_trial_whose_process_dies_is_retried_from_its_checkpoint_and_reported(
    ray_local, repo_root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:  # type: ignore[no-untyped-def]
    cfg = smoke(repo_root, seeds=[0], grid={"hyperparameters.learning_rate": [1.0e-3]})
    (victim,) = (t.name for t in cfg.trials)
    monkeypatch.setenv(CRASH_ONCE_ENV, victim)
    sweep.run_sweep(cfg, tmp_path, progress=False)
    r = rows(tmp_path)[victim]
    assert r["status"] == "finished" and r["attempts"] == "2" and r["env_steps"] == "1024"
    attempts = json.loads((tmp_path / "trials" / victim / ATTEMPTS_FILE).read_text())["attempts"]
    assert attempts[0]["resumed_from_steps"] is None
    assert attempts[1]["resumed_from_steps"] == 512  # the first checkpoint
    assert attempts[0]["pid"] != attempts[1]["pid"]
    md = (tmp_path / "summary.md").read_text()
    continued = "Continued from a checkpoint (retried after their process died, or resumed): "
    assert f"{continued}{victim} (2 attempts)" in md


def test_an_interrupted_sweep_resumes_without_rerunning_finished_trials(
    ray_local, repo_root: Path, local_sweep: Path, tmp_path: Path
) -> None:  # type: ignore[no-untyped-def]
    import shutil

    # What an interrupted sweep leaves: finished trials with their results, and a trial that
    # was stopped after its first checkpoint (no result, no later checkpoint).
    out = tmp_path / "sweep"
    shutil.copytree(local_sweep, out)
    cfg = smoke(repo_root)
    cut = cfg.trials[-1].name
    run = out / "trials" / cut
    (run / RESULT_FILE).unlink()
    for late in (run / "checkpoints").glob("ppo_1024_steps*"):
        late.unlink()
    models = {t.name: out / "trials" / t.name / "model.zip" for t in cfg.trials}
    stamps = {name: m.stat().st_mtime_ns for name, m in models.items()}
    with pytest.raises(ConfigError, match="already holds a sweep: pass --resume"):
        sweep.run_sweep(cfg, out, progress=False)
    sweep.run_sweep(cfg, out, resume=True, progress=False)
    before, after = rows(local_sweep), rows(out)
    assert {r["status"] for r in after.values()} == {"finished"}
    for t in cfg.trials:
        rerun = models[t.name].stat().st_mtime_ns != stamps[t.name]
        assert rerun == (t.name == cut), t.name
        if t.name != cut:
            assert after[t.name] == before[t.name]
    attempts = json.loads((run / ATTEMPTS_FILE).read_text())["attempts"]
    assert [a["resumed_from_steps"] for a in attempts] == [None, 512]
    assert after[cut]["env_steps"] == "1024" and after[cut]["attempts"] == "2"


def test_resume_refuses_another_sweep(ray_local, repo_root: Path, local_sweep: Path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError, match="has other trials than"):
        sweep.run_sweep(smoke(repo_root, seeds=[7]), local_sweep, resume=True, progress=False)


def test_leaderboard_ray_backend_writes_the_local_files_byte_for_byte(
    ray_local, tmp_path: Path
) -> None:  # type: ignore[no-untyped-def]
    board = small_board(
        classical("paper/position"),
        classical("margin/heading"),
        {"name": "ppo_safe", "kind": "model", "model": "models/ppo_safe"},
        fig2=["paper/position", "ppo_safe"],
    )
    cfg = tmp_path / "board.yaml"
    cfg.write_text(yaml.safe_dump(board))
    common = ["--config", str(cfg), "--no-progress"]
    assert leaderboard.main([*common, "--out", str(tmp_path / "local")]) == 0
    ray_args = ["--backend", "ray", "--jobs", "2", "--out", str(tmp_path / "ray")]
    assert leaderboard.main([*common, *ray_args]) == 0
    local = sorted(p.name for p in (tmp_path / "local").iterdir())
    assert local == sorted(p.name for p in (tmp_path / "ray").iterdir())
    assert {"leaderboard.md", "leaderboard.json", "episodes.csv", "fig2_heading_error.png"} <= set(
        local
    )
    for name in local:
        a, b = ((tmp_path / d / name).read_bytes() for d in ("local", "ray"))
        if name == "leaderboard.json":  # its wall time is the one field that may differ
            ja, jb = json.loads(a), json.loads(b)
            assert ja.pop("wall_time_s") >= 0 and jb.pop("wall_time_s") >= 0
            a, b = json.dumps(ja).encode(), json.dumps(jb).encode()
        assert a == b, name


def test_task_pool_refuses_an_unknown_backend_and_an_address_without_ray() -> None:
    with pytest.raises(ValueError, match="--address needs --backend ray"):
        task_pool("local", 2, "127.0.0.1:6379")
    with pytest.raises(ValueError, match="unknown backend 'dask'; valid: local, ray"):
        task_pool("dask", 2)


def test_programs_and_omni_gym_do_not_import_ray() -> None:
    modules = [
        "omni_gym",
        "omni_gym.integrations.sb3",
        "agents.train",
        "agents.evaluate",
        "agents.leaderboard",
        "agents.sweep",
        "agents.sweep_trial",
        "agents.sweep_report",
    ]
    code = (
        "import sys\n"
        + "".join(f"import {m}\n" for m in modules)
        + "print(sorted(m for m in sys.modules if m == 'ray' or m.startswith('ray.')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "[]"


def test_leaderboard_refuses_an_address_without_the_ray_backend(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["--entries", "paper/position", "--out", str(tmp_path), "--address", "head:6379"]
    assert leaderboard.main(argv) == 2
    assert "error: --address needs --backend ray" in capsys.readouterr().err


def test_same_sweep_on_a_two_node_cluster_uses_both_nodes_and_gives_the_local_numbers(
    ray_local, repo_root: Path, local_sweep: Path, tmp_path: Path
) -> None:  # type: ignore[no-untyped-def]
    from ray.cluster_utils import Cluster

    ray_local.shutdown()  # the last test of the module: the cluster replaces the local session
    cluster = Cluster(
        initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False}
    )
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        ray_local.init(address=cluster.address, logging_level="warning")
        # One grid point x 2 seeds: two trials at once need both single-CPU nodes.
        one_point = {"hyperparameters.learning_rate": [1.0e-3]}
        sweep.run_sweep(smoke(repo_root, grid=one_point), tmp_path, progress=False)
        nodes = {n["NodeID"] for n in ray_local.nodes() if n["Alive"]}
    finally:
        ray_local.shutdown()
        cluster.shutdown()
    here, there = rows(local_sweep), rows(tmp_path)
    assert len(there) == 2 and set(there) < set(here)
    assert len(nodes) == 2 and {r["node_id"] for r in there.values()} == nodes
    for name in there:
        assert there[name]["status"] == "finished"
        for k in NUMBERS:  # seeded training: the same numbers, bit for bit (as text)
            assert there[name][k] == here[name][k], (name, k)
        curves = [
            json.loads((d / "trials" / name / "learning_curve.json").read_text())
            for d in (local_sweep, tmp_path)
        ]
        assert curves[0] == curves[1]
