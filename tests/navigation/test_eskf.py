"""The 6-DOF error-state Kalman filter (marine_pbc.navigation.eskf) by its oracles:

- every analytic Jacobian against finite differences (the error-state transition F_x and
  each measurement's H, with errors injected as the filter injects them);
- noise-free readings and a perfect start: the estimate is the truth to integration
  accuracy (the filter's discrete kinematics is the truth's);
- consistency over a Monte Carlo of 50 seeds: the average NEES and the USBL fixes' average
  NIS lie within their 95 % χ² bounds; applying the 1 s-late USBL fix as if it were new
  (the latency ignored) fails the same test (the test has power);
- a fix older than the history, or in the future, is refused.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from marine_pbc.navigation.eskf import (
    DX,
    ESKF,
    GRAVITY,
    ImuNoise,
    quat_multiply,
    quat_to_rotation,
    rotvec_to_quat,
)

FD_STEP = 1e-6
"""Finite-difference step of the error state (δ in m, m/s, rad, ...)."""
FD_ATOL = 1e-4
"""|finite difference − Jacobian| allowed: the second-order terms, O(δ) = 1e-6 times the
models' curvature (≤ ~10 with gravity in the specific force), and round-off (1e-16 ×
|x| / δ ≈ 1e-9) stay below 1e-5; a wrong entry is O(Δt) = 1e-2 or more."""

DT = 0.05
"""IMU period of the Monte Carlo runs [s] (20 Hz: the consistency test needs many runs,
not a fast IMU; the filter's equations do not depend on the rate)."""
RUN_S = 6.0
STEPS_PER_S = int(round(1.0 / DT))
SEEDS = 50
IMU = ImuNoise(accel=0.02, gyro=0.002, accel_walk=0.002, gyro_walk=0.0002)
P0 = np.diag([0.1 ** 2] * 3 + [0.05 ** 2] * 3 + [0.02 ** 2] * 3 + [0.02 ** 2] * 3
             + [0.002 ** 2] * 3)
SIGMA = {"depth": 0.05, "dvl": 0.02, "heading": 0.02, "usbl": 0.3}
USBL_LATENCY_S = 1.0
CONSISTENT_FRACTION = 0.8
"""Share of the checked times (one per second) whose average NEES over the seeds lies in
its 95 % χ² bounds: 95 % expected, and the per-time averages are correlated in time, so
one time of six may fall outside (a biased filter misses most: the mutant has < 40 %)."""


def quat_log(q: np.ndarray) -> np.ndarray:
    """θ with q{θ} = q (inverse of rotvec_to_quat, |θ| < π)."""
    q = q if q[0] >= 0 else -q
    s = np.linalg.norm(q[1:])
    if s < 1e-12:
        return 2.0 * q[1:]
    return 2.0 * math.atan2(s, q[0]) * q[1:] / s


def conj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def error_state(f: ESKF, truth: dict) -> np.ndarray:
    """truth ⊖ estimate in the filter's error coordinates (local δθ)."""
    return np.concatenate([truth["p"] - f.p, truth["v"] - f.v,
                           quat_log(quat_multiply(conj(f.q), truth["q"])),
                           truth["a_b"] - f.a_b, truth["w_b"] - f.w_b])


def inject(f: ESKF, dx: np.ndarray) -> ESKF:
    g = ESKF(f.p + dx[0:3], f.v + dx[3:6], quat_multiply(f.q, rotvec_to_quat(dx[6:9])),
             f.a_b + dx[9:12], f.w_b + dx[12:15], f.P, f.imu, gate={})
    return g


def make(q=None):
    q = rotvec_to_quat(np.array([0.1, -0.2, 0.7])) if q is None else q
    return ESKF([1.0, 2.0, 3.0], [0.4, -0.3, 0.1], q, [0.01, -0.02, 0.03],
                [0.001, 0.002, -0.001], P0, IMU, gate={})


def test_the_error_state_transition_is_the_propagations_jacobian():
    a_m, w_m, dt = np.array([0.3, -0.2, -9.7]), np.array([0.05, -0.1, 0.2]), 0.05
    base = make()
    F, _ = base.transition(a_m, w_m, dt)
    ref = make()
    ref.propagate(a_m, w_m, dt)
    for j in range(DX):
        dx = np.zeros(DX)
        dx[j] = FD_STEP
        moved = inject(make(), dx)
        moved.propagate(a_m, w_m, dt)
        fd = np.concatenate([moved.p - ref.p, moved.v - ref.v,
                             quat_log(quat_multiply(conj(ref.q), moved.q)),
                             moved.a_b - ref.a_b, moved.w_b - ref.w_b]) / FD_STEP
        assert np.allclose(fd, F[:, j], rtol=0.0, atol=FD_ATOL), (j, fd, F[:, j])


@pytest.mark.parametrize("kind", ["depth", "usbl", "dvl", "heading"])
def test_every_measurement_jacobian_against_finite_differences(kind):
    base = make()
    w_m, lever = np.array([0.05, -0.1, 0.2]), np.array([0.2, 0.0, 0.15])

    def h(f):
        if kind == "depth":
            return np.array([f.p[2]])
        if kind == "usbl":
            return f.p.copy()
        if kind == "dvl":
            return f.R.T @ f.v + np.cross(w_m - f.w_b, lever)
        return np.array([f.yaw])

    captured = {}

    def spy(kind_, y, H, V):
        captured["H"] = H
        from marine_pbc.navigation.eskf import Update

        return Update(kind_, 0.0, y, V, 0.0, False)

    base._update = spy
    {"depth": lambda: base.update_depth(0.0, 1.0),
     "usbl": lambda: base.update_position(np.zeros(3), 1.0),
     "dvl": lambda: base.update_velocity_body(np.zeros(3), 1.0, w_m=w_m, lever=lever),
     "heading": lambda: base.update_heading(0.0, 1.0)}[kind]()
    H = captured["H"]
    h0 = h(make())
    for j in range(DX):
        dx = np.zeros(DX)
        dx[j] = FD_STEP
        fd = (h(inject(make(), dx)) - h0) / FD_STEP
        assert np.allclose(fd, H[:, j], rtol=0.0, atol=FD_ATOL), (kind, j, fd, H[:, j])


# ----------------------------------------------------------------------------- simulation
def truth_inputs(t: float, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body specific force and rate of a vehicle accelerating on a curve while rolling and
    pitching a little: f = Rᵀ (a_w − g)."""
    a_w = np.array([0.3 * math.cos(0.5 * t), 0.2 * math.sin(0.4 * t), 0.05 * math.sin(t)])
    w = np.array([0.05 * math.sin(0.7 * t), 0.04 * math.cos(0.5 * t), 0.1 * math.sin(0.2 * t)])
    return R.T @ (a_w - np.array([0.0, 0.0, GRAVITY])), w


ALL_AIDS = ("depth", "dvl", "heading", "usbl")


def tracked(e: np.ndarray, f: ESKF) -> tuple:
    """(yaw error, filter's yaw σ, horizontal error, its σ) of one time."""
    return (e[8], math.sqrt(f.P[8, 8]), math.hypot(e[0], e[1]),
            math.sqrt(f.P[0, 0] + f.P[1, 1]))


def simulate(seed: int, *, noise: bool = True, latency_aware: bool = True,
             perfect_start: bool = False, aids=ALL_AIDS):
    """A run of RUN_S s: truth by the filter's own discrete kinematics, IMU readings with
    noise and bias walks, depth/DVL/heading at 5 Hz, USBL at 1 Hz arriving USBL_LATENCY_S
    late (the ``aids`` used).  Returns the NEES per second, the NIS of the USBL fixes,
    :func:`tracked` per second, the filter and the truth."""
    rng = np.random.default_rng(seed)
    q0 = rotvec_to_quat(np.array([0.05, -0.03, 0.4]))
    truth = {"p": np.array([0.0, 0.0, 5.0]), "v": np.array([0.5, 0.0, 0.0]), "q": q0,
             "a_b": np.array([0.02, -0.01, 0.015]), "w_b": np.array([0.001, -0.002, 0.0015])}
    e0 = np.zeros(DX) if perfect_start else rng.multivariate_normal(np.zeros(DX), P0)
    f = ESKF(truth["p"] - e0[0:3], truth["v"] - e0[3:6],
             quat_multiply(truth["q"], conj(rotvec_to_quat(e0[6:9]))),
             truth["a_b"] - e0[9:12], truth["w_b"] - e0[12:15], P0, IMU, history_s=3.0)
    scale = 1.0 if noise else 0.0
    steps = int(round(RUN_S / DT))
    nees, nis, pending, track = [], [], [], []
    for k in range(steps):
        t = k * DT
        R = quat_to_rotation(truth["q"])
        a_true, w_true = truth_inputs(t, R)
        a_m = a_true + truth["a_b"] + scale * IMU.accel * rng.standard_normal(3)
        w_m = w_true + truth["w_b"] + scale * IMU.gyro * rng.standard_normal(3)
        if k % STEPS_PER_S == 0:  # a USBL fix measured now, arriving later
            z = truth["p"] + scale * SIGMA["usbl"] * rng.standard_normal(3)
            pending.append((t + USBL_LATENCY_S, t, z))
        # truth step (the filter's discrete model, exact inputs)
        acc = R @ a_true + np.array([0.0, 0.0, GRAVITY])
        truth["p"] = truth["p"] + truth["v"] * DT + 0.5 * acc * DT * DT
        truth["v"] = truth["v"] + acc * DT
        truth["q"] = quat_multiply(truth["q"], rotvec_to_quat(w_true * DT))
        walk = scale * math.sqrt(DT)
        truth["a_b"] = truth["a_b"] + walk * IMU.accel_walk * rng.standard_normal(3)
        truth["w_b"] = truth["w_b"] + walk * IMU.gyro_walk * rng.standard_normal(3)
        f.propagate(a_m, w_m, DT)
        t1 = (k + 1) * DT
        if (k + 1) % (STEPS_PER_S // 5) == 0:  # 5 Hz aiding
            Rt = quat_to_rotation(truth["q"])
            z_depth = truth["p"][2] + scale * SIGMA["depth"] * rng.standard_normal()
            z_dvl = Rt.T @ truth["v"] + scale * SIGMA["dvl"] * rng.standard_normal(3)
            z_yaw = (math.atan2(Rt[1, 0], Rt[0, 0])
                     + scale * SIGMA["heading"] * rng.standard_normal())
            if "depth" in aids:
                f.update_depth(z_depth, SIGMA["depth"])
            if "dvl" in aids:
                f.update_velocity_body(z_dvl, SIGMA["dvl"])
            if "heading" in aids:
                f.update_heading(z_yaw, SIGMA["heading"])
        while pending and pending[0][0] <= t1 + 1e-9:
            _, t_meas, z = pending.pop(0)
            if "usbl" not in aids:
                continue
            u = (f.update_delayed_position(t_meas, z, SIGMA["usbl"]) if latency_aware
                 else f.update_position(z, SIGMA["usbl"]))
            nis.append(u.nis)
        if (k + 1) % STEPS_PER_S == 0:
            e = error_state(f, truth)
            nees.append(float(e @ np.linalg.solve(f.P, e)))
            track.append(tracked(e, f))
    return np.array(nees), np.array(nis), np.array(track), f, truth


INTEGRATION_TOL = 1e-9
"""Noise-free run, perfect start: the filter's kinematics is the truth's, so the estimate
differs by round-off accumulated over 500 steps and the (exact) updates."""


def test_noise_free_readings_and_a_perfect_start_track_the_truth_exactly():
    *_, f, truth = simulate(0, noise=False, perfect_start=True)
    e = error_state(f, truth)
    assert np.abs(e).max() < INTEGRATION_TOL


def _fraction_within(avg: np.ndarray, dof: int, n: int) -> float:
    lo, hi = chi2.ppf(0.025, dof * n) / n, chi2.ppf(0.975, dof * n) / n
    return float(np.mean((avg >= lo) & (avg <= hi)))


MUTANT_SEEDS = 20
"""Seeds of the latency-ignoring mutant: it misses the bounds by far, fewer runs show it."""


@pytest.fixture(scope="module")
def monte_carlo():
    runs = [simulate(seed) for seed in range(SEEDS)]
    wrong = [simulate(seed, latency_aware=False) for seed in range(MUTANT_SEEDS)]
    return runs, wrong


def test_nees_and_nis_are_consistent_over_50_seeds(monte_carlo):
    """NEES per second averaged over the seeds, in its bounds (CONSISTENT_FRACTION); the
    USBL innovations of a consistent filter are white, so their NIS averaged over every
    fix of every seed is χ²(3 N K)/(N K)-distributed: within its 95 % bounds."""
    runs, _ = monte_carlo
    nees = np.mean([r[0] for r in runs], axis=0)
    assert _fraction_within(nees, DX, SEEDS) >= CONSISTENT_FRACTION, nees
    nis = np.concatenate([r[1] for r in runs])
    assert _fraction_within(np.array([nis.mean()]), 3, nis.size) == 1.0, nis.mean()


def test_ignoring_the_usbl_latency_fails_the_consistency_test(monte_carlo):
    """The same tests on the mutant that applies each fix at its arrival as if it were new."""
    _, wrong = monte_carlo
    nis = np.concatenate([r[1] for r in wrong])
    assert _fraction_within(np.array([nis.mean()]), 3, nis.size) == 0.0, nis.mean()
    nees = np.mean([r[0] for r in wrong], axis=0)
    assert _fraction_within(nees, DX, MUTANT_SEEDS) < CONSISTENT_FRACTION


def test_a_fix_older_than_the_history_or_in_the_future_is_refused():
    f = make()
    for _ in range(10):
        f.propagate(np.array([0.0, 0.0, -GRAVITY]), np.zeros(3), 0.1)
    with pytest.raises(ValueError, match="future"):
        f.update_delayed_position(f.t + 1.0, np.zeros(3), 1.0)
    with pytest.raises(ValueError, match="older"):
        f.update_delayed_position(f.t - 100.0, np.zeros(3), 1.0)


OBSERVABILITY_SEEDS = 30
RMS_RTOL = 0.35
"""Monte Carlo RMS against its prediction: the RMS of N = 30 normal samples has a relative
standard error 1/√(2N) ≈ 0.13; 0.35 is ~2.7 of them (the prediction is first-order)."""


def test_without_heading_aiding_the_heading_drifts_as_the_gyro_bias_predicts():
    """No compass and no USBL: yaw is unobservable (DVL and depth do not see a rotation
    about the vertical), so its error grows from the initial σ by the z-gyro bias'
    uncertainty and the gyro's white noise: σ_ψ(t)² = σ_ψ0² + (σ_bz0 t)² + σ_g² Δt t
    + σ_gw² t³/3 (the filter knows it: its own σ follows the same law)."""
    err = np.array([simulate(seed, aids=("depth", "dvl"))[2]
                    for seed in range(OBSERVABILITY_SEEDS)])  # (seeds, seconds, 4)
    t = np.arange(1, err.shape[1] + 1, dtype=float)
    predicted = np.sqrt(P0[8, 8] + P0[14, 14] * t ** 2 + IMU.gyro ** 2 * DT * t
                        + IMU.gyro_walk ** 2 * t ** 3 / 3)
    rms = np.sqrt(np.mean(err[:, :, 0] ** 2, axis=0))
    assert np.allclose(rms, predicted, rtol=RMS_RTOL), (rms, predicted)
    assert np.allclose(err[0, :, 1], predicted, rtol=0.05)  # the filter's σ: the same law
    assert np.all(np.diff(err[0, :, 1]) > 0)  # and it only grows


def test_without_usbl_the_horizontal_position_drifts_and_usbl_bounds_it(monte_carlo):
    """No USBL: the horizontal position is dead reckoning on the DVL, so its error grows
    (the DVL noise integrated, and the heading error over the distance); the filter's σ
    follows it; the USBL fixes keep it bounded."""
    free = np.array([simulate(seed, aids=("depth", "dvl", "heading"))[2]
                     for seed in range(OBSERVABILITY_SEEDS)])
    fixed = np.array([r[2] for r in monte_carlo[0][:OBSERVABILITY_SEEDS]])
    rms_free = np.sqrt(np.mean(free[:, :, 2] ** 2, axis=0))
    sigma_free = free[0, :, 3]
    assert np.allclose(rms_free, sigma_free, rtol=RMS_RTOL), (rms_free, sigma_free)
    assert sigma_free[-1] > sigma_free[1]  # it grows without USBL
    rms_fixed = np.sqrt(np.mean(fixed[:, :, 2] ** 2, axis=0))
    assert rms_fixed[-1] < 0.8 * rms_free[-1]
