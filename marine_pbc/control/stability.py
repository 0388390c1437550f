"""The dissipation inequality behind Properties 2 and 3, eq. (52), as numbers.

Along the closed loop (41) with τd = d̄ + d(t) (d̄ constant, body frame),

    Ḣ_d = ∇H_dᵀ sym(F) ∇H_d + ∇_p̃H_dᵀ d(t),
    sym(F) = blockdiag(sym S11, sym S22, sym S33)                           (52)

since the off-diagonal blocks of F (J, −Jᵀ, −S33ᵀ, S33) cancel in the symmetric part.
With λ = minᵢ λ_min(−sym Sᵢᵢ) > 0 and Young's inequality
|∇_p̃H_d| |d| ≤ (λ/2) |∇_p̃H_d|² + |d|² / (2λ):

    Ḣ_d ≤ −(λ/2) |∇H_d|² + |d(t)|² / (2λ).

The gradients are ∇_η̃H_d = 2K_d η̃, ∇_p̃H_d = M⁻¹p̃, ∇_ζH_d = K_I(ζ − α), so
|∇H_d|² ≥ c H_d with c = min(4 λ_min(K_d), 2 / λ_max(M), 2 λ_min(K_I)), hence

    Ḣ_d ≤ −β H_d + δ,   β = λc/2,   δ = sup|d|² / (2λ),

and by the comparison lemma, for t ≥ t₀,

    H_d(t) ≤ e^{−β(t−t₀)} H_d(t₀) + (δ/β)(1 − e^{−β(t−t₀)}).

With d = 0 this is Property 2's exponential decay; with bounded d it is
Property 3's boundedness as an explicit bound.  The constants follow the
paper's argument for (52); the paper's own constants (garbled in the text
extraction) are not reproduced.
Since Vd = η̃ᵀK_dη̃ ≤ H_d, the bound also bounds the pose error:
|η̃| ≤ √(H_d / λ_min(K_d)).  For the paper's gains the bound is valid but very
conservative: on the Property 3 run (disturbance (54)) it allows |η̃| up to
≈ 5 km where the largest error is 0.33 m (λ = 0.3 and λ_max(M) ≈ 412 kg make
β = 7.3e-4 1/s small).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marine_pbc.control.ida_pbc import Gains


def _sym(S: np.ndarray) -> np.ndarray:
    return 0.5 * (S + S.T)


@dataclass(frozen=True)
class DissipationConstants:
    """λ, c and β of the inequality (52) for given gains and inertia M."""

    lam: float
    """λ = minᵢ λ_min(−sym Sᵢᵢ): the damping the interconnection F injects."""
    c: float
    """c with |∇H_d|² ≥ c H_d."""

    @property
    def beta(self) -> float:
        """Decay rate β = λc/2 of H_d [1/s]."""
        return 0.5 * self.lam * self.c

    def rate_bound(self, grad_sq: float | np.ndarray, d_sq: float | np.ndarray):
        """Right side −(λ/2)|∇H_d|² + |d|²/(2λ) of the gradient form of (52)."""
        return -0.5 * self.lam * np.asarray(grad_sq) + np.asarray(d_sq) / (2.0 * self.lam)

    def Hd_bound(self, t: np.ndarray, Hd0: float, d_sup: float) -> np.ndarray:
        """Comparison-lemma bound on H_d(t₀ + t) for t ≥ 0, given H_d(t₀) and sup|d|."""
        t = np.asarray(t, dtype=float)
        decay = np.exp(-self.beta * t)
        delta = d_sup**2 / (2.0 * self.lam)
        return decay * Hd0 + (delta / self.beta) * (1.0 - decay)


def dissipation_constants(gains: Gains, M: np.ndarray) -> DissipationConstants:
    """The constants of (52) for ``gains`` and the design inertia ``M`` (n × n, SPD)."""
    lam = min(float(np.linalg.eigvalsh(-_sym(S)).min()) for S in (gains.S11, gains.S22, gains.S33))
    c = min(
        4.0 * float(np.linalg.eigvalsh(_sym(gains.K_d)).min()),
        2.0 / float(np.linalg.eigvalsh(np.asarray(M, dtype=float)).max()),
        2.0 * float(np.linalg.eigvalsh(_sym(gains.K_I)).min()),
    )
    return DissipationConstants(lam=lam, c=c)
