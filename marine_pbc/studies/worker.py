"""One study run in a worker process: scenario in, result row out (never an exception).

The row is a flat mapping of plain Python values (see
:mod:`marine_pbc.studies.results` for the columns); the metrics are computed in
the worker so only a few hundred bytes travel back, and they are bit-identical
whichever engine or worker ran them (same scenario, same seed, same code).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from marine_pbc import __version__
from marine_pbc.analysis.metrics import effort, saturated_any_time
from marine_pbc.errors import SimulationDiverged
from marine_pbc.scenario import Scenario, scenario_from_data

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
    allow_code: bool = False
    """Run a ``controller.type: python`` scenario's code (``sweep --allow-code``)."""

    def scenario(self) -> Scenario:
        """The validated scenario (its text, a YAML dump of ``data``, only with a
        ``runs_dir``: the recordings store it, and dumping costs ~10 ms)."""
        from marine_pbc.studies.spec import scenario_text

        text = scenario_text(self.data) if self.runs_dir is not None else ""
        return scenario_from_data(self.data, self.base_path, text)


def warm() -> None:
    """Import the simulator and load (compiling once per machine, cached) the fast path."""
    from marine_pbc import runner  # noqa: F401
    from marine_pbc.sim import native
    from marine_pbc.sim.native import FastPathUnavailable

    try:
        native.load()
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


SATURATED_ANY = "saturated_time/any"
"""Column: the time during which at least one thruster is saturated [s] (what ``run``,
``compare`` and ``report`` call "saturated [s]"); ``saturated_time/T<j>`` are the
per-thruster times, which overlap, so they do not add up to it."""


def run_metrics(record, scenario: Scenario) -> dict[str, float]:
    """The summary metrics of a run as row columns: those of
    :func:`marine_pbc.analysis.metrics.golden_metrics`, a 6-DOF run's depth, roll and pitch
    statistics (:func:`~marine_pbc.analysis.metrics.attitude_metrics`), ``effort`` and
    :data:`SATURATED_ANY` (the time any thruster is saturated)."""
    from marine_pbc.analysis.metrics import attitude_metrics, golden_metrics

    out = {k: float(v) if not isinstance(v, int) else v
           for k, v in golden_metrics(record, scenario).items()}
    out.update(attitude_metrics(record, scenario))
    out["effort"] = effort(record)
    out[SATURATED_ANY] = saturated_any_time(record)
    return out


def base_row(task: Task) -> dict[str, Any]:
    return {"run": task.index, "seed": task.seed, **task.values}


def failed_row(task: Task, status: str, message: str, wall: float = 0.0) -> dict[str, Any]:
    """The row of a run that produced no metrics."""
    return {**base_row(task), "status": status, "message": " ".join(message.split()),
            "wall_time_s": wall, "simulator": "", "version": __version__}


PENDING_KEY = "_pending_files"
"""Row key (removed by the parent before the row is stored) carrying the run's files
written to temporaries (:class:`marine_pbc.io.safety.PendingOutputs`), which the
parent renames into place after it has recorded the row."""


def execute(task: Task) -> dict[str, Any]:
    """Run one task and return its row; a failure is a row with its status and message.
    With a runs dir, files that cannot be written leave the metrics in the row and say
    why in :data:`~marine_pbc.studies.results.FILES_ERROR`."""
    _maybe_crash(task.index)
    from marine_pbc.runner import run_scenario

    t0, c0 = time.perf_counter(), time.process_time()
    try:
        scenario = task.scenario()
        result = run_scenario(scenario, allow_code=task.allow_code)
        metrics = run_metrics(result.record, scenario)
    except SimulationDiverged as e:
        return failed_row(task, "diverged", str(e), time.perf_counter() - t0)
    except Exception as e:  # noqa: BLE001 - any failure is this run's row, not the study's end
        return failed_row(task, "error", f"{type(e).__name__}: {e}", time.perf_counter() - t0)
    extra: dict[str, Any] = {}
    if task.runs_dir is not None:
        try:
            extra[PENDING_KEY] = _write_run(task, scenario, result)
        except Exception as e:  # noqa: BLE001 - a full disk must not lose the metrics
            reason = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
            extra["files_error"] = " ".join(f"{type(e).__name__}: {reason}".split())
    return {**base_row(task), "status": "ok", "message": "", **extra, **metrics,
            "wall_time_s": time.perf_counter() - t0, "cpu_time_s": time.process_time() - c0,
            "simulator": result.path, "version": __version__}


def run_file_stem(index: int) -> str:
    return f"run-{index:06d}"


RUN_FILE_SUFFIXES = (".rrd", ".csv")
"""The files of each run in a ``--runs-dir``: ``run-NNNNNN.rrd`` and ``run-NNNNNN.csv``."""


def run_files(runs_dir: str | Path, index: int) -> list[Path]:
    base = Path(runs_dir) / run_file_stem(index)
    return [base.with_suffix(s) for s in RUN_FILE_SUFFIXES]


def _write_run(task: Task, scenario: Scenario, result):
    """The run's recording and CSV written to temporaries beside their targets: the
    :class:`~marine_pbc.io.safety.PendingOutputs` to commit (nothing left on error)."""
    from marine_pbc.io.csvfile import write_csv
    from marine_pbc.io.recording import write_recording
    from marine_pbc.io.safety import PendingOutputs

    rrd, csv = run_files(task.runs_dir, task.index)
    record = result.record
    record.meta = {**record.meta, "study_run": task.index, "study_values": task.values}
    pending = PendingOutputs()
    try:
        write_recording(record, pending.temp_path(rrd), scenario_text=scenario.text,
                        vehicle=result.geometry)
        write_csv(record, pending.temp_path(csv))
    except BaseException:
        pending.discard()
        raise
    return pending
