"""What the fast path runs: :func:`unsupported_reason` says why a configuration cannot.

Kept apart from :mod:`.fast` (which configures and steps the native callback) so the
rules are in one short place; :func:`.fast.make_simulator` asks here and announces the
reason when it falls back to the clean numpy path.
"""

from __future__ import annotations

import mujoco

from marine_pbc.actuation.allocation import Allocator
from marine_pbc.actuation.faults import FaultAwareAllocator, FaultSet
from marine_pbc.actuation.thrusters import ThrusterModel
from marine_pbc.control.closed_loop import ClosedLoop
from marine_pbc.control.external import ExternalController
from marine_pbc.navigation.noise import MeasurementNoise
from marine_pbc.physics.joints import FreeJoints, PlanarJoints
from marine_pbc.physics.vehicle import Plant
from marine_pbc.sim.mujoco.model import CompiledVehicle
from marine_pbc.sim.native import _native, _tables
from marine_pbc.sim.native._actuation import THRUSTER_CURVES
from marine_pbc.sim.native._controllers import native_controller, supported_names

__all__ = ["SATURATE_MAXM", "unsupported_reason"]

SATURATE_MAXM = 10
"""Most thrusters of a ``saturate`` allocation on the fast path: the C code reads numpy's
pseudo-inverse of every subset of free thrusters from a table of 2^m subsets (m = 10:
1024 × m × n doubles, 0.5 MB, ~0.1 s to build)."""

_INTEGRATORS = {mujoco.mjtIntegrator.mjINT_RK4: True, mujoco.mjtIntegrator.mjINT_EULER: False}


def unsupported_reason(vehicle: CompiledVehicle, hook, disturbance,
                       thrusters: ThrusterModel | None = None, current=None,
                       faults: FaultSet | None = None) -> str | None:
    """Why the fast path cannot run this configuration, or ``None`` if it can."""
    if current is not None and type(current) not in _tables.TABULATED_CURRENTS:
        return (f"current of type {type(current).__name__} (the fast path tabulates "
                "ConstantCurrent and GaussMarkovCurrent)")
    if type(hook) is not ClosedLoop:
        return f"the control hook is {type(hook).__name__}, the fast path runs ClosedLoop only"
    ctrl, alloc, noise = hook.controller, hook.allocator, hook.noise
    if native_controller(ctrl) is None:
        return (f"the controller is {type(ctrl).__name__}, the fast path runs "
                f"{supported_names()}")
    if type(ctrl) is ExternalController:
        if hook.mode != "sampled":
            return ("a Python controller in continuous mode (called at every integrator stage); "
                    "the fast path calls Python once per sample of a sampled loop")
    elif not isinstance(ctrl.plant, Plant) or tuple(ctrl.plant.dofs) != tuple(vehicle.joints.dofs):
        return ("the controller's design model is not a marine_pbc.physics.vehicle.Plant of "
                "the same DOFs")
    if vehicle.joints not in (PlanarJoints, FreeJoints):
        return f"joint set {vehicle.joints.__name__} is not supported"
    if type(alloc) is FaultAwareAllocator:  # one Allocator per fault state
        if alloc.fault_set is not faults:
            return "the fault-aware allocator does not watch the simulated faults"
        alloc = alloc.base
    if faults is not None and (type(faults) is not FaultSet or faults.m != vehicle.m
                               or len(faults.faults) > _native.MAXF):
        return (f"faults {faults!r} are not supported (up to {_native.MAXF} on the "
                "vehicle's thrusters)")
    if type(alloc) is not Allocator:
        return f"allocation {type(alloc).__name__} is not supported (the fast path runs Allocator)"
    if alloc.mode == "saturate" and alloc.limits is not None and alloc.m > SATURATE_MAXM:
        return (f"saturate allocation of {alloc.m} thrusters (the fast path does up to "
                f"{SATURATE_MAXM})")
    if thrusters is not None and (type(thrusters) is not ThrusterModel or thrusters.m != vehicle.m
                                  or type(thrusters.curve) not in THRUSTER_CURVES):
        return f"thruster model {thrusters!r} is not supported"
    if alloc.B_pinv.shape != (vehicle.m, vehicle.n) or vehicle.m > _native.MAXM:
        return f"allocation shape {alloc.B_pinv.shape} does not fit {vehicle.m} thrusters"
    if noise is not None and (type(noise) is not MeasurementNoise or noise.n != vehicle.n):
        return f"measurement noise {type(noise).__name__} is not supported"
    if vehicle.model.opt.integrator not in _INTEGRATORS:
        return "the fast path supports the RK4 and Euler integrators only"
    design = vehicle.plant if type(ctrl) is ExternalController else ctrl.plant
    quad = max(len(vehicle.params.D_quad), len(design.params.D_quad))
    if quad > _native.MAXQ:
        return f"{quad} quadratic damping terms (the fast path holds {_native.MAXQ})"
    try:
        _tables.disturbance_terms(disturbance, vehicle.n)
    except _tables.Unsupported as exc:
        return str(exc)
    return None
