"""The package tree is the architecture: every package is in one layer of the import
contract, and the contract holds (docs/architecture.md)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from helpers.paths import REPO

ROOT = REPO
PACKAGE = ROOT / "marine_pbc"


def _contracts() -> list[dict]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    return config["tool"]["importlinter"]["contracts"]


def _layer_modules() -> list[str]:
    (layers,) = [c for c in _contracts() if c["type"] == "layers"]
    return [m.strip() for layer in layers["layers"] for m in layer.split("|")]


def test_every_module_of_the_package_is_in_a_layer():
    """A new top-level package or module cannot sit outside the contract."""
    top = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
    top |= {p.stem for p in PACKAGE.glob("*.py") if p.stem not in ("__init__", "__main__")}
    top -= {"models", "scenarios"}  # data, installed as packages (no code)
    layered = {m.removeprefix("marine_pbc.") for m in _layer_modules()}
    assert top == layered


def test_only_sim_imports_mujoco_and_nothing_imports_cli_cover_every_layer():
    forbidden = {tuple(c["forbidden_modules"]): set(c["source_modules"])
                 for c in _contracts() if c["type"] == "forbidden"}
    layers = set(_layer_modules())
    assert forbidden[("mujoco",)] == layers - {"marine_pbc.sim"}
    assert forbidden[("marine_pbc.cli",)] == layers - {"marine_pbc.cli"}


@pytest.mark.skipif(shutil.which("lint-imports", path=str(Path(sys.executable).parent)) is None,
                    reason="import-linter is not installed (pip install -e '.[test]')")
def test_the_import_contract_holds():
    exe = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    r = subprocess.run([exe], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-3000:]
    assert "0 broken" in r.stdout
