"""The ``faults:`` section (thruster faults, :mod:`marine_pbc.actuation.faults`) of a scenario."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from marine_pbc.actuation.faults import KINDS
from marine_pbc.errors import ScenarioError
from marine_pbc.scenario.checks import (
    _check_keys,
    _choice,
    _integer,
    _key,
    _mapping,
    _number,
    _required,
    _window,
)

__all__ = ["FaultConfig", "parse_faults"]


@dataclass(frozen=True)
class FaultConfig:
    """One entry of ``faults:`` (``thruster`` 1-based, as in the CSV ``thrust_K`` columns)."""

    thruster: int
    kind: str
    value: float | None
    start: float
    end: float
    path: str
    """Its key path (``faults[0]``), for the errors found once the vehicle is known."""

    def build(self, m: int):
        """The :class:`~marine_pbc.actuation.faults.Fault` for a vehicle of ``m`` thrusters."""
        from marine_pbc.actuation.faults import Fault
        if self.thruster > m:
            raise ScenarioError(_key(self.path, "thruster"), self.thruster,
                                f"a thruster number from 1 to {m} (the vehicle has {m})")
        return Fault(self.thruster - 1, self.kind, self.value, self.start, self.end)

    def as_dict(self) -> dict:
        return {"thruster": self.thruster, "type": self.kind, "value": self.value,
                "start": self.start, "end": None if self.end == float("inf") else self.end}


def _parse_fault(v: Any, path: str) -> FaultConfig:
    d = _mapping(v, path, "a mapping with thruster, type (lost, stuck, efficiency), value, "
                 "start, end")
    _check_keys(d, path, ("thruster", "type", "value", "start", "end"))
    k = _integer(_required(d, "thruster", path, "a thruster number (1-based)"),
                 _key(path, "thruster"), "a thruster number (1-based, as in thrust_K)")
    if k < 1:
        raise ScenarioError(_key(path, "thruster"), k, "a thruster number >= 1 (1-based)")
    kind = _choice(_required(d, "type", path, "one of " + ", ".join(KINDS)),
                   _key(path, "type"), KINDS)
    value = None
    if kind == "lost":
        if d.get("value") is not None:
            raise ScenarioError(_key(path, "value"), d["value"],
                                "no value for a lost thruster (it gives zero force)")
    elif kind == "stuck":
        if d.get("value") is not None:
            value = _number(d["value"], _key(path, "value"),
                            what="the force it is stuck at [N], or null (its force at the fault)")
    else:
        value = _number(_required(d, "value", path, "the efficiency in [0, 1]"),
                        _key(path, "value"), what="the efficiency, a number in [0, 1]")
        if not 0.0 <= value <= 1.0:
            raise ScenarioError(_key(path, "value"), value, "the efficiency, a number in [0, 1]")
    start, end = _window(d, path)
    return FaultConfig(thruster=k, kind=kind, value=value, start=start, end=end, path=path)


def parse_faults(v: Any) -> tuple[FaultConfig, ...]:
    """The ``faults:`` list (nothing: healthy thrusters)."""
    if v is None:
        return ()
    if not isinstance(v, list):
        raise ScenarioError("faults", v, "a list of thruster faults (or nothing)")
    return tuple(_parse_fault(x, f"faults[{i}]") for i, x in enumerate(v))
