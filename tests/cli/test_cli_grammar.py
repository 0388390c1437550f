"""One grammar for all commands (a user who learns ``run`` can guess the others):
``run --controller``, ``run --csv -``,
``compare --seed/--duration/-q`` and ``--csv-dir``, ``validate`` of study files and the
headless-viewing note. Each test names what failed before.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from helpers.cli import REPO, SUBPROCESS_TIMEOUT_S, assert_one_error_line, run_cli

from marine_pbc.cli import main as cli
from marine_pbc.cli import run as cli_run
from marine_pbc.io.csvfile import read_csv_with_meta
from marine_pbc.scenario import SCENARIOS_DIR

CLEAN = SCENARIOS_DIR / "paper_circle_clean.yaml"
STUDIES = SCENARIOS_DIR / "studies"

SHORT_S = "0.5"
"""Simulated time of these runs [s]: long enough to write every output, short enough to
keep the file fast."""


def pid_scenario(tmp_path: Path) -> Path:
    """A copy of paper_circle_clean whose controller is the PID baseline (no IDA-PBC
    gains)."""
    text = CLEAN.read_text().replace("../models/", f"{SCENARIOS_DIR.parent / 'models'}/")
    start = text.index("controller:")
    end = text.index("\n", text.index("gains:", start))
    # Keep the lines up to the gains header, then replace everything indented under it.
    lines = text[end + 1:].splitlines(keepends=True)
    while lines and (lines[0].startswith("    ") or not lines[0].strip()):
        lines.pop(0)
    path = tmp_path / "pid.yaml"
    path.write_text(text[:start] + "controller:\n  type: pid\n" + "".join(lines))
    return path


# --------------------------------------------------------------------------- run --controller


def test_run_controller_runs_the_baseline_with_its_tuned_defaults(tmp_path):
    """Before: ``--controller`` was an unknown option (exit 2)."""
    csv = tmp_path / "pid.csv"
    r = run_cli("run", "paper_circle_clean", "--controller", "pid", "--no-rrd",
                "--duration", SHORT_S, "--csv", csv, "-q", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    _, meta = read_csv_with_meta(csv)
    assert meta["controller_type"] == "pid"
    assert set(meta["controller_gains"]) >= {"K_p", "K_i", "K_d"}  # the tuned defaults
    assert meta["overrides"] == {"controller": "pid", "duration": float(SHORT_S)}


def test_run_controller_ida_pbc_takes_its_tuned_defaults(tmp_path):
    """Before: ``run --controller ida_pbc`` on a scenario without IDA-PBC gains was refused
    (exit 2); now IDA-PBC runs on its tuned defaults, recorded in the meta."""
    path = pid_scenario(tmp_path)
    assert run_cli("validate", path, cwd=tmp_path).returncode == 0  # the copy is valid
    csv = tmp_path / "ida.csv"
    r = run_cli("run", path, "--controller", "ida_pbc", "--no-rrd", "--duration", SHORT_S,
                "--csv", csv, "-q", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    _, meta = read_csv_with_meta(csv)
    assert meta["controller_type"] == "ida_pbc"
    assert set(meta["controller_gains"]) == {"S11", "S22", "S33", "K_I", "K_d"}
    r = run_cli("run", path, "--controller", "lqr", cwd=tmp_path)
    assert r.returncode == 2
    assert_one_error_line(r.stderr, "--controller", "lqr")


# --------------------------------------------------------------------------- run --csv -


def test_run_csv_dash_writes_the_csv_alone_on_stdout(tmp_path):
    """Before: ``--csv -`` wrote a file named ``-`` (and ``--csv /dev/stdout --force`` as
    root replaced the link). Now stdout holds exactly the bytes ``--csv FILE`` writes, and
    the summary goes to stderr."""
    args = ("run", "paper_circle", "--duration", SHORT_S)
    r_file = run_cli(*args, "--no-rrd", "--csv", "run.csv", "-q", cwd=tmp_path)
    assert r_file.returncode == 0, r_file.stderr
    r = run_cli(*args, "--out", "run.rrd", "--csv", "-", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.encode() == (tmp_path / "run.csv").read_bytes()
    assert not (tmp_path / "-").exists()
    assert "RMS pos" in r.stderr and "wrote run.rrd" in r.stderr
    assert (tmp_path / "run.rrd").is_file()
    quiet = run_cli(*args, "--no-rrd", "--csv", "-", "-q", cwd=tmp_path)
    assert quiet.returncode == 0 and quiet.stderr == ""
    assert quiet.stdout == r.stdout


def test_run_csv_dash_replaces_the_scenarios_output_csv(tmp_path):
    """``--csv -`` is a ``--csv``: the scenario's own ``output.csv`` is not written (and an
    existing one is no reason to refuse)."""
    text = CLEAN.read_text().replace("../models/", f"{SCENARIOS_DIR.parent / 'models'}/")
    path = tmp_path / "s.yaml"
    path.write_text(text + "\noutput: {csv: own.csv}\n")
    (tmp_path / "own.csv").write_text("keep")
    r = run_cli("run", path, "--no-rrd", "--duration", SHORT_S, "--csv", "-", "-q",
                cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("# ")
    assert (tmp_path / "own.csv").read_text() == "keep"


# --------------------------------------------------------------------------- compare


def test_compare_seed_duration_quiet_and_csv_dir(tmp_path):
    """Before: ``compare --seed/--duration/-q/--csv-dir`` were unknown options."""
    d = tmp_path / "csv"
    d.mkdir()
    r = run_cli("compare", "paper_circle", "--controllers", "pid,backstepping", "--seed", "7",
                "--duration", SHORT_S, "-q", "--csv-dir", d, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and r.stderr == ""
    assert sorted(p.name for p in d.iterdir()) == ["paper_circle-backstepping.csv",
                                                    "paper_circle-pid.csv"]
    for p in d.iterdir():
        cols, meta = read_csv_with_meta(p)
        assert meta["seed"] == 7 and meta["duration"] == float(SHORT_S)
        assert meta["overrides"] == {"seed": 7, "duration": float(SHORT_S)}
        assert cols["t"][-1] == pytest.approx(float(SHORT_S))
    # --csv stays an alias of --csv-dir; the refusal names the flag
    r = run_cli("compare", "paper_circle", "--controllers", "pid", "--duration", SHORT_S,
                "--csv", d, "--json", cwd=tmp_path)
    assert r.returncode == 2
    assert_one_error_line(r.stderr, "--csv-dir", "exists", "--force")
    r = run_cli("compare", "paper_circle", "--controllers", "pid", "--duration", SHORT_S,
                "--csv", d, "--json", "--force", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    (row,) = json.loads(r.stdout)
    assert row["controller"] == "pid" and row["status"] == "ok"


@pytest.mark.parametrize("args,fragment", [
    (["--duration", "0.001"], "--duration"),
    (["--seed", "-1"], "--seed"),
    (["--json", "-q"], "--json"),
])
def test_compare_bad_flags_are_one_line(tmp_path, args, fragment):
    r = run_cli("compare", "paper_circle", *args, cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and fragment in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- validate


def test_validate_accepts_study_files(tmp_path):
    """Before: ``validate kd_grid.yaml`` said "'base' is unknown" (exit 2)."""
    r = run_cli("validate", *sorted(STUDIES.glob("*.yaml")), CLEAN, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == len(list(STUDIES.glob("*.yaml"))) + 1
    assert any("study kd_grid: 20 runs of paper_circle" in line for line in lines), lines


def test_validate_checks_every_run_of_a_study(tmp_path):
    bad = tmp_path / "bad_study.yaml"
    bad.write_text("base: paper_circle\ngrid:\n  controller.gains.K_d: "
                   "[[0.3, 0.5, 0.1], [-1, 0.5, 0.1]]\n")
    r = run_cli("validate", bad, CLEAN, cwd=tmp_path)
    assert r.returncode == 2
    assert_one_error_line(r.stderr, str(bad), "run 1", "controller.gains.K_d")
    assert r.stdout.startswith(f"ok {CLEAN}")
    unknown = tmp_path / "unknown_key.yaml"
    unknown.write_text("base: paper_circle\ngird: {seed: [1, 2]}\n")
    r = run_cli("validate", unknown, cwd=tmp_path)
    assert r.returncode == 2
    assert_one_error_line(r.stderr, "gird")


# --------------------------------------------------------------------------- viewer note


def test_headless_note_binds_the_web_viewer_to_localhost(monkeypatch):
    """``rerun --web-viewer`` listens on 0.0.0.0 unless told ``--bind 127.0.0.1``; the note
    (and the README) gave the unsafe command before."""
    monkeypatch.setattr(cli_run, "_rerun_executable", lambda: "/opt/rerun")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(cli_run.sys, "platform", "linux")
    out = io.StringIO()
    cli_run._spawn_viewer(Path("x.rrd"), out)
    assert "rerun --web-viewer --bind 127.0.0.1 x.rrd" in out.getvalue()
    readme = (SCENARIOS_DIR.parent / "README.md").read_text()
    assert "--web-viewer --bind 127.0.0.1" in readme


def _cli_with_stdout(args, cwd: Path, stdout) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "marine_pbc", *map(str, args)], cwd=cwd,
                          env=env, stdout=stdout, stderr=subprocess.PIPE, text=True,
                          timeout=SUBPROCESS_TIMEOUT_S)


def test_run_csv_dash_when_stdout_fails(tmp_path):
    """Closed stdout: refused before the run (exit 2, nothing written). A full device: one
    line naming the recording already in place. A reader that leaves: 141, quietly."""
    args = ["run", "paper_circle", "--duration", SHORT_S, "--csv", "-", "-q"]
    r = _cli_with_stdout([*args, "--out", "x.rrd"], tmp_path, subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr  # /dev/null takes it all
    (tmp_path / "x.rrd").unlink()
    code = ("import os, sys, runpy; os.close(1); sys.stdout = None; "
            f"sys.argv = ['marine-pbc', *{[*args, '--out', 'x.rrd']!r}]; "
            "runpy.run_module('marine_pbc', run_name='__main__')")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                       stderr=subprocess.PIPE, text=True, timeout=SUBPROCESS_TIMEOUT_S)
    assert r.returncode == 2
    assert_one_error_line(r.stderr, "--csv -", "closed")
    assert list(tmp_path.iterdir()) == []
    if os.path.exists("/dev/full"):
        with open("/dev/full", "w") as full:
            r = _cli_with_stdout([*args, "--out", "x.rrd"], tmp_path, full)
        assert r.returncode == 2
        assert_one_error_line(r.stderr, "--csv -", "No space left", "x.rrd written")
    # The whole 150 s run (8 MB of CSV, far more than a pipe buffers), so the reader
    # leaving always hits a write.
    p = subprocess.Popen([sys.executable, "-m", "marine_pbc", "run", "paper_circle", "--csv",
                          "-", "-q", "--no-rrd"], cwd=tmp_path,
                         env=dict(env, PYTHONPATH=str(REPO)), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    p.stdout.read(10)
    p.stdout.close()  # the reader leaves
    _, err = p.communicate(timeout=SUBPROCESS_TIMEOUT_S)
    assert p.returncode == cli.EXIT_BROKEN_PIPE, err
    assert err == b""


def test_validate_takes_a_bundled_study_name(tmp_path):
    """``validate kd_grid`` validates the bundled study of that name, as ``sweep kd_grid``
    runs it."""
    r = run_cli("validate", "kd_grid", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("ok kd_grid (study kd_grid: 20 runs")
