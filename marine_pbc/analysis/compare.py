"""``marine-pbc compare``: scenarios run under several controllers, side by side.

Every run uses the scenario as written except ``controller.type`` (and, for a controller
the scenario does not configure, its tuned default gains; with ``--tuned FILE`` the
controller block of a ``marine-pbc tune`` result; the ``gains`` column and JSON key say
which: ``default``, ``scenario`` or ``tuned from FILE``): the same vehicle, design
model, thrusters, allocation, seed (so the same noise draws), disturbances and current.
The table holds RMS / max position and heading error overall and per disturbance window
(:func:`marine_pbc.analysis.metrics.disturbance_windows`) with the settling time after each
switch (:func:`settling_time`), the control effort ∫‖τc‖² dt
(:func:`marine_pbc.analysis.metrics.effort`), the time any thruster was saturated and which
simulator ran.  ``--json`` prints a list of objects, one per run, with ``controller``,
``scenario``, ``status`` (``"ok"`` / ``"failed"``), ``error`` (``null``, or the failure in
one line), ``simulator`` (null if failed), snake_case metrics with their units; each of
its ``windows`` has ``settling_s`` and ``settled``: ``null`` for the first window (no
switch at its start), else ``true`` (``settling_s`` is the time) or ``false`` (not
settled, ``settling_s`` null).

``--seed N`` and ``--duration S`` override the scenario's seed and duration for every run
(validated as ``run`` does; the records' meta then has ``overrides``); ``-q`` prints nothing
on success.

Every run is attempted: one that fails while running (:class:`SimulationError`, among
them :class:`SimulationDiverged`, or :class:`SingularityError`: a result, not a user
error) becomes a row with status ``failed``, its reason and null metrics, and the command
exits 1 after printing the table; any other error (bad input) aborts with exit 2.
``--csv-dir DIR`` (an existing directory; ``--csv`` is a deprecated alias) writes one CSV
per successful run and ``--out
FILE.rrd`` one rerun recording holding every successful run under
``runs/<scenario>/<controller>`` with a blueprint overlaying their paths, errors and
effort (:mod:`marine_pbc.io.recording.multi`; none if every run failed); a failed run writes
nothing and leaves a file of its name as it was.  All outputs are renamed into place
together or none, never replacing an input or, without ``--force``, an existing file.
"""

from __future__ import annotations

import argparse
import copy
import math
from pathlib import Path
from typing import Any

from marine_pbc.control.registry import CONTROLLER_TYPES, CONTROLLERS
from marine_pbc.errors import OutputError, ScenarioError, SimulationError, SingularityError

DEFAULT_CONTROLLERS = "ida_pbc,pid,backstepping"


def parse_controllers(text: str) -> list[str]:
    """``--controllers``: comma-separated, each of CONTROLLER_TYPES, no empty item, no
    repeats (``'pid,,backstepping'`` and ``''`` are refused alike)."""
    from marine_pbc.errors import short_repr

    names = [s.strip() for s in text.split(",")]
    seen = [s for s in dict.fromkeys(names) if s]
    problems = [*(["an empty item"] if "" in names else []),
                *(f"unknown {s!r}" for s in seen if s not in CONTROLLER_TYPES),
                *(f"{s!r} repeated" for s in seen if names.count(s) > 1)]
    if problems:
        raise argparse.ArgumentTypeError(
            f"got {short_repr(text)} ({', '.join(problems)}), expected distinct names among "
            f"{', '.join(CONTROLLER_TYPES)} separated by commas")
    return names


def variant_data(data: dict, kind: str, tuned: dict | None = None) -> dict:
    """The scenario data with ``controller.type = kind``; the controller gets its tuned
    default gains (IDA-PBC: :func:`marine_pbc.control.ida_pbc_tuned.tuned_gains`) unless the
    scenario already is of that type.  With ``tuned`` (the ``controller:`` block of a
    ``marine-pbc tune`` result, :func:`read_tuned`) its keys (type, gains, settings such as
    mode) replace the scenario's; the scenario's other controller keys (its design model,
    ...) stay.  Raises :class:`ScenarioError` for a controller without tuned defaults (none
    of the bundled ones) of another type than the scenario's."""
    out = copy.deepcopy(data)
    ctrl = out.get("controller")
    if not isinstance(ctrl, dict):
        return out  # the scenario's own validation names the problem
    own = ctrl.get("type", "ida_pbc")
    if tuned is not None:
        ctrl.pop("gains", None)
        ctrl.update(copy.deepcopy(tuned))
        return out
    if own == kind:
        return out
    if not CONTROLLERS.get(kind, "--controllers").tuned:  # its gains cannot be made up
        raise ScenarioError("controller.type", own,
                            f"a {kind} scenario (with its controller."
                            f"{'entry' if kind == 'python' else 'gains'}) to compare {kind} "
                            "against it")
    ctrl["type"] = kind
    ctrl["gains"] = {}
    ctrl.pop("entry", None)  # a python scenario's own keys (controller.type: python)
    ctrl.pop("params", None)
    return out


def gains_source(data: dict, kind: str, tuned_file: str | None = None) -> str:
    """Which gains a row's run used: ``tuned from FILE``, ``scenario`` (the scenario is of
    that controller type: its ``controller.gains``, any left out tuned by default) or
    ``default`` (the controller's tuned defaults on the design model)."""
    if tuned_file is not None:
        return f"tuned from {tuned_file}"
    ctrl = data.get("controller") if isinstance(data, dict) else None
    own = ctrl.get("type", "ida_pbc") if isinstance(ctrl, dict) else None
    return "scenario" if own == kind and ctrl.get("gains") else "default"


def read_tuned(path: str) -> tuple[str, dict]:
    """``(controller type, controller block)`` of a ``--tuned`` file: YAML with a
    ``controller:`` mapping naming its ``type`` (what ``marine-pbc tune`` writes as its
    best gains) and its ``gains``; a bad file is a
    :class:`~marine_pbc.errors.StudyError` naming ``--tuned`` and the file."""
    from marine_pbc.errors import StudyError, short_repr
    from marine_pbc.scenario.loader import read_scenario_data

    try:
        data, _ = read_scenario_data(path)
    except ScenarioError as e:
        raise StudyError(f"--tuned: {e}") from None
    ctrl = data.get("controller") if isinstance(data, dict) else None
    if not isinstance(ctrl, dict):
        raise StudyError(f"--tuned: {path}: controller: got {short_repr(ctrl)}, expected a "
                         "controller: mapping (the best gains marine-pbc tune writes)")
    kind = ctrl.get("type")
    if kind not in CONTROLLER_TYPES:
        raise StudyError(f"--tuned: {path}: controller.type: got {short_repr(kind)}, expected "
                         f"one of {', '.join(CONTROLLER_TYPES)}")
    if not isinstance(ctrl.get("gains"), dict) or not ctrl["gains"]:
        raise StudyError(f"--tuned: {path}: controller.gains: got "
                         f"{short_repr(ctrl.get('gains'))}, expected the tuned gains (a "
                         "mapping; the --best file of marine-pbc tune, not its tuning file)")
    return kind, ctrl


RUN_FAILURES = (SimulationError, SingularityError)
"""What makes a run a failed row instead of aborting the comparison: the run's result
(a callback error, divergence, the pitch singularity), not a user error."""

METRIC_KEYS = ("rms_position_m", "max_position_m", "rms_heading_deg", "max_heading_deg")
RUN_KEYS = (*METRIC_KEYS, "final_position_m", "effort_N2s", "saturated_s")
"""The error metrics overall and per window, and every metric of a row besides
``windows`` (a failed run has them all NaN, null in JSON)."""

SETTLE_BAND_M = 0.05
"""Settling band [m]: after a disturbance switches (a window's start t₀ > 0), the settling
time is the time from t₀ until the position error enters ‖e‖ ≤ this and stays there to the
window's end (NaN if it is outside at the end; 0 if it never leaves).  An absolute band
(5 cm, the order of the paper's steady errors with noise), the same for every controller,
so a controller that keeps an offset above it does not settle."""


def settling_time(t, pos, start: float, end: float, band: float = SETTLE_BAND_M) -> float:
    """Settling time [s] in the window [start, end] (see :data:`SETTLE_BAND_M`)."""
    import numpy as np

    from marine_pbc.analysis.series import time_slack

    sel = np.flatnonzero((t >= start - time_slack(start)) & (t <= end + time_slack(end)))
    if sel.size == 0:
        return math.nan
    outside = np.flatnonzero(pos[sel] > band)
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == sel.size - 1:
        return math.nan
    return float(t[sel[last + 1]] - start)


def settling(t, pos, w) -> dict[str, Any]:
    """``settling_s`` and ``settled`` of window ``w``: ``settled`` is None when nothing
    switches at its start (the first window, t₀ = 0) or it has no samples, else whether
    the error settled (``settling_s`` is then the time, else NaN)."""
    if w.start <= 0 or w.samples == 0:
        return {"settling_s": math.nan, "settled": None}
    ts = settling_time(t, pos, w.start, w.end)
    return {"settling_s": ts, "settled": math.isfinite(ts)}


def run_metrics(record, scenario) -> dict[str, Any]:
    """The table's metrics of one run (SI units but headings in degrees, named with units)."""
    import numpy as np

    from marine_pbc.analysis.metrics import (
        disturbance_windows,
        effort,
        position_error_norm,
        saturated_any_time,
        summarize,
    )

    s = summarize(record, disturbance_windows(scenario))
    t = np.asarray(record.t, float)
    saturated_s = saturated_any_time(record)
    pos = position_error_norm(record)

    def win(w) -> dict[str, Any]:
        return {"window": w.label, "start_s": w.start, "end_s": w.end,
                "rms_position_m": w.rms_position, "max_position_m": w.max_position,
                "rms_heading_deg": math.degrees(w.rms_heading),
                "max_heading_deg": math.degrees(w.max_heading),
                **settling(t, pos, w)}

    overall = win(s.overall)
    return {**{k: v for k, v in overall.items()
               if k not in ("window", "start_s", "end_s", "settling_s", "settled")},
            "final_position_m": s.final_position_error,
            "effort_N2s": effort(record), "saturated_s": saturated_s,
            "windows": [win(w) for w in s.windows if w.label != "all"]}


def compare(scenario_path: str, controllers: list[str], *, notify=None, adjust=None,
            overrides: dict[str, Any] | None = None, allow_code: bool = False,
            tuned: dict[str, tuple[str, dict]] | None = None) -> list[dict]:
    """Run the scenario once per controller; returns the rows (dicts) and keeps each run's
    record and geometry under the private keys ``_record``, ``_geometry``, ``_text``.

    ``adjust(scenario) -> scenario`` is applied to every variant before any run (``--seed``,
    ``--duration``); ``overrides``, when given, is stored as the records' ``overrides`` meta
    (as ``run`` does); ``allow_code``: run ``controller.type: python`` (its code), else
    refused before any run (:func:`marine_pbc.control.python_entry.check_allowed`);
    ``tuned`` maps a controller type to ``(file, controller block)`` (``--tuned``): that
    controller runs with those gains. Each row's ``gains`` says which gains it used
    (:func:`gains_source`)."""
    import dataclasses

    from marine_pbc.control.python_entry import check_allowed
    from marine_pbc.errors import StudyError
    from marine_pbc.runner import run_scenario
    from marine_pbc.scenario.loader import read_scenario_data, scenario_from_data

    tuned = tuned or {}
    data, text = read_scenario_data(scenario_path)
    scenarios, sources = [], []
    for k in controllers:  # all validated before any run
        file, block = tuned.get(k, (None, None))
        try:
            scenarios.append(scenario_from_data(variant_data(data, k, block), scenario_path,
                                                text))
        except ScenarioError as e:
            if file is None:
                raise
            raise StudyError(f"--tuned: {file} on {scenario_path}: {e}") from None
        sources.append(gains_source(data, k, file))
    if adjust is not None:
        scenarios = [adjust(sc) for sc in scenarios]
    for sc in scenarios:
        check_allowed(sc.controller, allow_code=allow_code)
    rows = []
    for kind, sc, source in zip(controllers, scenarios, sources, strict=True):
        try:
            res = run_scenario(sc, notify=notify, allow_code=allow_code)
        except RUN_FAILURES as e:
            rows.append({**failed_row(kind, sc, e), "gains": source})
            continue
        record = res.record
        if overrides:
            record = dataclasses.replace(record, meta={**record.meta, "overrides": overrides})
        rows.append({"controller": kind, "scenario": sc.name, "status": "ok", "error": None,
                     "simulator": "fast" if res.reason is None else "clean",
                     **run_metrics(record, sc), "gains": source,
                     "_record": record, "_geometry": res.geometry, "_text": sc.text})
    return rows


def failed_row(kind: str, scenario, exc: Exception) -> dict[str, Any]:
    """The row of a run that raised ``exc`` (:data:`RUN_FAILURES`): status ``failed``, the
    message in one line, no simulator, every metric NaN, the scenario's windows."""
    from marine_pbc.analysis.metrics import disturbance_windows

    nan = math.nan
    return {"controller": kind, "scenario": scenario.name, "status": "failed",
            "error": " ".join(str(exc).split()) or type(exc).__name__, "simulator": None,
            **dict.fromkeys(RUN_KEYS, nan),
            "windows": [{"window": label, "start_s": a, "end_s": b,
                         **dict.fromkeys(METRIC_KEYS, nan), "settling_s": nan, "settled": None}
                        for label, a, b in disturbance_windows(scenario) if label != "all"]}


def failed(rows: list[dict]) -> list[dict]:
    """The rows of the runs that failed."""
    return [r for r in rows if r["status"] == "failed"]


def _json_value(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None  # strict JSON has no NaN: not settled / no samples
    if isinstance(v, list):
        return [_json_value(x) for x in v]
    if isinstance(v, dict):
        return {k: _json_value(x) for k, x in v.items()}
    return v


def public(row: dict) -> dict:
    """The row without its private keys, NaN as ``None`` (what ``--json`` prints)."""
    return {k: _json_value(v) for k, v in row.items() if not k.startswith("_")}


def _num(x: float, prec: int) -> str:
    return "nan" if not math.isfinite(x) else f"{x:.{prec}f}"


TABLE_REASON_CHARS = 100
"""A failed run's reason in the text table is cut to this many characters (one readable
line; ``--json`` carries it whole)."""


def cut(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def format_table(rows: list[dict]) -> str:
    """The side-by-side table: one line per controller (``failed: REASON`` for a run that
    failed), then position and heading error per window."""
    head = (f"{'controller':13s} {'RMS pos [m]':>11s} {'max pos [m]':>11s} "
            f"{'RMS psi [deg]':>13s} {'max psi [deg]':>13s} {'effort [N²s]':>13s} "
            f"{'saturated [s]':>13s}  simulator  gains")
    lines = [f"{rows[0]['scenario']}: controllers compared on the same vehicle, thrusters, "
             "noise draws and disturbances", head]
    for r in rows:
        if r["status"] == "failed":
            lines.append(f"{r['controller']:13s} failed: {cut(r['error'], TABLE_REASON_CHARS)}"
                         + (f"  (gains: {r['gains']})" if r.get("gains") else ""))
            continue
        lines.append(f"{r['controller']:13s} {_num(r['rms_position_m'], 4):>11s} "
                     f"{_num(r['max_position_m'], 4):>11s} {_num(r['rms_heading_deg'], 3):>13s} "
                     f"{_num(r['max_heading_deg'], 3):>13s} {r['effort_N2s']:>13.4g} "
                     f"{r['saturated_s']:>13.2f}  {r['simulator']:9s}  {r.get('gains', '')}")
    if rows[0]["windows"] and len(failed(rows)) < len(rows):
        blocks = ((f"RMS / max position [m] / settling [s] after the switch (to ‖e‖ ≤ "
                   f"{SETTLE_BAND_M:g} m; nan: not settled)",
                   lambda w, i: f"{_num(w['rms_position_m'], 4)} / "
                                f"{_num(w['max_position_m'], 3)} / "
                                f"{_num(w['settling_s'], 2) if i else '-'}"),
                  ("RMS / max heading error [deg]",
                   lambda w, i: f"{_num(w['rms_heading_deg'], 3)} / "
                                f"{_num(w['max_heading_deg'], 3)}"))
        for title, cell in blocks:
            lines += [f"per disturbance window: {title}",
                      f"{'window':13s} " + " ".join(f"{r['controller']:>24s}" for r in rows)]
            for i, w in enumerate(rows[0]["windows"]):
                cells = [cell(r["windows"][i], i) if r["status"] == "ok" else "failed"
                         for r in rows]
                lines.append(f"{w['window']:13s} " + " ".join(f"{c:>24s}" for c in cells))
    return "\n".join(lines)


def csv_paths(directory: str, scenario_name: str, controllers: list[str], *, inputs,
              force: bool) -> list[Path]:
    """``DIR/<scenario>-<controller>.csv`` per run, each checked like ``run --csv``."""
    from marine_pbc.io.outputs import default_output_name
    from marine_pbc.io.safety import check_output_path

    d = Path(directory)
    if not d.is_dir():
        raise OutputError(f"--csv-dir: got {directory!r}, expected an existing directory")
    return [check_output_path(str(d / default_output_name(f"{scenario_name}-{k}", ".csv")),
                              "--csv-dir", inputs=inputs, force=force) for k in controllers]


RRD_SUFFIX = ".rrd"


def rrd_path(value: str, *, inputs, force: bool) -> Path:
    """``--out``: a ``.rrd`` file path, checked like ``run --out``."""
    from marine_pbc.errors import short_repr
    from marine_pbc.io.safety import check_output_path

    if Path(value).suffix.lower() != RRD_SUFFIX:
        raise OutputError(f"--out: got {short_repr(value)}, expected a file name ending in "
                          f"{RRD_SUFFIX} (a rerun recording)")
    return check_output_path(value, "--out", inputs=inputs, force=force)


def recording_runs(rows: list[dict]) -> list:
    """The rows as :class:`~marine_pbc.io.recording.CompareRun` (named ``scenario/controller``)."""
    from marine_pbc.io.recording import CompareRun

    return [CompareRun(f"{r['scenario']}/{r['controller']}", r["_record"], r["_text"],
                       r["_geometry"]) for r in rows]


def write_outputs(rows: list[dict], paths: list[Path] | None, *, rrd: Path | None = None,
                  force: bool) -> None:
    """Every CSV (``paths``, one per row; None: no CSV) and the recording ``rrd`` (all
    rows; None: none) to temporaries, then all renamed into place together (or none)."""
    import os

    from marine_pbc.errors import RecordingError
    from marine_pbc.io.csvfile import write_csv
    from marine_pbc.io.outputs import recording_temp_name
    from marine_pbc.io.recording import write_compare_recording
    from marine_pbc.io.safety import PendingOutputs

    paths = [] if paths is None else paths
    pending = PendingOutputs()
    what = "the CSV files"
    try:
        for row, p in zip(rows if paths else [], paths, strict=True):
            write_csv(row["_record"], pending.temp_path(p, "out.csv"))
        if rrd is not None:
            what = str(rrd)
            write_compare_recording(recording_runs(rows),
                                    pending.temp_path(rrd, recording_temp_name(rrd)))
        for p in [*paths, *([rrd] if rrd is not None else [])]:
            if not force and os.path.lexists(p):
                raise OutputError(f"{p} was created while the runs were going; pass --force "
                                  "to replace it")
        what = "the outputs"
        pending.commit()
    except (OSError, RecordingError) as e:
        reason = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
        raise OutputError(f"cannot write {what} ({' '.join(reason.split())}); existing files "
                          "are unchanged") from None
    finally:
        pending.discard()
