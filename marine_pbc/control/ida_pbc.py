r"""IDA-PBC trajectory-tracking controller with integral action (Donaire, Romero & Perez 2017).

Plant (paper eqs. 12–13, body-fixed port-Hamiltonian form 17–19, p = Mν)::

    η̇ = J(η) ν,    M ν̇ + C(ν)ν + D(ν)ν + G(η) = τc + τd,    G = Jᵀ∇V  (A1)

Errors η̃ = η − η*(t), p̃ = p − p*, with (46)::

    p* = M J⁻¹ S11 ∇Vd + M K_I (ζ − α) + M J⁻¹ η̇*

Control law (39), with M⁻¹p = ν and J₂ = C(ν) + D(ν)::

    τc = Jᵀ∇V + J₂ν + d/dt(M J⁻¹) S11 ∇Vd + M J⁻¹ S11 ∇²Vd (Jν − η̇*)
         + M K_I ζ̇ + d/dt(M J⁻¹) η̇* + M J⁻¹ η̈* − Jᵀ∇Vd + S22 ν
         − S22 J⁻¹ S11 ∇Vd − S22 J⁻¹ η̇* − (S22 + S33ᵀ) K_I ζ

Integral action (40)::

    ζ̇ = −Jᵀ∇Vd + S33 [ν − J⁻¹ S11 ∇Vd − J⁻¹ η̇*]

Closed loop, Property 1 (41), obtained with the choices S12 = S13 = J(η) and
S23 = −S33ᵀ in the target structure (34), for τd = d̄ (constant, body frame) + d(t)::

    d/dt [η̃]   [ S11   J     J    ]          [ 0    ]
         [p̃] = [ −Jᵀ   S22   −S33ᵀ] ∇H_d  +  [ d(t) ]
         [ζ]   [ −Jᵀ   S33   S33  ]          [ 0    ]

    H_d = ½ p̃ᵀ M⁻¹ p̃ + Vd(η̃) + ½ (ζ − α)ᵀ K_I (ζ − α)                     (42)
    ∇H_d = (∇Vd, M⁻¹p̃, K_I (ζ − α))
    α = K_I⁻¹ (S22 + S33ᵀ)⁻¹ d̄                                              (49)

The symmetric part of the interconnection matrix is
blockdiag(½(S11 + S11ᵀ), ½(S22 + S22ᵀ), ½(S33 + S33ᵀ)) (the J and S33 blocks are
skew), so with d(t) = 0, Ḣ_d = ∇H_dᵀ blockdiag(...) ∇H_d ≤ 0 (Property 2).
Conditions (36)–(38) and after (40): S11 + S11ᵀ < 0, S22 + S22ᵀ < 0,
S33 + S33ᵀ < 0, K_I = K_Iᵀ > 0, Vd with a strict minimum at η̃ = 0; here
Vd = η̃ᵀ K_d η̃ with K_d = K_dᵀ > 0. :class:`Gains` enforces all of them.

Notes
-----
* The paper writes Vd = η̃ᵀ K_d η̃ without a ½, so ∇Vd = 2 K_d η̃ and
  ∇²Vd = 2 K_d. This is used as written.
* Vd is a quadratic on ℝⁿ, so the heading error must be the difference of
  continuous (unwrapped) headings ψ − ψ*. Nothing here wraps an angle; a
  wrapped ψ would make the error jump by 2π.
* The term Jᵀ∇V of (39) is computed as ``plant.G(eta)``: equal by assumption
  A1, cheaper, and it cancels exactly the restoring force the plant applies.
* α depends on the unknown d̄ and appears only in p* and H_d (analysis
  coordinates); τc and ζ̇ do not depend on it.
* The controller is an oracle implementation: the code follows (39)–(40) term
  by term, in the paper's symbols.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from math import cos, degrees, sin
from typing import Any

import numpy as np

from marine_pbc.errors import GainError, ModelError, SingularityError
from marine_pbc.physics import kinematics as kin

SYMMETRY_RTOL = 1e-9
"""Relative tolerance on ‖K − Kᵀ‖_max / max(1, ‖K‖_max) for K_I and K_d.

Loose enough for matrices typed in YAML or built by products (rounding at
1e-16 relative), tight enough that any intended asymmetry is rejected."""

_GAIN_NAMES = ("S11", "S22", "S33", "K_I", "K_d")
_NEGATIVE_SYMMETRIC_PART = ("S11", "S22", "S33")
_SYMMETRIC_POSITIVE = ("K_I", "K_d")


@dataclass(frozen=True, eq=False)
class Gains:
    """Gains of the IDA-PBC controller, validated against the design conditions.

    Attributes
    ----------
    S11, S22, S33 : (n, n) arrays with S + Sᵀ negative definite (36)–(38);
        they need not be symmetric.
    K_I : (n, n) integral gain, symmetric positive definite.
    K_d : (n, n) potential gain of Vd = η̃ᵀ K_d η̃, symmetric positive definite.

    The stored arrays are read-only float copies; K_I and K_d are stored
    exactly symmetrized, ½(K + Kᵀ), after the symmetry check.

    Raises
    ------
    GainError
        Naming the offending matrix, if any matrix is not a finite square
        matrix of the common size or violates its condition.
    """

    S11: np.ndarray
    S22: np.ndarray
    S33: np.ndarray
    K_I: np.ndarray
    K_d: np.ndarray

    def __post_init__(self) -> None:
        n = None
        for name in _GAIN_NAMES:
            value = getattr(self, name)
            try:
                a = np.array(value, dtype=float)
            except (TypeError, ValueError):
                raise GainError(
                    name, f"expected a square matrix of numbers, got {value!r}"
                ) from None
            if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] == 0:
                raise GainError(name, f"expected a square matrix, got shape {a.shape}")
            if n is None:
                n = a.shape[0]
            elif a.shape[0] != n:
                raise GainError(name, f"has shape {a.shape}, expected ({n}, {n}) like S11")
            if not np.all(np.isfinite(a)):
                raise GainError(name, "must contain only finite numbers")
            if name in _NEGATIVE_SYMMETRIC_PART:
                eig = np.linalg.eigvalsh(a + a.T)
                if eig.max() >= 0.0:
                    raise GainError(
                        name,
                        f"{name} + {name}ᵀ must be negative definite, eigenvalues {_fmt(eig)}",
                    )
            else:
                asym = np.abs(a - a.T).max()
                if asym > SYMMETRY_RTOL * max(1.0, np.abs(a).max()):
                    raise GainError(name, f"must be symmetric, max |{name} − {name}ᵀ| = {asym:.3g}")
                a = 0.5 * (a + a.T)
                eig = np.linalg.eigvalsh(a)
                if eig.min() <= 0.0:
                    raise GainError(name, f"must be positive definite, eigenvalues {_fmt(eig)}")
            a.flags.writeable = False
            object.__setattr__(self, name, a)

    @property
    def n(self) -> int:
        """Number of degrees of freedom (size of every gain matrix)."""
        return self.S11.shape[0]

    @classmethod
    def from_diagonals(
        cls,
        S11: Sequence[float],
        S22: Sequence[float],
        S33: Sequence[float],
        K_I: Sequence[float],
        K_d: Sequence[float],
    ) -> Gains:
        """Diagonal gains from their diagonals, e.g. ``S11=[-0.3, -0.3, -1]``."""
        mats = {}
        for name, diag in zip(_GAIN_NAMES, (S11, S22, S33, K_I, K_d), strict=True):
            try:
                d = np.array(diag, dtype=float)
            except (TypeError, ValueError):
                raise GainError(name, f"expected a list of numbers, got {diag!r}") from None
            if d.ndim != 1:
                raise GainError(name, f"expected a list of diagonal entries, got shape {d.shape}")
            mats[name] = np.diag(d)
        return cls(**mats)

    @classmethod
    def paper(cls) -> Gains:
        """The case-study gains of the paper's section 5 (3 DOF: surge, sway, yaw)."""
        return cls.from_diagonals(
            S11=[-0.3, -0.3, -1.0],
            S22=[-30.0, -40.0, -40.0],
            S33=[-5.0, -5.0, -1.0],
            K_I=[0.5, 0.5, 0.5],
            K_d=[0.3, 0.5, 0.1],
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Gains):
            return NotImplemented
        return all(np.array_equal(getattr(self, k), getattr(other, k)) for k in _GAIN_NAMES)

    def __hash__(self) -> int:
        return hash(tuple(getattr(self, k).tobytes() for k in _GAIN_NAMES))


def _fmt(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"


class IdaPbcController:
    """Tracking IDA-PBC with integral action, eqs. (39)–(40) of the paper.

    Parameters
    ----------
    plant : object with ``n``, ``M``, ``C(nu)``, ``D(nu)``, ``G(eta)``
        (:class:`~marine_pbc.protocols.PlantModel`).
    gains : :class:`Gains` of size ``plant.n``.
    singularity_margin : float
        In 6 DOF, :meth:`evaluate` refuses states with θ within this angle [rad]
        of ±π/2, i.e. |cos θ| < sin(margin). Must be in [0, π/2).

    Raises
    ------
    ModelError
        If ``plant.n`` is not 3 or 6 or ``plant.M`` is not an (n, n) SPD matrix.
    GainError
        If the gains do not have the plant's size (reported on ``S11``).
    """

    def __init__(
        self, plant: Any, gains: Gains, singularity_margin: float = float(np.deg2rad(5.0))
    ) -> None:
        n = int(plant.n)
        if n not in (3, 6):
            raise ModelError(f"plant.n must be 3 or 6, got {plant.n!r}")
        M = np.array(plant.M, dtype=float)
        if M.shape != (n, n) or not np.allclose(M, M.T, rtol=0.0, atol=1e-12 * np.abs(M).max()):
            raise ModelError(f"plant.M must be a symmetric ({n}, {n}) matrix, got shape {M.shape}")
        if np.linalg.eigvalsh(M).min() <= 0.0:
            raise ModelError("plant.M must be positive definite")
        if gains.n != n:
            raise GainError("S11", f"gains are {gains.n}×{gains.n} but the plant has n = {n}")
        if not 0.0 <= singularity_margin < np.pi / 2:
            raise ValueError(
                f"singularity_margin must be in [0, π/2) rad, got {singularity_margin}"
            )

        self.plant = plant
        self.gains = gains
        self.n = n
        self.n_states = n  # ζ, the integral action (40)
        self.anti_windup = False  # ζ̇ (40) is part of the closed loop (41) as it is
        self.singularity_margin = float(singularity_margin)
        self._sin_margin = sin(self.singularity_margin)

        # Constant matrices, all (n, n).
        self.M = M
        self.M_inv = np.linalg.inv(M)
        self.S11, self.S22, self.S33 = gains.S11, gains.S22, gains.S33
        self.K_I, self.K_d = gains.K_I, gains.K_d
        self.hess_Vd = 2.0 * gains.K_d  # ∇²Vd = 2 K_d (Vd = η̃ᵀ K_d η̃, no ½)
        self._S11_hess_Vd = self.S11 @ self.hess_Vd  # S11 ∇²Vd
        self._M_K_I = M @ gains.K_I  # M K_I
        self._S22_S33T = self.S22 + self.S33.T  # S22 + S33ᵀ = S22 − S23
        self._S22_S33T_K_I = self._S22_S33T @ gains.K_I  # (S22 + S33ᵀ) K_I
        # α = K_I⁻¹ (S22 + S33ᵀ)⁻¹ d̄ = ((S22 + S33ᵀ) K_I)⁻¹ d̄ (49); S22 + S33ᵀ has a
        # negative definite symmetric part, hence is invertible.
        self._alpha_matrix = np.linalg.inv(self._S22_S33T_K_I)

    # ------------------------------------------------------------------ Vd
    def Vd(self, eta_tilde: np.ndarray) -> float:
        """Desired potential Vd(η̃) = η̃ᵀ K_d η̃ (paper, section 5; no ½)."""
        return float(eta_tilde @ self.K_d @ eta_tilde)

    def grad_Vd(self, eta_tilde: np.ndarray) -> np.ndarray:
        """∇Vd(η̃) = 2 K_d η̃. Shape (n,)."""
        return self.hess_Vd @ eta_tilde

    # ------------------------------------------------------------------ checks
    def check_singularity(self, eta: np.ndarray) -> None:
        """Raise :class:`SingularityError` if θ is within the margin of ±π/2 (6 DOF only)."""
        if self.n == 6:
            theta = float(eta[4])
            if abs(cos(theta)) < self._sin_margin:
                raise SingularityError(
                    f"pitch theta = {theta:.6g} rad ({degrees(theta):.3f} deg) is within the "
                    f"singularity margin {self.singularity_margin:.6g} rad "
                    f"({degrees(self.singularity_margin):.3f} deg) of +-90 deg, where the "
                    "Euler-angle kinematics J(eta) is singular"
                )

    # ------------------------------------------------------------------ control law
    def evaluate(
        self,
        eta: np.ndarray,
        nu: np.ndarray,
        zeta: np.ndarray,
        eta_ref: np.ndarray,
        eta_ref_dot: np.ndarray,
        eta_ref_ddot: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Control force τc (39) and integrator rate ζ̇ (40).

        Parameters
        ----------
        eta : (n,) pose η (continuous heading).
        nu : (n,) body velocity ν = M⁻¹p.
        zeta : (n,) integrator state ζ.
        eta_ref, eta_ref_dot, eta_ref_ddot : (n,) reference η*, η̇*, η̈*
            (continuous heading).

        Returns
        -------
        tau_c : (n,) body-frame generalized control force.
        zeta_dot : (n,) ζ̇.

        Raises
        ------
        SingularityError
            In 6 DOF, if θ is within ``singularity_margin`` of ±π/2.
        """
        self.check_singularity(eta)
        plant = self.plant
        M, S22, S33 = self.M, self.S22, self.S33

        J = kin.J(eta)  # (n, n)
        J_inv = kin.J_inv(eta)  # (n, n)
        eta_dot = J @ nu  # (n,) η̇ = J ν = J M⁻¹ p
        M_J_inv = M @ J_inv  # (n, n) M J⁻¹
        d_M_J_inv = M @ kin.J_inv_dot(eta, eta_dot)  # (n, n) d/dt(M J⁻¹), M constant

        eta_tilde = eta - eta_ref  # (n,) η̃ (continuous heading, never wrapped)
        grad_Vd = self.hess_Vd @ eta_tilde  # (n,) ∇Vd = 2 K_d η̃
        S11_grad_Vd = self.S11 @ grad_Vd  # (n,) S11 ∇Vd
        J_inv_S11_grad_Vd = J_inv @ S11_grad_Vd  # (n,) J⁻¹ S11 ∇Vd
        J_inv_eta_ref_dot = J_inv @ eta_ref_dot  # (n,) J⁻¹ η̇*
        JT_grad_Vd = J.T @ grad_Vd  # (n,) Jᵀ ∇Vd

        # (40)
        zeta_dot = -JT_grad_Vd + S33 @ (nu - J_inv_S11_grad_Vd - J_inv_eta_ref_dot)

        # (39), term by term
        tau_c = (
            plant.G(eta)  # Jᵀ∇V (= G, A1)
            + (plant.C(nu) + plant.D(nu)) @ nu  # J₂ M⁻¹p
            + d_M_J_inv @ S11_grad_Vd  # d/dt(M J⁻¹) S11 ∇Vd
            + M_J_inv @ (self._S11_hess_Vd @ (eta_dot - eta_ref_dot))  # M J⁻¹ S11 ∇²Vd (Jν − η̇*)
            + self._M_K_I @ zeta_dot  # M K_I ζ̇
            + d_M_J_inv @ eta_ref_dot  # d/dt(M J⁻¹) η̇*
            + M_J_inv @ eta_ref_ddot  # M J⁻¹ η̈*
            - JT_grad_Vd  # −Jᵀ∇Vd
            + S22 @ nu  # S22 M⁻¹p
            - S22 @ J_inv_S11_grad_Vd  # −S22 J⁻¹ S11 ∇Vd
            - S22 @ J_inv_eta_ref_dot  # −S22 J⁻¹ η̇*
            - self._S22_S33T_K_I @ zeta  # −(S22 + S33ᵀ) K_I ζ
        )
        return tau_c, zeta_dot

    # ------------------------------------------------------------------ analysis
    def alpha(self, d_bar: np.ndarray) -> np.ndarray:
        """Equilibrium of the integrator, α = K_I⁻¹ (S22 + S33ᵀ)⁻¹ d̄ (49).

        Parameters
        ----------
        d_bar : (n,) constant part of the body-frame disturbance τd.

        Returns
        -------
        (n,) α.
        """
        return self._alpha_matrix @ d_bar

    def energy(self, eta, nu, zeta, eta_ref, eta_ref_dot, d_bar=None) -> float:
        """The closed-loop energy H_d (42) with α = α(d̄) (49), d̄ = 0 if ``None``: what the
        closed loop logs as the controller's energy function."""
        d_bar = np.zeros(self.n) if d_bar is None else d_bar
        return self.Hd(eta, nu, zeta, eta_ref, eta_ref_dot, self.alpha(d_bar))

    def integrator_rate(self, z_dot, z, saturated, eta) -> np.ndarray:
        """ζ̇ as computed by :meth:`evaluate` (no anti-windup: ``anti_windup`` is False)."""
        return z_dot

    def p_star(
        self,
        eta: np.ndarray,
        zeta: np.ndarray,
        eta_ref: np.ndarray,
        eta_ref_dot: np.ndarray,
        alpha: np.ndarray,
    ) -> np.ndarray:
        """Desired momentum p* = M J⁻¹ S11 ∇Vd + M K_I (ζ − α) + M J⁻¹ η̇* (46). Shape (n,)."""
        eta_tilde = eta - eta_ref  # (n,)
        grad_Vd = self.hess_Vd @ eta_tilde  # (n,)
        return self.M @ (kin.J_inv(eta) @ (self.S11 @ grad_Vd + eta_ref_dot)) + self._M_K_I @ (
            zeta - alpha
        )

    def Hd(
        self,
        eta: np.ndarray,
        nu: np.ndarray,
        zeta: np.ndarray,
        eta_ref: np.ndarray,
        eta_ref_dot: np.ndarray,
        alpha: np.ndarray,
    ) -> float:
        """Closed-loop energy H_d = ½ p̃ᵀM⁻¹p̃ + Vd(η̃) + ½ (ζ − α)ᵀ K_I (ζ − α) (42).

        With p̃ = Mν − p*(η, ζ, t) (46). Returns a float.
        """
        p_tilde = self.M @ nu - self.p_star(eta, zeta, eta_ref, eta_ref_dot, alpha)  # (n,)
        zeta_tilde = zeta - alpha  # (n,)
        return float(
            0.5 * p_tilde @ self.M_inv @ p_tilde
            + self.Vd(eta - eta_ref)
            + 0.5 * zeta_tilde @ self.K_I @ zeta_tilde
        )
