"""Vary the IDA-PBC damping gain K_d of paper_circle from Python and print the errors.

    python scripts/api_example.py [--duration 30] [--scale 0.5 1 2]

The Python API (README "Python API"): ``marine_pbc.load`` with key-path overrides (the
key paths of study files), ``marine_pbc.run``, and the metrics ``marine-pbc compare``
tabulates. Each run scales the scenario's K_d = diag(0.3, 0.5, 0.1) (eq. 39) by one
factor; nothing is written.
"""

from __future__ import annotations

import argparse

import numpy as np

import marine_pbc

SCENARIO = "paper_circle"
BASE_K_D = np.array([0.3, 0.5, 0.1])
"""The paper's K_d diagonal, as in scenarios/paper_circle.yaml."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0,
                        help="simulated time of each run [s] (default 30: the step "
                             "disturbance of eq. (54) starts at 20 s)")
    parser.add_argument("--scale", type=float, nargs="+", default=[0.5, 1.0, 2.0],
                        help="factors applied to K_d, one run each (default 0.5 1 2)")
    args = parser.parse_args()

    print(f"{SCENARIO}, {args.duration:g} s per run")
    print(f"{'K_d diagonal':>20}  {'RMS pos [m]':>11}  {'max pos [m]':>11}  {'simulator':>9}")
    for factor in args.scale:
        k_d = factor * BASE_K_D
        scenario = marine_pbc.load(SCENARIO, {"controller.gains.K_d": k_d},
                                   duration=args.duration)
        result = marine_pbc.run(scenario)
        m = result.metrics
        shown = ", ".join(f"{k:g}" for k in k_d)
        print(f"{shown:>20}  {m['rms_position_m']:>11.4f}  {m['max_position_m']:>11.4f}  "
              f"{result.simulator:>9}")


if __name__ == "__main__":
    main()
