"""A strapdown MEMS IMU: specific force and angular rate at a mounting site, with noise.

Truth (body frame b at the vehicle origin, NED frame n, site at lever arm r in b, sensor
frame s with R_bs = sensor → body)::

    f_b = a_b + ω̇ × r + ω × (ω × r) − Rᵀ gⁿ          specific force at the site
    f_s = R_bsᵀ f_b,   ω_s = R_bsᵀ ω

with a_b = Rᵀ p̈ⁿ = v̇ + ω × v the acceleration of the origin in body axes
(:func:`origin_acceleration`), gⁿ = [0, 0, g] (NED, z down) and R body → NED.

Errors per axis, each of the accelerometer and the gyroscope, sample period Δt = 1/rate::

    y_k = truth_k + b_k + σ_d w_k,         σ_d = N / √Δt      (white noise, density N)
    b_{k+1} = b_k + σ_b w'_k,              σ_b = K √Δt        (bias random walk K)
    b_0 ~ 𝒩(0, B²)                                          (turn-on bias, σ B)

with w, w' independent standard normals.  Their Allan deviation is
σ(τ) = N/√τ (slope −½; N read at τ = 1 s) plus K √(τ/3) (slope +½; K read at τ = 3 s)
(IEEE Std 952-1997, annex C).

Default parameters: TDK InvenSense ICM-20602 (the IMU of the Blue Robotics Navigator and of
Pixhawk-class autopilots running ArduSub), datasheet values as published (DS-000176):
gyroscope rate noise spectral density 4 mdps/√Hz, initial zero-rate output tolerance ±1 dps;
accelerometer noise spectral density 100 µg/√Hz, initial zero-g output ±25 mg.  The datasheet
gives no bias instability or random walk (consumer MEMS parts rarely do): the defaults
K_g = 2e-4 deg/s/√s and K_a = 30 µg/√s are typical of that class in published Allan
analyses, an assumption to replace by the user's own measurement.  The turn-on σ are the
datasheet tolerances taken as 1σ (after the autopilot's calibration they are smaller).

Draw sequence: the turn-on biases, 6 normals [accelerometer x y z, gyroscope x y z], at
construction; then 12 normals per sample, [accelerometer white (3), gyroscope white (3),
accelerometer bias step (3), gyroscope bias step (3)].  :meth:`Imu.measure` takes N
samples at once; any split of the same samples into calls gives the same bits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marine_pbc.navigation.sensor_base import (
    STANDARD_GRAVITY,
    Parameter,
    SampledSensor,
    check_number,
    check_vector,
    mounting_rotation,
)

__all__ = ["Imu", "ImuReading", "IMU_PARAMETERS", "specific_force", "origin_acceleration"]

_DEG = math.pi / 180.0
_UG = 1e-6 * STANDARD_GRAVITY
_MG = 1e-3 * STANDARD_GRAVITY

IMU_RATE_HZ = 100.0
"""Default sample rate [Hz] (the part runs up to 8 kHz; ArduSub's EKF consumes ~100 Hz)."""

IMU_PARAMETERS: tuple[Parameter, ...] = (
    Parameter("accel_noise_density_ug", "accel_noise_density", 100.0, "µg/√Hz", _UG,
              doc="accelerometer white noise density N_a"),
    Parameter("accel_bias_random_walk_ug", "accel_bias_random_walk", 30.0, "µg/√s", _UG,
              doc="accelerometer bias random walk K_a"),
    Parameter("accel_turn_on_bias_mg", "accel_turn_on_bias", 25.0, "mg", _MG,
              doc="σ of the accelerometer turn-on bias B_a (drawn once per run)"),
    Parameter("gyro_noise_density_deg", "gyro_noise_density", 0.004, "deg/s/√Hz", _DEG,
              doc="gyroscope white noise density N_g"),
    Parameter("gyro_bias_random_walk_deg", "gyro_bias_random_walk", 2e-4, "deg/s/√s", _DEG,
              doc="gyroscope bias random walk K_g"),
    Parameter("gyro_turn_on_bias_deg", "gyro_turn_on_bias", 1.0, "deg/s", _DEG,
              doc="σ of the gyroscope turn-on bias B_g (drawn once per run)"),
    Parameter("lever_arm", "lever_arm", (0.0, 0.0, 0.0), "m", kind="vector",
              doc="site position r in the body frame"),
    Parameter("mounting_rpy_deg", "mounting_rpy", (0.0, 0.0, 0.0), "deg", _DEG, kind="vector",
              doc="sensor axes relative to the body: roll, pitch, yaw (ZYX)"),
    Parameter("gravity", "gravity", STANDARD_GRAVITY, "m/s²", kind="positive",
              doc="g of gⁿ = [0, 0, g]"),
)
"""The YAML keys of ``type: imu``."""


def _rows(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape == (3,):
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (3,) or (N, 3), got {np.shape(x)}")
    return a


def origin_acceleration(nu, nu_dot) -> np.ndarray:
    """a_b = v̇ + ω × v: the acceleration of the body origin in body axes, from the body
    velocity ν = [v, ω] and its time derivative ν̇ (shapes (6,) or (N, 6)); (N, 3)."""
    nu = np.atleast_2d(np.asarray(nu, dtype=float))
    nu_dot = np.atleast_2d(np.asarray(nu_dot, dtype=float))
    return nu_dot[:, :3] + np.cross(nu[:, 3:], nu[:, :3])


def specific_force(a_b, omega, omega_dot, R, lever_arm, gravity: float = STANDARD_GRAVITY
                   ) -> np.ndarray:
    """f_b = a_b + ω̇ × r + ω × (ω × r) − Rᵀ gⁿ, the specific force at the site r (body axes).

    ``a_b``, ``omega``, ``omega_dot``: (3,) or (N, 3); ``R``: (3, 3) or (N, 3, 3), body →
    NED; ``lever_arm`` r: (3,).  Returns (N, 3) [m/s²].
    """
    a_b, w, wd = _rows(a_b, "a_b"), _rows(omega, "omega"), _rows(omega_dot, "omega_dot")
    R = np.asarray(R, dtype=float)
    r = np.asarray(lever_arm, dtype=float)
    g_body = R[..., 2, :] * gravity  # Rᵀ [0, 0, g] = g × (third row of R)
    return a_b + np.cross(wd, r) + np.cross(w, np.cross(w, r)) - np.atleast_2d(g_body)


@dataclass(frozen=True, eq=False)
class ImuReading:
    """N consecutive IMU samples (sensor axes)."""

    t: np.ndarray
    """(N,) sample times [s] (as given)."""
    specific_force: np.ndarray
    """(N, 3) measured specific force [m/s²]."""
    angular_rate: np.ndarray
    """(N, 3) measured angular rate [rad/s]."""
    accel_bias: np.ndarray
    """(N, 3) the accelerometer bias in each sample (truth, for the estimation error)."""
    gyro_bias: np.ndarray
    """(N, 3) the gyroscope bias in each sample (truth)."""


class Imu(SampledSensor):
    """Accelerometer and gyroscope triad at a lever arm (module docstring: the equations).

    Parameters (SI; the YAML keys and units are :data:`IMU_PARAMETERS`)
    ----------
    rate_hz : float
        Sample rate; Δt = 1/rate_hz.
    rng : numpy.random.Generator
        Every draw (module docstring: the sequence).
    accel_noise_density [m/s²/√Hz], accel_bias_random_walk [m/s²/√s],
    accel_turn_on_bias [m/s²], gyro_noise_density [rad/s/√Hz],
    gyro_bias_random_walk [rad/s/√s], gyro_turn_on_bias [rad/s] : float >= 0
    lever_arm : (3,) [m]
    mounting_rpy : (3,) [rad]
    gravity : float > 0 [m/s²]
    """

    def __init__(self, rate_hz: float, rng: np.random.Generator, *,
                 accel_noise_density: float = 100.0 * _UG,
                 accel_bias_random_walk: float = 30.0 * _UG,
                 accel_turn_on_bias: float = 25.0 * _MG,
                 gyro_noise_density: float = 0.004 * _DEG,
                 gyro_bias_random_walk: float = 2e-4 * _DEG,
                 gyro_turn_on_bias: float = 1.0 * _DEG,
                 lever_arm=(0.0, 0.0, 0.0), mounting_rpy=(0.0, 0.0, 0.0),
                 gravity: float = STANDARD_GRAVITY) -> None:
        super().__init__(rate_hz, rng)
        dens = [check_number(f, v, nonnegative=True) for f, v in (
            ("accel_noise_density", accel_noise_density),
            ("gyro_noise_density", gyro_noise_density))]
        walk = [check_number(f, v, nonnegative=True) for f, v in (
            ("accel_bias_random_walk", accel_bias_random_walk),
            ("gyro_bias_random_walk", gyro_bias_random_walk))]
        on = [check_number(f, v, nonnegative=True) for f, v in (
            ("accel_turn_on_bias", accel_turn_on_bias),
            ("gyro_turn_on_bias", gyro_turn_on_bias))]
        self.noise_density = tuple(dens)
        """(N_a, N_g)."""
        self.bias_random_walk = tuple(walk)
        """(K_a, K_g)."""
        self.turn_on_bias = tuple(on)
        """(B_a, B_g)."""
        self.lever_arm = check_vector("lever_arm", lever_arm)
        self.R_bs = mounting_rotation("mounting_rpy", mounting_rpy)
        self.gravity = check_number("gravity", gravity, positive=True)
        dt = self.period
        # per-sample σ of the 12 columns: white σ_d = N/√Δt, bias step σ_b = K √Δt
        self._sigma = np.repeat([dens[0] / math.sqrt(dt), dens[1] / math.sqrt(dt),
                                 walk[0] * math.sqrt(dt), walk[1] * math.sqrt(dt)], 3)
        self._bias = self.rng.standard_normal(6) * np.repeat(on, 3)  # [b_a, b_g] at k = 0

    @property
    def bias(self) -> np.ndarray:
        """[b_a (3), b_g (3)] of the next sample (a copy)."""
        return self._bias.copy()

    def measure(self, t, a_b, omega, omega_dot, R) -> ImuReading:
        """The readings of N consecutive samples at times ``t`` (N,).

        ``a_b`` (N, 3): acceleration of the body origin in body axes
        (:func:`origin_acceleration`); ``omega``, ``omega_dot`` (N, 3): body angular rate
        and its derivative; ``R`` (N, 3, 3) or (3, 3): body → NED.  (3,) inputs are one
        sample.  Draws 12 N normals.
        """
        f_b = specific_force(a_b, omega, omega_dot, R, self.lever_arm, self.gravity)
        w_b = _rows(omega, "omega")
        if w_b.shape[0] != f_b.shape[0]:
            raise ValueError(f"omega has {w_b.shape[0]} rows, a_b {f_b.shape[0]}")
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = f_b.shape[0]
        if t.shape != (n,):
            raise ValueError(f"t must have shape ({n},), got {t.shape}")
        w = self.rng.standard_normal((n, 12)) * self._sigma
        # b_k for k = 0..n: b_0 then sequential sums (cumsum is sequential, so a batch and
        # per-sample calls give the same bits)
        b = np.cumsum(np.vstack([self._bias[None, :], w[:, 6:]]), axis=0)
        self._bias = b[-1].copy()
        b = b[:-1]
        f_s = f_b @ self.R_bs  # rows: R_bsᵀ f_b
        w_s = w_b @ self.R_bs
        return ImuReading(t=t, specific_force=f_s + b[:, :3] + w[:, 0:3],
                          angular_rate=w_s + b[:, 3:] + w[:, 3:6],
                          accel_bias=b[:, :3], gyro_bias=b[:, 3:])
