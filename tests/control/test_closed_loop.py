"""The IDA-PBC tracking loop closed in MuJoCo: Properties 2 and 3, the paper's scenarios,
6 DOF, the sampled controller and measurement noise.

Continuous mode integrates ζ as MuJoCo activations with the vehicle (RK4, dt = 0.01 s), so
these runs are the paper's continuous-time closed loop (41); thrusters are ideal and the
allocation is the pseudo-inverse, so the applied force is τc exactly.  The simulations are
defined in ``closed_loop_cases.py``; every number quoted as "measured" below comes from
them (mujoco 4.0.1, numpy 2.4).

Each simulation runs once per module (the ``runs`` fixture), on the native fast path when
the machine has a C compiler (``closed_loop_cases.simulate``; the fast path is checked
against the clean numpy path in ``test_fastpath.py``, and ``MARINE_PBC_FAST=0`` runs these
checks on the clean path): ≈ 0.5 s a 150 s case instead of ≈ 11 s.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import closed_loop_cases as cases

from marine_pbc.actuation.allocation import Allocator
from marine_pbc.control.closed_loop import ClosedLoop
from marine_pbc.control.ida_pbc import Gains, IdaPbcController
from marine_pbc.guidance.references import Circle
from marine_pbc.sim import Simulator, load_vehicle

# ----------------------------------------------------------------------------- tolerances
# Property 2: circle, constant body disturbance D_BAR from t = 0, 150 s.
P2_POSITION_TOL = 1e-5
"""Issue requirement: ‖(x̃, ỹ)‖ at t = 150 s [m] (measured 6.8e-8 m)."""
P2_HEADING_TOL = 1e-5
"""|ψ̃| at t = 150 s [rad]; the error decays on every axis (measured 6.0e-8 rad)."""
ALPHA_TOL = 1e-4
"""Issue requirement: max |ζ − α| at t = 150 s (measured 7.4e-7)."""
HD_MONOTONE_RTOL = 1e-9
"""Issue requirement: the largest one-step increase of H_d, relative to H_d(0), wherever the
disturbance is constant.  Measured: H_d decreases at every step of every such run (largest
increment −6.3e-14 in Property 2, −3.3e-8 in 6 DOF, −5.1e-10 in scenario 2 before 70 s)."""
P2_HD_FINAL_RATIO = 1e-10
"""H_d(150 s) ≪ H_d(0): at least ten orders of magnitude (measured 5.1e-15)."""
P2_HD_DECAY_10S = 0.15
"""Exponential decay: H_d(t + 10 s) / H_d(t) for every t (measured at most 0.113, a steady
rate of 0.22 1/s over the whole run, with no numerical floor down to H_d ≈ 3e-11)."""

# Property 3: the same circle with disturbance (54), starting off the reference.
P3_HD_DECAY_5S = 0.35
"""Before the disturbance starts at t = 20 s the loop is disturbance-free (α = 0), so H_d
must decay exponentially: H_d(t + 5 s) / H_d(t) on [0, 20) (measured 0.288–0.299; a
log-linear fit gives −0.243 1/s)."""
P3_ERROR_DROP = 0.05
"""‖η̃(20⁻)‖ / ‖η̃(0)‖ (measured 0.026: 0.269 → 0.0069)."""
P3_MAX_POSITION_ERROR = 0.5
"""Bound on ‖(x̃, ỹ)‖ over the whole run [m] (measured 0.333 m at t = 24.0 s, just after the
200 N step).  Property 3 promises boundedness, not a number: the bound leaves 50 % margin."""
P3_MAX_HEADING_ERROR = 0.3
"""Bound on |ψ̃| over the run [rad] (measured 0.150 rad)."""
P3_MAX_SPEED = 0.6
"""Bound on the horizontal speed √(u² + v²) [m/s] (measured 0.411; the reference moves at
0.293 m/s)."""
P3_MAX_YAW_RATE = 0.3
"""Bound on |r| [rad/s] (measured 0.116; the reference turns at 0.084 rad/s)."""
P3_ZETA_FACTOR = 1.5
"""‖ζ‖ ≤ P3_ZETA_FACTOR · ‖α(d̄)‖ over the run: ζ moves from 0 to α and the sinusoid only
oscillates it about α (measured max ‖ζ‖ / ‖α‖ = 1.03)."""
P3_EQ52_STEP_RTOL = 1e-4
"""(52) integrated over one step by the trapezoid rule against the logged H_d increment,
relative to the largest predicted increment: the trapezoid error is O(dt³) per step,
≈ dt²/12 ≈ 1e-5 relative here (measured 1.0e-6)."""
P3_RECOVERY_TIME = 125.0
"""Issue requirement: the sinusoid of (54) ends at t = 120 s; the error must be back below
P3_RECOVERY_TOL within 5 s (measured: last above 5 cm at t = 121.34 s)."""
P3_RECOVERY_TOL = 0.05
"""Issue requirement [m] (measured max 8.5 mm for t ≥ 125 s)."""

# Scenario 2: sinusoid from (1 m, 0.5 m, π/2) at rest, NED force from 70 s.
S2_FORCE_START = 70.0
S2_CONVERGED_FROM = 20.0
"""Start of the window [S2_CONVERGED_FROM, 70) s in which the error must be below
S2_TRACKING_TOL.  The start error is 1.12 m and 0.67 rad; measured, the error is below 5 cm
for good from t = 9.86 s (below 1 cm from 15.4 s), so 20 s leaves a factor 2 in time."""
S2_TRACKING_TOL = 0.05
"""Issue requirement [m] (measured max 3.2 mm on [20, 70) s, 7.4e-6 m at t = 70 s)."""
S2_AFTER_FORCE_POSITION_BOUND = 0.06
"""Bound on ‖(x̃, ỹ)‖ for t ≥ 70 s [m].  A force constant in NED is a time-varying body-frame
force as ψ swings ±51° along the sinusoid, so the integral action rejects it only
approximately (measured max 3.99 cm at t = 88.2 s; later a periodic error, 3.4 cm at
t = 120 s and 150 s, mean 2.1 cm over [120, 150] s)."""
S2_AFTER_FORCE_HEADING_BOUND = 0.05
"""Bound on |ψ̃| for t ≥ 70 s [rad] (measured 0.023 rad)."""

# 6 DOF: helix, restoring forces, constant 6-DOF body disturbance.
SIX_DOF_POSITION_TOL = 1e-4
"""‖(x̃, ỹ, z̃)‖ at the end, 80 s [m] (measured 1.8e-5 m)."""
SIX_DOF_ATTITUDE_TOL = 1e-4
"""max |(φ̃, θ̃, ψ̃)| at the end [rad] (measured 3.2e-6 rad)."""
SIX_DOF_DECAY_10S = 0.5
"""Exponential convergence: with s(t) = max over τ ≥ t of ‖η̃(τ)‖ (the error's decreasing
envelope), s(t + 10 s) / s(t) for every t (measured at most 0.359)."""
SIX_DOF_MIN_RATE = 0.08
"""Least-squares slope of log ‖η̃‖ on [10, 80] s must be ≤ −SIX_DOF_MIN_RATE [1/s]
(measured −0.110 1/s)."""
SIX_DOF_ALPHA_TOL = 5e-3
"""max |ζ − α| at the end: ζ converges at the error's rate (measured 4.6e-4)."""
SIX_DOF_MAX_PITCH = 0.5
"""|θ| stays far from the Euler singularity (measured 0.112 rad; the start offset in roll
is 0.15 rad)."""

# Sampled mode (100 Hz, zero-order hold, ζ by forward Euler).
SAMPLED_POSITION_TOL = 0.01
"""Issue requirement: a 100 Hz sampled controller stays within 1 cm of the continuous loop
[m] (measured 1.44 mm at t = 1.45 s, for both physics steps)."""
SAMPLED_FINAL_TOL = 1e-5
"""Property 2's final-error requirement also holds for the sampled loop [m] (measured
6.8e-8 m)."""
ZOH_PHYSICS_STEP_TOL = 1e-6
"""With the command held over the sample, the same 100 Hz controller on a 5× finer physics
step must give the same trajectory up to RK4's O(dt⁴) error of the held-input motion [m]
(measured 2.8e-9 m)."""

# Measurement noise (sampled 100 Hz, 20 s, σ = NOISE_SIGMAS).
NOISE_MIN_EFFECT = 1e-6
"""Two seeds must give trajectories differing by more than this [m] (measured 1.36 mm)."""
NOISE_MAX_EFFECT = 0.01
"""1 cm / 0.3° / 5 mm/s measurement noise moves the vehicle by less than this from the
noise-free sampled run [m] (measured 1.5 mm)."""


# ----------------------------------------------------------------------------- fixtures
class _Runs:
    """Results of the cases, each computed in-process when first needed, once per module."""

    def __init__(self) -> None:
        self._results: dict[str, object] = {}

    def __getitem__(self, name: str):
        if name not in self._results:
            self._results[name] = cases.CASES[name]()
        return self._results[name]


@pytest.fixture(scope="module")
def runs() -> _Runs:
    return _Runs()


@pytest.fixture(scope="module")
def property2(runs) -> cases.Run:
    return runs["property2"]


@pytest.fixture(scope="module")
def property3(runs) -> cases.Run:
    return runs["property3"]


@pytest.fixture(scope="module")
def scenario2(runs) -> cases.Run:
    return runs["scenario2"]


@pytest.fixture(scope="module")
def six_dof(runs) -> cases.Run:
    return runs["six_dof"]


@pytest.fixture(scope="module")
def sampled_100hz(runs) -> cases.Run:
    return runs["sampled_100hz"]


@pytest.fixture(scope="module")
def sampled_zoh(runs) -> cases.Run:
    return runs["sampled_zoh"]


@pytest.fixture(scope="module")
def noise(runs) -> dict[str, cases.Run]:
    return runs["noise"]


# ----------------------------------------------------------------------------- helpers
def position_error(record, k: int = 2) -> np.ndarray:
    """‖η̃[:k]‖ per row: the horizontal (k = 2) or 3-D (k = 3) position error [m]."""
    return np.linalg.norm(record.error[:, :k], axis=1)


def rows(record, start: float = -np.inf, end: float = np.inf) -> np.ndarray:
    """Boolean mask of the rows with start ≤ t < end."""
    return (record.t >= start) & (record.t < end)


def max_increment(Hd: np.ndarray) -> float:
    return float(np.max(np.diff(Hd)))


def lag(record, seconds: float) -> int:
    """Number of rows spanning ``seconds``."""
    return int(round(seconds / (record.t[1] - record.t[0])))


# ----------------------------------------------------------------------------- Property 2
def test_property2_tracking_error_vanishes(property2):
    rec = property2.record
    assert rec.t[-1] == pytest.approx(cases.DURATION)
    assert position_error(rec)[-1] < P2_POSITION_TOL
    assert abs(rec.error[-1, 2]) < P2_HEADING_TOL


def test_property2_integrator_converges_to_alpha(property2):
    g = Gains.paper()
    # α = K_I⁻¹ (S22 + S33ᵀ)⁻¹ d̄ (49), solved here independently of the controller.
    alpha = np.linalg.solve((g.S22 + g.S33.T) @ g.K_I, cases.D_BAR)
    np.testing.assert_allclose(property2.alpha, alpha, rtol=1e-12)
    assert np.max(np.abs(property2.record.zeta[-1] - alpha)) < ALPHA_TOL


def test_property2_Hd_never_increases_and_decays_exponentially(property2):
    Hd = property2.record.Hd
    assert max_increment(Hd) <= HD_MONOTONE_RTOL * Hd[0]
    assert Hd[-1] < P2_HD_FINAL_RATIO * Hd[0]
    k = lag(property2.record, 10.0)
    assert np.max(Hd[k:] / Hd[:-k]) < P2_HD_DECAY_10S


# ----------------------------------------------------------------------------- Property 3
def test_property3_converges_exponentially_before_the_disturbance(property3):
    rec = property3.record
    before = rows(rec, end=20.0)
    assert np.all(rec.tau_d[before] == 0.0)
    Hd = rec.Hd[before]
    assert max_increment(Hd) <= HD_MONOTONE_RTOL * Hd[0]
    k = lag(rec, 5.0)
    assert np.max(Hd[k:] / Hd[:-k]) < P3_HD_DECAY_5S
    # Vd = η̃ᵀK_dη̃ ≤ H_d, so ‖η̃‖ ≤ √(H_d / λ_min(K_d)): an exponential envelope of the error.
    lam = np.linalg.eigvalsh(Gains.paper().K_d).min()
    err = np.linalg.norm(rec.error[before], axis=1)
    assert np.all(err <= np.sqrt(Hd / lam))
    assert err[-1] < P3_ERROR_DROP * err[0]


def test_property3_states_stay_bounded(property3):
    rec = property3.record
    assert np.max(position_error(rec)) < P3_MAX_POSITION_ERROR
    assert np.max(np.abs(rec.error[:, 2])) < P3_MAX_HEADING_ERROR
    assert np.max(np.linalg.norm(rec.nu[:, :2], axis=1)) < P3_MAX_SPEED
    assert np.max(np.abs(rec.nu[:, 2])) < P3_MAX_YAW_RATE
    alpha = np.linalg.norm(property3.alpha)
    assert np.max(np.linalg.norm(rec.zeta, axis=1)) < P3_ZETA_FACTOR * alpha
    assert np.all(np.isfinite(rec.Hd))


def _eq52_terms(run: cases.Run):
    """Per row: H_d, the exact rate ∇H_dᵀ sym(F) ∇H_d + ∇_p̃H_dᵀ d(t) of (52), |∇H_d|² and
    |d(t)|², from the logged states of the Property 3 run (d(t) the sine part of (54))."""
    rec = run.record
    controller = IdaPbcController(cases.paper_vehicle().plant, Gains.paper())
    g = controller.gains
    sym = [0.5 * (S + S.T) for S in (g.S11, g.S22, g.S33)]
    sine = (rec.t >= 70.0) & (rec.t < 120.0)
    d = np.where(sine[:, None], cases.D_BAR / 2 * np.sin(0.5 * np.pi * rec.t)[:, None], 0.0)
    rate, grad_sq = np.empty(len(rec.t)), np.empty(len(rec.t))
    for k, t in enumerate(rec.t):
        eta_ref, eta_ref_dot, _ = cases.CIRCLE.evaluate(t)
        alpha = controller.alpha(cases._eq54_d_bar(t))
        p_tilde = controller.M @ rec.nu[k] - controller.p_star(
            rec.eta[k], rec.zeta[k], eta_ref, eta_ref_dot, alpha)
        grads = (2 * g.K_d @ rec.error[k], controller.M_inv @ p_tilde,
                 g.K_I @ (rec.zeta[k] - alpha))
        rate[k] = sum(x @ S @ x for x, S in zip(grads, sym, strict=True)) + grads[1] @ d[k]
        grad_sq[k] = sum(x @ x for x in grads)
    return controller, rec.Hd, rate, grad_sq, np.sum(d * d, axis=1)


def test_property3_eq52_holds_along_the_run(property3):
    """The logged H_d changes at the rate (52) predicts (trapezoid over each step), that rate
    obeys the gradient bound −(λ/2)|∇H_d|² + |d|²/(2λ), and H_d stays below the comparison
    bound of Property 3 (marine_pbc.control.stability) on [0, 20) and from t = 20 s on."""
    from marine_pbc.control.stability import dissipation_constants

    rec = property3.record
    controller, Hd, rate, grad_sq, d_sq = _eq52_terms(property3)
    dt = rec.t[1] - rec.t[0]
    steps = (rec.t[:-1] >= 20.0) | (rec.t[1:] < 20.0)  # α jumps at 20 s: skip that step
    predicted = 0.5 * dt * (rate[:-1] + rate[1:])
    change = np.diff(Hd)
    scale = np.abs(predicted[steps]).max()
    assert np.max(np.abs(change - predicted)[steps]) <= P3_EQ52_STEP_RTOL * scale
    consts = dissipation_constants(controller.gains, controller.M)
    assert np.all(rate <= consts.rate_bound(grad_sq, d_sq) + P3_EQ52_STEP_RTOL * scale / dt)
    d_sup = np.linalg.norm(cases.D_BAR / 2)
    before = rec.t < 20.0
    assert np.all(Hd[before] <= consts.Hd_bound(rec.t[before], Hd[0], 0.0) * (1 + 1e-9))
    after = rec.t >= 20.0
    k20 = int(np.argmax(after))
    bound = consts.Hd_bound(rec.t[after] - rec.t[k20], Hd[k20], d_sup)
    assert np.all(Hd[after] <= bound)
    # The pose error the bound implies, and how conservative it is for the paper's gains.
    implied = np.sqrt(bound.max() / np.linalg.eigvalsh(controller.gains.K_d).min())
    assert np.max(position_error(rec)) < implied


def test_property3_recovers_after_the_sinusoid_ends(property3):
    rec = property3.record
    assert np.any(rec.tau_d[rows(rec, 70.0, 120.0)] != cases.D_BAR)  # the sine did act
    assert np.all(rec.tau_d[rows(rec, 120.0)] == cases.D_BAR)
    assert np.max(position_error(rec)[rows(rec, P3_RECOVERY_TIME)]) < P3_RECOVERY_TOL


# ----------------------------------------------------------------------------- scenario 2
def test_scenario2_converges_before_the_force(scenario2):
    rec = scenario2.record
    np.testing.assert_array_equal(rec.eta[0], cases.SCENARIO2_START)
    before = rows(rec, end=S2_FORCE_START)
    assert np.all(rec.tau_d[before] == 0.0)
    # Disturbance-free until 70 s: Property 2 from a far start (1.1 m, 0.67 rad off).
    assert max_increment(rec.Hd[before]) <= HD_MONOTONE_RTOL * rec.Hd[0]
    window = rows(rec, S2_CONVERGED_FROM, S2_FORCE_START)
    assert np.max(position_error(rec)[window]) < S2_TRACKING_TOL


def test_scenario2_stays_bounded_under_the_ned_force(scenario2):
    rec = scenario2.record
    after = rows(rec, S2_FORCE_START)
    # The force is constant in NED: R(ψ)ᵀ [−10, −10] in the body frame.
    psi = rec.eta[after, 2]
    np.testing.assert_allclose(rec.tau_d[after, 0], -10 * (np.cos(psi) + np.sin(psi)), atol=1e-12)
    assert np.max(position_error(rec)[after]) < S2_AFTER_FORCE_POSITION_BOUND
    assert np.max(np.abs(rec.error[after, 2])) < S2_AFTER_FORCE_HEADING_BOUND


# ----------------------------------------------------------------------------- 6 DOF
def test_six_dof_helix_converges(six_dof):
    rec = six_dof.record
    assert rec.n == 6 and rec.m == 8
    assert position_error(rec, 3)[-1] < SIX_DOF_POSITION_TOL
    assert np.max(np.abs(rec.error[-1, 3:])) < SIX_DOF_ATTITUDE_TOL
    assert np.max(np.abs(rec.zeta[-1] - six_dof.alpha)) < SIX_DOF_ALPHA_TOL
    assert np.max(np.abs(rec.eta[:, 4])) < SIX_DOF_MAX_PITCH


def test_six_dof_convergence_is_exponential(six_dof):
    rec = six_dof.record
    err = np.linalg.norm(rec.error, axis=1)
    envelope = np.maximum.accumulate(err[::-1])[::-1]  # max over τ ≥ t
    k = lag(rec, 10.0)
    assert np.max(envelope[k:] / envelope[:-k]) < SIX_DOF_DECAY_10S
    tail = rows(rec, 10.0)
    slope = np.polyfit(rec.t[tail], np.log(err[tail]), 1)[0]
    assert slope < -SIX_DOF_MIN_RATE


def test_six_dof_Hd_never_increases(six_dof):
    Hd = six_dof.record.Hd
    assert max_increment(Hd) <= HD_MONOTONE_RTOL * Hd[0]


# ----------------------------------------------------------------------------- sampled
def test_sampled_100hz_stays_close_to_continuous(property2, sampled_100hz):
    cont, samp = property2.record, sampled_100hz.record
    np.testing.assert_array_equal(samp.t, cont.t)
    gap = np.linalg.norm(samp.eta[:, :2] - cont.eta[:, :2], axis=1)
    assert np.max(gap) < SAMPLED_POSITION_TOL
    assert position_error(samp)[-1] < SAMPLED_FINAL_TOL


def test_sampled_zero_order_hold_on_a_finer_physics_step(property2, sampled_100hz, sampled_zoh):
    zoh = sampled_zoh.record
    k = cases.ZOH_STEPS_PER_SAMPLE
    # The command really is held: constant over each sample's k physics steps, then updated.
    held = zoh.thrust[: (len(zoh.t) - 1) // k * k].reshape(-1, k, zoh.m)
    np.testing.assert_array_equal(held, np.broadcast_to(held[:, :1], held.shape))
    assert np.any(held[1:, 0] != held[:-1, 0])
    # Rows at the sample instants (every k-th) against the dt = 0.01 runs.
    at_samples = zoh.eta[::k]
    n = len(at_samples)
    np.testing.assert_allclose(zoh.t[::k], property2.record.t[:n], atol=1e-9)
    gap = np.linalg.norm(at_samples[:, :2] - property2.record.eta[:n, :2], axis=1)
    assert np.max(gap) < SAMPLED_POSITION_TOL
    same_rate = np.linalg.norm(at_samples[:, :2] - sampled_100hz.record.eta[:n, :2], axis=1)
    assert np.max(same_rate) < ZOH_PHYSICS_STEP_TOL


# ----------------------------------------------------------------------------- noise
def test_noise_is_reproducible_from_the_seed(noise):
    a, again, b = noise["a"].record, noise["a_again"].record, noise["b"].record
    for name in a.SERIES:
        np.testing.assert_array_equal(getattr(a, name), getattr(again, name), err_msg=name)
    assert np.max(np.abs(a.eta[:, :2] - b.eta[:, :2])) > NOISE_MIN_EFFECT
    assert np.any(a.thrust != b.thrust)


def test_noise_reaches_the_physics_only_through_the_thrust(noise, sampled_100hz):
    a, replay = noise["a"].record, noise["replay"].record
    # Open-loop replay of run a's held commands reproduces its true states bit for bit.
    np.testing.assert_array_equal(replay.thrust, a.thrust)
    np.testing.assert_array_equal(replay.eta, a.eta)
    np.testing.assert_array_equal(replay.nu, a.nu)
    # The record holds the true state: η̃ is computed from η, not from the measurement.
    np.testing.assert_array_equal(a.error, a.eta - a.eta_ref)
    clean = sampled_100hz.record
    n = len(a.t)
    gap = np.linalg.norm(a.eta[:, :2] - clean.eta[:n, :2], axis=1)
    assert NOISE_MIN_EFFECT < np.max(gap) < NOISE_MAX_EFFECT


def test_reset_restarts_the_sampled_controller_from_the_given_zeta():
    """A reset forgets the sampled controller's ζ and held command: two runs are identical."""
    vehicle = load_vehicle(cases.PAPER_MODEL, "planar", thruster_limits=None)
    reference = Circle(radius=3.5, period=75.0)
    hook = ClosedLoop(IdaPbcController(vehicle.plant, Gains.paper()), reference,
                      Allocator(vehicle.B), mode="sampled", dt=0.01, steps_per_sample=2)
    sim = Simulator(vehicle, hook)
    eta0 = reference.evaluate(0.0)[0]
    runs = []
    for _ in range(2):
        sim.reset(eta0, np.zeros(3), np.zeros(3))
        runs.append(sim.run(2.0).eta.copy())
    np.testing.assert_array_equal(runs[0], runs[1])


ODE_RTOL = 1e-11
ODE_ATOL = 1e-12
"""The independent closed-loop solution is integrated far tighter than asserted."""
CLOSED_LOOP_POSITION_TOL = 1e-7
"""MuJoCo RK4 at dt = 0.01 against the ODE of the closed loop, across the eq. (54) step
at 20 s: RK4's O(dt⁴) global error (measured 1.8e-10 m); a disturbance switched inside
a step (measured 2.4e-4 m), or ζ integrated by a cruder rule than RK4, fails it."""
CLOSED_LOOP_ZETA_TOL = 1e-6
"""Same comparison for ζ (measured 7.2e-10; the step-inside-a-step error was 1.5e-3)."""


@pytest.mark.parametrize("fast", [False, True], ids=["clean", "fast"])
def test_closed_loop_in_mujoco_is_the_continuous_time_system(fast):
    """ζ is integrated with the vehicle: MuJoCo's closed loop equals an ODE solution of
    η̇ = Rν, M ν̇ = τc + τd − Cν − Dν, ζ̇ = (40), with the paper's printed M, C, D.

    The run starts off the reference and crosses the step of eq. (54) at t = 20 s; the
    ODE is integrated piecewise on [0, 20] and [20, 30] (the disturbance is smooth on
    each piece)."""
    from scipy.integrate import solve_ivp

    from marine_pbc.physics.disturbances import paper_eq54
    from marine_pbc.sim.native.fast import make_simulator

    vehicle = load_vehicle(cases.PAPER_MODEL, "planar", thruster_limits=None, n_integrators=3)
    reference = Circle(radius=3.5, period=75.0)
    controller = IdaPbcController(vehicle.plant, Gains.paper())
    disturbance = paper_eq54()
    hook = ClosedLoop(controller, reference, Allocator(vehicle.B), dt=0.01)
    sim, reason = make_simulator(vehicle, hook, disturbance, fast=fast)
    assert (reason is None) == fast
    eta0 = reference.evaluate(0.0)[0] + np.array([0.2, -0.15, 0.1])
    sim.reset(eta0, np.zeros(3), np.zeros(3))
    duration = 30.0
    rec = sim.run(duration)

    M = np.array([[290.0, 0, 0], [0, 404, 50], [0, 50, 132]])

    def rhs(t, s, tau_d):
        eta, nu, zeta = s[:3], s[3:6], s[6:]
        u, v, r = nu
        C = np.array([[0, 0, -404 * v - 50 * r], [0, 0, 290 * u], [404 * v + 50 * r, -290 * u, 0]])
        D = np.diag([95 + 268 * abs(v), 613 + 164 * abs(u), 105])
        tau_c, zeta_dot = controller.evaluate(eta, nu, zeta, *reference.evaluate(t))
        nu_dot = np.linalg.solve(M, tau_c + tau_d - C @ nu - D @ nu)
        c, s_ = np.cos(eta[2]), np.sin(eta[2])
        return np.concatenate([[c * u - s_ * v, s_ * u + c * v, r], nu_dot, zeta_dot])

    state = np.concatenate([eta0, np.zeros(6)])
    pieces = [(0.0, 20.0, np.zeros(3)), (20.0, duration, np.array([100.0, 200.0, 20.0]))]
    errors_eta, errors_zeta = [], []
    for start, end, tau_d in pieces:
        rows_ = (rec.t >= start - 1e-9) & (rec.t <= end + 1e-9)
        sol = solve_ivp(rhs, (start, end), state, t_eval=rec.t[rows_], args=(tau_d,),
                        method="DOP853", rtol=ODE_RTOL, atol=ODE_ATOL)
        assert sol.success
        errors_eta.append(np.max(np.abs(sol.y[:2].T - rec.eta[rows_, :2])))
        errors_zeta.append(np.max(np.abs(sol.y[6:].T - rec.zeta[rows_])))
        state = sol.y[:, -1]
    assert max(errors_eta) <= CLOSED_LOOP_POSITION_TOL
    assert max(errors_zeta) <= CLOSED_LOOP_ZETA_TOL
