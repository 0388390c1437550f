"""Hydrodynamic and rigid-body terms of the 6-DOF marine-craft model, as pure functions.

The model (Fossen 2011, eq. 7.190; the paper's eq. 12-13) in body coordinates is

    M ν̇ + C(ν) ν + D(ν) ν + G(η) = τ,    M = M_RB + M_A,  C = C_RB + C_A,

with ν = [u, v, w, p, q, r] the body velocity of the body-frame origin (CO) and
η = [x, y, z, φ, θ, ψ] the NED pose with ZYX Euler angles.  All functions here
work on 6-vectors; the planar (surge, sway, yaw) case is the restriction to the
indices :data:`PLANAR` = (0, 1, 5).  Nothing here imports MuJoCo.

In a current (Fossen 2021, ch. 10; docs/equations.md §9) the water terms use the
relative velocity ν_r = ν − ν_c, ν_c = [Rᵀ v_c^n; 0, 0, 0]:

    M_RB ν̇ + C_RB(ν)ν + M_A ν̇_r + C_A(ν_r)ν_r + D(ν_r)ν_r + G(η) = τ,

with ν̇_c = [−S(ω) v_c + Rᵀ v̇_c^n; 0] (:func:`current_velocity`,
:func:`current_acceleration`, :func:`water_force`).
"""

from __future__ import annotations

import numpy as np

from marine_pbc.physics.kinematics import cross, rotation, skew

__all__ = [
    "PLANAR",
    "coriolis",
    "current_acceleration",
    "current_velocity",
    "damping",
    "parse_quadratic_damping",
    "restoring",
    "restoring_potential",
    "restoring_potential_gradient",
    "rigid_body_mass",
    "rotation",
    "skew",
    "water_force",
]

PLANAR = (0, 1, 5)
"""Indices of surge, sway and yaw in a 6-vector: the paper's horizontal-plane DOFs."""


def rigid_body_mass(mass: float, r_g: np.ndarray, inertia_o: np.ndarray) -> np.ndarray:
    """Rigid-body inertia matrix M_RB about the body origin (Fossen 2011, eq. 3.44).

    Parameters
    ----------
    mass : float
        Dry mass m [kg].
    r_g : (3,) array
        Centre of gravity in the body frame [m].
    inertia_o : (3, 3) array
        Inertia tensor I_o about the body origin [kg m²].

    Returns
    -------
    (6, 6) array
        M_RB = [[m I, −m S(r_g)], [m S(r_g), I_o]].
    """
    S_rg = skew(np.asarray(r_g, dtype=float))
    M_RB = np.zeros((6, 6))
    M_RB[:3, :3] = mass * np.eye(3)
    M_RB[:3, 3:] = -mass * S_rg
    M_RB[3:, :3] = mass * S_rg
    M_RB[3:, 3:] = inertia_o
    return M_RB


def coriolis(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Coriolis-centripetal matrix C(ν) of a symmetric inertia matrix M (Fossen 2011, Thm 3.2).

    C(ν) = [[0, −S(M11 ν1 + M12 ν2)], [−S(M11 ν1 + M12 ν2), −S(M21 ν1 + M22 ν2)]]

    with ν1 = [u, v, w], ν2 = [p, q, r].  Valid for M_RB and for a full 6×6 M_A
    (eq. 6.43), and C(ν) = −C(ν)ᵀ for every ν.  Linear in M, so
    C_RB + C_A = coriolis(M_RB + M_A, ν).

    Parameters
    ----------
    M : (6, 6) array, symmetric.
    nu : (6,) array, body velocity.

    Returns
    -------
    (6, 6) array
    """
    a = M[:3, :] @ nu  # (3,) M11 ν1 + M12 ν2: linear momentum
    b = M[3:, :] @ nu  # (3,) M21 ν1 + M22 ν2: angular momentum
    C = np.zeros((6, 6))
    Sa = skew(a)
    C[:3, 3:] = -Sa
    C[3:, :3] = -Sa
    C[3:, 3:] = -skew(b)
    return C


def parse_quadratic_damping(flat: np.ndarray) -> np.ndarray:
    """Quadratic damping terms from a flat list of (i, j, k, value) quadruples.

    Each quadruple adds ``value · |ν_k|`` to D(ν)[i, j].  Returns an (N, 4)
    array with integer-valued index columns; raises ``ValueError`` on a bad
    length or an index outside 0..5.
    """
    flat = np.asarray(flat, dtype=float).ravel()
    if flat.size % 4:
        raise ValueError(
            f"quadratic damping needs (i, j, k, value) quadruples, got {flat.size} numbers"
        )
    terms = flat.reshape(-1, 4)
    idx = terms[:, :3]
    if np.any(idx != np.round(idx)) or np.any(idx < 0) or np.any(idx > 5):
        raise ValueError("quadratic damping indices must be integers in 0..5")
    return terms


def damping(D_lin: np.ndarray, D_quad: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Damping matrix D(ν) = D_L + Σ_q value_q |ν_{k_q}| e_{i_q} e_{j_q}ᵀ.

    The quadratic part allows cross terms, so the paper's printed
    D = diag(95 + 268|v|, 613 + 164|u|, 105) (section 5; surge damped by |v|,
    sway by |u|, reproduced as printed) is ``D_lin = diag(95, 613, ., ., ., 105)``
    with terms (0, 0, 1, 268) and (1, 1, 0, 164).

    Parameters
    ----------
    D_lin : (6, 6) array, linear damping D_L.
    D_quad : (N, 4) array from :func:`parse_quadratic_damping`.
    nu : (6,) body velocity.

    Returns
    -------
    (6, 6) array
    """
    D = np.array(D_lin, dtype=float, copy=True)
    for i, j, k, value in D_quad:
        D[int(i), int(j)] += value * abs(nu[int(k)])
    return D


def restoring(eta: np.ndarray, W: float, B: float, r_g: np.ndarray, r_b: np.ndarray) -> np.ndarray:
    """Restoring generalized force G(η) of weight and buoyancy (Fossen 2011, eq. 4.6).

    Enters the model as M ν̇ + ... + G(η) = τ (the force the water and gravity
    exert is −G).  With f_g = Rᵀ[0, 0, W] and f_b = Rᵀ[0, 0, −B] (NED, z down):
    G = −[f_g + f_b; r_g × f_g + r_b × f_b].

    Parameters
    ----------
    eta : (6,) pose; only φ, θ, ψ are used.
    W, B : weight m g and buoyancy ρ g ∇ [N].
    r_g, r_b : (3,) centres of gravity and buoyancy in the body frame [m].
    """
    R = rotation(eta[3], eta[4], eta[5])
    down = R[2, :]  # (3,) NED down axis in body coordinates: Rᵀ e_z
    f_g = W * down
    f_b = -B * down
    return -np.concatenate([f_g + f_b, cross(r_g, f_g) + cross(r_b, f_b)])


def restoring_potential(
    eta: np.ndarray, W: float, B: float, r_g: np.ndarray, r_b: np.ndarray
) -> float:
    """Potential V(η) of weight and buoyancy, with J(η)ᵀ ∇V = G(η) (assumption A1).

    V = (B − W) z + e_zᵀ R(Θ) (B r_b − W r_g); for a neutrally buoyant vehicle
    (W = B) this is the paper's eq. (16),
    V = −W sθ X_B + W cθ sφ Y_B + W cθ cφ Z_B with (X_B, Y_B, Z_B) = r_b − r_g.
    """
    R = rotation(eta[3], eta[4], eta[5])
    return float((B - W) * eta[2] + R[2, :] @ (B * np.asarray(r_b) - W * np.asarray(r_g)))


def restoring_potential_gradient(
    eta: np.ndarray, W: float, B: float, r_g: np.ndarray, r_b: np.ndarray
) -> np.ndarray:
    """Gradient ∇V(η) of :func:`restoring_potential` with respect to η.  Shape (6,).

    With c = B r_b − W r_g and e_zᵀR = [−sθ, cθ sφ, cθ cφ]:
    ∂V/∂z = B − W, ∂V/∂φ = cθ cφ c_y − cθ sφ c_z,
    ∂V/∂θ = −cθ c_x − sθ sφ c_y − sθ cφ c_z, and V does not depend on x, y, ψ.
    """
    c = B * np.asarray(r_b, dtype=float) - W * np.asarray(r_g, dtype=float)
    phi, theta = eta[3], eta[4]
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    grad = np.zeros(6)
    grad[2] = B - W
    grad[3] = ct * cf * c[1] - ct * sf * c[2]
    grad[4] = -ct * c[0] - st * sf * c[1] - st * cf * c[2]
    return grad


def current_velocity(R: np.ndarray, v_c_ned: np.ndarray) -> np.ndarray:
    """ν_c = [Rᵀ v_c^n; 0, 0, 0], the current in the body frame (Fossen 2021, ch. 10).  Shape (6,).

    Parameters
    ----------
    R : (3, 3) rotation body -> NED, R(Θ).
    v_c_ned : (3,) current velocity in NED [m/s].
    """
    out = np.zeros(6)
    out[:3] = R.T @ np.asarray(v_c_ned, dtype=float)
    return out


def current_acceleration(R: np.ndarray, omega: np.ndarray, v_c_ned: np.ndarray,
                         v_c_ned_dot: np.ndarray) -> np.ndarray:
    """ν̇_c = [−S(ω) v_c + Rᵀ v̇_c^n; 0, 0, 0], v_c = Rᵀ v_c^n (Ṙᵀ = −S(ω) Rᵀ).  Shape (6,).

    Depends on the state (R, ω) and on time only, so M_A ν̇_c joins the known
    body force of the exact added-mass method (docs/added-mass.md, "Ocean currents").

    Parameters
    ----------
    R : (3, 3) rotation body -> NED.
    omega : (3,) body angular velocity [p, q, r].
    v_c_ned, v_c_ned_dot : (3,) current velocity [m/s] and its time derivative [m/s²] in NED.
    """
    v_c = R.T @ np.asarray(v_c_ned, dtype=float)
    out = np.zeros(6)
    out[:3] = -cross(omega, v_c) + R.T @ np.asarray(v_c_ned_dot, dtype=float)
    return out


def water_force(M_A: np.ndarray, D_lin: np.ndarray, D_quad: np.ndarray, nu_r: np.ndarray,
                nu_c_dot: np.ndarray) -> np.ndarray:
    """Water force of the relative motion apart from −M_A ν̇: M_A ν̇_c − C_A(ν_r)ν_r − D(ν_r)ν_r.

    With −M_A ν̇_r = −M_A ν̇ + M_A ν̇_c, the body-frame generalized force of the
    water is ``−M_A ν̇ + water_force(...)``; in still water (ν_r = ν, ν̇_c = 0)
    it is −C_A(ν)ν − D(ν)ν.  Shape (6,).
    """
    C_A = coriolis(M_A, nu_r)
    D = damping(D_lin, D_quad, nu_r)
    return M_A @ nu_c_dot - (C_A + D) @ nu_r
