"""An error-state extended Kalman filter (ESKF) for a 6-DOF vehicle: IMU propagation, and
DVL, depth, heading and (delayed) USBL position updates with χ² gating.

Equations and numbers from J. Solà, "Quaternion kinematics for the error-state Kalman
filter", arXiv:1711.02508 (2017), §5 (the ESKF with IMU, *local* angular errors,
quaternions q = [w, x, y, z] with the Hamilton product):

nominal state x = [p, v, q, a_b, ω_b] (position and velocity in NED, body → NED attitude,
accelerometer and gyro biases) propagated with the IMU readings a_m, ω_m over Δt (eq. 260,
g = [0, 0, g] in NED, z down):

    p ← p + v Δt + ½ (R (a_m − a_b) + g) Δt²
    v ← v + (R (a_m − a_b) + g) Δt
    q ← q ⊗ q{(ω_m − ω_b) Δt}

error state δx = [δp, δv, δθ, δa_b, δω_b] (15), true q_t = q ⊗ q{δθ}; its covariance
P ← F_x P F_xᵀ + F_i Q_i F_iᵀ with (eq. 269-271)

    F_x = [[I, I Δt, −½ R [a]× Δt², −½ R Δt², 0],
           [0, I, −R [a]× Δt, −R Δt, 0],
           [0, 0, R{ω Δt}ᵀ, 0, −J_r(ω Δt) Δt],
           [0, 0, 0, I, 0], [0, 0, 0, 0, I]],      a = a_m − a_b, ω = ω_m − ω_b,

and Q = G diag(σ_a², σ_ω², σ_aw² Δt, σ_ωw² Δt) Gᵀ (σ_a, σ_ω the per-reading σ of the
readings' white noise, a datasheet's noise density times √rate; σ_aw, σ_ωw the bias
random walks [unit/√s]); Solà's eq. 270 keeps the first-order terms only, here the Δt²
position terms and the right Jacobian J_r (eq. 183) are kept, so F_x is the exact
Jacobian of the discrete propagation (checked by finite differences).  An update with measurement
z = h(x) + w, w ~ N(0, V), Jacobian H = ∂h/∂δx (eq. 272-279, H computed directly in the
error state):

    S = H P Hᵀ + V,  K = P Hᵀ S⁻¹,  δx̂ = K (z − h(x̂)),
    P ← (I − K H) P (I − K H)ᵀ + K V Kᵀ                       (Joseph form)

then injection x ← x ⊕ δx̂ (eq. 282-283) and the reset P ← G P Gᵀ,
G = blockdiag(I, I, I − [½ δθ̂]×, I, I) (eq. 287).  χ² gating: an update whose normalised
innovation squared yᵀ S⁻¹ y exceeds the χ² quantile ``gate`` of its dimension is refused
(an outlier).  A USBL fix measured at t_m but arriving later is applied at t_m: the filter
keeps every event (IMU reading, update) of the last ``history_s`` seconds with the state
before it, goes back to the state at t_m, applies the fix there and then every later
event again in order (an exact re-filtering of a delayed measurement).

Pure numpy (no MuJoCo); every number in SI units (m, s, rad).
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["ESKF", "ErrorStateFilter", "ImuNoise", "Update", "quat_multiply",
           "quat_to_rotation", "rotvec_to_quat"]

GRAVITY = 9.80665
"""Standard gravity [m/s²] (NED: g = [0, 0, GRAVITY])."""

CHI2_9973 = {1: 8.807468, 2: 11.829158, 3: 14.156305}
"""χ² quantiles at 0.9973 (the Gaussian 3σ probability) for 1-3 degrees of freedom: the
default gate."""

TIME_TOL_S = 1e-9
"""Two times closer than this are the same IMU sample [s]."""

DX = 15
_P, _V, _TH, _BA, _BW = (slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15))


def skew(v: np.ndarray) -> np.ndarray:
    """[v]×: skew(v) @ u = v × u."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p ⊗ q of [w, x, y, z] quaternions (Solà eq. 12)."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return np.array([pw * qw - px * qx - py * qy - pz * qz,
                     pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx,
                     pw * qz + px * qy - py * qx + pz * qw])


def rotvec_to_quat(theta: np.ndarray) -> np.ndarray:
    """q{θ} = [cos(‖θ‖/2), sin(‖θ‖/2) θ/‖θ‖] (Solà eq. 101)."""
    a = float(np.linalg.norm(theta))
    if a < 1e-12:
        return np.array([1.0, *(0.5 * theta)]) / math.sqrt(1.0 + 0.25 * a * a)
    return np.array([math.cos(0.5 * a), *(math.sin(0.5 * a) / a * theta)])


def quat_to_rotation(q: np.ndarray) -> np.ndarray:
    """R{q} (body → NED) of a unit quaternion (Solà eq. 115)."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def right_jacobian(phi: np.ndarray) -> np.ndarray:
    """J_r(φ) of SO(3) (Solà eq. 183): q{φ + δφ} ≈ q{φ} ⊗ q{J_r(φ) δφ}."""
    a = float(np.linalg.norm(phi))
    K = skew(phi)
    if a < 1e-8:
        return np.eye(3) - 0.5 * K
    return (np.eye(3) - (1.0 - math.cos(a)) / a ** 2 * K
            + (a - math.sin(a)) / a ** 3 * (K @ K))


def yaw_of(q: np.ndarray) -> float:
    """ψ of the ZYX Euler angles of q (Fossen 2021, eq. 2.68)."""
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@dataclass(frozen=True)
class ImuNoise:
    """Per-sample σ of the readings and the bias random walks of the IMU model.

    ``accel`` [m/s²] and ``gyro`` [rad/s]: σ of one reading's white noise (a datasheet's
    noise density N times √(rate)); ``accel_walk`` [m/s²/√s] and ``gyro_walk`` [rad/s/√s]:
    the bias random walks.
    """

    accel: float
    gyro: float
    accel_walk: float
    gyro_walk: float


@dataclass(frozen=True)
class Update:
    """What one update did: its innovation y, covariance S, NIS = yᵀS⁻¹y, and whether it
    was applied (False: refused by the gate)."""

    kind: str
    t: float
    innovation: np.ndarray
    S: np.ndarray
    nis: float
    applied: bool


class ErrorStateFilter:
    """What the 6-DOF and the planar filters share: the covariance, the χ² gate, the
    Joseph-form update (the subclass injects δx̂ and resets P) and the event history that
    re-filters a delayed position fix (module docstring).

    Subclasses set ``DX`` and define ``_state``/``_restore`` (a copy of the nominal state
    and P), ``_inject(dx)`` and ``_reset_jacobian(dx)`` (G of the reset; identity for an
    additive error state), and ``update_position``.
    """

    DX = 0

    def __init__(self, P0, imu: ImuNoise, gate: dict | None, history_s: float,
                 t0: float) -> None:
        self.P = np.array(P0, dtype=float)
        if self.P.shape != (self.DX, self.DX):
            raise ValueError(f"P0 must be ({self.DX}, {self.DX}), got {self.P.shape}")
        self.imu = imu
        self.gate = dict(CHI2_9973) if gate is None else gate
        self.t = float(t0)
        self.history_s = float(history_s)
        self._history: deque = deque()  # (t, state before, method, args) of every event

    def _log(self, method: str, *args) -> None:
        """Keep the event (``method(*args)``) with the state before it, for re-filtering."""
        self._history.append((self.t, self._state(), method, args))
        while self._history and self._history[0][0] < self.t - self.history_s:
            self._history.popleft()

    def _update(self, kind: str, y: np.ndarray, H: np.ndarray, V: np.ndarray) -> Update:
        S = H @ self.P @ H.T + V
        S_inv = np.linalg.inv(S)
        nis = float(y @ S_inv @ y)
        limit = None if self.gate is None else self.gate.get(len(y))
        if limit is not None and nis > limit:
            return Update(kind, self.t, y, S, nis, False)
        K = self.P @ H.T @ S_inv
        dx = K @ y
        IKH = np.eye(self.DX) - K @ H
        self.P = IKH @ self.P @ IKH.T + K @ V @ K.T
        self._inject(dx)
        G = self._reset_jacobian(dx)
        if G is not None:
            self.P = G @ self.P @ G.T
        return Update(kind, self.t, y, S, nis, True)

    def _reset_jacobian(self, dx: np.ndarray) -> np.ndarray | None:
        return None

    def update_delayed_position(self, t_meas: float, z, sigma) -> Update:
        """A position fix measured at ``t_meas`` (earlier than now): applied at ``t_meas``,
        then every later event again (module docstring).  A fix in the future, older than
        ``history_s`` or between IMU samples raises ValueError."""
        hist = self._history
        if t_meas > self.t + TIME_TOL_S:
            raise ValueError(f"fix at t = {t_meas} is in the future (now {self.t})")
        if abs(self.t - t_meas) <= TIME_TOL_S:
            return self.update_position(z, sigma)
        times = [h[0] for h in hist]
        i = bisect.bisect_left(times, t_meas - TIME_TOL_S)
        while i < len(hist) and hist[i][2] != "propagate":  # after the updates at t_meas
            i += 1
        if i == len(hist) or abs(times[i] - t_meas) > TIME_TOL_S:
            raise ValueError(f"fix at t = {t_meas} is older than the filter's history or falls "
                             "between IMU samples")
        replay = [hist[j] for j in range(i, len(hist))]
        self._restore(replay[0][1])
        for _ in replay:
            hist.pop()
        out = self.update_position(z, sigma)
        for _t, _s, method, args in replay:  # every later event again, in order
            getattr(self, method)(*args)
        return out


class ESKF(ErrorStateFilter):
    """The 6-DOF error-state Kalman filter (module docstring).

    Parameters
    ----------
    p, v, q, a_b, w_b : the initial nominal state (NED position [m], NED velocity [m/s],
        body → NED quaternion [w, x, y, z], accelerometer and gyro biases).
    P0 : (15, 15) initial error covariance.
    imu : the IMU's noise (:class:`ImuNoise`).
    gate : χ² quantile per measurement dimension (default :data:`CHI2_9973`); None: no gating.
    history_s : how far back a delayed measurement may go [s].
    """

    DX = DX

    def __init__(self, p, v, q, a_b, w_b, P0, imu: ImuNoise, *, gate: dict | None = None,
                 history_s: float = 5.0, t0: float = 0.0) -> None:
        self.p = np.array(p, dtype=float)
        self.v = np.array(v, dtype=float)
        self.q = np.array(q, dtype=float) / np.linalg.norm(q)
        self.a_b = np.array(a_b, dtype=float)
        self.w_b = np.array(w_b, dtype=float)
        super().__init__(P0, imu, gate, history_s, t0)
        self.g = np.array([0.0, 0.0, GRAVITY])

    # -- the state ---------------------------------------------------------------------------
    def _state(self) -> tuple:
        return (self.t, self.p.copy(), self.v.copy(), self.q.copy(), self.a_b.copy(),
                self.w_b.copy(), self.P.copy())

    def _restore(self, s: tuple) -> None:
        self.t, p, v, q, a_b, w_b, P = s
        self.p, self.v, self.q, self.a_b, self.w_b, self.P = (p.copy(), v.copy(), q.copy(),
                                                              a_b.copy(), w_b.copy(), P.copy())

    @property
    def R(self) -> np.ndarray:
        return quat_to_rotation(self.q)

    @property
    def yaw(self) -> float:
        return yaw_of(self.q)

    # -- propagation (Solà §5.3) ---------------------------------------------------------------
    def transition(self, a_m: np.ndarray, w_m: np.ndarray, dt: float):
        """(F_x, Q) of one IMU reading at the current state (module docstring), with the
        Δt² terms of the position row and the right Jacobian J_r of the rotation kept, so
        F_x is the exact first-order Jacobian of the discrete propagation."""
        R = self.R
        a = a_m - self.a_b
        phi = (w_m - self.w_b) * dt
        F = np.eye(DX)
        F[_P, _V] = np.eye(3) * dt
        F[_P, _TH] = -0.5 * R @ skew(a) * dt * dt
        F[_P, _BA] = -0.5 * R * dt * dt
        F[_V, _TH] = -R @ skew(a) * dt
        F[_V, _BA] = -R * dt
        F[_TH, _TH] = quat_to_rotation(rotvec_to_quat(phi)).T
        F[_TH, _BW] = -right_jacobian(phi) * dt
        n = self.imu
        Q = np.zeros((DX, DX))
        sa2, I3 = n.accel ** 2, np.eye(3)
        Q[_P, _P] = 0.25 * dt ** 4 * sa2 * I3  # the reading's noise through ½ R n_a Δt²
        Q[_P, _V] = Q[_V, _P] = 0.5 * dt ** 3 * sa2 * I3
        Q[_V, _V] = dt * dt * sa2 * I3
        Q[_TH, _TH] = (n.gyro * dt) ** 2 * I3
        Q[_BA, _BA] = n.accel_walk ** 2 * dt * I3
        Q[_BW, _BW] = n.gyro_walk ** 2 * dt * I3
        return F, Q

    def _propagate(self, a_m: np.ndarray, w_m: np.ndarray, dt: float) -> None:
        F, Q = self.transition(a_m, w_m, dt)
        R = self.R
        acc = R @ (a_m - self.a_b) + self.g
        self.p = self.p + self.v * dt + 0.5 * acc * dt * dt
        self.v = self.v + acc * dt
        self.q = quat_multiply(self.q, rotvec_to_quat((w_m - self.w_b) * dt))
        self.q /= np.linalg.norm(self.q)
        self.P = F @ self.P @ F.T + Q
        self.t += dt

    def propagate(self, a_m, w_m, dt: float) -> None:
        """One IMU reading (specific force a_m [m/s²], rate ω_m [rad/s], body frame) over
        ``dt`` [s]."""
        a_m, w_m = np.asarray(a_m, dtype=float), np.asarray(w_m, dtype=float)
        self._log("propagate", a_m, w_m, dt)
        self._propagate(a_m, w_m, dt)

    # -- updates (Solà §6) ---------------------------------------------------------------------
    def _inject(self, dx: np.ndarray) -> None:
        """x ← x ⊕ δx̂ (Solà eq. 282-283)."""
        self.p = self.p + dx[_P]
        self.v = self.v + dx[_V]
        self.q = quat_multiply(self.q, rotvec_to_quat(dx[_TH]))
        self.q /= np.linalg.norm(self.q)
        self.a_b = self.a_b + dx[_BA]
        self.w_b = self.w_b + dx[_BW]

    def _reset_jacobian(self, dx: np.ndarray) -> np.ndarray:
        """G = blockdiag(I, I, I − [½ δθ̂]×, I, I) (Solà eq. 287)."""
        G = np.eye(DX)
        G[_TH, _TH] = np.eye(3) - skew(0.5 * dx[_TH])
        return G

    def update_depth(self, z: float, sigma: float) -> Update:
        """A depth (NED z) reading [m] with σ [m]."""
        self._log("update_depth", z, sigma)
        H = np.zeros((1, DX))
        H[0, 2] = 1.0
        return self._update("depth", np.array([z - self.p[2]]), H, np.array([[sigma ** 2]]))

    def update_position(self, z, sigma, kind: str = "usbl") -> Update:
        """A NED position fix (3,) [m] with σ per axis (scalar or (3,)) [m]."""
        self._log("update_position", z, sigma, kind)
        H = np.zeros((3, DX))
        H[:, _P] = np.eye(3)
        V = np.diag(np.broadcast_to(np.asarray(sigma, dtype=float) ** 2, (3,)))
        return self._update(kind, np.asarray(z, dtype=float) - self.p, H, V)

    def update_velocity_body(self, z, sigma, w_m=None, lever=None) -> Update:
        """A body-frame velocity (a DVL bottom-track fix, rotated from the DVL frame) [m/s]
        measured at a point ``lever`` [m] from the IMU, ``w_m`` the gyro reading then.

        h = Rᵀ v + ω × r, ω = ω_m − ω_b: H_v = Rᵀ, H_θ = [Rᵀ v]×, H_ω_b = [r]×.
        """
        self._log("update_velocity_body", z, sigma, w_m, lever)
        R = self.R
        vb = R.T @ self.v
        h = vb.copy()
        H = np.zeros((3, DX))
        H[:, _V] = R.T
        H[:, _TH] = skew(vb)
        if lever is not None and w_m is not None:
            r = np.asarray(lever, dtype=float)
            h = h + np.cross(np.asarray(w_m, dtype=float) - self.w_b, r)
            H[:, _BW] = skew(r)
        V = np.diag(np.broadcast_to(np.asarray(sigma, dtype=float) ** 2, (3,)))
        return self._update("dvl", np.asarray(z, dtype=float) - h, H, V)

    def update_heading(self, z: float, sigma: float) -> Update:
        """A heading ψ [rad] (compass/AHRS) with σ [rad]; the innovation is wrapped.

        ψ = atan2(R₁₀, R₀₀), R_t = R (I + [δθ]×): ∂R[:, 0]/∂δθ = −R [e₁]×, so
        ∂ψ/∂δθ = (R₀₀ ∂R₁₀ − R₁₀ ∂R₀₀) / (R₀₀² + R₁₀²).
        """
        self._log("update_heading", z, sigma)
        R = self.R
        dcol = -R @ skew(np.array([1.0, 0.0, 0.0]))
        den = R[0, 0] ** 2 + R[1, 0] ** 2
        H = np.zeros((1, DX))
        H[0, _TH] = (R[0, 0] * dcol[1] - R[1, 0] * dcol[0]) / den
        y = (z - self.yaw + math.pi) % (2.0 * math.pi) - math.pi
        return self._update("heading", np.array([y]), H, np.array([[sigma ** 2]]))
