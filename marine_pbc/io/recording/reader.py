"""Read a rerun recording back into numpy arrays (rerun's RrdReader, no viewer): one run
(:func:`read_recording`), every run of a compare recording (:func:`read_compare_recording`),
and the views of the blueprint stored with it (:func:`blueprint_views`)."""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from rerun.error_utils import RerunWarning

from marine_pbc.errors import RecordingError
from marine_pbc.io.recording.blueprint import (
    blueprint_tabs,
    default_blueprint,
)
from marine_pbc.io.recording.layout import (
    CURRENT_ENTITY,
    END_ENTITY,
    META_ENTITY,
    RUNS_ENTITY,
    SCALARS_COLUMN,
    SCENARIO_ENTITY,
    SCENE_PREFIXES,
    TEXT_COLUMN,
    TIME_ENTITY,
    TIMELINE,
    VERSION_ENTITY,
    Recording,
    series_layout,
)
from marine_pbc.record import CURRENT_COMPONENTS, POSE_NAMES, RunRecord

# ---------------------------------------------------------------------------
# reading


def _single_values(column: Any, entity: str) -> np.ndarray:
    """Flatten a ``list<double>`` column that holds exactly one value per row."""
    flat = column.flatten().to_numpy(zero_copy_only=False)
    if len(flat) != len(column) or column.null_count:
        raise RecordingError(f"{entity}: expected exactly one scalar per row")
    return np.asarray(flat, dtype=np.float64)


def _last_text(batches: Iterable[Any]) -> str | None:
    text = None
    for rb in batches:
        if TEXT_COLUMN in rb.schema.names and rb.num_rows:
            cell = rb.column(TEXT_COLUMN)[rb.num_rows - 1].as_py()
            if cell:
                text = cell[0]
    return text


def _has_footer(reader: Any, store: Any) -> bool:
    """Files written before the ``info/end`` marker existed are complete when they
    have rerun's footer (which ``store()`` needs)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RerunWarning)
            reader.store(store=store)
    except (RuntimeError, ValueError):
        return False
    return True


@dataclass
class _Loaded:
    """Every scalar series and static batch of a file's recording store, by entity."""

    store: Any
    has_blueprint: bool
    times: dict[str, list[np.ndarray]]
    values: dict[str, list[np.ndarray]]
    static: dict[str, list[Any]]


def _is_scene(entity: str) -> bool:
    """``world/...`` or ``plots/...``, at the root or below a compare run's prefix."""
    return entity.startswith(SCENE_PREFIXES) or any(
        f"/{p}" in entity for p in SCENE_PREFIXES)


def _open(path: Path) -> Any:
    if not path.is_file():
        raise RecordingError(f"recording {path} does not exist")
    with warnings.catch_warnings():
        # rerun warns about a file without footer (write_recording writes none:
        # its manifest is not deterministic); completeness is checked by _load.
        warnings.simplefilter("ignore", RerunWarning)
        return rr.chunk.RrdReader(path)


def _load(path: Path) -> _Loaded:
    """Read the file once (:class:`RecordingError` if missing, unreadable or incomplete)."""
    times: dict[str, list[np.ndarray]] = {}
    values: dict[str, list[np.ndarray]] = {}
    static: dict[str, list[Any]] = {}
    try:
        reader = _open(path)
        stores = reader.recordings()
        if not stores:
            raise RecordingError(f"recording {path} contains no recording store")
        store = stores[0]
        has_blueprint = bool(reader.blueprints())
        for chunk in reader.stream(store=store):
            entity = chunk.entity_path.lstrip("/")
            if not chunk.is_static and _is_scene(entity):
                continue  # visual-only data (also a run's under its compare prefix)
            rb = chunk.to_record_batch()
            if chunk.is_static:
                static.setdefault(entity, []).append(rb)
                continue
            if SCALARS_COLUMN not in rb.schema.names or TIMELINE not in rb.schema.names:
                continue  # e.g. a compare recording's scene (under its run's prefix)
            ns = rb.column(TIMELINE).cast("int64").to_numpy()
            times.setdefault(entity, []).append(ns)
            values.setdefault(entity, []).append(_single_values(rb.column(SCALARS_COLUMN),
                                                                entity))
    except RecordingError:
        raise
    except (RuntimeError, ValueError, OSError) as exc:
        raise RecordingError(f"cannot read recording {path}: {exc}") from exc
    if END_ENTITY not in static and not _has_footer(reader, store):
        raise RecordingError(
            f"recording {path} is incomplete (no {END_ENTITY} marker; truncated?)")
    return _Loaded(store, has_blueprint, times, values, static)


def _assemble(path: Path, data: _Loaded, prefix: str, where: str) -> Recording:
    """The :class:`Recording` of the entities under ``prefix`` (``""``: all), named
    without it; ``where`` names the run in messages."""
    cut = len(prefix) + 1 if prefix else 0

    def under(entities: Iterable[str]) -> list[str]:
        return [e for e in entities if not prefix or e.startswith(prefix + "/")]

    if prefix + ("/" if prefix else "") + TIME_ENTITY not in data.times:
        raise RecordingError(f"recording {where} has no {TIME_ENTITY} series")
    series: dict[str, np.ndarray] = {}
    times: dict[str, np.ndarray] = {}
    for entity in under(data.times):
        ns = np.concatenate(data.times[entity])
        vals = np.concatenate(data.values[entity])
        order = np.argsort(ns, kind="stable")
        times[entity[cut:]], series[entity[cut:]] = ns[order], vals[order]
    ref_ns = times[TIME_ENTITY]
    for entity, ns in times.items():
        if ns.shape != ref_ns.shape or not np.array_equal(ns, ref_ns):
            raise RecordingError(
                f"recording {where}: series {entity} has {ns.size} rows on other times than "
                f"{TIME_ENTITY} ({ref_ns.size} rows)")
    t = series.pop(TIME_ENTITY)
    static = {e[cut:]: data.static[e] for e in under(data.static)}

    meta_text = _last_text(static.get(META_ENTITY, []))
    try:
        meta = json.loads(meta_text) if meta_text else {}
    except json.JSONDecodeError as exc:
        raise RecordingError(f"recording {where}: {META_ENTITY} is not valid JSON: {exc}") \
            from exc
    return Recording(
        t=t,
        sim_time_ns=ref_ns,
        series=series,
        scenario_text=_last_text(static.get(SCENARIO_ENTITY, [])),
        meta=meta,
        version=_last_text(static.get(VERSION_ENTITY, [])),
        application_id=data.store.application_id,
        recording_id=data.store.recording_id,
        has_blueprint=data.has_blueprint,
        static_entities=sorted(static),
    )


def _runs_index(path: Path, data: _Loaded) -> list[dict[str, str]] | None:
    text = _last_text(data.static.get(RUNS_ENTITY, []))
    if text is None:
        return None
    try:
        runs = json.loads(text)
        return [{"name": str(r["name"]), "prefix": str(r["prefix"])} for r in runs]
    except (json.JSONDecodeError, TypeError, KeyError) as exc:
        raise RecordingError(f"recording {path}: {RUNS_ENTITY} is not a list of runs: {exc}") \
            from exc


def read_recording(path: str | os.PathLike[str]) -> Recording:
    """Read a recording written by :func:`write_recording` (no viewer needed).

    Raises :class:`RecordingError` when the file is missing, not an RRD file,
    truncated (no ``info/end`` marker, which the writer sends last, and no rerun
    footer), or lacks the series layout (e.g. series of different lengths), or is a
    compare recording (:func:`read_compare_recording` reads those).
    """
    path = Path(path)
    data = _load(path)
    if TIME_ENTITY not in data.times and (runs := _runs_index(path, data)) is not None:
        raise RecordingError(f"recording {path} holds {len(runs)} runs of `marine-pbc "
                             "compare`; read it with read_compare_recording")
    return _assemble(path, data, "", str(path))


def read_compare_recording(path: str | os.PathLike[str]) -> dict[str, Recording]:
    """Read every run of a compare recording (:func:`write_compare_recording`), in the
    order written: ``{name: Recording}`` with ``name`` as given to the writer (e.g.
    ``"paper_circle/pid"``) and each run's entities named as in a single-run recording
    (``"pose/x"``, ...). Raises :class:`RecordingError` as :func:`read_recording` does,
    or when the file is not a compare recording."""
    path = Path(path)
    data = _load(path)
    runs = _runs_index(path, data)
    if runs is None:
        raise RecordingError(f"recording {path} is not a compare recording "
                             f"(no {RUNS_ENTITY}); read it with read_recording")
    return {r["name"]: _assemble(path, data, r["prefix"], f"{path} ({r['name']})")
            for r in runs}


def as_run_record(rec: Recording, where: str = "recording") -> RunRecord:
    """The :class:`RunRecord` a :class:`Recording` holds (``where`` names it in messages).

    ``n`` and ``m`` are inferred from the entity names; ``meta`` is the parsed
    JSON (tuples come back as lists, non-JSON values as their ``repr``).
    """
    keys = set(rec.series)
    n = next((k for k, names in POSE_NAMES.items()
              if {f"pose/{p}" for p in names} == {s for s in keys if s.startswith("pose/")}),
             None)
    if n is None:
        raise RecordingError(f"{where}: pose series do not match 3 or 6 DOF")
    m = sum(1 for s in keys if s.startswith("thrust/"))
    N = rec.t.shape[0]
    has_current = f"{CURRENT_ENTITY}/N" in keys
    cols: dict[str, list[tuple[int, np.ndarray]]] = {}
    for entity, attr, col in series_layout(n, m, has_current):
        if entity == TIME_ENTITY:
            continue
        if attr == "command" and not any(k.startswith("command/") for k in keys):
            continue  # written before thruster commands were logged: ideal, command = thrust
        if entity not in rec.series:
            raise RecordingError(f"{where}: series {entity} is missing")
        cols.setdefault(attr, []).append((col if col is not None else 0, rec.series[entity]))

    def stack(attr: str, width: int) -> np.ndarray:
        out = np.empty((N, width))
        for i, v in cols.get(attr, []):
            out[:, i] = v
        return out

    sat = stack("saturated", m)
    if not np.all((sat == 0.0) | (sat == 1.0)):
        raise RecordingError(f"{where}: saturated series hold values other than 0/1")
    return RunRecord(
        n=n,
        m=m,
        t=rec.t.copy(),
        eta=stack("eta", n),
        nu=stack("nu", n),
        eta_ref=stack("eta_ref", n),
        error=stack("error", n),
        tau_c=stack("tau_c", n),
        thrust=stack("thrust", m),
        command=stack("command", m) if "command" in cols else stack("thrust", m),
        zeta=stack("zeta", n),
        Hd=rec.series["Hd"].copy(),
        tau_d=stack("tau_d", n),
        saturated=sat.astype(bool),
        meta=rec.meta,
        length=N,
        current=stack("current", CURRENT_COMPONENTS[n]) if has_current else None,
    )


def record_from_recording(path: str | os.PathLike[str]) -> RunRecord:
    """Rebuild the :class:`RunRecord` that was written to ``path`` (:func:`as_run_record`)."""
    return as_run_record(read_recording(path), f"recording {path}")


def blueprint_views(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The views of the blueprint stored in ``path``, in file order: dicts with ``kind``
    (rerun's class, ``"2D"``, ``"3D"``, ``"TimeSeries"``, ``"TextDocument"``), ``name``,
    ``origin``, ``contents`` (the query expressions) and ``properties``: the view's
    blueprint properties as ``{"<Archetype>:<field>": value}`` (e.g.
    ``"TimeAxis:view_range"``, ``"VisibleTimeRanges:ranges"``, ``"PlotLegend:visible"``,
    ``"VisualBounds2D:range"``), each the last value stored, as rerun's arrow data."""
    path = Path(path)
    views: dict[str, dict[str, Any]] = {}
    try:
        reader = _open(path)
        for store in reader.blueprints():
            for chunk in reader.stream(store=store):
                parts = chunk.entity_path.strip("/").split("/")
                if parts[0] != "view" or len(parts) < 2:
                    continue
                view = views.setdefault(parts[1], {"kind": None, "name": None, "origin": None,
                                                   "contents": [], "properties": {}})
                rb = chunk.to_record_batch()
                for column, key in (("ViewBlueprint:class_identifier", "kind"),
                                    ("ViewBlueprint:display_name", "name"),
                                    ("ViewBlueprint:space_origin", "origin"),
                                    ("ViewContents:query", "contents")):
                    if column in rb.schema.names and rb.num_rows:
                        cell = rb.column(column)[rb.num_rows - 1].as_py()
                        if cell:
                            view[key] = list(cell) if key == "contents" else cell[0]
                if len(parts) == 3 and parts[2] != "ViewContents" and rb.num_rows:
                    for column in rb.schema.names:
                        if column.startswith(parts[2] + ":"):
                            cell = rb.column(column)[rb.num_rows - 1].as_py()
                            if cell is not None:
                                view["properties"][column] = cell[0]
    except (RuntimeError, ValueError, OSError) as exc:
        raise RecordingError(f"cannot read the blueprint of {path}: {exc}") from exc
    return list(views.values())


def recording_blueprint(path: str | os.PathLike[str]) -> tuple[
        str, list[str], Callable[[int], rrb.Blueprint]]:
    """The default blueprint ``path`` was written with, rebuilt from its data:
    ``(application id, tab names, blueprint_for)`` where ``blueprint_for(k)`` is that
    blueprint with tab ``k`` active (e.g. to open a recording at a given tab; used by
    ``scripts/screenshot_recording.py``). Works for single-run and compare recordings."""
    from marine_pbc.io.recording.multi import compare_blueprint, extra_series_of
    from marine_pbc.io.recording.writer import prepare_run, run_plot_data, run_top_view

    path = Path(path)
    data = _load(path)
    runs = _runs_index(path, data)
    if runs is None:
        rec = _assemble(path, data, "", str(path))
        record = as_run_record(rec, f"recording {path}")
        prepared = [prepare_run(record)]
        t_range, frame = run_plot_data([("", prepared[0], ())]), run_top_view(prepared)
        tabs = blueprint_tabs(record.n, record.m, record.current is not None, t_range, frame)

        def single(k: int) -> rrb.Blueprint:
            return default_blueprint(record.n, record.m, record.current is not None,
                                     t_range=t_range, frame=frame, active_tab=k)

        return rec.application_id, [str(t.name) for t in tabs], single
    recs = [_assemble(path, data, r["prefix"], f"{path} ({r['name']})") for r in runs]
    prepared = [prepare_run(as_run_record(r)) for r in recs]
    names, prefixes = [r["name"] for r in runs], [r["prefix"] for r in runs]
    t_range = run_plot_data([(prefix, p, extra_series_of(p))
                             for prefix, p in zip(prefixes, prepared, strict=True)])
    frame = run_top_view(prepared)
    dofs = [p.n for p in prepared]

    def compare(k: int) -> rrb.Blueprint:
        return compare_blueprint(names, prefixes, dofs, t_range=t_range, frame=frame,
                                 active_tab=k)

    tabs = compare(0).root_container.contents
    return recs[0].application_id, [str(t.name) for t in tabs], compare
