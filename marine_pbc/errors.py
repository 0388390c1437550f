"""One exception hierarchy for the whole package.

Every error a user can cause derives from :class:`MarinePbcError`; the CLI turns
it into one line on stderr and a non-zero exit code, never a traceback.
"""

from __future__ import annotations

import reprlib
from typing import Any

MAX_SHOWN_CHARS = 80
"""Longest value text put into an error message (longer values end in ``...``)."""

_REPR = reprlib.Repr()
"""Bounded repr: nested or shared structures (a YAML alias bomb) are shown in O(1)."""
_REPR.maxlevel = 3
_REPR.maxtuple = _REPR.maxlist = _REPR.maxarray = _REPR.maxset = _REPR.maxfrozenset = 6
_REPR.maxdict = 4
_REPR.maxstring = _REPR.maxother = MAX_SHOWN_CHARS
_REPR.maxlong = 40


def short_repr(value: Any, limit: int = MAX_SHOWN_CHARS) -> str:
    """``repr(value)`` cut to at most ``limit`` characters, computed in bounded time
    and memory whatever the size of ``value``."""
    try:
        shown = _REPR.repr(value)
    except Exception:  # noqa: BLE001 - a broken __repr__ must not hide the real error
        shown = f"<{type(value).__name__}>"
    return shown if len(shown) <= limit else shown[: limit - 3] + "..."


class MarinePbcError(Exception):
    """Base class of every error raised on purpose by marine_pbc."""


class ScenarioError(MarinePbcError):
    """A scenario file or value is invalid.

    The message names the YAML key path, the offending value and what was
    expected, e.g. ``simulation.dt: got -0.01, expected a positive number``.
    """

    def __init__(self, key_path: str, value: Any, expected: str) -> None:
        self.key_path = key_path
        self.value = value
        self.expected = expected
        shown = short_repr(value)
        super().__init__(f"{key_path}: got {shown}, expected {expected}")


class StudyError(MarinePbcError):
    """A study file (``marine-pbc sweep``) or one of its resolved runs is invalid,
    or its results file cannot be used (one line naming the key path / run)."""


class ModelError(MarinePbcError):
    """The MJCF model is missing, malformed or lacks hydrodynamic data."""


class GainError(MarinePbcError):
    """Controller gains violate the conditions of the IDA-PBC design.

    ``matrix`` names the offending gain (``"S11"``, ``"S22"``, ``"S33"``,
    ``"K_I"`` or ``"K_d"``) so that callers can map it to a YAML key.
    """

    def __init__(self, matrix: str, message: str) -> None:
        self.matrix = matrix
        super().__init__(f"{matrix}: {message}")


class SingularityError(MarinePbcError):
    """The state is too close to the Euler-angle singularity theta = +-pi/2."""


class AllocationError(MarinePbcError):
    """Thrust allocation cannot be set up (shapes, limits)."""


class ControllerError(MarinePbcError):
    """A user's controller (Python code, or a command given to a step-wise simulation)
    raised, or returned something that is not a finite command of the expected shape; or
    a ``controller.type: python`` entry cannot be loaded or is not allowed to run."""


class SimulationError(MarinePbcError):
    """The simulation failed while running (message carries the sim time)."""


class SimulationDiverged(SimulationError):
    """The state became non-finite or exceeded the divergence bound."""


class OutputError(MarinePbcError):
    """An output path is refused (an input of the run, existing without ``--force``,
    not a file path) or the outputs could not be written; nothing was replaced."""


class RecordingError(MarinePbcError):
    """A recording could not be written or read back."""


class ThrusterError(MarinePbcError):
    """A thruster model cannot be set up (curve table, limits, dead band, rate limit)."""


class DeadBandError(ThrusterError):
    """A dead band that leaves a thruster no force in a direction its range allows."""
