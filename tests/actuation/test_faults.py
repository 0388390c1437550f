"""Thruster faults: the fault model, fault-aware allocation, both simulators.

Oracles: the fault definitions (lost 0, stuck f_s, efficiency value·f) checked value by
value; the reduced pseudo-inverse against numpy's pinv of B without the failed column
(closed form, and B u = τ exactly when the remaining columns span τ); the clean numpy
simulator as the oracle of the native fast path (≤ 1e-10 relative over 60 s closed loop,
like tests/sim/test_fastpath.py); two outcome tests of the issue.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

# Fast vs clean (test_fastpath.assert_same, SAME_RTOL = 1e-10, the bound): the C code
# repeats numpy's operations, so the paths differ by round-off (measured: 1.4e-14 relative
# on the thrusts of the 120 s bluerov2_helix_lost_thruster run, 3.5e-16 on the pose).
from helpers.fastpath import assert_same
from helpers.paths import REPO

from marine_pbc.actuation.allocation import Allocator
from marine_pbc.actuation.faults import Fault, FaultAwareAllocator, FaultSet
from marine_pbc.analysis.metrics import disturbance_windows, fault_lines
from marine_pbc.errors import ScenarioError
from marine_pbc.runner import build
from marine_pbc.scenario import parse_scenario_text

ROOT = REPO
SCENARIOS = ROOT / "scenarios"


EXACT_RTOL = 1e-12
"""B_f u = τ for the reduced pseudo-inverse, relative to ‖τ‖ + ‖B‖ ‖u‖: the rounding of an
SVD-based pinv of a well-conditioned 6×8 or 3×4 matrix is ~1e-15; 1e-12 leaves margin."""

SETTLE_S = 10.0
"""Settling time after the BlueROV2's thruster loss before the tracking bound applies [s]:
the loop's slowest pole is ≈ −1 1/s (bluerov2_helix.yaml), so 10 s is ten time constants."""

HELIX_TRACK_TOL_M = 0.01
"""Position error bound [m] of the fault-aware BlueROV2 from 60 + SETTLE_S s on (1 cm, a
fifth of the 5 cm the healthy vehicle reaches under its tether step). Measured: ~1e-11 m —
the seven thrusters left span all six DOF, so the re-allocation reproduces τ_c exactly and
the closed loop is the healthy one; the unaware allocator's error after the loss is 0.14 m."""

HEADING_LOST_DEG = 45.0
"""The 4-thruster paper vehicle with an allocator that does not know its thruster 1 is
lost: its heading error exceeds this [deg] after the loss (measured: ~186 deg, it turns
round), against ≤ 8.6 deg before the loss. A clear failure, not a round-off margin."""

HEADING_HELD_DEG = 2.0
"""The same vehicle with fault_aware: true keeps its heading error below this [deg] after
the loss (measured 0.91 deg): its three remaining thrusters still span (X, Y, N)."""


# ----------------------------------------------------------------------------- fault model
def test_lost_stuck_efficiency_values():
    fs = FaultSet([Fault(0, "lost", start=1.0), Fault(1, "stuck", 7.5, start=1.0),
                   Fault(2, "efficiency", 0.25, start=1.0, end=2.0), Fault(3, "stuck", start=1.0)],
                  4)
    f0 = np.array([3.0, -4.0, 8.0, -6.0])
    fs.begin_step(0.0)  # before the faults: unchanged; the last applied force is stored
    np.testing.assert_array_equal(fs.apply(f0, first=True), f0)
    fs.begin_step(1.0)  # all active: lost 0, stuck at 7.5, 0.25·8, stuck at its last force −6
    out = fs.apply(np.array([1.0, 1.0, 8.0, 1.0]), first=True)
    np.testing.assert_array_equal(out, [0.0, 7.5, 2.0, -6.0])
    fs.begin_step(2.0)  # efficiency window over (half-open), the stuck force stays latched
    out = fs.apply(np.array([1.0, 1.0, 8.0, 1.0]), first=True)
    np.testing.assert_array_equal(out, [0.0, 7.5, 8.0, -6.0])


def test_stuck_latches_once_and_not_on_later_stages():
    fs = FaultSet([Fault(0, "stuck", start=0.02)], 1)
    fs.begin_step(0.0)
    fs.apply([2.0], first=True)
    fs.apply([9.0], first=False)  # an RK4 stage does not change the last applied force
    fs.begin_step(0.01)
    fs.apply([3.0], first=True)
    fs.begin_step(0.02)
    assert fs.apply([5.0], first=True)[0] == 3.0
    fs.begin_step(0.03)
    assert fs.apply([-1.0], first=True)[0] == 3.0


def test_windows_switch_on_step_boundaries():
    """A fault from 0.505 s (between steps) acts from the step at 0.51 s, for all stages."""
    text = _planar_text(duration=1.0,
                        faults="  - {thruster: 2, type: lost, start: 0.505, end: 0.805}\n")
    sc = parse_scenario_text(text, base_dir=SCENARIOS)
    for fast in (False, True):
        st = build(sc, fast=fast)
        rec = st.simulator.run(1.0)
        t, T2 = rec.t, rec.thrust[:, 1]
        on = (t >= 0.51 - 1e-9) & (t < 0.81 - 1e-9)
        assert np.all(T2[on] == 0.0)
        assert np.all(T2[~on] != 0.0)


def test_rk4_stages_use_the_step_start(monkeypatch):
    """Every RK4 stage of a step sees the fault state of the step's start t_k: the step at
    0.50 s (stages at 0.50, 0.505, 0.505, 0.51 s) is healthy although a fault starts at
    0.505 s; all four calls of the step at 0.51 s are faulted."""
    calls = []
    orig = FaultSet.apply

    def spy(self, force, *, first, commit=True):
        out = orig(self, force, first=first, commit=commit)
        calls.append((first, float(out[1])))
        return out

    monkeypatch.setattr(FaultSet, "apply", spy)
    text = _planar_text(duration=0.52,
                        faults="  - {thruster: 2, type: lost, start: 0.505}\n")
    sc = parse_scenario_text(text, base_dir=SCENARIOS)
    build(sc, fast=False).simulator.run(0.52)
    starts = [i for i, (first, _) in enumerate(calls) if first]
    step_050, step_051 = calls[starts[50]:starts[51]], calls[starts[51]:starts[52]]
    assert len(step_050) == len(step_051) == 4
    assert all(f != 0.0 for _, f in step_050) and all(f == 0.0 for _, f in step_051)


def test_fault_set_validates():
    with pytest.raises(ValueError):
        Fault(0, "broken")
    with pytest.raises(ValueError):
        Fault(0, "efficiency", 1.5)
    with pytest.raises(ValueError):
        FaultSet([Fault(4, "lost")], 4)


# ----------------------------------------------------------------------------- allocation
def _bluerov_B():
    from marine_pbc.sim import load_vehicle
    return load_vehicle(ROOT / "models" / "bluerov2_heavy.xml", "free").B


@pytest.mark.parametrize("k", range(8))
def test_reduced_pseudo_inverse_reproduces_tau(k):
    B = _bluerov_B()
    base = Allocator(B)
    fs = FaultSet([Fault(k, "lost")], 8)
    aware = FaultAwareAllocator(base, fs)
    fs.begin_step(0.0)
    tau = np.array([5.0, -3.0, 2.0, 0.4, -0.2, 0.6])
    u, ok = aware.allocate(tau)
    # closed form: pinv of B without column k, u_k = 0
    expected = np.insert(np.linalg.pinv(np.delete(B, k, axis=1)) @ tau, k, 0.0)
    np.testing.assert_allclose(u, expected, rtol=EXACT_RTOL, atol=EXACT_RTOL * np.abs(u).max())
    assert u[k] == 0.0 and ok
    scale = np.linalg.norm(tau) + np.linalg.norm(B, 2) * np.linalg.norm(u)
    assert np.linalg.norm(B @ u - tau) <= EXACT_RTOL * scale


def test_stuck_and_efficiency_reallocation():
    B = _bluerov_B()
    fs = FaultSet([Fault(2, "stuck", 4.0), Fault(5, "efficiency", 0.5)], 8)
    aware = FaultAwareAllocator(Allocator(B), fs)
    fs.begin_step(0.0)
    tau = np.array([2.0, 1.0, -3.0, 0.1, 0.2, -0.3])
    u, _ = aware.allocate(tau)
    applied = u.copy()
    applied[2] = 4.0  # the stuck force
    applied[5] *= 0.5  # half efficiency
    scale = np.linalg.norm(tau) + np.linalg.norm(B, 2) * np.linalg.norm(u)
    assert np.linalg.norm(B @ applied - tau) <= EXACT_RTOL * scale
    Bf = B.copy()
    Bf[:, 2] = 0.0
    Bf[:, 5] *= 0.5
    np.testing.assert_allclose(u, np.linalg.pinv(Bf) @ (tau - 4.0 * B[:, 2]),
                               rtol=EXACT_RTOL, atol=EXACT_RTOL * np.abs(u).max())


def test_saturate_fixes_the_lost_thruster():
    B = _bluerov_B()
    base = Allocator(B, limits=np.tile([-30.4, 30.4], (8, 1)), mode="saturate")
    fs = FaultSet([Fault(0, "lost")], 8)
    aware = FaultAwareAllocator(base, fs)
    fs.begin_step(0.0)
    u, ok = aware.allocate(np.array([60.0, 10.0, 5.0, 0.0, 0.0, 1.0]))
    assert u[0] == 0.0 and np.all(np.abs(u) <= 30.4)


# ----------------------------------------------------------------------------- scenarios
def _planar_text(*, duration=60.0, faults="", aware=False, mode="pseudo_inverse", limit="null",
                 sampled=False):
    text = (SCENARIOS / "paper_circle_clean.yaml").read_text()
    if sampled:
        text = text.replace("  mode: continuous\n", "  mode: sampled\n  rate_hz: 25\n")
    text = text.replace("duration: 150.0", f"duration: {duration}")
    text = text.replace("  limit: null", f"  limit: {limit}")
    text = text.replace("allocation:\n  mode: pseudo_inverse",
                        f"allocation:\n  mode: {mode}\n  fault_aware: {str(aware).lower()}")
    return text + ("\nfaults:\n" + faults if faults else "")


def _rov_text(*, duration=60.0, faults="", aware=False, mode="pseudo_inverse"):
    text = (SCENARIOS / "bluerov2_helix.yaml").read_text()
    text = text.replace("duration: 120.0", f"duration: {duration}")
    text = text.replace("allocation:\n  mode: pseudo_inverse",
                        f"allocation:\n  mode: {mode}\n  fault_aware: {str(aware).lower()}")
    return text + ("\nfaults:\n" + faults if faults else "")


def _both(text):
    sc = parse_scenario_text(text, base_dir=SCENARIOS)
    recs = []
    for fast in (False, True):
        st = build(sc, fast=fast)
        assert (st.reason is None) == fast, st.reason  # faults never fall back to clean
        recs.append(st.simulator.run(sc.simulation.duration))
    return recs




PLANAR_FAULTS = ("  - {thruster: 1, type: lost, start: 30}\n"
                 "  - {thruster: 2, type: efficiency, value: 0.6, start: 10.005, end: 45}\n"
                 "  - {thruster: 3, type: stuck, start: 50.005}\n")
"""Starts at 10.005 and 50.005 s: between steps, at RK4 stage times (t_k + dt/2)."""


@pytest.mark.parametrize("aware,mode,limit,sampled", [(False, "pseudo_inverse", "null", False),
                                                      (True, "pseudo_inverse", "null", False),
                                                      (True, "saturate", 150, False),
                                                      (True, "pseudo_inverse", "null", True)])
def test_planar_fast_equals_clean(aware, mode, limit, sampled):
    clean, fast = _both(_planar_text(faults=PLANAR_FAULTS, aware=aware, mode=mode, limit=limit,
                                     sampled=sampled))
    assert_same(clean, fast)
    if mode == "saturate":  # the box least squares with the failed thrusters fixed runs
        assert clean.saturated.any()


ROV_FAULTS = ("  - {thruster: 1, type: lost, start: 20}\n"
              "  - {thruster: 6, type: stuck, value: 3.0, start: 30, end: 50}\n"
              "  - {thruster: 4, type: efficiency, value: 0.3, start: 40}\n")


@pytest.mark.parametrize("aware,mode", [(False, "pseudo_inverse"), (True, "pseudo_inverse"),
                                        (True, "saturate")])
def test_bluerov2_fast_equals_clean(aware, mode):
    clean, fast = _both(_rov_text(faults=ROV_FAULTS, aware=aware, mode=mode))
    assert_same(clean, fast)
    assert np.all(clean.thrust[clean.t >= 20.0, 0] == 0.0)


def test_bluerov2_everything_combined_fast_equals_clean():
    """Faults with a Gauss–Markov current, the T200 curve, a dead band, a rate limit and
    saturate fault-aware allocation (bluerov2_survey_gauss_markov.yaml), 60 s.

    This once differed by 1.5e-9 relative: ``t200_inverse`` cycled for some forces and
    stopped far from the root, so a round-off difference in the requested force became
    a 1.5e-6 N difference in thrust (fixed by the rtsafe safeguard: see
    test_thrusters.test_t200_inverse_where_newton_cycles)."""
    text = (SCENARIOS / "bluerov2_survey_gauss_markov.yaml").read_text()
    text = text.replace("duration: 170.0", "duration: 60.0")
    text = text.replace("  model: t200\n", "  model: t200\n  rate_limit: 200\n  dead_band: 0.02\n")
    text = text.replace("  mode: saturate\n", "  mode: saturate\n  fault_aware: true\n")
    text += "faults:\n" + ROV_FAULTS.replace("start: 20", "start: 5.005")
    clean, fast = _both(text)
    assert_same(clean, fast)
    assert np.any(np.abs(clean.command[:, 1:]) < 0.02)  # working thrusters cross the dead band
    assert clean.current is not None and np.all(clean.thrust[clean.t >= 5.01, 0] == 0.0)


# ----------------------------------------------------------------------------- outcomes
def test_bluerov2_keeps_tracking_after_losing_a_thruster():
    sc = parse_scenario_text((SCENARIOS / "bluerov2_helix_lost_thruster.yaml").read_text(),
                             base_dir=SCENARIOS)
    st = build(sc, fast=True)
    rec = st.simulator.run(sc.simulation.duration)
    t = rec.t
    assert np.all(rec.thrust[t >= 60.0, 0] == 0.0)  # thruster 1 is lost
    late = t >= 60.0 + SETTLE_S
    err = np.linalg.norm(rec.error[late, :3], axis=1)
    assert err.max() <= HELIX_TRACK_TOL_M, err.max()
    assert np.abs(rec.error[late, 3:]).max() <= HELIX_TRACK_TOL_M  # attitude [rad] too


@pytest.mark.parametrize("aware", [False, True])
def test_paper_vehicle_heading_after_losing_a_thruster(aware):
    text = _planar_text(duration=150.0, faults="  - {thruster: 1, type: lost, start: 60}\n",
                        aware=aware)
    sc = parse_scenario_text(text, base_dir=SCENARIOS)
    st = build(sc, fast=True)
    rec = st.simulator.run(sc.simulation.duration)  # a result, not a crash
    head = np.degrees(np.abs(rec.error[:, 2]))
    before, after = head[rec.t < 60.0].max(), head[rec.t >= 60.0].max()
    assert before < HEADING_LOST_DEG
    if aware:
        assert after <= HEADING_HELD_DEG, after
    else:
        assert after > HEADING_LOST_DEG, after


# ----------------------------------------------------------------------------- scenario keys
def test_summary_windows_and_meta():
    sc = parse_scenario_text(_planar_text(faults=PLANAR_FAULTS), base_dir=SCENARIOS)
    edges = {(a, b) for _, a, b in disturbance_windows(sc)}
    assert (20.0, 30.0) in edges and (45.0, 50.005) in edges  # fault times split windows
    lines = fault_lines(sc)
    assert lines[0] == "fault: T1 lost from 30 s on"
    assert lines[1] == "fault: T2 efficiency 0.6 from 10.005 s to 45 s"
    from marine_pbc.runner import run_meta
    meta = run_meta(sc)
    assert meta["faults"][2] == {"thruster": 3, "type": "stuck", "value": None,
                                 "start": 50.005, "end": None}


@pytest.mark.parametrize("entry,key", [
    ("{thruster: 0, type: lost}", "faults[0].thruster"),
    ("{thruster: 1.5, type: lost}", "faults[0].thruster"),
    ("{thruster: 1, type: melted}", "faults[0].type"),
    ("{thruster: 1, type: efficiency}", "faults[0]"),
    ("{thruster: 1, type: efficiency, value: -0.1}", "faults[0].value"),
    ("{thruster: 1, type: lost, value: 2}", "faults[0].value"),
    ("{thruster: 1, type: lost, start: 5, end: 2}", "faults[0].end"),
    ("{thruster: 1, type: lost, when: 5}", "faults[0]"),
])
def test_bad_fault_entries(entry, key):
    with pytest.raises(ScenarioError) as exc:
        parse_scenario_text(_planar_text(faults=f"  - {entry}\n"), base_dir=SCENARIOS)
    assert str(exc.value).startswith(key), str(exc.value)


def test_bad_fault_thruster_number_and_aware_flag():
    sc = parse_scenario_text(_planar_text(faults="  - {thruster: 5, type: lost}\n"),
                             base_dir=SCENARIOS)
    with pytest.raises(ScenarioError, match=r"^faults\[0\]\.thruster: got 5, expected a "
                                            r"thruster number from 1 to 4"):
        build(sc, fast=False)
    with pytest.raises(ScenarioError, match=r"^allocation\.fault_aware"):
        parse_scenario_text(_planar_text().replace("fault_aware: false", "fault_aware: 1"),
                            base_dir=SCENARIOS)
    assert math.isinf(sc.faults[0].end)


# ----------------------------------------------------------------------------- refused
@pytest.mark.parametrize("edit, key", [
    (lambda t: t + "faults:\n  - {thruster: 1, type: stuck, value: 100, start: 10}\n",
     "faults[0].value"),  # a T200 gives at most 30.6 N
    (lambda t: t.replace("  model: t200\n", "  model: t200\n  dead_band: 2\n"),
     "thrusters.dead_band"),  # beyond the command range |V| ≤ 0.97: never any force
])
def test_what_the_thrusters_cannot_do_is_refused_before_the_run(tmp_path, capsys, edit, key):
    """Checks that need the vehicle's thrusters: run exits 2 with one line, writes nothing."""
    from marine_pbc.cli import main as cli

    text = (SCENARIOS / "bluerov2_station_keeping_current.yaml").read_text()
    text = text.replace("../models/", str(SCENARIOS.parent / "models") + "/")
    (tmp_path / "s.yaml").write_text(edit(text))
    rc = cli.main(["run", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "s.rrd")])
    err = capsys.readouterr().err.splitlines()
    assert rc == 2 and len(err) == 1 and key in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]
