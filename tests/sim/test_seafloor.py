"""DVL beam ranges by ray casting against a model's seafloor (marine_pbc.sim.mujoco.seafloor)
and the DVL's beam validity on them (marine_pbc.navigation.dvl)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from helpers.paths import REPO

from marine_pbc.errors import MarinePbcError, ModelError
from marine_pbc.navigation.dvl import Dvl
from marine_pbc.physics.kinematics import rotation
from marine_pbc.sim.mujoco.seafloor import beam_ranges, seafloor_geoms

FLOOR_DEPTH = 30.0
"""z of the flat seafloor plane [m] (NED, down)."""

PLANE_MJCF = f"""
<mujoco model="flat_seafloor">
  <option gravity="0 0 9.81"/>
  <worldbody>
    <geom name="seafloor" type="plane" pos="0 0 {FLOOR_DEPTH}" zaxis="0 0 -1" size="0 0 1"/>
    <geom name="marker" type="box" pos="0 0 {FLOOR_DEPTH - 5}" size="50 50 0.1"
          contype="0" conaffinity="0"/>
    <body name="vehicle" pos="0 0 10">
      <freejoint/>
      <geom name="hull" type="box" size="0.2 0.3 0.1"/>
    </body>
  </worldbody>
</mujoco>
"""
"""A flat seafloor at FLOOR_DEPTH; a marker box above it (not seafloor: must not block)."""

SLOPE_HALF_SIZE, SLOPE_RISE = 200.0, 5.0
"""The height field spans ±200 m and rises 5 m across (a 1.25 % slope, linear: its two
triangles are one plane)."""

HFIELD_MJCF = f"""
<mujoco model="sloping_seafloor">
  <asset><hfield name="bottom" nrow="2" ncol="2"
                 size="{SLOPE_HALF_SIZE} {SLOPE_HALF_SIZE} {SLOPE_RISE} 1"
                 elevation="0 1 0 1"/></asset>
  <worldbody>
    <geom name="seafloor_field" type="hfield" hfield="bottom" pos="0 0 {FLOOR_DEPTH}"
          zaxis="0 0 -1"/>
    <body name="vehicle" pos="0 0 10"><freejoint/><geom type="sphere" size="0.1"/></body>
  </worldbody>
</mujoco>
"""

ROUND_OFF = 1e-12
"""Relative agreement of a ray distance with h / cos(angle): both are a few floating-point
operations on O(10) m values."""

BAND_MARGIN = 1e-6
"""Altitude just inside / just outside the valid band [m]: far above the round-off of a
range (~1e-14 m), far below any DVL resolution."""


def _state(model: mujoco.MjModel, position, rpy) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:3] = position
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rotation(*rpy).reshape(-1))
    data.qpos[3:7] = quat
    mujoco.mj_forward(model, data)
    return data


@pytest.fixture(scope="module")
def plane_model():
    return mujoco.MjModel.from_xml_string(PLANE_MJCF)


def _ranges(model, dvl: Dvl, position, rpy):
    data = _state(model, position, rpy)
    R = data.xmat[1].reshape(3, 3)
    site = dvl.site_position(data.xpos[1], R)
    return beam_ranges(model, data, site, dvl.beam_directions(R), dvl.max_range), site, R


@pytest.mark.parametrize("rpy", [(0.0, 0.0, 0.0), (0.1, -0.15, 2.0), (-0.2, 0.05, -1.0)])
def test_flat_seafloor_ranges_equal_the_geometry(plane_model, rpy):
    dvl = Dvl(5, np.random.default_rng(0), lever_arm=(0.1, 0.0, 0.2))
    rho, site, R = _ranges(plane_model, dvl, [3.0, -2.0, 10.0], rpy)
    h = FLOOR_DEPTH - site[2]
    dirs = dvl.beam_directions(R)
    assert np.allclose(rho, h / dirs[:, 2], rtol=ROUND_OFF, atol=0)
    if rpy == (0.0, 0.0, 0.0):
        assert np.allclose(rho, h / math.cos(dvl.beam_angle), rtol=ROUND_OFF, atol=0)


@pytest.mark.parametrize("rpy", [(0.0, 0.0, 0.3), (0.2, -0.1, 1.2)])
def test_sloping_height_field_ranges_equal_the_geometry(rpy):
    """In the field's frame (X = geom_xmat, origin at its position) its surface is the plane
    z_l = a (x_l + half size), a = rise / (2 half size); a beam p + ρ d meets it at
    ρ = (a (p_x + L) − p_z) / (d_z − a d_x), all in that frame."""
    model = mujoco.MjModel.from_xml_string(HFIELD_MJCF)
    dvl = Dvl(5, np.random.default_rng(0))
    rho, site, R = _ranges(model, dvl, [20.0, -35.0, 12.0], rpy)
    data = _state(model, [20.0, -35.0, 12.0], rpy)
    X = data.geom_xmat[0].reshape(3, 3)
    p = X.T @ (site - data.geom_xpos[0])
    d = dvl.beam_directions(R) @ X  # rows: Xᵀ d
    a = SLOPE_RISE / (2 * SLOPE_HALF_SIZE)
    expect = (a * (p[0] + SLOPE_HALF_SIZE) - p[2]) / (d[:, 2] - a * d[:, 0])
    assert np.allclose(rho, expect, rtol=ROUND_OFF, atol=0)
    assert np.ptp(rho) > 0.05  # the slope is seen (a flat floor would give equal ranges)


@pytest.mark.parametrize("edge,inside", [("max", True), ("max", False), ("min", True),
                                         ("min", False)])
def test_beams_drop_out_exactly_at_the_altitude_band(plane_model, edge, inside):
    dvl = Dvl(5, np.random.default_rng(1), min_altitude=0.5, max_altitude=15.0)
    bound = dvl.max_altitude if edge == "max" else dvl.min_altitude
    sign = (-1.0 if inside else 1.0) * (1.0 if edge == "max" else -1.0)
    altitude = bound + sign * BAND_MARGIN
    rho, _, _ = _ranges(plane_model, dvl, [0.0, 0.0, FLOOR_DEPTH - altitude], (0, 0, 0))
    reading = dvl.measure(0.0, np.zeros(6), ranges=rho)
    assert reading.beams_valid.tolist() == [inside] * 4
    assert reading.valid == inside
    if inside:
        assert reading.altitude == pytest.approx(altitude, rel=ROUND_OFF)


def test_tilted_dvl_loses_the_far_beams_and_its_fix_with_them(plane_model):
    """Pitched by θ, two beams look more steeply down and two more slanted; at an altitude
    where only the slanted pair's ρ cos β exceeds max_altitude, that pair drops out: two
    beams left, no fix (3 needed)."""
    dvl = Dvl(5, np.random.default_rng(2), max_altitude=20.0)
    theta = 0.25
    data = _state(plane_model, [0.0, 0.0, 0.0], (0.0, theta, 0.0))
    dirs = dvl.beam_directions(data.xmat[1].reshape(3, 3))
    k = math.cos(dvl.beam_angle) / dirs[:, 2]  # ρ cos β = altitude · k
    assert np.sort(k)[2] > np.sort(k)[1] * (1 + 1e-3)  # two pairs, well apart
    altitude = 20.0 / np.sort(k)[1] * (1 - 1e-6)  # only the two largest k are out
    rho, _, _ = _ranges(plane_model, dvl, [0.0, 0.0, FLOOR_DEPTH - altitude], (0.0, theta, 0))
    reading = dvl.measure(0.0, np.zeros(6), ranges=rho)
    assert reading.beams_valid.sum() == 2 and not reading.valid
    assert set(np.flatnonzero(~reading.beams_valid)) == set(np.argsort(k)[2:])


def test_no_return_above_max_range_or_looking_up(plane_model):
    data = _state(plane_model, [0.0, 0.0, 10.0], (0, 0, 0))
    r = beam_ranges(plane_model, data, [0.0, 0.0, 10.0], [[0, 0, 1.0], [0, 0, -1.0]], 19.0)
    assert r.tolist() == [math.inf, math.inf]
    r = beam_ranges(plane_model, data, [0.0, 0.0, 10.0], [[0, 0, 1.0]], 21.0)
    assert r.tolist() == [20.0]  # through the marker box, which is not seafloor
    with pytest.raises(ValueError, match="unit"):
        beam_ranges(plane_model, data, [0.0, 0.0, 10.0], [[0, 0, 2.0]], 21.0)


def test_a_model_without_seafloor_is_one_clear_error():
    model = mujoco.MjModel.from_xml_path(str(REPO / "models" / "bluerov2_heavy.xml"))
    with pytest.raises(ModelError) as info:
        seafloor_geoms(model)
    assert isinstance(info.value, MarinePbcError)
    message = str(info.value)
    assert "seafloor" in message and "\n" not in message
