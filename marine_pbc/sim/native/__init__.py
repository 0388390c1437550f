"""The native fast path: C sources, their build cache, the ctypes mirrors of the C context and
the simulator that drives it.
"""

from marine_pbc.sim.native._native import FastPathUnavailable, load

__all__ = ["FastPathUnavailable", "load"]
