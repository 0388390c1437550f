"""Ocean currents (Fossen 2021, ch. 10; docs/equations.md §9): relative-velocity hydrodynamics
on both simulators against independent solutions, analytic results and the water-frame energy;
the Gauss–Markov current against its closed-form statistics; scenario, CSV and recording.

The oracles are written here from the equations

    M_RB ν̇ + C_RB(ν)ν + M_A ν̇_r + C_A(ν_r)ν_r + D(ν_r)ν_r + G(η) = τ,
    ν_r = ν − ν_c,  ν_c = [Rᵀ v_c^n; 0],

independently of the adapter (the planar case with the paper's printed, scalar C and D;
the 6-DOF case in Kirchhoff form with quaternion kinematics), integrated with DOP853.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import MODEL_6DOF, PAPER_MODEL, SCENARIOS
from helpers.fastpath import assert_same, planar_case, six_dof_case
from helpers.open_loop import full_added_mass, planar_thrust, sixdof_thrust
from scipy.integrate import solve_ivp

from marine_pbc.errors import ScenarioError, SimulationError
from marine_pbc.io.csvfile import csv_columns, read_csv, write_csv
from marine_pbc.io.recording import record_from_recording, write_recording
from marine_pbc.physics import hydrodynamics as hd
from marine_pbc.physics.currents import ConstantCurrent, GaussMarkovCurrent, current_rng
from marine_pbc.physics.vehicle import Plant
from marine_pbc.runner import build, run_scenario
from marine_pbc.scenario import load_scenario, parse_scenario_text
from marine_pbc.sim import OpenLoop, Simulator, load_vehicle
from marine_pbc.sim.native import _native
from marine_pbc.sim.native.fast import FastSimulator, make_simulator

ODE_RTOL = 1e-11
ODE_ATOL = 1e-12
"""The oracle is integrated far tighter than the tolerances asserted."""
POSITION_TOL = 1e-5
"""As the still-water open-loop tests (issue requirement: within 1e-5 m of the ODE over
60 s, RK4 at dt = 0.01).  Measured: planar 4.3e-8 m (constant current) and 1.2e-8 m
(sine), 6-DOF 9.0e-9 m and 3.1e-8 m, BlueROV2 1.8e-9 m (sine); larger than in still
water (~1.5e-9 m) because
components of ν_r cross zero, where |u_r|, |v_r| make RK4 locally O(dt²) (docs/equations.md §9)."""
HEADING_TOL = 1e-6
"""Planar heading against the ODE [rad], as the still-water test (measured ≤ 1.2e-9 rad)."""
ATTITUDE_TOL = 1e-5
"""6-DOF attitude against the ODE (rotation angle) [rad], as the still-water test (measured
≤ 3e-8 rad, the resolution of arccos near 1)."""
DRIFT_TOL = 1e-10
"""A vehicle moving with the water: ν_r = 0 and ν̇_c = 0, so the exact solution is uniform
motion; RK4 integrates it with rounding only (measured ~1e-13 m over 60 s)."""
TERMINAL_TOL = 1e-6
"""Released at rest, the linearly damped velocity relative to the water decays like
e^(−t/τ) with τ ≤ 3.1 s (surge: 290/95 s); after 60 s it is far below this [m/s]."""
ENERGY_TOL = 1e-8
"""Relative drift of ½ν_rᵀMν_r without damping in a constant current over 60 s (RK4's
per-step energy error is O(dt⁵) on this smooth motion), as the still-water test."""
MONOTONE_TOL = 1e-12
"""With damping the water-frame energy may only rise by rounding between steps."""
SAME_RTOL = 1e-10
"""Issue requirement: fast vs clean, relative to the largest value of each series."""
DURATION = 60.0
"""Issue requirement: the length of the ODE and fast-vs-clean runs [s]."""
SHORT = 20.0
"""The analytic drift and energy checks [s]: long enough to turn the vehicle (energy) and
for rounding to build up (drift), short to keep the clean runs quick."""
GM_SAMPLES = 400
"""Independent Gauss–Markov realisations (seeds) for the ensemble statistics."""
GM_SIGMAS = 5.0
"""Sample mean and variance must lie within this many standard errors of the closed
form: a 5σ band fails by chance with probability < 1e-6 (the seeds are fixed anyway)."""
FD_TOL = 1e-9
"""v̇_c^n of the table against a central difference of v_c^n inside a step [m/s²]: the
path is piecewise linear in time in V and β, so the difference is exact up to the
curvature of cos β, sin β over 1e-6 s and rounding."""

PLANAR_CURRENT = (0.12, -0.09)
"""[v_N, v_E] [m/s]: 0.15 m/s setting south-east of north."""
CURRENT_6 = (0.1, 0.08, -0.03)
"""[v_N, v_E, v_D] [m/s]."""


def gm(dt: float, seed: int = 4, **over) -> GaussMarkovCurrent:
    """A Gauss–Markov current of mean 0.2 m/s towards 57°, both varying strongly."""
    speed = dict(mean=0.2, time_constant=20.0, sigma=0.05, min=0.05, max=0.4)
    direction = dict(mean=1.0, time_constant=30.0, sigma=0.3, min=0.0, max=2.5)
    speed.update(over.get("speed", {}))
    direction.update(over.get("direction", {}))
    return GaussMarkovCurrent(speed, direction, dt, current_rng(seed), over.get("start", 0.0),
                              over.get("end", math.inf))


class SineCurrent:
    """A smooth, time-varying test current (any object with ``table`` runs on the clean path):
    v_c^n = a + b sin(w t), v̇_c^n = b w cos(w t)."""

    def __init__(self, a, b, w):
        self.a, self.b, self.w = np.array(a, float), np.array(b, float), float(w)

    def table(self, t, t_step=None):
        t = np.atleast_1d(np.asarray(t, float))
        v = self.a + self.b * np.sin(self.w * t)[:, None]
        vd = self.b * (self.w * np.cos(self.w * t))[:, None]
        return v, vd


def v_ned(current, t):
    v, vd = current.table(np.array([t]))
    return v[0], vd[0]


# ----------------------------------------------------------------------------- ODE oracles
@pytest.mark.parametrize("kind", ["constant", "sine"])
def test_planar_open_loop_in_a_current_matches_the_ode(kind):
    veh = load_vehicle(PAPER_MODEL, "planar", thruster_limits=None)
    current = ConstantCurrent(PLANAR_CURRENT) if kind == "constant" else \
        SineCurrent([0.1, -0.05, 0.0], [0.08, 0.1, 0.0], 0.2)
    sim = Simulator(veh, OpenLoop(planar_thrust), current=current)
    eta0, nu0 = np.array([0.0, 0.0, 0.3]), np.array([0.4, 0.1, 0.05])
    sim.reset(eta0, nu0)
    rec = sim.run(DURATION)
    B = veh.B
    m, Iz = 140.0, 17.4  # the paper's rigid body (M_A = M − M_RB: 150, 264, 50, 114.6)
    Xu, Yv, Yr, Nr = 150.0, 264.0, 50.0, 132.0 - Iz
    M = np.array([[m + Xu, 0, 0], [0, m + Yv, Yr], [0, Yr, Iz + Nr]])
    M_A = np.array([[Xu, 0, 0], [0, Yv, Yr], [0, Yr, Nr]])

    def rhs(t, s):
        x, y, psi, u, v, r = s
        c, sn = np.cos(psi), np.sin(psi)
        vn, vnd = v_ned(current, t)
        uc, vc = c * vn[0] + sn * vn[1], -sn * vn[0] + c * vn[1]  # Rᵀ v_c^n
        # d/dt (Rᵀ v_c^n) = r dRᵀ/dψ v_c^n + Rᵀ v̇_c^n
        ucd = r * (-sn * vn[0] + c * vn[1]) + c * vnd[0] + sn * vnd[1]
        vcd = r * (-c * vn[0] - sn * vn[1]) - sn * vnd[0] + c * vnd[1]
        ur, vr = u - uc, v - vc
        C_RB = np.array([[0, 0, -m * v], [0, 0, m * u], [m * v, -m * u, 0]])
        C_A = np.array([[0, 0, -Yv * vr - Yr * r], [0, 0, Xu * ur],
                        [Yv * vr + Yr * r, -Xu * ur, 0]])
        D = np.diag([95 + 268 * abs(vr), 613 + 164 * abs(ur), 105])
        nu, nu_r = np.array([u, v, r]), np.array([ur, vr, r])
        f = B @ planar_thrust(t) - C_RB @ nu - (C_A + D) @ nu_r + M_A @ np.array([ucd, vcd, 0])
        nu_dot = np.linalg.solve(M, f)
        return [c * u - sn * v, sn * u + c * v, r, *nu_dot]

    sol = solve_ivp(rhs, (0, DURATION), [*eta0, *nu0], t_eval=rec.t, method="DOP853",
                    rtol=ODE_RTOL, atol=ODE_ATOL)
    assert sol.success
    pos_err = np.max(np.linalg.norm(sol.y[:2].T - rec.eta[:, :2], axis=1))
    heading_err = np.max(np.abs(sol.y[2] - rec.eta[:, 2]))
    # the current matters: the still-water run ends metres away
    still = Simulator(veh, OpenLoop(planar_thrust))
    still.reset(eta0, nu0)
    assert np.linalg.norm(still.run(DURATION).eta[-1, :2] - rec.eta[-1, :2]) > 1.0
    assert pos_err <= POSITION_TOL
    assert heading_err <= HEADING_TOL
    np.testing.assert_array_equal(rec.current, current.table(rec.t)[0][:, :2])


def quat_R(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quat_dot(q, w):
    qw, qx, qy, qz = q
    return 0.5 * np.array([-qx * w[0] - qy * w[1] - qz * w[2], qw * w[0] + qy * w[2] - qz * w[1],
                           qw * w[1] - qx * w[2] + qz * w[0], qw * w[2] + qx * w[1] - qy * w[0]])


def kirchhoff(M, nu):
    """C(ν)ν of inertia M in Kirchhoff form: [ω × h₁; v × h₁ + ω × h₂], h = Mν."""
    h = M @ nu
    v, w = nu[:3], nu[3:]
    return np.concatenate([np.cross(w, h[:3]), np.cross(v, h[:3]) + np.cross(w, h[3:])])


def coupled_vehicle():
    base = load_vehicle(MODEL_6DOF, "free", thruster_limits=None)
    p = base.params
    params = dataclasses.replace(p, M_A=full_added_mass(), B=p.W * 1.002,
                                 r_b=np.array([0.02, -0.01, -0.08]))
    return dataclasses.replace(base, params=params, plant=Plant(params, base.plant.dofs))


def rov_thrust(t: float) -> np.ndarray:
    """sixdof_thrust scaled to the BlueROV2's T200s (≤ 3 N a thruster)."""
    return 0.2 * sixdof_thrust(t)


@pytest.mark.parametrize("vehicle, kind", [("coupled", "constant"), ("coupled", "sine"),
                                           ("bluerov2", "sine")])
def test_free_6dof_open_loop_in_a_current_matches_the_ode(vehicle, kind):
    """The coupled 6-DOF UUV (full added mass, offset CB) and the BlueROV2 Heavy."""
    if vehicle == "coupled":
        veh, thrust = coupled_vehicle(), sixdof_thrust
    else:
        veh = load_vehicle(SCENARIOS.parent / "models" / "bluerov2_heavy.xml", "free",
                           thruster_limits=None)
        thrust = rov_thrust
    params = veh.params
    current = ConstantCurrent(CURRENT_6) if kind == "constant" else \
        SineCurrent([0.1, -0.05, 0.02], [0.08, 0.1, 0.03], 0.15)
    sim = Simulator(veh, OpenLoop(thrust), current=current)
    eta0 = np.array([0.0, 0.0, 1.0, 0.1, -0.05, 0.4])
    nu0 = np.array([0.2, -0.1, 0.05, 0.02, 0.0, -0.03])
    sim.reset(eta0, nu0)
    rec = sim.run(DURATION)
    M, M_RB, M_A, B6 = params.M, params.M_RB, params.M_A, veh.B6
    W, Bf, r_g, r_b = params.W, params.B, params.r_g, params.r_b

    def rhs(t, s):
        q, nu = s[3:7], s[7:]
        R = quat_R(q)
        w = nu[3:]
        vn, vnd = v_ned(current, t)
        nu_c = np.concatenate([R.T @ vn, np.zeros(3)])
        nu_c_dot = np.concatenate([-np.cross(w, R.T @ vn) + R.T @ vnd, np.zeros(3)])
        nu_r = nu - nu_c
        down = R.T @ np.array([0, 0, 1.0])
        weight, buoy = W * down, -Bf * down
        G = -np.concatenate([weight + buoy, np.cross(r_g, weight) + np.cross(r_b, buoy)])
        f = (B6 @ thrust(t) - kirchhoff(M_RB, nu) - kirchhoff(M_A, nu_r)
             - params.D(nu_r) @ nu_r - G + M_A @ nu_c_dot)
        return np.concatenate([R @ nu[:3], quat_dot(q, w), np.linalg.solve(M, f)])

    qpos0, _ = veh.joints.qpos_qvel(eta0, nu0)
    sol = solve_ivp(rhs, (0, DURATION), np.concatenate([qpos0, nu0]), t_eval=rec.t,
                    method="DOP853", rtol=ODE_RTOL, atol=ODE_ATOL)
    assert sol.success
    pos_err = np.max(np.linalg.norm(sol.y[:3].T - rec.eta[:, :3], axis=1))
    att_err = 0.0
    for k in range(0, len(rec.t), 50):
        R_ode, R_sim = quat_R(sol.y[3:7, k]), hd.rotation(*rec.eta[k, 3:])
        att_err = max(att_err, np.arccos(np.clip((np.trace(R_sim.T @ R_ode) - 1) / 2, -1, 1)))
    assert np.ptp(rec.eta[:, 3]) > 0.05 and np.ptp(rec.eta[:, 4]) > 0.05  # it rolled, pitched
    assert pos_err <= POSITION_TOL
    assert att_err <= ATTITUDE_TOL


# ----------------------------------------------------------------------------- pure functions
NU_C_FD_TOL = 1e-8
"""ν̇_c against a central difference (step 1e-5 s) of ν_c = R(t)ᵀ v_c^n(t) along a rotating
attitude: O(h²) ≈ 1e-10 truncation plus rounding of ~1e-16/1e-5."""


def test_current_acceleration_is_the_time_derivative_of_the_body_current():
    rng = np.random.default_rng(0)
    w = np.array([0.3, -0.2, 0.5])  # body angular velocity, constant
    current = SineCurrent([0.1, -0.05, 0.02], [0.08, 0.1, 0.03], 0.4)
    R0 = hd.rotation(*rng.uniform(-1, 1, 3))

    def R_of(t):  # Ṙ = R S(ω): R(t) = R0 expm(S(ω) t) (Rodrigues)
        th = np.linalg.norm(w) * t
        K = hd.skew(w / np.linalg.norm(w))
        return R0 @ (np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K)

    h = 1e-5
    for t in (0.3, 1.7, 4.0):
        vn, vnd = v_ned(current, t)
        fd = (hd.current_velocity(R_of(t + h), v_ned(current, t + h)[0])
              - hd.current_velocity(R_of(t - h), v_ned(current, t - h)[0])) / (2 * h)
        np.testing.assert_allclose(hd.current_acceleration(R_of(t), w, vn, vnd), fd,
                                   rtol=0, atol=NU_C_FD_TOL)


FORCE_TOL = 1e-13
"""water_force against the Kirchhoff form [N]: the same terms (|f| ≲ 100 N) summed in another
order, a few ulps."""


def test_water_force_in_still_water_and_in_a_current():
    p = coupled_vehicle().params
    nu = np.array([0.4, -0.2, 0.1, 0.05, -0.03, 0.2])
    still = hd.water_force(p.M_A, p.D_lin, p.D_quad, nu, np.zeros(6))
    np.testing.assert_array_equal(still, -(p.C_A(nu) + p.D(nu)) @ nu)
    nu_c, nu_c_dot = np.array([0.1, 0.2, -0.1, 0, 0, 0]), np.array([0.01, -0.02, 0.03, 0, 0, 0])
    nu_r = nu - nu_c
    np.testing.assert_allclose(hd.water_force(p.M_A, p.D_lin, p.D_quad, nu_r, nu_c_dot),
                               p.M_A @ nu_c_dot - kirchhoff(p.M_A, nu_r) - p.D(nu_r) @ nu_r,
                               rtol=FORCE_TOL, atol=FORCE_TOL)


# ----------------------------------------------------------------------------- analytic
def neutral_6dof():
    base = load_vehicle(MODEL_6DOF, "free", thruster_limits=None)
    params = dataclasses.replace(base.params, B=base.params.W)
    return dataclasses.replace(base, params=params, plant=Plant(params, base.plant.dofs))


@pytest.mark.parametrize("joints", ["planar", "free"])
def test_a_vehicle_moving_with_the_water_keeps_drifting_with_it(joints):
    """ν = ν_c, level, neutrally buoyant, no thrust: ν_r = 0 and ν̇_c = 0, so no water force."""
    if joints == "planar":
        veh, vn, eta0 = load_vehicle(PAPER_MODEL, "planar"), np.array([*PLANAR_CURRENT, 0.0]), \
            np.array([1.0, -2.0, 0.7])
    else:
        veh, vn = neutral_6dof(), np.array(CURRENT_6)
        eta0 = np.array([1.0, -2.0, 3.0, 0.0, 0.0, 0.7])
    R = hd.rotation(0.0, 0.0, 0.7)
    nu0 = hd.current_velocity(R, vn)[list(veh.joints.dofs)]
    sim = Simulator(veh, current=ConstantCurrent(tuple(vn[: 2 if joints == "planar" else 3])))
    sim.reset(eta0, nu0)
    rec = sim.run(SHORT)
    k = 2 if joints == "planar" else 3
    drift = eta0[:k] + rec.t[:, None] * vn[:k]
    assert np.max(np.abs(rec.eta[:, :k] - drift)) <= DRIFT_TOL
    assert np.max(np.abs(rec.eta[:, k:] - eta0[k:])) <= DRIFT_TOL
    assert np.max(np.abs(rec.nu - nu0)) <= DRIFT_TOL
    assert np.max(np.abs(rec.relative_velocity())) <= DRIFT_TOL


@pytest.mark.parametrize("joints", ["planar", "free"])
def test_an_unpowered_vehicle_released_at_rest_reaches_the_current_velocity(joints):
    if joints == "planar":
        veh, vn = load_vehicle(PAPER_MODEL, "planar"), np.array([*PLANAR_CURRENT, 0.0])
    else:
        veh, vn = neutral_6dof(), np.array(CURRENT_6)
    n = veh.n
    eta0 = np.zeros(n)
    eta0[-1] = 0.4  # heading 0.4 rad
    sim = Simulator(veh, current=ConstantCurrent(tuple(vn[: 2 if n == 3 else 3])))
    sim.reset(eta0, np.zeros(n))
    rec = sim.run(DURATION)
    assert np.linalg.norm(rec.nu[1]) > 0  # the water pushes it off rest
    psi = rec.eta[-1, -1]
    R = hd.rotation(*(rec.eta[-1, 3:6] if n == 6 else (0.0, 0.0, psi)))
    ned_velocity = R @ np.array([rec.nu[-1, 0], rec.nu[-1, 1], rec.nu[-1, 2] if n == 6 else 0.0])
    np.testing.assert_allclose(ned_velocity, vn, atol=TERMINAL_TOL)
    assert np.max(np.abs(rec.relative_velocity()[-1])) <= TERMINAL_TOL


def water_frame_energy(veh, rec):
    """½ ν_rᵀ M ν_r of every row (planar: the 3×3 block)."""
    nu_r = rec.relative_velocity()
    return 0.5 * np.einsum("ki,ij,kj->k", nu_r, veh.plant.M, nu_r)


@pytest.mark.parametrize("joints,model", [("planar", PAPER_MODEL), ("free", MODEL_6DOF)])
def test_water_frame_energy_is_conserved_without_damping_and_decays_with_it(joints, model):
    """In a constant irrotational current the rigid body sees ν only through v̇ + ω × v,
    whose current part Rᵀ v̇_c^n vanishes, so M ν̇_r + C(ν_r)ν_r + D(ν_r)ν_r + G = τ:
    with no thrust and no restoring moment d/dt ½ν_rᵀMν_r = −ν_rᵀDν_r.  The vehicle turns
    (r ≠ 0), so ν̇_c = −S(ω)ν_c is not zero and M_A ν̇_c must be right for this to hold."""
    base = load_vehicle(model, joints, thruster_limits=None)
    p = dataclasses.replace(base.params, r_b=base.params.r_g, B=base.params.W)
    n = base.n
    nu0 = np.array([0.5, -0.3, 0.2]) if n == 3 else np.array([0.5, -0.3, 0.2, 0.1, -0.1, 0.2])
    current = ConstantCurrent(PLANAR_CURRENT if n == 3 else CURRENT_6)
    undamped = dataclasses.replace(p, D_lin=np.zeros((6, 6)), D_quad=np.zeros((0, 4)))
    for params, conserved in ((undamped, True), (p, False)):
        veh = dataclasses.replace(base, params=params, plant=Plant(params, base.plant.dofs))
        sim = Simulator(veh, current=current)
        sim.reset(np.zeros(n), nu0)
        rec = sim.run(2 * SHORT)
        T = water_frame_energy(veh, rec)
        if conserved:
            assert np.ptp(rec.eta[:, -1]) > 1.0  # it turned: ν̇_c ≠ 0
            assert np.max(np.abs(T - T[0])) <= ENERGY_TOL * T[0]
        else:
            assert np.max(np.diff(T)) <= MONOTONE_TOL * T[0]
            assert T[-1] < 1e-3 * T[0]


# ----------------------------------------------------------------------------- fast = clean
needs_cc = pytest.mark.skipif(_native.compiler() is None, reason="no C compiler: no fast path")


@needs_cc
@pytest.mark.parametrize("case", [planar_case, six_dof_case], ids=["planar", "6dof"])
@pytest.mark.parametrize("kind", ["constant", "gauss_markov"])
def test_fast_equals_clean_in_a_current(case, kind):
    runs = []
    for cls in (Simulator, FastSimulator):
        veh, hook, dist, eta0 = case()
        dt = float(veh.model.opt.timestep)
        if kind == "constant":  # switched on inside the run, on a step boundary
            current = ConstantCurrent(PLANAR_CURRENT if veh.n == 3 else CURRENT_6, start=5.0)
        else:
            current = gm(dt, start=5.0, end=50.0)
        sim = cls(veh, hook, dist, current=current)
        sim.reset(eta0, np.zeros(veh.n))
        runs.append((sim, sim.run(DURATION)))
    (clean_sim, clean), (fast_sim, fast) = runs
    assert type(fast_sim) is FastSimulator
    assert np.abs(clean.current).max() >= 0.1
    assert not clean.current[0].any()  # windows: on at 5 s (Gauss–Markov: off at 50 s)
    if kind == "gauss_markov":
        assert not clean.current[-1].any() and np.ptp(clean.current[1000:5000, 0]) > 0.05
    assert_same(clean, fast)
    scale = np.abs(clean.current).max()
    assert np.abs(fast.current - clean.current).max() <= SAME_RTOL * scale
    np.testing.assert_allclose(fast_sim.z, clean_sim.z, rtol=SAME_RTOL)


@needs_cc
def test_make_simulator_takes_the_current_to_the_fast_path_or_says_why():
    veh, hook, dist, _ = planar_case()
    sim, reason = make_simulator(veh, hook, dist, current=ConstantCurrent((0.1, 0.0)))
    assert reason is None and isinstance(sim, FastSimulator)
    sim, reason = make_simulator(veh, hook, dist, current=SineCurrent([0, 0, 0], [0, 0, 0], 1))
    assert type(sim) is Simulator and "SineCurrent" in reason


# ----------------------------------------------------------------------------- Gauss–Markov
def test_gauss_markov_mean_and_variance_follow_the_closed_form():
    """E[x_k] = x̄ + a^k (x_0 − x̄), Var[x_k] = σ²(1 − a^(2k)), a = e^(−h/T), unclipped."""
    dt, K = 0.1, 300
    V0, b0 = 0.5, 0.2
    wide = {"speed": dict(min=0.0, max=10.0, initial=V0, sigma=0.04),
            "direction": dict(min=-20.0, max=20.0, initial=b0, sigma=0.3)}
    X = np.array([gm(dt, seed=s, **wide).grid(K) for s in range(GM_SAMPLES)])  # (S, K+1, 2)
    k = np.arange(K + 1)
    for col, (mean, T, sigma, x0) in enumerate(((0.2, 20.0, 0.04, V0), (1.0, 30.0, 0.3, b0))):
        a = math.exp(-dt / T)
        mu = mean + a**k * (x0 - mean)
        var = sigma**2 * (1 - a ** (2 * k))
        for idx in (50, 150, 300):
            x = X[:, idx, col]
            se_mean = math.sqrt(var[idx] / GM_SAMPLES)
            se_var = var[idx] * math.sqrt(2.0 / (GM_SAMPLES - 1))
            assert abs(x.mean() - mu[idx]) <= GM_SIGMAS * se_mean
            assert abs(x.var(ddof=1) - var[idx]) <= GM_SIGMAS * se_var
    assert np.all(X[:, 0] == [V0, b0])


def test_gauss_markov_bounds_seed_and_chunking():
    tight = {"speed": dict(min=0.15, max=0.25, sigma=0.2)}
    x = gm(0.01, **tight).grid(20000)
    assert x[:, 0].min() == 0.15 and x[:, 0].max() == 0.25  # clipped, and the bounds are hit
    assert 0.0 <= x[:, 1].min() and x[:, 1].max() <= 2.5
    a, b = gm(0.01, seed=9), gm(0.01, seed=9)
    b.grid(5)  # asked for in other pieces: the same draws in step order
    np.testing.assert_array_equal(a.grid(9000), b.grid(9000))
    assert not np.array_equal(gm(0.01, seed=10).grid(100), a.grid(100))


def test_gauss_markov_bounds_default_to_three_sigma():
    """Bounds left out are mean ± 3σ (a speed not below 0), so σ alone makes it vary."""
    sc = scenario("current: {type: gauss_markov, speed: {mean: 0.1, time_constant: 5, "
                  "sigma: 0.05}, direction_deg: {mean: 30, time_constant: 5, sigma: 10}}")
    c = sc.current.build(sc.seed, sc.simulation.dt)
    assert (c.speed.lo, c.speed.hi) == (0.0, pytest.approx(0.25))  # 0.1 − 0.15 < 0: 0
    assert (c.direction.lo, c.direction.hi) == (pytest.approx(math.radians(0.0)),
                                                pytest.approx(math.radians(60.0)))
    x = c.grid(20000)
    assert np.ptp(x[:, 0]) > 0.05 and np.ptp(x[:, 1]) > math.radians(10.0)
    still = scenario("current: {type: gauss_markov, speed: {mean: 0.1, time_constant: 5}, "
                     "direction_deg: {mean: 30, time_constant: 5}}")
    assert np.ptp(still.current.build(still.seed, 0.01).grid(1000), axis=0).max() == 0.0


def test_gauss_markov_derivative_is_the_slope_of_the_path():
    c, h = gm(0.01), 1e-6
    t_step = np.full(5, 3.0)
    t = 3.0 + np.array([0.001, 0.003, 0.005, 0.007, 0.009])
    v, vd = c.table(t, t_step)
    fd = (c.table(t + h, t_step)[0] - c.table(t - h, t_step)[0]) / (2 * h)
    assert np.abs(vd).max() > 1e-3  # it varies
    np.testing.assert_allclose(vd, fd, rtol=0, atol=FD_TOL)
    # continuous across a step boundary: the end of step k is the start of step k + 1
    end = c.table(np.array([3.01]), np.array([3.0]))[0]
    start = c.table(np.array([3.01]), np.array([3.01]))[0]
    np.testing.assert_allclose(end, start, rtol=0, atol=1e-15)


def test_constant_current_from_speed_and_direction():
    c = ConstantCurrent.from_speed(0.2, math.radians(90.0), start=2.0, end=4.0)
    v, vd = c.table(np.array([1.0, 2.0, 3.99, 4.0]))
    np.testing.assert_allclose(v[1], [0.0, 0.2, 0.0], atol=1e-16)  # 90° = flowing east
    assert not v[0].any() and not v[3].any() and not vd.any()


# ----------------------------------------------------------------------------- scenarios, outputs
CURRENT_YAML = """
model: {{file: open_frame_uuv.xml, joints: planar}}
simulation: {{duration: 2.0, dt: 0.01}}
controller:
  gains: {{S11: [-0.3, -0.3, -1], S22: [-30, -40, -40], S33: [-5, -5, -1], K_I: [0.5, 0.5, 0.5],
          K_d: [0.3, 0.5, 0.1]}}
reference: {{type: circle, radius: 3.5, period: 75}}
initial: {{position: [3.5, 0], attitude_deg: [90]}}
noise: {{position: 0.02, heading_deg: 0.2}}
{current}
"""


def scenario(current: str):
    return parse_scenario_text(CURRENT_YAML.format(current=current), base_dir=SCENARIOS)


@pytest.mark.parametrize("text, key", [
    ("current: {type: tide}", "current.type"),
    ("current: {type: constant, velocity: [0.1, 0.2, 0.0]}", "current.velocity"),
    ("current: {type: constant, velocity: [0.1, 0.2], speed: 0.1}", "current.speed"),
    ("current: {type: constant, speed: -0.1, direction_deg: 0}", "current.speed"),
    ("current: {type: constant, speed: 0.1}", "current.direction_deg"),
    ("current: {type: constant, velocity: [0.1, 0.2], start: 5, end: 2}", "current.end"),
    ("current: {type: constant, velocity: [0.1, 0.2], typo: 1}", "current.typo"),
    ("current: {type: gauss_markov, direction_deg: {mean: 0, time_constant: 5}}",
     "current.speed"),
    ("current: {type: gauss_markov, speed: {mean: 0.2, time_constant: 0},"
     " direction_deg: {mean: 0, time_constant: 5}}", "current.speed.time_constant"),
    ("current: {type: gauss_markov, speed: {mean: 0.2, time_constant: 5, max: 0.1},"
     " direction_deg: {mean: 0, time_constant: 5}}", "current.speed.mean"),
    ("current: {type: gauss_markov, speed: {mean: 0.2, time_constant: 5, min: -1},"
     " direction_deg: {mean: 0, time_constant: 5}}", "current.speed.min"),
    ("current: {type: gauss_markov, speed: {mean: 0.2, time_constant: 5, sigma: -1},"
     " direction_deg: {mean: 0, time_constant: 5}}", "current.speed.sigma"),
])
def test_bad_current_is_one_clear_error(text, key):
    with pytest.raises(ScenarioError) as err:
        scenario(text)
    assert err.value.key_path == key
    assert "\n" not in str(err.value)


def test_gauss_markov_scenario_in_degrees_and_noise_draws_unchanged():
    s = scenario("current: {type: gauss_markov, speed: {mean: 0.2, time_constant: 60, sigma: "
                 "0.05, min: 0, max: 0.5}, direction_deg: {mean: 90, time_constant: 100, "
                 "sigma: 10, min: 45, max: 135}, start: 1}")
    still = build(scenario(""), fast=False)
    setup = build(s, fast=False)
    c = setup.current
    assert c.direction.mean == pytest.approx(math.pi / 2) and c.direction.hi == pytest.approx(
        math.radians(135))
    assert c.start == 1.0 and c.dt == 0.01
    # the current has its own stream: the measurement-noise Generator is untouched
    assert setup.hook.noise.rng.bit_generator.state == still.hook.noise.rng.bit_generator.state
    a, b = run_scenario(s, fast=False).record, run_scenario(scenario(""), fast=False).record
    assert a.current is not None and b.current is None
    assert not a.current[:100].any() and a.current[100:].any()  # on from t = 1 s
    np.testing.assert_array_equal(run_scenario(s, fast=False).record.current, a.current)


def test_csv_and_recording_carry_the_current_only_when_there_is_one(tmp_path):
    s = load_scenario(SCENARIOS / "paper_circle_current.yaml")
    res = run_scenario(parse_scenario_text(s.text.replace("duration: 150.0", "duration: 12.0"),
                                           base_dir=SCENARIOS))
    rec = res.record
    assert csv_columns(3, 4) == csv_columns(3, 4, current=False)  # still water: as before
    cols = csv_columns(3, 4, current=True)
    assert cols[-5:] == ["cur_N", "cur_E", "u_r", "v_r", "r_r"]
    assert csv_columns(6, 8, current=True)[-9:] == [
        "cur_N", "cur_E", "cur_D", "u_r", "v_r", "w_r", "p_r", "q_r", "r_r"]
    data = read_csv(write_csv(rec, tmp_path / "run.csv"))
    assert list(data) == cols
    v = 0.15 / math.sqrt(2.0)
    np.testing.assert_allclose(data["cur_N"][rec.t >= 10.0], v, rtol=1e-15)
    assert not data["cur_E"][rec.t < 10.0].any()
    psi = rec.eta[:, 2]
    u_r = rec.nu[:, 0] - (np.cos(psi) * rec.current[:, 0] + np.sin(psi) * rec.current[:, 1])
    np.testing.assert_allclose(data["u_r"], u_r, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(data["r_r"], rec.nu[:, 2])
    back = record_from_recording(write_recording(rec, tmp_path / "run.rrd",
                                                 scenario_text=s.text))
    np.testing.assert_array_equal(back.current, rec.current)
    np.testing.assert_array_equal(back.eta, rec.eta)
    still = run_scenario(scenario("")).record
    assert list(read_csv(write_csv(still, tmp_path / "still.csv"))) == csv_columns(3, 4)
    assert record_from_recording(write_recording(still, tmp_path / "still.rrd")).current is None


def test_a_gauss_markov_current_on_another_grid_is_refused():
    veh = load_vehicle(PAPER_MODEL, "planar")
    with pytest.raises(SimulationError, match="dt = 0.02 s"):
        Simulator(veh, current=gm(0.02))
