"""The native fast path's stages, one at a time, against numpy at random states.

The C library exports its callback's stages (``_mpbc.h``): the control law, the energy and
the after-allocation hook of the controller table, and the body-frame water force. Each is
compared here with its numpy oracle (:class:`~marine_pbc.control.ida_pbc.IdaPbcController`,
:class:`~marine_pbc.control.pid.PidController`,
:class:`~marine_pbc.control.backstepping.BacksteppingController`,
:mod:`marine_pbc.physics.hydrodynamics`) at seeded random states, planar and 6 DOF, so that a wrong
term shows up at its stage instead of only as a drift of a 60 s trajectory.  The C context
is configured by the fast path itself (a :class:`~marine_pbc.sim.native.fast.FastSimulator`
built from a bundled scenario), not by hand.
"""

from __future__ import annotations

import copy
import ctypes

import numpy as np
import pytest
import yaml
from conftest import SCENARIOS

from marine_pbc.physics import hydrodynamics as hd
from marine_pbc.physics.joints import E_dot_qdot
from marine_pbc.runner import build
from marine_pbc.scenario import scenario_from_data
from marine_pbc.sim.native import _native
from marine_pbc.sim.native.fast import FastSimulator

pytestmark = pytest.mark.skipif(
    _native.compiler() is None,
    reason="no C compiler (cc/gcc or $CC): the fast path cannot be built",
)

STAGE_RTOL = 1e-14
"""C stage vs numpy, relative to the largest |entry| of the numpy result (at least 1).
The C code does the same operations in the same order as the numpy expressions, but
numpy's matrix-vector products go through BLAS (OpenBLAS), which sums a row in another
order: a 6×6 ``A @ x`` differs from the left-to-right sum in ~98 % of random draws.  So
the stages agree to rounding, not bit for bit (largest difference measured: 1.1e-15
relative, PID 6 DOF); a wrong term or sign is O(1)."""

DRAWS = 200
"""Random states per case."""

SEED = 20261218


def _data(file: str, kind: str | None = None, **gains) -> dict:
    data = copy.deepcopy(yaml.safe_load((SCENARIOS / file).read_text()))
    if kind is not None:
        ctrl = {k: v for k, v in data["controller"].items() if k not in ("gains", "type")}
        data["controller"] = {**ctrl, "type": kind, "gains": gains}
    return data


def _fast(data: dict, file: str) -> FastSimulator:
    setup = build(scenario_from_data(data, SCENARIOS / file), fast=True)
    assert isinstance(setup.simulator, FastSimulator), setup.reason
    return setup.simulator


def _p(a: np.ndarray):
    return a.ctypes.data_as(_native._D)


def _vec(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=float)


def _draw_state(rng: np.random.Generator, n: int):
    """(η, ν, ζ, η*, η̇*, η̈*, d̄) of a vehicle in normal operation (pitch away from ±90°)."""
    if n == 3:
        eta = np.concatenate([rng.uniform(-5, 5, 2), rng.uniform(-8, 8, 1)])
        nu = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-0.5, 0.5, 1)])
        eta_ref = eta + np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 1)])
    else:
        eta = np.concatenate([rng.uniform(-5, 5, 3), rng.uniform(-0.6, 0.6, 1),
                              rng.uniform(-1.0, 1.0, 1), rng.uniform(-8, 8, 1)])
        nu = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-0.5, 0.5, 3)])
        eta_ref = eta + np.concatenate([rng.uniform(-2, 2, 3), rng.uniform(-0.3, 0.3, 3)])
    zeta = rng.uniform(-3, 3, n)
    eta_ref_dot = rng.uniform(-0.5, 0.5, n)
    eta_ref_ddot = rng.uniform(-0.2, 0.2, n)
    d_bar = rng.uniform(-20, 20, n)
    return eta, nu, zeta, eta_ref, eta_ref_dot, eta_ref_ddot, d_bar


def c_law(sim: FastSimulator, eta, nu, z, eta_ref, eta_ref_dot, eta_ref_ddot, ctx=None):
    """(status, τ, ζ̇) of ``mpbc_control_law`` with the simulator's context."""
    n = sim.n
    ref = _vec(np.concatenate([eta_ref, eta_ref_dot, eta_ref_ddot]))
    tau, zdot = np.zeros(n), np.zeros(n)
    eta, nu, z = _vec(eta), _vec(nu), _vec(z)
    ctx = sim._ctx if ctx is None else ctx
    status = sim._native.lib.mpbc_control_law(ctypes.addressof(ctx), _p(eta), _p(nu), _p(z),
                                              _p(ref), _p(tau), _p(zdot))
    return status, tau, zdot


def c_energy(sim: FastSimulator, eta, nu, z, eta_ref, eta_ref_dot, d_bar, ctx=None) -> float:
    ref = _vec(np.concatenate([eta_ref, eta_ref_dot, np.zeros(sim.n)]))
    eta, nu, z, d_bar = _vec(eta), _vec(nu), _vec(z), _vec(d_bar)
    ctx = sim._ctx if ctx is None else ctx
    return sim._native.lib.mpbc_control_energy(ctypes.addressof(ctx), _p(eta), _p(nu), _p(z),
                                               _p(ref), _p(d_bar))


def assert_close(c: np.ndarray, py: np.ndarray, scale: float, what: str) -> None:
    err = np.abs(c - py).max(initial=0.0)
    assert err <= STAGE_RTOL * max(scale, 1.0), f"{what}: |C − numpy| = {err:.3g}, {scale=:.3g}"


CONTROLLER_CASES = [
    ("paper_circle.yaml", None, {}),
    ("helix_6dof.yaml", None, {}),
    ("paper_circle.yaml", "pid", {}),
    ("paper_circle.yaml", "pid", {"feed_forward": True}),
    ("helix_6dof.yaml", "pid", {"feed_forward": True}),
    ("paper_circle.yaml", "backstepping", {}),
    ("paper_circle.yaml", "backstepping", {"integral": True}),
    ("helix_6dof.yaml", "backstepping", {}),
    ("helix_6dof.yaml", "backstepping", {"integral": True}),
]


@pytest.mark.parametrize("file, kind, gains", CONTROLLER_CASES)
def test_control_law_and_energy_equal_numpy(file, kind, gains):
    """τ, ζ̇ (IDA-PBC (39)-(40), PID, backstepping) and the energy (H_d (42) with α (49),
    backstepping's V, PID's NaN) of the C controller table equal the numpy controller's at
    random states, planar and 6 DOF."""
    sim = _fast(_data(file, kind, **gains), file)
    ctrl, n = sim.hook.controller, sim.n
    assert sim._ctx.ctrl_type == {None: 0, "pid": 1, "backstepping": 2}[kind]
    rng = np.random.default_rng(SEED)
    worst = 0.0
    for _ in range(DRAWS):
        eta, nu, zeta, er, erd, erdd, d_bar = _draw_state(rng, n)
        z_py = zeta[: ctrl.n_states] if kind else zeta
        z_c = zeta if ctrl.n_states else np.zeros(n)
        tau_py, zdot_py = ctrl.evaluate(eta, nu, z_py, er, erd, erdd)
        status, tau_c, zdot_c = c_law(sim, eta, nu, z_c, er, erd, erdd)
        assert status == _native.Status.OK
        scale = np.abs(tau_py).max()
        assert_close(tau_c, tau_py, scale, "tau")
        if len(zdot_py):
            assert_close(zdot_c, zdot_py, np.abs(zdot_py).max(), "zeta_dot")
        else:  # no integral state: C writes zeros
            assert np.all(zdot_c == 0.0)
        worst = max(worst, np.abs(tau_c - tau_py).max() / max(scale, 1.0))
        H_py = ctrl.energy(eta, nu, z_py, er, erd, d_bar)
        H_c = c_energy(sim, eta, nu, z_c, er, erd, d_bar)
        if kind == "pid":
            assert np.isnan(H_py) and np.isnan(H_c)
        else:
            assert abs(H_c - H_py) <= STAGE_RTOL * max(abs(H_py), 1.0), (H_c, H_py)
    print(f"{file} {kind or 'ida_pbc'} {gains}: worst relative tau difference {worst:.3g}")


def test_ida_pbc_singular_pitch_is_reported():
    """6 DOF: a measured pitch within the singularity margin of ±90° gives ST_SINGULAR
    (the numpy controller raises SingularityError there)."""
    sim = _fast(_data("helix_6dof.yaml"), "helix_6dof.yaml")
    n = sim.n
    eta = np.array([0.0, 0.0, 0.0, 0.0, np.pi / 2 - 0.01, 0.0])
    status, _, _ = c_law(sim, eta, np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
                         np.zeros(n))
    assert status == _native.Status.SINGULAR
    with pytest.raises(Exception, match="singularity margin"):
        sim.hook.controller.evaluate(eta, np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
                                     np.zeros(n))


def test_unknown_controller_type_is_a_status_not_another_law():
    """A ctrl_type that is no row of the controller table gives ST_CONTROLLER and a NaN
    energy (before the table, it silently ran IDA-PBC)."""
    sim = _fast(_data("paper_circle.yaml"), "paper_circle.yaml")
    n = sim.n
    ctx = _native.Ctx.from_buffer_copy(sim._ctx)
    for known in _native.ControllerType:  # every member has a row
        ctx.ctrl_type = int(known)
        status, _, _ = c_law(sim, np.zeros(n), np.zeros(n), np.zeros(n), np.ones(n),
                             np.zeros(n), np.zeros(n), ctx=ctx)
        assert status == _native.Status.OK, known
    ctx.ctrl_type = max(int(t) for t in _native.ControllerType) + 1
    status, _, _ = c_law(sim, np.zeros(n), np.zeros(n), np.zeros(n), np.ones(n), np.zeros(n),
                         np.zeros(n), ctx=ctx)
    assert status == _native.Status.CONTROLLER
    assert np.isnan(c_energy(sim, np.zeros(n), np.zeros(n), np.zeros(n), np.ones(n),
                             np.zeros(n), np.zeros(n), ctx=ctx))


def test_pid_after_allocation_hook_equals_integrator_rate():
    """PID's after-allocation hook (conditional-integration anti-windup) equals
    PidController.integrator_rate with ``saturated = not feasible`` of the numpy allocator,
    at random states under saturating thrusters; both branches (saturated or not) occur."""
    file = "station_keeping_saturation.yaml"
    sim = _fast(_data(file, "pid", K_p=[2000, 2000, 400], anti_windup=True), file)
    ctrl, alloc, n = sim.hook.controller, sim.hook.allocator, sim.n
    lib, rng = sim._native.lib, np.random.default_rng(SEED)
    seen = set()
    for _ in range(DRAWS):
        eta, nu, zeta, er, erd, erdd, _ = _draw_state(rng, n)
        k = rng.choice([1e-3, 1.0])  # near the reference (feasible) or far (saturated)
        eta, nu, zeta, erd, erdd = er + k * (eta - er), k * nu, k * zeta, k * erd, k * erdd
        tau, zdot = ctrl.evaluate(eta, nu, zeta, er, erd, erdd)
        u, feasible = alloc.allocate(tau)
        want = ctrl.integrator_rate(zdot, zeta, not feasible, eta)
        got, tau, u, zeta = _vec(zdot).copy(), _vec(tau), _vec(u), _vec(zeta)
        lib.mpbc_control_after_allocation(ctypes.addressof(sim._ctx), _p(tau), _p(u),
                                          _p(zeta), _p(got))
        assert np.array_equal(got, want), (got, want, feasible)  # selection: exact
        seen.add(bool(feasible))
    assert seen == {True, False}


# ------------------------------------------------------------------------ water force

WATER_CASES = [("paper_circle_current.yaml", True), ("paper_circle.yaml", False),
               ("helix_6dof.yaml", True), ("helix_6dof.yaml", False),
               ("bluerov2_station_keeping_current.yaml", True)]


def c_water_force(sim: FastSimulator, R, nu6, cur) -> np.ndarray:
    fb = np.zeros(6)
    R, nu6 = _vec(R), _vec(nu6)
    cur_p = None if cur is None else _p(_vec(cur))
    sim._native.lib.mpbc_water_force(ctypes.addressof(sim._ctx), _p(R), _p(nu6), cur_p, _p(fb))
    return fb


@pytest.mark.parametrize("file, current", WATER_CASES)
def test_water_force_equals_numpy_hydrodynamics(file, current):
    """The callback's body-frame water force −M_A (Ė q̇ − ν̇_c) − C_A(ν_r)ν_r − D(ν_r)ν_r +
    buoyancy equals the clean simulator's numpy expression (hydrodynamics.water_force,
    current_velocity, current_acceleration, buoyancy_wrench) at random attitudes,
    velocities and currents (and in still water)."""
    sim = _fast(_data(file), file)
    p = sim.vehicle.params
    M_A = np.asarray(p.M_A, dtype=float)
    assert np.abs(M_A).max() > 0.0 and len(p.D_quad) > 0 and p.B > 0.0
    rng = np.random.default_rng(SEED)
    for _ in range(DRAWS):
        eta6 = np.concatenate([rng.uniform(-5, 5, 3), rng.uniform(-0.6, 0.6, 1),
                               rng.uniform(-1.0, 1.0, 1), rng.uniform(-8, 8, 1)])
        nu6 = np.concatenate([rng.uniform(-1.5, 1.5, 3), rng.uniform(-0.8, 0.8, 3)])
        R = hd.rotation(eta6[3], eta6[4], eta6[5])
        if current:
            v_c, v_c_dot = rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.2, 0.2, 3)
            nu_r = nu6 - hd.current_velocity(R, v_c)
            nu_c_dot = hd.current_acceleration(R, nu6[3:], v_c, v_c_dot)
            want = (-M_A @ E_dot_qdot(nu6) + hd.water_force(M_A, p.D_lin, p.D_quad, nu_r,
                                                             nu_c_dot)
                    + p.buoyancy_wrench(eta6))
            got = c_water_force(sim, R, nu6, np.concatenate([v_c, v_c_dot]))
        else:
            want = (-M_A @ E_dot_qdot(nu6) - (p.C_A(nu6) + p.D(nu6)) @ nu6
                    + p.buoyancy_wrench(eta6))
            got = c_water_force(sim, R, nu6, None)
        assert_close(got, want, np.abs(want).max(), "f_b")


def test_water_force_sees_the_current():
    """The same state with and without the current gives different forces (the current
    terms are not dropped), and a zero current equals still water."""
    file = "paper_circle_current.yaml"
    sim = _fast(_data(file), file)
    R = hd.rotation(0.1, -0.2, 0.7)
    nu6 = np.array([0.5, -0.2, 0.1, 0.05, -0.1, 0.3])
    still = c_water_force(sim, R, nu6, None)
    assert np.array_equal(c_water_force(sim, R, nu6, np.zeros(6)), still)
    assert np.abs(c_water_force(sim, R, nu6, np.array([0.3, 0.1, 0.0, 0.0, 0.0, 0.0]))
                  - still).max() > 1e-3
    assert np.abs(c_water_force(sim, R, nu6, np.array([0.0, 0.0, 0.0, 0.05, 0.0, 0.0]))
                  - still).max() > 1e-4


# ------------------------------------------------------------------------ exports

def test_library_exports_only_its_entry_points():
    """The cross-file functions are hidden: the library exports the mpbc_* entry points
    (every one Python needs) and none of its internal names."""
    lib = _native.load().lib
    for name in _native.ENTRY_POINTS:
        assert hasattr(lib, name), name
    for name in ("kin_J", "rotation", "coriolis", "damping", "water_force", "design_cd",
                 "ida_pbc_control", "control", "control_energy", "allocate", "thr_apply",
                 "fault_begin", "fault_allocate", "mv", "cross"):
        assert not hasattr(lib, name), name
