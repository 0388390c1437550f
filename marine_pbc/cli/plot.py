"""``marine-pbc plot``: the figure of a run (``.rrd``, ``.csv``) or a study (``.parquet``).

The output rules are ``run``'s: never the input, an existing file only with ``--force``,
written to a temporary beside the target and renamed into place.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from marine_pbc.analysis.figure_data import INPUT_KINDS, PlotError, load_input
from marine_pbc.analysis.figures import (
    figure_path,
    pyplot,
    run_figure,
    save_figure,
    write_atomically,
)
from marine_pbc.cli.common import EXIT_OK, quiet_numerics
from marine_pbc.errors import short_repr
from marine_pbc.io.safety import file_id


def input_path(value: str) -> Path:
    """The INPUT argument: an existing ``.rrd``, ``.csv`` or ``.parquet`` file."""
    from marine_pbc.io.catalog import is_file

    kinds = ", ".join(f"{k} ({v})" for k, v in INPUT_KINDS.items())
    if Path(value).suffix.lower() not in INPUT_KINDS:
        raise PlotError(f"INPUT: got {short_repr(value)}, expected a file ending in {kinds}")
    if not is_file(value):
        raise PlotError(f"INPUT: got {short_repr(value)}, expected an existing file")
    return Path(value)


def plot_file(input_arg: str, out_arg: str, *, force: bool, metric: str | None = None,
              x: str | None = None) -> Path:
    """Draw the figure of the run or study in ``input_arg`` to ``out_arg``; returns the
    path written. Raises :class:`MarinePbcError` subclasses (one-line messages)."""

    src = input_path(input_arg)
    fid = file_id(src)
    inputs = {fid: f"the input {src}"} if fid is not None else {}
    out = figure_path(out_arg, inputs=inputs, force=force)
    pyplot()  # matplotlib missing: say so before reading anything
    if src.suffix.lower() == ".parquet":
        from marine_pbc.errors import StudyError
        from marine_pbc.studies.plot import plot_results
        from marine_pbc.studies.results import read_results
        from marine_pbc.studies.summary import DEFAULT_METRIC

        rows, meta, _ = read_results(src)
        metric = metric or DEFAULT_METRIC
        columns = {c for r in rows for c in r}
        if metric not in columns:  # as `report` checks them
            raise PlotError(f"--metric: got {short_repr(metric)}, expected a column of {src} "
                            f"such as {DEFAULT_METRIC}")
        varied = [*meta.get("grid_keys", []), *meta.get("random_keys", [])]
        if x is not None and x not in varied:
            raise PlotError(f"--x: got {short_repr(x)}, expected a varied key of the study "
                            f"({', '.join(varied) or 'none'})")
        try:
            write_atomically(out, lambda tmp: plot_results(rows, meta, tmp, x=x,
                                                            metric=metric), force=force)
        except StudyError as e:  # its messages name report's flag
            msg = str(e).removeprefix("--plot: ")
            raise PlotError(msg if msg.startswith("--") else f"{src}: {msg}") from None
        return out
    if metric is not None or x is not None:
        raise PlotError("--metric/--x: only for a study's results (.parquet)")
    runs = load_input(src)
    save_figure(run_figure(runs), out, force=force)
    return out


def cmd_plot(args: argparse.Namespace) -> int:
    import warnings

    with quiet_numerics(), warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # matplotlib's layout notes: no stderr lines
        out = plot_file(args.input, args.out, force=args.force, metric=args.metric, x=args.x)
    if not args.quiet:
        print(f"wrote {out}")
    return EXIT_OK


def add_plot_command(sub: argparse._SubParsersAction) -> None:
    """Register ``plot`` on the subparsers of ``marine-pbc``."""
    plt = sub.add_parser(
        "plot", help="draw the figure of a run or a study to an image file",
        description="Draw a paper-style figure (needs matplotlib: pip install "
                    "'marine-pbc[plot]'). For a run (its .rrd recording or .csv): the path "
                    "against the reference, north up and east right, coloured by the active "
                    "disturbances (a recording holds the scenario; a CSV does not), the "
                    "position and heading errors and the control forces and moments τc "
                    "(the disturbance τd dashed); a `compare` recording gives one colour per "
                    "controller. For a study's results (.parquet of `marine-pbc sweep`): "
                    "the figure of `marine-pbc report --plot`. The figure is written to a "
                    "temporary file beside --out and renamed into place; an existing file is "
                    "replaced only with --force, the input never. Exit status: 0 ok, "
                    "2 bad input (nothing written).")
    plt.add_argument("input", metavar="INPUT",
                     help="RUN.rrd or RUN.csv (of `marine-pbc run` or `compare`), or "
                          "RESULTS.parquet (of `marine-pbc sweep`)")
    plt.add_argument("--out", metavar="FIG", required=True,
                     help="figure file to write: .png, .pdf or .svg")
    plt.add_argument("--force", action="store_true",
                     help="replace an existing --out file (never the input)")
    plt.add_argument("--metric", metavar="NAME",
                     help="study results only: the metric to plot (default: as `report`)")
    plt.add_argument("--x", metavar="KEY",
                     help="study results only: the varied key on the x axis (default: as "
                          "`report`)")
    plt.add_argument("--quiet", "-q", action="store_true",
                     help="print nothing on success (no 'wrote' line)")
    plt.set_defaults(func=cmd_plot)
