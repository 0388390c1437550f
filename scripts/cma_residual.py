#!/usr/bin/env python
"""CMA-ES tunes a linear residual on top of IDA-PBC on ``marine_pbc/BlueROV2StationKeeping-v0``.

The policy is ``a = expert(info) + clip(W · [e_b, ν] / s)``: the IDA-PBC expert's τ action
(``action="tau"``) plus a per-axis linear correction on the body-frame pose error and the
velocity (12 numbers, the diagonal of W for each block), found by CMA-ES (``cma``) on
the mean return over training seeds (randomised initial pose: 0.3 m, 10° heading).  It
then reports, on held-out seeds, the return and the RMS position error of IDA-PBC alone,
the residual policy and a random policy (uniform actions), honestly, whichever wins.

    pip install -e ".[rl]" cma
    python scripts/cma_residual.py [--generations 12] [--duration 40] [--json]

It takes a few minutes on 2 cores (``--generations`` sets the budget).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import numpy as np

ENV_ID = "marine_pbc/BlueROV2StationKeeping-v0"
TRAIN_SEEDS = (1, 2, 3)
HELD_OUT_SEEDS = tuple(range(100, 110))
INITIAL_NOISE = {"position": 0.3, "heading_deg": 10.0}
RESIDUAL_SCALE = 0.05
"""|W entry| = 1 moves the action by 0.05 per metre (radian, m/s) of error: the residual
stays a correction of the expert's action (τ_max per axis is ~100 N)."""


def make_env(duration: float):
    import gymnasium as gym

    import marine_pbc.envs  # noqa: F401

    return gym.make(ENV_ID, action="tau", duration=duration, initial_noise=INITIAL_NOISE)


def episode(env, expert, policy, seed: int) -> tuple[float, float]:
    """(return, RMS position error [m]) of one episode."""
    from marine_pbc.analysis.compare import run_metrics

    obs, info = env.reset(seed=seed)
    expert.reset()
    total, done = 0.0, False
    while not done:
        a = policy(obs, info)
        obs, r, terminated, truncated, info = env.step(a)
        total += r
        done = terminated or truncated
    base = env.unwrapped
    rec = base.finish().record
    return total, float(run_metrics(rec, base.scenario)["rms_position_m"])


def residual_policy(expert, w: np.ndarray):
    n = w.size // 2

    def policy(obs, info):
        e, nu = obs[:n], obs[n : 2 * n]
        res = RESIDUAL_SCALE * (w[:n] * e + w[n:] * nu)
        return np.clip(expert(obs, info) + res, -1.0, 1.0).astype(np.float32)

    return policy


def evaluate(env, expert, policy, seeds) -> dict:
    rows = [episode(env, expert, policy, s) for s in seeds]
    ret = [r for r, _ in rows]
    rms = [m for _, m in rows]
    return {"return_mean": statistics.fmean(ret), "return_sd": statistics.stdev(ret),
            "rms_position_m_mean": statistics.fmean(rms),
            "rms_position_m_sd": statistics.stdev(rms)}


def main(argv: list[str] | None = None) -> int:
    import cma

    from marine_pbc.envs.expert import ExpertPolicy

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--generations", type=int, default=12)
    ap.add_argument("--duration", type=float, default=40.0, help="episode length [s]")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    env = make_env(args.duration)
    expert = ExpertPolicy(env)
    n = env.unwrapped.scenario.n
    t0 = time.perf_counter()
    es = cma.CMAEvolutionStrategy(np.zeros(2 * n), 0.5,
                                  {"seed": 1, "popsize": 8, "verbose": -9,
                                   "maxiter": args.generations})
    history = []
    while not es.stop():
        ws = es.ask()
        losses = [-statistics.fmean(episode(env, expert, residual_policy(expert, np.asarray(w)),
                                            s)[0] for s in TRAIN_SEEDS) for w in ws]
        es.tell(ws, losses)
        history.append(min(losses))
    best = np.asarray(es.result.xbest)
    train_s = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    k = env.unwrapped.action_space.shape[0]
    results = {
        "ida_pbc": evaluate(env, expert, expert, HELD_OUT_SEEDS),
        "ida_pbc+residual": evaluate(env, expert, residual_policy(expert, best), HELD_OUT_SEEDS),
        "random": evaluate(env, expert,
                           lambda o, i: rng.uniform(-1, 1, k).astype(np.float32),
                           HELD_OUT_SEEDS),
    }
    out = {"env": ENV_ID, "duration_s": args.duration, "generations": len(history),
           "evaluations": es.result.evaluations * len(TRAIN_SEEDS), "train_wall_s": train_s,
           "best_training_loss_by_generation": history, "w_best": best.tolist(),
           "held_out_seeds": list(HELD_OUT_SEEDS), "held_out": results}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"{ENV_ID}: {out['evaluations']} training episodes of {args.duration:g} s "
          f"({len(history)} generations) in {train_s:.0f} s; held-out seeds "
          f"{HELD_OUT_SEEDS[0]}-{HELD_OUT_SEEDS[-1]} (mean ± sd):")
    for name, r in results.items():
        print(f"  {name:<17} return {r['return_mean']:9.3f} ± {r['return_sd']:.3f}   "
              f"RMS position {r['rms_position_m_mean']:.4f} ± {r['rms_position_m_sd']:.4f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
