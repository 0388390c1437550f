"""Baseline controllers: MIMO nonlinear PID and backstepping.

Oracles: central differences in time of the backstepping virtual velocity ν_r along the
flow (its analytic ν̇_r), the backstepping Lyapunov function's rate at random states
against its closed form and its sign (and a deliberately broken law that must fail), and
the PID closed-loop poles of the linearized surge axis against the roots of the
characteristic polynomial m s³ + (d + K_d) s² + K_p s + K_i.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers.plants import PaperPlant3, Reference, TestPlant6, random_state

from marine_pbc.control.backstepping import BacksteppingController, BacksteppingGains
from marine_pbc.control.pid import PidController, PidGains
from marine_pbc.errors import GainError
from marine_pbc.physics import kinematics as kin

FD_STEP = 1e-6
"""Central-difference step in time [s]."""
FD_RTOL = 1e-7
"""Central differences of smooth functions with h = 1e-6: truncation ~h² ≈ 1e-12, rounding
~1e-16/h ≈ 1e-10 relative; 1e-7 leaves margin (measured ~1e-9)."""
V_DOT_RTOL = 1e-6
"""V̇ by central differences against its closed form, relative to the largest term."""
POLE_RTOL = 1e-6
"""Eigenvalues of a finite-difference Jacobian (step 1e-6, linear system) against the
polynomial roots, relative to the largest root magnitude."""
N_STATES = 40
"""Random states per check."""

PLANTS = {"planar": PaperPlant3, "6dof": lambda: TestPlant6(seed=3)}


def backstepping(plant, rng, integral):
    n = plant.n
    return BacksteppingController(plant, BacksteppingGains.from_diagonals(
        Lambda=rng.uniform(0.2, 1.0, n), K_d=rng.uniform(10, 100, n),
        K_p=rng.uniform(5, 50, n), integral=integral))


def flow(controller, plant, ref, t, eta, nu, z, tau_d=None):
    """Closed-loop vector field: η̇ = Jν, M ν̇ = τ + τd − Cν − Dν − G, ż."""
    tau, z_dot = controller.evaluate(eta, nu, z, *ref(t))
    if tau_d is not None:
        tau = tau + tau_d
    nu_dot = np.linalg.solve(plant.M, tau - plant.C(nu) @ nu - plant.D(nu) @ nu - plant.G(eta))
    return kin.J(eta) @ nu, nu_dot, z_dot


def along(x, x_dot, h):
    return tuple(a + h * b for a, b in zip(x, x_dot, strict=True))


@pytest.mark.parametrize("integral", [False, True])
@pytest.mark.parametrize("plant_name", list(PLANTS))
def test_backstepping_virtual_velocity_derivative_matches_finite_differences(plant_name,
                                                                             integral):
    plant = PLANTS[plant_name]()
    rng = np.random.default_rng(11)
    ctrl = backstepping(plant, rng, integral)
    n = plant.n
    for _ in range(N_STATES):
        ref = Reference(rng, n)
        t = rng.uniform(0, 50)
        eta, nu, z = random_state(rng, n)
        z = z if integral else z[:0]
        x = (eta, nu, z)
        x_dot = flow(ctrl, plant, ref, t, *x)

        def nu_r(h, x=x, x_dot=x_dot, ref=ref, t=t):
            return ctrl.virtual_velocity(*along(x, x_dot, h), *ref(t + h))[0]

        fd = (nu_r(FD_STEP) - nu_r(-FD_STEP)) / (2 * FD_STEP)
        analytic = ctrl.virtual_velocity(*x, *ref(t))[1]
        np.testing.assert_allclose(analytic, fd, rtol=0, atol=FD_RTOL * max(1, np.abs(fd).max()))


def V_dot(ctrl, plant, ref, t, x, tau_d=None):
    x_dot = flow(ctrl, plant, ref, t, *x, tau_d=tau_d)

    def V(h):
        return ctrl.energy(*along(x, x_dot, h), *ref(t + h)[:2])

    return (V(FD_STEP) - V(-FD_STEP)) / (2 * FD_STEP)


@pytest.mark.parametrize("integral", [False, True])
@pytest.mark.parametrize("plant_name", list(PLANTS))
def test_backstepping_lyapunov_function_decreases(plant_name, integral):
    """V̇ = −s_νᵀ(D(ν) + JᵀK_dJ)s_ν − eᵀK_pΛe ≤ 0 at random states (no disturbance)."""
    plant = PLANTS[plant_name]()
    rng = np.random.default_rng(12)
    ctrl = backstepping(plant, rng, integral)
    g = ctrl.gains
    for _ in range(N_STATES):
        ref = Reference(rng, plant.n)
        t = rng.uniform(0, 50)
        eta, nu, z = random_state(rng, plant.n)
        x = (eta, nu, z if integral else z[:0])
        _, _, s, e = ctrl.virtual_velocity(*x, *ref(t))
        J = kin.J(eta)
        s_nu = kin.J_inv(eta) @ s
        a = s_nu @ plant.D(nu) @ s_nu + s_nu @ J.T @ g.K_d @ J @ s_nu
        b = e @ g.K_p @ g.Lambda @ e
        measured = V_dot(ctrl, plant, ref, t, x)
        assert measured == pytest.approx(-a - b, abs=V_DOT_RTOL * (a + b))
        assert measured < 0.0


class _DroppedCoriolis(BacksteppingController):
    """A deliberately broken law: C(ν)ν_r left out of τ (the term that makes Ṁ* − 2C* skew
    work); V̇ then has a term s_νᵀ C(ν) ν_r of either sign."""

    def evaluate(self, eta, nu, z, eta_ref, eta_ref_dot, eta_ref_ddot):
        tau, z_dot = super().evaluate(eta, nu, z, eta_ref, eta_ref_dot, eta_ref_ddot)
        nu_r = self.virtual_velocity(eta, nu, z, eta_ref, eta_ref_dot, eta_ref_ddot)[0]
        return tau - self.plant.C(nu) @ nu_r, z_dot


@pytest.mark.parametrize("plant_name", list(PLANTS))
def test_a_broken_backstepping_law_fails_the_lyapunov_test(plant_name):
    plant = PLANTS[plant_name]()
    rng = np.random.default_rng(13)
    good = backstepping(plant, rng, False)
    bad = _DroppedCoriolis(plant, good.gains)
    increases = 0
    for _ in range(N_STATES):
        ref = Reference(rng, plant.n)
        t = rng.uniform(0, 50)
        eta, nu, _ = random_state(rng, plant.n)
        nu = 5 * nu  # fast enough that C(ν)ν_r matters against the damping
        increases += V_dot(bad, plant, ref, t, (eta, nu, nu[:0])) > 0.0
    assert increases > 0


def test_pid_poles_of_the_linearized_surge_axis():
    """At ψ = 0, rest, reference at rest: surge obeys m ẍ + d ẋ = −K_p x − K_d ẋ − K_i z,
    ż = x, so its poles are the roots of m s³ + (d + K_d) s² + K_p s + K_i."""
    plant = PaperPlant3()
    gains = PidGains.from_diagonals(K_p=[400.0, 500.0, 200.0], K_d=[600.0, 800.0, 300.0],
                                    K_i=[40.0, 50.0, 10.0])
    ctrl = PidController(plant, gains)
    zero = np.zeros(3)

    def ref(t):
        return zero, zero, zero

    def f(x):
        eta_dot, nu_dot, z_dot = flow(ctrl, plant, ref, 0.0, x[:3], x[3:6], x[6:])
        return np.concatenate([eta_dot, nu_dot, z_dot])

    h = 1e-6
    A = np.column_stack([(f(h * e) - f(-h * e)) / (2 * h) for e in np.eye(9)])
    surge = [0, 3, 6]  # x, u, z_x: decoupled from sway/yaw at the origin
    assert np.abs(A[np.ix_(surge, [1, 2, 4, 5, 7, 8])]).max() == 0.0
    poles = np.sort_complex(np.linalg.eigvals(A[np.ix_(surge, surge)]))
    m, d = plant.M[0, 0], plant.D(zero)[0, 0]
    roots = np.sort_complex(np.roots([m, d + gains.K_d[0, 0], gains.K_p[0, 0], gains.K_i[0, 0]]))
    np.testing.assert_allclose(poles, roots, rtol=0, atol=POLE_RTOL * np.abs(roots).max())
    assert np.all(roots.real < 0)  # these gains are stable (Routh: (d + K_d) K_p > m K_i)
    # All nine closed-loop poles: the surge cubic's roots are among them.
    all_poles = np.linalg.eigvals(A)
    for r in roots:
        assert np.min(np.abs(all_poles - r)) <= POLE_RTOL * np.abs(roots).max()


def test_pid_feed_forward_and_restoring_compensation():
    plant = TestPlant6(seed=4)
    rng = np.random.default_rng(14)
    gains = PidGains.from_diagonals(K_p=np.full(6, 10.0), K_d=np.full(6, 20.0),
                                    K_i=np.full(6, 1.0), feed_forward=True)
    ctrl = PidController(plant, gains)
    ref = Reference(rng, 6)
    eta, nu, z = random_state(rng, 6)
    tau, z_dot = ctrl.evaluate(eta, nu, z, *ref(3.0))
    eta_ref, eta_ref_dot, eta_ref_ddot = ref(3.0)
    J = kin.J(eta)
    expected = (plant.G(eta) - J.T @ (10 * (eta - eta_ref) + 20 * (J @ nu - eta_ref_dot) + z)
                + plant.M @ kin.J_inv(eta) @ eta_ref_ddot)
    np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    np.testing.assert_array_equal(z_dot, eta - eta_ref)


def test_pid_anti_windup_stops_only_the_winding_axes():
    ctrl = PidController(PaperPlant3(), PidGains.from_diagonals([1, 1, 1], [1, 1, 1], [1, 1, 1]))
    e, z = np.array([0.5, -0.5, 0.2]), np.array([1.0, 1.0, -1.0])
    np.testing.assert_array_equal(ctrl.integrator_rate(e, z, False, np.zeros(3)), e)
    np.testing.assert_array_equal(ctrl.integrator_rate(e, z, True, np.zeros(3)), [0.0, -0.5, 0.2])


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: PidGains.from_diagonals([1, -1, 1], [1, 1, 1], [0, 0, 0]), "K_p"),
        (lambda: PidGains.from_diagonals([1, 1, 1], [1, 0, 1], [0, 0, 0]), "K_d"),
        (lambda: PidGains.from_diagonals([1, 1, 1], [1, 1, 1], [0, -1, 0]), "K_i"),
        (lambda: PidGains.from_diagonals([1, 1, np.inf], [1, 1, 1], [0, 0, 0]), "K_p"),
        (lambda: BacksteppingGains.from_diagonals([0, 1, 1], [1, 1, 1], [1, 1, 1]), "Lambda"),
        (lambda: BacksteppingGains(np.diag([1.0, 2, 3]), np.eye(3),
                                   np.array([[2.0, 1, 0], [1, 2, 0], [0, 0, 2]])), "K_p"),
    ],
)
def test_bad_baseline_gains_name_the_matrix(make, name):
    with pytest.raises(GainError) as exc:
        make()
    assert exc.value.matrix == name
