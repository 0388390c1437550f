"""Command-line interface: ``marine-pbc run | validate | list``.

Exit codes: 0 success; 1 the simulation failed (:class:`SimulationError`,
the message carries the time and state); 2 bad input (any other
:class:`MarinePbcError`: scenario, model, gains, an output that cannot be
written; bad options); 130 interrupted. Errors are one line on stderr,
``marine-pbc: error: ...``, never a traceback.

``run`` stores the scenario file's text as written in the recording; the
recording's meta holds the seed and duration actually used and, under
``overrides``, those set by ``--seed`` / ``--duration`` (``{}`` when none).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TextIO

import yaml

from . import __version__
from .errors import MarinePbcError, ScenarioError, SimulationError
from .scenario import MODELS_DIR, SCENARIOS_DIR, Scenario, load_scenario, with_overrides

PROG = "marine-pbc"

EXIT_OK = 0
EXIT_SIMULATION = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

PROGRESS_DELAY_S = 2.0
"""Wall time before the first progress line (short runs print none)."""

PROGRESS_INTERVAL_S = 1.0
"""Wall time between progress lines."""


class _UsageError(Exception):
    """Bad command-line usage found after parsing (exit 2)."""


class _WriteError(Exception):
    """An output file could not be written (exit 2, like a bad --out path)."""


class _ArgumentParser(argparse.ArgumentParser):
    """argparse with our one-line error format and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{PROG}: error: {message} (see {self.prog} --help)\n")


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


def _output_path(value: str | None, option: str, protected: tuple[Path, ...] = ()) -> Path | None:
    """A checked output file path, or None.  ``protected``: inputs it must not replace."""
    if value is None:
        return None
    p = Path(value)
    if not p.name or value.endswith(("/", os.sep)):
        raise _UsageError(f"{option}: {value!r} is not a file path")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise _UsageError(f"{option}: directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise _UsageError(f"{option}: directory {str(parent)!r} is not writable")
    if p.is_dir():
        raise _UsageError(f"{option}: {value!r} is a directory")
    if p.exists() and not p.is_file():
        raise _UsageError(f"{option}: {value!r} exists and is not a regular file")
    if any(p.resolve() == q.resolve() for q in protected):
        raise _UsageError(f"{option}: {value!r} is an input of the run (scenario or model "
                          "file); choose another output path")
    return p


def resolve_scenario(arg: str) -> str:
    """A scenario argument as a path: a bundled scenario may be named without its
    directory and ``.yaml`` (``marine-pbc run paper_circle``)."""
    if not Path(arg).exists() and os.sep not in arg and "/" not in arg:
        bundled = SCENARIOS_DIR / (arg if arg.endswith((".yaml", ".yml")) else f"{arg}.yaml")
        if bundled.is_file():
            return str(bundled)
    return arg


def _rerun_executable() -> str | None:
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
        print(f"note: no display to open the viewer on; view the recording with `rerun {path}`",
              file=out)
        return
    subprocess.Popen([exe, str(path)], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL, start_new_session=True)
    print(f"opened the rerun viewer on {path}", file=out)


def cmd_run(args: argparse.Namespace) -> int:
    args.scenario = resolve_scenario(args.scenario)
    scenario = load_scenario(args.scenario)
    scenario = with_overrides(scenario, seed=args.seed, duration=args.duration)

    inputs = (Path(args.scenario), scenario.model.path)
    if args.no_rrd:
        rrd = None
    else:
        rrd = _output_path(args.out or scenario.output.rrd or f"{scenario.name}.rrd",
                           "--out" if args.out else "output.rrd" if scenario.output.rrd
                           else "--out", inputs)
    csv = _output_path(args.csv or scenario.output.csv,
                       "--csv" if args.csv or not scenario.output.csv else "output.csv", inputs)
    if rrd is not None and csv is not None and rrd.resolve() == csv.resolve():
        raise _UsageError("--out and --csv name the same file")
    if args.spawn and rrd is None:
        raise _UsageError("--spawn needs a recording (drop --no-rrd)")

    from .runner import run_scenario  # only now: bad input never needs the simulator

    progress = Progress(scenario.simulation.duration) if not args.quiet else None
    try:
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

    written = []
    if rrd is not None:
        from .recording import write_recording

        try:
            write_recording(record, rrd, scenario_text=scenario.text,
                            vehicle=result.geometry)
        except OSError as e:
            raise _WriteError(f"cannot write {rrd}: {e}") from None
        written.append(rrd)
    if csv is not None:
        from .errors import RecordingError
        from .export import write_csv

        try:
            write_csv(record, csv)
        except (OSError, RecordingError) as e:
            for p in written:  # all or nothing: no recording without its CSV
                p.unlink(missing_ok=True)
            raise _WriteError(f"cannot write {csv}: {e}") from None
        written.append(csv)

    if not args.quiet:
        from .metrics import disturbance_windows, format_summary, summarize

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
    failed = 0
    for path in args.scenarios:
        path = resolve_scenario(path)
        try:
            s = load_scenario(path)
            from .runner import build  # compiles the model, builds the controller: no stepping

            build(s, fast=False)
        except MarinePbcError as e:
            _error(_scenario_message(path, e))
            failed += 1
            continue
        print(f"ok {path} ({_describe(s)})")
    return EXIT_BAD_INPUT if failed else EXIT_OK


def _description_line(path: Path) -> str:
    """The ``description`` of a scenario file without validating it."""
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return "(unreadable)"
    if isinstance(data, dict) and isinstance(data.get("description"), str):
        text = data["description"].strip().splitlines()
        return text[0] if text else ""
    return ""


def cmd_list(args: argparse.Namespace) -> int:
    scenarios = sorted(SCENARIOS_DIR.glob("*.yaml")) if SCENARIOS_DIR.is_dir() else []
    print(f"scenarios ({SCENARIOS_DIR}):")
    if not scenarios:
        print("  (none)")
    width = max((len(p.stem) for p in scenarios), default=0)
    for p in scenarios:
        print(f"  {p.stem:<{width}}  {_description_line(p)}")
    models = _model_files()
    print(f"models ({MODELS_DIR}):")
    if not models:
        print("  (none)")
    width = max((len(p.name) for p in models), default=0)
    for p in models:
        print(f"  {p.name:<{width}}  {_model_comment(p)}")
    return EXIT_OK


_INCLUDE_RE = re.compile(r"""<include\s+file\s*=\s*["']([^"']+)["']""")


def _model_files() -> list[Path]:
    """Bundled MJCF models, without the fragments that other models include."""
    files = sorted(MODELS_DIR.glob("*.xml")) if MODELS_DIR.is_dir() else []
    included: set[str] = set()
    for p in files:
        try:
            included.update(Path(m).name for m in _INCLUDE_RE.findall(p.read_text("utf-8")))
        except (OSError, UnicodeDecodeError):
            pass
    return [p for p in files if p.name not in included]


def _model_comment(path: Path) -> str:
    """First line of the model's leading XML comment, if any."""
    try:
        text = path.read_text(encoding="utf-8").lstrip()
    except (OSError, UnicodeDecodeError):
        return "(unreadable)"
    if not text.startswith("<!--"):
        return ""
    body = text[4:text.find("-->")] if "-->" in text else text[4:]
    lines = [ln.strip() for ln in body.splitlines() if ln.strip()]
    return lines[0] if lines else ""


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
                    "print a summary of the tracking errors. Outputs are written atomically; "
                    "nothing is written if the scenario is invalid or the simulation fails.")
    run.add_argument("scenario", metavar="SCENARIO", help="scenario YAML file")
    out = run.add_mutually_exclusive_group()
    out.add_argument("--out", metavar="PATH",
                     help="rerun recording to write (default: the scenario's output.rrd, "
                          "else SCENARIO-NAME.rrd in the current directory)")
    out.add_argument("--no-rrd", action="store_true",
                     help="do not write a rerun recording")
    run.add_argument("--csv", metavar="PATH",
                     help="also write the run as CSV (default: the scenario's output.csv, "
                          "else none)")
    run.add_argument("--seed", type=_nonnegative_int, metavar="N",
                     help="measurement-noise seed, overriding the scenario's seed")
    run.add_argument("--duration", type=_positive_float, metavar="S",
                     help="simulated time in seconds, overriding simulation.duration")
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
    from .study.cli import add_study_commands  # sweep, report

    add_study_commands(sub)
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
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, --version, usage errors
        return int(e.code) if isinstance(e.code, int) else (EXIT_OK if e.code is None
                                                             else EXIT_BAD_INPUT)
    try:
        return args.func(args)
    except KeyboardInterrupt:  # the progress line, if any, was already ended
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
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
    except _WriteError as e:
        _error(str(e))
        return EXIT_BAD_INPUT
    except MemoryError:
        _error("out of memory (shorten simulation.duration or enlarge simulation.dt)")
        return EXIT_SIMULATION
