"""Tests of marine_pbc.navigation.noise: determinism, statistics, passthrough, no mutation."""

from __future__ import annotations

import numpy as np
import pytest

from marine_pbc.navigation.noise import MeasurementNoise

N_DRAWS = 20000
"""Samples for the statistical tests."""

STD_REL_TOL = 5.0 / np.sqrt(2.0 * N_DRAWS)
"""The sample standard deviation of N normal draws has standard error
σ/√(2N) (= 0.5 % of σ for N = 20000); allowing 5 standard errors (2.5 %)
makes a false failure a < 1e-6 event per channel, while a wrong σ (e.g. a
variance used as σ, or channels swapped) is off by far more. The seeds are
fixed, so the test is deterministic anyway."""

MEAN_TOL_SIGMAS = 5.0 / np.sqrt(N_DRAWS)
"""The sample mean has standard error σ/√N; 5 standard errors, in units of σ."""

SIGMAS = dict(
    sigma_position=0.05,
    sigma_heading=0.01,
    sigma_velocity_linear=0.02,
    sigma_velocity_angular=0.003,
)


def make(seed, n=3, **overrides):
    kw = dict(SIGMAS)
    kw.update(overrides)
    return MeasurementNoise.from_seed(seed, n=n, **kw)


def samples(noise, eta, nu, count=N_DRAWS):
    e = np.empty((count, noise.n))
    v = np.empty((count, noise.n))
    for k in range(count):
        e[k], v[k] = noise.measure(eta, nu)
    return e, v


def test_sigma_layout():
    n3 = make(0, 3)
    np.testing.assert_array_equal(n3.sigma_eta, [0.05, 0.05, 0.01])
    np.testing.assert_array_equal(n3.sigma_nu, [0.02, 0.02, 0.003])
    n6 = make(0, 6)
    np.testing.assert_array_equal(n6.sigma_eta, [0.05] * 3 + [0.01] * 3)
    np.testing.assert_array_equal(n6.sigma_nu, [0.02] * 3 + [0.003] * 3)


@pytest.mark.parametrize("n", [3, 6])
def test_same_seed_same_sequence_different_seed_differs(n):
    eta, nu = np.arange(n, dtype=float), -np.arange(n, dtype=float)
    a, b, c = make(42, n), make(42, n), make(43, n)
    for _ in range(50):
        ea, va = a.measure(eta, nu)
        eb, vb = b.measure(eta, nu)
        ec, vc = c.measure(eta, nu)
        np.testing.assert_array_equal(ea, eb)
        np.testing.assert_array_equal(va, vb)
        assert not np.array_equal(ea, ec)
        assert not np.array_equal(va, vc)


@pytest.mark.parametrize("n", [3, 6])
def test_sample_statistics(n):
    noise = make(7, n)
    eta = np.linspace(-3.0, 12.0, n)  # includes a heading beyond π: never wrapped
    nu = np.linspace(0.5, -0.5, n)
    e, v = samples(noise, eta, nu)
    for meas, truth, sigma in ((e, eta, noise.sigma_eta), (v, nu, noise.sigma_nu)):
        err = meas - truth
        np.testing.assert_allclose(err.std(axis=0, ddof=1), sigma, rtol=STD_REL_TOL)
        assert np.all(np.abs(err.mean(axis=0)) <= MEAN_TOL_SIGMAS * sigma)
    # uncorrelated channels: |sample correlation| within 5 standard errors 1/√N
    corr = np.corrcoef(np.c_[e - eta, v - nu].T)
    off = corr[~np.eye(2 * n, dtype=bool)]
    assert np.max(np.abs(off)) < 5.0 / np.sqrt(N_DRAWS)


def test_zero_sigma_is_exact_passthrough_and_keeps_draw_sequence():
    n = 6
    zero = MeasurementNoise(0.0, 0.0, 0.0, 0.0, np.random.default_rng(3), n)
    assert zero.is_zero
    twin = np.random.default_rng(3)
    eta = np.array([1.0, -2.0, 3.0, 0.1, -0.2, 7.5])
    nu = np.array([0.3, 0.0, -0.1, 0.01, 0.02, -0.03])
    for _ in range(5):
        e, v = zero.measure(eta, nu)
        np.testing.assert_array_equal(e, eta)
        np.testing.assert_array_equal(v, nu)
        twin.standard_normal(2 * n)  # 2n normals consumed per call
    assert zero.rng.standard_normal() == twin.standard_normal()


def test_channel_draws_do_not_depend_on_other_sigmas():
    """Zeroing the pose noise leaves the velocity noise sequence unchanged."""
    eta, nu = np.zeros(3), np.zeros(3)
    full = make(11)
    no_pose = make(11, sigma_position=0.0, sigma_heading=0.0)
    for _ in range(20):
        e_full, v_full = full.measure(eta, nu)
        e_np, v_np = no_pose.measure(eta, nu)
        np.testing.assert_array_equal(v_full, v_np)
        np.testing.assert_array_equal(e_np, eta)


def test_inputs_are_not_modified_and_outputs_are_new():
    noise = make(5)
    eta = np.array([1.0, 2.0, 3.0])
    nu = np.array([0.1, 0.2, 0.3])
    eta0, nu0 = eta.copy(), nu.copy()
    e, v = noise.measure(eta, nu)
    np.testing.assert_array_equal(eta, eta0)
    np.testing.assert_array_equal(nu, nu0)
    assert e is not eta and v is not nu
    assert not np.shares_memory(e, eta) and not np.shares_memory(v, nu)
    e0, v0 = make(
        5,
        sigma_position=0.0,
        sigma_heading=0.0,
        sigma_velocity_linear=0.0,
        sigma_velocity_angular=0.0,
    ).measure(eta, nu)
    assert not np.shares_memory(e0, eta) and not np.shares_memory(v0, nu)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(sigma_position=-0.1),
        dict(sigma_heading=np.nan),
        dict(sigma_velocity_linear=np.inf),
        dict(sigma_velocity_angular="big"),
        dict(n=4),
    ],
)
def test_invalid_parameters(kwargs):
    with pytest.raises(ValueError):
        make(0, **kwargs)


def test_invalid_rng_and_shapes():
    with pytest.raises(ValueError):
        MeasurementNoise(0.1, 0.1, 0.1, 0.1, np.random.RandomState(0), 3)  # legacy API
    noise = make(0)
    with pytest.raises(ValueError):
        noise.measure(np.zeros(6), np.zeros(3))
