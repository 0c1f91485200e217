"""What the three programs' command lines share: one-line errors, argparse types, torch threads."""

from __future__ import annotations

import argparse

import gymnasium as gym

#: What the programs report as a one-line ``error:`` (exit code 2) instead of a traceback: bad
#: configs and arguments, and what torch, stable-baselines3, gymnasium or the file system refuse.
CLI_ERRORS: tuple[type[BaseException], ...] = (ValueError, RuntimeError, OSError, gym.error.Error)


def cli_error(exc: BaseException) -> int:
    """Print ``exc`` as one ``error: ...`` line on stderr and return the exit code 2."""
    import sys

    text = " ".join(str(exc).split()) or type(exc).__name__
    print(f"error: {text}", file=sys.stderr)
    return 2


def _int_at_least(text: str, minimum: int, too_small: str) -> int:
    """``text`` as an integer >= ``minimum``; ``too_small`` (with ``{value}``) says otherwise."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(too_small.format(value=value))
    return value


def non_negative_int(text: str) -> int:
    """An argparse type: an integer >= 0 (reset seeds)."""
    return _int_at_least(text, 0, "{value} is negative; seeds must be integers >= 0")


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1 (worker processes)."""
    return _int_at_least(text, 1, "{value} must be an integer >= 1")


def set_torch_threads(n: int) -> None:
    """``torch.set_num_threads(n)`` (1 is fastest for small MLPs on this machine)."""
    import torch

    torch.set_num_threads(n)


__all__ = [
    "CLI_ERRORS",
    "cli_error",
    "non_negative_int",
    "positive_int",
    "set_torch_threads",
]
