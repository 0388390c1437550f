"""Public names, no reaching in, modules of a readable size, documentation that ships.

- The interfaces between the layers are the protocols of ``marine_pbc.protocols``: that
  module imports nothing of the package (so every layer may use it), no protocol shares its
  name with a concrete class, and the library's classes have every member their protocol
  names.
- A module imports no private (``_name``) name from another module of the package.
- No module is much over 400 lines.
- No comment, docstring or bundled file cites ``DESIGN.md`` (users do not have it).
- Every ``module:name`` code pointer of docs/*.md and README.md resolves.

Files in ``KNOWN_*`` are listed with the reason they are not yet clean; each list may only
shrink (an entry that became clean fails the test, so it is removed).
"""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

from marine_pbc import protocols

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "marine_pbc"

MAX_MODULE_LINES = 420
"""~400 lines per module (modules of one concern), with a margin so a docstring line does
not force a split."""

KNOWN_PRIVATE_IMPORTS = {
    # the scenario parsers share their checkers privately; to become public there
    "scenario/sections.py", "scenario/faults.py", "scenario/motion.py", "scenario/water.py",
    "scenario/controller.py",
}
KNOWN_LONG_MODULES: set[str] = set()
KNOWN_DESIGN_CITATIONS: set[str] = set()


def _modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def _rel(p: Path) -> str:
    return p.relative_to(PACKAGE).as_posix()


def _protocol_classes() -> dict[str, type]:
    return {name: getattr(protocols, name) for name in protocols.__all__}


def test_protocols_module_imports_nothing_of_the_package():
    tree = ast.parse((PACKAGE / "protocols.py").read_text())
    imported = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    imported += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [m for m in imported if m.startswith("marine_pbc")]


def test_no_protocol_shares_its_name_with_a_class_of_the_package():
    classes: dict[str, list[str]] = {}
    for p in _modules():
        if p.name == "protocols.py":
            continue
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.ClassDef) and not any(
                    getattr(b, "id", getattr(b, "attr", "")) == "Protocol" for b in node.bases):
                classes.setdefault(node.name, []).append(_rel(p))
    clashes = {n: classes[n] for n in _protocol_classes() if n in classes}
    assert not clashes


def _members(proto: type) -> set[str]:
    names = set(getattr(proto, "__annotations__", {}))
    names |= {k for k, v in vars(proto).items()
              if (callable(v) or isinstance(v, property)) and (not k.startswith("_")
                                                               or k == "__call__")}
    return names


def _implementations() -> list[tuple[str, type]]:
    from marine_pbc.actuation.allocation import Allocator
    from marine_pbc.control.backstepping import BacksteppingController
    from marine_pbc.control.closed_loop import ClosedLoop
    from marine_pbc.control.ida_pbc import IdaPbcController
    from marine_pbc.control.pid import PidController
    from marine_pbc.guidance.references import Circle, ConstantPose, Helix, Sinusoid
    from marine_pbc.guidance.waypoints import Waypoints
    from marine_pbc.navigation.noise import MeasurementNoise
    from marine_pbc.physics.currents import ConstantCurrent, GaussMarkovCurrent
    from marine_pbc.physics.disturbances import DisturbanceSum
    from marine_pbc.physics.vehicle import Plant
    from marine_pbc.sim.mujoco.simulator import OpenLoop

    return [("PlantModel", Plant), ("ThrustAllocator", Allocator),
            ("Controller", IdaPbcController), ("Controller", PidController),
            ("Controller", BacksteppingController),
            *[("ReferenceTrajectory", c) for c in (Circle, Helix, Sinusoid, ConstantPose,
                                                   Waypoints)],
            ("MeasurementModel", MeasurementNoise), ("DisturbanceModel", DisturbanceSum),
            ("CurrentModel", ConstantCurrent), ("CurrentModel", GaussMarkovCurrent),
            ("ControlHook", ClosedLoop), ("ControlHook", OpenLoop)]


@pytest.mark.parametrize("proto_name, cls", _implementations(),
                         ids=lambda x: x if isinstance(x, str) else x.__name__)
def test_the_library_classes_have_every_member_of_their_protocol(proto_name, cls):
    proto = _protocol_classes()[proto_name]
    # data members (n, M, n_states, ...) are set in __init__: look at the source too
    source = Path(importlib.import_module(cls.__module__).__file__).read_text()
    missing = {m for m in _members(proto)
               if not hasattr(cls, m) and not re.search(rf"self\.{m}\b\s*[:=]", source)
               and not re.search(rf"^\s+{m}\s*:", source, re.M)
               and f'__setattr__(self, "{m}"' not in source}
    assert not missing, f"{cls.__name__} lacks {sorted(missing)} of {proto_name}"


def _private_imports(p: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(p.read_text())):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("marine_pbc"):
            found += [f"{node.module}.{a.name}" for a in node.names
                      if a.name.startswith("_") and not a.name.startswith("__")]
    return found


def test_no_module_imports_a_private_name_of_another():
    # the native package's private modules (_native, _tables, ...) are one unit with it
    bad = {_rel(p): _private_imports(p) for p in _modules()
           if not _rel(p).startswith("sim/native/")}
    bad = {k: v for k, v in bad.items() if v}
    assert set(bad) - KNOWN_PRIVATE_IMPORTS == set(), bad
    assert KNOWN_PRIVATE_IMPORTS - set(bad) == set(), "clean now: remove from the list"


def test_no_module_is_much_over_400_lines():
    long = {_rel(p): n for p in _modules()
            if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert set(long) - KNOWN_LONG_MODULES == set(), long
    assert KNOWN_LONG_MODULES - set(long) == set(), "short now: remove from the list"


def test_nothing_cites_a_document_users_do_not_have():
    files = [*PACKAGE.rglob("*.py"), *PACKAGE.rglob("*.c"), *PACKAGE.rglob("*.h"),
             *(ROOT / "tests").rglob("*.py"), *(ROOT / "scripts").rglob("*.py"),
             *(ROOT / "scenarios").rglob("*.yaml"), *(ROOT / "models").rglob("*.xml"),
             *(ROOT / "docs").glob("*.md"), ROOT / "README.md"]
    citing = {p.relative_to(ROOT).as_posix() for p in files
              if p.name != Path(__file__).name and re.search(r"DESIGN(\.md)?\s*(§|section)",
                                                              p.read_text())}
    assert citing - KNOWN_DESIGN_CITATIONS == set(), citing
    assert KNOWN_DESIGN_CITATIONS - citing == set(), "clean now: remove from the list"


POINTER = re.compile(r"`([A-Za-z_][A-Za-z0-9_.]*):([A-Za-z_][A-Za-z0-9_.]*)[`(]")
"""``module:name`` in backquotes, possibly called: ``module:name(arg=...)``."""


def _pointers() -> list[tuple[str, str, str]]:
    out = []
    for doc in [*sorted((ROOT / "docs").glob("*.md")), ROOT / "README.md"]:
        for m in POINTER.finditer(doc.read_text()):
            if m.group(1) != "module":  # the notation itself
                out.append((doc.name, m.group(1), m.group(2)))
    return out


def test_every_code_pointer_of_the_docs_resolves():
    native = {p.name: p.read_text() for p in (PACKAGE / "sim" / "native").glob("*.[ch]")}
    bad = []
    for doc, module, name in _pointers():
        if module.endswith((".c", ".h")):
            # a C function defined (not only called) in that file
            if not re.search(rf"^[a-z].*\b{re.escape(name)}\s*\(", native.get(module, ""),
                             re.M):
                bad.append(f"{doc}: {module}:{name}")
            continue
        try:
            obj = importlib.import_module(f"marine_pbc.{module}")
            for part in name.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError):
            bad.append(f"{doc}: {module}:{name}")
    assert len(_pointers()) > 100  # the pattern still finds the docs' pointers
    assert not bad
