"""The BlueROV2 Heavy model (``models/bluerov2_heavy.xml``, docs/equations.md §8).

- The parameters read from the compiled model equal the table of docs/equations.md §8
  (von Benzon et al. 2022), typed here a second time.
- The 6×8 allocation matrix equals the closed form derived below from the thruster geometry,
  and MuJoCo's own actuator moments.
- Open loop in MuJoCo against the independent scipy ODE (``free_vehicle_ode.py``, the same
  oracle as the paper vehicle's 6-DOF test), and the analytic sinking speed of this slightly
  heavy vehicle.
- The IDA-PBC 6-DOF controller with the gains of ``scenarios/bluerov2_helix.yaml`` tracks a
  helix within the T200 limits; fast path and clean numpy path agree.
- The planar variant: surge, sway, yaw with the four horizontal thrusters.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS, SCENARIOS
from helpers.fastpath import SAME_RTOL, assert_same
from helpers.free_vehicle_ode import attitude_error, position_error, solve_free_vehicle

from marine_pbc.actuation.allocation import Allocator
from marine_pbc.control.closed_loop import ClosedLoop
from marine_pbc.control.ida_pbc import Gains, IdaPbcController
from marine_pbc.guidance.references import Circle, Helix
from marine_pbc.navigation.noise import MeasurementNoise
from marine_pbc.physics.disturbances import BodySine, BodyStep, DisturbanceSum, NedConstant
from marine_pbc.scenario import load_scenario
from marine_pbc.sim import OpenLoop, Simulator, load_vehicle
from marine_pbc.sim.native import _native
from marine_pbc.sim.native.fast import FastSimulator, make_simulator

MODEL = MODELS / "bluerov2_heavy.xml"
SCENARIO = SCENARIOS / "bluerov2_helix.yaml"

# ------------------------------------------------- the table of docs/equations.md §8
MASS = 13.5
"""Dry mass m [kg]."""
INERTIA = np.diag([0.26, 0.23, 0.37])
"""I about the CG [kg m²]."""
VOLUME, RHO, G = 0.0134, 1000.0, 9.81
"""Displaced volume [m³], fresh water [kg/m³], the model's gravity [m/s²]."""
R_B = np.array([0.0, 0.0, -0.01])
"""Centre of buoyancy: 10 mm above the CG (z down) [m]."""
ADDED_MASS = np.array([6.36, 7.12, 18.68, 0.189, 0.135, 0.222])
"""X_u̇, Y_v̇, Z_ẇ [kg], K_ṗ, M_q̇, N_ṙ [kg m²] (positive magnitudes)."""
D_LINEAR = np.array([13.7, 0.0, 33.0, 0.0, 0.8, 0.0])
D_QUADRATIC = np.array([141.0, 217.0, 190.0, 1.19, 0.47, 1.5])
"""D(ν) = diag(D_LINEAR + D_QUADRATIC |ν|)."""
T200_FULL = 30.4
"""T200 thrust at full command, F(±1) of the article's fit [N]."""
T200_FIT = (-140.3, 389.9, -404.1, 176.0, 8.9)
"""Coefficients of V⁹, V⁷, V⁵, V³, V in F(V) (von Benzon et al. 2022; docs/equations.md §8)."""

HORIZONTAL = [((0.156, 0.111), (1, -1)), ((0.156, -0.111), (1, 1)),
              ((-0.156, 0.111), (-1, -1)), ((-0.156, -0.111), (-1, 1))]
"""T1..T4: (x, y) [m] and the direction (d_x, d_y)/√2 in the horizontal plane."""
Z_HORIZONTAL = 0.085
"""Height of T1..T4 (below the CG: z down) [m]."""
VERTICAL = [(0.12, 0.218), (0.12, -0.218), (-0.12, 0.218), (-0.12, -0.218)]
"""T5..T8 at (x, y, 0) [m], thrust along −z (up)."""

MATRIX_TOL = 1e-12
"""Matrices read from the model are the typed numbers up to rounding (site quaternions
from Euler angles, the compiler's inertia)."""


def closed_form_allocation() -> np.ndarray:
    """τ = B6 u from the geometry: column i = [f_i; r_i × f_i] with f_i the unit thrust.

    Horizontal thruster at r = (x, y, z_h), f = (c, s, 0):  r × f = (−z_h s, z_h c, x s − y c).
    Vertical thruster at r = (x, y, 0), f = (0, 0, −1):     r × f = (−y, x, 0).
    """
    cols = []
    for (x, y), (dx, dy) in HORIZONTAL:
        c, s = dx / np.sqrt(2), dy / np.sqrt(2)
        cols.append([c, s, 0.0, -Z_HORIZONTAL * s, Z_HORIZONTAL * c, x * s - y * c])
    for x, y in VERTICAL:
        cols.append([0.0, 0.0, -1.0, -y, x, 0.0])
    return np.array(cols).T


# ----------------------------------------------------------------------------- parameters
def test_parameters_equal_the_design_table():
    veh = load_vehicle(MODEL, "free")
    p = veh.params
    assert veh.n == 6 and veh.m == 8 and veh.model.nv == 6
    M_RB = np.zeros((6, 6))
    M_RB[:3, :3] = MASS * np.eye(3)
    M_RB[3:, 3:] = INERTIA
    np.testing.assert_allclose(p.M_RB, M_RB, rtol=0, atol=MATRIX_TOL)
    np.testing.assert_allclose(p.M_A, np.diag(ADDED_MASS), rtol=0, atol=MATRIX_TOL)
    np.testing.assert_allclose(p.D_lin, np.diag(D_LINEAR), rtol=0, atol=MATRIX_TOL)
    nu = np.array([0.4, -0.3, 0.2, -0.5, 0.6, -0.7])  # every sign, every axis
    np.testing.assert_allclose(p.D(nu), np.diag(D_LINEAR + D_QUADRATIC * np.abs(nu)),
                               rtol=0, atol=MATRIX_TOL)
    np.testing.assert_array_equal(p.r_g, np.zeros(3))
    np.testing.assert_array_equal(p.r_b, R_B)
    W, B = MASS * G, RHO * G * VOLUME
    assert p.W == pytest.approx(W, rel=1e-15) and W == pytest.approx(132.435)
    assert p.B == pytest.approx(B, rel=1e-15) and B == pytest.approx(131.454)
    assert 0 < p.W - p.B < 0.01 * p.W  # slightly heavy: B just below W
    # the T200 limits: the model's ctrlrange is the fit at full command, F(±1) = ±30.4 N
    assert sum(T200_FIT) == pytest.approx(T200_FULL, abs=1e-12)
    np.testing.assert_array_equal(veh.model.actuator_ctrlrange[veh.thruster_ids],
                                  [[-T200_FULL, T200_FULL]] * 8)


def test_allocation_matrix_equals_closed_form():
    veh = load_vehicle(MODEL, "free")
    B6 = closed_form_allocation()
    np.testing.assert_allclose(veh.B6, B6, rtol=0, atol=MATRIX_TOL)
    assert np.linalg.matrix_rank(veh.B6) == 6
    # directions and moment arms as docs/equations.md §8 states them
    for i, ((x, y), (dx, dy)) in enumerate(HORIZONTAL):
        np.testing.assert_allclose(veh.thruster_positions[i], [x, y, Z_HORIZONTAL], atol=0)
        np.testing.assert_allclose(veh.thruster_directions[i], np.array([dx, dy, 0]) / np.sqrt(2),
                                   rtol=0, atol=MATRIX_TOL)
    for i, (x, y) in enumerate(VERTICAL, start=4):
        np.testing.assert_allclose(veh.thruster_positions[i], [x, y, 0.0], atol=0)
        np.testing.assert_allclose(veh.thruster_directions[i], [0, 0, -1], rtol=0, atol=MATRIX_TOL)
    # every horizontal thrust line passes 0.1888 m from the CG: equal yaw arms
    np.testing.assert_allclose(np.abs(veh.B6[5, :4]), (0.156 + 0.111) / np.sqrt(2), rtol=1e-12)
    # equal commands: all four horizontal cancel out, all four vertical give pure heave (up)
    np.testing.assert_allclose(veh.B6 @ np.r_[np.ones(4), np.zeros(4)], np.zeros(6), atol=1e-12)
    np.testing.assert_allclose(veh.B6 @ np.r_[np.zeros(4), np.ones(4)], [0, 0, -4, 0, 0, 0],
                               atol=1e-12)


def test_allocation_matrix_agrees_with_mujoco_actuator_moments():
    """At an arbitrary pose MuJoCo's generalized actuator moments equal Eᵀ B6."""
    import mujoco

    veh = load_vehicle(MODEL, "free")
    m = veh.model
    d = mujoco.MjData(m)
    d.qpos[:3] = [1.0, -2.0, 0.5]
    q = np.array([0.8, -0.3, 0.2, 0.4])
    d.qpos[3:7] = q / np.linalg.norm(q)
    mujoco.mj_forward(m, d)
    moment = np.zeros((m.nu, m.nv))
    mujoco.mju_sparse2dense(
        moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind
    )
    np.testing.assert_allclose(moment[veh.thruster_ids].T, veh.joints.E(d.qpos).T @ veh.B6,
                               atol=MATRIX_TOL)


# ----------------------------------------------------------------------------- open loop
OPEN_LOOP_DURATION = 60.0
OPEN_LOOP_POSITION_TOL = 1e-6
"""Issue requirement: MuJoCo RK4 at dt = 0.01 within 1e-6 m of the independent ODE over
60 s (RK4's global error is O(dt⁴); measured 2.5e-9 m)."""
OPEN_LOOP_ATTITUDE_TOL = 1e-6
"""Rotation angle between the two attitudes [rad], the same bound (measured 2e-8 rad, the
resolution of arccos((tr R − 1)/2) near 0 in double precision)."""


OPEN_LOOP_WRENCH_TO_THRUST = np.linalg.pinv(closed_form_allocation())
"""Thrust for a wanted body wrench (minimum norm), to excite each axis by a chosen amount."""


def open_loop_thrust(t: float) -> np.ndarray:
    """Eight smooth thruster forces [N] (|u| < 10 N) giving the body wrench below: surge,
    sway and heave forces of a few N, and moments of ≈ 0.2 N m against the restoring moment
    W·BG ≈ 1.3 N m/rad, so that the vehicle swims ~2 m and rolls and pitches by ~0.1 rad."""
    wrench = np.array([
        6 * np.sin(0.1 * t) + 2,
        4 * np.cos(0.13 * t),
        3 * np.sin(0.07 * t + 1),
        0.2 * np.sin(0.5 * t),
        0.15 * np.cos(0.4 * t + 0.5),
        0.3 * np.sin(0.05 * t) + 0.1,
    ])
    return OPEN_LOOP_WRENCH_TO_THRUST @ wrench


def test_open_loop_6dof_matches_the_independent_ode():
    veh = load_vehicle(MODEL, "free")  # the model's ±30.4 N: the thrust stays inside
    sim = Simulator(veh, OpenLoop(open_loop_thrust))
    eta0 = np.array([0.0, 0.0, 2.0, 0.2, -0.15, 0.5])
    nu0 = np.array([0.3, -0.2, 0.1, 0.2, -0.1, 0.3])
    sim.reset(eta0, nu0)
    rec = sim.run(OPEN_LOOP_DURATION)
    assert not rec.saturated.any()
    sol = solve_free_vehicle(veh, veh.params, open_loop_thrust, eta0, nu0, rec.t)
    assert np.ptp(rec.eta[:, 0]) > 1.0 and np.ptp(rec.eta[:, 2]) > 0.5  # it moved
    assert np.ptp(rec.eta[:, 3]) > 0.1 and np.ptp(rec.eta[:, 4]) > 0.1  # rolled and pitched
    assert position_error(sol, rec.eta) <= OPEN_LOOP_POSITION_TOL
    assert attitude_error(sol, rec.eta) <= OPEN_LOOP_ATTITUDE_TOL


SINK_TOL = 1e-9
"""Terminal sinking speed against the root of the damping law [m/s]; after 15 s the
transient (time constant M₃₃ / (33 + 2·190 w) ≈ 0.75 s) has decayed to e^(−20) of the
0.026 m/s (measured error 1e-15 m/s after 30 s)."""


def test_unpowered_vehicle_sinks_at_the_terminal_speed_of_w_minus_b():
    """W − B = 0.981 N pulls the level vehicle down: (33 + 190 w) w = W − B."""
    veh = load_vehicle(MODEL, "free")
    sim = Simulator(veh)
    sim.reset(np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), np.zeros(6))
    rec = sim.run(15.0)
    net = veh.params.W - veh.params.B
    lin, quad = D_LINEAR[2], D_QUADRATIC[2]
    w = (-lin + np.sqrt(lin**2 + 4 * quad * net)) / (2 * quad)
    assert rec.nu[-1, 2] == pytest.approx(w, abs=SINK_TOL)
    assert w == pytest.approx(0.0259, abs=1e-4)
    assert np.max(np.abs(rec.nu[:, [0, 1, 3, 4, 5]])) < SINK_TOL  # it stays level


# ----------------------------------------------------------------------------- closed loop
HELIX = Helix(radius=2.0, period=40.0, depth_rate=0.05, center=(0.0, 0.0, 1.0))
"""The scenario's helix: 2 m radius, 40 s a turn (0.31 m/s), diving 5 cm/s."""
D_BAR = np.array([4.0, -3.0, 2.0, 0.3, -0.3, 0.5])
"""Constant body-frame disturbance from t = 5 s [N ×3, N m ×3] (the scenario's step)."""
D_START = 5.0
OFFSET = np.array([0.3, -0.2, 0.2, 0.1, -0.1, 0.2])
"""Initial pose offset from the helix [m ×3, rad ×3]; the vehicle starts at rest."""
CLOSED_LOOP_DURATION = 60.0
"""Issue requirement for the fast-vs-clean comparison [s]; also the tracking run."""

FINAL_POSITION_TOL = 1e-9
"""‖(x̃, ỹ, z̃)‖ at 60 s [m].  The gains put every axis's poles at real parts ≤ −0.97 1/s,
so 55 s after the step the error is e^(−48) ≈ 1e-21 of its size: what remains is RK4's
error on the turning reference, a floor reached at ≈ 30 s (measured 1.05e-11 m from 30 s
on, the same in the planar run on the circle)."""
FINAL_ATTITUDE_TOL = 1e-9
"""max |(φ̃, θ̃, ψ̃)| at 60 s [rad] (measured 1.3e-16 rad)."""
ALPHA_TOL = 1e-8
"""max |ζ − α(d̄)| at 60 s: ζ converges with the error down to the same floor
(measured 2.1e-10)."""
MIN_RATE = 0.8
"""Least-squares slope of log ‖η̃‖ on [5, 25] s must be ≤ −MIN_RATE [1/s]; the design's
slowest pole is at −0.97 (sway, with the true masses, see the scenario): measured −0.954."""
HD_MONOTONE_RTOL = 1e-9
"""The largest one-step increase of H_d relative to H_d(0), where the disturbance is
constant (Property 2; the same requirement as the paper vehicle's)."""
TRANSIENT_POSITION_BOUND = 0.45
"""Bound on ‖(x̃, ỹ, z̃)‖ over the run [m]: the start is 0.412 m and the vehicle at rest lags
the moving helix briefly (measured max 0.421 m at t = 0.14 s)."""


@pytest.fixture(scope="module")
def gains() -> Gains:
    """The gains of ``scenarios/bluerov2_helix.yaml``: the ones tested are the ones shipped."""
    return load_scenario(SCENARIO).controller.gains()


def helix_case(gains: Gains, *, noise: bool = False, varying: bool = False):
    """BlueROV2 on free joints with the model's T200 limits, ζ integrated by MuJoCo."""
    veh = load_vehicle(MODEL, "free", n_integrators=6)
    ctrl = IdaPbcController(veh.plant, gains)
    terms = [BodyStep(tuple(D_BAR), start=D_START)]
    if varying:  # time- and attitude-varying terms for the fast-vs-clean comparison
        terms += [BodySine((1.0, 1.0, 1.0, 0.1, 0.1, 0.1), omega=0.7, start=2.0, end=9.0),
                  NedConstant((-2.0, 1.0, 0.5), start=8.0, torque=(0.1, -0.1, 0.05))]
    nz = None
    if noise:
        nz = MeasurementNoise(0.01, np.deg2rad(0.5), 0.01, np.deg2rad(0.5),
                              np.random.default_rng(9), 6)
    limits = np.array(veh.model.actuator_ctrlrange[veh.thruster_ids])
    hook = ClosedLoop(ctrl, HELIX, Allocator(veh.B, limits=limits),
                      dt=float(veh.model.opt.timestep), noise=nz,
                      d_bar=lambda t: D_BAR * (t >= D_START))
    return veh, hook, DisturbanceSum(terms), HELIX.evaluate(0.0)[0] + OFFSET


def run_case(cls, duration, gains, **kw):
    veh, hook, dist, eta0 = helix_case(gains, **kw)
    sim = cls(veh, hook, dist)
    sim.reset(eta0, np.zeros(6))
    return sim, sim.run(duration)


@pytest.fixture(scope="module")
def helix_runs(gains):
    """(clean simulator, record), (fast simulator, record) of the 60 s helix run."""
    clean = run_case(Simulator, CLOSED_LOOP_DURATION, gains)
    if _native.compiler() is None:
        return clean, None
    return clean, run_case(FastSimulator, CLOSED_LOOP_DURATION, gains)


def test_ida_pbc_tracks_the_helix_within_the_thruster_limits(helix_runs, gains):
    (sim, rec), _ = helix_runs
    assert rec.n == 6 and rec.m == 8
    assert not rec.saturated.any()  # the T200 limits never bind: τ applied = τc
    assert np.max(np.abs(rec.thrust)) < T200_FULL
    pos = np.linalg.norm(rec.error[:, :3], axis=1)
    assert pos[0] == pytest.approx(np.linalg.norm(OFFSET[:3]))
    assert np.max(pos) < TRANSIENT_POSITION_BOUND
    assert pos[-1] < FINAL_POSITION_TOL
    assert np.max(np.abs(rec.error[-1, 3:])) < FINAL_ATTITUDE_TOL
    alpha = sim.hook.controller.alpha(D_BAR)
    assert np.max(np.abs(sim.z - alpha)) < ALPHA_TOL
    err = np.linalg.norm(rec.error, axis=1)
    window = (rec.t >= 5.0) & (rec.t < 25.0)
    slope = np.polyfit(rec.t[window], np.log(err[window]), 1)[0]
    assert slope < -MIN_RATE
    for lo, hi in ((0.0, D_START), (D_START, CLOSED_LOOP_DURATION + 1)):
        Hd = rec.Hd[(rec.t >= lo) & (rec.t < hi)]
        assert np.max(np.diff(Hd)) <= HD_MONOTONE_RTOL * rec.Hd[0]


fast_only = pytest.mark.skipif(_native.compiler() is None, reason="no C compiler: no fast path")


@fast_only
def test_fast_path_equals_clean_on_the_helix(helix_runs):
    (clean_sim, clean), (fast_sim, fast) = helix_runs
    assert_same(clean, fast)
    np.testing.assert_allclose(fast_sim.z, clean_sim.z, rtol=SAME_RTOL)


VARYING_DURATION = 10.0
"""The noisy, time-varying-disturbance comparison [s]: every term is switched on inside it
(the sine from 2 s, the NED force from 8 s); short, as the clean 6-DOF path is slow."""


@fast_only
def test_fast_path_equals_clean_with_noise_and_varying_disturbances(gains):
    veh, hook, dist, eta0 = helix_case(gains, noise=True, varying=True)
    fast_sim, reason = make_simulator(veh, hook, dist)
    assert reason is None  # the native path supports this vehicle, no fallback
    fast_sim.reset(eta0, np.zeros(6))
    fast = fast_sim.run(VARYING_DURATION)
    _, clean = run_case(Simulator, VARYING_DURATION, gains, noise=True, varying=True)
    assert np.abs(clean.tau_d[:, 3]).max() > 0.1  # the sine and the NED torque act
    assert_same(clean, fast)


# ----------------------------------------------------------------------------- planar
PLANAR_DURATION = 40.0
PLANAR_FINAL_TOL = 1e-6
"""‖(x̃, ỹ)‖ [m] and |ψ̃| [rad] at 40 s (poles ≤ −0.97 1/s: e^(−38) of the 0.36 m start;
what remains is RK4's error on the circle: measured 1.05e-11 m and 1.7e-14 rad)."""


def planar_gains(gains: Gains) -> Gains:
    """The surge, sway and yaw entries of the scenario's (diagonal) 6-DOF gains."""
    idx = [0, 1, 5]
    return Gains.from_diagonals(**{k: np.diag(getattr(gains, k))[idx]
                                   for k in ("S11", "S22", "S33", "K_I", "K_d")})


def test_planar_variant_uses_the_horizontal_thrusters_only(gains):
    veh = load_vehicle(MODEL, "planar", n_integrators=3)
    assert veh.n == 3 and veh.m == 8 and veh.model.nv == 3
    np.testing.assert_allclose(veh.plant.M, np.diag([MASS + 6.36, MASS + 7.12, 0.37 + 0.222]),
                               rtol=0, atol=MATRIX_TOL)
    np.testing.assert_allclose(veh.B, closed_form_allocation()[[0, 1, 5]], atol=MATRIX_TOL)
    assert np.max(np.abs(veh.B[:, 4:])) <= MATRIX_TOL  # T5..T8 do nothing in the plane
    assert np.linalg.matrix_rank(veh.B) == 3
    ref = Circle(radius=2.0, period=40.0)
    limits = np.array(veh.model.actuator_ctrlrange[veh.thruster_ids])
    hook = ClosedLoop(IdaPbcController(veh.plant, planar_gains(gains)), ref,
                      Allocator(veh.B, limits=limits), dt=0.01,
                      d_bar=lambda t: np.array([4.0, -3.0, 0.5]))
    sim, _ = make_simulator(veh, hook, BodyStep((4.0, -3.0, 0.5)))
    sim.reset(ref.evaluate(0.0)[0] + np.array([0.3, -0.2, 0.2]), np.zeros(3))
    rec = sim.run(PLANAR_DURATION)
    # minimum norm: the verticals idle (up to the rounding of their ~1e-17 planar columns)
    assert np.max(np.abs(rec.thrust[:, 4:])) <= MATRIX_TOL * np.max(np.abs(rec.thrust))
    assert not rec.saturated.any()
    assert np.linalg.norm(rec.error[-1, :2]) < PLANAR_FINAL_TOL
    assert abs(rec.error[-1, 2]) < PLANAR_FINAL_TOL

