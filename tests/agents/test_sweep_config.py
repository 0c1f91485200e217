from pathlib import Path
from typing import Any

import pytest

from agents.agent_config import load_agent_config
from agents.config_checks import ConfigError
from agents.sweep_config import TrialSpec, load_sweep_config, parse_sweep_config
from agents.yaml_io import read_yaml


def _smoke(repo_root: Path) -> dict[str, Any]:
    return dict(read_yaml(repo_root / "configs" / "sweeps" / "smoke.yaml"))


def test_smoke_expands_to_2_learning_rates_x_2_seeds_with_resolved_configs(
    repo_root: Path,
) -> None:
    cfg = load_sweep_config(repo_root / "configs" / "sweeps" / "smoke.yaml")
    assert [t.name for t in cfg.trials] == [
        "ppo_safe-learning_rate=0.0003-seed0",
        "ppo_safe-learning_rate=0.0003-seed1",
        "ppo_safe-learning_rate=0.001-seed0",
        "ppo_safe-learning_rate=0.001-seed1",
    ]
    assert cfg.points() == ["ppo_safe-learning_rate=0.0003", "ppo_safe-learning_rate=0.001"]
    last = cfg.trials[-1]
    agent = last.agent_config()
    # the same config as agents.train with the same --set overrides
    assert agent == load_agent_config(
        repo_root / "configs" / "agents" / "ppo_safe.yaml", last.overrides
    )
    assert agent.seed == 1 and agent.total_timesteps == 4096 and agent.n_envs == 8
    assert agent.hyperparameters["learning_rate"] == 1e-3 and agent.bc_warmstart_steps == 0
    assert TrialSpec.from_dict(last.as_dict()) == last


def test_reference_sweep_is_3_algorithms_x_2_envs_x_3_seeds_from_scratch(repo_root: Path) -> None:
    cfg = load_sweep_config(repo_root / "configs" / "sweeps" / "reference.yaml")
    assert len(cfg.trials) == 18
    agents = [t.agent_config() for t in cfg.trials]
    assert {(a.algo, a.env_id) for a in agents} == {
        (algo, env)
        for algo in ("PPO", "SAC", "TD3")
        for env in ("OmniTrack-v0", "OmniTrackSafe-v0")
    }
    assert {a.seed for a in agents} == {0, 1, 2}
    assert all(a.bc_warmstart_steps == 0 for a in agents)  # no warm start


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"seedz": [0]}, r"unknown key 'seedz' in test; valid keys: name, "),
        ({"grid": {"seed": [1, 2]}}, r"'grid'.*may not set seed \(the sweep sets it\)"),
        ({"set": ["total_timesteps=5"]}, r"'set'.*may not set total_timesteps"),
        (
            {"grid": {"hyperparameters.learning_rate": []}},
            r"'grid\.hyperparameters\.learning_rate'.*non-empty",
        ),
        ({"seeds": [0, 0]}, r"'seeds'.*repeats a seed"),
        ({"configs": []}, r"'configs'.*non-empty list"),
        (
            {"evaluation": {"scenarios": ["paper_circel"]}},
            r"'evaluation\.scenarios'.*unknown scenario",
        ),
        ({"grid": {"hyperparameters.n_stepz": [8]}}, r"trial ppo_safe-n_stepz=8-seed0: .*n_stepz"),
        ({"name": "a/b"}, r"'name'.*must be a file name"),
    ],
)
def test_a_bad_sweep_config_is_refused_naming_the_key_or_trial(
    repo_root: Path, change: dict[str, Any], message: str
) -> None:
    raw = {**_smoke(repo_root), **change}
    with pytest.raises(ConfigError, match=message):
        parse_sweep_config(raw, "test")
