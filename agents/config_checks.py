"""The error type of bad configuration and the field checks every config class uses.

Each check takes the key (dotted for nested keys, ``entries.name``), the value and the source
(a file, ``--set overrides of ...``, ``command-line options``), and raises :class:`ConfigError`
naming all three: ``bad value for 'seed' in configs/agents/ppo_safe.yaml: must be an integer
>= 0, got -1``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from omni_gym.benchmark.scenarios import get_scenario
from omni_gym.envs.config import EnvConfig


class ConfigError(ValueError):
    """A configuration file or override is invalid (the message names the key and source)."""


def check_known_keys(keys: Any, valid: Sequence[str], source: str, prefix: str = "") -> None:
    """Refuse keys not in ``valid``, naming them (with ``prefix``) and the valid ones.

    Raises:
        ConfigError: ``unknown key 'entries.nme' in <source>; valid keys: ...``.
    """
    unknown = [k for k in keys if k not in valid]
    if unknown:
        names = ", ".join(repr(prefix + str(k)) for k in unknown)
        word = "keys" if len(unknown) > 1 else "key"
        raise ConfigError(f"unknown {word} {names} in {source}; valid keys: {', '.join(valid)}")


def bad_value(key: str, source: str, what: str, value: Any) -> ConfigError:
    """The error for a bad value: ``bad value for 'key' in source: what, got value``."""
    return ConfigError(f"bad value for {key!r} in {source}: {what}, got {value!r}")


def check_int(key: str, value: Any, source: str, minimum: int = 0) -> int:
    """An integer (not a bool) of at least ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise bad_value(key, source, f"must be an integer >= {minimum}", value)
    return value


def check_str(key: str, value: Any, source: str, choices: Sequence[str] | None = None) -> str:
    """A string, one of ``choices`` if given."""
    if not isinstance(value, str) or (choices is not None and value not in choices):
        what = "must be a string" if choices is None else f"must be one of {', '.join(choices)}"
        raise bad_value(key, source, what, value)
    return value


def check_bool(key: str, value: Any, source: str) -> bool:
    """``true`` or ``false`` (not 0 / 1)."""
    if not isinstance(value, bool):
        raise bad_value(key, source, "must be true or false", value)
    return value


def check_mapping(key: str, value: Any, source: str) -> dict[str, Any]:
    """A mapping (a missing one, None, is empty), as a new dict."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise bad_value(key, source, "must be a mapping", value)
    return dict(value)


def check_env_kwargs(key: str, value: Any, source: str) -> dict[str, Any]:
    """Env options, checked by :meth:`omni_gym.envs.config.EnvConfig.from_kwargs`."""
    kwargs = check_mapping(key, value, source)
    try:
        EnvConfig.from_kwargs(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"bad value for {key!r} in {source}: {exc}") from None
    return kwargs


def check_scenario_names(key: str, value: Any, source: str) -> tuple[str, ...]:
    """A list of registered scenario names (None: none)."""
    if value is None:
        return ()
    if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
        raise bad_value(key, source, "must be a list of scenario names", value)
    for name in value:
        try:
            get_scenario(name)
        except ValueError as exc:
            raise ConfigError(f"bad value for {key!r} in {source}: {exc}") from None
    return tuple(value)


__all__ = [
    "ConfigError",
    "bad_value",
    "check_bool",
    "check_env_kwargs",
    "check_int",
    "check_known_keys",
    "check_mapping",
    "check_scenario_names",
    "check_str",
]
