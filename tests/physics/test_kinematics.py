"""Tests of marine_pbc.physics.kinematics against independent constructions and finite
differences."""

from __future__ import annotations

import numpy as np
import pytest

from marine_pbc.physics import kinematics as kin

N_SAMPLES = 50
"""Random (η, η̇) pairs per test; the functions are smooth, 50 covers the angle ranges."""

FD_STEP = 1e-3
"""Step of the 6th-order central difference. Truncation ≈ h⁶·|f⁽⁷⁾|/140 ≲ 1e-15
even for the 1/cos θ terms at |θ| = 1.2 with |η̇| ≈ 3; rounding ≈ 1e-16·|f|/h ≈ 1e-12."""

FD_ATOL = 1e-9
"""Absolute tolerance of finite-difference derivative checks: J̇ entries reach
≈ 10 at |θ| = 1.2 (1/cos²θ ≈ 7.6 times rates ≈ 2), so this is ≈ 1e-10 relative,
still ~100× above the FD error estimate."""

EXACT_ATOL = 1e-12
"""Tolerance for identities that hold exactly up to rounding (J J⁻¹ = I, RᵀR = I, ...);
entries O(1), |θ| ≤ 1.2 keeps tan θ, 1/cos θ below 3, so rounding ≈ 1e-15."""

THETA_MAX = 1.2
"""Pitch range for random samples, rad: well away from the singularity ±π/2."""


def _Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _Ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def J_reference(eta):
    """Independent J(η): R = Rz Ry Rx as a product; T = (T⁻¹)⁻¹ with T⁻¹ from the
    definition ω = e1 φ̇ + Rxᵀ e2 θ̇ + Rxᵀ Ryᵀ e3 ψ̇ (Fossen eq. 2.27)."""
    if len(eta) == 3:
        return _Rz(eta[2])
    phi, theta, psi = eta[3], eta[4], eta[5]
    e = np.eye(3)
    T_inv = np.column_stack([e[0], _Rx(phi).T @ e[1], _Rx(phi).T @ _Ry(theta).T @ e[2]])
    out = np.zeros((6, 6))
    out[:3, :3] = _Rz(psi) @ _Ry(theta) @ _Rx(phi)
    out[3:, 3:] = np.linalg.inv(T_inv)
    return out


def _random_eta(rng, n):
    if n == 3:
        return np.array([*rng.uniform(-10, 10, 2), rng.uniform(-20, 20)])
    return np.array(
        [
            *rng.uniform(-10, 10, 3),
            rng.uniform(-np.pi, np.pi),
            rng.uniform(-THETA_MAX, THETA_MAX),
            rng.uniform(-20, 20),  # continuous heading: several turns
        ]
    )


def _samples(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(N_SAMPLES):
        yield _random_eta(rng, n), rng.normal(size=n)


_CD6 = ((1, 3 / 4), (2, -3 / 20), (3, 1 / 60))
"""6th-order central-difference weights: f' ≈ Σ w_k (f(x + k h) − f(x − k h)) / h."""


def _central_diff(f, x, v, h=FD_STEP):
    """6th-order central difference of f along v at x."""
    return sum(w * (f(x + k * h * v) - f(x - k * h * v)) for k, w in _CD6) / h


@pytest.mark.parametrize("n", [3, 6])
def test_J_matches_independent_construction(n):
    for eta, _ in _samples(n, seed=1):
        np.testing.assert_allclose(kin.J(eta), J_reference(eta), rtol=0, atol=EXACT_ATOL)


@pytest.mark.parametrize("n", [3, 6])
def test_J_times_J_inv_is_identity(n):
    for eta, _ in _samples(n, seed=2):
        np.testing.assert_allclose(kin.J(eta) @ kin.J_inv(eta), np.eye(n), atol=EXACT_ATOL)
        np.testing.assert_allclose(kin.J_inv(eta) @ kin.J(eta), np.eye(n), atol=EXACT_ATOL)


@pytest.mark.parametrize("n", [3, 6])
def test_R_is_a_rotation(n):
    for eta, _ in _samples(n, seed=3):
        R = kin.J(eta)[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=EXACT_ATOL)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=EXACT_ATOL)
        np.testing.assert_allclose(kin.J_inv(eta)[:3, :3], R.T, atol=EXACT_ATOL)


def test_planar_J_is_the_6dof_J_restricted_to_the_plane():
    rng = np.random.default_rng(4)
    for _ in range(N_SAMPLES):
        x, y, psi = rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-20, 20)
        J6 = kin.J(np.array([x, y, 0.0, 0.0, 0.0, psi]))
        idx = np.ix_([0, 1, 5], [0, 1, 5])
        np.testing.assert_allclose(kin.J(np.array([x, y, psi])), J6[idx], atol=EXACT_ATOL)


@pytest.mark.parametrize("n", [3, 6])
def test_J_dot_matches_finite_differences(n):
    for eta, eta_dot in _samples(n, seed=5):
        fd = _central_diff(kin.J, eta, eta_dot)
        np.testing.assert_allclose(kin.J_dot(eta, eta_dot), fd, rtol=0, atol=FD_ATOL)


@pytest.mark.parametrize("n", [3, 6])
def test_J_inv_dot_matches_finite_differences(n):
    for eta, eta_dot in _samples(n, seed=6):
        fd = _central_diff(kin.J_inv, eta, eta_dot)
        np.testing.assert_allclose(kin.J_inv_dot(eta, eta_dot), fd, rtol=0, atol=FD_ATOL)


@pytest.mark.parametrize("n", [3, 6])
def test_J_inv_dot_equals_minus_J_inv_J_dot_J_inv(n):
    for eta, eta_dot in _samples(n, seed=7):
        Ji = kin.J_inv(eta)
        expected = -Ji @ kin.J_dot(eta, eta_dot) @ Ji
        np.testing.assert_allclose(kin.J_inv_dot(eta, eta_dot), expected, atol=EXACT_ATOL)


def test_T_maps_body_rates_to_euler_rates():
    """Ṙ = R S(ω) with ω = T⁻¹ Θ̇: checks T⁻¹ against the rotation."""
    for eta, eta_dot in _samples(6, seed=8):
        R_dot_fd = _central_diff(lambda e: kin.J(e)[:3, :3], eta, eta_dot)
        omega = kin.J_inv(eta)[3:, 3:] @ eta_dot[3:]
        np.testing.assert_allclose(
            R_dot_fd, kin.J(eta)[:3, :3] @ kin.skew(omega), rtol=0, atol=FD_ATOL
        )


def test_skew_is_the_cross_product():
    rng = np.random.default_rng(9)
    for _ in range(N_SAMPLES):
        a, b = rng.normal(size=3), rng.normal(size=3)
        S = kin.skew(a)
        np.testing.assert_allclose(S, -S.T, atol=0)
        np.testing.assert_allclose(S @ b, np.cross(a, b), atol=EXACT_ATOL)


def test_cross_is_numpys_to_the_bit():
    """kin.cross replaces numpy.cross in the clean path: the same formula, the same bits."""
    rng = np.random.default_rng(10)
    for _ in range(N_SAMPLES):
        a = rng.normal(size=3) * 10.0 ** rng.uniform(-8, 8)
        b = rng.normal(size=3) * 10.0 ** rng.uniform(-8, 8)
        np.testing.assert_array_equal(kin.cross(a, b), np.cross(a, b))
    np.testing.assert_array_equal(kin.cross([1, 0, 0], [0, 1, 0]), [0.0, 0.0, 1.0])


def test_heading_is_not_wrapped():
    """J depends on ψ only through cos/sin, but the functions accept any continuous ψ."""
    eta = np.array([1.0, 2.0, 0.3])
    np.testing.assert_allclose(
        kin.J(eta + np.array([0, 0, 6 * np.pi])), kin.J(eta), atol=EXACT_ATOL
    )
