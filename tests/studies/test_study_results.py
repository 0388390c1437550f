"""The results file: refusing to replace it, resume (Parquet and journal), Ctrl-C, runs-dir,
and ``marine-pbc report`` (table and figure)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pyarrow.parquet as pq
import pytest

from marine_pbc.cli.main import main
from marine_pbc.studies import load_study
from marine_pbc.studies.results import (
    journal_path,
    read_results,
    study_description,
    to_table,
    write_table,
)

STUDY = """
name: kd
base: paper_circle
seed: 5
grid:
  simulation.duration: [3]
  controller.gains.K_d: [[0.1, 0.5, 0.1], [0.3, 0.5, 0.1], [0.6, 0.5, 0.1]]
  controller.gains.K_I: [[0.5, 0.5, 0.5], [1.0, 1.0, 1.0]]
"""
N_RUNS = 6

KEPT = -1.0
"""wall_time_s given to the rows kept from a partial file: a re-run would overwrite it."""


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    d = tmp_path_factory.mktemp("full")
    study = d / "study.yaml"
    study.write_text(STUDY)
    out = d / "full.parquet"
    assert main(["sweep", str(study), "--out", str(out), "--workers", "2"]) == 0
    return study, out, read_results(out)[0]


def metrics_equal(a, b):
    volatile = {"wall_time_s", "cpu_time_s"}
    keys = set(a) - volatile
    return keys == set(b) - volatile and all(a[k] == b[k] for k in keys)


def test_file_contents(full):
    study, out, rows = full
    table = pq.read_table(out)
    names = table.schema.names
    assert names[:5] == ["run", "seed", "simulation.duration", "controller.gains.K_d",
                         "controller.gains.K_I"]
    assert names[5:7] == ["status", "message"]
    assert names[-4:] == ["wall_time_s", "cpu_time_s", "simulator", "version"]
    import pyarrow as pa

    kd_type = table.schema.field("controller.gains.K_d").type
    assert pa.types.is_list(kd_type) and kd_type.value_type == pa.float64()
    assert {"all/rms_position", "0-3s/max_heading", "20-3s/samples"} & set(names) \
        == {"all/rms_position"}  # a 3 s run has one window
    assert table.num_rows == N_RUNS and not journal_path(out).exists()
    md = table.schema.metadata
    assert md[b"marine_pbc.study_hash"].decode() == load_study(study).hash


def test_existing_file_refused(full, tmp_path, capsys):
    study, out, _ = full
    before = out.read_bytes()
    assert main(["sweep", str(study), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--resume" in err and "--force" in err
    assert out.read_bytes() == before


def test_resume_runs_only_the_missing(full, tmp_path, capsys):
    study, _, rows = full
    part = tmp_path / "part.parquet"
    kept = [{**r, "wall_time_s": KEPT} for r in rows if r["run"] in (0, 3, 4)]
    s = load_study(study)
    write_table(to_table(kept, study_description(s), s.hash), part)
    assert main(["sweep", str(study), "--out", str(part), "--resume", "--workers", "2"]) == 0
    assert "resuming: 3 of 6 runs already" in capsys.readouterr().err
    got = read_results(part)[0]
    assert [r["run"] for r in got] == list(range(N_RUNS))
    for r, ref in zip(got, rows, strict=True):
        assert (r["wall_time_s"] == KEPT) == (r["run"] in (0, 3, 4))
        assert metrics_equal(r, ref)


def test_resume_from_journal_of_a_killed_study(full, tmp_path):
    """Killed before any Parquet rewrite: the journal alone (its last line cut) is enough."""
    study, _, rows = full
    out = tmp_path / "killed.parquet"
    s = load_study(study)
    with open(journal_path(out), "w") as f:
        f.write(json.dumps({"marine_pbc_journal": 1, "study_hash": s.hash,
                            "study": study_description(s)}) + "\n")
        f.write(json.dumps({**rows[1], "wall_time_s": KEPT}) + "\n")
        f.write(json.dumps(rows[2])[:40])  # the line being written when killed
    rows_j, meta_j, hash_j = read_results(out)  # what `report` sees of a killed study
    assert [r["run"] for r in rows_j] == [1] and hash_j == s.hash
    assert meta_j["grid_keys"] == list(s.grid)
    assert main(["sweep", str(study), "--out", str(out), "--workers", "2"]) == 2  # exists
    assert main(["sweep", str(study), "--out", str(out), "--resume", "--workers", "2"]) == 0
    got = read_results(out)[0]
    assert [r["run"] for r in got] == list(range(N_RUNS)) and not journal_path(out).exists()
    assert [r["wall_time_s"] == KEPT for r in got] == [False, True, False, False, False, False]
    assert all(metrics_equal(a, b) for a, b in zip(got, rows, strict=True))


def test_resume_of_another_study_refused(full, tmp_path, capsys):
    study, out, _ = full
    other = tmp_path / "other.yaml"
    other.write_text(STUDY.replace("seed: 5", "seed: 6"))
    before = out.read_bytes()
    assert main(["sweep", str(other), "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "another study" in err and err.count("\n") == 1
    assert out.read_bytes() == before


def test_force_replaces(full, tmp_path):
    study, _, rows = full
    out = tmp_path / "f.parquet"
    out.write_bytes(b"not a parquet file")
    assert main(["sweep", str(study), "--out", str(out), "--force", "--workers", "2",
                 "--runs-dir", str(tmp_path / "runs")]) == 0
    got = read_results(out)[0]
    assert all(metrics_equal(a, b) for a, b in zip(got, rows, strict=True))
    files = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert files == sorted(f"run-{i:06d}.{e}" for i in range(N_RUNS) for e in ("rrd", "csv"))
    from marine_pbc.io.recording import record_from_recording

    rec = record_from_recording(tmp_path / "runs" / "run-000004.rrd")
    assert rec.meta["study_run"] == 4 and rec.meta["seed"] == got[4]["seed"]


@pytest.mark.parametrize("engine", ["local", "dask"])
def test_ctrl_c_keeps_finished_rows_and_says_how_to_resume(tmp_path, engine):
    if engine == "dask":
        pytest.importorskip("dask.distributed")
    study = tmp_path / "long.yaml"
    study.write_text(STUDY.replace("[3]", "[60]") + "random: {n: 4}\n")
    out = tmp_path / "long.parquet"
    argv = [sys.executable, "-m", "marine_pbc", "sweep", str(study), "--out", str(out),
            "--workers", "2", "--engine", engine]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # wait for a few finished rows in the journal
        jp = journal_path(out)
        if jp.exists() and len(jp.read_text().splitlines()) >= 3:
            break
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole process group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "resume with: marine-pbc sweep" in err and "--resume" in err and "Traceback" not in err
    rows = read_results(out)[0]
    assert 2 <= len(rows) < 24 and all(r["status"] == "ok" for r in rows)
    assert not journal_path(out).exists()


def test_report_table_and_plot(full, tmp_path, capsys):
    _, out, _ = full
    assert main(["report", str(out)]) == 0
    text = capsys.readouterr().out
    assert "study kd: 6 runs: 6 ok, 0 diverged, 0 error" in text
    assert "[0.6, 0.5, 0.1]" in text and "RMS pos [m]" in text
    assert "saturated_time/any: 0 in every ok run" in text  # ideal thrusters
    assert len(text.strip().splitlines()) == 1 + 1 + N_RUNS + 1
    pytest.importorskip("matplotlib")
    png = tmp_path / "fig.png"
    assert main(["report", str(out), "--plot", str(png), "--x", "controller.gains.K_d",
                 "--metric", "all/max_heading"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["report", str(out), "--x", "nope"]) == 2
    assert main(["report", str(out), "--metric", "nope"]) == 2
    assert main(["report", str(tmp_path / "missing.parquet")]) == 2


def test_report_random_study(tmp_path, capsys):
    study = tmp_path / "mc.yaml"
    study.write_text("name: mc\nbase: paper_circle\nseed: 2\n"
                     "random:\n  n: 6\n  initial.velocity: {normal: {mean: [0, 0, 0], "
                     "std: [0.2, 0.2, 0.1]}}\n")
    out = tmp_path / "mc.parquet"
    assert main(["sweep", str(study), "--out", str(out), "--workers", "2"]) == 0
    capsys.readouterr()
    assert main(["report", str(out)]) == 0
    text = capsys.readouterr().out
    assert "p5" in text and "p95" in text
    assert "worst runs by all/rms_position [m]:" in text
    rows = read_results(out)[0]
    worst = max(rows, key=lambda r: r["all/rms_position"])
    assert f"  run {worst['run']}: " in text
    pytest.importorskip("matplotlib")
    png = tmp_path / "mc.png"
    assert main(["report", str(out), "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


class _Tty:
    def __init__(self, tty):
        self.text, self.tty = "", tty

    def isatty(self):
        return self.tty

    def write(self, s):
        self.text += s

    def flush(self):
        pass


@pytest.mark.parametrize("tty", [True, False])
def test_progress_bar_on_a_tty_one_line_otherwise(tty):
    from marine_pbc.cli.sweep import StudyProgress

    stream = _Tty(tty)
    p = StudyProgress(total=4, already=1, stream=stream)
    for status in ("ok", "diverged", "ok"):
        p({"status": status})
    p.close()
    lines = stream.text.strip("\n").split("\n")
    assert lines[-1].startswith("3 runs in ") and "(4/4 done, 1 failed)" in lines[-1]
    if tty:
        assert "\r[" in stream.text and "4/4 runs, 1 failed" in stream.text and "ETA" in lines[0]
        assert len(lines) == 2
    else:
        assert len(lines) == 1 and "\r" not in stream.text
