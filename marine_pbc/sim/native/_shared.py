"""Whether the fast-path library steps with the Python bindings' libmujoco.

The C run entry points step the bindings' ``MjModel``/``MjData`` with the ``mj_step`` of
the libmujoco the library was linked against and install ``mjcb_control`` there; both
must be the bindings' own.  Checked once per library by installing its callback through
the bindings and reading it back from C.
"""

from __future__ import annotations

import mujoco

from marine_pbc.sim.native import _native
from marine_pbc.sim.native._native import FastPathUnavailable

__all__ = ["check_shared"]

_SHARED: dict[str, bool] = {}
"""Library path -> whether it uses the same libmujoco as the Python bindings."""


def check_shared(native: _native.Native) -> None:
    """:class:`FastPathUnavailable` unless the library steps with the bindings' libmujoco
    (the same ``mjcb_control``): it steps the bindings' ``MjData`` itself.  Once per library."""
    key = str(native.path)
    if key not in _SHARED:
        from marine_pbc.sim.mujoco.callbacks import callback_lifted

        with callback_lifted():  # whatever is installed is put back
            mujoco.set_mjcb_control(native.callback)
            try:
                _SHARED[key] = native.installed() == native.callback_address
            finally:
                mujoco.set_mjcb_control(None)
    if not _SHARED[key]:
        raise FastPathUnavailable("the fast-path library does not share MuJoCo's mjcb_control "
                                  "(a different libmujoco is loaded)")


