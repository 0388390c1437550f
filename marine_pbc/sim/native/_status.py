"""The fast path's failures as the clean path words them: a ``mpbc_ctx.status`` -> an error.

The C code stops at the first failure and records its code, time and the state of the
failing call (``status_*`` fields); :func:`raise_status` raises the same exception with
the same message the clean simulator raises for the same failure (tests compare them).
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from marine_pbc.errors import SimulationDiverged, SimulationError, SingularityError
from marine_pbc.record import RunRecord
from marine_pbc.sim.mujoco.simulator import DIVERGENCE_COMMAND
from marine_pbc.sim.native import _native

__all__ = ["raise_status"]

_W = mujoco.mjtWarning
_MJ_WARNING_STATE = {int(_W.mjWARN_BADQPOS): "qpos", int(_W.mjWARN_BADQVEL): "qvel",
                     int(_W.mjWARN_BADQACC): "qacc", int(_W.mjWARN_BADCTRL): "ctrl"}
"""MuJoCo's warning (the C code reports which) -> the state it found bad and reset."""


def last_recorded(rec: RunRecord | None) -> str:
    """The state in the last written record row, for messages."""
    if rec is None or rec.length == 0:
        return "no state recorded yet"
    k = rec.length - 1
    return (f"last recorded state at t = {rec.t[k]:.4f} s: "
            f"eta = {np.array2string(rec.eta[k], precision=4)}, "
            f"nu = {np.array2string(rec.nu[k], precision=4)}")


def raise_status(c: _native.Ctx, code: int, t: float, val: float, *, m: int,
                 record: RunRecord | None, state: Callable[[], tuple], time: float,
                 controller) -> None:
    """Raise the error of status ``code`` (at ``t``, value ``val``) of context ``c``.

    ``m`` thrusters; ``record`` the session's record; ``state()`` the simulator's current
    (η, ν) and ``time`` its clock (divergence is reported at the state after the step);
    ``controller`` the loop's (its own singularity message)."""
    n = c.n
    at = (f"eta = {np.array2string(np.array(c.status_eta[:n]), precision=4)}, "
          f"nu = {np.array2string(np.array(c.status_nu[:n]), precision=4)}")
    if code == _native.Status.DIVERGED:
        eta, nu = state()
        raise SimulationDiverged(
            f"simulation diverged at t = {time:.4f} s: "
            f"eta = {np.array2string(eta, precision=4)}, "
            f"nu = {np.array2string(nu, precision=4)}"
        )
    if code == _native.Status.MJRESET:  # MuJoCo reset the data: the last row is the last state
        what = _MJ_WARNING_STATE.get(int(val), "state")
        raise SimulationDiverged(f"simulation diverged at t = {t:.4f} s: MuJoCo found a "
                                 f"non-finite or huge {what} and reset the state; "
                                 f"{last_recorded(record)}")
    if code == _native.Status.COMMAND:
        u = np.array(c.status_u[:m])
        raise SimulationDiverged(f"simulation diverged at t = {t:.4f} s: controller output "
                                 f"u = {np.array2string(u, precision=4)} (thruster commands "
                                 f"must stay below {DIVERGENCE_COMMAND:g} N, ζ̇ finite); {at}")
    if code == _native.Status.CHOLESKY:
        raise SimulationDiverged(f"simulation diverged at t = {t:.4f} s: the mass matrix "
                                 f"M_mj + Eᵀ M_A E is not positive definite; {at}")
    if code == _native.Status.SINGULAR:  # the controller's own message for the measured pitch
        try:
            controller.check_singularity(np.array([0, 0, 0, 0, val, 0], dtype=float))
        except SingularityError as exc:
            raise SimulationError(f"at t = {t:.4f} s: {exc}") from exc
    if code == _native.Status.NONFINITE:
        raise SimulationError(f"at t = {t:.4f} s: tau has non-finite entries; {at}")
    if code == _native.Status.NOSAMPLE:
        raise SimulationError(f"control callback failed at t = {t:.4f} s: RuntimeError: "
                              "sampled controller called before its first sample")
    what = _native.STATUS.get(code, code)
    raise SimulationError(f"fast path failed at t = {t:.4f} s: {what} ({val!r}), an internal "
                          "error of the fast path (MARINE_PBC_FAST=0 runs the clean path); "
                          f"{last_recorded(record)}")
