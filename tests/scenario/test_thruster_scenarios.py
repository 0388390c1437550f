"""Scenario keys of the thruster models (thrusters.model, curve, limit per thruster, dead_band,
rate_limit) and runs built from them on both simulators."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from conftest import SCENARIOS

from marine_pbc.actuation.thrusters import T200, T200_V_PEAK
from marine_pbc.errors import ScenarioError
from marine_pbc.runner import build, run_scenario
from marine_pbc.scenario import load_scenario, parse_scenario, with_overrides
from marine_pbc.sim.native import _native

SAME_RTOL = 1e-10
"""As tests/sim/test_fastpath.py: fast vs clean, per series, relative to the series'
largest value."""

BASE = yaml.safe_load((SCENARIOS / "station_keeping_saturation.yaml").read_text())


def scenario(**thrusters):
    d = copy.deepcopy(BASE)
    d["thrusters"] = thrusters
    return parse_scenario(d, base_dir=SCENARIOS)


def test_keys_parse():
    s = scenario(model="t200", limit=[[-20, 25], [-20, 25], [-15, 30], [-20, 25]], dead_band=0.02,
                 rate_limit=100, time_constant=0.1)
    t = s.thrusters
    assert t.model == "t200" and t.per_thruster and t.limits[2] == (-15.0, 30.0)
    assert t.dead_band == 0.02 and t.rate_limit == 100.0 and t.needs_model
    s = scenario(curve=[[-1, -30], [0, 0], [1, 40]])  # a curve implies model: table
    assert s.thrusters.model == "table" and s.thrusters.curve[2] == (1.0, 40.0)
    assert not scenario(limit=40).thrusters.needs_model  # ideal: the simulators as before
    assert scenario(model="ideal", limit=40).thrusters == scenario(limit=40).thrusters


@pytest.mark.parametrize("thr, key", [
    ({"model": "t300"}, "thrusters.model"),
    ({"model": "t200", "curve": [[0, 0], [1, 1]]}, "thrusters.curve"),
    ({"model": "table"}, "thrusters.curve"),
    ({"curve": [[0, 0], [1, 1], [0.5, 2]]}, "thrusters.curve"),
    ({"curve": [[0, 0], [1, -1]]}, "thrusters.curve"),
    ({"curve": [[0, 0]]}, "thrusters.curve"),
    ({"dead_band": -0.1}, "thrusters.dead_band"),
    ({"rate_limit": 0}, "thrusters.rate_limit"),
    ({"limit": [[-1, 1], [2, 1]]}, "thrusters.limit[1]"),
    ({"limit": [[-1, 1], [0, 1, 2]]}, "thrusters.limit[1]"),
    ({"lmit": 3}, "thrusters.lmit"),
])
def test_bad_keys_name_the_path(thr, key):
    with pytest.raises(ScenarioError) as info:
        scenario(**thr)
    assert str(info.value).startswith(f"{key}: ")
    assert "\n" not in str(info.value)


def test_build_time_errors_name_the_path():
    with pytest.raises(ScenarioError, match=r"^thrusters\.limit: .*or 4 pairs"):
        build(scenario(limit=[[-1, 1]] * 3))
    # limits that exclude zero force are refused as soon as the file is read
    with pytest.raises(ScenarioError, match=r"^thrusters\.limit: .*min <= 0 <= max"):
        scenario(model="t200", limit=[35, 40])


def test_saturate_allowed_with_a_curve_and_no_limit():
    d = copy.deepcopy(BASE)
    d["thrusters"] = {"model": "t200"}
    s = parse_scenario(d, base_dir=SCENARIOS)
    assert s.allocation.mode == "saturate"
    d["thrusters"] = {"model": "ideal"}
    with pytest.raises(ScenarioError, match="^allocation.mode: "):
        parse_scenario(d, base_dir=SCENARIOS)


def test_t200_build_ranges_and_allocator_limits():
    setup = build(scenario(model="t200", limit=[-20, 25]))
    th = setup.thrusters
    assert th.curve is T200
    np.testing.assert_allclose(th.force_range, [[-20.0, 25.0]] * 4, atol=1e-12)
    np.testing.assert_array_equal(setup.hook.allocator.limits, th.force_range)
    setup = build(scenario(model="t200"))
    np.testing.assert_array_equal(setup.thrusters.command_range, [[-T200_V_PEAK, T200_V_PEAK]] * 4)


@pytest.mark.skipif(_native.compiler() is None, reason="no C compiler: no fast path")
def test_t200_scenario_runs_fast_and_matches_clean():
    """T200 curve, per-thruster asymmetric limits, dead band, rate limit and saturate allocation
    on the station-keeping scenario: the fast path runs it (no fallback) and equals the clean."""
    s = with_overrides(scenario(model="t200", limit=[[-20, 28], [-18, 30], [-20, 28], [-22, 30]],
                                dead_band=0.03, rate_limit=120, time_constant=0.2), duration=30.0)
    fast = run_scenario(s, fast=None)
    assert fast.path == "fast"
    clean = run_scenario(s, fast=False).record
    rec = fast.record
    assert clean.saturated.any()
    assert np.abs(rec.command).max() <= T200_V_PEAK  # commands in V
    for name in clean.SERIES:
        a, b = getattr(clean, name), getattr(rec, name)
        if a.dtype == bool:
            np.testing.assert_array_equal(b, a, err_msg=name)
            continue
        scale = max(float(np.abs(a).max()), 1e-300)
        assert float(np.abs(b - a).max()) <= SAME_RTOL * scale, name


def test_ideal_with_loose_rate_limit_is_bit_for_bit_ideal():
    """A thruster model that never binds (ideal, rate limit 1e12 N/s) changes nothing: the
    applied forces and the trajectory are those of the ideal thrusters, bit for bit."""
    base = with_overrides(load_scenario(SCENARIOS / "paper_circle.yaml"), duration=5.0)
    ideal = run_scenario(base, fast=False).record
    d = yaml.safe_load((SCENARIOS / "paper_circle.yaml").read_text())
    d.setdefault("thrusters", {})
    d["thrusters"] = dict(d["thrusters"] or {}, rate_limit=1e12)
    loose = run_scenario(with_overrides(parse_scenario(d, base_dir=SCENARIOS), duration=5.0),
                         fast=False).record
    for name in ("eta", "nu", "thrust", "command", "tau_c", "Hd"):
        np.testing.assert_array_equal(getattr(loose, name), getattr(ideal, name), err_msg=name)
    np.testing.assert_array_equal(ideal.command, ideal.thrust)  # ideal: command = force
