"""Vehicle parameters and the plant model the controller is designed on.

:class:`VehicleParams` holds every coefficient of the 6-DOF model (rigid body,
added mass, damping, restoring); the MuJoCo adapter builds it from the compiled
model (rigid body from the body, hydrodynamics from the MJCF ``<custom>``
fields).  :class:`Plant` restricts it to the simulated DOFs (3 planar or 6) and
exposes the interface the IDA-PBC controller needs: ``n``, ``M``, ``C(ν)``,
``D(ν)``, ``G(η)``, ``grad_V(η)``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from marine_pbc.physics import hydrodynamics as hd
from marine_pbc.physics.kinematics import cross


@dataclass(frozen=True)
class VehicleParams:
    """All coefficients of the 6-DOF model M ν̇ + C(ν)ν + D(ν)ν + G(η) = τ.

    Attributes
    ----------
    M_RB : (6, 6) rigid-body inertia about the body origin (Fossen eq. 3.44).
    M_A : (6, 6) added mass, symmetric, may be full.
    D_lin : (6, 6) linear damping.
    D_quad : (N, 4) quadratic damping terms (i, j, k, value): D[i, j] += value |ν_k|.
    W : weight [N].
    B : buoyancy [N].
    r_g, r_b : (3,) centres of gravity and buoyancy in the body frame [m].
    """

    M_RB: np.ndarray
    M_A: np.ndarray
    D_lin: np.ndarray
    D_quad: np.ndarray
    W: float
    B: float
    r_g: np.ndarray
    r_b: np.ndarray

    def __post_init__(self) -> None:
        for name in ("M_RB", "M_A", "D_lin", "D_quad", "r_g", "r_b"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        for name in ("M_RB", "M_A", "D_lin"):
            if getattr(self, name).shape != (6, 6):
                raise ValueError(f"{name} must be 6x6, got {getattr(self, name).shape}")
        if not np.allclose(self.M_A, self.M_A.T, rtol=0, atol=1e-9 * max(1.0, abs(self.M_A).max())):
            raise ValueError("added mass M_A must be symmetric")

    @property
    def M(self) -> np.ndarray:
        """Total inertia M = M_RB + M_A, shape (6, 6)."""
        return self.M_RB + self.M_A

    def C_A(self, nu: np.ndarray) -> np.ndarray:
        """Added-mass Coriolis-centripetal matrix C_A(ν) (Fossen eq. 6.43)."""
        return hd.coriolis(self.M_A, nu)

    def C_RB(self, nu: np.ndarray) -> np.ndarray:
        """Rigid-body Coriolis-centripetal matrix C_RB(ν) (Fossen Thm 3.2)."""
        return hd.coriolis(self.M_RB, nu)

    def D(self, nu: np.ndarray) -> np.ndarray:
        """Damping matrix D(ν), shape (6, 6)."""
        return hd.damping(self.D_lin, self.D_quad, nu)

    def G(self, eta: np.ndarray) -> np.ndarray:
        """Restoring generalized force G(η) (Fossen eq. 4.6), shape (6,)."""
        return hd.restoring(eta, self.W, self.B, self.r_g, self.r_b)

    def buoyancy_wrench(self, eta: np.ndarray) -> np.ndarray:
        """Body-frame wrench of buoyancy alone, [Rᵀ(0, 0, −B); r_b × (.)], shape (6,).

        Used by the simulator, where MuJoCo applies the weight itself.
        """
        down = hd.rotation(eta[3], eta[4], eta[5])[2, :]
        f_b = -self.B * down
        return np.concatenate([f_b, cross(self.r_b, f_b)])


SCALE_FACTORS = ("mass", "added_mass", "damping_linear", "damping_quadratic", "buoyancy",
                 "center_of_buoyancy_z")
"""Coefficient groups :func:`scaled` multiplies (scenario ``controller.model.scale``)."""


def scaled(params: VehicleParams, **factors: float) -> VehicleParams:
    """``params`` with coefficient groups multiplied by factors (a design model ≠ the plant).

    ``mass`` scales the rigid-body inertia M_RB and the weight W = m g together;
    ``added_mass`` M_A; ``damping_linear`` D_lin; ``damping_quadratic`` every
    quadratic damping coefficient; ``buoyancy`` B; ``center_of_buoyancy_z`` the
    vertical offset z_B of the centre of buoyancy (the metacentric height in roll
    and pitch).  A factor omitted is 1; with every factor 1 the result equals
    ``params`` bit for bit.
    """
    unknown = sorted(set(factors) - set(SCALE_FACTORS))
    if unknown:
        raise ValueError(f"unknown scale factor(s) {unknown}; valid: {', '.join(SCALE_FACTORS)}")
    f = {name: float(factors.get(name, 1.0)) for name in SCALE_FACTORS}
    D_quad = np.array(params.D_quad)
    if D_quad.size:
        D_quad[:, 3] *= f["damping_quadratic"]
    r_b = np.array(params.r_b)
    r_b[2] *= f["center_of_buoyancy_z"]
    return replace(
        params,
        M_RB=params.M_RB * f["mass"],
        M_A=params.M_A * f["added_mass"],
        D_lin=params.D_lin * f["damping_linear"],
        D_quad=D_quad,
        W=params.W * f["mass"],
        B=params.B * f["buoyancy"],
        r_b=r_b,
    )


@dataclass(frozen=True)
class Plant:
    """The vehicle restricted to its simulated DOFs: the model the controller uses.

    For ``dofs = PLANAR`` (surge, sway, yaw) the matrices are the 3×3 blocks
    of the 6-DOF ones and, with w = p = q = 0, C(ν) is the paper's printed
    C = [[0, 0, −m22 v − m23 r], [0, 0, m11 u], [m22 v + m23 r, −m11 u, 0]];
    there is no restoring force in the horizontal plane (G = 0).
    """

    params: VehicleParams
    dofs: tuple[int, ...] = (0, 1, 2, 3, 4, 5)

    def __post_init__(self) -> None:
        if tuple(self.dofs) not in (hd.PLANAR, (0, 1, 2, 3, 4, 5)):
            raise ValueError(f"dofs must be {hd.PLANAR} or 0..5, got {self.dofs}")
        object.__setattr__(self, "dofs", tuple(self.dofs))
        idx = np.array(self.dofs)
        M = self.params.M[np.ix_(idx, idx)].copy()
        M.flags.writeable = False
        object.__setattr__(self, "_idx", idx)
        object.__setattr__(self, "M", M)

    @property
    def n(self) -> int:
        return len(self.dofs)

    def _full(self, x: np.ndarray) -> np.ndarray:
        if self.n == 6:
            return np.asarray(x, dtype=float)
        full = np.zeros(6)
        full[self._idx] = x
        return full

    def C(self, nu: np.ndarray) -> np.ndarray:
        """C(ν) = C_RB(ν) + C_A(ν) restricted to the DOFs, shape (n, n)."""
        idx = self._idx
        return hd.coriolis(self.params.M, self._full(nu))[np.ix_(idx, idx)]

    def D(self, nu: np.ndarray) -> np.ndarray:
        """D(ν) restricted to the DOFs, shape (n, n)."""
        idx = self._idx
        return self.params.D(self._full(nu))[np.ix_(idx, idx)]

    def G(self, eta: np.ndarray) -> np.ndarray:
        """Restoring force G(η), shape (n,); zero in the planar case."""
        if self.n == 3:
            return np.zeros(3)
        return self.params.G(eta)

    def grad_V(self, eta: np.ndarray) -> np.ndarray:
        """∇V(η) with J(η)ᵀ ∇V = G(η) (assumption A1, eq. 16), shape (n,)."""
        if self.n == 3:
            return np.zeros(3)
        p = self.params
        return hd.restoring_potential_gradient(eta, p.W, p.B, p.r_g, p.r_b)
