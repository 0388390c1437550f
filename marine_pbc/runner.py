"""Build a closed-loop simulation from a :class:`~marine_pbc.scenario.Scenario` and run it.

The one place where scenario configuration is turned into objects: the
compiled vehicle, the IDA-PBC controller, the reference, the allocator, the
disturbances, the ocean current and the measurement noise.  The CLI writes the outputs.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from marine_pbc import __version__
from marine_pbc.actuation.allocation import Allocator
from marine_pbc.actuation.faults import FaultAwareAllocator, FaultSet
from marine_pbc.actuation.thrusters import THRUSTER_MODELS, ThrusterModel
from marine_pbc.control.closed_loop import ClosedLoop, Controller
from marine_pbc.control.external import ExternalController
from marine_pbc.control.ida_pbc import IdaPbcController
from marine_pbc.control.python_entry import check_allowed, user_errors
from marine_pbc.control.registry import CONTROLLERS, controller_states
from marine_pbc.errors import (
    DeadBandError,
    GainError,
    ModelError,
    ScenarioError,
    SingularityError,
    ThrusterError,
)
from marine_pbc.io.recording import VehicleGeometry
from marine_pbc.physics.disturbances import BodyStep, DisturbanceSum
from marine_pbc.physics.vehicle import Plant, scaled
from marine_pbc.record import RunRecord
from marine_pbc.scenario import Scenario
from marine_pbc.sim import CompiledVehicle, Simulator, load_vehicle
from marine_pbc.sim.mujoco.callbacks import mujoco_warnings_collected
from marine_pbc.sim.native.fast import make_simulator

Notify = Callable[[str], None]
"""Receiver of one-line notes and warnings (the CLI prints them on stderr)."""

FAST_STEP_COST = 1.5
"""Cost of a fast-path closed-loop step in bare ``mj_step`` units: README "Performance"
(``scripts/bench.py``, planar paper vehicle: 1.51x), quoted in the clean-path warning."""

CLEAN_STEP_COST = 120.0
"""The same for the clean numpy path (README table: 123x, rounded)."""

CLEAN_SLOWDOWN = 80.0
"""Clean-path stepping time over fast-path stepping time (801 µs / 9.86 µs in the README
table, rounded down: the ratio the warning quotes)."""


@dataclass
class RunResult:
    """What :func:`run_scenario` returns.

    Attributes
    ----------
    record : the filled run record.
    wall_time_s : wall-clock time of set-up plus stepping [s].
    geometry : vehicle drawing data for the recording.
    timings : wall-clock split {"setup": s, "stepping": s}.
    path : which simulator ran: ``"fast"``, or ``"clean (<why the fast path was not used>)"``.
    reason : why the clean path ran, ``None`` for the fast path.
    """

    record: RunRecord
    wall_time_s: float
    geometry: VehicleGeometry
    timings: dict[str, float] = field(default_factory=dict)
    path: str = "fast"
    reason: str | None = None


@dataclass
class Setup:
    """Everything built from a scenario, ready to run."""

    vehicle: CompiledVehicle
    controller: Controller
    hook: ClosedLoop
    disturbance: DisturbanceSum
    simulator: Simulator
    path: str
    reason: str | None = None
    thrusters: ThrusterModel | None = None
    current: object = None
    """The ocean current (:mod:`marine_pbc.physics.currents`), None in still water."""
    faults: object = None
    """The thruster faults (:class:`~marine_pbc.actuation.faults.FaultSet`), None if healthy."""


def thruster_limits(scenario: Scenario) -> tuple[float, float] | None | str:
    """The ``load_vehicle`` thruster-limit argument of a scenario."""
    thr = scenario.thrusters
    if thr.from_model:
        return "model"
    if thr.per_thruster:  # set per actuator after compiling (set_thruster_limits)
        return None
    return None if thr.limits is None else tuple(thr.limits)


def set_thruster_limits(vehicle: CompiledVehicle, limits) -> None:
    """Per-thruster force limits ``[[min, max], ...]`` [N] on the compiled model's thrusters.

    Raises :class:`ScenarioError` (``thrusters.limit``) when the count differs from the model's.
    """
    if len(limits) != vehicle.m:
        raise ScenarioError("thrusters.limit", [list(p) for p in limits],
                            f"one [min, max] for all thrusters or {vehicle.m} pairs "
                            f"({vehicle.path.name} has {vehicle.m} thrusters)")
    ids = vehicle.thruster_ids
    vehicle.model.actuator_ctrllimited[ids] = 1
    vehicle.model.actuator_ctrlrange[ids] = np.array(limits, dtype=float)


def thruster_model(scenario: Scenario, vehicle: CompiledVehicle) -> ThrusterModel | None:
    """The scenario's :class:`ThrusterModel` (``None`` for ideal thrusters with no dead band
    and no rate limit), its force limits those of the compiled model's thrusters."""
    cfg = scenario.thrusters
    if not cfg.needs_model:
        return None
    model, ids = vehicle.model, vehicle.thruster_ids
    limited = model.actuator_ctrllimited[ids].astype(bool)[:, None]
    limits = np.where(limited, model.actuator_ctrlrange[ids], [-np.inf, np.inf])
    curve = THRUSTER_MODELS.get(cfg.model).curve(cfg.curve)
    try:
        return ThrusterModel(vehicle.m, curve, limits, cfg.dead_band, cfg.rate_limit)
    except DeadBandError as exc:
        raise ScenarioError("thrusters.dead_band", cfg.dead_band,
                            f"a dead band below the ends of the thrusters' command ranges "
                            f"({exc})") from None
    except ThrusterError as exc:
        raise ScenarioError("thrusters.limit", "model" if cfg.from_model else
                            (None if cfg.limits is None else list(cfg.limits)),
                            f"limits that leave each thruster a command range ({exc})") from None


def check_stuck_values(scenario: Scenario, force_range: np.ndarray | None) -> None:
    """A ``stuck`` fault's ``value`` within its thruster's force range [N] (``None``: no
    limits); a real thruster cannot hold a force it cannot give."""
    for f in scenario.faults:
        if f.kind != "stuck" or f.value is None or force_range is None:
            continue
        lo, hi = (float(x) for x in force_range[f.thruster - 1])
        if not lo <= f.value <= hi:
            raise ScenarioError(f"{f.path}.value", f.value,
                                f"a force thruster {f.thruster} can give, in "
                                f"[{lo:.6g}, {hi:.6g}] N")


def constant_part(disturbance: DisturbanceSum) -> Callable[[float], np.ndarray]:
    """d̄(t): the body-frame steps active at t, the disturbance's constant part (eq. 49)."""
    steps = DisturbanceSum([t for t in disturbance.terms if isinstance(t, BodyStep)], disturbance.n)
    return functools.partial(steps.wrench, eta=None)


def build(scenario: Scenario, *, fast: bool | None = None,
          notify: Notify | None = None, controller=None,
          command: str = "tau", allow_code: bool = False) -> Setup:
    """Compile the model and build the closed loop of ``scenario`` (no stepping).

    ``fast`` selects the simulator: ``None`` uses the native fast path when it supports
    the configuration, ``False`` forces the clean numpy path, ``True`` requires the fast
    path.  ``notify`` receives one-line notes (:func:`run_scenario`).  ``controller``: a
    user's controller (:class:`marine_pbc.protocols.UserController`) instead of the
    scenario's ``controller.type`` (its mode and rate stay); ``command`` what it returns,
    ``"tau"`` or ``"thrusters"`` (:mod:`marine_pbc.control.external`).
    ``allow_code``: else ``controller.type: python`` is refused (``check_allowed``).
    """
    n = scenario.n
    ctrl_cfg = scenario.controller
    continuous = ctrl_cfg.mode == "continuous"
    user = controller
    try:
        vehicle = load_vehicle(
            scenario.model.path,
            scenario.model.joints,
            thruster_limits=thruster_limits(scenario),
            thruster_time_constant=scenario.thrusters.time_constant,
            n_integrators=(controller_states(ctrl_cfg, n) if continuous and user is None
                           else 0),
            integrator=scenario.simulation.integrator,
            timestep=scenario.simulation.dt,
        )
        if scenario.thrusters.per_thruster:
            set_thruster_limits(vehicle, scenario.thrusters.limits)
        rank = int(np.linalg.matrix_rank(vehicle.B))
        if rank < n:
            raise ModelError(
                f"{vehicle.path}: its thrusters actuate {rank} of the {n} DOF of "
                f"joints: {scenario.model.joints}; the controllers need a fully "
                "actuated vehicle (for 6 DOF use open_frame_uuv_6dof.xml or bluerov2_heavy.xml)"
            )
    except ModelError as exc:
        raise ModelError(f"model.file: {exc}") from exc
    try:
        plant = design_plant(scenario, vehicle)
        if user is None:
            check_allowed(ctrl_cfg, allow_code=allow_code)
            controller = make_controller(ctrl_cfg, plant)
        else:
            controller = ExternalController(user, n, kind=command, m=vehicle.m, plant=plant)
    except ModelError as exc:
        raise ModelError(f"controller.model: {exc}") from exc
    try:
        check_singularity(controller, ctrl_cfg, scenario.initial.eta)
    except SingularityError as exc:
        raise ScenarioError(
            "initial.attitude_deg",
            [round(float(np.degrees(a)), 6) for a in scenario.initial.eta[3:]],
            f"a pitch farther than controller.singularity_margin_deg from ±90° ({exc})",
        ) from exc
    limits = None
    model = vehicle.model
    if np.any(model.actuator_ctrllimited[vehicle.thruster_ids]):
        limits = np.array(model.actuator_ctrlrange[vehicle.thruster_ids])
    thrusters = thruster_model(scenario, vehicle)
    if thrusters is not None and np.any(np.isfinite(thrusters.force_range)):
        limits = thrusters.force_range  # what the thrusters can give, through their curve
    allocator = Allocator(vehicle.B, limits=limits, mode=scenario.allocation.mode)
    check_stuck_values(scenario, limits)
    faults = None
    if scenario.faults:
        faults = FaultSet([f.build(vehicle.m) for f in scenario.faults], vehicle.m)
        if scenario.allocation.fault_aware:
            allocator = FaultAwareAllocator(allocator, faults)
    disturbance = DisturbanceSum.of([d.build() for d in scenario.disturbances], n=n)
    rng = np.random.default_rng(scenario.seed)
    noise = None
    if scenario.noise is not None and not scenario.noise.is_zero:
        noise = scenario.noise.build(rng, n)
    hook = ClosedLoop(
        controller,
        scenario.reference.build(),
        allocator,
        mode=ctrl_cfg.mode,
        dt=scenario.simulation.dt,
        steps_per_sample=ctrl_cfg.sample_steps,
        noise=noise,
        d_bar=constant_part(disturbance),
    )
    current = None
    if scenario.current is not None:  # its own Generator: the noise draws do not change
        current = scenario.current.build(scenario.seed, scenario.simulation.dt)
    simulator, reason = make_simulator(vehicle, hook, disturbance, fast=fast, notify=notify,
                                       thrusters=thrusters, current=current, faults=faults)
    init = scenario.initial
    simulator.reset(init.eta, init.nu, init.zeta)
    path = "fast" if reason is None else f"clean ({reason})"
    return Setup(vehicle, controller, hook, disturbance, simulator, path, reason, thrusters,
                 current, faults)


def make_controller(cfg, plant: Plant) -> Controller:
    """The controller of ``controller.type`` on the design model ``plant`` (its registry
    entry's builder); gain matrices the scenario leaves out take their tuned defaults
    (``ida_pbc_tuned.tuned_gains``, ``PidGains.tuned``, ``BacksteppingGains.tuned``, ...)."""
    entry = CONTROLLERS.get(cfg.type)
    if not entry.tuned:
        return entry.build(cfg, plant)
    try:
        return entry.build(cfg, plant)
    except GainError as exc:  # only together with a tuned default (each given gain is checked)
        raise ScenarioError(f"controller.gains.{exc.matrix}", "(with the tuned defaults)",
                            f"gains valid together with the tuned ones ({exc})") from None


def check_singularity(controller, cfg, eta: np.ndarray) -> None:
    """Raise :class:`SingularityError` if the pose is within ``controller.singularity_margin``
    of θ = ±90° (6 DOF; every controller uses J⁻¹(η)): IDA-PBC's own check, the same
    test and message for the baselines."""
    if isinstance(controller, IdaPbcController):
        controller.check_singularity(eta)
        return
    theta, margin = float(eta[4]) if len(eta) == 6 else 0.0, cfg.singularity_margin
    if abs(math.cos(theta)) < math.sin(margin):
        raise SingularityError(
            f"pitch theta = {theta:.6g} rad ({math.degrees(theta):.3f} deg) is within the "
            f"singularity margin {margin:.6g} rad ({math.degrees(margin):.3f} deg) of +-90 deg, "
            "where the Euler-angle kinematics J(eta) is singular")


def design_plant(scenario: Scenario, vehicle) -> Plant:
    """The model the controller is designed on (``controller.model``; the plant if omitted).

    Raises :class:`ModelError` if the design-model file does not load with the
    scenario's joints.
    """
    cfg = scenario.controller.model
    if cfg is None:
        return vehicle.plant
    params = vehicle.params
    if cfg.path is not None:
        params = load_vehicle(cfg.path, scenario.model.joints, thruster_limits=None).params
    return Plant(scaled(params, **dict(cfg.scale)), vehicle.plant.dofs)


def clean_path_warning(reason: str) -> str:
    """The one-line warning that the clean numpy path runs, with why and the cost."""
    return (f"warning: using the clean numpy path, ~{CLEAN_SLOWDOWN:g}x slower than the fast "
            f"path (~{CLEAN_STEP_COST:g}x a bare mj_step instead of ~{FAST_STEP_COST:g}x): "
            f"{reason}")


def simulator_meta(reason: str | None) -> dict:
    """Which simulator ran, for the record's meta: ``{"simulator": "fast"}`` or
    ``{"simulator": "clean", "simulator_reason": reason}``."""
    return {"simulator": "fast"} if reason is None else {"simulator": "clean",
                                                          "simulator_reason": reason}


@functools.cache
def _tuned_classes() -> frozenset:
    """The controller classes whose gains may be tuned defaults (recorded in the meta)."""
    return frozenset(entry.load() for entry in CONTROLLERS if entry.tuned)


def gains_meta(controller: Controller) -> dict:
    """The gains the controller ran with (its tuned defaults included), for the record's
    meta: ``{"controller_gains": {name: diagonal or matrix, flag: bool}}``; ``{}`` for a
    controller without tuned defaults."""
    gains = getattr(controller, "gains", None)
    if gains is None or type(controller) not in _tuned_classes():
        return {}
    out = {}
    for name, value in vars(gains).items():
        if isinstance(value, np.ndarray):
            diag = np.diag(value)
            full = np.array_equal(value, np.diag(diag))
            out[name] = (diag if full else value).tolist()
        else:
            out[name] = value
    return {"controller_gains": out}


def run_meta(scenario: Scenario) -> dict:
    """Deterministic metadata stored with the record (no wall-clock values)."""
    sim = scenario.simulation
    return {
        "scenario": scenario.name,
        "description": scenario.description,
        "seed": scenario.seed,
        "duration": sim.duration,
        "dt": sim.dt,
        "integrator": sim.integrator,
        "model": scenario.model.file,
        "joints": scenario.model.joints,
        "controller_type": scenario.controller.type,
        "controller_mode": scenario.controller.mode,
        "controller_model": ("plant" if scenario.controller.model is None
                             else scenario.controller.model.describe()),
        **({"faults": [f.as_dict() for f in scenario.faults],
            "fault_aware": scenario.allocation.fault_aware} if scenario.faults else {}),
        "marine_pbc_version": __version__,
    }


def run_scenario(
    scenario: Scenario,
    *,
    progress: Callable[[float], None] | None = None,
    fast: bool | None = None,
    notify: Notify | None = None,
    started: Callable[[], None] | None = None,
    controller=None,
    allow_code: bool = False,
) -> RunResult:
    """Run ``scenario`` headless and return its record and timings.

    ``notify`` receives one-line messages during set-up, before any stepping:
    ``"compiling the fast path once, ~1 s"`` before a compile, ``"warning: ..."``
    for a rebuilt cache or fallback cache directory, and :func:`clean_path_warning`
    when the clean path runs (for any reason).  ``started`` is called once when
    set-up is done, just before stepping (a progress display starts its clock
    there).  The record's meta holds :func:`run_meta` and :func:`simulator_meta`.
    ``controller``: a user's controller instead of the scenario's, ``allow_code``: run a
    ``controller.type: python`` entry (see :func:`build`); ControllerError if either fails.

    Raises
    ------
    ModelError
        The model cannot be loaded.
    SimulationError
        The run failed (callback error, divergence), with the simulation time.
    """
    t0 = time.perf_counter()
    with mujoco_warnings_collected(), user_errors():  # no MuJoCo lines, no MUJOCO_LOG.TXT
        setup = build(scenario, fast=fast, notify=notify, controller=controller,
                      allow_code=allow_code)
        if setup.reason is not None and notify is not None:
            notify(clean_path_warning(setup.reason))
        meta = {**run_meta(scenario), **gains_meta(setup.controller),
                **simulator_meta(setup.reason), **({} if controller is None else {
                    "controller_type": f"python ({setup.controller.name})"})}  # a user's object
        if started is not None:
            started()
        t1 = time.perf_counter()
        record = setup.simulator.run(scenario.simulation.duration, progress=progress, meta=meta)
    t2 = time.perf_counter()
    veh = setup.vehicle
    geometry = VehicleGeometry(
        thruster_positions=veh.thruster_positions,
        thruster_directions=veh.thruster_directions,
        half_extents=veh.half_extents,
    )
    return RunResult(
        record=record.trimmed(),
        wall_time_s=t2 - t0,
        geometry=geometry,
        timings={"setup": t1 - t0, "stepping": t2 - t1},
        path=setup.path,
        reason=setup.reason,
    )
