"""Where the programs find their inputs and put their outputs.

Config and model paths given relative to the working directory are also looked up relative to
the repository root, so the default ``configs/...`` paths work from any working directory.
"""

from __future__ import annotations

from pathlib import Path

from agents.config_checks import ConfigError

#: The repository root (``agents/..``): relative model paths are also looked up here.
REPO_ROOT = Path(__file__).resolve().parents[1]


def resolve_path(path: str | Path) -> Path:
    """``path`` as given if it exists, else relative to the repository root."""
    p = Path(path)
    if p.exists() or p.is_absolute():
        return p
    alt = REPO_ROOT / p
    return alt if alt.exists() else p


def find_config(path: str | Path) -> Path:
    """A config file as given, else relative to the repository root (see :func:`resolve_path`).

    So the default ``configs/...`` paths work from any working directory.

    Raises:
        ConfigError: If it is in neither place, naming both.
    """
    p = resolve_path(path)
    if p.is_file():
        return p
    if Path(path).is_absolute():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    raise ConfigError(
        f"config file {str(path)!r} not found in the working directory ({Path.cwd()}) "
        f"nor in the repository ({REPO_ROOT})"
    )


def check_output_dir(path: str | Path, option: str) -> Path:
    """Refuse an output folder that cannot be one, before any work is done.

    Args:
        path: The folder (it need not exist yet).
        option: The command-line option it came from, for the message (``--out``).

    Raises:
        ConfigError: If ``path`` or one of its existing ancestors is not a folder.
    """
    p = Path(path)
    for q in (p, *p.parents):
        if q.exists():
            if not q.is_dir():
                what = "is a file" if q == p else f"is under {q}, which is a file"
                raise ConfigError(f"{option} {str(p)!r} {what}, not a folder")
            break
    return p


__all__ = [
    "REPO_ROOT",
    "check_output_dir",
    "find_config",
    "resolve_path",
]
