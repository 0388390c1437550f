"""An unknown key is refused in every scenario section and every study section.

A mutation campaign removed the unknown-key check from ``initial:`` and the whole suite
still passed (``initial: {positon: [3.5, 0]}`` validated "ok" and the vehicle started at
the default pose; issue D). Here every section, and each variant of a section whose keys
depend on a type (reference, disturbance, current, controller gains, noise, navigation
sensors), gets an
unknown key, and the parser must refuse it naming that key's path.

So that a new section cannot be forgotten: the list is checked against the parser
itself. Every call of the parser's key check (``_check_keys``, in every module of
``marine_pbc.scenario``) made while parsing the cases' scenarios must be a case here, every
mapping key of ``TOP_KEYS`` must have a case, and every value of the parser's type
tuples (``REFERENCE_TYPES``, ``DISTURBANCE_TYPES``, ``CURRENT_TYPES``,
``CONTROLLER_TYPES``, ``SENSOR_TYPES``) must appear in some case. For studies, every mapping key of
``STUDY_KEYS`` and every distribution of ``DISTRIBUTIONS`` has a case.
"""

from __future__ import annotations

import copy
import importlib
import pkgutil
from pathlib import Path

import pytest
from helpers.paths import REPO

import marine_pbc.scenario as scenario_pkg
from marine_pbc.control.registry import CONTROLLER_TYPES
from marine_pbc.errors import MarinePbcError, ScenarioError
from marine_pbc.navigation.sensors import SENSOR_TYPES
from marine_pbc.scenario import TOP_KEYS, read_scenario_data, scenario_from_data
from marine_pbc.scenario import checks as checks_mod
from marine_pbc.scenario.config import DISTURBANCE_TYPES, REFERENCE_TYPES
from marine_pbc.scenario.water import CURRENT_TYPES
from marine_pbc.studies.keypath import get_path, set_path
from marine_pbc.studies.spec import DISTRIBUTIONS, STUDY_KEYS, load_study

SCENARIOS = REPO / "scenarios"
PLANAR_FILE = SCENARIOS / "paper_circle_clean.yaml"
FREE_FILE = SCENARIOS / "helix_6dof.yaml"
PLANAR = read_scenario_data(PLANAR_FILE)[0]
FREE = read_scenario_data(FREE_FILE)[0]

UNKNOWN = "zz_unknown_key"
"""The key added: close to no known key, so no 'did you mean' changes the message."""

SCALAR_TOP_KEYS = ("name", "description", "seed")
"""Top-level keys whose values are not mappings (no keys to check below them)."""

GAUSS_MARKOV = {"type": "gauss_markov",
                "speed": {"mean": 0.2, "time_constant": 60, "sigma": 0.05},
                "direction_deg": {"mean": 30, "time_constant": 120, "sigma": 10}}

NAVIGATION = {"sensors": {kind: {} for kind in SENSOR_TYPES}}
"""One sensor of every type, named by its type (the mapping form)."""

# (case id, base data, changes {key path: value}, path of the mapping given the unknown key)
CASES: list[tuple[str, dict, dict, str]] = [
    ("top", PLANAR, {}, ""),
    ("model", PLANAR, {}, "model"),
    ("simulation", PLANAR, {}, "simulation"),
    ("controller", PLANAR, {}, "controller"),
    ("controller.gains[ida_pbc]", PLANAR, {}, "controller.gains"),
    ("controller.gains[pid]", PLANAR,
     {"controller.type": "pid", "controller.gains": {"K_p": [1, 1, 1]}}, "controller.gains"),
    ("controller.gains[backstepping]", PLANAR,
     {"controller.type": "backstepping", "controller.gains": {}}, "controller.gains"),
    ("controller.gains[pd]", PLANAR,
     {"controller.type": "pd", "controller.gains": {"K_d": [1, 1, 1]}}, "controller.gains"),
    ("controller[python]", PLANAR,
     {"controller": {"type": "python", "entry": "helpers.user_controllers:make_pd",
                     "params": {"omega": 1.0}}}, "controller"),
    ("controller.model", PLANAR, {"controller.model": {"scale": {"mass": 1.1}}},
     "controller.model"),
    ("controller.model.scale", PLANAR, {"controller.model": {"scale": {"mass": 1.1}}},
     "controller.model.scale"),
    ("reference[circle]", PLANAR, {}, "reference"),
    ("reference[sinusoid]", PLANAR, {"reference": {"type": "sinusoid", "forward_speed": 0.2,
                                                   "amplitude": 1.0, "period": 30.0}},
     "reference"),
    ("reference[constant]", PLANAR, {"reference": {"type": "constant", "position": [0, 0],
                                                   "attitude_deg": [0]}}, "reference"),
    ("reference[waypoints]", PLANAR, {"reference": {"type": "waypoints",
                                                    "points": [[0, 0, 0], [1, 1, 0]],
                                                    "times": [0, 10]}}, "reference"),
    ("reference[helix]", FREE, {}, "reference"),
    ("disturbances[body_step]", PLANAR, {}, "disturbances[0]"),
    ("disturbances[body_sine]", PLANAR, {}, "disturbances[1]"),
    ("disturbances[ned_constant]", PLANAR,
     {"disturbances": [{"type": "ned_constant", "force": [1.0, 2.0]}]}, "disturbances[0]"),
    ("current[constant]", PLANAR, {"current": {"type": "constant", "velocity": [0.1, 0.0]}},
     "current"),
    ("current[gauss_markov]", PLANAR, {"current": GAUSS_MARKOV}, "current"),
    ("current.speed", PLANAR, {"current": GAUSS_MARKOV}, "current.speed"),
    ("current.direction_deg", PLANAR, {"current": GAUSS_MARKOV}, "current.direction_deg"),
    ("noise[planar]", PLANAR, {"noise": {"position": 0.01}}, "noise"),
    ("noise[free]", FREE, {"noise": {"position": 0.01}}, "noise"),
    ("thrusters", PLANAR, {}, "thrusters"),
    ("allocation", PLANAR, {}, "allocation"),
    ("faults[]", PLANAR, {"faults": [{"thruster": 1, "type": "lost", "start": 10}]},
     "faults[0]"),
    ("initial", PLANAR, {}, "initial"),
    ("output", PLANAR, {"output": {"rrd": "x.rrd"}}, "output"),
    ("navigation", PLANAR, {"navigation": NAVIGATION}, "navigation"),
    *((f"navigation.sensors[{kind}]", PLANAR, {"navigation": NAVIGATION},
       f"navigation.sensors.{kind}") for kind in SENSOR_TYPES),
    ("navigation.sensors[] (list)", FREE, {"navigation": {"sensors": [{"type": "usbl"}]}},
     "navigation.sensors[0]"),
]


def case_data(base: dict, changes: dict) -> dict:
    data = copy.deepcopy(base)
    for key, value in changes.items():
        set_path(data, key, copy.deepcopy(value), key)
    return data


def parse(data: dict, base: dict):
    return scenario_from_data(data, FREE_FILE if base is FREE else PLANAR_FILE)


@pytest.mark.parametrize("base,changes,path", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_an_unknown_key_is_refused(base, changes, path):
    data = case_data(base, changes)
    parse(data, base)  # the case is valid without the unknown key
    (get_path(data, path) if path else data)[UNKNOWN] = 1
    with pytest.raises(ScenarioError) as info:
        parse(data, base)
    assert info.value.key_path == (f"{path}.{UNKNOWN}" if path else UNKNOWN), str(info.value)


# --------------------------------------------------------------------------- completeness


def key_checks(data: dict, base: dict, monkeypatch) -> set[tuple[str, tuple[str, ...]]]:
    """(path, allowed keys) of every key check the parser makes on ``data``."""
    seen: set[tuple[str, tuple[str, ...]]] = set()
    original = checks_mod._check_keys

    def recording(d, path, allowed):
        allowed = tuple(allowed)
        seen.add((path, tuple(sorted(allowed))))
        return original(d, path, allowed)

    with monkeypatch.context() as mp:
        for info in pkgutil.iter_modules(scenario_pkg.__path__):
            module = importlib.import_module(f"{scenario_pkg.__name__}.{info.name}")
            if getattr(module, "_check_keys", None) is original:
                mp.setattr(module, "_check_keys", recording)
        parse(data, base)
    return seen


def test_every_key_check_of_the_parser_has_a_case(monkeypatch):
    """A section (or type variant) the parser checks but no case above injects into fails
    here: add it to CASES."""
    made, injected = set(), set()
    for _, base, changes, path in CASES:
        calls = key_checks(case_data(base, changes), base, monkeypatch)
        made |= calls
        injected |= {c for c in calls if c[0] == path}
    assert made - injected == set()
    # and each case's own section is checked by _check_keys or by the baseline gains check
    paths = {c[0] for c in injected}
    assert {p for _, _, _, p in CASES} - paths == {"controller.gains"} - paths


def test_every_section_and_type_has_a_case():
    first = {p.split(".")[0].split("[")[0] for _, _, _, p in CASES}
    assert set(TOP_KEYS) - set(SCALAR_TOP_KEYS) <= first
    assert "" in first  # the top level itself
    used: dict[str, set] = {"reference": set(), "disturbances": set(), "current": set(),
                            "controller": set(), "sensors": set()}
    for _, base, changes, _ in CASES:
        data = case_data(base, changes)
        used["reference"].add(data["reference"]["type"])
        used["disturbances"] |= {d["type"] for d in data.get("disturbances") or []}
        if data.get("current"):
            used["current"].add(data["current"]["type"])
        used["controller"].add(data["controller"].get("type", "ida_pbc"))
        sensors = (data.get("navigation") or {}).get("sensors") or {}
        used["sensors"] |= ({x["type"] for x in sensors} if isinstance(sensors, list) else
                            {x.get("type", name) for name, x in sensors.items()})
    assert used == {"reference": set(REFERENCE_TYPES), "disturbances": set(DISTURBANCE_TYPES),
                    "current": set(CURRENT_TYPES), "controller": set(CONTROLLER_TYPES),
                    "sensors": set(SENSOR_TYPES)}


def test_the_section_list_catches_a_removed_check(monkeypatch):
    """The mutant of the issue, in-process: ``initial`` without its key check validates the
    misspelt key (so the case ``initial`` above is what catches it)."""
    from marine_pbc.scenario import sections

    data = copy.deepcopy(PLANAR)
    data["initial"]["positon"] = [3.5, 0.0]
    with pytest.raises(ScenarioError, match="initial.positon"):
        parse(data, PLANAR)
    original = sections._check_keys
    monkeypatch.setattr(sections, "_check_keys",
                        lambda d, path, allowed: None if path == "initial"
                        else original(d, path, allowed))
    parse(data, PLANAR)  # accepted: nothing else notices


# --------------------------------------------------------------------------- studies

STUDY_BASE = {"base": "paper_circle_clean", "grid": {"seed": [1, 2]}}
DRAWS = {"uniform": [[3.0, 0.0], [4.0, 0.0]],
         "normal": {"mean": [3.5, 0.0], "std": [0.1, 0.1]},
         "choice": [[3.5, 0.0], [3.0, 0.0]]}

def _random(draw: dict, key: str = "initial.position") -> dict:
    return {**STUDY_BASE, "random": {"n": 2, key: draw}}


# (case id, a valid study, the same with an unknown key, the path the error must name)
STUDY_CASES: list[tuple[str, dict, dict, str]] = [
    ("top", STUDY_BASE, {**STUDY_BASE, UNKNOWN: 1}, UNKNOWN),
    ("grid", {**STUDY_BASE, "grid": {"initial.position": [[3.5, 0.0]]}},
     {**STUDY_BASE, "grid": {f"initial.{UNKNOWN}": [[3.5, 0.0]]}}, f"initial.{UNKNOWN}"),
    ("random", _random({"choice": [[3.5, 0.0]]}),
     _random({"choice": [[3.5, 0.0]]}, f"initial.{UNKNOWN}"), f"initial.{UNKNOWN}"),
    *((f"random.<key>[{kind}]", _random({kind: DRAWS[kind]}),
       _random({kind: DRAWS[kind], UNKNOWN: 1}), "random.initial.position")
      for kind in DISTRIBUTIONS),
    ("random.<key>.normal", _random({"normal": DRAWS["normal"]}),
     _random({"normal": {**DRAWS["normal"], UNKNOWN: 1}}), "random.initial.position.normal"),
]


def write_study(tmp_path: Path, data: dict) -> Path:
    import yaml

    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize("valid,data,fragment", [c[1:] for c in STUDY_CASES],
                         ids=[c[0] for c in STUDY_CASES])
def test_an_unknown_key_in_a_study_is_refused(tmp_path, valid, data, fragment):
    load_study(write_study(tmp_path, valid)).runs()  # valid without the unknown key
    with pytest.raises(MarinePbcError) as info:
        load_study(write_study(tmp_path, data)).runs()
    assert fragment in str(info.value) and UNKNOWN in str(info.value), str(info.value)


def test_every_study_section_has_a_case():
    ids = {c[0] for c in STUDY_CASES}
    mapping_sections = {"grid", "random"}  # the STUDY_KEYS whose values are mappings
    assert mapping_sections <= set(STUDY_KEYS) and mapping_sections <= ids and "top" in ids
    assert {f"random.<key>[{k}]" for k in DISTRIBUTIONS} <= ids
