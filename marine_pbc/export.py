"""Export a run record as CSV (one header row, then one row per step).

Columns (see :func:`csv_columns`), SI units and radians, heading continuous:

``t``, pose (``x,y,psi`` or ``x,y,z,phi,theta,psi``), body velocities
(``u,v,r`` or ``u,v,w,p,q,r``), reference pose (``x_ref``, ...), pose errors
(``e_x``, ..., ``e_psi``), controller output τc (``tau_u``, ...), integrator
state (``zeta_1..zeta_n``), ``Hd``, thruster forces (``thrust_1..thrust_m``)
and the disturbance τd (``taud_u``, ...). A run with an ocean current (only then,
so the columns of still-water runs do not change) adds the NED current
(``cur_N,cur_E`` or ``cur_N,cur_E,cur_D``) and the velocity relative to the water
ν_r = ν − [Rᵀ v_c^n; 0] (``u_r,v_r,r_r`` or ``u_r,...,r_r``). The saturation flags
are not exported.

Numbers are written in the shortest form that reads back as the same double
(``repr``-exact), so ``read_csv(write_csv(record))`` returns the arrays bit for
bit; ``nan``/``inf`` are written as such.
"""

from __future__ import annotations

import os
import uuid
import warnings
from pathlib import Path

import numpy as np

try:  # pyarrow comes with rerun-sdk; its CSV writer is ~3x faster than np.savetxt
    import pyarrow as _pa
    import pyarrow.csv as _pacsv
except ImportError:  # pragma: no cover
    _pa = _pacsv = None

from marine_pbc.errors import RecordingError
from marine_pbc.record import CURRENT_NAMES, POSE_NAMES, VELOCITY_NAMES, RunRecord

DELIMITER = ","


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
        *(f"taud_{v}" for v in vel),
        *((*CURRENT_NAMES[n], *(f"{v}_r" for v in vel)) if current else ()),
    ]


def _table(record: RunRecord) -> np.ndarray:
    """(N, columns) float64 matrix in :func:`csv_columns` order."""
    total = len(np.asarray(record.t))
    if record.length < 0 or record.length > total:
        raise RecordingError(f"record.length = {record.length} outside 0..{total}")
    rec = record.trimmed() if record.length > 0 else record
    n, m = rec.n, rec.m
    t = np.asarray(rec.t, dtype=np.float64)
    if t.ndim != 1:
        raise RecordingError(f"record.t: expected shape (N,), got {t.shape}")
    N = t.shape[0]
    parts: list[np.ndarray] = [t[:, None]]
    for attr, width in (("eta", n), ("nu", n), ("eta_ref", n), ("error", n), ("tau_c", n),
                        ("zeta", n), ("Hd", None), ("thrust", m), ("tau_d", n)):
        a = np.asarray(getattr(rec, attr), dtype=np.float64)
        shape = (N,) if width is None else (N, width)
        if a.shape != shape:
            raise RecordingError(f"record.{attr}: expected shape {shape}, got {a.shape}")
        parts.append(a[:, None] if width is None else a)
    if rec.current is not None:  # the ocean current and the velocity relative to the water
        parts.append(np.asarray(rec.current, dtype=np.float64))
        parts.append(rec.relative_velocity())
    return np.hstack(parts)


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


def write_csv(record: RunRecord, path: str | os.PathLike[str]) -> Path:
    """Write ``record`` as CSV at ``path`` (atomically: temp file + ``os.replace``).

    Rows written: ``record.length`` rows when it is set (> 0), otherwise all
    rows. Raises :class:`RecordingError` on bad shapes or I/O failure; on
    failure neither the output nor a temporary file is left behind.
    """
    path = Path(path)
    columns = csv_columns(record.n, record.m, record.current is not None)
    table = _table(record)
    if not path.parent.is_dir():
        raise RecordingError(f"cannot write CSV {path}: directory {path.parent} does not exist")
    tmp = path.parent / f".{path.name}.{os.getpid()}.{uuid.uuid4().hex}.tmp"
    try:
        with open(tmp, "wb") as f:
            f.write((DELIMITER.join(columns) + "\n").encode("ascii"))
            _write_rows(f, table, columns)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, RecordingError) or not isinstance(exc, Exception):
            raise
        raise RecordingError(f"cannot write CSV {path}: {exc}") from exc
    return path


def read_csv(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read a CSV written by :func:`write_csv` into ``{column: (N,) float64}``."""
    path = Path(path)
    try:
        with open(path, encoding="ascii") as f:
            header = f.readline().rstrip("\r\n")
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
    return {name: data[:, i].copy() for i, name in enumerate(columns)}


__all__ = ["csv_columns", "read_csv", "write_csv"]
