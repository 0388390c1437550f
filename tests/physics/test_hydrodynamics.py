"""Analytic properties of the pure hydrodynamics functions (no MuJoCo)."""

from __future__ import annotations

import numpy as np
import pytest

from marine_pbc.physics import hydrodynamics as hd
from marine_pbc.physics.vehicle import Plant, VehicleParams

N_SAMPLES = 200
SKEW_TOL = 1e-12
"""C(ν) + C(ν)ᵀ must vanish to rounding: the construction is exactly skew."""
FD_STEP = 1e-6
FD_TOL = 1e-7
"""Central differences with h = 1e-6 on O(1e3) N m potentials: truncation ~h² and
rounding ~1e-16·1e3/h ≈ 1e-7 relative to the gradient scale."""
PAPER_TOL = 1e-12
"""The paper's printed matrices are reproduced to rounding."""
ROUNDING_RTOL = 1e-12
"""Two evaluations of the same closed form (C(ν)ν vs the Kirchhoff cross products,
V(η) vs eq. 16) sum the same O(1e2–1e3) products in a different order: they agree to
rounding, ≈ 1e-15 relative; 1e-12 leaves margin and still catches any wrong term."""
ROUNDING_ATOL = 1e-9
"""Absolute floor for entries that cancel to ≈ 0 in those comparisons: rounding of
O(1e2–1e3) terms is ≲ 1e-13, so 1e-9 is a wide margin."""
A1_RTOL = 1e-9
"""Jᵀ(η)∇V = G(η) (assumption A1), relative to W: both sides are sums of O(W·|r|)
trigonometric products (rounding ≈ 1e-16·W, T(Θ) entries ≲ 3 for |θ| ≤ 1.2), while a
wrong or missing term would be O(W·|r|) ≳ 1e-2·W."""

PAPER_M = np.array([[290.0, 0, 0], [0, 404, 50], [0, 50, 132]])


def random_spd(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T + n * np.eye(n))


def paper_params() -> VehicleParams:
    M_A = np.zeros((6, 6))
    M_A[0, 0], M_A[1, 1], M_A[1, 5], M_A[5, 1], M_A[5, 5] = 150, 264, 50, 50, 132 - 17.4
    M_A[2, 2], M_A[3, 3], M_A[4, 4] = 300, 10, 20
    return VehicleParams(
        M_RB=hd.rigid_body_mass(140.0, np.zeros(3), np.diag([8.6, 14.6, 17.4])),
        M_A=M_A,
        D_lin=np.diag([95.0, 613, 500, 50, 50, 105]),
        D_quad=hd.parse_quadratic_damping([0, 0, 1, 268, 1, 1, 0, 164, 2, 2, 2, 300]),
        W=1373.4,
        B=1373.4,
        r_g=np.zeros(3),
        r_b=np.array([0.0, 0.0, -0.1]),
    )


def test_coriolis_is_skew_for_rigid_body_and_full_added_mass():
    rng = np.random.default_rng(1)
    for _ in range(N_SAMPLES):
        r_g = rng.normal(scale=0.1, size=3)
        M_RB = hd.rigid_body_mass(140.0, r_g, random_spd(rng, 3, 2.0))
        M_A = random_spd(rng, 6, 50.0)  # full 6×6, off-diagonal terms everywhere
        nu = rng.normal(size=6)
        for M in (M_RB, M_A):
            C = hd.coriolis(M, nu)
            assert np.max(np.abs(C + C.T)) <= SKEW_TOL * np.max(np.abs(C))
            # Kirchhoff form: C(ν)ν = [ω × a; v × a + ω × b], (a, b) = Mν
            h = M @ nu
            kirchhoff = np.concatenate(
                [np.cross(nu[3:], h[:3]), np.cross(nu[:3], h[:3]) + np.cross(nu[3:], h[3:])]
            )
            np.testing.assert_allclose(C @ nu, kirchhoff, rtol=ROUNDING_RTOL, atol=ROUNDING_ATOL)


def test_planar_restriction_is_the_papers_M_and_C():
    plant = Plant(paper_params(), hd.PLANAR)
    np.testing.assert_allclose(plant.M, PAPER_M, atol=PAPER_TOL)
    rng = np.random.default_rng(2)
    for _ in range(N_SAMPLES):
        u, v, r = rng.normal(size=3)
        C_paper = np.array(
            [[0, 0, -404 * v - 50 * r], [0, 0, 290 * u], [404 * v + 50 * r, -290 * u, 0]]
        )
        np.testing.assert_allclose(plant.C(np.array([u, v, r])), C_paper, atol=PAPER_TOL * 1e3)


def test_damping_is_the_papers_D_and_positive_definite():
    params = paper_params()
    plant = Plant(params, hd.PLANAR)
    rng = np.random.default_rng(3)
    for _ in range(N_SAMPLES):
        u, v, r = rng.normal(scale=2.0, size=3)
        D_paper = np.diag([95 + 268 * abs(v), 613 + 164 * abs(u), 105])
        np.testing.assert_allclose(plant.D(np.array([u, v, r])), D_paper, atol=PAPER_TOL * 1e3)
        nu = rng.normal(scale=2.0, size=6)
        D = params.D(nu)
        assert np.min(np.linalg.eigvalsh(0.5 * (D + D.T))) > 0


def test_quadratic_damping_rejects_bad_terms():
    with pytest.raises(ValueError, match="quadruples"):
        hd.parse_quadratic_damping([0, 0, 1])
    with pytest.raises(ValueError, match="0..5"):
        hd.parse_quadratic_damping([0, 6, 1, 10])


def euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """T(Θ) with Θ̇ = T ω (Fossen eq. 2.41), written here independently of the package."""
    cf, sf, ct, tt = np.cos(phi), np.sin(phi), np.cos(theta), np.tan(theta)
    return np.array([[1, sf * tt, cf * tt], [0, cf, -sf], [0, sf / ct, cf / ct]])


def test_restoring_potential_gradient_matches_finite_differences_and_G():
    rng = np.random.default_rng(4)
    for _ in range(50):
        W, B = 1373.4, 1373.4 * rng.uniform(0.95, 1.05)
        r_g, r_b = rng.normal(scale=0.05, size=3), rng.normal(scale=0.1, size=3)
        eta = np.concatenate([rng.normal(size=3), rng.uniform(-1.2, 1.2, size=3)])
        grad = hd.restoring_potential_gradient(eta, W, B, r_g, r_b)
        fd = np.zeros(6)
        for i in range(6):
            e = np.zeros(6)
            e[i] = FD_STEP
            fd[i] = (
                hd.restoring_potential(eta + e, W, B, r_g, r_b)
                - hd.restoring_potential(eta - e, W, B, r_g, r_b)
            ) / (2 * FD_STEP)
        scale = max(1.0, np.max(np.abs(grad)))
        np.testing.assert_allclose(grad, fd, atol=FD_TOL * scale)
        # Assumption A1: J(η)ᵀ ∇V = G(η), J = blockdiag(R, T)
        R = hd.rotation(*eta[3:])
        J = np.zeros((6, 6))
        J[:3, :3] = R
        J[3:, 3:] = euler_rate_matrix(eta[3], eta[4])
        np.testing.assert_allclose(J.T @ grad, hd.restoring(eta, W, B, r_g, r_b), atol=A1_RTOL * W)


def test_neutral_buoyancy_potential_is_eq16():
    rng = np.random.default_rng(5)
    W = 1373.4
    r_g, r_b = rng.normal(scale=0.05, size=3), rng.normal(scale=0.1, size=3)
    XB, YB, ZB = r_b - r_g
    for _ in range(20):
        eta = rng.uniform(-1, 1, size=6)
        phi, theta = eta[3], eta[4]
        eq16 = (
            -W * np.sin(theta) * XB
            + W * np.cos(theta) * np.sin(phi) * YB
            + W * np.cos(theta) * np.cos(phi) * ZB
        )
        assert hd.restoring_potential(eta, W, W, r_g, r_b) == pytest.approx(
            eq16, rel=ROUNDING_RTOL, abs=ROUNDING_ATOL
        )
