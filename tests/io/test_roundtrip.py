"""Round trip of a real run: simulator arrays → ``.rrd`` / CSV → arrays, and determinism.

A short ``paper_circle`` run (measurement noise on, :data:`SHORT_RUN_S` of
simulated time) is made in-process with :func:`marine_pbc.runner.run_scenario`
and from the CLI (subprocesses, with ``--csv``):

- the series logged in the ``.rrd`` equal the simulator's arrays exactly,
  both for the in-process record written here and for the CLI's recording of
  the same scenario and seed, and the CSV equals both;
- the same scenario and seed twice give identical logged series; another
  seed (``--seed``) gives other noise, hence other errors, on the same
  reference;
- the recording stores the scenario text and the package version, and its
  meta the seed and duration actually used, with the command-line overrides
  named.

Everything is compared exactly (:data:`EXACT`): every series is stored as
float64 (``rr.Scalars``) and the CSV holds ``repr``-exact numbers.
"""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from helpers.paths import REPO

from marine_pbc import __version__
from marine_pbc.io.csvfile import csv_columns, read_csv
from marine_pbc.io.recording import (
    read_recording,
    record_from_recording,
    series_layout,
    write_recording,
)
from marine_pbc.record import RunRecord
from marine_pbc.runner import run_scenario
from marine_pbc.scenario import SCENARIOS_DIR, load_scenario, with_overrides

ROOT = REPO
SCENARIO = SCENARIOS_DIR / "paper_circle.yaml"

SHORT_RUN_S = 10.0
"""Simulated time: 1000 steps with noise, long enough for the noise to move
the trajectory well above rounding, short enough to run in ~1 s."""

OTHER_SEED = 2
"""A seed different from the scenario's (``seed: 1``)."""

EXACT = 0.0
"""Tolerance of every comparison here: none. All series are float64 end to
end (simulator → ``rr.Scalars`` float64 → numpy; CSV numbers written with
``repr`` precision), and runs are deterministic."""

MIN_NOISE_EFFECT = 1e-6
"""Another seed must change the pose error by more than this [m] somewhere:
the position noise σ is 2 cm, so the effect is orders above it."""

SUBPROCESS_TIMEOUT_S = 300

# CLI runs: name -> extra arguments (all get --out NAME.rrd --duration SHORT_RUN_S -q).
CLI_RUNS = {
    "a": ["--csv", "a.csv"],
    "b": [],
    "other_seed": ["--seed", str(OTHER_SEED)],
}


def _cli(workdir: Path, name: str, extra: list[str]) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    argv = [sys.executable, "-m", "marine_pbc", "run", str(SCENARIO), "--out", f"{name}.rrd",
            "--duration", str(SHORT_RUN_S), "--quiet", *extra]
    return subprocess.run(argv, cwd=workdir, env=env, capture_output=True, text=True,
                          timeout=SUBPROCESS_TIMEOUT_S)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The in-process result and the CLI outputs (run in parallel with it)."""
    workdir = tmp_path_factory.mktemp("roundtrip")
    with ThreadPoolExecutor(max_workers=2) as pool:
        procs = {name: pool.submit(_cli, workdir, name, extra)
                 for name, extra in CLI_RUNS.items()}
        scenario = with_overrides(load_scenario(SCENARIO), duration=SHORT_RUN_S)
        result = run_scenario(scenario)
        for name, fut in procs.items():
            p = fut.result()
            assert p.returncode == 0, f"CLI run {name} failed: {p.stderr}"
            assert p.stdout == "" and p.stderr == "", (p.stdout, p.stderr)
    return {"dir": workdir, "scenario": scenario, "result": result}


def assert_records_equal(a: RunRecord, b: RunRecord) -> None:
    assert (a.n, a.m) == (b.n, b.m)
    for attr in RunRecord.SERIES:
        x, y = np.asarray(getattr(a, attr)), np.asarray(getattr(b, attr))
        assert x.shape == y.shape, attr
        assert np.array_equal(x, y), f"{attr}: max |diff| {np.max(np.abs(x - y))}"


def assert_series_equal_record(path: Path, record: RunRecord) -> None:
    """Every logged entity of ``path`` equals the record column it was written from."""
    rec = read_recording(path)
    layout = series_layout(record.n, record.m)
    assert set(rec.series) == {e for e, _, _ in layout if e != "time/t"}
    assert np.array_equal(rec.t, record.t)
    assert np.array_equal(rec.sim_time_ns, np.rint(np.asarray(record.t) * 1e9).astype(np.int64))
    for entity, attr, col in layout:
        want = np.asarray(getattr(record, attr), dtype=np.float64)
        want = want if col is None else want[:, col]
        got = rec.t if entity == "time/t" else rec[entity]
        assert got.dtype == np.float64, entity
        np.testing.assert_allclose(got, want, rtol=EXACT, atol=EXACT, err_msg=entity)


def test_run_is_full_length_and_noisy(runs):
    rec = runs["result"].record
    steps = round(SHORT_RUN_S / runs["scenario"].simulation.dt)
    assert rec.length == len(rec.t) == steps + 1
    assert rec.t[0] == 0.0 and rec.t[-1] == pytest.approx(SHORT_RUN_S)
    assert runs["scenario"].noise is not None and not runs["scenario"].noise.is_zero


def test_in_process_record_round_trips_through_rrd(runs, tmp_path):
    record = runs["result"].record
    path = write_recording(record, tmp_path / "inproc.rrd", scenario_text=SCENARIO.read_text(),
                           vehicle=runs["result"].geometry)
    assert_series_equal_record(path, record)
    back = record_from_recording(path)
    assert_records_equal(back, record)


def test_cli_recording_equals_simulator_arrays(runs):
    """The CLI's recording of the same scenario and seed holds the simulator's arrays."""
    assert_series_equal_record(runs["dir"] / "a.rrd", runs["result"].record)
    assert_records_equal(record_from_recording(runs["dir"] / "a.rrd"), runs["result"].record)


def test_csv_equals_simulator_arrays_and_recording(runs):
    record = runs["result"].record
    n, m = record.n, record.m
    table = read_csv(runs["dir"] / "a.csv")
    assert list(table) == csv_columns(n, m)
    back = record_from_recording(runs["dir"] / "a.rrd")
    pose, vel = record.pose_names, record.velocity_names
    expected = {"t": ("t", None)}
    for i, p in enumerate(pose):
        expected |= {p: ("eta", i), f"{p}_ref": ("eta_ref", i), f"e_{p}": ("error", i)}
    for i, v in enumerate(vel):
        expected |= {v: ("nu", i), f"tau_{v}": ("tau_c", i), f"taud_{v}": ("tau_d", i),
                     f"zeta_{i + 1}": ("zeta", i)}
    expected |= {"Hd": ("Hd", None)}
    expected |= {f"thrust_{j + 1}": ("thrust", j) for j in range(m)}
    expected |= {f"cmd_{j + 1}": ("command", j) for j in range(m)}
    assert set(expected) == set(table)
    for column, (attr, col) in expected.items():
        for source in (record, back):
            want = np.asarray(getattr(source, attr))
            want = want if col is None else want[:, col]
            np.testing.assert_allclose(table[column], want, rtol=EXACT, atol=EXACT,
                                       err_msg=column)


def test_same_seed_twice_identical_series(runs):
    a = read_recording(runs["dir"] / "a.rrd")
    b = read_recording(runs["dir"] / "b.rrd")
    assert np.array_equal(a.t, b.t) and np.array_equal(a.sim_time_ns, b.sim_time_ns)
    assert set(a.series) == set(b.series)
    for entity in a.series:
        assert np.array_equal(a[entity], b[entity]), entity
    assert a.meta == b.meta and a.scenario_text == b.scenario_text
    assert a.recording_id == b.recording_id  # uuid5 of application id, scenario text, meta


def test_other_seed_other_noise_same_reference(runs):
    a = read_recording(runs["dir"] / "a.rrd")
    c = read_recording(runs["dir"] / "other_seed.rrd")
    assert np.array_equal(a.t, c.t)
    record = runs["result"].record
    for p in record.pose_names:
        assert np.array_equal(a[f"reference/{p}"], c[f"reference/{p}"]), p
    position = [f"error/{p}" for p in record.pose_names[: 2 if record.n == 3 else 3]]
    for entity in [*position, f"error/{record.pose_names[-1]}"]:
        assert not np.array_equal(a[entity], c[entity]), entity
    diff = max(np.max(np.abs(a[e] - c[e])) for e in position)
    assert diff > MIN_NOISE_EFFECT
    assert not np.array_equal(a["tau_c/u"], c["tau_c/u"])
    assert a.recording_id != c.recording_id


def test_recording_stores_scenario_version_and_values_used(runs):
    text = SCENARIO.read_text(encoding="utf-8")
    file_scenario = load_scenario(SCENARIO)
    assert file_scenario.seed != OTHER_SEED
    assert file_scenario.simulation.duration != SHORT_RUN_S

    a = read_recording(runs["dir"] / "a.rrd")
    assert a.scenario_text == text  # the file as written ...
    assert a.version == __version__ and a.meta["marine_pbc_version"] == __version__
    assert a.meta["scenario"] == file_scenario.name
    # ... and the meta the values used, with the command-line overrides named.
    assert a.meta["seed"] == file_scenario.seed
    assert a.meta["duration"] == SHORT_RUN_S
    assert a.meta["overrides"] == {"duration": SHORT_RUN_S}
    assert a.meta["dt"] == file_scenario.simulation.dt

    c = read_recording(runs["dir"] / "other_seed.rrd")
    assert c.scenario_text == text
    assert c.meta["seed"] == OTHER_SEED and c.meta["duration"] == SHORT_RUN_S
    assert c.meta["overrides"] == {"seed": OTHER_SEED, "duration": SHORT_RUN_S}

    # The in-process run's own meta (from runner.run_meta) also carries the values used.
    meta = runs["result"].record.meta
    assert meta["seed"] == file_scenario.seed and meta["duration"] == SHORT_RUN_S
