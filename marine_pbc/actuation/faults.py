"""Thruster faults and fault-aware allocation (pure numpy, no MuJoCo).

A :class:`Fault` acts on one thruster k (0-based here; the scenario's ``thruster: K`` is
1-based, as in the CSV ``thrust_K`` columns) inside the half-open window
start ≤ t_k < end, tested at the start t_k of the step for every integrator stage of that
step (like the disturbance windows), so faults switch on step boundaries exactly:

- ``lost``:       f_k = 0;
- ``stuck``:      f_k = f_s, with f_s = ``value`` if given, else the force the thruster
  applied at the first call of the last step before the fault (the force it was
  producing when it froze; 0 for a fault from the first step, thrusters at rest);
- ``efficiency``: f_k = value · f_k⁰, value ∈ [0, 1].

f_k⁰ is the force the thruster model (:mod:`marine_pbc.actuation.thrusters`) produces; several
faults on one thruster apply in list order.

Fault-aware allocation (:class:`FaultAwareAllocator`, ``allocation.fault_aware: true``):
from the fault's step on, the allocator re-allocates around the failed thruster with a
modified allocation matrix B_f (and, for ``saturate``, limits):

- ``lost``:       column k of B zeroed (u_k = 0; for saturate its bounds fixed at 0);
- ``stuck``:      column k zeroed and τ ← τ − B_k f_s (its known force subtracted first);
- ``efficiency``: column k of B scaled by value.

The pseudo-inverse of B_f is numpy's (one :class:`~marine_pbc.actuation.allocation.Allocator` per
fault state, built once), so the native fast path reads the same matrices.  With the
remaining columns spanning τ, B_f B_f⁺ τ = τ: τ is reproduced exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marine_pbc.actuation.allocation import Allocator

__all__ = ["Fault", "FaultSet", "FaultAwareAllocator", "KINDS"]

KINDS = ("lost", "stuck", "efficiency")
"""Fault types (the scenario's ``faults[i].type``)."""


@dataclass(frozen=True)
class Fault:
    """One thruster fault: ``thruster`` (0-based), ``kind``, ``value``, window [start, end)."""

    thruster: int
    kind: str
    value: float | None = None
    start: float = 0.0
    end: float = math.inf

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"fault type must be one of {KINDS}, got {self.kind!r}")
        if self.kind == "efficiency" and not (self.value is not None and 0.0 <= self.value <= 1.0):
            raise ValueError(f"efficiency fault value must be in [0, 1], got {self.value!r}")
        if not (math.isfinite(self.start) and self.end > self.start):
            raise ValueError(f"invalid fault window [{self.start}, {self.end})")

    def active(self, t_step: float) -> bool:
        """start ≤ t_k < end."""
        return self.start <= t_step < self.end

    def as_dict(self) -> dict:
        """The fault as the scenario writes it (1-based thruster), for the record meta."""
        return {"thruster": self.thruster + 1, "type": self.kind, "value": self.value,
                "start": self.start, "end": None if self.end == math.inf else self.end}


class FaultSet:
    """The faults of one run and their state (active flags, stuck forces).

    :meth:`begin_step` at the first call of each step (time t_k) updates the state;
    :meth:`apply` turns the thruster model's forces into the applied ones.
    """

    def __init__(self, faults, m: int) -> None:
        self.faults = tuple(faults)
        self.m = int(m)
        for f in self.faults:
            if not 0 <= f.thruster < self.m:
                raise ValueError(f"fault on thruster {f.thruster + 1}, the vehicle has {self.m}")
        self.reset()

    def reset(self) -> None:
        """No fault active, thrusters at rest (the last applied force 0)."""
        self.flags = (False,) * len(self.faults)
        self.held = np.zeros(len(self.faults))  # f_s of each stuck fault (0 for the others)
        self._latched = [False] * len(self.faults)
        self.last = np.zeros(self.m)  # applied force at the last step's first call

    @property
    def latched(self) -> tuple[bool, ...]:
        """Which stuck faults have taken their held force f_s (``held``) already."""
        return tuple(self._latched)

    def restore(self, flags, latched, held, last) -> None:
        """Continue from a fault state (the fast path's): active flags, latched flags, the
        held forces and the last applied force."""
        self.flags = tuple(bool(v) for v in flags)
        self._latched = [bool(v) for v in latched]
        self.held[:] = held
        self.last[:] = last

    def boundaries(self) -> list[float]:
        """The start and end times (finite), where the active flags may change."""
        return sorted({f.start for f in self.faults} |
                      {f.end for f in self.faults if f.end != math.inf})

    def flags_at(self, t_step: float) -> tuple[bool, ...]:
        return tuple(f.active(t_step) for f in self.faults)

    def begin_step(self, t_step: float) -> None:
        """Active flags at t_k; a stuck fault without value latches f_s on its first step."""
        self.flags = self.flags_at(t_step)
        for i, f in enumerate(self.faults):
            if self.flags[i] and f.kind == "stuck" and not self._latched[i]:
                self.held[i] = f.value if f.value is not None else float(self.last[f.thruster])
                self._latched[i] = True

    def apply(self, force, *, first: bool, commit: bool = True) -> np.ndarray:
        """The applied forces (a new (m,) array) from the thruster model's ``force``."""
        out = np.array(force, dtype=float)
        for i, f in enumerate(self.faults):
            if not self.flags[i]:
                continue
            k = f.thruster
            if f.kind == "lost":
                out[k] = 0.0
            elif f.kind == "stuck":
                out[k] = self.held[i]
            else:
                out[k] = f.value * out[k]
        if first and commit:
            self.last[:] = out
        return out


def faulted_allocator(alloc: Allocator, faults, flags) -> Allocator:
    """The allocator that knows the active faults (``flags``): B_f and, if limited, its limits."""
    B = np.array(alloc.B, dtype=float)
    L = None if alloc.limits is None else np.array(alloc.limits, dtype=float)
    removed = np.zeros(alloc.m, dtype=bool)
    for f, on in zip(faults, flags, strict=True):
        if not on:
            continue
        k = f.thruster
        if f.kind == "efficiency":
            B[:, k] = f.value * B[:, k]
        else:
            B[:, k] = 0.0
            removed[k] = True
            if L is not None:
                L[k] = 0.0
    out = Allocator(B, limits=L, mode=alloc.mode)
    # pinv([B_r, 0]) = [B_r⁺; 0]: the SVD leaves ~1e-17 in a removed column's row; make it 0
    P = np.array(out.B_pinv)
    P[removed] = 0.0
    P.setflags(write=False)
    out.B_pinv = P
    return out


class FaultAwareAllocator:
    """Allocation that re-allocates around the active faults of a :class:`FaultSet`.

    One :class:`~marine_pbc.actuation.allocation.Allocator` per fault state (the active flags met at
    the window boundaries), built here; :meth:`allocate` uses the one of the fault set's
    current flags, after τ ← τ − Σ B_k f_s over the active stuck faults (in list order).
    """

    def __init__(self, base: Allocator, faults: FaultSet) -> None:
        self.base = base
        self.fault_set = faults
        none = (False,) * len(faults.faults)
        keys = [none] + [faults.flags_at(t) for t in faults.boundaries()]
        self.states: list[tuple[bool, ...]] = []
        self.allocators: list[Allocator] = []
        for key in keys:
            if key not in self.states:
                self.states.append(key)
                self.allocators.append(base if key == none else
                                       faulted_allocator(base, faults.faults, key))
        self._index = {key: i for i, key in enumerate(self.states)}
        self.n, self.m, self.mode = base.n, base.m, base.mode
        self.B, self.B_pinv, self.limits = base.B, base.B_pinv, base.limits

    def state_index(self) -> int:
        return self._index[self.fault_set.flags]

    def allocate(self, tau) -> tuple[np.ndarray, bool]:
        fs = self.fault_set
        tau = np.asarray(tau, dtype=float)
        for i, f in enumerate(fs.faults):
            if fs.flags[i] and f.kind == "stuck":
                tau = tau - self.base.B[:, f.thruster] * fs.held[i]
        return self.allocators[self.state_index()].allocate(tau)
