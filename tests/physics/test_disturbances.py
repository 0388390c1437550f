"""Tests of marine_pbc.physics.disturbances: eq. (54), windows, NED rotation, sums."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from marine_pbc.physics.disturbances import (
    BodySine,
    BodyStep,
    DisturbanceSum,
    NedConstant,
    paper_eq54,
)
from marine_pbc.physics.kinematics import rotation

EXACT_TOL = 1e-12
"""Values of order 100 N computed by a few flops agree to rounding (≈ 1e-13)."""

EQ54_TOL = 1e-9
"""sin(0.5πt) at t ≈ 100 has argument ≈ 160 rad, whose rounding (≈ 3e-14)
scaled by amplitudes up to 100 N gives ≈ 1e-11 N; 1e-9 N leaves margin."""

ETA3 = np.zeros(3)


def eq54_by_hand(t: float) -> np.ndarray:
    """Eq. (54) typed independently: μ(t−20)·a + [μ(t−70) − μ(t−120)]·b·sin(0.5πt)."""

    def mu(x):
        return 1.0 if x >= 0.0 else 0.0

    a = np.array([100.0, 200.0, 20.0])
    b = np.array([50.0, 100.0, 10.0])
    return mu(t - 20) * a + (mu(t - 70) - mu(t - 120)) * b * math.sin(0.5 * math.pi * t)


STEP = np.array([100.0, 200.0, 20.0])
SINE = np.array([50.0, 100.0, 10.0])


@pytest.mark.parametrize(
    "t, expected",
    [
        (0.0, 0.0 * STEP),
        (19.999, 0.0 * STEP),  # before the step
        (20.0, STEP),  # μ(0) = 1
        (45.3, STEP),
        (69.999, STEP),
        (70.0, STEP),  # window opens; sin(35π) = 0
        (70.5, STEP - math.sqrt(0.5) * SINE),  # sin(35.25π) = sin(1.25π) = −√2/2
        (71.0, STEP - SINE),  # sin(35.5π) = sin(1.5π) = −1
        (72.0, STEP),  # sin(36π) = 0
        (73.0, STEP + SINE),  # sin(36.5π) = sin(0.5π) = +1
        (101.0, STEP + SINE),  # sin(50.5π) = +1
        (119.999, None),  # inside the window, just before it closes
        (120.0, STEP),  # window closed at 120 (half-open)
        (150.0, STEP),
    ],
)
def test_paper_eq54_values(t, expected):
    tau = paper_eq54().wrench(t, ETA3)
    np.testing.assert_allclose(tau, eq54_by_hand(t), atol=EQ54_TOL)
    if expected is not None:
        np.testing.assert_allclose(tau, expected, atol=EQ54_TOL)


def test_paper_eq54_dense_against_hand_typed():
    d = paper_eq54()
    assert d.n == 3
    for t in np.linspace(-5.0, 160.0, 3301):
        np.testing.assert_allclose(d.wrench(t, ETA3), eq54_by_hand(t), atol=EQ54_TOL)


def test_window_edges_half_open():
    step = BodyStep((1.0, 2.0, 3.0), start=5.0, end=10.0)
    assert not step.wrench(math.nextafter(5.0, -math.inf), ETA3).any()
    np.testing.assert_array_equal(step.wrench(5.0, ETA3), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(step.wrench(math.nextafter(10.0, 0.0), ETA3), [1.0, 2.0, 3.0])
    assert not step.wrench(10.0, ETA3).any()
    sine = BodySine((1.0, 1.0, 1.0), omega=1.0, phase=0.5 * math.pi, start=2.0, end=3.0)
    assert not sine.wrench(1.999, ETA3).any()
    np.testing.assert_allclose(sine.wrench(2.0, ETA3), math.cos(2.0), atol=EXACT_TOL)
    assert not sine.wrench(3.0, ETA3).any()
    forever = BodyStep((0.0, 0.0, 1.0, 0.0, 0.0, 0.0))
    assert forever.n == 6
    assert forever.wrench(1e9, np.zeros(6))[2] == 1.0


def test_returned_arrays_are_fresh():
    step = BodyStep((1.0, 2.0, 3.0))
    w = step.wrench(1.0, ETA3)
    w[:] = 0.0
    np.testing.assert_array_equal(step.wrench(1.0, ETA3), [1.0, 2.0, 3.0])


@pytest.mark.parametrize(
    "psi, expected",
    [
        (0.0, [-10.0, -10.0, 0.0]),
        (0.5 * math.pi, [-10.0, 10.0, 0.0]),  # facing east: north force is to port (−y)
        (math.pi, [10.0, 10.0, 0.0]),
        (-0.5 * math.pi, [10.0, -10.0, 0.0]),
        (0.25 * math.pi, [-10.0 * math.sqrt(2.0), 0.0, 0.0]),  # facing NE: pure drag
        (2.5 * math.pi, [-10.0, 10.0, 0.0]),  # continuous heading beyond ±π
    ],
)
def test_ned_force_planar_rotation(psi, expected):
    """Scenario 2's F_N = F_E = −10 N at several headings."""
    d = NedConstant((-10.0, -10.0), start=70.0)
    assert d.n == 3
    eta = np.array([3.0, -1.0, psi])
    np.testing.assert_allclose(d.wrench(80.0, eta), expected, atol=EXACT_TOL)
    assert not d.wrench(69.0, eta).any()


def test_ned_force_planar_torque_passes_through():
    d = NedConstant((5.0, 0.0), torque=2.0)
    np.testing.assert_allclose(
        d.wrench(0.0, np.array([0.0, 0.0, 1.2])),
        [5 * math.cos(1.2), -5 * math.sin(1.2), 2.0],
        atol=EXACT_TOL,
    )


def test_rotation_zyx_is_a_rotation():
    rng = np.random.default_rng(0)
    for _ in range(20):
        phi, theta, psi = rng.uniform(-1.2, 1.2, 3)
        R = rotation(phi, theta, psi)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=EXACT_TOL)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=EXACT_TOL)
    # R = Rz(ψ) Ry(θ) Rx(φ)
    phi, theta, psi = 0.3, -0.4, 2.0
    c, s = math.cos, math.sin
    Rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    Ry = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    Rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    np.testing.assert_allclose(rotation(phi, theta, psi), Rz @ Ry @ Rx, atol=EXACT_TOL)


def test_ned_force_6dof_attitude():
    """R(Θ) f_body = f_NED (and the same for the moment)."""
    f_ned = np.array([3.0, -4.0, 12.0])
    m_ned = np.array([1.0, 2.0, -0.5])
    d = NedConstant(tuple(f_ned), torque=tuple(m_ned))
    assert d.n == 6
    rng = np.random.default_rng(1)
    for _ in range(20):
        eta = np.r_[rng.normal(size=3), rng.uniform(-1.2, 1.2, 3)]
        w = d.wrench(1.0, eta)
        R = rotation(*eta[3:])
        np.testing.assert_allclose(R @ w[:3], f_ned, atol=EXACT_TOL * 10)
        np.testing.assert_allclose(R @ w[3:], m_ned, atol=EXACT_TOL * 10)
    # level, facing east: north is to port, down stays down
    w = d.wrench(0.0, np.array([0, 0, 0, 0, 0, 0.5 * math.pi]))
    np.testing.assert_allclose(w[:3], [-4.0, -3.0, 12.0], atol=EXACT_TOL)
    # rolled 90° to starboard: body y points down, body z points west
    w = d.wrench(0.0, np.array([0, 0, 0, 0.5 * math.pi, 0, 0]))
    np.testing.assert_allclose(w[:3], [3.0, 12.0, 4.0], atol=EXACT_TOL)


def test_sum_and_none():
    eta = np.array([0.0, 0.0, 0.5 * math.pi])
    total = DisturbanceSum(
        [BodyStep((1.0, 0.0, 0.0)), NedConstant((0.0, 2.0)), BodySine((0.0, 0.0, 3.0), 1.0)]
    )
    assert total.n == 3
    np.testing.assert_allclose(total.wrench(0.5 * math.pi, eta), [3.0, 0.0, 3.0], atol=EXACT_TOL)
    none = DisturbanceSum.none(6)
    assert none.n == 6
    np.testing.assert_array_equal(none.wrench(10.0, np.zeros(6)), np.zeros(6))
    assert DisturbanceSum.of(iter([BodyStep((1.0, 2.0, 3.0))])).n == 3


@pytest.mark.parametrize(
    "factory",
    [
        lambda: BodyStep((1.0, 2.0)),
        lambda: BodyStep((1.0, 2.0, math.nan)),
        lambda: BodyStep((1.0, 2.0, 3.0), start=5.0, end=5.0),
        lambda: BodyStep((1.0, 2.0, 3.0), start=math.nan),
        lambda: BodySine((1.0, 2.0, 3.0), omega=math.inf),
        lambda: NedConstant((1.0,)),
        lambda: NedConstant((1.0, 2.0), torque=(1.0, 2.0, 3.0)),
        lambda: NedConstant((1.0, 2.0, 3.0), torque=1.0),
        lambda: DisturbanceSum([BodyStep((1.0, 2.0, 3.0)), BodyStep((1.0,) * 6)]),
        lambda: DisturbanceSum([]),
        lambda: DisturbanceSum([BodyStep((1.0, 2.0, 3.0))], n=6),
        lambda: DisturbanceSum.none(4),
    ],
)
def test_invalid_parameters(factory):
    with pytest.raises(ValueError):
        factory()


def test_terms_are_frozen():
    step = BodyStep((1.0, 2.0, 3.0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        step.start = 3.0  # type: ignore[misc]
    assert step == BodyStep([1, 2, 3])


def test_window_is_tested_at_the_given_step_start_time():
    """Inside an integration step the window follows the step start, not the stage time."""
    d = paper_eq54()
    # last RK4 stage of the step [19.99, 20]: t = 20 but the step started before the onset
    assert not d.wrench(20.0, ETA3, t_window=19.99).any()
    np.testing.assert_array_equal(d.wrench(20.0, ETA3, t_window=20.0), [100.0, 200.0, 20.0])
    ned = NedConstant([-10.0, -10.0], start=70.0)
    assert not ned.wrench(70.0, ETA3, t_window=69.99).any()
    assert ned.wrench(70.005, ETA3, t_window=70.0).any()
