"""The project as a wheel: what it carries, and the main job from a fresh venv and an empty folder.

The wheel is built without build isolation and without dependencies, and installed with
``--no-deps`` into a fresh venv that sees the test environment's site-packages (numpy, torch,
stable-baselines3, ...) through a ``.pth`` line but neither this checkout nor its editable
install (a ``.pth`` line adds a folder to ``sys.path``; the ``.pth`` files inside that folder,
such as the editable install's finder, are not run). So nothing is downloaded.
"""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: What a source build needs from the checkout (copied, so no build/ or egg-info lands in it).
SOURCES = ("pyproject.toml", "setup.py", "README.md", "omni_gym", "agents", "configs", "models")
SCENARIO = "heading_error"
SEED = 1000

pytestmark = pytest.mark.slow


def _clean_env() -> dict[str, str]:
    """This process's environment without what would make the checkout importable."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PYTHONNOUSERSITE"] = "1"
    return env


def _run(cmd: list[str], cwd: Path) -> str:
    done = subprocess.run(
        cmd, cwd=cwd, env=_clean_env(), capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, f"{cmd} failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    src = tmp_path_factory.mktemp("src")
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.nbi", "*.nbc")
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=ignore)
        else:
            shutil.copy2(ROOT / name, src / name)
    dist = tmp_path_factory.mktemp("dist")
    pip = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q"]
    _run([*pip, "-w", str(dist), str(src)], cwd=src)
    (built,) = dist.glob("omni_gym-*.whl")
    return built


def _tracked(folder: str) -> list[str]:
    """Files of a top-level folder of the checkout (what git tracks there, if git is here)."""
    try:
        out = subprocess.run(
            ["git", "ls-files", folder], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout
        files = [f for f in out.splitlines() if f]
    except (OSError, subprocess.CalledProcessError):
        files = []
    if not files:  # not a git checkout: every file on disk
        files = [str(p.relative_to(ROOT)) for p in (ROOT / folder).rglob("*") if p.is_file()]
    return sorted(files)


def test_wheel_carries_the_packages_configs_and_models(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for package in ("omni_gym", "agents"):
        sources = [str(p.relative_to(ROOT)) for p in (ROOT / package).rglob("*.py")]
        missing = [s for s in sources if s not in names]
        assert sources and not missing, missing
    assert "omni_gym/py.typed" in names
    assert "omni_gym/benchmark/scenarios.yaml" in names
    # configs/ and models/ (the whole trees) as package data of agents, under their own names.
    for folder, shipped in (("configs", "shipped_configs"), ("models", "shipped_models")):
        files = _tracked(folder)
        assert files
        missing = [f for f in files if f"agents/{shipped}/" + f.split("/", 1)[1] not in names]
        assert not missing, missing
    assert not any(n.startswith(("tests/", "configs/", "models/")) for n in names)


@pytest.fixture(scope="module")
def fresh_venv(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    home = tmp_path_factory.mktemp("venv")
    venv.EnvBuilder(with_pip=False).create(home)
    python = home / "bin" / "python"
    pip = [sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps"]
    _run([*pip, "--no-index", str(wheel)], cwd=home)
    # The dependencies: this environment's site-packages, appended to sys.path (not run as
    # a site dir, so its editable-install finder for this checkout is not installed).
    site = Path(
        _run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], home
        ).strip()
    )
    (site / "outer_dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")
    return python


def test_main_job_runs_from_the_installed_wheel_in_an_empty_folder(
    fresh_venv: Path, tmp_path: Path
) -> None:
    work = tmp_path / "empty"
    work.mkdir()
    assert list(work.iterdir()) == []  # nothing here: no configs/, no models/
    where = _run(
        [
            str(fresh_venv),
            "-c",
            "import json, agents, omni_gym; from agents.paths import find_config, resolve_path;"
            "print(json.dumps([agents.__file__, omni_gym.__file__,"
            " str(find_config('configs/leaderboard.yaml')),"
            " str(resolve_path('models/ppo_safe'))]))",
        ],
        cwd=work,
    )
    venv_root = fresh_venv.parents[1]
    print(f"from the empty folder {work}: agents, omni_gym, config, model = {where.strip()}")
    for path in json.loads(where):
        assert Path(path).is_relative_to(venv_root), path
        assert not Path(path).is_relative_to(ROOT), path
    argv = ["-m", "agents.leaderboard", "--scenarios", SCENARIO, "--seeds", str(SEED)]
    out = _run([str(fresh_venv), *argv, "--no-plots", "--no-progress"], cwd=work)
    assert "omni_gym leaderboard" in out
    assert sorted(p.name for p in work.iterdir()) == ["results"]  # all it wrote
    print(f"wrote {sorted(str(p.relative_to(work)) for p in work.rglob('*'))}")
    data = json.loads((work / "results" / "leaderboard.json").read_text())
    assert {e["kind"] for e in data["entries"]} == {"classical", "model"}
    # The same numbers as the committed leaderboard of the checkout, episode for episode.
    committed = json.loads((ROOT / "docs" / "leaderboard.json").read_text())
    for row in data["results"]:
        (ref,) = (
            r
            for r in committed["results"]
            if r["entry"] == row["entry"] and r["scenario"] == row["scenario"]
        )
        (episode,) = (e for e in ref["episodes"] if e["seed"] == SEED)
        assert row["episodes"] == [episode], row["entry"]
