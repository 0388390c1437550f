"""Scenario loading and validation.

The malformed scenarios are generated from one good scenario with a single
change each (``BAD_CASES``); ``test_cli.py`` feeds the same table through the
command line.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from helpers.scenario_cases import (  # noqa: F401
    _TOKEN,
    BAD_CASES,
    FILE,
    MODEL_NAME,
    D,
    S,
    _del,
    _set,
    _split,
    both,
    expected_key,
    good_scenario,
    write_case,
)

from marine_pbc.errors import ScenarioError
from marine_pbc.scenario import (
    MODELS_DIR,
    SCENARIOS_DIR,
    load_scenario,
    parse_scenario,
    with_overrides,
)

SHIPPED = sorted(SCENARIOS_DIR.glob("*.yaml"))

EXACT = 1e-12
"""Tolerance for values that are only unit-converted (degrees → radians)."""





def good_6dof() -> dict[str, Any]:
    d = good_scenario()
    d["model"]["joints"] = "free"
    d["controller"]["gains"] = {k: [v[0]] * 3 + [v[2]] * 3
                                for k, v in d["controller"]["gains"].items()}
    d["reference"] = {"type": "helix", "radius": 3.0, "period": 60.0, "depth_rate": 0.02,
                      "center": [0, 0, 1]}
    d["disturbances"] = [{"type": "body_step", "value": [1, 2, 3, 0, 0, 1], "start": 2},
                         {"type": "ned_constant", "force": [-10, -10, 5]}]
    d["noise"] = {"position": 0.02, "attitude_deg": 0.2}
    d["initial"] = {"position": [3, 0, 1], "attitude_deg": [0, 0, 90]}
    return d

















# (id, change applied to good_scenario() or raw YAML text, expected key path)






def test_table_is_large_enough():
    assert len(BAD_CASES) >= 20
    assert len({c[0] for c in BAD_CASES}) == len(BAD_CASES)


@pytest.mark.parametrize("change,key", [c[1:] for c in BAD_CASES],
                         ids=[c[0] for c in BAD_CASES])
def test_bad_scenario_names_key(tmp_path, change, key):
    path = write_case(tmp_path, change)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    assert err.key_path == expected_key(key, path), str(err)
    msg = str(err)
    assert msg.startswith(f"{err.key_path}: got ")
    assert "expected" in msg
    assert "\n" not in msg


def test_nonexistent_file(tmp_path):
    path = tmp_path / "missing.yaml"
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key_path == str(path)


def test_unknown_key_message_lists_allowed_keys_and_suggests(tmp_path):
    path = write_case(tmp_path, S("reference.radiuss", 3.5))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "center" in msg and "direction" in msg and "did you mean 'radius'" in msg


def test_gain_error_message_names_condition(tmp_path):
    path = write_case(tmp_path, S("controller.gains.S22", [30, -40, -40]))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert "S22 + S22ᵀ negative definite" in info.value.expected


def test_parse_scenario_top_level_errors():
    with pytest.raises(ScenarioError) as info:
        parse_scenario(None, base_dir=".")
    assert info.value.key_path == "<string>"
    with pytest.raises(ScenarioError) as info:
        parse_scenario([1, 2], base_dir=".", source="x.yaml")
    assert info.value.key_path == "x.yaml"


# --------------------------------------------------------------------------- good input


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_scenarios_load(path):
    s = load_scenario(path)
    assert s.name == path.stem
    assert s.description
    assert s.text == path.read_text()
    assert s.source_path == path.resolve()
    assert s.model.path.is_file()
    assert s.n in (3, 6)
    assert s.controller.S11.shape == (s.n, s.n)
    s.reference.build()  # the constructor accepts the params


def test_expected_scenarios_are_shipped():
    names = {p.stem for p in SHIPPED}
    assert {"paper_circle", "paper_circle_clean", "paper_sinusoid", "paper_sinusoid_clean",
            "station_keeping_saturation", "helix_6dof"} <= names


@pytest.mark.parametrize("name", ["paper_circle", "paper_circle_clean", "helix_6dof"])
def test_shipped_scenarios_start_on_the_reference(name):
    s = load_scenario(SCENARIOS_DIR / f"{name}.yaml")
    eta_ref0 = s.reference.build().evaluate(0.0)[0]
    np.testing.assert_allclose(s.initial.eta, eta_ref0, atol=EXACT)
    np.testing.assert_array_equal(s.initial.nu, np.zeros(s.n))


def test_paper_circle_values():
    s = load_scenario(SCENARIOS_DIR / "paper_circle.yaml")
    assert s.n == 3 and s.model.joints == "planar"
    assert s.simulation.duration == 150.0 and s.simulation.dt == 0.01
    assert s.simulation.integrator == "RK4" and s.simulation.steps == 15000
    c = s.controller
    np.testing.assert_array_equal(c.S11, -np.diag([0.3, 0.3, 1.0]))
    np.testing.assert_array_equal(c.S22, -np.diag([30, 40, 40]))
    np.testing.assert_array_equal(c.S33, -np.diag([5, 5, 1]))
    np.testing.assert_array_equal(c.K_I, np.diag([0.5, 0.5, 0.5]))
    np.testing.assert_array_equal(c.K_d, np.diag([0.3, 0.5, 0.1]))
    assert c.mode == "continuous" and c.sample_steps == 1 and c.rate_hz is None
    assert s.reference.kind == "circle"
    assert dict(s.reference.params) == {"radius": 3.5, "period": 75.0, "center": (0.0, 0.0),
                                        "start_phase": 0.0, "direction": 1,
                                        "heading": "tangent", "n": 3, "depth": 0.0}
    step, sine = s.disturbances
    assert step.kind == "body_step" and step.start == 20 and step.end == math.inf
    np.testing.assert_array_equal(step.params["value"], [100, 200, 20])
    assert sine.kind == "body_sine" and (sine.start, sine.end) == (70, 120)
    assert sine.params["omega"] == pytest.approx(0.5 * math.pi, abs=EXACT)
    assert sine.params["phase"] == 0.0
    assert s.noise is not None and s.noise.position == 0.02
    assert s.noise.attitude == pytest.approx(math.radians(0.2), abs=EXACT)
    np.testing.assert_allclose(s.noise.eta_sigma(3), [0.02, 0.02, math.radians(0.2)])
    np.testing.assert_allclose(s.noise.nu_sigma(3), [0.01, 0.01, math.radians(0.1)])
    assert s.thrusters.limits is None and s.thrusters.time_constant is None
    assert s.allocation.mode == "pseudo_inverse"


def test_clean_variants_have_no_noise():
    for name in ("paper_circle_clean", "paper_sinusoid_clean"):
        assert load_scenario(SCENARIOS_DIR / f"{name}.yaml").noise is None


def test_paper_sinusoid_values():
    s = load_scenario(SCENARIOS_DIR / "paper_sinusoid.yaml")
    p = s.reference.params
    assert s.reference.kind == "sinusoid"
    assert (p["forward_speed"], p["amplitude"], p["period"]) == (0.2, 1.2, 30.0)
    assert p["start"] == (0.0, 0.0) and p["start_heading"] == 0.0
    np.testing.assert_allclose(s.initial.eta, [1.0, 0.5, math.pi / 2], atol=EXACT)
    (d,) = s.disturbances
    assert d.kind == "ned_constant" and d.start == 70 and d.end == math.inf
    np.testing.assert_array_equal(d.params["force"], [-10, -10])


def test_station_keeping_values():
    s = load_scenario(SCENARIOS_DIR / "station_keeping_saturation.yaml")
    assert s.thrusters.limits == (-40.0, 40.0) and s.thrusters.time_constant == 0.2
    assert s.allocation.mode == "saturate"
    assert s.reference.kind == "constant"


def test_helix_values():
    s = load_scenario(SCENARIOS_DIR / "helix_6dof.yaml")
    assert s.n == 6 and s.model.path.name == "open_frame_uuv_6dof.xml"
    assert s.controller.S22.shape == (6, 6)
    assert s.reference.params["depth_rate"] == 0.02


def _load_dict(tmp_path: Path, d: dict):
    (tmp_path / MODEL_NAME).write_text("<mujoco/>\n")
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return load_scenario(path)


def test_generated_good_scenario_loads(tmp_path):
    s = _load_dict(tmp_path, good_scenario())
    assert s.name == "good" and s.seed == 3 and s.n == 3
    assert [d.kind for d in s.disturbances] == ["body_step", "body_sine", "ned_constant"]


def test_arrays_are_read_only(tmp_path):
    s = _load_dict(tmp_path, good_scenario())
    for arr in (s.controller.S11, s.controller.K_d, s.initial.eta, s.initial.nu,
                s.disturbances[0].params["value"]):
        with pytest.raises(ValueError):
            arr[0] = 1.0
    with pytest.raises(TypeError):
        s.reference.params["radius"] = 1.0  # type: ignore[index]


def test_defaults(tmp_path):
    d = good_scenario()
    for key in ("name", "description", "seed", "disturbances", "noise", "thrusters",
                "allocation", "initial", "output"):
        del d[key]
    del d["simulation"]["integrator"]
    del d["controller"]["mode"]
    s = _load_dict(tmp_path, d)
    assert s.name == "s"  # the file stem
    assert s.seed == 0 and s.description == ""
    assert s.disturbances == () and s.noise is None
    assert s.thrusters.limits is None and s.thrusters.time_constant is None
    assert s.allocation.mode == "pseudo_inverse"
    assert s.simulation.integrator == "RK4" and s.controller.mode == "continuous"
    assert s.controller.singularity_margin == pytest.approx(math.radians(5.0), abs=EXACT)
    np.testing.assert_array_equal(s.initial.eta, np.zeros(3))
    np.testing.assert_array_equal(s.initial.zeta, np.zeros(3))
    assert s.output.rrd is None and s.output.csv is None


def test_full_gain_matrix(tmp_path):
    d = good_scenario()
    d["controller"]["gains"]["S11"] = [[-1, 0.5, 0], [-0.5, -1, 0], [0, 0, -1]]
    s = _load_dict(tmp_path, d)
    np.testing.assert_array_equal(s.controller.S11, [[-1, 0.5, 0], [-0.5, -1, 0], [0, 0, -1]])


def test_sampled_rate(tmp_path):
    d = good_scenario()
    d["controller"].update(mode="sampled", rate_hz=20)
    s = _load_dict(tmp_path, d)
    assert s.controller.rate_hz == 20.0 and s.controller.sample_steps == 5


def test_thruster_limit_forms(tmp_path):
    d = good_scenario()
    d["thrusters"] = {"limit": [-30, 50], "time_constant": 0.1}
    s = _load_dict(tmp_path, d)
    assert s.thrusters.limits == (-30.0, 50.0) and s.thrusters.time_constant == 0.1
    d["thrusters"] = {"limit": "model"}
    d["allocation"] = {"mode": "saturate"}
    s = _load_dict(tmp_path, d)
    assert s.thrusters.from_model and s.thrusters.limits is None


def test_degrees_converted(tmp_path):
    d = good_scenario()
    d["reference"] = {"type": "circle", "radius": 2, "period": 10, "start_phase_deg": 90,
                      "heading_deg": 45, "direction": -1}
    d["disturbances"] = [{"type": "body_sine", "amplitude": [1, 1, 1], "frequency_hz": 0.5,
                          "phase_deg": 180}]
    s = _load_dict(tmp_path, d)
    p = s.reference.params
    assert p["start_phase"] == pytest.approx(math.pi / 2, abs=EXACT)
    assert p["heading"] == pytest.approx(math.pi / 4, abs=EXACT)
    assert p["direction"] == -1
    q = s.disturbances[0].params
    assert q["omega"] == pytest.approx(math.pi, abs=EXACT)
    assert q["phase"] == pytest.approx(math.pi, abs=EXACT)
    assert q["start"] == 0.0 and q["end"] == math.inf


def test_waypoints(tmp_path):
    d = good_scenario()
    d["reference"] = {"type": "waypoints", "points": [[0, 0, 0], [5, 0, 90], [5, 5, 180]],
                      "times": [0, 20, 40]}
    s = _load_dict(tmp_path, d)
    p = s.reference.params
    np.testing.assert_allclose(p["points"], [[0, 0, 0], [5, 0, math.pi / 2], [5, 5, math.pi]],
                               atol=EXACT)
    np.testing.assert_array_equal(p["times"], [0, 20, 40])
    assert p["heading"] == "given" and p["n"] == 3
    d["reference"] = {"type": "waypoints", "heading": "tangent",
                      "points": [[0, 0], [5, 0], [5, 5]], "times": [0, 20, 40]}
    s = _load_dict(tmp_path, d)
    assert s.reference.params["points"].shape == (3, 2)
    s.reference.build()


def test_constant_pose(tmp_path):
    d = good_scenario()
    d["reference"] = {"type": "constant", "position": [1, 2], "attitude_deg": [30]}
    s = _load_dict(tmp_path, d)
    np.testing.assert_allclose(s.reference.params["pose"], [1, 2, math.radians(30)],
                               atol=EXACT)


def test_6dof(tmp_path):
    s = _load_dict(tmp_path, good_6dof())
    assert s.n == 6
    assert s.controller.K_I.shape == (6, 6)
    np.testing.assert_allclose(s.initial.eta, [3, 0, 1, 0, 0, math.pi / 2], atol=EXACT)
    np.testing.assert_array_equal(s.disturbances[1].params["force"], [-10, -10, 5])
    assert s.noise.eta_sigma(6).shape == (6,)
    d = good_6dof()
    d["reference"] = {"type": "constant", "position": [0, 0, 2], "attitude_deg": [0, 0, 45]}
    s = _load_dict(tmp_path, d)
    np.testing.assert_allclose(s.reference.params["pose"], [0, 0, 2, 0, 0, math.pi / 4],
                               atol=EXACT)


def test_6dof_rejects_planar_vectors(tmp_path):
    d = good_6dof()
    d["initial"]["attitude_deg"] = [90]
    with pytest.raises(ScenarioError) as info:
        _load_dict(tmp_path, d)
    assert info.value.key_path == "initial.attitude_deg"
    d = good_6dof()
    d["noise"] = {"heading_deg": 0.2}
    with pytest.raises(ScenarioError) as info:
        _load_dict(tmp_path, d)
    assert info.value.key_path == "noise.heading_deg"


def test_float_without_dot_is_a_number(tmp_path):
    """YAML 1.1 would read 1e-2 as a string; we read it as 0.01."""
    (tmp_path / MODEL_NAME).write_text("<mujoco/>\n")
    text = yaml.safe_dump(good_scenario(), sort_keys=False).replace("dt: 0.01", "dt: 1e-2")
    assert "dt: 1e-2" in text
    path = tmp_path / "s.yaml"
    path.write_text(text)
    assert load_scenario(path).simulation.dt == 0.01


def test_model_found_in_models_dir(tmp_path):
    d = good_scenario()
    d["model"]["file"] = "open_frame_uuv.xml"  # bare name, not beside the scenario
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(d))
    s = load_scenario(path)
    assert s.model.path == (MODELS_DIR / "open_frame_uuv.xml").resolve()


def test_with_overrides(tmp_path):
    s = _load_dict(tmp_path, good_scenario())
    t = with_overrides(s, seed=7, duration=2.5)
    assert t.seed == 7 and t.simulation.duration == 2.5 and t.simulation.dt == 0.01
    assert s.seed == 3 and s.simulation.duration == 10.0  # original untouched
    assert with_overrides(s) is s
    for kwargs, key in (({"seed": -1}, "seed"), ({"duration": 0.001}, "simulation.duration"),
                        ({"duration": math.nan}, "simulation.duration")):
        with pytest.raises(ScenarioError) as info:
            with_overrides(s, **kwargs)
        assert info.value.key_path == key


def test_deep_copy_of_good_is_independent():
    a = good_scenario()
    b = copy.deepcopy(a)
    S("reference.radius", 1)(b)
    assert a["reference"]["radius"] == 3.5
