"""The Python-facing configurations of ``scripts/bench.py``: a user's controller and the
Gymnasium environments, as ratios to a bare ``mj_step`` of the same model in the same run.

- ``python_planar`` / ``python_6dof``: ``paper_circle`` / ``helix_6dof`` with a trivial
  Python controller (it returns a constant τ) called at EVERY step (sampled at 1/dt) on the
  fast path; the harness's overhead per step is the run's time per step minus the
  controller's own time (its ``compute`` timed alone in a loop with the same arguments);
- ``env_step``: one ``env.step`` of ``marine_pbc/PaperCircle-v0`` (10 Hz: 10 steps of
  0.01 s) against 10 bare steps;
- ``vector_64``: one step of the native vector env with N = 64 against 64 × 10 bare steps.

Targets (issue 18): ≤ 3× planar, ≤ 4× 6-DOF, ≤ 4× for ``env.step``, ≤ 2× per env-step of
the vector env.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

TARGETS = {"python_planar": 3.0, "python_6dof": 4.0, "env_step": 4.0, "vector_64": 2.0}


def _bare_us(model, qpos, steps: int) -> float:
    import mujoco

    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    t = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return (time.perf_counter() - t) / steps * 1e6


class _Constant:
    """The trivial controller: a constant τ (its own time is measured and subtracted)."""

    def __init__(self, n: int) -> None:
        self.tau = np.zeros(n)

    def compute(self, t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot):
        return self.tau


def _own_us(user, n: int, calls: int = 200000) -> float:
    args = (0.0, *(np.zeros(n) for _ in range(5)))
    t = time.perf_counter()
    for _ in range(calls):
        user.compute(*args)
    return (time.perf_counter() - t) / calls * 1e6


def bench_python_controller(name: str, scenario_name: str, steps: int, reps: int) -> dict:
    from marine_pbc.api import load
    from marine_pbc.runner import build

    sc = load(scenario_name, {"controller.mode": "sampled", "controller.rate_hz": 100.0},
              duration=steps * 0.01)
    assert sc.simulation.dt == 0.01
    user = _Constant(sc.n)
    setup = build(sc, fast=True, controller=user)
    sim, init = setup.simulator, sc.initial
    model, qpos = setup.vehicle.model, np.array(sim.data.qpos)
    bare, loop, own = [], [], []
    for _ in range(reps):
        bare.append(_bare_us(model, qpos, steps))
        sim.reset(init.eta, init.nu, None)
        t = time.perf_counter()
        sim.run(steps * 0.01)
        loop.append((time.perf_counter() - t) / steps * 1e6)
        own.append(_own_us(user, sc.n, 50000))
    harness = [x - o for x, o in zip(loop, own, strict=True)]
    ratios = [h / b for h, b in zip(harness, bare, strict=True)]
    return {"config": name, "scenario": scenario_name, "bare_us": statistics.median(bare),
            "loop_us": statistics.median(loop), "controller_us": statistics.median(own),
            "ratio": statistics.median(ratios), "ratio_min": min(ratios),
            "ratio_max": max(ratios), "target": TARGETS[name]}


def bench_envs(reps: int, env_steps: int = 300, num_envs: int = 64) -> list[dict]:
    import gymnasium as gym

    import marine_pbc.envs  # noqa: F401

    env = gym.make("marine_pbc/PaperCircle-v0")
    base = env.unwrapped
    every = base.sim.steps_per_sample
    model = base.sim.setup.vehicle.model
    qpos = np.array(base.sim.setup.simulator.data.qpos)
    venv = gym.make_vec("marine_pbc/PaperCircle-v0", num_envs=num_envs,
                        vectorization_mode="vector_entry_point")
    act = np.zeros(base.action_space.shape, dtype=np.float32)
    vact = np.zeros((num_envs, *base.action_space.shape), dtype=np.float32)
    out = {"env_step": [], "vector_64": []}
    bares = []
    for _ in range(reps):
        bare = _bare_us(model, qpos, 5000)
        bares.append(bare)
        env.reset(seed=0)
        t = time.perf_counter()
        for _ in range(env_steps):
            env.step(act)
        out["env_step"].append((time.perf_counter() - t) / env_steps * 1e6 / (every * bare))
        venv.reset(seed=0)
        t = time.perf_counter()
        for _ in range(env_steps // 3):
            venv.step(vact)
        per = (time.perf_counter() - t) / (env_steps // 3) * 1e6
        out["vector_64"].append(per / (num_envs * every * bare))
    venv.close()
    env.close()
    return [{"config": k, "scenario": "PaperCircle-v0", "bare_us": statistics.median(bares),
             "steps_per_env_step": every, "ratio": statistics.median(v), "ratio_min": min(v),
             "ratio_max": max(v), "target": TARGETS[k]} for k, v in out.items()]


def bench_api(reps: int = 5, steps: int = 15000) -> list[dict]:
    return [bench_python_controller("python_planar", "paper_circle", steps, reps),
            bench_python_controller("python_6dof", "helix_6dof", steps, reps),
            *bench_envs(reps)]


def report_api(rows: list[dict]) -> list[str]:
    lines = ["Python controller and Gymnasium (ratio to bare mj_step, median [min–max]):"]
    for r in rows:
        extra = (f", loop {r['loop_us']:.1f} µs/step, controller's own {r['controller_us']:.2f} µs"
                 if "loop_us" in r else f", {r['steps_per_env_step']} steps per env-step")
        lines.append(f"  {r['config']:<14} bare {r['bare_us']:.2f} µs{extra}: ratio "
                     f"{r['ratio']:.2f}× [{r['ratio_min']:.2f}–{r['ratio_max']:.2f}] "
                     f"(target ≤ {r['target']:g}×)")
    return lines


if __name__ == "__main__":
    print("\n".join(report_api(bench_api())))
