"""Tests of marine_pbc.guidance.references: analytic derivatives, continuity, tangent headings."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from marine_pbc.guidance.references import Circle, ConstantPose, Helix, Sinusoid, Waypoints

FD_STEP = 1e-5
"""Central-difference step [s]."""

FD_TOL = 1e-6
"""Central differences have truncation error h²/6·|f'''| (< 1e-9 here: the
references have |f'''| ≲ 10 over the tested times) plus rounding ε·|f|/h
(≈ 2e-16·30/1e-5 ≈ 1e-9); 1e-6 leaves a wide margin yet catches any wrong
term in an analytic derivative (those are of order 1e-3 or more)."""

EDGE_DELTA = 1e-7
"""Half-gap [s] used to compare values just before and after a segment boundary."""

CONT_TOL = 1e-5
"""A continuous quantity changes by at most |derivative|·2δ ≲ 10·2e-7 across
the gap 2·EDGE_DELTA; a discontinuity of a C² quintic spline would be O(1e-2)."""

EXACT_TOL = 1e-12
"""Identities that hold to rounding (values of order 1–100)."""

HEADING_TOL = 1e-9
"""[rad] headings computed two ways (the reference's ψ* vs atan2 of its velocity, or
the phase ωt vs its closed form) agree to rounding, ≈ 1e-15 rad per radian of
angle (|ψ| ≲ 15 rad here); 1e-9 rad leaves margin yet catches any wrong heading."""

HEADING_DEG_TOL = 1e-6
"""[deg] the same heading in degrees: HEADING_TOL × 180/π ≈ 6e-8°, rounded up."""

PAPER_SPEED_TOL = 1e-4
"""[m/s] the paper quotes the circle's surge speed to four decimals (0.2932 m/s;
exactly 2π·3.5/75 = 0.29322 m/s), so agreement is to that rounding scale."""

PEAK_TOL = 1e-6
"""[m] the sinusoid's sampled extremes vs its amplitude: the peaks t = 7.5 + 15k s lie
on the 0.1 s sampling grid (up to rounding of the grid times), so the sampled extreme
equals the amplitude to ≈ 1e-15 m; 1e-6 m leaves margin."""


def fd_errors(ref, t: float) -> tuple[float, float]:
    """Largest |FD − analytic| for η̇* and η̈* at t."""
    e_p, d_p, _ = ref.evaluate(t + FD_STEP)
    e_m, d_m, _ = ref.evaluate(t - FD_STEP)
    _, d, dd = ref.evaluate(t)
    err_d = np.max(np.abs((e_p - e_m) / (2 * FD_STEP) - d))
    err_dd = np.max(np.abs((d_p - d_m) / (2 * FD_STEP) - dd))
    return float(err_d), float(err_dd)


def assert_derivatives(ref, times) -> None:
    for t in times:
        eta, d, dd = ref.evaluate(t)
        assert eta.shape == d.shape == dd.shape == (ref.n,)
        err_d, err_dd = fd_errors(ref, t)
        assert err_d < FD_TOL, (t, err_d)
        assert err_dd < FD_TOL, (t, err_dd)


def assert_tangent(ref, times) -> None:
    """ψ* = atan2(ẏ*, ẋ*) modulo 2π."""
    for t in times:
        eta, d, _ = ref.evaluate(t)
        psi = eta[-1]
        want = math.atan2(d[1], d[0])
        diff = (psi - want + math.pi) % (2 * math.pi) - math.pi
        assert abs(diff) < HEADING_TOL, (t, psi, want)


def assert_continuous_heading(ref, t0: float, t1: float, max_step: float) -> np.ndarray:
    ts = np.linspace(t0, t1, 4001)
    psi = np.array([ref.evaluate(t)[0][-1] for t in ts])
    assert np.max(np.abs(np.diff(psi))) < max_step
    return psi


TIMES = np.linspace(-3.0, 160.0, 37)

# ------------------------------------------------------------------ circle & helix


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("n", [3, 6])
def test_circle_derivatives_and_tangent(direction, n):
    ref = Circle(
        3.5, 75.0, center=(1.0, -2.0), start_phase=0.3, direction=direction, n=n, depth=4.0
    )
    assert ref.n == n
    assert_derivatives(ref, TIMES)
    assert_tangent(ref, TIMES)
    eta, d, dd = ref.evaluate(12.3)
    assert math.hypot(eta[0] - 1.0, eta[1] + 2.0) == pytest.approx(3.5, abs=EXACT_TOL)
    assert math.hypot(d[0], d[1]) == pytest.approx(ref.speed, abs=EXACT_TOL)
    if n == 6:
        np.testing.assert_array_equal(eta[2:5], [4.0, 0.0, 0.0])
        np.testing.assert_array_equal(d[2:5], 0.0)


def test_circle_paper_scenario_1():
    """Radius 3.5 m, period 75 s: surge ≈ 0.29 m/s, heading ≈ 810° at t = 150 s."""
    ref = Circle(3.5, 75.0)
    assert ref.speed == pytest.approx(0.2932, abs=PAPER_SPEED_TOL)
    eta0, d0, _ = ref.evaluate(0.0)
    np.testing.assert_allclose(eta0, [3.5, 0.0, math.pi / 2], atol=EXACT_TOL)
    psi = assert_continuous_heading(ref, 0.0, 150.0, max_step=0.01)
    assert psi[-1] - psi[0] == pytest.approx(4 * math.pi, abs=HEADING_TOL)  # never wrapped
    assert math.degrees(psi[-1]) == pytest.approx(810.0, abs=HEADING_DEG_TOL)
    assert d0[2] == pytest.approx(2 * math.pi / 75.0, abs=EXACT_TOL)


def test_circle_direction_and_fixed_heading():
    ccw = Circle(2.0, 20.0)
    cw = Circle(2.0, 20.0, direction=-1)
    # +1: from +x towards +y (phase increases); −1 the other way
    assert ccw.evaluate(1.0)[0][1] > 0.0
    assert cw.evaluate(1.0)[0][1] < 0.0
    assert cw.evaluate(0.0)[0][2] == pytest.approx(-math.pi / 2, abs=EXACT_TOL)
    fixed = Circle(2.0, 20.0, heading=0.7)
    for t in (0.0, 5.0, 33.0):
        eta, d, dd = fixed.evaluate(t)
        assert eta[2] == 0.7 and d[2] == 0.0 and dd[2] == 0.0
    assert_derivatives(fixed, TIMES)


def test_helix():
    ref = Helix(2.0, 40.0, depth_rate=0.05, center=(1.0, 1.0, 3.0))
    assert ref.n == 6
    assert_derivatives(ref, TIMES)
    assert_tangent(ref, TIMES)
    eta, d, dd = ref.evaluate(10.0)
    assert eta[2] == pytest.approx(3.5, abs=EXACT_TOL)
    assert d[2] == pytest.approx(0.05, abs=EXACT_TOL)
    np.testing.assert_array_equal(eta[3:5], 0.0)
    assert Helix(2.0, 40.0, 0.0, center=(0.0, 0.0)).center == (0.0, 0.0, 0.0)
    assert_derivatives(Helix(1.0, 10.0, -0.1, direction=-1, heading=1.0), TIMES)


# ------------------------------------------------------------------ sinusoid


@pytest.mark.parametrize("n", [3, 6])
@pytest.mark.parametrize("start_heading", [0.0, 0.9, -2.5])
def test_sinusoid_derivatives_and_tangent(n, start_heading):
    ref = Sinusoid(0.2, 1.2, 30.0, start=(1.0, 2.0), start_heading=start_heading, n=n, depth=2.0)
    assert_derivatives(ref, TIMES)
    assert_tangent(ref, TIMES)


def test_sinusoid_paper_scenario_2():
    """x from 0 to 30 m over 150 s, y a sinusoid of amplitude 1.2 m, period 30 s."""
    ref = Sinusoid(forward_speed=0.2, amplitude=1.2, period=30.0)
    eta0, d0, _ = ref.evaluate(0.0)
    np.testing.assert_allclose(
        eta0, [0.0, 0.0, math.atan2(1.2 * 2 * math.pi / 30, 0.2)], atol=EXACT_TOL
    )
    eta150, _, _ = ref.evaluate(150.0)
    assert eta150[0] == pytest.approx(30.0, abs=EXACT_TOL)
    assert eta150[1] == pytest.approx(0.0, abs=EXACT_TOL)
    ys = [ref.evaluate(t)[0][1] for t in np.linspace(0, 150, 1501)]
    assert max(ys) == pytest.approx(1.2, abs=PEAK_TOL)
    assert min(ys) == pytest.approx(-1.2, abs=PEAK_TOL)
    psi = assert_continuous_heading(ref, 0.0, 150.0, max_step=0.01)
    assert np.max(np.abs(psi)) < math.pi / 2  # tangent stays within ±90° of the track


def test_sinusoid_fixed_heading_and_straight_line():
    ref = Sinusoid(0.5, 0.0, 10.0, start_heading=0.4)
    for t in (0.0, 3.0):
        eta, d, dd = ref.evaluate(t)
        assert eta[2] == pytest.approx(0.4, abs=EXACT_TOL)
        assert d[2] == 0.0 and dd[2] == 0.0
    fixed = Sinusoid(0.5, 1.0, 10.0, heading=-1.0)
    assert fixed.evaluate(2.0)[0][2] == -1.0
    assert_derivatives(fixed, TIMES)


# ------------------------------------------------------------------ constant pose


def test_constant_pose():
    for pose in ([1.0, 2.0, 3.0], [1, 2, 3, 0.1, -0.1, 7.0]):
        ref = ConstantPose(pose)
        assert ref.n == len(pose)
        eta, d, dd = ref.evaluate(42.0)
        np.testing.assert_array_equal(eta, pose)
        np.testing.assert_array_equal(d, 0.0)
        np.testing.assert_array_equal(dd, 0.0)
        eta[0] = 99.0  # returned arrays are fresh
        assert ref.evaluate(0.0)[0][0] == pose[0]


# ------------------------------------------------------------------ waypoints

SQUARE = [[0.0, 0.0], [5.0, 0.0], [5.0, 5.0], [0.0, 5.0], [0.0, 0.0]]
SQUARE_T = [0.0, 10.0, 22.0, 30.0, 45.0]


def interior_times(times, per_segment=7):
    out = []
    for a, b in zip(times[:-1], times[1:], strict=True):
        out.extend(np.linspace(a, b, per_segment + 2)[1:-1])
    return out


def boundary_jump(ref, t):
    before = ref.evaluate(t - EDGE_DELTA)
    after = ref.evaluate(t + EDGE_DELTA)
    return [float(np.max(np.abs(a - b))) for a, b in zip(before, after, strict=True)]


def waypoint_cases():
    pts6 = [
        [0, 0, 0, 0, 0, 0],
        [4, 1, 1, 0.1, -0.05, 0.5],
        [6, 5, 2, 0, 0, 2.0],
        [2, 7, 2, -0.1, 0.1, 3.5],
    ]
    return [
        ("square-tangent", Waypoints(SQUARE, SQUARE_T)),
        (
            "square-given",
            Waypoints([p + [0.3 * i] for i, p in enumerate(SQUARE)], SQUARE_T, heading="given"),
        ),
        ("6dof-given", Waypoints(pts6, [0.0, 8.0, 15.0, 30.0], n=6, heading="given")),
        ("6dof-tangent", Waypoints([p[:3] for p in pts6], [0.0, 8.0, 15.0, 30.0], n=6)),
        ("two-points", Waypoints([[1.0, 1.0], [-3.0, 2.0]], [2.0, 12.0])),
    ]


@pytest.mark.parametrize("name,ref", waypoint_cases())
def test_waypoints_derivatives_inside_segments(name, ref):
    assert_derivatives(ref, interior_times(ref.times))
    # holds outside the time span
    for t, k in ((ref.times[0] - 5.0, 0), (ref.times[-1] + 5.0, -1)):
        eta, d, dd = ref.evaluate(t)
        np.testing.assert_array_equal(d, 0.0)
        np.testing.assert_array_equal(dd, 0.0)
        np.testing.assert_allclose(eta[:2], ref.points[k][:2], atol=EXACT_TOL)


@pytest.mark.parametrize("name,ref", waypoint_cases())
def test_waypoints_pass_through_points_and_continuity(name, ref):
    tangent = ref.heading == "tangent"
    for i, (t, p) in enumerate(zip(ref.times, ref.points, strict=True)):
        eta, d, dd = ref.evaluate(t)
        if ref.heading == "given":
            np.testing.assert_allclose(eta, p, atol=EXACT_TOL)
            np.testing.assert_allclose(dd, 0.0, atol=EXACT_TOL)  # zero accelerations
        else:
            cols = [0, 1] if ref.n == 3 else [0, 1, 2]
            np.testing.assert_allclose(eta[cols], p, atol=EXACT_TOL)
            np.testing.assert_allclose(dd[cols], 0.0, atol=EXACT_TOL)
        jump_pos, jump_vel, jump_acc = boundary_jump(ref, t)
        assert jump_pos < CONT_TOL, (i, jump_pos)
        if tangent:
            # position block C²; tangent heading C¹ at interior waypoints, while
            # ψ̇* may step where the motion starts/ends and ψ̈* may jump (docstring)
            _, d_m, dd_m = ref.evaluate(t - EDGE_DELTA)
            _, d_p, dd_p = ref.evaluate(t + EDGE_DELTA)
            assert np.max(np.abs(d_p[:-1] - d_m[:-1])) < CONT_TOL, i
            assert np.max(np.abs(dd_p[:-1] - dd_m[:-1])) < CONT_TOL, i
            if 0 < i < len(ref.times) - 1:
                assert abs(d_p[-1] - d_m[-1]) < CONT_TOL, i
        else:
            assert jump_vel < CONT_TOL, (i, jump_vel)
            assert jump_acc < CONT_TOL, (i, jump_acc)


def test_waypoint_velocity_rule():
    ref = Waypoints(SQUARE, SQUARE_T)
    # interior waypoint velocity = (P[i+1] − P[i−1]) / (t[i+1] − t[i−1])
    _, d, _ = ref.evaluate(SQUARE_T[1])
    np.testing.assert_allclose(d[:2], np.subtract(SQUARE[2], SQUARE[0]) / 22.0, atol=EXACT_TOL)
    _, d, _ = ref.evaluate(SQUARE_T[0])
    np.testing.assert_array_equal(d, 0.0)


def test_waypoints_tangent_heading_is_exact_and_continuous():
    ref = Waypoints(SQUARE, SQUARE_T)
    assert_tangent(ref, interior_times(ref.times, 25))
    assert_continuous_heading(ref, -1.0, 46.0, max_step=0.05)
    # equals the densely sampled, numpy-unwrapped direction of travel
    ts = np.linspace(1e-3, 45.0 - 1e-3, 5001)
    evals = [ref.evaluate(t) for t in ts]
    psi = np.array([e[0][2] for e in evals])
    direction = np.unwrap([math.atan2(e[1][1], e[1][0]) for e in evals])
    np.testing.assert_allclose(psi, direction, atol=HEADING_TOL)
    assert psi[-1] - psi[0] > math.pi  # a loop turned to starboard: beyond ±π, never wrapped


def test_waypoints_tangent_unwraps_over_several_turns():
    angles = np.linspace(0.0, 4 * math.pi, 17)
    pts = np.c_[3 * np.cos(angles), 3 * np.sin(angles)]
    pts[0] = pts[-1] = [3.0, 0.0]
    ref = Waypoints(pts, np.linspace(0.0, 80.0, 17))
    psi = assert_continuous_heading(ref, 0.0, 80.0, max_step=0.05)
    assert psi[-1] - psi[0] > 3.5 * math.pi
    assert_tangent(ref, interior_times(ref.times, 5))
    assert_derivatives(ref, interior_times(ref.times, 3))


def test_waypoints_pause_with_given_heading():
    pts = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 3.0, 1.5]]
    ref = Waypoints(pts, [0.0, 5.0, 8.0, 14.0], heading="given")
    for t in (5.0, 6.5, 8.0):
        eta, d, dd = ref.evaluate(t)
        np.testing.assert_allclose(eta, [2.0, 0.0, 0.0], atol=EXACT_TOL)
        np.testing.assert_allclose(d, 0.0, atol=EXACT_TOL)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(points=[[0, 0], [1, 0], [1, 0], [2, 0]], times=[0, 1, 2, 3]),  # pause
        dict(points=[[0, 0], [1, 0], [0, 0]], times=[0, 1, 2]),  # reversal at waypoint 1
        dict(points=[[0, 0, 0], [0, 0, 5], [9, 0, 5]], times=[0, 4, 8], n=6),  # vertical
    ],
)
def test_waypoints_tangent_undefined_raises(kwargs):
    with pytest.raises(ValueError, match="tangent heading is undefined"):
        Waypoints(**kwargs)


# ------------------------------------------------------------------ validation


@pytest.mark.parametrize(
    "factory",
    [
        lambda: Circle(-1.0, 10.0),
        lambda: Circle(1.0, 0.0),
        lambda: Circle(1.0, math.inf),
        lambda: Circle(1.0, 10.0, direction=2),
        lambda: Circle(1.0, 10.0, heading="north"),
        lambda: Circle(1.0, 10.0, n=4),
        lambda: Circle(1.0, 10.0, center=(0, 0, 0)),
        lambda: Helix(1.0, 10.0, math.nan),
        lambda: Sinusoid(0.0, 1.0, 10.0),
        lambda: Sinusoid(0.2, 1.0, -10.0),
        lambda: Sinusoid(0.2, math.nan, 10.0),
        lambda: ConstantPose([1.0, 2.0]),
        lambda: ConstantPose([1.0, 2.0, math.nan]),
        lambda: Waypoints([[0, 0]], [0]),
        lambda: Waypoints([[0, 0], [1, 1]], [0, 0]),
        lambda: Waypoints([[0, 0], [1, 1]], [0, 1, 2]),
        lambda: Waypoints([[0, 0, 0], [1, 1, 1]], [0, 1]),  # n=3 tangent wants 2 columns
        lambda: Waypoints([[0, 0], [1, 1]], [0, 1], heading="given"),
        lambda: Waypoints([[0, 0], [1, 1]], [0, 1], heading="smooth"),
    ],
)
def test_invalid_parameters_raise_value_error(factory):
    with pytest.raises(ValueError):
        factory()


def test_references_are_frozen():
    ref = Circle(1.0, 10.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ref.radius = 2.0  # type: ignore[misc]
    assert Circle(1.0, 10.0) == ref
    assert hash(Waypoints(SQUARE, SQUARE_T)) == hash(Waypoints(SQUARE, SQUARE_T))
