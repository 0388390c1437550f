"""marine-pbc: trajectory tracking of underwater vehicles simulated in MuJoCo.

Implements the IDA-PBC controller with integral action of Donaire, Romero & Perez,
"Trajectory tracking passivity-based control for marine vehicles subject to
disturbances", J. Franklin Inst. 354 (2017), and two baselines (MIMO nonlinear PID and
backstepping, Fossen 2021, ch. 15-16), for the paper's open-frame UUV (planar, 3 DOF) and
the BlueROV2 Heavy (6 DOF), with exact hydrodynamics applied through MuJoCo's control
callback (docs/added-mass.md) and a native C fast path.
"""

__version__ = "0.1.0"
