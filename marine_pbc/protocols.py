"""The interfaces between the layers, in one place (structural :class:`typing.Protocol` s).

Each names what one part of the loop needs from another, so that a user's own class fits
without inheriting from ours.  The names do not clash with the concrete classes that
satisfy them (``tests/test_public_names.py``):

- :class:`PlantModel`: :class:`marine_pbc.physics.vehicle.Plant`;
- :class:`Controller`: ``IdaPbcController``, ``PidController``, ``BacksteppingController``
  (:mod:`marine_pbc.control`);
- :class:`UserController`: a user's controller in Python (``marine_pbc.control.external``;
  ``SampledLaw`` puts every built-in controller behind it);
- :class:`ReferenceTrajectory`: the trajectories of :mod:`marine_pbc.guidance`;
- :class:`ThrustAllocator`: :class:`marine_pbc.actuation.allocation.Allocator`;
- :class:`MeasurementModel`: :class:`marine_pbc.navigation.noise.MeasurementNoise`;
- :class:`DisturbanceModel`: the terms of :mod:`marine_pbc.physics.disturbances`;
- :class:`CurrentModel`: the currents of :mod:`marine_pbc.physics.currents`;
- :class:`ControlHook`: ``ClosedLoop`` (:mod:`marine_pbc.control.closed_loop`) and
  ``OpenLoop`` (:mod:`marine_pbc.sim.mujoco.simulator`).

This module imports nothing of the package, so every layer may use it
(docs/architecture.md).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

__all__ = [
    "ControlHook",
    "Controller",
    "CurrentModel",
    "DisturbanceModel",
    "MeasurementModel",
    "PlantModel",
    "ReferenceTrajectory",
    "ThrustAllocator",
    "UserController",
]

Evaluation = tuple[np.ndarray, np.ndarray, np.ndarray]
"""``(eta_ref, eta_ref_dot, eta_ref_ddot)``."""


class PlantModel(Protocol):
    """What a controller needs from a vehicle model (paper eq. 13)."""

    n: int
    M: np.ndarray  # (n, n) constant total inertia M_RB + M_A, SPD

    def C(self, nu: np.ndarray) -> np.ndarray: ...  # (n, n) Coriolis–centripetal, skew

    def D(self, nu: np.ndarray) -> np.ndarray: ...  # (n, n) damping, positive definite

    def G(self, eta: np.ndarray) -> np.ndarray: ...  # (n,) restoring force, = Jᵀ∇V

    def grad_V(self, eta: np.ndarray) -> np.ndarray: ...  # (n,) ∇V


class Controller(Protocol):
    """What the closed loop needs from a controller (IDA-PBC, PID, backstepping)."""

    n: int
    """Degrees of freedom (size of η, ν, τ)."""
    n_states: int
    """Size of the controller's own state z (integrated by the simulator or Euler)."""
    anti_windup: bool
    """Whether :meth:`integrator_rate` replaces ż while the thrusters saturate."""

    def evaluate(self, eta: np.ndarray, nu: np.ndarray, z: np.ndarray, eta_ref: np.ndarray,
                 eta_ref_dot: np.ndarray, eta_ref_ddot: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """The control force τ (n,) and ż (n_states,)."""
        ...

    def energy(self, eta: np.ndarray, nu: np.ndarray, z: np.ndarray, eta_ref: np.ndarray,
               eta_ref_dot: np.ndarray, d_bar: np.ndarray | None = None) -> float:
        """The controller's energy function at the true state (NaN if it has none)."""
        ...

    def integrator_rate(self, z_dot: np.ndarray, z: np.ndarray, saturated: bool,
                        eta: np.ndarray) -> np.ndarray:
        """ż given the allocator's saturation flag (used only when ``anti_windup``)."""
        ...


class UserController(Protocol):
    """A controller written by a user: the measured state and the reference in, τ out.

    Called once per sample of a ``sampled`` loop (on the fast path too: C integrates
    between samples); the returned τ (n,) [N, N m] is held until the next sample.
    Optional: ``reset()`` (a run starts) and ``energy(t, eta, nu, eta_ref, eta_ref_dot)``
    (logged as ``Hd``).  See ``marine_pbc.control.external`` and the README's Python API.
    """

    def compute(self, t: float, eta: np.ndarray, nu: np.ndarray, eta_ref: np.ndarray,
                eta_ref_dot: np.ndarray, eta_ref_ddot: np.ndarray) -> np.ndarray:
        """τ (n,) at time ``t`` [s] from the measured η, ν and the reference η*, η̇*, η̈*."""
        ...


class ReferenceTrajectory(Protocol):
    """What the controller needs from a reference trajectory."""

    @property
    def n(self) -> int:
        """Number of generalized coordinates (3 or 6)."""
        ...

    def evaluate(self, t: float) -> Evaluation:
        """Return ``(eta_ref, eta_ref_dot, eta_ref_ddot)`` at time ``t`` [s]."""
        ...


class ThrustAllocator(Protocol):
    """What the closed loop needs from a thrust allocator."""

    def allocate(self, tau: np.ndarray) -> tuple[np.ndarray, bool]:
        """Thruster commands u (m,) for the force τ (n,), and whether τ was feasible."""
        ...


class MeasurementModel(Protocol):
    """What the closed loop needs from a measurement model (fed to the controller only)."""

    def measure(self, eta: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The measured (η, ν)."""
        ...


class DisturbanceModel(Protocol):
    """What the simulators need from a disturbance term."""

    @property
    def n(self) -> int:
        """Number of generalized axes (3 or 6)."""
        ...

    def wrench(self, t: float, eta: np.ndarray, t_window: float | None = None) -> np.ndarray:
        """Body-frame generalized force τd (n,) at time ``t`` and pose ``eta``.

        On/off windows are tested at ``t_window`` (default ``t``), the start of the
        current step.
        """
        ...


class CurrentModel(Protocol):
    """What the simulators need from a current."""

    def table(self, t: np.ndarray, t_step: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """(v_c^n (N, 3), v̇_c^n (N, 3)) at times ``t`` of steps starting at ``t_step``."""
        ...


class ControlHook(Protocol):
    """What the simulator calls at every callback call.

    ``n_states`` integrator states z (the controller's ζ) are integrated by
    MuJoCo as activations of force-free integrator actuators: the hook returns
    their derivative.
    """

    n_states: int

    def reset(self, z0: np.ndarray | None) -> None:
        """Forget everything held from a previous run; ``z0`` the initial states (or None)."""
        ...

    def begin_step(self, k: int, t: float) -> None:
        """Called before step k (and before the final evaluation, k = steps) at time t.

        The next call is the first of that step, at the state of time t exactly;
        sampled controllers and measurement noise use it to know a sample is due.
        """
        ...

    def __call__(
        self, t: float, eta: np.ndarray, nu: np.ndarray, z: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return (thruster commands (m,), ż (n_states,)) at time t and state (η, ν, z)."""
        ...

    def write_row(self, record: Any, row: int) -> None:
        """Store the controller-side values of the last call in row ``row`` of ``record``
        (a :class:`marine_pbc.record.RunRecord`; typed ``Any`` so that this module stays
        below every layer)."""
        ...
