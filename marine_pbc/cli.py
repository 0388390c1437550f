"""Command-line interface: ``marine-pbc run | validate | list``.

Exit codes: 0 success; 1 the simulation failed (:class:`SimulationError`,
the message carries the time and state); 2 bad input (any other
:class:`MarinePbcError`: scenario, model, gains, an output that is refused or
cannot be written; bad options); 130 interrupted (SIGINT, Ctrl-C); 143
terminated (SIGTERM). Errors are one line on stderr, ``marine-pbc: error: ...``,
never a traceback; an interrupted or failed run leaves every existing file as it
was and no temporary file (:mod:`marine_pbc.output_safety`).

``run`` stores the scenario file's text as written in the recording; the
recording's meta holds the seed and duration actually used and, under
``overrides``, those set by ``--seed`` / ``--duration`` (``{}`` when none).

This module imports only the standard library at import time: the signal
handlers are installed first thing in :func:`main`, before numpy, yaml or MuJoCo
are imported, so that an interrupt during start-up also exits 130 quietly.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from . import __version__
from .errors import MarinePbcError, OutputError, ScenarioError, SimulationError, short_repr

if TYPE_CHECKING:
    from .scenario import Scenario

PROG = "marine-pbc"

EXIT_OK = 0
EXIT_SIMULATION = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
"""128 + SIGINT."""
EXIT_TERMINATED = 143
"""128 + SIGTERM."""

PROGRESS_DELAY_S = 2.0
"""Wall time before the first progress line (short runs print none)."""

PROGRESS_INTERVAL_S = 1.0
"""Wall time between progress lines."""

CSV_TEMP_NAME = "out.csv"
"""Name of the CSV inside its temporary directory (short, whatever the output's length)."""


class _UsageError(Exception):
    """Bad command-line usage found after parsing (exit 2)."""


class Terminated(KeyboardInterrupt):
    """Raised by the SIGTERM handler: unwinds (and cleans up) like Ctrl-C, exit 143."""


class _ArgumentParser(argparse.ArgumentParser):
    """argparse with our one-line error format and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{PROG}: error: {_one_line(message)} "
                                  f"(see {self.prog} --help)\n")


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _error(msg: str, stream: TextIO | None = None) -> None:
    print(f"{PROG}: error: {_one_line(msg)}", file=stream or sys.stderr)


def _scenario_message(path: str, err: MarinePbcError) -> str:
    """The error with the file name in front (unless it already starts with it)."""
    msg = str(err)
    return msg if msg.startswith(path) else f"{path}: {msg}"


# ---------------------------------------------------------------------------
# Progress
# ---------------------------------------------------------------------------


class Progress:
    """``progress(sim_time)`` callback: a line on ``stream`` every
    :data:`PROGRESS_INTERVAL_S` of wall time once the run has taken more than
    :data:`PROGRESS_DELAY_S`; overwritten in place (``\\r``) on a terminal."""

    def __init__(self, duration: float, stream: TextIO | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.duration = duration
        self.stream = stream or sys.stderr
        self.clock = clock
        self.t0 = clock()
        self.next_at = self.t0 + PROGRESS_DELAY_S
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.printed = False

    def __call__(self, sim_time: float) -> None:
        now = self.clock()
        if now < self.next_at:
            return
        self.next_at = now + PROGRESS_INTERVAL_S
        elapsed = now - self.t0
        frac = min(max(sim_time / self.duration, 0.0), 1.0) if self.duration > 0 else 1.0
        left = elapsed * (1 - frac) / frac if frac > 0 else math.nan
        line = (f"t = {sim_time:.1f} / {self.duration:g} s ({100 * frac:.0f}%), "
                f"{elapsed:.0f} s elapsed, ~{left:.0f} s left")
        if self.tty:
            self.stream.write("\r" + line + "\033[K")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
        self.printed = True

    def close(self) -> None:
        """End the in-place line (if any)."""
        if self.printed and self.tty:
            self.stream.write("\n")
            self.stream.flush()


# ---------------------------------------------------------------------------
# Commands
# ---------------------------------------------------------------------------


def _scenario_path(arg: str) -> str:
    """The scenario argument as a path (bundled names allowed), or ScenarioError with
    the closest bundled name."""
    from .catalog import resolve_scenario, suggestion

    path = resolve_scenario(arg)
    if not Path(path).is_file():
        hint = suggestion(arg)
        extra = f"; did you mean {hint!r}?" if hint else " (see marine-pbc list)"
        raise ScenarioError(path if len(path) <= 200 else short_repr(path), arg,
                            f"an existing scenario file or a bundled scenario name{extra}")
    return path


def _default_output_name(name: str, suffix: str) -> str:
    """``NAME.rrd`` from the scenario's ``name``, kept in the working directory: path
    separators become ``_`` and leading dots are dropped (``../x`` → ``_x.rrd``)."""
    stem = name.replace("/", "_").replace("\\", "_").replace(os.sep, "_").lstrip(".")
    return f"{stem or 'scenario'}{suffix}"


def _outputs(args: argparse.Namespace, scenario: Scenario) -> tuple[Path | None, Path | None]:
    """The checked recording and CSV paths (None: not written)."""
    from .output_safety import check_output_path, run_inputs, same_file

    inputs = run_inputs(scenario.source_path or Path(args.scenario), scenario.model.path)
    rrd = csv = None
    if not args.no_rrd:
        if args.out is not None:
            value, option = args.out, "--out"
        elif scenario.output.rrd is not None:
            value, option = scenario.output.rrd, "output.rrd"
        else:
            value = _default_output_name(scenario.name, ".rrd")
            option = "--out (default from the scenario's name)"
        rrd = check_output_path(value, option, inputs=inputs, force=args.force)
    if args.csv is not None or scenario.output.csv is not None:
        option = "--csv" if args.csv is not None else "output.csv"
        value = args.csv if args.csv is not None else scenario.output.csv
        csv = check_output_path(value, option, inputs=inputs, force=args.force)
    if rrd is not None and csv is not None and same_file(rrd, csv):
        raise _UsageError("--out and --csv name the same file")
    return rrd, csv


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
        print(f"note: no display to open the viewer on; `rerun --web-viewer {path}` serves "
              "it to a browser at http://127.0.0.1:9090 (see the README)", file=out)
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


def _write_outputs(record: Any, result: Any, scenario: Scenario, rrd: Path | None,
                   csv: Path | None, force: bool) -> list[Path]:
    """Write the outputs to temporaries, then commit them together (or none)."""
    from .errors import RecordingError
    from .output_safety import PendingOutputs

    pending = PendingOutputs()
    written = [p for p in (rrd, csv) if p is not None]
    current = None
    try:
        if rrd is not None:
            from .recording import write_recording

            current, tmp = rrd, pending.temp_path(rrd)
            write_recording(record, tmp, scenario_text=scenario.text, vehicle=result.geometry)
        if csv is not None:
            from .export import write_csv

            current, tmp = csv, pending.temp_path(csv, CSV_TEMP_NAME)
            write_csv(record, tmp)
        for p in written:  # an output that appeared while the run was going
            if not force and os.path.lexists(p):
                raise OutputError(f"{short_repr(str(p))} was created while the run was going; "
                                  "pass --force to replace it")
        current = None
        pending.commit()
    except (OSError, RecordingError) as e:
        what = f"{current}" if current is not None else " and ".join(map(str, written))
        reason = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
        raise OutputError(f"cannot write {what} ({_one_line(reason)}); "
                          "existing files are unchanged") from None
    finally:
        pending.discard()
    return written


def cmd_run(args: argparse.Namespace) -> int:
    from .scenario import load_scenario

    args.scenario = _scenario_path(args.scenario)
    scenario = load_scenario(args.scenario)
    scenario = _with_flag_overrides(args, scenario)
    rrd, csv = _outputs(args, scenario)
    if args.spawn and rrd is None:
        raise _UsageError("--spawn needs a recording (drop --no-rrd)")

    import dataclasses

    from .runner import run_scenario  # only now: bad input never needs the simulator

    progress = Progress(scenario.simulation.duration) if not args.quiet else None
    try:
        with _quiet_numerics():
            result = run_scenario(scenario, progress=progress or (lambda _t: None))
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
    record = dataclasses.replace(result.record, meta={**result.record.meta,
                                                      "overrides": overrides})
    written = _write_outputs(record, result, scenario, rrd, csv, args.force)

    if not args.quiet:
        from .metrics import disturbance_windows, format_summary, summarize

        with _quiet_numerics():
            summary = summarize(record, disturbance_windows(scenario))
        print(f"{scenario.name}: {scenario.n} DOF, {scenario.simulation.duration:g} s, "
              f"{scenario.reference.kind} reference, seed {scenario.seed}")
        print(format_summary(summary, result.wall_time_s, scenario.simulation.duration))
        print(f"simulator: {result.path}")
        for p in written:
            print(f"wrote {p}")
    if args.spawn and rrd is not None:
        _spawn_viewer(rrd, sys.stdout)
    return EXIT_OK


def _describe(s: Scenario) -> str:
    return (f"{s.name}: {s.n} DOF, {s.simulation.duration:g} s, "
            f"{s.reference.kind} reference")


def cmd_validate(args: argparse.Namespace) -> int:
    from .scenario import load_scenario

    failed = 0
    for path in args.scenarios:
        try:
            path = _scenario_path(path)
            s = load_scenario(path)
            from .runner import build  # compiles the model, builds the controller: no stepping

            with _quiet_numerics():
                build(s, fast=False)
        except MarinePbcError as e:
            _error(_scenario_message(path, e))
            failed += 1
            continue
        print(f"ok {path} ({_describe(s)})")
    return EXIT_BAD_INPUT if failed else EXIT_OK


def cmd_list(args: argparse.Namespace) -> int:
    from .catalog import (bundled_scenarios, description_line, listing_lines, model_comment,
                          model_files)
    from .scenario import MODELS_DIR, SCENARIOS_DIR

    scenarios = bundled_scenarios()
    print(f"scenarios ({SCENARIOS_DIR}):")
    for line in listing_lines([(p.stem, description_line(p)) for p in scenarios]) or ["  (none)"]:
        print(line)
    print(f"models ({MODELS_DIR}):")
    for line in listing_lines([(p.name, model_comment(p)) for p in model_files()]) or ["  (none)"]:
        print(line)
    return EXIT_OK


# ---------------------------------------------------------------------------
# Parser and entry point
# ---------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    parser = _ArgumentParser(
        prog=PROG,
        description="Simulate an open-frame UUV in MuJoCo under the IDA-PBC tracking controller "
                    "with integral action (Donaire, Romero & Perez 2017). Runs are headless; "
                    "view the written .rrd recordings with `rerun FILE.rrd`.",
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
    run.add_argument("--csv", metavar="PATH",
                     help="also write the run as CSV (default: the scenario's output.csv, "
                          "else none)")
    run.add_argument("--force", action="store_true",
                     help="replace existing output files (never an input of the run)")
    run.add_argument("--seed", type=_nonnegative_int, metavar="N",
                     help="measurement-noise seed, overriding the scenario's seed")
    run.add_argument("--duration", type=_positive_float, metavar="S",
                     help="simulated time in seconds, overriding simulation.duration "
                          "(a whole number of steps of simulation.dt)")
    run.add_argument("--spawn", action="store_true",
                     help="open the rerun viewer on the written recording (if the `rerun` "
                          "executable is available)")
    run.add_argument("--quiet", "-q", action="store_true",
                     help="print nothing on success (no progress, no summary)")
    run.set_defaults(func=cmd_run)

    val = sub.add_parser(
        "validate", help="check scenario files without running them",
        description="Load and validate each SCENARIO; print `ok PATH (...)` or one error line "
                    "per file. Exit status 2 if any file is invalid.")
    val.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="scenario YAML files")
    val.set_defaults(func=cmd_validate)

    lst = sub.add_parser("list", help="list the bundled scenarios and models",
                         description="List the bundled scenario files (with their "
                                     "description) and MJCF models.")
    lst.set_defaults(func=cmd_list)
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


def _on_sigterm(signum: int, frame: Any) -> None:
    raise Terminated


def _install_signal_handlers() -> dict[int, Any] | None:
    """SIGINT raises KeyboardInterrupt, SIGTERM raises :class:`Terminated` (both unwind
    and clean up); a signal the parent set to be ignored stays ignored. Returns the
    previous handlers (None when not on the main thread, where Python cannot set them)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    previous = {}
    for signum, handler in ((signal.SIGINT, signal.default_int_handler),
                            (signal.SIGTERM, _on_sigterm)):
        old = signal.getsignal(signum)
        previous[signum] = old
        if old is not signal.SIG_IGN:
            signal.signal(signum, handler)
    return previous


def _restore_signal_handlers(previous: dict[int, Any] | None) -> None:
    for signum, handler in (previous or {}).items():
        signal.signal(signum, handler if handler is not None else signal.SIG_DFL)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``marine-pbc``; returns the exit status."""
    previous = _install_signal_handlers()
    try:
        return _main(argv)
    except Terminated:  # the progress line, if any, was already ended
        print(f"{PROG}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        _restore_signal_handlers(previous)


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
    except MarinePbcError as e:
        _error(str(e))
        return EXIT_BAD_INPUT
    except _UsageError as e:
        _error(str(e))
        return EXIT_BAD_INPUT
    except MemoryError:
        _error("out of memory (shorten simulation.duration or enlarge simulation.dt)")
        return EXIT_SIMULATION
