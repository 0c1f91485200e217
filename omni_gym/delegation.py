"""Read-only attributes that an object reads from its own state or from another it holds.

:class:`ReadOut` and :class:`Delegated` are one line each (``docs/architecture.md`` says who uses
them); as data descriptors, assigning one raises ``AttributeError`` and an instance attribute of
the same name cannot hide the value.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar, overload

__all__ = ["Delegated", "ReadOut"]

_T = TypeVar("_T")


class ReadOut(Generic[_T]):
    """A read-only attribute: a function of another attribute of the same object.

    Args:
        source: The name of the attribute it reads (usually the object's own state).
        doc: The attribute's docstring.
        read: Applied to that attribute's value (default: ``value.copy()``, so that the caller
            owns what it gets and cannot write the state through it).

    Example:
        >>> import numpy as np
        >>> class Robot:
        ...     def __init__(self) -> None:
        ...         self._pose = np.zeros(3)
        ...     pose = ReadOut[np.ndarray]("_pose", "The pose (a copy).")
        >>> robot = Robot()
        >>> robot.pose[0] = 5.0
        >>> float(robot.pose[0])
        0.0
        >>> robot.pose = np.ones(3)
        Traceback (most recent call last):
        ...
        AttributeError: pose is read-only
    """

    def __init__(self, source: str, doc: str, read: Callable[[Any], _T] | None = None) -> None:
        self._source = source
        self._read = read
        self.__doc__ = doc
        self._name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self._name = name

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> ReadOut[_T]: ...
    @overload
    def __get__(self, obj: object, owner: type | None = None) -> _T: ...
    def __get__(self, obj: object | None, owner: type | None = None) -> Any:
        if obj is None:
            return self
        return self._value(getattr(obj, self._source))

    def __set__(self, obj: object, value: object) -> None:
        raise AttributeError(f"{self._name} is read-only{self._origin()}")

    def _value(self, held: Any) -> Any:
        """The attribute's value from the source attribute's."""
        return held.copy() if self._read is None else self._read(held)

    def _origin(self) -> str:
        """Where the value comes from, for the message of an assignment."""
        return ""


class Delegated(ReadOut[_T]):
    """A read-only attribute: the attribute of the same name of ``getattr(obj, source)``.

    Args:
        source: The name of the attribute that holds the other object.
        doc: The attribute's docstring.
        read: Applied to the other object's value (default: the value as it is).
    """

    def _value(self, held: Any) -> Any:
        value = getattr(held, self._name)
        return value if self._read is None else self._read(value)

    def _origin(self) -> str:
        return f": it is {self._source}.{self._name}, set where that is made"
