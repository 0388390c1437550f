"""The paper's inertial-momentum port-Hamiltonian model, eqs. (22)–(31).

Beside the body-fixed model (17)–(19) (momentum p = Mν), the paper writes the
same vehicle with the *inertial* momentum

    ℓ = J(η)⁻ᵀ M ν                                                        (22)

as a port-Hamiltonian system with a coordinate-dependent mass matrix:

    H_η(η, ℓ) = ½ ℓᵀ M_η(η)⁻¹ ℓ + V(η),   M_η(η)⁻¹ = J M⁻¹ Jᵀ             (24)–(25)
    η̇ = ∇_ℓ H_η,
    ℓ̇ = −∇_η H_η − L(η, ℓ) ∇_ℓ H_η + J⁻ᵀ (τc + τd)                         (23)
    L = Aᵀ − A + J⁻ᵀ (C(ν) + D(ν)) J⁻¹,   A = Σᵢ (∂J⁻ᵀ/∂ηᵢ) M ν eᵢᵀ,
                                                   ν = M⁻¹ Jᵀ ℓ            (26)

The derivation uses the identity

    −½ ∇_η (ℓᵀ J M⁻¹ Jᵀ ℓ) = Aᵀ ∇_ℓ H_η                                    (29)

and the model is the momentum form of Fossen's NED equations

    M_η(η) η̈ + C_η(η, η̇) η̇ + D_η(η, η̇) η̇ + g_η(η) = J⁻ᵀ (τc + τd)           (31)

with M_η = J⁻ᵀ M J⁻¹, C_η = J⁻ᵀ (C(ν) − M J⁻¹ J̇) J⁻¹, D_η = J⁻ᵀ D(ν) J⁻¹ and
g_η = J⁻ᵀ G(η).  Since C = −Cᵀ and Aᵀ − A is skew, L + Lᵀ = J⁻ᵀ (D + Dᵀ) J⁻¹:
the only dissipation is the damping.

Everything here is pure numpy on a *plant* with ``n``, ``M``, ``C(nu)``,
``D(nu)``, ``G(eta)`` and ``grad_V(eta)`` (:class:`marine_pbc.physics.vehicle.Plant`),
planar (n = 3: η = [x, y, ψ]) or 6-DOF (ZYX Euler angles, singular at θ = ±π/2).
It is an analysis model: the simulators integrate the body-fixed form, and the
tests check that both describe the same motion.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from marine_pbc.physics import kinematics as kin


def _dJ(eta: np.ndarray, i: int) -> np.ndarray:
    """∂J/∂ηᵢ, shape (n, n): J̇ is linear in η̇, so J̇ along eᵢ is the partial derivative."""
    e = np.zeros(len(eta))
    e[i] = 1.0
    return kin.J_dot(eta, e)


def _dJ_inv(eta: np.ndarray, i: int) -> np.ndarray:
    """∂J⁻¹/∂ηᵢ, shape (n, n) (= −J⁻¹ (∂J/∂ηᵢ) J⁻¹)."""
    e = np.zeros(len(eta))
    e[i] = 1.0
    return kin.J_inv_dot(eta, e)


def momentum(plant: Any, eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Inertial momentum ℓ = J(η)⁻ᵀ M ν (22). Shape (n,)."""
    return kin.J_inv(eta).T @ (plant.M @ nu)


def velocity(plant: Any, eta: np.ndarray, ell: np.ndarray) -> np.ndarray:
    """Body velocity ν = M⁻¹ J(η)ᵀ ℓ, the inverse of (22). Shape (n,)."""
    return np.linalg.solve(plant.M, kin.J(eta).T @ ell)


def mass_inverse(plant: Any, eta: np.ndarray) -> np.ndarray:
    """M_η(η)⁻¹ = J M⁻¹ Jᵀ (24)–(25). Shape (n, n), symmetric positive definite."""
    J = kin.J(eta)
    return J @ np.linalg.solve(plant.M, J.T)


def mass(plant: Any, eta: np.ndarray) -> np.ndarray:
    """M_η(η) = J⁻ᵀ M J⁻¹, the NED-frame inertia of (31). Shape (n, n)."""
    J_inv = kin.J_inv(eta)
    return J_inv.T @ plant.M @ J_inv


def hamiltonian(plant: Any, eta: np.ndarray, ell: np.ndarray, V: float = 0.0) -> float:
    """H_η = ½ ℓᵀ M_η⁻¹ ℓ + V(η) (24); ``V`` is the potential's value at η (0 planar)."""
    return float(0.5 * ell @ mass_inverse(plant, eta) @ ell + V)


def grad_ell(plant: Any, eta: np.ndarray, ell: np.ndarray) -> np.ndarray:
    """∇_ℓ H_η = M_η⁻¹ ℓ = J ν = η̇ (27). Shape (n,)."""
    return mass_inverse(plant, eta) @ ell


def grad_eta(plant: Any, eta: np.ndarray, ell: np.ndarray) -> np.ndarray:
    """∇_η H_η: ∂ᵢ(½ ℓᵀ J M⁻¹ Jᵀ ℓ) = ℓᵀ (∂J/∂ηᵢ) ν, plus ∇V(η). Shape (n,).

    Computed from ∂J/∂ηᵢ directly, not through the identity (29), so that the
    tests can check (29) against it.
    """
    nu = velocity(plant, eta, ell)
    kinetic = np.array([ell @ (_dJ(eta, i) @ nu) for i in range(len(eta))])
    return kinetic + plant.grad_V(eta)


def A_matrix(plant: Any, eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """A = Σᵢ (∂J⁻ᵀ/∂ηᵢ) M ν eᵢᵀ (26): column i is (∂J⁻¹/∂ηᵢ)ᵀ M ν. Shape (n, n)."""
    p = plant.M @ nu  # (n,) body momentum
    return np.column_stack([_dJ_inv(eta, i).T @ p for i in range(len(eta))])


def L_matrix(plant: Any, eta: np.ndarray, ell: np.ndarray) -> np.ndarray:
    """L(η, ℓ) = Aᵀ − A + J⁻ᵀ (C(ν) + D(ν)) J⁻¹ at ν = M⁻¹Jᵀℓ (26). Shape (n, n)."""
    nu = velocity(plant, eta, ell)
    A = A_matrix(plant, eta, nu)
    J_inv = kin.J_inv(eta)
    return A.T - A + J_inv.T @ (plant.C(nu) + plant.D(nu)) @ J_inv


def dynamics(
    plant: Any, eta: np.ndarray, ell: np.ndarray, tau: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(η̇, ℓ̇) of the inertial-momentum model (23).

    Parameters
    ----------
    plant : the vehicle (see the module docstring).
    eta : (n,) pose η.
    ell : (n,) inertial momentum ℓ.
    tau : (n,) body-frame generalized force τc + τd.

    Returns
    -------
    eta_dot : (n,) η̇ = ∇_ℓ H_η.
    ell_dot : (n,) ℓ̇ = −∇_η H_η − L ∇_ℓ H_η + J⁻ᵀ τ.
    """
    g_ell = grad_ell(plant, eta, ell)
    ell_dot = (
        -grad_eta(plant, eta, ell)
        - L_matrix(plant, eta, ell) @ g_ell
        + kin.J_inv(eta).T @ tau
    )
    return g_ell, ell_dot


def ned_matrices(
    plant: Any, eta: np.ndarray, eta_dot: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(M_η, C_η, D_η, g_η) of the NED form (31) at (η, η̇).

    M_η = J⁻ᵀ M J⁻¹, C_η = J⁻ᵀ (C(ν) − M J⁻¹ J̇) J⁻¹, D_η = J⁻ᵀ D(ν) J⁻¹,
    g_η = J⁻ᵀ G(η), with ν = J⁻¹ η̇: the NED representation of the paper's
    reference [4, p. 171]. Shapes (n, n) ×3 and (n,).
    """
    J_inv = kin.J_inv(eta)
    nu = J_inv @ eta_dot
    M = plant.M
    C_eta = J_inv.T @ (plant.C(nu) - M @ J_inv @ kin.J_dot(eta, eta_dot)) @ J_inv
    D_eta = J_inv.T @ plant.D(nu) @ J_inv
    return J_inv.T @ M @ J_inv, C_eta, D_eta, J_inv.T @ plant.G(eta)
