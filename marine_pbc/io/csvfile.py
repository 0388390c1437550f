"""Export a run record as CSV (metadata comment lines, one header row, one row per step).

The file starts with the run's metadata, one ``# key: value`` line per key of
``record.meta`` (sorted; the value as JSON, e.g. ``# simulator: "fast"``,
``# seed: 7``), which CSV tools given a comment character skip
(``pandas.read_csv(path, comment="#")``), then the header row and the data rows.

Columns (see :func:`csv_columns`), SI units and radians, heading continuous:

``t``, pose (``x,y,psi`` or ``x,y,z,phi,theta,psi``), body velocities
(``u,v,r`` or ``u,v,w,p,q,r``), reference pose (``x_ref``, ...), pose errors
(``e_x``, ..., ``e_psi``), controller output τc (``tau_u``, ...), integrator
state (``zeta_1..zeta_n``), ``Hd``, thruster forces (``thrust_1..thrust_m``: the
force each thruster applies, after its curve, limits, dead band and rate limit),
thruster commands (``cmd_1..cmd_m``: curve units, e.g. T200 V; N for ideal thrusters)
and the disturbance τd (``taud_u``, ...). A run with an ocean current (only then,
so the columns of still-water runs do not change) adds the NED current
(``cur_N,cur_E`` or ``cur_N,cur_E,cur_D``) and the velocity relative to the water
ν_r = ν − [Rᵀ v_c^n; 0] (``u_r,v_r,r_r`` or ``u_r,...,r_r``). The saturation flags
are not exported.

Numbers are written in the shortest form that reads back as the same double
(``repr``-exact), so ``read_csv(write_csv(record))`` returns the arrays bit for
bit; ``nan``/``inf`` are written as such. :func:`read_csv_with_meta` returns the
metadata too. Rows are formatted and written :data:`CSV_CHUNK_ROWS` at a time, so
writing needs a bounded amount of memory beyond the record.
"""

from __future__ import annotations

import io
import json
import os
import secrets
import warnings
from pathlib import Path
from typing import IO, Any

import numpy as np

try:  # pyarrow comes with rerun-sdk; its CSV writer is ~3x faster than np.savetxt
    import pyarrow as _pa
    import pyarrow.csv as _pacsv
except ImportError:  # pragma: no cover
    _pa = _pacsv = None

from marine_pbc.errors import RecordingError
from marine_pbc.record import CURRENT_NAMES, POSE_NAMES, VELOCITY_NAMES, RunRecord, json_default

DELIMITER = ","
COMMENT = "# "
"""Prefix of the metadata lines before the header row."""

CSV_CHUNK_BYTES = 4 * 2**20
"""Size of the float64 block formatted at once (~4 MiB: about 19 000 rows of a
planar record); its text is a few times larger, so the writer's memory beyond
the record stays around 20 MB however long the run."""


def csv_columns(n: int, m: int, current: bool = False) -> list[str]:
    """Column names of the CSV of an ``n``-DOF record with ``m`` thrusters (and the current
    and relative-velocity columns when ``current``)."""
    if n not in POSE_NAMES:
        raise RecordingError(f"n must be 3 or 6, got {n}")
    if m < 0:
        raise RecordingError(f"m must be >= 0, got {m}")
    pose, vel = POSE_NAMES[n], VELOCITY_NAMES[n]
    return [
        "t",
        *pose,
        *vel,
        *(f"{p}_ref" for p in pose),
        *(f"e_{p}" for p in pose),
        *(f"tau_{v}" for v in vel),
        *(f"zeta_{i + 1}" for i in range(n)),
        "Hd",
        *(f"thrust_{j + 1}" for j in range(m)),
        *(f"cmd_{j + 1}" for j in range(m)),
        *(f"taud_{v}" for v in vel),
        *((*CURRENT_NAMES[n], *(f"{v}_r" for v in vel)) if current else ()),
    ]


def _blocks(record: RunRecord) -> tuple[int, list[tuple[np.ndarray, int | None]]]:
    """Row count and the ``(array, width)`` blocks in :func:`csv_columns` order
    (shapes checked; no copies)."""
    total = len(np.asarray(record.t))
    if record.length < 0 or record.length > total:
        raise RecordingError(f"record.length = {record.length} outside 0..{total}")
    rec = record.trimmed() if record.length > 0 else record
    n, m = rec.n, rec.m
    t = np.asarray(rec.t)
    if t.ndim != 1:
        raise RecordingError(f"record.t: expected shape (N,), got {t.shape}")
    N = t.shape[0]
    blocks: list[tuple[np.ndarray, int | None]] = [(t, None)]
    for attr, width in (("eta", n), ("nu", n), ("eta_ref", n), ("error", n), ("tau_c", n),
                        ("zeta", n), ("Hd", None), ("thrust", m), ("command", m),
                        ("tau_d", n)):
        a = np.asarray(getattr(rec, attr))
        shape = (N,) if width is None else (N, width)
        if a.shape != shape:
            raise RecordingError(f"record.{attr}: expected shape {shape}, got {a.shape}")
        blocks.append((a, width))
    if rec.current is not None:  # the ocean current and the velocity relative to the water
        cur = np.asarray(rec.current)
        if cur.shape[0] != N:
            raise RecordingError(f"record.current: expected {N} rows, got {cur.shape}")
        blocks.append((cur, cur.shape[1]))
        blocks.append((rec.relative_velocity(), n))
    return N, blocks


def _table(blocks: list[tuple[np.ndarray, int | None]], s: int, e: int) -> np.ndarray:
    """Rows ``s:e`` as an (e - s, columns) float64 matrix."""
    return np.hstack([np.asarray(a[s:e, None] if w is None else a[s:e], dtype=np.float64)
                      for a, w in blocks])



def meta_lines(meta: dict[str, Any]) -> list[str]:
    """The ``# key: value`` lines of ``meta`` (sorted keys, JSON values on one line)."""
    lines = []
    for key in sorted(meta, key=str):
        value = json.dumps(meta[key], sort_keys=True, default=json_default, ensure_ascii=True)
        name = json.dumps(str(key))[1:-1]  # escapes newlines; ASCII
        lines.append(f"{COMMENT}{name}: {value}")
    return lines


def _write_rows(f, table: np.ndarray, columns: list[str]) -> None:
    """Write the data rows (shortest round-trip float text) to binary file ``f``."""
    if _pa is not None and _pacsv is not None:
        arrays = [_pa.array(np.ascontiguousarray(table[:, i])) for i in range(table.shape[1])]
        _pacsv.write_csv(
            _pa.Table.from_arrays(arrays, names=columns),
            f,
            _pacsv.WriteOptions(include_header=False, delimiter=DELIMITER, quoting_style="none"),
        )
    else:  # %.17g always round-trips a double (not always the shortest text)
        np.savetxt(f, table, fmt="%.17g", delimiter=DELIMITER)


def _prepare(record: RunRecord) -> tuple[list[str], int, list, str]:
    """Columns, row count, blocks and metadata head of ``record`` (shapes checked)."""
    columns = csv_columns(record.n, record.m, record.current is not None)
    N, blocks = _blocks(record)
    try:
        head = "".join(line + "\n" for line in meta_lines(record.meta))
    except (TypeError, ValueError) as exc:
        raise RecordingError(f"record.meta cannot be written to the CSV: {exc}") from exc
    return columns, N, blocks, head


def _write_body(f, columns: list[str], N: int, blocks: list, head: str) -> None:
    """Metadata lines, header and rows to binary file ``f``, a chunk at a time."""
    step = max(1, CSV_CHUNK_BYTES // (8 * len(columns)))
    f.write((head + DELIMITER.join(columns) + "\n").encode("ascii"))
    for s in range(0, N, step):
        _write_rows(f, _table(blocks, s, min(s + step, N)), columns)


def write_csv(record: RunRecord, path: str | os.PathLike[str]) -> Path:
    """Write ``record`` as CSV at ``path`` (atomically: temp file + ``os.replace``).

    Rows written: ``record.length`` rows when it is set (> 0), otherwise all
    rows; before the header, ``record.meta`` as ``# key: value`` lines. The
    temporary file is ``.mpbc-<8 hex>.tmp`` in the same directory (short and of
    fixed length). A ``path`` that is a symbolic link to a regular file is
    written through (the temporary beside the link's target, renamed onto it:
    the link stays); a dangling link or a link to anything else is refused.
    Raises :class:`RecordingError` on bad shapes, a refused link or I/O failure;
    on failure neither a temporary file is left behind nor ``path`` changed.
    Returns ``path``. :func:`write_csv_stream` writes to an open stream instead.
    """
    from marine_pbc.errors import OutputError
    from marine_pbc.io.safety import output_target

    path = Path(path)
    columns, N, blocks, head = _prepare(record)
    try:
        target = output_target(path)
    except OutputError as exc:
        raise RecordingError(f"cannot write CSV {path}: {exc}") from None
    if not target.parent.is_dir():
        raise RecordingError(f"cannot write CSV {path}: directory {target.parent} does not exist")
    tmp = target.parent / f".mpbc-{secrets.token_hex(4)}.tmp"
    try:
        with open(tmp, "xb") as f:
            _write_body(f, columns, N, blocks, head)
        os.replace(tmp, target)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, RecordingError) or not isinstance(exc, Exception):
            raise
        raise RecordingError(f"cannot write CSV {path}: {exc}") from exc
    return path


def write_csv_stream(record: RunRecord, stream: IO[str] | IO[bytes]) -> None:
    """Write ``record`` as CSV to an already-open stream (e.g. ``sys.stdout`` for
    ``--csv -``): the same text as :func:`write_csv`, a chunk at a time.

    ``stream`` is a text stream (anything derived from :class:`io.TextIOBase`, or with
    an ``encoding`` attribute) or a binary one; it is flushed, not closed. A shape or
    metadata problem raises :class:`RecordingError` before anything is written; an
    error of the stream itself (:class:`OSError`, e.g. :class:`BrokenPipeError` when
    the reader has gone) propagates unchanged, for the caller to report.
    """
    columns, N, blocks, head = _prepare(record)
    text = isinstance(stream, io.TextIOBase) or (
        not isinstance(stream, (io.RawIOBase, io.BufferedIOBase))
        and getattr(stream, "encoding", None) is not None)
    if not text:
        _write_body(stream, columns, N, blocks, head)
    else:
        class _Chunks(io.RawIOBase):  # bytes from the writers, as ASCII text to the stream
            def writable(self) -> bool:
                return True

            def write(self, b) -> int:  # type: ignore[override]
                data = bytes(b)
                stream.write(data.decode("ascii"))  # type: ignore[arg-type]
                return len(data)

        _write_body(_Chunks(), columns, N, blocks, head)
    stream.flush()


def read_csv_with_meta(
        path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read a CSV written by :func:`write_csv`: ``({column: (N,) float64}, meta)``.

    ``meta`` holds the ``# key: value`` lines before the header, values parsed as
    JSON (a value that is not JSON is kept as its text).
    """
    path = Path(path)
    meta: dict[str, Any] = {}
    try:
        with open(path, encoding="ascii") as f:
            line = f.readline()
            while line.startswith(COMMENT.rstrip()):
                key, _, value = line[len(COMMENT):].rstrip("\r\n").partition(": ")
                try:
                    meta[json.loads(f'"{key}"')] = json.loads(value)
                except ValueError:
                    meta[key] = value
                line = f.readline()
            header = line.rstrip("\r\n")
            with warnings.catch_warnings():  # "input contained no data" for 0 rows
                warnings.simplefilter("ignore", UserWarning)
                data = np.loadtxt(f, delimiter=DELIMITER, dtype=np.float64, ndmin=2)
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise RecordingError(f"cannot read CSV {path}: {exc}") from exc
    columns = header.split(DELIMITER)
    if data.size == 0:
        data = np.empty((0, len(columns)))
    if data.shape[1] != len(columns):
        raise RecordingError(
            f"CSV {path}: {data.shape[1]} values per row but {len(columns)} header columns")
    return {name: data[:, i].copy() for i, name in enumerate(columns)}, meta


def read_csv(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read a CSV written by :func:`write_csv` into ``{column: (N,) float64}``
    (the metadata lines are skipped; :func:`read_csv_with_meta` returns them)."""
    return read_csv_with_meta(path)[0]


__all__ = ["csv_columns", "meta_lines", "read_csv", "read_csv_with_meta", "write_csv",
           "write_csv_stream"]
