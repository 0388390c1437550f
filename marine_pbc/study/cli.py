"""``marine-pbc sweep`` and ``marine-pbc report``: the study subcommands.

:func:`add_study_commands` registers them on the main parser's subparsers;
errors are :class:`~marine_pbc.errors.StudyError` (one line, exit 2) and
Ctrl-C returns 130 after keeping the finished rows.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from ..errors import StudyError
from .summary import DEFAULT_METRIC

EXIT_OK = 0
EXIT_INTERRUPTED = 130

PROGRESS_INTERVAL_S = 0.5
"""Wall time between redraws of the progress bar (TTY only)."""

BAR_WIDTH = 30


class StudyProgress:
    """Runs done / total, failures and ETA: a bar redrawn in place on a TTY, else
    one final line."""

    def __init__(self, total: int, already: int, stream: TextIO | None = None) -> None:
        self.total, self.already = total, already
        self.done = already
        self.failed = 0
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.monotonic()
        self.next_at = self.t0

    def __call__(self, row: dict[str, Any]) -> None:
        self.done += 1
        self.failed += row.get("status") != "ok"
        now = time.monotonic()
        if self.tty and (now >= self.next_at or self.done == self.total):
            self.next_at = now + PROGRESS_INTERVAL_S
            self.stream.write("\r" + self.line(now) + "\033[K")
            self.stream.flush()

    def line(self, now: float | None = None) -> str:
        elapsed = (now or time.monotonic()) - self.t0
        new = self.done - self.already
        left = self.total - self.done
        eta = elapsed / new * left if new else math.nan
        frac = self.done / self.total if self.total else 1.0
        fill = int(round(BAR_WIDTH * frac))
        return (f"[{'#' * fill}{'.' * (BAR_WIDTH - fill)}] {self.done}/{self.total} runs, "
                f"{self.failed} failed, {_clock(elapsed)} elapsed, ETA {_clock(eta)}")

    def close(self) -> None:
        elapsed = time.monotonic() - self.t0
        new = self.done - self.already
        rate = f", {new / elapsed:.2f} runs/s" if elapsed > 0 and new else ""
        if self.tty:
            self.stream.write("\n")
        self.stream.write(f"{new} runs in {elapsed:.1f} s{rate} ({self.done}/{self.total} "
                          f"done, {self.failed} failed)\n")
        self.stream.flush()


def _clock(s: float) -> str:
    if not math.isfinite(s):
        return "--:--"
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else \
        f"{s // 60}:{s % 60:02d}"


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def _out_path(value: str, option: str, protected: tuple[Path, ...]) -> Path:
    p = Path(value)
    parent = p.parent if str(p.parent) else Path(".")
    if not p.name or value.endswith(("/", os.sep)):
        raise StudyError(f"{option}: {value!r} is not a file path")
    if not parent.is_dir():
        raise StudyError(f"{option}: directory {str(parent)!r} does not exist")
    if p.is_dir() or (p.exists() and not p.is_file()):
        raise StudyError(f"{option}: {value!r} exists and is not a regular file")
    if any(p.resolve() == q.resolve() for q in protected):
        raise StudyError(f"{option}: {value!r} is an input of the study; choose another path")
    return p


def _runs_dir(value: str | None, resume: bool, force: bool) -> str | None:
    if value is None:
        return None
    d = Path(value)
    if d.exists() and not d.is_dir():
        raise StudyError(f"--runs-dir: {value!r} exists and is not a directory")
    if not d.exists():
        if not (d.parent if str(d.parent) else Path(".")).is_dir():
            raise StudyError(f"--runs-dir: directory {str(d.parent)!r} does not exist")
        d.mkdir()
    elif not (resume or force) and any(d.glob("run-*.rrd")):
        raise StudyError(f"--runs-dir: {value!r} already holds run files; use --resume or "
                         "--force")
    return str(d.resolve())


def cmd_sweep(args: argparse.Namespace) -> int:
    from .engines import default_workers, run_dask, run_local
    from .results import ResultsWriter
    from .spec import load_study
    from .summary import summary_text
    from .worker import Task

    if args.scheduler and args.engine == "local":
        raise StudyError("--scheduler: needs --engine dask (or no --engine)")
    engine = "dask" if args.scheduler else (args.engine or "local")
    study = load_study(args.study)
    runs = study.runs()  # every run validated before any starts
    out = _out_path(args.out or f"{study.name}.parquet", "--out",
                    (study.path, study.base_path))
    runs_dir = _runs_dir(args.runs_dir, args.resume, args.force)
    writer = ResultsWriter(out, study, resume=args.resume, force=args.force)
    todo = [Task(r.index, r.seed, r.values, r.data, str(study.base_path), runs_dir)
            for r in runs if r.index not in writer.done]
    workers = args.workers or default_workers()
    if writer.done:
        print(f"resuming: {len(writer.done)} of {study.size} runs already in {out}",
              file=sys.stderr)
    progress = StudyProgress(study.size, len(writer.done))

    def on_row(row: dict[str, Any]) -> None:
        writer.add(row)
        progress(row)

    try:
        if todo and engine == "local":
            run_local(todo, on_row, workers)
        elif todo:
            run_dask(todo, on_row, workers, args.scheduler)
    except KeyboardInterrupt:
        progress.close()
        writer.close()
        print(f"interrupted: {len(writer.done)} of {study.size} runs kept in {out}; "
              f"resume with: marine-pbc sweep {args.study} --out {out} --resume",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except BaseException:
        writer.close()
        raise
    progress.close()
    writer.close()
    rows = sorted(writer.rows.values(), key=lambda r: r["run"])
    from .results import study_description

    print(summary_text(rows, study_description(study)))
    print(f"wrote {out}")
    return EXIT_OK


def cmd_report(args: argparse.Namespace) -> int:
    from .results import read_results
    from .summary import summary_text

    rows, meta, _ = read_results(args.results)
    columns = {c for r in rows for c in r}
    if rows and args.metric not in columns:
        raise StudyError(f"--metric: got {args.metric!r}, expected a column of {args.results} "
                         f"such as {DEFAULT_METRIC}")
    varied = [*meta.get("grid_keys", []), *meta.get("random_keys", [])]
    if args.x is not None and args.x not in varied:
        raise StudyError(f"--x: got {args.x!r}, expected a varied key of the study "
                         f"({', '.join(varied) or 'none'})")
    print(summary_text(rows, meta, args.metric))
    if args.plot:
        from .plot import plot_results

        out = _out_path(args.plot, "--plot", (Path(args.results),))
        plot_results(rows, meta, out, x=args.x, metric=args.metric)
        print(f"wrote {out}")
    return EXIT_OK


def add_study_commands(sub: argparse._SubParsersAction) -> None:
    """Register ``sweep`` and ``report`` on the subparsers of ``marine-pbc``."""
    sw = sub.add_parser(
        "sweep", help="run a study (grid / Monte Carlo) of many scenario runs",
        description="Run every run of STUDY (a base scenario and the key paths that vary: "
                    "grid and/or random) on a local process pool or a Dask cluster and write "
                    "one Parquet row per run (metrics, status, seed, varied values) as runs "
                    "finish. All runs are validated before any starts. A diverging or failing "
                    "run is a row; a dead worker's runs are retried; Ctrl-C keeps the finished "
                    "rows (continue with --resume).")
    sw.add_argument("study", metavar="STUDY", help="study YAML file")
    sw.add_argument("--out", metavar="PATH",
                    help="results Parquet file (default: STUDY-NAME.parquet in the current "
                         "directory)")
    sw.add_argument("--engine", choices=("local", "dask"),
                    help="local process pool (default) or dask.distributed (a new "
                         "LocalCluster unless --scheduler is given)")
    sw.add_argument("--workers", type=_positive_int, metavar="N",
                    help="worker processes (local pool or LocalCluster; default: the number "
                         "of cores)")
    sw.add_argument("--scheduler", metavar="ADDRESS",
                    help="address of a running Dask scheduler, e.g. tcp://host:8786 "
                         "(implies --engine dask)")
    mode = sw.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true",
                      help="keep the rows already in --out (same study) and run only the "
                           "missing runs")
    mode.add_argument("--force", action="store_true",
                      help="replace an existing results file")
    sw.add_argument("--runs-dir", metavar="DIR",
                    help="also keep each run's recording and CSV as DIR/run-NNNNNN.rrd/.csv")
    sw.set_defaults(func=cmd_sweep)

    rp = sub.add_parser(
        "report", help="summarize (and plot) a study's results file",
        description="Print the summary table of a study results file; with --plot also draw "
                    "a figure (needs matplotlib: pip install 'marine-pbc[plot]'): the metric "
                    "against a varied key, one line per combination of the other grid keys, "
                    "for grid studies; histogram and CDF for random studies.")
    rp.add_argument("results", metavar="RESULTS", help="results Parquet file of marine-pbc sweep")
    rp.add_argument("--plot", metavar="PNG", help="write a figure to this file")
    rp.add_argument("--x", metavar="KEY", help="varied key on the x axis (default: the first "
                                               "grid key)")
    rp.add_argument("--metric", metavar="NAME", default=DEFAULT_METRIC,
                    help=f"metric column to show and plot (default: {DEFAULT_METRIC})")
    rp.set_defaults(func=cmd_report)
