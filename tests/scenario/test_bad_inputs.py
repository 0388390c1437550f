"""A corpus of bad input: every case is one stderr line naming the key or flag, exit 2.

Scenario files live in ``tests/bad_inputs/`` (first line ``# expect: TEXT``: what the
error line must contain); command-line cases are in :data:`FLAG_CASES`. Each case runs
the CLI in-process (``cli.main``) in a fresh directory holding a valid scenario and a
copy of the bundled models, with a stand-in runner that fails the test if it is
called: bad input must be refused before anything runs. Checked for each case: exit
code 2, exactly one stderr line starting ``marine-pbc: error:`` and containing the key
or flag, no traceback, nothing on stdout, and no file created, changed or removed.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
import time
from pathlib import Path
from types import ModuleType

import pytest
from helpers.paths import TESTS

from marine_pbc.cli import main as cli

HERE = TESTS
CORPUS = HERE / "bad_inputs"
MODELS = HERE.parent / "models"
GOOD = CORPUS.parent.parent / "scenarios" / "paper_circle_clean.yaml"

FAST_FAILURE_S = 5.0
"""Upper bound on the wall time of one refusal. Bad input is refused in milliseconds;
the bound is loose for a loaded 2-core machine, yet 20× below the 119 s the alias bomb
took before its expansion was bounded."""

CORPUS_FILES = sorted(CORPUS.glob("*.yaml"))
_EXPECT_RE = re.compile(r"^# expect: (.+)$", re.M)


def expected_text(path: Path) -> str:
    text = path.read_text(encoding="utf-8")
    m = _EXPECT_RE.match(text)
    assert m or not text, f"{path.name}: the first line must be '# expect: ...'"
    return m.group(1).strip() if m else "empty"


def snapshot(directory: Path) -> dict[str, bytes]:
    """Every file below ``directory`` (links as their target text) with its bytes."""
    out = {}
    for p in sorted(directory.rglob("*")):
        rel = str(p.relative_to(directory))
        if p.is_symlink():
            out[rel] = b"-> " + os.fsencode(os.readlink(p))
        elif p.is_file():
            out[rel] = p.read_bytes()
        else:
            out[rel] = b"<dir>"
    return out


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A working directory with models/, a valid scenario good.yaml (whose model is the
    copy in models/), some existing files, links to inputs, and a runner that must not
    run."""
    shutil.copytree(MODELS, tmp_path / "models")
    text = GOOD.read_text(encoding="utf-8").replace("../models/", "models/")
    (tmp_path / "good.yaml").write_text(text.replace("duration: 150.0", "duration: 1.0"))
    (tmp_path / "old.rrd").write_bytes(b"old recording")
    (tmp_path / "old.csv").write_bytes(b"old csv")
    (tmp_path / "sub").mkdir()
    os.symlink("models/open_frame_uuv.xml", tmp_path / "model_link.xml")
    os.symlink("models/open_frame_uuv_hull.xml", tmp_path / "hull_link.xml")
    os.link(tmp_path / "good.yaml", tmp_path / "good_hardlink.yaml")
    monkeypatch.chdir(tmp_path)

    runner = ModuleType("marine_pbc.runner")

    def refuse(*a, **k):
        raise AssertionError("bad input reached the simulator")

    runner.run_scenario = runner.build = refuse
    monkeypatch.setitem(sys.modules, "marine_pbc.runner", runner)
    return tmp_path


def assert_refused(work: Path, argv: list[str], fragment: str, capsys) -> None:
    before = snapshot(work)
    t0 = time.monotonic()
    rc = cli.main(argv)
    elapsed = time.monotonic() - t0
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert rc == cli.EXIT_BAD_INPUT, err
    assert len(lines) == 1, err
    assert lines[0].startswith("marine-pbc: error: "), err
    assert "Traceback" not in err
    assert fragment in lines[0], (fragment, lines[0])
    assert len(lines[0]) < 1000  # never a huge value formatted into the message
    assert lines[0].isprintable()  # no NUL or control characters from the input
    assert out == ""
    assert snapshot(work) == before
    assert elapsed < FAST_FAILURE_S


def test_corpus_is_large_enough():
    assert len(CORPUS_FILES) + len(FLAG_CASES) >= 60
    assert len(CORPUS_FILES) >= 40


@pytest.mark.parametrize("case", CORPUS_FILES, ids=[p.stem for p in CORPUS_FILES])
def test_bad_scenario_file(work, case, capsys):
    shutil.copy(case, work / case.name)
    assert_refused(work, ["run", case.name], expected_text(case), capsys)


@pytest.mark.parametrize("case", CORPUS_FILES[:12], ids=[p.stem for p in CORPUS_FILES[:12]])
def test_bad_scenario_file_validate(work, case, capsys):
    shutil.copy(case, work / case.name)
    assert_refused(work, ["validate", case.name], expected_text(case), capsys)


LONG = "x" * 300
PATH_TOO_LONG = "/".join(["d" * 200] * 25) + "/x.rrd"

FLAG_CASES: list[tuple[str, list[str], str]] = [
    ("duration_1e308", ["--duration", "1e308"], "--duration"),
    ("duration_not_whole_steps", ["--duration", "10.005"], "--duration"),
    ("duration_below_dt", ["--duration", "0.001"], "--duration"),
    ("duration_zero", ["--duration", "0"], "--duration"),
    ("duration_negative", ["--duration", "-1"], "--duration"),
    ("duration_nan", ["--duration", "nan"], "--duration"),
    ("duration_inf", ["--duration", "inf"], "--duration"),
    ("duration_text", ["--duration", "long"], "--duration"),
    ("duration_too_many_steps", ["--duration", "1e6"], "--duration"),
    ("seed_negative", ["--seed", "-1"], "--seed"),
    ("seed_float", ["--seed", "1.5"], "--seed"),
    ("seed_text", ["--seed", "x"], "--seed"),
    ("out_empty", ["--out", ""], "--out"),
    ("csv_empty", ["--csv", ""], "--csv"),
    ("out_nul", ["--out", "a\0b.rrd"], "--out"),
    ("csv_nul", ["--csv", "a\0b.csv"], "--csv"),
    ("out_name_too_long", ["--out", LONG + ".rrd"], "--out"),
    ("csv_name_too_long", ["--csv", LONG + ".csv"], "--csv"),
    ("out_path_too_long", ["--out", PATH_TOO_LONG], "--out"),
    ("out_directory", ["--out", "sub"], "--out"),
    ("out_trailing_slash", ["--out", "sub/"], "--out"),
    ("out_dot", ["--out", "."], "--out"),
    ("out_missing_directory", ["--out", "no/such/x.rrd"], "--out"),
    ("out_device", ["--out", "/dev/null", "--force"], "--out"),
    ("csv_device", ["--csv", "/dev/null", "--force"], "--csv"),
    ("out_is_scenario", ["--out", "good.yaml", "--force"], "--out"),
    ("csv_is_scenario", ["--csv", "good.yaml", "--force"], "--csv"),
    ("out_is_model", ["--out", "models/open_frame_uuv.xml", "--force"], "--out"),
    ("out_is_included_hull", ["--out", "models/open_frame_uuv_hull.xml", "--force"], "--out"),
    ("csv_is_included_hydrodynamics",
     ["--csv", "models/open_frame_uuv_hydrodynamics.xml", "--force"], "--csv"),
    ("out_symlink_to_model", ["--out", "model_link.xml", "--force"], "--out"),
    ("csv_symlink_to_include", ["--csv", "hull_link.xml", "--force"], "--csv"),
    ("out_hardlink_to_scenario", ["--out", "good_hardlink.yaml", "--force"], "--out"),
    ("out_scenario_via_dotdot", ["--out", "sub/../good.yaml", "--force"], "--out"),
    ("out_exists", ["--out", "old.rrd"], "old.rrd"),
    ("csv_exists", ["--csv", "old.csv"], "old.csv"),
    ("out_and_csv_same", ["--out", "new.x", "--csv", "new.x"], "--csv"),
    ("out_and_csv_same_existing", ["--out", "old.rrd", "--csv", "./old.rrd", "--force"],
     "--csv"),
    ("spawn_without_rrd", ["--no-rrd", "--spawn"], "--spawn"),
    ("out_with_no_rrd", ["--out", "a.rrd", "--no-rrd"], "--no-rrd"),
    ("unknown_flag", ["--colour", "red"], "--colour"),
]


@pytest.mark.parametrize("argv,fragment", [c[1:] for c in FLAG_CASES],
                         ids=[c[0] for c in FLAG_CASES])
def test_bad_flag(work, argv, fragment, capsys):
    assert_refused(work, ["run", "good.yaml", *argv], fragment, capsys)


@pytest.mark.parametrize("argv,fragment", [
    (["run", "paper_circl"], "did you mean 'paper_circle'"),
    (["run", "nope.yaml"], "nope.yaml"),
    (["run", "sub"], "sub"),
    (["validate", "paper_sinusoid_clen"], "did you mean 'paper_sinusoid_clean'"),
    (["run"], "SCENARIO"),
    (["run", "bad\0name.yaml"], "'bad\\x00name.yaml'"),
    (["run", "s" * 300 + ".yaml"], "sss..."),
], ids=["typo", "missing", "directory", "validate_typo", "no_scenario", "nul", "long"])
def test_bad_scenario_argument(work, argv, fragment, capsys):
    assert_refused(work, argv, fragment, capsys)


def test_existing_default_output(work, capsys):
    (work / "paper_circle_clean.rrd").write_bytes(b"default-named recording")
    assert_refused(work, ["run", "good.yaml"], "'paper_circle_clean.rrd' exists; pass --force",
                   capsys)


def test_oversized_file_is_refused_unread(work, capsys):
    big = work / "big.yaml"
    with big.open("w") as f:
        f.write("description: |\n")
        line = "  " + "y" * 98 + "\n"
        f.write(line * (2 * (1 << 20) // len(line)))
    assert_refused(work, ["run", "big.yaml"], "at most 1,048,576 bytes", capsys)


def test_nul_byte_in_file(work, capsys):
    (work / "nul.yaml").write_bytes(GOOD.read_bytes().replace(b"seed: 1", b"seed: \x001"))
    assert_refused(work, ["run", "nul.yaml"], "nul.yaml", capsys)


def test_non_utf8_file(work, capsys):
    (work / "latin.yaml").write_bytes(b"description: caf\xe9\n")
    assert_refused(work, ["run", "latin.yaml"], "UTF-8", capsys)
