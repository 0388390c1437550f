"""``marine-pbc sweep`` and ``marine-pbc report``: the study subcommands.

:func:`add_study_commands` registers them on the main parser's subparsers;
errors are :class:`~marine_pbc.errors.StudyError` (one line, exit 2); Ctrl-C
(SIGINT) returns 130 and SIGTERM 143, both after keeping the finished rows.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from marine_pbc.cli.common import EXIT_INTERRUPTED, EXIT_OK, EXIT_TERMINATED
from marine_pbc.cli.run import add_allow_code_flag
from marine_pbc.errors import StudyError
from marine_pbc.studies.summary import DEFAULT_METRIC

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


def _output_file(value: str, option: str, inputs: dict, *, force: bool) -> Path:
    """``value`` checked as an output (:func:`marine_pbc.io.safety.check_output_path`:
    never an input, a directory or a device; existing only with ``force``), and the path
    to write: a symbolic link's target, so that the link itself is never replaced."""
    from marine_pbc.io.safety import check_output_path

    p = check_output_path(value, option, inputs=inputs, force=force)
    if os.path.islink(p):
        target = os.path.realpath(p)
        p = check_output_path(target, f"{option} (the target of the link {value})",
                              inputs=inputs, force=force)
    return p


def _sweep_out(args: argparse.Namespace, study, inputs: dict) -> Path:
    """The results file to write and the names beside it (journal, lock), all checked."""
    from marine_pbc.io.outputs import default_output_name
    from marine_pbc.studies.results import journal_path, lock_path

    if args.out is not None:
        value, option = args.out, "--out"
    else:  # the name rule of `run`: kept in the working directory (``../x`` -> ``_x``)
        value = default_output_name(study.name, ".parquet")
        option = "--out (default from the study's name)"
    # existing results are the ResultsWriter's business (--resume / --force messages)
    out = _output_file(value, option, inputs, force=True)
    for beside, what in ((journal_path(out), "journal"), (lock_path(out), "lock file")):
        _output_file(str(beside), f"{option} (its {what})", inputs, force=True)
    return out


def _runs_dir(value: str | None, inputs: dict) -> Path | None:
    if value is None:
        return None
    from marine_pbc.io.safety import check_output_path

    d = Path(value)
    if d.exists() and not d.is_dir():
        raise StudyError(f"--runs-dir: {value!r} exists and is not a directory")
    if not d.exists():  # checked like a file (parent exists and is writable), made later
        check_output_path(value.rstrip("/") or value, "--runs-dir", inputs=inputs, force=False)
    elif not os.access(d, os.W_OK | os.X_OK):
        raise StudyError(f"--runs-dir: directory {value!r} is not writable")
    return d


def _check_run_files(d: Path, indices: list[int], out: Path, inputs: dict, *,
                     force: bool, resume: bool) -> None:
    """Every file the sweep will write in the runs dir: none may exist unless ``force``
    (with ``--resume``, files of the runs already done are left alone and those of the
    runs still to run may not exist); never an input, a link or the results file."""
    import re

    from marine_pbc.io.safety import check_output_path
    from marine_pbc.studies.worker import RUN_FILE_SUFFIXES, run_files

    m = re.fullmatch(r"run-(\d{6,})(\.\w+)", out.name)
    if m and m.group(2) in RUN_FILE_SUFFIXES and int(m.group(1)) in set(indices) and (
            os.path.abspath(out.parent) == os.path.abspath(d)
            or (d.is_dir() and os.path.samefile(out.parent, d))):
        raise StudyError(f"--out: {out} is also a file of --runs-dir; choose another path")
    if not d.is_dir():
        return
    present = set(os.listdir(d))
    for i in indices:
        for p in run_files(d, i):
            if p.name not in present:
                continue
            if os.path.islink(p):
                raise StudyError(f"--runs-dir: {p} is a symbolic link; remove it (the sweep "
                                 "writes run files in place)")
            check_output_path(str(p), "--runs-dir", inputs=inputs, force=True)
            if not force:
                hint = (" (with --resume only the files of the runs already done may exist)"
                        if resume else "")
                raise StudyError(f"--runs-dir: {p} exists and this sweep would write it"
                                 f"{hint}; remove it or use --force")


def _check_code(study, runs, *, allow_code: bool) -> None:
    """Runs of ``controller.type: python`` only with ``--allow-code``, their factories
    imported here once (:func:`marine_pbc.control.python_entry.check_allowed`), before any
    run or output: a :class:`StudyError` naming the study file and the first run refused."""
    from marine_pbc.control.python_entry import check_allowed
    from marine_pbc.errors import ControllerError

    seen = set()
    for r in runs:
        cfg = r.scenario.controller
        if (cfg.type, cfg.entry, cfg.entry_dir) in seen:
            continue
        seen.add((cfg.type, cfg.entry, cfg.entry_dir))
        try:
            check_allowed(cfg, allow_code=allow_code)
        except ControllerError as e:
            raise StudyError(f"{study.path}: run {r.index}: {e}") from None


def cmd_sweep(args: argparse.Namespace) -> int:
    from marine_pbc.studies.engines import check_scheduler
    from marine_pbc.studies.results import ResultsLock, ResultsWriter
    from marine_pbc.studies.spec import load_study
    from marine_pbc.studies.worker import Task

    if args.scheduler is not None:
        check_scheduler(args.scheduler)
        if args.engine == "local":
            raise StudyError("--scheduler: needs --engine dask (or no --engine)")
    engine = "dask" if args.scheduler is not None else (args.engine or "local")
    study = load_study(args.study)
    runs = study.runs()  # every run validated before any starts
    _check_code(study, runs, allow_code=args.allow_code)
    inputs = study.input_ids()
    out = _sweep_out(args, study, inputs)
    runs_dir = _runs_dir(args.runs_dir, inputs)
    lock = ResultsLock(out).acquire()
    try:
        writer = ResultsWriter(out, study, resume=args.resume, force=args.force)
        todo_runs = [r for r in runs if r.index not in writer.done]
        if runs_dir is not None:
            _check_run_files(runs_dir, [r.index for r in todo_runs], out, inputs,
                             force=args.force, resume=args.resume)
            try:
                runs_dir.mkdir(exist_ok=True)
            except OSError as e:
                raise StudyError(f"--runs-dir: cannot create {str(runs_dir)!r} "
                                 f"({e.strerror})") from None
        writer.start()
        rd = None if runs_dir is None else str(runs_dir.resolve())
        todo = [Task(r.index, r.seed, r.values, r.data, str(study.base_path), rd,
                     allow_code=args.allow_code) for r in todo_runs]
        return _sweep(args, study, engine, out, writer, todo)
    finally:
        lock.release()


def _sweep(args: argparse.Namespace, study, engine: str, out: Path, writer, todo) -> int:
    """Run ``todo`` into ``writer`` (the lock is held by the caller)."""
    from marine_pbc.errors import MarinePbcError
    from marine_pbc.io.signals import Terminated, signals_blocked
    from marine_pbc.studies.engines import default_workers, run_dask, run_local
    from marine_pbc.studies.results import FILES_ERROR, study_description
    from marine_pbc.studies.summary import summary_text
    from marine_pbc.studies.worker import PENDING_KEY

    workers = args.workers or default_workers()
    if writer.done:
        print(f"resuming: {len(writer.done)} of {study.size} runs already in {out}",
              file=sys.stderr)
    progress = StudyProgress(study.size, len(writer.done))

    def on_row(row: dict[str, Any]) -> None:
        pending = row.pop(PENDING_KEY, None)
        with signals_blocked():  # the row is recorded before its files appear
            writer.add(row, consolidate=False)
            if pending is not None:
                try:
                    pending.commit()
                except (OSError, MarinePbcError) as e:
                    reason = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
                    row = {**row, FILES_ERROR: " ".join(reason.split())}
                    writer.add(row, consolidate=False)
        writer.maybe_consolidate()
        progress(row)

    try:
        if todo and engine == "local":
            run_local(todo, on_row, workers)
        elif todo:
            run_dask(todo, on_row, workers, args.scheduler)
    except KeyboardInterrupt as e:
        progress.close()
        writer.close()
        what = "terminated" if isinstance(e, Terminated) else "interrupted"
        print(f"{what}: {len(writer.done)} of {study.size} runs kept in {out}; "
              f"resume with: marine-pbc sweep {args.study} --out {out} --resume",
              file=sys.stderr)
        return EXIT_TERMINATED if isinstance(e, Terminated) else EXIT_INTERRUPTED
    except BaseException:
        writer.close()
        raise
    progress.close()
    writer.close()
    rows = sorted(writer.rows.values(), key=lambda r: r["run"])
    print(summary_text(rows, study_description(study)))
    print(f"wrote {out}")
    return EXIT_OK


def cmd_report(args: argparse.Namespace) -> int:
    from marine_pbc.io.safety import file_id
    from marine_pbc.studies.results import journal_path, read_results
    from marine_pbc.studies.summary import summary_text

    out = None
    if args.plot is not None:  # the figure's path and format are checked before reading
        from marine_pbc.studies.plot import check_format

        inputs = {fid: f"the results {what} {p}" for p, what in
                  ((Path(args.results), "file"), (journal_path(Path(args.results)), "journal"))
                  if (fid := file_id(p)) is not None}
        out = _output_file(args.plot, "--plot", inputs, force=args.force)
        check_format(out, args.plot)
    rows, meta, _ = read_results(args.results)
    if "tuning" in meta:  # a marine-pbc tune result: its trials, not a grid
        from marine_pbc.studies.tuning import tuning_summary

        print(tuning_summary(rows, meta))
        if out is not None:
            from marine_pbc.studies.plot import plot_results

            plot_results(rows, meta, out, x=None, metric="objective", force=args.force)
            print(f"wrote {out}")
        return EXIT_OK
    columns = {c for r in rows for c in r}
    if rows and args.metric not in columns:
        raise StudyError(f"--metric: got {args.metric!r}, expected a column of {args.results} "
                         f"such as {DEFAULT_METRIC}")
    varied = [*meta.get("grid_keys", []), *meta.get("random_keys", [])]
    if args.x is not None and args.x not in varied:
        raise StudyError(f"--x: got {args.x!r}, expected a varied key of the study "
                         f"({', '.join(map(str, varied)) or 'none'})")
    print(summary_text(rows, meta, args.metric))
    if out is not None:
        from marine_pbc.studies.plot import plot_results

        plot_results(rows, meta, out, x=args.x, metric=args.metric, force=args.force)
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
                    "run is a row; a dead worker's runs are retried; Ctrl-C (exit 130) or "
                    "SIGTERM (143) keeps the finished rows (continue with --resume). No input "
                    "of any run (study, base scenario, model files) is ever an output; one "
                    "sweep at a time writes a results file (a lock beside it).")
    sw.add_argument("study", metavar="STUDY",
                    help="study YAML file, or the name of a bundled study (see `marine-pbc "
                         "list`)")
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
                    help="also keep each run's recording and CSV as DIR/run-NNNNNN.rrd/.csv "
                         "(none of them may exist unless --force; with --resume those of the "
                         "runs already done are kept); a run whose files cannot be written "
                         "keeps its metrics, the reason in the files_error column")
    add_allow_code_flag(sw, "every run (each worker imports it; on a Dask cluster it must "
                            "be importable there)")
    sw.set_defaults(func=cmd_sweep)

    rp = sub.add_parser(
        "report", help="summarize (and plot) a study's results file",
        description="Print the summary table of a study results file; with --plot also draw "
                    "a figure (needs matplotlib: pip install 'marine-pbc[plot]'): the metric "
                    "against a varied key, one line per combination of the other grid keys, "
                    "for grid studies; histogram and CDF for random studies; for the results "
                    "of marine-pbc tune the trials and best gains, and a figure of the "
                    "optimisation history and the parameter importances.")
    rp.add_argument("results", metavar="RESULTS",
                    help="results Parquet file of marine-pbc sweep or marine-pbc tune")
    rp.add_argument("--plot", metavar="FIG",
                    help="write a figure to this file (format from its extension: .png, .pdf, "
                         ".svg, ...); never the results file, an existing file only with "
                         "--force")
    rp.add_argument("--force", action="store_true",
                    help="replace an existing --plot file")
    rp.add_argument("--x", metavar="KEY", help="varied key on the x axis (default: the first "
                                               "grid key)")
    rp.add_argument("--metric", metavar="NAME", default=DEFAULT_METRIC,
                    help=f"metric column to show and plot (default: {DEFAULT_METRIC})")
    rp.set_defaults(func=cmd_report)
