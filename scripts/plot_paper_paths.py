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

The drawing is :func:`marine_pbc.analysis.figures.paper_paths_figure` (in the package, so the
wheel has it; ``marine-pbc plot RUN.rrd --out FIG.png`` draws one run's figure). Needs
matplotlib: ``pip install -e ".[plot]"``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from marine_pbc import resources
from marine_pbc.analysis import figures as plotting
from marine_pbc.errors import MarinePbcError
from marine_pbc.io.safety import file_id

SCENARIOS = (resources.scenarios_dir() / "paper_circle.yaml",
             resources.scenarios_dir() / "paper_sinusoid.yaml")
DEFAULT_OUT = Path("paper_paths.png")
"""Relative to the working directory (never a tracked file of the repository)."""


def _note(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(
        description="Plot the paper scenarios' x-y paths and position errors to a PNG.",
        epilog="Without RRD arguments, runs scenarios/paper_circle.yaml and "
               "scenarios/paper_sinusoid.yaml in-process. "
               "Needs matplotlib: pip install -e \".[plot]\".")
    parser.add_argument("rrd", nargs="*", type=Path,
                        help="existing recordings (marine-pbc run SCENARIO --out X.rrd) to plot "
                             "instead of running the two scenarios")
    parser.add_argument("--out", default=str(DEFAULT_OUT),
                        help=f"output figure (.png, .pdf, .svg; default {DEFAULT_OUT} in the "
                             "working directory)")
    parser.add_argument("--force", action="store_true", help="replace an existing --out file")
    args = parser.parse_args()
    try:
        inputs = {}
        for p in args.rrd:
            fid = file_id(p)
            if fid is not None:
                inputs[fid] = f"the input {p}"
        out = plotting.figure_path(args.out, inputs=inputs, force=args.force)
        plotting.pyplot()  # matplotlib missing: one line before running anything
        runs = ([r for p in args.rrd for r in plotting.load_rrd(p)] if args.rrd
                else [plotting.run_in_process(p, notify=_note) for p in SCENARIOS])
        for run in runs:
            e = np.hypot(run.error[:, 0], run.error[:, 1])
            _note(f"{run.name}: max position error {e.max():.3f} m at "
                  f"t = {run.t[np.argmax(e)]:.1f} s, final {e[-1]:.3f} m")
        plotting.save_figure(plotting.paper_paths_figure(runs), out, force=args.force)
    except MarinePbcError as exc:
        sys.exit(f"error: {' '.join(str(exc).split())}")
    _note(f"wrote {out}")


if __name__ == "__main__":
    main()
