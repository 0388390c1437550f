"""Plot the two paper scenarios: x-y path against the reference, and position error.

    python scripts/plot_paper_paths.py                       # run both scenarios
    python scripts/plot_paper_paths.py circle.rrd sine.rrd   # or plot existing recordings
    python scripts/plot_paper_paths.py --out figure.png      # default: paper_paths.png

A static figure in the spirit of Figures 1 and 4 of Donaire, Romero & Perez
(2017): for each scenario the horizontal path of the vehicle against its
reference (NED: east y to the right, north x up, equal aspect), and below it
the position error norm ||(x - x*, y - y*)|| over time with the disturbance
windows shaded. Without recordings it runs ``scenarios/paper_circle.yaml``
and ``scenarios/paper_sinusoid.yaml`` (measurement noise as shipped) in-process.
The figure is titled with the scenario names of the runs plotted and
written to ``--out`` (default ``paper_paths.png`` in the working directory); an
existing file is only replaced with ``--force``.

Needs matplotlib: ``pip install -e ".[plot]"``.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from marine_pbc import resources

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = (resources.scenarios_dir() / "paper_circle.yaml",
             resources.scenarios_dir() / "paper_sinusoid.yaml")
DEFAULT_OUT = Path("paper_paths.png")
"""Relative to the working directory (never a tracked file of the repository)."""

KIND_LABEL = {
    "body_step": "constant body force",
    "body_sine": "sinusoidal body force",
    "ned_constant": "constant NED force",
}
# Colour of a path segment / error-panel span by the set of active disturbances.
PHASE_COLOR = {
    (): "tab:blue",
    ("body_step",): "tab:orange",
    ("body_sine", "body_step"): "tab:red",
    ("body_sine",): "tab:pink",
    ("ned_constant",): "tab:purple",
}
EXTRA_COLORS = ("tab:brown", "tab:olive", "tab:cyan", "tab:gray")
REF_COLOR, REF_LW = "0.80", 5.0


@dataclass
class Window:
    """One disturbance's active interval [start, end)."""

    kind: str
    start: float
    end: float  # math.inf when it lasts to the end of the run


@dataclass
class Phase:
    """A time interval with a fixed set of active disturbances."""

    t0: float
    t1: float
    kinds: tuple[str, ...]


@dataclass
class Run:
    name: str
    description: str
    t: np.ndarray
    eta: np.ndarray
    eta_ref: np.ndarray
    error: np.ndarray
    windows: list[Window]

    def phases(self) -> list[Phase]:
        """Split [t0, tN] at every disturbance switch time."""
        t0, t1 = float(self.t[0]), float(self.t[-1])
        cuts = {t0, t1}
        for w in self.windows:
            cuts.update(c for c in (w.start, w.end) if t0 < c < t1)
        edges = sorted(cuts)
        out: list[Phase] = []
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            mid = 0.5 * (a + b)
            kinds = tuple(sorted({w.kind for w in self.windows if w.start <= mid < w.end}))
            if out and out[-1].kinds == kinds:
                out[-1].t1 = b
            else:
                out.append(Phase(a, b, kinds))
        return out

    def switch_times(self) -> list[float]:
        return [p.t0 for p in self.phases()[1:]]


def phase_name(kinds: tuple[str, ...]) -> str:
    if not kinds:
        return "no disturbance"
    names = [KIND_LABEL.get(k, k) for k in kinds]
    if len(names) == 2 and all(n.endswith("body force") for n in names):
        return f"{names[0].removesuffix(' body force')} + {names[1]}"
    return " + ".join(names)


def phase_colors(phases: list[Phase]) -> dict[tuple[str, ...], str]:
    colors: dict[tuple[str, ...], str] = {}
    extra = iter(EXTRA_COLORS)
    for p in phases:
        if p.kinds not in colors:
            colors[p.kinds] = PHASE_COLOR.get(p.kinds) or next(extra, "k")
    return colors


def phase_legend(phases: list[Phase]) -> list[tuple[tuple[str, ...], str]]:
    """(kinds, label) per distinct disturbance set, with all its time spans."""
    spans: dict[tuple[str, ...], list[str]] = {}
    for p in phases:
        spans.setdefault(p.kinds, []).append(f"{p.t0:g}–{p.t1:g}")
    return [(k, f"{' & '.join(v)} s: {phase_name(k)}") for k, v in spans.items()]


def _windows_from_yaml_text(text: str | None) -> list[Window]:
    """Disturbance windows from the scenario text stored in a recording."""
    if not text:
        return []
    import yaml

    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError:
        return []
    out = []
    for d in data.get("disturbances") or []:
        if isinstance(d, dict) and "type" in d:
            end = d.get("end")
            out.append(Window(str(d["type"]), float(d.get("start", 0.0)),
                              math.inf if end is None else float(end)))
    return out


def run_in_process(path: Path) -> Run:
    from marine_pbc.runner import run_scenario
    from marine_pbc.scenario import load_scenario

    scenario = load_scenario(path)
    print(f"running {scenario.name} ({scenario.simulation.duration:g} s simulated) ...",
          file=sys.stderr, flush=True)
    result = run_scenario(scenario)
    via = f" ({result.path} path)" if getattr(result, "path", None) else ""
    print(f"  done in {result.wall_time_s:.1f} s{via}", file=sys.stderr)
    rec = result.record
    windows = [Window(d.kind, d.start, d.end) for d in scenario.disturbances]
    return Run(scenario.name, scenario.description, rec.t, rec.eta, rec.eta_ref, rec.error,
               windows)


def load_rrd(path: Path) -> Run:
    from marine_pbc.recording import read_recording, record_from_recording

    rec = record_from_recording(path)
    text = read_recording(path).scenario_text
    name = str(rec.meta.get("scenario", path.stem))
    return Run(name, str(rec.meta.get("description", "")), rec.t, rec.eta, rec.eta_ref,
               rec.error, _windows_from_yaml_text(text))


def _draw_path(ax, run: Run, colors, *, lw: float = 1.2, marks: bool = True) -> None:
    t, x, y = run.t, run.eta[:, 0], run.eta[:, 1]
    # Reference as a light band under the vehicle's line (which is coloured by phase).
    ax.plot(run.eta_ref[:, 1], run.eta_ref[:, 0], color=REF_COLOR, lw=REF_LW, zorder=2,
            solid_capstyle="round")
    # Earliest phase on top: later laps of the circle pass over the same ground.
    phases = run.phases()
    for i, p in enumerate(phases):
        m = (t >= p.t0) & (t <= p.t1)
        ax.plot(y[m], x[m], color=colors[p.kinds], lw=lw, zorder=3.9 - 0.01 * i,
                solid_capstyle="butt")
    ax.plot(y[0], x[0], "o", ms=7, mfc="white", mec="k", mew=1.6, zorder=6)
    ax.plot(run.eta_ref[0, 1], run.eta_ref[0, 0], "x", ms=7, color="k", mew=1.6, zorder=6)
    if not marks:
        return
    for ts in run.switch_times():
        k = int(np.searchsorted(t, ts))
        ax.plot(y[k], x[k], "|", ms=12, mew=2.2, color="k", zorder=6)
        ax.annotate(f"{ts:g} s", (y[k], x[k]), textcoords="offset points", xytext=(7, 3),
                    fontsize=8.5, zorder=7)


def plot(runs: list[Run], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    fig = plt.figure(figsize=(11, 8.8), dpi=110, layout="constrained")
    # The circle's path panel is about square, the sinusoid's tall (30 m north,
    # a few metres east): give each column a width that suits its aspect.
    tall = [_span_ratio(r) > 2.5 for r in runs]
    gs = fig.add_gridspec(2, len(runs), height_ratios=[3.3, 1.0],
                          width_ratios=[1.12 if tl else 1.45 for tl in tall])

    for col, run in enumerate(runs):
        phases = run.phases()
        colors = phase_colors(phases)
        t, x, y = run.t, run.eta[:, 0], run.eta[:, 1]
        e = np.hypot(run.error[:, 0], run.error[:, 1])

        ax = fig.add_subplot(gs[0, col])
        _draw_path(ax, run, colors)
        ax.set_xlabel("y (east) [m]")
        ax.set_ylabel("x (north) [m]")
        ax.grid(True, alpha=0.3)
        ax.set_title(f"{run.name}: vehicle path vs reference", fontsize=11)
        handles = [Line2D([], [], color=REF_COLOR, lw=REF_LW),
                   Line2D([], [], ls="none", marker="o", ms=7, mfc="white", mec="k", mew=1.6),
                   Line2D([], [], ls="none", marker="x", ms=7, color="k", mew=1.6)]
        labels = ["reference", f"vehicle start ({x[0]:g}, {y[0]:g}) m",
                  f"reference start ({run.eta_ref[0, 0]:g}, {run.eta_ref[0, 1]:g}) m"]
        for kinds, label in phase_legend(phases):
            handles.append(Line2D([], [], color=colors[kinds], lw=2.2))
            labels.append(label)
        if run.switch_times():
            handles.append(Line2D([], [], ls="none", marker="|", ms=10, mew=2.2, color="k"))
            labels.append("disturbance switch")

        if tall[col]:
            # Narrow strip: fixed east range, inset zoom on the start, legend top right.
            ax.set_xlim(-2.5, 13.5)
            ax.set_ylim(min(x.min(), run.eta_ref[:, 0].min()) - 1.0,
                        max(x.max(), run.eta_ref[:, 0].max()) + 1.0)
            ax.set_aspect("equal", adjustable="box")
            n0 = int(np.searchsorted(t, min(25.0, t[-1])))
            sx = np.r_[x[:n0], run.eta_ref[:n0, 0]]
            sy = np.r_[y[:n0], run.eta_ref[:n0, 1]]
            lo_x, hi_x = sx.min() - 0.4, min(sx.max(), x[0] + 4.0) + 0.4
            lo_y, hi_y = sy.min() - 0.3, sy.max() + 0.3
            ins = ax.inset_axes([4.8, 1.0, 7.6, 7.6 * (hi_x - lo_x) / (hi_y - lo_y)],
                                transform=ax.transData)
            _draw_path(ins, run, colors, lw=1.3, marks=False)
            ins.set_xlim(lo_y, hi_y)
            ins.set_ylim(lo_x, hi_x)
            ins.set_aspect("equal", adjustable="box")
            ins.tick_params(labelsize=7)
            ins.grid(True, alpha=0.3)
            ins.set_title("start (zoom)", fontsize=8, pad=2)
            ax.indicate_inset_zoom(ins, edgecolor="0.4")
            ax.legend(handles, labels, fontsize=7.2, loc="upper right", framealpha=0.95,
                      title="vehicle path colour by phase", title_fontsize=7.2)
        else:
            ax.set_aspect("equal", adjustable="datalim")
            ax.legend(handles, labels, fontsize=8, loc="center", framealpha=0.9,
                      title="vehicle path colour by phase", title_fontsize=8)

        ax2 = fig.add_subplot(gs[1, col])
        for p in phases:
            if p.kinds:
                ax2.axvspan(p.t0, p.t1, color=colors[p.kinds], alpha=0.14, lw=0)
        for ts in run.switch_times():
            ax2.axvline(ts, color="0.3", lw=0.7, ls=":")
        # Log scale only when the start transient dwarfs the disturbance response.
        later = e[t >= run.switch_times()[0]] if run.switch_times() else e
        log = e.max() > 10.0 * later.max()
        ax2.plot(t, e, color="k", lw=0.9)
        if log:
            ax2.set_yscale("log")
            ax2.set_ylim(max(1e-3, 0.5 * np.percentile(e, 2)), 3.0 * e.max())
        else:
            ax2.set_ylim(0, 1.25 * e.max())
        ax2.set_xlim(t[0], t[-1])
        ax2.set_xticks(sorted({*np.arange(0, t[-1] + 1e-9, 50.0), *run.switch_times()}))
        ax2.set_xlabel("t [s]")
        ax2.set_ylabel("position error [m]" + (" (log)" if log else ""))
        ax2.grid(True, which="major", alpha=0.3)
        for p in phases:  # peak error of each phase
            m = (t >= p.t0) & (t < p.t1)
            if not m.any():
                continue
            k = int(np.flatnonzero(m)[np.argmax(e[m])])
            ax2.plot(t[k], e[k], "v", ms=5, color=colors[p.kinds], mec="k", mew=0.5, zorder=5,
                     clip_on=False)
            ax2.annotate(f"{e[k]:.2g}", (t[k], e[k]), textcoords="offset points",
                         xytext=(3, 4), fontsize=8)
        ax2.set_title(f"{run.name}: position error norm, peak per phase", fontsize=10)

    fig.suptitle(figure_title(runs), fontsize=11.5)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def figure_title(runs: list[Run]) -> str:
    """``IDA-PBC tracking with integral action: <name>, <name>``: the scenarios plotted
    (from the recordings' metadata, or the scenarios run)."""
    return "IDA-PBC tracking with integral action: " + ", ".join(r.name for r in runs)


def _span_ratio(run: Run) -> float:
    """North extent over east extent of the path (about 1 for a circle)."""
    xs = np.concatenate([run.eta[:, 0], run.eta_ref[:, 0]])
    ys = np.concatenate([run.eta[:, 1], run.eta_ref[:, 1]])
    return float(np.ptp(xs) / max(np.ptp(ys), 1e-9))


def main() -> None:
    parser = argparse.ArgumentParser(
        description="Plot the paper scenarios' x-y paths and position errors to a PNG.",
        epilog="Without RRD arguments, runs scenarios/paper_circle.yaml and "
               "scenarios/paper_sinusoid.yaml in-process. "
               "Needs matplotlib: pip install -e \".[plot]\".")
    parser.add_argument("rrd", nargs="*", type=Path,
                        help="existing recordings (marine-pbc run SCENARIO --out X.rrd) to plot "
                             "instead of running the two scenarios")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help=f"output PNG (default {DEFAULT_OUT} in the working directory)")
    parser.add_argument("--force", action="store_true", help="replace an existing --out file")
    args = parser.parse_args()
    if args.out.exists() and not args.force:
        sys.exit(f"error: {args.out} exists (use --force to replace it)")
    if not args.out.parent.is_dir():
        sys.exit(f"error: --out {args.out}: directory {args.out.parent} does not exist")

    try:
        import matplotlib  # noqa: F401
    except ImportError:
        sys.exit('matplotlib is not installed: pip install -e ".[plot]"')

    from marine_pbc.errors import MarinePbcError

    try:
        runs = ([load_rrd(p) for p in args.rrd] if args.rrd
                else [run_in_process(p) for p in SCENARIOS])
    except MarinePbcError as exc:
        sys.exit(f"error: {exc}")
    for run in runs:
        e = np.hypot(run.error[:, 0], run.error[:, 1])
        print(f"{run.name}: max position error {e.max():.3f} m at t = {run.t[np.argmax(e)]:.1f} s,"
              f" final {e[-1]:.3f} m", file=sys.stderr)
    plot(runs, args.out)
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
