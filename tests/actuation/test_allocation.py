"""Tests of marine_pbc.actuation.allocation: round trips, box-constrained optimality, min norm."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import lsq_linear, minimize

from marine_pbc.actuation.allocation import Allocator
from marine_pbc.errors import AllocationError

ROUND_TRIP_RTOL = 1e-12
"""B (B⁺ τ) = τ holds to rounding: ε·cond(B)·‖τ‖ with cond(B) < 10 here."""

KKT_TOL = 1e-8
"""Gradient tolerance Bᵀ(Bu − τ) relative to ‖B‖(‖τ‖ + ‖B‖‖u‖): the solver
stops at 1e-11 relative; 1e-8 is loose enough for rounding, tight enough to
catch a wrong active set (gradients of order 1 or more)."""

LSQ_SOLVER_TOL = 1e-12
"""Stopping tolerance of the scipy.optimize.lsq_linear oracle (BVLS): as tight as it
usefully goes in double precision, so its optimum is exact to ≈ 1e-12 relative."""

COST_TOL = 1e-8
"""Residual norms are compared with lsq_linear (run at LSQ_SOLVER_TOL) relative to
1 + ‖τ‖; both are exact optima, so they agree to ≈ 1e-12 relative."""

ORACLE_TOL = 1e-9
"""The exact enumeration oracle and the active-set solver agree to rounding
(≈ 1e-13 observed); 1e-9 [N] is far below any physically meaningful thrust."""

SLSQP_FTOL = 1e-14
"""Stopping tolerance (ftol) of the SLSQP minimum-norm oracle: near the double-precision
resolution of ½‖u‖², so SLSQP iterates until it stalls on rounding (or maxiter)."""

SLSQP_TOL = 1e-6
"""SLSQP (ftol SLSQP_FTOL) meets its equality constraint only to ≈ 1e-9; the
minimum-norm comparison allows 1e-6 [N] of slack for its inaccuracy."""

SLSQP_MINIMISER_TOL = 1e-4
"""[N] ours vs SLSQP's minimiser: ½‖u‖² is strongly convex, so the min-norm u is unique,
but SLSQP only approximates it (observed ≈ 4e-9 N); 1e-4 N is generous slack for an
iterative solver yet far below any thrust that matters."""

BOUND_TOL = 1e-9
"""An entry within 1e-9 N of a limit counts as on it (rounding of u₁ + N y)."""

ORACLE_TIE_RTOL = 1e-9
"""Enumerated candidates whose residuals agree to this (relative to 1 + cost) tie, and
the smaller norm wins: the pinv-based residuals carry rounding ≈ 1e-14 relative."""

FEASIBLE_RESIDUAL = 1e-9
"""τ counts as attainable when the box optimum from lsq_linear leaves a residual
‖B u − τ‖/(1 + ‖τ‖) at most this: for attainable τ that residual is rounding and
solver error only (LSQ_SOLVER_TOL); the allocator's own FEASIBLE_RTOL is 1e-9 too,
on a slightly different scale (‖τ‖ + ‖B‖‖u‖)."""

UNDECIDABLE_RESIDUAL = 1e-6
"""τ whose optimal residual lies in (FEASIBLE_RESIDUAL, this) are too close to the edge
of the attainable set for the two tolerances to agree, so the test skips them."""

EXACT_TOL = 1e-12
"""[N] hand-solvable allocations (small integer B and τ, entries ≤ 40 N) are
reproduced to rounding (a few ulps, ≈ 1e-14 N)."""

N_RANDOM = 240
"""Random τ per optimality test (the brief asks for at least 200)."""

LIMITS_4 = np.array([[-40.0, 50.0]] * 4)
"""Plausible thruster limits [N]: weaker in reverse than forward."""

LIMITS_8 = np.array([[-40.0, 50.0]] * 8)


def x_layout_3x4() -> np.ndarray:
    """Planar X layout: thrusters at (±0.5, ±0.35) m, angled ±45°.

    Column i is [cos αᵢ, sin αᵢ, xᵢ sin αᵢ − yᵢ cos αᵢ] (surge, sway, yaw moment).
    """
    pos = [(0.5, 0.35), (0.5, -0.35), (-0.5, 0.35), (-0.5, -0.35)]
    ang = np.deg2rad([-45.0, 45.0, 45.0, -45.0])
    return np.array(
        [
            np.cos(ang),
            np.sin(ang),
            [x * math.sin(a) - y * math.cos(a) for (x, y), a in zip(pos, ang, strict=True)],
        ]
    )


def vectored_6x8() -> np.ndarray:
    """6-DOF vectored layout: the X layout above plus four vertical thrusters."""
    cols = []
    pos = [(0.5, 0.35), (0.5, -0.35), (-0.5, 0.35), (-0.5, -0.35)]
    for (x, y), a in zip(pos, np.deg2rad([-45.0, 45.0, 45.0, -45.0]), strict=True):
        e = np.array([math.cos(a), math.sin(a), 0.0])
        cols.append(np.r_[e, np.cross([x, y, 0.0], e)])
    for x, y in [(0.4, 0.3), (0.4, -0.3), (-0.4, 0.3), (-0.4, -0.3)]:
        e = np.array([0.0, 0.0, 1.0])
        cols.append(np.r_[e, np.cross([x, y, -0.1], e)])
    return np.array(cols).T


def random_taus(B: np.ndarray, limits: np.ndarray, rng: np.random.Generator, count: int):
    """Mix of reachable τ (B u, u in the box: often B⁺τ outside it) and random τ."""
    n, m = B.shape
    out = []
    for k in range(count):
        if k % 2 == 0:
            out.append(B @ rng.uniform(limits[:, 0], limits[:, 1]))
        else:
            out.append(rng.normal(size=n) * rng.choice([5.0, 30.0, 80.0, 200.0, 500.0]))
    return out


def lexicographic_oracle(B, lo, hi, tau):
    """Exact min-norm minimiser of ‖Bu − τ‖ over the box by enumeration.

    For every assignment of each thruster to {lower bound, free, upper bound},
    the free entries take the min-norm least-squares solution; the optimum is
    the in-box candidate with least residual, then least norm (the optimum's
    own pattern reproduces it exactly).
    """
    m = B.shape[1]
    best = None
    for pattern in itertools.product((-1, 0, 1), repeat=m):
        pattern = np.array(pattern)
        u = np.where(pattern < 0, lo, np.where(pattern > 0, hi, 0.0))
        free = pattern == 0
        if free.any():
            u[free] = np.linalg.pinv(B[:, free]) @ (tau - B[:, ~free] @ u[~free])
        if np.any(u < lo - BOUND_TOL) or np.any(u > hi + BOUND_TOL):
            continue
        cost = float(np.linalg.norm(B @ u - tau))
        norm = float(np.linalg.norm(u))
        tol = ORACLE_TIE_RTOL * (1.0 + cost)
        if best is None or cost < best[0] - tol or (abs(cost - best[0]) <= tol and norm < best[1]):
            best = (cost, norm, u)
    assert best is not None
    return best[2]


def assert_kkt(B, lo, hi, tau, u):
    """First-order optimality of min ‖Bu − τ‖² on the box."""
    assert np.all(u >= lo) and np.all(u <= hi)
    g = B.T @ (B @ u - tau)
    nb = np.linalg.norm(B, 2)
    tol = KKT_TOL * nb * (np.linalg.norm(tau) + nb * np.linalg.norm(u))
    at_lo = u <= lo + BOUND_TOL
    at_hi = u >= hi - BOUND_TOL
    free = ~(at_lo | at_hi)
    assert np.all(np.abs(g[free]) <= tol), g
    assert np.all(g[at_lo] >= -tol), g  # increasing u_i would not help
    assert np.all(g[at_hi] <= tol), g  # decreasing u_i would not help


@pytest.fixture(params=["3x4", "6x8"])
def layout(request):
    if request.param == "3x4":
        return x_layout_3x4(), LIMITS_4
    return vectored_6x8(), LIMITS_8


def test_layouts_have_full_rank(layout):
    B, _ = layout
    assert np.linalg.matrix_rank(B) == B.shape[0]


# ------------------------------------------------------------------ ideal thrusters


@pytest.mark.parametrize("mode", ["pseudo_inverse", "saturate"])
def test_ideal_thrusters_round_trip(layout, mode):
    B, _ = layout
    alloc = Allocator(B, None, mode)
    rng = np.random.default_rng(1)
    pinv = np.linalg.pinv(B)
    for _ in range(N_RANDOM):
        tau = rng.normal(size=B.shape[0]) * 300.0
        u, feasible = alloc.allocate(tau)
        assert feasible
        np.testing.assert_allclose(B @ u, tau, rtol=0, atol=ROUND_TRIP_RTOL * np.linalg.norm(tau))
        np.testing.assert_allclose(u, pinv @ tau, rtol=0, atol=ROUND_TRIP_RTOL * 1e3)


def test_within_limits_uses_pseudo_inverse_in_both_modes(layout):
    B, limits = layout
    rng = np.random.default_rng(2)
    pinv = np.linalg.pinv(B)
    a_pi = Allocator(B, limits, "pseudo_inverse")
    a_sat = Allocator(B, limits, "saturate")
    for _ in range(N_RANDOM):
        tau = B @ rng.uniform(-5.0, 5.0, B.shape[1])  # small: B⁺τ well inside the box
        for alloc in (a_pi, a_sat):
            u, feasible = alloc.allocate(tau)
            assert feasible
            np.testing.assert_allclose(u, pinv @ tau, atol=ROUND_TRIP_RTOL * 1e3)
            np.testing.assert_allclose(B @ u, tau, atol=ROUND_TRIP_RTOL * 1e3)


def test_pseudo_inverse_mode_does_not_clip():
    B, limits = x_layout_3x4(), LIMITS_4
    alloc = Allocator(B, limits, "pseudo_inverse")
    tau = np.array([400.0, 0.0, 0.0])
    u, feasible = alloc.allocate(tau)
    np.testing.assert_allclose(u, np.linalg.pinv(B) @ tau, rtol=ROUND_TRIP_RTOL)
    assert np.any(u > limits[:, 1])
    assert not feasible
    # the unclipped command would reach τ
    np.testing.assert_allclose(B @ u, tau, rtol=ROUND_TRIP_RTOL)


# ------------------------------------------------------------------ saturation


def test_saturate_is_box_least_squares_optimum(layout):
    """Limits respected, KKT holds, and the residual equals scipy's lsq_linear."""
    B, limits = layout
    lo, hi = limits[:, 0], limits[:, 1]
    alloc = Allocator(B, limits, "saturate")
    rng = np.random.default_rng(3)
    n_saturated = 0
    for tau in random_taus(B, limits, rng, N_RANDOM):
        u, _ = alloc.allocate(tau)
        assert_kkt(B, lo, hi, tau, u)
        ref = lsq_linear(B, tau, bounds=(lo, hi), method="bvls", tol=LSQ_SOLVER_TOL)
        # the optimal B u is unique (projection onto a convex set), u need not be
        np.testing.assert_allclose(B @ u, B @ ref.x, atol=COST_TOL * (1.0 + np.linalg.norm(tau)))
        n_saturated += bool(np.any(alloc.at_limit(u)))
    assert n_saturated > N_RANDOM // 3  # the test exercised the constrained path


def test_saturate_matches_exact_oracle_3x4():
    """Minimum-norm choice among minimisers, against exhaustive enumeration."""
    B, limits = x_layout_3x4(), LIMITS_4
    lo, hi = limits[:, 0], limits[:, 1]
    alloc = Allocator(B, limits, "saturate")
    rng = np.random.default_rng(4)
    for tau in random_taus(B, limits, rng, N_RANDOM):
        u, _ = alloc.allocate(tau)
        np.testing.assert_allclose(u, lexicographic_oracle(B, lo, hi, tau), atol=ORACLE_TOL)


def test_saturate_minimum_norm_6x8_against_slsqp():
    """Among all u with the same (optimal) B u, ours has the least norm."""
    B, limits = vectored_6x8(), LIMITS_8
    lo, hi = limits[:, 0], limits[:, 1]
    alloc = Allocator(B, limits, "saturate")
    rng = np.random.default_rng(5)
    checked = 0
    for tau in random_taus(B, limits, rng, 60):
        u, _ = alloc.allocate(tau)
        b_star = B @ u
        res = minimize(
            lambda v: 0.5 * v @ v,
            np.clip(rng.uniform(lo, hi), lo, hi),
            jac=lambda v: v,
            constraints=[{"type": "eq", "fun": lambda v, b=b_star: B @ v - b, "jac": lambda v: B}],
            bounds=list(zip(lo, hi, strict=True)),
            method="SLSQP",
            options={"ftol": SLSQP_FTOL, "maxiter": 500},
        )
        if not res.success:
            continue
        checked += 1
        assert np.linalg.norm(u) <= np.linalg.norm(res.x) + SLSQP_TOL
        np.testing.assert_allclose(u, res.x, atol=SLSQP_MINIMISER_TOL)  # the minimiser is unique
    assert checked > 40


def test_feasible_flag(layout):
    B, limits = layout
    lo, hi = limits[:, 0], limits[:, 1]
    alloc = Allocator(B, limits, "saturate")
    rng = np.random.default_rng(6)
    n_true = n_false = 0
    for tau in random_taus(B, limits, rng, N_RANDOM):
        ref = lsq_linear(B, tau, bounds=(lo, hi), method="bvls", tol=LSQ_SOLVER_TOL)
        residual = np.linalg.norm(B @ ref.x - tau) / (1.0 + np.linalg.norm(tau))
        if FEASIBLE_RESIDUAL < residual < UNDECIDABLE_RESIDUAL:
            continue  # too close to the boundary of the attainable set to call
        u, feasible = alloc.allocate(tau)
        assert feasible == (residual <= FEASIBLE_RESIDUAL)
        if feasible:
            n_true += 1
            np.testing.assert_allclose(
                B @ u, tau, atol=FEASIBLE_RESIDUAL * (1.0 + np.linalg.norm(tau))
            )
        else:
            n_false += 1
    assert n_true > 50 and n_false > 50


def test_rank_deficient_matrix_and_fixed_thruster():
    """Parallel surge thrusters, a thruster fixed at 0 N, then a rank-2 matrix (n = 3)."""
    B = np.array([[1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 0.5, -0.5]])
    limits = np.array([[-30.0, 30.0], [-30.0, 30.0], [-20.0, 20.0], [0.0, 0.0]])
    lo, hi = limits[:, 0], limits[:, 1]
    alloc = Allocator(B, limits, "saturate")
    assert alloc.rank == 3
    rng = np.random.default_rng(7)
    for tau in random_taus(B, limits, rng, 80):
        u, _ = alloc.allocate(tau)
        assert u[3] == 0.0
        np.testing.assert_allclose(u, lexicographic_oracle(B, lo, hi, tau), atol=ORACLE_TOL)
    # surge split equally (minimum norm) between the parallel thrusters
    u, feasible = alloc.allocate([40.0, 0.0, 0.0])
    np.testing.assert_allclose(u, [20.0, 20.0, 0.0, 0.0], atol=EXACT_TOL)
    assert feasible

    B2 = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 2.0]])  # rank 2
    a2 = Allocator(B2, None, "saturate")
    assert a2.rank == 2
    u, feasible = a2.allocate([2.0, 1.0, 2.0])  # in range(B2)
    assert feasible
    np.testing.assert_allclose(u, [1.0, 1.0, 1.0], atol=EXACT_TOL)
    u, feasible = a2.allocate([2.0, 1.0, 0.0])  # not in range: least squares
    assert not feasible
    np.testing.assert_allclose(u, np.linalg.pinv(B2) @ [2.0, 1.0, 0.0], atol=EXACT_TOL)
    limits2 = np.array([[-0.5, 0.5]] * 3)
    a3 = Allocator(B2, limits2, "saturate")
    for tau in random_taus(B2, limits2, rng, 60):
        u, _ = a3.allocate(tau)
        np.testing.assert_allclose(
            u, lexicographic_oracle(B2, limits2[:, 0], limits2[:, 1], tau), atol=ORACLE_TOL
        )


def test_one_sided_infinite_limits():
    B = x_layout_3x4()
    limits = np.array([[-np.inf, 50.0], [-40.0, np.inf], [-40.0, 50.0], [-np.inf, np.inf]])
    alloc = Allocator(B, limits, "saturate")
    rng = np.random.default_rng(8)
    for _ in range(50):
        tau = rng.normal(size=3) * 200.0
        u, _ = alloc.allocate(tau)
        assert_kkt(B, limits[:, 0], limits[:, 1], tau, u)


def test_at_limit_and_fresh_arrays():
    B, limits = x_layout_3x4(), LIMITS_4
    alloc = Allocator(B, limits, "saturate")
    u, feasible = alloc.allocate([400.0, 0.0, 0.0])
    assert not feasible
    mask = alloc.at_limit(u)
    assert mask.dtype == bool and mask.shape == (4,) and mask.any()
    assert not Allocator(B).at_limit(u).any()
    u[:] = 1e6  # returned arrays are the caller's
    u2, _ = alloc.allocate([400.0, 0.0, 0.0])
    assert np.all(u2 <= limits[:, 1])
    assert not alloc.B.flags.writeable and not alloc.B_pinv.flags.writeable


# ------------------------------------------------------------------ errors


@pytest.mark.parametrize(
    "args",
    [
        (np.ones(3), None, "pseudo_inverse"),  # 1-D matrix
        (np.zeros((3, 0)), None, "pseudo_inverse"),
        (np.array([[1.0, np.nan], [0.0, 1.0]]), None, "pseudo_inverse"),
        (np.eye(3), np.zeros((2, 2)), "saturate"),  # wrong limit shape
        (np.eye(3), np.array([[0, 1], [2, 1], [0, 1]]), "saturate"),  # min > max
        (np.eye(3), np.array([[0, 1], [np.nan, 1], [0, 1]]), "saturate"),
        (np.eye(3), np.array([[0, 1], [np.inf, np.inf], [0, 1]]), "saturate"),
        (np.eye(3), None, "clip"),  # unknown mode
        ("not a matrix", None, "pseudo_inverse"),
    ],
)
def test_bad_setup_raises_allocation_error(args):
    with pytest.raises(AllocationError):
        Allocator(*args)


@pytest.mark.parametrize(
    "tau", [np.zeros(4), np.zeros((3, 1)), [np.nan, 0.0, 0.0], [np.inf, 0.0, 0.0]]
)
def test_bad_tau_raises_allocation_error(tau):
    for mode in ("pseudo_inverse", "saturate"):
        with pytest.raises(AllocationError):
            Allocator(x_layout_3x4(), LIMITS_4, mode).allocate(tau)
