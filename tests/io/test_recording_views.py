"""What a recording shows when opened: the default blueprint and the plot-only entities.

Each test names the fault it catches in the recordings written before (issue: every plot
showed a ~65 s window around the cursor; series sharing a plot had one colour; the top
view was rotated 90° (north right, east down) without axes; path labels sat mid-path and
piled up; the 6-DOF Motion tab packed 18 panels; the recording was named after the file).
The viewer itself is checked by ``scripts/screenshot_recording.py`` (needs a browser).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import rerun as rr
import rerun.blueprint as rrb
from helpers.recordings import SCENARIO, geometry, synthetic_record

from marine_pbc.io.recording import (
    CompareRun,
    blueprint_views,
    read_recording,
    record_from_recording,
    write_compare_recording,
    write_recording,
)
from marine_pbc.io.recording.blueprint import TOP_VIEW_NAME, PlotData, blueprint_tabs
from marine_pbc.io.recording.layout import degree_series
from marine_pbc.io.recording.reader import recording_blueprint

VIEW_TOL = 1e-6
"""rerun stores 2-D points as float32: 1e-6 m is a few float32 ulps at the ≤ 7 m of these
paths (float32 eps ≈ 1.2e-7)."""


def _chunks(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reader = rr.chunk.RrdReader(path)
    return list(reader.stream(store=reader.recordings()[0]))


def _static(path, entity: str, column: str):
    """The last value of ``column`` in the static data of ``entity``, or None."""
    value = None
    for chunk in _chunks(path):
        if chunk.is_static and chunk.entity_path.lstrip("/") == entity:
            rb = chunk.to_record_batch()
            if column in rb.schema.names:
                value = rb.column(column)[rb.num_rows - 1].as_py()
    return value


def _temporal(path, entity: str) -> np.ndarray:
    """The scalar series of ``entity`` (sorted by time)."""
    ns, vals = [], []
    for chunk in _chunks(path):
        if not chunk.is_static and chunk.entity_path.lstrip("/") == entity:
            rb = chunk.to_record_batch()
            ns.append(rb.column("sim_time").cast("int64").to_numpy())
            vals.append(rb.column("Scalars:scalars").flatten().to_numpy())
    order = np.argsort(np.concatenate(ns), kind="stable")
    return np.concatenate(vals)[order]


@pytest.fixture(scope="module", params=[3, 6])
def single(request, tmp_path_factory):
    n = request.param
    rec = synthetic_record(n=n, rows=200)
    path = write_recording(rec, tmp_path_factory.mktemp(f"n{n}") / "run.rrd",
                           scenario_text=SCENARIO, vehicle=geometry())
    return n, rec, path


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    runs = [CompareRun("circle/ida_pbc", synthetic_record(rows=120), SCENARIO, geometry()),
            CompareRun("circle/pid", synthetic_record(rows=150, seed=1), SCENARIO, geometry())]
    path = write_compare_recording(runs, tmp_path_factory.mktemp("cmp") / "cmp.rrd")
    return runs, path


def _time_series(views):
    ts = [v for v in views if v["kind"] == "TimeSeries"]
    assert ts
    return ts


def test_every_plot_shows_the_whole_run(single, compared):
    """Old: no visible time range or time axis range: rerun showed ~65 s around the cursor."""
    _, rec, path = single
    runs, cmp_path = compared
    t_ns = np.rint(np.asarray(rec.t) * 1e9)
    cmp_end = max(float(r.record.t[r.record.length - 1]) for r in runs)
    for views, (start, end) in ((blueprint_views(path), (t_ns[0], t_ns[-1])),
                                (blueprint_views(cmp_path), (0.0, np.rint(cmp_end * 1e9)))):
        for v in _time_series(views):
            props = v["properties"]
            assert props["VisibleTimeRanges:ranges"] == {
                "timeline": "sim_time", "range": {"start": None, "end": None}}, v["name"]
            axis = props["TimeAxis:view_range"]
            assert (axis["start"], axis["end"]) == (start, end), v["name"]


def test_series_sharing_a_plot_are_told_apart(single):
    """Old: every thrust/command/saturated/disturbance/zeta series had one colour and the
    entity path as its name."""
    n, rec, path = single
    groups = {"thrust": [str(j + 1) for j in range(rec.m)],
              "command": [str(j + 1) for j in range(rec.m)],
              "saturated": [str(j + 1) for j in range(rec.m)],
              "disturbance": ["u", "v", "r"] if n == 3 else ["u", "v", "w", "p", "q", "r"],
              "zeta": [str(i + 1) for i in range(n)]}
    for group, leaves in groups.items():
        colors = [tuple(_static(path, f"{group}/{leaf}", "SeriesLines:colors"))
                  for leaf in leaves]
        names = [_static(path, f"{group}/{leaf}", "SeriesLines:names")[0] for leaf in leaves]
        assert len(set(colors)) == len(leaves), group
        assert len(set(names)) == len(leaves), group
    # pose against its reference: two colours, the reference starred
    assert _static(path, "pose/x", "SeriesLines:colors") != _static(
        path, "reference/x", "SeriesLines:colors")
    assert _static(path, "reference/x", "SeriesLines:names") == ["x*"]
    # the legend is shown where several series share a plot, hidden where one is alone
    views = {v["name"]: v for v in blueprint_views(path)}
    assert views["thrust T1…T4 [N]"]["properties"]["PlotLegend:visible"] is True
    assert views["error x̃ [m]"]["properties"]["PlotLegend:visible"] is False


def test_top_view_is_north_up_east_right_with_a_grid(single):
    """Old: (x north, y east) drawn as rerun's (x right, y down): north to the right, east
    down, no axes. Now (east, −north): north up, east right, with a grid and a compass."""
    n, rec, path = single
    (view,) = [v for v in blueprint_views(path) if v["kind"] == "2D"]
    assert view["name"] == TOP_VIEW_NAME and "north up, east right" in view["name"]
    (strip,) = _static(path, "plots/xy/path", "LineStrips2D:strips")
    eta = np.asarray(rec.eta)[: rec.length]
    np.testing.assert_allclose(np.asarray(strip), np.stack([eta[:, 1], -eta[:, 0]], axis=1),
                               atol=VIEW_TOL)
    ticks = _static(path, "plots/xy/frame/ticks", "Points2D:labels")
    assert any(t.startswith("N ") for t in ticks) and any(t.startswith("E ") for t in ticks)
    assert _static(path, "plots/xy/frame/compass", "Arrows2D:labels") == ["N (x)", "E (y)"]
    vectors = _static(path, "plots/xy/frame/compass", "Arrows2D:vectors")
    assert vectors[0][1] < 0 and vectors[0][0] == 0  # north: up (rerun's y is down)
    assert vectors[1][0] > 0 and vectors[1][1] == 0  # east: right
    bounds = view["properties"]["VisualBounds2D:range"]
    (x0, x1), (y0, y1) = bounds["x_range"], bounds["y_range"]
    assert x0 <= eta[:, 1].min() and eta[:, 1].max() <= x1
    assert y0 <= -eta[:, 0].max() and -eta[:, 0].min() <= y1


def test_paths_are_named_by_a_legend_not_mid_path(single, compared):
    """Old: each strip carried a label, which rerun draws mid-path; in a compare recording
    the labels of all runs piled up and the Paths tab had no legend."""
    _, _, path = single
    assert _static(path, "plots/xy/path", "LineStrips2D:labels") is None
    assert _static(path, "plots/xy/frame/legend", "Points2D:labels") == ["path", "reference"]
    runs, cmp_path = compared
    names = [r.name for r in runs]
    for prefix in ("runs/circle/ida_pbc", "runs/circle/pid"):
        assert _static(cmp_path, f"{prefix}/plots/xy/path", "LineStrips2D:labels") is None
    assert _static(cmp_path, "plots/xy/frame/legend", "Points2D:labels") == [*names,
                                                                               "reference"]
    legend_colors = _static(cmp_path, "plots/xy/frame/legend", "Points2D:colors")
    path_colors = [_static(cmp_path, f"runs/circle/{k}/plots/xy/path", "LineStrips2D:colors")[0]
                   for k in ("ida_pbc", "pid")]
    assert legend_colors[:2] == path_colors and len(set(path_colors)) == 2
    (view,) = [v for v in blueprint_views(cmp_path) if v["kind"] == "2D"]
    assert "/plots/xy/frame/**" in view["contents"] and "north up, east right" in view["name"]


def test_motion_is_split_and_angles_are_in_degrees(single):
    """Old: one 6-DOF Motion tab of 18 panels; angles in radians; titles without units."""
    n, rec, path = single
    tabs = blueprint_tabs(n, rec.m)
    names = [t.name for t in tabs]
    if n == 6:
        assert [nm.split(" ")[0] for nm in names[1:4]] == ["Position", "Attitude", "Velocities"]

    def views_in(node):
        if not isinstance(node, rrb.Container):
            return [node]
        return [v for k in node.contents for v in views_in(k)]

    for tab in tabs[1:4] if n == 6 else tabs[1:2]:
        assert len(views_in(tab)) <= 9, tab.name  # 3 × 3 at most
    for v in _time_series(blueprint_views(path)):
        assert "[" in v["name"] or v["name"].startswith("integrator state"), v["name"]
    views = {v["name"]: v for v in blueprint_views(path)}
    assert views["ψ and ψ* [deg]"]["contents"] == ["/plots/deg/pose/psi",
                                                   "/plots/deg/reference/psi"]
    assert views["velocity r [deg/s]"]["contents"] == ["/plots/deg/velocity/r"]
    back = read_recording(path)
    for entity, attr, col in degree_series(n):
        si = np.asarray(getattr(rec, attr))[: rec.length, col]
        np.testing.assert_array_equal(_temporal(path, entity), np.degrees(si), err_msg=entity)
        assert entity not in back.series  # plot-only: the record reads back as written
    assert {e for e, _, _ in degree_series(n)} >= {"plots/deg/pose/psi", "plots/deg/error/psi"}
    assert record_from_recording(path).n == n


def test_recording_is_named_after_the_scenario_not_the_file(tmp_path):
    """Old: the recording name was the file's stem, so one run saved as a.rrd and b.rrd
    gave different bytes."""
    rec = synthetic_record(rows=80)
    a = write_recording(rec, tmp_path / "a.rrd", scenario_text=SCENARIO)
    b = write_recording(rec, tmp_path / "b.rrd", scenario_text=SCENARIO)
    assert a.read_bytes() == b.read_bytes()
    assert _static(a, "__properties", "RecordingInfo:name") == ["circle"]  # meta["scenario"]
    runs = [CompareRun("circle/pid", rec, SCENARIO), CompareRun("circle/ida_pbc", rec, SCENARIO)]
    x = write_compare_recording(runs, tmp_path / "x.rrd")
    y = write_compare_recording(runs, tmp_path / "y.rrd")
    assert x.read_bytes() == y.read_bytes()
    assert _static(x, "__properties", "RecordingInfo:name") == ["compare circle"]


def test_blueprint_can_be_rebuilt_with_any_tab_active(single, compared):
    """scripts/screenshot_recording.py opens each tab through this: the rebuilt blueprint
    has the tabs (and views) of the stored one."""
    n, _, path = single
    app, tabs, blueprint_for = recording_blueprint(path)
    assert app == "marine_pbc" and tabs[0].startswith("Path") and tabs[-1] == "Scenario"
    assert len(tabs) == (5 if n == 3 else 7)
    assert blueprint_for(len(tabs) - 1).root_container.active_tab == len(tabs) - 1
    _, cmp_tabs, _ = recording_blueprint(compared[1])
    assert cmp_tabs == ["Paths", "Errors", "Effort", "Scenarios"]


def test_legend_goes_to_the_corner_with_the_least_data():
    """Old: every legend at rerun's default corner, over the data when the curves pass
    there. A ramp from bottom left to top right leaves the other two corners empty."""
    t = np.linspace(0.0, 10.0, 500)
    data = PlotData((0.0, 10.0), {"/a": (t, t), "/b": (t, t + 0.1)})
    assert data.corner(["/a", "/b"]) == "LeftTop"  # first empty corner in preference order
    falling = PlotData((0.0, 10.0), {"/a": (t, -t), "/b": (t, -t)})
    assert falling.corner(["/a", "/b"]) == "RightTop"
    # both top corners busy, the curves in the middle, one dip at t = 5 s to the bottom
    high_right, high_left = np.where(t > 6, 10.0, 5.0), np.where(t < 4, 10.0, 5.0)
    high_right[250] = 0.0
    tops_busy = PlotData((0.0, 10.0), {"/g/1": (t, high_right), "/g/2": (t, high_left)})
    assert tops_busy.corner(["/g/**"]) == "RightBottom"
