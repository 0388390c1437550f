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
