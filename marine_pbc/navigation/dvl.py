"""A four-beam Janus Doppler velocity log (DVL): bottom-track or water-track velocity.

Geometry (DVL frame d: z along the instrument's axis, towards the seafloor when mounted
looking down; R_bd = DVL → body; lever arm r_d in the body frame).  Beam i (i = 1..4) leaves
at the beam angle β from the axis, at azimuth α_i = α_0 + (i − 1)·90°::

    b_i = [sin β cos α_i, sin β sin α_i, cos β]          (DVL frame, unit vector)

The velocity of the instrument, in DVL axes::

    v_d = R_bdᵀ (v + ω × r_d)                          bottom track (seafloor at rest)
    v_d = R_bdᵀ (v − Rᵀ v_cⁿ + ω × r_d)                water track (relative to the current)

Each beam measures its radial component y_i = b_iᵀ v_d + σ_beam w_i, with
σ_beam = √2 sin β (σ_0 + k ‖v_d‖): then the least-squares velocity of the four beams has a
horizontal error of σ_0 + k ‖v_d‖ per axis (B = [b_iᵀ], BᵀB = diag(2 sin²β, 2 sin²β,
4 cos²β)), the form datasheets give ("±k of speed ±σ_0").

Validity (bottom track): beam i is valid when its range ρ_i (to the seafloor along b_i, from
:func:`marine_pbc.sim.mujoco.seafloor.beam_ranges`, or any source; inf = no return) has an
altitude along the axis ρ_i cos β inside [min_altitude, max_altitude].  A fix needs at least
``min_beams`` (3) valid beams; it is the least-squares solution of the valid beams,
v̂ = (B_vᵀ B_v)⁻¹ B_vᵀ y_v, with covariance σ_beam² (B_vᵀ B_v)⁻¹.  Water track uses all
beams (no ranges).

Default parameters: Water Linked DVL A50, datasheet values as published: 4 beams at 22.5°,
altitude 0.05 – 50 m, velocity update rate 2 – 15 Hz (the default 4 Hz is its rate near its
maximum altitude; shallower it pings faster), long-term accuracy ±1.01 % ±0.1 cm/s, taken
as the 1σ k = 0.0101, σ_0 = 0.001 m/s.  (The Nortek DVL1000 has 25° beams and a 0.1 %
accuracy: ``beam_angle_deg: 25``, ``noise_fraction: 0.001``.)

Draw sequence: 4 normals per sample, beam order, valid or not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marine_pbc.navigation.sensor_base import (
    Parameter,
    SampledSensor,
    SensorParameterError,
    check_number,
    check_vector,
    mounting_rotation,
)

__all__ = ["Dvl", "DvlReading", "DVL_PARAMETERS", "janus_beams", "DVL_MODES"]

_DEG = math.pi / 180.0

DVL_RATE_HZ = 4.0
"""Default ping rate [Hz]."""

DVL_MODES = ("bottom", "water")
"""``mode``: bottom track (needs the beam ranges) or water track (relative to the current)."""

DVL_PARAMETERS: tuple[Parameter, ...] = (
    Parameter("mode", "mode", "bottom", "", kind="choice", choices=DVL_MODES,
              doc="bottom track or water track"),
    Parameter("beam_angle_deg", "beam_angle", 22.5, "deg", _DEG, kind="positive",
              doc="angle β of each beam from the DVL axis", below=90.0),
    Parameter("beam_azimuth_deg", "beam_azimuth", 45.0, "deg", _DEG, kind="number",
              doc="azimuth α_0 of beam 1 about the DVL axis from its x axis"),
    Parameter("min_altitude", "min_altitude", 0.05, "m", doc="lowest valid altitude"),
    Parameter("max_altitude", "max_altitude", 50.0, "m", kind="positive",
              doc="highest valid altitude"),
    Parameter("min_beams", "min_beams", 3, "", kind="integer", choices=(3, 4),
              doc="valid beams a fix needs"),
    Parameter("noise_floor", "noise_floor", 0.001, "m/s",
              doc="σ_0: horizontal velocity σ at zero speed"),
    Parameter("noise_fraction", "noise_fraction", 0.0101, "",
              doc="k: horizontal velocity σ per unit speed"),
    Parameter("lever_arm", "lever_arm", (0.0, 0.0, 0.0), "m", kind="vector",
              doc="DVL position r_d in the body frame"),
    Parameter("mounting_rpy_deg", "mounting_rpy", (0.0, 0.0, 0.0), "deg", _DEG,
              kind="vector", doc="DVL axes relative to the body (zeros: looking down, x forward)"),
)
"""The YAML keys of ``type: dvl``."""


def janus_beams(beam_angle: float, beam_azimuth: float = math.pi / 4) -> np.ndarray:
    """B (4, 3): the unit beam vectors b_i in the DVL frame (module docstring)."""
    alpha = beam_azimuth + np.arange(4) * (math.pi / 2)
    s, c = math.sin(beam_angle), math.cos(beam_angle)
    return np.column_stack([s * np.cos(alpha), s * np.sin(alpha), np.full(4, c)])


@dataclass(frozen=True, eq=False)
class DvlReading:
    """One DVL ping."""

    t: float
    """Measurement time [s]."""
    valid: bool
    """True when the ping is a fix (at least ``min_beams`` valid beams)."""
    velocity: np.ndarray
    """(3,) v̂_d in DVL axes [m/s]; NaN when not valid."""
    covariance: np.ndarray
    """(3, 3) covariance of ``velocity`` [m²/s²]; NaN when not valid."""
    beams_valid: np.ndarray
    """(4,) bool: which beams returned inside the altitude band."""
    beam_velocity: np.ndarray
    """(4,) measured radial velocities y_i [m/s] (NaN for invalid beams)."""
    altitude: float
    """Mean ρ_i cos β of the valid beams [m]; NaN when none (or in water track)."""
    true_velocity: np.ndarray
    """(3,) v_d, the truth the ping measured (for the estimation error)."""


class Dvl(SampledSensor):
    """Janus DVL (module docstring: the equations).  Parameters in SI: see
    :data:`DVL_PARAMETERS` for their YAML keys and units."""

    def __init__(self, rate_hz: float, rng: np.random.Generator, *, mode: str = "bottom",
                 beam_angle: float = 22.5 * _DEG, beam_azimuth: float = math.pi / 4,
                 min_altitude: float = 0.05, max_altitude: float = 50.0, min_beams: int = 3,
                 noise_floor: float = 0.001, noise_fraction: float = 0.0101,
                 lever_arm=(0.0, 0.0, 0.0), mounting_rpy=(0.0, 0.0, 0.0)) -> None:
        super().__init__(rate_hz, rng)
        if mode not in DVL_MODES:
            raise SensorParameterError("mode", mode, "one of " + ", ".join(DVL_MODES))
        self.mode = mode
        self.beam_angle = check_number("beam_angle", beam_angle, positive=True,
                                       below=math.pi / 2)
        self.beam_azimuth = check_number("beam_azimuth", beam_azimuth)
        self.min_altitude = check_number("min_altitude", min_altitude, nonnegative=True)
        self.max_altitude = check_number("max_altitude", max_altitude, positive=True)
        if not self.max_altitude > self.min_altitude:
            raise SensorParameterError("max_altitude", max_altitude,
                                       f"an altitude above min_altitude = {min_altitude:g} m")
        if isinstance(min_beams, bool) or min_beams not in (3, 4):
            raise SensorParameterError("min_beams", min_beams, "3 or 4")
        self.min_beams = int(min_beams)
        self.noise_floor = check_number("noise_floor", noise_floor, nonnegative=True)
        self.noise_fraction = check_number("noise_fraction", noise_fraction, nonnegative=True)
        self.lever_arm = check_vector("lever_arm", lever_arm)
        self.R_bd = mounting_rotation("mounting_rpy", mounting_rpy)
        B = janus_beams(self.beam_angle, self.beam_azimuth)
        B.setflags(write=False)
        self.beams = B
        """(4, 3) b_i in the DVL frame."""
        self._cos = math.cos(self.beam_angle)
        self._beam_scale = math.sqrt(2.0) * math.sin(self.beam_angle)

    @property
    def max_range(self) -> float:
        """Longest beam range that can be valid, max_altitude / cos β [m]."""
        return self.max_altitude / self._cos

    def beam_directions(self, R) -> np.ndarray:
        """(4, 3) unit beam vectors in NED for the body attitude ``R`` (body → NED)."""
        return self.beams @ (np.asarray(R, dtype=float) @ self.R_bd).T

    def site_position(self, position, R) -> np.ndarray:
        """(3,) NED position of the DVL for the body origin at ``position``."""
        return np.asarray(position, dtype=float) + np.asarray(R, dtype=float) @ self.lever_arm

    def beams_valid(self, ranges) -> np.ndarray:
        """(4,) bool: min_altitude <= ρ_i cos β <= max_altitude (NaN or inf: invalid)."""
        rho = np.asarray(ranges, dtype=float)
        if rho.shape != (4,):
            raise ValueError(f"ranges must have shape (4,), got {rho.shape}")
        h = rho * self._cos
        with np.errstate(invalid="ignore"):
            return np.isfinite(h) & (h >= self.min_altitude) & (h <= self.max_altitude)

    def true_velocity(self, nu, R=None, current_ned=None) -> np.ndarray:
        """v_d (3,): the instrument's velocity over ground (bottom) or through the water."""
        nu = np.asarray(nu, dtype=float)
        if nu.shape != (6,):
            raise ValueError(f"nu must be the 6-DOF body velocity, got shape {nu.shape}")
        v = nu[:3] + np.cross(nu[3:], self.lever_arm)
        if self.mode == "water" and current_ned is not None:
            v = v - np.asarray(R, dtype=float).T @ np.asarray(current_ned, dtype=float)
        return self.R_bd.T @ v

    def measure(self, t: float, nu, R=None, ranges=None, current_ned=None) -> DvlReading:
        """One ping at time ``t``: ``nu`` (6,) the body velocity [v, ω]; ``R`` body → NED
        (water track with a current); ``ranges`` (4,) the beam ranges (bottom track);
        ``current_ned`` (3,) the current (water track).  Draws 4 normals."""
        v_d = self.true_velocity(nu, R, current_ned)
        if self.mode == "bottom":
            if ranges is None:
                raise ValueError("bottom track needs the four beam ranges")
            ok = self.beams_valid(ranges)
        else:
            ok = np.ones(4, dtype=bool)
        sigma = self._beam_scale * (self.noise_floor + self.noise_fraction
                                    * float(np.linalg.norm(v_d)))
        y = self.beams @ v_d + sigma * self.rng.standard_normal(4)
        y[~ok] = np.nan
        nan3 = np.full(3, np.nan)
        if self.mode == "bottom" and ok.any():
            altitude = float(np.mean(np.asarray(ranges, dtype=float)[ok]) * self._cos)
        else:
            altitude = math.nan
        if int(ok.sum()) < self.min_beams:
            return DvlReading(float(t), False, nan3, np.full((3, 3), np.nan), ok, y,
                              altitude, v_d)
        Bv = self.beams[ok]
        info = np.linalg.inv(Bv.T @ Bv)
        v_hat = info @ (Bv.T @ y[ok])
        return DvlReading(float(t), True, v_hat, sigma * sigma * info, ok, y, altitude, v_d)
