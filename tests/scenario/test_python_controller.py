"""``controller.type: python``: the scenario names a user's factory (``controller.entry``,
``controller.params``); reading it imports nothing, building the run imports and calls it,
only when code is allowed; every failure is one ControllerError/ScenarioError line naming
the key; a sampled Python controller runs on the fast path and computes what its law says.

The controllers are tests/helpers/user_controllers.py (``pythonpath = ["tests"]``).
"""

from __future__ import annotations

import copy
import sys

import numpy as np
import pytest
from conftest import SCENARIOS
from helpers import user_controllers as uc

import marine_pbc
from marine_pbc.errors import ControllerError, ScenarioError, SimulationError
from marine_pbc.scenario import read_scenario_data, scenario_from_data

CLEAN = SCENARIOS / "paper_circle_clean.yaml"
BASE = read_scenario_data(CLEAN)[0]

DURATION_S = 0.5
"""Simulated time of each run [s]: 50 steps, 10 samples at RATE_HZ (enough to see the law
and the hold; the runs stay a few ms on the fast path)."""

RATE_HZ = 20.0
SAMPLE_STEPS = 5
"""Steps per sample: 1 / (RATE_HZ × dt) with dt = 0.01 s."""

SAMPLES = 11
"""Samples in a run: t = 0, 0.05, ..., 0.5 s (the last one for the final recorded row)."""

LAW_ATOL_N = 1e-9
"""|τ| tolerance when recomputing the PD law from the recorded state [N, N m]: the same
numpy expression on the state the C side measured (the recorded η, ν are those values,
possibly differing in the last bit of the pose extraction); τ is O(100 N)."""

PD = "helpers.user_controllers:make_pd"

BASE_CONFIG = scenario_from_data(BASE, CLEAN).controller
"""An IDA-PBC controller config (no entry)."""


def python_data(entry: str = PD, **controller) -> dict:
    """paper_circle_clean (short) with a sampled ``controller.type: python``."""
    data = copy.deepcopy(BASE)
    data["simulation"]["duration"] = DURATION_S
    ctrl = {"type": "python", "mode": "sampled", "rate_hz": RATE_HZ, "entry": entry,
            **controller}
    data["controller"] = {k: v for k, v in ctrl.items() if v is not None}  # None: left out
    return data


def scenario(entry: str = PD, **controller):
    return scenario_from_data(python_data(entry, **controller), CLEAN)


# ------------------------------------------------------------------------- reading


def test_reading_keeps_entry_and_params_and_imports_nothing():
    name = "helpers.user_controllers_never_written"
    sc = scenario(f"{name}:make", params={"kp": [1, 2, 3], "label": "x"})
    assert name not in sys.modules  # reading (as validate does) does not import the entry
    cfg = sc.controller
    assert (cfg.type, cfg.entry) == ("python", f"{name}:make")
    assert dict(cfg.params) == {"kp": [1, 2, 3], "label": "x"}
    with pytest.raises(TypeError):
        cfg.params["kp"] = 0  # read-only
    assert cfg.entry_dir == SCENARIOS.resolve()
    assert cfg.period == pytest.approx(1 / RATE_HZ, rel=1e-12)
    assert cfg.period == 0.01 * SAMPLE_STEPS  # the loop's own product, bit for bit
    assert cfg.S11 is None and cfg.baseline is None
    continuous = scenario(mode="continuous", rate_hz=None)
    assert continuous.controller.period is None


def test_the_entrys_files_are_found_without_importing_them():
    """The run's inputs (no output may replace them): the module and its packages."""
    from helpers.paths import REPO

    from marine_pbc.control.python_entry import entry_files

    name = "helpers.user_controllers_found_only"
    cfg = scenario("helpers.user_controllers:make_pd").controller
    before = set(sys.modules)
    helpers = REPO / "tests" / "helpers"
    assert entry_files(cfg) == [helpers / "__init__.py", helpers / "user_controllers.py"]
    assert set(sys.modules) == before  # nothing imported (helpers already was, here)
    assert entry_files(scenario(f"{name}:make").controller) == [helpers / "__init__.py"]
    assert name not in sys.modules
    assert entry_files(BASE_CONFIG) == []


def _without(data: dict, key: str) -> dict:
    data["controller"].pop(key)
    return data


BAD_FORMS = [
    # (id, data, key path, fragment of the expectation)
    ("entry missing", _without(python_data(), "entry"), "controller.entry",
     "'package.module:factory'"),
    ("entry not a string", python_data(3), "controller.entry", "a string"),
    ("no colon", python_data("helpers.user_controllers"), "controller.entry", "a colon"),
    ("two colons", python_data("a:b:c"), "controller.entry", "a colon"),
    ("empty attribute", python_data("helpers:"), "controller.entry", "a colon"),
    ("not identifiers", python_data("my-pkg.x:make"), "controller.entry", "a module path"),
    ("params a list", python_data(params=[1, 2]), "controller.params", "a mapping"),
    ("params reserved n", python_data(params={"n": 3}), "controller.params.n",
     "other than n, period, plant"),
    ("params reserved plant", python_data(params={"plant": 1}), "controller.params.plant",
     "other than n, period, plant"),
    ("params key not an identifier", python_data(params={"k-p": 1}), "controller.params.k-p",
     "a Python identifier"),
    ("gains with python", python_data(gains={"K_d": [1, 1, 1]}), "controller.gains",
     "no gains with controller.type: python"),
]


def _other_type(kind: str, key: str, value) -> dict:
    data = copy.deepcopy(BASE)
    data["controller"]["type"] = kind
    if kind != "ida_pbc":
        data["controller"].pop("gains")
    data["controller"][key] = value
    return data


BAD_FORMS += [
    ("entry with ida_pbc", _other_type("ida_pbc", "entry", PD), "controller.entry",
     "no entry with controller.type: ida_pbc"),
    ("params with pid", _other_type("pid", "params", {"omega": 1}), "controller.params",
     "no params with controller.type: pid"),
]


@pytest.mark.parametrize("data,key,fragment", [c[1:] for c in BAD_FORMS],
                         ids=[c[0] for c in BAD_FORMS])
def test_a_malformed_python_controller_is_refused_naming_the_key(data, key, fragment):
    with pytest.raises(ScenarioError) as info:
        scenario_from_data(data, CLEAN)
    msg = str(info.value)
    assert info.value.key_path == key, msg
    assert fragment in msg and msg.splitlines() == [msg]


# ------------------------------------------------------------------------- running


@pytest.fixture(scope="module")
def pd_run():
    """The sampled PD of user_controllers through the YAML route (one shared run)."""
    uc.BUILT.clear()
    sc = scenario(params={"omega": 1.5, "energy": True})
    return sc, marine_pbc.run(sc, allow_code=True), list(uc.BUILT)


def test_a_sampled_python_controller_runs_on_the_fast_path(pd_run):
    sc, res, _ = pd_run
    assert res.simulator == "fast" and res.reason is None
    assert res.summary().splitlines()[-1] == "simulator: fast"
    assert res.record.meta["controller_type"] == "python"


def test_the_factory_gets_params_and_the_context(pd_run):
    sc, _, built = pd_run
    assert len(built) == 1
    call = built[0]
    assert (call["n"], call["omega"]) == (3, 1.5)
    assert call["period"] == 0.01 * SAMPLE_STEPS
    assert call["plant"].M.shape == (3, 3)  # the design model (here the vehicle's own)


def test_the_record_holds_what_the_users_law_computes_held_between_samples(pd_run):
    sc, res, built = pd_run
    rec = res.record
    m = np.diag(built[0]["plant"].M)
    law = uc.PlanarPd(m * 1.5**2, 2 * 1.5 * m)
    reference = sc.reference.build()
    samples = range(0, rec.length - 1, SAMPLE_STEPS)
    for k in samples:
        ref = reference.evaluate(float(rec.t[k]))
        tau = law.compute(rec.t[k], rec.eta[k].copy(), rec.nu[k].copy(), *ref)
        np.testing.assert_allclose(rec.tau_c[k], tau, rtol=0, atol=LAW_ATOL_N, err_msg=k)
        held = rec.tau_c[k : min(k + SAMPLE_STEPS, rec.length - 1)]
        assert (held == rec.tau_c[k]).all(), k  # zero-order hold until the next sample
        e = rec.eta[k] - ref[0]
        assert rec.Hd[k] == pytest.approx(0.5 * e @ (m * 1.5**2 * e), rel=1e-9)
    assert np.abs(rec.tau_c[0]).max() > 1.0  # a real command: the check above can fail


def test_the_yaml_route_equals_the_python_object_route(pd_run):
    """``api.run(sc, controller=obj)`` (no flag: the user wrote the code) runs the same
    object the factory would make: the same record, bit for bit."""
    sc, res, built = pd_run
    m = np.diag(built[0]["plant"].M)
    obj = uc.PlanarPd(m * 1.5**2, 2 * 1.5 * m, with_energy=True)
    direct = marine_pbc.run(sc, controller=obj)  # a python scenario, but no entry imported
    np.testing.assert_array_equal(direct.record.eta, res.record.eta)
    np.testing.assert_array_equal(direct.record.tau_c, res.record.tau_c)
    assert obj.resets >= 1 and obj.calls == SAMPLES, (obj.resets, obj.calls)


def test_a_scenario_file_runs_no_code_unless_allowed():
    uc.BUILT.clear()
    with pytest.raises(ControllerError) as info:
        marine_pbc.run(scenario())
    msg = str(info.value)
    assert msg.splitlines() == [msg]
    assert "controller.entry 'helpers.user_controllers:make_pd'" in msg
    assert "--allow-code" in msg and "allow_code=True" in msg
    assert uc.BUILT == []  # refused before the factory was called


def test_the_factory_takes_only_the_context_keywords_it_names():
    res = marine_pbc.run(scenario("helpers.user_controllers:make_pd_gains",
                                  params={"kp": [300, 400, 130], "kd": [600, 800, 260]}),
                         allow_code=True)
    assert np.abs(res.record.tau_c[0]).max() > 1.0
    uc.BUILT.clear()
    marine_pbc.run(scenario("helpers.user_controllers:make_pd_kwargs",
                            params={"kp": [1, 1, 1], "kd": [1, 1, 1]}), allow_code=True)
    assert set(uc.BUILT[0]) == {"kp", "kd", "n", "period", "plant"}


def test_a_continuous_python_controller_runs_on_the_clean_path_with_the_warning():
    notes = []
    res = marine_pbc.run(scenario(mode="continuous", rate_hz=None,
                                  params={"omega": 1.0}),
                         allow_code=True, notify=notes.append)
    assert res.simulator == "clean"
    assert any(n.startswith("warning: using the clean numpy path") for n in notes), notes


BUILD_ERRORS = [
    ("module does not import", "helpers.no_such_module:make",
     ["a module that imports", "ModuleNotFoundError", "No module named 'helpers.no_such_module'"]),
    ("attribute missing", "helpers.user_controllers:make_nothing",
     ["has no attribute 'make_nothing'"]),
    ("not callable", "helpers.user_controllers:NOT_CALLABLE", ["a callable factory", "int 3"]),
    ("factory raises", "helpers.user_controllers:make_failing",
     ["the factory helpers.user_controllers:make_failing raised RuntimeError: gain 1.0 is not "
      "allowed"]),
    ("no compute", "helpers.user_controllers:make_no_compute",
     ["returned object", "compute(t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot)"]),
]


@pytest.mark.parametrize("entry,fragments", [c[1:] for c in BUILD_ERRORS],
                         ids=[c[0] for c in BUILD_ERRORS])
def test_an_entry_that_cannot_be_built_is_one_line_naming_it(entry, fragments):
    with pytest.raises(ControllerError) as info:
        marine_pbc.run(scenario(entry), allow_code=True)
    msg = str(info.value)
    assert msg.startswith("controller.entry: ") and msg.splitlines() == [msg]
    for f in fragments:
        assert f in msg, (f, msg)


def test_a_factory_given_a_wrong_parameter_says_so():
    with pytest.raises(ControllerError, match=r"make_pd raised TypeError: .*'omegaa'.*\(called "
                                              r"with omegaa, n, period, plant\)"):
        marine_pbc.run(scenario(params={"omegaa": 2.0}), allow_code=True)


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "clean"])
@pytest.mark.parametrize("entry,fragment", [
    ("helpers.user_controllers:make_raising",
     "raised at t = 0.2500 s: ValueError: the user's law failed"),
    ("helpers.user_controllers:make_wrong_shape",
     "returned shape (2,) at t = 0.0000 s, expected tau of shape (3,)"),
], ids=["raises", "wrong shape"])
def test_a_controller_failing_while_running_is_a_controller_error_on_both_paths(
        entry, fragment, fast):
    """Not a SimulationError (a failed run, exit 1): the user's code is at fault (exit 2),
    on the clean path too, where the callback's error comes out wrapped."""
    with pytest.raises(ControllerError) as info:
        marine_pbc.run(scenario(entry), allow_code=True, fast=fast)
    assert not isinstance(info.value, SimulationError)
    msg = str(info.value)
    assert msg.startswith(f"controller {entry} {fragment}"), msg
    assert msg.splitlines() == [msg]


def test_a_study_task_runs_code_only_when_allowed():
    """The sweep worker: ``Task.allow_code`` reaches the runner (a refused run is its
    row's error, never an exception)."""
    from marine_pbc.studies.worker import Task, execute

    data = python_data(params={"omega": 1.0})
    refused = execute(Task(0, 1, {}, data, str(CLEAN)))
    assert refused["status"] == "error" and "--allow-code" in refused["message"]
    ok = execute(Task(0, 1, {}, data, str(CLEAN), allow_code=True))
    assert ok["status"] == "ok" and ok["simulator"] == "fast", ok


def test_the_readme_own_controller_block_runs(tmp_path, monkeypatch, capsys):
    """README "Your own controller": the Python-object way, run as written."""
    import re

    from helpers.paths import REPO

    text = (REPO / "README.md").read_text()
    start = text.index("\n### Your own controller\n")
    section = text[start:text.index("\n## ", start)]
    block = re.findall(r"```python\n(.*?)```", section, flags=re.S)[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "README.md", "exec"), {"__name__": "readme"})  # noqa: S102
    simulator, rms = capsys.readouterr().out.split()
    assert simulator == "fast" and 0 < float(rms) < 1.0  # tracks the 3.5 m circle
    yaml_block = re.findall(r"```yaml\n(.*?)```", section, flags=re.S)[0]
    import yaml

    ctrl = yaml.safe_load(yaml_block)["controller"]
    data = python_data(ctrl["entry"], params=ctrl["params"])
    assert scenario_from_data(data, CLEAN).controller.entry == "my_controllers:make_pd"


def test_python_is_a_registered_type_but_never_a_default_or_tuned():
    from marine_pbc import runner
    from marine_pbc.analysis.compare import DEFAULT_CONTROLLERS, variant_data
    from marine_pbc.control.external import ExternalController
    from marine_pbc.control.registry import CONTROLLERS

    entry = CONTROLLERS.get("python")
    assert CONTROLLERS.names[-1] == "python" and entry.runs_code and not entry.tuned
    assert entry.load() is ExternalController
    assert [e.name for e in CONTROLLERS if e.runs_code] == ["python"]
    assert "python" not in DEFAULT_CONTROLLERS.split(",")
    assert ExternalController not in runner._tuned_classes()
    # compare's other controllers replace a python scenario's (its entry and params go)
    ctrl = variant_data(python_data(params={"omega": 2.0}), "pid")["controller"]
    assert ctrl["type"] == "pid" and "entry" not in ctrl and "params" not in ctrl
    with pytest.raises(ScenarioError, match="^controller.type"):  # made up: no tuned entry
        variant_data(copy.deepcopy(BASE), "python")


SAME_LAW_ATOL_M = 1e-9
"""|η| agreement [m, rad] of the user's PD and the built-in ``pd`` (the same law with the
same tuned gains K_p = mᵢω², K_d = 2ωmᵢ, no restoring term in the plane) over
DURATION_S: only the order of the floating-point operations differs."""


def test_the_users_pd_reproduces_the_built_in_pd(pd_run):
    sc, res, _ = pd_run
    data = python_data(params={"omega": 1.0})
    ours = marine_pbc.run(scenario_from_data(data, CLEAN), allow_code=True)
    data["controller"] = {"type": "pd", "mode": "sampled", "rate_hz": RATE_HZ}
    builtin = marine_pbc.run(scenario_from_data(data, CLEAN))
    assert builtin.simulator == ours.simulator == "fast"
    np.testing.assert_allclose(ours.record.eta, builtin.record.eta, rtol=0,
                               atol=SAME_LAW_ATOL_M)
    assert np.abs(ours.record.eta - res.record.eta).max() > 1e-6  # omega 1.5 differs: can fail
