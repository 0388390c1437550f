"""The bundled files are found through marine_pbc.resources, and the built
wheel is complete and works outside the checkout (tests marked ``wheel``).

The sdist and the wheel are built from a copy of the checkout, offline
(``python -m build --no-isolation``: the wheel is built from the sdist, so both
are checked).  The wheel is installed with ``--no-deps --no-index`` into a fresh
virtual environment in a temporary directory; its dependencies come from this
test environment, but only the distributions that marine-pbc's ``Requires-Dist``
needs (transitively), each linked into one directory that a ``.pth`` file
appends to the new environment's ``sys.path``.  So a runtime import of anything
undeclared fails here, and ``marine_pbc`` can only come from the wheel.  The
CLI then runs from a directory that is not the checkout, with the installed
package made read-only and the native cache in a fresh user cache directory.
"""

from __future__ import annotations

import email
import json
import os
import shutil
import stat
import subprocess
import sys
import tarfile
import zipfile
from importlib import metadata
from pathlib import Path

import pytest
from helpers.paths import REPO
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from marine_pbc import resources
from marine_pbc.scenario import load_scenario

ROOT = REPO

NOT_SOURCE = shutil.ignore_patterns(".venv", ".git", "build", "dist", "*.egg-info", "__pycache__",
                                    ".pytest_cache", ".ruff_cache", "*.rrd", "*.csv", "out")
"""What a copy of the checkout leaves out (environment, VCS, build and run outputs)."""

STEP_TIMEOUT_S = 300
"""Upper bound on one build/install/CLI step; they take seconds, the bound only stops a hang."""

RUN_DURATION_S = 5.0
DT_S = 0.01
"""``--duration`` of the bundled run and the ``simulation.dt`` of paper_circle_clean.yaml."""

TIME_TOL_S = 1e-9
"""Slack on the recording's last time stamp (k * dt in binary floating point)."""

PACKAGE_FILES = ("*.py", "*.c", "*.h")
"""Files of marine_pbc/ itself that the wheel must carry."""


def _run(cmd: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=STEP_TIMEOUT_S)
    assert proc.returncode == 0, (f"{' '.join(map(str, cmd))} exited {proc.returncode}\n"
                                  f"stdout:\n{proc.stdout}\nstderr:\n{proc.stderr}")
    return proc


def _clean_env(**extra: str) -> dict[str, str]:
    """The environment without anything that points Python or pip elsewhere."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("PIP_", "PYTHON", "MARINE_PBC_")) and k != "VIRTUAL_ENV"}
    env.update(PYTHONNOUSERSITE="1", PIP_CONFIG_FILE=os.devnull, PIP_NO_INDEX="1", **extra)
    return env


def _expected_wheel_files(src: Path) -> set[str]:
    """Every file of the checkout copy that must be in the wheel, by wheel path."""
    files = {f"marine_pbc/{p.relative_to(src / 'marine_pbc').as_posix()}"
             for pattern in PACKAGE_FILES for p in (src / "marine_pbc").rglob(pattern)}
    files |= {f"marine_pbc/models/{p.relative_to(src / 'models').as_posix()}"
              for p in (src / "models").rglob("*") if p.is_file()}
    files |= {f"marine_pbc/scenarios/{p.relative_to(src / 'scenarios').as_posix()}"
              for p in (src / "scenarios").rglob("*") if p.is_file()}
    return {f for f in files if "__pycache__" not in f}


def _dependency_closure(requires: list[str]) -> list[metadata.Distribution]:
    """The installed distributions that ``requires`` (a wheel's ``Requires-Dist``, no extra
    requested) needs, transitively, with the extras each requirement asks for."""
    found: dict[str, metadata.Distribution] = {}
    done: set[tuple[str, str]] = set()
    todo = [r for r in map(Requirement, requires) if r.marker is None
            or r.marker.evaluate({"extra": ""})]
    while todo:
        req = todo.pop()
        name = canonicalize_name(req.name)
        extras = sorted(req.extras) or [""]
        if all((name, e) in done for e in extras):
            continue
        done.update((name, e) for e in extras)
        dist = found.setdefault(name, metadata.distribution(req.name))
        for line in dist.requires or []:
            sub = Requirement(line)
            if sub.marker is None or any(sub.marker.evaluate({"extra": e})
                                         for e in {"", *req.extras}):
                todo.append(sub)
    return list(found.values())


def _link_dependencies(dists: list[metadata.Distribution], target: Path) -> None:
    """Symlink each distribution's top-level files and directories into ``target``."""
    target.mkdir()
    for dist in dists:
        assert dist.files is not None, f"{dist.metadata['Name']}: no RECORD, cannot link it"
        for top in {f.parts[0] for f in dist.files} - {"..", "__pycache__"}:
            link, real = target / top, Path(dist.locate_file(top))
            if not link.exists() and real.exists():
                link.symlink_to(real)


def _snapshot(package: Path) -> list[tuple[str, int, int]]:
    """(path, size, mtime) of every file of the installed package but Python's bytecode cache
    (root ignores the read-only bits, so this is what shows that nothing was written)."""
    return sorted((str(p.relative_to(package)), p.stat().st_size, p.stat().st_mtime_ns)
                  for p in package.rglob("*") if p.is_file() and "__pycache__" not in p.parts)


# ---------------------------------------------------------------------------
# The resources module, as installed for this test run (editable or not)
# ---------------------------------------------------------------------------


def test_resources_hold_the_checkouts_models_scenarios_and_c_source() -> None:
    assert ({p.name for p in resources.models_dir().glob("*.xml")}
            == {p.name for p in (ROOT / "models").glob("*.xml")})
    assert ({p.name for p in resources.scenarios_dir().glob("*.yaml")}
            == {p.name for p in (ROOT / "scenarios").glob("*.yaml")})
    assert resources.studies_dir().parent == resources.scenarios_dir()
    source = resources.fastpath_source()
    checkout = ROOT / "marine_pbc" / "sim" / "native" / "_fastpath.c"
    assert source.read_bytes() == checkout.read_bytes()


def test_bundled_scenarios_find_their_models_among_the_bundled_ones() -> None:
    scenarios = sorted(resources.scenarios_dir().glob("*.yaml"))
    assert scenarios
    for path in scenarios:
        model = load_scenario(path).model.path
        assert model.parent == resources.models_dir().resolve(), (path.name, model)


def test_a_package_that_is_not_installed_is_a_resource_error(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(resources.ResourceError, match="'marine_pbc.no_such_data' is not installed"):
        resources._directory("marine_pbc.no_such_data")
    # A package that is there but misses a dependency: that error is not hidden.
    (tmp_path / "needs_missing_dep").mkdir()
    (tmp_path / "needs_missing_dep" / "__init__.py").write_text("import no_such_dependency\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ModuleNotFoundError, match="no_such_dependency"):
        resources._directory("needs_missing_dep")


# ---------------------------------------------------------------------------
# The built wheel in a fresh virtual environment
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def wheel_env(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Build sdist + wheel, install the wheel into a fresh venv; yield paths and env."""
    tmp = tmp_path_factory.mktemp("wheel")
    src, dist, venv, work = tmp / "src", tmp / "dist", tmp / "venv", tmp / "work"
    shutil.copytree(ROOT, src, ignore=NOT_SOURCE, symlinks=True)
    _run([sys.executable, "-m", "build", "--no-isolation", "--outdir", dist, src], tmp,
         _clean_env())
    sdists, wheels = sorted(dist.glob("*.tar.gz")), sorted(dist.glob("*.whl"))
    assert len(sdists) == 1 and len(wheels) == 1, f"build made {sorted(dist.iterdir())}"

    (tmp / "home").mkdir()
    _run([sys.executable, "-m", "venv", "--without-pip", venv], tmp, _clean_env())
    python = venv / "bin" / "python"
    env = _clean_env(XDG_CACHE_HOME=str(tmp / "cache"), HOME=str(tmp / "home"))
    _run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index",
          "--no-warn-script-location", "-q", wheels[0]], tmp, env)
    site = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                     tmp, env).stdout.strip())

    with zipfile.ZipFile(wheels[0]) as zf:
        meta = next(n for n in zf.namelist() if n.endswith(".dist-info/METADATA"))
        requires = email.message_from_bytes(zf.read(meta)).get_all("Requires-Dist") or []
    _link_dependencies(_dependency_closure(requires), tmp / "deps")
    (site / "_marine_pbc_test_dependencies.pth").write_text(f"{tmp / 'deps'}\n")

    package = site / "marine_pbc"
    modes = {p: p.stat().st_mode for p in [package, *package.rglob("*")]}
    for p in modes:  # read-only install (as for a lab's shared site-packages)
        p.chmod(p.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    before = _snapshot(package)
    work.mkdir()
    try:
        yield {"src": src, "sdist": sdists[0], "wheel": wheels[0], "venv": venv, "site": site,
               "python": python, "cli": venv / "bin" / "marine-pbc", "work": work, "env": env,
               "cache": tmp / "cache", "package_before": before}
    finally:
        for p, mode in modes.items():
            p.chmod(mode)


@pytest.mark.wheel
def test_wheel_and_sdist_carry_models_scenarios_and_c_source(wheel_env: dict) -> None:
    expected = _expected_wheel_files(wheel_env["src"])
    assert any(f.startswith("marine_pbc/models/") and f.endswith(".xml") for f in expected)
    assert any(f.startswith("marine_pbc/scenarios/") and f.endswith(".yaml") for f in expected)
    assert "marine_pbc/sim/native/_fastpath.c" in expected
    with zipfile.ZipFile(wheel_env["wheel"]) as zf:
        names = {n for n in zf.namelist() if not n.split("/")[0].endswith(".dist-info")}
    assert expected - names == set(), "files of the checkout missing from the wheel"
    assert names - expected == set(), "files in the wheel that are not in the checkout"

    with tarfile.open(wheel_env["sdist"]) as tf:
        sdist = {"/".join(n.split("/")[1:]) for n in tf.getnames()}
    for f in expected:  # the sdist keeps the repository layout
        top = f.removeprefix("marine_pbc/")
        in_repo = f if top.split("/")[0] not in ("models", "scenarios") else top
        assert in_repo in sdist, f"{in_repo} missing from the sdist"


@pytest.mark.wheel
def test_package_comes_from_the_wheel_not_the_checkout(wheel_env: dict) -> None:
    probe = ("import json, sys, marine_pbc, marine_pbc.resources as r, "
             "marine_pbc.sim.native._native"
             " as n; print(json.dumps({'file': marine_pbc.__file__, 'path': sys.path,"
             " 'models': str(r.models_dir()), 'scenarios': str(r.scenarios_dir()),"
             " 'source': str(n.SOURCE), 'cache': str(n.cache_dir())}))")
    out = json.loads(_run([wheel_env["python"], "-c", probe], wheel_env["work"],
                          wheel_env["env"]).stdout)
    site = wheel_env["site"].resolve()
    for key in ("file", "models", "scenarios", "source"):
        assert Path(out[key]).resolve().is_relative_to(site / "marine_pbc"), (key, out[key])
    on_path = [Path(p).resolve() for p in out["path"] if p]
    assert ROOT not in on_path and ROOT / "marine_pbc" not in on_path, out["path"]
    assert Path(out["cache"]) == wheel_env["cache"] / "marine_pbc"


@pytest.mark.wheel
def test_list_shows_bundled_scenarios_and_models(wheel_env: dict) -> None:
    out = _run([wheel_env["cli"], "list"], wheel_env["work"], wheel_env["env"]).stdout
    site = str(wheel_env["site"] / "marine_pbc")
    assert f"scenarios ({site}/scenarios):" in out and f"models ({site}/models):" in out
    listed = {line.split()[0] for line in out.splitlines() if line.startswith("  ")}
    src = wheel_env["src"]
    assert {p.stem for p in (src / "scenarios").glob("*.yaml")} <= listed
    assert "open_frame_uuv.xml" in listed and "open_frame_uuv_6dof.xml" in listed


@pytest.mark.wheel
def test_validate_every_bundled_scenario_by_name(wheel_env: dict) -> None:
    names = sorted(p.stem for p in (wheel_env["src"] / "scenarios").glob("*.yaml"))
    out = _run([wheel_env["cli"], "validate", *names], wheel_env["work"],
               wheel_env["env"]).stdout
    oks = [line for line in out.splitlines() if line.startswith("ok ")]
    assert len(oks) == len(names), out
    scenarios = str(wheel_env["site"] / "marine_pbc" / "scenarios")
    for name, line in zip(names, oks, strict=True):
        assert line.startswith(f"ok {scenarios}/{name}.yaml ("), line


@pytest.mark.wheel
def test_short_bundled_run_writes_to_the_working_directory(wheel_env: dict) -> None:
    work, env = wheel_env["work"], wheel_env["env"]
    out = _run([wheel_env["cli"], "run", "paper_circle_clean", "--duration",
                f"{RUN_DURATION_S:g}", "--out", "x.rrd"], work, env).stdout
    assert "simulator: fast" in out, out  # compiled from the wheel's C source
    assert "wrote x.rrd" in out and (work / "x.rrd").stat().st_size > 0
    assert list(wheel_env["cache"].joinpath("marine_pbc").glob("*.so")), "no native library"

    probe = ("import json, sys; from marine_pbc.io.recording import record_from_recording as r;"
             " rec = r(sys.argv[1]); print(json.dumps([len(rec.t), float(rec.t[-1])]))")
    rows, last = json.loads(_run([wheel_env["python"], "-c", probe, "x.rrd"], work, env).stdout)
    assert rows == round(RUN_DURATION_S / DT_S) + 1
    assert abs(last - RUN_DURATION_S) <= TIME_TOL_S

    after = _snapshot(wheel_env["site"] / "marine_pbc")
    assert after == wheel_env["package_before"], "the CLI wrote into the installed package"
