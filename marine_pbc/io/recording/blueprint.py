"""The recording's default blueprint: the tabs of plots, the top view and the side panels.

Every view shows the whole run (:func:`full_run_axis`), legends sit in the emptiest corner
of their plot (:class:`PlotData`), and the series are named and coloured as in
:mod:`marine_pbc.io.recording.layout`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import rerun.blueprint as rrb

from marine_pbc.io.recording.layout import (
    ANGLES,
    CURRENT_ENTITY,
    DEGREES_ROOT,
    META_ENTITY,
    RATES,
    SCENARIO_ENTITY,
    TIMELINE,
    TopView,
    symbol,
)
from marine_pbc.record import POSE_NAMES, VELOCITY_NAMES


def full_run_axis(t_range: tuple[float, float] | None) -> dict[str, Any]:
    """Keyword arguments of a :class:`rrb.TimeSeriesView` that show the whole run: every
    sample visible (infinite time range, not rerun's window around the cursor) and the
    time axis spanning ``t_range`` [s] when known."""
    everything = rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                      end=rrb.TimeRangeBoundary.infinite())
    out: dict[str, Any] = {"time_ranges": [everything]}
    if t_range is not None:
        out["axis_x"] = rrb.TimeAxis(view_range=rrb.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=float(t_range[0])),
            end=rrb.TimeRangeBoundary.absolute(seconds=float(t_range[1]))))
    return out


LEGEND_CORNERS = ("RightTop", "LeftTop", "RightBottom", "LeftBottom")
"""Corners a plot legend may take, in order of preference on a tie."""

LEGEND_WIDTH = 0.35
"""Width of a legend box, as a fraction of the plot (a guess at rerun's layout, generous
for names like ``paper_circle/backstepping``)."""

LEGEND_ROW_HEIGHT = 0.07
"""Height of one legend entry as a fraction of the plot (plus a margin of one row)."""

PLOT_SAMPLES = 2000
"""Samples per series kept to choose the legend's corner (a stride through the run)."""


@dataclass(frozen=True)
class PlotData:
    """What the plots will show, to keep their legends off the data: ``samples`` maps an
    entity path (with the leading ``/``) to ``(t, y)``, the series every so many rows
    (:data:`PLOT_SAMPLES`); ``t_range`` [s] is the whole run."""

    t_range: tuple[float, float]
    samples: dict[str, tuple[np.ndarray, np.ndarray]]

    def series(self, entities: list[str]) -> list[tuple[np.ndarray, np.ndarray]]:
        out = []
        for e in entities:
            if e.endswith("/**"):
                out += [v for k, v in self.samples.items() if k.startswith(e[:-2])]
            elif e in self.samples:
                out.append(self.samples[e])
        return out

    def corner(self, entities: list[str]) -> str:
        """The corner (rerun ``Corner2D`` name) whose legend-sized box covers the fewest
        samples of ``entities`` (the first of :data:`LEGEND_CORNERS` on a tie)."""
        series = self.series(entities)
        ys = [y[np.isfinite(y)] for _, y in series]
        ys = [y for y in ys if y.size]
        if not ys:
            return LEGEND_CORNERS[0]
        lo, hi = min(float(y.min()) for y in ys), max(float(y.max()) for y in ys)
        span_y = hi - lo if hi > lo else 1.0
        t0, t1 = self.t_range
        h = min(0.9, LEGEND_ROW_HEIGHT * (len(series) + 1))
        w = LEGEND_WIDTH
        boxes = {"RightTop": (1 - w, 1.0, 1 - h, 1.0), "LeftTop": (0.0, w, 1 - h, 1.0),
                 "RightBottom": (1 - w, 1.0, 0.0, h), "LeftBottom": (0.0, w, 0.0, h)}
        counts = dict.fromkeys(LEGEND_CORNERS, 0)
        for t, y in series:
            tn = (t - t0) / (t1 - t0)
            with np.errstate(invalid="ignore"):
                yn = (y - lo) / span_y
            for name, (x0, x1, y0, y1) in boxes.items():
                counts[name] += int(np.count_nonzero(
                    (tn >= x0) & (tn <= x1) & (yn >= y0) & (yn <= y1)))
        return min(LEGEND_CORNERS, key=lambda c: (counts[c], LEGEND_CORNERS.index(c)))


def plot(name: str, entities: list[str], view: tuple[float, float] | PlotData | None,
         legend: bool = True) -> rrb.TimeSeriesView:
    """A time-series view of ``entities`` (full paths) over the whole run (``view``: the
    run's time range, or its :class:`PlotData`); the legend (when several series share the
    plot) in the corner with the least data (with :class:`PlotData`; else the top right),
    otherwise hidden."""
    show = legend and (len(entities) > 1 or any(e.endswith("**") for e in entities))
    data = view if isinstance(view, PlotData) else None
    t_range = data.t_range if data is not None else view
    corner = data.corner(entities) if data is not None and show else LEGEND_CORNERS[0]
    return rrb.TimeSeriesView(
        name=name, contents=entities, **full_run_axis(t_range),
        plot_legend=rrb.PlotLegend(corner=getattr(rrb.Corner2D, corner), visible=show))


def top_view_2d(name: str, frame: TopView | None, origin: str,
                contents: list[str] | None = None) -> rrb.Spatial2DView:
    kwargs: dict[str, Any] = {"name": name, "origin": origin}
    if contents is not None:
        kwargs["contents"] = contents
    if frame is not None:
        x, y = frame.bounds
        kwargs["visual_bounds"] = rrb.VisualBounds2D(x_range=x, y_range=y)
    return rrb.Spatial2DView(**kwargs)


TOP_VIEW_NAME = "Top view x–y [m] (north up, east right; Fig. 1, 4)"

def _unit(kind: str, name: str) -> str:
    if kind == "pose":
        return "deg" if name in ANGLES else "m"
    return "deg/s" if name in RATES else "m/s"


def _entity(group: str, name: str) -> str:
    """The entity plotted for ``group/name``: the degree series of an angle or rate."""
    if name in ANGLES or (group == "velocity" and name in RATES):
        return f"/{DEGREES_ROOT}/{group}/{name}"
    return f"/{group}/{name}"


def blueprint_tabs(n: int, m: int, current: bool = False,
                   t_range: tuple[float, float] | PlotData | None = None,
                   frame: TopView | None = None) -> list[rrb.Container]:
    """The tabs of :func:`default_blueprint`, in order."""
    pose, vel = POSE_NAMES[n], VELOCITY_NAMES[n]

    def pose_column(p: str) -> rrb.Vertical:
        u, s = _unit("pose", p), symbol(p)
        return rrb.Vertical(
            plot(f"{s} and {s}* [{u}]", [_entity("pose", p), _entity("reference", p)], t_range),
            plot(f"error {s}̃ [{u}]", [_entity("error", p)], t_range))

    def velocity_plot(v: str) -> rrb.TimeSeriesView:
        return plot(f"velocity {symbol(v)} [{_unit('velocity', v)}]",
                    [_entity("velocity", v)], t_range)

    path_tab = rrb.Horizontal(
        top_view_2d(TOP_VIEW_NAME, frame, "/plots/xy"),
        rrb.Spatial3DView(name="vehicle (NED: x north, y east, z down)", origin="/world",
                          eye_controls=None if frame is None else frame.eye()),
        column_shares=[3, 2], name="Path (Fig. 1, 4)")
    if n == 3:
        motion = [rrb.Horizontal(
            *[rrb.Vertical(*pose_column(p).contents, velocity_plot(v))
              for p, v in zip(pose, vel, strict=True)],
            name="Motion (Fig. 2, 5; 3, 6 left)")]
    else:
        motion = [
            rrb.Horizontal(*[pose_column(p) for p in pose[:3]],
                           name="Position x, y, z [m] (Fig. 2, 5)"),
            rrb.Horizontal(*[pose_column(p) for p in pose[3:]],
                           name="Attitude φ, θ, ψ [deg] (Fig. 2, 5)"),
            rrb.Vertical(rrb.Horizontal(*[velocity_plot(v) for v in vel[:3]]),
                         rrb.Horizontal(*[velocity_plot(v) for v in vel[3:]]),
                         name="Velocities [m/s, deg/s] (Fig. 3, 6 left)"),
        ]
    force_units = {v: ("N m" if v in RATES else "N") for v in vel}
    forces_tab = rrb.Vertical(
        rrb.Horizontal(*[plot(f"τc {v} [{force_units[v]}]", [f"/tau_c/{v}"], t_range)
                         for v in vel]),
        rrb.Horizontal(
            plot(f"thrust T1…T{m} [N]" if m else "thrust [N]", ["/thrust/**"], t_range),
            plot("thruster commands [V (T200 curve) or N]", ["/command/**"], t_range),
            plot("saturated [1 = at limit, 0 = not]", ["/saturated/**"], t_range),
            plot("disturbance τd [N, N m]", ["/disturbance/**"], t_range),
            *([plot("current (NED) and relative velocity [m/s]", [f"/{CURRENT_ENTITY}/**"],
                    t_range)] if current else []),
        ),
        name="Forces (Fig. 3, 6 right)",
    )
    energy_tab = rrb.Horizontal(plot("closed-loop energy H_d (42) [J]", ["/Hd"], t_range),
                                plot("integrator state ζ", ["/zeta/**"], t_range),
                                name="H_d, ζ")
    info_tab = rrb.Horizontal(
        rrb.TextDocumentView(name="scenario", origin=f"/{SCENARIO_ENTITY}"),
        rrb.TextDocumentView(name="meta", origin=f"/{META_ENTITY}"),
        name="Scenario",
    )
    return [path_tab, *motion, forces_tab, energy_tab, info_tab]


def default_blueprint(n: int, m: int, current: bool = False, *,
                      t_range: tuple[float, float] | PlotData | None = None,
                      frame: TopView | None = None,
                      active_tab: int | None = None) -> rrb.Blueprint:
    """Viewer layout after the paper's Figures 1–6 (one tab per group of figures).

    Tabs: the x–y path against the reference (Fig. 1/4: 2-D top view north up, east
    right, with a grid, a compass and a legend, and the 3-D scene); per-DOF position
    with reference, error and velocity (Fig. 2/5 and the left column of Fig. 3/6; for
    6 DOF three tabs: positions, attitudes, velocities; angles in degrees); forces and
    torques τc (right column of Fig. 3/6), thrusters, saturation and disturbance; H_d
    and ζ; scenario text. Every time series shows the whole run (``t_range`` [s], or
    the run's :class:`PlotData`, which also puts each legend where it covers least data).
    ``active_tab``: the tab shown when the file is opened (default the first).
    """
    tabs = blueprint_tabs(n, m, current, t_range, frame)
    return rrb.Blueprint(rrb.Tabs(*tabs, active_tab=active_tab), *side_panels())


def side_panels() -> tuple[rrb.BlueprintPanel, rrb.SelectionPanel, rrb.TimePanel]:
    """The blueprint, selection and time panels folded away (one click opens each), so
    that the views get the window."""
    return (rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
            rrb.TimePanel(state="collapsed"))
