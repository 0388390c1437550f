"""The PD controller (``controller.type: pd``): numpy law, fast path, stages, YAML, compare.

PD is PID without integral action: τ = g(η) − Jᵀ(K_p η̃ + K_d η̃̇) [+ M J⁻¹ η̈*]
(:mod:`marine_pbc.control.pd`), no state of its own, no energy function (NaN), tuned
defaults K_p, K_d of PID's.  Its C law (``pd_control`` in ``_controllers.c``) must equal the
numpy law at random states and over a whole run, like the other controllers.
"""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
import yaml
from conftest import MODELS, SCENARIOS
from helpers.fastpath import assert_same
from test_controller_fastpath import SHORT, run_both, scenario
from test_native_stages import (
    DRAWS,
    SEED,
    _draw_state,
    _fast,
    assert_close,
    c_energy,
    c_law,
)

from marine_pbc.cli.main import main
from marine_pbc.control.pd import PdController, PdGains
from marine_pbc.control.pid import PidController, PidGains
from marine_pbc.control.registry import CONTROLLERS
from marine_pbc.errors import GainError, ScenarioError
from marine_pbc.runner import build
from marine_pbc.scenario import scenario_from_data
from marine_pbc.sim.native import _native

needs_cc = pytest.mark.skipif(_native.compiler() is None,
                              reason="no C compiler (cc/gcc or $CC): the fast path cannot be built")


def _plant(file: str):
    data = yaml.safe_load((SCENARIOS / file).read_text())
    data["controller"] = {"type": "pd"}
    setup = build(scenario_from_data(data, SCENARIOS / file), fast=False)
    return setup.controller.plant


@pytest.mark.parametrize("file", ["paper_circle.yaml", "helix_6dof.yaml"])
@pytest.mark.parametrize("feed_forward", [False, True])
def test_pd_equals_pid_with_zero_integral_gain(file, feed_forward):
    """τ of PD equals PID's with K_i = 0 and anti-windup off, exactly (the same numpy
    expressions; K_i z = 0 adds an exact zero), at random states; no state, NaN energy."""
    plant = _plant(file)
    pd_gains = PdGains.tuned(plant, feed_forward=feed_forward)
    pd = PdController(plant, pd_gains)
    n = plant.n
    pid = PidController(plant, PidGains(pd_gains.K_p, pd_gains.K_d, np.zeros((n, n)),
                                        feed_forward=feed_forward, anti_windup=False))
    assert pd.n_states == 0 and not pd.anti_windup
    rng = np.random.default_rng(SEED)
    for _ in range(50):
        eta, nu, zeta, er, erd, erdd, d_bar = _draw_state(rng, n)
        tau, zdot = pd.evaluate(eta, nu, zeta[:0], er, erd, erdd)
        tau_pid, _ = pid.evaluate(eta, nu, zeta, er, erd, erdd)
        np.testing.assert_array_equal(tau, tau_pid)
        assert zdot.shape == (0,)
        assert math.isnan(pd.energy(eta, nu, zeta[:0], er, erd, d_bar))


def test_tuned_defaults_are_pids():
    plant = _plant("helix_6dof.yaml")
    pd, pid = PdGains.tuned(plant), PidGains.tuned(plant)
    np.testing.assert_array_equal(pd.K_p, pid.K_p)
    np.testing.assert_array_equal(pd.K_d, pid.K_d)
    assert pd.feed_forward is False
    with pytest.raises(GainError, match="K_d"):
        PdGains.tuned(plant, K_d=-np.eye(6))


def test_feed_forward_changes_the_law():
    """The feed-forward flag is read (a law ignoring it would pass the equality above)."""
    plant = _plant("paper_circle.yaml")
    a = PdController(plant, PdGains.tuned(plant))
    b = PdController(plant, PdGains.tuned(plant, feed_forward=True))
    args = (np.zeros(3), np.zeros(3), np.zeros(0), np.ones(3), np.zeros(3), np.ones(3))
    assert not np.allclose(a.evaluate(*args)[0], b.evaluate(*args)[0])


# ------------------------------------------------------------------------- fast path


@needs_cc
def test_fast_equals_clean_60s_planar():
    """60 s of the paper's circle with its disturbance and noise: every logged series of
    the fast path equals the clean path's (test_fastpath.assert_same)."""
    clean, fast = run_both(scenario("paper_circle.yaml", "pd"))
    assert np.abs(clean.tau_d).max() > 10.0  # the disturbance is on
    assert_same(clean, fast)
    assert np.all(np.isnan(fast.Hd)) and np.all(fast.zeta == 0.0)


@needs_cc
def test_fast_equals_clean_6dof_feed_forward_and_sampled():
    clean, fast = run_both(scenario("helix_6dof.yaml", "pd", SHORT, feed_forward=True),
                           SCENARIOS / "helix_6dof.yaml")
    assert_same(clean, fast)
    data = scenario("paper_circle.yaml", "pd", SHORT)
    data["controller"].update(mode="sampled", rate_hz=20.0)
    clean, fast = run_both(data)
    assert_same(clean, fast)


@needs_cc
@pytest.mark.parametrize("file, gains", [("paper_circle.yaml", {}),
                                         ("paper_circle.yaml", {"feed_forward": True}),
                                         ("helix_6dof.yaml", {"feed_forward": True})])
def test_c_law_equals_numpy_at_random_states(file, gains):
    """``mpbc_control_law`` through the table row CTRL_PD equals PdController.evaluate
    (to STAGE_RTOL: the same terms summed in another order), ζ̇ zero, energy NaN."""
    from test_native_stages import _data

    sim = _fast(_data(file, "pd", **gains), file)
    ctrl, n = sim.hook.controller, sim.n
    assert type(ctrl) is PdController and sim._ctx.ctrl_type == _native.ControllerType.PD
    rng = np.random.default_rng(SEED)
    for _ in range(DRAWS):
        eta, nu, zeta, er, erd, erdd, d_bar = _draw_state(rng, n)
        tau_py, _ = ctrl.evaluate(eta, nu, zeta[:0], er, erd, erdd)
        status, tau_c, zdot_c = c_law(sim, eta, nu, np.zeros(n), er, erd, erdd)
        assert status == _native.Status.OK
        assert_close(tau_c, tau_py, np.abs(tau_py).max(), "tau")
        assert np.all(zdot_c == 0.0)
        assert np.isnan(c_energy(sim, eta, nu, np.zeros(n), er, erd, d_bar))


# ------------------------------------------------------------------------- YAML


def _data(**controller) -> dict:
    data = copy.deepcopy(yaml.safe_load((SCENARIOS / "paper_circle.yaml").read_text()))
    data["controller"] = {"type": "pd", **controller}
    return data


def test_yaml_gains_are_read_and_recorded():
    """Given gains reach the controller, left-out ones are tuned; the record's meta holds
    the gains it ran with and the type."""
    sc = scenario_from_data(_data(gains={"K_p": [100, 200, 300], "feed_forward": True}),
                            SCENARIOS / "paper_circle.yaml")
    assert sc.controller.type == "pd" and sc.controller.baseline["feed_forward"] is True
    setup = build(sc, fast=False)
    g = setup.controller.gains
    np.testing.assert_array_equal(np.diag(g.K_p), [100, 200, 300])
    np.testing.assert_array_equal(g.K_d, PdGains.tuned(setup.controller.plant).K_d)
    assert setup.hook.nz == 0
    from marine_pbc.runner import gains_meta

    meta = gains_meta(setup.controller)["controller_gains"]
    assert meta["K_p"] == [100.0, 200.0, 300.0] and meta["feed_forward"] is True


@pytest.mark.parametrize("gains, key, expected", [
    ({"K_i": [1, 1, 1]}, "controller.gains.K_i",
     "one of K_p, K_d, feed_forward for controller.type: pd"),
    ({"K_p": [1, -1, 1]}, "controller.gains.K_p", "a symmetric positive definite matrix"),
    ({"K_d": [1, 1]}, "controller.gains.K_d", "a list of 3 numbers"),
    ({"feed_forward": "yes"}, "controller.gains.feed_forward", "true or false"),
    ({"anti_windup": True}, "controller.gains.anti_windup", "for controller.type: pd"),
])
def test_bad_gains_name_the_key(gains, key, expected):
    with pytest.raises(ScenarioError) as exc:
        scenario_from_data(_data(gains=gains), SCENARIOS / "paper_circle.yaml")
    text = str(exc.value)
    assert text.startswith(key) and expected in text and "\n" not in text


def test_unknown_type_lists_pd():
    with pytest.raises(ScenarioError, match="controller.type.*one of ida_pbc, pid, "
                                            "backstepping, pd"):
        scenario_from_data(_data(type="pdd"), SCENARIOS / "paper_circle.yaml")


def test_registry_entry():
    entry = CONTROLLERS.get("pd")
    assert entry.load() is PdController and entry.tuned and entry.matrices == ("K_p", "K_d")


@needs_cc
def test_compare_ida_pbc_against_pd(tmp_path, capsys):
    data = yaml.safe_load((SCENARIOS / "paper_circle.yaml").read_text())
    data["model"]["file"] = str(MODELS / "open_frame_uuv.xml")
    data["simulation"]["duration"] = 30.0  # past the body step at 20 s
    path = tmp_path / "circle.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["compare", str(path), "--controllers", "ida_pbc,pd", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["controller"] for r in rows] == ["ida_pbc", "pd"]
    assert all(r["status"] == "ok" and r["simulator"] == "fast" for r in rows)
    # no integral action: the body step leaves PD an offset IDA-PBC's integral removes
    assert rows[1]["windows"][1]["rms_position_m"] > rows[0]["windows"][1]["rms_position_m"]
