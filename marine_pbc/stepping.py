"""A step-wise simulation: reset with a seed, give a command per control period, read what
the vehicle would know, and get the same record a run writes (README "Python API").

::

    from marine_pbc.api import load
    from marine_pbc.stepping import Simulation

    sim = Simulation(load("paper_circle"), command="tau")
    obs = sim.reset(seed=1)
    while not sim.done:
        obs = sim.step(my_tau(obs))        # held for one control period
    result = sim.finish()                  # a runner.RunResult: record, geometry, ...

One :meth:`Simulation.step` is one control period of the scenario's ``sampled`` loop
(``controller.rate_hz``); a ``continuous`` scenario is stepped every ``simulation.dt``
(a sample per step).  The command is the body-frame force/moment τ (allocated to the
thrusters as the scenario says) or, with ``command="thrusters"``, the thruster commands
themselves.  Everything else -- hydrodynamics, currents, thruster models, faults, noise,
recording -- is the scenario's, on the native fast path when it supports the scenario (C
integrates the period, Python runs once per step).  The observation's measured state
carries the scenario's measurement noise, drawn when the sample is taken, so a run
stepped with the commands a controller would give is that controller's run, bit for bit.

Any number of simulations may live in one process and be stepped in any order.
"""

from __future__ import annotations

import dataclasses
import math
from contextlib import ExitStack
from dataclasses import dataclass

import numpy as np

from marine_pbc.control.external import COMMAND_KINDS, CommandInput
from marine_pbc.errors import ControllerError, ScenarioError, SimulationError
from marine_pbc.io.recording import VehicleGeometry
from marine_pbc.runner import RunResult, Setup, build, gains_meta, run_meta, simulator_meta
from marine_pbc.scenario import Scenario
from marine_pbc.sim.mujoco.callbacks import mujoco_warnings_collected
from marine_pbc.sim.native.fast import FastSimulator

__all__ = ["Observation", "Simulation"]


@dataclass(frozen=True)
class Observation:
    """What one step shows: the sample the next command is for.

    All arrays are float64 copies, n = 3 (planar) or 6 entries, SI units (m, rad, s).
    """

    t: float
    """Sample time [s]."""
    eta: np.ndarray
    """Measured pose η (true pose plus the scenario's measurement noise)."""
    nu: np.ndarray
    """Measured body velocity ν."""
    eta_ref: np.ndarray
    """Reference pose η*(t)."""
    eta_ref_dot: np.ndarray
    """η̇*(t)."""
    eta_ref_ddot: np.ndarray
    """η̈*(t)."""
    error: np.ndarray
    """Measured tracking error η − η* (angles wrapped to (−π, π])."""
    eta_true: np.ndarray
    """True pose (for analysis and rewards; a controller should use ``eta``)."""
    nu_true: np.ndarray
    """True body velocity."""
    thrust: np.ndarray
    """Thrust the thrusters applied during the last step (m,) [N]; zeros at reset."""
    current: np.ndarray | None
    """NED current v_c^n at the last step (2 planar, 3 entries) [m/s] if the simulation was
    opened with ``observe_current=True`` and there is a current; else None."""


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class Simulation:
    """A scenario stepped one control period at a time (module docstring).

    Parameters
    ----------
    scenario : a loaded :class:`~marine_pbc.scenario.Scenario` (``marine_pbc.api.load``).
    command : ``"tau"`` (default) or ``"thrusters"``: what :meth:`step` is given.
    fast : as ``marine_pbc.api.run``: None (fast path if supported), True, False.
    observe_current : put the current into the observations (a vehicle that knows it).
    notify : receives the one-line set-up notes (compile announcement, clean-path warning).
    """

    def __init__(self, scenario: Scenario, *, command: str = "tau", fast: bool | None = None,
                 observe_current: bool = False, notify=None) -> None:
        if not isinstance(scenario, Scenario):
            raise ScenarioError("scenario", type(scenario).__name__,
                                "a Scenario (marine_pbc.api.load)")
        if command not in COMMAND_KINDS:
            raise ControllerError(f"command: got {command!r}, expected one of "
                                  f"{', '.join(COMMAND_KINDS)}")
        self.scenario = _sampled(scenario)
        self.command_kind = command
        self.fast = fast
        self.observe_current = observe_current
        self.notify = notify
        cfg = self.scenario.controller
        self.steps_per_sample = cfg.sample_steps
        self.dt = self.scenario.simulation.dt
        self.period = self.dt * self.steps_per_sample
        self.n = self.scenario.n
        self.total_steps = int(round(self.scenario.simulation.duration / self.dt))
        self._stack: ExitStack | None = None
        self._setup: Setup | None = None
        self._input: CommandInput | None = None
        self._k = 0
        self._obs: Observation | None = None
        self._result: RunResult | None = None
        self._built: tuple[int, str] | None = None  # (thrusters, simulator path)

    # -- properties -------------------------------------------------------------------------
    @property
    def m(self) -> int:
        """Number of thrusters (after the first :meth:`reset`)."""
        if self._built is None:
            raise SimulationError("Simulation: call reset() first")
        return self._built[0]

    @property
    def simulator_path(self) -> str:
        """``"fast"`` or ``"clean (<why>)"`` (after the first :meth:`reset`)."""
        if self._built is None:
            raise SimulationError("Simulation: call reset() first")
        return self._built[1]

    @property
    def time(self) -> float:
        """Simulated time of the current sample [s]."""
        return self._k * self.dt

    @property
    def done(self) -> bool:
        """Whether the scenario's duration is reached (:meth:`finish` next)."""
        return self._k >= self.total_steps

    @property
    def setup(self) -> Setup:
        """The built loop (vehicle, hook, simulator) of the current episode."""
        return self._need()

    def _need(self) -> Setup:
        if self._setup is None:
            raise SimulationError("Simulation: call reset() first")
        return self._setup

    # -- episode ----------------------------------------------------------------------------
    def reset(self, seed: int | None = None, *, eta: np.ndarray | None = None,
              nu: np.ndarray | None = None) -> Observation:
        """Start an episode: the scenario's initial state (or ``eta``/``nu``), its noise and
        current seeded with ``seed`` (default the scenario's ``seed``); returns the first
        sample's observation.  A previous episode is closed (its record dropped)."""
        self.close()
        sc = self.scenario
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ScenarioError("seed", seed, "a non-negative integer")
            sc = dataclasses.replace(sc, seed=int(seed))
        size = sc.n if self.command_kind == "tau" else None
        stack = ExitStack()
        try:
            stack.enter_context(mujoco_warnings_collected())
            user = CommandInput(size or 1)
            setup = build(sc, fast=self.fast, notify=self.notify, controller=user,
                          command=self.command_kind)
            if size is None:
                user.give(np.zeros(setup.vehicle.m))
            else:
                user.give(np.zeros(sc.n))
            sim = setup.simulator
            if eta is not None or nu is not None:
                init = sc.initial
                sim.reset(init.eta if eta is None else np.asarray(eta, dtype=float),
                          init.nu if nu is None else np.asarray(nu, dtype=float), None)
            meta = {**run_meta(sc), **gains_meta(setup.controller), **simulator_meta(setup.reason),
                    "controller_type": f"python ({self.command_kind} commands, step-wise)"}
            stack.enter_context(sim.session(self.total_steps + 1, meta))
        except BaseException:
            stack.close()
            raise
        self._stack, self._setup, self._input = stack, setup, user
        self._built = (setup.vehicle.m, setup.path)
        self._episode_scenario = sc
        self._k = 0
        self._obs = self._observe()
        return self._obs

    def step(self, command) -> Observation:
        """Hold ``command`` (τ (n,) or thruster commands (m,)) for one control period;
        return the next sample's observation (the final state's once :attr:`done`)."""
        setup = self._need()
        if self.done:
            raise SimulationError(f"Simulation: the episode is over (t = {self.time:g} s, the "
                                  "scenario's duration); call finish() or reset()")
        self._give(command)
        steps = min(self.steps_per_sample, self.total_steps - self._k)
        setup.simulator.advance(steps)
        self._k += steps
        self._obs = self._observe()
        return self._obs

    @staticmethod
    def step_many(sims: list[Simulation], commands) -> list[Observation]:
        """:meth:`step` each simulation with its command; on the fast path, all of them in
        one call into C (the same results as stepping each alone)."""
        if len(sims) != len(commands):
            raise ControllerError(f"step_many: {len(commands)} commands for {len(sims)} "
                                  "simulations")
        for sim, cmd in zip(sims, commands, strict=True):
            sim._need()
            if sim.done:
                raise SimulationError("Simulation: the episode is over; call reset()")
            sim._give(cmd)
        steps = [min(s.steps_per_sample, s.total_steps - s._k) for s in sims]
        simulators = [s.setup.simulator for s in sims]
        if len(set(steps)) == 1 and all(isinstance(x, FastSimulator) for x in simulators):
            FastSimulator.advance_many(simulators, steps[0])
        else:
            for x, n in zip(simulators, steps, strict=True):
                x.advance(n)
        out = []
        for sim, n in zip(sims, steps, strict=True):
            sim._k += n
            sim._obs = sim._observe()
            out.append(sim._obs)
        return out

    def _give(self, command) -> None:
        """Check ``command`` and make it the current sample's."""
        want = self.n if self.command_kind == "tau" else self._need().vehicle.m
        try:
            cmd = np.asarray(command, dtype=float)
        except (TypeError, ValueError):
            raise ControllerError(f"step command: got {type(command).__name__}, expected "
                                  f"{self.command_kind} of shape ({want},)") from None
        if cmd.shape != (want,):
            raise ControllerError(f"step command: got shape {cmd.shape}, expected "
                                  f"{self.command_kind} of shape ({want},)")
        if not np.isfinite(cmd).all():
            raise ControllerError(f"step command: got non-finite values {cmd.tolist()}")
        assert self._input is not None
        self._input.give(cmd.copy())

    def _observe(self) -> Observation:
        setup = self._need()
        sim = setup.simulator
        s = sim.observe_sample()
        rec = sim.record
        k = self._k
        thrust = rec.thrust[k - 1].copy() if k > 0 else np.zeros(setup.vehicle.m)
        current = None
        if self.observe_current and rec.current is not None:
            current = (rec.current[k - 1].copy() if k > 0
                       else np.zeros(rec.current.shape[1]))
        err = s.eta - s.eta_ref
        rot = slice(2, 3) if self.n == 3 else slice(3, 6)
        err[rot] = _wrap(err[rot])
        return Observation(s.t, s.eta, s.nu, s.eta_ref, s.eta_ref_dot, s.eta_ref_ddot, err,
                           s.eta_true, s.nu_true, thrust, current)

    @property
    def observation(self) -> Observation:
        """The last observation (of the current sample)."""
        if self._obs is None:
            raise SimulationError("Simulation: call reset() first")
        return self._obs

    def finish(self, command=None) -> RunResult:
        """Record the final state and close the episode; the record as
        ``marine_pbc.runner.run_scenario`` returns it.

        The final row is a sample too (as in a run): ``command`` is its command (what the
        controller gives at the final observation); None holds the last one.
        """
        setup = self._need()
        if command is not None:
            self._give(command)
        sim = setup.simulator
        record = sim.finish().trimmed()
        veh = setup.vehicle
        geometry = VehicleGeometry(thruster_positions=veh.thruster_positions,
                                   thruster_directions=veh.thruster_directions,
                                   half_extents=veh.half_extents)
        self._result = RunResult(record=record, wall_time_s=math.nan, geometry=geometry,
                                 path=setup.path, reason=setup.reason)
        self.close()
        return self._result

    def close(self) -> None:
        """End the episode without recording (also when the object is dropped)."""
        if self._stack is not None:
            stack, self._stack = self._stack, None
            stack.close()
        self._setup = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001, S110 - nothing to report at interpreter exit
            pass


def _sampled(scenario: Scenario) -> Scenario:
    """The scenario with a sampled loop: as is if sampled, else one sample per step."""
    cfg = scenario.controller
    if cfg.mode == "sampled":
        return scenario
    dt = scenario.simulation.dt
    return dataclasses.replace(scenario, controller=dataclasses.replace(
        cfg, mode="sampled", sample_steps=1, rate_hz=1.0 / dt))
