"""Tests of the IDA-PBC controller (39)–(40) against the paper's closed-loop properties.

The key oracle is Property 1: along the closed-loop vector field, the time
derivative of the error coordinates x ↦ (η̃, p̃, ζ), p̃ = Mν − p*(η, ζ, t) (46),
must equal the right-hand side of (41). The derivative is taken by the complex
step, d/dt Φ = Im Φ(t + ih, x + ih ẋ) / h, which is exact to rounding, so the
comparison does not depend on the controller's algebra: the test only uses the
controller's outputs τc and ζ̇ to build ẋ, and its own complex-safe J(η).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers.plants import _S, PAPER_M, PaperPlant3, Reference, TestPlant6, random_state  # noqa: F401

from marine_pbc.control.ida_pbc import Gains, IdaPbcController
from marine_pbc.errors import GainError, SingularityError
from marine_pbc.physics import kinematics as kin

# ----------------------------------------------------------------------------- tolerances

PROPERTY1_RTOL = 1e-8
"""Required agreement of d/dt(η̃, p̃, ζ) with (41), relative per block (the brief's
target). The complex step is exact to rounding, and the observed error is ≈ 1e-13,
limited by cancellation in p̃̇ = Mν̇ − ṗ* (terms ≈ 1e3 N, result ≈ 1e1 N)."""

BROKEN_MIN_REL_ERROR = 1e-3
"""A controller with one term of (39)/(40) dropped must miss (41) by more than this
(relative, worst block, median over states): 1e5 × PROPERTY1_RTOL, a wide margin."""

BROKEN_EVERY_STATE_REL_ERROR = 1e3 * PROPERTY1_RTOL
"""...and by more than this at every single state (observed minimum ≈ 2e-3)."""

COPY_RTOL = 1e-11
"""The test-only copy of (39)–(40) must reproduce the controller to this relative
accuracy: both are the same sums of O(1e3) terms, rounded differently (≈ 1e-15),
and the copy takes d/dt J⁻¹ by complex step and J⁻¹ by LU instead of closed forms."""

FD_STEP = 1e-3
"""Step of the 6th-order central differences below: truncation ≈ h⁶·|f⁽⁷⁾| is
negligible for these smooth functions; rounding ≈ 1e-16·|f|/h ≈ 1e-13·|f|."""

FD_RTOL = 1e-8
"""Relative tolerance of 6th-order finite-difference checks (error estimate ≲ 1e-11)."""

COMPLEX_STEP = 1e-30
"""Complex-step size: small enough that the O(h²) error vanishes in double precision."""

EQUILIBRIUM_ATOL = 1e-9
"""At (η̃, p̃, ζ) = (0, 0, α), the error rates must vanish to this, relative to the
force scale |d̄| (they are differences of O(|d̄|)–O(1e3) terms, rounding ≈ 1e-13)."""

HD_DOT_RTOL = 1e-9
"""Ḣd along the flow vs. the quadratic form of the symmetric part of (41),
relative to |∇Hd|²·|S| (complex step, exact to rounding)."""

SIM_RTOL = 1e-10
"""solve_ivp tolerance of the closed-loop simulation (test-only oracle integrator)."""

SIM_HD_INCREASE_ATOL = 1e-9
"""Allowed increase of H_d between samples, relative to H_d(0) (integration error
only; the observed maximum increase is ≈ 1e-24 relative)."""

SIM_FINAL_ERROR = 1e-6
"""|η̃| and |ζ − α| after 150 s: the slowest closed-loop mode decays ≈ 10× per 10 s
with the paper's gains, so the errors are ≈ 1e-7 by then."""

SIM_HD_FINAL_RATIO = 1e-12
"""H_d(150 s)/H_d(0): H_d is quadratic in errors that have decayed from O(1) to ≈ 1e-7
(see SIM_FINAL_ERROR), so the ratio is ≈ 1e-14 (observed ≈ 5e-15)."""

ROUNDING_RTOL = 1e-12
"""Two evaluations of the same closed form (H_d, p*, Jᵀ∇V vs G, p̃ = 0 at the
equilibrium), relative to the largest term: both are a few O(1e3) products and at
most one solve, so they agree to ≈ 1e-15; 1e-12 leaves margin."""

ALPHA_ATOL = 1e-10
"""[N] residual of α in (49), (S22 + S33ᵀ) K_I α = d̄ with |d̄| ≈ 50 N: one
well-conditioned n×n solve, rounding ≈ 1e-14 N (observed ≈ 4e-14 N)."""

TURN_ATOL = 1e-9
"""[N] floor for τc with ψ and ψ* both shifted by 2π: ψ − ψ* then rounds differently
by ≈ ε·2π ≈ 1e-15 rad, which the gains turn into ≈ 1e-13 N on |τc| ≈ 2e3 N
(observed ≈ 3e-13 N); relative part ROUNDING_RTOL."""

N_STATES = 120
"""Random states per Property-1 case (the brief asks for ≥ 100)."""

N_BROKEN_STATES = 15
"""Random states per broken-controller case: a dropped term shows at every state."""

# ----------------------------------------------------------------------------- plants









# ----------------------------------------------------------------------------- helpers


def J_c(eta):
    """Independent, complex-safe J(η): R = Rz Ry Rx, T = inverse of Fossen's (2.27)."""

    def Rx(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])

    def Ry(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])

    def Rz(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])

    if len(eta) == 3:
        return Rz(eta[2]).astype(np.result_type(eta, float))
    phi, theta, psi = eta[3], eta[4], eta[5]
    e = np.eye(3)
    T_inv = np.column_stack([e[0], Rx(phi).T @ e[1], Rx(phi).T @ Ry(theta).T @ e[2]])
    out = np.zeros((6, 6), dtype=np.result_type(eta, float))
    out[:3, :3] = Rz(psi) @ Ry(theta) @ Rx(phi)
    out[3:, 3:] = np.linalg.inv(T_inv)
    return out




def random_gains(rng, n):
    """Valid random gains: S_ii with negative definite symmetric part and a skew part."""

    def neg(scale):
        A, W = rng.normal(size=(n, n)), rng.normal(size=(n, n))
        return scale * (-(A @ A.T) / n - 0.1 * np.eye(n) + 0.5 * (W - W.T))

    def spd(scale):
        A = rng.normal(size=(n, n))
        return scale * ((A @ A.T) / n + 0.1 * np.eye(n))

    return Gains(S11=neg(0.5), S22=neg(40.0), S33=neg(3.0), K_I=spd(0.5), K_d=spd(0.3))




CASES = {
    "paper3": lambda rng: (PaperPlant3(), Gains.paper()),
    "random3": lambda rng: (PaperPlant3(), random_gains(rng, 3)),
    "random6": lambda rng: (TestPlant6(seed=int(rng.integers(1000))), random_gains(rng, 6)),
}


def error_coordinates(plant, gains, alpha, ref, t, eta, nu, zeta):
    """Φ(t, η, ν, ζ) = (η̃, p̃, ζ) with p* from (46); complex-safe, independent of the controller."""
    M, S11, K_I, K_d = plant.M, gains.S11, gains.K_I, gains.K_d
    eta_ref, eta_ref_dot, _ = ref(t)
    eta_tilde = eta - eta_ref
    grad_Vd = 2.0 * K_d @ eta_tilde
    p_star = M @ np.linalg.solve(J_c(eta), S11 @ grad_Vd + eta_ref_dot) + M @ K_I @ (zeta - alpha)
    return eta_tilde, M @ nu - p_star, zeta


def closed_loop(controller, plant, ref, tau_d, t, eta, nu, zeta):
    """Closed-loop vector field: η̇ = Jν, M ν̇ = τc + τd − Cν − Dν − G, ζ̇ from (40)."""
    eta_ref, eta_ref_dot, eta_ref_ddot = ref(t)
    tau_c, zeta_dot = controller.evaluate(eta, nu, zeta, eta_ref, eta_ref_dot, eta_ref_ddot)
    eta_dot = J_c(eta) @ nu
    rhs = tau_c + tau_d - plant.C(nu) @ nu - plant.D(nu) @ nu - plant.G(eta)
    return eta_dot, np.linalg.solve(plant.M, rhs), zeta_dot


def error_rates(controller, plant, gains, alpha, ref, tau_d, t, eta, nu, zeta):
    """d/dt (η̃, p̃, ζ) along the closed loop, by complex step."""
    eta_dot, nu_dot, zeta_dot = closed_loop(controller, plant, ref, tau_d, t, eta, nu, zeta)
    h = COMPLEX_STEP
    x_c = (eta + 1j * h * eta_dot, nu + 1j * h * nu_dot, zeta + 1j * h * zeta_dot)
    phi = error_coordinates(plant, gains, alpha, ref, t + 1j * h, *x_c)
    return tuple(np.imag(b) / h for b in phi)


def grad_Hd(plant, gains, alpha, ref, t, eta, nu, zeta):
    """∇H_d = (∇Vd, M⁻¹p̃, K_I (ζ − α)) from (42), Vd = η̃ᵀ K_d η̃."""
    eta_tilde, p_tilde, _ = error_coordinates(plant, gains, alpha, ref, t, eta, nu, zeta)
    return (
        2.0 * gains.K_d @ eta_tilde,
        np.linalg.solve(plant.M, p_tilde),
        gains.K_I @ (zeta - alpha),
    )


def property1_rhs(gains, eta, grads, d):
    """Right-hand side of (41)."""
    g1, g2, g3 = grads
    J = J_c(eta)
    S11, S22, S33 = gains.S11, gains.S22, gains.S33
    return (
        S11 @ g1 + J @ g2 + J @ g3,
        -J.T @ g1 + S22 @ g2 - S33.T @ g3 + d,
        -J.T @ g1 + S33 @ g2 + S33 @ g3,
    )


def block_rel_error(lhs, rhs):
    """Worst block of ‖lhs − rhs‖ / ‖rhs‖ over the three blocks."""
    return max(np.linalg.norm(a - b) / np.linalg.norm(b) for a, b in zip(lhs, rhs, strict=True))


def property1_error(controller, plant, gains, rng, n):
    """Relative mismatch with (41) at one random state, reference and disturbance split."""
    ref = Reference(rng, n)
    t = rng.uniform(0, 100)
    eta, nu, zeta = random_state(rng, n)
    d_bar, d = rng.normal(scale=50, size=n), rng.normal(scale=50, size=n)
    alpha = np.linalg.solve(gains.K_I, np.linalg.solve(gains.S22 + gains.S33.T, d_bar))  # (49)
    lhs = error_rates(controller, plant, gains, alpha, ref, d_bar + d, t, eta, nu, zeta)
    grads = grad_Hd(plant, gains, alpha, ref, t, eta, nu, zeta)
    return block_rel_error(lhs, property1_rhs(gains, eta, grads, d))


# ----------------------------------------------------------------------------- a test-only copy
# of (39)–(40) that can drop any one term, to show the Property-1 test catches it.

TAU_TERMS = (
    "JT_grad_V",  # Jᵀ∇V
    "J2_nu",  # J₂ M⁻¹p
    "dMJinv_S11_grad_Vd",  # d/dt(M J⁻¹) S11 ∇Vd
    "MJinv_S11_hess_Vd_eta_tilde_dot",  # M J⁻¹ S11 ∇²Vd (Jν − η̇*)
    "M_K_I_zeta_dot",  # M K_I ζ̇
    "dMJinv_eta_ref_dot",  # d/dt(M J⁻¹) η̇*
    "MJinv_eta_ref_ddot",  # M J⁻¹ η̈*
    "JT_grad_Vd",  # −Jᵀ∇Vd
    "S22_nu",  # S22 M⁻¹p
    "S22_Jinv_S11_grad_Vd",  # −S22 J⁻¹ S11 ∇Vd
    "S22_Jinv_eta_ref_dot",  # −S22 J⁻¹ η̇*
    "S22_S33T_K_I_zeta",  # −(S22 + S33ᵀ) K_I ζ
)
ZETA_TERMS = (
    "zeta_JT_grad_Vd",
    "zeta_S33_nu",
    "zeta_S33_Jinv_S11_grad_Vd",
    "zeta_S33_Jinv_eta_ref_dot",
)


def law_copy(plant, gains, eta, nu, zeta, eta_ref, eta_ref_dot, eta_ref_ddot, drop=None):
    """(39)–(40) written again term by term, with term ``drop`` left out."""
    M, S11, S22, S33, K_I, K_d = plant.M, gains.S11, gains.S22, gains.S33, gains.K_I, gains.K_d
    J = J_c(eta)
    J_inv = np.linalg.inv(J)
    h = COMPLEX_STEP
    J_inv_dot = np.imag(np.linalg.inv(J_c(eta + 1j * h * (J @ nu)))) / h
    grad_Vd, hess_Vd = 2.0 * K_d @ (eta - eta_ref), 2.0 * K_d
    z = {
        "zeta_JT_grad_Vd": -J.T @ grad_Vd,
        "zeta_S33_nu": S33 @ nu,
        "zeta_S33_Jinv_S11_grad_Vd": -S33 @ J_inv @ S11 @ grad_Vd,
        "zeta_S33_Jinv_eta_ref_dot": -S33 @ J_inv @ eta_ref_dot,
    }
    zeta_dot = sum(v for k, v in z.items() if k != drop)
    terms = {
        "JT_grad_V": J.T @ plant.grad_V(eta),
        "J2_nu": (plant.C(nu) + plant.D(nu)) @ nu,
        "dMJinv_S11_grad_Vd": M @ J_inv_dot @ S11 @ grad_Vd,
        "MJinv_S11_hess_Vd_eta_tilde_dot": M @ J_inv @ S11 @ hess_Vd @ (J @ nu - eta_ref_dot),
        "M_K_I_zeta_dot": M @ K_I @ zeta_dot,
        "dMJinv_eta_ref_dot": M @ J_inv_dot @ eta_ref_dot,
        "MJinv_eta_ref_ddot": M @ J_inv @ eta_ref_ddot,
        "JT_grad_Vd": -J.T @ grad_Vd,
        "S22_nu": S22 @ nu,
        "S22_Jinv_S11_grad_Vd": -S22 @ J_inv @ S11 @ grad_Vd,
        "S22_Jinv_eta_ref_dot": -S22 @ J_inv @ eta_ref_dot,
        "S22_S33T_K_I_zeta": -(S22 + S33.T) @ K_I @ zeta,
    }
    assert drop is None or drop in terms or drop in z
    tau_c = sum(v for k, v in terms.items() if k != drop)
    return tau_c, zeta_dot


class CopyController:
    """Controller stand-in that evaluates the test-only copy (optionally broken)."""

    def __init__(self, plant, gains, drop=None):
        self.plant, self.gains, self.drop = plant, gains, drop

    def evaluate(self, eta, nu, zeta, eta_ref, eta_ref_dot, eta_ref_ddot):
        return law_copy(
            self.plant, self.gains, eta, nu, zeta, eta_ref, eta_ref_dot, eta_ref_ddot, self.drop
        )


# ----------------------------------------------------------------------------- Property 1


@pytest.mark.parametrize("case", list(CASES))
def test_property1_closed_loop_is_the_port_hamiltonian_error_system(case):
    rng = np.random.default_rng(100)
    plant, gains = CASES[case](rng)
    controller = IdaPbcController(plant, gains)
    n = plant.n
    errors = [property1_error(controller, plant, gains, rng, n) for _ in range(N_STATES)]
    assert max(errors) <= PROPERTY1_RTOL, f"worst relative mismatch {max(errors):.3g}"


@pytest.mark.parametrize("case", list(CASES))
def test_test_only_copy_matches_the_controller_and_satisfies_property1(case):
    """The copy used for the broken controllers is faithful, so dropping a term from it
    is dropping that term from (39)–(40)."""
    rng = np.random.default_rng(101)
    plant, gains = CASES[case](rng)
    controller = IdaPbcController(plant, gains)
    n = plant.n
    for _ in range(N_BROKEN_STATES):
        ref = Reference(rng, n)
        args = (*random_state(rng, n), *ref(rng.uniform(0, 100)))
        tau, zdot = controller.evaluate(*args)
        tau_copy, zdot_copy = law_copy(plant, gains, *args)
        np.testing.assert_allclose(tau_copy, tau, rtol=0, atol=COPY_RTOL * np.abs(tau).max())
        np.testing.assert_allclose(zdot_copy, zdot, rtol=0, atol=COPY_RTOL * np.abs(zdot).max())
    copy = CopyController(plant, gains)
    assert max(property1_error(copy, plant, gains, rng, n) for _ in range(N_BROKEN_STATES)) <= (
        PROPERTY1_RTOL
    )


BROKEN_PARAMS = [
    (case, term)
    for case in CASES
    for term in TAU_TERMS + ZETA_TERMS
    if not (term == "JT_grad_V" and case.endswith("3"))  # G = ∇V = 0 in the paper plant
]


@pytest.mark.parametrize(("case", "term"), BROKEN_PARAMS)
def test_property1_catches_each_dropped_term(case, term):
    rng = np.random.default_rng(102)
    plant, gains = CASES[case](rng)
    broken = CopyController(plant, gains, drop=term)
    errors = [property1_error(broken, plant, gains, rng, plant.n) for _ in range(N_BROKEN_STATES)]
    assert np.median(errors) > BROKEN_MIN_REL_ERROR, f"median mismatch {np.median(errors):.3g}"
    assert min(errors) > BROKEN_EVERY_STATE_REL_ERROR, f"smallest mismatch {min(errors):.3g}"


# ----------------------------------------------------------------------------- α, equilibrium, H_d


@pytest.mark.parametrize("case", list(CASES))
def test_alpha_is_eq49(case):
    rng = np.random.default_rng(103)
    plant, gains = CASES[case](rng)
    controller = IdaPbcController(plant, gains)
    d_bar = rng.normal(scale=50, size=plant.n)
    alpha = controller.alpha(d_bar)
    np.testing.assert_allclose(
        (gains.S22 + gains.S33.T) @ gains.K_I @ alpha, d_bar, atol=ALPHA_ATOL
    )


@pytest.mark.parametrize("case", list(CASES))
def test_alpha_equilibrium_is_a_fixed_point_of_the_error_dynamics(case):
    """d(t) = 0, constant d̄: at η̃ = 0, p̃ = 0, ζ = α the error rates vanish."""
    rng = np.random.default_rng(104)
    plant, gains = CASES[case](rng)
    controller = IdaPbcController(plant, gains)
    n = plant.n
    for _ in range(20):
        ref = Reference(rng, n)
        t = rng.uniform(0, 100)
        d_bar = rng.normal(scale=50, size=n)
        alpha = controller.alpha(d_bar)
        eta_ref, eta_ref_dot, _ = ref(t)
        eta = eta_ref.copy()  # η̃ = 0
        nu = np.linalg.solve(J_c(eta), eta_ref_dot)  # Mν = p* = M J⁻¹ η̇* at η̃ = 0, ζ = α
        zeta = alpha.copy()
        phi = error_coordinates(plant, gains, alpha, ref, t, eta, nu, zeta)
        np.testing.assert_allclose(phi[1], 0.0, atol=ROUNDING_RTOL * np.abs(plant.M).max())
        rates = error_rates(controller, plant, gains, alpha, ref, d_bar, t, eta, nu, zeta)
        scale = np.abs(d_bar).max()
        for r in rates:
            np.testing.assert_allclose(r, 0.0, atol=EQUILIBRIUM_ATOL * scale)


@pytest.mark.parametrize("case", list(CASES))
def test_alpha_equilibrium_at_rest_is_a_fixed_point_of_the_plant(case):
    """Constant reference, d(t) = 0: η = η*, ν = 0, ζ = α is an equilibrium of the
    full closed loop (the integrator holds exactly τc = G − d̄)."""
    rng = np.random.default_rng(105)
    plant, gains = CASES[case](rng)
    controller = IdaPbcController(plant, gains)
    n = plant.n
    zero = np.zeros(n)
    for _ in range(20):
        eta, _, _ = random_state(rng, n)
        d_bar = rng.normal(scale=50, size=n)

        def ref(t, eta=eta):
            return eta, zero, zero  # constant reference η* = η

        alpha = controller.alpha(d_bar)
        eta_dot, nu_dot, zeta_dot = closed_loop(
            controller, plant, ref, d_bar, 0.0, eta, zero, alpha
        )
        np.testing.assert_allclose(eta_dot, 0.0, atol=0)
        np.testing.assert_allclose(nu_dot, 0.0, atol=EQUILIBRIUM_ATOL * np.abs(d_bar).max())
        np.testing.assert_allclose(zeta_dot, 0.0, atol=EQUILIBRIUM_ATOL * np.abs(d_bar).max())


def _Hd_c(plant, gains, alpha, ref, t, eta, nu, zeta):
    """Complex-safe H_d (42), independent of the controller."""
    eta_tilde, p_tilde, _ = error_coordinates(plant, gains, alpha, ref, t, eta, nu, zeta)
    zt = zeta - alpha
    return (
        0.5 * p_tilde @ np.linalg.solve(plant.M, p_tilde)
        + eta_tilde @ gains.K_d @ eta_tilde
        + 0.5 * zt @ gains.K_I @ zt
    )


@pytest.mark.parametrize("case", list(CASES))
def test_Hd_is_non_increasing_along_the_closed_loop(case):
    rng = np.random.default_rng(106)
    plant, gains = CASES[case](rng)
    controller = IdaPbcController(plant, gains)
    n = plant.n
    sym = [0.5 * (S + S.T) for S in (gains.S11, gains.S22, gains.S33)]
    for _ in range(50):
        ref = Reference(rng, n)
        t = rng.uniform(0, 100)
        eta, nu, zeta = random_state(rng, n)
        d_bar = rng.normal(scale=50, size=n)
        alpha = controller.alpha(d_bar)
        args = (eta, nu, zeta, *ref(t)[:2], alpha)
        assert controller.Hd(*args) == pytest.approx(
            _Hd_c(plant, gains, alpha, ref, t, eta, nu, zeta).real, rel=ROUNDING_RTOL
        )
        x_dot = closed_loop(controller, plant, ref, d_bar, t, eta, nu, zeta)
        h = COMPLEX_STEP
        x_c = [x + 1j * h * xd for x, xd in zip((eta, nu, zeta), x_dot, strict=True)]
        Hd_dot = np.imag(_Hd_c(plant, gains, alpha, ref, t + 1j * h, *x_c)) / h
        grads = grad_Hd(plant, gains, alpha, ref, t, eta, nu, zeta)
        quad = sum(g @ S @ g for g, S in zip(grads, sym, strict=True))
        scale = sum((g @ g) * np.abs(S).max() for g, S in zip(grads, sym, strict=True))
        assert Hd_dot <= 0.0
        assert Hd_dot == pytest.approx(quad, abs=HD_DOT_RTOL * scale)


@pytest.mark.parametrize("case", list(CASES))
def test_eq52_Hd_rate_with_a_time_varying_disturbance(case):
    """(52) with d(t) ≠ 0: Ḣ_d = ∇H_dᵀ sym(F) ∇H_d + ∇_p̃H_dᵀ d at random states, and the
    bound Ḣ_d ≤ −(λ/2)|∇H_d|² + |d|²/(2λ) ≤ −βH_d + |d|²/(2λ) of marine_pbc.control.stability."""
    from marine_pbc.control.stability import dissipation_constants

    rng = np.random.default_rng(152)
    plant, gains = CASES[case](rng)
    controller = IdaPbcController(plant, gains)
    n = plant.n
    sym = [0.5 * (S + S.T) for S in (gains.S11, gains.S22, gains.S33)]
    consts = dissipation_constants(gains, plant.M)
    for _ in range(50):
        ref = Reference(rng, n)
        t = rng.uniform(0, 100)
        eta, nu, zeta = random_state(rng, n)
        d_bar, d = rng.normal(scale=50, size=n), rng.normal(scale=50, size=n)
        alpha = controller.alpha(d_bar)
        x_dot = closed_loop(controller, plant, ref, d_bar + d, t, eta, nu, zeta)
        h = COMPLEX_STEP
        x_c = [x + 1j * h * xd for x, xd in zip((eta, nu, zeta), x_dot, strict=True)]
        Hd_dot = np.imag(_Hd_c(plant, gains, alpha, ref, t + 1j * h, *x_c)) / h
        grads = grad_Hd(plant, gains, alpha, ref, t, eta, nu, zeta)
        quad = sum(g @ S @ g for g, S in zip(grads, sym, strict=True))
        scale = sum((g @ g) * np.abs(S).max() for g, S in zip(grads, sym, strict=True))
        scale += np.linalg.norm(grads[1]) * np.linalg.norm(d)
        assert Hd_dot == pytest.approx(quad + grads[1] @ d, abs=HD_DOT_RTOL * scale)
        grad_sq = sum(g @ g for g in grads)
        Hd = controller.Hd(eta, nu, zeta, *ref(t)[:2], alpha)
        assert grad_sq >= consts.c * Hd * (1 - ROUNDING_RTOL)
        assert Hd_dot <= consts.rate_bound(grad_sq, d @ d) + HD_DOT_RTOL * scale
        assert Hd_dot <= -consts.beta * Hd + (d @ d) / (2 * consts.lam) + HD_DOT_RTOL * scale


@pytest.mark.parametrize("case", list(CASES))
def test_eq52_constants_are_the_largest_valid_ones(case):
    """λ and c of marine_pbc.control.stability are attained: each inequality is an equality for
    some gradient / state, so neither constant could be larger."""
    from marine_pbc.control.stability import dissipation_constants

    rng = np.random.default_rng(153)
    plant, gains = CASES[case](rng)
    consts = dissipation_constants(gains, plant.M)
    blocks = [0.5 * (S + S.T) for S in (gains.S11, gains.S22, gains.S33)]
    # λ: the eigenvector of the least damped block gives ∇H_dᵀ sym(F) ∇H_d = −λ|∇H_d|².
    worst = min(range(3), key=lambda i: np.linalg.eigvalsh(-blocks[i]).min())
    w, V = np.linalg.eigh(-blocks[worst])
    g = V[:, 0]
    assert g @ blocks[worst] @ g == pytest.approx(-consts.lam, rel=ROUNDING_RTOL)
    # c: the state that minimises |∇H_d|² / H_d in the limiting block.
    K_d, K_I, M = gains.K_d, gains.K_I, plant.M
    ratios = {
        "K_d": (4 * np.linalg.eigvalsh(K_d).min(), np.linalg.eigh(K_d)[1][:, 0]),
        "M": (2 / np.linalg.eigvalsh(M).max(), np.linalg.eigh(M)[1][:, -1]),
        "K_I": (2 * np.linalg.eigvalsh(K_I).min(), np.linalg.eigh(K_I)[1][:, 0]),
    }
    name = min(ratios, key=lambda k: ratios[k][0])
    x = ratios[name][1]
    if name == "K_d":  # η̃ = x: |2K_d x|² / (xᵀK_d x)
        ratio = (2 * K_d @ x) @ (2 * K_d @ x) / (x @ K_d @ x)
    elif name == "M":  # p̃ = x: |M⁻¹x|² / (½ xᵀM⁻¹x)
        y = np.linalg.solve(M, x)
        ratio = (y @ y) / (0.5 * x @ y)
    else:  # ζ − α = x
        ratio = (K_I @ x) @ (K_I @ x) / (0.5 * x @ K_I @ x)
    assert ratio == pytest.approx(consts.c, rel=1e3 * ROUNDING_RTOL)


def test_paper_closed_loop_converges_to_alpha_with_constant_disturbance():
    """Property 2 on the case study: circular reference (radius 3.5 m, period 75 s),
    τd = d̄ = [100, 200, 20] (eq. 54 after t = 20 s), d(t) = 0: H_d never increases,
    η̃ → 0 and ζ → α. Integrated independently with scipy's DOP853."""
    from scipy.integrate import solve_ivp

    plant, gains = PaperPlant3(), Gains.paper()
    controller = IdaPbcController(plant, gains)
    radius, w = 3.5, 2 * np.pi / 75

    def ref(t):
        s, c = np.sin(w * t), np.cos(w * t)
        return (
            np.array([radius * s, radius * (1 - c), w * t]),
            np.array([radius * w * c, radius * w * s, w]),
            np.array([-radius * w * w * s, radius * w * w * c, 0.0]),
        )

    d_bar = np.array([100.0, 200.0, 20.0])
    alpha = controller.alpha(d_bar)

    def f(t, x):
        return np.concatenate(closed_loop(controller, plant, ref, d_bar, t, x[:3], x[3:6], x[6:]))

    ts = np.linspace(0.0, 150.0, 301)
    x0 = np.array([1.0, -1.0, 0.5, 0, 0, 0, 0, 0, 0])
    sol = solve_ivp(f, (0, ts[-1]), x0, t_eval=ts, method="DOP853", rtol=SIM_RTOL, atol=SIM_RTOL)
    assert sol.success
    H = np.array(
        [
            controller.Hd(x[:3], x[3:6], x[6:], *ref(t)[:2], alpha)
            for t, x in zip(ts, sol.y.T, strict=True)
        ]
    )
    assert np.diff(H).max() <= SIM_HD_INCREASE_ATOL * H[0]
    assert H[-1] < SIM_HD_FINAL_RATIO * H[0]
    np.testing.assert_allclose(sol.y[:3, -1], ref(ts[-1])[0], rtol=0, atol=SIM_FINAL_ERROR)
    np.testing.assert_allclose(sol.y[6:, -1], alpha, rtol=0, atol=SIM_FINAL_ERROR)


# ----------------------------------------------------------------------------- p*, Vd, V


def _cd6(f, x, v, h=FD_STEP):
    """6th-order central difference of f along v at x."""
    return (
        sum(
            w * (f(x + k * h * v) - f(x - k * h * v))
            for k, w in ((1, 3 / 4), (2, -3 / 20), (3, 1 / 60))
        )
        / h
    )


@pytest.mark.parametrize("case", list(CASES))
def test_p_star_is_eq46(case):
    rng = np.random.default_rng(107)
    plant, gains = CASES[case](rng)
    controller = IdaPbcController(plant, gains)
    n = plant.n
    for _ in range(20):
        ref = Reference(rng, n)
        t = rng.uniform(0, 100)
        eta, nu, zeta = random_state(rng, n)
        alpha = rng.normal(size=n)
        expected = plant.M @ nu - error_coordinates(plant, gains, alpha, ref, t, eta, nu, zeta)[1]
        got = controller.p_star(eta, zeta, *ref(t)[:2], alpha)
        np.testing.assert_allclose(
            got, expected, rtol=0, atol=ROUNDING_RTOL * np.abs(expected).max()
        )


@pytest.mark.parametrize("case", list(CASES))
def test_grad_and_hess_Vd_match_finite_differences(case):
    rng = np.random.default_rng(108)
    plant, gains = CASES[case](rng)
    controller = IdaPbcController(plant, gains)
    n = plant.n
    for _ in range(20):
        x = rng.normal(size=n)
        g = controller.grad_Vd(x)
        fd = np.array([_cd6(controller.Vd, x, e) for e in np.eye(n)])
        np.testing.assert_allclose(g, fd, rtol=0, atol=FD_RTOL * np.abs(g).max())
        H_fd = np.column_stack([_cd6(controller.grad_Vd, x, e) for e in np.eye(n)])
        np.testing.assert_allclose(
            controller.hess_Vd, H_fd, rtol=0, atol=FD_RTOL * np.abs(H_fd).max()
        )
        np.testing.assert_allclose(controller.hess_Vd, 2.0 * gains.K_d, atol=0)  # no ½ in Vd


def test_test_plant6_grad_V_and_A1():
    plant = TestPlant6()
    rng = np.random.default_rng(109)
    for _ in range(30):
        eta, _, _ = random_state(rng, 6)
        g = plant.grad_V(eta)
        fd = np.array([_cd6(plant.V, eta, e) for e in np.eye(6)])
        np.testing.assert_allclose(g, fd, rtol=0, atol=FD_RTOL * plant.W)
        # A1: Jᵀ∇V = G (Fossen's g(η), typed independently)
        np.testing.assert_allclose(
            kin.J(eta).T @ g, plant.G(eta), rtol=0, atol=ROUNDING_RTOL * plant.W
        )
        nu = rng.normal(size=6)
        C = plant.C(nu)
        np.testing.assert_allclose(C, -C.T, atol=0)


def test_heading_is_not_wrapped():
    """Shifting ψ and ψ* together by 2π leaves τc unchanged; shifting ψ alone does not."""
    rng = np.random.default_rng(110)
    plant, gains = PaperPlant3(), Gains.paper()
    controller = IdaPbcController(plant, gains)
    eta, nu, zeta = random_state(rng, 3)
    ref = Reference(rng, 3)(3.0)
    turn = np.array([0.0, 0.0, 2 * np.pi])
    tau, _ = controller.evaluate(eta, nu, zeta, *ref)
    tau_both, _ = controller.evaluate(eta + turn, nu, zeta, ref[0] + turn, *ref[1:])
    tau_one, _ = controller.evaluate(eta + turn, nu, zeta, *ref)
    np.testing.assert_allclose(tau_both, tau, rtol=ROUNDING_RTOL, atol=TURN_ATOL)
    assert np.abs(tau_one - tau).max() > 1.0


# ----------------------------------------------------------------------------- singularity


def test_singularity_refused_in_6dof():
    plant, rng = TestPlant6(), np.random.default_rng(111)
    margin = np.deg2rad(5.0)
    controller = IdaPbcController(plant, random_gains(rng, 6))
    zero = np.zeros(6)

    def at(theta):
        eta = np.array([0.0, 0.0, 0.0, 0.1, theta, 0.2])
        return controller.evaluate(eta, zero, zero, zero, zero, zero)

    for theta in (
        np.pi / 2 - margin / 2,
        -np.pi / 2 + margin / 2,
        np.pi / 2,
        np.pi / 2 + 0.01,
        3 * np.pi / 2,
    ):
        with pytest.raises(SingularityError, match=r"theta = .*margin 0\.0872665 rad"):
            at(theta)
    for theta in (np.pi / 2 - 2 * margin, -np.pi / 2 + 2 * margin, 0.0, np.pi):
        tau, zeta_dot = at(theta)
        assert np.all(np.isfinite(tau)) and np.all(np.isfinite(zeta_dot))


def test_singularity_margin_is_configurable_and_3dof_never_refuses():
    plant, rng = TestPlant6(), np.random.default_rng(112)
    gains = random_gains(rng, 6)
    zero = np.zeros(6)
    eta = np.array([0.0, 0.0, 0.0, 0.0, np.deg2rad(80.0), 0.0])
    IdaPbcController(plant, gains, singularity_margin=np.deg2rad(5.0)).evaluate(
        eta, zero, zero, zero, zero, zero
    )
    with pytest.raises(SingularityError):
        IdaPbcController(plant, gains, singularity_margin=np.deg2rad(15.0)).evaluate(
            eta, zero, zero, zero, zero, zero
        )
    c3 = IdaPbcController(PaperPlant3(), Gains.paper())
    z3 = np.zeros(3)
    c3.evaluate(np.array([0.0, 0.0, np.pi / 2]), z3, z3, z3, z3, z3)


# ----------------------------------------------------------------------------- gains


def test_paper_gains():
    g = Gains.paper()
    assert g.n == 3
    np.testing.assert_array_equal(g.S11, -np.diag([0.3, 0.3, 1.0]))
    np.testing.assert_array_equal(g.S22, -np.diag([30.0, 40.0, 40.0]))
    np.testing.assert_array_equal(g.S33, -np.diag([5.0, 5.0, 1.0]))
    np.testing.assert_array_equal(g.K_I, np.diag([0.5, 0.5, 0.5]))
    np.testing.assert_array_equal(g.K_d, np.diag([0.3, 0.5, 0.1]))
    assert g == Gains.paper() and hash(g) == hash(Gains.paper())
    assert g != random_gains(np.random.default_rng(0), 3)


def test_gains_are_frozen_and_read_only():
    g = Gains.paper()
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.S11 = np.eye(3)
    with pytest.raises(ValueError):
        g.K_I[0, 0] = 1.0


def test_gains_copy_their_inputs():
    S11 = -np.eye(3)
    g = Gains(S11=S11, S22=-np.eye(3), S33=-np.eye(3), K_I=np.eye(3), K_d=np.eye(3))
    S11[0, 0] = 5.0
    assert g.S11[0, 0] == -1.0


def _valid(n=3):
    return {
        "S11": -np.eye(n),
        "S22": -np.eye(n),
        "S33": -np.eye(n),
        "K_I": np.eye(n),
        "K_d": np.eye(n),
    }


INVALID = [
    # (matrix, bad value, message fragment)
    ("S11", np.diag([-1.0, -1.0, 0.0]), "negative definite"),  # semi-definite
    (
        "S11",
        np.array([[-1.0, 3.0, 0], [0, -1, 0], [0, 0, -1]]),
        "negative definite",
    ),  # via skew-ish part
    ("S22", np.diag([-1.0, 1.0, -1.0]), "negative definite"),
    ("S33", np.eye(3), "negative definite"),
    ("K_I", np.array([[1.0, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "symmetric"),
    ("K_I", np.diag([1.0, 0.0, 1.0]), "positive definite"),
    ("K_d", np.array([[1.0, 0, 0], [0, 1, 0], [0.1, 0, 1]]), "symmetric"),
    ("K_d", -np.eye(3), "positive definite"),
    ("S22", np.full((3, 3), np.nan), "finite"),
    ("K_d", np.diag([1.0, np.inf, 1.0]), "finite"),
    ("S33", np.eye(3)[:, :2], "square"),
    ("K_I", np.ones(3), "square"),
    ("S11", np.zeros((0, 0)), "square"),
    ("K_d", -np.eye(4), "expected \\(3, 3\\)"),
    ("S22", [["a", "b"], ["c", "d"]], "numbers"),
]


@pytest.mark.parametrize(("name", "value", "fragment"), INVALID)
def test_invalid_gains_raise_naming_the_matrix(name, value, fragment):
    kwargs = _valid()
    kwargs[name] = value
    with pytest.raises(GainError, match=fragment) as info:
        Gains(**kwargs)
    assert info.value.matrix == name
    assert str(info.value).startswith(f"{name}: ")


def test_every_matrix_is_validated():
    """Each of the five matrices, made invalid alone, is reported by name."""
    bad = {
        "S11": np.eye(3),
        "S22": np.eye(3),
        "S33": np.eye(3),
        "K_I": -np.eye(3),
        "K_d": -np.eye(3),
    }
    for name, value in bad.items():
        kwargs = _valid()
        kwargs[name] = value
        with pytest.raises(GainError) as info:
            Gains(**kwargs)
        assert info.value.matrix == name


def test_eigenvalues_in_message():
    kwargs = _valid()
    kwargs["S22"] = np.diag([-1.0, 2.0, -3.0])
    with pytest.raises(
        GainError, match=r"S22 \+ S22ᵀ must be negative definite, eigenvalues \[-6, -2, 4\]"
    ):
        Gains(**kwargs)


def test_symmetry_tolerance_accepts_rounding_and_symmetrizes():
    K = np.array([[2.0, 0.5, 0.0], [0.5, 2.0, 0.0], [0.0, 0.0, 2.0]])
    K_rounded = K.copy()
    K_rounded[0, 1] += 1e-14
    g = Gains(**{**_valid(), "K_I": K_rounded})
    np.testing.assert_array_equal(g.K_I, g.K_I.T)


def test_from_diagonals_and_mismatched_plant():
    g = Gains.from_diagonals([-1, -1, -1, -1, -1, -1], [-2] * 6, [-3] * 6, [1] * 6, [2] * 6)
    assert g.n == 6
    np.testing.assert_array_equal(g.K_d, 2 * np.eye(6))
    with pytest.raises(GainError) as info:
        Gains.from_diagonals([-1, -1], [-2] * 3, [-3] * 3, [1] * 3, [2] * 3)
    assert info.value.matrix == "S22"
    with pytest.raises(GainError) as info:
        Gains.from_diagonals(-np.eye(3), [-2] * 3, [-3] * 3, [1] * 3, [2] * 3)
    assert info.value.matrix == "S11"
    with pytest.raises(GainError, match="plant has n = 3"):
        IdaPbcController(PaperPlant3(), g)


def test_controller_rejects_bad_plants_and_margins():
    from marine_pbc.errors import ModelError

    class Plant4(PaperPlant3):
        n = 4

    with pytest.raises(ModelError, match="3 or 6"):
        IdaPbcController(Plant4(), Gains.paper())

    class NonSpdPlant(PaperPlant3):
        M = -PAPER_M

    with pytest.raises(ModelError, match="positive definite"):
        IdaPbcController(NonSpdPlant(), Gains.paper())
    with pytest.raises(ValueError, match="singularity_margin"):
        IdaPbcController(PaperPlant3(), Gains.paper(), singularity_margin=-0.1)
