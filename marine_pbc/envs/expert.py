"""The built-in controllers as expert policies of the environments.

``ExpertPolicy(env)`` runs the scenario's controller (or another ``controller.type``, with
its tuned gains) as the scenario's sampled loop would:
:class:`~marine_pbc.control.external.SampledLaw` on the float64 measured state of
``info`` (the float32 observation is for learning; an expert computed on it would not
reproduce the scenario's run to round-off), turned into the environment's action
(τ / τ_max, or the allocation's u / u_max), clipped to [−1, 1].  Use it for imitation,
residual RL (``action = expert(obs, info) + policy(obs)``) and as the baseline row of a
learning curve.
"""

from __future__ import annotations

import numpy as np

from marine_pbc.control.external import SampledLaw
from marine_pbc.runner import build

__all__ = ["ExpertPolicy"]


class ExpertPolicy:
    """``policy(obs, info) -> action`` of a built-in controller (module docstring).

    Parameters
    ----------
    env : a :class:`marine_pbc.envs.env.MarinePbcEnv` (or a wrapper of one).
    controller : a ``controller.type`` (``ida_pbc``, ``pid``, ``pd``, ``backstepping``);
        None: the scenario's own.
    """

    def __init__(self, env, controller: str | None = None) -> None:
        base = env.unwrapped
        self.env = base
        sc = base.scenario
        if controller is not None and controller != sc.controller.type:
            from marine_pbc.envs.env import load_env_scenario

            scenario, rate_hz, overrides, duration = base.load_args
            sc = load_env_scenario(scenario, rate_hz, overrides, duration, controller=controller)
        setup = build(sc, fast=False)
        self.allocator = setup.hook.allocator
        self.law = SampledLaw(setup.controller, base.sim.period, allocator=self.allocator)
        self.name = controller or sc.controller.type

    def reset(self) -> None:
        self.law.reset()

    def __call__(self, obs, info) -> np.ndarray:
        if info["t"] == 0.0:
            self.law.reset()
        tau = self.law.compute(info["t"], info["eta"], info["nu"], info["eta_ref"],
                               info["eta_ref_dot"], info["eta_ref_ddot"])
        env = self.env
        if env.action_kind == "tau":
            a = tau / env.tau_max
        else:
            u, _ = self.allocator.allocate(tau)
            a = u / env.u_max
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    def tau_action(self, info) -> np.ndarray:
        """The float64 (unclipped, unrounded) action of ``info`` (for exact reproduction)."""
        tau = self.law.compute(info["t"], info["eta"], info["nu"], info["eta_ref"],
                               info["eta_ref_dot"], info["eta_ref_ddot"])
        env = self.env
        if env.action_kind == "tau":
            return tau / env.tau_max
        u, _ = self.allocator.allocate(tau)
        return u / env.u_max
