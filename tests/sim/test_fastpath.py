"""The native fast path against the clean numpy path, its oracle.

Fast and clean must give the same trajectories and logged series, with the
added-mass and disturbance terms active, for the planar paper vehicle and the
6-DOF vehicle; the global callback must always be removed; unsupported
configurations must fall back to the clean path with a reason; the compiled
library must be cached.  No timing assertions here (``scripts/bench.py``
measures the speed).
"""

from __future__ import annotations

import functools
import os
import tracemalloc

import mujoco
import numpy as np
import pytest
from conftest import PAPER_MODEL, SCENARIOS
from helpers.fastpath import (  # noqa: F401
    D_BAR,
    D_BAR_6,
    GAINS_6DOF,
    SAME_RTOL,
    assert_same,
    coupled_params,
    planar_case,
    six_dof_case,
)

from marine_pbc.actuation.allocation import Allocator
from marine_pbc.errors import SimulationDiverged, SimulationError
from marine_pbc.guidance.references import Circle, ConstantPose, Helix, Sinusoid, Waypoints
from marine_pbc.physics.disturbances import (
    BodySine,
    BodyStep,
    DisturbanceSum,
    NedConstant,
)
from marine_pbc.sim import Simulator, load_vehicle
from marine_pbc.sim.mujoco.simulator import OpenLoop
from marine_pbc.sim.native import _native, _tables
from marine_pbc.sim.native.fast import (
    TABLE_STEPS,
    FastPathUnavailable,
    FastSimulator,
    make_simulator,
)

pytestmark = pytest.mark.skipif(
    _native.compiler() is None,
    reason="no C compiler (cc/gcc or $CC): the fast path cannot be built",
)


TABLE_RTOL = 1e-13
"""Vectorised reference tables vs ``evaluate``: numpy's array sin/cos may differ from
``math`` by an ulp or two; relative to the largest value of each column."""

DIST_TABLE_TOL = 1e-14
"""Disturbance tables vs ``wrench`` at ψ = 0 (rtol and atol): the same terms (|sum| ≲ 13 N),
split between the body and NED tables and added back, with numpy's array sin for
``math.sin``: at most an ulp or two of the sum (≈ 4e-15); observed exactly equal."""

DURATION = 60.0
"""Issue requirement: the length of the fast-vs-clean comparison runs [s]."""

SHORT = 8.0
"""Variant runs (sampled, Euler, thruster dynamics, model mismatch) [s]."""

COUPLED_DURATION = 20.0
"""The coupled 6-DOF comparison runs [s]: long enough for the roll/pitch transients and
the body sine (from 10 s) to act, short to keep the clean runs ≈ 2 s each."""



# ----------------------------------------------------------------------------- set-ups






def run(case, cls, duration, **kw):
    veh, hook, dist, eta0 = case(**kw)
    sim = cls(veh, hook, dist)
    sim.reset(eta0, np.zeros(veh.n))
    rec = sim.run(duration)
    return sim, rec




def assert_callback_clear(sim):
    assert mujoco.get_mjcb_control() is None
    assert not np.any(sim.data.qfrc_applied)


@pytest.fixture(scope="module")
def planar_pair():
    return run(planar_case, Simulator, DURATION), run(planar_case, FastSimulator, DURATION)


@pytest.fixture(scope="module")
def six_dof_pair():
    return run(six_dof_case, Simulator, DURATION), run(six_dof_case, FastSimulator, DURATION)


# ----------------------------------------------------------------------------- same results
def test_planar_fast_equals_clean(planar_pair):
    (clean_sim, clean), (fast_sim, fast) = planar_pair
    assert np.abs(fast.tau_d).max() > 100.0  # the disturbance is on
    assert_same(clean, fast)
    np.testing.assert_allclose(fast_sim.z, clean_sim.z, rtol=SAME_RTOL)
    for a, b in zip(fast_sim.state(), clean_sim.state(), strict=True):
        np.testing.assert_allclose(a, b, rtol=SAME_RTOL, atol=SAME_RTOL)
    # the noise generators advanced identically (one draw of 2n per row)
    assert fast_sim.hook.noise.rng.random() == clean_sim.hook.noise.rng.random()
    assert_callback_clear(fast_sim)


def test_six_dof_fast_equals_clean(six_dof_pair):
    (clean_sim, clean), (fast_sim, fast) = six_dof_pair
    assert np.abs(clean.eta[:, 3:5]).max() > 0.05  # roll/pitch move: restoring moments act
    assert_same(clean, fast)
    np.testing.assert_allclose(fast_sim.z, clean_sim.z, rtol=SAME_RTOL)
    assert_callback_clear(fast_sim)


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_six_dof_coupled_fast_equals_clean(mode):
    """Full M_A, off-diagonal D_lin, B ≠ W and r_b off the z axis, in the plant and in the
    controller's design model: terms of the native code that the other cases multiply by 0."""
    clean_sim, clean = run(six_dof_case, Simulator, COUPLED_DURATION, mode=mode, coupled=True)
    veh, hook, dist, eta0 = six_dof_case(mode=mode, coupled=True)
    fast_sim, reason = make_simulator(veh, hook, dist)
    assert reason is None and isinstance(fast_sim, FastSimulator)  # the native path, no fallback
    fast_sim.reset(eta0, np.zeros(6))
    fast = fast_sim.run(COUPLED_DURATION)
    ctx, p = fast_sim._ctx, veh.params
    assert ctx.calls == 4 * (fast.length - 1) + 1  # native callback: 4 RK4 stages a step + final
    # the coupled coefficients reached the C context (plant and design model)
    np.testing.assert_array_equal(np.reshape(ctx.M_A[:36], (6, 6)), p.M_A)
    np.testing.assert_array_equal(np.reshape(ctx.D_lin[:36], (6, 6)), p.D_lin)
    np.testing.assert_array_equal(np.reshape(ctx.c_D_lin[:36], (6, 6)), p.D_lin)
    np.testing.assert_array_equal(np.reshape(ctx.c_M6[:36], (6, 6)), p.M)
    assert ctx.buoyancy == ctx.c_B == p.B != ctx.c_W
    np.testing.assert_array_equal(ctx.r_b[:3], p.r_b)
    np.testing.assert_array_equal(ctx.c_r_b[:3], p.r_b)
    assert np.abs(clean.eta[:, 3:5]).max() > 0.05  # roll/pitch move: restoring moments act
    assert np.abs(clean.tau_d).max() > 1.0  # the body sine is on
    assert_same(clean, fast)
    np.testing.assert_allclose(fast_sim.z, clean_sim.z, rtol=SAME_RTOL)
    for a, b in zip(fast_sim.state(), clean_sim.state(), strict=True):
        np.testing.assert_allclose(a, b, rtol=SAME_RTOL, atol=SAME_RTOL)
    assert_callback_clear(fast_sim)


@pytest.mark.parametrize("case, kw", [
    (planar_case, {"mode": "sampled"}),
    (planar_case, {"integrator": "Euler"}),
    (planar_case, {"limits": "model", "tau": 0.1, "noise": False}),
    (planar_case, {"mismatch": True, "d_bar_partial": True}),
    (six_dof_case, {"mode": "sampled"}),
    (six_dof_case, {"integrator": "Euler", "noise": False}),
], ids=["planar-sampled", "planar-euler", "planar-limits-lag", "planar-mismatch",
        "6dof-sampled", "6dof-euler"])
def test_variants_fast_equal_clean(case, kw):
    _, clean = run(case, Simulator, SHORT, **kw)
    fast_sim, fast = run(case, FastSimulator, SHORT, **kw)
    assert_same(clean, fast)
    assert_callback_clear(fast_sim)


def test_limits_saturate_and_match():
    (_, clean), (_, fast) = (run(planar_case, cls, SHORT, limits=(-60.0, 60.0), noise=False)
                             for cls in (Simulator, FastSimulator))
    assert clean.saturated.any()
    assert_same(clean, fast)


def test_session_step_equals_run():
    veh, hook, dist, eta0 = planar_case()
    sim = FastSimulator(veh, hook, dist)
    sim.reset(eta0, np.zeros(3))
    with sim.session(101) as rec:
        for _ in range(100):
            sim.step()
        sim.finish()
    _, ref = run(planar_case, FastSimulator, 1.0)
    assert_same(ref, rec)


def test_second_run_continues():
    """A second run continues from the state (ζ, heading, clock) exactly as the clean path."""
    recs = []
    for cls in (Simulator, FastSimulator):
        veh, hook, dist, eta0 = planar_case(mode="sampled")
        sim = cls(veh, hook, dist)
        sim.reset(eta0, np.zeros(3))
        sim.run(2.0)
        recs.append(sim.run(3.0))
    assert_same(*recs)


def test_runner_paths_agree():
    from marine_pbc.runner import run_scenario
    from marine_pbc.scenario import load_scenario, with_overrides

    scenario = with_overrides(load_scenario(SCENARIOS / "paper_circle.yaml"), duration=25.0)
    clean = run_scenario(scenario, fast=False).record
    fast = run_scenario(scenario, fast=True).record
    assert_same(clean, fast)


# ----------------------------------------------------------------------------- tables
@pytest.mark.parametrize("ref", [
    Circle(radius=3.5, period=75.0), Circle(2.0, 40.0, center=(1, 2), start_phase=0.3, direction=-1,
                                            heading=0.4, n=6, depth=3.0),
    Helix(3.0, 60.0, 0.02, center=(0, 0, 1.0)), Helix(3.0, 60.0, -0.1, direction=-1, heading=1.0),
    Sinusoid(0.2, 1.2, 30.0),
    Sinusoid(0.3, -0.5, 20.0, start=(1, 2), start_heading=0.7, n=6, depth=2),
    Sinusoid(0.2, 1.2, 30.0, heading=0.2), ConstantPose((1.0, 2.0, 0.5)),
    Waypoints(((0, 0), (5, 0), (5, 5)), (0, 30, 60)),
    # held before the first and after the last time, a pause, given heading, 6 DOF
    Waypoints(((0, 0, 0.1), (4, 1, 1.0), (4, 1, 1.0), (-2, 3, -2.0)), (5, 15, 20, 32),
              heading="given"),
    Waypoints(((0, 0, 1), (10, 0, 2), (10, 3, 2), (0, 3, 1)), (3, 13, 20, 34), n=6),
    Waypoints(((0, 0, 1, 0, 0, 0), (5, 2, 2, 0.1, -0.1, 1.0), (1, 6, 1, 0, 0, 2.0)),
              (2, 18, 36), heading="given", n=6),
], ids=lambda r: f"{type(r).__name__}")
def test_reference_table_equals_evaluate(ref):
    t = _tables.stage_times(0.0, 0.01, 0, 4000, True)
    out = np.empty((len(t), 3, ref.n))
    _tables.reference_table(ref, t, out)
    expected = np.array([np.stack(ref.evaluate(ti)) for ti in t.tolist()])
    scale = np.maximum(np.abs(expected).max(axis=0), 1.0)
    assert np.all(np.abs(out - expected) <= TABLE_RTOL * scale)


def test_stage_times_are_mujocos():
    """The tables' times are MuJoCo's callback times when step k starts at t = k·h."""
    veh = load_vehicle(PAPER_MODEL, "planar", timestep=0.007)
    d = mujoco.MjData(veh.model)
    seen = []
    mujoco.set_mjcb_control(lambda m, dd: seen.append(dd.time) if dd is d else None)
    try:
        for k in range(300, 800):
            d.time = k * 0.007  # as Simulator.step
            mujoco.mj_step(veh.model, d)
    finally:
        mujoco.set_mjcb_control(None)
    t = _tables.stage_times(0.0, 0.007, 300, 500, True).reshape(-1, 3)
    expected = t[:, [0, 1, 1, 2]].ravel()
    np.testing.assert_array_equal(np.array(seen), expected)  # exact: the C code checks equality


def test_disturbance_and_d_bar_tables():
    dist = DisturbanceSum((BodyStep((1.0, 2.0, 3.0), start=1.0, end=2.0),
                           BodySine((4.0, 5.0, 6.0), omega=2.0, phase=0.5, start=0.5),
                           NedConstant((7.0, -8.0), torque=0.5, start=1.5)))
    t = _tables.stage_times(0.0, 0.01, 0, 300, True)
    body, ned = np.empty((len(t), 3)), np.empty((len(t), 6))
    _tables.disturbance_tables(_tables.disturbance_terms(dist, 3), t, body, ned)
    eta = np.array([0.0, 0.0, 0.0])  # ψ = 0: body = NED
    expected = np.array([dist.wrench(ti, eta) for ti in t])
    np.testing.assert_allclose(body + ned[:, [0, 1, 5]], expected, rtol=DIST_TABLE_TOL,
                               atol=DIST_TABLE_TOL)
    steps = DisturbanceSum((BodyStep((1.0, 2.0, 3.0), start=1.0),))
    assert _tables.time_only_terms(functools.partial(steps.wrench, eta=None)) is not None
    assert _tables.time_only_terms(steps.wrench) is None  # needs η: not a d̄(t)
    assert _tables.time_only_terms(lambda t: np.zeros(3)) is None


# ----------------------------------------------------------------------------- the global callback
def test_callback_removed_after_divergence():
    veh, hook, dist, eta0 = planar_case(noise=False)
    sim = FastSimulator(veh, hook, dist)
    sim.reset(eta0, np.array([1.5e3, 0.0, 0.0]))  # |q̇| beyond the bound, commands below theirs
    with pytest.raises(SimulationDiverged, match=r"diverged at t = 0\.0100 s"):
        sim.run(1.0)
    assert_callback_clear(sim)
    assert sim.record.length == 1


def test_mujoco_reset_is_reported(monkeypatch, tmp_path):
    """MuJoCo silently resets the data on a non-finite state; the fast path raises instead."""
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warning to ./MUJOCO_LOG.TXT
    veh, hook, dist, eta0 = planar_case(noise=False)
    sim = FastSimulator(veh, hook, dist)
    sim.reset(eta0, np.zeros(3))
    sim.data.qvel[0] = np.nan
    with pytest.raises(SimulationDiverged, match="MuJoCo found a non-finite or huge qvel"):
        sim.run(1.0)
    assert_callback_clear(sim)


def test_singularity_message_matches_clean():
    messages = []
    for cls in (Simulator, FastSimulator):
        veh, hook, dist, eta0 = six_dof_case(noise=False)
        eta0[4] = np.deg2rad(86.0)  # pitch within the 5° margin of 90°
        sim = cls(veh, hook, dist)
        sim.reset(eta0, np.zeros(6))
        with pytest.raises(SimulationError) as info:
            sim.run(1.0)
        messages.append(str(info.value))
        assert mujoco.get_mjcb_control() is None
    assert messages[0] == messages[1]
    assert "singularity margin" in messages[0]


def test_callback_removed_on_keyboard_interrupt():
    veh, hook, dist, eta0 = planar_case()
    sim = FastSimulator(veh, hook, dist)
    sim.reset(eta0, np.zeros(3))

    def interrupt(t):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sim.run(30.0, progress=interrupt, progress_every=100)
    assert_callback_clear(sim)
    assert sim.record.length == 100  # stopped after the first chunk


def test_foreign_callback_kept_and_not_given_our_data():
    """A foreign ``mjcb_control`` stays installed; the fast path's C installs its own for its
    steps only, puts the foreign one back and never hands it our data: the run is the same
    bit for bit as without it."""
    veh, hook, dist, eta0 = planar_case()
    alone = FastSimulator(veh, hook, dist)
    alone.reset(eta0, np.zeros(3))
    want = alone.run(0.5)
    veh, hook, dist, eta0 = planar_case()
    sim = FastSimulator(veh, hook, dist)
    sim.reset(eta0, np.zeros(3))
    seen = []

    def foreign(m, d):
        seen.append(d)

    mujoco.set_mjcb_control(foreign)
    try:
        got = sim.run(0.5)
        assert mujoco.get_mjcb_control() is foreign  # left alone
    finally:
        mujoco.set_mjcb_control(None)
    assert seen == []
    assert np.array_equal(got.eta[: got.length], want.eta[: want.length])


def test_fast_and_clean_side_by_side():
    """A clean session open while a fast one runs (and the reverse), stepped alternately:
    each gives the same bits as alone, and no callback is left installed."""
    veh, hook, dist, eta0 = planar_case()
    clean_alone = Simulator(veh, hook, dist)
    clean_alone.reset(eta0, np.zeros(3))
    want_clean = clean_alone.run(0.05)
    veh, hook, dist, eta0 = planar_case()
    fast_alone = FastSimulator(veh, hook, dist)
    fast_alone.reset(eta0, np.zeros(3))
    want_fast = fast_alone.run(0.05)

    veh, hook, dist, _ = planar_case()
    clean = Simulator(veh, hook, dist)
    veh2, hook2, dist2, _ = planar_case()
    fast = FastSimulator(veh2, hook2, dist2)
    clean.reset(eta0, np.zeros(3))
    fast.reset(eta0, np.zeros(3))
    steps = 5
    with clean.session(steps + 1), fast.session(steps + 1):
        for _ in range(steps):
            clean.step()
            fast.step()
        got_clean, got_fast = clean.finish(), fast.finish()
    assert mujoco.get_mjcb_control() is None
    for got, want in ((got_clean, want_clean), (got_fast, want_fast)):
        assert np.array_equal(got.eta[: got.length], want.eta[: want.length])
        assert np.array_equal(got.tau_c[: got.length], want.tau_c[: want.length])


def test_step_outside_session_refused():
    veh, hook, dist, eta0 = planar_case()
    sim = FastSimulator(veh, hook, dist)
    with pytest.raises(SimulationError, match="inside FastSimulator.session"):
        sim.step()


# ----------------------------------------------------------------------------- choosing the path
class _Custom:
    n = 3

    def wrench(self, t, eta):
        return np.zeros(3)


def test_make_simulator_choices(monkeypatch):
    veh, hook, dist, _ = planar_case()
    sim, reason = make_simulator(veh, hook, dist)
    assert isinstance(sim, FastSimulator) and reason is None
    sim, reason = make_simulator(veh, hook, dist, fast=False)
    assert type(sim) is Simulator and "fast=False" in reason
    monkeypatch.setenv("MARINE_PBC_FAST", "0")
    sim, reason = make_simulator(veh, hook, dist)
    assert type(sim) is Simulator and "MARINE_PBC_FAST=0" in reason
    assert isinstance(make_simulator(veh, hook, dist, fast=True)[0], FastSimulator)


class _OwnAllocator(Allocator):
    """A user's allocator: the fast path cannot know what it does."""


@pytest.mark.parametrize("change, words", [
    ("allocator_type", "_OwnAllocator"), ("open_loop", "OpenLoop"),
    ("custom_disturbance", "_Custom"),
    ("implicit", "RK4 and Euler"),
])
def test_fallback_reasons(change, words):
    veh, hook, dist, _ = planar_case()
    if change == "allocator_type":  # (saturate itself runs fast: test_fast_actuation.py)
        hook.allocator = _OwnAllocator(veh.B, limits=[[-100.0, 100.0]] * 4, mode="saturate")
    elif change == "open_loop":
        veh = load_vehicle(PAPER_MODEL, "planar")
        hook = OpenLoop(lambda t: np.zeros(4))
    elif change == "custom_disturbance":
        dist = _Custom()
    else:
        veh = load_vehicle(PAPER_MODEL, "planar", n_integrators=3)
        veh.model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    sim, reason = make_simulator(veh, hook, dist)
    assert type(sim) is Simulator
    assert words in reason and "\n" not in reason
    with pytest.raises(FastPathUnavailable, match=words):
        make_simulator(veh, hook, dist, fast=True)


def test_no_compiler_falls_back(monkeypatch, tmp_path):
    monkeypatch.setenv("MARINE_PBC_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setattr(_native, "_LOADED", None)
    veh, hook, dist, _ = planar_case()
    sim, reason = make_simulator(veh, hook, dist)
    assert type(sim) is Simulator and "no C compiler" in reason


# ----------------------------------------------------------------------------- cache, memory
def test_cache_hit_on_second_build(monkeypatch, tmp_path):
    monkeypatch.setenv("MARINE_PBC_CACHE", str(tmp_path / "cache"))
    path = _native.build()
    assert _native.BUILD_INFO["compiled"] is True and path.is_file()
    assert _native.build() == path
    assert _native.BUILD_INFO["compiled"] is False  # a cache hit: no compiler run
    # no temporary files left: the library and its checksum (see test_native_cache.py)
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name, path.name + ".sha256"]
    assert _native.Native(path).installed() is None


def test_memory_bounded_by_record():
    """A long run allocates its record and O(chunk) tables, nothing per step."""
    veh, hook, dist, eta0 = planar_case()
    sim = FastSimulator(veh, hook, dist)
    sim.reset(eta0, np.zeros(3))
    sim.run(1.0)  # warm up (imports, first tables)
    tracemalloc.start()
    rec = sim.run(20 * TABLE_STEPS * sim.dt)  # 40 000 steps
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    record_bytes = sum(getattr(rec, k).nbytes for k in rec.SERIES)
    assert peak < record_bytes + 2_000_000  # one record plus chunk-sized temporaries
    if os.environ.get("MARINE_PBC_VERBOSE"):
        print(f"peak {peak / 1e6:.1f} MB, record {record_bytes / 1e6:.1f} MB")
