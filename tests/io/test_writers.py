"""Writers of .rrd and CSV files: byte determinism, chunked streaming, temp names,
quiet failures, CSV metadata."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from helpers.paths import REPO
from helpers.recordings import SCENARIO, assert_records_equal, geometry, synthetic_record

from marine_pbc.errors import RecordingError
from marine_pbc.io import csvfile as export
from marine_pbc.io import recording
from marine_pbc.io.csvfile import read_csv, read_csv_with_meta, write_csv
from marine_pbc.io.recording import record_from_recording, write_recording

ROOT = REPO

WRITE_ONE = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, sys.argv[2])
    from helpers.recordings import SCENARIO, geometry, synthetic_record
    from marine_pbc.io.recording import write_recording
    sum(i * i for i in range(int(sys.argv[3])))  # some CPU time first: shifts the clocks
    time.sleep(0.25)
    write_recording(synthetic_record(n=int(sys.argv[4]), m=4, rows=2500), sys.argv[1],
                    scenario_text=SCENARIO, vehicle=geometry())
""")


def _write_in_subprocess(path: Path, busy: int, n: int) -> None:
    proc = subprocess.run([sys.executable, "-c", WRITE_ONE, str(path), str(ROOT / "tests"),
                           str(busy), str(n)], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # rerun's own log lines stay off stderr


@pytest.mark.parametrize("n", [3, 6])
def test_identical_runs_give_identical_bytes(tmp_path, n, monkeypatch):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a, b = tmp_path / "a" / "run.rrd", tmp_path / "b" / "run.rrd"
    # Two processes (different TUID clocks, hash seeds, thread timing), one loaded.
    _write_in_subprocess(a, 0, n)
    _write_in_subprocess(b, 3_000_000, n)
    assert a.read_bytes() == b.read_bytes()
    # And in this process, with small chunks (many flushes), against itself.
    monkeypatch.setattr(recording.writer, "CHUNK_ROWS", 300)
    rec = synthetic_record(n=n, m=4, rows=2500)
    c1 = write_recording(rec, tmp_path / "a" / "c.rrd", scenario_text=SCENARIO,
                         vehicle=geometry())
    c2 = write_recording(rec, tmp_path / "b" / "c.rrd", scenario_text=SCENARIO,
                         vehicle=geometry())
    assert c1.read_bytes() == c2.read_bytes()
    # The bytes depend on the data: another record gives another file.
    other = synthetic_record(n=n, m=4, rows=2500, seed=1)
    c3 = write_recording(other, tmp_path / "c.rrd", scenario_text=SCENARIO, vehicle=geometry())
    assert c3.read_bytes() != c1.read_bytes()


@pytest.mark.parametrize("rows_per_chunk", [50, 600, 601, 10_000])
def test_chunked_recording_reads_back_exactly(tmp_path, monkeypatch, rows_per_chunk):
    monkeypatch.setattr(recording.writer, "CHUNK_ROWS", rows_per_chunk)
    rec = synthetic_record(n=6, m=4, rows=601)
    back = record_from_recording(write_recording(rec, tmp_path / "run.rrd",
                                                 scenario_text=SCENARIO, vehicle=geometry()))
    assert_records_equal(back, rec)


@pytest.mark.parametrize("chunk_bytes", [1, 8 * 27 * 7, 10**9])
def test_chunked_csv_is_the_same_text(tmp_path, monkeypatch, chunk_bytes):
    rec = synthetic_record(rows=500)
    whole = write_csv(rec, tmp_path / "whole.csv").read_bytes()
    monkeypatch.setattr(export, "CSV_CHUNK_BYTES", chunk_bytes)
    chunked = write_csv(rec, tmp_path / "chunked.csv").read_bytes()
    assert chunked == whole


def test_long_output_names_work(tmp_path):
    limit = os.pathconf(tmp_path, "PC_NAME_MAX")
    rrd = tmp_path / ("r" * (limit - 4) + ".rrd")
    csv = tmp_path / ("c" * (limit - 4) + ".csv")
    assert len(rrd.name) == len(csv.name) == limit
    rec = synthetic_record(rows=50)
    write_recording(rec, rrd)
    write_csv(rec, csv)
    assert sorted(os.listdir(tmp_path)) == sorted([rrd.name, csv.name])
    assert_records_equal(record_from_recording(rrd), rec)


def test_temp_names_are_short_and_fixed(tmp_path):
    names = {Path(recording.writer.temp_name(tmp_path / ("x" * 200 + ".rrd"))).name
             for _ in range(20)}
    assert len(names) == 20  # random part: concurrent writers do not collide
    assert {len(n) for n in names} == {len(".mpbc-12345678.tmp")}
    assert all(n.startswith(".mpbc-") and n.endswith(".tmp") for n in names)


FAIL_MIDWAY = textwrap.dedent("""
    import resource, signal, sys
    sys.path.insert(0, sys.argv[2])
    from helpers.recordings import synthetic_record
    from marine_pbc.errors import RecordingError
    from marine_pbc.io.recording import write_recording
    from marine_pbc.io.csvfile import write_csv
    rec = synthetic_record(rows=20000)
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # writes past the limit fail with EFBIG
    resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, resource.RLIM_INFINITY))
    for write, name in ((write_recording, "run.rrd"), (write_csv, "run.csv")):
        try:
            write(rec, sys.argv[1] + "/" + name)
        except RecordingError as exc:
            print(exc)
""")


def test_write_failure_is_one_error_and_nothing_on_stderr(tmp_path):
    (tmp_path / "run.rrd").write_bytes(b"old recording")
    (tmp_path / "run.csv").write_bytes(b"old csv")
    proc = subprocess.run([sys.executable, "-c", FAIL_MIDWAY, str(tmp_path),
                           str(ROOT / "tests")], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # rerun logs ERROR/WARN lines on a failed file sink
    lines = proc.stdout.splitlines()
    assert len(lines) == 2, lines
    assert lines[0].startswith(f"cannot write recording {tmp_path / 'run.rrd'}: ")
    assert "File too large" in lines[0]
    assert lines[1].startswith(f"cannot write CSV {tmp_path / 'run.csv'}: ")
    # Old files untouched, no temporary file left.
    assert sorted(os.listdir(tmp_path)) == ["run.csv", "run.rrd"]
    assert (tmp_path / "run.rrd").read_bytes() == b"old recording"
    assert (tmp_path / "run.csv").read_bytes() == b"old csv"


def test_directory_removed_during_write(tmp_path, monkeypatch, capfd):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    original = recording.writer._log_series

    def remove_dir_then_log(*args, **kwargs):
        for name in os.listdir(out_dir):
            os.unlink(out_dir / name)
        out_dir.rmdir()
        return original(*args, **kwargs)

    monkeypatch.setattr(recording.writer, "_log_series", remove_dir_then_log)
    with pytest.raises(RecordingError, match="cannot write recording") as info:
        write_recording(synthetic_record(rows=50), out_dir / "run.rrd")
    assert "\n" not in str(info.value)
    assert capfd.readouterr().err == ""
    assert not out_dir.exists()


def test_csv_metadata_lines_round_trip(tmp_path):
    rec = synthetic_record(rows=20)
    rec.meta = {"simulator": "fast", "marine_pbc_version": "0.1.0", "scenario": "paper_circle",
                "seed": 7, "dt": 0.01, "K_d": np.diag([0.3, 0.5]), "note": "two\nlines",
                "overrides": {"seed": 7}}
    path = write_csv(rec, tmp_path / "run.csv")
    text = path.read_text().splitlines()
    head = [line for line in text if line.startswith("#")]
    assert len(head) == len(rec.meta) and text[: len(head)] == head  # all first, one each
    assert '# simulator: "fast"' in head and "# seed: 7" in head
    assert text[len(head)].startswith("t,x,y,psi,")
    data, meta = read_csv_with_meta(path)
    assert meta == json.loads(json.dumps(
        {**rec.meta, "K_d": rec.meta["K_d"].tolist()}))
    np.testing.assert_array_equal(data["t"], rec.t)
    assert read_csv(path).keys() == data.keys()
    # A reader that drops '#' lines (pandas comment="#", grep -v '^#') sees a plain CSV.
    plain = [line for line in text if not line.startswith("#")]
    assert plain[0] == ",".join(export.csv_columns(rec.n, rec.m))
    table = np.loadtxt(plain[1:], delimiter=",")
    np.testing.assert_array_equal(table[:, 0], rec.t)


def _footer_start(data: bytes) -> int:
    """Byte offset of rerun's footer message (kind 0), or the file length."""
    pos = 12  # stream header; then (kind u64, length u64) + payload per message
    while pos + 16 <= len(data):
        if int.from_bytes(data[pos:pos + 8], "little") == 0:
            return pos
        pos += 16 + int.from_bytes(data[pos + 8:pos + 16], "little")
    return len(data)


def test_optional_footer(tmp_path):
    import rerun as rr

    rec = synthetic_record(rows=300)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    plain = write_recording(rec, tmp_path / "a" / "run.rrd").read_bytes()
    a = write_recording(rec, tmp_path / "a" / "f.rrd", footer=True)
    b = write_recording(rec, tmp_path / "b" / "f.rrd", footer=True)
    assert _footer_start(plain) == len(plain)  # the default has none
    da, db = a.read_bytes(), b.read_bytes()
    cut = _footer_start(da)
    assert cut < len(da)
    assert da[:cut] == db[:cut]  # identical up to the footer
    assert rr.chunk.RrdReader(a).store() is not None  # LazyStore needs the footer
    assert_records_equal(record_from_recording(a), rec)
