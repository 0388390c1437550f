"""The MuJoCo adapter in open loop against independent solutions and analytic results.

The oracles are written here from the equations, independently of the adapter:
the planar case uses the paper's printed M, C, D; the 6-DOF case the Kirchhoff
form of C(ν)ν and quaternion kinematics, both integrated with scipy's DOP853.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from conftest import MODEL_6DOF, PAPER_MODEL
from helpers.free_vehicle_ode import attitude_error, position_error, solve_free_vehicle
from helpers.open_loop import full_added_mass, planar_thrust, sixdof_thrust  # noqa: F401
from scipy.integrate import solve_ivp

from marine_pbc.errors import SimulationError
from marine_pbc.physics.joints import quat_to_euler
from marine_pbc.physics.vehicle import Plant, VehicleParams
from marine_pbc.sim import OpenLoop, Simulator, load_vehicle

ODE_RTOL = 1e-11
ODE_ATOL = 1e-12
"""The oracle is integrated far tighter (rtol 1e-11) than the tolerances asserted."""
POSITION_TOL = 1e-5
"""Issue requirement: MuJoCo RK4 at dt = 0.01 within 1e-5 m of the ODE over 60 s
(measured: ~1.5e-9 m planar; RK4's global error is O(dt⁴))."""
HEADING_TOL = 1e-6
"""Issue requirement for the planar heading (measured ~3e-10 rad)."""
ATTITUDE_TOL = 1e-5
"""Issue requirement for the 6-DOF attitude (rotation angle between the two solutions)."""
ENERGY_TOL = 1e-8
"""Relative drift of ½νᵀMν without damping over 60 s; RK4's per-step energy error is
O(dt⁵) on this smooth, slow motion."""
MONOTONE_TOL = 1e-12
"""With damping the energy may only change by rounding upward between steps."""
TERMINAL_TOL = 1e-6
"""Issue requirement: terminal speed within 1e-6 m/s of the root of the damping law."""

PAPER_M = np.array([[290.0, 0, 0], [0, 404, 50], [0, 50, 132]])
DURATION = 60.0




def test_planar_open_loop_matches_the_papers_ode():
    veh = load_vehicle(PAPER_MODEL, "planar", thruster_limits=None)
    sim = Simulator(veh, OpenLoop(planar_thrust))
    eta0, nu0 = np.array([0.0, 0.0, 0.3]), np.array([0.1, 0.0, 0.0])
    sim.reset(eta0, nu0)
    rec = sim.run(DURATION)
    B = veh.B

    def rhs(t, s):
        x, y, psi, u, v, r = s
        C = np.array([[0, 0, -404 * v - 50 * r], [0, 0, 290 * u], [404 * v + 50 * r, -290 * u, 0]])
        D = np.diag([95 + 268 * abs(v), 613 + 164 * abs(u), 105])
        nu = np.array([u, v, r])
        nu_dot = np.linalg.solve(PAPER_M, B @ planar_thrust(t) - C @ nu - D @ nu)
        return [np.cos(psi) * u - np.sin(psi) * v, np.sin(psi) * u + np.cos(psi) * v, r, *nu_dot]

    sol = solve_ivp(
        rhs,
        (0, DURATION),
        [*eta0, *nu0],
        t_eval=rec.t,
        method="DOP853",
        rtol=ODE_RTOL,
        atol=ODE_ATOL,
    )
    assert sol.success
    pos_err = np.max(np.linalg.norm(sol.y[:2].T - rec.eta[:, :2], axis=1))
    heading_err = np.max(np.abs(sol.y[2] - rec.eta[:, 2]))
    assert np.ptp(rec.eta[:, 0]) > 1.0  # the vehicle really moved
    assert pos_err <= POSITION_TOL
    assert heading_err <= HEADING_TOL






def test_free_6dof_open_loop_with_full_added_mass_matches_ode():
    base = load_vehicle(MODEL_6DOF, "free", thruster_limits=None)
    p = base.params
    params = dataclasses.replace(
        p, M_A=full_added_mass(), B=p.W * 1.002, r_b=np.array([0.02, -0.01, -0.08])
    )
    assert params.M_A[2, 2] / 140.0 >= 3.0
    veh = dataclasses.replace(base, params=params, plant=Plant(params, base.plant.dofs))
    sim = Simulator(veh, OpenLoop(sixdof_thrust))
    eta0 = np.array([0.0, 0.0, 1.0, 0.1, -0.05, 0.4])
    nu0 = np.array([0.2, -0.1, 0.05, 0.02, 0.0, -0.03])
    sim.reset(eta0, nu0)
    rec = sim.run(DURATION)

    sol = solve_free_vehicle(veh, params, sixdof_thrust, eta0, nu0, rec.t)
    pos_err = position_error(sol, rec.eta)
    att_err = attitude_error(sol, rec.eta)
    euler_end = quat_to_euler(sol.y[3:7, -1] / np.linalg.norm(sol.y[3:7, -1]))
    assert np.ptp(rec.eta[:, 3]) > 0.05 and np.ptp(rec.eta[:, 4]) > 0.05  # it did roll and pitch
    assert pos_err <= POSITION_TOL
    assert att_err <= ATTITUDE_TOL
    np.testing.assert_allclose(np.cos(rec.eta[-1, 3:] - euler_end), 1.0, atol=ATTITUDE_TOL)


def kinetic_energy(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    return 0.5 * np.einsum("ki,ij,kj->k", nu, M, nu)


@pytest.mark.parametrize("joints,model", [("planar", PAPER_MODEL), ("free", MODEL_6DOF)])
def test_kinetic_energy_conserved_without_damping_and_decays_with_it(joints, model):
    base = load_vehicle(model, joints, thruster_limits=None)
    p = base.params
    n = base.n
    nu0 = np.array([0.5, -0.3, 0.2]) if n == 3 else np.array([0.5, -0.3, 0.2, 0.1, -0.1, 0.2])
    eta0 = np.zeros(n)
    # No restoring moment (CB at CG) so that ½νᵀMν alone is the energy.
    undamped = dataclasses.replace(p, D_lin=np.zeros((6, 6)), D_quad=np.zeros((0, 4)), r_b=p.r_g)
    for params, conserved in ((undamped, True), (dataclasses.replace(p, r_b=p.r_g), False)):
        veh = dataclasses.replace(base, params=params, plant=Plant(params, base.plant.dofs))
        sim = Simulator(veh)
        sim.reset(eta0, nu0)
        rec = sim.run(DURATION)
        T = kinetic_energy(veh.plant.M, rec.nu)
        if conserved:
            assert np.max(np.abs(T - T[0])) <= ENERGY_TOL * T[0]
        else:
            assert np.max(np.diff(T)) <= MONOTONE_TOL * T[0]
            assert T[-1] < 1e-3 * T[0]


def test_constant_surge_thrust_reaches_terminal_speed():
    veh = load_vehicle(PAPER_MODEL, "planar", thruster_limits=None)
    f = 30.0  # N per thruster, all four equal: pure surge force
    surge_force = (veh.B @ np.full(4, f))[0]
    sim = Simulator(veh, OpenLoop(lambda t: np.full(4, f)))
    sim.reset(np.zeros(3), np.zeros(3))
    rec = sim.run(DURATION)
    # (95 + 268|v|) u = X with v = 0: u = X / 95
    assert rec.nu[-1, 0] == pytest.approx(surge_force / 95.0, abs=TERMINAL_TOL)
    assert np.max(np.abs(rec.nu[:, 1:])) < TERMINAL_TOL


def test_constant_heave_thrust_reaches_quadratic_terminal_speed():
    veh = load_vehicle(MODEL_6DOF, "free", thruster_limits=None)
    f = 25.0  # the four vertical thrusters: pure heave force
    u = np.array([0, 0, 0, 0, f, f, f, f])
    Z = (veh.B6 @ u)[2]
    d_lin = veh.params.D_lin[2, 2]
    d_quad = sum(v for i, j, k, v in veh.params.D_quad if (i, j, k) == (2, 2, 2))
    w_terminal = (-d_lin + np.sqrt(d_lin**2 + 4 * d_quad * Z)) / (
        2 * d_quad
    )  # root of (d_l + d_q w) w = Z
    sim = Simulator(veh, OpenLoop(lambda t: u))
    sim.reset(np.zeros(6), np.zeros(6))
    rec = sim.run(20.0)
    assert rec.nu[-1, 2] == pytest.approx(w_terminal, abs=TERMINAL_TOL)


class Boom:
    n_states = 0

    def reset(self, z0):
        pass

    def begin_step(self, k, t):
        pass

    def __call__(self, t, eta, nu, z):
        if t > 1.0:
            raise RuntimeError("boom")
        return np.zeros(4), np.zeros(0)

    def write_row(self, record, row):
        pass


def test_callback_error_surfaces_with_time_and_leaves_no_callback():
    veh = load_vehicle(PAPER_MODEL, "planar")
    sim = Simulator(veh, Boom())
    sim.reset(np.zeros(3), np.array([0.2, 0, 0]))
    with pytest.raises(SimulationError, match=r"t = 1\.00\d* s.*boom"):
        sim.run(5.0)
    assert mujoco.get_mjcb_control() is None
    assert np.all(sim.data.qfrc_applied == 0)
    again = Simulator(veh, OpenLoop(lambda t: np.full(4, 10.0)))
    again.reset(np.zeros(3), np.zeros(3))
    rec = again.run(1.0)
    assert rec.nu[-1, 0] > 0
    assert mujoco.get_mjcb_control() is None


def test_two_simultaneous_simulations_are_dispatched_per_model():
    solo = []
    for joints, model, thrust in (
        ("planar", PAPER_MODEL, planar_thrust),
        ("free", MODEL_6DOF, sixdof_thrust),
    ):
        veh = load_vehicle(model, joints, thruster_limits=None)
        sim = Simulator(veh, OpenLoop(thrust))
        sim.reset(np.zeros(veh.n), np.zeros(veh.n))
        solo.append((veh, thrust, sim.run(2.0).eta.copy()))
    sims = []
    for veh, thrust, _ in solo:
        sim = Simulator(veh, OpenLoop(thrust))
        sim.reset(np.zeros(veh.n), np.zeros(veh.n))
        sims.append(sim)
    a, b = sims
    with a.session(201), b.session(201):
        for _ in range(200):
            a.step()
            b.step()
        a.finish()
        b.finish()
    assert mujoco.get_mjcb_control() is None
    np.testing.assert_array_equal(a.record.eta, solo[0][2])
    np.testing.assert_array_equal(b.record.eta, solo[1][2])


def test_foreign_callback_is_not_replaced():
    veh = load_vehicle(PAPER_MODEL, "planar")
    sim = Simulator(veh)
    sim.reset(np.zeros(3), np.zeros(3))
    mujoco.set_mjcb_control(lambda m, d: None)
    try:
        with pytest.raises(SimulationError, match="another mjcb_control"):
            sim.run(0.1)
    finally:
        mujoco.set_mjcb_control(None)


def test_vehicle_params_validate():
    p = load_vehicle(PAPER_MODEL, "planar").params
    bad = np.array(p.M_A)
    bad[0, 1] = 5.0
    with pytest.raises(ValueError, match="symmetric"):
        VehicleParams(p.M_RB, bad, p.D_lin, p.D_quad, p.W, p.B, p.r_g, p.r_b)


LAG_TOL = 1e-9
"""Error of the lagged force relative to the command: RK4 integrates ḟ = (u − f)/τ with a
local error ~(dt/τ)⁵/120 (measured 2.7e-11 of u at the first step, less later), so the
applied force tracks u (1 − e^(−t/τ)) for a constant command u."""


def test_first_order_thruster_dynamics_follow_the_exponential_lag():
    tau, command = 0.5, 30.0
    veh = load_vehicle(PAPER_MODEL, "planar", thruster_limits=None, thruster_time_constant=tau)
    sim = Simulator(veh, OpenLoop(lambda t: np.full(4, command)))
    sim.reset(np.zeros(3), np.zeros(3))
    with sim.session(301):
        for k in range(300):
            sim.step()
            t = (k + 1) * sim.dt
            force = sim.data.act[sim.model.actuator_actadr[veh.thruster_ids]]
            expected = command * (1 - np.exp(-t / tau))
            np.testing.assert_allclose(force, expected, rtol=0, atol=LAG_TOL * command)
        sim.finish()


def test_a_vehicle_compiles_while_another_simulation_runs():
    """MuJoCo runs mjcb_control while compiling; load_vehicle lifts the callback meanwhile."""
    veh = load_vehicle(PAPER_MODEL, "planar")
    sim = Simulator(veh)
    sim.reset(np.zeros(3), np.zeros(3))
    with sim.session(3):
        sim.step()
        other = load_vehicle(MODEL_6DOF, "free")
        assert mujoco.get_mjcb_control() is not None  # reinstalled
        sim.step()
        sim.finish()
    assert other.n == 6
    assert mujoco.get_mjcb_control() is None
