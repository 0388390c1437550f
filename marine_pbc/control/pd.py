"""MIMO nonlinear PD in NED with restoring-force compensation, no integral action (a baseline).

Fossen (2021), *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed.,
§15.3 (the PID law of :mod:`marine_pbc.control.pid` without its integral term):

    τ = g(η) − Jᵀ(η) (K_p η̃ + K_d η̃̇)  [+ M J⁻¹(η) η̈*]                    (PD)

with η̃ = η − η*(t) (continuous heading), η̃̇ = J(η)ν − η̇* and g(η) the restoring force.
Without integral action a constant disturbance leaves a steady offset η̃ = −K_p⁻¹ J⁻ᵀ d
(in the horizontal plane); the controller has no state of its own (``n_states = 0``).

Energy: NaN, as for PID.  For regulation (η̇* = 0) V = ½ η̃̇ᵀ J⁻ᵀ M J⁻¹ η̃̇ + ½ η̃ᵀ K_p η̃ is
the textbook Lyapunov function, but it is not one for tracking nor with the vehicle's
Coriolis and damping terms left uncancelled, so the PD law logs no energy where IDA-PBC
logs H_d.

Pure numpy: the plant (design model) needs ``n``, ``M`` and ``G(eta)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from marine_pbc.control.gains import spd_matrix
from marine_pbc.control.pid import PidGains
from marine_pbc.errors import GainError
from marine_pbc.physics import kinematics as kin


@dataclass(frozen=True, eq=False)
class PdGains:
    """K_p, K_d (n × n, SPD) and the feed-forward flag."""

    K_p: np.ndarray
    K_d: np.ndarray
    feed_forward: bool = False

    @classmethod
    def tuned(cls, plant: Any, *, omega_n: float | None = None, zeta: float = 1.0,
              **given: Any) -> PdGains:
        """K_p and K_d of :meth:`marine_pbc.control.pid.PidGains.tuned` (pole placement on
        each decoupled axis: K_p = mᵢ ω_n², K_d = 2 ζ ω_n mᵢ); ``given`` (K_p, K_d,
        feed_forward) overrides them."""
        pid = PidGains.tuned(plant, omega_n=omega_n, zeta=zeta)
        mats = {"K_p": pid.K_p, "K_d": pid.K_d}
        mats.update(given)
        return cls(**mats)

    def __post_init__(self) -> None:
        n = np.shape(self.K_p)[0]
        object.__setattr__(self, "K_p", spd_matrix("K_p", self.K_p, n))
        object.__setattr__(self, "K_d", spd_matrix("K_d", self.K_d, n))
        object.__setattr__(self, "feed_forward", bool(self.feed_forward))

    @property
    def n(self) -> int:
        return self.K_p.shape[0]


class PdController:
    """MIMO nonlinear PD (see the module docstring for the law).

    Parameters
    ----------
    plant : the design model (``n``, ``M``, ``G(eta)``).
    gains : :class:`PdGains` of size ``plant.n``.
    """

    def __init__(self, plant: Any, gains: PdGains) -> None:
        if gains.n != plant.n:
            raise GainError("K_p", f"gains are {gains.n}×{gains.n} but the plant has n = {plant.n}")
        self.plant = plant
        self.gains = gains
        self.n = int(plant.n)
        self.n_states = 0
        self.anti_windup = False  # nothing to wind up
        self.M = np.array(plant.M, dtype=float)

    def evaluate(self, eta: np.ndarray, nu: np.ndarray, z: np.ndarray, eta_ref: np.ndarray,
                 eta_ref_dot: np.ndarray, eta_ref_ddot: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Control force τ (PD), shape (n,), and ż (empty: no state)."""
        g = self.gains
        J = kin.J(eta)  # (n, n)
        eta_tilde = eta - eta_ref  # (n,) η̃
        eta_tilde_dot = J @ nu - eta_ref_dot  # (n,) η̃̇ = Jν − η̇*
        tau = self.plant.G(eta) - J.T @ (g.K_p @ eta_tilde + g.K_d @ eta_tilde_dot)
        if g.feed_forward:
            tau = tau + self.M @ (kin.J_inv(eta) @ eta_ref_ddot)  # M J⁻¹ η̈*
        return tau, eta_tilde[:0]

    def integrator_rate(self, z_dot: np.ndarray, z: np.ndarray, saturated: bool,
                        eta: np.ndarray) -> np.ndarray:
        """ż: empty (never called: ``anti_windup`` is False)."""
        return z_dot[:0]

    def energy(self, eta, nu, z, eta_ref, eta_ref_dot, d_bar=None) -> float:
        """No energy function for the tracking PD law (module docstring): NaN."""
        return float("nan")
