"""The ``marine-pbc`` entry point: the parser of every command and :func:`main`.

Commands: ``run`` (:mod:`marine_pbc.cli.run`), ``validate`` and ``list``
(:mod:`marine_pbc.cli.validate`), ``compare`` (:mod:`marine_pbc.cli.compare`), ``sweep`` and
``report`` (:mod:`marine_pbc.cli.sweep`), ``tune`` (:mod:`marine_pbc.cli.tune`), ``plot``
(:mod:`marine_pbc.cli.plot`); exit codes and the error format in :mod:`marine_pbc.cli.common`.

This module imports only the standard library at import time: the signal handlers are
installed first thing in :func:`main`, before numpy, yaml or MuJoCo are imported, so that
an interrupt during start-up also exits 130 quietly.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from marine_pbc import __version__
from marine_pbc.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_BROKEN_PIPE,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_SIMULATION,
    EXIT_TERMINATED,
    PROG,
    ArgumentParser,
    UsageError,
    error,
    scenario_message,
)
from marine_pbc.cli.progress import PROGRESS_DELAY_S, PROGRESS_INTERVAL_S, Progress
from marine_pbc.errors import MarinePbcError, ScenarioError, SimulationError
from marine_pbc.io.signals import Terminated, install_signal_handlers, restore_signal_handlers

__all__ = ["EXIT_BAD_INPUT", "EXIT_BROKEN_PIPE", "EXIT_INTERRUPTED", "EXIT_OK",
           "EXIT_SIMULATION", "EXIT_TERMINATED", "PROGRESS_DELAY_S", "PROGRESS_INTERVAL_S",
           "Progress", "Terminated", "build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog=PROG,
        description="Simulate underwater vehicles in MuJoCo under the IDA-PBC tracking "
                    "controller with integral action (Donaire, Romero & Perez 2017) or a "
                    "baseline (PID, PD, backstepping). Runs are headless; view the written .rrd "
                    "recordings with `rerun FILE.rrd`.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=ArgumentParser)
    sub.required = True


    from marine_pbc.cli.compare import add_compare_command
    from marine_pbc.cli.plot import add_plot_command
    from marine_pbc.cli.run import add_run_command
    from marine_pbc.cli.sweep import add_study_commands  # sweep, report
    from marine_pbc.cli.tune import add_tune_command
    from marine_pbc.cli.validate import add_validate_commands  # validate, list

    add_run_command(sub)
    add_validate_commands(sub)
    add_plot_command(sub)

    add_study_commands(sub)
    add_tune_command(sub)
    add_compare_command(sub)
    return parser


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
        error(str(e))
        return EXIT_SIMULATION
    except ScenarioError as e:
        error(scenario_message(getattr(args, "scenario", ""), e)
               if getattr(args, "scenario", None) else str(e))
        return EXIT_BAD_INPUT
    except MarinePbcError as e:  # e.g. a ModelError of the scenario's model: name the file
        error(scenario_message(args.scenario, e)
               if isinstance(getattr(args, "scenario", None), str) else str(e))
        return EXIT_BAD_INPUT
    except UsageError as e:
        error(str(e))
        return EXIT_BAD_INPUT
    except MemoryError:
        error("out of memory (shorten simulation.duration or enlarge simulation.dt)")
        return EXIT_SIMULATION
