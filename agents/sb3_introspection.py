"""stable-baselines3 seen from a YAML config: algorithm classes and their constructors' arguments.

Hyperparameters are checked against the algorithm's ``__init__`` signature (names, and the
types YAML can express), policy options against the policy class's, and numeric ranges that
stable-baselines3 would accept silently (:data:`HYPERPARAMETER_RANGES`). stable-baselines3 is
imported only when an algorithm class is needed; torch only to build policy options.
"""

from __future__ import annotations

import inspect
import math
import types
import typing
from collections.abc import Mapping
from typing import Any

from agents.config_checks import ConfigError, bad_value, check_known_keys, check_str

#: The supported stable-baselines3 algorithms.
ALGOS = ("PPO", "SAC", "TD3")
#: Algorithm constructor arguments set by the config's own fields, not by ``hyperparameters``.
_MANAGED_ALGO_ARGS = frozenset(
    {
        "self",
        "policy",
        "env",
        "policy_kwargs",
        "tensorboard_log",
        "verbose",
        "seed",
        "device",
        "_init_setup_model",
        "action_noise",
        "rollout_buffer_class",
        "replay_buffer_class",
    }
)
#: Policy constructor arguments that cannot come from YAML.
_MANAGED_POLICY_ARGS = frozenset(
    {
        "self",
        "observation_space",
        "action_space",
        "lr_schedule",
        "features_extractor_class",
        "optimizer_class",
    }
)
#: ``policy_kwargs.activation_fn`` names and the ``torch.nn`` classes they stand for.
ACTIVATION_CLASSES: Mapping[str, str] = {
    "tanh": "Tanh",
    "relu": "ReLU",
    "elu": "ELU",
    "leaky_relu": "LeakyReLU",
}
#: ``policy_kwargs.activation_fn`` names.
ACTIVATIONS = tuple(ACTIVATION_CLASSES)
#: Numeric ranges of hyperparameters that stable-baselines3 accepts silently but that are wrong:
#: key -> (low, high, low inclusive, high inclusive); None: unbounded on that side.
HYPERPARAMETER_RANGES: dict[str, tuple[float | None, float | None, bool, bool]] = {
    "learning_rate": (0.0, None, False, False),
    "gamma": (0.0, 1.0, False, True),
    "gae_lambda": (0.0, 1.0, True, True),
    "clip_range": (0.0, None, False, False),
    "clip_range_vf": (0.0, None, False, False),
    "batch_size": (2, None, True, False),
    "n_steps": (1, None, True, False),
    "n_epochs": (1, None, True, False),
    "buffer_size": (1, None, True, False),
    "learning_starts": (0, None, True, False),
    "tau": (0.0, 1.0, False, True),
    "ent_coef": (0.0, None, True, False),
    "vf_coef": (0.0, None, True, False),
    "max_grad_norm": (0.0, None, False, False),
    "target_kl": (0.0, None, False, False),
    "policy_delay": (1, None, True, False),
    "target_policy_noise": (0.0, None, True, False),
    "target_noise_clip": (0.0, None, True, False),
}


def algo_class(name: str) -> Any:
    """The stable-baselines3 class of an algorithm name (imports stable-baselines3).

    Raises:
        ConfigError: On an unknown name.
    """
    if name not in ALGOS:
        raise ConfigError(f"unknown algo {name!r}; valid algos: {', '.join(ALGOS)}")
    import stable_baselines3

    return getattr(stable_baselines3, name)


def _matches(value: Any, annotation: Any) -> bool:
    """Whether a YAML value fits a constructor annotation (only YAML-expressible types)."""
    if annotation is inspect.Parameter.empty or isinstance(annotation, typing.ForwardRef | str):
        return True
    if annotation is None or annotation is type(None):
        return value is None
    if annotation is bool:
        return isinstance(value, bool)
    if annotation is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if annotation is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if annotation is str:
        return isinstance(value, str)
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        return any(_matches(value, a) for a in args)
    if origin is tuple:
        return (
            isinstance(value, list | tuple)
            and len(value) == len(args)
            and all(_matches(v, a) for v, a in zip(value, args, strict=True))
        )
    if origin is dict:
        return isinstance(value, Mapping)
    if origin is list:
        return isinstance(value, list)
    return False  # callables, classes, torch objects: not from YAML


def _signature(cls: Any, managed: frozenset[str]) -> dict[str, inspect.Parameter]:
    params = inspect.signature(cls.__init__).parameters
    return {
        k: p for k, p in params.items() if k not in managed and p.kind is p.POSITIONAL_OR_KEYWORD
    }


def _type_name(annotation: Any) -> str:
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation).replace("collections.abc.", "").replace("typing.", "")


def check_hyperparameters(algo: str, values: Mapping[str, Any], source: str) -> dict[str, Any]:
    """Validate ``hyperparameters`` against the algorithm's constructor signature.

    Raises:
        ConfigError: Naming an unknown key (with the valid ones) or a value of the wrong type.
    """
    params = _signature(algo_class(algo), _MANAGED_ALGO_ARGS)
    check_known_keys(values, list(params), source, "hyperparameters.")
    out: dict[str, Any] = {}
    for key, value in values.items():
        annotation = params[key].annotation
        if not _matches(value, annotation):
            what = f"must be {_type_name(annotation)}"
            raise bad_value(f"hyperparameters.{key}", source, what, value)
        if annotation is float and isinstance(value, int):
            value = float(value)
        out[key] = tuple(value) if isinstance(value, list) and key == "train_freq" else value
    return out


def _range_text(low: float | None, high: float | None, low_in: bool, high_in: bool) -> str:
    if high is None:
        return f"must be {'>=' if low_in else '>'} {low}"
    return f"must be in {'[' if low_in else '('}{low}, {high}{']' if high_in else ')'}"


def check_hyperparameter_ranges(
    algo: str, values: Mapping[str, Any], n_envs: int, source: str
) -> None:
    """Refuse hyperparameter values out of range that stable-baselines3 would accept silently.

    Checks the numeric ranges of :data:`HYPERPARAMETER_RANGES` (non-numeric values such as
    SAC's ``ent_coef: auto`` are left to the type check), and for PPO that ``batch_size``
    divides the rollout size ``n_steps * n_envs`` (the algorithm's defaults where not given).

    Args:
        algo: ``PPO``, ``SAC`` or ``TD3``.
        values: The type-checked hyperparameters.
        n_envs: Parallel training envs (PPO's rollout holds ``n_steps * n_envs`` steps).
        source: Where they came from, for error messages.

    Raises:
        ConfigError: Naming the key and its valid range.
    """
    for key, value in values.items():
        if key not in HYPERPARAMETER_RANGES:
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue
        low, high, low_in, high_in = HYPERPARAMETER_RANGES[key]
        ok = math.isfinite(value)
        if low is not None:
            ok = ok and (value >= low if low_in else value > low)
        if high is not None:
            ok = ok and (value <= high if high_in else value < high)
        if not ok:
            what = _range_text(low, high, low_in, high_in)
            raise bad_value(f"hyperparameters.{key}", source, what, value)
    if algo == "PPO":
        params = _signature(algo_class(algo), _MANAGED_ALGO_ARGS)
        n_steps = values.get("n_steps", params["n_steps"].default)
        batch_size = values.get("batch_size", params["batch_size"].default)
        rollout = n_steps * n_envs
        if rollout % batch_size:
            raise bad_value(
                "hyperparameters.batch_size",
                source,
                f"must divide the rollout size n_steps * n_envs = {n_steps} * {n_envs} = {rollout}",
                batch_size,
            )


def _default_type(param: inspect.Parameter) -> Any:
    default = param.default
    if default is None or default is inspect.Parameter.empty:
        return inspect.Parameter.empty
    return float if isinstance(default, float) else type(default)


def _check_net_arch(name: str, value: Any, source: str) -> None:
    def layers(v: Any) -> bool:
        return isinstance(v, list) and all(
            isinstance(x, int) and not isinstance(x, bool) and x > 0 for x in v
        )

    if layers(value):
        return
    pi_vf_qf = isinstance(value, Mapping) and value and set(value) <= {"pi", "vf", "qf"}
    if pi_vf_qf and all(layers(v) for v in value.values()):
        return
    what = "must be a list of layer sizes or a mapping of pi/vf/qf lists"
    raise bad_value(name, source, what, value)


def check_policy_kwargs(algo: str, policy: str, values: Mapping[str, Any], source: str) -> None:
    """Validate ``policy_kwargs`` against the policy class's constructor signature.

    Raises:
        ConfigError: Naming an unknown key or a bad ``net_arch`` / ``activation_fn``.
    """
    cls = algo_class(algo)
    aliases = getattr(cls, "policy_aliases", {})
    if policy not in aliases:
        raise bad_value("policy", source, f"must be one of {', '.join(aliases)}", policy)
    params = _signature(aliases[policy], _MANAGED_POLICY_ARGS)
    check_known_keys(values, list(params), source, "policy_kwargs.")
    for key, value in values.items():
        name = f"policy_kwargs.{key}"
        if key == "activation_fn":
            check_str(name, value, source, ACTIVATIONS)
        elif key == "net_arch":
            _check_net_arch(name, value, source)
        elif not _matches(value, _default_type(params[key])):
            raise bad_value(name, source, f"must be like {params[key].default!r}", value)


def sb3_policy_kwargs(policy_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """Checked ``policy_kwargs`` as the policy constructor takes them (imports torch).

    ``activation_fn`` becomes its ``torch.nn`` class (:data:`ACTIVATION_CLASSES`), a
    ``net_arch`` mapping a new dict.
    """
    import torch

    out = dict(policy_kwargs)
    if "activation_fn" in out:
        out["activation_fn"] = getattr(torch.nn, ACTIVATION_CLASSES[out["activation_fn"]])
    if isinstance(out.get("net_arch"), dict):
        out["net_arch"] = dict(out["net_arch"])
    return out


__all__ = [
    "ACTIVATIONS",
    "ACTIVATION_CLASSES",
    "ALGOS",
    "HYPERPARAMETER_RANGES",
    "algo_class",
    "check_hyperparameter_ranges",
    "check_hyperparameters",
    "check_policy_kwargs",
    "sb3_policy_kwargs",
]
