"""``marine-pbc compare --out FILE.rrd``: every run in one rerun recording, overlaid.

Cheap on purpose: one 5 s scenario, two controllers, compared once per module (the
recording tests reuse its rows); the CLI runs the comparison once more for the bytes.
"""

from __future__ import annotations

import json
import os
import warnings

import numpy as np
import pytest
import rerun as rr
import yaml
from conftest import MODELS, SCENARIOS
from helpers.recordings import assert_records_equal, geometry, synthetic_record

from marine_pbc.analysis.compare import compare, write_outputs
from marine_pbc.analysis.metrics import position_error_norm
from marine_pbc.cli.main import main
from marine_pbc.errors import OutputError, RecordingError
from marine_pbc.io.recording import (
    CompareRun,
    as_run_record,
    blueprint_views,
    read_compare_recording,
    read_recording,
    run_prefixes,
    write_compare_recording,
    write_recording,
)
from marine_pbc.io.recording import multi as multi_module
from marine_pbc.io.recording import writer as writer_module

SHORT_S = 5.0
"""Compared runs [s]: long enough for paths and errors to differ between controllers."""

CONTROLLERS = ["ida_pbc", "pid"]
NAMES = [f"paper_circle/{k}" for k in CONTROLLERS]
PREFIXES = [f"runs/paper_circle/{k}" for k in CONTROLLERS]

EFFORT_RTOL = 1e-12
"""The running effort's last value (a sequential cumsum) against the table's effort (numpy's
pairwise sum) of the same ≤ 501 positive terms: they differ only by summation order, a
relative rounding error of at most N·eps ≈ 1e-13."""


@pytest.fixture(scope="module")
def short_circle(tmp_path_factory):
    data = yaml.safe_load((SCENARIOS / "paper_circle.yaml").read_text())
    data["model"]["file"] = str(MODELS / "open_frame_uuv.xml")
    data["simulation"]["duration"] = SHORT_S
    path = tmp_path_factory.mktemp("scenario") / "circle.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def rows(short_circle):
    return compare(str(short_circle), CONTROLLERS)


def _static_cells(path, entity: str, column: str):
    """The last value of ``column`` in the static data of ``entity`` (rerun's reader)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reader = rr.chunk.RrdReader(path)
    for chunk in reader.stream(store=reader.recordings()[0]):
        if chunk.is_static and chunk.entity_path.lstrip("/") == entity:
            rb = chunk.to_record_batch()
            if column in rb.schema.names:
                return rb.column(column)[rb.num_rows - 1].as_py()
    raise AssertionError(f"no static {column} at {entity}")


def _leftovers(directory) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.startswith(".mpbc-"))


def test_every_run_reads_back_exactly(rows, tmp_path):
    out = tmp_path / "compare.rrd"
    write_outputs(rows, None, rrd=out, force=False)
    back = read_compare_recording(out)
    assert list(back) == NAMES  # in the order written
    for row, name in zip(rows, NAMES, strict=True):
        rec = row["_record"].trimmed()
        got = back[name]
        assert_records_equal(as_run_record(got, name), rec)  # bit for bit
        assert got.meta["controller_type"] == row["controller"]
        assert got.scenario_text == row["_text"]
        np.testing.assert_array_equal(got["compare/position_error"], position_error_norm(rec))
        effort = got["compare/effort"]
        assert effort[0] == 0.0 and np.all(np.diff(effort) >= 0.0)
        assert effort[-1] == pytest.approx(row["effort_N2s"], rel=EFFORT_RTOL)
    a, b = (as_run_record(back[n]) for n in NAMES)
    assert not np.array_equal(a.eta, b.eta)  # two different runs, not one twice
    # a single-run reader is told what this file is, in one line
    with pytest.raises(RecordingError, match="read_compare_recording"):
        read_recording(out)


def test_blueprint_overlays_paths_errors_and_effort(rows, tmp_path):
    out = write_compare_recording(
        [CompareRun(n, r["_record"], r["_text"], r["_geometry"])
         for n, r in zip(NAMES, rows, strict=True)], tmp_path / "c.rrd")
    views = blueprint_views(out)

    def view(kind: str, starts: str) -> dict:
        (v,) = [v for v in views if v["kind"] == kind and v["name"].startswith(starts)]
        return v

    assert view("3D", "vehicles and paths")["contents"] == [f"/{p}/world/**" for p in PREFIXES]
    assert view("2D", "Top view")["contents"] == [f"/{p}/plots/xy/**" for p in PREFIXES] + [
        "/plots/xy/frame/**"]  # every run's path, and the grid, compass and legend
    overlays = {"position error": "compare/position_error",
                "heading error": "plots/deg/error/psi",
                "effort": "compare/effort", "τc u": "tau_c/u"}
    back = read_compare_recording(out)
    for title, entity in overlays.items():
        assert view("TimeSeries", title)["contents"] == [f"/{p}/{entity}" for p in PREFIXES]
        if not entity.startswith("plots/"):  # plot-only series are not read back
            assert all(entity in back[n].series for n in NAMES)  # the views show logged data
    # every run's entities exist under its prefix: the paths and the vehicle pose
    static = {n: set(back[n].static_entities) for n in NAMES}
    for n in NAMES:
        assert {"world/path", "plots/xy/path", "world/vehicle/hull"} <= static[n]
    # one colour and one name per run, on its series and its path
    colors = []
    for name, prefix in zip(NAMES, PREFIXES, strict=True):
        for entity, kind in (("compare/position_error", "SeriesLines"),
                             ("error/psi", "SeriesLines")):
            assert _static_cells(out, f"{prefix}/{entity}", f"{kind}:names") == [name]
        color = _static_cells(out, f"{prefix}/compare/position_error", "SeriesLines:colors")
        assert _static_cells(out, f"{prefix}/plots/xy/path", "LineStrips2D:colors") == color
        colors.append(tuple(color))
    assert len(set(colors)) == len(NAMES)
    # the top view's legend names each run in its colour
    assert _static_cells(out, "plots/xy/frame/legend", "Points2D:labels") == [*NAMES,
                                                                            "reference"]
    legend = _static_cells(out, "plots/xy/frame/legend", "Points2D:colors")
    assert [(c,) for c in legend[: len(NAMES)]] == colors  # packed RGBA


def test_same_bytes_force_and_csv(rows, short_circle, tmp_path, capsys):
    (tmp_path / "1").mkdir()
    (tmp_path / "2").mkdir()
    # the same name, other directories (and other names: test_recording_views.py)
    a, b = tmp_path / "1" / "compare.rrd", tmp_path / "2" / "compare.rrd"
    write_outputs(rows, None, rrd=a, force=False)
    write_outputs(rows, None, rrd=b, force=False)
    assert a.read_bytes() == b.read_bytes()

    out, csv = tmp_path / "compare.rrd", tmp_path / "csv"
    csv.mkdir()
    out.write_bytes(b"previous")
    argv = ["compare", str(short_circle), "--controllers", ",".join(CONTROLLERS),
            "--out", str(out), "--csv", str(csv)]
    assert main(argv) == 2  # exists: refused before any run
    err = capsys.readouterr().err.strip()
    assert "--out" in err and "--force" in err and len(err.splitlines()) == 1
    assert out.read_bytes() == b"previous" and list(csv.iterdir()) == []
    assert main(argv + ["--force"]) == 0
    text = capsys.readouterr().out
    assert f"wrote {out}" in text
    # a new comparison of the same scenario gives the same bytes as the first one
    assert out.read_bytes() == a.read_bytes()
    assert sorted(p.name for p in csv.iterdir()) == ["paper_circle-ida_pbc.csv",
                                                     "paper_circle-pid.csv"]
    assert _leftovers(tmp_path) == [] and _leftovers(csv) == []


def test_out_never_replaces_an_input(short_circle, tmp_path, capsys):
    before = short_circle.read_bytes()
    link = tmp_path / "link.rrd"
    link.symlink_to(short_circle)  # the scenario under a .rrd name
    for out, why in ((link, "is an input of the run"), (short_circle, "ending in .rrd")):
        assert main(["compare", str(short_circle), "--controllers", "pid", "--out", str(out),
                     "--force"]) == 2
        err = capsys.readouterr().err.strip()
        assert "--out" in err and why in err and len(err.splitlines()) == 1
    assert short_circle.read_bytes() == before and link.is_symlink()


@pytest.mark.parametrize("name", ["compare.txt", "compare", "compare.rrd.csv"])
def test_out_needs_the_rrd_extension(short_circle, tmp_path, capsys, name):
    out = tmp_path / name
    assert main(["compare", str(short_circle), "--controllers", "pid", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "--out" in err and ".rrd" in err and len(err.splitlines()) == 1
    assert not out.exists() and _leftovers(tmp_path) == []


def test_a_failed_write_leaves_nothing(rows, tmp_path, monkeypatch):
    out = tmp_path / "compare.rrd"
    out.write_bytes(b"previous")

    def broken(stream, ids, text):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(multi_module, "send_end", broken)
    with pytest.raises(OutputError, match="disk on fire.*existing files are unchanged"):
        write_outputs(rows, None, rrd=out, force=True)
    assert out.read_bytes() == b"previous"
    assert _leftovers(tmp_path) == []


def test_prefixes_are_sanitised_and_distinct():
    assert run_prefixes(["paper circle/pid", "paper_circle/pid", "é/ida_pbc", "x/pid"]) == [
        "runs/paper_circle/pid", "runs/paper_circle/pid-2", "runs/_/ida_pbc", "runs/x/pid"]


def test_planar_and_6dof_runs_together(tmp_path, monkeypatch):
    """Runs of different DOF in one file, streamed in several slices of rows: each reads
    back exactly, and a z-error view holds only the 6-DOF run."""
    monkeypatch.setattr(writer_module, "CHUNK_ROWS", 16)
    planar, spatial = synthetic_record(n=3, rows=40), synthetic_record(n=6, rows=60, seed=1)
    runs = [CompareRun("a/pid", planar, "name: a\n", geometry()),
            CompareRun("b/pid", spatial, "name: b\n")]
    out = write_compare_recording(runs, tmp_path / "mixed.rrd")
    back = read_compare_recording(out)
    assert_records_equal(as_run_record(back["a/pid"]), planar.trimmed())
    assert_records_equal(as_run_record(back["b/pid"]), spatial.trimmed())
    index = json.loads(_static_cells(out, "info/runs", "TextDocument:text")[0])
    assert index == [{"name": "a/pid", "prefix": "runs/a/pid"},
                     {"name": "b/pid", "prefix": "runs/b/pid"}]
    (z,) = [v for v in blueprint_views(out) if v["name"] == "error z [m]"]
    assert z["contents"] == ["/runs/b/pid/error/z"]
    with pytest.raises(RecordingError, match="run b/pid: record.t"):
        bad = synthetic_record(n=6, rows=10)
        bad.t[:] = 0.0
        write_compare_recording([runs[0], CompareRun("b/pid", bad)], tmp_path / "bad.rrd")
    assert not (tmp_path / "bad.rrd").exists()
    assert os.listdir(tmp_path) == ["mixed.rrd"]
    single = write_recording(planar, tmp_path / "single.rrd")
    with pytest.raises(RecordingError, match="not a compare recording.*read_recording"):
        read_compare_recording(single)
