"""The native side of the controller registry: numpy class -> C id and encoder.

Each row says which member of :class:`._native.ControllerType` (``MPBC_CONTROLLER_LIST`` in
``_mpbc.h``, a row of the controller table in ``_controllers.c``) runs a numpy controller
class of :data:`marine_pbc.control.registry.CONTROLLERS`, and the encoder that copies its
constants into the C context (``mpbc_ctx``).  The fast path's support rule
(:func:`._support.unsupported_reason`) and its configuration (:class:`.fast.FastSimulator`)
read this table only (docs/extending.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from marine_pbc.control.backstepping import BacksteppingController
from marine_pbc.control.external import ExternalController
from marine_pbc.control.ida_pbc import IdaPbcController
from marine_pbc.control.pd import PdController
from marine_pbc.control.pid import PidController
from marine_pbc.sim.native import _native


def _fill(arr, values) -> None:
    flat = np.ascontiguousarray(values, dtype=float).ravel()
    arr[: flat.size] = flat.tolist()


@dataclass(frozen=True)
class NativeController:
    """How the fast path runs one numpy controller class."""

    c_id: _native.ControllerType
    """``mpbc_ctx.ctrl_type``: the row of the C controller table."""
    encode: Callable[[_native.Ctx, object], None]
    """``(ctx, controller)``: copy the controller's constants into the context."""


def encode_ida_pbc(c: _native.Ctx, ctrl: IdaPbcController) -> None:
    """IDA-PBC constants: the same expressions as IdaPbcController.__init__."""
    S11, S22, S33, K_I = ctrl.S11, ctrl.S22, ctrl.S33, ctrl.K_I
    S22_S33T_K_I = (S22 + S33.T) @ K_I
    for name, value in (("M", ctrl.M), ("M_inv", ctrl.M_inv), ("S11", S11), ("S22", S22),
                        ("S33", S33), ("K_I", K_I), ("K_d", ctrl.K_d),
                        ("hess_Vd", ctrl.hess_Vd), ("S11_hess", S11 @ ctrl.hess_Vd),
                        ("M_K_I", ctrl.M @ K_I), ("S22S33T_K_I", S22_S33T_K_I),
                        ("alpha_mat", np.linalg.inv(S22_S33T_K_I))):
        _fill(getattr(c, name), value)
    c.sin_margin = math.sin(ctrl.singularity_margin)


def encode_pid(c: _native.Ctx, ctrl: PidController) -> None:
    """PID gains and flags (``pid_control``); M the design inertia."""
    g = ctrl.gains
    _fill(c.M, ctrl.M)
    _fill(c.b_Kp, g.K_p)
    _fill(c.b_Kd, g.K_d)
    _fill(c.b_Ki, g.K_i)
    # anti-windup: the feasibility test of the allocator (of the fault state) in C
    c.b_feed_forward, c.b_anti_windup = int(g.feed_forward), int(ctrl.anti_windup)
    c.sin_margin = -1.0  # the numpy baselines do not check the pitch: neither does C


def encode_backstepping(c: _native.Ctx, ctrl: BacksteppingController) -> None:
    """Backstepping gains and the integral flag (``bs_control``); M the design inertia."""
    g = ctrl.gains
    _fill(c.M, ctrl.M)
    _fill(c.b_Lambda, g.Lambda)
    _fill(c.b_Kd, g.K_d)
    _fill(c.b_Kp, g.K_p)
    c.b_integral = int(g.integral)
    c.sin_margin = -1.0


def encode_pd(c: _native.Ctx, ctrl: PdController) -> None:
    """PD gains and the feed-forward flag (``pd_control``); M the design inertia."""
    g = ctrl.gains
    _fill(c.M, ctrl.M)
    _fill(c.b_Kp, g.K_p)
    _fill(c.b_Kd, g.K_d)
    c.b_feed_forward = int(g.feed_forward)
    c.sin_margin = -1.0


def encode_external(c: _native.Ctx, ctrl: ExternalController) -> None:
    """A command from Python at each sample: τ (allocated in C) or the thruster commands."""
    c.ext_thrusters = int(ctrl.kind == "thrusters")
    c.ext_ready, c.ext_due, c.ext_Hd, c.obs_row = 0, 0, math.nan, -1
    c.sin_margin = -1.0


NATIVE_CONTROLLERS: dict[type, NativeController] = {
    IdaPbcController: NativeController(_native.ControllerType.IDA_PBC, encode_ida_pbc),
    PidController: NativeController(_native.ControllerType.PID, encode_pid),
    BacksteppingController: NativeController(_native.ControllerType.BACKSTEPPING,
                                             encode_backstepping),
    PdController: NativeController(_native.ControllerType.PD, encode_pd),
    ExternalController: NativeController(_native.ControllerType.EXTERNAL, encode_external),
}
"""The controllers the C code runs (exact class: a subclass may change the law)."""


def native_controller(ctrl) -> NativeController | None:
    """The row of ``ctrl``'s class, or None if the fast path does not run it."""
    return NATIVE_CONTROLLERS.get(type(ctrl))


def supported_names() -> str:
    """``"A, B and C"``: the classes of :data:`NATIVE_CONTROLLERS`, for messages."""
    names = [cls.__name__ for cls in NATIVE_CONTROLLERS]
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"
