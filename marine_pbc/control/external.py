"""Controllers written in Python by a user, and commands given from outside the loop.

A *user controller* is any object with one method (:class:`marine_pbc.protocols.UserController`)::

    compute(t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot) -> tau      # (n,) [N, N m]

called once per sample of a ``sampled`` loop with the measured state (the true state plus
the scenario's measurement noise) and the reference at the sample time ``t``; the returned
body-frame force/moment τ is held (zero-order hold) until the next sample, allocated to the
thrusters like any controller's.  Two optional methods: ``reset()`` (called when a run
starts) and ``energy(t, eta, nu, eta_ref, eta_ref_dot) -> float`` (logged in the ``Hd``
column, held like τ; NaN without it).  The arrays passed in are fresh copies, the controller
may keep them.

:class:`ExternalController` adapts such an object to the loop's
:class:`~marine_pbc.protocols.Controller` interface (no states of its own: the user's
object keeps whatever state it needs); on the fast path the C code integrates between
samples and calls Python once per sample.  :class:`CommandInput` is the user controller of
a step-wise simulation (the command given to ``step``), :class:`SampledLaw` a built-in
controller (IDA-PBC, PID, PD, backstepping) behind the same protocol -- with its own ζ
advanced by forward Euler, ζ ← ζ + T ζ̇, as the built-in sampled loop does -- so that a
user can wrap it (add a residual, log, filter).

Pure numpy; imports nothing of MuJoCo.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from marine_pbc.errors import ControllerError

__all__ = ["COMMAND_KINDS", "CommandInput", "ExternalController", "Sample", "SampledLaw"]

COMMAND_KINDS = ("tau", "thrusters")
"""What an external command is: the body-frame force/moment τ (n,), allocated to the
thrusters; or the thruster commands u (m,) themselves (no allocation)."""


class Sample(NamedTuple):
    """What a sample of an external controller sees (the simulators' ``observe_sample``)."""

    t: float
    """The sample time [s]."""
    eta: np.ndarray
    """Measured η (n,): the true pose plus the scenario's noise draw of this sample."""
    nu: np.ndarray
    """Measured ν (n,)."""
    eta_ref: np.ndarray
    eta_ref_dot: np.ndarray
    eta_ref_ddot: np.ndarray
    eta_true: np.ndarray
    """The true η (n,) (not for a controller that should see only measurements)."""
    nu_true: np.ndarray


def _describe(obj) -> str:
    name = getattr(obj, "name", None)
    return name if isinstance(name, str) and name else type(obj).__name__


class ExternalController:
    """A user's controller (or a step command) as the loop's controller.

    Parameters
    ----------
    user : an object with ``compute(t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot)``
        (:class:`marine_pbc.protocols.UserController`).
    n : degrees of freedom (3 planar, 6).
    kind : ``"tau"`` (``compute`` returns τ, shape (n,)) or ``"thrusters"`` (it returns the
        thruster commands u, shape (m,), applied without allocation).
    m : number of thrusters (required for ``kind="thrusters"``).
    plant : the design model the scenario names, if any (kept for the user's reference
        and for the fast path's configuration; the adapter itself does not use it).
    name : how error messages name the controller (default: its class name).

    :meth:`sample` calls the user's ``compute`` and checks what comes back: a ``ControllerError``
    naming the controller and the sample time if it raises, returns the wrong shape or
    non-finite numbers.
    """

    n_states = 0
    anti_windup = False

    def __init__(self, user, n: int, *, kind: str = "tau", m: int | None = None,
                 plant=None, name: str | None = None) -> None:
        if kind not in COMMAND_KINDS:
            raise ValueError(f"kind must be one of {COMMAND_KINDS}, got {kind!r}")
        if kind == "thrusters" and (m is None or m < 1):
            raise ValueError("kind='thrusters' needs the number of thrusters m")
        if not callable(getattr(user, "compute", None)):
            raise ControllerError(f"controller {_describe(user)}: has no compute(t, eta, nu, "
                                  "eta_ref, eta_ref_dot, eta_ref_ddot) method")
        self.user = user
        self.n = int(n)
        self.kind = kind
        self.m = m
        self.plant = plant
        self.name = name or _describe(user)
        self.size = self.n if kind == "tau" else int(m)
        self._energy_fn = getattr(user, "energy", None)
        self.held_energy = math.nan

    # -- the user protocol side ------------------------------------------------------------
    def reset(self) -> None:
        """Call the user's ``reset()`` if it has one; forget the held energy."""
        self.held_energy = math.nan
        fn = getattr(self.user, "reset", None)
        if callable(fn):
            try:
                fn()
            except Exception as exc:  # noqa: BLE001 - a user's code: name it, one line
                raise ControllerError(f"controller {self.name}: reset() raised "
                                      f"{type(exc).__name__}: {exc}") from exc

    def sample(self, t: float, eta: np.ndarray, nu: np.ndarray, eta_ref: np.ndarray,
               eta_ref_dot: np.ndarray, eta_ref_ddot: np.ndarray) -> np.ndarray:
        """The command (τ (n,) or u (m,)) for the sample at ``t`` from the measured state."""
        try:
            out = self.user.compute(t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot)
        except Exception as exc:  # noqa: BLE001 - a user's code: name it, one line
            raise ControllerError(f"controller {self.name} raised at t = {t:.4f} s: "
                                  f"{type(exc).__name__}: {exc}") from exc
        try:
            cmd = np.asarray(out, dtype=float)
        except (TypeError, ValueError):
            raise ControllerError(f"controller {self.name} returned {type(out).__name__} at "
                                  f"t = {t:.4f} s, expected {self._expected()}") from None
        if cmd.shape != (self.size,):
            raise ControllerError(f"controller {self.name} returned shape {cmd.shape} at "
                                  f"t = {t:.4f} s, expected {self._expected()}")
        if not np.isfinite(cmd).all():
            raise ControllerError(f"controller {self.name} returned non-finite values "
                                  f"{np.array2string(cmd, precision=4)} at t = {t:.4f} s")
        if self._energy_fn is not None:
            try:
                self.held_energy = float(self._energy_fn(t, eta, nu, eta_ref, eta_ref_dot))
            except Exception as exc:  # noqa: BLE001 - a user's code: name it, one line
                raise ControllerError(f"controller {self.name}: energy() raised at "
                                      f"t = {t:.4f} s: {type(exc).__name__}: {exc}") from exc
        return cmd

    def _expected(self) -> str:
        return (f"tau of shape ({self.n},)" if self.kind == "tau"
                else f"thruster commands of shape ({self.m},)")

    # -- the loop's Controller protocol (n_states = 0) --------------------------------------
    def evaluate(self, eta, nu, z, eta_ref, eta_ref_dot, eta_ref_ddot):
        """Not used: the loop calls :meth:`sample` with the sample time."""
        raise NotImplementedError("ExternalController is driven through sample(t, ...)")

    def energy(self, eta, nu, z, eta_ref, eta_ref_dot, d_bar=None) -> float:
        """The energy the user's controller returned at the last sample (NaN: none)."""
        return self.held_energy

    def integrator_rate(self, z_dot, z, saturated, eta) -> np.ndarray:
        return z_dot


class CommandInput:
    """The user controller of a step-wise simulation: it returns the command last given.

    :meth:`give` sets the command of the next sample (τ or thruster commands, as the
    simulation was opened); ``compute`` returns it.
    """

    name = "step command"

    def __init__(self, size: int) -> None:
        self.command = np.zeros(size)

    def give(self, command) -> None:
        self.command = command

    def compute(self, t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot):
        return self.command


class SampledLaw:
    """A built-in controller (:mod:`marine_pbc.control`) behind the user protocol.

    Computes what the built-in ``sampled`` loop computes at a sample: τ and ζ̇ from
    ``controller.evaluate`` at the measured state and the held ζ, then ζ ← ζ + T ζ̇
    (forward Euler over the period T).  With ``controller.anti_windup`` (PID) and an
    ``allocator``, ζ̇ goes through ``controller.integrator_rate`` with the allocator's
    saturation flag, as the loop does.

    Parameters
    ----------
    controller : an ``IdaPbcController``, ``PidController``, ``PdController`` or
        ``BacksteppingController`` (or any object of the loop's Controller protocol).
    period : the control period T [s].
    allocator : the thrust allocator (anti-windup only).
    zeta0 : the initial ζ (zeros if None).
    """

    def __init__(self, controller, period: float, *, allocator=None, zeta0=None) -> None:
        self.controller = controller
        self.period = float(period)
        self.allocator = allocator
        self.name = type(controller).__name__
        self.n = controller.n
        self._zeta0 = (np.zeros(controller.n_states) if zeta0 is None
                       else np.array(zeta0, dtype=float)[: controller.n_states])
        self.reset()

    def reset(self) -> None:
        """ζ back to its initial value."""
        self.zeta = self._zeta0.copy()
        self.held_zeta = self.zeta.copy()

    def compute(self, t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot) -> np.ndarray:
        ctrl = self.controller
        zeta = self.zeta.copy()
        tau, zeta_dot = ctrl.evaluate(eta, nu, zeta, eta_ref, eta_ref_dot, eta_ref_ddot)
        if ctrl.anti_windup and self.allocator is not None:
            _, feasible = self.allocator.allocate(tau)
            zeta_dot = ctrl.integrator_rate(zeta_dot, zeta, not feasible, eta)
        self.held_zeta = zeta
        self.zeta = zeta + self.period * zeta_dot
        return tau

    def energy(self, t, eta, nu, eta_ref, eta_ref_dot) -> float:
        """The built-in energy (H_d (42), V, NaN for PID) at the sample's ζ, d̄ = 0."""
        return self.controller.energy(eta, nu, self.held_zeta, eta_ref, eta_ref_dot, None)
