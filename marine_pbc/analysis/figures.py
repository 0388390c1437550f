"""Static figures of runs (``marine-pbc plot``; needs matplotlib, the ``.[plot]`` extra,
imported only when a figure is drawn).

A run's figure (:func:`run_figure`) is laid out like the paper's figures (Donaire, Romero
& Perez 2017, Figures 1–3 and 4–6): the horizontal path of the vehicle against its
reference, **north up, east to the right** (NED: x north on the vertical axis, y east on
the horizontal one, equal aspect), coloured by the set of active disturbances when the
input holds the scenario (a recording does; a CSV does not), and beside it the position
error norm, the heading error, and the control forces and moment τc (the disturbance τd
dashed in the same colour). A ``marine-pbc compare`` recording gives one colour per run
instead. :func:`paper_paths_figure` is the two-scenario figure of
``scripts/plot_paper_paths.py`` (the README's picture). A study's results file is drawn by
:func:`marine_pbc.studies.plot.plot_results` (what ``marine-pbc report --plot`` draws).
The runs come from :mod:`marine_pbc.analysis.figure_data`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from marine_pbc.analysis.figure_data import (  # noqa: F401  (re-exported)
    INPUT_KINDS,
    INSTALL_HINT,
    KIND_LABEL,
    POSITION_AXES,
    Phase,
    PlotError,
    Run,
    Window,
    load_csv,
    load_input,
    load_rrd,
    phase_name,
    run_from_record,
    run_in_process,
)
from marine_pbc.errors import OutputError, short_repr

__all__ = ["FIGURE_FORMATS", "INPUT_KINDS", "PlotError", "Run", "load_csv", "load_input",
           "load_rrd", "paper_paths_figure", "run_figure", "run_from_record"]


FIGURE_FORMATS = (".png", ".pdf", ".svg")
"""Figure formats (by extension) that matplotlib's Agg back end writes without extra
packages."""


FIGURE_DPI = 110


PHASE_COLOR = {
    (): "tab:blue",
    ("body_step",): "tab:orange",
    ("body_sine", "body_step"): "tab:red",
    ("body_sine",): "tab:pink",
    ("ned_constant",): "tab:purple",
}
"""Colour of a path segment / error-panel span by the set of active disturbances."""


EXTRA_COLORS = ("tab:brown", "tab:olive", "tab:cyan", "tab:gray")


RUN_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
              "tab:pink", "tab:olive", "tab:cyan")
"""One colour per run of a compare recording."""


AXIS_COLORS = ("tab:blue", "tab:orange", "tab:green")
"""The colours of the x/y/z (or K/M/N) components in the force panels."""


REF_COLOR, REF_LW = "0.80", 5.0


FORCE_AXES = {3: (("X", 0), ("Y", 1)), 6: (("X", 0), ("Y", 1), ("Z", 2))}


MOMENT_AXES = {3: (("N", 2),), 6: (("K", 3), ("M", 4), ("N", 5))}
"""Component names and indices of τ (Fossen 2021, §2.2.1: forces X, Y, Z; moments K, M,
N) in the force and moment panels."""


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


def pyplot():
    """matplotlib's pyplot on the Agg back end, or :class:`PlotError` naming the extra."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise PlotError(f"plot: needs matplotlib ({INSTALL_HINT})") from None
    return plt


def _draw_path(ax, run: Run, colors, *, lw: float = 1.2, marks: bool = True,
               color: str | None = None, reference: bool = True) -> None:
    """The path north up (x on the vertical axis), east right (y horizontal), over the
    reference as a light band; coloured by phase unless ``color`` is given."""
    t, x, y = run.t, run.eta[:, 0], run.eta[:, 1]
    if reference:
        ax.plot(run.eta_ref[:, 1], run.eta_ref[:, 0], color=REF_COLOR, lw=REF_LW, zorder=2,
                solid_capstyle="round")
    if color is not None:
        ax.plot(y, x, color=color, lw=lw, zorder=3.5)
    else:
        # Earliest phase on top: later laps of the circle pass over the same ground.
        for i, p in enumerate(run.phases()):
            m = (t >= p.t0) & (t <= p.t1)
            ax.plot(y[m], x[m], color=colors[p.kinds], lw=lw, zorder=3.9 - 0.01 * i,
                    solid_capstyle="butt")
    ax.plot(y[0], x[0], "o", ms=7, mfc="white", mec=color or "k", mew=1.6, zorder=6)
    if reference:
        ax.plot(run.eta_ref[0, 1], run.eta_ref[0, 0], "x", ms=7, color="k", mew=1.6, zorder=6)
    if not marks:
        return
    for ts in run.switch_times():
        k = min(int(np.searchsorted(t, ts)), t.size - 1)
        ax.plot(y[k], x[k], "|", ms=12, mew=2.2, color="k", zorder=6)
        ax.annotate(f"{ts:g} s", (y[k], x[k]), textcoords="offset points", xytext=(7, 3),
                    fontsize=8.5, zorder=7)


def _path_legend(run: Run, colors) -> tuple[list, list[str]]:
    from matplotlib.lines import Line2D

    x, y = run.eta[:, 0], run.eta[:, 1]
    handles = [Line2D([], [], color=REF_COLOR, lw=REF_LW),
               Line2D([], [], ls="none", marker="o", ms=7, mfc="white", mec="k", mew=1.6),
               Line2D([], [], ls="none", marker="x", ms=7, color="k", mew=1.6)]
    labels = ["reference", f"vehicle start ({x[0]:.3g}, {y[0]:.3g}) m",
              f"reference start ({run.eta_ref[0, 0]:.3g}, {run.eta_ref[0, 1]:.3g}) m"]
    for kinds, label in phase_legend(run.phases()):
        handles.append(Line2D([], [], color=colors[kinds], lw=2.2))
        labels.append(label if run.windows is not None
                      else "vehicle (disturbance windows: not in a CSV)")
    if run.switch_times():
        handles.append(Line2D([], [], ls="none", marker="|", ms=10, mew=2.2, color="k"))
        labels.append("disturbance switch")
    return handles, labels


def _shade_phases(ax, run: Run, colors) -> None:
    for p in run.phases():
        if p.kinds:
            ax.axvspan(p.t0, p.t1, color=colors[p.kinds], alpha=0.14, lw=0)
    for ts in run.switch_times():
        ax.axvline(ts, color="0.3", lw=0.7, ls=":")


def _run_label(run: Run) -> str:
    shown = run.controller and not run.name.endswith(f"/{run.controller}")
    return f"{run.name} ({run.controller})" if shown else run.name


def run_figure(runs: list[Run]):
    """The figure of one run (or of the runs of a compare recording, one colour each):
    path against reference north up / east right, position error norm, heading error,
    τc forces and moments (τd dashed). Returns the matplotlib figure."""
    plt = pyplot()
    from matplotlib.lines import Line2D

    single = len(runs) == 1
    n = runs[0].n
    fig = plt.figure(figsize=(13, 8.4), dpi=FIGURE_DPI, layout="constrained")
    gs = fig.add_gridspec(4, 2, width_ratios=[1.0, 1.15])
    ax = fig.add_subplot(gs[:, 0])
    panels = [fig.add_subplot(gs[i, 1]) for i in range(4)]
    for a in panels[1:]:
        a.sharex(panels[0])
    err_ax, psi_ax, f_ax, m_ax = panels
    run_colors = {id(r): RUN_COLORS[i % len(RUN_COLORS)] for i, r in enumerate(runs)}

    if single:
        run = runs[0]
        colors = phase_colors(run.phases())
        _draw_path(ax, run, colors)
        handles, labels = _path_legend(run, colors)
    else:
        colors = {}
        handles = [Line2D([], [], color=REF_COLOR, lw=REF_LW)]
        labels = ["reference"]
        for i, r in enumerate(runs):
            _draw_path(ax, r, {}, color=run_colors[id(r)], marks=False, reference=(i == 0))
            handles.append(Line2D([], [], color=run_colors[id(r)], lw=2.2))
            labels.append(_run_label(r))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("y (east) [m]  →")
    ax.set_ylabel("x (north) [m]  →")
    ax.grid(True, alpha=0.3)
    ax.set_title("path against reference (north up, east right)", fontsize=10.5)
    ax.legend(handles, labels, fontsize=7.5, loc="best", framealpha=0.9,
              title="vehicle path colour by phase" if single and runs[0].windows is not None
              else None, title_fontsize=7.5)

    for r in runs:
        c = "k" if single else run_colors[id(r)]
        err_ax.plot(r.t, r.position_error(), color=c, lw=0.9,
                    label=None if single else _run_label(r))
        psi_ax.plot(r.t, r.heading_error_deg(), color=c, lw=0.9)
    if single:
        for a in (err_ax, psi_ax):
            _shade_phases(a, runs[0], colors)
    else:
        err_ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    err_ax.set_ylabel("‖e_pos‖ [m]")
    err_ax.set_title("position error norm" + (" ‖(x−x*, y−y*, z−z*)‖" if n == 6
                                              else " ‖(x−x*, y−y*)‖"), fontsize=10)
    psi_ax.set_ylabel("ψ − ψ* [deg]")
    psi_ax.set_title("heading error", fontsize=10)

    for a, axes, unit, title in ((f_ax, FORCE_AXES[n], "N", "control forces τc"),
                                 (m_ax, MOMENT_AXES[n], "N·m", "control moment"
                                  + ("s" if n == 6 else "") + " τc")):
        for j, (name, k) in enumerate(axes):
            for r in runs:
                if r.tau_c is None:
                    continue
                c = AXIS_COLORS[j] if single else run_colors[id(r)]
                ls = "-" if single else ("-", "--", ":")[j]
                a.plot(r.t, r.tau_c[:, k], color=c, lw=0.9, ls=ls,
                       label=f"{name} (τc)" if single else None)
                if single and r.tau_d is not None and np.any(r.tau_d[:, k]):
                    a.plot(r.t, r.tau_d[:, k], color=c, lw=0.9, ls="--", alpha=0.8,
                           label=f"{name} (τd)")
        if not single:  # colour: the run (as in the error panels); line style: the axis
            a.plot([], [], color="k", lw=0.9, ls="-", label=f"{axes[0][0]} (τc)")
            for j, (name, _) in enumerate(axes[1:], start=1):
                a.plot([], [], color="k", lw=0.9, ls=("-", "--", ":")[j], label=f"{name} (τc)")
        a.set_ylabel(f"[{unit}]")
        a.set_title(title + (" (dashed: disturbance τd)" if single else
                             " (line style: component)"), fontsize=10)
        a.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.0, 1.0))  # off the data
    t0, t1 = min(float(r.t[0]) for r in runs), max(float(r.t[-1]) for r in runs)
    for a in panels:
        a.grid(True, alpha=0.3)
        if t1 > t0:
            a.set_xlim(t0, t1)
    for a in panels[:-1]:
        a.tick_params(labelbottom=False)
    m_ax.set_xlabel("t [s]")

    if single:
        r = runs[0]
        title = f"{_run_label(r)}: {n} DOF, {float(r.t[-1] - r.t[0]):g} s"
        if r.description:
            title += f"\n{r.description}"
    else:
        title = f"{len(runs)} runs: " + ", ".join(_run_label(r) for r in runs)
    fig.suptitle(title, fontsize=11)
    return fig


def _span_ratio(run: Run) -> float:
    """North extent over east extent of the path (about 1 for a circle)."""
    xs = np.concatenate([run.eta[:, 0], run.eta_ref[:, 0]])
    ys = np.concatenate([run.eta[:, 1], run.eta_ref[:, 1]])
    return float(np.ptp(xs) / max(np.ptp(ys), 1e-9))


def figure_title(runs: list[Run]) -> str:
    """``IDA-PBC tracking with integral action: <name>, <name>``: the scenarios plotted."""
    return "IDA-PBC tracking with integral action: " + ", ".join(r.name for r in runs)


def paper_paths_figure(runs: list[Run]):
    """The figure of ``scripts/plot_paper_paths.py``: per run, the path against the
    reference (north up, east right) above the position error norm with the disturbance
    windows shaded and the peak error of each phase marked."""
    plt = pyplot()

    fig = plt.figure(figsize=(11, 8.8), dpi=FIGURE_DPI, layout="constrained")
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
        handles, labels = _path_legend(run, colors)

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
        _shade_phases(ax2, run, colors)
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
    return fig


def figure_path(value: str, *, inputs: dict, force: bool) -> Path:
    """``--out``: a figure file (:data:`FIGURE_FORMATS`), checked like ``run --out``."""
    from marine_pbc.io.safety import check_output_path

    if Path(value).suffix.lower() not in FIGURE_FORMATS:
        raise OutputError(f"--out: got {short_repr(value)}, expected a file name ending in "
                          f"{', '.join(FIGURE_FORMATS)}")
    return check_output_path(value, "--out", inputs=inputs, force=force)


def save_figure(fig, out: Path, *, force: bool) -> None:
    """Write ``fig`` to a temporary beside ``out`` and rename it into place."""
    def draw(tmp: Path) -> None:
        fig.savefig(tmp, dpi=FIGURE_DPI, format=out.suffix.lower().lstrip("."))

    try:
        write_atomically(out, draw, force=force)
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)


def write_atomically(out: Path, draw, *, force: bool) -> None:
    from marine_pbc.io.safety import PendingOutputs

    pending = PendingOutputs()
    try:
        # A short name inside the temporary directory: writers may add to it.
        draw(pending.temp_path(out, f"figure{out.suffix.lower()}"))
        if not force and os.path.lexists(out):
            raise OutputError(f"{short_repr(str(out))} was created while the figure was drawn; "
                              "pass --force to replace it")
        pending.commit()
    except OSError as e:
        raise OutputError(f"cannot write {short_repr(str(out))} "
                          f"({' '.join((e.strerror or str(e)).split())}); an existing file "
                          "is unchanged") from None
    finally:
        pending.discard()
