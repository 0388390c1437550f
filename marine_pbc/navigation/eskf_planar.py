"""The planar (3-DOF) variant of the error-state Kalman filter of :mod:`.eskf`.

For the surface-plane vehicle (x, y, ψ; the paper's model): nominal state
x = [p (2), v (2), ψ, a_b (2), r_b] (NED position and velocity, heading, the
accelerometer's horizontal biases and the yaw-rate gyro's bias), propagated with the
body-frame horizontal specific force a_m (2) and the yaw rate r_m over Δt as the 6-DOF
filter does (Solà 2017, §5.3, in the plane: the attitude is the angle ψ and its error
δψ is additive):

    a = a_m − a_b,  r = r_m − r_b,
    p ← p + v Δt + ½ R(ψ) a Δt²,   v ← v + R(ψ) a Δt,   ψ ← ψ + r Δt

error state δx = [δp, δv, δψ, δa_b, δr_b] (8) with the exact first-order transition

    F_x = [[I, I Δt, ½ R' a Δt², −½ R Δt², 0],
           [0, I, R' a Δt, −R Δt, 0],
           [0, 0, 1, 0, −Δt], [0, 0, 0, I, 0], [0, 0, 0, 0, 1]],   R' = dR/dψ,

Q as in :mod:`.eskf` (the readings' white noise through ½ R Δt² and R Δt, the bias
random walks); updates (DVL body velocity Rᵀ v, heading ψ, USBL position p) in Joseph
form with χ² gating, and delayed USBL fixes by re-filtering, as in :class:`.eskf.ESKF`.
"""

from __future__ import annotations

import math

import numpy as np

from marine_pbc.navigation.eskf import ErrorStateFilter, ImuNoise, Update

__all__ = ["PlanarESKF"]

DX = 8
_P, _V, _PSI, _BA, _BR = slice(0, 2), slice(2, 4), 4, slice(5, 7), 7


def _rot(psi: float) -> tuple[np.ndarray, np.ndarray]:
    """R(ψ) (body → NED, 2×2) and dR/dψ."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s], [s, c]]), np.array([[-s, -c], [c, -s]])


class PlanarESKF(ErrorStateFilter):
    """The planar error-state Kalman filter (module docstring); parameters as
    :class:`.eskf.ESKF` with p, v (2,), ψ [rad], a_b (2,), r_b and P0 (8, 8); the IMU's
    ``accel``/``accel_walk`` apply to both horizontal axes, ``gyro``/``gyro_walk`` to r."""

    DX = DX

    def __init__(self, p, v, psi, a_b, r_b, P0, imu: ImuNoise, *, gate: dict | None = None,
                 history_s: float = 5.0, t0: float = 0.0) -> None:
        self.p = np.array(p, dtype=float)
        self.v = np.array(v, dtype=float)
        self.psi = float(psi)
        self.a_b = np.array(a_b, dtype=float)
        self.r_b = float(r_b)
        super().__init__(P0, imu, gate, history_s, t0)

    # -- state and history -------------------------------------------------------------------
    def _state(self) -> tuple:
        return (self.t, self.p.copy(), self.v.copy(), self.psi, self.a_b.copy(), self.r_b,
                self.P.copy())

    def _restore(self, s: tuple) -> None:
        self.t, p, v, self.psi, a_b, self.r_b, P = s
        self.p, self.v, self.a_b, self.P = p.copy(), v.copy(), a_b.copy(), P.copy()

    # -- propagation -------------------------------------------------------------------------
    def transition(self, a_m, r_m: float, dt: float):
        """(F_x, Q) of one reading at the current state (module docstring)."""
        R, dR = _rot(self.psi)
        a = np.asarray(a_m, dtype=float) - self.a_b
        F = np.eye(DX)
        F[_P, _V] = np.eye(2) * dt
        F[_P, _PSI] = 0.5 * dR @ a * dt * dt
        F[_P, _BA] = -0.5 * R * dt * dt
        F[_V, _PSI] = dR @ a * dt
        F[_V, _BA] = -R * dt
        F[_PSI, _BR] = -dt
        n, I2 = self.imu, np.eye(2)
        Q = np.zeros((DX, DX))
        sa2 = n.accel ** 2
        Q[_P, _P] = 0.25 * dt ** 4 * sa2 * I2
        Q[_P, _V] = Q[_V, _P] = 0.5 * dt ** 3 * sa2 * I2
        Q[_V, _V] = dt * dt * sa2 * I2
        Q[_PSI, _PSI] = (n.gyro * dt) ** 2
        Q[_BA, _BA] = n.accel_walk ** 2 * dt * I2
        Q[_BR, _BR] = n.gyro_walk ** 2 * dt
        return F, Q

    def propagate(self, a_m, r_m: float, dt: float) -> None:
        """One reading: horizontal specific force a_m (2,) [m/s²], yaw rate r_m [rad/s]."""
        a_m = np.asarray(a_m, dtype=float)
        self._log("propagate", a_m, float(r_m), dt)
        F, Q = self.transition(a_m, r_m, dt)
        R, _ = _rot(self.psi)
        acc = R @ (a_m - self.a_b)
        self.p = self.p + self.v * dt + 0.5 * acc * dt * dt
        self.v = self.v + acc * dt
        self.psi = self.psi + (r_m - self.r_b) * dt
        self.P = F @ self.P @ F.T + Q
        self.t += dt

    # -- updates -----------------------------------------------------------------------------
    def _inject(self, dx: np.ndarray) -> None:
        """x ← x + δx̂ (the planar error state is additive: no reset of P)."""
        self.p = self.p + dx[_P]
        self.v = self.v + dx[_V]
        self.psi = self.psi + dx[_PSI]
        self.a_b = self.a_b + dx[_BA]
        self.r_b = self.r_b + dx[_BR]

    def update_position(self, z, sigma, kind: str = "usbl") -> Update:
        """A NED position fix (2,) [m], σ per axis [m]."""
        self._log("update_position", z, sigma, kind)
        H = np.zeros((2, DX))
        H[:, _P] = np.eye(2)
        V = np.diag(np.broadcast_to(np.asarray(sigma, dtype=float) ** 2, (2,)))
        return self._update(kind, np.asarray(z, dtype=float) - self.p, H, V)

    def update_velocity_body(self, z, sigma) -> Update:
        """A body-frame velocity (2,) [m/s] (DVL): h = R(ψ)ᵀ v, H_v = Rᵀ, H_ψ = R'ᵀ v."""
        self._log("update_velocity_body", z, sigma)
        R, dR = _rot(self.psi)
        H = np.zeros((2, DX))
        H[:, _V] = R.T
        H[:, _PSI] = dR.T @ self.v
        V = np.diag(np.broadcast_to(np.asarray(sigma, dtype=float) ** 2, (2,)))
        return self._update("dvl", np.asarray(z, dtype=float) - R.T @ self.v, H, V)

    def update_heading(self, z: float, sigma: float) -> Update:
        """A heading ψ [rad] with σ [rad]; the innovation wrapped to (−π, π]."""
        self._log("update_heading", z, sigma)
        H = np.zeros((1, DX))
        H[0, _PSI] = 1.0
        y = (z - self.psi + math.pi) % (2.0 * math.pi) - math.pi
        return self._update("heading", np.array([y]), H, np.array([[sigma ** 2]]))
