"""The results file of a study: one Parquet row per run, written as runs finish.

Columns, in order: ``run`` (index), ``seed``, one column per varied key path
(vectors as list columns; a column whose values do not share one Arrow type
is stored as JSON text and listed in the metadata), ``status`` (``ok``,
``diverged``, ``error``), ``message``, the metrics of
:func:`marine_pbc.study.worker.run_metrics` (``all/rms_position``,
``<window>/max_heading``, ``final/position_error``, ``effort``,
``saturated_time/total``, ...; null for a run that produced none),
``wall_time_s``, ``cpu_time_s`` (of the worker process during the run: unlike
the wall time, not inflated by other processes competing for the cores; null
for failed runs), ``simulator`` (:attr:`RunResult.path`), ``version``.
Rows are sorted by ``run``. The schema metadata holds the study hash
(``marine_pbc.study_hash``), which ``--resume`` checks, and a description of
the study (``marine_pbc.study``: name, grid and random keys, number of runs).

Survival: each finished row is appended at once to a journal beside the file
(``.NAME.journal``, one JSON line per row, flushed: a killed study loses only
the runs in flight), and the Parquet file is rewritten from all rows (to a
temporary file, then renamed: never half-written) every
:data:`CONSOLIDATE_MIN_S` seconds or more — at least
:data:`CONSOLIDATE_COST_FACTOR` times the last rewrite's duration, so
rewriting stays a small fraction of the parent's time on large studies — and
at the end, when the journal is removed. A study that finished no run writes
no file (and ``--force`` leaves the old one). Reading (resume, report) takes the
Parquet rows and any journal rows, the journal's last, possibly cut, line
ignored.
"""

from __future__ import annotations

import json
import os
import time
import uuid
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import StudyError
from .spec import Study

CONSOLIDATE_MIN_S = 5.0
"""Shortest interval between two rewrites of the Parquet file during a study [s]."""

CONSOLIDATE_COST_FACTOR = 50.0
"""The interval is also at least this times the last rewrite's wall time, so the
rewrites cost at most ~2 % of the parent's time however many rows there are.
Measured (46 columns, this machine): a rewrite takes 0.03 s at 1 000 rows, 0.4 s
at 10 000, 2.6 s at 50 000 (building the Arrow table dominates), so the interval
stays 5 s up to ~2 000 rows and grows to ~20 s at 10 000; appending a row to the
journal takes ~0.1 ms."""

FIXED_FIRST = ("run", "seed")
FIXED_STATUS = ("status", "message")
FIXED_LAST = ("wall_time_s", "cpu_time_s", "simulator", "version")
META_HASH = b"marine_pbc.study_hash"
META_STUDY = b"marine_pbc.study"
META_JSON_COLUMNS = b"marine_pbc.json_columns"


def journal_path(path: Path) -> Path:
    return path.with_name(f".{path.name}.journal")


def study_description(study: Study) -> dict[str, Any]:
    return {"name": study.name, "path": str(study.path), "base": str(study.base_path),
            "seed": study.seed, "grid_keys": list(study.grid), "random_keys":
            list(study.distributions), "random_n": study.random_n, "n_runs": study.size}


def column_order(rows: list[dict[str, Any]], varied: list[str]) -> list[str]:
    seen: dict[str, None] = {}
    for row in rows:
        seen.update(dict.fromkeys(row))
    fixed = {*FIXED_FIRST, *FIXED_STATUS, *FIXED_LAST, *varied}
    metrics = [c for c in seen if c not in fixed]
    return [*FIXED_FIRST, *[k for k in varied if k != "seed"], *FIXED_STATUS, *metrics,
            *FIXED_LAST]


def to_table(rows: list[dict[str, Any]], study_meta: dict[str, Any], study_hash: str) -> pa.Table:
    """The Arrow table of ``rows`` (sorted by run) with the study metadata."""
    rows = sorted(rows, key=lambda r: r["run"])
    varied = [*study_meta["grid_keys"], *study_meta["random_keys"]]
    arrays, names, json_cols = [], [], []
    for col in column_order(rows, varied):
        values = [r.get(col) for r in rows]
        try:
            arr = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, OverflowError):
            arr = pa.array([None if v is None else json.dumps(v) for v in values], pa.string())
            json_cols.append(col)
        arrays.append(arr)
        names.append(col)
    table = pa.Table.from_arrays(arrays, names=names)
    return table.replace_schema_metadata({
        META_HASH: study_hash.encode(), META_STUDY: json.dumps(study_meta).encode(),
        META_JSON_COLUMNS: json.dumps(json_cols).encode()})


def write_table(table: pa.Table, path: Path) -> None:
    """Write atomically: a temporary file in the same directory, then a rename."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _read_journal(path: Path) -> tuple[str | None, dict[str, Any], list[dict[str, Any]]]:
    jp = journal_path(path)
    if not jp.is_file():
        return None, {}, []
    header, meta, rows = None, {}, []
    with open(jp, encoding="utf-8") as f:
        for line in f:
            try:
                obj = json.loads(line)
            except json.JSONDecodeError:
                continue  # the line being written when the study was killed
            if header is None and "marine_pbc_journal" in obj:
                header, meta = obj["study_hash"], obj.get("study", {})
            elif isinstance(obj, dict) and "run" in obj:
                rows.append(obj)
    return header, meta, rows


def read_results(path: str | Path) -> tuple[list[dict[str, Any]], dict[str, Any], str | None]:
    """``(rows, study description, study hash)`` of a results file and its journal."""
    path = Path(path)
    rows: dict[int, dict[str, Any]] = {}
    meta: dict[str, Any] = {}
    digest = None
    if path.is_file():
        try:
            table = pq.read_table(path)
        except (OSError, pa.ArrowException) as e:
            raise StudyError(f"{path}: expected a study results Parquet file ({e})") from None
        md = table.schema.metadata or {}
        if META_HASH not in md:
            raise StudyError(f"{path}: expected a marine-pbc study results file (no study hash "
                             "in its metadata)")
        digest = md[META_HASH].decode()
        meta = json.loads(md[META_STUDY])
        json_cols = set(json.loads(md.get(META_JSON_COLUMNS, b"[]")))
        for r in table.to_pylist():
            for c in json_cols:
                if r.get(c) is not None:
                    r[c] = json.loads(r[c])
            rows[r["run"]] = r
    jhash, jmeta, jrows = _read_journal(path)
    meta = meta or jmeta
    if jhash is not None:
        if digest is not None and jhash != digest:
            raise StudyError(f"{journal_path(path)}: belongs to another study than {path}; "
                             "remove it or use --force")
        digest = jhash
    for r in jrows:
        rows[r["run"]] = r
    if digest is None and not path.is_file():
        raise StudyError(f"{path}: got no such file, expected a study results file")
    return [rows[k] for k in sorted(rows)], meta, digest


class ResultsWriter:
    """Collects the rows of one study into its results file (see the module docstring)."""

    def __init__(self, path: str | Path, study: Study, *, resume: bool, force: bool) -> None:
        self.path = Path(path)
        self.study_hash = study.hash
        self.meta = study_description(study)
        self.rows: dict[int, dict[str, Any]] = {}
        jp = journal_path(self.path)
        exists = self.path.exists() or jp.exists()
        if exists and not (resume or force):
            raise StudyError(f"--out: {self.path} exists; use --resume to run only the missing "
                             "runs or --force to start over")
        if exists and resume:
            rows, _, digest = read_results(self.path)
            if digest != self.study_hash:
                raise StudyError(f"--resume: {self.path} holds the results of another study "
                                 f"(hash {digest}, this study {self.study_hash}: the study or "
                                 "its base scenario changed); use --force to start over")
            self.rows = {r["run"]: r for r in rows}
        elif exists:  # --force: the old file stays until the first rewrite replaces it
            jp.unlink(missing_ok=True)
        self._journal = open(jp, "a", encoding="utf-8")  # noqa: SIM115 - closed in close()
        if self._journal.tell() == 0:
            self._write_line({"marine_pbc_journal": 1, "study_hash": self.study_hash,
                              "study": self.meta})
        self._last = time.monotonic()
        self._interval = CONSOLIDATE_MIN_S
        self.rewrite_seconds: list[float] = []

    @property
    def done(self) -> set[int]:
        return set(self.rows)

    def _write_line(self, obj: dict[str, Any]) -> None:
        self._journal.write(json.dumps(obj, allow_nan=True) + "\n")
        self._journal.flush()

    def add(self, row: dict[str, Any]) -> None:
        self.rows[row["run"]] = row
        self._write_line(row)
        if time.monotonic() - self._last >= self._interval:
            self.consolidate()

    def consolidate(self) -> None:
        t0 = time.perf_counter()
        write_table(to_table(list(self.rows.values()), self.meta, self.study_hash), self.path)
        cost = time.perf_counter() - t0
        self.rewrite_seconds.append(cost)
        self._last = time.monotonic()
        self._interval = max(CONSOLIDATE_MIN_S, CONSOLIDATE_COST_FACTOR * cost)

    def close(self) -> None:
        """Write the final file and remove the journal (no rows at all: no file written,
        an existing one left as it was)."""
        if self.rows:
            self.consolidate()
        self._journal.close()
        journal_path(self.path).unlink(missing_ok=True)

