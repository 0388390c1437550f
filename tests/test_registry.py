"""The registries of the pluggable families (marine_pbc.registry.Registry) and the names
every reader takes from them (one definition per family)."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from marine_pbc.errors import ScenarioError
from marine_pbc.registry import Registry


@dataclass(frozen=True)
class _Entry:
    name: str


def test_lookup_order_and_unknown_name():
    r = Registry("widget", "widget.type")
    a, b = r.add(_Entry("b_first")), r.add(_Entry("a_second"))
    assert r.get("b_first") is a and r.get("a_second") is b
    assert r.names == ("b_first", "a_second") and list(r) == [a, b] and len(r) == 2
    assert "a_second" in r and "c" not in r
    with pytest.raises(ScenarioError) as exc:
        r.get("c")
    assert str(exc.value).splitlines() == [str(exc.value)]
    assert str(exc.value).startswith("widget.type") and "one of b_first, a_second" in str(exc.value)
    with pytest.raises(ScenarioError, match=r"^other\.key"):
        r.get(3, "other.key")
    with pytest.raises(ValueError, match="twice"):
        r.add(_Entry("b_first"))


def test_every_reader_takes_the_controller_names_from_the_registry():
    from marine_pbc.analysis import compare
    from marine_pbc.control.registry import CONTROLLER_TYPES, CONTROLLERS
    from marine_pbc.scenario import controller as section
    from marine_pbc.sim.native._controllers import NATIVE_CONTROLLERS

    assert CONTROLLER_TYPES == CONTROLLERS.names
    assert compare.CONTROLLER_TYPES is CONTROLLER_TYPES
    assert section.CONTROLLER_TYPES is CONTROLLER_TYPES
    # every registered controller runs natively, with its own C id
    classes = {e.load() for e in CONTROLLERS}
    assert classes == set(NATIVE_CONTROLLERS)
    ids = [row.c_id for row in NATIVE_CONTROLLERS.values()]
    assert len(set(ids)) == len(ids)


def test_the_run_command_offers_every_controller():
    from marine_pbc.cli.main import build_parser
    from marine_pbc.control.registry import CONTROLLERS

    parser = build_parser()
    for name in CONTROLLERS.names:
        assert parser.parse_args(["run", "x.yaml", "--controller", name]).controller == name


def test_every_family_has_one_registry_read_by_the_scenario_and_the_fast_path():
    """The YAML names of thruster models, references, disturbances and currents come from
    their registries, every entry loads its numpy class, and the fast path has a C id for
    every thruster curve and tabulates every current and reference type."""
    from marine_pbc.actuation.thrusters import THRUSTER_MODELS
    from marine_pbc.guidance.references import REFERENCES
    from marine_pbc.physics.currents import CURRENTS
    from marine_pbc.physics.disturbances import DISTURBANCES
    from marine_pbc.scenario import config, water
    from marine_pbc.sim.native import _tables
    from marine_pbc.sim.native._actuation import THRUSTER_CURVES

    assert config.THRUSTER_MODELS == THRUSTER_MODELS.names == ("ideal", "t200", "table")
    assert config.REFERENCE_TYPES == REFERENCES.names
    assert config.DISTURBANCE_TYPES == DISTURBANCES.names
    assert water.CURRENT_TYPES == CURRENTS.names == ("constant", "gauss_markov")
    points = [[-1.0, -2.0], [0.0, 0.0], [1.0, 3.0]]
    assert {type(e.curve(points)) for e in THRUSTER_MODELS} == set(THRUSTER_CURVES)
    assert {e.load() for e in CURRENTS} == set(_tables.TABULATED_CURRENTS)
    for family in (REFERENCES, DISTURBANCES, CURRENTS):
        for entry in family:
            assert isinstance(entry.load(), type), entry
    with pytest.raises(ScenarioError, match="^thrusters.model.*one of ideal, t200, table"):
        THRUSTER_MODELS.get("t300")


def test_every_reference_disturbance_and_current_type_has_its_parameter_parser():
    """The scenario side of REFERENCES, DISTURBANCES and CURRENTS: one parser per name."""
    from marine_pbc.guidance.references import REFERENCES
    from marine_pbc.physics.currents import CURRENTS
    from marine_pbc.physics.disturbances import DISTURBANCES
    from marine_pbc.scenario.motion import DISTURBANCE_PARAMETERS, REFERENCE_PARAMETERS
    from marine_pbc.scenario.water import CURRENT_PARAMETERS

    assert tuple(CURRENT_PARAMETERS) == CURRENTS.names
    assert tuple(REFERENCE_PARAMETERS) == REFERENCES.names
    assert tuple(DISTURBANCE_PARAMETERS) == DISTURBANCES.names
