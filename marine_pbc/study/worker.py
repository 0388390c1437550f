"""One study run in a worker process: scenario in, result row out (never an exception).

The row is a flat mapping of plain Python values (see
:mod:`marine_pbc.study.results` for the columns); the metrics are computed in
the worker so only a few hundred bytes travel back, and they are bit-identical
whichever engine or worker ran them (same scenario, same seed, same code).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..errors import SimulationDiverged
from ..scenario import Scenario, scenario_from_data

CRASH_ENV = "_MARINE_PBC_STUDY_CRASH"
"""Test-only hook: ``"INDEX:MARKER"`` makes the worker process running run
INDEX exit at once (``os._exit``), the first time only (it creates the file
MARKER first; a retried run finds it and runs normally); ``"INDEX:always"``
exits every time. Used by the tests to kill a worker mid-study."""

STATUSES = ("ok", "diverged", "error")


@dataclass(frozen=True)
class Task:
    """What a worker needs for one run."""

    index: int
    seed: int
    values: dict[str, Any]
    data: dict
    """The resolved scenario data, validated again in the worker (a Scenario holds
    read-only mappings that do not pickle; the data are small and plain)."""
    base_path: str
    runs_dir: str | None = None

    def scenario(self) -> Scenario:
        """The validated scenario (its text, a YAML dump of ``data``, only with a
        ``runs_dir``: the recordings store it, and dumping costs ~10 ms)."""
        from .spec import scenario_text

        text = scenario_text(self.data) if self.runs_dir is not None else ""
        return scenario_from_data(self.data, self.base_path, text)


def warm() -> None:
    """Import the simulator and load (compiling once per machine, cached) the fast path."""
    from .. import runner  # noqa: F401
    from ..adapter import _native
    from ..adapter._native import FastPathUnavailable

    try:
        _native.load()
    except FastPathUnavailable:
        pass  # runs use the clean path; RunResult.path says why


def _maybe_crash(index: int) -> None:
    spec = os.environ.get(CRASH_ENV)
    if not spec:
        return
    target, _, marker = spec.partition(":")
    if str(index) != target:
        return
    if marker == "always":
        os._exit(17)
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.close(fd)
    os._exit(17)


def effort(record) -> float:
    """Control effort ∫‖τc‖² dt ≈ Σ_k ‖τc[k]‖² (t[k+1] − t[k]) [N² s] (each sample
    stands for the step that follows it, as for the saturated time)."""
    t = np.asarray(record.t, float)
    if t.size < 2:
        return 0.0
    sq = np.sum(np.asarray(record.tau_c, float) ** 2, axis=1)
    return float(np.sum(sq[:-1] * np.diff(t)))


def run_metrics(record, scenario: Scenario) -> dict[str, float]:
    """The summary metrics of a run as row columns: those of
    :func:`marine_pbc.metrics.golden_metrics` plus ``effort`` and
    ``saturated_time/total`` (summed over thrusters)."""
    from ..metrics import golden_metrics

    out = {k: float(v) if not isinstance(v, int) else v
           for k, v in golden_metrics(record, scenario).items()}
    out["effort"] = effort(record)
    out["saturated_time/total"] = math.fsum(v for k, v in out.items()
                                            if k.startswith("saturated_time/T"))
    return out


def base_row(task: Task) -> dict[str, Any]:
    return {"run": task.index, "seed": task.seed, **task.values}


def failed_row(task: Task, status: str, message: str, wall: float = 0.0) -> dict[str, Any]:
    """The row of a run that produced no metrics."""
    return {**base_row(task), "status": status, "message": " ".join(message.split()),
            "wall_time_s": wall, "simulator": "", "version": __version__}


def execute(task: Task) -> dict[str, Any]:
    """Run one task and return its row; a failure is a row with its status and message."""
    _maybe_crash(task.index)
    from ..runner import run_scenario

    t0, c0 = time.perf_counter(), time.process_time()
    try:
        scenario = task.scenario()
        result = run_scenario(scenario)
        metrics = run_metrics(result.record, scenario)
        if task.runs_dir is not None:
            _write_run(task, scenario, result)
    except SimulationDiverged as e:
        return failed_row(task, "diverged", str(e), time.perf_counter() - t0)
    except Exception as e:  # noqa: BLE001 - any failure is this run's row, not the study's end
        return failed_row(task, "error", f"{type(e).__name__}: {e}", time.perf_counter() - t0)
    return {**base_row(task), "status": "ok", "message": "", **metrics,
            "wall_time_s": time.perf_counter() - t0, "cpu_time_s": time.process_time() - c0,
            "simulator": result.path, "version": __version__}


def run_file_stem(index: int) -> str:
    return f"run-{index:06d}"


def _write_run(task: Task, scenario: Scenario, result) -> None:
    from ..export import write_csv
    from ..recording import write_recording

    base = Path(task.runs_dir) / run_file_stem(task.index)
    record = result.record
    record.meta = {**record.meta, "study_run": task.index, "study_values": task.values}
    write_recording(record, base.with_suffix(".rrd"), scenario_text=scenario.text,
                    vehicle=result.geometry)
    write_csv(record, base.with_suffix(".csv"))
