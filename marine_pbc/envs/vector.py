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
        obs, infos = [], {}
        for i, (env, s) in enumerate(zip(self.envs, seeds, strict=True)):
            o, info = env.reset(seed=s, options=options)
            obs.append(o)
            infos = self._add_info(infos, info, i)
        self._done[:] = False
        return np.stack(obs), infos

    def step(self, actions):
        a = np.asarray(actions, dtype=np.float64)
        k = self.envs[0].layout.k
        if a.shape != (self.num_envs, k):
            raise ControllerError(f"actions: got shape {a.shape}, expected ({self.num_envs}, {k})")
        if not np.isfinite(a).all():
            raise ControllerError("actions: got non-finite values")
        a = np.clip(a, -1.0, 1.0)
        n = self.num_envs
        obs = [None] * n
        rew = np.zeros(n)
        term = np.zeros(n, dtype=bool)
        trunc = np.zeros(n, dtype=bool)
        infos: dict = {}
        live = [i for i in range(n) if not self._done[i]]
        for i in range(n):
            if self._done[i]:  # NEXT_STEP autoreset
                obs[i], info = self.envs[i].reset()
                infos = self._add_info(infos, info, i)
        if live:
            envs = [self.envs[i] for i in live]
            cmds = [env.layout.command(a[i]) for env, i in zip(envs, live, strict=True)]
            try:
                got = Simulation.step_many([env.sim for env in envs], cmds)
            except SimulationDiverged:
                got = None
            for j, i in enumerate(live):
                env = self.envs[i]
                if got is None:  # one diverged: step each alone to know which
                    o, r, te, tr, info = env.step(a[i])
                else:
                    env._obs, env._prev = got[j], a[i]
                    o = env.layout.observation(got[j], a[i])
                    r = env.layout.reward(got[j], a[i], env.sim.period)
                    te = env.layout.position_error(got[j]) > env.safety_radius
                    tr = env.sim.done and not te
                    info = env._info(got[j])
                obs[i], rew[i], term[i], trunc[i] = o, r, te, tr
                infos = self._add_info(infos, info, i)
        self._done[:] = False
        self._done[live] = term[live] | trunc[live]
        return np.stack(obs), rew, term, trunc, infos

    def close_extras(self, **kwargs) -> None:
        for env in self.envs:
            env.close()


