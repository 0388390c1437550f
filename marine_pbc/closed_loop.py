"""The closed loop as a simulator control hook: reference → measurement → IDA-PBC → allocation.

Two modes:

- ``"continuous"``: the controller is evaluated at every integrator stage and ζ
  is an integrator state of the simulation (MuJoCo activations), so the closed
  loop is the paper's continuous-time system (41).  Measurement noise, if any,
  is drawn once per time step and held over the step's stages.
- ``"sampled"``: a digital controller at a fixed period T (an integer multiple
  of dt).  At each sample the state is measured (noise drawn), τc and ζ̇ are
  computed, the thruster command is held (zero-order hold) until the next
  sample, and ζ advances by forward Euler, ζ ← ζ + T ζ̇.

Pure numpy: the objects it composes (controller, reference, allocator, noise)
do not know about MuJoCo either.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from marine_pbc.record import RunRecord


class Reference(Protocol):
    n: int

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


class Allocator(Protocol):
    def allocate(self, tau: np.ndarray) -> tuple[np.ndarray, bool]: ...


class Noise(Protocol):
    def measure(self, eta: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


MODES = ("continuous", "sampled")


class ClosedLoop:
    """IDA-PBC tracking with integral action closed around the simulated vehicle.

    Parameters
    ----------
    controller : :class:`marine_pbc.controller.IdaPbcController`.
    reference : object with ``evaluate(t) -> (η*, η̇*, η̈*)``.
    allocator : object with ``allocate(τc) -> (u, feasible)``.
    mode : ``"continuous"`` or ``"sampled"``.
    steps_per_sample : sampled mode: the control period in time steps (T = k·dt).
    dt : the simulation time step [s].
    noise : measurement noise (``measure(η, ν)``), fed to the controller only.
    d_bar : the constant part d̄(t) of the body-frame disturbance, used only to log
        H_d with α = α(d̄) (eq. 49); ``None`` means d̄ = 0.

    The initial ζ is given to :meth:`Simulator.reset`, which passes it to
    :meth:`reset` (sampled mode) or to MuJoCo's integrator states (continuous).
    """

    def __init__(
        self,
        controller,
        reference: Reference,
        allocator: Allocator,
        *,
        mode: str = "continuous",
        dt: float,
        steps_per_sample: int = 1,
        noise: Noise | None = None,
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
        self.n_states = self.n if mode == "continuous" else 0
        self.period = dt * steps_per_sample
        self._every = steps_per_sample
        self.noise = noise
        self.d_bar = d_bar
        self._zero = np.zeros(self.n)
        self._last: tuple | None = None
        self.reset()

    @property
    def steps_per_sample(self) -> int:
        """Sampled mode: the control period in time steps (1 in continuous mode)."""
        return self._every

    # -- hook protocol -------------------------------------------------------------------
    def reset(self, zeta0: np.ndarray | None = None) -> None:
        """Start again: ζ (sampled mode) from ``zeta0`` (zeros if None), nothing held.

        In continuous mode ζ lives in the simulator, which sets it on reset.
        """
        self._zeta = np.zeros(self.n) if zeta0 is None else np.array(zeta0, dtype=float)
        self._held_zeta = self._zeta.copy()
        self._noise_eta = np.zeros(self.n)
        self._noise_nu = np.zeros(self.n)
        self._sample_due = False
        self._first = False
        self._u = None
        self._tau = np.zeros(self.n)
        self._zeta_dot = np.zeros(self.n)
        self._last = None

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
            tau, zeta_dot = self.controller.evaluate(
                eta + self._noise_eta, nu + self._noise_nu, zeta, *ref
            )
            u, _ = self.allocator.allocate(tau)
            self._tau, self._zeta_dot, self._u = tau, zeta_dot, u
            if first:
                self._last = (t, eta.copy(), nu.copy(), zeta, ref)
            return u, zeta_dot

        # sampled: compute at the sample instants, hold in between
        if self._sample_due and first:
            self._sample_due = False
            eta_m, nu_m = (eta, nu) if self.noise is None else self.noise.measure(eta, nu)
            ref = self.reference.evaluate(t)
            zeta = self._zeta.copy()
            tau, zeta_dot = self.controller.evaluate(eta_m, nu_m, zeta, *ref)
            self._u, _ = self.allocator.allocate(tau)
            self._tau, self._zeta_dot = tau, zeta_dot
            self._zeta = zeta + self.period * zeta_dot
            self._held_zeta = zeta
        if self._u is None:
            raise RuntimeError("sampled controller called before its first sample")
        if first:
            self._last = (t, eta.copy(), nu.copy(), self._held_zeta, self.reference.evaluate(t))
        return self._u, self._zero[:0]

    def write_row(self, record: RunRecord, row: int) -> None:
        """Log the reference, error, τc, ζ and H_d of the step's first call (true state)."""
        assert self._last is not None
        t, eta, nu, zeta, (eta_ref, eta_ref_dot, _) = self._last
        record.eta_ref[row] = eta_ref
        record.error[row] = eta - eta_ref
        record.tau_c[row] = self._tau
        record.zeta[row] = zeta
        d_bar = self._zero if self.d_bar is None else self.d_bar(t)
        alpha = self.controller.alpha(d_bar)
        record.Hd[row] = self.controller.Hd(eta, nu, zeta, eta_ref, eta_ref_dot, alpha)
