"""Several runs in one rerun recording (``marine-pbc compare --out compare.rrd``).

Every run is written with the single-run writer (:func:`~marine_pbc.io.recording.writer.send_run`)
under its own entity prefix, in one stream, with a blueprint that overlays the runs:

=====================================  ============================================
``runs/<scenario>/<controller>/...``   run k, with the single-run layout of
                                       :mod:`marine_pbc.io.recording` below its prefix
                                       (``pose/x``, ``world/path``, ``info/meta``, ...)
``<prefix>/compare/position_error``    ‖η̃_p‖ = ‖(x̃, ỹ[, z̃])‖ [m]
                                       (:func:`marine_pbc.analysis.metrics.position_error_norm`)
``<prefix>/compare/effort``            running effort E(t_k) = Σ_{j<k} ‖τc[j]‖² (t[j+1] − t[j])
                                       [N² s]; its last value is the table's ``effort_N2s``
``runs``                               NED view coordinates (``FRD``) of the 3-D view
``plots/xy/frame/...``                 the top view's grid, compass and legend (each
                                       run's name in its colour, and the reference)
``info/runs``                          JSON index ``[{"name", "prefix"}, ...]`` in order
``info/end``                           ``runs: K``, written last (a complete file)
=====================================  ============================================

A prefix is ``runs/`` + the run's name (``"<scenario>/<controller>"``) with every character
other than ASCII letters, digits, ``_`` and ``-`` replaced by ``_`` in each part; a prefix
already taken gets ``-2``, ``-3``, ... Every series of run k is named by the run (its name)
and drawn in its colour (:data:`~marine_pbc.io.recording.layout.RUN_COLORS`), as are its path,
vehicle point and hull. :func:`~marine_pbc.io.recording.reader.read_compare_recording` reads
the runs back, bit for bit.

The recording is named ``compare <scenario>[, ...]`` (:func:`compare_name`), not after the
file. The same runs give the same bytes under any file name (recording id: uuid5 of the
application id and every run's name, scenario text and metadata; see
:mod:`marine_pbc.io.recording.rrdfile`); the file
is written atomically like a single run (:func:`~marine_pbc.io.recording.stream.write_stream`).
"""

from __future__ import annotations

import json
import os
import re
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from marine_pbc.errors import RecordingError
from marine_pbc.io.recording.blueprint import (
    PlotData,
    plot,
    side_panels,
    top_view_2d,
)
from marine_pbc.io.recording.layout import (
    DEGREES_ROOT,
    META_ENTITY,
    RECORDING_NAMESPACE,
    REFERENCE_COLOR,
    RUN_COLORS,
    RUNS_ENTITY,
    RUNS_ROOT,
    SCENARIO_ENTITY,
    RunStyle,
    TopView,
    VehicleGeometry,
    symbol,
)
from marine_pbc.io.recording.rrdfile import ChunkIds, captured_chunks
from marine_pbc.io.recording.scene import TOP_VIEW_FRAME, log_top_view_frame
from marine_pbc.io.recording.writer import (
    PreparedRun,
    prepare_run,
    recording_name,
    run_plot_data,
    run_top_view,
    send_end,
    send_run,
    write_stream,
)
from marine_pbc.record import POSE_NAMES, VELOCITY_NAMES, RunRecord

POSITION_ERROR_ENTITY = "compare/position_error"
EFFORT_ENTITY = "compare/effort"

_UNSAFE = re.compile(r"[^A-Za-z0-9_-]")


@dataclass(frozen=True)
class CompareRun:
    """One run of a compare recording: ``name`` (``"<scenario>/<controller>"``, shown in
    the viewer and the key of :func:`read_compare_recording`), its record, the scenario
    text and the vehicle drawn in the 3-D view."""

    name: str
    record: RunRecord
    scenario_text: str | None = None
    vehicle: VehicleGeometry | None = None


def run_prefixes(names: Sequence[str]) -> list[str]:
    """The entity prefix of each run (see the module docstring), distinct."""
    out: list[str] = []
    for name in names:
        parts = [_UNSAFE.sub("_", p) or "_" for p in name.split("/")]
        base = "/".join([RUNS_ROOT, *parts])
        prefix, k = base, 1
        while prefix in out:
            k += 1
            prefix = f"{base}-{k}"
        out.append(prefix)
    return out


def extra_series_of(run: PreparedRun) -> list[tuple[str, np.ndarray]]:
    """``compare/position_error`` (as :func:`marine_pbc.analysis.metrics.position_error_norm`) and
    ``compare/effort`` (the running form of :func:`marine_pbc.analysis.metrics.effort`)."""
    a = run.arrays
    k = 2 if run.n == 3 else 3
    position = np.linalg.norm(np.asarray(a["error"])[:, :k], axis=1)
    sq = np.sum(np.asarray(a["tau_c"], np.float64) ** 2, axis=1)
    effort = np.concatenate([[0.0], np.cumsum(sq[:-1] * np.diff(a["t"]))])
    return [(POSITION_ERROR_ENTITY, position), (EFFORT_ENTITY, effort)]


def compare_blueprint(names: Sequence[str], prefixes: Sequence[str],
                      dofs: Sequence[int], *,
                      t_range: tuple[float, float] | PlotData | None = None,
                      frame: TopView | None = None,
                      active_tab: int | None = None) -> rrb.Blueprint:
    """The overlay layout: tabs *Paths* (2-D top view, north up and east right, with a
    legend naming each run's colour, and the 3-D scene of every run's path, vehicle and
    reference), *Errors* (‖η̃_p‖ and ψ̃ [deg] of every run, then each position error, and
    φ̃, θ̃ of the 6-DOF runs), *Effort* (running ∫‖τc‖² dt, then τc per axis) and
    *Scenarios* (the text of each run's scenario and metadata, a tab per run). ``dofs``:
    each run's n; ``t_range`` [s]: the time axis of every plot (the whole runs);
    ``active_tab``: the tab shown when the file is opened."""

    def ts(name: str, entity: str, of: Sequence[str] = prefixes) -> rrb.TimeSeriesView:
        return plot(name, [f"/{p}/{entity}" for p in of], t_range)

    def having(names_of: dict[int, tuple[str, ...]], axis: str) -> list[str]:
        return [p for p, n in zip(prefixes, dofs, strict=True) if axis in names_of[n]]

    pose_axes = [a for a in POSE_NAMES[6] if any(a in POSE_NAMES[n] for n in dofs)]
    vel_axes = [a for a in VELOCITY_NAMES[6] if any(a in VELOCITY_NAMES[n] for n in dofs)]
    position_axes = [a for a in pose_axes if a in ("x", "y", "z")]
    attitude_axes = [a for a in pose_axes if a in ("phi", "theta")]
    paths = rrb.Horizontal(
        top_view_2d("Top view x–y of every run [m] (north up, east right)", frame, "/",
                    [f"/{p}/plots/xy/**" for p in prefixes] + [f"/{TOP_VIEW_FRAME}/**"]),
        rrb.Spatial3DView(name="vehicles and paths (NED: x north, y east, z down)",
                          origin=f"/{RUNS_ROOT}",
                          contents=[f"/{p}/world/**" for p in prefixes],
                          eye_controls=None if frame is None else frame.eye()),
        column_shares=[3, 2], name="Paths",
    )
    errors = rrb.Vertical(
        rrb.Horizontal(ts("position error ‖η̃_p‖ [m]", POSITION_ERROR_ENTITY),
                       ts("heading error ψ̃ [deg]", f"{DEGREES_ROOT}/error/psi"),
                       *[ts(f"error {symbol(a)}̃ [deg]", f"{DEGREES_ROOT}/error/{a}",
                            having(POSE_NAMES, a)) for a in attitude_axes]),
        rrb.Horizontal(*[ts(f"error {a} [m]", f"error/{a}", having(POSE_NAMES, a))
                         for a in position_axes]),
        name="Errors",
    )
    units = {a: ("N m" if a in ("p", "q", "r") else "N") for a in vel_axes}
    effort = rrb.Vertical(
        ts("effort ∫‖τc‖² dt [N² s]", EFFORT_ENTITY),
        rrb.Horizontal(*[ts(f"τc {a} [{units[a]}]", f"tau_c/{a}", having(VELOCITY_NAMES, a))
                         for a in vel_axes]),
        name="Effort",
    )
    texts = rrb.Tabs(
        *[rrb.Horizontal(*[rrb.TextDocumentView(name=f"{name}: {what}", origin=f"/{p}/{entity}")
                           for what, entity in (("scenario", SCENARIO_ENTITY),
                                                ("meta", META_ENTITY))], name=name)
          for name, p in zip(names, prefixes, strict=True)],
        name="Scenarios",
    )
    return rrb.Blueprint(rrb.Tabs(paths, errors, effort, texts, active_tab=active_tab),
                         *side_panels())


def compare_name(runs: Sequence[CompareRun]) -> str:
    """The recording's name: ``compare <scenario>[, <scenario>...]`` (each run's scenario,
    from its metadata or the part of its name before ``/``), in order, without repeats."""
    scenarios: list[str] = []
    for r in runs:
        s = recording_name(r.record.meta, r.name.split("/", 1)[0])
        if s not in scenarios:
            scenarios.append(s)
    return "compare " + ", ".join(scenarios)


def _recording_id(application_id: str, runs: Sequence[CompareRun],
                  prepared: Sequence[PreparedRun]) -> str:
    key = "\n".join([application_id, "compare"] + [
        f"{r.name}\n{r.scenario_text or ''}\n{p.meta_text}"
        for r, p in zip(runs, prepared, strict=True)])
    return str(uuid.uuid5(RECORDING_NAMESPACE, key))


def write_compare_recording(
    runs: Sequence[CompareRun],
    path: str | os.PathLike[str],
    *,
    application_id: str = "marine_pbc",
    recording_id: str | None = None,
    footer: bool = False,
) -> Path:
    """Write ``runs`` as one rerun recording at ``path`` (atomically) and return the path.

    Each run as :func:`~marine_pbc.io.recording.write_recording` writes it, under its prefix
    (:func:`run_prefixes`), one after the other; the same runs give the same bytes. On
    any error nothing is left at ``path`` that was not there and :class:`RecordingError`
    names the run when it is one run's record that cannot be written.
    """
    path = Path(path)
    if not runs:
        raise RecordingError("a compare recording needs at least one run")
    prepared = []
    for r in runs:
        try:
            prepared.append(prepare_run(r.record, r.vehicle))
        except RecordingError as exc:
            raise RecordingError(f"run {r.name}: {exc}") from exc
    names = [r.name for r in runs]
    prefixes = run_prefixes(names)
    index = json.dumps([{"name": n, "prefix": p} for n, p in zip(names, prefixes, strict=True)],
                       indent=2, ensure_ascii=False)
    rec_id = recording_id or _recording_id(application_id, runs, prepared)

    frame = run_top_view(prepared)
    colors = [RUN_COLORS[k % len(RUN_COLORS)] for k in range(len(runs))]
    title = compare_name(runs)

    def root(capture: rr.RecordingStream) -> None:
        capture.send_recording_name(title)
        legend = [*zip(names, colors, strict=True), ("reference", REFERENCE_COLOR)]
        log_top_view_frame(capture, frame, legend)
        # NED: x north, y east, z down (as ``world`` in a single run).
        capture.log(RUNS_ROOT, rr.ViewCoordinates.FRD, static=True, strict=True)
        capture.log(RUNS_ENTITY, rr.TextDocument(index, media_type=rr.MediaType.TEXT),
                    static=True, strict=True)

    def send(stream: rr.RecordingStream, ids: ChunkIds) -> None:
        stream.send_chunks(captured_chunks(root, ids))
        for k, (r, p, prefix) in enumerate(zip(runs, prepared, prefixes, strict=True)):
            style = RunStyle(r.name, colors[k])
            send_run(stream, ids, p, scenario_text=r.scenario_text, prefix=prefix,
                     style=style, extra_series=extra_series_of(p))
        send_end(stream, ids, f"runs: {len(runs)}")

    data = run_plot_data([(prefix, p, extra_series_of(p))
                          for prefix, p in zip(prefixes, prepared, strict=True)])
    blueprint = compare_blueprint(names, prefixes, [p.n for p in prepared],
                                  t_range=data, frame=frame)
    return write_stream(path, send, application_id=application_id, recording_id=rec_id,
                        blueprint=blueprint, footer=footer)
