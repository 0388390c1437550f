"""Kinematics of a marine craft: η̇ = J(η) ν and the derivatives the controller needs.

Conventions (Fossen 2011, ch. 2; the paper's eq. 12): NED inertial frame, body
frame x forward, y starboard, z down.

* ``n = 3`` (horizontal plane): η = [x, y, ψ], ν = [u, v, r],
  J(η) = R(ψ) = [[c, −s, 0], [s, c, 0], [0, 0, 1]].
* ``n = 6``: η = [x, y, z, φ, θ, ψ], ν = [u, v, w, p, q, r], ZYX Euler angles,
  J(η) = blockdiag(R(Θ), T(Θ)) with R = Rz(ψ) Ry(θ) Rx(φ) (Fossen eq. 2.18)
  and T the Euler-rate matrix, Θ̇ = T(Θ) ω (Fossen eq. 2.28–2.29).

Every function dispatches on ``len(eta)``. Nothing here checks the Euler-angle
singularity θ = ±π/2 (T and J̇ contain 1/cos θ and tan θ; T⁻¹ is finite there
but singular): callers that can get near it (the controller) check it
themselves, so these stay cheap.
The heading ψ is used as given; no angle is ever wrapped.
"""

from __future__ import annotations

from math import cos, sin, tan

import numpy as np


def skew(a: np.ndarray) -> np.ndarray:
    """Skew-symmetric cross-product matrix S(a), with S(a) b = a × b.

    Parameters
    ----------
    a : (3,) vector.

    Returns
    -------
    (3, 3) array, S(a) = −S(a)ᵀ.
    """
    a1, a2, a3 = a[0], a[1], a[2]
    return np.array([[0.0, -a3, a2], [a3, 0.0, -a1], [-a2, a1, 0.0]])


def cross(a, b) -> np.ndarray:
    """a × b of two 3-vectors (a new (3,) array).

    The formula of ``numpy.cross`` (a₂b₃ − a₃b₂, a₃b₁ − a₁b₃, a₁b₂ − a₂b₁), so the same
    bits, without its axis handling (which made it ~40 % of a clean-path callback).
    """
    a1, a2, a3 = float(a[0]), float(a[1]), float(a[2])
    b1, b2, b3 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1])


def rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    """R(Θ) = Rz(ψ) Ry(θ) Rx(φ), body → NED (Fossen eq. 2.18). Shape (3, 3)."""
    cphi, sphi = cos(phi), sin(phi)
    cth, sth = cos(theta), sin(theta)
    cpsi, spsi = cos(psi), sin(psi)
    return np.array(
        [
            [cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
            [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
            [-sth, cth * sphi, cth * cphi],
        ]
    )


def J(eta: np.ndarray) -> np.ndarray:
    """Kinematic transformation J(η), η̇ = J(η) ν (paper eq. 12; Fossen eq. 2.40).

    Parameters
    ----------
    eta : (n,) pose, n ∈ {3, 6}.

    Returns
    -------
    (n, n) array: R(ψ) for n = 3; blockdiag(R(Θ), T(Θ)) for n = 6, with
    T = [[1, sφ tθ, cφ tθ], [0, cφ, −sφ], [0, sφ/cθ, cφ/cθ]] (Fossen eq. 2.29).
    """
    if len(eta) == 3:
        c, s = cos(eta[2]), sin(eta[2])
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    phi, theta = eta[3], eta[4]
    cphi, sphi = cos(phi), sin(phi)
    cth, tth = cos(theta), tan(theta)
    out = np.zeros((6, 6))
    out[:3, :3] = rotation(phi, theta, eta[5])
    out[3, 3] = 1.0
    out[3, 4] = sphi * tth
    out[3, 5] = cphi * tth
    out[4, 4] = cphi
    out[4, 5] = -sphi
    out[5, 4] = sphi / cth
    out[5, 5] = cphi / cth
    return out


def J_inv(eta: np.ndarray) -> np.ndarray:
    """Inverse J(η)⁻¹ in closed form, ν = J⁻¹ η̇.

    Parameters
    ----------
    eta : (n,) pose, n ∈ {3, 6}.

    Returns
    -------
    (n, n) array: R(ψ)ᵀ for n = 3; blockdiag(R(Θ)ᵀ, T(Θ)⁻¹) for n = 6, with
    T⁻¹ = [[1, 0, −sθ], [0, cφ, cθ sφ], [0, −sφ, cθ cφ]].
    """
    if len(eta) == 3:
        c, s = cos(eta[2]), sin(eta[2])
        return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    phi, theta = eta[3], eta[4]
    cphi, sphi = cos(phi), sin(phi)
    cth, sth = cos(theta), sin(theta)
    out = np.zeros((6, 6))
    out[:3, :3] = rotation(phi, theta, eta[5]).T
    out[3, 3] = 1.0
    out[3, 5] = -sth
    out[4, 4] = cphi
    out[4, 5] = cth * sphi
    out[5, 4] = -sphi
    out[5, 5] = cth * cphi
    return out


def _body_rate(cphi: float, sphi: float, cth: float, sth: float, Theta_dot) -> np.ndarray:
    """ω = T(Θ)⁻¹ Θ̇, body angular velocity from Euler-angle rates. Shape (3,)."""
    phi_dot, theta_dot, psi_dot = Theta_dot[0], Theta_dot[1], Theta_dot[2]
    return np.array(
        [
            phi_dot - sth * psi_dot,
            cphi * theta_dot + cth * sphi * psi_dot,
            -sphi * theta_dot + cth * cphi * psi_dot,
        ]
    )


def J_dot(eta: np.ndarray, eta_dot: np.ndarray) -> np.ndarray:
    """Time derivative J̇ = d/dt J(η(t)) along η̇, analytic.

    Uses Ṙ = R S(ω) with ω = T⁻¹ Θ̇ and the entrywise
    derivative of T(Θ).

    Parameters
    ----------
    eta : (n,) pose, n ∈ {3, 6}.
    eta_dot : (n,) pose rate η̇.

    Returns
    -------
    (n, n) array.
    """
    if len(eta) == 3:
        c, s = cos(eta[2]), sin(eta[2])
        r = eta_dot[2]
        return np.array([[-s * r, -c * r, 0.0], [c * r, -s * r, 0.0], [0.0, 0.0, 0.0]])
    phi, theta = eta[3], eta[4]
    phi_dot, theta_dot = eta_dot[3], eta_dot[4]
    cphi, sphi = cos(phi), sin(phi)
    cth, sth = cos(theta), sin(theta)
    tth = sth / cth
    sec2 = 1.0 / (cth * cth)
    omega = _body_rate(cphi, sphi, cth, sth, eta_dot[3:])  # (3,)
    out = np.zeros((6, 6))
    out[:3, :3] = rotation(phi, theta, eta[5]) @ skew(omega)  # Ṙ = R S(ω)
    out[3, 4] = cphi * tth * phi_dot + sphi * sec2 * theta_dot
    out[3, 5] = -sphi * tth * phi_dot + cphi * sec2 * theta_dot
    out[4, 4] = -sphi * phi_dot
    out[4, 5] = -cphi * phi_dot
    out[5, 4] = (cphi * phi_dot + sphi * tth * theta_dot) / cth
    out[5, 5] = (-sphi * phi_dot + cphi * tth * theta_dot) / cth
    return out


def J_inv_dot(eta: np.ndarray, eta_dot: np.ndarray) -> np.ndarray:
    """Time derivative d/dt J(η(t))⁻¹ along η̇, analytic (= −J⁻¹ J̇ J⁻¹).

    Computed blockwise without any matrix inverse: d/dt Rᵀ = −S(ω) Rᵀ with
    ω = T⁻¹ Θ̇, and the entrywise derivative of the closed-form T⁻¹. In the
    plane, d/dt Rᵀ = r · dRᵀ/dψ (r = ψ̇).

    Parameters
    ----------
    eta : (n,) pose, n ∈ {3, 6}.
    eta_dot : (n,) pose rate η̇.

    Returns
    -------
    (n, n) array.
    """
    if len(eta) == 3:
        c, s = cos(eta[2]), sin(eta[2])
        r = eta_dot[2]
        return np.array([[-s * r, c * r, 0.0], [-c * r, -s * r, 0.0], [0.0, 0.0, 0.0]])
    phi, theta = eta[3], eta[4]
    phi_dot, theta_dot = eta_dot[3], eta_dot[4]
    cphi, sphi = cos(phi), sin(phi)
    cth, sth = cos(theta), sin(theta)
    omega = _body_rate(cphi, sphi, cth, sth, eta_dot[3:])  # (3,)
    out = np.zeros((6, 6))
    out[:3, :3] = skew(-omega) @ rotation(phi, theta, eta[5]).T  # d/dt Rᵀ = −S(ω) Rᵀ
    out[3, 5] = -cth * theta_dot
    out[4, 4] = -sphi * phi_dot
    out[4, 5] = cth * cphi * phi_dot - sth * sphi * theta_dot
    out[5, 4] = -cphi * phi_dot
    out[5, 5] = -cth * sphi * phi_dot - sth * cphi * theta_dot
    return out
