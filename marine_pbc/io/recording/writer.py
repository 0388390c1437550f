"""Write a run record as a rerun recording: streamed in chunks, atomically (temp file +
rename), byte-deterministic.

:func:`write_recording` is one run; its parts serve any layout: :func:`prepare_run` checks
a record, :func:`send_run` sends one run under an entity prefix, :func:`send_end` the
completeness marker and :func:`write_stream` the atomic, deterministic file around them
(:mod:`marine_pbc.io.recording.multi` writes several runs with them)."""

from __future__ import annotations

import json
import os
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from marine_pbc import __version__
from marine_pbc.errors import RecordingError
from marine_pbc.io.recording.blueprint import (
    PLOT_SAMPLES,
    PlotData,
    default_blueprint,
)
from marine_pbc.io.recording.layout import (
    END_ENTITY,
    META_ENTITY,
    RECORDING_NAMESPACE,
    SCENARIO_ENTITY,
    VERSION_ENTITY,
    RunStyle,
    TopView,
    VehicleGeometry,
    degree_series,
    series_layout,
    top_view,
)
from marine_pbc.io.recording.rrdfile import (
    ChunkIds,
    captured_chunks,
)
from marine_pbc.io.recording.scene import (
    entity_at,
    log_scene,
    path_chunks,
    temporal_chunks,
)
from marine_pbc.io.recording.stream import (  # noqa: F401  (temp_name re-exported)
    flush,
    temp_name,
    write_stream,
)
from marine_pbc.record import CURRENT_COMPONENTS, POSE_NAMES, RunRecord, json_default

CHUNK_ROWS = 16_384
"""Rows per chunk of every time series. The writer holds one slice of rows in
flight (about 40 entities × 64 Ki rows × 8 B ≈ 20 MB for a planar record, twice
that for 6 DOF), so its memory does not grow with the run; 64 Ki rows per chunk
keeps rerun's per-chunk overhead negligible."""

# ---------------------------------------------------------------------------
# writing


def _rows(record: RunRecord) -> RunRecord:
    """The rows to write: ``record.length`` rows when set (> 0), else all rows."""
    total = len(np.asarray(record.t))
    if record.length < 0 or record.length > total:
        raise RecordingError(f"record.length = {record.length} outside 0..{total}")
    return record.trimmed() if record.length > 0 else record


def _checked_arrays(record: RunRecord) -> dict[str, np.ndarray]:
    n, m = record.n, record.m
    if n not in POSE_NAMES:
        raise RecordingError(f"record.n must be 3 or 6, got {n}")
    if m < 0:
        raise RecordingError(f"record.m must be >= 0, got {m}")
    t = np.asarray(record.t, dtype=np.float64)
    if t.ndim != 1:
        raise RecordingError(f"record.t: expected shape (N,), got {t.shape}")
    N = t.shape[0]
    if N == 0:
        raise RecordingError("record has no rows to write")
    out = {"t": t}
    expect = {"Hd": (N,), "thrust": (N, m), "command": (N, m), "saturated": (N, m)}
    for attr in RunRecord.SERIES[1:]:
        a = np.asarray(getattr(record, attr))
        shape = expect.get(attr, (N, n))
        if a.shape != shape:
            raise RecordingError(f"record.{attr}: expected shape {shape}, got {a.shape}")
        out[attr] = a  # converted to float64 slice by slice (no whole-array copy)
    if record.current is not None:  # ocean current (NED) and the relative velocity
        cur = np.asarray(record.current, dtype=np.float64)
        if cur.shape != (N, CURRENT_COMPONENTS[n]):
            raise RecordingError(f"record.current: expected shape {(N, CURRENT_COMPONENTS[n])}, "
                                 f"got {cur.shape}")
        out["current"], out["nu_r"] = cur, record.relative_velocity()
    if not np.all(np.isfinite(t)):
        raise RecordingError("record.t contains non-finite times")
    return out


def _time_ns(t: np.ndarray) -> np.ndarray:
    """The ``sim_time`` timeline [ns]: rounded to the nearest nanosecond
    (rr.TimeColumn(duration=<float seconds>) would truncate 0.29 s to 289999999 ns)."""
    ns = np.rint(t * 1e9).astype(np.int64)
    if ns.size > 1 and not np.all(ns[1:] > ns[:-1]):
        raise RecordingError("record.t must be strictly increasing (at 1 ns resolution)")
    return ns



def meta_json(meta: dict[str, Any]) -> str:
    """``meta`` as deterministic JSON (sorted keys; numpy values as lists/numbers;
    anything else not JSON-serializable as its ``repr``)."""
    return json.dumps(meta, sort_keys=True, indent=2, default=json_default)


def _recording_id(application_id: str, scenario_text: str | None, meta_text: str) -> str:
    key = f"{application_id}\n{scenario_text or ''}\n{meta_text}"
    return str(uuid.uuid5(RECORDING_NAMESPACE, key))


def _log_series(stream: rr.RecordingStream, ids: ChunkIds, run: PreparedRun, prefix: str,
                extra_series: Sequence[tuple[str, np.ndarray]]) -> None:
    """Send the time series in slices of :data:`CHUNK_ROWS` rows, flushing after each
    slice so that at most one slice is in flight (memory bounded by the slice)."""
    N = run.ns.shape[0]
    for s in range(0, N, CHUNK_ROWS):
        e = min(s + CHUNK_ROWS, N)
        for chunk in temporal_chunks(run.arrays, run.ns, run.n, run.m, s, e, prefix,
                                      extra_series):
            stream.send_chunks(ids.identify(chunk))
        flush(stream)


@dataclass(frozen=True)
class PreparedRun:
    """A record checked and converted for writing (:func:`prepare_run`)."""

    arrays: dict[str, np.ndarray]
    ns: np.ndarray
    n: int
    m: int
    meta_text: str
    vehicle: VehicleGeometry | None


def prepare_run(record: RunRecord, vehicle: VehicleGeometry | None = None) -> PreparedRun:
    """Check ``record`` (shapes, times, metadata as JSON; ``vehicle``'s thruster count)
    and take the rows to write; :class:`RecordingError` when it cannot be written."""
    record = _rows(record)
    arrays = _checked_arrays(record)
    if vehicle is not None and vehicle.thruster_positions.shape[0] != record.m:
        raise RecordingError(f"vehicle has {vehicle.thruster_positions.shape[0]} thrusters, "
                             f"record has m = {record.m}")
    ns = _time_ns(arrays["t"])
    try:
        meta_text = meta_json(record.meta)
    except (TypeError, ValueError) as exc:
        raise RecordingError(f"record.meta cannot be written as JSON: {exc}") from exc
    return PreparedRun(arrays, ns, record.n, record.m, meta_text, vehicle)


def write_recording(
    record: RunRecord,
    path: str | os.PathLike[str],
    *,
    scenario_text: str | None = None,
    vehicle: VehicleGeometry | None = None,
    application_id: str = "marine_pbc",
    recording_id: str | None = None,
    footer: bool = False,
    name: str | None = None,
) -> Path:
    """Write ``record`` as a rerun recording at ``path`` (atomically) and return the path.

    The recording's name (rerun's recording properties, shown by the viewer) is ``name``,
    by default the scenario's name (``record.meta["scenario"]``, else the application
    id): never the file's name, so the same run saved under two names gives the same bytes.

    Rows written: ``record.length`` rows when it is set (> 0), otherwise all
    rows. ``recording_id`` defaults to a uuid5 of the application id, the
    scenario text and the metadata. The data go to a temporary file
    ``.mpbc-<8 hex>.tmp`` in the same directory, in chunks of
    :data:`CHUNK_ROWS` rows, and replace ``path`` only once complete; on any
    error it is removed, ``path`` is left as it was, and :class:`RecordingError`
    is raised (with rerun's own reason, which is kept off stderr). The same
    arguments give the same bytes (see :mod:`marine_pbc.io.recording.rrdfile`).

    ``footer=True`` adds rerun's footer (a chunk manifest for random access, which
    ``rerun rrd verify`` and ``RrdReader.store()`` want); its manifest is in
    hash-map order, so such files are byte-identical only up to the footer.
    """
    path = Path(path)
    run = prepare_run(record, vehicle)
    rec_id = recording_id or _recording_id(application_id, scenario_text, run.meta_text)

    title = name if name is not None else recording_name(record.meta, application_id)
    frame = run_top_view([run])

    def send(stream: rr.RecordingStream, ids: ChunkIds) -> None:
        send_run(stream, ids, run, scenario_text=scenario_text, frame=frame,
                 head=lambda capture: capture.send_recording_name(title))
        send_end(stream, ids, f"rows: {run.ns.shape[0]}")

    blueprint = default_blueprint(run.n, run.m, "current" in run.arrays,
                                  t_range=run_plot_data([("", run, ())]), frame=frame)
    return write_stream(path, send, application_id=application_id, recording_id=rec_id,
                        blueprint=blueprint, footer=footer)


def recording_name(meta: dict[str, Any], default: str) -> str:
    """The scenario's name in ``meta`` (``meta["scenario"]``), else ``default``."""
    scenario = meta.get("scenario") if isinstance(meta, dict) else None
    return scenario if isinstance(scenario, str) and scenario else default


def run_time_range(runs: Sequence[PreparedRun]) -> tuple[float, float]:
    """First and last sample time over ``runs`` [s] (the time axis of every plot)."""
    t0 = min(float(r.arrays["t"][0]) for r in runs)
    t1 = max(float(r.arrays["t"][-1]) for r in runs)
    return t0, (t1 if t1 > t0 else t0 + 1.0)


def run_plot_data(runs: Sequence[tuple[str, PreparedRun, Sequence[tuple[str, np.ndarray]]]]
                  ) -> PlotData:
    """The :class:`PlotData` of ``(prefix, run, extra series)`` triples: every series the
    plots show, as logged (degree copies included), every so many rows."""
    samples: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for prefix, run, extra in runs:
        a = run.arrays
        stride = max(1, a["t"].shape[0] // PLOT_SAMPLES)
        t = np.asarray(a["t"][::stride], dtype=np.float64)
        root = f"/{prefix}/" if prefix else "/"
        for entity, attr, col in series_layout(run.n, run.m, "current" in a):
            if attr != "t":
                v = a[attr] if col is None else a[attr][:, col]
                samples[root + entity] = (t, np.asarray(v[::stride], dtype=np.float64))
        for entity, attr, col in degree_series(run.n):
            samples[root + entity] = (t, np.degrees(np.asarray(a[attr][::stride, col],
                                                               dtype=np.float64)))
        for entity, v in extra:
            samples[root + entity] = (t, np.asarray(v[::stride], dtype=np.float64))
    return PlotData(run_time_range([r for _, r, _ in runs]), samples)


def run_top_view(runs: Sequence[PreparedRun]) -> TopView:
    """The top view's frame showing every run's path and reference."""
    return top_view([np.asarray(r.arrays[a], dtype=np.float64)[:, :3 if r.n == 6 else 2]
                     for r in runs for a in ("eta", "eta_ref")])


def send_run(stream: rr.RecordingStream, ids: ChunkIds, run: PreparedRun, *,
             scenario_text: str | None, prefix: str = "", style: RunStyle | None = None,
             head: Callable[[rr.RecordingStream], None] | None = None,
             extra_series: Sequence[tuple[str, np.ndarray]] = (),
             frame: TopView | None = None) -> None:
    """Send one run under the entity ``prefix`` (``""``: at the root): what ``head``
    logs first, the scenario text, metadata, version and scene (static), the path strips,
    then every series in slices of :data:`CHUNK_ROWS` rows (with ``extra_series``,
    ``(entity, (N,) array)`` pairs). ``style``, ``frame``: see
    :mod:`marine_pbc.io.recording.scene`."""

    def statics(capture: rr.RecordingStream) -> None:
        if head is not None:
            head(capture)
        if scenario_text is not None:
            capture.log(entity_at(prefix, SCENARIO_ENTITY),
                        rr.TextDocument(scenario_text, media_type=rr.MediaType.TEXT),
                        static=True, strict=True)
        capture.log(entity_at(prefix, META_ENTITY),
                    rr.TextDocument(run.meta_text, media_type=rr.MediaType.TEXT),
                    static=True, strict=True)
        capture.log(entity_at(prefix, VERSION_ENTITY),
                    rr.TextDocument(__version__, media_type=rr.MediaType.TEXT),
                    static=True, strict=True)
        log_scene(capture, run.arrays, run.n, run.m, run.vehicle, prefix, style,
                   [e for e, _ in extra_series], frame)

    stream.send_chunks(captured_chunks(statics, ids))
    for chunk in path_chunks(run.arrays, run.n, prefix, style):
        stream.send_chunks(ids.identify(chunk))
        del chunk
        flush(stream)  # one long strip in flight at a time
    _log_series(stream, ids, run, prefix, extra_series)


def send_end(stream: rr.RecordingStream, ids: ChunkIds, text: str) -> None:
    """The last chunk: :data:`END_ENTITY` (``text``), which marks a complete file."""
    stream.send_chunks(captured_chunks(
        lambda c: c.log(END_ENTITY, rr.TextDocument(text), static=True, strict=True), ids))


