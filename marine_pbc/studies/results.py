"""The results file of a study: one Parquet row per run, written as runs finish.

Columns, in order: ``run`` (index), ``seed``, one column per varied key path
(vectors as list columns; a column whose values do not share one Arrow type
is stored as JSON text and listed in the metadata), ``status`` (``ok``,
``diverged``, ``error``), ``message``, ``files_error`` (only when some run's
``--runs-dir`` files could not be written: why), the metrics of
:func:`marine_pbc.studies.worker.run_metrics` (``all/rms_position``,
``<window>/max_heading``, ``final/position_error``, ``effort``,
``saturated_time/any``, ...; null for a run that produced none),
``wall_time_s``, ``cpu_time_s`` (of the worker process during the run: unlike
the wall time, not inflated by other processes competing for the cores; null
for failed runs), ``simulator`` (:attr:`RunResult.path`), ``version``.
Rows are sorted by ``run``. The schema metadata holds the study hash
(``marine_pbc.study_hash``), which ``--resume`` checks, and a description of
the study (``marine_pbc.studies``: name, grid and random keys, number of runs).

Survival: each finished row is appended at once to a journal beside the file
(``.NAME.journal``, one JSON line per row, flushed: a killed study loses only
the runs in flight), and the Parquet file is rewritten from all rows (to a
temporary file, then renamed: never half-written) every
:data:`CONSOLIDATE_MIN_S` seconds or more — at least
:data:`CONSOLIDATE_COST_FACTOR` times the last rewrite's duration, so
rewriting stays a small fraction of the parent's time on large studies — and
at the end, when the journal is removed. A study that finished no run writes
no file (and ``--force`` leaves the old one). Reading (resume, report) takes the
Parquet rows and any journal rows, cut lines ignored; a line that is JSON but
not a row, or metadata that is not a study's, is a :class:`StudyError`.

Safety: a sweep holds :class:`ResultsLock` (``.NAME.lock``) for its whole
duration, so two sweeps never write one file; the journal is created anew
(``O_EXCL | O_NOFOLLOW``) after the old one's rows are in the Parquet file, so
it is never written through a link nor appended to after a cut line.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
import uuid
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from marine_pbc.errors import StudyError, short_repr
from marine_pbc.studies.spec import Study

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
FILES_ERROR = "files_error"
"""Column of a sweep with ``--runs-dir`` whose run files could not all be written: why
(the run's metrics are kept, its status stays ``ok``); absent when every file was written."""
FIXED_LAST = ("wall_time_s", "cpu_time_s", "simulator", "version")
META_HASH = b"marine_pbc.study_hash"
META_STUDY = b"marine_pbc.studies"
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
    fixed = {*FIXED_FIRST, *FIXED_STATUS, *FIXED_LAST, *varied, FILES_ERROR}
    metrics = [c for c in seen if c not in fixed]
    files = [FILES_ERROR] if FILES_ERROR in seen else []
    return [*FIXED_FIRST, *[k for k in varied if k != "seed"], *FIXED_STATUS, *files,
            *metrics, *FIXED_LAST]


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


def _journal_error(jp: Path, line_no: int, what: str) -> StudyError:
    return StudyError(f"{jp}: line {line_no}: expected a study row object, got {what}; "
                      "not a marine-pbc journal (remove it, or use --force to start over)")


def _valid_row(obj: Any) -> bool:
    run = obj.get("run") if isinstance(obj, dict) else None
    return (isinstance(run, int) and not isinstance(run, bool) and run >= 0
            and isinstance(obj.get("status"), str))


def _read_journal(path: Path) -> tuple[str | None, dict[str, Any], list[dict[str, Any]]]:
    """``(study hash, description, rows)`` of the journal (hash None: no journal, or one
    left empty or without a complete first line, e.g. by a full disk)."""
    jp = journal_path(path)
    if os.path.islink(jp):
        raise StudyError(f"{jp}: the journal is a symbolic link; remove it")
    if not jp.is_file():
        return None, {}, []
    header, meta, rows = None, {}, []
    try:
        with open(jp, encoding="utf-8", errors="replace") as f:
            lines = f.readlines()
    except OSError as e:
        raise StudyError(f"{jp}: cannot read the journal ({e.strerror})") from None
    for k, line in enumerate(lines, 1):
        try:
            obj = json.loads(line)
        except (json.JSONDecodeError, RecursionError):
            continue  # a line cut when the study was killed or the disk filled up
        if header is None and not rows and isinstance(obj, dict) and "marine_pbc_journal" in obj:
            if not isinstance(obj.get("study_hash"), str) or \
                    not isinstance(obj.get("study", {}), dict):
                raise _journal_error(jp, k, "a header without a study hash")
            header, meta = obj["study_hash"], obj.get("study", {})
        elif _valid_row(obj):
            if header is None:
                raise _journal_error(jp, k, "a row before the journal's header")
            rows.append(obj)
        else:
            raise _journal_error(jp, k, short_repr(obj, 40))
    return header, meta, rows


def _metadata(path: Path, table: pa.Table) -> tuple[str, dict[str, Any], set[str]]:
    md = table.schema.metadata or {}
    if META_HASH not in md:
        raise StudyError(f"{path}: expected a marine-pbc study results file (no study hash "
                         "in its metadata)")
    try:
        digest = md[META_HASH].decode()
        meta = json.loads(md[META_STUDY])
        json_cols = json.loads(md.get(META_JSON_COLUMNS, b"[]"))
    except (KeyError, UnicodeDecodeError, ValueError, RecursionError):
        meta, json_cols = None, None
    if not (isinstance(meta, dict) and isinstance(json_cols, list)
            and all(isinstance(c, str) for c in json_cols)
            and isinstance(meta.get("grid_keys", []), list)
            and isinstance(meta.get("random_keys", []), list)
            and "run" in table.schema.names):
        raise StudyError(f"{path}: expected a marine-pbc study results file (its metadata "
                         "or columns are not a study's)")
    return digest, meta, set(json_cols)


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
            raise StudyError(f"{path}: expected a study results Parquet file "
                             f"({' '.join(str(e).split())[:200]})") from None
        digest, meta, json_cols = _metadata(path, table)
        for r in table.to_pylist():
            for c in json_cols:
                if isinstance(r.get(c), str):
                    try:
                        r[c] = json.loads(r[c])
                    except ValueError:
                        pass
            if not _valid_row(r):
                raise StudyError(f"{path}: expected a marine-pbc study results file (a row "
                                 f"without a run index and status: {short_repr(r, 60)})")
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
        jp = journal_path(path)
        if jp.is_file():
            raise StudyError(f"{path}: got no such file and an empty journal {jp} (a study "
                             "killed before its first run ended), expected a study results "
                             "file")
        raise StudyError(f"{path}: got no such file, expected a study results file")
    return [rows[k] for k in sorted(rows)], meta, digest


def lock_path(path: Path) -> Path:
    return path.with_name(f".{path.name}.lock")


class ResultsLock:
    """An exclusive lock on a results file (and its journal) for a whole sweep.

    ``fcntl.flock`` on ``.NAME.lock`` beside the file, which holds the owner's pid. The
    kernel drops the lock when its process dies, so a lock file left by a killed sweep
    does not block the next one; the file is removed on release (a sweep that opened
    the old file just before checks, after locking, that the path still names it).
    """

    def __init__(self, path: Path) -> None:
        self.path = lock_path(path)
        self.fd: int | None = None

    def acquire(self) -> ResultsLock:
        import fcntl

        for _ in range(16):
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
            except OSError as e:
                raise StudyError(f"--out: cannot create the lock file {self.path} "
                                 f"({e.strerror})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = os.read(fd, 32).decode(errors="replace").strip() or "?"
                os.close(fd)
                raise StudyError(f"--out: {self.path.with_name(self.path.name[1:-5])} is in use "
                                 f"by another sweep (pid {holder}, lock {self.path}); wait for "
                                 "it to end or stop it") from None
            st, cur = os.fstat(fd), None
            try:
                cur = os.stat(self.path, follow_symlinks=False)
            except FileNotFoundError:
                pass
            if cur is not None and (cur.st_dev, cur.st_ino) == (st.st_dev, st.st_ino):
                if st.st_nlink != 1:
                    os.close(fd)
                    raise StudyError(f"--out: the lock file {self.path} has other names "
                                     "(hard links); remove it")
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                self.fd = fd
                return self
            os.close(fd)  # removed by its previous owner after we opened it: again
        raise StudyError(f"--out: cannot take the lock {self.path}")  # pragma: no cover

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(self.path)
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None

    def __enter__(self) -> ResultsLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def _open_journal(jp: Path) -> Any:
    """A new journal, never through a link: O_EXCL | O_NOFOLLOW (the old one was removed)."""
    try:
        fd = os.open(jp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND | os.O_NOFOLLOW,
                     0o644)
    except OSError as e:
        raise StudyError(f"--out: cannot create the journal {jp} ({e.strerror})") from None
    return os.fdopen(fd, "a", encoding="utf-8")


class ResultsWriter:
    """Collects the rows of one study into its results file (see the module docstring).

    Creating it only checks and reads (nothing is written); :meth:`start` begins: on
    ``resume`` the rows found (file and journal) are first written to the file, then a
    fresh journal is started; the old journal is removed, never appended to (so a cut
    or empty journal left by a full disk does not block a resume, and a journal that is
    a link is never written through).
    """

    def __init__(self, path: str | Path, study: Study, *, resume: bool, force: bool) -> None:
        self.path = Path(path)
        self.study_hash = study.hash
        self.meta = study_description(study)
        self.rows: dict[int, dict[str, Any]] = {}
        jp = journal_path(self.path)
        exists = self.path.exists() or os.path.lexists(jp)
        if exists and not (resume or force):
            raise StudyError(f"--out: {self.path} exists; use --resume to run only the missing "
                             "runs or --force to start over")
        self._last = time.monotonic()
        self._interval = CONSOLIDATE_MIN_S
        self.rewrite_seconds: list[float] = []
        if exists and resume:
            rows, _, digest = read_results(self.path) if self.path.exists() or \
                _read_journal(self.path)[0] is not None else ([], {}, None)
            if digest is not None and digest != self.study_hash:
                raise StudyError(f"--resume: {self.path} holds the results of another study "
                                 f"(hash {digest}, this study {self.study_hash}: the study, "
                                 "its base scenario or a model file changed); use --force to "
                                 "start over")
            self.rows = {r["run"]: r for r in rows}
        self._journal = None

    def start(self) -> None:
        """Begin writing: on resume the rows found go to the file first; then the old
        journal is replaced by a new one. Nothing is written before this call."""
        jp = journal_path(self.path)
        if self.rows:
            self.consolidate()
        try:
            jp.unlink(missing_ok=True)
        except OSError as e:
            raise StudyError(f"--out: cannot remove the old journal {jp} ({e.strerror})") \
                from None
        self._journal = _open_journal(jp)
        self._write_line({"marine_pbc_journal": 1, "study_hash": self.study_hash,
                          "study": self.meta})

    @property
    def done(self) -> set[int]:
        return set(self.rows)

    def _write_line(self, obj: dict[str, Any]) -> None:
        try:
            self._journal.write(json.dumps(obj, allow_nan=True) + "\n")
            self._journal.flush()
        except OSError as e:
            raise StudyError(f"cannot write the journal {journal_path(self.path)} "
                             f"({e.strerror}); {len(self.rows)} rows kept") from None

    def add(self, row: dict[str, Any], *, consolidate: bool = True) -> None:
        """Record ``row`` (a later row of the same run replaces it) in the journal; rewrite
        the file if it is time (``consolidate``; else see :meth:`maybe_consolidate`)."""
        self.rows[row["run"]] = row
        self._write_line(row)
        if consolidate:
            self.maybe_consolidate()

    def maybe_consolidate(self) -> None:
        if time.monotonic() - self._last >= self._interval:
            self.consolidate()

    def consolidate(self) -> None:
        t0 = time.perf_counter()
        try:
            write_table(to_table(list(self.rows.values()), self.meta, self.study_hash),
                        self.path)
        except OSError as e:
            raise StudyError(f"cannot write {self.path} ({e.strerror or e}); the rows "
                             f"written so far are kept in {journal_path(self.path)}: resume "
                             "with --resume") from None
        cost = time.perf_counter() - t0
        self.rewrite_seconds.append(cost)
        self._last = time.monotonic()
        self._interval = max(CONSOLIDATE_MIN_S, CONSOLIDATE_COST_FACTOR * cost)

    def close(self) -> None:
        """Write the final file and remove the journal (no rows at all: no file written,
        an existing one left as it was). If the file cannot be written the journal
        stays (the rows are in it) and :class:`StudyError` says so."""
        try:
            if self.rows:
                self.consolidate()
        finally:
            if self._journal is not None:
                with contextlib.suppress(OSError):
                    self._journal.close()
        if self._journal is not None:
            journal_path(self.path).unlink(missing_ok=True)
