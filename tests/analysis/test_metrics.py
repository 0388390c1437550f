"""Metrics on synthetic run records with known answers."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from marine_pbc.analysis.metrics import disturbance_windows, format_summary, summarize
from marine_pbc.record import RunRecord

TOL = 1e-12
"""Answers here are exact up to floating-point rounding of a few operations."""


def make_record(t: np.ndarray, error: np.ndarray, *, m: int = 4,
                tau_c: np.ndarray | None = None,
                saturated: np.ndarray | None = None, fill: bool = True) -> RunRecord:
    N, n = error.shape
    rec = RunRecord.allocate(N, n, m)
    rec.t[:] = t
    rec.error[:] = error
    if tau_c is not None:
        rec.tau_c[:] = tau_c
    if saturated is not None:
        rec.saturated[:] = saturated
    if fill:
        rec.length = N
    return rec


def planar_constant_error():
    """e = (3, 4, 0.1) for t = 0..10 (11 samples): |e_pos| = 5 everywhere."""
    t = np.arange(11.0)
    err = np.tile([3.0, 4.0, 0.1], (11, 1))
    return t, err


def test_constant_error():
    t, err = planar_constant_error()
    s = summarize(make_record(t, err), [("all", 0, 10)])
    for w in (s.overall, s.window("all")):
        assert w.samples == 11
        assert w.rms_position == pytest.approx(5.0, abs=TOL)
        assert w.max_position == pytest.approx(5.0, abs=TOL)
        assert w.rms_heading == pytest.approx(0.1, abs=TOL)
        assert w.max_heading == pytest.approx(0.1, abs=TOL)
    assert s.final_position_error == pytest.approx(5.0, abs=TOL)
    assert s.final_heading_error == pytest.approx(0.1, abs=TOL)
    assert s.duration == 10.0


def test_windows_and_rms():
    # position error norm = t (along x), heading error = -1 for t < 5, +2 after
    t = np.arange(11.0)
    err = np.zeros((11, 3))
    err[:, 0] = t
    err[:, 2] = np.where(t < 5, -1.0, 2.0)
    s = summarize(make_record(t, err), [("early", 0, 4), ("late", 5, 10), ("none", 20, 30)])
    early, late, none = s.windows
    assert early.samples == 5 and late.samples == 6
    assert early.rms_position == pytest.approx(math.sqrt(np.mean(np.arange(5.0) ** 2)), abs=TOL)
    assert early.max_position == 4.0
    assert late.max_position == 10.0
    assert early.rms_heading == pytest.approx(1.0, abs=TOL)  # |e_psi| counts
    assert late.rms_heading == pytest.approx(2.0, abs=TOL)
    assert none.samples == 0 and math.isnan(none.rms_position)
    assert s.overall.rms_heading == pytest.approx(math.sqrt((5 * 1 + 6 * 4) / 11), abs=TOL)


def test_window_includes_both_ends():
    t = np.arange(0, 10, 1.0)
    s = summarize(make_record(t, np.zeros((10, 3))), [("w", 2, 5)])
    assert s.windows[0].samples == 4


def test_heading_error_is_continuous_not_wrapped():
    t = np.arange(3.0)
    err = np.zeros((3, 3))
    err[:, 2] = [0.0, 2 * math.pi, -3 * math.pi]
    s = summarize(make_record(t, err), [])
    assert s.overall.max_heading == pytest.approx(3 * math.pi, abs=TOL)


def test_6dof_uses_xyz_and_psi():
    t = np.arange(4.0)
    err = np.zeros((4, 6))
    err[:, :3] = [1.0, 2.0, 2.0]  # norm 3
    err[:, 3:5] = 5.0  # roll/pitch errors are not the heading
    err[:, 5] = -0.5
    s = summarize(make_record(t, err, m=8), [])
    assert s.overall.rms_position == pytest.approx(3.0, abs=TOL)
    assert s.overall.max_heading == pytest.approx(0.5, abs=TOL)
    assert len(s.max_abs_tau_c) == 6 and len(s.saturated_time) == 8


def test_6dof_summary_has_depth_roll_and_pitch_errors():
    """The run summary of a 6-DOF run reports |z̃|, |φ̃|, |θ̃| (RMS, max, final); before,
    only position and heading were shown and a rolling, pitching run looked perfect."""
    t = np.arange(5.0)
    err = np.zeros((5, 6))
    err[:, 2] = [0.0, -0.3, 0.4, 0.0, 0.1]  # depth error z [m]
    err[:, 3] = np.radians([0.0, 2.0, -4.0, 0.0, 1.0])  # roll error
    err[:, 4] = np.radians([3.0, 0.0, 0.0, 0.0, -6.0])  # pitch error
    s = summarize(make_record(t, err, m=8), [("w", 1, 2)])
    (depth, roll, pitch) = s.overall.attitude
    assert depth == pytest.approx((math.sqrt(np.mean(err[:, 2] ** 2)), 0.4), abs=TOL)
    assert roll == pytest.approx((math.sqrt(np.mean(err[:, 3] ** 2)), math.radians(4.0)),
                                 abs=TOL)
    assert pitch[1] == pytest.approx(math.radians(6.0), abs=TOL)
    assert s.window("w").attitude[0] == pytest.approx((math.sqrt((0.09 + 0.16) / 2), 0.4),
                                                      abs=TOL)
    assert s.final_spatial_errors == pytest.approx((0.1, math.radians(1.0), math.radians(6.0)),
                                                   abs=TOL)
    text = format_summary(s, 1.0, 4.0)
    assert "RMS depth" in text and "max roll" in text and "max pitch" in text
    (row,) = [line for line in text.splitlines()[4:] if line.startswith("w ")]
    cells = [float(c) for c in row.split()[1:]]
    assert cells == pytest.approx([0.3536, 0.4, math.sqrt(10), 4.0, 0.0, 0.0], abs=1e-3)
    assert "depth 0.1000 m, roll 1.000 deg, pitch 6.000 deg" in text.splitlines()[-4]


def test_planar_summary_has_no_spatial_errors():
    t, err = planar_constant_error()
    s = summarize(make_record(t, err), [])
    assert s.overall.attitude is None and s.final_spatial_errors is None
    text = format_summary(s, 1.0, 10.0)
    assert "roll" not in text and "depth" not in text and "pitch" not in text


def test_max_tau_and_saturated_time():
    t = np.arange(0.0, 1.0 + 1e-12, 0.1)  # 11 samples, dt = 0.1
    N = len(t)
    tau = np.zeros((N, 3))
    tau[3] = [-50.0, 20.0, 1.0]
    tau[7] = [10.0, -80.0, -3.0]
    sat = np.zeros((N, 4), dtype=bool)
    sat[2:5, 0] = True  # 3 steps of 0.1 s
    sat[-1, 1] = True  # the last sample stands for no step
    sat[:, 3] = True  # 10 steps
    s = summarize(make_record(t, np.zeros((N, 3)), tau_c=tau, saturated=sat), [])
    assert s.max_abs_tau_c == (50.0, 80.0, 3.0)
    np.testing.assert_allclose(s.saturated_time, [0.3, 0.0, 0.0, 1.0], atol=TOL)


def test_partially_filled_record_uses_filled_rows_only():
    t, err = planar_constant_error()
    rec = make_record(t, err, fill=False)
    rec.error[6:] = 100.0  # rows beyond length must be ignored
    rec.length = 6
    s = summarize(rec, [])
    assert s.overall.samples == 6
    assert s.overall.max_position == pytest.approx(5.0, abs=TOL)
    rec.length = 0  # 0 means "all rows" (a hand-built or read-back record)
    assert summarize(rec, []).overall.samples == 11


def _scenario(duration, windows):
    ds = [SimpleNamespace(start=a, end=b) for a, b in windows]
    return SimpleNamespace(simulation=SimpleNamespace(duration=duration), disturbances=ds)


def test_disturbance_windows_paper_circle():
    w = disturbance_windows(_scenario(150.0, [(20, math.inf), (70, 120)]))
    assert w == [("0–20 s", 0.0, 20.0), ("20–70 s", 20.0, 70.0), ("70–120 s", 70.0, 120.0),
                 ("120–150 s", 120.0, 150.0), ("all", 0.0, 150.0)]


def test_disturbance_windows_edge_cases():
    assert disturbance_windows(_scenario(10.0, [])) == [("all", 0.0, 10.0)]
    # boundaries at 0 or beyond the duration add no window; duplicates collapse
    assert disturbance_windows(_scenario(10.0, [(0, 50), (0, math.inf)])) == [("all", 0.0, 10.0)]
    w = disturbance_windows(_scenario(10.0, [(2.5, 4), (4, 12)]))
    assert [x[0] for x in w] == ["0–2.5 s", "2.5–4 s", "4–10 s", "all"]


def test_windows_split_at_the_current_onset():
    """A current switching on is an onset like a disturbance (settling time after it)."""
    sc = _scenario(90.0, [])
    sc.current = SimpleNamespace(params={"velocity": (0.3, 0.0), "start": 10.0,
                                         "end": math.inf})
    assert disturbance_windows(sc) == [("0–10 s", 0.0, 10.0), ("10–90 s", 10.0, 90.0),
                                       ("all", 0.0, 90.0)]
    sc.current = SimpleNamespace(params={"start": 0.0, "end": math.inf})  # from the start
    assert disturbance_windows(sc) == [("all", 0.0, 90.0)]


def test_format_summary():
    t, err = planar_constant_error()
    sat = np.zeros((11, 4), dtype=bool)
    sat[:5, 2] = True
    s = summarize(make_record(t, err, saturated=sat), [("0–5 s", 0, 5), ("all", 0, 10)])
    text = format_summary(s, wall_time_s=2.0, sim_duration=10.0)
    lines = text.splitlines()
    assert lines[0].split()[:3] == ["window", "RMS", "pos"]
    assert any(line.startswith("0–5 s") and "5.0000" in line for line in lines)
    assert "5.730" in text  # 0.1 rad in degrees
    assert "T3 5.00 s" in text
    assert "5.0x real time" in text
    assert "wall time 2.00 s" in text
    text0 = format_summary(summarize(make_record(t, err), []), 0.0, 10.0)
    assert "saturated: never" in text0 and "n/a" in text0


def test_windows_tolerate_accumulated_clock():
    """t from ``t += dt`` (as MuJoCo's clock) ends at 150.00000000000855, not 150:
    the last sample is still in the window ending at the duration, and the
    samples meant to sit on a boundary are in both windows."""
    dt, steps = 0.01, 15000
    t = np.zeros(steps + 1)
    for k in range(steps):
        t[k + 1] = t[k] + dt
    assert t[-1] != 150.0 and t[2000] != 20.0  # the drift this test is about
    err = np.zeros((steps + 1, 3))
    s = summarize(make_record(t, err), disturbance_windows(_scenario(150.0, [(20, math.inf)])))
    assert s.window("all").samples == steps + 1
    assert s.window("0–20 s").samples == 2001 and s.window("20–150 s").samples == 13001


def test_golden_metrics_names_and_values():
    from marine_pbc.analysis.metrics import golden_metrics

    t, err = planar_constant_error()
    sat = np.zeros((11, 4), dtype=bool)
    sat[2:5, 1] = True
    g = golden_metrics(make_record(t, err, saturated=sat),
                       _scenario(10.0, [(4, math.inf)]))
    assert list(g) == [
        "samples", "duration",
        *(f"{w}/{k}" for w in ("0-4s", "4-10s", "all")
          for k in ("samples", "rms_position", "max_position", "rms_heading", "max_heading")),
        "final/position_error", "final/heading_error",
        "max_abs_tau_c/X", "max_abs_tau_c/Y", "max_abs_tau_c/N",
        *(f"saturated_time/T{j}" for j in range(1, 5)),
    ]
    assert g["samples"] == 11 and g["0-4s/samples"] == 5 and g["4-10s/samples"] == 7
    assert g["all/rms_position"] == pytest.approx(5.0, abs=TOL)
    assert g["final/heading_error"] == pytest.approx(0.1, abs=TOL)
    assert g["saturated_time/T2"] == pytest.approx(3.0, abs=TOL)
