"""Aiding sensors: pressure depth, heading (magnetometer / AHRS), USBL position fixes.

Pressure depth (site at lever arm r, z down)::

    P = P_atm + ρ g z_s,   z_s = z + (R r)_z
    P_m = q · round((P + σ_P w) / q)            (noise σ_P, then the output's resolution q)
    depth = (P_m − P_atm) / (ρ g)

Default: Blue Robotics Bar30 (TE Connectivity MS5837-30BA), datasheet values as published:
resolution (RMS) 0.2 mbar at the 8192 oversampling ratio, taken as σ_P = 0.2 mbar (2 mm of
water); the compensated pressure is an integer in 0.1 mbar, q = 0.1 mbar; a pressure and a
temperature conversion at that ratio take 2 × 18.08 ms (maximum), so ≤ 27 Hz (default 20 Hz).
ρ = 1025 kg/m³ (sea water; 997 for fresh water).  The datasheet's absolute accuracy (an
offset of tens of mbar) is not modelled: a surface calibration removes it.

Heading: ψ_m = wrap(ψ + δψ + σ_ψ w) in (−π, π], δψ a constant local offset (uncorrected
declination or the vehicle's own magnetic field).  Default: VectorNav VN-100 AHRS, datasheet
value as published: heading 2.0° RMS (magnetic, undisturbed field), at 10 Hz; offset 0.

USBL (acoustic position fixes of the vehicle's locator, at lever arm r, from a topside
transceiver at p_T, NED)::

    ρ = ‖p_s − p_T‖,   σ = σ_0 + k ρ
    p_m = p_s + σ w                       (w ~ 𝒩(0, I₃))
    p_m = p_s + σ w + σ_out w_out         (outlier, probability P_out)
    no fix                                (dropout, probability P_drop)

The fix carries its measurement time t and arrives at t + latency
(:class:`~marine_pbc.navigation.sensor_base.LatencyBuffer`).  Default: Water Linked Underwater
GPS G2, datasheet values as published: accuracy 1 % of the slant range (k = 0.01), position
updates 1 – 4 Hz (default 1 Hz).  The floor σ_0 = 0.05 m, latency 0.5 s, dropout 5 %, outlier
1 % with σ_out = 5 m are assumptions (not in the datasheet) of the order seen on small
vehicles in harbours; set them from your own logs.

Draw sequences: depth 1 normal per sample; heading 1 normal; USBL 2 uniforms [dropout,
outlier] then 6 normals [noise (3), outlier (3)] per fix, dropped or not.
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
)

__all__ = ["DepthSensor", "DepthReading", "HeadingSensor", "HeadingReading", "Usbl",
           "UsblFix", "DEPTH_PARAMETERS", "HEADING_PARAMETERS", "USBL_PARAMETERS",
           "wrap_angle"]

_DEG = math.pi / 180.0
_MBAR = 100.0  # Pa

DEPTH_RATE_HZ = 20.0
HEADING_RATE_HZ = 10.0
USBL_RATE_HZ = 1.0

DEPTH_PARAMETERS: tuple[Parameter, ...] = (
    Parameter("noise_mbar", "noise", 0.2, "mbar", _MBAR, doc="σ_P of the pressure"),
    Parameter("resolution_mbar", "resolution", 0.1, "mbar", _MBAR,
              doc="q: output step (0: none)"),
    Parameter("water_density", "water_density", 1025.0, "kg/m³", kind="positive",
              doc="ρ"),
    Parameter("atmospheric_pressure_mbar", "atmospheric_pressure", 1013.25, "mbar", _MBAR,
              kind="positive", doc="P_atm at the surface"),
    Parameter("gravity", "gravity", STANDARD_GRAVITY, "m/s²", kind="positive", doc="g"),
    Parameter("lever_arm", "lever_arm", (0.0, 0.0, 0.0), "m", kind="vector",
              doc="sensor position r in the body frame"),
)
"""The YAML keys of ``type: depth``."""

HEADING_PARAMETERS: tuple[Parameter, ...] = (
    Parameter("noise_deg", "noise", 2.0, "deg", _DEG, doc="σ_ψ"),
    Parameter("offset_deg", "offset", 0.0, "deg", _DEG, kind="number",
              doc="δψ: constant local offset"),
)
"""The YAML keys of ``type: heading``."""

USBL_PARAMETERS: tuple[Parameter, ...] = (
    Parameter("noise_floor", "noise_floor", 0.05, "m", doc="σ_0"),
    Parameter("noise_per_range", "noise_per_range", 0.01, "m/m", doc="k: σ per metre of range"),
    Parameter("latency", "latency", 0.5, "s", doc="arrival time − measurement time"),
    Parameter("dropout_probability", "dropout_probability", 0.05, "", kind="probability",
              doc="P_drop: a fix is lost"),
    Parameter("outlier_probability", "outlier_probability", 0.01, "", kind="probability",
              doc="P_out: a fix is an outlier"),
    Parameter("outlier_sigma", "outlier_sigma", 5.0, "m", doc="σ_out of an outlier's error"),
    Parameter("transceiver_position", "transceiver_position", (0.0, 0.0, 0.0), "m",
              kind="vector", doc="p_T, the topside transceiver (NED)"),
    Parameter("lever_arm", "lever_arm", (0.0, 0.0, 0.0), "m", kind="vector",
              doc="locator position r in the body frame"),
)
"""The YAML keys of ``type: usbl``."""


def wrap_angle(x: float) -> float:
    """``x`` wrapped to (−π, π]."""
    y = math.remainder(float(x), 2.0 * math.pi)
    return math.pi if y == -math.pi else y


@dataclass(frozen=True)
class DepthReading:
    t: float
    """Measurement time [s]."""
    pressure: float
    """P_m [Pa] (absolute)."""
    depth: float
    """Depth from P_m [m]."""
    true_depth: float
    """z_s [m]."""


class DepthSensor(SampledSensor):
    """Pressure depth sensor (module docstring).  SI parameters; YAML: DEPTH_PARAMETERS."""

    def __init__(self, rate_hz: float, rng: np.random.Generator, *, noise: float = 20.0,
                 resolution: float = 10.0, water_density: float = 1025.0,
                 atmospheric_pressure: float = 101325.0, gravity: float = STANDARD_GRAVITY,
                 lever_arm=(0.0, 0.0, 0.0)) -> None:
        super().__init__(rate_hz, rng)
        self.noise = check_number("noise", noise, nonnegative=True)
        self.resolution = check_number("resolution", resolution, nonnegative=True)
        self.water_density = check_number("water_density", water_density, positive=True)
        self.atmospheric_pressure = check_number("atmospheric_pressure", atmospheric_pressure,
                                                 positive=True)
        self.gravity = check_number("gravity", gravity, positive=True)
        self.lever_arm = check_vector("lever_arm", lever_arm)

    def measure(self, t: float, position, R) -> DepthReading:
        """One sample for the body origin at ``position`` (NED) with attitude ``R``."""
        z = float(position[2]) + float(np.asarray(R, dtype=float)[2] @ self.lever_arm)
        rho_g = self.water_density * self.gravity
        P = self.atmospheric_pressure + rho_g * z + self.noise * float(
            self.rng.standard_normal())
        if self.resolution > 0.0:
            P = self.resolution * round(P / self.resolution)
        return DepthReading(float(t), P, (P - self.atmospheric_pressure) / rho_g, z)


@dataclass(frozen=True)
class HeadingReading:
    t: float
    heading: float
    """ψ_m [rad] in (−π, π]."""
    true_heading: float
    """ψ [rad] as given."""


class HeadingSensor(SampledSensor):
    """Heading with noise and a constant offset (module docstring)."""

    def __init__(self, rate_hz: float, rng: np.random.Generator, *, noise: float = 2.0 * _DEG,
                 offset: float = 0.0) -> None:
        super().__init__(rate_hz, rng)
        self.noise = check_number("noise", noise, nonnegative=True)
        self.offset = check_number("offset", offset)

    def measure(self, t: float, heading: float) -> HeadingReading:
        w = float(self.rng.standard_normal())
        return HeadingReading(float(t), wrap_angle(heading + self.offset + self.noise * w),
                              float(heading))


@dataclass(frozen=True, eq=False)
class UsblFix:
    t_measured: float
    """When the vehicle was where the fix says [s]."""
    t_arrival: float
    """When the fix reaches the vehicle's estimator [s] (t_measured + latency)."""
    position: np.ndarray
    """(3,) p_m, NED [m] (of the locator)."""
    sigma: float
    """σ = σ_0 + k ρ [m] per axis (the nominal error; an outlier's is larger)."""
    outlier: bool
    """Truth: this fix carries an outlier's error."""
    true_position: np.ndarray
    """(3,) p_s [m]."""


class Usbl(SampledSensor):
    """USBL position fixes (module docstring).  SI parameters; YAML: USBL_PARAMETERS."""

    def __init__(self, rate_hz: float, rng: np.random.Generator, *,
                 noise_floor: float = 0.05, noise_per_range: float = 0.01,
                 latency: float = 0.5, dropout_probability: float = 0.05,
                 outlier_probability: float = 0.01, outlier_sigma: float = 5.0,
                 transceiver_position=(0.0, 0.0, 0.0), lever_arm=(0.0, 0.0, 0.0)) -> None:
        super().__init__(rate_hz, rng)
        self.noise_floor = check_number("noise_floor", noise_floor, nonnegative=True)
        self.noise_per_range = check_number("noise_per_range", noise_per_range,
                                            nonnegative=True)
        self.latency = check_number("latency", latency, nonnegative=True)
        self.dropout_probability = check_number("dropout_probability", dropout_probability,
                                                nonnegative=True, at_most=1.0)
        self.outlier_probability = check_number("outlier_probability", outlier_probability,
                                                nonnegative=True, at_most=1.0)
        self.outlier_sigma = check_number("outlier_sigma", outlier_sigma, nonnegative=True)
        self.transceiver_position = check_vector("transceiver_position", transceiver_position)
        self.lever_arm = check_vector("lever_arm", lever_arm)

    def measure(self, t: float, position, R) -> UsblFix | None:
        """The fix measured at ``t`` for the body origin at ``position`` with attitude ``R``,
        or None (a dropout).  Draws 2 uniforms and 6 normals."""
        p_s = np.asarray(position, dtype=float) + np.asarray(R, dtype=float) @ self.lever_arm
        u = self.rng.random(2)
        w = self.rng.standard_normal(6)
        if u[0] < self.dropout_probability:
            return None
        sigma = self.noise_floor + self.noise_per_range * float(
            np.linalg.norm(p_s - self.transceiver_position))
        outlier = bool(u[1] < self.outlier_probability)
        p_m = p_s + sigma * w[:3]
        if outlier:
            p_m = p_m + self.outlier_sigma * w[3:]
        return UsblFix(float(t), float(t) + self.latency, p_m, sigma, outlier, p_s)
