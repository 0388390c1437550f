"""Tracking metrics of a finished run and the CLI's summary table.

All statistics are taken over the recorded samples (one per step):

- position error: Euclidean norm of the position components of
  ``record.error`` (x, y planar; x, y, z free), in m;
- heading error: ``|e_psi|`` with the heading continuous (unwrapped), so a
  full extra turn counts as 2π of error, as in the quadratic Vd of the paper;
- 6-DOF runs also: depth error ``|z̃|`` [m], roll error ``|φ̃|`` and pitch error
  ``|θ̃|`` [rad] (the z, φ and θ components of ``record.error``);
- RMS = sqrt(mean of squares) over the samples with ``start <= t <= end``
  (both ends included, up to :data:`WINDOW_TIME_RTOL` of rounding in t);
- time saturated: Σ saturated[k]·(t[k+1] − t[k]) over k < N − 1 (each sample
  stands for the step that follows it).

A record whose ``length`` is 0 is taken as full (all rows), like the CSV export.

The last section holds the golden values of the regression tests
(:func:`golden_metrics`, their tolerances and :func:`golden_run`, shared by
``tests/analysis/test_regression.py`` and ``scripts/regen_goldens.py``).
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from marine_pbc.analysis.series import (  # noqa: F401  (re-exported: documented here)
    SPATIAL_ERRORS,
    WINDOW_TIME_RTOL,
    effort,
    filled,
    heading_error_abs,
    position_error_norm,
    saturated_any_time,
    spatial_errors_abs,
    time_slack,
)
from marine_pbc.record import RunRecord

"""Old private name, kept until :mod:`marine_pbc.analysis.compare` uses :func:`time_slack`."""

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
    attitude: tuple[tuple[float, float], ...] | None = None
    """6-DOF runs: ``(RMS, max)`` of the depth error |z̃| [m], the roll error |φ̃| [rad]
    and the pitch error |θ̃| [rad], in that order (:data:`SPATIAL_ERRORS`); None planar."""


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
    final_spatial_errors: tuple[float, ...] | None = None
    """6-DOF runs: |z̃| [m], |φ̃| [rad], |θ̃| [rad] at the last sample; None planar."""

    def window(self, label: str) -> WindowStats:
        """The window of that label (KeyError if absent)."""
        for w in self.windows:
            if w.label == label:
                return w
        raise KeyError(label)


def _stats(label: str, start: float, end: float, t: np.ndarray, pos: np.ndarray,
           head: np.ndarray, spatial: np.ndarray | None = None) -> WindowStats:
    sel = (t >= start - time_slack(start)) & (t <= end + time_slack(end))
    k = int(sel.sum())
    if k == 0:
        nan = math.nan
        attitude = None if spatial is None else tuple((nan, nan) for _ in SPATIAL_ERRORS)
        return WindowStats(label, start, end, 0, nan, nan, nan, nan, attitude)
    p, h = pos[sel], head[sel]
    attitude = None if spatial is None else tuple(
        (float(np.sqrt(np.mean(col**2))), float(col.max())) for col in spatial[sel].T)
    return WindowStats(label, float(start), float(end), k,
                       rms_position=float(np.sqrt(np.mean(p**2))),
                       max_position=float(p.max()),
                       rms_heading=float(np.sqrt(np.mean(h**2))),
                       max_heading=float(h.max()), attitude=attitude)


def summarize(record: RunRecord, windows: list[tuple[str, float, float]]) -> Summary:
    """Metrics of ``record`` overall and in each ``(label, start, end)`` window."""
    rec = filled(record)
    t = np.asarray(rec.t, dtype=float)
    if t.size == 0:
        raise ValueError("cannot summarize an empty record")
    pos = position_error_norm(rec)
    head = heading_error_abs(rec)
    spatial = spatial_errors_abs(rec)
    overall = _stats("all", float(t[0]), float(t[-1]), t, pos, head, spatial)
    wins = tuple(_stats(label, a, b, t, pos, head, spatial) for label, a, b in windows)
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
                   duration=float(t[-1] - t[0]),
                   final_spatial_errors=None if spatial is None else tuple(
                       float(x) for x in spatial[-1]))


def _fmt_time(x: float) -> str:
    return f"{x:g}"


def disturbance_windows(scenario) -> list[tuple[str, float, float]]:
    """Windows between the disturbance, thruster-fault and current switching times, then
    ``"all"``.

    Boundaries are 0, the duration and every disturbance, fault (``faults:``) or current
    (``current:``) start/end strictly inside (0, duration); labels read like ``"20–70 s"``.
    """
    T = float(scenario.simulation.duration)
    bounds = {0.0, round(T, BOUNDARY_DECIMALS)}
    times = [(d.start, d.end) for d in (*scenario.disturbances, *getattr(scenario, "faults", ()))]
    current = getattr(scenario, "current", None)
    if current is not None:
        times.append((current.params.get("start", 0.0), current.params.get("end", math.inf)))
    for start, end in times:
        for b in (start, end):
            if 0.0 < b < T:
                bounds.add(round(float(b), BOUNDARY_DECIMALS))
    edges = sorted(bounds)
    out = [(f"{_fmt_time(a)}–{_fmt_time(b)} s", a, b) for a, b in zip(edges, edges[1:],
                                                                      strict=False)]
    if len(out) == 1:
        return [("all", 0.0, T)]
    out.append(("all", 0.0, T))
    return out


def fault_lines(scenario) -> list[str]:
    """One line per thruster fault of the scenario (``faults:``), for the run summary."""
    out = []
    for f in getattr(scenario, "faults", ()):
        unit = " N" if f.kind == "stuck" else ""
        what = f.kind if f.value is None else f"{f.kind} {f.value:g}{unit}"
        until = "on" if f.end == math.inf else f"to {_fmt_time(f.end)} s"
        out.append(f"fault: T{f.thruster} {what} from {_fmt_time(f.start)} s {until}")
    if out:
        aware = scenario.allocation.fault_aware
        out.append("allocation " + ("re-allocates around the faults (fault_aware)" if aware
                                    else "does not know of the faults"))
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
    if all(w.attitude is not None for w in rows):  # 6 DOF: depth, roll and pitch too
        lines.append(f"{'window':<{label_w}}  " + "  ".join(
            f"{f'RMS {name}':>9}  {f'max {name}':>9}" for name, _, _ in SPATIAL_ERRORS))
        lines.append(f"{'':<{label_w}}  " + "  ".join(
            f"{f'[{unit}]':>9}  {f'[{unit}]':>9}" for _, _, unit in SPATIAL_ERRORS))
        for w in rows:
            cells = [(f"{v:>9.4f}" if unit == "m" else f"{deg(v):>9.3f}")
                     for (_, _, unit), pair in zip(SPATIAL_ERRORS, w.attitude, strict=True)
                     for v in pair]
            lines.append(f"{w.label:<{label_w}}  " + "  ".join(cells))
    final = (f"final error: position {summary.final_position_error:.4f} m, "
             f"heading {deg(summary.final_heading_error):.3f} deg")
    if summary.final_spatial_errors is not None:
        final += "".join(
            f", {name} {v:.4f} m" if unit == "m" else f", {name} {deg(v):.3f} deg"
            for (name, _, unit), v in zip(SPATIAL_ERRORS, summary.final_spatial_errors,
                                          strict=True))
    lines.append(final)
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


# ---------------------------------------------------------------------------
# Golden values (tests/analysis/test_regression.py and scripts/regen_goldens.py)
# ---------------------------------------------------------------------------

GOLDEN_RTOL = 1e-6
"""Relative tolerance of a golden metric.

The runs are deterministic: fixed step, no wall-clock input, seeded noise
(numpy's PCG64, the same stream on every platform). On one machine two runs
are bit-identical (tests/io/test_roundtrip.py checks it). Across machines the
only differences come from floating-point libraries (libm's sin/cos/exp,
BLAS kernels, compiler FMA contraction in MuJoCo): ~1 ulp (1e-16 relative) per
operation. The closed loop is exponentially stable, so such perturbations are
damped instead of growing; after 15 000 steps they stay many orders below
1e-6 (typically 1e-12). A genuine change (a gain, a sign, an integrator
step, a reference parameter, noise drawn in another order) moves these
metrics by far more than 1e-6. So 1e-6 leaves about six orders of margin for
the platform and still fails on any change of the model or the code's
numerics."""

GOLDEN_ATOL = 1e-9
"""Absolute floor of a golden metric [m, rad, N, N m, s], for values that are
zero or close to it (errors before the first disturbance of a run that starts
on a constant reference are exactly 0; well-rejected final errors are 1e-5):
rounding noise on a near-zero value is not relative to that value."""

GOLDEN_SATURATION_STEPS = 2
"""Slack on a saturated time, in time steps (tolerance = this × dt). A
saturation flag is a threshold test, so rounding can flip it at the few steps
where a command sits exactly at its limit; each flip changes the time by dt."""


def _window_tag(label: str, start: float, end: float) -> str:
    return "all" if label == "all" else f"{start:g}-{end:g}s"


def golden_metrics(record: RunRecord, scenario) -> dict[str, float]:
    """The regression metrics of a run: a flat ``{name: value}`` (SI units, radians).

    Names: ``samples``, ``duration``; per disturbance window
    (:func:`disturbance_windows`, tagged ``"0-20s"`` ... and ``"all"``)
    ``<tag>/samples``, ``<tag>/rms_position``, ``<tag>/max_position``,
    ``<tag>/rms_heading``, ``<tag>/max_heading``; ``final/position_error``,
    ``final/heading_error``; ``max_abs_tau_c/<X|Y|N|...>``;
    ``saturated_time/T<j>``.
    """
    s = summarize(record, disturbance_windows(scenario))
    out: dict[str, float] = {"samples": s.overall.samples, "duration": s.duration}
    for w in s.windows:
        tag = _window_tag(w.label, w.start, w.end)
        out[f"{tag}/samples"] = w.samples
        out[f"{tag}/rms_position"] = w.rms_position
        out[f"{tag}/max_position"] = w.max_position
        out[f"{tag}/rms_heading"] = w.rms_heading
        out[f"{tag}/max_heading"] = w.max_heading
    out["final/position_error"] = s.final_position_error
    out["final/heading_error"] = s.final_heading_error
    for name, v in zip(FORCE_NAMES[s.n], s.max_abs_tau_c, strict=True):
        out[f"max_abs_tau_c/{name}"] = v
    for j, v in enumerate(s.saturated_time):
        out[f"saturated_time/T{j + 1}"] = v
    return out


ATTITUDE_METRICS = tuple(f"{stat}_{name}" for name, _, _ in SPATIAL_ERRORS
                         for stat in ("rms", "max"))
"""6-DOF row metrics per window (:func:`attitude_metrics`): ``rms_depth``, ``max_depth`` [m],
``rms_roll``, ``max_roll``, ``rms_pitch``, ``max_pitch`` [rad]."""


def attitude_metrics(record: RunRecord, scenario) -> dict[str, float]:
    """A 6-DOF run's depth, roll and pitch error statistics per window, as flat metrics
    ``<tag>/rms_roll`` ... (tags as :func:`golden_metrics`); ``{}`` for a planar run."""
    s = summarize(record, disturbance_windows(scenario))
    out: dict[str, float] = {}
    for w in s.windows:
        if w.attitude is None:
            continue
        tag = _window_tag(w.label, w.start, w.end)
        for (name, _, _), (rms, mx) in zip(SPATIAL_ERRORS, w.attitude, strict=True):
            out[f"{tag}/rms_{name}"] = rms
            out[f"{tag}/max_{name}"] = mx
    return out


def golden_tolerance(name: str, dt: float) -> tuple[float, float]:
    """``(rtol, atol)`` of the golden metric ``name`` (``dt``: the run's time step [s]).

    Sample counts are exact; saturated times get :data:`GOLDEN_SATURATION_STEPS`
    steps of slack; everything else :data:`GOLDEN_RTOL` / :data:`GOLDEN_ATOL`.
    """
    if name == "samples" or name.endswith("/samples"):
        return 0.0, 0.0
    if name.startswith("saturated_time/"):
        return GOLDEN_RTOL, max(GOLDEN_ATOL, GOLDEN_SATURATION_STEPS * dt)
    return GOLDEN_RTOL, GOLDEN_ATOL


def golden_close(name: str, golden: float, actual: float, dt: float) -> bool:
    """Whether ``actual`` matches ``golden`` within :func:`golden_tolerance` (NaN == NaN)."""
    if math.isnan(golden) or math.isnan(actual):
        return math.isnan(golden) and math.isnan(actual)
    rtol, atol = golden_tolerance(name, dt)
    return abs(actual - golden) <= atol + rtol * abs(golden)


def golden_mismatches(golden: dict[str, float], actual: dict[str, float],
                      dt: float) -> list[str]:
    """One line per metric that is missing, unexpected or out of tolerance."""
    problems = [f"{k}: missing from the run's metrics" for k in golden if k not in actual]
    problems += [f"{k}: not in the goldens (= {actual[k]!r})" for k in actual if k not in golden]
    for k, g in golden.items():
        if k in actual and not golden_close(k, float(g), float(actual[k]), dt):
            a = float(actual[k])
            rel = abs(a - g) / abs(g) if g else math.inf
            rtol, atol = golden_tolerance(k, dt)
            problems.append(f"{k}: golden {g!r}, got {a!r} (relative difference {rel:.3g}; "
                            f"rtol {rtol:g}, atol {atol:g})")
    return problems


def golden_run_argv(scenario_path, rrd_path) -> list[str]:
    """The command the goldens come from: ``marine-pbc run SCENARIO --out RRD --quiet``
    with this interpreter (headless, default seed and duration)."""
    return [sys.executable, "-m", "marine_pbc", "run", str(scenario_path), "--out",
            str(rrd_path), "--quiet"]


GOLDEN_RUN_TIMEOUT_S = 900
"""Upper bound on one golden run (the slowest takes ~15 s on the numpy path)."""


@dataclass(frozen=True)
class GoldenRun:
    """One scenario run by :func:`golden_run`."""

    scenario_path: Path
    scenario: object
    """The loaded :class:`~marine_pbc.scenario.Scenario`."""
    record: RunRecord
    """Read back from the recording."""
    metrics: dict[str, float]
    wall_time_s: float
    """Of the subprocess (start-up, simulation and writing)."""


class GoldenRunError(RuntimeError):
    """The CLI run of a scenario failed (message: command, exit code, stderr)."""


def golden_run(scenario_path, workdir, *, env: dict[str, str] | None = None) -> GoldenRun:
    """Run ``scenario_path`` with :func:`golden_run_argv` in a subprocess (cwd
    ``workdir``), read the ``.rrd`` back and compute :func:`golden_metrics`."""
    from marine_pbc.io.recording import record_from_recording
    from marine_pbc.scenario import load_scenario

    scenario_path = Path(scenario_path)
    rrd = Path(workdir) / f"{scenario_path.stem}.rrd"
    argv = golden_run_argv(scenario_path, rrd)
    t0 = time.perf_counter()
    proc = subprocess.run(argv, cwd=workdir, env=env, capture_output=True, text=True,
                          timeout=GOLDEN_RUN_TIMEOUT_S)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise GoldenRunError(f"`{' '.join(argv)}` exited with {proc.returncode}: "
                             f"{proc.stderr.strip() or '(no stderr)'}")
    if proc.stdout.strip() or proc.stderr.strip():
        raise GoldenRunError(f"`{' '.join(argv)}` printed output despite --quiet: "
                             f"{(proc.stdout + proc.stderr).strip()}")
    scenario = load_scenario(scenario_path)
    record = record_from_recording(rrd)
    return GoldenRun(scenario_path, scenario, record, golden_metrics(record, scenario), wall)
