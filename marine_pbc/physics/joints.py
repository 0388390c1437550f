"""Maps between MuJoCo's generalized coordinates and the marine-craft state (η, ν).

Pure numpy; the MuJoCo adapter uses these maps, the tests use them to build
initial states.  For both joint sets the body velocity is ν = E(q) q̇ with

- planar (slide x, slide y, hinge z; q = [x, y, ψ]): E = P_planarᵀ Rz(ψ)ᵀ, a 6×3
  matrix whose non-zero rows are surge, sway and yaw;
- free (q = [p, quaternion], q̇ = [world linear velocity, body angular
  velocity]): E = blockdiag(Rᵀ, I), 6×6.

Both give Ė q̇ = [−ω × ν₁; 0] with ν₁ = [u, v, w] and ω = [p, q, r]
(docs/added-mass.md: T = blockdiag(Rᵀ, I), d/dt Rᵀ = −S(ω) Rᵀ).
"""

from __future__ import annotations

import numpy as np

from marine_pbc.physics.hydrodynamics import PLANAR, rotation
from marine_pbc.physics.kinematics import cross


def wrap_near(angle: float, near: float) -> float:
    """The representative of ``angle`` (mod 2π) closest to ``near``: keeps angles continuous."""
    return near + (angle - near + np.pi) % (2.0 * np.pi) - np.pi


def quat_to_euler(quat: np.ndarray) -> np.ndarray:
    """ZYX Euler angles [φ, θ, ψ] of a unit quaternion [w, x, y, z] (Fossen eq. 2.68)."""
    w, x, y, z = quat
    phi = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = np.arcsin(np.clip(2.0 * (w * y - x * z), -1.0, 1.0))
    psi = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.array([phi, theta, psi])


def euler_to_quat(phi: float, theta: float, psi: float) -> np.ndarray:
    """Unit quaternion [w, x, y, z] of R = Rz(ψ) Ry(θ) Rx(φ)."""
    cf, sf = np.cos(phi / 2), np.sin(phi / 2)
    ct, st = np.cos(theta / 2), np.sin(theta / 2)
    cp, sp = np.cos(psi / 2), np.sin(psi / 2)
    return np.array(
        [
            cf * ct * cp + sf * st * sp,
            sf * ct * cp - cf * st * sp,
            cf * st * cp + sf * ct * sp,
            cf * ct * sp - sf * st * cp,
        ]
    )


class PlanarJoints:
    """Slide x, slide y, hinge z: the paper's horizontal-plane vehicle (n = 3)."""

    name = "planar"
    nq = 3
    nv = 3
    dofs = PLANAR

    @staticmethod
    def pose(qpos: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
        """η = [x, y, ψ]; the hinge angle is already continuous."""
        return np.array(qpos[:3], dtype=float)

    @staticmethod
    def pose6(eta: np.ndarray) -> np.ndarray:
        """The 6-DOF pose [x, y, 0, 0, 0, ψ] of a planar pose."""
        return np.array([eta[0], eta[1], 0.0, 0.0, 0.0, eta[2]])

    @staticmethod
    def E(qpos: np.ndarray) -> np.ndarray:
        """ν₆ = E q̇, shape (6, 3)."""
        c, s = np.cos(qpos[2]), np.sin(qpos[2])
        E = np.zeros((6, 3))
        E[0, 0], E[0, 1] = c, s
        E[1, 0], E[1, 1] = -s, c
        E[5, 2] = 1.0
        return E

    @staticmethod
    def qpos_qvel(eta: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Generalized coordinates of a pose η = [x, y, ψ] and body velocity ν = [u, v, r]."""
        c, s = np.cos(eta[2]), np.sin(eta[2])
        qvel = np.array([c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2]])
        return np.array(eta, dtype=float), qvel


class FreeJoints:
    """Free joint: the 6-DOF vehicle (n = 6), ZYX Euler angles kept continuous."""

    name = "free"
    nq = 7
    nv = 6
    dofs = (0, 1, 2, 3, 4, 5)

    @staticmethod
    def pose(qpos: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
        """η = [x, y, z, φ, θ, ψ]; φ and ψ unwrapped to be closest to ``previous``."""
        att = quat_to_euler(qpos[3:7])
        if previous is not None:
            att[0] = wrap_near(att[0], previous[3])
            att[2] = wrap_near(att[2], previous[5])
        return np.concatenate([qpos[:3], att])

    @staticmethod
    def pose6(eta: np.ndarray) -> np.ndarray:
        return eta

    @staticmethod
    def E(qpos: np.ndarray) -> np.ndarray:
        """ν = E q̇ = [Rᵀ v_world; ω_body], shape (6, 6)."""
        w, x, y, z = qpos[3:7]
        # R from the quaternion (body to world), transposed.
        R = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
        E = np.eye(6)
        E[:3, :3] = R.T
        return E

    @staticmethod
    def qpos_qvel(eta: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Generalized coordinates of a pose η and body velocity ν (6-vectors)."""
        R = rotation(eta[3], eta[4], eta[5])
        qpos = np.concatenate([eta[:3], euler_to_quat(eta[3], eta[4], eta[5])])
        qvel = np.concatenate([R @ nu[:3], nu[3:]])
        return qpos, qvel


def E_dot_qdot(nu6: np.ndarray) -> np.ndarray:
    """Ė q̇ = [−ω × ν₁; 0] for both joint sets, from ν₆ = E q̇.  Shape (6,)."""
    out = np.zeros(6)
    out[:3] = -cross(nu6[3:], nu6[:3])
    return out


JOINT_SETS = {"planar": PlanarJoints, "free": FreeJoints}
"""Joint variants by name."""
