"""The navigation sensor models (marine_pbc.navigation): IMU, DVL, depth, heading, USBL.

Statistical checks use fixed seeds (deterministic) and tolerances of a few standard errors
of the estimator, each stated with its formula; the exact checks (noise-free geometry,
draw sequences) are to round-off or bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.paths import REPO

from marine_pbc.navigation.aiding import DepthSensor, HeadingSensor, Usbl, wrap_angle
from marine_pbc.navigation.dvl import Dvl
from marine_pbc.navigation.imu import Imu, origin_acceleration, specific_force
from marine_pbc.navigation.sensor_base import (
    STANDARD_GRAVITY,
    LatencyBuffer,
    SensorParameterError,
    sensor_rng,
)
from marine_pbc.navigation.sensors import SENSORS
from marine_pbc.physics.kinematics import rotation

ROUND_OFF = 1e-12
"""Relative agreement of two evaluations of the same noise-free geometry (a few ulps of
products of O(1) rotations; far below any modelling error)."""


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


# --------------------------------------------------------------------------- IMU: Allan

IMU_RATE_HZ = 100.0
IMU_HOURS = 2.0
"""Static run simulated by the model alone (720,000 samples: ~0.3 s of CPU)."""

N_SAMPLES = int(IMU_HOURS * 3600 * IMU_RATE_HZ)
T_TOTAL = N_SAMPLES / IMU_RATE_HZ

ALLAN_SIGMAS = 4.0
"""Standard errors allowed of an Allan deviation (4: a false failure below 1e-4 per check;
the seed is fixed, so the test is deterministic anyway)."""


def allan_rel_error(tau: float) -> float:
    """Relative standard error of the three-axis Allan deviation at τ from T seconds of
    data: 1/√(2(T/τ − 1)) per axis (IEEE Std 952-1997, annex C, for T/τ independent clusters; the
    overlapping estimator used here is at least as good for white and random-walk rate
    noise)."""
    return 1.0 / math.sqrt(2.0 * (T_TOTAL / tau - 1.0) * AXES)


AXES = 3
"""Each triad's three axes are independent: their mean Allan variance has a relative error
of σ √(1/3) of one axis's."""


def allan_deviation(y: np.ndarray, dt: float, taus) -> np.ndarray:
    """Overlapping Allan deviation of rate samples ``y`` (N, k) at the ``taus`` (multiples
    of dt): θ = Σ y dt, σ²(τ) = Σ_j (θ_{j+2m} − 2θ_{j+m} + θ_j)² / (2 τ² (N − 2m))."""
    theta = np.vstack([np.zeros((1, y.shape[1])), np.cumsum(y, axis=0) * dt])
    out = []
    for tau in taus:
        m = int(round(tau / dt))
        d = theta[2 * m:] - 2.0 * theta[m:-m] + theta[:-2 * m]
        out.append(np.sqrt(np.sum(d * d, axis=0) / (2.0 * (m * dt) ** 2 * d.shape[0])))
    return np.array(out)  # (len(taus), k)


def triad(sigma: np.ndarray) -> np.ndarray:
    """√(mean over the axes of σ²): (len(taus), 3) → (len(taus),)."""
    return np.sqrt(np.mean(sigma**2, axis=1))


@pytest.fixture(scope="module")
def static_imu():
    """Two hours of a static, level IMU: accelerometer white noise only (N_a = the
    ICM-20602's 100 µg/√Hz, no random walk), gyroscope bias random walk only (N_g = 0)."""
    N_a = 100e-6 * STANDARD_GRAVITY
    K_g = math.radians(2e-3)  # 10× the default, so the τ = 30 s point keeps its precision
    imu = Imu(IMU_RATE_HZ, rng(11), accel_noise_density=N_a, accel_bias_random_walk=0.0,
              gyro_noise_density=0.0, gyro_bias_random_walk=K_g)
    t = np.arange(N_SAMPLES) / IMU_RATE_HZ
    zero = np.zeros((N_SAMPLES, 3))
    reading = imu.measure(t, zero, zero, zero, np.eye(3))
    return N_a, K_g, reading


def test_allan_deviation_recovers_the_white_noise_density(static_imu):
    N_a, _, reading = static_imu
    f = reading.specific_force
    # at rest and level, f = −Rᵀ gⁿ (up) plus the turn-on bias; the mean of the white noise
    # has standard error N/√T
    assert np.allclose(np.mean(f - reading.accel_bias, axis=0), [0.0, 0.0, -STANDARD_GRAVITY],
                       rtol=0, atol=5 * N_a / math.sqrt(T_TOTAL))
    taus = [0.1, 1.0, 10.0]
    sigma = triad(allan_deviation(f - f.mean(axis=0), 1.0 / IMU_RATE_HZ, taus))
    # σ(1 s) = N
    assert np.all(np.abs(sigma[1] / N_a - 1.0) < ALLAN_SIGMAS * allan_rel_error(1.0))
    # slope −½ between 0.1 and 10 s: the error of a log-ratio is at most the sum of both
    slope = np.log(sigma[2] / sigma[0]) / np.log(100.0)
    tol = ALLAN_SIGMAS * (allan_rel_error(0.1) + allan_rel_error(10.0)) / np.log(100.0)
    assert np.all(np.abs(slope + 0.5) < tol), (slope, tol)


def test_allan_deviation_recovers_the_bias_random_walk(static_imu):
    _, K_g, reading = static_imu
    taus = [1.0, 3.0, 10.0]
    sigma = triad(allan_deviation(reading.angular_rate, 1.0 / IMU_RATE_HZ, taus))
    # σ(3 s) = K (σ(τ) = K √(τ/3))
    assert np.all(np.abs(sigma[1] / K_g - 1.0) < ALLAN_SIGMAS * allan_rel_error(3.0))
    slope = np.log(sigma[2] / sigma[0]) / np.log(10.0)
    tol = ALLAN_SIGMAS * (allan_rel_error(1.0) + allan_rel_error(10.0)) / np.log(10.0)
    assert np.all(np.abs(slope - 0.5) < tol), (slope, tol)
    # the reading's bias is the truth the angular rate carries (N_g = 0)
    assert np.array_equal(reading.angular_rate, reading.gyro_bias)


# --------------------------------------------------------------------------- IMU: truth


def _trajectory(t: float):
    """An analytic motion: NED position p(t) and body → NED R(t)."""
    p = np.array([0.3 * t + 0.5 * np.sin(0.7 * t), 0.2 * np.cos(0.4 * t), 0.1 * t * t])
    R = rotation(0.2 * np.sin(0.9 * t), 0.15 * np.cos(0.6 * t), 0.5 * t)
    return p, R


FD_STEP = 1e-3
"""Central-difference step [s] of the oracle below."""
FD_TOL = 1e-5
"""Central differences of the analytic motion: truncation h²/6·|x'''| ~ 1e-7 on the
quantities here, round-off ε|x|/h² ~ 1e-10 on second differences; 1e-5 covers both and
still sees a missing term (each is > 1e-2 here)."""


def _derivatives(t: float, r: np.ndarray):
    h = FD_STEP
    (p0, R0), (pm, Rm), (pp, Rp) = _trajectory(t), _trajectory(t - h), _trajectory(t + h)
    site = [p + R @ r for p, R in ((pm, Rm), (p0, R0), (pp, Rp))]
    a_site_n = (site[2] - 2 * site[1] + site[0]) / h**2

    def omega(tt):
        (_, Ra), (_, Rb) = _trajectory(tt - h), _trajectory(tt + h)
        S = _trajectory(tt)[1].T @ (Rb - Ra) / (2 * h)  # S(ω) = Rᵀ Ṙ
        return np.array([S[2, 1], S[0, 2], S[1, 0]])

    w, w_dot = omega(t), (omega(t + h) - omega(t - h)) / (2 * h)
    v_b = lambda tt: _trajectory(tt)[1].T @ (_trajectory(tt + h)[0] - _trajectory(tt - h)[0]) \
        / (2 * h)  # noqa: E731
    v_dot = (v_b(t + h) - v_b(t - h)) / (2 * h)
    return p0, R0, a_site_n, (pp - 2 * p0 + pm) / h**2, w, w_dot, v_b(t), v_dot


def test_specific_force_at_a_lever_arm_matches_the_site_acceleration():
    """f_b = Rᵀ(p̈_s − gⁿ) of the site's own trajectory: independent of the formula with
    a_b, ω̇ × r and ω × (ω × r); a_b from ν, ν̇ (v̇ + ω × v) is Rᵀ p̈."""
    r = np.array([0.3, -0.2, 0.15])
    g = np.array([0.0, 0.0, STANDARD_GRAVITY])
    for t in (0.4, 2.0, 5.5):
        _, R, a_site_n, a_n, w, w_dot, v, v_dot = _derivatives(t, r)
        a_b = origin_acceleration(np.r_[v, w], np.r_[v_dot, w_dot])[0]
        assert np.allclose(a_b, R.T @ a_n, atol=FD_TOL)
        f = specific_force(a_b, w, w_dot, R, r)[0]
        assert np.allclose(f, R.T @ (a_site_n - g), atol=FD_TOL)
        assert not np.allclose(f, specific_force(a_b, w, w_dot, R, 0 * r)[0], atol=1e-2)


def test_noise_free_imu_reads_the_truth_in_its_mounting_axes():
    quiet = dict(accel_noise_density=0, accel_bias_random_walk=0, accel_turn_on_bias=0,
                 gyro_noise_density=0, gyro_bias_random_walk=0, gyro_turn_on_bias=0)
    r = (0.1, 0.0, 0.2)
    imu = Imu(50, rng(), lever_arm=r, mounting_rpy=(0.0, 0.0, math.pi / 2), **quiet)
    a_b, w, wd = np.array([0.1, -0.2, 0.3]), np.array([0.05, 0.1, -0.3]), np.array([0.01, 0, 0])
    R = rotation(0.1, -0.05, 1.0)
    y = imu.measure(0.0, a_b, w, wd, R)
    f_b = specific_force(a_b, w, wd, R, r)[0]
    # yaw-mounted by +90°: sensor x = body y, sensor y = −body x
    assert np.allclose(y.specific_force[0], [f_b[1], -f_b[0], f_b[2]], rtol=ROUND_OFF,
                       atol=ROUND_OFF)
    assert np.allclose(y.angular_rate[0], [w[1], -w[0], w[2]], rtol=ROUND_OFF, atol=ROUND_OFF)


def test_imu_draws_do_not_depend_on_how_samples_are_batched():
    n = 500
    t = np.arange(n) / 100.0
    data = np.random.default_rng(5).standard_normal((3, n, 3))
    a, b = Imu(100, rng(3)), Imu(100, rng(3))
    whole = a.measure(t, data[0], data[1], data[2], np.eye(3))
    parts = [b.measure(t[k], data[0][k], data[1][k], data[2][k], np.eye(3)) for k in range(n)]
    for field in ("specific_force", "angular_rate", "accel_bias", "gyro_bias"):
        assert np.array_equal(getattr(whole, field),
                              np.vstack([getattr(p, field) for p in parts])), field
    c = Imu(100, rng(4)).measure(t, data[0], data[1], data[2], np.eye(3))
    assert not np.array_equal(c.specific_force, whole.specific_force)


TURN_ON_DRAWS = 3000
TURN_ON_TOL = 5.0 / math.sqrt(2 * TURN_ON_DRAWS)
"""Relative standard error of a sample σ of n normals is 1/√(2n); 5 of them."""


def test_turn_on_bias_has_the_configured_sigma():
    B_a, B_g = 0.25, 0.02
    b = np.array([Imu(100, rng(s), accel_turn_on_bias=B_a, gyro_turn_on_bias=B_g).bias
                  for s in range(TURN_ON_DRAWS)])
    assert np.all(np.abs(b[:, :3].std(axis=0) / B_a - 1) < TURN_ON_TOL)
    assert np.all(np.abs(b[:, 3:].std(axis=0) / B_g - 1) < TURN_ON_TOL)


# --------------------------------------------------------------------------- DVL


def test_noise_free_dvl_recovers_the_lever_arm_velocity_with_three_or_four_beams():
    r = np.array([-0.2, 0.1, 0.15])
    dvl = Dvl(5, rng(), noise_floor=0, noise_fraction=0, lever_arm=r,
              mounting_rpy=(0.0, 0.0, math.pi / 4))
    nu = np.array([0.6, -0.2, 0.1, 0.05, -0.1, 0.3])
    truth = dvl.R_bd.T @ (nu[:3] + np.cross(nu[3:], r))
    for ranges in ([10.0] * 4, [10.0, np.inf, 10.0, 10.0]):
        y = dvl.measure(0.0, nu, ranges=ranges)
        assert y.valid and np.allclose(y.velocity, truth, rtol=ROUND_OFF, atol=ROUND_OFF)
    y = dvl.measure(0.0, nu, ranges=[10.0, np.inf, np.nan, 10.0])
    assert not y.valid and np.all(np.isnan(y.velocity))
    assert y.beams_valid.tolist() == [True, False, False, True]


def test_dvl_altitude_band_edges():
    dvl = Dvl(5, rng(), min_altitude=0.5, max_altitude=40.0)
    c = math.cos(dvl.beam_angle)
    h = np.array([0.5, np.nextafter(0.5, 0), 40.0, np.nextafter(40.0, 99)])
    assert dvl.beams_valid(h / c).tolist() == [True, False, True, False]


DVL_PINGS = 4000
DVL_TOL = 5.0 / math.sqrt(2 * DVL_PINGS)
"""5 standard errors of a sample σ (relative 1/√(2n))."""


def test_dvl_noise_is_speed_proportional_plus_a_floor_and_its_covariance_says_so():
    sigma0, k = 0.002, 0.01
    dvl = Dvl(5, rng(2), noise_floor=sigma0, noise_fraction=k)
    nu = np.array([1.2, 0.5, 0.0, 0, 0, 0])
    expect = sigma0 + k * np.linalg.norm(nu[:3])
    pings = [dvl.measure(0.0, nu, ranges=[20.0] * 4) for _ in range(DVL_PINGS)]
    err = np.array([p.velocity for p in pings]) - nu[:3]
    assert np.all(np.abs(err[:, :2].std(axis=0) / expect - 1) < DVL_TOL)
    cov = pings[0].covariance
    assert np.allclose(np.diag(cov)[:2], expect**2, rtol=ROUND_OFF)
    assert abs(err[:, 2].std() / math.sqrt(cov[2, 2]) - 1) < DVL_TOL


def test_draws_per_sample_do_not_depend_on_validity_or_dropouts():
    """An invalid DVL ping and a dropped USBL fix consume their draws: what the next sample
    draws depends only on the seed and its index (the streams stay aligned)."""
    nu = np.array([0.5, 0.1, 0.0, 0.0, 0.0, 0.1])
    a, b = Dvl(5, rng(9)), Dvl(5, rng(9))
    assert not a.measure(0.0, nu, ranges=[np.inf] * 4).valid
    assert b.measure(0.0, nu, ranges=[10.0] * 4).valid
    ya, yb = a.measure(0.2, nu, ranges=[10.0] * 4), b.measure(0.2, nu, ranges=[10.0] * 4)
    assert np.array_equal(ya.velocity, yb.velocity)
    lossy, clean = Usbl(1, rng(9), dropout_probability=0.5), Usbl(1, rng(9),
                                                                   dropout_probability=0.0)
    pos = [5.0, 5.0, 2.0]
    pairs = [(lossy.measure(float(k), pos, np.eye(3)), clean.measure(float(k), pos, np.eye(3)))
             for k in range(50)]
    kept = [(x, y) for x, y in pairs if x is not None]
    assert 0 < len(kept) < 50
    assert all(np.array_equal(x.position, y.position) for x, y in kept)


def test_water_track_is_relative_to_the_current():
    dvl = Dvl(5, rng(), mode="water", noise_floor=0, noise_fraction=0)
    R = rotation(0, 0, math.pi / 2)  # heading east
    y = dvl.measure(0.0, np.array([1.0, 0, 0, 0, 0, 0]), R=R, current_ned=[0.0, 0.3, 0.0])
    assert y.valid and np.allclose(y.velocity, [0.7, 0, 0], atol=ROUND_OFF)


# --------------------------------------------------------------------------- aiding

N_FIXES = 20000
BINOMIAL_SIGMAS = 4.0
"""Standard errors √(p(1 − p)/n) of a rate estimated from n Bernoulli trials."""


def test_usbl_fixes_carry_their_time_and_arrive_after_the_latency():
    usbl = Usbl(1, rng(), latency=1.5, dropout_probability=0, outlier_probability=0)
    buf = LatencyBuffer()
    for k in range(5):
        buf.push(usbl.measure(float(k), [10.0, 0, 5], np.eye(3)))
    assert buf.pop_arrived(1.4) == []
    got = buf.pop_arrived(2.5)
    assert [f.t_measured for f in got] == [0.0, 1.0]
    assert all(f.t_arrival == f.t_measured + 1.5 for f in got) and len(buf) == 3


def test_usbl_dropout_outlier_rates_and_range_noise():
    p_drop, p_out, s0, k = 0.1, 0.05, 0.05, 0.02
    pos, T = np.array([30.0, 40.0, 0.0]), np.array([0.0, 0.0, 0.0])
    usbl = Usbl(1, rng(7), noise_floor=s0, noise_per_range=k, dropout_probability=p_drop,
                outlier_probability=p_out, outlier_sigma=20.0, transceiver_position=T)
    fixes = [usbl.measure(float(i), pos, np.eye(3)) for i in range(N_FIXES)]
    got = [f for f in fixes if f is not None]
    drop = 1 - len(got) / N_FIXES
    assert abs(drop - p_drop) < BINOMIAL_SIGMAS * math.sqrt(p_drop * (1 - p_drop) / N_FIXES)
    out = np.mean([f.outlier for f in got])
    assert abs(out - p_out) < BINOMIAL_SIGMAS * math.sqrt(p_out * (1 - p_out) / len(got))
    sigma = s0 + k * 50.0
    clean = np.array([f.position - pos for f in got if not f.outlier])
    assert np.all(np.abs(clean.std(axis=0) / sigma - 1) < 5 / math.sqrt(2 * len(clean)))
    assert got[0].sigma == pytest.approx(sigma, rel=ROUND_OFF)
    again = Usbl(1, rng(7), noise_floor=s0, noise_per_range=k, dropout_probability=p_drop,
                 outlier_probability=p_out, outlier_sigma=20.0)
    for a in fixes[:200]:
        b = again.measure(a.t_measured if a else 0.0, pos, np.eye(3))
        assert (a is None) == (b is None)
        assert a is None or np.array_equal(a.position, b.position)


def test_depth_from_pressure_with_lever_arm_noise_and_resolution():
    exact = DepthSensor(20, rng(), noise=0.0, resolution=0.0, lever_arm=(0.0, 0.0, 0.3))
    R = rotation(0.0, 0.2, 0.0)
    y = exact.measure(0.0, [1.0, 2.0, 12.0], R)
    z = 12.0 + 0.3 * math.cos(0.2)
    assert y.true_depth == pytest.approx(z, rel=ROUND_OFF)
    assert y.depth == pytest.approx(z, rel=ROUND_OFF)
    q, s = 10.0, 20.0  # Pa
    bar30 = DepthSensor(20, rng(1), noise=s, resolution=q)
    ys = [bar30.measure(0.0, [0, 0, 12.0], np.eye(3)) for _ in range(DVL_PINGS)]
    P = np.array([r.pressure for r in ys])
    assert np.allclose(P / q, np.round(P / q), rtol=0, atol=1e-6)
    rho_g = 1025.0 * STANDARD_GRAVITY
    d = np.array([r.depth for r in ys])
    # rounding to q adds q²/12 to the variance (a uniform error when σ >> q... here σ = 2q)
    expect = math.sqrt(s * s + q * q / 12) / rho_g
    assert abs(d.std() / expect - 1) < DVL_TOL
    assert abs(d.mean() - 12.0) < 5 * expect / math.sqrt(len(d))


def test_heading_offset_noise_and_wrap():
    h = HeadingSensor(10, rng(), noise=0.0, offset=math.radians(10))
    assert h.measure(0.0, math.radians(175)).heading == pytest.approx(math.radians(-175))
    assert wrap_angle(-math.pi) == math.pi and wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    noisy = HeadingSensor(10, rng(2), noise=math.radians(2.0))
    e = np.array([noisy.measure(0.0, 0.3).heading - 0.3 for _ in range(DVL_PINGS)])
    assert abs(e.std() / math.radians(2.0) - 1) < DVL_TOL


# --------------------------------------------------------------------------- registry


def test_every_type_builds_from_its_yaml_defaults_as_from_its_own_defaults():
    """The Parameter defaults (YAML units → SI) are the constructors' defaults, so the
    datasheet numbers, written once in each form, agree."""
    for entry in SENSORS:
        own = entry.load().__init__.__kwdefaults__
        for name, value in entry.defaults().items():
            if isinstance(value, str):
                assert own[name] == value, (entry.name, name)
            else:
                assert np.allclose(own[name], value, rtol=ROUND_OFF, atol=0), (entry.name, name)
        assert set(own) == set(entry.defaults()), entry.name
        entry.build(entry.rate_hz, rng(1), entry.defaults())


def _shown(value) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(f"{x:g}" for x in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def test_docs_tables_give_every_parameter_with_its_unit_and_default():
    text = (REPO / "docs" / "navigation.md").read_text(encoding="utf-8")
    for entry in SENSORS:
        start = text.index(f"`type: {entry.name}` (default `rate_hz: {entry.rate_hz:g}`)")
        table = text[start:].split("\n\n", 2)[1]
        for p in entry.parameters:
            row = f"| `{p.key}` | {p.unit or '–'} | {_shown(p.default)} | {p.doc}"
            assert row in table, row


def test_sensor_streams_are_independent_and_reproducible():
    a, b = sensor_rng(3, "imu").standard_normal(4), sensor_rng(3, "imu").standard_normal(4)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, sensor_rng(3, "dvl").standard_normal(4))
    assert not np.array_equal(a, sensor_rng(4, "imu").standard_normal(4))


def test_bad_parameters_name_the_argument():
    with pytest.raises(SensorParameterError) as e:
        Dvl(5, rng(), min_altitude=10, max_altitude=5)
    assert e.value.field == "max_altitude"
    with pytest.raises(SensorParameterError, match="rate_hz"):
        Imu(-1, rng())
    with pytest.raises(SensorParameterError, match="dropout_probability"):
        Usbl(1, rng(), dropout_probability=1.2)
    with pytest.raises(TypeError, match="Generator"):
        HeadingSensor(1, np.random.RandomState(0))
