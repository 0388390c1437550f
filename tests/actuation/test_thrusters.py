"""Thrust curves, their inverses, limits, dead band and rate limit
(marine_pbc.actuation.thrusters)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.thrust_cases import CYCLING_FORCES  # noqa: F401

from marine_pbc.actuation.thrusters import (
    T200,
    T200_V_PEAK,
    TableCurve,
    ThrusterModel,
    per_thruster_limits,
    t200_force,
    t200_inverse,
    t200_slope,
)
from marine_pbc.errors import ThrusterError

ROUND_TRIP_TOL = 1e-12
"""Issue requirement: F(F⁻¹(f)) = f to 1e-12 [N] (|F| ≤ 31 N, so this is ~30 ulp of the
largest force: the Newton iteration stops at round-off, a few ulp)."""

PAPER_ROUNDING = 0.05
"""F(±1) = ±30.4 N as printed (one decimal): within half a unit of the last digit."""

SLOPE_FD_RTOL = 1e-7
"""Central differences with step 1e-5 on a degree-9 polynomial: truncation ~h² F‴ ≈ 1e-7."""

rng = np.random.default_rng(20261216)


def test_t200_values():
    assert abs(t200_force(1.0) - 30.4) <= PAPER_ROUNDING
    assert abs(t200_force(-1.0) + 30.4) <= PAPER_ROUNDING
    assert t200_force(0.0) == 0.0
    V = 0.5
    expected = -140.3 * V**9 + 389.9 * V**7 - 404.1 * V**5 + 176.0 * V**3 + 8.9 * V
    assert t200_force(V) == pytest.approx(expected, rel=1e-15)
    for V in np.linspace(-1, 1, 41):
        h = 1e-5
        fd = (t200_force(V + h) - t200_force(V - h)) / (2 * h)
        assert t200_slope(V) == pytest.approx(fd, rel=SLOPE_FD_RTOL, abs=1e-9)


def test_t200_monotone_on_its_command_range_and_peak():
    # the fit is not monotone on all of [−1, 1]: F′(1) = −17 N, it peaks at V* ≈ 0.97166
    assert t200_slope(1.0) == pytest.approx(-17.0, abs=1e-9)
    assert 0.9716 < T200_V_PEAK < 0.9717
    assert abs(t200_slope(T200_V_PEAK)) < 1e-10
    V = np.linspace(-T200_V_PEAK, T200_V_PEAK, 20001)
    F = np.array([t200_force(v) for v in V])
    assert np.all(np.diff(F) > 0)
    assert t200_force(T200_V_PEAK) > t200_force(1.0)  # 30.62 N > 30.4 N
    assert T200.domain == (-T200_V_PEAK, T200_V_PEAK)


def test_t200_inverse_round_trip():
    lo, hi = T200.domain
    fmax = t200_force(hi)
    for f in np.concatenate([rng.uniform(-fmax, fmax, 500), [0.0, 1e-12, -3e-7, fmax, -fmax]]):
        V = t200_inverse(float(f), lo, hi)
        assert lo <= V <= hi
        assert abs(t200_force(V) - f) <= ROUND_TRIP_TOL
    # command round trip where the curve is not flat: |ΔV| ≤ ε|F| / F′
    for V in rng.uniform(-0.9, 0.9, 500):
        back = t200_inverse(t200_force(float(V)), lo, hi)
        assert abs(back - V) <= 1e-13 / min(t200_slope(V), 1.0) + 1e-15
    assert t200_inverse(1e3, lo, hi) == hi and t200_inverse(-1e3, lo, hi) == lo




def test_t200_inverse_where_newton_cycles():
    lo, hi = T200.domain
    near = np.array(CYCLING_FORCES)[:, None] + np.linspace(-1e-9, 1e-9, 2001)[None, :]
    for f in np.concatenate([CYCLING_FORCES, -near.ravel(), near.ravel()]).tolist():
        assert abs(t200_force(t200_inverse(f, lo, hi)) - f) <= ROUND_TRIP_TOL, f


def test_table_interpolation_and_inverse():
    pts = [[-1.0, -20.0], [-0.1, -0.5], [0.0, 0.0], [0.2, 1.0], [1.0, 40.0]]
    curve = TableCurve(pts)
    assert curve.domain == (-1.0, 1.0)
    for c, f in pts:
        assert curve.force(c) == f
    assert curve.force(0.6) == pytest.approx(1.0 + 39.0 * 0.5, rel=1e-15)
    assert curve.force(-0.55) == pytest.approx(-20.0 + 19.5 * 0.5, rel=1e-15)
    assert curve.force(5.0) == 40.0 and curve.force(-5.0) == -20.0  # clipped to the domain
    for f in rng.uniform(-20, 40, 300):
        c = curve.inverse(float(f), -1.0, 1.0)
        assert abs(curve.force(c) - f) <= ROUND_TRIP_TOL
    for c in rng.uniform(-1, 1, 300):
        assert curve.inverse(curve.force(float(c)), -1.0, 1.0) == pytest.approx(c, abs=1e-14)
    assert curve.inverse(1.0, -1.0, 0.1) == 0.1  # clipped to the given range


@pytest.mark.parametrize("pts, match", [
    ([[0, 0]], "2 to 64"),
    ([[0, 0], [1, 1], [1, 2]], "commands must be strictly increasing: point 2"),
    ([[0, 0], [1, 1], [2, 0.5]], "forces must be strictly increasing: point 2"),
    ([[0, 0], [1, float("nan")]], "finite"),
    ([[0, 0, 1], [1, 1, 1]], "pairs"),
    ("abc", "number pairs"),
])
def test_table_validation(pts, match):
    with pytest.raises(ThrusterError, match=match):
        TableCurve(pts)


def test_model_ranges_and_commands():
    lims = [[-25.0, 30.0], [-np.inf, 20.0]]
    tm = ThrusterModel(2, T200, lims)
    lo, hi = T200.domain
    # thruster 1: both limits inside the curve's range; thruster 2: the reverse side is the curve's
    assert t200_force(tm.command_range[0, 0]) == pytest.approx(-25.0, abs=ROUND_TRIP_TOL)
    assert t200_force(tm.command_range[0, 1]) == pytest.approx(30.0, abs=ROUND_TRIP_TOL)
    assert tm.command_range[1, 0] == lo
    np.testing.assert_array_equal(tm.force_range[:, 0],
                                  [t200_force(tm.command_range[0, 0]), t200_force(lo)])
    cmd, f = tm.apply([100.0, -100.0], first=True, elapsed=0.0, h=0.01)
    np.testing.assert_array_equal(cmd, [tm.command_range[0, 1], lo])
    np.testing.assert_array_equal(f, [tm.force_range[0, 1], tm.force_range[1, 0]])  # exact bounds
    cmd, f = tm.apply([10.0, -3.0], first=True, elapsed=0.0, h=0.01)
    np.testing.assert_allclose(f, [10.0, -3.0], atol=ROUND_TRIP_TOL)
    # ideal with limits: the command is the clipped force
    ideal = ThrusterModel(2, None, [[-5.0, 8.0]] * 2)
    cmd, f = ideal.apply([10.0, -1.0], first=True, elapsed=0.0, h=0.01)
    np.testing.assert_array_equal(cmd, [8.0, -1.0])
    np.testing.assert_array_equal(f, cmd)


def test_dead_band():
    tm = ThrusterModel(3, T200, None, dead_band=0.05)
    small = t200_force(0.049)  # command 0.049 < δ
    cmd, f = tm.apply([small, -small, t200_force(0.051)], first=True, elapsed=0.0, h=0.01)
    assert cmd[0] == pytest.approx(0.049, abs=1e-14) and cmd[1] == pytest.approx(-0.049, abs=1e-14)
    assert f[0] == 0.0 and f[1] == 0.0
    assert f[2] == pytest.approx(t200_force(0.051), abs=ROUND_TRIP_TOL)  # outside: the curve
    assert ThrusterModel(1, None, None, dead_band=2.0).apply([1.999], first=True, elapsed=0.0,
                                                             h=0.01)[1][0] == 0.0


def test_rate_limit():
    R, h = 50.0, 0.01
    tm = ThrusterModel(1, None, None, rate_limit=R)
    forces = []
    for _ in range(30):
        # RK4-like stages inside the step: bounded by R·elapsed from the step's start value
        _, f_first = tm.apply([10.0], first=True, elapsed=0.0, h=h)
        s = tm.state[0]
        _, f_mid = tm.apply([10.0], first=False, elapsed=h / 2, h=h)
        assert f_first[0] == s
        assert f_mid[0] == min(10.0, s + R * h / 2)
        forces.append(f_first[0])
    forces = np.array(forces)
    np.testing.assert_allclose(np.diff(forces[:20]), R * h, rtol=1e-12)  # rising at R
    assert forces[0] == pytest.approx(R * h)  # from rest
    assert forces[-1] == 10.0  # reached and held
    # the final row's evaluation does not commit
    before = tm.state.copy()
    tm.apply([-10.0], first=True, elapsed=0.0, h=h, commit=False)
    np.testing.assert_array_equal(tm.state, before)
    # a rate limit that never binds changes nothing
    loose, free = ThrusterModel(1, T200, None, rate_limit=1e9), ThrusterModel(1, T200, None)
    for u in (3.0, -7.0, 12.0):
        assert loose.apply([u], first=True, elapsed=0.0, h=h)[1][0] == \
            free.apply([u], first=True, elapsed=0.0, h=h)[1][0]
    tm.reset()
    assert tm.state[0] == 0.0


def test_validation_errors():
    with pytest.raises(ThrusterError, match="outside the curve's force range"):
        ThrusterModel(1, T200, [[31.0, 40.0]])
    with pytest.raises(ThrusterError, match="dead band"):
        ThrusterModel(1, T200, None, dead_band=-1.0)
    with pytest.raises(ThrusterError, match="rate limit"):
        ThrusterModel(1, T200, None, rate_limit=0.0)
    with pytest.raises(ThrusterError, match="one \\[min, max\\] pair or 4 pairs"):
        per_thruster_limits([[1, 2], [3, 4]], 4)
    np.testing.assert_array_equal(per_thruster_limits([-1, 2], 3), [[-1, 2]] * 3)
    assert math.isinf(per_thruster_limits(None, 2)[0, 0])


def test_a_dead_band_must_not_swallow_a_side_of_the_command_range():
    from marine_pbc.errors import DeadBandError

    with pytest.raises(DeadBandError, match="thruster 2"):
        ThrusterModel(2, T200, [[-30, 30], [-30, 1.0]], dead_band=0.2)  # F⁻¹(1 N) ≈ 0.11
    with pytest.raises(DeadBandError):
        ThrusterModel(1, None, [[-5, 5]], dead_band=5.0)
    # a forward-only thruster has no reverse side to lose: its dead band is fine
    th = ThrusterModel(1, None, [[0.0, 30.0]], dead_band=0.5)
    assert th.apply(np.array([10.0]), first=True, elapsed=0.0, h=0.01)[1][0] == 10.0


# ----------------------------------------------------------------------------- dead-band edge
# The dead band is open: |c| < δ gives zero force, |c| = δ gives F(δ). A mutation campaign
# changed `<` to `<=` in thrusters.py and in _thrusters.c and no test failed (issue D);
# these pin the edge bit for bit at ±δ and one ulp either side, in numpy and in C.

DEAD_BAND_EDGE = 0.05
"""δ of the edge tests (any positive double works; 0.05 V is a typical T200 dead band)."""


def _edge_commands(delta: float) -> tuple[np.ndarray, np.ndarray]:
    """Commands ±δ and one ulp either side, and the force an ideal thruster gives each."""
    inside = [np.nextafter(delta, 0.0), np.nextafter(-delta, 0.0)]
    edge_and_outside = [delta, -delta, np.nextafter(delta, np.inf), np.nextafter(-delta, -np.inf)]
    c = np.array([*inside, *edge_and_outside])
    return c, np.array([0.0, 0.0, *edge_and_outside])


@pytest.mark.parametrize("curve", [None, T200, TableCurve([[-1, -20], [0, 0], [1, 35]])],
                         ids=["ideal", "t200", "table"])
def test_dead_band_edge_numpy_static_force(curve):
    th = ThrusterModel(1, curve, None, dead_band=DEAD_BAND_EDGE)
    c, _ = _edge_commands(DEAD_BAND_EDGE)
    got = np.array([th.static_force(float(x)) for x in c])
    expected = np.array([0.0, 0.0, *(th._F(float(x)) for x in c[2:])])
    assert np.all(expected[2:] != 0.0)  # the edge and beyond: the curve's force
    np.testing.assert_array_equal(got, expected)


def _c_apply(th: ThrusterModel, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    import ctypes

    from marine_pbc.actuation.allocation import Allocator
    from marine_pbc.sim.native import _native
    from marine_pbc.sim.native._actuation import make_act

    m = th.m
    act, keep = make_act(Allocator(np.eye(m)[:3], None), th, 3, m)
    cmd, f = np.zeros(m), np.zeros(m)
    _native.load().lib.mpbc_thrusters_apply(
        ctypes.addressof(act), m, u.ctypes.data_as(_native._D), 1, 0.0, 0.01,
        cmd.ctypes.data_as(_native._D), f.ctypes.data_as(_native._D))
    del keep
    return cmd, f


@pytest.mark.parametrize("simulator", ["numpy", "c"])
def test_dead_band_edge_bit_for_bit(simulator):
    """Ideal thrusters (command = requested force, exactly): requests at ±δ and one ulp
    either side; inside gives +0.0, the edge and outside give the command itself."""
    c, expected = _edge_commands(DEAD_BAND_EDGE)
    th = ThrusterModel(len(c), None, None, dead_band=DEAD_BAND_EDGE)
    u = c.copy()
    cmd, f = (th.apply(u, first=True, elapsed=0.0, h=0.01) if simulator == "numpy"
              else _c_apply(th, u))
    np.testing.assert_array_equal(cmd, c)
    np.testing.assert_array_equal(f, expected)
    assert f.tobytes() == expected.tobytes()  # bit for bit (zeros are +0.0)
