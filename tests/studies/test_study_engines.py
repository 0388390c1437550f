"""Engines: the same rows (bit-identical metrics) on the local pool with 1 and 2 workers and
on a real Dask LocalCluster; diverging runs are rows; a killed worker's runs are retried."""

from __future__ import annotations

import math

import pytest

from marine_pbc.cli.main import main
from marine_pbc.studies.results import read_results
from marine_pbc.studies.worker import CRASH_ENV

# 8 short runs of the paper circle (measurement noise on: the seeds matter), one of
# which diverges (a 1e12 N step at t = 1 s).
STUDY = """
base: paper_circle
seed: 3
grid:
  simulation.duration: [4]
  disturbances[0].start: [1]
  disturbances[0].value: [[100, 200, 20], [1.0e12, 0, 0]]
random:
  n: 4
  seed: 9
  controller.gains.K_d: {uniform: [[0.1, 0.3, 0.05], [0.6, 0.8, 0.3]]}
"""
N_RUNS = 8
DIVERGING = {4, 5, 6, 7}  # grid point 1 (the 1e12 N step), all four draws

VOLATILE = ("wall_time_s", "cpu_time_s")
"""The only columns allowed to differ between engines and worker counts."""


def sweep(tmp_path, name, *extra, study=STUDY):
    p = tmp_path / "study.yaml"
    p.write_text(study)
    out = tmp_path / f"{name}.parquet"
    assert main(["sweep", str(p), "--out", str(out), *extra]) == 0
    rows, meta, _ = read_results(out)
    return rows


def same(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def assert_same_rows(rows_a, rows_b):
    assert [r["run"] for r in rows_a] == [r["run"] for r in rows_b] == list(range(N_RUNS))
    for ra, rb in zip(rows_a, rows_b, strict=True):
        assert set(ra) == set(rb)
        for k in ra:
            if k not in VOLATILE:
                assert same(ra[k], rb[k]), (ra["run"], k, ra[k], rb[k])


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory):
    return sweep(tmp_path_factory.mktemp("w1"), "w1", "--workers", "1")


def test_rows_and_statuses(one_worker):
    rows = one_worker
    assert [r["run"] for r in rows] == list(range(N_RUNS))
    for r in rows:
        if r["run"] in DIVERGING:
            assert r["status"] == "diverged" and "diverged" in r["message"]
            assert r.get("all/rms_position") is None
        else:
            assert r["status"] == "ok" and r["message"] == "" and r["simulator"] == "fast"
            assert r["all/rms_position"] > 0 and r["effort"] > 0
            assert r["samples"] == 401 and r["saturated_time/any"] == 0.0
    assert len({r["seed"] for r in rows}) == N_RUNS


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_local_two_workers_same_rows(one_worker, tmp_path, monkeypatch, method):
    import multiprocessing

    from marine_pbc.studies import engines

    if method not in multiprocessing.get_all_start_methods():
        pytest.skip(f"no {method} start method here")
    monkeypatch.setattr(engines, "start_method", lambda: method)
    assert_same_rows(one_worker, sweep(tmp_path, "w2", "--workers", "2"))


def test_dask_local_cluster_same_rows(one_worker, tmp_path, capfd):
    pytest.importorskip("dask.distributed")
    rows = sweep(tmp_path, "dask", "--engine", "dask", "--workers", "2")
    assert_same_rows(one_worker, rows)
    err = capfd.readouterr().err
    assert "heartbeat" not in err.lower() and "Traceback" not in err


def test_killed_local_worker_runs_are_retried(one_worker, tmp_path, monkeypatch):
    marker = tmp_path / "killed-once"
    monkeypatch.setenv(CRASH_ENV, f"2:{marker}")
    rows = sweep(tmp_path, "killed", "--workers", "2")
    assert marker.exists()  # the worker running run 2 did exit
    assert_same_rows(one_worker, rows)


def test_lost_dask_worker_runs_are_retried(one_worker, tmp_path, monkeypatch):
    pytest.importorskip("dask.distributed")
    marker = tmp_path / "killed-once"
    monkeypatch.setenv(CRASH_ENV, f"1:{marker}")
    rows = sweep(tmp_path, "killed-dask", "--engine", "dask", "--workers", "2")
    assert marker.exists()
    assert_same_rows(one_worker, rows)


def test_a_run_that_always_kills_its_worker_becomes_an_error_row(one_worker, tmp_path,
                                                                 monkeypatch):
    from marine_pbc.studies.engines import MAX_ATTEMPTS

    monkeypatch.setenv(CRASH_ENV, "3:always")
    rows = sweep(tmp_path, "always", "--workers", "2")
    assert [r["run"] for r in rows] == list(range(N_RUNS))
    bad = rows[3]
    assert bad["status"] == "error"
    assert f"died {MAX_ATTEMPTS} times" in bad["message"] and "exit code 17" in bad["message"]
    for r, ref in zip(rows, one_worker, strict=True):
        if r["run"] != 3:
            assert all(same(r[k], ref[k]) for k in ref if k not in VOLATILE)
