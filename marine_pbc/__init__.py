"""marine-pbc: trajectory tracking of underwater vehicles simulated in MuJoCo.

Implements the IDA-PBC controller with integral action of Donaire, Romero & Perez,
"Trajectory tracking passivity-based control for marine vehicles subject to
disturbances", J. Franklin Inst. 354 (2017), and two baselines (MIMO nonlinear PID and
backstepping, Fossen 2021, ch. 15-16), for the paper's open-frame UUV (planar, 3 DOF) and
the BlueROV2 Heavy (6 DOF), with exact hydrodynamics applied through MuJoCo's control
callback (docs/added-mass.md) and a native C fast path.
"""

__version__ = "0.1.0"

__all__ = ["Observation", "Result", "Simulation", "__version__", "controller_of", "load", "run"]

_API_NAMES = frozenset({"Observation", "Result", "Simulation", "controller_of", "load", "run"})
"""The Python API (:mod:`marine_pbc.api`), imported on first use so that importing the
package (the command line's start-up) stays light."""


def __getattr__(name: str):
    if name in _API_NAMES:
        # By name, on first use: every layer imports this package for __version__, and
        # the API (a layer above them) must not become their static dependency.
        import importlib

        return getattr(importlib.import_module("marine_pbc.api"), name)
    raise AttributeError(f"module 'marine_pbc' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_API_NAMES})
