"""Registries: the names under which robots, hydrodynamic models and objectives are known.

A :class:`Registry` maps a name (a config's ``[robot] kind``, a model's name, an objective's
name) to what it stands for, in the order of registration, and refuses an unknown name with a
:class:`~vswim._checks.ParameterError` naming the parameter and the names allowed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

from vswim._checks import ParameterError

__all__ = ["Registry"]

T = TypeVar("T")


class Registry(Generic[T]):
    """Named entries of one kind.

    Args:
        parameter: the parameter a name is given as (``"kind"``, ``"hydro"``, ...), named by
            the error for an unknown name.
        what: how the error calls a name (``"robot kind"``).
        name_of: the name an entry is registered under.
    """

    def __init__(self, parameter: str, what: str, name_of: Callable[[T], str]) -> None:
        self.parameter, self.what, self._name_of = parameter, what, name_of
        self._entries: dict[str, T] = {}

    def register(self, entry: T) -> T:
        """Make ``entry`` known by its name (usable as a class decorator); a name is
        registered once."""
        name = self._name_of(entry)
        if name in self._entries:
            raise ValueError(f"{self.what} {name!r} is registered already")
        self._entries[name] = entry
        return entry

    def names(self) -> tuple[str, ...]:
        """The registered names, in the order they were registered."""
        return tuple(self._entries)

    def allowed(self) -> str:
        """The registered names, quoted and comma-separated, for messages."""
        return ", ".join(map(repr, self._entries))

    def get(self, name: str) -> T:
        """The entry registered as ``name``.

        Raises:
            ParameterError: (:attr:`parameter`) no entry of that name.
        """
        if name not in self._entries:
            raise ParameterError(
                self.parameter, f"{self.what} must be one of {self.allowed()}, got {name!r}"
            )
        return self._entries[name]
