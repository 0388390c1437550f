"""Saturate allocation and thruster models on the native fast path against numpy.

- the C allocator (``_allocation.c``) against :class:`marine_pbc.actuation.allocation.Allocator` at
  random inputs, 3×4 and 6×8 layouts, asymmetric and fixed limits;
- the C thruster model (``_thrusters.c``) against
  :class:`marine_pbc.actuation.thrusters.ThrusterModel`;
- closed loop, fast vs clean over 60 s: the ``station_keeping_saturation`` scenario and a
  T200 curve + saturate + rate limit + dead band configuration.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
import yaml
from conftest import PAPER_MODEL, SCENARIOS

# Fast vs clean (test_fastpath.assert_same, SAME_RTOL = 1e-10, the requirement): per
# logged series, max |fast − clean| relative to max |clean| over the run.
from helpers.fastpath import SAME_RTOL, assert_same
from helpers.thrust_cases import CYCLING_FORCES

from marine_pbc.actuation.allocation import Allocator
from marine_pbc.actuation.thrusters import T200, TableCurve, ThrusterModel
from marine_pbc.control.closed_loop import ClosedLoop
from marine_pbc.control.ida_pbc import Gains, IdaPbcController
from marine_pbc.guidance.references import Circle
from marine_pbc.physics.disturbances import BodyStep, DisturbanceSum
from marine_pbc.sim import Simulator, load_vehicle
from marine_pbc.sim.native import _native
from marine_pbc.sim.native.fast import FastSimulator, make_act, make_simulator

pytestmark = pytest.mark.skipif(
    _native.compiler() is None,
    reason="no C compiler (cc/gcc or $CC): the fast path cannot be built",
)

ALLOC_ATOL = 1e-12
"""Issue requirement: C and numpy saturate allocations agree to ~1e-12, relative to the
limits' size (the C code steps through numpy's pseudo-inverses of the same subsets; the
products B u, Bᵀ r are summed in another order, so they differ by rounding only)."""


DURATION = 60.0
"""Issue requirement: the length of the fast-vs-clean comparison runs [s]."""

N_RANDOM = 400
"""Random allocation problems per layout (about half of them saturate)."""


def bluerov2_heavy_B() -> np.ndarray:
    """6×8 allocation matrix of the BlueROV2 Heavy layout (docs/equations.md §8)."""
    s = 1.0 / np.sqrt(2.0)
    pos = [(0.156, 0.111, 0.085), (0.156, -0.111, 0.085), (-0.156, 0.111, 0.085),
           (-0.156, -0.111, 0.085), (0.12, 0.218, 0.0), (0.12, -0.218, 0.0),
           (-0.12, 0.218, 0.0), (-0.12, -0.218, 0.0)]
    dirs = [(s, -s, 0), (s, s, 0), (-s, -s, 0), (-s, s, 0)] + [(0, 0, -1.0)] * 4
    cols = [np.concatenate([d, np.cross(p, d)]) for p, d in zip(pos, dirs, strict=True)]
    B = np.array(cols, dtype=float).T
    assert np.linalg.matrix_rank(B) == 6
    return B


def paper_B() -> np.ndarray:
    return np.array(load_vehicle(PAPER_MODEL, "planar").B)


def c_allocate(alloc: Allocator, tau: np.ndarray, lib, act) -> np.ndarray:
    u = np.zeros(alloc.m)
    tau = np.ascontiguousarray(tau, dtype=float)
    lib.mpbc_allocate(ctypes.addressof(act), alloc.n, alloc.m, tau.ctypes.data_as(_native._D),
                      u.ctypes.data_as(_native._D))
    return u


@pytest.mark.parametrize("layout", ["3x4", "3x4-asym", "6x8", "6x8-asym", "6x8-fixed"])
def test_c_saturate_allocation_equals_numpy(layout):
    rng = np.random.default_rng(["3x4", "3x4-asym", "6x8", "6x8-asym", "6x8-fixed"].index(layout))
    B = paper_B() if layout.startswith("3x4") else bluerov2_heavy_B()
    m = B.shape[1]
    limits = np.tile([-40.0, 40.0], (m, 1))
    if "asym" in layout:  # forward stronger than reverse, per thruster
        limits = np.column_stack([-rng.uniform(15, 30, m), rng.uniform(25, 45, m)])
    if layout.endswith("fixed"):
        limits[2] = [0.0, 0.0]  # a failed thruster held at zero
    alloc = Allocator(B, limits, "saturate")
    act, keep = make_act(alloc, None, alloc.n, m)
    lib = _native.load().lib
    scale = float(np.abs(limits).max())
    saturated = 0
    for _ in range(N_RANDOM):
        tau = rng.normal(0.0, 1.0, alloc.n) * (60.0 if alloc.n == 3 else 40.0)
        if alloc.n == 6:
            tau[3:] *= 0.2  # moments [N m] of this small vehicle
        u_np, _ = alloc.allocate(tau)
        u_c = c_allocate(alloc, tau, lib, act)
        saturated += bool(alloc.at_limit(u_np).any())
        assert np.all(u_c >= limits[:, 0]) and np.all(u_c <= limits[:, 1])
        err = float(np.abs(u_c - u_np).max())
        assert err <= ALLOC_ATOL * scale, f"tau {tau}: |C − numpy| = {err:.3e}"
    assert saturated > N_RANDOM // 4  # the constrained path was exercised
    del keep


@pytest.mark.parametrize("curve", [None, T200, TableCurve([[-1, -20], [-0.1, -1], [0, 0],
                                                            [0.1, 1.5], [1, 35]])],
                         ids=["ideal", "t200", "table"])
def test_c_thruster_model_equals_numpy(curve):
    rng = np.random.default_rng(7)
    m = 4
    limits = [[-25.0, 30.0], [-18.0, 1e9], [-1e9, 1e9], [-10.0, 12.0]]
    th_np = ThrusterModel(m, curve, limits, dead_band=0.05, rate_limit=40.0)
    th_c = ThrusterModel(m, curve, limits, dead_band=0.05, rate_limit=40.0)
    alloc = Allocator(np.eye(m)[:3], None)
    act, keep = make_act(alloc, th_c, 3, m)
    lib = _native.load().lib
    h = 0.01
    cmd_c, f_c = np.zeros(m), np.zeros(m)
    for _ in range(300):
        for stage, elapsed in enumerate((0.0, h / 2, h / 2, h)):
            u = rng.normal(0.0, 20.0, m)
            u[rng.random(m) < 0.1] = 0.0  # zero requests (dead band)
            cmd, f = th_np.apply(u, first=stage == 0, elapsed=elapsed, h=h)
            lib.mpbc_thrusters_apply(ctypes.addressof(act), m, u.ctypes.data_as(_native._D),
                                     int(stage == 0), elapsed, h,
                                     cmd_c.ctypes.data_as(_native._D),
                                     f_c.ctypes.data_as(_native._D))
            np.testing.assert_array_equal(cmd_c, cmd)  # the same operations: the same bits
            np.testing.assert_array_equal(f_c, f)
    for f0 in CYCLING_FORCES:  # where plain Newton cycled: the safeguard's bisections
        u = np.full(m, f0)
        cmd, f = th_np.apply(u, first=True, elapsed=0.0, h=h)
        lib.mpbc_thrusters_apply(ctypes.addressof(act), m, u.ctypes.data_as(_native._D), 1, 0.0,
                                 h, cmd_c.ctypes.data_as(_native._D),
                                 f_c.ctypes.data_as(_native._D))
        np.testing.assert_array_equal(cmd_c, cmd)
        np.testing.assert_array_equal(f_c, f)
    np.testing.assert_array_equal(act.rate_state[:m], th_np.state)
    del keep


# ----------------------------------------------------------------------------- closed loop


def test_station_keeping_saturation_fast_equals_clean():
    from marine_pbc.runner import run_scenario
    from marine_pbc.scenario import load_scenario, with_overrides

    scenario = with_overrides(load_scenario(SCENARIOS / "station_keeping_saturation.yaml"),
                              duration=DURATION)
    fast = run_scenario(scenario, fast=True)
    assert fast.path == "fast"  # saturate allocation no longer falls back
    clean = run_scenario(scenario, fast=False).record
    assert clean.saturated.any()  # the saturating allocation acted
    assert_same(clean, fast.record)


def test_limited_pseudo_inverse_logs_the_force_the_actuator_gets():
    """Ideal thrusters with ±60 N limits and the plain pseudo-inverse: the allocator asks for
    more under the step; MuJoCo would clamp ctrl, both simulators clamp it first, so the
    logged thrust is the applied force (at the limit, flagged saturated), never the
    out-of-range request."""
    from marine_pbc.runner import run_scenario
    from marine_pbc.scenario import scenario_from_data

    data = yaml.safe_load((SCENARIOS / "paper_circle.yaml").read_text())
    data["simulation"]["duration"] = 40.0
    data["thrusters"] = {"limit": 60.0, "time_constant": None}
    data["allocation"] = {"mode": "pseudo_inverse"}
    sc = scenario_from_data(data, SCENARIOS / "paper_circle.yaml")
    fast = run_scenario(sc, fast=True)
    assert fast.path == "fast"
    clean = run_scenario(sc, fast=False).record
    assert np.abs(clean.thrust).max() == 60.0 and clean.saturated.any()
    assert np.array_equal(clean.saturated, np.abs(clean.thrust) == 60.0)
    assert_same(clean, fast.record)


def curve_case(cls):
    """Paper vehicle, T200-like curve scaled to its thrusters, asymmetric limits, saturate
    allocation, dead band, rate limit and a first-order lag, a circle with a step disturbance."""
    scaled = TableCurve([[-1.0, -90.0], [-0.5, -30.0], [-0.05, -1.0], [0.0, 0.0], [0.05, 1.2],
                         [0.5, 40.0], [1.0, 120.0]])
    veh = load_vehicle(PAPER_MODEL, "planar", thruster_limits=None, thruster_time_constant=0.1,
                       n_integrators=3)
    limits = [[-70.0, 100.0], [-60.0, 90.0], [-70.0, 100.0], [-80.0, 110.0]]
    th = ThrusterModel(veh.m, scaled, limits, dead_band=0.02, rate_limit=300.0)
    alloc = Allocator(veh.B, th.force_range, "saturate")
    ctrl = IdaPbcController(veh.plant, Gains.paper())
    ref = Circle(radius=3.5, period=75.0)
    dist = DisturbanceSum((BodyStep((150.0, 250.0, 25.0), start=20.0, end=45.0),))
    hook = ClosedLoop(ctrl, ref, alloc, dt=float(veh.model.opt.timestep))
    sim = cls(veh, hook, dist, th)
    sim.reset(ref.evaluate(0.0)[0] + np.array([0.4, -0.3, 0.2]), np.zeros(3))
    return sim


def test_t200_table_saturate_rate_limit_fast_equals_clean():
    clean_sim, fast_sim = curve_case(Simulator), curve_case(FastSimulator)
    clean, fast = clean_sim.run(DURATION), fast_sim.run(DURATION)
    assert clean.saturated.any()  # limits reached
    rate = np.abs(np.diff(clean.thrust, axis=0)) / 0.01
    assert rate.max() == pytest.approx(300.0, rel=1e-9)  # the rate limit binds
    assert np.any((np.abs(clean.command) < 0.02) & (clean.thrust == 0.0))  # dead band used
    assert_same(clean, fast)
    np.testing.assert_allclose(fast_sim.thrusters.state, clean_sim.thrusters.state, rtol=0,
                               atol=SAME_RTOL * np.abs(clean.thrust).max())  # state copied back


def test_t200_six_dof_helper_runs_fast():
    """make_simulator picks the fast path for a T200 thruster model with saturate."""
    veh = load_vehicle(PAPER_MODEL, "planar", thruster_limits=None, n_integrators=3)
    th = ThrusterModel(veh.m, T200, None)
    alloc = Allocator(veh.B, th.force_range, "saturate")
    hook = ClosedLoop(IdaPbcController(veh.plant, Gains.paper()), Circle(3.5, 75.0), alloc,
                      dt=float(veh.model.opt.timestep))
    sim, reason = make_simulator(veh, hook, None, thrusters=th)
    assert reason is None and isinstance(sim, FastSimulator)


def test_cache_key_covers_every_c_source(monkeypatch, tmp_path):
    """Every ``*.c`` and ``*.h`` file of the C sources' directory is in SOURCES (so in the
    cache key: editing any of them rebuilds), every ``.c`` file is compiled, and the files
    are separate translation units (no ``.c`` file #includes another)."""
    import re

    from marine_pbc.sim.native import _build  # where the key is computed

    directory = _native.SOURCE.parent
    on_disk = {p.name for p in (*directory.glob("*.c"), *directory.glob("*.h"))}
    assert {p.name for p in _native.SOURCES} == on_disk
    assert {p.name for p in _build.C_SOURCES} == {n for n in on_disk if n.endswith(".c")}
    for src in _build.C_SOURCES:
        assert not [i for i in re.findall(r'#include "([^"]+)"', src.read_text())
                    if i.endswith(".c")], src.name
    cmd = _build.compile_command(["cc"], _build.C_SOURCES, tmp_path / "x.so",
                                 tmp_path, tmp_path / "libmujoco.so")
    assert [a for a in cmd if a.endswith(".c")] == [str(p) for p in _build.C_SOURCES]
    key = _native.library_key()
    for src in _native.SOURCES:
        changed = tmp_path / src.name
        changed.write_bytes(src.read_bytes() + b"\n/* edited */\n")
        monkeypatch.setattr(_build, "SOURCES",
                            tuple(changed if s == src else s for s in _native.SOURCES))
        assert _native.library_key() != key, src.name
        monkeypatch.undo()
    assert _native.library_key() == key


SHORT = 10.0
"""Variant runs (6 DOF, sampled, Euler) [s]: long enough for the step (from 2 s) to saturate."""


def variant_case(cls, *, joints, mode="continuous", integrator=None):
    """Saturate allocation + a table curve + asymmetric limits + dead band + rate limit, planar or
    6-DOF (8 thrusters: two null-space directions in phase 2), continuous or sampled."""
    from conftest import MODEL_6DOF

    from marine_pbc.guidance.references import Helix

    six = joints == "free"
    n = 6 if six else 3
    veh = load_vehicle(MODEL_6DOF if six else PAPER_MODEL, joints, thruster_limits=None,
                       n_integrators=n if mode == "continuous" else 0, integrator=integrator)
    curve = TableCurve([[-1.0, -90.0], [-0.3, -15.0], [0.0, 0.0], [0.3, 20.0], [1.0, 120.0]])
    rng = np.random.default_rng(11)
    limits = np.column_stack([-rng.uniform(40, 60, veh.m), rng.uniform(50, 80, veh.m)])
    th = ThrusterModel(veh.m, curve, limits, dead_band=0.01, rate_limit=400.0)
    alloc = Allocator(veh.B, th.force_range, "saturate")
    if six:
        gains = Gains.from_diagonals(S11=[-0.3] * 3 + [-1.0] * 3, S22=[-40.0] * 6,
                                     S33=[-2.0] * 6, K_I=[0.5] * 6, K_d=[0.5] * 6)
        ref = Helix(radius=3.0, period=60.0, depth_rate=0.02, center=(0.0, 0.0, 1.0))
        step = (150.0, 120.0, 100.0, 5.0, 5.0, 20.0)
        offset = np.array([0.5, -0.4, 0.3, 0.15, -0.1, 0.2])
    else:
        gains, ref = Gains.paper(), Circle(radius=3.5, period=75.0)
        step, offset = (150.0, 250.0, 25.0), np.array([0.4, -0.3, 0.2])
    dist = DisturbanceSum((BodyStep(step, start=2.0, end=7.0),))
    hook = ClosedLoop(IdaPbcController(veh.plant, gains), ref, alloc, mode=mode,
                      dt=float(veh.model.opt.timestep),
                      steps_per_sample=4 if mode == "sampled" else 1)
    sim = cls(veh, hook, dist, th)
    sim.reset(ref.evaluate(0.0)[0] + offset, np.zeros(n))
    return sim


@pytest.mark.parametrize("kw", [
    {"joints": "free"}, {"joints": "free", "mode": "sampled"},
    {"joints": "planar", "mode": "sampled"}, {"joints": "planar", "integrator": "Euler"},
], ids=["6dof", "6dof-sampled", "planar-sampled", "planar-euler"])
def test_variants_fast_equal_clean(kw):
    clean_sim, fast_sim = variant_case(Simulator, **kw), variant_case(FastSimulator, **kw)
    clean, fast = clean_sim.run(SHORT), fast_sim.run(SHORT)
    assert clean.saturated.any()
    assert_same(clean, fast)
    np.testing.assert_allclose(fast_sim.thrusters.state, clean_sim.thrusters.state, rtol=0,
                               atol=SAME_RTOL * np.abs(clean.thrust).max())  # state copied back
