"""The command line: bad input, validate, list, and run.

Bad input goes through a real subprocess (``python -m marine_pbc``), so the
exit code, stderr and the absence of output files are what a user sees. The
``run`` path is tested in-process with a stand-in runner (no simulator
needed) and, in ``test_run_real_*``, end to end with the real runner.
"""

from __future__ import annotations

import io
import math
import os
import subprocess
import sys
from types import ModuleType, SimpleNamespace

import numpy as np
import pytest
from helpers.cli import REPO, SUBPROCESS_TIMEOUT_S, assert_one_error_line, run_cli  # noqa: F401
from helpers.scenario_cases import BAD_CASES, FILE, expected_key, write_case

from marine_pbc.cli import main as cli
from marine_pbc.cli import run as cli_run
from marine_pbc.errors import SimulationDiverged
from marine_pbc.record import RunRecord
from marine_pbc.scenario import SCENARIOS_DIR

SHORT_RUN_S = 1.0
"""Simulated time of the end-to-end runs (enough to exercise every output)."""






# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("change,key", [c[1:] for c in BAD_CASES],
                         ids=[c[0] for c in BAD_CASES])
def test_run_bad_scenario(tmp_path, change, key):
    scen_dir = tmp_path / "scen"
    scen_dir.mkdir()
    path = write_case(scen_dir, change)
    work = tmp_path / "work"
    work.mkdir()
    out = work / "x.rrd"
    r = run_cli("run", path, "--out", out, "--csv", work / "x.csv", cwd=work)
    assert r.returncode == 2, r.stderr
    key_text = expected_key(key, path) if FILE in key else key
    assert_one_error_line(r.stderr, key_text, str(path))
    assert r.stdout == ""
    assert list(work.iterdir()) == []  # no output, not even a temporary file


def test_run_missing_file(tmp_path):
    r = run_cli("run", tmp_path / "nope.yaml", "--out", tmp_path / "x.rrd", cwd=tmp_path)
    assert r.returncode == 2
    assert_one_error_line(r.stderr, "nope.yaml")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args", [
    ["run"],  # missing SCENARIO
    ["run", "s.yaml", "--seed", "-3"],
    ["run", "s.yaml", "--seed", "x"],
    ["run", "s.yaml", "--duration", "0"],
    ["run", "s.yaml", "--duration", "nan"],
    ["run", "s.yaml", "--out", "a.rrd", "--no-rrd"],
    ["run", "s.yaml", "--bogus"],
    ["frobnicate"],
    [],
])
def test_usage_errors(tmp_path, args):
    r = run_cli(*args, cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.splitlines()[-1].startswith("marine-pbc: error: ")
    assert "Traceback" not in r.stderr


def test_bad_output_directory(tmp_path):
    scen = SCENARIOS_DIR / "paper_circle_clean.yaml"
    r = run_cli("run", scen, "--out", tmp_path / "no" / "such" / "x.rrd", cwd=tmp_path)
    assert r.returncode == 2
    assert_one_error_line(r.stderr, "--out", "does not exist")
    r = run_cli("run", scen, "--out", tmp_path / "a.rrd", "--csv", tmp_path / "a.rrd",
                cwd=tmp_path)
    assert r.returncode == 2
    assert_one_error_line(r.stderr, "same file")
    assert list(tmp_path.iterdir()) == []


def test_bad_input_never_imports_the_simulator(tmp_path):
    path = write_case(tmp_path, lambda d: {**d, "colour": 1})
    code = ("import sys; from marine_pbc.cli.main import main; "
            f"rc = main(['run', {str(path)!r}, '--out', 'x.rrd']); "
            "print(rc, sorted(m for m in sys.modules "
            "if m == 'mujoco' or m.startswith(('marine_pbc.runner', 'marine_pbc.sim'))))")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S)
    assert r.stdout.strip() == "2 []", r.stdout + r.stderr


# --------------------------------------------------------------------------- validate, list


def test_validate_shipped(tmp_path):
    paths = sorted(SCENARIOS_DIR.glob("*.yaml"))
    r = run_cli("validate", *paths, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == len(paths)
    for p, line in zip(paths, lines, strict=True):
        assert line.startswith(f"ok {p} ({p.stem}: ")
    assert "paper_circle: 3 DOF, 150 s, circle reference" in r.stdout
    assert "helix_6dof: 6 DOF, 120 s, helix reference" in r.stdout


def test_validate_mixed(tmp_path):
    bad = write_case(tmp_path, lambda d: {**d, "colour": 1})
    good = SCENARIOS_DIR / "paper_sinusoid.yaml"
    r = run_cli("validate", good, bad, cwd=tmp_path)
    assert r.returncode == 2
    assert r.stdout.startswith(f"ok {good} (")
    assert_one_error_line(r.stderr, str(bad), "colour")


def test_list(tmp_path):
    r = run_cli("list", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "paper_circle " in r.stdout and "Paper scenario 1" in r.stdout
    assert "helix_6dof" in r.stdout
    assert "open_frame_uuv.xml" in r.stdout and "open_frame_uuv_6dof.xml" in r.stdout
    assert "open_frame_uuv_hull.xml" not in r.stdout  # an include fragment, not a model
    # the bundled studies too (`sweep kd_grid` runs one by name), in their own section
    studies = r.stdout[r.stdout.index("studies ("):r.stdout.index("models (")]
    assert "kd_grid " in studies and "model_error_monte_carlo" in studies
    assert "kd_grid" not in r.stdout[:r.stdout.index("studies (")]


def test_help_mentions_every_option(tmp_path):
    r = run_cli("run", "--help", cwd=tmp_path)
    assert r.returncode == 0
    for opt in ("--out", "--no-rrd", "--csv", "--seed", "--duration", "--spawn", "--quiet"):
        assert opt in r.stdout


# --------------------------------------------------------------------------- progress


def test_progress_waits_then_prints_every_interval():
    now = [0.0]
    stream = io.StringIO()
    p = cli.Progress(100.0, stream=stream, clock=lambda: now[0])
    for wall, sim in ((0.5, 1), (1.9, 5), (2.1, 10), (2.5, 12), (3.2, 20), (3.3, 21)):
        now[0] = wall
        p(sim)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2  # at 2.1 s and at 3.2 s (>= 1 s later)
    assert lines[0].startswith("t = 10.0 / 100 s (10%)")
    assert "\r" not in stream.getvalue()  # not a terminal: plain lines
    p.close()
    assert len(stream.getvalue().splitlines()) == 2


def test_progress_on_tty_overwrites_line():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    now = [5.0]
    stream = Tty()
    p = cli.Progress(10.0, stream=stream, clock=lambda: now[0])
    now[0] = 8.0
    p(5.0)
    now[0] = 9.5
    p(7.0)
    p.close()
    text = stream.getvalue()
    assert text.count("\r") == 2 and text.endswith("\n")


# --------------------------------------------------------------------------- run (stand-in)


def fake_result(scenario, rows: int = 101) -> SimpleNamespace:
    n = scenario.n
    m = 4 if n == 3 else 8
    rec = RunRecord.allocate(rows, n, m, meta={"seed": scenario.seed})
    rec.t[:] = np.arange(rows) * scenario.simulation.dt
    rec.error[:, 0] = 0.1
    rec.length = rows
    return SimpleNamespace(record=rec, wall_time_s=0.5, geometry=None, path="fake")


@pytest.fixture
def fake_runner(monkeypatch):
    """Install a stand-in ``marine_pbc.runner``; ``calls`` records its inputs."""
    mod = ModuleType("marine_pbc.runner")
    mod.calls = []
    mod.behaviour = "ok"

    def run_scenario(scenario, progress=None, notify=None, started=None, allow_code=False):
        mod.calls.append(scenario)
        if started is not None:
            started()
        if progress is not None:
            progress(0.0)
        if mod.behaviour == "diverge":
            raise SimulationDiverged("simulation diverged at t = 0.5 s: eta = [1e9 0 0]")
        if mod.behaviour == "interrupt":
            raise KeyboardInterrupt
        return fake_result(scenario)

    mod.run_scenario = run_scenario
    monkeypatch.setitem(sys.modules, "marine_pbc.runner", mod)
    return mod


def test_run_writes_outputs_and_summary(tmp_path, fake_runner, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scen = SCENARIOS_DIR / "paper_circle.yaml"
    rc = cli.main(["run", str(scen), "--csv", "run.csv", "--seed", "9", "--duration", "1"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    (s,) = fake_runner.calls
    assert s.seed == 9 and s.simulation.duration == 1.0
    assert (tmp_path / "paper_circle.rrd").is_file()  # default name
    assert (tmp_path / "run.csv").is_file()
    assert "RMS pos" in out and "0–1 s" not in out  # windows beyond 1 s dropped
    assert "wrote paper_circle.rrd" in out and "wrote run.csv" in out
    assert err == ""
    from marine_pbc.io.recording import read_recording

    rec = read_recording(tmp_path / "paper_circle.rrd")
    assert rec.scenario_text == scen.read_text()
    # The text is the file as written; the meta names the values the overrides set.
    assert rec.meta["seed"] == 9
    assert rec.meta["overrides"] == {"seed": 9, "duration": 1.0}


def test_run_without_overrides_records_empty_overrides(tmp_path, fake_runner, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", str(SCENARIOS_DIR / "paper_circle.yaml"), "-q"]) == 0
    from marine_pbc.io.recording import read_recording

    assert read_recording(tmp_path / "paper_circle.rrd").meta["overrides"] == {}


def test_run_no_rrd_quiet(tmp_path, fake_runner, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc = cli.main(["run", str(SCENARIOS_DIR / "paper_sinusoid_clean.yaml"), "--no-rrd", "-q"])
    out, err = capsys.readouterr()
    assert rc == 0 and out == "" and err == ""
    assert list(tmp_path.iterdir()) == []


def test_run_simulation_error_exit_1(tmp_path, fake_runner, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    fake_runner.behaviour = "diverge"
    rc = cli.main(["run", str(SCENARIOS_DIR / "paper_circle_clean.yaml"), "--csv", "x.csv"])
    out, err = capsys.readouterr()
    assert rc == 1
    assert_one_error_line(err, "diverged at t = 0.5 s")
    assert list(tmp_path.iterdir()) == []


def test_run_interrupted_exit_130(tmp_path, fake_runner, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    fake_runner.behaviour = "interrupt"
    rc = cli.main(["run", str(SCENARIOS_DIR / "paper_circle_clean.yaml")])
    _, err = capsys.readouterr()
    assert rc == 130 and "interrupted" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_spawn_without_viewer_prints_note(tmp_path, fake_runner, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(cli_run, "_rerun_executable", lambda: None)
    rc = cli.main(["run", str(SCENARIOS_DIR / "paper_circle_clean.yaml"), "--spawn"])
    out, _ = capsys.readouterr()
    assert rc == 0 and "rerun paper_circle_clean.rrd" in out


def test_spawn_starts_viewer_detached(tmp_path, fake_runner, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    started = []
    monkeypatch.setattr(cli_run, "_rerun_executable", lambda: "/opt/rerun")
    monkeypatch.setattr(cli_run.subprocess, "Popen",
                        lambda argv, **kw: started.append((argv, kw)))
    monkeypatch.setenv("DISPLAY", ":0")
    rc = cli.main(["run", str(SCENARIOS_DIR / "paper_circle_clean.yaml"), "--spawn", "-q"])
    assert rc == 0
    ((argv, kw),) = started
    assert argv == ["/opt/rerun", "paper_circle_clean.rrd"]
    assert kw["start_new_session"] is True


def test_spawn_without_a_display_prints_a_note(tmp_path, fake_runner, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(cli_run, "_rerun_executable", lambda: "/opt/rerun")
    monkeypatch.setattr(cli_run.subprocess, "Popen", lambda *a, **k: pytest.fail("no display"))
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(cli_run.sys, "platform", "linux")
    assert cli.main(["run", str(SCENARIOS_DIR / "paper_circle_clean.yaml"), "--spawn"]) == 0
    assert "no display" in capsys.readouterr().out


def test_outputs_must_not_replace_inputs_or_special_files(tmp_path, fake_runner, capsys,
                                                          monkeypatch):
    monkeypatch.chdir(tmp_path)
    scenario = tmp_path / "s.yaml"
    text = (SCENARIOS_DIR / "paper_circle_clean.yaml").read_text()
    scenario.write_text(text.replace("../models/", str(SCENARIOS_DIR.parent / "models") + "/"))
    before = scenario.read_text()
    for argv in (["--out", str(scenario)], ["--csv", str(scenario)], ["--csv", "/dev/null"],
                 ["--out", "sub/"]):
        assert cli.main(["run", str(scenario), *argv]) == 2
        assert capsys.readouterr().err.count("\n") == 1
    assert scenario.read_text() == before
    assert not (tmp_path / "sub").exists()


def test_bundled_scenarios_can_be_named_without_path(tmp_path, fake_runner, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "paper_circle_clean", "-q"]) == 0
    assert (tmp_path / "paper_circle_clean.rrd").is_file()


def test_output_default_from_scenario(tmp_path, fake_runner, capsys, monkeypatch):
    text = (SCENARIOS_DIR / "paper_circle_clean.yaml").read_text()
    text = text.replace("../models/open_frame_uuv.xml", "open_frame_uuv.xml")
    scen = tmp_path / "s.yaml"
    scen.write_text(text + "output:\n  rrd: from_scenario.rrd\n  csv: from_scenario.csv\n")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", str(scen), "-q"]) == 0
    assert (tmp_path / "from_scenario.rrd").is_file()
    assert (tmp_path / "from_scenario.csv").is_file()


# --------------------------------------------------------------------------- run (real runner)
# These need marine_pbc.runner (the lead's simulator); they fail until it exists.


def test_run_real_paper_circle_short(tmp_path):
    out = tmp_path / "circle.rrd"
    r = run_cli("run", SCENARIOS_DIR / "paper_circle.yaml", "--out", out, "--csv",
                tmp_path / "circle.csv", "--duration", str(SHORT_RUN_S), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert out.is_file() and (tmp_path / "circle.csv").is_file()
    assert "RMS pos" in r.stdout and "real time" in r.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["circle.csv", "circle.rrd"]
    from marine_pbc.io.recording import read_recording

    rec = read_recording(out)
    assert rec.t[-1] == pytest.approx(SHORT_RUN_S)
    assert np.all(np.isfinite(rec["error/x"]))


def test_run_real_same_seed_same_csv(tmp_path):
    scen = SCENARIOS_DIR / "paper_sinusoid.yaml"
    for name in ("a", "b"):
        r = run_cli("run", scen, "--no-rrd", "--csv", tmp_path / f"{name}.csv", "--seed", "5",
                    "--duration", str(SHORT_RUN_S), "-q", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert r.stdout == ""
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def test_run_real_6dof_short(tmp_path):
    r = run_cli("run", SCENARIOS_DIR / "helix_6dof.yaml", "--out", tmp_path / "h.rrd",
                "--duration", str(SHORT_RUN_S), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "h.rrd").is_file()
    assert not math.isnan(float(r.stdout.split("final error: position ")[1].split()[0]))


def test_list_wraps_descriptions_at_word_boundaries(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "80")
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    assert all(len(line) <= 80 for line in out.splitlines())
    joined = " ".join(out.split())
    # The whole first sentence of each model's comment, not its first source line.
    assert ("the same rigid body and hydrodynamics (included files) plus four vertical "
            "thrusters (ASSUMPTION: at (+-0.3, +-0.25, 0) m, thrust along +z, i.e. down) "
            "that actuate heave, roll and pitch.") in joined
    assert ("NED force from 70 s, measurement noise paper_sinusoid_clean") in joined


def test_cli_module_imports_only_the_standard_library(tmp_path):
    """Signal handlers are installed in main() before numpy/yaml/MuJoCo are imported."""
    code = ("import sys, marine_pbc.cli.main; "
            "print(sorted(m for m in ('numpy', 'yaml', 'mujoco', 'rerun') if m in sys.modules))")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S)
    assert r.stdout.strip() == "[]", r.stdout + r.stderr


def test_a_closed_output_pipe_is_not_a_traceback():
    """`marine-pbc list | head -1`: the reader has left; exit 141 (128 + SIGPIPE), one
    quiet exit, no traceback. The read end is closed before the child writes anything."""
    import os
    import subprocess
    import sys

    r, w = os.pipe()
    os.close(r)  # nobody will read: the child's first flush fails with EPIPE
    try:
        proc = subprocess.run([sys.executable, "-m", "marine_pbc", "list"], stdout=w,
                              stderr=subprocess.PIPE, timeout=60)
    finally:
        os.close(w)
    err = proc.stderr.decode()
    assert proc.returncode == 141, err
    assert "Traceback" not in err and "BrokenPipe" not in err


@pytest.mark.parametrize("command", [["validate"], ["run", "--no-rrd", "--quiet"]])
def test_a_model_that_is_not_mjcf_is_one_line_naming_the_file(tmp_path, capfd, command):
    """The scenario is read, its model compile fails: one line with the scenario's name and
    the key, no MuJoCo warning lines (MuJoCo prints one for an unknown file type)."""
    (tmp_path / "model").write_text("not a model\n")  # no extension: MuJoCo warns
    text = (SCENARIOS_DIR / "paper_circle.yaml").read_text()
    (tmp_path / "s.yaml").write_text(text.replace("../models/open_frame_uuv.xml",
                                                  str(tmp_path / "model")))
    rc = cli.main([command[0], str(tmp_path / "s.yaml"), *command[1:]])
    out, err = capfd.readouterr()  # file-descriptor level: MuJoCo's C prints too
    err = [line for line in (out + err).splitlines() if line.strip()]
    assert rc == 2 and len(err) == 1, err
    assert "s.yaml: model.file: " in err[0] and "cannot parse MJCF" in err[0], err
