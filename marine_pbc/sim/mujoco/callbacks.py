"""MuJoCo's process-global callbacks: the only code that installs or removes them.

``mjcb_control`` is set only inside a context that always removes it (also on
errors) and never replaces a foreign one:

* :func:`control_callback`: the clean simulators' Python dispatcher (several may run at
  once; each call goes to the simulator owning the ``MjData``);
* the fast path's C callback is installed by its own C run entry points, for their steps
  only, and the callback found there is put back after (``_fastpath.c``); so fast and clean
  simulations live side by side;
* :func:`callback_lifted`: no callback while MuJoCo compiles a model (it runs
  ``mjcb_control`` on temporary data);
* :func:`mujoco_warnings_collected`: ``mju_user_warning`` collecting MuJoCo's warnings.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import mujoco

from marine_pbc.errors import SimulationError

__all__ = ["callback_lifted", "control_callback", "mujoco_warnings_collected"]

# Process-global dispatch: one installed callable serves every running simulator,
# keyed by the id of its MjData (the callback receives the same Python objects).
_ACTIVE: dict[int, Any] = {}  # id(MjData) → its Simulator


def owner(data: mujoco.MjData) -> Any:
    """The simulator whose :func:`control_callback` block owns ``data`` (None: none)."""
    return _ACTIVE.get(id(data))


def _dispatch(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    sim = _ACTIVE.get(id(d))
    if sim is not None:  # data we do not own (e.g. a model being compiled): leave it alone
        sim.callback(m, d)


@contextlib.contextmanager
def control_callback(sim: Any) -> Iterator[None]:
    """Install the dispatching ``mjcb_control`` for ``sim`` for the duration of the block.

    Several simulators may be active at once (each call is dispatched to the one
    owning the MjData).  On exit, also on error, ``sim``'s ``qfrc_applied`` is
    zeroed and the callback is removed when no simulator is left.  Refuses to
    replace a foreign callback.
    """
    current = mujoco.get_mjcb_control()
    if current is not None and current is not _dispatch:
        raise SimulationError(
            "another mjcb_control callback is installed in this process; "
            "marine_pbc will not replace it"
        )
    if id(sim.data) in _ACTIVE:
        raise SimulationError("this simulator is already running")
    _ACTIVE[id(sim.data)] = sim
    try:
        mujoco.set_mjcb_control(_dispatch)
        yield
    finally:
        _ACTIVE.pop(id(sim.data), None)
        sim.data.qfrc_applied[:] = 0.0
        if not _ACTIVE:
            mujoco.set_mjcb_control(None)


@contextlib.contextmanager
def mujoco_warnings_collected() -> Iterator[list[str]]:
    """Collect MuJoCo's warnings in a list instead of printing them to stderr and
    appending them to ``MUJOCO_LOG.TXT`` in the working directory (process-global;
    restored on exit).  The simulators detect bad states from ``d.warning`` anyway."""
    previous = mujoco.get_mju_user_warning()
    messages: list[str] = []
    mujoco.set_mju_user_warning(messages.append)
    try:
        yield messages
    finally:
        mujoco.set_mju_user_warning(previous)


@contextlib.contextmanager
def callback_lifted() -> Iterator[None]:
    """No ``mjcb_control`` for the block (MuJoCo runs it on temporary data while compiling,
    which a Python callback cannot handle); an installed one is put back on exit."""
    installed = mujoco.get_mjcb_control()
    try:
        if installed is not None:
            mujoco.set_mjcb_control(None)
        yield
    finally:
        if installed is not None:
            mujoco.set_mjcb_control(installed)
