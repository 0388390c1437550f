"""Build a closed-loop simulation from a :class:`~marine_pbc.scenario.Scenario` and run it.

The one place where scenario configuration is turned into objects: the
compiled vehicle, the IDA-PBC controller, the reference, the allocator, the
disturbances, the ocean current and the measurement noise.  The CLI writes the outputs.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from marine_pbc import __version__
from marine_pbc.adapter import CompiledVehicle, Simulator, load_vehicle
from marine_pbc.adapter.fast import make_simulator
from marine_pbc.adapter.simulator import mujoco_warnings_collected
from marine_pbc.allocation import Allocator
from marine_pbc.closed_loop import ClosedLoop
from marine_pbc.controller import IdaPbcController
from marine_pbc.disturbances import BodyStep, DisturbanceSum
from marine_pbc.errors import ModelError, ScenarioError, SingularityError
from marine_pbc.record import RunRecord
from marine_pbc.recording import VehicleGeometry
from marine_pbc.scenario import Scenario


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
    """

    record: RunRecord
    wall_time_s: float
    geometry: VehicleGeometry
    timings: dict[str, float] = field(default_factory=dict)
    path: str = "fast"


@dataclass
class Setup:
    """Everything built from a scenario, ready to run."""

    vehicle: CompiledVehicle
    controller: IdaPbcController
    hook: ClosedLoop
    disturbance: DisturbanceSum
    simulator: Simulator
    path: str
    current: object = None
    """The ocean current (:mod:`marine_pbc.currents`), None in still water."""


def thruster_limits(scenario: Scenario) -> tuple[float, float] | None | str:
    """The ``load_vehicle`` thruster-limit argument of a scenario."""
    thr = scenario.thrusters
    if thr.from_model:
        return "model"
    return None if thr.limits is None else tuple(thr.limits)


def constant_part(disturbance: DisturbanceSum) -> Callable[[float], np.ndarray]:
    """d̄(t): the body-frame steps active at t, the disturbance's constant part (eq. 49)."""
    steps = DisturbanceSum([t for t in disturbance.terms if isinstance(t, BodyStep)], disturbance.n)
    return functools.partial(steps.wrench, eta=None)


def build(scenario: Scenario, *, fast: bool | None = None) -> Setup:
    """Compile the model and build the closed loop of ``scenario`` (no stepping).

    ``fast`` selects the simulator: ``None`` uses the native fast path when it
    supports the configuration, ``False`` forces the clean numpy path, ``True``
    requires the fast path.
    """
    n = scenario.n
    ctrl_cfg = scenario.controller
    continuous = ctrl_cfg.mode == "continuous"
    try:
        vehicle = load_vehicle(
            scenario.model.path,
            scenario.model.joints,
            thruster_limits=thruster_limits(scenario),
            thruster_time_constant=scenario.thrusters.time_constant,
            n_integrators=n if continuous else 0,
            integrator=scenario.simulation.integrator,
            timestep=scenario.simulation.dt,
        )
        rank = int(np.linalg.matrix_rank(vehicle.B))
        if rank < n:
            raise ModelError(
                f"{vehicle.path}: its thrusters actuate {rank} of the {n} DOF of "
                f"joints: {scenario.model.joints}; the IDA-PBC controller needs a fully "
                "actuated vehicle (for 6 DOF use open_frame_uuv_6dof.xml)"
            )
        controller = IdaPbcController(
            vehicle.plant, ctrl_cfg.gains(), singularity_margin=ctrl_cfg.singularity_margin
        )
    except ModelError as exc:
        raise ModelError(f"model.file: {exc}") from exc
    try:
        controller.check_singularity(scenario.initial.eta)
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
    allocator = Allocator(vehicle.B, limits=limits, mode=scenario.allocation.mode)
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
    simulator, path = _simulator(vehicle, hook, disturbance, fast, current)
    init = scenario.initial
    simulator.reset(init.eta, init.nu, init.zeta)
    return Setup(vehicle, controller, hook, disturbance, simulator, path, current)


def _simulator(vehicle, hook, disturbance, fast, current=None):
    sim, reason = make_simulator(vehicle, hook, disturbance, fast=fast, current=current)
    return sim, "fast" if reason is None else f"clean ({reason})"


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
        "controller_mode": scenario.controller.mode,
        "marine_pbc_version": __version__,
    }


def run_scenario(
    scenario: Scenario,
    *,
    progress: Callable[[float], None] | None = None,
    fast: bool | None = None,
) -> RunResult:
    """Run ``scenario`` headless and return its record and timings.

    Raises
    ------
    ModelError
        The model cannot be loaded.
    SimulationError
        The run failed (callback error, divergence), with the simulation time.
    """
    t0 = time.perf_counter()
    with mujoco_warnings_collected():  # no MuJoCo lines on stderr, no MUJOCO_LOG.TXT
        setup = build(scenario, fast=fast)
        t1 = time.perf_counter()
        record = setup.simulator.run(
            scenario.simulation.duration, progress=progress, meta=run_meta(scenario)
        )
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
    )
