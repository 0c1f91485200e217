"""YAML in and out: safe loading (``1e-4`` is a float), plain-data dumping, ``--set`` overrides."""

from __future__ import annotations

import argparse
import copy
import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from agents.config_checks import ConfigError


class _Loader(yaml.SafeLoader):  # type: ignore[misc,unused-ignore]
    """PyYAML's safe loader, also reading ``1e-4`` as a float (YAML 1.2, unlike PyYAML's 1.1)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def load_yaml_text(text: str) -> Any:
    """Parse YAML text (safe; ``1e-4`` is a float)."""
    return yaml.load(text, Loader=_Loader)


def read_json(path: str | Path, *, missing_ok: bool = False) -> Any:
    """Read one JSON results file.

    Args:
        path: The file.
        missing_ok: Return None for a file that does not exist (yet), such as a trial's result
            before the trial has finished.

    Raises:
        ConfigError: If it is missing (unless ``missing_ok``) or not JSON, naming it.
    """
    p = Path(path)
    if not p.is_file():
        if missing_ok:
            return None
        raise ConfigError(f"results file {str(p)!r} does not exist")
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ConfigError(f"results file {str(p)!r} is not JSON: {exc}") from None


def read_yaml(path: str | Path) -> Any:
    """Read one YAML file.

    Raises:
        ConfigError: If the file is missing or not valid YAML.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file {str(p)!r} does not exist")
    try:
        return load_yaml_text(p.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p} is not valid YAML: {exc}") from None


def plain_data(value: Any) -> Any:
    """``value`` with mappings as dicts (string keys) and tuples as lists, for YAML."""
    if isinstance(value, Mapping):
        return {str(k): plain_data(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [plain_data(v) for v in value]
    return value


def dump_yaml(data: Any, path: str | Path) -> None:
    """Write plain data as YAML (keys in insertion order)."""
    Path(path).write_text(yaml.safe_dump(plain_data(data), sort_keys=False), encoding="utf-8")


def parse_override(text: str) -> tuple[list[str], Any]:
    """Parse a ``--set`` override ``key.sub=value`` (the value is parsed as YAML).

    Raises:
        ConfigError: Without ``=`` or with an empty key.
    """
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"override {text!r} must look like key=value (e.g. seed=3)")
    try:
        parsed = load_yaml_text(value)
    except yaml.YAMLError:
        parsed = value
    return [k.strip() for k in key.split(".")], parsed


def add_overrides_argument(
    parser: argparse.ArgumentParser,
    help_text: str,
    *,
    dest: str = "overrides",
    metavar: str = "KEY=VALUE",
) -> None:
    """Add the repeatable ``--set`` option (a list of overrides in ``dest``) to ``parser``."""
    parser.add_argument(
        "--set", dest=dest, action="append", default=[], metavar=metavar, help=help_text
    )


def config_parser(
    prog: str, description: str, config_help: str, set_help: str
) -> argparse.ArgumentParser:
    """A parser whose first argument is a YAML config, with the ``--set`` overrides of it."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("config", help=config_help)
    add_overrides_argument(parser, set_help)
    return parser


def apply_overrides(raw: Mapping[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """A copy of ``raw`` with each ``key.sub=value`` override set.

    Raises:
        ConfigError: On a malformed override or one that descends into a non-mapping.
    """
    out = copy.deepcopy(dict(raw))
    for text in overrides:
        path, value = parse_override(text)
        node: dict[str, Any] = out
        for part in path[:-1]:
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            if not isinstance(child, dict):
                raise ConfigError(f"override {text!r}: {part!r} is not a mapping")
            node = child
        node[path[-1]] = value
    return out


__all__ = [
    "add_overrides_argument",
    "apply_overrides",
    "config_parser",
    "dump_yaml",
    "load_yaml_text",
    "parse_override",
    "plain_data",
    "read_yaml",
]
