"""N vehicles of one scenario stepped together: a native batched Gymnasium vector env.

``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` builds
N :class:`~marine_pbc.envs.env.MarinePbcEnv` s (each its own simulation, C context and
seeds) and steps them with one call into C per step
(:meth:`marine_pbc.stepping.Simulation.step_many`); the results equal N single
environments stepped with the same seeds and actions.  Autoreset: ``NEXT_STEP`` (the
step after an episode ends resets that env and returns its first observation, reward 0).
``reset(seed=s)`` seeds env i with ``s + i``.
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from marine_pbc.envs.env import MarinePbcEnv
from marine_pbc.errors import ControllerError, SimulationDiverged
from marine_pbc.stepping import Simulation

__all__ = ["MarinePbcVectorEnv"]


class MarinePbcVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`MarinePbcEnv` (same keywords), stepped in one C call."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, **kwargs) -> None:
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ControllerError(f"num_envs: got {num_envs!r}, expected a positive integer")
        kwargs.pop("max_episode_steps", None)
        self.envs = [MarinePbcEnv(**kwargs) for _ in range(num_envs)]
        self.num_envs = num_envs
        first = self.envs[0]
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(first.observation_space, num_envs)
        self.action_space = batch_space(first.action_space, num_envs)
        self.render_mode = None
        self._done = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed=None, options=None):
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
        obs = []
        for env, s in zip(self.envs, seeds, strict=True):
            obs.append(env.reset(seed=s, options=options)[0])
        self._done[:] = False
        return np.stack(obs), self._infos([env.sim.observation for env in self.envs])

    def step(self, actions):
        a = np.asarray(actions, dtype=np.float64)
        k = self.envs[0].layout.k
        if a.shape != (self.num_envs, k):
            raise ControllerError(f"actions: got shape {a.shape}, expected ({self.num_envs}, {k})")
        if not np.isfinite(a).all():
            raise ControllerError("actions: got non-finite values")
        a = np.clip(a, -1.0, 1.0)
        n, envs = self.num_envs, self.envs
        rew = np.zeros(n)
        term = np.zeros(n, dtype=bool)
        trunc = np.zeros(n, dtype=bool)
        live = [i for i in range(n) if not self._done[i]]
        for i in range(n):
            if self._done[i]:  # NEXT_STEP autoreset: the first observation, reward 0
                envs[i].reset()
        diverged = {}
        if live:
            lenvs = [envs[i] for i in live]
            cmds = [env.layout.command(a[i]) for env, i in zip(lenvs, live, strict=True)]
            try:
                got = Simulation.step_many([env.sim for env in lenvs], cmds)
            except SimulationDiverged:  # step each alone (the same arithmetic) to know which
                got = []
                for env, i in zip(lenvs, live, strict=True):
                    _, r, te, _, info = env.step(a[i])
                    if "diverged" in info:
                        diverged[i] = (r, info["diverged"])
                    got.append(env.sim.observation)
            for env, i, o in zip(lenvs, live, got, strict=True):
                env.set_last(o, a[i])
            layout, period = envs[0].layout, envs[0].sim.period
            rew[live] = layout.rewards(got, a[live], period)
            term[live] = layout.position_errors(got) > np.array(
                [env.safety_radius for env in lenvs])
            trunc[live] = np.array([env.sim.done for env in lenvs]) & ~term[live]
            for i, (r, _) in diverged.items():
                rew[i], term[i], trunc[i] = r, True, False
        observations = [env.sim.observation for env in envs]
        prev = np.stack([env.previous_action() for env in envs])
        obs = envs[0].layout.observations(observations, prev)
        self._done[:] = False
        self._done[live] = term[live] | trunc[live]
        return obs, rew, term, trunc, self._infos(observations)

    @staticmethod
    def _infos(observations) -> dict:
        """The single envs' info keys as (N, ...) arrays."""
        keys = ("t", "eta", "nu", "eta_ref", "eta_ref_dot", "eta_ref_ddot", "eta_true",
                "nu_true", "thrust")
        return {key: np.array([getattr(o, key) for o in observations]) for key in keys}

    def close_extras(self, **kwargs) -> None:
        for env in self.envs:
            env.close()


