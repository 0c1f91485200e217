"""Input checks shared by the modules that take vectors from users."""

from __future__ import annotations

import math
from typing import Any, TypeGuard

import numpy as np
from numpy.typing import ArrayLike

from omni_gym.types import FloatArray


def is_integer(value: object) -> TypeGuard[int | np.integer[Any]]:
    """A Python or numpy integer, not a bool."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def is_real_number(value: object) -> bool:
    """A Python or numpy integer or float, not a bool (a real scalar a user may pass)."""
    return is_integer(value) or isinstance(value, float | np.floating)


def all_real(value: object) -> bool:
    """Whether ``value`` is a real number or real array, or nested lists and tuples of them.

    numpy converts a bool, or a string of digits, among numbers without a word
    (``np.asarray((True, 0.0))`` is a float array); this looks at every element.
    """
    if isinstance(value, list | tuple):
        return all(all_real(v) for v in value)
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "iuf"
    return is_real_number(value)


def check_positive(**values: Any) -> None:
    """Check that each keyword's value is a finite positive real number.

    Raises:
        ValueError: Naming the first that is not (``dt_s must be a finite positive number,
            got nan``); booleans are refused.
    """
    for name, value in values.items():
        if not is_real_number(value) or not math.isfinite(value) or value <= 0.0:
            raise ValueError(f"{name} must be a finite positive number, got {value!r}")


def float_array(value: ArrayLike | float | None, what: str) -> FloatArray:
    """``value`` as a float64 array, or ``ValueError`` naming ``what``.

    Real numbers only: booleans, strings, complex numbers and objects are refused, not
    converted (``"8.7"`` or ``True`` is a caller's mistake, not a number).
    """
    if isinstance(value, np.ndarray) and value.dtype.kind == "f":
        return np.asarray(value, dtype=np.float64)
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a rectangular array of numbers") from None
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"{what} must be an array of real numbers, got dtype {raw.dtype}")
    if isinstance(value, list | tuple) and not all_real(value):
        raise ValueError(f"{what} must hold real numbers only (no bools), got {value!r}")
    return raw.astype(np.float64, copy=False)


def finite_vector(value: ArrayLike, size: int, name: str) -> list[float]:
    """``value`` as ``size`` finite Python floats.

    Args:
        value: What the user passed.
        size: The required length.
        name: The argument's name, for the error message.

    Raises:
        ValueError: Naming ``name``, on something that is not ``size`` real numbers (booleans
            and complex numbers are refused) or on NaN/inf.
    """
    if isinstance(value, np.ndarray) and value.dtype.char in "fd":
        arr = value  # float32 or float64: tolist gives the floats of astype(float64)
    else:
        try:
            raw = np.asarray(value)
        except (TypeError, ValueError):  # ragged rows
            raise ValueError(f"{name} must be {size} real numbers, got {value!r}") from None
        # bool, complex, strings, objects: not real numbers (nor a bool among numbers)
        if raw.dtype.kind not in "iuf" or not all_real(value):
            raise ValueError(f"{name} must be {size} real numbers, got {value!r}")
        arr = raw.astype(np.float64, copy=False)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got shape {arr.shape}")
    out: list[float] = arr.tolist()
    if not all(map(math.isfinite, out)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {out}")
    return out
