from pathlib import Path

import pytest

from agents.agent_config import AgentConfig, load_agent_config
from agents.config_checks import ConfigError
from agents.leaderboard_config import LeaderboardConfig, load_leaderboard_config
from agents.rllib_config import RLlibConfig
from agents.sweep_config import load_sweep_config
from agents.yaml_io import apply_overrides, read_yaml


def _agent_files(root: Path) -> list[Path]:
    return sorted((root / "configs" / "agents").glob("*.yaml"))


def test_every_config_in_configs_loads(repo_root: Path) -> None:
    files = _agent_files(repo_root)
    algos = {load_agent_config(f).algo for f in files}
    assert {"PPO", "SAC", "TD3"} <= algos
    board = load_leaderboard_config(repo_root / "configs" / "leaderboard.yaml")
    assert len(board.entries) >= 10
    assert {"classical", "model"} == {e.kind for e in board.entries}
    sweeps = sorted((repo_root / "configs" / "sweeps").glob("*.yaml"))
    assert {f.stem for f in sweeps} >= {"smoke", "reference"}
    for f in sweeps:
        assert load_sweep_config(f).trials
    rllib = sorted((repo_root / "configs" / "rllib").glob("*.yaml"))  # agents.rllib_train's
    for f in rllib:
        RLlibConfig.from_dict(read_yaml(f), str(f))
    for f in sorted((repo_root / "configs").rglob("*.yaml")):
        known = f in files or f in sweeps or f in rllib or f.name == "leaderboard.yaml"
        assert known, f"unvalidated config {f}"


def test_resolved_config_round_trips(repo_root: Path) -> None:
    for f in _agent_files(repo_root):
        cfg = load_agent_config(f)
        assert AgentConfig.from_dict(cfg.as_dict(), "round trip") == cfg


def _write(tmp_path: Path, base: Path, change: dict) -> Path:  # type: ignore[type-arg]
    import yaml

    raw = read_yaml(base)
    for key, value in change.items():
        node = raw
        *parents, last = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[last] = value
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"lerning_rate": 1e-3}, r"unknown key 'lerning_rate' in .*bad\.yaml; valid keys: algo, "),
        ({"hyperparameters.lerning_rate": 1e-3}, r"'hyperparameters\.lerning_rate'.*n_steps"),
        ({"hyperparameters.n_steps": "many"}, r"'hyperparameters\.n_steps'.*must be int"),
        ({"hyperparameters.n_steps": 1.5}, r"'hyperparameters\.n_steps'"),
        ({"hyperparameters.normalize_advantage": 1}, r"normalize_advantage.*bool"),
        ({"env_kwargs.stratgy": "paper"}, r"'env_kwargs'.*unknown option 'stratgy'"),
        ({"env_kwargs.priority": "speed"}, r"'env_kwargs'.*priority"),
        ({"algo": "DQN"}, r"'algo'.*PPO, SAC, TD3"),
        ({"env_id": "CartPole-v1"}, r"'env_id'"),
        ({"total_timesteps": -5}, r"'total_timesteps'.*integer >= 1.*-5"),
        ({"n_envs": 0}, r"'n_envs'"),
        ({"policy_kwargs.net_arch": [64, "x"]}, r"'policy_kwargs\.net_arch'"),
        ({"policy_kwargs.activation_fn": "sigmoid"}, r"'policy_kwargs\.activation_fn'"),
        ({"policy_kwargs.netarch": [64]}, r"unknown key 'policy_kwargs\.netarch'.*net_arch"),
        ({"train_scenarios": ["paper_circel"]}, r"'train_scenarios'.*unknown scenario"),
        ({"action_noise_sigma": 0.1}, r"'action_noise_sigma'.*SAC and TD3"),
        ({"bc_anchor_coef": 10.0}, r"'bc_anchor_coef'.*SAC and TD3 with bc_warmstart_steps"),
        ({"bc_anchor_coef": -1.0}, r"'bc_anchor_coef'.*non-negative"),
        ({"bc_critic_steps": 100}, r"'bc_critic_steps'.*SAC and TD3 with bc_warmstart_steps"),
    ],
)
def test_bad_key_or_value_is_refused_naming_it(
    tmp_path: Path,
    repo_root: Path,
    change: dict,
    message: str,  # type: ignore[type-arg]
) -> None:
    path = _write(tmp_path, repo_root / "configs" / "agents" / "ppo_safe.yaml", change)
    with pytest.raises(ConfigError, match=message):
        load_agent_config(path)


def test_off_policy_hyperparameters_are_checked_against_their_own_signature(
    tmp_path: Path, repo_root: Path
) -> None:
    base = repo_root / "configs" / "agents" / "sac_safe.yaml"
    load_agent_config(_write(tmp_path, base, {"hyperparameters.ent_coef": 0.05}))
    load_agent_config(_write(tmp_path, base, {"hyperparameters.train_freq": [1, "episode"]}))
    with pytest.raises(ConfigError, match=r"'hyperparameters\.n_epochs'"):
        load_agent_config(_write(tmp_path, base, {"hyperparameters.n_epochs": 3}))
    td3 = repo_root / "configs" / "agents" / "td3_safe.yaml"
    with pytest.raises(ConfigError, match=r"'hyperparameters\.ent_coef'"):
        load_agent_config(_write(tmp_path, td3, {"hyperparameters.ent_coef": 0.1}))


def test_overrides_are_validated_and_named(repo_root: Path) -> None:
    base = repo_root / "configs" / "agents" / "ppo_safe.yaml"
    cfg = load_agent_config(base, ["hyperparameters.learning_rate=1e-4", "env_kwargs.k_r=2"])
    assert cfg.hyperparameters["learning_rate"] == 1e-4 and cfg.env_kwargs["k_r"] == 2
    with pytest.raises(ConfigError, match=r"unknown key 'seeed' in --set overrides"):
        load_agent_config(base, ["seeed=3"])
    with pytest.raises(ConfigError, match="key=value"):
        load_agent_config(base, ["seed"])
    with pytest.raises(ConfigError, match="is not a mapping"):
        apply_overrides({"seed": 1}, ["seed.x=2"])


def test_missing_or_invalid_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="does not exist"):
        load_agent_config(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("algo: [PPO\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_agent_config(bad)
    bad.write_text("- PPO\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_agent_config(bad)


ENTRY = {"name": "a", "kind": "classical", "strategy": "paper", "priority": "position"}


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        ({"entries": [ENTRY], "scenarois": []}, r"unknown key 'scenarois'.*valid keys: entries"),
        ({"entries": [{**ENTRY, "stratgy": "paper"}]}, r"unknown key 'entries\.stratgy'"),
        ({"entries": [{**ENTRY, "strategy": "best"}]}, r"'entries\.strategy'.*clip"),
        ({"entries": [ENTRY, ENTRY]}, r"unique"),
        ({"entries": []}, r"'entries'"),
        ({"entries": [{"name": "a", "kind": "classical"}]}, r"needs strategy and priority"),
        ({"entries": [{"name": "m", "kind": "model"}]}, r"needs 'model'"),
        ({"entries": [ENTRY], "scenarios": ["nope"]}, r"'scenarios'.*unknown scenario"),
        ({"entries": [ENTRY], "seeds": [1, -1]}, r"'seeds'"),
        ({"entries": [ENTRY], "fig2": {"entries": ["b"]}}, r"'fig2\.entries'"),
        ({"entries": [ENTRY], "fig2": {"scenaro": "x"}}, r"unknown key 'fig2\.scenaro'"),
    ],
)
def test_bad_leaderboard_config_is_refused_naming_the_key(
    raw: dict,
    message: str,  # type: ignore[type-arg]
) -> None:
    with pytest.raises(ConfigError, match=message):
        LeaderboardConfig.from_dict(raw, "board.yaml")


def test_leaderboard_defaults() -> None:
    cfg = LeaderboardConfig.from_dict({"entries": [ENTRY]}, "x")
    assert cfg.fig2.entries == ("a",) and cfg.seeds is None and cfg.scenarios
