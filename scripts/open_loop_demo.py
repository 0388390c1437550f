"""Run the paper's vehicle open loop for a few seconds and print the final state.

    python scripts/open_loop_demo.py [--duration 5] [--joints planar|free]

A newcomer's first look at the physics: four constant-ish thrusts, exact added
mass and damping applied through MuJoCo's control callback, no controller.
"""

from __future__ import annotations

import argparse

import numpy as np

from marine_pbc import resources
from marine_pbc.record import POSE_NAMES, VELOCITY_NAMES
from marine_pbc.sim import OpenLoop, Simulator, load_vehicle

MODEL = resources.models_dir() / "open_frame_uuv.xml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0,
                        help="simulated time [s] (default 5)")
    parser.add_argument("--joints", choices=["planar", "free"], default="planar",
                        help="joint variant of the vehicle (default planar)")
    args = parser.parse_args()

    vehicle = load_vehicle(MODEL, args.joints, thruster_limits=None)

    def thrust(t: float) -> np.ndarray:  # N per thruster: forward with a slow turn
        return np.array([30.0, 30.0 + 10 * np.sin(0.5 * t), 30.0, 30.0])

    sim = Simulator(vehicle, OpenLoop(thrust))
    sim.reset(np.zeros(vehicle.n), np.zeros(vehicle.n))
    record = sim.run(args.duration)
    n = vehicle.n
    print(f"{args.joints} vehicle after {record.t[-1]:.2f} s ({len(record.t) - 1} RK4 steps):")
    for name, value in zip(POSE_NAMES[n], record.eta[-1], strict=True):
        print(f"  {name:>5} = {value: .6f}")
    for name, value in zip(VELOCITY_NAMES[n], record.nu[-1], strict=True):
        print(f"  {name:>5} = {value: .6f}")


if __name__ == "__main__":
    main()
