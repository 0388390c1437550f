"""Write a run record as a rerun recording (``.rrd``) and read it back.

The file is written without a viewer (``rerun run.rrd`` opens it) and is meant
to be both a visual record and a data file: every time series is stored as
float64 ``rr.Scalars`` under an entity path that names it, so
:func:`read_recording` / :func:`record_from_recording` return the logged arrays
bit for bit.

Entity layout (``n`` = 3 or 6 DOF, ``m`` thrusters, pose names ``x, y, psi`` or
``x, y, z, phi, theta, psi``, velocity/force axis names ``u, v, r`` or
``u, v, w, p, q, r``):

==========================  ==================================================
``time/t``                  simulation time t [s] as float64 (the ``sim_time``
                            timeline is integer nanoseconds, so this series is
                            what makes ``t`` lossless)
``pose/<pose>``             η (heading continuous) [m, rad]
``reference/<pose>``        η* [m, rad]
``error/<pose>``            η̃ = η − η* [m, rad]
``velocity/<axis>``         ν [m/s, rad/s]
``tau_c/<axis>``            controller output τc [N, N m]
``disturbance/<axis>``      disturbance τd (body frame) [N, N m]
``zeta/<1..n>``             integrator state ζ
``Hd``                      closed-loop energy H_d (42)
``thrust/<1..m>``           commanded thruster forces [N]
``saturated/<1..m>``        1.0 where a thruster command hit its limit, else 0.0
``world``                   3D scene, NED view coordinates (``FRD``: x north,
                            y east, z down)
``world/vehicle``           vehicle pose per step (``Transform3D``: translation
                            and quaternion from η), body axes
``world/vehicle/hull``      box with the hull half extents (static)
``world/vehicle/thrusters`` thruster positions and directions (static arrows,
                            body frame)
``world/path``              travelled path (static line strip)
``world/reference_path``    reference path (static line strip)
``world/target``            reference position per step (point)
``plots/xy/...``            the same paths in the x–y plane for a 2D view
                            (``path``, ``reference``, ``vehicle``, ``target``)
``info/scenario``           scenario text (static text document)
``info/meta``               ``record.meta`` as JSON (static text document)
``info/version``            ``marine_pbc.__version__`` (static text document)
==========================  ==================================================

Every temporal series is indexed by the duration timeline ``sim_time``. All of
it is sent in bulk with ``send_columns`` (one call per entity), and the path
strips are logged once as static data.

Determinism: wall-clock log time and log ticks are disabled and the recording
id is a ``uuid5`` of the application id, the scenario text and the metadata, so
the same record gives the same recording id and identical series. The files are
not byte-identical: rerun gives every row and chunk a time-based id (TUID) when
it is logged, and the blueprint store gets a fresh random id.
"""

from __future__ import annotations

import json
import os
import uuid
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from rerun.error_utils import RerunWarning

from marine_pbc import __version__
from marine_pbc.errors import RecordingError
from marine_pbc.record import POSE_NAMES, VELOCITY_NAMES, RunRecord

TIMELINE = "sim_time"
"""Name of the (duration) timeline every temporal entity is indexed by."""

TIME_ENTITY = "time/t"
SCENARIO_ENTITY = "info/scenario"
META_ENTITY = "info/meta"
VERSION_ENTITY = "info/version"

RECORDING_NAMESPACE = uuid.UUID("0b8a3f4e-2d5c-5f7e-9a61-6d3c1e2b4a70")
"""Namespace of the deterministic (uuid5) recording ids."""

_SCENE_PREFIXES = ("world/", "plots/")
_SCALARS_COLUMN = "Scalars:scalars"
_TEXT_COLUMN = "TextDocument:text"

# Colours (RGB) used in the viewer.
_ACTUAL = (31, 119, 180)
_REFERENCE = (255, 127, 14)
_ERROR = (214, 39, 40)

_PATH_RADIUS = 0.02
"""Line/point radius in the path views [m]."""

_ARROW_LENGTH_FACTOR = 0.8
"""Thruster arrow length as a multiple of the largest hull half extent."""

# (attribute of RunRecord, entity prefix, names kind) for the (N, n) / (N, m) arrays.
_GROUPS: tuple[tuple[str, str, str], ...] = (
    ("eta", "pose", "pose"),
    ("eta_ref", "reference", "pose"),
    ("error", "error", "pose"),
    ("nu", "velocity", "velocity"),
    ("tau_c", "tau_c", "velocity"),
    ("tau_d", "disturbance", "velocity"),
    ("zeta", "zeta", "index_n"),
    ("thrust", "thrust", "index_m"),
    ("saturated", "saturated", "index_m"),
)


@dataclass(frozen=True)
class VehicleGeometry:
    """Geometry drawn in the 3D view (body frame: x forward, y starboard, z down).

    Attributes
    ----------
    thruster_positions : (m, 3) thruster positions [m].
    thruster_directions : (m, 3) unit thrust directions.
    half_extents : (3,) hull box half sizes [m].
    """

    thruster_positions: np.ndarray
    thruster_directions: np.ndarray
    half_extents: np.ndarray

    def __post_init__(self) -> None:
        pos = np.asarray(self.thruster_positions, dtype=float)
        dirs = np.asarray(self.thruster_directions, dtype=float)
        half = np.asarray(self.half_extents, dtype=float)
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise RecordingError(f"thruster_positions: expected shape (m, 3), got {pos.shape}")
        if dirs.shape != pos.shape:
            raise RecordingError(
                f"thruster_directions: expected shape {pos.shape}, got {dirs.shape}")
        if half.shape != (3,) or not np.all(half > 0):
            raise RecordingError(f"half_extents: expected 3 positive sizes, got {half!r}")
        object.__setattr__(self, "thruster_positions", pos)
        object.__setattr__(self, "thruster_directions", dirs)
        object.__setattr__(self, "half_extents", half)


@dataclass
class Recording:
    """What :func:`read_recording` returns.

    ``series`` maps entity paths (``"pose/x"``, ``"thrust/1"``, ``"Hd"``, ...,
    without a leading slash) to (N,) float64 arrays sorted by time; ``t`` is
    the float64 ``time/t`` series and ``sim_time_ns`` the timeline itself.
    ``recording["pose/x"]`` and ``recording["t"]`` also work.
    """

    t: np.ndarray
    sim_time_ns: np.ndarray
    series: dict[str, np.ndarray]
    scenario_text: str | None
    meta: dict[str, Any]
    version: str | None
    application_id: str
    recording_id: str
    has_blueprint: bool
    static_entities: list[str] = field(default_factory=list)

    def __getitem__(self, key: str) -> np.ndarray:
        if key == "t":
            return self.t
        return self.series[key]

    def __contains__(self, key: object) -> bool:
        return key == "t" or key in self.series


# ---------------------------------------------------------------------------
# layout


def _names(kind: str, n: int, m: int) -> tuple[str, ...]:
    if kind == "pose":
        return POSE_NAMES[n]
    if kind == "velocity":
        return VELOCITY_NAMES[n]
    if kind == "index_n":
        return tuple(str(i + 1) for i in range(n))
    return tuple(str(j + 1) for j in range(m))


def series_layout(n: int, m: int) -> list[tuple[str, str, int | None]]:
    """``(entity path, RunRecord attribute, column or None)`` of every logged series."""
    if n not in POSE_NAMES:
        raise RecordingError(f"n must be 3 or 6, got {n}")
    layout: list[tuple[str, str, int | None]] = [(TIME_ENTITY, "t", None)]
    for attr, prefix, kind in _GROUPS:
        for i, name in enumerate(_names(kind, n, m)):
            layout.append((f"{prefix}/{name}", attr, i))
    layout.append(("Hd", "Hd", None))
    return layout


def default_blueprint(n: int, m: int) -> rrb.Blueprint:
    """Viewer layout after the paper's Figures 1–6 (one tab per group of figures).

    Tabs: the x–y path against the reference (Fig. 1/4, 2D top view and 3D
    scene); per-DOF position with reference, error and velocity (Fig. 2/5 and
    the left column of Fig. 3/6); forces and torque τc (right column of
    Fig. 3/6), thrusters, saturation and disturbance; H_d and ζ; scenario text.
    """
    pose, vel = POSE_NAMES[n], VELOCITY_NAMES[n]

    def ts(name: str, *entities: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(name=name, contents=[f"/{e}" for e in entities])

    path_tab = rrb.Horizontal(
        rrb.Spatial2DView(name="x–y path vs reference (Fig. 1, 4; top view)",
                          origin="/plots/xy"),
        rrb.Spatial3DView(name="vehicle (NED)", origin="/world"),
        name="Path",
    )
    motion_tab = rrb.Horizontal(
        *[
            rrb.Vertical(
                ts(f"{p} and {p}*", f"pose/{p}", f"reference/{p}"),
                ts(f"error {p}", f"error/{p}"),
                ts(f"velocity {v}", f"velocity/{v}"),
            )
            for p, v in zip(pose, vel, strict=True)
        ],
        name="Motion (Fig. 2, 5; 3, 6 left)",
    )
    forces_tab = rrb.Vertical(
        rrb.Horizontal(*[ts(f"tau_c {v}", f"tau_c/{v}") for v in vel]),
        rrb.Horizontal(
            ts("thrust", "thrust/**"),
            ts("saturated", "saturated/**"),
            ts("disturbance tau_d", "disturbance/**"),
        ),
        name="Forces (Fig. 3, 6 right)",
    )
    energy_tab = rrb.Horizontal(ts("H_d", "Hd"), ts("zeta", "zeta/**"), name="H_d, zeta")
    info_tab = rrb.Horizontal(
        rrb.TextDocumentView(name="scenario", origin=f"/{SCENARIO_ENTITY}"),
        rrb.TextDocumentView(name="meta", origin=f"/{META_ENTITY}"),
        name="Scenario",
    )
    return rrb.Blueprint(
        rrb.Tabs(path_tab, motion_tab, forces_tab, energy_tab, info_tab),
        collapse_panels=False,
    )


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
    expect = {"Hd": (N,), "thrust": (N, m), "saturated": (N, m)}
    for attr in RunRecord.SERIES[1:]:
        a = np.asarray(getattr(record, attr))
        shape = expect.get(attr, (N, n))
        if a.shape != shape:
            raise RecordingError(f"record.{attr}: expected shape {shape}, got {a.shape}")
        out[attr] = a.astype(np.float64, copy=False)
    if not np.all(np.isfinite(t)):
        raise RecordingError("record.t contains non-finite times")
    return out


def _time_column(t: np.ndarray) -> tuple[rr.TimeColumn, np.ndarray]:
    # rr.TimeColumn(duration=<float seconds>) truncates t*1e9 towards zero
    # (0.29 s -> 289999999 ns); round to the nearest nanosecond instead.
    ns = np.rint(t * 1e9).astype(np.int64)
    if ns.size > 1 and not np.all(np.diff(ns) > 0):
        raise RecordingError("record.t must be strictly increasing (at 1 ns resolution)")
    return rr.TimeColumn(TIMELINE, duration=ns.astype("timedelta64[ns]")), ns


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, (set, frozenset)):
        return sorted(obj, key=repr)
    if isinstance(obj, Path):
        return str(obj)
    return repr(obj)


def meta_json(meta: dict[str, Any]) -> str:
    """``meta`` as deterministic JSON (sorted keys; numpy values as lists/numbers;
    anything else not JSON-serializable as its ``repr``)."""
    return json.dumps(meta, sort_keys=True, indent=2, default=_json_default)


def _recording_id(application_id: str, scenario_text: str | None, meta_text: str) -> str:
    key = f"{application_id}\n{scenario_text or ''}\n{meta_text}"
    return str(uuid.uuid5(RECORDING_NAMESPACE, key))


def _quaternions(eta: np.ndarray, n: int) -> np.ndarray:
    """(N, 4) quaternions ``[x, y, z, w]`` of the ZYX Euler angles in η (body → NED)."""
    if n == 6:
        phi, theta, psi = eta[:, 3], eta[:, 4], eta[:, 5]
    else:
        psi = eta[:, 2]
        phi = theta = np.zeros_like(psi)
    cr, sr = np.cos(phi / 2), np.sin(phi / 2)
    cp, sp = np.cos(theta / 2), np.sin(theta / 2)
    cy, sy = np.cos(psi / 2), np.sin(psi / 2)
    q = np.empty((eta.shape[0], 4))
    q[:, 0] = sr * cp * cy - cr * sp * sy
    q[:, 1] = cr * sp * cy + sr * cp * sy
    q[:, 2] = cr * cp * sy - sr * sp * cy
    q[:, 3] = cr * cp * cy + sr * sp * sy
    return q


def _positions3(eta: np.ndarray, n: int) -> np.ndarray:
    if n == 6:
        return np.ascontiguousarray(eta[:, :3])
    out = np.zeros((eta.shape[0], 3))
    out[:, :2] = eta[:, :2]
    return out


def _finite_rows(points: np.ndarray) -> np.ndarray:
    return points[np.all(np.isfinite(points), axis=1)]


def _log_series(stream: rr.RecordingStream, arrays: dict[str, np.ndarray], n: int, m: int,
                time_col: rr.TimeColumn) -> None:
    for entity, attr, col in series_layout(n, m):
        values = arrays[attr] if col is None else arrays[attr][:, col]
        if entity != TIME_ENTITY:
            prefix = entity.split("/", 1)[0]
            color = {"reference": _REFERENCE, "error": _ERROR}.get(prefix, _ACTUAL)
            label = entity if prefix not in ("pose", "reference") else (
                entity.split("/", 1)[1] + ("*" if prefix == "reference" else ""))
            stream.log(entity, rr.SeriesLines(names=[label], colors=[color]), static=True,
                       strict=True)
        stream.send_columns(
            entity,
            indexes=[time_col],
            columns=rr.Scalars.columns(scalars=np.ascontiguousarray(values)),
            strict=True,
        )


def _log_scene(stream: rr.RecordingStream, arrays: dict[str, np.ndarray], n: int, m: int,
               time_col: rr.TimeColumn, vehicle: VehicleGeometry | None) -> None:
    eta, eta_ref = arrays["eta"], arrays["eta_ref"]
    pos, ref = _positions3(eta, n), _positions3(eta_ref, n)

    # NED: x forward (north), y right (east), z down. (rr.ViewCoordinates.RIGHT_HAND_Z_DOWN
    # is x right, y back, z down: also right-handed z-down, but not x-forward.)
    stream.log("world", rr.ViewCoordinates.FRD, static=True, strict=True)
    stream.send_columns(
        "world/vehicle",
        indexes=[time_col],
        columns=rr.Transform3D.columns(translation=pos, quaternion=_quaternions(eta, n)),
        strict=True,
    )
    size = 0.5 if vehicle is None else float(np.max(vehicle.half_extents))
    stream.log("world/vehicle", rr.TransformAxes3D(axis_length=1.5 * size), static=True,
               strict=True)
    if vehicle is not None:
        if vehicle.thruster_positions.shape[0] != m:
            raise RecordingError(
                f"vehicle has {vehicle.thruster_positions.shape[0]} thrusters, record has m = {m}")
        stream.log("world/vehicle/hull",
                   rr.Boxes3D(half_sizes=[vehicle.half_extents], colors=[(200, 200, 60)]),
                   static=True, strict=True)
        if m > 0:
            stream.log(
                "world/vehicle/thrusters",
                rr.Arrows3D(
                    origins=vehicle.thruster_positions,
                    vectors=vehicle.thruster_directions * (_ARROW_LENGTH_FACTOR * size),
                    labels=[f"T{j + 1}" for j in range(m)],
                    colors=[(230, 80, 40)],
                ),
                static=True, strict=True,
            )
    stream.log("world/path", rr.LineStrips3D([_finite_rows(pos)], colors=[_ACTUAL],
                                             radii=[_PATH_RADIUS]), static=True, strict=True)
    stream.log("world/reference_path",
               rr.LineStrips3D([_finite_rows(ref)], colors=[_REFERENCE], radii=[_PATH_RADIUS]),
               static=True, strict=True)
    stream.send_columns("world/target", indexes=[time_col],
                        columns=rr.Points3D.columns(positions=ref), strict=True)
    stream.log("world/target", rr.Points3D.from_fields(colors=[_REFERENCE], radii=[0.05]),
               static=True, strict=True)

    # 2D top view: rerun's 2D space is x right, y down, which for (x north, y east)
    # is the view from above (the paper's figures draw y upwards, a mirror image).
    xy, xy_ref = pos[:, :2], ref[:, :2]
    stream.log("plots/xy/reference",
               rr.LineStrips2D([_finite_rows(xy_ref)], colors=[_REFERENCE], radii=[_PATH_RADIUS],
                               labels=["reference"]), static=True, strict=True)
    stream.log("plots/xy/path",
               rr.LineStrips2D([_finite_rows(xy)], colors=[_ACTUAL], radii=[_PATH_RADIUS],
                               labels=["position"]), static=True, strict=True)
    stream.send_columns("plots/xy/vehicle", indexes=[time_col],
                        columns=rr.Points2D.columns(positions=xy), strict=True)
    stream.log("plots/xy/vehicle", rr.Points2D.from_fields(colors=[_ACTUAL], radii=[0.08]),
               static=True, strict=True)
    stream.send_columns("plots/xy/target", indexes=[time_col],
                        columns=rr.Points2D.columns(positions=xy_ref), strict=True)
    stream.log("plots/xy/target", rr.Points2D.from_fields(colors=[_REFERENCE], radii=[0.06]),
               static=True, strict=True)


def _remove(path: str) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def write_recording(
    record: RunRecord,
    path: str | os.PathLike[str],
    *,
    scenario_text: str | None = None,
    vehicle: VehicleGeometry | None = None,
    application_id: str = "marine_pbc",
    recording_id: str | None = None,
) -> Path:
    """Write ``record`` as a rerun recording at ``path`` (atomically) and return the path.

    Rows written: ``record.length`` rows when it is set (> 0), otherwise all
    rows. ``recording_id`` defaults to a uuid5 of the application id, the
    scenario text and the metadata. The data go to a temporary file in the same
    directory that replaces ``path`` only once complete; on any error it is
    removed and :class:`RecordingError` is raised.
    """
    path = Path(path)
    record = _rows(record)
    arrays = _checked_arrays(record)
    n, m = record.n, record.m
    if vehicle is not None and vehicle.thruster_positions.shape[0] != m:
        raise RecordingError(
            f"vehicle has {vehicle.thruster_positions.shape[0]} thrusters, record has m = {m}")
    time_col, _ = _time_column(arrays["t"])
    try:
        meta_text = meta_json(record.meta)
    except (TypeError, ValueError) as exc:
        raise RecordingError(f"record.meta cannot be written as JSON: {exc}") from exc
    rec_id = recording_id or _recording_id(application_id, scenario_text, meta_text)

    directory = path.parent
    if not directory.is_dir():
        raise RecordingError(f"cannot write recording {path}: directory {directory} does not exist")
    # A fresh name rather than tempfile.mkstemp: rerun creates the file itself, so it
    # gets the usual permissions (umask) instead of mkstemp's 0600.
    tmp = str(directory / f".{path.name}.{os.getpid()}.{uuid.uuid4().hex}.tmp")

    stream: rr.RecordingStream | None = None
    try:
        # send_properties=False: the automatic recording properties carry the
        # wall-clock start time; the name is sent explicitly below.
        stream = rr.RecordingStream(application_id, recording_id=rec_id, send_properties=False)
        if not stream.is_enabled():
            raise RecordingError(
                f"cannot write recording {path}: rerun logging is disabled "
                "(is RERUN=off set in the environment?)")
        stream.set_log_time_enabled(False)
        stream.set_log_tick_enabled(False)
        stream.save(tmp, default_blueprint=default_blueprint(n, m))
        stream.send_recording_name(path.stem)
        if scenario_text is not None:
            stream.log(SCENARIO_ENTITY,
                       rr.TextDocument(scenario_text, media_type=rr.MediaType.TEXT),
                       static=True, strict=True)
        stream.log(META_ENTITY, rr.TextDocument(meta_text, media_type=rr.MediaType.TEXT),
                   static=True, strict=True)
        stream.log(VERSION_ENTITY, rr.TextDocument(__version__, media_type=rr.MediaType.TEXT),
                   static=True, strict=True)
        _log_series(stream, arrays, n, m, time_col)
        _log_scene(stream, arrays, n, m, time_col, vehicle)
        stream.flush()
        stream.disconnect()  # closes the file sink (writes the footer)
        stream = None
        os.replace(tmp, path)
    except BaseException as exc:
        if stream is not None:
            try:
                stream.disconnect()
            except Exception:  # noqa: BLE001 - already failing; keep the first error
                pass
        _remove(tmp)
        if isinstance(exc, RecordingError) or not isinstance(exc, Exception):
            raise
        raise RecordingError(f"cannot write recording {path}: {exc}") from exc
    return path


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
        if _TEXT_COLUMN in rb.schema.names and rb.num_rows:
            cell = rb.column(_TEXT_COLUMN)[rb.num_rows - 1].as_py()
            if cell:
                text = cell[0]
    return text


def read_recording(path: str | os.PathLike[str]) -> Recording:
    """Read a recording written by :func:`write_recording` (no viewer needed).

    Raises :class:`RecordingError` when the file is missing, not an RRD file,
    truncated, or lacks the series layout (e.g. series of different lengths).
    """
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"recording {path} does not exist")
    times: dict[str, list[np.ndarray]] = {}
    values: dict[str, list[np.ndarray]] = {}
    static: dict[str, list[Any]] = {}
    try:
        with warnings.catch_warnings():
            # rerun warns about a file without footer; the store() check below turns
            # that into an error (write_recording always writes the footer, so its
            # absence means the file was cut short, maybe at a message boundary).
            warnings.simplefilter("ignore", RerunWarning)
            reader = rr.chunk.RrdReader(path)
        stores = reader.recordings()
        if not stores:
            raise RecordingError(f"recording {path} contains no recording store")
        store = stores[0]
        try:
            reader.store(store=store)
        except (RuntimeError, ValueError) as exc:
            raise RecordingError(
                f"recording {path} is incomplete (no footer; truncated?): {exc}") from exc
        has_blueprint = bool(reader.blueprints())
        for chunk in reader.stream(store=store):
            entity = chunk.entity_path.lstrip("/")
            if not chunk.is_static and entity.startswith(_SCENE_PREFIXES):
                continue  # visual-only data, not needed to rebuild the record
            rb = chunk.to_record_batch()
            if chunk.is_static:
                static.setdefault(entity, []).append(rb)
                continue
            if _SCALARS_COLUMN not in rb.schema.names or TIMELINE not in rb.schema.names:
                continue
            ns = rb.column(TIMELINE).cast("int64").to_numpy()
            times.setdefault(entity, []).append(ns)
            values.setdefault(entity, []).append(_single_values(rb.column(_SCALARS_COLUMN),
                                                                entity))
    except RecordingError:
        raise
    except (RuntimeError, ValueError, OSError) as exc:
        raise RecordingError(f"cannot read recording {path}: {exc}") from exc

    if TIME_ENTITY not in times:
        raise RecordingError(f"recording {path} has no {TIME_ENTITY} series")
    series: dict[str, np.ndarray] = {}
    ref_ns: np.ndarray | None = None
    for entity in times:
        ns = np.concatenate(times[entity])
        vals = np.concatenate(values[entity])
        order = np.argsort(ns, kind="stable")
        ns, vals = ns[order], vals[order]
        if entity == TIME_ENTITY:
            ref_ns = ns
        series[entity] = vals
        times[entity] = [ns]
    assert ref_ns is not None
    for entity in series:
        ns = times[entity][0]
        if ns.shape != ref_ns.shape or not np.array_equal(ns, ref_ns):
            raise RecordingError(
                f"recording {path}: series {entity} has {ns.size} rows on other times than "
                f"{TIME_ENTITY} ({ref_ns.size} rows)")
    t = series.pop(TIME_ENTITY)

    meta_text = _last_text(static.get(META_ENTITY, []))
    try:
        meta = json.loads(meta_text) if meta_text else {}
    except json.JSONDecodeError as exc:
        raise RecordingError(f"recording {path}: {META_ENTITY} is not valid JSON: {exc}") from exc
    return Recording(
        t=t,
        sim_time_ns=ref_ns,
        series=series,
        scenario_text=_last_text(static.get(SCENARIO_ENTITY, [])),
        meta=meta,
        version=_last_text(static.get(VERSION_ENTITY, [])),
        application_id=store.application_id,
        recording_id=store.recording_id,
        has_blueprint=has_blueprint,
        static_entities=sorted(static),
    )


def record_from_recording(path: str | os.PathLike[str]) -> RunRecord:
    """Rebuild the :class:`RunRecord` that was written to ``path``.

    ``n`` and ``m`` are inferred from the entity names; ``meta`` is the parsed
    JSON (tuples come back as lists, non-JSON values as their ``repr``).
    """
    rec = read_recording(path)
    keys = set(rec.series)
    n = next((k for k, names in POSE_NAMES.items()
              if {f"pose/{p}" for p in names} == {s for s in keys if s.startswith("pose/")}),
             None)
    if n is None:
        raise RecordingError(f"recording {path}: pose series do not match 3 or 6 DOF")
    m = sum(1 for s in keys if s.startswith("thrust/"))
    N = rec.t.shape[0]
    cols: dict[str, list[tuple[int, np.ndarray]]] = {}
    for entity, attr, col in series_layout(n, m):
        if entity == TIME_ENTITY:
            continue
        if entity not in rec.series:
            raise RecordingError(f"recording {path}: series {entity} is missing")
        cols.setdefault(attr, []).append((col if col is not None else 0, rec.series[entity]))

    def stack(attr: str, width: int) -> np.ndarray:
        out = np.empty((N, width))
        for i, v in cols.get(attr, []):
            out[:, i] = v
        return out

    sat = stack("saturated", m)
    if not np.all((sat == 0.0) | (sat == 1.0)):
        raise RecordingError(f"recording {path}: saturated series hold values other than 0/1")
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
        zeta=stack("zeta", n),
        Hd=rec.series["Hd"].copy(),
        tau_d=stack("tau_d", n),
        saturated=sat.astype(bool),
        meta=rec.meta,
        length=N,
    )


__all__ = [
    "Recording",
    "RecordingError",
    "VehicleGeometry",
    "default_blueprint",
    "meta_json",
    "read_recording",
    "record_from_recording",
    "series_layout",
    "write_recording",
]
