"""What the recording's entities hold: record arrays as rerun archetypes and chunks.

The static scene (series styles, NED view coordinates, hull, thrusters, point
styles) is logged through archetypes; the long path strips and the temporal
data (every series, the vehicle pose, the targets) are built as chunks, a slice
of rows at a time (see :mod:`marine_pbc.io.recording.writer`).

Every function takes the run's entity ``prefix`` (``""`` for a single run; e.g.
``runs/paper_circle/pid`` in a compare recording, :mod:`marine_pbc.io.recording.multi`)
and, for one run among several, its :class:`RunStyle` (one colour and name for all
its series, path, vehicle and hull; the view coordinates are then the caller's).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np
import rerun as rr
from rerun.chunk import Chunk

from marine_pbc.io.recording.layout import (
    ACTUAL_COLOR,
    ARROW_LENGTH_FACTOR,
    PATH_RADIUS,
    REFERENCE_COLOR,
    TIME_ENTITY,
    TIMELINE,
    RunStyle,
    TopView,
    VehicleGeometry,
    degree_series,
    series_layout,
    series_style,
)

_HULL = (200, 200, 60)


def entity_at(prefix: str, entity: str) -> str:
    """``entity`` under ``prefix`` (itself when the prefix is empty)."""
    return f"{prefix}/{entity}" if prefix else entity


def quaternions(eta: np.ndarray, n: int) -> np.ndarray:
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


def _positions3(eta: np.ndarray, n: int, dtype: type = np.float64) -> np.ndarray:
    if n == 6:
        return np.ascontiguousarray(eta[:, :3], dtype=dtype)
    out = np.zeros((eta.shape[0], 3), dtype=dtype)
    out[:, :2] = eta[:, :2]
    return out


def _finite_rows(points: np.ndarray) -> np.ndarray:
    return points[np.all(np.isfinite(points), axis=1)]


def log_scene(stream: rr.RecordingStream, arrays: dict[str, np.ndarray], n: int, m: int,
               vehicle: VehicleGeometry | None, prefix: str = "",
               style: RunStyle | None = None,
               extra_series: Sequence[str] = (), frame: TopView | None = None) -> None:
    """The small static data: series styles, view coordinates, hull, thrusters, point styles
    (the path strips are :func:`_path_chunks`); ``extra_series`` are further series
    entities (styled like the run's others); ``frame``: the top view's grid, compass and
    legend (:func:`log_top_view_frame`, single run only)."""
    entities = [e for e, _attr, _col in series_layout(n, m, "current" in arrays)
                if e != TIME_ENTITY]
    degrees = [e for e, _attr, _col in degree_series(n)]
    for entity in [*entities, *degrees, *extra_series]:
        label, color = series_style(entity)
        if style is not None:  # one run among several: named and coloured by the run
            label, color = style.label, style.color
        stream.log(entity_at(prefix, entity), rr.SeriesLines(names=[label], colors=[color]),
                   static=True, strict=True)
    if style is None:
        # NED: x forward (north), y right (east), z down. (rr.ViewCoordinates.RIGHT_HAND_Z_DOWN
        # is x right, y back, z down: also right-handed z-down, but not x-forward.)
        stream.log("world", rr.ViewCoordinates.FRD, static=True, strict=True)
    actual = ACTUAL_COLOR if style is None else style.color
    size = 0.5 if vehicle is None else float(np.max(vehicle.half_extents))
    stream.log(entity_at(prefix, "world/vehicle"), rr.TransformAxes3D(axis_length=1.5 * size),
               static=True, strict=True)
    if vehicle is not None:
        stream.log(entity_at(prefix, "world/vehicle/hull"),
                   rr.Boxes3D(half_sizes=[vehicle.half_extents],
                              colors=[_HULL if style is None else style.color]),
                   static=True, strict=True)
        if m > 0:
            stream.log(
                entity_at(prefix, "world/vehicle/thrusters"),
                rr.Arrows3D(
                    origins=vehicle.thruster_positions,
                    vectors=vehicle.thruster_directions * (ARROW_LENGTH_FACTOR * size),
                    labels=[f"T{j + 1}" for j in range(m)],
                    colors=[(230, 80, 40)],
                ),
                static=True, strict=True,
            )
    stream.log(entity_at(prefix, "world/target"),
               rr.Points3D.from_fields(colors=[REFERENCE_COLOR], radii=[0.05]),
               static=True, strict=True)
    stream.log(entity_at(prefix, "plots/xy/vehicle"),
               rr.Points2D.from_fields(colors=[actual], radii=[0.08]),
               static=True, strict=True)
    stream.log(entity_at(prefix, "plots/xy/target"),
               rr.Points2D.from_fields(colors=[REFERENCE_COLOR], radii=[0.06]),
               static=True, strict=True)
    if style is None and frame is not None:
        log_top_view_frame(stream, frame, [("path", ACTUAL_COLOR), ("reference", REFERENCE_COLOR)])


TOP_VIEW_FRAME = "plots/xy/frame"
"""The top view's grid, tick labels, compass and legend (static; under the 2-D view's
origin in a single run, at the root of a compare recording)."""

_GRID = (110, 110, 110)
_COMPASS = (240, 200, 60)
_GRID_RADIUS = 0.5
"""Grid line width [ui points] (a negative radius in rerun is a size in ui points)."""


def log_top_view_frame(stream: rr.RecordingStream, frame: TopView,
                       legend: Sequence[tuple[str, tuple[int, int, int]]],
                       entity: str = TOP_VIEW_FRAME) -> None:
    """Grid lines every ``frame.step`` metres labelled ``N = ...`` / ``E = ...``, a
    compass (arrows N and E) and a legend (a coloured dot per ``(label, colour)``, right
    of the paths) in top-view coordinates (:meth:`TopView.to_view`)."""
    (e0, e1), (n0, n1), step = frame.east, frame.north, frame.step
    strips, tick_pos, tick_text = [], [], []
    for north in np.arange(np.ceil(n0 / step), np.floor(n1 / step) + 1) * step:
        strips.append([[e0, -north], [e1, -north]])
        tick_pos.append([e0 - 0.07 * (e1 - e0), -north])
        tick_text.append(f"N {north:g} m")
    for east in np.arange(np.ceil(e0 / step), np.floor(e1 / step) + 1) * step:
        strips.append([[east, -n0], [east, -n1]])
        tick_pos.append([east, -n0 + 0.02 * (n1 - n0)])
        tick_text.append(f"E {east:g} m")
    stream.log(f"{entity}/grid", rr.LineStrips2D(strips, colors=[_GRID], radii=[-_GRID_RADIUS],
                                                 draw_order=1.0), static=True, strict=True)
    stream.log(f"{entity}/ticks", rr.Points2D(tick_pos, labels=tick_text, colors=[_GRID],
                                              radii=[-1.0], show_labels=True, draw_order=2.0),
               static=True, strict=True)
    span = n1 - n0
    length = 0.12 * span
    corner = [frame.legend_east + 0.12 * span, -(n1 - 0.22 * span)]
    stream.log(f"{entity}/compass",
               rr.Arrows2D(origins=[corner, corner], vectors=[[0.0, -length], [length, 0.0]],
                           labels=["N (x)", "E (y)"], colors=[_COMPASS], radii=[-2.0],
                           show_labels=True), static=True, strict=True)
    rows = np.arange(len(legend))
    stream.log(f"{entity}/legend",
               rr.Points2D(np.stack([np.full(len(legend), frame.legend_east + 0.06 * span),
                                     -(n1 - 0.35 * span) + 0.07 * span * rows], axis=1),
                           labels=[label for label, _ in legend],
                           colors=[c for _, c in legend], radii=[-5.0], show_labels=True),
               static=True, strict=True)


def path_chunks(arrays: dict[str, np.ndarray], n: int, prefix: str = "",
                 style: RunStyle | None = None) -> Iterator[Chunk]:
    """The whole paths as static line strips (3D scene and 2D top view).

    Built as chunks directly (float32, as rerun stores them) rather than logged:
    a logged strip of a long run would be copied several times on its way.
    """
    pos = _positions3(arrays["eta"], n, np.float32)
    ref = _positions3(arrays["eta_ref"], n, np.float32)
    actual = ACTUAL_COLOR if style is None else style.color
    for entity, points, color in (
            ("world/path", pos, actual),
            ("world/reference_path", ref, REFERENCE_COLOR),
            # 2D top view, north up and east right (TopView.to_view); no labels on the
            # strips (rerun puts them mid-strip, where they pile up): the legend names them
            ("plots/xy/reference", TopView.to_view(ref[:, :2]), REFERENCE_COLOR),
            ("plots/xy/path", TopView.to_view(pos[:, :2]), actual)):
        strip = _finite_rows(points)
        if points.shape[1] == 3:
            columns = rr.LineStrips3D.columns(strips=[strip], colors=[color],
                                              radii=[PATH_RADIUS])
        else:
            columns = rr.LineStrips2D.columns(strips=[np.ascontiguousarray(strip)],
                                              colors=[color], radii=[PATH_RADIUS])
        yield Chunk.from_columns(entity_at(prefix, entity), indexes=[], columns=columns)
        del strip, columns


def temporal_chunks(arrays: dict[str, np.ndarray], ns: np.ndarray, n: int, m: int,
                     s: int, e: int, prefix: str = "",
                     extra_series: Sequence[tuple[str, np.ndarray]] = ()) -> Iterator[Chunk]:
    """The chunks of rows ``s:e`` of every temporal entity (series, the ``(entity, (N,)
    array)`` pairs of ``extra_series``, then scene)."""
    time_col = rr.TimeColumn(TIMELINE, duration=ns[s:e].astype("timedelta64[ns]"))
    series = [(entity, arrays[attr] if col is None else arrays[attr][:, col])
              for entity, attr, col in series_layout(n, m, "current" in arrays)]
    for entity, a in [*series, *extra_series]:
        yield Chunk.from_columns(
            entity_at(prefix, entity), indexes=[time_col],
            columns=rr.Scalars.columns(scalars=np.ascontiguousarray(a[s:e], dtype=np.float64)))
    for entity, attr, col in degree_series(n):  # plot-only copies in degrees
        yield Chunk.from_columns(
            entity_at(prefix, entity), indexes=[time_col],
            columns=rr.Scalars.columns(scalars=np.degrees(
                np.asarray(arrays[attr][s:e, col], dtype=np.float64))))
    eta, eta_ref = arrays["eta"][s:e], arrays["eta_ref"][s:e]
    pos, ref = _positions3(eta, n), _positions3(eta_ref, n)
    yield Chunk.from_columns(
        entity_at(prefix, "world/vehicle"), indexes=[time_col],
        columns=rr.Transform3D.columns(translation=pos, quaternion=quaternions(eta, n)))
    yield Chunk.from_columns(entity_at(prefix, "world/target"), indexes=[time_col],
                             columns=rr.Points3D.columns(positions=ref))
    yield Chunk.from_columns(entity_at(prefix, "plots/xy/vehicle"), indexes=[time_col],
                             columns=rr.Points2D.columns(positions=TopView.to_view(pos[:, :2])))
    yield Chunk.from_columns(entity_at(prefix, "plots/xy/target"), indexes=[time_col],
                             columns=rr.Points2D.columns(positions=TopView.to_view(ref[:, :2])))
