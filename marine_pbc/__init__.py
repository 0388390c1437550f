"""marine-pbc: IDA-PBC trajectory tracking for an open-frame UUV in MuJoCo.

Implements the controller of Donaire, Romero & Perez, "Trajectory tracking
passivity-based control for marine vehicles subject to disturbances",
J. Franklin Inst. 354 (2017), with exact hydrodynamics applied through
MuJoCo's control callback.
"""

__version__ = "0.1.0"
