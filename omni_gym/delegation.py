"""Read-only attributes that an object reads from another it holds.

The envs read their configuration and models from their core, and the single robot reads its
state from its batch of one; :class:`Delegated` writes each such attribute as one line.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar, overload

__all__ = ["Delegated"]

_T = TypeVar("_T")


class Delegated(Generic[_T]):
    """A read-only attribute: the attribute of the same name of ``getattr(obj, via)``.

    Assigning it raises ``AttributeError`` (a data descriptor, so an instance attribute of the
    same name cannot hide the other object's value either).

    Args:
        via: The name of the attribute that holds the other object.
        doc: The attribute's docstring.
        convert: Applied to the other object's value (default: the value as it is).

    Example:
        >>> class Car:
        ...     def __init__(self) -> None:
        ...         self.engine = type("Engine", (), {"power_kw": 90.0})()
        ...     power_kw = Delegated[float]("engine", "The engine's power (kW).")
        >>> Car().power_kw
        90.0
        >>> Car().power_kw = 1.0
        Traceback (most recent call last):
        ...
        AttributeError: power_kw is read-only: it is engine.power_kw, set where that is made
    """

    def __init__(self, via: str, doc: str, convert: Callable[[Any], _T] | None = None) -> None:
        self._via = via
        self._convert = convert
        self.__doc__ = doc
        self._name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self._name = name

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> Delegated[_T]: ...
    @overload
    def __get__(self, obj: object, owner: type | None = None) -> _T: ...
    def __get__(self, obj: object | None, owner: type | None = None) -> Any:
        if obj is None:
            return self
        value = getattr(getattr(obj, self._via), self._name)
        return value if self._convert is None else self._convert(value)

    def __set__(self, obj: object, value: object) -> None:
        raise AttributeError(
            f"{self._name} is read-only: it is {self._via}.{self._name}, set where that is made"
        )
