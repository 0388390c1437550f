"""Backstepping / Slotine–Li passivity-based tracking (a baseline to compare with).

Fossen (2021), *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed.,
ch. 16, and Slotine & Li, *Applied Nonlinear Control* (1991), §9.2 (docs/equations.md §10).
With η̃ = η − η*(t), a matrix Λ = Λᵀ > 0 and, for integral action, z = ∫η̃ dt:

    e   = η̃            (no integral action)     e = η̃ + Λ z   (integral action)
    s   = ė + Λ e                                (sliding variable)
    η̇_r = η̇* − Λ e   (plain)        η̇_r = η̇* − 2Λη̃ − Λ²z   (integral)
    ν_r = J⁻¹(η) η̇_r,     ν̇_r = (d/dt J⁻¹) η̇_r + J⁻¹ η̈_r,
    η̈_r = η̈* − Λ η̃̇       (plain)        η̈_r = η̈* − 2Λη̃̇ − Λ²η̃   (integral)
    τ   = M ν̇_r + C(ν) ν_r + D(ν) ν_r + g(η) − Jᵀ K_d s − Jᵀ K_p e.

In either case s = Jν − η̇_r and ė = s − Λe.  With s_ν = J⁻¹s = ν − ν_r the body model
gives M ṡ_ν = −(C(ν) + D(ν) + Jᵀ K_d J) s_ν − Jᵀ K_p e (+ the disturbance), so the
Lyapunov function

    V = ½ sᵀ M*(η) s + ½ eᵀ K_p e,      M* = J⁻ᵀ M J⁻¹,

decreases along the closed loop without disturbance (C = −Cᵀ):

    V̇ = −s_νᵀ (D(ν) + Jᵀ K_d J) s_ν − eᵀ K_p Λ e ≤ 0   (K_p Λ symmetric, e.g. diagonal).

With integral action a constant disturbance is absorbed by a constant z at η̃ = 0.

Pure numpy: the plant (design model) needs ``n``, ``M``, ``C(nu)``, ``D(nu)``, ``G(eta)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from marine_pbc.control.gains import spd_matrix
from marine_pbc.control.pid import DEFAULT_OMEGA_N
from marine_pbc.errors import GainError
from marine_pbc.physics import kinematics as kin


@dataclass(frozen=True, eq=False)
class BacksteppingGains:
    """Λ, K_d, K_p (n × n, SPD, K_p Λ symmetric) and whether to add integral action."""

    Lambda: np.ndarray
    K_d: np.ndarray
    K_p: np.ndarray
    integral: bool = False

    def __post_init__(self) -> None:
        n = np.shape(self.Lambda)[0]
        for name in ("Lambda", "K_d", "K_p"):
            object.__setattr__(self, name, spd_matrix(name, getattr(self, name), n))
        KpL = self.K_p @ self.Lambda
        if not np.allclose(KpL, KpL.T, rtol=0, atol=1e-12 * max(1.0, np.abs(KpL).max())):
            raise GainError("K_p", "K_p Λ must be symmetric (e.g. both diagonal) for V̇ ≤ 0")

    @classmethod
    def tuned(cls, plant: Any, *, omega_n: float | None = None, **given: Any
              ) -> BacksteppingGains:
        """Defaults tuned on the design model: with mᵢ = Mᵢᵢ and ω_n
        (:data:`marine_pbc.control.pid.DEFAULT_OMEGA_N`),

            Λ = ω_n I,   K_d = 2 ω_n diag(mᵢ),   K_p = ω_n² diag(mᵢ),

        so each decoupled axis of mᵢ ṡ = −(dᵢ + K_d) s − K_p e, ė = s − Λe has its poles
        near −ω_n (Λ and K_p diagonal: K_p Λ symmetric).  ``given`` (Lambda, K_d, K_p,
        integral) overrides the defaults.
        """
        w = DEFAULT_OMEGA_N if omega_n is None else omega_n
        m = np.diag(np.asarray(plant.M, dtype=float))
        mats = {"Lambda": w * np.eye(len(m)), "K_d": np.diag(2.0 * w * m),
                "K_p": np.diag(w**2 * m)}
        mats.update(given)
        return cls(**mats)

    @classmethod
    def from_diagonals(cls, Lambda, K_d, K_p, integral: bool = False) -> BacksteppingGains:
        return cls(np.diag(Lambda), np.diag(K_d), np.diag(K_p), bool(integral))

    @property
    def n(self) -> int:
        return self.Lambda.shape[0]


class BacksteppingController:
    """Slotine–Li / backstepping tracking law (see the module docstring).

    Parameters
    ----------
    plant : the design model.
    gains : :class:`BacksteppingGains` of size ``plant.n``.

    The controller's own state is z = ∫η̃ with integral action (``n_states = n``), none
    otherwise (``n_states = 0``; ``z`` is then an empty array).
    """

    def __init__(self, plant: Any, gains: BacksteppingGains) -> None:
        if gains.n != plant.n:
            raise GainError("Lambda",
                            f"gains are {gains.n}×{gains.n} but the plant has n = {plant.n}")
        self.plant = plant
        self.gains = gains
        self.n = int(plant.n)
        self.n_states = self.n if gains.integral else 0
        self.anti_windup = False  # the Lyapunov argument needs the true integral
        self.M = np.array(plant.M, dtype=float)

    def _errors(self, eta, nu, z, eta_ref, eta_ref_dot):
        """(η̃, η̃̇, e, ė, J, J⁻¹, η̇_r) at the state."""
        L = self.gains.Lambda
        J, J_inv = kin.J(eta), kin.J_inv(eta)
        eta_tilde = eta - eta_ref  # (n,) η̃
        eta_tilde_dot = J @ nu - eta_ref_dot  # (n,) η̃̇
        if self.gains.integral:
            e = eta_tilde + L @ z  # (n,) e = η̃ + Λz
            e_dot = eta_tilde_dot + L @ eta_tilde  # ė = η̃̇ + Λη̃  (ż = η̃)
        else:
            e, e_dot = eta_tilde, eta_tilde_dot
        eta_r_dot = eta_ref_dot - L @ e - (L @ eta_tilde if self.gains.integral else 0.0)
        return eta_tilde, eta_tilde_dot, e, e_dot, J, J_inv, eta_r_dot

    def virtual_velocity(
        self, eta, nu, z, eta_ref, eta_ref_dot, eta_ref_ddot
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(ν_r, ν̇_r, s, e): the virtual reference velocity and its analytic derivative
        along the flow (η̇ = Jν, ż = η̃), the sliding variable and the error. Shapes (n,)."""
        L = self.gains.Lambda
        eta_tilde, eta_tilde_dot, e, e_dot, J, J_inv, eta_r_dot = self._errors(
            eta, nu, z, eta_ref, eta_ref_dot)
        if self.gains.integral:  # η̈_r = η̈* − 2Λη̃̇ − Λ²η̃
            eta_r_ddot = eta_ref_ddot - 2.0 * L @ eta_tilde_dot - L @ (L @ eta_tilde)
        else:  # η̈_r = η̈* − Λη̃̇
            eta_r_ddot = eta_ref_ddot - L @ eta_tilde_dot
        nu_r = J_inv @ eta_r_dot  # ν_r = J⁻¹ η̇_r
        nu_r_dot = kin.J_inv_dot(eta, J @ nu) @ eta_r_dot + J_inv @ eta_r_ddot  # ν̇_r
        return nu_r, nu_r_dot, e_dot + L @ e, e  # s = ė + Λe = Jν − η̇_r

    def evaluate(
        self,
        eta: np.ndarray,
        nu: np.ndarray,
        z: np.ndarray,
        eta_ref: np.ndarray,
        eta_ref_dot: np.ndarray,
        eta_ref_ddot: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Control force τ and ż (= η̃ with integral action, empty otherwise). Shapes (n,)."""
        g, plant = self.gains, self.plant
        nu_r, nu_r_dot, s, e = self.virtual_velocity(eta, nu, z, eta_ref, eta_ref_dot,
                                                     eta_ref_ddot)
        J = kin.J(eta)
        tau = (
            self.M @ nu_r_dot  # M ν̇_r
            + (plant.C(nu) + plant.D(nu)) @ nu_r  # C(ν)ν_r + D(ν)ν_r
            + plant.G(eta)  # g(η)
            - J.T @ (g.K_d @ s)  # −Jᵀ K_d s
            - J.T @ (g.K_p @ e)  # −Jᵀ K_p e
        )
        eta_tilde = eta - eta_ref
        return tau, (eta_tilde if g.integral else eta_tilde[:0])

    def integrator_rate(self, eta_tilde, z, saturated, eta):
        """ż = η̃ (no anti-windup: the Lyapunov argument needs the true integral)."""
        return eta_tilde if self.gains.integral else eta_tilde[:0]

    def sliding(self, eta, nu, z, eta_ref, eta_ref_dot) -> np.ndarray:
        """The sliding variable s = ė + Λe. Shape (n,)."""
        _, _, e, e_dot, _, _, _ = self._errors(eta, nu, z, eta_ref, eta_ref_dot)
        return e_dot + self.gains.Lambda @ e

    def energy(self, eta, nu, z, eta_ref, eta_ref_dot, d_bar=None) -> float:
        """Lyapunov function V = ½ sᵀ M*(η) s + ½ eᵀ K_p e (logged where IDA-PBC logs H_d;
        ``d_bar`` is not used)."""
        _, _, e, e_dot, _, J_inv, _ = self._errors(eta, nu, z, eta_ref, eta_ref_dot)
        s = e_dot + self.gains.Lambda @ e
        s_nu = J_inv @ s  # J⁻¹ s, so ½ sᵀ M* s = ½ s_νᵀ M s_ν
        return float(0.5 * s_nu @ self.M @ s_nu + 0.5 * e @ self.gains.K_p @ e)
