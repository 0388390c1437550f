"""The ``navigation:`` scenario section (marine_pbc.scenario.navigation): both forms, units
converted once, the sensors' streams, bad input as one ScenarioError naming the key, and a
scenario with sensors runs exactly as without (they are not in the loop yet).

The command-line side of bad input (exit 2, one line, nothing written) is in the corpus
``tests/bad_inputs/navigation_*.yaml`` (test_bad_inputs.py).
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from helpers.paths import REPO
from helpers.recordings import assert_records_equal

import marine_pbc
from marine_pbc.errors import ScenarioError
from marine_pbc.navigation.aiding import Usbl
from marine_pbc.navigation.dvl import Dvl
from marine_pbc.navigation.imu import Imu
from marine_pbc.navigation.sensor_base import STANDARD_GRAVITY, sensor_rng
from marine_pbc.scenario import read_scenario_data, scenario_from_data, with_overrides

FILE = REPO / "scenarios" / "paper_circle_clean.yaml"
BASE = read_scenario_data(FILE)[0]

STACK = {"sensors": {
    "imu": {"rate_hz": 100, "gyro_noise_density_deg": 0.01, "accel_noise_density_ug": 200,
            "lever_arm": [0.1, 0.0, -0.05]},
    "dvl": {"rate_hz": 5, "beam_angle_deg": 25, "max_altitude": 75},
    "depth": {"water_density": 997},
    "heading": {"offset_deg": 3.0},
    "usbl": {"latency": 1.2, "dropout_probability": 0.1},
}}
"""A BlueROV2-like stack in the mapping form (type = name)."""

SI_TOL = 1e-15
"""Relative: a unit conversion is one multiplication."""


def parse(navigation, **top):
    data = copy.deepcopy(BASE)
    data["navigation"] = copy.deepcopy(navigation)
    data.update(top)
    return scenario_from_data(data, FILE)


def test_the_mapping_form_converts_units_once_and_builds_each_model():
    nav = parse(STACK).navigation
    assert [s.name for s in nav.sensors] == ["imu", "dvl", "depth", "heading", "usbl"]
    imu = nav.sensor("imu")
    assert imu.sample_steps == 1 and imu.key_path == "navigation.sensors.imu"
    assert imu.params["gyro_noise_density"] == pytest.approx(math.radians(0.01), rel=SI_TOL)
    assert imu.params["accel_noise_density"] == pytest.approx(200e-6 * STANDARD_GRAVITY,
                                                              rel=SI_TOL)
    assert imu.params["lever_arm"] == (0.1, 0.0, -0.05)
    assert nav.sensor("dvl").sample_steps == 20  # 5 Hz at dt = 0.01 s
    assert nav.sensor("dvl").params["beam_angle"] == pytest.approx(math.radians(25), rel=SI_TOL)
    assert nav.sensor("depth").params["atmospheric_pressure"] == pytest.approx(101325.0)
    models = nav.build(seed=4)
    assert isinstance(models["imu"], Imu) and isinstance(models["dvl"], Dvl)
    assert isinstance(models["usbl"], Usbl) and models["usbl"].latency == 1.2


def test_the_list_form_names_default_to_the_type():
    nav = parse({"sensors": [{"type": "usbl"}, {"type": "usbl", "name": "usbl_backup",
                                                "latency": 2.0}]}).navigation
    assert [(s.name, s.type, s.key_path) for s in nav.sensors] == [
        ("usbl", "usbl", "navigation.sensors[0]"),
        ("usbl_backup", "usbl", "navigation.sensors[1]")]


def test_each_sensor_draws_from_its_own_seeded_stream():
    a, b = parse(STACK).navigation.build(7), parse(STACK).navigation.build(7)
    assert np.array_equal(a["imu"].bias, b["imu"].bias)  # turn-on biases: same seed, same
    assert not np.array_equal(a["imu"].bias, parse(STACK).navigation.build(8)["imu"].bias)
    # the IMU's stream is sensor_rng(seed, "imu"): its first draws are the turn-on biases
    sigma = np.repeat([25e-3 * STANDARD_GRAVITY, math.radians(1.0)], 3)  # the defaults
    assert np.allclose(a["imu"].bias, sensor_rng(7, "imu").standard_normal(6) * sigma,
                       rtol=SI_TOL, atol=0)
    alone = parse({"sensors": {"imu": STACK["sensors"]["imu"]}}).navigation.build(7)
    assert np.array_equal(alone["imu"].bias, a["imu"].bias)  # other sensors change nothing


BAD = [
    ({"sensors": {"sonar": {}}}, "navigation.sensors.sonar.type"),
    ({"sensors": {"x": {"type": "lidar"}}}, "navigation.sensors.x.type"),
    ({"sensors": {"imu": {"rate_hz": 0}}}, "navigation.sensors.imu.rate_hz"),
    ({"sensors": {"imu": {"rate_hz": 30}}}, "navigation.sensors.imu.rate_hz"),
    ({"sensors": {"imu": {"rate_hz": 1e-310}}}, "navigation.sensors.imu.rate_hz"),
    ({"sensors": {"usbl": {"rate_hz": 0.005}}}, "navigation.sensors.usbl.rate_hz"),
    ({"sensors": {"imu": {"accel_noise_density_ug": -1}}},
     "navigation.sensors.imu.accel_noise_density_ug"),
    ({"sensors": {"depth": {"noise_mbar": float("nan")}}}, "navigation.sensors.depth.noise_mbar"),
    ({"sensors": {"heading": {"noise_deg": True}}}, "navigation.sensors.heading.noise_deg"),
    ({"sensors": {"dvl": {"beam_angle_deg": 90}}}, "navigation.sensors.dvl.beam_angle_deg"),
    ({"sensors": {"dvl": {"min_altitude": 3, "max_altitude": 3}}},
     "navigation.sensors.dvl.max_altitude"),
    ({"sensors": {"dvl": {"lever_arm": [0, 0]}}}, "navigation.sensors.dvl.lever_arm"),
    ({"sensors": {"usbl": {"latency": 151}}}, "navigation.sensors.usbl.latency"),
    ({"sensors": {"usbl": {"outlier_probability": 1.01}}},
     "navigation.sensors.usbl.outlier_probability"),
    ({"sensors": [{"type": "imu"}, {"type": "imu"}]}, "navigation.sensors[1].name"),
    ({"sensors": [{"rate_hz": 10}]}, "navigation.sensors[0].type"),
    ({"sensors": {"imu": {"name": "a"}}}, "navigation.sensors.imu.name"),
    ({"sensors": {}}, "navigation.sensors"),
    ({"sensor": {}}, "navigation.sensor"),
    ([1, 2], "navigation"),
]


@pytest.mark.parametrize("navigation,key", BAD, ids=[k for _, k in BAD])
def test_bad_input_is_one_line_naming_the_key(navigation, key):
    with pytest.raises(ScenarioError) as info:
        parse(navigation)
    assert info.value.key_path == key, str(info.value)
    assert "\n" not in str(info.value) and str(info.value).startswith(key + ": got ")


def test_a_shorter_run_than_a_sample_period_is_refused():
    sc = parse({"sensors": {"usbl": {"rate_hz": 0.5, "latency": 0.1}}})
    with pytest.raises(ScenarioError, match=r"^simulation\.duration: got 1\.5, expected a "
                                            r"duration no shorter than the sample period of "
                                            r"navigation\.sensors\.usbl \(1/rate_hz = 2 s\)"):
        with_overrides(sc, duration=1.5)


def test_a_shorter_run_than_the_usbl_latency_is_refused():
    sc = parse({"sensors": {"usbl": {"latency": 3.0}}})
    assert with_overrides(sc, duration=3.0).simulation.duration == 3.0
    with pytest.raises(ScenarioError) as info:
        with_overrides(sc, duration=2.0)
    assert str(info.value) == ("simulation.duration: got 2.0, expected a duration no shorter "
                               "than navigation.sensors.usbl.latency = 3 s (no fix would "
                               "arrive)")


def test_without_the_section_nothing_changes_and_with_it_the_run_is_the_same():
    """No ``navigation:`` → None; sensors declared but not yet in the loop leave the run
    bit for bit as it was (the goldens of every bundled scenario stay)."""
    assert scenario_from_data(copy.deepcopy(BASE), FILE).navigation is None
    stack = copy.deepcopy(STACK)
    stack["sensors"]["usbl"]["latency"] = 0.5  # within the 1 s run
    plain = marine_pbc.run(marine_pbc.load("paper_circle", duration=1.0))
    with_nav = marine_pbc.run(marine_pbc.load("paper_circle", {"navigation": stack},
                                              duration=1.0))
    assert with_nav.scenario.navigation is not None
    assert_records_equal(plain.record, with_nav.record)


def test_a_new_sensor_type_is_one_registry_entry(monkeypatch):
    """The parser takes the types, keys, units and defaults from the registry: an entry
    added (here a copy of the heading model under another name) is a valid type at once."""
    from marine_pbc.navigation.aiding import HEADING_PARAMETERS, HeadingSensor
    from marine_pbc.navigation.sensors import SENSORS, SensorType
    from marine_pbc.registry import Registry
    from marine_pbc.scenario import navigation as section

    registry = Registry("sensor", SENSORS.key)
    for entry in SENSORS:
        registry.add(entry)
    registry.add(SensorType("gyrocompass", "marine_pbc.navigation.aiding:HeadingSensor",
                            "a test entry", 5.0, HEADING_PARAMETERS))
    monkeypatch.setattr(section, "SENSORS", registry)
    monkeypatch.setattr(section, "SENSOR_TYPES", registry.names)
    nav = parse({"sensors": {"gyro": {"type": "gyrocompass", "noise_deg": 0.1}}}).navigation
    model = nav.build(0)["gyro"]
    assert isinstance(model, HeadingSensor) and model.rate_hz == 5.0
    assert model.noise == pytest.approx(math.radians(0.1), rel=SI_TOL)
