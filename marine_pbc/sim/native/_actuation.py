"""The C ``mpbc_act`` (``_thrusters.c``) of an allocator and a thruster model.

Copies the :class:`~marine_pbc.actuation.allocation.Allocator`'s constants (B, B⁺, the limits, the
null-space basis N, the tolerances) and numpy's pseudo-inverse of every subset of free
thrusters (``saturate`` mode), and the :class:`~marine_pbc.actuation.thrusters.ThrusterModel`'s
curve, ranges, dead band and rate limit into the structure the native callback reads;
the thruster faults (:mod:`marine_pbc.actuation.faults`) and the Allocator of every fault state.
"""

from __future__ import annotations

import ctypes

import numpy as np

from marine_pbc.actuation.allocation import KKT_RTOL, Allocator
from marine_pbc.actuation.faults import FaultAwareAllocator, FaultSet
from marine_pbc.actuation.thrusters import T200, TableCurve, ThrusterModel
from marine_pbc.sim.native import _native


def _fill(arr, values) -> None:
    flat = np.ascontiguousarray(values, dtype=float).ravel()
    arr[: flat.size] = flat.tolist()


def _ptr(a: np.ndarray):
    assert a.dtype == np.float64 and a.flags.c_contiguous
    return a.ctypes.data_as(_native._D)


THRUSTER_CURVES = {type(None): _native.ThrusterModelId.IDEAL,
                   type(T200): _native.ThrusterModelId.T200,
                   TableCurve: _native.ThrusterModelId.TABLE}
"""The thruster curves the C code runs (the classes of ``THRUSTER_MODELS``' curves) and their
``mpbc_act.model`` (``MPBC_THRUSTER_LIST``); a table's points are copied by :func:`make_act`."""


def make_act(alloc: Allocator, th: ThrusterModel | None, n: int, m: int):
    """The C ``mpbc_act`` of an allocator and a thruster model, and the array it points to.

    Keep the returned array alive as long as the structure is used (the C code reads numpy's
    pseudo-inverse of every free subset from it).
    """
    a = _native.Act()
    _fill(a.B_pinv, alloc.B_pinv)
    a.saturate = int(alloc.mode == "saturate" and alloc.limits is not None)
    a.commit = 1
    tab = np.zeros((1, m, n))
    # B, the box and the tolerances: the feasibility test (PID anti-windup) in every mode
    _fill(a.B, alloc.B)
    k = alloc.constants()
    a.lo[:m] = [float(v) for v in k["lo"]]
    a.hi[:m] = [float(v) for v in k["hi"]]
    a.norm_B, a.bound_tol, a.bound_tol2 = k["norm_B"], k["bound_tol"], k["bound_tol2"]
    if a.saturate:
        a.fixed[:m] = [int(v) for v in k["fixed"]]
        a.null_row[:m] = [int(v) for v in k["null_rows"]]
        a.k_null = k["N"].shape[1]
        _fill(a.N, k["N"])
        a.kkt_rtol = KKT_RTOL
        # numpy's own pseudo-inverse of every free subset (the mask's bits, in column order)
        tab = np.zeros((1 << m, m, n))
        for mask in range(1, 1 << m):
            free = np.array([(mask >> j) & 1 for j in range(m)], dtype=bool)
            P = alloc.pinv_of(free)
            tab[mask, : P.shape[0]] = P
    a.pinv_tab = _ptr(tab)
    if th is None:
        return a, tab
    curve = th.curve
    a.model = THRUSTER_CURVES[type(curve)]
    if type(curve) is TableCurve:
        a.n_pts = len(curve.c)
        a.tab_c[: a.n_pts] = curve.c
        a.tab_f[: a.n_pts] = curve.f
    a.cmd_lo[:m] = [float(v) for v in th.command_range[:, 0]]
    a.cmd_hi[:m] = [float(v) for v in th.command_range[:, 1]]
    a.frc_lo[:m] = [float(v) for v in th.force_range[:, 0]]
    a.frc_hi[:m] = [float(v) for v in th.force_range[:, 1]]
    a.dead_band = th.dead_band
    a.has_rate = int(th.rate_limit is not None)
    a.rate_limit = th.rate_limit if th.rate_limit is not None else 0.0
    _fill(a.rate_state, th.state)
    return a, tab


_KIND = {"lost": _native.FaultKind.LOST, "stuck": _native.FaultKind.STUCK,
         "efficiency": _native.FaultKind.EFFICIENCY}
"""YAML fault type -> ``mpbc_faults.kind``."""


def make_faults(act, faults: FaultSet, aware: FaultAwareAllocator | None, n: int, m: int):
    """Attach the C ``mpbc_faults`` of ``faults`` to ``act``; return what must stay alive.

    ``aware``: the fault-aware allocator whose per-state Allocators are copied (each with
    :func:`make_act`), or ``None`` (the allocator does not know of the faults).
    """
    F = _native.Faults()
    F.n_f = len(faults.faults)
    for i, f in enumerate(faults.faults):
        F.thr[i], F.kind[i] = f.thruster, _KIND[f.kind]
        F.has_value[i] = int(f.value is not None)
        F.value[i] = 0.0 if f.value is None else float(f.value)
        F.start[i], F.end[i] = float(f.start), float(f.end)
    keep: list = [F]
    if aware is not None:
        F.aware = 1  # act is aware.base's: its B gives τ − B_k f_s
        F.n_states = len(aware.states)
        arr = (_native.Act * F.n_states)()
        for s, (key, alloc) in enumerate(zip(aware.states, aware.allocators, strict=True)):
            F.state_mask[s] = sum(1 << i for i, on in enumerate(key) if on)
            a, tab = make_act(alloc, None, n, m)
            arr[s] = a
            keep.append(tab)
        F.alloc = ctypes.addressof(arr)
        keep.append(arr)
    act.faults = ctypes.addressof(F)
    return keep


def faults_to_c(F, faults: FaultSet) -> None:
    """Copy the Python fault state (flags, stuck forces, last applied force) into C."""
    for i in range(len(faults.faults)):
        F.flags[i] = int(faults.flags[i])
        F.latched[i] = int(faults.latched[i])
        F.held[i] = float(faults.held[i])
    F.last[: faults.m] = [float(v) for v in faults.last]


def faults_from_c(F, faults: FaultSet) -> None:
    """Copy the C fault state back (the clean simulator continues from it)."""
    nf = len(faults.faults)
    faults.restore(F.flags[:nf], F.latched[:nf], F.held[:nf], F.last[: faults.m])
