"""``marine-pbc run``: one scenario, headless, its recording, CSV and summary.

``run`` stores the scenario file's text as written in the recording; the recording's meta
holds the seed and duration actually used and, under ``overrides``, those set by
``--seed`` / ``--duration`` / ``--controller`` (``{}`` when none). ``run --csv -`` writes
the CSV to stdout once the files are in place, and then prints the summary and ``wrote``
lines on stderr, so that stdout holds the CSV alone. Before stepping, ``run`` may print
one-line notes (``marine-pbc: compiling the fast path once, ~1 s``, ``marine-pbc:
warning: ...`` when the clean numpy path runs or the cache falls back); ``-q`` drops them.
An interrupted or failed run leaves every existing file as it was and no temporary file
(:mod:`marine_pbc.io.safety`). A scenario with ``controller.type: python`` runs its
``controller.entry`` only with ``--allow-code`` (exit 2 without it).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO, TextIO

from marine_pbc.analysis.compare import CONTROLLER_TYPES
from marine_pbc.cli.common import (
    EXIT_OK,
    UsageError,
    nonnegative_int,
    notice,
    positive_float,
    quiet_numerics,
    scenario_path,
    shown_path,
)
from marine_pbc.cli.progress import Progress
from marine_pbc.errors import MarinePbcError, ScenarioError

if TYPE_CHECKING:
    from marine_pbc.scenario import Scenario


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


def with_flag_overrides(args: argparse.Namespace, scenario: Scenario) -> Scenario:
    """The scenario with --seed/--duration applied; an error names the flag."""
    from marine_pbc.scenario import with_overrides

    try:
        scenario = with_overrides(scenario, seed=args.seed)
    except ScenarioError as e:
        raise UsageError(f"--seed: got {args.seed}, expected {e.expected}") from None
    try:
        return with_overrides(scenario, duration=args.duration)
    except ScenarioError as e:
        raise UsageError(f"--duration: got {args.duration:g}, expected {e.expected}") from None


CSV_STDOUT = "-"
"""``run --csv -``: the CSV goes to standard output (and what ``run`` would print there,
the summary and ``wrote`` lines, goes to stderr instead)."""


def _tuned_names() -> str:
    """``"pid, backstepping or pd"``: the controllers whose gains have tuned defaults."""
    from marine_pbc.control.registry import CONTROLLERS

    names = [e.name for e in CONTROLLERS if e.tuned]
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} or {names[-1]}"


def _load_with_controller(path: str, controller: str | None,
                          tuned: str | None = None) -> Scenario:
    """The scenario file, with ``controller.type`` set by ``--controller`` (a baseline the
    scenario does not configure gets its tuned default gains, as in ``compare``), or the
    ``controller:`` block of a ``marine-pbc tune`` result (``--tuned FILE``)."""
    from marine_pbc.scenario import load_scenario

    if controller is None and tuned is None:
        return load_scenario(path)
    from marine_pbc.analysis.compare import read_tuned, variant_data
    from marine_pbc.scenario.loader import read_scenario_data, scenario_from_data

    data, text = read_scenario_data(path)
    if tuned is not None:
        if controller is not None:
            raise UsageError("--tuned and --controller: give one (the tuned file names its "
                             "controller.type)")
        kind, block = read_tuned(tuned)
        try:
            return scenario_from_data(variant_data(data, kind, block), path, text)
        except ScenarioError as e:
            raise UsageError(f"--tuned: {shown_path(tuned)} on {shown_path(path)}: {e}") \
                from None
    try:
        data = variant_data(data, controller)
    except ScenarioError as e:
        raise UsageError(f"--controller: got {controller!r}, but {shown_path(path)} has "
                          f"controller.type {e.value!r} and {controller} has no tuned default "
                          f"gains; expected {_tuned_names()}, or no --controller") from None
    return scenario_from_data(data, path, text)


def _stdout_binary() -> BinaryIO:
    """Standard output as a binary stream, or :class:`UsageError` when it is closed."""
    stream = getattr(sys.stdout, "buffer", None)
    try:
        if stream is None or stream.closed:
            raise ValueError
        os.fstat(stream.fileno())
    except (OSError, ValueError, AttributeError):
        raise UsageError("--csv -: standard output is closed; give a file name") from None
    return stream


def _write_csv_stream(record, stream: BinaryIO) -> None:
    """The CSV of ``record`` (exactly what :func:`marine_pbc.io.csvfile.write_csv` writes to a
    file) to the binary ``stream``, chunk by chunk. A reader that went away is
    ``BrokenPipeError`` (exit 141); any other write failure an :class:`OutputError`."""
    import errno

    from marine_pbc.errors import OutputError
    from marine_pbc.io import csvfile as export

    try:
        export.write_csv_stream(record, stream)
    except OSError as e:
        if isinstance(e, BrokenPipeError) or e.errno == errno.EPIPE:
            raise BrokenPipeError(errno.EPIPE, "the reader went away") from None
        reason = e.strerror or str(e)
        raise OutputError(f"--csv -: cannot write the CSV to standard output "
                          f"({' '.join(reason.split())})") from None


def cmd_run(args: argparse.Namespace) -> int:
    from marine_pbc.io.outputs import output_paths

    args.scenario = scenario_path(args.scenario)
    scenario = _load_with_controller(args.scenario, args.controller, args.tuned)
    scenario = with_flag_overrides(args, scenario)
    if not args.allow_code:  # refused first; allowed, the entry is imported when the run builds
        from marine_pbc.control.python_entry import check_allowed

        check_allowed(scenario.controller, allow_code=False)
    to_stdout = args.csv == CSV_STDOUT
    if to_stdout:  # replaces the scenario's output.csv, as any --csv does
        import dataclasses

        stdout = _stdout_binary()
        scenario = dataclasses.replace(scenario,
                                       output=dataclasses.replace(scenario.output, csv=None))
    rrd, csv = output_paths(scenario, scenario_path=Path(args.scenario), out=args.out,
                            no_rrd=args.no_rrd, csv=None if to_stdout else args.csv,
                            force=args.force,
                            extra_inputs=({args.tuned: f"the tuned gains file {args.tuned}"}
                                          if args.tuned else None))
    if args.spawn and rrd is None:
        raise UsageError("--spawn needs a recording (drop --no-rrd)")
    report = sys.stderr if to_stdout else sys.stdout  # the CSV alone on stdout

    import dataclasses

    from marine_pbc.io.outputs import write_outputs
    from marine_pbc.runner import run_scenario  # only now: bad input never needs the simulator

    progress = Progress(scenario.simulation.duration) if not args.quiet else None
    try:
        with quiet_numerics():
            result = run_scenario(scenario, progress=progress or (lambda _t: None),
                                  notify=None if args.quiet else notice,
                                  started=progress.start if progress is not None else None,
                                  allow_code=args.allow_code)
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
    if args.tuned is not None:
        overrides["tuned"] = args.tuned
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
        from marine_pbc.analysis.metrics import (
            disturbance_windows,
            fault_lines,
            format_summary,
            summarize,
        )

        with quiet_numerics():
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


def add_allow_code_flag(parser: argparse.ArgumentParser, what: str) -> None:
    """``--allow-code`` (``run``, ``compare``, ``sweep``): a scenario file never runs code
    unless the user says so."""
    parser.add_argument("--allow-code", action="store_true",
                        help="let a scenario with controller.type: python import its "
                             "controller.entry (package.module:factory, looked up on "
                             "sys.path, then in the scenario's directory) and run that "
                             f"Python code in {what}; without it such a scenario is "
                             "refused (exit 2)")


def add_run_command(sub: argparse._SubParsersAction) -> None:
    """Register ``run`` on the subparsers of ``marine-pbc``."""
    run = sub.add_parser(
        "run", help="run a scenario and write a recording",
        description="Run SCENARIO headless, write a rerun recording (and optionally a CSV) and "
                    "print a summary of the tracking errors. Outputs are written to temporary "
                    "files and renamed into place together at the end: nothing is written "
                    "if the scenario is invalid, the simulation fails or the run is "
                    "interrupted; an existing file is replaced only with --force, an input "
                    "of the run (scenario, model and its files, a Python controller's "
                    "module) never. Exit status: 0 ok, "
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
    run.add_argument("--seed", type=nonnegative_int, metavar="N",
                     help="measurement-noise seed, overriding the scenario's seed")
    run.add_argument("--duration", type=positive_float, metavar="S",
                     help="simulated time in seconds, overriding simulation.duration "
                          "(a whole number of steps of simulation.dt)")
    run.add_argument("--controller", choices=CONTROLLER_TYPES, metavar="TYPE",
                     help="controller.type to run instead of the scenario's: "
                          f"{', '.join(CONTROLLER_TYPES)} (as in `compare`: a baseline the "
                          "scenario does not configure gets its tuned default gains)")
    run.add_argument("--tuned", metavar="FILE",
                     help="run with the controller: block of a `marine-pbc tune` result "
                          "(R.best.yaml: its controller.type and gains replace the scenario's)")
    add_allow_code_flag(run, "the run")
    run.add_argument("--spawn", action="store_true",
                     help="open the rerun viewer on the written recording (if the `rerun` "
                          "executable is available)")
    run.add_argument("--quiet", "-q", action="store_true",
                     help="print nothing on success (no progress, no summary)")
    run.set_defaults(func=cmd_run)
