"""The planar error-state Kalman filter (marine_pbc.navigation.eskf_planar): its Jacobians
by finite differences, exactness without noise, and consistency (NEES, NIS) over 50 seeds
with late USBL fixes; the latency-ignoring mutant fails."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from marine_pbc.navigation.eskf import ImuNoise
from marine_pbc.navigation.eskf_planar import DX, PlanarESKF

FD_STEP = 1e-6
FD_ATOL = 1e-5
"""|finite difference − Jacobian|: second-order terms O(δ) = 1e-6 times curvatures of
O(1) (no gravity in the plane) and round-off ~1e-10; a wrong entry is O(Δt) or more."""
INTEGRATION_TOL = 1e-9
"""Noise-free, perfect start: the truth is the filter's own discrete kinematics, so only
round-off separates them."""

DT, RUN_S, SEEDS, MUTANT_SEEDS = 0.05, 6.0, 50, 20
STEPS_PER_S = int(round(1.0 / DT))
IMU = ImuNoise(accel=0.02, gyro=0.002, accel_walk=0.002, gyro_walk=0.0002)
P0 = np.diag([0.1 ** 2] * 2 + [0.05 ** 2] * 2 + [0.02 ** 2] + [0.02 ** 2] * 2 + [0.002 ** 2])
SIGMA = {"dvl": 0.02, "heading": 0.02, "usbl": 0.3}
LATENCY_S = 1.0
CONSISTENT_FRACTION = 0.8
"""As for the 6-DOF filter: one of the six per-second NEES averages may fall outside."""


def make():
    return PlanarESKF([1.0, 2.0], [0.4, -0.3], 0.7, [0.01, -0.02], 0.001, P0, IMU, gate={})


def state(f):
    return np.concatenate([f.p, f.v, [f.psi], f.a_b, [f.r_b]])


def inject(f, dx):
    return PlanarESKF(f.p + dx[0:2], f.v + dx[2:4], f.psi + dx[4], f.a_b + dx[5:7],
                      f.r_b + dx[7], f.P, f.imu, gate={})


def test_transition_and_measurement_jacobians_against_finite_differences():
    a_m, r_m, dt = np.array([0.3, -0.2]), 0.2, 0.05
    F, _ = make().transition(a_m, r_m, dt)
    ref = make()
    ref.propagate(a_m, r_m, dt)
    hs = {"dvl": lambda f: np.array([[math.cos(f.psi), math.sin(f.psi)],
                                     [-math.sin(f.psi), math.cos(f.psi)]]) @ f.v,
          "heading": lambda f: np.array([f.psi]), "usbl": lambda f: f.p.copy()}
    Hs = {}
    for kind, call in (("dvl", lambda f: f.update_velocity_body(np.zeros(2), 1.0)),
                       ("heading", lambda f: f.update_heading(0.0, 1.0)),
                       ("usbl", lambda f: f.update_position(np.zeros(2), 1.0))):
        f = make()
        f._update = lambda kind_, y, H, V, kind=kind: Hs.__setitem__(kind, H)
        call(f)
    for j in range(DX):
        dx = np.zeros(DX)
        dx[j] = FD_STEP
        moved = inject(make(), dx)
        moved.propagate(a_m, r_m, dt)
        fd = (state(moved) - state(ref)) / FD_STEP
        assert np.allclose(fd, F[:, j], rtol=0.0, atol=FD_ATOL), (j, fd, F[:, j])
        for kind, h in hs.items():
            fd = (h(inject(make(), dx)) - h(make())) / FD_STEP
            assert np.allclose(fd, Hs[kind][:, j], rtol=0.0, atol=FD_ATOL), (kind, j)


def simulate(seed, *, noise=True, latency_aware=True, perfect_start=False):
    rng = np.random.default_rng(seed)
    truth = {"p": np.zeros(2), "v": np.array([0.5, 0.0]), "psi": 0.3,
             "a_b": np.array([0.02, -0.01]), "r_b": 0.0015}
    e0 = np.zeros(DX) if perfect_start else rng.multivariate_normal(np.zeros(DX), P0)
    f = PlanarESKF(truth["p"] - e0[0:2], truth["v"] - e0[2:4], truth["psi"] - e0[4],
                   truth["a_b"] - e0[5:7], truth["r_b"] - e0[7], P0, IMU, history_s=3.0)
    scale = 1.0 if noise else 0.0
    nees, nis, pending = [], [], []
    for k in range(int(round(RUN_S / DT))):
        t = k * DT
        c, s = math.cos(truth["psi"]), math.sin(truth["psi"])
        a_w = np.array([0.3 * math.cos(0.5 * t), 0.2 * math.sin(0.4 * t)])
        a_true = np.array([c * a_w[0] + s * a_w[1], -s * a_w[0] + c * a_w[1]])
        r_true = 0.1 * math.sin(0.2 * t)
        a_m = a_true + truth["a_b"] + scale * IMU.accel * rng.standard_normal(2)
        r_m = r_true + truth["r_b"] + scale * IMU.gyro * rng.standard_normal()
        if k % STEPS_PER_S == 0:
            pending.append((t + LATENCY_S, t,
                            truth["p"] + scale * SIGMA["usbl"] * rng.standard_normal(2)))
        truth["p"] = truth["p"] + truth["v"] * DT + 0.5 * a_w * DT * DT
        truth["v"] = truth["v"] + a_w * DT
        truth["psi"] += r_true * DT
        walk = scale * math.sqrt(DT)
        truth["a_b"] = truth["a_b"] + walk * IMU.accel_walk * rng.standard_normal(2)
        truth["r_b"] += walk * IMU.gyro_walk * rng.standard_normal()
        f.propagate(a_m, r_m, DT)
        if (k + 1) % (STEPS_PER_S // 5) == 0:
            c, s = math.cos(truth["psi"]), math.sin(truth["psi"])
            vb = np.array([c * truth["v"][0] + s * truth["v"][1],
                           -s * truth["v"][0] + c * truth["v"][1]])
            f.update_velocity_body(vb + scale * SIGMA["dvl"] * rng.standard_normal(2),
                                   SIGMA["dvl"])
            f.update_heading(truth["psi"] + scale * SIGMA["heading"] * rng.standard_normal(),
                             SIGMA["heading"])
        while pending and pending[0][0] <= (k + 1) * DT + 1e-9:
            _, t_meas, z = pending.pop(0)
            u = (f.update_delayed_position(t_meas, z, SIGMA["usbl"]) if latency_aware
                 else f.update_position(z, SIGMA["usbl"]))
            nis.append(u.nis)
        if (k + 1) % STEPS_PER_S == 0:
            e = np.concatenate([truth["p"] - f.p, truth["v"] - f.v, [truth["psi"] - f.psi],
                                truth["a_b"] - f.a_b, [truth["r_b"] - f.r_b]])
            nees.append(float(e @ np.linalg.solve(f.P, e)))
    return np.array(nees), np.array(nis), e


def _within(avg, dof, n):
    lo, hi = chi2.ppf(0.025, dof * n) / n, chi2.ppf(0.975, dof * n) / n
    return float(np.mean((avg >= lo) & (avg <= hi)))


def test_noise_free_and_a_perfect_start_track_the_truth_exactly():
    *_, e = simulate(0, noise=False, perfect_start=True)
    assert np.abs(e).max() < INTEGRATION_TOL


@pytest.fixture(scope="module")
def monte_carlo():
    return ([simulate(s) for s in range(SEEDS)],
            [simulate(s, latency_aware=False) for s in range(MUTANT_SEEDS)])


def test_consistent_over_50_seeds_and_the_latency_mutant_is_not(monte_carlo):
    runs, wrong = monte_carlo
    assert _within(np.mean([r[0] for r in runs], axis=0), DX, SEEDS) >= CONSISTENT_FRACTION
    nis = np.concatenate([r[1] for r in runs])
    assert _within(np.array([nis.mean()]), 2, nis.size) == 1.0, nis.mean()
    nis_wrong = np.concatenate([r[1] for r in wrong])
    assert _within(np.array([nis_wrong.mean()]), 2, nis_wrong.size) == 0.0
