"""Outputs never destroy data: inputs are protected, existing files need --force, the
recording and the CSV are committed together, and failures or signals at any moment
leave the old files byte for byte and no temporary file.

Failures are injected (a writer raising, a rename failing); signals are sent to a real
``marine-pbc`` process paused at a chosen moment (``cli_child.py``).
"""

from __future__ import annotations

import errno
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path
from types import ModuleType, SimpleNamespace

import numpy as np
import pytest
from helpers.paths import REPO, TESTS

from marine_pbc.cli import main as cli
from marine_pbc.errors import OutputError, RecordingError
from marine_pbc.io import csvfile as export
from marine_pbc.io import recording
from marine_pbc.io import safety as output_safety
from marine_pbc.io.safety import PendingOutputs, model_files, run_inputs
from marine_pbc.record import RunRecord

HERE = TESTS
MODELS = REPO / "models"
GOOD = REPO / "scenarios" / "paper_circle_clean.yaml"

CHILD_TIMEOUT_S = 120
"""Bound on one child process (it pauses until signalled, then exits in < 1 s)."""

OLD_RRD = b"old recording bytes"
OLD_CSV = b"old,csv\n1,2\n"


def csv_header(path) -> bytes:
    """The CSV's header row (after its ``# key: value`` metadata lines)."""
    return next(line for line in path.read_bytes().splitlines() if not line.startswith(b"#"))


def fake_result(scenario, rows: int = 11) -> SimpleNamespace:
    rec = RunRecord.allocate(rows, scenario.n, 4, meta={"seed": scenario.seed})
    rec.t[:] = np.arange(rows) * scenario.simulation.dt
    rec.length = rows
    return SimpleNamespace(record=rec, wall_time_s=0.1, geometry=None, path="fake")


@pytest.fixture
def work(tmp_path, monkeypatch):
    """cwd with models/, good.yaml (1 s), old outputs old.rrd/old.csv, a stand-in runner."""
    shutil.copytree(MODELS, tmp_path / "models")
    text = GOOD.read_text().replace("../models/", "models/").replace("150.0", "1.0")
    (tmp_path / "good.yaml").write_text(text)
    (tmp_path / "old.rrd").write_bytes(OLD_RRD)
    (tmp_path / "old.csv").write_bytes(OLD_CSV)
    monkeypatch.chdir(tmp_path)
    mod = ModuleType("marine_pbc.runner")
    mod.run_scenario = lambda scenario, progress=None, **_kw: fake_result(scenario)
    monkeypatch.setitem(sys.modules, "marine_pbc.runner", mod)
    return tmp_path


def names(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


def assert_old_outputs_intact(work: Path) -> None:
    assert (work / "old.rrd").read_bytes() == OLD_RRD
    assert (work / "old.csv").read_bytes() == OLD_CSV
    assert not [n for n in names(work) if n.startswith(output_safety.TEMP_PREFIX)]


RUN_OLD = ["run", "good.yaml", "--out", "old.rrd", "--csv", "old.csv", "--force", "-q"]


# --------------------------------------------------------------------------- inputs


def test_model_files_follow_includes_and_asset_dirs(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "meshes").mkdir()
    (tmp_path / "tex").mkdir()
    (tmp_path / "meshes" / "hull.stl").write_bytes(b"solid")
    (tmp_path / "tex" / "sky.png").write_bytes(b"png")
    (tmp_path / "terrain.png").write_bytes(b"png")
    (tmp_path / "sub" / "deep.xml").write_text('<mujoco><asset><mesh file="hull.stl"/>'
                                               '</asset></mujoco>')
    (tmp_path / "part.xml").write_text('<mujoco><include file="sub/deep.xml"/></mujoco>')
    (tmp_path / "m.xml").write_text(
        '<mujoco><compiler meshdir="meshes" texturedir="tex"/><include file="part.xml"/>'
        '<asset><texture name="s" type="skybox" file="sky.png"/>'
        '<hfield name="h" file="terrain.png" size="1 1 1 1"/></asset></mujoco>')
    found = {p.resolve() for p in model_files(tmp_path / "m.xml")}
    assert found == {(tmp_path / n).resolve() for n in (
        "m.xml", "part.xml", "sub/deep.xml", "meshes/hull.stl", "tex/sky.png", "terrain.png")}


def test_include_cycles_end(tmp_path):
    (tmp_path / "a.xml").write_text('<mujoco><include file="b.xml"/></mujoco>')
    (tmp_path / "b.xml").write_text('<mujoco><include file="a.xml"/></mujoco>')
    assert len(model_files(tmp_path / "a.xml")) == 2


def test_bundled_model_and_its_includes_are_inputs():
    inputs = run_inputs(GOOD, MODELS / "open_frame_uuv.xml")
    ids = {output_safety.file_id(MODELS / n) for n in (
        "open_frame_uuv.xml", "open_frame_uuv_hull.xml", "open_frame_uuv_hydrodynamics.xml")}
    assert ids | {output_safety.file_id(GOOD)} == set(inputs)


def test_the_reported_overwrite_of_the_bundled_model_is_refused(work, capsys):
    """The issue's reproduction, on a copy: --out pointing at an included model part."""
    hull = work / "models" / "open_frame_uuv_hull.xml"
    before = hull.read_bytes()
    for flags in ([], ["--force"]):
        rc = cli.main(["run", "good.yaml", "--out", str(hull), *flags])
        err = capsys.readouterr().err
        assert rc == 2 and "is an input of the run" in err and err.count("\n") == 1
    assert hull.read_bytes() == before


# --------------------------------------------------------------------------- --force


def test_existing_outputs_need_force(work, capsys):
    rc = cli.main(["run", "good.yaml", "--out", "old.rrd", "--csv", "old.csv"])
    err = capsys.readouterr().err
    assert rc == 2 and "'old.rrd' exists; pass --force" in err
    assert_old_outputs_intact(work)
    assert cli.main(RUN_OLD) == 0
    assert (work / "old.rrd").read_bytes() != OLD_RRD
    assert csv_header(work / "old.csv").startswith(b"t,")
    assert names(work) == ["good.yaml", "models", "old.csv", "old.rrd"]


# --------------------------------------------------------------------------- links
# An output that is a symbolic link is written through to the regular file it leads to
# (the link stays a link), or refused with one line; the link itself is never replaced
# (the issue: `--csv /dev/stdout --force` as root replaced the /dev/stdout link with a
# regular file). Before write-through, PendingOutputs renamed the new file onto the link.


def test_force_writes_through_a_symlink_and_keeps_it(work):
    (work / "sub").mkdir()
    (work / "sub" / "target.rrd").write_bytes(b"target")
    os.symlink("sub/target.rrd", work / "link.rrd")
    assert cli.main(["run", "good.yaml", "--out", "link.rrd", "--force", "-q"]) == 0
    assert os.readlink(work / "link.rrd") == "sub/target.rrd"
    assert (work / "sub" / "target.rrd").stat().st_size > 100
    assert names(work / "sub") == ["target.rrd"]  # the temporary was beside the target
    assert not [n for n in names(work) if n.startswith(output_safety.TEMP_PREFIX)]


def test_a_chain_of_links_is_written_through_to_its_end(work):
    os.symlink("old.csv", work / "b.csv")
    os.symlink(work / "b.csv", work / "a.csv")  # absolute, then relative
    assert cli.main(["run", "good.yaml", "--no-rrd", "--csv", "a.csv", "--force", "-q"]) == 0
    assert (work / "a.csv").is_symlink() and (work / "b.csv").is_symlink()
    assert csv_header(work / "old.csv").startswith(b"t,")
    assert (work / "old.rrd").read_bytes() == OLD_RRD


def test_a_link_to_an_existing_file_still_needs_force(work, capsys):
    os.symlink("old.csv", work / "l.csv")
    assert cli.main(["run", "good.yaml", "--no-rrd", "--csv", "l.csv"]) == 2
    assert "'l.csv' exists; pass --force" in capsys.readouterr().err
    assert_old_outputs_intact(work)


def _fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


@pytest.mark.parametrize("make,fragment", [
    (lambda w: w / "missing.csv", "which does not exist"),
    (lambda w: Path("/dev/null"), "which is not a regular file"),
    (lambda w: Path("/dev/stdout"), "open file or stream ('/proc/self/fd/1'), not to a regular "
                                    "file; give a file path; for standard output use --csv -"),
    (lambda w: _fifo(w / "fifo"), "which is not a regular file"),
    (lambda w: w / "models", "which is a directory"),
    (lambda w: w / "loop.csv", "loop of symbolic links"),
], ids=["dangling", "dev_null", "dev_stdout", "fifo", "directory", "loop"])
def test_a_link_to_anything_but_a_regular_file_is_refused(work, capsys, make, fragment):
    target = make(work)
    os.symlink(target, work / "l.csv")
    if target.name == "loop.csv":
        os.symlink("l.csv", target)
    before = {n: os.readlink(work / n) for n in names(work) if (work / n).is_symlink()}
    rc = cli.main(["run", "good.yaml", "--no-rrd", "--csv", "l.csv", "--force", "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and fragment in err and "--csv: 'l.csv'" in err
    assert {n: os.readlink(work / n) for n in names(work) if (work / n).is_symlink()} == before
    assert not os.path.exists(work / "missing.csv")
    assert_old_outputs_intact(work)


@pytest.mark.parametrize("command", ["run", "compare"])
def test_the_design_model_is_an_input_too(work, capsys, command):
    """``controller.model.file`` is read by the run: before, only ``sweep`` protected it, so
    ``run ... --out design.xml --force`` replaced the design model with a recording."""
    shutil.copy(work / "models" / "open_frame_uuv.xml", work / "models" / "design.xml")
    before = (work / "models" / "design.xml").read_bytes()
    text = (work / "good.yaml").read_text().replace(
        "controller:\n", "controller:\n  model: {file: models/design.xml}\n", 1)
    assert "models/design.xml" in text
    (work / "design_scenario.yaml").write_text(text)
    os.symlink("models/design.xml", work / "design.rrd")  # compare writes only *.rrd
    argv = (["run", "design_scenario.yaml", "--out", "models/design.xml", "--force", "-q"]
            if command == "run" else
            ["compare", "design_scenario.yaml", "--out", "design.rrd", "--force", "-q"])
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "design model" in err, err
    assert (work / "models" / "design.xml").read_bytes() == before


def test_a_link_to_an_input_is_refused_by_identity(work, capsys):
    """Through a chain of two links: the identity check follows them."""
    os.symlink("models/open_frame_uuv_hull.xml", work / "b.xml")
    os.symlink("b.xml", work / "a.rrd")
    assert cli.main(["run", "good.yaml", "--out", "a.rrd", "--force", "-q"]) == 2
    assert "is an input of the run" in capsys.readouterr().err


def test_a_link_into_a_read_only_directory_is_refused(work, capsys):
    if os.geteuid() == 0:
        pytest.skip("root writes into a read-only directory")
    (work / "ro").mkdir()
    (work / "ro" / "t.csv").write_bytes(b"keep")
    os.symlink("ro/t.csv", work / "l.csv")
    (work / "ro").chmod(0o555)
    try:
        assert cli.main(["run", "good.yaml", "--no-rrd", "--csv", "l.csv", "--force"]) == 2
        assert "whose directory is not writable" in capsys.readouterr().err
    finally:
        (work / "ro").chmod(0o755)
    assert (work / "ro" / "t.csv").read_bytes() == b"keep"


def test_pending_outputs_write_through_a_link_given_directly(tmp_path):
    """The library path (no check_output_path before): still never the link replaced."""
    (tmp_path / "t").write_bytes(b"old")
    os.symlink("t", tmp_path / "l")
    pending = PendingOutputs()
    pending.temp_path(tmp_path / "l").write_bytes(b"new")
    pending.commit()
    assert os.readlink(tmp_path / "l") == "t" and (tmp_path / "t").read_bytes() == b"new"
    os.symlink("/dev/null", tmp_path / "d")
    with pytest.raises(OutputError, match="not a regular file"):
        PendingOutputs().temp_path(tmp_path / "d")


def test_commit_refuses_a_target_made_a_link_meanwhile(tmp_path):
    (tmp_path / "t").write_bytes(b"old")
    (tmp_path / "other").write_bytes(b"other")
    pending = PendingOutputs()
    pending.temp_path(tmp_path / "t").write_bytes(b"new")
    (tmp_path / "t").unlink()
    os.symlink("other", tmp_path / "t")
    with pytest.raises(OutputError, match="became a symbolic link"):
        pending.commit()
    assert os.readlink(tmp_path / "t") == "other" and (tmp_path / "other").read_bytes() == b"other"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other", "t"]


def test_write_csv_writes_through_a_link(tmp_path):
    rec = fake_result(SimpleNamespace(n=3, seed=1, simulation=SimpleNamespace(dt=0.1))).record
    (tmp_path / "t.csv").write_bytes(b"old")
    os.symlink("t.csv", tmp_path / "l.csv")
    export.write_csv(rec, tmp_path / "l.csv")
    assert (tmp_path / "l.csv").is_symlink() and csv_header(tmp_path / "t.csv").startswith(b"t,")
    os.symlink("nowhere.csv", tmp_path / "d.csv")
    with pytest.raises(RecordingError, match="does not exist"):
        export.write_csv(rec, tmp_path / "d.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.csv", "l.csv", "t.csv"]


def test_write_csv_stream_gives_the_same_text_as_the_file(tmp_path, monkeypatch):
    """For ``--csv -``: a text or a binary stream gets the file's bytes, in several chunks."""
    import io

    monkeypatch.setattr(export, "CSV_CHUNK_BYTES", 3 * 8 * 40)  # 3 rows a chunk: 4 chunks
    rec = fake_result(SimpleNamespace(n=3, seed=1, simulation=SimpleNamespace(dt=0.1))).record
    export.write_csv(rec, tmp_path / "f.csv")
    text, raw = io.StringIO(), io.BytesIO()
    export.write_csv_stream(rec, text)
    export.write_csv_stream(rec, raw)
    assert text.getvalue().encode() == raw.getvalue() == (tmp_path / "f.csv").read_bytes()


def test_name_with_path_separators_stays_in_the_working_directory(work, capsys):
    text = (work / "good.yaml").read_text().replace("name: paper_circle_clean", "name: ../x")
    (work / "sub").mkdir()
    (work / "sub" / "s.yaml").write_text(text.replace("models/", "../models/"))
    os.chdir(work / "sub")
    assert cli.main(["run", "s.yaml", "-q"]) == 0
    assert names(work / "sub") == ["_x.rrd", "s.yaml"]
    assert not (work / "x.rrd").exists()


# --------------------------------------------------------------------------- failures


@pytest.mark.parametrize("failure", [
    OSError(errno.ENOSPC, "No space left on device"),
    RuntimeError("writer bug"),
    KeyboardInterrupt(),
    cli.Terminated(),
], ids=["disk_full", "writer_exception", "sigint", "sigterm"])
def test_csv_failure_after_recording_keeps_old_files(work, capsys, monkeypatch, failure):
    seen = []

    def failing_csv(record, path):
        rrd_temps = [p for p in work.glob(f"{output_safety.TEMP_PREFIX}*/old.rrd")]
        seen.append(rrd_temps)  # the new recording is complete in its temporary file
        assert rrd_temps and rrd_temps[0].stat().st_size > 100
        Path(path).write_bytes(b"half a csv")
        raise failure

    monkeypatch.setattr(export, "write_csv", failing_csv)
    if isinstance(failure, RuntimeError):
        with pytest.raises(RuntimeError):  # a bug is not hidden, but still cleaned up
            cli.main(RUN_OLD)
        rc = None
    else:
        rc = cli.main(RUN_OLD)
    err = capsys.readouterr().err
    assert seen
    assert_old_outputs_intact(work)
    assert names(work) == ["good.yaml", "models", "old.csv", "old.rrd"]
    if isinstance(failure, OSError):
        assert rc == 2 and err.count("\n") == 1 and "No space left" in err
        assert "old.csv" in err and "unchanged" in err
    elif isinstance(failure, cli.Terminated):
        assert rc == 143 and err == "marine-pbc: terminated\n"
    elif isinstance(failure, KeyboardInterrupt):
        assert rc == 130 and err == "marine-pbc: interrupted\n"


def test_recording_failure_keeps_old_files(work, capsys, monkeypatch):
    def failing_rrd(record, path, **kw):
        Path(path).write_bytes(b"partial")
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(recording, "write_recording", failing_rrd)
    assert cli.main(RUN_OLD) == 2
    assert "Input/output error" in capsys.readouterr().err
    assert_old_outputs_intact(work)


def test_second_rename_failing_restores_the_first(tmp_path, monkeypatch):
    a, b = tmp_path / "a.rrd", tmp_path / "sub" / "b.csv"
    b.parent.mkdir()
    a.write_bytes(b"old a")
    b.write_bytes(b"old b")
    pending = PendingOutputs()
    pending.temp_path(a).write_bytes(b"new a")
    pending.temp_path(b, "out.csv").write_bytes(b"new b")
    real_replace = os.replace

    def replace(src, dst):
        if Path(dst) == b:
            raise OSError(errno.EXDEV, "Invalid cross-device link")
        real_replace(src, dst)

    monkeypatch.setattr(output_safety.os, "replace", replace)
    with pytest.raises(OSError):
        pending.commit()
    assert a.read_bytes() == b"old a" and b.read_bytes() == b"old b"
    assert names(tmp_path) == ["a.rrd", "sub"] and names(tmp_path / "sub") == ["b.csv"]


def test_second_rename_failing_without_hard_links(tmp_path, monkeypatch):
    """Where hard links are not supported the old file is moved aside, then moved back."""
    a, b = tmp_path / "a.rrd", tmp_path / "b.csv"
    a.write_bytes(b"old a")
    pending = PendingOutputs()
    pending.temp_path(a).write_bytes(b"new a")
    pending.temp_path(b).write_bytes(b"new b")
    real_replace = os.replace

    def no_link(*a, **k):
        raise OSError(errno.EPERM, "Operation not permitted")

    def replace(src, dst):
        if Path(dst) == b:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_replace(src, dst)

    monkeypatch.setattr(output_safety.os, "link", no_link)
    monkeypatch.setattr(output_safety.os, "replace", replace)
    with pytest.raises(OSError):
        pending.commit()
    assert a.read_bytes() == b"old a" and names(tmp_path) == ["a.rrd"]


def test_signal_during_commit_is_held_until_both_are_renamed(tmp_path, monkeypatch):
    a, b = tmp_path / "a.rrd", tmp_path / "b.csv"
    pending = PendingOutputs()
    pending.temp_path(a).write_bytes(b"new a")
    pending.temp_path(b).write_bytes(b"new b")
    real_replace = os.replace
    calls = []

    def replace(src, dst):
        real_replace(src, dst)
        calls.append(dst)
        if len(calls) == 1:
            os.kill(os.getpid(), signal.SIGINT)  # blocked: delivered after the pair

    monkeypatch.setattr(output_safety.os, "replace", replace)
    with pytest.raises(KeyboardInterrupt):
        pending.commit()
    assert a.read_bytes() == b"new a" and b.read_bytes() == b"new b"
    assert names(tmp_path) == ["a.rrd", "b.csv"]


def test_output_created_during_the_run_is_not_replaced(work, capsys, monkeypatch):
    def run_and_race(scenario, progress=None, **_kw):
        (work / "new.rrd").write_bytes(b"someone else's")
        return fake_result(scenario)

    monkeypatch.setattr(sys.modules["marine_pbc.runner"], "run_scenario", run_and_race)
    assert cli.main(["run", "good.yaml", "--out", "new.rrd", "-q"]) == 2
    assert "created while the run was going" in capsys.readouterr().err
    assert (work / "new.rrd").read_bytes() == b"someone else's"
    assert names(work) == ["good.yaml", "models", "new.rrd", "old.csv", "old.rrd"]


def test_numpy_warnings_are_not_printed(work, capsys, monkeypatch):
    def noisy(scenario, progress=None, **_kw):
        np.float64(1e308) * 10  # overflow RuntimeWarning
        np.log(np.zeros(1))  # divide-by-zero RuntimeWarning
        return fake_result(scenario)

    monkeypatch.setattr(sys.modules["marine_pbc.runner"], "run_scenario", noisy)
    assert cli.main(["run", "good.yaml", "--no-rrd"]) == 0
    assert capsys.readouterr().err == ""


def test_long_csv_name_works(work):
    """A 255-byte output name: the temporary name is short whatever the output's length."""
    name = "c" * 251 + ".csv"
    assert cli.main(["run", "good.yaml", "--no-rrd", "--csv", name, "-q"]) == 0
    assert csv_header(work / name).startswith(b"t,")
    assert not [n for n in names(work) if n.startswith(output_safety.TEMP_PREFIX)]


def test_long_rrd_name_works(work):
    """255 bytes: the recording is written under a shortened name in its temporary
    directory (whatever the writer's own temporary names), then renamed to the full one."""
    name = "r" * 251 + ".rrd"
    assert cli.main(["run", "good.yaml", "--out", name, "-q"]) == 0
    assert recording.read_recording(work / name).t.shape == (11,)
    assert names(work) == sorted(["good.yaml", "models", "old.csv", "old.rrd", name])


def test_pending_outputs_refuse_an_unwritable_directory(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root can write anywhere")
    (tmp_path / "ro").mkdir(mode=0o500)
    with pytest.raises(OutputError):
        PendingOutputs().temp_path(tmp_path / "ro" / "x.rrd")


# --------------------------------------------------------------------------- signals


def child(moment: str, *argv: str, cwd: Path, sig: int) -> subprocess.CompletedProcess:
    """Run cli_child.py paused at ``moment``, send ``sig`` once it says READY."""
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, str(HERE / "cli_child.py"), moment, *argv],
                            cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        first = proc.stdout.readline()
        assert first == "READY\n", first + proc.stderr.read()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=CHILD_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.parametrize("sig,code,word", [(signal.SIGINT, 130, "interrupted"),
                                           (signal.SIGTERM, 143, "terminated")],
                         ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("moment", ["import", "run", "rrd", "csv"])
def test_signal_at_any_moment_keeps_old_files(work, moment, sig, code, word):
    r = child(moment, *RUN_OLD, cwd=work, sig=sig)
    assert r.returncode == code, r.stderr
    assert r.stderr == f"marine-pbc: {word}\n"
    assert_old_outputs_intact(work)
    assert names(work) == ["good.yaml", "models", "old.csv", "old.rrd"]


def test_recording_temp_name_is_short_and_valid_utf8():
    from marine_pbc.io.outputs import WRITER_TEMP_OVERHEAD, recording_temp_name

    assert recording_temp_name(Path("paper_circle.rrd")) == "paper_circle.rrd"
    short = recording_temp_name(Path("é" * 120 + ".rrd"))  # 244 bytes
    assert len(short.encode()) <= 255 - WRITER_TEMP_OVERHEAD
    assert short.endswith(".rrd") and set(short[:-4]) == {"é"}


@pytest.mark.parametrize("interrupt,code", [(KeyboardInterrupt(), 130),
                                            (cli.Terminated(), 143)], ids=["SIGINT", "SIGTERM"])
def test_signal_inside_an_extension_import_is_an_interrupt(work, capsys, monkeypatch,
                                                           interrupt, code):
    """A signal while a C extension initialises surfaces as ImportError caused by it."""
    def failing_import(scenario, progress=None, **_kw):
        try:
            raise interrupt
        except KeyboardInterrupt as e:
            raise ImportError("initialization failed") from e

    monkeypatch.setattr(sys.modules["marine_pbc.runner"], "run_scenario", failing_import)
    assert cli.main(RUN_OLD) == code
    assert capsys.readouterr().err.count("\n") == 1
    assert_old_outputs_intact(work)


def test_other_errors_are_not_taken_for_interrupts(work, monkeypatch):
    def bug(scenario, progress=None, **_kw):
        raise ImportError("a real missing module")

    monkeypatch.setattr(sys.modules["marine_pbc.runner"], "run_scenario", bug)
    with pytest.raises(ImportError, match="real missing"):
        cli.main(RUN_OLD)
