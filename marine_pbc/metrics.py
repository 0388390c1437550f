"""Tracking metrics of a finished run and the CLI's summary table.

All statistics are taken over the recorded samples (one per step):

- position error: Euclidean norm of the position components of
  ``record.error`` (x, y planar; x, y, z free), in m;
- heading error: ``|e_psi|`` with the heading continuous (unwrapped), so a
  full extra turn counts as 2π of error, as in the quadratic Vd of the paper;
- RMS = sqrt(mean of squares) over the samples with ``start <= t <= end``
  (both ends included);
- time saturated: Σ saturated[k]·(t[k+1] − t[k]) over k < N − 1 (each sample
  stands for the step that follows it).

A record whose ``length`` is 0 is taken as full (all rows), like the CSV export.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .record import RunRecord

FORCE_NAMES = {3: ("X", "Y", "N"), 6: ("X", "Y", "Z", "K", "M", "N")}
"""SNAME names of the body-frame generalized force components."""

FORCE_UNITS = {3: ("N", "N", "N·m"), 6: ("N", "N", "N", "N·m", "N·m", "N·m")}

BOUNDARY_DECIMALS = 9
"""Window boundaries are rounded to this many decimals before removing
duplicates, so 20 and 20.000000000001 are one boundary."""


@dataclass(frozen=True)
class WindowStats:
    """Error statistics over one time window."""

    label: str
    start: float
    end: float
    samples: int
    """Number of samples in the window (0: all statistics are NaN)."""
    rms_position: float
    max_position: float
    rms_heading: float
    """[rad]"""
    max_heading: float
    """[rad]"""


@dataclass(frozen=True)
class Summary:
    """Metrics of one run (SI units, radians)."""

    n: int
    m: int
    overall: WindowStats
    """Over every sample."""
    windows: tuple[WindowStats, ...]
    """One per requested window, in the order given."""
    final_position_error: float
    final_heading_error: float
    """|e_psi| at the last sample [rad]."""
    max_abs_tau_c: tuple[float, ...]
    """max |τc| per axis (n values)."""
    saturated_time: tuple[float, ...]
    """Seconds each thruster spent saturated (m values)."""
    duration: float
    """Recorded time span t[-1] − t[0] [s]."""

    def window(self, label: str) -> WindowStats:
        """The window of that label (KeyError if absent)."""
        for w in self.windows:
            if w.label == label:
                return w
        raise KeyError(label)


def _filled(record: RunRecord) -> RunRecord:
    return record.trimmed() if record.length > 0 else record


def position_error_norm(record: RunRecord) -> np.ndarray:
    """(N,) Euclidean norm of the position part of the pose error [m]."""
    rec = _filled(record)
    k = 2 if rec.n == 3 else 3
    return np.linalg.norm(np.asarray(rec.error)[:, :k], axis=1)


def heading_error_abs(record: RunRecord) -> np.ndarray:
    """(N,) |e_psi| [rad], heading continuous."""
    rec = _filled(record)
    return np.abs(np.asarray(rec.error)[:, rec.n - 1])


def _stats(label: str, start: float, end: float, t: np.ndarray, pos: np.ndarray,
           head: np.ndarray) -> WindowStats:
    sel = (t >= start) & (t <= end)
    k = int(sel.sum())
    if k == 0:
        nan = math.nan
        return WindowStats(label, start, end, 0, nan, nan, nan, nan)
    p, h = pos[sel], head[sel]
    return WindowStats(label, float(start), float(end), k,
                       rms_position=float(np.sqrt(np.mean(p**2))),
                       max_position=float(p.max()),
                       rms_heading=float(np.sqrt(np.mean(h**2))),
                       max_heading=float(h.max()))


def summarize(record: RunRecord, windows: list[tuple[str, float, float]]) -> Summary:
    """Metrics of ``record`` overall and in each ``(label, start, end)`` window."""
    rec = _filled(record)
    t = np.asarray(rec.t, dtype=float)
    if t.size == 0:
        raise ValueError("cannot summarize an empty record")
    pos = position_error_norm(rec)
    head = heading_error_abs(rec)
    overall = _stats("all", float(t[0]), float(t[-1]), t, pos, head)
    wins = tuple(_stats(label, a, b, t, pos, head) for label, a, b in windows)
    tau = np.abs(np.asarray(rec.tau_c, dtype=float))
    max_tau = tuple(float(x) for x in tau.max(axis=0))
    sat = np.asarray(rec.saturated, dtype=bool)
    step = np.diff(t)
    if sat.size and step.size:
        sat_time = tuple(float(x) for x in (sat[:-1] * step[:, None]).sum(axis=0))
    else:
        sat_time = tuple(0.0 for _ in range(rec.m))
    return Summary(n=rec.n, m=rec.m, overall=overall, windows=wins,
                   final_position_error=float(pos[-1]), final_heading_error=float(head[-1]),
                   max_abs_tau_c=max_tau, saturated_time=sat_time,
                   duration=float(t[-1] - t[0]))


def _fmt_time(x: float) -> str:
    return f"{x:g}"


def disturbance_windows(scenario) -> list[tuple[str, float, float]]:
    """Windows between the disturbance switching times, then ``"all"``.

    Boundaries are 0, the duration and every disturbance start/end strictly
    inside (0, duration); labels read like ``"20–70 s"``.
    """
    T = float(scenario.simulation.duration)
    bounds = {0.0, round(T, BOUNDARY_DECIMALS)}
    for d in scenario.disturbances:
        for b in (d.start, d.end):
            if 0.0 < b < T:
                bounds.add(round(float(b), BOUNDARY_DECIMALS))
    edges = sorted(bounds)
    out = [(f"{_fmt_time(a)}–{_fmt_time(b)} s", a, b) for a, b in zip(edges, edges[1:],
                                                                      strict=False)]
    if len(out) == 1:
        return [("all", 0.0, T)]
    out.append(("all", 0.0, T))
    return out


def format_summary(summary: Summary, wall_time_s: float, sim_duration: float) -> str:
    """A compact plain-text table of the metrics, wall time and real-time factor."""
    deg = math.degrees
    rows = summary.windows or (summary.overall,)
    label_w = max(len("window"), *(len(w.label) for w in rows))
    lines = [f"{'window':<{label_w}}  {'RMS pos':>9}  {'max pos':>9}  "
             f"{'RMS psi':>9}  {'max psi':>9}",
             f"{'':<{label_w}}  {'[m]':>9}  {'[m]':>9}  {'[deg]':>9}  {'[deg]':>9}"]
    for w in rows:
        lines.append(f"{w.label:<{label_w}}  {w.rms_position:>9.4f}  {w.max_position:>9.4f}  "
                     f"{deg(w.rms_heading):>9.3f}  {deg(w.max_heading):>9.3f}")
    lines.append(f"final error: position {summary.final_position_error:.4f} m, "
                 f"heading {deg(summary.final_heading_error):.3f} deg")
    names, units = FORCE_NAMES[summary.n], FORCE_UNITS[summary.n]
    lines.append("max |tau_c|: " + ", ".join(
        f"{a} {v:.1f} {u}" for a, v, u in zip(names, summary.max_abs_tau_c, units,
                                              strict=True)))
    if any(summary.saturated_time):
        lines.append("saturated: " + ", ".join(
            f"T{j + 1} {s:.2f} s" for j, s in enumerate(summary.saturated_time)))
    else:
        lines.append("saturated: never")
    if wall_time_s > 0:
        rtf = f"{sim_duration / wall_time_s:.1f}x real time"
    else:
        rtf = "real-time factor n/a"
    lines.append(f"wall time {wall_time_s:.2f} s for {sim_duration:g} s simulated ({rtf})")
    return "\n".join(lines)
