"""``marine-pbc plot``: the figure of a run (.rrd, .csv, a compare recording) or a study
(.parquet), with ``run``'s output rules. Before, there was no ``plot`` command
(exit 2, "invalid choice") and the figure code lived only in a script outside the wheel.
"""

from __future__ import annotations

import os
import struct
import sys
from pathlib import Path

import pytest
from helpers.cli import assert_one_error_line
from helpers.paths import REPO

from marine_pbc.cli.main import main
from marine_pbc.studies import load_study
from marine_pbc.studies.results import study_description, to_table, write_table

pytest.importorskip("matplotlib")

SHORT_S = "3"
"""Simulated time of the plotted runs [s] (a few hundred samples, a visible path)."""

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
MIN_PNG_BYTES = 20_000
"""A figure with a path, four panels and legends is far larger; an empty canvas of the
same size compresses to a few kB."""
MIN_WIDTH_PX, MIN_HEIGHT_PX = 800, 500
"""The run figure is 13 × 8.4 in at 110 dpi (1430 × 924 px); the study figure of
``report --plot`` is 7 × 4.5 in at 120 dpi (840 × 540 px)."""


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk, after checking the signature."""
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, data[:16]
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def assert_figure(path: Path) -> None:
    w, h = png_size(path)
    assert w >= MIN_WIDTH_PX and h >= MIN_HEIGHT_PX, (w, h)
    assert path.stat().st_size >= MIN_PNG_BYTES


def call(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


@pytest.fixture(scope="module")
def run_files(tmp_path_factory) -> Path:
    """A short paper-circle run as .rrd and .csv, and a short compare recording."""
    d = tmp_path_factory.mktemp("plot_inputs")
    assert main(["run", "paper_circle", "--duration", SHORT_S, "--out", str(d / "run.rrd"),
                 "--csv", str(d / "run.csv"), "-q"]) == 0
    assert main(["compare", "paper_circle", "--controllers", "ida_pbc,pid", "--duration",
                 SHORT_S, "--out", str(d / "cmp.rrd"), "-q"]) == 0
    return d


@pytest.mark.parametrize("name", ["run.rrd", "run.csv", "cmp.rrd"])
def test_a_run_gives_a_png(run_files, tmp_path, capsys, name):
    out = tmp_path / "fig.png"
    rc, stdout, err = call(capsys, "plot", run_files / name, "--out", out)
    assert rc == 0, err
    assert stdout == f"wrote {out}\n" and err == ""
    assert_figure(out)
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]  # no temporary left


def test_other_formats(run_files, tmp_path, capsys):
    for name, magic in (("fig.pdf", b"%PDF"), ("fig.svg", b"<?xml")):
        rc, _, err = call(capsys, "plot", run_files / "run.csv", "--out", tmp_path / name, "-q")
        assert rc == 0, err
        assert (tmp_path / name).read_bytes().startswith(magic)


def test_refusals_are_one_line_and_write_nothing(run_files, tmp_path, capsys):
    rrd = run_files / "run.rrd"
    existing = tmp_path / "old.png"
    existing.write_bytes(b"old")
    link = tmp_path / "link.png"
    os.link(rrd, link)  # the input under a figure's name
    ro = tmp_path / "ro"
    ro.mkdir()
    (tmp_path / "notes.txt").write_text("x")
    cases = [
        (["plot", rrd, "--out", existing], ["--out", "exists", "--force"]),
        (["plot", rrd, "--out", link, "--force"], ["--out", "input"]),
        (["plot", rrd, "--out", tmp_path / "fig.jpg"], ["--out", ".png"]),
        (["plot", rrd, "--out", tmp_path / "no" / "fig.png"], ["--out", "does not exist"]),
        (["plot", tmp_path / "notes.txt", "--out", tmp_path / "a.png"], ["INPUT", ".rrd"]),
        (["plot", tmp_path / "none.rrd", "--out", tmp_path / "a.png"], ["INPUT", "existing"]),
        (["plot", run_files / "run.csv", "--out", tmp_path / "a.png", "--metric", "x"],
         ["--metric", ".parquet"]),
    ]
    if os.geteuid() != 0:  # root writes into a read-only directory anyway
        ro.chmod(0o500)
        cases.append((["plot", rrd, "--out", ro / "fig.png"], ["--out", "not writable"]))
    try:
        before = sorted(p.name for p in tmp_path.iterdir())
        for argv, fragments in cases:
            rc, stdout, err = call(capsys, *argv)
            assert rc == 2, (argv, err)
            assert stdout == ""
            assert_one_error_line(err, *fragments)
        assert sorted(p.name for p in tmp_path.iterdir()) == before
        assert existing.read_bytes() == b"old"
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o700)
    rc, _, err = call(capsys, "plot", rrd, "--out", existing, "--force", "-q")
    assert rc == 0, err
    assert_figure(existing)


def test_a_broken_input_is_one_line(run_files, tmp_path, capsys):
    bad_rrd = tmp_path / "cut.rrd"
    bad_rrd.write_bytes((run_files / "run.rrd").read_bytes()[:5000])
    bad_csv = tmp_path / "other.csv"
    bad_csv.write_text("a,b\n1,2\n")
    for src in (bad_rrd, bad_csv):
        rc, _, err = call(capsys, "plot", src, "--out", tmp_path / "f.png")
        assert rc == 2
        assert_one_error_line(err, str(src))
    assert not (tmp_path / "f.png").exists()


def test_without_matplotlib_one_line_names_the_extra(run_files, tmp_path, capsys, monkeypatch):
    for mod in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, mod)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # `import matplotlib` fails
    rc, _, err = call(capsys, "plot", run_files / "run.rrd", "--out", tmp_path / "f.png")
    assert rc == 2
    assert_one_error_line(err, "pip install 'marine-pbc[plot]'")
    assert list(tmp_path.iterdir()) == []


def test_a_study_results_file_gives_its_figure(tmp_path, capsys):
    study_file = tmp_path / "st.yaml"
    study_file.write_text("name: st\nbase: paper_circle\ngrid:\n  seed: [1, 2, 3]\n")
    study = load_study(study_file)
    rows = [{"run": i, "seed": s, "status": "ok", "message": "",
             "all/rms_position": 0.1 * (i + 1), "wall_time_s": 0.1, "cpu_time_s": 0.1,
             "simulator": "fast", "version": "test"} for i, s in enumerate((1, 2, 3))]
    results = tmp_path / "st.parquet"
    write_table(to_table(rows, study_description(study), study.hash), results)
    out = tmp_path / "st.png"
    rc, stdout, err = call(capsys, "plot", results, "--out", out)
    assert rc == 0, err
    assert_figure(out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["st.parquet", "st.png", "st.yaml"]
    for flag in ("--x", "--metric"):  # checked as `report` checks them; nothing written
        rc, _, err = call(capsys, "plot", results, "--out", tmp_path / "x.png", flag, "nope")
        assert rc == 2
        assert_one_error_line(err, flag, "'nope'")
    assert not (tmp_path / "x.png").exists()


def test_the_script_uses_the_package(run_files, tmp_path):
    """scripts/plot_paper_paths.py is a thin wrapper: recordings in, the figure out."""
    import subprocess

    repo = REPO
    out = tmp_path / "pp.png"
    env = dict(os.environ, PYTHONPATH=str(repo))
    r = subprocess.run([sys.executable, str(repo / "scripts" / "plot_paper_paths.py"),
                        str(run_files / "run.rrd"), "--out", str(out)], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    png_size(out)
    r = subprocess.run([sys.executable, str(repo / "scripts" / "plot_paper_paths.py"),
                        str(run_files / "run.rrd"), "--out", str(out)], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "exists" in r.stderr
