"""A user's controller in Python and the step-wise simulation, against the built-in loop.

The oracle is the built-in sampled controller on the fast path: a Python object following
the public protocol (``compute(t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot) -> tau``)
that computes the same law must give the same trajectory with C integrating between its
samples; a step-wise :class:`marine_pbc.stepping.Simulation` given the same commands must
too; two simulations stepped alternately must give each one's bits; bad commands and
broken controllers are one :class:`ControllerError` naming them.
"""

from __future__ import annotations

import numpy as np
import pytest

from marine_pbc.api import controller_of, load
from marine_pbc.control.external import ExternalController, SampledLaw
from marine_pbc.errors import ControllerError
from marine_pbc.runner import build, run_scenario
from marine_pbc.stepping import Simulation

SAME_TRAJECTORY_M = 1e-12
"""The issue's bound for a Python re-implementation of sampled IDA-PBC over 60 s: the
numpy law and the C law agree to round-off (~1e-16 relative per sample) and the closed
loop is stable, so the pose differs by round-off only (measured 9e-16 m)."""

DURATION_S = 60.0
RATE_HZ = 20.0
OVERRIDES = {"controller.mode": "sampled", "controller.rate_hz": RATE_HZ}


@pytest.fixture(scope="module")
def scenario():
    return load("paper_circle", OVERRIDES, duration=DURATION_S)


@pytest.fixture(scope="module")
def builtin(scenario):
    res = run_scenario(scenario)
    assert res.path == "fast"
    return res.record


class ReimplementedIdaPbc:
    """What a user writes: the scenario's IDA-PBC law (39)-(40) behind the public protocol,
    with its own ζ advanced by forward Euler over the control period."""

    def __init__(self, controller, period):
        self.law, self.period = controller, period
        self.zeta = np.zeros(controller.n)
        self.resets = 0

    def reset(self):
        self.zeta = np.zeros(self.law.n)
        self.resets += 1

    def compute(self, t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot):
        tau, zeta_dot = self.law.evaluate(eta, nu, self.zeta, eta_ref, eta_ref_dot,
                                          eta_ref_ddot)
        self.zeta = self.zeta + self.period * zeta_dot
        return tau


def _pose_gap(a, b) -> float:
    assert a.length == b.length
    return float(np.abs(a.eta[: a.length] - b.eta[: b.length]).max())


def test_python_ida_pbc_on_the_fast_path_equals_the_builtin(scenario, builtin):
    setup = build(scenario)
    user = ReimplementedIdaPbc(setup.controller, setup.hook.period)
    res = run_scenario(scenario, controller=user)
    assert res.path == "fast"
    assert user.resets == 1  # reset() called once, when the run started
    assert _pose_gap(res.record, builtin) <= SAME_TRAJECTORY_M
    assert np.isnan(res.record.Hd).all()  # no energy(): NaN logged


def test_sampled_law_wraps_a_builtin_with_its_energy(scenario, builtin):
    setup = build(scenario)
    law = SampledLaw(setup.controller, setup.hook.period)
    res = run_scenario(scenario, controller=law)
    assert _pose_gap(res.record, builtin) <= SAME_TRAJECTORY_M
    assert np.isfinite(res.record.Hd).all() and res.record.Hd[0] > 0


def test_stepwise_simulation_reproduces_the_builtin_run(scenario, builtin):
    law = controller_of(scenario)  # the README's way: the scenario's IDA-PBC as a user object
    assert isinstance(law, SampledLaw) and law.period == pytest.approx(1.0 / RATE_HZ)
    sim = Simulation(scenario)
    obs = sim.reset()
    steps = 0
    while not sim.done:
        obs = sim.step(law.compute(obs.t, obs.eta, obs.nu, obs.eta_ref, obs.eta_ref_dot,
                                   obs.eta_ref_ddot))
        steps += 1
    assert steps == round(DURATION_S * RATE_HZ)
    assert obs.t == pytest.approx(DURATION_S)
    final = law.compute(obs.t, obs.eta, obs.nu, obs.eta_ref, obs.eta_ref_dot, obs.eta_ref_ddot)
    rec = sim.finish(final).record
    assert _pose_gap(rec, builtin) <= SAME_TRAJECTORY_M
    assert np.abs(rec.tau_c - builtin.tau_c).max() <= 1e-9  # τ of ~10 N to round-off


def test_clean_and_fast_stepwise_agree_with_noise():
    """The paper scenario's noise: the clean path's draws and the fast path's tables are the
    same draws in the same order, so the two step-wise runs agree to round-off."""
    sc = load("paper_circle", OVERRIDES, duration=5.0)
    recs = []
    for fast in (True, False):
        sim = Simulation(sc, fast=fast)
        obs = sim.reset(seed=3)
        assert sim.simulator_path.startswith("fast" if fast else "clean")
        while not sim.done:
            obs = sim.step(-5.0 * obs.error - 2.0 * obs.nu)
        recs.append(sim.finish().record)
    assert _pose_gap(*recs) <= SAME_TRAJECTORY_M
    assert not np.array_equal(recs[0].eta, load_noise_free_eta(sc))


def load_noise_free_eta(sc):
    """The same PD run without noise (shows the noise was in the loop)."""
    sim = Simulation(load("paper_circle", {**OVERRIDES, "noise": None}, duration=5.0))
    obs = sim.reset(seed=3)
    while not sim.done:
        obs = sim.step(-5.0 * obs.error - 2.0 * obs.nu)
    return sim.finish().record.eta


def test_two_simulations_stepped_alternately_give_each_ones_bits():
    sc = load("paper_circle", OVERRIDES, duration=3.0)
    alone = []
    for seed in (1, 2):
        sim = Simulation(sc)
        obs = sim.reset(seed=seed)
        while not sim.done:
            obs = sim.step(-4.0 * obs.error - obs.nu)
        alone.append(sim.finish().record)
    a, b = Simulation(sc), Simulation(sc)
    oa, ob = a.reset(seed=1), b.reset(seed=2)
    while not a.done:
        oa = a.step(-4.0 * oa.error - oa.nu)
        ob = b.step(-4.0 * ob.error - ob.nu)
    for got, want in zip((a.finish().record, b.finish().record), alone, strict=True):
        assert np.array_equal(got.eta, want.eta)
        assert np.array_equal(got.thrust, want.thrust)


def test_thruster_commands_bypass_the_allocation():
    sc = load("paper_circle", OVERRIDES, duration=1.0)
    sim = Simulation(sc, command="thrusters")
    sim.reset()
    u = np.linspace(-3.0, 3.0, sim.m)
    while not sim.done:
        obs = sim.step(u)
    assert np.allclose(obs.thrust, u)  # ideal thrusters: applied = commanded
    rec = sim.finish().record
    assert np.allclose(rec.tau_c[:-1], (sim_B(sc) @ u)[None, :])


def sim_B(sc):
    return build(sc).vehicle.B


class _Broken:
    def __init__(self, out=None, exc=None):
        self.out, self.exc = out, exc

    def compute(self, t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot):
        if self.exc is not None:
            raise self.exc
        return self.out


@pytest.mark.parametrize(("user", "match"), [
    (_Broken(out=np.zeros(2)), r"controller _Broken returned shape \(2,\) at t = 0.0000 s, "
                               r"expected tau of shape \(3,\)"),
    (_Broken(out=[np.nan, 0, 0]), "controller _Broken returned non-finite values"),
    (_Broken(out="x"), "controller _Broken returned str"),
    (_Broken(exc=KeyError("gain")), "controller _Broken raised at t = 0.0000 s: KeyError"),
])
@pytest.mark.parametrize("fast", [True, False])
def test_a_broken_controller_is_one_error_naming_it(user, match, fast):
    sc = load("paper_circle", OVERRIDES, duration=0.5)
    with pytest.raises(ControllerError, match=match):
        run_scenario(sc, controller=user, fast=fast)


def test_an_object_without_compute_is_refused():
    with pytest.raises(ControllerError, match="has no compute"):
        ExternalController(object(), 3)


@pytest.mark.parametrize(("command", "match"), [
    (np.zeros(2), r"step command: got shape \(2,\), expected tau of shape \(3,\)"),
    ([0.0, np.inf, 0.0], "non-finite"),
    ({"a": 1}, "step command: got"),
])
def test_bad_step_commands(command, match):
    sim = Simulation(load("paper_circle", OVERRIDES, duration=0.5))
    sim.reset()
    with pytest.raises(ControllerError, match=match):
        sim.step(command)
    sim.step(np.zeros(3))  # the simulation is still usable


def test_continuous_python_controller_runs_on_the_clean_path_and_says_why():
    sc = load("paper_circle", duration=0.2)  # continuous mode
    law = SampledLaw(build(sc).controller, sc.simulation.dt)
    notes = []
    res = run_scenario(sc, controller=law, notify=notes.append)
    assert res.reason is not None and "continuous mode" in res.reason
    assert any("continuous mode" in n for n in notes)


def test_fast_simulations_in_two_threads_give_each_ones_bits():
    """The C run entry points release the GIL (ctypes) and keep their context per thread,
    counting who installed the callback: two runs at once give the bits of each alone."""
    import threading

    scs = [load("paper_circle", {"seed": s}, duration=20.0) for s in (1, 2)]
    alone = [run_scenario(sc).record for sc in scs]
    got: dict = {}

    def work(i):
        got[i] = run_scenario(scs[i]).record

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i in range(2):
        assert np.array_equal(got[i].eta, alone[i].eta)


def test_the_record_names_a_users_controller(scenario):
    res = run_scenario(load("paper_circle", OVERRIDES, duration=0.5),
                       controller=ReimplementedIdaPbc(build(scenario).controller, 0.05))
    assert res.record.meta["controller_type"] == "python (ReimplementedIdaPbc)"
