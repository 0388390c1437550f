"""Write a run record as a rerun recording, atomically (temp file + rename)."""

from __future__ import annotations

import json
import os
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from marine_pbc import __version__
from marine_pbc.errors import RecordingError
from marine_pbc.record import CURRENT_COMPONENTS, POSE_NAMES, RunRecord
from marine_pbc.recording.layout import (
    _ACTUAL,
    _ARROW_LENGTH_FACTOR,
    _ERROR,
    _PATH_RADIUS,
    _REFERENCE,
    META_ENTITY,
    RECORDING_NAMESPACE,
    SCENARIO_ENTITY,
    TIME_ENTITY,
    TIMELINE,
    VERSION_ENTITY,
    VehicleGeometry,
    default_blueprint,
    series_layout,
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
    if record.current is not None:  # ocean current (NED) and the relative velocity
        cur = np.asarray(record.current, dtype=np.float64)
        if cur.shape != (N, CURRENT_COMPONENTS[n]):
            raise RecordingError(f"record.current: expected shape {(N, CURRENT_COMPONENTS[n])}, "
                                 f"got {cur.shape}")
        out["current"], out["nu_r"] = cur, record.relative_velocity()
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
    for entity, attr, col in series_layout(n, m, "current" in arrays):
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
        stream.save(tmp, default_blueprint=default_blueprint(n, m, record.current is not None))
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


