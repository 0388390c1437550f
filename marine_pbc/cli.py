"""Command-line interface: ``marine-pbc run | validate | list | plot`` (and ``compare``,
``sweep``, ``report`` from :mod:`marine_pbc.compare` and :mod:`marine_pbc.study.cli`).

Exit codes: 0 success; 1 the simulation failed (:class:`SimulationError`,
the message carries the time and state); 2 bad input (any other
:class:`MarinePbcError`: scenario, model, gains, an output that is refused or
cannot be written; bad options); 130 interrupted (SIGINT, Ctrl-C); 143
terminated (SIGTERM). Errors are one line on stderr, ``marine-pbc: error: ...``,
never a traceback; an interrupted or failed run leaves every existing file as it
was and no temporary file (:mod:`marine_pbc.output_safety`). Before stepping, ``run`` may print
one-line notes (``marine-pbc: compiling the fast path once, ~1 s``, ``marine-pbc:
warning: ...`` when the clean numpy path runs or the cache falls back); ``-q`` drops them.

``run`` stores the scenario file's text as written in the recording; the
recording's meta holds the seed and duration actually used and, under
``overrides``, those set by ``--seed`` / ``--duration`` / ``--controller`` (``{}`` when
none). ``run --csv -`` writes the CSV to stdout once the files are in place, and then
prints the summary and ``wrote`` lines on stderr, so that stdout holds the CSV alone.

This module imports only the standard library at import time: the signal
handlers are installed first thing in :func:`main`, before numpy, yaml or MuJoCo
are imported, so that an interrupt during start-up also exits 130 quietly.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO, TextIO

from . import __version__
from .compare import CONTROLLER_TYPES
from .errors import MarinePbcError, ScenarioError, SimulationError, short_repr
from .progress import PROGRESS_DELAY_S, PROGRESS_INTERVAL_S, Progress
from .signals import Terminated, install_signal_handlers, restore_signal_handlers

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "EXIT_OK", "EXIT_SIMULATION",
           "EXIT_TERMINATED", "PROGRESS_DELAY_S", "PROGRESS_INTERVAL_S", "Progress",
           "Terminated", "build_parser", "main"]

PROG = "marine-pbc"

EXIT_OK = 0
EXIT_SIMULATION = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
"""128 + SIGINT."""
EXIT_TERMINATED = 143
"""128 + SIGTERM."""
EXIT_BROKEN_PIPE = 141
"""128 + SIGPIPE: the output's reader went away (``marine-pbc list | head``), as a shell tool."""


class _UsageError(Exception):
    """Bad command-line usage found after parsing (exit 2)."""


class _ArgumentParser(argparse.ArgumentParser):
    """argparse with our one-line error format and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{PROG}: error: {_one_line(message)} "
                                  f"(see {self.prog} --help)\n")


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _error(msg: str, stream: TextIO | None = None) -> None:
    print(f"{PROG}: error: {_one_line(msg)}", file=stream or sys.stderr)


def _notice(msg: str) -> None:
    """A note or ``warning: ...`` line from the run's set-up, on stderr."""
    print(f"{PROG}: {_one_line(msg)}", file=sys.stderr, flush=True)


def _shown_path(path: str) -> str:
    """A path as put in a message: as is, or quoted and shortened when it is long or has
    unprintable characters."""
    return path if path.isprintable() and len(path) <= 200 else short_repr(path)


def _scenario_message(path: str, err: MarinePbcError) -> str:
    """The error with the file name in front (unless it already starts with it)."""
    msg, shown = str(err), _shown_path(path)
    return msg if msg.startswith(shown) else f"{shown}: {msg}"


# ---------------------------------------------------------------------------
# Commands
# ---------------------------------------------------------------------------


def _scenario_path(arg: str) -> str:
    """The scenario argument as a path (bundled names allowed), or ScenarioError with
    the closest bundled name."""
    from .catalog import is_file, resolve_scenario, suggestion

    path = resolve_scenario(arg)
    if not is_file(path):
        hint = suggestion(arg)
        extra = f"; did you mean {hint!r}?" if hint else " (see marine-pbc list)"
        raise ScenarioError(_shown_path(path), arg,
                            f"an existing scenario file or a bundled scenario name{extra}")
    return path


def _rerun_executable() -> str | None:
    import shutil

    found = shutil.which("rerun")
    if found:
        return found
    beside = Path(sys.executable).parent / "rerun"
    return str(beside) if beside.is_file() and os.access(beside, os.X_OK) else None


def _spawn_viewer(path: Path, out: TextIO) -> None:
    exe = _rerun_executable()
    if exe is None:
        print(f"note: the rerun viewer is not on PATH; view the recording with `rerun {path}`",
              file=out)
        return
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        print(f"note: no display to open the viewer on; `rerun --web-viewer --bind 127.0.0.1 "
              f"{path}` serves it to a browser on this machine at http://127.0.0.1:9090 "
              "(see the README)", file=out)
        return
    subprocess.Popen([exe, str(path)], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL, start_new_session=True)
    print(f"opened the rerun viewer on {path}", file=out)


@contextmanager
def _quiet_numerics() -> Iterator[None]:
    """No numpy RuntimeWarning lines on stderr (a divergent run overflows on purpose;
    divergence is detected and reported as one error line)."""
    import warnings

    import numpy as np

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def _with_flag_overrides(args: argparse.Namespace, scenario: Scenario) -> Scenario:
    """The scenario with --seed/--duration applied; an error names the flag."""
    from .scenario import with_overrides

    try:
        scenario = with_overrides(scenario, seed=args.seed)
    except ScenarioError as e:
        raise _UsageError(f"--seed: got {args.seed}, expected {e.expected}") from None
    try:
        return with_overrides(scenario, duration=args.duration)
    except ScenarioError as e:
        raise _UsageError(f"--duration: got {args.duration:g}, expected {e.expected}") from None


CSV_STDOUT = "-"
"""``run --csv -``: the CSV goes to standard output (and what ``run`` would print there,
the summary and ``wrote`` lines, goes to stderr instead)."""


def _load_with_controller(path: str, controller: str | None) -> Scenario:
    """The scenario file, with ``controller.type`` set by ``--controller`` (a baseline the
    scenario does not configure gets its tuned default gains, as in ``compare``)."""
    from .scenario import load_scenario

    if controller is None:
        return load_scenario(path)
    from .compare import variant_data
    from .scenario.loader import read_scenario_data, scenario_from_data

    data, text = read_scenario_data(path)
    try:
        data = variant_data(data, controller)
    except ScenarioError as e:
        raise _UsageError(f"--controller: got {controller!r}, but {_shown_path(path)} has "
                          f"controller.type {e.value!r} and no IDA-PBC gains (controller.gains "
                          "S11 ... K_d); expected pid or backstepping, or no --controller"
                          ) from None
    return scenario_from_data(data, path, text)


def _stdout_binary() -> BinaryIO:
    """Standard output as a binary stream, or :class:`_UsageError` when it is closed."""
    stream = getattr(sys.stdout, "buffer", None)
    try:
        if stream is None or stream.closed:
            raise ValueError
        os.fstat(stream.fileno())
    except (OSError, ValueError, AttributeError):
        raise _UsageError("--csv -: standard output is closed; give a file name") from None
    return stream


def _write_csv_stream(record, stream: BinaryIO) -> None:
    """The CSV of ``record`` (exactly what :func:`marine_pbc.export.write_csv` writes to a
    file) to the binary ``stream``, chunk by chunk. A reader that went away is
    ``BrokenPipeError`` (exit 141); any other write failure an :class:`OutputError`."""
    import errno

    from . import export
    from .errors import OutputError

    try:
        export.write_csv_stream(record, stream)
    except OSError as e:
        if isinstance(e, BrokenPipeError) or e.errno == errno.EPIPE:
            raise BrokenPipeError(errno.EPIPE, "the reader went away") from None
        reason = e.strerror or str(e)
        raise OutputError(f"--csv -: cannot write the CSV to standard output "
                          f"({' '.join(reason.split())})") from None


def cmd_run(args: argparse.Namespace) -> int:
    from .run_outputs import output_paths

    args.scenario = _scenario_path(args.scenario)
    scenario = _load_with_controller(args.scenario, args.controller)
    scenario = _with_flag_overrides(args, scenario)
    to_stdout = args.csv == CSV_STDOUT
    if to_stdout:  # replaces the scenario's output.csv, as any --csv does
        import dataclasses

        stdout = _stdout_binary()
        scenario = dataclasses.replace(scenario,
                                       output=dataclasses.replace(scenario.output, csv=None))
    rrd, csv = output_paths(scenario, scenario_path=Path(args.scenario), out=args.out,
                            no_rrd=args.no_rrd, csv=None if to_stdout else args.csv,
                            force=args.force)
    if args.spawn and rrd is None:
        raise _UsageError("--spawn needs a recording (drop --no-rrd)")
    report = sys.stderr if to_stdout else sys.stdout  # the CSV alone on stdout

    import dataclasses

    from .run_outputs import write_outputs
    from .runner import run_scenario  # only now: bad input never needs the simulator

    progress = Progress(scenario.simulation.duration) if not args.quiet else None
    try:
        with _quiet_numerics():
            result = run_scenario(scenario, progress=progress or (lambda _t: None),
                                  notify=None if args.quiet else _notice,
                                  started=progress.start if progress is not None else None)
    finally:
        if progress is not None:
            progress.close()

    # The stored scenario text is the file as written; the meta records the values
    # actually used (seed, duration) and which of them came from the command line.
    overrides = {}
    if args.seed is not None:
        overrides["seed"] = scenario.seed
    if args.duration is not None:
        overrides["duration"] = scenario.simulation.duration
    if args.controller is not None:
        overrides["controller"] = args.controller
    record = dataclasses.replace(result.record, meta={**result.record.meta,
                                                      "overrides": overrides})
    written = write_outputs(record, scenario_text=scenario.text, geometry=result.geometry,
                            rrd=rrd, csv=csv, force=args.force)
    if to_stdout:  # after the files are in place; a reader that leaves is exit 141
        try:
            _write_csv_stream(record, stdout)
        except MarinePbcError as e:
            done = f"; {' and '.join(map(str, written))} written" if written else ""
            raise type(e)(f"{e}{done}") from None

    if not args.quiet:
        from .metrics import disturbance_windows, fault_lines, format_summary, summarize

        with _quiet_numerics():
            summary = summarize(record, disturbance_windows(scenario))
        print(f"{scenario.name}: {scenario.n} DOF, {scenario.simulation.duration:g} s, "
              f"{scenario.reference.kind} reference, seed {scenario.seed}", file=report)
        print(format_summary(summary, result.wall_time_s, scenario.simulation.duration),
              file=report)
        for line in fault_lines(scenario):
            print(line, file=report)
        print(f"simulator: {result.path}", file=report)
        for p in written:
            print(f"wrote {p}", file=report)
    if args.spawn and rrd is not None:
        _spawn_viewer(rrd, report)
    return EXIT_OK


def _describe(s: Scenario) -> str:
    return (f"{s.name}: {s.n} DOF, {s.simulation.duration:g} s, "
            f"{s.reference.kind} reference")


def _build_checked(s: Scenario) -> None:
    """Compile the scenario's model and build its controller (no stepping)."""
    from .adapter.callbacks import mujoco_warnings_collected
    from .runner import build

    with _quiet_numerics(), mujoco_warnings_collected():  # no MuJoCo lines on stderr
        build(s, fast=False)


def _validate_study(arg: str) -> str:
    """Validate a study file or a bundled study's name: every run resolved and validated,
    the first run's model compiled. Returns the ``ok`` line's description."""
    from .study.spec import describe_study, load_study

    study = load_study(arg)
    runs = study.runs()
    if runs:
        _build_checked(runs[0].scenario)
    return describe_study(study)


def cmd_validate(args: argparse.Namespace) -> int:
    from .scenario import load_scenario
    from .study.spec import is_study_file

    failed = 0
    for arg in args.scenarios:
        path = arg
        try:
            if is_study_file(arg):  # a top-level `base:` key (a path or a bundled name)
                print(f"ok {arg} ({_validate_study(arg)})")
                continue
            path = _scenario_path(arg)
            s = load_scenario(path)
            _build_checked(s)
        except MarinePbcError as e:
            _error(_scenario_message(path, e))
            failed += 1
            continue
        print(f"ok {path} ({_describe(s)})")
    return EXIT_BAD_INPUT if failed else EXIT_OK


def cmd_list(args: argparse.Namespace) -> int:
    from .catalog import (
        STUDIES_DIR,
        bundled_scenarios,
        bundled_studies,
        description_line,
        listing_lines,
        model_comment,
        model_files,
    )
    from .scenario import MODELS_DIR, SCENARIOS_DIR

    scenarios = bundled_scenarios()
    print(f"scenarios ({SCENARIOS_DIR}):")
    for line in listing_lines([(p.stem, description_line(p)) for p in scenarios]) or ["  (none)"]:
        print(line)
    print(f"studies ({STUDIES_DIR}):")
    studies = [(p.stem, description_line(p)) for p in bundled_studies()]
    for line in listing_lines(studies) or ["  (none)"]:
        print(line)
    print(f"models ({MODELS_DIR}):")
    for line in listing_lines([(p.name, model_comment(p)) for p in model_files()]) or ["  (none)"]:
        print(line)
    return EXIT_OK


def cmd_plot(args: argparse.Namespace) -> int:
    import warnings

    from .plotting import plot_file

    with _quiet_numerics(), warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # matplotlib's layout notes: no stderr lines
        out = plot_file(args.input, args.out, force=args.force, metric=args.metric, x=args.x)
    if not args.quiet:
        print(f"wrote {out}")
    return EXIT_OK


# ---------------------------------------------------------------------------
# Parser and entry point
# ---------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    parser = _ArgumentParser(
        prog=PROG,
        description="Simulate underwater vehicles in MuJoCo under the IDA-PBC tracking "
                    "controller with integral action (Donaire, Romero & Perez 2017) or the PID "
                    "and backstepping baselines. Runs are headless; view the written .rrd "
                    "recordings with `rerun FILE.rrd`.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_ArgumentParser)
    sub.required = True

    run = sub.add_parser(
        "run", help="run a scenario and write a recording",
        description="Run SCENARIO headless, write a rerun recording (and optionally a CSV) and "
                    "print a summary of the tracking errors. Outputs are written to temporary "
                    "files and renamed into place together at the end: nothing is written "
                    "if the scenario is invalid, the simulation fails or the run is "
                    "interrupted; an existing file is replaced only with --force, an input "
                    "of the run (scenario, model and its files) never. Exit status: 0 ok, "
                    "1 simulation failed, 2 bad input, 130 interrupted (SIGINT), "
                    "143 terminated (SIGTERM).")
    run.add_argument("scenario", metavar="SCENARIO",
                     help="scenario YAML file, or the name of a bundled scenario "
                          "(see `marine-pbc list`)")
    out = run.add_mutually_exclusive_group()
    out.add_argument("--out", metavar="PATH",
                     help="rerun recording to write (default: the scenario's output.rrd, "
                          "else NAME.rrd in the current directory, NAME the scenario's name "
                          "with / replaced by _)")
    out.add_argument("--no-rrd", action="store_true",
                     help="do not write a rerun recording")
    run.add_argument("--csv", metavar="FILE",
                     help="also write the run as CSV to this one file (default: the "
                          "scenario's output.csv, else none); '-' writes it to standard "
                          "output, and the summary then goes to stderr")
    run.add_argument("--force", action="store_true",
                     help="replace existing output files (never an input of the run)")
    run.add_argument("--seed", type=_nonnegative_int, metavar="N",
                     help="measurement-noise seed, overriding the scenario's seed")
    run.add_argument("--duration", type=_positive_float, metavar="S",
                     help="simulated time in seconds, overriding simulation.duration "
                          "(a whole number of steps of simulation.dt)")
    run.add_argument("--controller", choices=CONTROLLER_TYPES, metavar="TYPE",
                     help="controller.type to run instead of the scenario's: "
                          f"{', '.join(CONTROLLER_TYPES)} (as in `compare`: a baseline the "
                          "scenario does not configure gets its tuned default gains)")
    run.add_argument("--spawn", action="store_true",
                     help="open the rerun viewer on the written recording (if the `rerun` "
                          "executable is available)")
    run.add_argument("--quiet", "-q", action="store_true",
                     help="print nothing on success (no progress, no summary)")
    run.set_defaults(func=cmd_run)

    val = sub.add_parser(
        "validate", help="check scenario and study files without running them",
        description="Load and validate each FILE (compiling the scenario's model) and print "
                    "`ok PATH (...)` or one error line per file. A YAML file with a "
                    "top-level `base:` key is a study: every one of its runs is resolved and "
                    "validated, and the first run's model compiled. Exit status 2 if any "
                    "file is invalid.")
    val.add_argument("scenarios", nargs="+", metavar="FILE",
                     help="scenario or study YAML files, or names of bundled scenarios "
                          "(or studies)")
    val.set_defaults(func=cmd_validate)

    lst = sub.add_parser("list", help="list the bundled scenarios and models",
                         description="List the bundled scenario files (with their "
                                     "description) and MJCF models.")
    lst.set_defaults(func=cmd_list)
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
    from .study.cli import add_study_commands  # sweep, report

    add_study_commands(sub)
    from .compare import add_compare_command

    add_compare_command(sub)
    return parser


def _nonnegative_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") \
            from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return v


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return v


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``marine-pbc``; returns the exit status."""
    previous = install_signal_handlers()
    try:
        try:
            return _main(argv)
        except Exception as e:  # noqa: BLE001 - re-raised unless a signal caused it
            # A signal during a C extension's import surfaces as "ImportError:
            # initialization failed" caused by the KeyboardInterrupt / Terminated.
            cause = _interrupt_cause(e)
            if cause is None:
                raise
            raise cause from None
    except Terminated:  # the progress line, if any, was already ended
        print(f"{PROG}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # `marine-pbc list | head`: the reader left; no traceback
        try:  # later writes (and the interpreter's final flush) go nowhere
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_BROKEN_PIPE
    finally:
        restore_signal_handlers(previous)


def _interrupt_cause(exc: BaseException) -> KeyboardInterrupt | None:
    """The KeyboardInterrupt (or Terminated) ``exc`` was raised from, if any."""
    seen = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, --version, usage errors
        return int(e.code) if isinstance(e.code, int) else (EXIT_OK if e.code is None
                                                             else EXIT_BAD_INPUT)
    try:
        return args.func(args)
    except SimulationError as e:
        _error(str(e))
        return EXIT_SIMULATION
    except ScenarioError as e:
        _error(_scenario_message(getattr(args, "scenario", ""), e)
               if getattr(args, "scenario", None) else str(e))
        return EXIT_BAD_INPUT
    except MarinePbcError as e:  # e.g. a ModelError of the scenario's model: name the file
        _error(_scenario_message(args.scenario, e)
               if isinstance(getattr(args, "scenario", None), str) else str(e))
        return EXIT_BAD_INPUT
    except _UsageError as e:
        _error(str(e))
        return EXIT_BAD_INPUT
    except MemoryError:
        _error("out of memory (shorten simulation.duration or enlarge simulation.dt)")
        return EXIT_SIMULATION
