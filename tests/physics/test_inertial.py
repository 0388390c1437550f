"""The inertial-momentum port-Hamiltonian model (22)–(31) against the body-fixed model.

Oracles: the body-fixed model (12)–(13) mapped through ℓ = J⁻ᵀMν (its time derivative by
the chain rule with the analytic J̇⁻¹), central finite differences of H_η for ∇_ηH_η and
the identity (29), the energy balance Ḣ_η = νᵀτ − νᵀDν, and an scipy solution of (23)
against a MuJoCo run of the same vehicle.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import MODEL_6DOF, PAPER_MODEL
from scipy.integrate import solve_ivp

from marine_pbc.physics import inertial
from marine_pbc.physics import kinematics as kin
from marine_pbc.physics.vehicle import Plant
from marine_pbc.sim import OpenLoop, Simulator, load_vehicle

MAP_RTOL = 1e-11
"""(23) against the mapped body-fixed model at random states: the same algebra in two
orders of evaluation, conditioned by M (entries up to ~400) and J⁻¹ at |θ| ≤ 1 rad, so a
few hundred ulps (measured ~1e-14)."""
FD_STEP = 1e-5
"""Central-difference step in η for ∇_η H_η [m or rad]."""
FD_RTOL = 1e-8
"""Central differences with step 1e-5 have truncation error ~h² ≈ 1e-10 relative and
rounding ~1e-16/h ≈ 1e-11; 1e-8 leaves margin (measured ~1e-10)."""
ENERGY_RTOL = 1e-11
"""Ḣ_η along (23) against the power νᵀτ − νᵀDν: exact algebra, rounding only."""
SKEW_ATOL = 1e-12
"""‖(L − J⁻ᵀDJ⁻¹) + (L − J⁻ᵀDJ⁻¹)ᵀ‖ relative to ‖L‖: skew-symmetric up to rounding."""
SIM_DURATION = 20.0
"""Length of the scipy-vs-MuJoCo comparison [s]: the vehicle turns ~1 rad in yaw and rolls
and pitches, enough to exercise every term; shorter than the open-loop tests' 60 s because
those already check MuJoCo against the body-fixed ODE."""
ODE_RTOL, ODE_ATOL = 1e-11, 1e-13
"""DOP853 tolerances of the reference solution of (23)."""
SIM_POSITION_TOL = 1e-6
"""MuJoCo RK4 (dt = 0.01) against the scipy solution of (23) [m] (measured 1.1e-8 m planar,
6.5e-9 m 6-DOF): the open-loop tests
measure ~1e-9 m for RK4 against the body-fixed ODE over 60 s; 1e-6 leaves margin for the
Euler-angle integration of (23)."""
SIM_ATTITUDE_TOL = 1e-6
"""The same for the Euler angles [rad]."""
N_STATES = 40
"""Random states per algebraic check."""


def _plants():
    paper = load_vehicle(PAPER_MODEL, "planar", thruster_limits=None).plant
    base = load_vehicle(MODEL_6DOF, "free", thruster_limits=None).params
    # Off-diagonal added mass, B ≠ W and an off-axis centre of buoyancy: every coupling term.
    M_A = base.M_A.copy()
    M_A[0, 4] = M_A[4, 0] = 6.0
    M_A[1, 5] = M_A[5, 1] = -4.0
    params = dataclasses.replace(base, M_A=M_A, B=base.W * 1.01,
                                 r_b=np.array([0.02, -0.01, -0.08]))
    return {"planar": paper, "free": Plant(params)}


PLANTS = _plants()


def random_state(rng, n):
    if n == 3:
        eta = np.array([*rng.uniform(-5, 5, 2), rng.uniform(-7, 7)])
    else:
        eta = np.array([*rng.uniform(-5, 5, 3), *rng.uniform(-1, 1, 2), rng.uniform(-7, 7)])
    return eta, rng.uniform(-1, 1, n), rng.normal(scale=100, size=n)


def body_rates(plant, eta, nu, tau):
    """(η̇, ν̇) of the body-fixed model (12)–(13)."""
    rhs = tau - plant.C(nu) @ nu - plant.D(nu) @ nu - plant.G(eta)
    return kin.J(eta) @ nu, np.linalg.solve(plant.M, rhs)


@pytest.mark.parametrize("joints", list(PLANTS))
def test_momentum_map_round_trips(joints):
    plant = PLANTS[joints]
    rng = np.random.default_rng(1)
    for _ in range(N_STATES):
        eta, nu, _ = random_state(rng, plant.n)
        ell = inertial.momentum(plant, eta, nu)
        np.testing.assert_allclose(inertial.velocity(plant, eta, ell), nu, rtol=MAP_RTOL,
                                   atol=MAP_RTOL)
        # ∇_ℓ H_η = η̇ = Jν (27), and the two Hamiltonian forms (24)/(25) agree with ½νᵀMν.
        np.testing.assert_allclose(inertial.grad_ell(plant, eta, ell), kin.J(eta) @ nu,
                                   rtol=MAP_RTOL, atol=MAP_RTOL)
        M_eta = inertial.mass(plant, eta)
        np.testing.assert_allclose(M_eta @ inertial.mass_inverse(plant, eta), np.eye(plant.n),
                                   atol=MAP_RTOL * np.linalg.cond(M_eta))
        assert inertial.hamiltonian(plant, eta, ell) == pytest.approx(0.5 * nu @ plant.M @ nu,
                                                                      rel=MAP_RTOL)


@pytest.mark.parametrize("joints", list(PLANTS))
def test_eq23_is_the_body_fixed_model_mapped(joints):
    """d/dt ℓ(η, ν) along (12)–(13) = J̇⁻ᵀMν + J⁻ᵀMν̇ equals ℓ̇ of (23), and η̇ agrees."""
    plant = PLANTS[joints]
    rng = np.random.default_rng(2)
    for _ in range(N_STATES):
        eta, nu, tau = random_state(rng, plant.n)
        eta_dot, nu_dot = body_rates(plant, eta, nu, tau)
        ell_dot_body = (kin.J_inv_dot(eta, eta_dot).T @ (plant.M @ nu)
                        + kin.J_inv(eta).T @ (plant.M @ nu_dot))
        ell = inertial.momentum(plant, eta, nu)
        eta_dot_23, ell_dot_23 = inertial.dynamics(plant, eta, ell, tau)
        np.testing.assert_allclose(eta_dot_23, eta_dot, rtol=MAP_RTOL, atol=MAP_RTOL)
        scale = np.abs(ell_dot_body).max()
        np.testing.assert_allclose(ell_dot_23, ell_dot_body, rtol=0, atol=MAP_RTOL * scale)


@pytest.mark.parametrize("joints", list(PLANTS))
def test_grad_eta_and_identity_29_match_finite_differences(joints):
    """∇_η H_η against central differences of H_η (ℓ fixed), and −½∇_η(ℓᵀJM⁻¹Jᵀℓ) = Aᵀ∇_ℓH_η."""
    plant = PLANTS[joints]
    n = plant.n
    rng = np.random.default_rng(3)
    if n == 6:  # the potential whose gradient grad_V is (A1: Jᵀ∇V = G), by its definition (16)
        p = plant.params
        from marine_pbc.physics.hydrodynamics import restoring_potential

        def V(eta):
            return restoring_potential(eta, p.W, p.B, p.r_g, p.r_b)
    else:
        def V(eta):
            return 0.0
    for _ in range(N_STATES):
        eta, nu, _ = random_state(rng, n)
        ell = inertial.momentum(plant, eta, nu)
        np.testing.assert_allclose(kin.J(eta).T @ plant.grad_V(eta), plant.G(eta),
                                   atol=1e-9 * (1 + np.abs(plant.G(eta)).max()))  # A1

        def H(e, ell=ell):
            return inertial.hamiltonian(plant, e, ell, V(e))

        def kinetic(e, ell=ell):
            return inertial.hamiltonian(plant, e, ell)

        fd = np.array([(H(eta + FD_STEP * e) - H(eta - FD_STEP * e)) / (2 * FD_STEP)
                       for e in np.eye(n)])
        fd_kin = np.array([(kinetic(eta + FD_STEP * e) - kinetic(eta - FD_STEP * e))
                           / (2 * FD_STEP) for e in np.eye(n)])
        grad = inertial.grad_eta(plant, eta, ell)
        scale = np.abs(fd).max() + np.abs(fd_kin).max()
        np.testing.assert_allclose(grad, fd, rtol=0, atol=FD_RTOL * scale)
        A = inertial.A_matrix(plant, eta, nu)
        np.testing.assert_allclose(-fd_kin, A.T @ inertial.grad_ell(plant, eta, ell), rtol=0,
                                   atol=FD_RTOL * scale)  # (29)


@pytest.mark.parametrize("joints", list(PLANTS))
def test_L_dissipates_only_through_the_damping(joints):
    """L + Lᵀ = J⁻ᵀ(D + Dᵀ)J⁻¹ ⪰ 0 (the rest is skew), and Ḣ_η = νᵀτ − νᵀDν along (23)."""
    plant = PLANTS[joints]
    rng = np.random.default_rng(4)
    for _ in range(N_STATES):
        eta, nu, tau = random_state(rng, plant.n)
        ell = inertial.momentum(plant, eta, nu)
        L = inertial.L_matrix(plant, eta, ell)
        J_inv = kin.J_inv(eta)
        D_eta = J_inv.T @ plant.D(nu) @ J_inv
        rest = L - D_eta
        assert np.abs(rest + rest.T).max() <= SKEW_ATOL * np.abs(L).max()
        assert np.linalg.eigvalsh(L + L.T).min() > 0.0  # D > 0: strictly dissipative
        # Energy balance: ∇_ηHᵀη̇ + ∇_ℓHᵀℓ̇ = ∇_ℓHᵀ(J⁻ᵀτ − L∇_ℓH) = νᵀτ − νᵀDν.
        eta_dot, ell_dot = inertial.dynamics(plant, eta, ell, tau)
        H_dot = inertial.grad_eta(plant, eta, ell) @ eta_dot + eta_dot @ ell_dot
        power = nu @ tau - nu @ plant.D(nu) @ nu
        assert H_dot == pytest.approx(power, rel=ENERGY_RTOL, abs=ENERGY_RTOL * abs(nu @ tau))


@pytest.mark.parametrize("joints", list(PLANTS))
def test_ned_form_31_holds_along_the_body_fixed_model(joints):
    """M_η η̈ + C_η η̇ + D_η η̇ + g_η = J⁻ᵀτ with η̈ = J̇ν + Jν̇ from (12)–(13)."""
    plant = PLANTS[joints]
    rng = np.random.default_rng(5)
    for _ in range(N_STATES):
        eta, nu, tau = random_state(rng, plant.n)
        eta_dot, nu_dot = body_rates(plant, eta, nu, tau)
        eta_ddot = kin.J_dot(eta, eta_dot) @ nu + kin.J(eta) @ nu_dot
        M_eta, C_eta, D_eta, g_eta = inertial.ned_matrices(plant, eta, eta_dot)
        lhs = M_eta @ eta_ddot + C_eta @ eta_dot + D_eta @ eta_dot + g_eta
        rhs = kin.J_inv(eta).T @ tau
        np.testing.assert_allclose(lhs, rhs, rtol=0, atol=MAP_RTOL * np.abs(rhs).max())
        # M_η is the NED-frame inertia: symmetric positive definite.
        np.testing.assert_allclose(M_eta, M_eta.T, atol=MAP_RTOL * np.abs(M_eta).max())


def _thrust(t: float, m: int) -> np.ndarray:
    k = np.arange(1, m + 1)
    return 10 * np.sin(0.07 * k * t + k) + 2 * np.cos(0.19 * t * (k % 3 + 1))


@pytest.mark.parametrize("joints", ["planar", "free"])
def test_simulation_in_inertial_coordinates_matches_mujoco(joints):
    """scipy integrates (23) in (η, ℓ); MuJoCo integrates the vehicle; the poses agree."""
    model = PAPER_MODEL if joints == "planar" else MODEL_6DOF
    base = load_vehicle(model, joints, thruster_limits=None)
    plant = PLANTS[joints]
    veh = dataclasses.replace(base, params=plant.params, plant=plant)
    m = veh.m
    sim = Simulator(veh, OpenLoop(lambda t: _thrust(t, m)))
    if joints == "planar":
        eta0, nu0 = np.array([0.5, -0.2, 0.3]), np.array([0.3, -0.1, 0.05])
    else:
        eta0 = np.array([0.0, 0.0, 1.0, 0.1, -0.05, 0.4])
        nu0 = np.array([0.2, -0.1, 0.05, 0.02, 0.0, -0.03])
    sim.reset(eta0, nu0)
    rec = sim.run(SIM_DURATION)
    B = veh.B

    def rhs(t, s):
        eta, ell = s[: plant.n], s[plant.n:]
        return np.concatenate(inertial.dynamics(plant, eta, ell, B @ _thrust(t, m)))

    sol = solve_ivp(rhs, (0, SIM_DURATION),
                    np.concatenate([eta0, inertial.momentum(plant, eta0, nu0)]),
                    t_eval=rec.t, method="DOP853", rtol=ODE_RTOL, atol=ODE_ATOL)
    assert sol.success
    eta_ode = sol.y[: plant.n].T
    npos = 2 if joints == "planar" else 3
    assert np.ptp(rec.eta[:, -1]) > 0.3  # it turned
    pos_err = np.max(np.abs(eta_ode[:, :npos] - rec.eta[:, :npos]))
    att_err = np.max(np.abs(eta_ode[:, npos:] - rec.eta[:, npos:]))
    assert pos_err <= SIM_POSITION_TOL, f"position error {pos_err:.3e} m"
    assert att_err <= SIM_ATTITUDE_TOL, f"attitude error {att_err:.3e} rad"
    # The MuJoCo velocities mapped to ℓ agree with the scipy momentum at the end too.
    ell_end = inertial.momentum(plant, rec.eta[-1], rec.nu[-1])
    np.testing.assert_allclose(ell_end, sol.y[plant.n:, -1],
                               atol=SIM_POSITION_TOL * np.abs(plant.M).max())
