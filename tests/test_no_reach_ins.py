"""No module of the registries' part reaches into another object's private attributes: the
state another module needs has a public name (``ClosedLoop.zeta``/``sample_hold``,
``Allocator.pinv_of``/``constants``, ``FaultSet.latched``/``restore``,
``control.gains.spd_matrix``).  Before, ``fast.py`` read ``hook._zeta``, ``_actuation.py``
``alloc._pinv_of`` and ``faults._latched``, ``scenario/baselines.py`` imported ``pid._spd``
from another package: each is what :func:`reach_ins` reports."""

from __future__ import annotations

import ast

from helpers.paths import REPO

PACKAGE = REPO / "marine_pbc"

FILES = [*sorted((PACKAGE / "control").glob("*.py")), *sorted((PACKAGE / "scenario").glob("*.py")),
         *sorted((PACKAGE / "sim" / "native").glob("*.py")),
         *(PACKAGE / p for p in ("runner.py", "registry.py", "analysis/compare.py",
                                 "actuation/thrusters.py", "actuation/allocation.py",
                                 "actuation/faults.py", "guidance/references.py",
                                 "physics/disturbances.py", "physics/currents.py"))]

LIBRARY_PRIVATE = {"_address", "_type_", "_fields_"}
"""Underscore names that are other libraries' public API: MuJoCo's bindings (``_address``
of MjModel/MjData) and ctypes (``_type_``, ``_fields_``)."""


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__") and name not in LIBRARY_PRIVATE


def reach_ins(source: str, package: str) -> list[str]:
    """``x._name`` reads (x not self, cls or an imported module) and private names imported
    from another package than ``package`` (``marine_pbc.scenario``)."""
    tree = ast.parse(source)
    modules, out = set(), []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules |= {(a.asname or a.name).split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            modules |= {a.asname or a.name for a in node.names}  # modules imported by name
            if node.module and not (node.module + ".").startswith(package + "."):
                out += [f"{node.lineno}: {a.name} from {node.module}" for a in node.names
                        if _private(a.name)]
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr):
            v = node.value
            if isinstance(v, ast.Name) and (v.id in ("self", "cls") or v.id in modules):
                continue  # own state, or a module's helper
            out.append(f"{node.lineno}: {ast.unparse(node)}")
    return out


def test_no_private_attribute_of_another_object_is_read():
    found = {}
    for path in FILES:
        package = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts[:-1])
        hits = reach_ins(path.read_text(), package)
        if hits:
            found[str(path.relative_to(PACKAGE))] = hits
    assert found == {}


def test_the_check_finds_the_old_reach_ins():
    assert reach_ins("def f(hook):\n    return hook._zeta\n", "marine_pbc.sim") == \
        ["2: hook._zeta"]
    assert reach_ins("def f(a):\n    return a.b._pinv_of(1)\n", "marine_pbc.sim") == \
        ["2: a.b._pinv_of"]
    assert reach_ins("from marine_pbc.control.pid import _spd\n", "marine_pbc.scenario") == \
        ["1: _spd from marine_pbc.control.pid"]
    assert reach_ins("from marine_pbc.scenario.checks import _key\n", "marine_pbc.scenario") == []
