"""The baseline controllers on the native fast path (``_controllers.c``) against numpy.

Pattern of ``tests/sim/test_fastpath.py``: the same scenario run on the clean numpy path (the
oracle: :mod:`marine_pbc.control.pid`, :mod:`marine_pbc.control.backstepping` through ClosedLoop)
and on
the fast path, every logged series compared.  60 s closed loops with the paper's
disturbance and noise (planar) and the 6-DOF helix with a body step; shorter variants
for sampled control, feed-forward and anti-windup under saturating thrusters.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from conftest import SCENARIOS

# Fast vs clean (test_fastpath.assert_same, SAME_RTOL = 1e-10, the requirement): per
# logged series, relative to max |clean| over the run. Same arithmetic in a different order
# (C loops vs numpy): rounding only (measured ≤ 1e-14 over 60 s).
from helpers.fastpath import assert_same

from marine_pbc.runner import build
from marine_pbc.scenario import scenario_from_data
from marine_pbc.sim.native import _native
from marine_pbc.sim.native.fast import FastSimulator

pytestmark = pytest.mark.skipif(
    _native.compiler() is None,
    reason="no C compiler (cc/gcc or $CC): the fast path cannot be built",
)


DURATION = 60.0
"""Issue requirement: the length of the fast-vs-clean comparison runs [s]."""

SHORT = 20.0
"""Variant runs (sampled, feed-forward, saturation) [s]."""


def scenario(file: str, kind: str, duration: float = DURATION, **gains):
    data = copy.deepcopy(yaml.safe_load((SCENARIOS / file).read_text()))
    data["simulation"]["duration"] = duration
    ctrl = {k: v for k, v in data["controller"].items() if k not in ("gains", "type")}
    data["controller"] = {**ctrl, "type": kind, "gains": gains}
    return data


def run_both(data, path=SCENARIOS / "paper_circle.yaml"):
    sc = scenario_from_data(data, path)
    recs = []
    for fast in (False, True):
        s = build(sc, fast=fast)
        assert isinstance(s.simulator, FastSimulator) == fast, s.reason  # never falls back
        recs.append(s.simulator.run(sc.simulation.duration))
    return recs




CASES = [
    ("paper_circle.yaml", "pid", {}),
    ("paper_circle.yaml", "backstepping", {}),
    ("paper_circle.yaml", "backstepping", {"integral": True}),
    ("helix_6dof.yaml", "pid", {}),
    ("helix_6dof.yaml", "backstepping", {"integral": True}),
]


@pytest.mark.parametrize("file, kind, gains", CASES)
def test_fast_equals_clean_60s(file, kind, gains):
    clean, fast = run_both(scenario(file, kind, **gains))
    assert np.abs(clean.tau_d).max() > 10.0  # the disturbance is on
    assert_same(clean, fast)
    if kind == "pid":
        assert np.all(np.isnan(fast.Hd))
    else:
        assert np.all(np.isfinite(fast.Hd))


@pytest.mark.parametrize("kind, gains", [("pid", {"feed_forward": True}),
                                         ("backstepping", {"integral": True})])
def test_sampled_fast_equals_clean(kind, gains):
    data = scenario("paper_circle.yaml", kind, SHORT, **gains)
    data["controller"].update(mode="sampled", rate_hz=25)
    assert_same(*run_both(data))


def test_pid_anti_windup_under_saturation():
    """Saturating ±40 N thrusters (saturate allocation, thruster lag): the anti-windup
    hook acts (z differs with and without it) and both paths agree."""
    z_end = {}
    for anti_windup in (True, False):
        data = scenario("station_keeping_saturation.yaml", "pid", SHORT,
                        K_p=[2000, 2000, 400], anti_windup=anti_windup)
        clean, fast = run_both(data)
        assert clean.saturated.any()
        assert_same(clean, fast)
        z_end[anti_windup] = clean.zeta[-1]
    assert np.abs(z_end[True] - z_end[False]).max() > 1e-3


@pytest.mark.parametrize("file, mode", [("paper_circle.yaml", "pseudo_inverse"),
                                        ("station_keeping_saturation.yaml", "saturate")])
def test_pid_anti_windup_with_fault_aware_allocation(file, mode):
    """The anti-windup's feasibility test is that of the fault state's allocator (τ less
    the stuck forces, B without the lost thruster), in C as in numpy, on the fast path:
    a stuck thruster while the circle is tracked (feasible only for the fault state's
    test: B u ≠ τ), then a lost one (under the saturating step in the second file)."""
    data = scenario(file, "pid", SHORT, anti_windup=True)
    data["allocation"] = {"mode": mode, "fault_aware": True}
    if mode == "saturate":
        data["controller"]["gains"]["K_p"] = [2000, 2000, 400]
    data["faults"] = [{"thruster": 4, "type": "stuck", "value": 5.0, "start": 2, "end": 8},
                      {"thruster": 1, "type": "lost", "start": 15}]
    clean, fast = run_both(data, SCENARIOS / file)
    assert np.all(clean.thrust[(clean.t >= 2.0) & (clean.t < 8.0), 3] == 5.0)
    assert np.all(clean.thrust[clean.t >= 15.0, 0] == 0.0)
    assert clean.saturated[clean.t >= 15.0].any() == (mode == "saturate")
    assert_same(clean, fast)
