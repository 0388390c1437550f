"""``marine-pbc tune`` on the command line: bad tuning files are one line naming the key
(exit 2, nothing written), existing outputs need ``--resume`` or ``--force``, ``--resume``
after a SIGKILL ends where an uninterrupted tuning ends, and ``compare --tuned`` runs a
controller with the tuned gains and says so in its ``gains`` column."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from helpers.cli import SUBPROCESS_TIMEOUT_S
from helpers.paths import REPO

from marine_pbc.cli.main import main
from marine_pbc.studies.results import journal_path

pytest.importorskip("optuna")

GOOD = """
name: t
base: paper_circle
controller: {type: pid}
gains:
  K_p.0: {log_uniform: [100, 5000]}
  K_p.1: {log_uniform: [100, 5000]}
  K_p.2: {log_uniform: [10, 1000]}
objective:
  metrics: {all/rms_position: 1.0, all/rms_heading: 0.5}
budget: 3
overrides: {simulation.duration: 4}
"""


def one_error_line(capsys, *fragments: str) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("marine-pbc: error: "), err
    assert "Traceback" not in err
    for f in fragments:
        assert f in err, (f, err)
    return err


BAD = [
    # (what is replaced in GOOD, by what, fragments of the one error line)
    ("K_p.0:", "K_x.0:", ("gains.K_x.0", "controller.type pid", "K_p, K_d, K_i")),
    ("K_p.2:", "K_p.3:", ("gains.K_p.3", "diagonal index .0-2")),
    ("[100, 5000]}\n  K_p.1", "[100, 100]}\n  K_p.1", ("gains.K_p.0.log_uniform", "lo < hi")),
    ("[100, 5000]}\n  K_p.1", "[5000, 100]}\n  K_p.1", ("gains.K_p.0.log_uniform", "inverted")),
    ("budget: 3", "budget: 0", ("budget: got 0", "a positive number of trials")),
    ("budget: 3", "budget: -2", ("budget: got -2",)),
    ("all/rms_heading", "all/rms_headin", ("objective.metrics.all/rms_headin",
                                           "did you mean all/rms_heading")),
    # a constraint the parameterisation cannot meet: K_p must be positive definite
    ("K_p.2: {log_uniform: [10, 1000]}", "K_p.2: {uniform: [-10, 1000]}",
     ("gains.K_p.2.uniform", "lo > 0", "positive definite")),
    # partly tuned K_d with no diagonal to take the other entries from
    ("K_p.2:", "K_d.2:", ("gains.K_p.2", "every diagonal entry of K_p")),
    ("K_p.0:", "K_p:", ("gains.K_p.1", "not overlapping gains.K_p")),
    ("controller: {type: pid}", "controller: {type: pidd}", ("controller.type: got 'pidd'",)),
    # roll exists for 6-DOF runs only (the paper scenario is planar)
    ("all/rms_heading", "all/rms_roll", ("objective.metrics.all/rms_roll",)),
]


@pytest.mark.parametrize("old, new, fragments", BAD, ids=[b[1].split(":")[0] + str(i)
                                                           for i, b in enumerate(BAD)])
def test_bad_tuning_file_is_one_line_naming_the_key(tmp_path, capsys, monkeypatch, old, new,
                                                    fragments):
    assert old in GOOD
    (tmp_path / "t.yaml").write_text(GOOD.replace(old, new, 1))
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "t.yaml", "--workers", "1"]) == 2
    one_error_line(capsys, "t.yaml", *fragments)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.yaml"]  # nothing written


def test_ida_pbc_s_gains_cannot_be_tuned_through_zero(tmp_path, capsys, monkeypatch):
    """S22 is tuned as its entries' magnitudes (S22 = -diag): a range reaching 0 or below
    cannot keep S22 + S22ᵀ < 0 and is refused by name."""
    text = GOOD.replace("type: pid", "type: ida_pbc").replace("K_p.0: {log_uniform: [100, 5000]}",
                                                            "S22: {log_uniform: [-10, 10]}")
    text = text.replace("  K_p.1: {log_uniform: [100, 5000]}\n", "").replace(
        "  K_p.2: {log_uniform: [10, 1000]}\n", "")
    (tmp_path / "t.yaml").write_text(text)
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "t.yaml"]) == 2
    one_error_line(capsys, "gains.S22.log_uniform", "S22 + S22ᵀ < 0")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.yaml"]


def test_existing_outputs_need_resume_or_force_and_inputs_are_never_outputs(tmp_path, capsys,
                                                                           monkeypatch):
    (tmp_path / "t.yaml").write_text(GOOD)
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "t.yaml", "--out", "t.yaml"]) == 2
    one_error_line(capsys, "--out", "t.yaml")
    assert main(["tune", "t.yaml", "--workers", "1"]) == 0
    capsys.readouterr()
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert set(before) == {"t.yaml", "t.parquet", "t.optuna.journal", "t.best.yaml"}
    assert main(["tune", "t.yaml", "--workers", "1"]) == 2
    one_error_line(capsys, "--best", "t.best.yaml", "--force")
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    assert main(["tune", "t.yaml", "--workers", "1", "--force"]) == 0
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert after["t.best.yaml"] == before["t.best.yaml"]  # the same trials again


def _tune_argv(path, out, *extra):
    return [sys.executable, "-m", "marine_pbc", "tune", str(path), "--out", str(out),
            "--workers", "1", *extra]


def _env():
    return dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))


RESUME = GOOD.replace("budget: 3", "budget: 10\nstartup_trials: 4").replace(
    "duration: 4", "duration: 30")
"""10 trials of 30 s runs (~0.06 s each): long enough to be killed half-way."""


def test_resume_after_sigkill_gives_the_uninterrupted_result(tmp_path):
    (tmp_path / "t.yaml").write_text(RESUME)
    assert main(_tune_argv(tmp_path / "t.yaml", tmp_path / "whole.parquet")[3:]) == 0
    out = tmp_path / "cut.parquet"
    proc = subprocess.Popen(_tune_argv(tmp_path / "t.yaml", out), env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + SUBPROCESS_TIMEOUT_S
    while time.monotonic() < deadline:  # some trials done, most still to run
        jp = journal_path(out)
        if jp.exists() and len(jp.read_text().splitlines()) >= 4:
            break
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=SUBPROCESS_TIMEOUT_S)
    assert not (tmp_path / "cut.best.yaml").exists()
    assert 3 <= len(journal_path(out).read_text().splitlines()) <= 10  # killed half-way
    resumed = subprocess.run(_tune_argv(tmp_path / "t.yaml", out, "--resume"), env=_env(),
                             capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S)
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming: " in resumed.stderr

    def trials(p):
        return [{k: v for k, v in r.items() if k not in ("wall_time_s", "cpu_time_s")}
                for r in pq.read_table(p).to_pylist()]

    assert trials(out) == trials(tmp_path / "whole.parquet")
    best = (tmp_path / "cut.best.yaml").read_text().replace("cut", "whole")
    assert best == (tmp_path / "whole.best.yaml").read_text()


@pytest.fixture(scope="module")
def tuned_pid(tmp_path_factory):
    d = tmp_path_factory.mktemp("tuned")
    (d / "t.yaml").write_text(GOOD)
    assert main(["tune", str(d / "t.yaml"), "--out", str(d / "t.parquet"), "--workers", "1"]) \
        == 0
    return d / "t.best.yaml"


def test_compare_tuned_runs_the_tuned_gains_and_says_which(tuned_pid, capsys):
    assert main(["compare", "paper_circle", "--duration", "4", "--json", "--tuned",
                 str(tuned_pid)]) == 0
    rows = {r["controller"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["pid"]["gains"] == f"tuned from {tuned_pid}"
    assert rows["ida_pbc"]["gains"] == "scenario" and rows["backstepping"]["gains"] == "default"
    assert main(["compare", "paper_circle", "--duration", "4", "--json"]) == 0
    plain = {r["controller"]: r for r in json.loads(capsys.readouterr().out)}
    assert plain["pid"]["gains"] == "default"
    assert plain["pid"]["rms_position_m"] != rows["pid"]["rms_position_m"]
    assert plain["ida_pbc"]["rms_position_m"] == rows["ida_pbc"]["rms_position_m"]
    # the text table has the column too; a controller only in --tuned is added
    assert main(["compare", "paper_circle", "--duration", "4", "--controllers", "ida_pbc",
                 "--tuned", str(tuned_pid)]) == 0
    text = capsys.readouterr().out
    assert "gains" in text.splitlines()[1] and f"tuned from {tuned_pid}" in text


def test_compare_tuned_refuses_a_file_without_gains(tmp_path, capsys):
    (tmp_path / "t.yaml").write_text(GOOD)
    assert main(["compare", "paper_circle", "--tuned", str(tmp_path / "t.yaml")]) == 2
    one_error_line(capsys, "--tuned", "controller.gains")
    assert main(["compare", "paper_circle", "--tuned", str(tmp_path / "none.yaml")]) == 2
    one_error_line(capsys, "--tuned", "none.yaml")


@pytest.mark.parametrize("startup", [2, 10], ids=["model-sampled", "random-sampled"])
def test_resume_after_a_kill_between_the_writes_of_one_ask(tmp_path, startup):
    """A SIGKILL while Optuna writes a trial's parameters (one journal line each) leaves a
    trial with some of them: resuming samples the missing ones as the uninterrupted ask
    did (same trials, same best). Made here by cutting the journal of a finished tuning
    after the last trial's first parameter (and dropping that trial's rows)."""
    import pyarrow.compute as pc

    text = GOOD.replace("budget: 3", f"budget: 4\nstartup_trials: {startup}")
    (tmp_path / "t.yaml").write_text(text)
    assert main(_tune_argv(tmp_path / "t.yaml", tmp_path / "whole.parquet")[3:]) == 0
    lines = (tmp_path / "whole.optuna.journal").read_text().splitlines(keepends=True)
    ops = [json.loads(line)["op_code"] for line in lines]
    last_create = max(i for i, op in enumerate(ops) if op == 4)  # CREATE_TRIAL
    first_param = ops.index(5, last_create)  # SET_TRIAL_PARAM
    (tmp_path / "cut.optuna.journal").write_text("".join(lines[: first_param + 1]))
    table = pq.read_table(tmp_path / "whole.parquet")
    pq.write_table(table.filter(pc.field("trial") < 3), tmp_path / "cut.parquet")
    assert main(_tune_argv(tmp_path / "t.yaml", tmp_path / "cut.parquet", "--resume")[3:]) == 0

    def trials(p):
        return [{k: v for k, v in r.items() if k not in ("wall_time_s", "cpu_time_s")}
                for r in pq.read_table(p).to_pylist()]

    assert trials(tmp_path / "cut.parquet") == trials(tmp_path / "whole.parquet")


def test_run_tuned_runs_the_best_gains_and_never_writes_over_the_file(tuned_pid, tmp_path,
                                                                      capsys):
    """``run --tuned R.best.yaml``: the block's controller.type and gains replace the
    scenario's (the run's meta says so); the file is an input (never --out), and
    --controller with it is a usage error."""
    from marine_pbc.io.csvfile import read_csv_with_meta

    block = yaml.safe_load(tuned_pid.read_text())["controller"]
    out = tmp_path / "run.csv"
    assert main(["run", "paper_circle", "--duration", "1", "--tuned", str(tuned_pid),
                 "--no-rrd", "--csv", str(out), "-q"]) == 0
    _, meta = read_csv_with_meta(out)
    assert meta["controller_type"] == "pid"
    np.testing.assert_allclose(meta["controller_gains"]["K_p"], block["gains"]["K_p"])
    before = tuned_pid.read_bytes()
    assert main(["run", "paper_circle", "--duration", "1", "--tuned", str(tuned_pid),
                 "--out", str(tuned_pid), "--force", "-q"]) == 2
    assert "tuned gains file" in capsys.readouterr().err
    assert tuned_pid.read_bytes() == before
    assert main(["run", "paper_circle", "--tuned", str(tuned_pid), "--controller", "pd"]) == 2
    assert "--tuned and --controller" in capsys.readouterr().err


def test_six_dof_rows_carry_depth_roll_and_pitch_for_an_objective():
    """A 6-DOF run's study row has ``all/rms_roll`` ... (the summary's attitude statistics),
    so a tuning objective can keep the vehicle level; a planar row has none."""
    from marine_pbc.analysis.metrics import disturbance_windows, summarize
    from marine_pbc.api import load
    from marine_pbc.runner import run_scenario
    from marine_pbc.studies.worker import run_metrics

    sc = load("bluerov2_helix", duration=5.0)
    record = run_scenario(sc).record
    row = run_metrics(record, sc)
    overall = summarize(record, disturbance_windows(sc)).overall
    (rms_z, max_z), (rms_roll, max_roll), (rms_pitch, _) = overall.attitude
    assert row["all/rms_roll"] == rms_roll and row["all/max_roll"] == max_roll
    assert row["all/rms_depth"] == rms_z and row["all/rms_pitch"] == rms_pitch
    planar = load("paper_circle", duration=1.0)
    assert "all/rms_roll" not in run_metrics(run_scenario(planar).record, planar)
