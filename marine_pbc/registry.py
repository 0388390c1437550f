"""A registry of one pluggable family (controllers, thruster models, references, ...).

Each family keeps one :class:`Registry` next to its numpy implementations
(``marine_pbc.control.registry.CONTROLLERS``, ``marine_pbc.actuation.thrusters.THRUSTER_MODELS``,
...); everything that needs the family's names -- the scenario parser, ``compare``, the
command line, the runner, the fast path's support rule -- reads them there, so a name is
defined once (docs/extending.md).  Standard library only: the command line reads the names
before numpy is imported.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

from marine_pbc.errors import ScenarioError


class Named(Protocol):
    """What a registry entry has: the name used in YAML."""

    @property
    def name(self) -> str: ...


E = TypeVar("E", bound=Named)


@dataclass(frozen=True)
class Implementation:
    """An entry naming its numpy class by ``module:Class`` (imported on :meth:`load`, so a
    registry is cheap to import)."""

    name: str
    """The value used in YAML."""
    implementation: str
    """``module:Class`` of the numpy implementation."""
    summary: str = ""
    """One line: what it is."""

    def load(self) -> Any:
        """The numpy class (imports its module)."""
        module, _, name = self.implementation.partition(":")
        return getattr(importlib.import_module(module), name)


class Registry(Generic[E]):
    """Entries of one family by name, in the order they were added.

    ``key`` is the YAML key path the names are the values of (``controller.type``): an
    unknown name raises :class:`~marine_pbc.errors.ScenarioError` naming it and listing the
    valid choices, in one line.
    """

    def __init__(self, family: str, key: str) -> None:
        self.family = family
        self.key = key
        self._entries: dict[str, E] = {}

    def add(self, entry: E) -> E:
        """Register ``entry`` (its name must be new); returns it."""
        if entry.name in self._entries:
            raise ValueError(f"{self.family} {entry.name!r} is registered twice")
        self._entries[entry.name] = entry
        return entry

    def get(self, name: object, key: str | None = None) -> E:
        """The entry of ``name``; an unknown name (or not a string) raises ScenarioError at
        ``key`` (default: the registry's key path)."""
        if not isinstance(name, str) or name not in self._entries:
            raise ScenarioError(self.key if key is None else key, name,
                                "one of " + ", ".join(self._entries))
        return self._entries[name]

    @property
    def names(self) -> tuple[str, ...]:
        """The names, in registration order."""
        return tuple(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[E]:
        return iter(tuple(self._entries.values()))

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.family!r}: {', '.join(self._entries)})"
