"""``sweep`` and ``report`` never destroy or corrupt a file (README, "Studies: sweeps and
Monte Carlo"): inputs of every run are never outputs, one sweep per results file, the
journal is never written through a link, run files are checked, ``--resume`` notices
edited model files, oversized studies, signals, bad scheduler addresses and foreign
results files are one line and exit 2 (or the documented exit code).

Every test here failed on the code before these guarantees (the docstrings say how).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from helpers.paths import REPO

from marine_pbc.cli.main import main
from marine_pbc.errors import StudyError
from marine_pbc.studies import load_study
from marine_pbc.studies.results import ResultsLock, journal_path, lock_path, read_results

SUBPROCESS_TIMEOUT_S = 120
"""Longest wait for a sweep subprocess (a few short runs; generous for 2 busy cores)."""

WORKERS_GONE_S = 10.0
"""A local worker notices its parent's death within 1 s (PARENT_POLL_S) or at once
(PR_SET_PDEATHSIG); 10 s leaves room for a loaded machine. Before the fix the workers
stayed blocked on their pipe for ever."""

REFUSAL_S = 20.0
"""A refused study or scheduler is one line within this wall time (import + the 5 s
connect timeout + a loaded machine); before the fix a 10^10-run grid grew memory until
the OOM killer and a non-Dask port gave 'out of memory'."""


def study_text(base: str = "base.yaml", n_kd: int = 2, extra: str = "") -> str:
    kd = ["[0.1, 0.5, 0.1]", "[0.3, 0.5, 0.1]", "[0.6, 0.5, 0.1]"][:n_kd]
    return (f"name: safe\nbase: {base}\nseed: 3\ngrid:\n  simulation.duration: [1]\n"
            f"  controller.gains.K_d: [{', '.join(kd)}]\n{extra}")


@pytest.fixture
def project(tmp_path):
    """A study in tmp_path whose base scenario uses a copy of the bundled model (and the
    two files it includes) and a design model, so that every input is the test's own."""
    models = tmp_path / "models"
    models.mkdir()
    for name in ("open_frame_uuv.xml", "open_frame_uuv_hydrodynamics.xml",
                 "open_frame_uuv_hull.xml"):
        shutil.copy(REPO / "models" / name, models / name)
    shutil.copy(REPO / "models" / "open_frame_uuv.xml", models / "design.xml")
    base = (REPO / "scenarios" / "paper_circle.yaml").read_text()
    base = base.replace("../models/open_frame_uuv.xml", "models/open_frame_uuv.xml")
    assert "models/open_frame_uuv.xml" in base
    (tmp_path / "base.yaml").write_text(base)
    (tmp_path / "study.yaml").write_text(study_text())
    return tmp_path


def one_error_line(capsys, *fragments: str) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("marine-pbc: error: "), err
    assert "Traceback" not in err
    for f in fragments:
        assert f in err, (f, err)
    return err


def snapshot(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


# ---------------------------------------------------------------------------
# A.1: no input of any run is an output
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("target", [
    "models/open_frame_uuv.xml", "models/open_frame_uuv_hydrodynamics.xml",
    "models/open_frame_uuv_hull.xml", "models/design.xml", "base.yaml", "study.yaml",
    "hardlink.xml", "symlink.xml"])
def test_out_is_never_an_input_of_a_run(project, capsys, target):
    """Before: only the study and base YAML were protected (by resolved path), so
    ``--out models/open_frame_uuv.xml --force`` replaced the model with Parquet."""
    os.link(project / "models/open_frame_uuv.xml", project / "hardlink.xml")
    os.symlink(project / "models/open_frame_uuv_hull.xml", project / "symlink.xml")
    (project / "study.yaml").write_text(study_text(extra="  controller.model.file: "
                                                   "[models/design.xml]\n"))
    before = snapshot(project)
    assert main(["sweep", str(project / "study.yaml"), "--out", str(project / target),
                 "--force", "--workers", "1"]) == 2
    one_error_line(capsys, "input")
    assert snapshot(project) == before
    assert os.path.islink(project / "symlink.xml")


def test_journal_and_run_files_are_never_inputs(project, capsys):
    """The journal beside --out and the files in --runs-dir are outputs too: a hard link
    to a model there is refused (before: the journal was appended to, the CSV replaced)."""
    study = str(project / "study.yaml")
    os.link(project / "models/open_frame_uuv.xml", project / ".r.parquet.journal")
    before = snapshot(project)
    assert main(["sweep", study, "--out", str(project / "r.parquet"), "--force"]) == 2
    one_error_line(capsys, "journal", "input")
    assert snapshot(project) == before
    (project / ".r.parquet.journal").unlink()
    runs = project / "runs"
    runs.mkdir()
    os.link(project / "models/open_frame_uuv_hull.xml", runs / "run-000001.csv")
    before = snapshot(project)
    assert main(["sweep", study, "--out", str(project / "r.parquet"), "--force",
                 "--runs-dir", str(runs)]) == 2
    one_error_line(capsys, "run-000001.csv", "input")
    assert snapshot(project) == before


def test_out_through_a_symlink_writes_the_target_and_keeps_the_link(project):
    target = project / "real.parquet"
    target.write_bytes(b"old")
    (project / "link.parquet").symlink_to(target)
    assert main(["sweep", str(project / "study.yaml"), "--out", str(project / "link.parquet"),
                 "--force", "--workers", "1"]) == 0
    assert os.path.islink(project / "link.parquet")
    assert len(read_results(target)[0]) == 2


# ---------------------------------------------------------------------------
# A.2: report --plot
# ---------------------------------------------------------------------------

@pytest.fixture
def results(project):
    out = project / "r.parquet"
    assert main(["sweep", str(project / "study.yaml"), "--out", str(out), "--workers",
                 "1"]) == 0
    return out


def test_report_plot_refuses_existing_inputs_and_bad_formats(results, capsys):
    """Before: an existing --plot file was silently overwritten, ``--plot R.parquet`` would
    replace the results, an unknown extension or a missing directory was a traceback."""
    pytest.importorskip("matplotlib")
    d = results.parent
    existing = d / "fig.png"
    existing.write_bytes(b"precious")
    capsys.readouterr()
    assert main(["report", str(results), "--plot", str(existing)]) == 2
    one_error_line(capsys, "--force")
    assert existing.read_bytes() == b"precious"
    before = results.read_bytes()
    for bad, fragment in ((results, "input"), (d / "fig.xyz", ".png"), (d / "fig", ".png"),
                          (d / "missing" / "fig.png", "does not exist")):
        assert main(["report", str(results), "--plot", str(bad), "--force"]) == 2
        one_error_line(capsys, "--plot", fragment)
    assert results.read_bytes() == before
    assert not (d / "fig.xyz").exists() and not (d / "fig").exists()
    assert main(["report", str(results), "--plot", str(existing), "--force"]) == 0
    assert existing.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in d.iterdir() if p.name.startswith(".mpbc-")]  # no temporary left


def test_report_plot_into_an_unwritable_directory_is_one_line(results, capsys, tmp_path):
    pytest.importorskip("matplotlib")
    capsys.readouterr()
    target = "/proc/fig.png" if os.geteuid() == 0 else str(tmp_path / "ro" / "fig.png")
    if os.geteuid() != 0:
        (tmp_path / "ro").mkdir(mode=0o555)
    assert main(["report", str(results), "--plot", target]) == 2
    one_error_line(capsys, "--plot")


# ---------------------------------------------------------------------------
# A.4: one sweep per results file
# ---------------------------------------------------------------------------

HOLD_LOCK = """
import sys, time
from pathlib import Path
from marine_pbc.studies.results import ResultsLock
ResultsLock(Path(sys.argv[1])).acquire()
print("READY", flush=True)
time.sleep(60)
"""


def test_a_second_sweep_on_the_same_out_is_refused_naming_the_holder(results, capsys):
    """Before: a second sweep (with --resume) rewrote the first's complete result with its
    own rows and removed its journal."""
    holder = subprocess.Popen([sys.executable, "-c", HOLD_LOCK, str(results)],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "READY"
        before = results.read_bytes()
        capsys.readouterr()
        for mode in ("--resume", "--force"):
            assert main(["sweep", str(results.parent / "study.yaml"), "--out", str(results),
                         mode, "--workers", "1"]) == 2
            one_error_line(capsys, f"pid {holder.pid}", "another sweep")
        assert results.read_bytes() == before
    finally:
        holder.kill()
        holder.wait()
    # the holder died: its lock file stays but does not block, and goes with the next sweep
    assert lock_path(results).exists()
    assert main(["sweep", str(results.parent / "study.yaml"), "--out", str(results),
                 "--resume", "--workers", "1"]) == 0
    assert not lock_path(results).exists()


def test_lock_is_exclusive_within_one_process_too(tmp_path):
    out = tmp_path / "r.parquet"
    with ResultsLock(out):
        with pytest.raises(StudyError, match=f"pid {os.getpid()}"):
            ResultsLock(out).acquire()
    assert not lock_path(out).exists()
    ResultsLock(out).acquire().release()


# ---------------------------------------------------------------------------
# A.5: the journal is never written through a link
# ---------------------------------------------------------------------------

def test_journal_symlink_is_never_followed(project, capsys):
    """Before: ``.NAME.journal`` as a symlink was opened in append mode and every row was
    appended to its target."""
    victim = project / "victim.txt"
    victim.write_text("keep me\n")
    out = project / "r.parquet"
    journal_path(out).symlink_to(victim)
    assert main(["sweep", str(project / "study.yaml"), "--out", str(out), "--resume"]) == 2
    one_error_line(capsys, "symbolic link")
    assert main(["sweep", str(project / "study.yaml"), "--out", str(out), "--force",
                 "--workers", "1"]) == 0
    assert victim.read_text() == "keep me\n"
    assert len(read_results(out)[0]) == 2 and not os.path.lexists(journal_path(out))


# ---------------------------------------------------------------------------
# A.6: every file of --runs-dir
# ---------------------------------------------------------------------------

def test_runs_dir_checks_csv_files_too(project, capsys):
    """Before: only ``run-*.rrd`` was looked for, so an existing ``run-000000.csv`` was
    replaced without --force."""
    runs = project / "runs"
    runs.mkdir()
    (runs / "run-000000.csv").write_text("precious")
    study = str(project / "study.yaml")
    out = str(project / "r.parquet")
    assert main(["sweep", study, "--out", out, "--runs-dir", str(runs)]) == 2
    one_error_line(capsys, "run-000000.csv", "--force")
    assert (runs / "run-000000.csv").read_text() == "precious"
    assert not Path(out).exists()
    (runs / "run-000000.csv").unlink()
    (runs / "run-000000.rrd").symlink_to(project / "base.yaml")
    assert main(["sweep", study, "--out", out, "--runs-dir", str(runs), "--force"]) == 2
    one_error_line(capsys, "symbolic link")
    (runs / "run-000000.rrd").unlink()
    assert main(["sweep", study, "--out", out, "--runs-dir", str(runs), "--workers",
                 "1"]) == 0
    assert sorted(p.name for p in runs.iterdir()) == [
        "run-000000.csv", "run-000000.rrd", "run-000001.csv", "run-000001.rrd"]


def test_out_is_not_a_file_of_the_runs_dir(project, capsys):
    runs = project / "runs"
    runs.mkdir()
    assert main(["sweep", str(project / "study.yaml"), "--out", str(runs / "run-000001.csv"),
                 "--runs-dir", str(runs)]) == 2
    one_error_line(capsys, "--runs-dir")
    assert list(runs.iterdir()) == []


def test_resume_keeps_the_files_of_done_runs_and_refuses_strangers(project, capsys):
    runs = project / "runs"
    study = str(project / "study.yaml")
    out = project / "r.parquet"
    assert main(["sweep", study, "--out", str(out), "--runs-dir", str(runs),
                 "--workers", "1"]) == 0
    rows = read_results(out)[0]
    from marine_pbc.studies.results import study_description, to_table, write_table

    s = load_study(study)
    write_table(to_table(rows[:1], study_description(s), s.hash), out)  # run 1 "not done"
    kept = (runs / "run-000000.rrd").read_bytes()
    capsys.readouterr()
    assert main(["sweep", study, "--out", str(out), "--runs-dir", str(runs), "--resume"]) == 2
    one_error_line(capsys, "run-000001", "--resume")  # a file of a run still to run
    for p in runs.glob("run-000001.*"):
        p.unlink()
    assert main(["sweep", study, "--out", str(out), "--runs-dir", str(runs), "--resume",
                 "--workers", "1"]) == 0
    assert (runs / "run-000000.rrd").read_bytes() == kept
    assert (runs / "run-000001.rrd").exists() and len(read_results(out)[0]) == 2


def test_run_files_that_cannot_be_written_keep_the_metrics(project, monkeypatch):
    """A full disk under --runs-dir: before, the run's row became an error and its metrics
    were lost; now the row is ok with the reason in files_error and no temporary left."""
    import errno

    from marine_pbc.io import csvfile as export
    from marine_pbc.studies.worker import PENDING_KEY, Task, execute

    study = load_study(project / "study.yaml")
    run = study.runs()[0]
    runs = project / "runs"
    runs.mkdir()

    def full_disk(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(export, "write_csv", full_disk)
    row = execute(Task(run.index, run.seed, run.values, run.data, str(study.base_path),
                       str(runs)))
    assert row["status"] == "ok" and row["all/rms_position"] > 0
    assert "No space left on device" in row["files_error"] and PENDING_KEY not in row
    assert list(runs.iterdir()) == []
    from marine_pbc.studies.summary import summary_text

    text = summary_text([row], {"name": "x", "grid_keys": [], "random_keys": []})
    assert "1 runs kept their metrics but not their run files" in text


# ---------------------------------------------------------------------------
# A.7: the hash covers the model files
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("edited", ["models/open_frame_uuv_hydrodynamics.xml",
                                    "models/open_frame_uuv.xml"])
def test_resume_after_a_model_edit_is_refused(results, capsys, edited):
    """Before: the hash covered the study and base YAML only, so --resume after editing an
    included model file mixed old-model and new-model runs in one result."""
    study = results.parent / "study.yaml"
    before_hash = load_study(study).hash
    f = results.parent / edited
    f.write_text(f.read_text() + "\n<!-- edited -->\n")
    assert load_study(study).hash != before_hash
    base = results.parent / "base.yaml"
    base.write_text(base.read_text() + "\n# a comment changes no run\n")
    (results.parent / "study.yaml").write_text(study_text() + "# nor here\n")
    assert load_study(study).hash == load_study(study).hash  # stable
    before = results.read_bytes()
    capsys.readouterr()
    assert main(["sweep", str(study), "--out", str(results), "--resume"]) == 2
    one_error_line(capsys, "another study", "model file")
    assert results.read_bytes() == before


# ---------------------------------------------------------------------------
# Also: size bound, signals, names, journals, scheduler, foreign files
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("extra", [
    "".join(f"  initial.yaw_{k}: [{', '.join(str(i) for i in range(10))}]\n"
            for k in range(10)),                       # 10^10 grid points
    "random: {n: 1000001}\n",
    "  simulation.dt: [" + ", ".join(["0.01"] * 1000) + "]\nrandom: {n: 1001}\n"])
def test_more_than_max_runs_is_refused_before_anything_is_allocated(project, extra):
    """Before: the grid was expanded (itertools.product into a list) before any check:
    10^10 runs grew memory at 50 MB/s until the OOM killer."""
    from marine_pbc.studies.spec import MAX_RUNS

    p = project / "big.yaml"
    p.write_text(study_text(extra=extra))
    t0 = time.monotonic()
    with pytest.raises(StudyError, match=f"at most {MAX_RUNS:,} runs"):
        load_study(p)
    assert time.monotonic() - t0 < REFUSAL_S


def test_study_name_never_leads_outside_the_working_directory(project, monkeypatch):
    """Before: the default output was f"{name}.parquet", so ``name: ../../x`` wrote two
    directories up."""
    work = project / "a" / "b"
    work.mkdir(parents=True)
    (project / "study.yaml").write_text(study_text().replace("name: safe", "name: ../../x"))
    monkeypatch.chdir(work)
    assert main(["sweep", str(project / "study.yaml"), "--workers", "1"]) == 0
    assert not (project / "x.parquet").exists()
    assert [p.name for p in work.iterdir()] == ["_.._x.parquet"]


@pytest.mark.parametrize("content", ["", '{"marine_pbc_jour'])
def test_an_empty_or_cut_journal_does_not_lock_the_user_out(project, capsys, content):
    """A full disk can leave a 0-byte or cut journal and no results file; before,
    ``--resume`` then failed with 'no such file' and there was no way on but deleting a
    hidden file."""
    out = project / "r.parquet"
    journal_path(out).write_text(content)
    capsys.readouterr()
    assert main(["report", str(out)]) == 2
    one_error_line(capsys, "journal")
    assert main(["sweep", str(project / "study.yaml"), "--out", str(out)]) == 2
    one_error_line(capsys, "--resume")
    assert main(["sweep", str(project / "study.yaml"), "--out", str(out), "--resume",
                 "--workers", "1"]) == 0
    assert len(read_results(out)[0]) == 2 and not journal_path(out).exists()


@pytest.mark.parametrize("bad_line", ["5", '"text"', "[1, 2]", '{"run": "zero"}', "null"])
def test_journal_lines_that_are_not_rows_are_one_line(project, capsys, bad_line):
    """Before: a line such as ``5`` raised TypeError (a traceback) in ``report``."""
    s = load_study(project / "study.yaml")
    out = project / "r.parquet"
    from marine_pbc.studies.results import study_description

    journal_path(out).write_text(json.dumps({"marine_pbc_journal": 1, "study_hash": s.hash,
                                             "study": study_description(s)}) + "\n"
                                 + bad_line + "\n")
    capsys.readouterr()
    assert main(["report", str(out)]) == 2
    one_error_line(capsys, "journal", "row")
    assert main(["sweep", str(project / "study.yaml"), "--out", str(out), "--resume"]) == 2
    one_error_line(capsys, "row")


@pytest.mark.parametrize("metadata", [
    {b"marine_pbc.study_hash": b"abc"},                                   # no description
    {b"marine_pbc.study_hash": b"abc", b"marine_pbc.studies": b"not json"},
    {b"marine_pbc.study_hash": b"abc", b"marine_pbc.studies": b"[1]"},
    {b"marine_pbc.study_hash": b"\xff", b"marine_pbc.studies": b"{}"}])
def test_parquet_with_foreign_metadata_is_one_line(project, capsys, metadata):
    """Before: a KeyError / JSONDecodeError / AttributeError traceback."""
    out = project / "r.parquet"
    table = pa.table({"run": [0], "status": ["ok"]}).replace_schema_metadata(metadata)
    pq.write_table(table, out)
    before = out.read_bytes()
    assert main(["report", str(out)]) == 2
    one_error_line(capsys, "study results file")
    assert main(["sweep", str(project / "study.yaml"), "--out", str(out), "--resume"]) == 2
    one_error_line(capsys, "study results file")
    assert out.read_bytes() == before


def test_out_in_an_unwritable_directory_is_one_line(project, capsys, tmp_path):
    """Before: PermissionError traceback from opening the journal."""
    target = "/proc/r.parquet" if os.geteuid() == 0 else str(tmp_path / "ro" / "r.parquet")
    if os.geteuid() != 0:
        (tmp_path / "ro").mkdir(mode=0o555)
    assert main(["sweep", str(project / "study.yaml"), "--out", target]) == 2
    one_error_line(capsys, "--out")


class _NotDask:
    """A TCP server that answers every connection with HTTP bytes (not Dask frames)."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen()
        self.port = self.sock.getsockname()[1]
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            try:
                conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Length: 0\r\n\r\n" * 64)
            except OSError:
                pass


@pytest.mark.parametrize("address", ["", "  ", "not an address", "tcp://host", "http://x:1",
                                     "tcp://127.0.0.1:99999", "NOT_DASK"])
def test_bad_scheduler_is_one_line_quickly(project, capsys, address):
    """Before: ``--scheduler ""`` ran locally, and a port that does not speak Dask ended in
    'out of memory' (exit 1)."""
    if address == "NOT_DASK":
        pytest.importorskip("dask.distributed")
        address = f"tcp://127.0.0.1:{_NotDask().port}"
    t0 = time.monotonic()
    assert main(["sweep", str(project / "study.yaml"), "--out", str(project / "r.parquet"),
                 "--scheduler", address]) == 2
    one_error_line(capsys, "--scheduler")
    assert time.monotonic() - t0 < REFUSAL_S
    assert not (project / "r.parquet").exists() and not journal_path(project / "r.parquet") \
        .exists()


def _children(pid: int) -> list[int]:
    out = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                stat = (p / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(p.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


def _start_long_sweep(project: Path, out: Path) -> subprocess.Popen:
    (project / "long.yaml").write_text(study_text(n_kd=3).replace("[1]", "[20]")
                                       + "random: {n: 10}\n")
    proc = subprocess.Popen([sys.executable, "-m", "marine_pbc", "sweep",
                             str(project / "long.yaml"), "--out", str(out), "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + SUBPROCESS_TIMEOUT_S
    while time.monotonic() < deadline:  # a few finished rows: the workers are busy
        jp = journal_path(out)
        if jp.exists() and len(jp.read_text().splitlines()) >= 3:
            return proc
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    proc.kill()
    pytest.fail("the sweep wrote no rows in time")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_exit_when_the_sweep_is_killed(project):
    """SIGKILL of the parent: before, each forked worker held its own copy of the parent's
    pipe end, so it never saw the pipe close and stayed blocked for ever."""
    out = project / "long.parquet"
    proc = _start_long_sweep(project, out)
    workers = _children(proc.pid)
    assert workers, "no worker processes found"
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=SUBPROCESS_TIMEOUT_S)
    deadline = time.monotonic() + WORKERS_GONE_S
    while time.monotonic() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.1)
    left = [w for w in workers if _alive(w)]
    for w in left:  # do not leave them behind if the test fails
        os.kill(w, signal.SIGKILL)
    assert not left
    rows = read_results(out)[0]  # the journal kept the finished rows
    assert rows and all(r["status"] == "ok" for r in rows)


def test_sigterm_exits_143_keeping_the_rows(project):
    """Before: SIGTERM (a subclass of KeyboardInterrupt here) gave 130 like Ctrl-C. (Ctrl-C,
    130: test_study_results.py::test_ctrl_c_keeps_finished_rows_and_says_how_to_resume.)"""
    out = project / "long.parquet"
    proc = _start_long_sweep(project, out)
    os.kill(proc.pid, signal.SIGTERM)  # the parent only, as `kill PID` or a batch system does
    _, err = proc.communicate(timeout=SUBPROCESS_TIMEOUT_S)
    assert proc.returncode == 143, err
    assert "terminated: " in err and "--resume" in err and "Traceback" not in err
    rows = read_results(out)[0]
    assert 2 <= len(rows) < 30 and not journal_path(out).exists()
    assert not lock_path(out).exists()


# ---------------------------------------------------------------------------
# C: bundled names, one meaning of "saturated"
# ---------------------------------------------------------------------------

def test_bundled_studies_by_name_and_suggestion(tmp_path, capsys, monkeypatch):
    from marine_pbc.io.catalog import bundled_studies, resolve_study

    monkeypatch.chdir(tmp_path)
    names = [p.stem for p in bundled_studies()]
    assert {"kd_grid", "model_error_monte_carlo", "bluerov2_current_grid"} <= set(names)
    s = load_study("kd_grid")
    assert s.name == "kd_grid" and s.path == Path(resolve_study("kd_grid"))
    assert main(["sweep", "kd_gird"]) == 2
    one_error_line(capsys, "did you mean 'kd_grid'")
    assert not list(tmp_path.iterdir())


def test_study_data_is_told_from_a_scenario_by_its_base_key():
    import yaml

    from marine_pbc.io.catalog import bundled_scenarios, bundled_studies
    from marine_pbc.studies.spec import is_study_data

    assert all(is_study_data(yaml.safe_load(p.read_text())) for p in bundled_studies())
    assert not any(is_study_data(yaml.safe_load(p.read_text())) for p in bundled_scenarios())


def test_saturated_time_is_the_time_any_thruster_is_saturated():
    """Before: ``saturated_time/total`` summed the per-thruster times (335 s in a 90 s run)
    where ``run`` and ``compare`` mean the time at least one thruster is saturated."""
    from types import SimpleNamespace

    from marine_pbc.analysis.metrics import saturated_any_time

    rec = SimpleNamespace(t=[0.0, 1.0, 2.0, 3.0], m=2,
                          saturated=[[1, 1], [1, 0], [0, 0], [1, 1]])
    assert saturated_any_time(rec) == 2.0  # samples 0 and 1 (the last has no step after it)
    assert saturated_any_time(SimpleNamespace(t=[0.0], m=2, saturated=[[1, 1]])) == 0.0


def test_hash_ignores_yaml_comments_but_not_values(project):
    study = project / "study.yaml"
    h = load_study(study).hash
    (project / "base.yaml").write_text((project / "base.yaml").read_text() + "# note\n")
    study.write_text(study_text() + "# note\n")
    assert load_study(study).hash == h
    study.write_text(study_text().replace("seed: 3", "seed: 4"))
    assert load_study(study).hash != h
