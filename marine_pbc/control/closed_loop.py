"""The closed loop as a simulator control hook: reference → measurement → controller → allocation.

Every controller (IDA-PBC, PID, backstepping) is a :class:`Controller`: the loop
treats them alike.  Its own states z (IDA-PBC's ζ, the PID and backstepping integrals
∫η̃) are ``controller.n_states`` numbers (0 for backstepping without integral action).

Two modes:

- ``"continuous"``: the controller is evaluated at every integrator stage and z
  is an integrator state of the simulation (MuJoCo activations), so the closed
  loop is the paper's continuous-time system (41).  Measurement noise, if any,
  is drawn once per time step and held over the step's stages.
- ``"sampled"``: a digital controller at a fixed period T (an integer multiple
  of dt).  At each sample the state is measured (noise drawn), τc and ζ̇ are
  computed, the thruster command is held (zero-order hold) until the next
  sample, and z advances by forward Euler, z ← z + T ż.

A user's controller in Python (:class:`~marine_pbc.control.external.ExternalController`)
is called with the sample time, once per sample (sampled mode) or at every integrator
stage (continuous mode); its command is τ (allocated) or the thruster commands themselves.
:meth:`ClosedLoop.observe` draws the measurement of the next sample ahead of its step (a
step-wise simulation shows it to the user, who then gives the command).

The ``Hd`` series of the record holds the controller's energy function
(:meth:`Controller.energy`): IDA-PBC's H_d (42) with α(d̄) (49), backstepping's Lyapunov
function V, NaN for PID (none).  The ``zeta`` series holds z, zero-padded to n columns.

Pure numpy: the objects it composes (controller, reference, allocator, noise)
do not know about MuJoCo either.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from marine_pbc.control.external import ExternalController
from marine_pbc.protocols import (  # noqa: F401  (Controller re-exported)
    Controller,
    MeasurementModel,
    ReferenceTrajectory,
    ThrustAllocator,
)
from marine_pbc.record import RunRecord

MODES = ("continuous", "sampled")


class ClosedLoop:
    """A tracking controller closed around the simulated vehicle.

    Parameters
    ----------
    controller : a :class:`Controller` (:class:`marine_pbc.control.ida_pbc.IdaPbcController`,
        :class:`marine_pbc.control.pid.PidController`,
        :class:`marine_pbc.control.backstepping.BacksteppingController`).
    reference : object with ``evaluate(t) -> (η*, η̇*, η̈*)``.
    allocator : object with ``allocate(τc) -> (u, feasible)``.
    mode : ``"continuous"`` or ``"sampled"``.
    steps_per_sample : sampled mode: the control period in time steps (T = k·dt).
    dt : the simulation time step [s].
    noise : measurement noise (``measure(η, ν)``), fed to the controller only.
    d_bar : the constant part d̄(t) of the body-frame disturbance, used only to log
        IDA-PBC's H_d with α = α(d̄) (eq. 49); ``None`` means d̄ = 0.

    With ``controller.anti_windup`` the allocator's saturation flag (``not feasible``)
    goes to ``controller.integrator_rate``, which gives the ż used.

    The initial z (its first ``n_states`` entries) is given to :meth:`Simulator.reset`,
    which passes it to :meth:`reset` (sampled mode) or to MuJoCo's integrator states (continuous).
    """

    def __init__(
        self,
        controller,
        reference: ReferenceTrajectory,
        allocator: ThrustAllocator,
        *,
        mode: str = "continuous",
        dt: float,
        steps_per_sample: int = 1,
        noise: MeasurementModel | None = None,
        d_bar: Callable[[float], np.ndarray] | None = None,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if steps_per_sample < 1:
            raise ValueError("steps_per_sample must be >= 1")
        self.controller = controller
        self.reference = reference
        self.allocator = allocator
        self.mode = mode
        self.n = controller.n
        self.nz = int(controller.n_states)
        self.n_states = self.nz if mode == "continuous" else 0
        self.period = dt * steps_per_sample
        self._every = steps_per_sample
        self.noise = noise
        self.d_bar = d_bar
        self.external = controller if isinstance(controller, ExternalController) else None
        self._zero = np.zeros(self.n)
        self._last: tuple | None = None
        self._clear(None)

    @property
    def steps_per_sample(self) -> int:
        """Sampled mode: the control period in time steps (1 in continuous mode)."""
        return self._every

    @property
    def zeta(self) -> np.ndarray:
        """Sampled mode: the controller state ζ the next sample starts from (nz,)."""
        return self._zeta

    def sample_hold(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        """Sampled mode: ``(ζ, held ζ, held τ, held u)`` (``u`` None before the first sample)."""
        return self._zeta, self._held_zeta, self._tau, self._u

    def restore_sample_hold(self, zeta, held_zeta, tau, u) -> None:
        """Continue from a sample hold of :meth:`sample_hold`'s form (the fast path's)."""
        self._zeta = np.array(zeta, dtype=float)[: self.nz]
        self._held_zeta = np.array(held_zeta, dtype=float)[: self.nz]
        self._tau = np.array(tau, dtype=float)
        self._u = np.array(u, dtype=float)

    # -- hook protocol -------------------------------------------------------------------
    def reset(self, zeta0: np.ndarray | None = None) -> None:
        """Start again: ζ (sampled mode) from ``zeta0`` (zeros if None), nothing held; a
        user's controller's ``reset()`` is called (once per run: the simulator resets).

        In continuous mode ζ lives in the simulator, which sets it on reset.
        """
        self._clear(zeta0)
        if self.external is not None:
            self.external.reset()

    def _clear(self, zeta0: np.ndarray | None) -> None:
        self._zeta = (np.zeros(self.nz) if zeta0 is None
                      else np.array(zeta0, dtype=float)[: self.nz])
        self._held_zeta = self._zeta.copy()
        self._noise_eta = np.zeros(self.n)
        self._noise_nu = np.zeros(self.n)
        self._sample_due = False
        self._first = False
        self._u = None
        self._tau = np.zeros(self.n)
        self._zeta_dot = np.zeros(self.nz)
        self._last = None
        self._observed: tuple | None = None

    def observe(self, t: float, eta: np.ndarray, nu: np.ndarray):
        """Sampled mode: measure the sample of the next step now (before its step).

        ``(t, η_m, ν_m, (η*, η̇*, η̈*))``; the sample then uses this measurement instead
        of drawing one (the same draw, taken earlier).
        """
        eta_m, nu_m = ((eta.copy(), nu.copy()) if self.noise is None
                       else self.noise.measure(eta, nu))
        self._observed = (t, eta_m, nu_m, self.reference.evaluate(t))
        return self._observed

    def _external_command(self, t, eta_m, nu_m, ref):
        """τ and u of the external controller's sample (u given, or τ allocated)."""
        ext = self.external
        cmd = ext.sample(t, eta_m, nu_m, *ref)
        if ext.kind == "thrusters":
            return self.allocator.B @ cmd, cmd
        u, _ = self.allocator.allocate(cmd)
        return cmd, u

    def begin_step(self, k: int, t: float) -> None:
        self._first = True
        if self.mode == "sampled":
            self._sample_due = k % self._every == 0

    def __call__(self, t: float, eta: np.ndarray, nu: np.ndarray, z: np.ndarray):
        first, self._first = self._first, False
        if self.mode == "continuous":
            if first and self.noise is not None:
                eta_m, nu_m = self.noise.measure(eta, nu)
                self._noise_eta, self._noise_nu = eta_m - eta, nu_m - nu
            zeta = np.array(z)
            ref = self.reference.evaluate(t)
            if self.external is not None:
                tau, u = self._external_command(t, eta + self._noise_eta,
                                                nu + self._noise_nu, ref)
                self._tau, self._zeta_dot, self._u = tau, self._zero[:0], u
                if first:
                    self._last = (t, eta.copy(), nu.copy(), zeta, ref)
                return u, self._zeta_dot
            tau, zeta_dot = self.controller.evaluate(
                eta + self._noise_eta, nu + self._noise_nu, zeta, *ref
            )
            u, feasible = self.allocator.allocate(tau)
            if self.controller.anti_windup:
                zeta_dot = self.controller.integrator_rate(zeta_dot, zeta, not feasible, eta)
            self._tau, self._zeta_dot, self._u = tau, zeta_dot, u
            if first:
                self._last = (t, eta.copy(), nu.copy(), zeta, ref)
            return u, zeta_dot

        # sampled: compute at the sample instants, hold in between
        if self._sample_due and first and self.external is not None:
            self._sample_due = False
            if self._observed is not None and self._observed[0] == t:
                _, eta_m, nu_m, ref = self._observed
            else:
                eta_m, nu_m = ((eta.copy(), nu.copy()) if self.noise is None
                               else self.noise.measure(eta, nu))
                ref = self.reference.evaluate(t)
            self._observed = None
            self._tau, self._u = self._external_command(t, eta_m, nu_m, ref)
        elif self._sample_due and first:
            self._sample_due = False
            eta_m, nu_m = (eta, nu) if self.noise is None else self.noise.measure(eta, nu)
            ref = self.reference.evaluate(t)
            zeta = self._zeta.copy()
            tau, zeta_dot = self.controller.evaluate(eta_m, nu_m, zeta, *ref)
            self._u, feasible = self.allocator.allocate(tau)
            if self.controller.anti_windup:
                zeta_dot = self.controller.integrator_rate(zeta_dot, zeta, not feasible, eta_m)
            self._tau, self._zeta_dot = tau, zeta_dot
            self._zeta = zeta + self.period * zeta_dot
            self._held_zeta = zeta
        if self._u is None:
            raise RuntimeError("sampled controller called before its first sample")
        if first:
            self._last = (t, eta.copy(), nu.copy(), self._held_zeta, self.reference.evaluate(t))
        return self._u, self._zero[:0]

    def write_row(self, record: RunRecord, row: int) -> None:
        """Log the reference, error, τc, z and the controller's energy of the step's first
        call (true state)."""
        assert self._last is not None
        t, eta, nu, zeta, (eta_ref, eta_ref_dot, _) = self._last
        record.eta_ref[row] = eta_ref
        record.error[row] = eta - eta_ref
        record.tau_c[row] = self._tau
        record.zeta[row, : self.nz] = zeta
        d_bar = self._zero if self.d_bar is None else self.d_bar(t)
        record.Hd[row] = self.controller.energy(eta, nu, zeta, eta_ref, eta_ref_dot, d_bar)
