"""A scenario as a Gymnasium environment (README "Gymnasium environments").

One ``step`` is one control period of the scenario's sampled loop (``rate_hz``: the
scenario's when it is sampled, else 10 Hz by default); the action is held over it while
the native fast path integrates the vehicle with everything the scenario has (currents,
thruster models, faults, noise).  Spaces, action scaling and reward:
:mod:`marine_pbc.envs.core`.  ``terminated`` when the true position error leaves the
safety radius or the simulation diverges; ``truncated`` at the scenario's duration.
``info`` holds the float64 measured and true state and the reference of the next sample
(keys ``t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot, eta_true, nu_true, thrust``) --
what the expert policies (:mod:`marine_pbc.envs.expert`) use.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from marine_pbc.envs.core import EnvLayout
from marine_pbc.errors import ControllerError, ScenarioError, SimulationDiverged
from marine_pbc.stepping import Observation, Simulation

__all__ = ["DEFAULT_RATE_HZ", "MarinePbcEnv", "load_env_scenario"]

DEFAULT_RATE_HZ = 10.0
"""Control rate of an environment on a continuous scenario [Hz] (a step per 0.1 s)."""

SAFETY_RADIUS_M = 10.0
"""Default safety radius: a true position error beyond it terminates the episode [m]."""


def load_env_scenario(scenario, rate_hz: float | None, overrides=None, duration=None,
                      controller: str | None = None):
    """The scenario (file, bundled name or loaded) with a sampled loop at ``rate_hz``
    (``controller``: another ``controller.type``, as ``marine_pbc.api.load``)."""
    from marine_pbc.api import load
    from marine_pbc.scenario import Scenario

    ov = dict(overrides or {})
    if isinstance(scenario, Scenario):
        sc = scenario
        if ov or duration is not None or controller is not None:
            raise ScenarioError("overrides", ov, "no overrides (or controller) with a loaded "
                                "Scenario: give its file or name")
    else:
        sc = load(scenario, ov, duration=duration, controller=controller)
    if rate_hz is not None or sc.controller.mode != "sampled":
        rate = DEFAULT_RATE_HZ if rate_hz is None else rate_hz
        data_ov = {"controller.mode": "sampled", "controller.rate_hz": float(rate)}
        if isinstance(scenario, Scenario):
            raise ScenarioError("rate_hz", rate_hz, "a sampled Scenario, or a scenario file or "
                                "name (the environment then sets the rate)")
        sc = load(scenario, {**ov, **data_ov}, duration=duration, controller=controller)
    return sc


def thruster_bounds(setup) -> np.ndarray:
    """u_max per thruster: the thrusters' force limits (the smaller side), [N]."""
    limits = setup.hook.allocator.limits
    if limits is None:
        raise ScenarioError("thrusters", "(unlimited)",
                            "thruster limits (thrusters.limits or a thruster model) for "
                            "normalised actions, or the environment's thrust_bound keyword")
    return np.minimum(np.abs(limits[:, 0]), np.abs(limits[:, 1]))


class MarinePbcEnv(gym.Env):
    """A marine_pbc scenario as a Gymnasium environment (module docstring).

    Parameters
    ----------
    scenario : a scenario file, a bundled name (``"paper_circle"``) or a loaded Scenario.
    action : ``"thrusters"`` (default: the policy learns or bypasses the allocation) or
        ``"tau"`` (body-frame force/moment, allocated as the scenario says).
    rate_hz : control rate; None: the scenario's if sampled, else 10 Hz.
    thrust_bound : u_max [N] (scalar or per thruster) for a vehicle without thruster limits.
    tau_bound : τ_max per axis (n,); default Σ_j |B_ij| u_max,j.
    previous_action : append the previous action to the observation.
    safety_radius : position error [m] that terminates.
    initial_noise : randomised initial state, σ of normal draws from the env's generator:
        ``{"position": m, "heading_deg": deg, "velocity": m/s}`` (each optional).
    observe_current : put the current into ``info["current"]``.
    overrides, duration : as ``marine_pbc.api.load``.
    w_att, w_u : reward weights (:mod:`marine_pbc.envs.core`).
    render_mode : None only (recordings: :class:`marine_pbc.envs.record.RecordEpisode`).
    """

    metadata = {"render_modes": [], "render_fps": 10}

    def __init__(self, scenario="paper_circle", *, action: str = "thrusters",
                 rate_hz: float | None = None, thrust_bound=None, tau_bound=None,
                 previous_action: bool = False, safety_radius: float = SAFETY_RADIUS_M,
                 initial_noise: dict | None = None, observe_current: bool = False,
                 overrides=None, duration: float | None = None, w_att: float = 1.0,
                 w_u: float = 0.01, render_mode: str | None = None) -> None:
        if render_mode is not None:
            raise ScenarioError("render_mode", render_mode, "None (record episodes with "
                                "marine_pbc.envs.record.RecordEpisode)")
        if action not in ("thrusters", "tau"):
            raise ScenarioError("action", action, "thrusters or tau")
        self.render_mode = None
        self.scenario = load_env_scenario(scenario, rate_hz, overrides, duration)
        self.load_args = (scenario, rate_hz, overrides, duration)
        self.action_kind = action
        self.safety_radius = float(safety_radius)
        self.initial_noise = dict(initial_noise or {})
        bad = sorted(set(self.initial_noise) - {"position", "heading_deg", "velocity"})
        if bad:
            raise ScenarioError(f"initial_noise.{bad[0]}", self.initial_noise[bad[0]],
                                "one of position, heading_deg, velocity")
        self.sim = Simulation(self.scenario, command=action, fast=True,
                              observe_current=observe_current)
        self.sim.reset()  # builds the loop once: the spaces need the thrusters
        setup = self.sim.setup
        n, m = self.scenario.n, setup.vehicle.m
        if thrust_bound is not None:
            u_max = np.broadcast_to(np.asarray(thrust_bound, dtype=float), (m,)).copy()
        else:
            u_max = thruster_bounds(setup)
        if not (np.all(np.isfinite(u_max)) and np.all(u_max > 0)):
            raise ScenarioError("thrust_bound", u_max.tolist(), "positive finite forces [N]")
        self.u_max = u_max
        B = setup.vehicle.B
        self.B = B
        self.tau_max = (np.abs(B) @ u_max if tau_bound is None
                        else np.broadcast_to(np.asarray(tau_bound, dtype=float), (n,)).copy())
        scale = u_max if action == "thrusters" else self.tau_max
        self.layout = EnvLayout(n, m, action, scale, previous_action=previous_action,
                                w_att=w_att, w_u=w_u)
        k = self.layout.k
        self.action_space = gym.spaces.Box(-1.0, 1.0, (k,), dtype=np.float32)
        hi = self.layout.obs_high
        self.observation_space = gym.spaces.Box(-hi, hi, dtype=np.float32)
        self._prev = None
        self._obs: Observation | None = None

    # -- gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        run_seed = int(self.np_random.integers(2**31 - 1)) if seed is None else int(seed)
        eta = nu = None
        if self.initial_noise:
            init = self.scenario.initial
            eta, nu = init.eta.copy(), init.nu.copy()
            p = 2 if self.scenario.n == 3 else 3
            rng = self.np_random
            eta[:p] += rng.normal(0.0, self.initial_noise.get("position", 0.0), p)
            eta[-1 if self.scenario.n == 3 else 5] += math.radians(
                rng.normal(0.0, self.initial_noise.get("heading_deg", 0.0)))
            nu += rng.normal(0.0, self.initial_noise.get("velocity", 0.0), nu.size)
        self._obs = self.sim.reset(run_seed, eta=eta, nu=nu)
        self._prev = None
        self.episode_seed = run_seed
        return self.layout.observation(self._obs, None), self._info(self._obs)

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (self.layout.k,):
            raise ControllerError(f"action: got shape {a.shape}, expected ({self.layout.k},) "
                                  f"in [-1, 1] ({self.action_kind})")
        if not np.isfinite(a).all():
            raise ControllerError(f"action: got non-finite values {a.tolist()}")
        a = np.clip(a, -1.0, 1.0)
        try:
            obs = self.sim.step(self.layout.command(a))
        except SimulationDiverged as exc:
            info = {**self._info(self._obs), "diverged": str(exc)}
            return (self.layout.observation(self._obs, a), -1e3, True, False, info)
        self._obs, self._prev = obs, a
        reward = self.layout.reward(obs, a, self.sim.period)
        terminated = self.layout.position_error(obs) > self.safety_radius
        truncated = self.sim.done and not terminated
        return (self.layout.observation(obs, a), float(reward), bool(terminated),
                bool(truncated), self._info(obs))

    def set_last(self, obs: Observation, action: np.ndarray) -> None:
        """The vector env stepped this env to ``obs`` with ``action``."""
        self._obs, self._prev = obs, action

    def previous_action(self) -> np.ndarray:
        """The last action (zeros after a reset)."""
        return np.zeros(self.layout.k) if self._prev is None else self._prev

    def _info(self, obs: Observation) -> dict:
        info = {"t": obs.t, "eta": obs.eta, "nu": obs.nu, "eta_ref": obs.eta_ref,
                "eta_ref_dot": obs.eta_ref_dot, "eta_ref_ddot": obs.eta_ref_ddot,
                "eta_true": obs.eta_true, "nu_true": obs.nu_true, "thrust": obs.thrust}
        if obs.current is not None:
            info["current"] = obs.current
        return info

    def finish(self, action=None):
        """The episode's record (a ``marine_pbc.runner.RunResult``): the final row's command
        is ``action`` (None holds the last); the episode is closed."""
        cmd = None if action is None else self.layout.command(np.clip(action, -1.0, 1.0))
        return self.sim.finish(cmd)

    def close(self) -> None:
        self.sim.close()
