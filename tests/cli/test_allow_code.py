"""A scenario file never runs code unless the user says so: ``--allow-code`` on ``run``,
``compare`` and ``sweep``; ``validate`` checks ``controller.type: python`` without importing
its entry; every failure of the user's code is one line, exit 2, nothing written.

The user's module sits beside the scenario (the scenario's directory is searched): a copy
of tests/helpers/user_controllers.py under a fresh name, and a module whose import leaves a
marker file, so that "not imported" is a fact the test sees.
"""

from __future__ import annotations

import json
import shutil
import sys
import uuid
from pathlib import Path

import pytest
import yaml
from conftest import MODELS, SCENARIOS
from helpers.cli import assert_one_error_line, run_cli

from marine_pbc.cli import main as cli

HELPER = Path(__file__).resolve().parents[1] / "helpers" / "user_controllers.py"

DURATION_S = 0.3
"""Simulated time of each run [s]: 30 steps, 6 samples at 20 Hz (a few ms per run)."""

MARKER = "IMPORTED"
"""The file the marker module creates beside itself when it is imported."""


class Code:
    """A tmp directory with the user's modules (fresh names: nothing cached in
    ``sys.modules`` from another test) and scenarios naming them."""

    def __init__(self, root: Path) -> None:
        self.root = root
        tag = uuid.uuid4().hex[:8]
        self.uc, self.marker, self.broken = f"uc_{tag}", f"marker_{tag}", f"broken_{tag}"
        shutil.copy(HELPER, root / f"{self.uc}.py")
        (root / f"{self.marker}.py").write_text(
            "import pathlib\n"
            f"pathlib.Path(__file__).with_name({MARKER!r}).touch()\n"
            f"from {self.uc} import make_pd  # noqa: F401\n")
        (root / f"{self.broken}.py").write_text("def make(:\n")

    def modules(self) -> list[str]:
        return [self.uc, self.marker, self.broken]

    def scenario(self, factory: str = "make_pd", module: str | None = None,
                 name: str = "py.yaml", **params) -> Path:
        data = yaml.safe_load((SCENARIOS / "paper_circle_clean.yaml").read_text())
        data["model"]["file"] = str(MODELS / "open_frame_uuv.xml")
        data["simulation"]["duration"] = DURATION_S
        data["controller"] = {"type": "python", "mode": "sampled", "rate_hz": 20,
                              "entry": f"{module or self.marker}:{factory}",
                              "params": params}
        path = self.root / name
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        return path

    def files(self) -> list[str]:
        """The directory's files (not the bytecode cache an import may leave)."""
        return sorted(p.name for p in self.root.iterdir() if p.name != "__pycache__")

    @property
    def imported(self) -> bool:
        return (self.root / MARKER).exists()


@pytest.fixture
def code(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    c = Code(tmp_path)
    yield c
    for name in c.modules():
        sys.modules.pop(name, None)


def main(capsys, *argv) -> tuple[int, str, str]:
    rc = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_every_command_that_runs_offers_the_flag():
    parser = cli.build_parser()
    for argv in (["run", "x.yaml"], ["compare", "x.yaml"], ["sweep", "s.yaml"]):
        assert parser.parse_args(argv).allow_code is False
        assert parser.parse_args([*argv, "--allow-code"]).allow_code is True


def test_run_refuses_a_python_controller_without_the_flag_before_importing_it(code, capsys):
    sc = code.scenario()
    rc, out, err = main(capsys, "run", sc, "--out", "x.rrd", "--csv", "x.csv")
    assert rc == cli.EXIT_BAD_INPUT and out == ""
    assert_one_error_line(err, "py.yaml: controller.type: python runs the Python code of "
                               f"controller.entry '{code.marker}:make_pd'", "--allow-code")
    assert not code.imported
    assert code.files() == sorted([*(f"{m}.py" for m in code.modules()), "py.yaml"])


def test_validate_checks_the_keys_without_importing_the_entry(code, capsys):
    sc = code.scenario()
    rc, out, err = main(capsys, "validate", sc)
    assert rc == cli.EXIT_OK and err == ""
    assert out.strip() == (f"ok {sc} (paper_circle_clean: 3 DOF, {DURATION_S:g} s, circle "
                           f"reference, Python controller {code.marker}:make_pd (not imported))")
    assert not code.imported
    bad = code.scenario(factory="make-pd", name="bad.yaml")
    rc, out, err = main(capsys, "validate", bad)
    assert rc == cli.EXIT_BAD_INPUT
    assert_one_error_line(err, "bad.yaml: controller.entry: got", "'package.module:factory'")


def test_run_with_the_flag_imports_from_the_scenario_directory_and_runs_fast(code, capsys):
    sc = code.scenario(omega=1.2)
    rc, out, err = main(capsys, "run", sc, "--allow-code", "--out", "x.rrd", "-q")
    assert rc == cli.EXIT_OK, err
    assert code.imported and (code.root / "x.rrd").is_file()
    assert code.root not in map(Path, sys.path)  # searched for the import only


def test_a_controller_failing_mid_run_writes_nothing_and_keeps_the_old_files(code, capsys):
    sc = code.scenario(factory="make_raising", module=code.uc)
    (code.root / "x.rrd").write_bytes(b"old recording")
    rc, out, err = main(capsys, "run", sc, "--allow-code", "--force", "--out", "x.rrd",
                        "--csv", "x.csv", "-q")
    assert rc == cli.EXIT_BAD_INPUT
    assert_one_error_line(err, f"controller {code.uc}:make_raising raised at t = 0.2500 s: "
                               "ValueError: the user's law failed")
    assert (code.root / "x.rrd").read_bytes() == b"old recording"
    assert code.files() == sorted([*(f"{m}.py" for m in code.modules()), "py.yaml", "x.rrd"])


@pytest.mark.parametrize("flags", [[], ["--allow-code"]], ids=["refused", "allowed"])
def test_the_controllers_module_is_an_input_never_an_output(code, capsys, flags):
    sc = code.scenario()
    module = code.root / f"{code.marker}.py"
    before = module.read_bytes()
    rc, out, err = main(capsys, "run", sc, *flags, "--out", module, "--force")
    assert rc == cli.EXIT_BAD_INPUT
    if flags:
        assert_one_error_line(err, "--out:", "is an input of the run", "the code of "
                                   "controller.entry")
    else:  # refused first, before the outputs are looked at
        assert_one_error_line(err, "controller.type: python runs", "--allow-code")
    assert module.read_bytes() == before and not code.imported  # found, not imported


@pytest.mark.parametrize("factory,module,fragments", [
    ("make", "broken", ["controller.entry: got", "a module that imports", "SyntaxError"]),
    ("make_no_compute", "uc", ["the factory", "returned object", "expected an object with a "
                               "compute(t, eta, nu, eta_ref, eta_ref_dot, eta_ref_ddot)"]),
    ("make_failing", "uc", ["make_failing raised RuntimeError: gain 2 is not allowed"]),
    ("make_wrong_shape", "uc", ["make_wrong_shape returned shape (2,) at t = 0.0000 s, "
                                "expected tau of shape (3,)"]),
], ids=["does not import", "no compute", "factory raises", "wrong shape"])
def test_the_users_code_failing_is_one_line_exit_2(code, capsys, factory, module, fragments):
    params = {"gain": 2} if factory == "make_failing" else {}
    sc = code.scenario(factory=factory, module=getattr(code, module), **params)
    rc, out, err = main(capsys, "run", sc, "--allow-code", "--out", "x.rrd")
    assert rc == cli.EXIT_BAD_INPUT
    assert_one_error_line(err, *fragments)
    assert not (code.root / "x.rrd").exists()


def test_compare_runs_python_only_when_listed_and_allowed(code, capsys):
    sc = code.scenario()
    # the default controllers replace the scenario's: no code runs, no flag needed
    rc, out, err = main(capsys, "compare", sc, "--json")
    assert rc == cli.EXIT_OK, err
    assert [r["controller"] for r in json.loads(out)] == ["ida_pbc", "pid", "backstepping"]
    assert not code.imported
    rc, out, err = main(capsys, "compare", sc, "--controllers", "pd,python", "--out", "c.rrd")
    assert rc == cli.EXIT_BAD_INPUT and out == ""
    assert_one_error_line(err, "controller.type: python runs the Python code", "--allow-code")
    assert not code.imported and not (code.root / "c.rrd").exists()
    rc, out, err = main(capsys, "compare", sc, "--controllers", "pd,python", "--allow-code",
                        "--json")
    assert rc == cli.EXIT_OK, err
    rows = json.loads(out)
    assert [(r["controller"], r["status"], r["simulator"]) for r in rows] == [
        ("pd", "ok", "fast"), ("python", "ok", "fast")]
    assert rows[0]["rms_position_m"] != rows[1]["rms_position_m"]  # two different laws


def test_sweep_needs_the_flag_and_passes_it_to_its_workers(code, capsys):
    code.scenario(module=code.uc)
    study = code.root / "study.yaml"
    study.write_text(yaml.safe_dump({"name": "omega", "base": "py.yaml", "seed": 1,
                                     "grid": {"controller.params.omega": [1.0, 2.0]}}))
    rc, out, err = main(capsys, "sweep", study, "--out", "r.parquet", "--workers", "1")
    assert rc == cli.EXIT_BAD_INPUT
    assert_one_error_line(err, f"{study}: run 0: controller.type: python", "--allow-code")
    assert not (code.root / "r.parquet").exists()
    rc, out, err = main(capsys, "sweep", study, "--out", "r.parquet", "--workers", "1",
                        "--allow-code")
    assert rc == cli.EXIT_OK, err
    from marine_pbc.studies.results import read_results

    rows, _, _ = read_results(code.root / "r.parquet")
    assert [(r["status"], r["simulator"]) for r in rows] == [("ok", "fast")] * 2, rows
    assert rows[0]["all/rms_position"] != rows[1]["all/rms_position"]  # omega reached them
    # the module is an input of every run: never the results file, and part of the hash
    module = code.root / f"{code.uc}.py"
    rc, out, err = main(capsys, "sweep", study, "--out", module, "--force", "--allow-code")
    assert rc == cli.EXIT_BAD_INPUT
    assert_one_error_line(err, "is an input of the run", "the code of controller.entry")
    module.write_text(module.read_text() + "\n# edited\n")
    rc, out, err = main(capsys, "sweep", study, "--out", "r.parquet", "--resume",
                        "--allow-code")
    assert rc == cli.EXIT_BAD_INPUT, err
    assert_one_error_line(err, "--resume: r.parquet holds the results of another study")


def test_the_command_line_process_runs_a_controller_beside_the_scenario(code):
    """The installed entry point's process (no test paths): the scenario's directory is
    where the module is found."""
    sc = code.scenario()
    r = run_cli("run", sc, "--allow-code", "--no-rrd", cwd=code.root)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[-1] == "simulator: fast"
    assert code.imported


def test_compare_python_on_a_scenario_without_an_entry_names_the_entry(capsys):
    """``compare --controllers python`` on an IDA-PBC scenario: exit 2, and the line says a
    python scenario needs its controller.entry (not gains, which python has none of)."""
    from marine_pbc.cli.main import main as cli_main

    assert cli_main(["compare", "paper_circle", "--controllers", "python",
                     "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert "a python scenario (with its controller.entry)" in err
    assert "controller.gains" not in err
