"""Where the programs find their inputs and put their outputs.

A config or model path is looked up, in this order:

1. as given: an absolute path, or a relative one that exists from the working directory;
2. in the shipped files, for a relative path under ``configs/`` or ``models/``: the package
   data of an installed wheel (read through :mod:`importlib.resources`: ``configs/`` is
   installed as ``agents/shipped_configs``, ``models/`` as ``agents/shipped_models``, see
   ``setup.py``), or, when the programs run from a source checkout (an editable install or
   ``PYTHONPATH``), that checkout's own ``configs/`` and ``models/``.

So the default ``configs/...`` and ``models/...`` paths work from any working directory,
installed or not.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

from agents.config_checks import ConfigError

#: The folder above the ``agents`` package: a source checkout's root, or site-packages.
REPO_ROOT = Path(__file__).resolve().parents[1]
#: The repository's top-level folders that a wheel carries as package data, and the folder
#: of the installed ``agents`` package that holds each (the mapping of ``setup.py``).
SHIPPED_FOLDERS = {"configs": "shipped_configs", "models": "shipped_models"}


def is_checkout() -> bool:
    """Whether ``agents`` runs from a source checkout (not from an installed wheel)."""
    return (REPO_ROOT / "pyproject.toml").is_file() and (REPO_ROOT / "omni_gym").is_dir()


def shipped_path(path: str | Path) -> Path | None:
    """Where a relative ``configs/...`` or ``models/...`` path lies in the shipped files.

    Looks in the installed package data first, then (from a checkout) in the checkout.

    Returns:
        The existing file or folder, or None if ``path`` is not under a shipped folder or
        is not shipped.
    """
    parts = Path(path).parts
    if Path(path).is_absolute() or len(parts) < 2 or parts[0] not in SHIPPED_FOLDERS:
        return None
    # files() of a regular package on disk is a pathlib.Path; a zipped install is not
    # supported (the programs hand these paths to code that opens files).
    folder = SHIPPED_FOLDERS[parts[0]]
    installed = importlib.resources.files("agents").joinpath(folder, *parts[1:])
    if isinstance(installed, Path) and installed.exists():
        return installed
    if is_checkout() and (REPO_ROOT / path).exists():
        return REPO_ROOT / path
    return None


def resolve_path(path: str | Path) -> Path:
    """``path`` as given if it exists, else its shipped copy (see the module docstring).

    Returns ``path`` unchanged when it is in neither place, for the caller's message.
    """
    p = Path(path)
    if p.exists() or p.is_absolute():
        return p
    return shipped_path(p) or p


def searched_places(path: str | Path) -> str:
    """The places :func:`resolve_path` looked for a relative ``path``, for error messages."""
    places = [f"the working directory ({Path.cwd()})"]
    parts = Path(path).parts
    if parts and parts[0] in SHIPPED_FOLDERS:
        data = importlib.resources.files("agents").joinpath(SHIPPED_FOLDERS[parts[0]])
        places.append(f"the installed package data ({data})")
        if is_checkout():
            places.append(f"the repository ({REPO_ROOT})")
    return " nor in ".join(places)


def find_config(path: str | Path) -> Path:
    """A config file as given, else its shipped copy (see :func:`resolve_path`).

    Raises:
        ConfigError: If it is in none of the places, naming them.
    """
    p = resolve_path(path)
    if p.is_file():
        return p
    if Path(path).is_absolute():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    raise ConfigError(f"config file {str(path)!r} not found in {searched_places(path)}")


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
    "SHIPPED_FOLDERS",
    "check_output_dir",
    "find_config",
    "is_checkout",
    "resolve_path",
    "searched_places",
    "shipped_path",
]
