"""The Python API (marine_pbc.api): key-path overrides are YAML edits, bad ones are one
line naming the key path, the metrics and files are those of ``marine-pbc run``, and
writing follows run's rules (no input, no existing file without force)."""

from __future__ import annotations

import copy
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml
from helpers.cli import REPO, SUBPROCESS_TIMEOUT_S, run_cli
from helpers.recordings import assert_records_equal

import marine_pbc
from marine_pbc import api
from marine_pbc.errors import OutputError, ScenarioError
from marine_pbc.io.csvfile import read_csv
from marine_pbc.scenario import SCENARIOS_DIR

SHORT_S = 1.0
"""Simulated time of every run here [s]: 100 steps, enough for noise, gains and a
disturbance switched on early to show in the record."""

OVERRIDES = {"controller.gains.K_d": [1.0, 2.0, 0.5], "disturbances[0].start": 0.3,
             "noise.position": 0.05, "seed": 7}
"""Key paths of each kind: a gain, a list item's key, a section's key, a top-level key."""


def _edited_file(tmp_path, name="edited.yaml"):
    """paper_circle.yaml with OVERRIDES typed in by hand (no key-path code involved)."""
    data = yaml.safe_load((SCENARIOS_DIR / "paper_circle.yaml").read_text())
    data = copy.deepcopy(data)
    data["controller"]["gains"]["K_d"] = [1.0, 2.0, 0.5]
    data["disturbances"][0]["start"] = 0.3
    data["noise"]["position"] = 0.05
    data["seed"] = 7
    (tmp_path / "models").symlink_to(REPO / "models")  # the same ../models/ as bundled
    (tmp_path / "sc").mkdir()
    path = tmp_path / "sc" / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def base():
    """paper_circle for SHORT_S, as loaded and run by the API (shared: one run)."""
    return marine_pbc.run(marine_pbc.load("paper_circle", duration=SHORT_S))


@pytest.fixture(scope="module")
def overridden():
    return marine_pbc.run(marine_pbc.load("paper_circle", OVERRIDES, duration=SHORT_S))


def test_the_api_is_re_exported_lazily_and_import_stays_light():
    assert marine_pbc.load is api.load and marine_pbc.run is api.run
    assert marine_pbc.Result is api.Result
    code = ("import sys, marine_pbc; print(sorted(m for m in ('marine_pbc.api', 'numpy') "
            "if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=REPO, timeout=SUBPROCESS_TIMEOUT_S)
    assert r.stdout.strip() == "[]", r.stdout + r.stderr
    with pytest.raises(AttributeError, match="no_such_name"):
        marine_pbc.no_such_name  # noqa: B018


def test_key_path_overrides_give_the_record_of_the_edited_file(tmp_path, base, overridden):
    edited = marine_pbc.run(marine_pbc.load(_edited_file(tmp_path), duration=SHORT_S))
    assert_records_equal(overridden.record, edited.record)
    assert overridden.record.meta == edited.record.meta
    assert overridden.scenario.seed == 7
    # The overrides did change the run (the comparison above could fail).
    assert not np.array_equal(overridden.record.eta, base.record.eta)
    # The stored text is the changed data, so the recording says what ran.
    assert yaml.safe_load(overridden.scenario.text)["controller"]["gains"]["K_d"] == \
        [1.0, 2.0, 0.5]
    assert base.scenario.text == (SCENARIOS_DIR / "paper_circle.yaml").read_text()


def test_numpy_values_are_taken_as_lists(overridden):
    sc = marine_pbc.load("paper_circle", {**OVERRIDES, "controller.gains.K_d":
                                          np.array([1.0, 2.0, 0.5]), "seed": np.int64(7)},
                         duration=SHORT_S)
    assert sc.text == overridden.scenario.text
    assert sc.seed == 7 and type(sc.seed) is int
    np.testing.assert_array_equal(sc.controller.K_d, overridden.scenario.controller.K_d)


def test_same_seed_same_record_and_another_seed_another(base):
    again = marine_pbc.run(marine_pbc.load("paper_circle", duration=SHORT_S, seed=1))
    assert_records_equal(base.record, again.record)
    other = marine_pbc.run(marine_pbc.load("paper_circle", duration=SHORT_S, seed=2))
    assert not np.array_equal(base.record.eta, other.record.eta)  # the noise is seeded


@pytest.mark.parametrize("kwargs,key", [
    ({"overrides": {"controller.gains.K_d": [-1, 1, 1]}}, "controller.gains.K_d"),
    ({"overrides": {"controller.gains.K_dd": [1, 1, 1]}}, "controller.gains.K_dd"),
    ({"overrides": {"reference.radius": {1, 2}}}, "reference.radius"),
    ({"overrides": {"disturbances[5].value": [1, 1, 1]}}, "disturbances[5].value"),
    ({"overrides": {"controller..K_d": 1}}, "controller..K_d"),
    ({"overrides": {"seed": "seven"}}, "seed"),
    ({"overrides": {"simulation.dt": 0}}, "simulation.dt"),
    ({"overrides": [("seed", 1)]}, "overrides"),
    ({"seed": -1}, "seed"),
    ({"duration": 0.005}, "simulation.duration"),
    ({"controller": "lqr"}, "controller"),
])
def test_a_bad_override_is_one_line_naming_its_key_path(kwargs, key):
    with pytest.raises(ScenarioError) as info:
        marine_pbc.load("paper_circle", **kwargs)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{key}"), message
    assert "expected" in message


def test_a_missing_scenario_names_the_closest_bundled_one():
    with pytest.raises(ScenarioError, match="did you mean 'paper_circle'"):
        marine_pbc.load("paper_circl")


def test_controller_keyword_is_run_dash_dash_controller():
    sc = marine_pbc.load("paper_circle", controller="pid", duration=SHORT_S)
    assert sc.controller.type == "pid"


def test_summary_metrics_and_record_are_those_of_marine_pbc_run(tmp_path):
    """``marine-pbc run`` on the same scenario prints the same summary (bar the wall
    time) and writes the same record (its CSV, bit for bit)."""
    r = run_cli("run", "paper_circle", "--duration", str(SHORT_S), "--seed", "3", "--no-rrd",
                "--csv", "cli.csv", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    res = marine_pbc.run(marine_pbc.load("paper_circle", duration=SHORT_S, seed=3))
    printed = [ln for ln in r.stdout.splitlines() if not ln.startswith(("wall time", "wrote"))]
    ours = [ln for ln in res.summary().splitlines() if not ln.startswith("wall time")]
    assert printed == ours
    assert any(ln.startswith("wall time") for ln in res.summary().splitlines())
    # The numbers printed are the API's metrics.
    row = next(ln for ln in r.stdout.splitlines() if ln.startswith("all "))
    rms, peak = (float(x) for x in row.split()[1:3])
    assert rms == round(res.metrics["rms_position_m"], 4)
    assert peak == round(res.metrics["max_position_m"], 4)
    assert res.metrics["rms_position_m"] == res.stats.overall.rms_position
    assert res.golden_metrics()["all/rms_position"] == res.metrics["rms_position_m"]
    res.write(csv=tmp_path / "api.csv")
    cli_cols, api_cols = read_csv(tmp_path / "cli.csv"), read_csv(tmp_path / "api.csv")
    assert cli_cols.keys() == api_cols.keys()
    for name in cli_cols:
        np.testing.assert_array_equal(cli_cols[name], api_cols[name], err_msg=name)


def test_write_refuses_an_existing_file_without_force_and_any_input(tmp_path, base):
    rrd, csv = tmp_path / "run.rrd", tmp_path / "run.csv"
    assert base.write(rrd=rrd, csv=str(csv)) == [rrd, csv]
    before = rrd.read_bytes(), csv.read_bytes()
    for kwargs, option in (({"rrd": rrd}, "rrd"), ({"csv": csv}, "csv")):
        with pytest.raises(OutputError) as info:
            base.write(**kwargs)
        assert str(info.value).startswith(f"{option}:") and "\n" not in str(info.value)
    assert (rrd.read_bytes(), csv.read_bytes()) == before
    assert base.write(rrd=rrd, force=True) == [rrd]
    np.testing.assert_array_equal(read_csv(csv)["t"], base.record.t)

    own = tmp_path / "own.yaml"  # a scenario of the user's: never an output, even forced
    own.write_text((SCENARIOS_DIR / "paper_circle.yaml").read_text()
                   .replace("../models/", f"{REPO}/models/"))
    res = marine_pbc.run(marine_pbc.load(own, duration=SHORT_S))
    text = own.read_text()
    model = res.scenario.model.path
    model_bytes = model.read_bytes()
    for kwargs in ({"csv": own}, {"rrd": model}, {"rrd": tmp_path / "a", "csv": own}):
        with pytest.raises(OutputError, match="input|scenario|model"):
            res.write(**kwargs, force=True)
    assert own.read_text() == text and model.read_bytes() == model_bytes
    assert not (tmp_path / "a").exists()  # checked before anything is written
    with pytest.raises(OutputError, match="same file"):
        res.write(rrd=tmp_path / "x", csv=tmp_path / "x")
    with pytest.raises(OutputError, match="rrd= and/or csv="):
        res.write()


def test_run_takes_a_file_and_reports_the_simulator(tmp_path, base):
    short = tmp_path / "short.yaml"
    short.write_text((SCENARIOS_DIR / "paper_circle.yaml").read_text()
                     .replace("../models/", f"{REPO}/models/")
                     .replace("duration: 150.0", f"duration: {SHORT_S}"))
    clean = marine_pbc.run(str(short), fast=False)
    assert clean.simulator == "clean" and "fast=False" in clean.reason
    assert clean.summary().splitlines()[-1] == f"simulator: clean ({clean.reason})"
    assert base.simulator == "fast" and base.reason is None
    assert base.summary().splitlines()[-1] == "simulator: fast"
    assert clean.record.t[-1] == pytest.approx(SHORT_S)


def test_the_readme_python_block_runs(tmp_path):
    """The README's "Python API" code block, run as written in a fresh directory."""
    text = (REPO / "README.md").read_text()
    start = text.index("\n## Python API\n")
    section = text[start:text.index("\n## ", start + 1)]
    block = re.findall(r"```python\n(.*?)```", section, flags=re.S)[0]  # the section's first
    r = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, capture_output=True,
                       text=True, timeout=SUBPROCESS_TIMEOUT_S)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("paper_circle: 3 DOF, 5 s, circle reference, seed 3\n")
    assert (tmp_path / "kd.rrd").is_file() and (tmp_path / "kd.csv").is_file()


def test_the_example_script_prints_one_row_per_gain():
    """scripts/api_example.py (short runs): one row per K_d factor, through the API; a
    larger K_d tracks better on the circle (the error the script reports can change)."""
    r = subprocess.run([sys.executable, str(REPO / "scripts" / "api_example.py"),
                        "--duration", "5", "--scale", "0.5", "2"], cwd=REPO,
                       capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S)
    assert r.returncode == 0, r.stderr
    rows = r.stdout.splitlines()[2:]
    assert len(rows) == 2 and all(row.endswith("fast") for row in rows)
    rms = [float(row.split()[-3]) for row in rows]
    assert rms[1] < rms[0]
    expected = marine_pbc.run(marine_pbc.load(
        "paper_circle", {"controller.gains.K_d": [0.6, 1.0, 0.2]}, duration=5.0))
    assert rms[1] == round(expected.metrics["rms_position_m"], 4)
