"""The files ``marine-pbc run`` writes: their paths, checked before the run, and the
all-or-nothing write after it (:mod:`marine_pbc.io.safety` does the checking and
the committing)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from marine_pbc.errors import OutputError, RecordingError, short_repr
from marine_pbc.io.safety import (
    PendingOutputs,
    check_output_path,
    file_id,
    same_file,
    scenario_inputs,
)

if TYPE_CHECKING:
    from marine_pbc.scenario import Scenario

CSV_TEMP_NAME = "out.csv"
"""Name of the CSV inside its temporary directory (short, whatever the output's length)."""

WRITER_TEMP_OVERHEAD = 64
"""Bytes a writer may add to a file name for its own temporary (``.NAME.<pid>.<32 hex>.tmp``
is 46 more); a recording whose name leaves less room than this under NAME_MAX is
written under a shortened name inside its temporary directory."""


def recording_temp_name(rrd: Path, name_max: int = 255) -> str:
    """The recording's name inside its temporary directory: its own (the writer stores
    the stem as the recording name), shortened at a character boundary when a writer's
    temporary name beside it would exceed ``name_max``."""
    room = name_max - WRITER_TEMP_OVERHEAD
    if len(os.fsencode(rrd.name)) <= room:
        return rrd.name
    suffix = rrd.suffix if len(rrd.suffix) < 16 else ""
    stem = os.fsencode(rrd.name[: len(rrd.name) - len(suffix)])[: room - len(suffix)]
    return stem.decode("utf-8", errors="ignore") + suffix


def default_output_name(name: str, suffix: str) -> str:
    """``NAME.rrd`` from the scenario's ``name``, kept in the working directory: path
    separators become ``_`` and leading dots are dropped (``../x`` → ``_x.rrd``)."""
    stem = name.replace("/", "_").replace("\\", "_").replace(os.sep, "_").lstrip(".")
    return f"{stem or 'scenario'}{suffix}"


def output_paths(scenario: Scenario, *, scenario_path: Path, out: str | None, no_rrd: bool,
                 csv: str | None, force: bool,
                 extra_inputs: dict | None = None) -> tuple[Path | None, Path | None]:
    """The checked recording and CSV paths (None: not written), or :class:`OutputError`
    naming the flag or key they came from.

    The recording: ``out`` (``--out``), else ``output.rrd``, else
    :func:`default_output_name`; none with ``no_rrd``. The CSV: ``csv`` (``--csv``), else
    ``output.csv``, else none.  ``extra_inputs``: more files the run reads (path ->
    description, e.g. ``--tuned``), never outputs either.
    """
    inputs = scenario_inputs(scenario, scenario_path)
    for path, what in (extra_inputs or {}).items():
        if (fid := file_id(path)) is not None:
            inputs.setdefault(fid, what)
    rrd_path = csv_path = None
    if not no_rrd:
        if out is not None:
            value, option = out, "--out"
        elif scenario.output.rrd is not None:
            value, option = scenario.output.rrd, "output.rrd"
        else:
            value = default_output_name(scenario.name, ".rrd")
            option = "--out (default from the scenario's name)"
        rrd_path = check_output_path(value, option, inputs=inputs, force=force)
    if csv is not None or scenario.output.csv is not None:
        option = "--csv" if csv is not None else "output.csv"
        value = csv if csv is not None else scenario.output.csv
        csv_path = check_output_path(value, option, inputs=inputs, force=force)
    if rrd_path is not None and csv_path is not None and same_file(rrd_path, csv_path):
        raise OutputError("--out and --csv name the same file")
    return rrd_path, csv_path


def write_outputs(record: Any, *, scenario_text: str, geometry: Any, rrd: Path | None,
                  csv: Path | None, force: bool) -> list[Path]:
    """Write the outputs to temporaries, then commit them together (or none); returns the
    paths written. :class:`OutputError` (nothing replaced, no temporary left) on failure."""
    pending = PendingOutputs()
    written = [p for p in (rrd, csv) if p is not None]
    current = None
    try:
        if rrd is not None:
            from marine_pbc.io.recording import write_recording

            current, tmp = rrd, pending.temp_path(rrd, recording_temp_name(rrd))
            write_recording(record, tmp, scenario_text=scenario_text, vehicle=geometry)
        if csv is not None:
            from marine_pbc.io.csvfile import write_csv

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
        raise OutputError(f"cannot write {what} ({' '.join(reason.split())}); "
                          "existing files are unchanged") from None
    finally:
        pending.discard()
    return written


