"""MIMO nonlinear PID in NED with restoring-force compensation (a baseline to compare with).

Fossen (2021), *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed.,
ch. 15 ("MIMO nonlinear PID control"; docs/equations.md §10):

    τ = g(η) − Jᵀ(η) (K_p η̃ + K_d η̃̇ + K_i z)  [+ M J⁻¹(η) η̈*]            (PID)
    ż = η̃                                                                (integral)

with η̃ = η − η*(t) (continuous heading), η̃̇ = J(η)ν − η̇*, z = ∫η̃ dt and g(η) the
restoring force (zero in the horizontal plane).  The feed-forward term is the
reference acceleration mapped through the design model's inertia, as ArduSub-style
autopilots do when given a trajectory; it is off unless asked for.

Anti-windup (conditional integration): :meth:`PidController.integrator_rate` returns
ż_i = 0 on each axis i whose integral term pushes further into saturation while the
thrusters saturate (sign η̃_i = sign (K_i z)_i), ż_i = η̃_i otherwise.  The closed loop
asks the allocator whether the command was feasible and passes that flag.

Pure numpy: the plant (design model) needs ``n``, ``M`` and ``G(eta)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from marine_pbc.control.gains import spd_matrix
from marine_pbc.errors import GainError
from marine_pbc.physics import kinematics as kin

DEFAULT_OMEGA_N = 1.0
"""Natural frequency [rad/s] of the tuned default gains of PID and backstepping: well
above the paper's references (circle of period 75 s: 0.08 rad/s; sinusoid of period
20 s: 0.31 rad/s), so they are tracked, while a 1 m error asks only M·ω_n²·1 m of force
(≈ the vehicle's mass in newtons)."""


ROLL_PITCH_OMEGA_N = 2.0
"""Natural frequency [rad/s] of the default roll and pitch gains (n = 6). The law
cancels the restoring moments g(η), so K_p = mᵢ ω_n² is all that holds the vehicle
level; at 1 rad/s that is 0.37 N m/rad for the BlueROV2's pitch, less than the
hydrodynamic coupling moments of its survey turns, which tipped it over (pitch to 90°,
divergence at 103 s of ``bluerov2_survey_gauss_markov``). At 2 rad/s its attitude stays
within 9° there (the IDA-PBC gains of the BlueROV2 scenarios use 2 1/s for rotations)."""


@dataclass(frozen=True, eq=False)
class PidGains:
    """K_p, K_d (n × n, SPD), K_i (n × n, SPSD: zero for a PD law), feed-forward and
    anti-windup flags (the closed loop applies :meth:`PidController.integrator_rate` while
    the thrusters saturate when ``anti_windup``)."""

    K_p: np.ndarray
    K_d: np.ndarray
    K_i: np.ndarray
    feed_forward: bool = False
    anti_windup: bool = False

    @classmethod
    def from_diagonals(cls, K_p, K_d, K_i, feed_forward: bool = False,
                       anti_windup: bool = False) -> PidGains:
        n = len(K_p)
        return cls(spd_matrix("K_p", K_p, n), spd_matrix("K_d", K_d, n),
                   spd_matrix("K_i", K_i, n, semi=True),
                   bool(feed_forward), bool(anti_windup))

    @classmethod
    def tuned(cls, plant: Any, *, omega_n: float | None = None, zeta: float = 1.0,
              **given: Any) -> PidGains:
        """Defaults by pole placement on each decoupled axis of the design model
        (Fossen 2021, §15.3): with mᵢ = Mᵢᵢ, natural frequency ω_n and relative damping ζ,

            K_p = mᵢ ω_n²,   K_d = 2 ζ ω_n mᵢ,   K_i = (ω_n / 10) K_p,

        so the linearized axis mᵢ ẍ + (dᵢ + K_d) ẋ + K_p x + K_i ∫x = 0 has its PD part
        critically damped (or more, by the vehicle's own damping dᵢ) and a slow integrator.
        ω_n is ``omega_n`` (default :data:`DEFAULT_OMEGA_N`) on every axis except roll and
        pitch (n = 6), which get :data:`ROLL_PITCH_OMEGA_N` unless ``omega_n`` is given.
        ``given`` (K_p, K_d, K_i, feed_forward, anti_windup) overrides the defaults.
        """
        m = np.diag(np.asarray(plant.M, dtype=float))
        w = np.full(m.size, DEFAULT_OMEGA_N if omega_n is None else float(omega_n))
        if omega_n is None and m.size == 6:
            w[3:5] = ROLL_PITCH_OMEGA_N
        K_p = m * w**2
        mats = {"K_p": np.diag(K_p), "K_d": np.diag(2.0 * zeta * w * m),
                "K_i": np.diag(w / 10.0 * K_p)}
        mats.update(given)
        return cls(**mats)

    def __post_init__(self) -> None:
        n = np.shape(self.K_p)[0]
        object.__setattr__(self, "K_p", spd_matrix("K_p", self.K_p, n))
        object.__setattr__(self, "K_d", spd_matrix("K_d", self.K_d, n))
        object.__setattr__(self, "K_i", spd_matrix("K_i", self.K_i, n, semi=True))

    @property
    def n(self) -> int:
        return self.K_p.shape[0]


class PidController:
    """MIMO nonlinear PID (see the module docstring for the law and its source).

    Parameters
    ----------
    plant : the design model (``n``, ``M``, ``G(eta)``).
    gains : :class:`PidGains` of size ``plant.n``.

    The controller's own state is z = ∫η̃ (``n_states = n``).
    """

    def __init__(self, plant: Any, gains: PidGains) -> None:
        if gains.n != plant.n:
            raise GainError("K_p", f"gains are {gains.n}×{gains.n} but the plant has n = {plant.n}")
        self.plant = plant
        self.gains = gains
        self.n = int(plant.n)
        self.n_states = self.n
        self.anti_windup = bool(gains.anti_windup)
        self.M = np.array(plant.M, dtype=float)

    def evaluate(
        self,
        eta: np.ndarray,
        nu: np.ndarray,
        z: np.ndarray,
        eta_ref: np.ndarray,
        eta_ref_dot: np.ndarray,
        eta_ref_ddot: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Control force τ (PID) and the integrator rate ż = η̃ (no saturation).

        Shapes: all (n,). Returns ``(tau, z_dot)``.
        """
        g = self.gains
        J = kin.J(eta)  # (n, n)
        eta_tilde = eta - eta_ref  # (n,) η̃
        eta_tilde_dot = J @ nu - eta_ref_dot  # (n,) η̃̇ = Jν − η̇*
        tau = self.plant.G(eta) - J.T @ (g.K_p @ eta_tilde + g.K_d @ eta_tilde_dot + g.K_i @ z)
        if g.feed_forward:
            tau = tau + self.M @ (kin.J_inv(eta) @ eta_ref_ddot)  # M J⁻¹ η̈*
        return tau, eta_tilde

    def integrator_rate(self, eta_tilde: np.ndarray, z: np.ndarray, saturated: bool,
                        eta: np.ndarray) -> np.ndarray:
        """ż with conditional-integration anti-windup.

        While ``saturated``, integration stops on each axis whose integral force
        −Jᵀ K_i z would grow in magnitude (η̃ᵢ of the same sign as (K_i z)ᵢ); it
        continues on axes where it unwinds.  Unsaturated: ż = η̃.
        """
        if not saturated:
            return eta_tilde
        grows = np.sign(eta_tilde) == np.sign(self.gains.K_i @ z)
        return np.where(grows, 0.0, eta_tilde)

    def energy(self, eta, nu, z, eta_ref, eta_ref_dot, d_bar=None) -> float:
        """PID has no closed-loop energy function: NaN (logged where IDA-PBC logs H_d)."""
        return float("nan")
