"""What every ``marine-pbc`` command shares: the exit codes, the one-line error format,
bad-usage errors, bundled scenario names, argument types.

Exit codes: 0 success; 1 the simulation failed (:class:`~marine_pbc.errors.SimulationError`,
the message carries the time and state); 2 bad input (any other
:class:`~marine_pbc.errors.MarinePbcError`: scenario, model, gains, an output that is refused
or cannot be written; bad options); 130 interrupted (SIGINT, Ctrl-C); 141 the output's
reader went away; 143 terminated (SIGTERM). Errors are one line on stderr,
``marine-pbc: error: ...``, never a traceback.

Standard library only at import time (see :mod:`marine_pbc.cli.main`).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

from marine_pbc.errors import MarinePbcError, ScenarioError, short_repr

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


class UsageError(Exception):
    """Bad command-line usage found after parsing (exit 2)."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse with our one-line error format and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{PROG}: error: {one_line(message)} "
                                  f"(see {self.prog} --help)\n")


def one_line(text: str) -> str:
    return " ".join(str(text).split())


def error(msg: str, stream: TextIO | None = None) -> None:
    print(f"{PROG}: error: {one_line(msg)}", file=stream or sys.stderr)


def notice(msg: str) -> None:
    """A note or ``warning: ...`` line from the run's set-up, on stderr."""
    print(f"{PROG}: {one_line(msg)}", file=sys.stderr, flush=True)


def shown_path(path: str) -> str:
    """A path as put in a message: as is, or quoted and shortened when it is long or has
    unprintable characters."""
    return path if path.isprintable() and len(path) <= 200 else short_repr(path)


def scenario_message(path: str, err: MarinePbcError) -> str:
    """The error with the file name in front (unless it already starts with it)."""
    msg, shown = str(err), shown_path(path)
    return msg if msg.startswith(shown) else f"{shown}: {msg}"


def scenario_path(arg: str) -> str:
    """The scenario argument as a path (bundled names allowed), or ScenarioError with
    the closest bundled name."""
    from marine_pbc.io.catalog import is_file, resolve_scenario, suggestion

    path = resolve_scenario(arg)
    if not is_file(path):
        hint = suggestion(arg)
        extra = f"; did you mean {hint!r}?" if hint else " (see marine-pbc list)"
        raise ScenarioError(shown_path(path), arg,
                            f"an existing scenario file or a bundled scenario name{extra}")
    return path


@contextmanager
def quiet_numerics() -> Iterator[None]:
    """No numpy RuntimeWarning lines on stderr (a divergent run overflows on purpose;
    divergence is detected and reported as one error line)."""
    import warnings

    import numpy as np

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def nonnegative_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") \
            from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return v


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return v
