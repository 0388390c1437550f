"""Byte-deterministic ``.rrd`` files: our own chunk ids, canonical chunks, quiet rerun logs.

rerun stamps every row and chunk with a time-based id (TUID), batches logged
rows on a wall-clock timer, gives the blueprint store a random id, lists the
footer's manifest in hash-map order, and its blueprint views get ``uuid4`` ids.
To make the same record give the same bytes, the writer

- builds every chunk itself and sends it fully identified (row ids and chunk id
  from :class:`ChunkIds`, a counter), so the batcher passes it through as is
  (``Chunk.from_record_batch`` keeps the ids of an identified batch);
- captures what is logged through rerun's archetypes (static data, the
  blueprint, the recording name) in a memory stream and re-sends it one row per
  chunk in log order, re-identified;
- writes no footer by default (its manifest lists columns in hash-map order; a
  last ``info/end`` chunk marks a complete file instead, see the reader);
- overwrites, in the finished file, the two things rerun still draws at random:
  the row id of each ``SetStoreInfo`` message and the blueprint store id
  (:func:`patch_file`).

:func:`captured_stderr` keeps rerun's own log lines (written by its native
threads straight to file descriptor 2) off the terminal while our stream runs,
and returns them so that a failure can quote the reason.
"""

from __future__ import annotations

import contextlib
import os
import re
import struct
import tempfile
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import Chunk

ROW_ID = "rerun.controls.RowId"

TUID_TIME_NS = 1_700_000_000_000_000_000
"""Time part of every row/chunk id we write (a fixed instant, 2023-11-14): ids are
ordered by their counter alone, as rerun orders them by creation."""

_MSG_HEADER = struct.Struct("<QQ")  # message kind, payload length
_STREAM_HEADER_BYTES = 12  # b"RRF2", version (4 bytes), options (4 bytes)
_SET_STORE_INFO = 1
_FOOTER = 0  # rerun's footer message (then a fixed-size stream footer with its CRC)
_WALL_CLOCK_TIMELINES = ("log_time", "log_tick")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


class ChunkIds:
    """Deterministic TUIDs: ``(TUID_TIME_NS, counter)``, one per row and per chunk."""

    def __init__(self) -> None:
        self._next = 1

    def take(self, count: int) -> np.ndarray:
        ids = np.empty(count, dtype=[("time", ">u8"), ("inc", ">u8")])
        ids["time"] = TUID_TIME_NS
        ids["inc"] = np.arange(self._next, self._next + count, dtype=np.uint64)
        self._next += count
        return ids

    def identify(self, chunk: Chunk) -> Chunk:
        """``chunk`` with our row ids and chunk id (data unchanged)."""
        return self.identify_batch(chunk.to_record_batch())

    def identify_batch(self, rb: pa.RecordBatch) -> Chunk:
        n = rb.num_rows
        ids = self.take(n + 1)
        rows = pa.FixedSizeBinaryArray.from_buffers(pa.binary(16), n,
                                                    [None, pa.py_buffer(ids[1:].tobytes())])
        i = rb.schema.get_field_index(ROW_ID)
        rb = rb.set_column(i, rb.schema.field(i), rows)
        meta = dict(rb.schema.metadata or {})
        meta[b"rerun:id"] = ("chunk_" + ids[:1].tobytes().hex().upper()).encode("ascii")
        (out,) = Chunk.from_record_batch(rb.replace_schema_metadata(meta))
        return out


def _rows_in_log_order(chunks: list[Chunk]) -> list[pa.RecordBatch]:
    """Every row of ``chunks`` as a one-row batch, in the order rerun logged them.

    rerun's row ids grow with every log call, so sorting by them undoes whatever
    grouping its batcher chose (which depends on timing).
    """
    rows: list[tuple[bytes, pa.RecordBatch]] = []
    for chunk in chunks:
        rb = chunk.to_record_batch()
        clocks = [c for c in _WALL_CLOCK_TIMELINES if c in rb.schema.names]
        if clocks:  # the blueprint stream stamps wall-clock log time and ticks
            rb = rb.drop_columns(clocks)
        ids = rb.column(ROW_ID).to_pylist()
        for k in range(rb.num_rows):
            rows.append((ids[k], rb.slice(k, 1)))
    rows.sort(key=lambda r: r[0])
    return [rb for _, rb in rows]


def _read_back(data: bytes, kind: str) -> list[Chunk]:
    with tempfile.TemporaryDirectory(prefix="mpbc-") as tmp:
        path = Path(tmp) / "m.rrd"
        path.write_bytes(data)
        reader = rr.chunk.RrdReader(path)
        stores = reader.blueprints() if kind == "blueprint" else reader.recordings()
        return [c for s in stores for c in reader.stream(store=s)]


def _fix_view_ids(blueprint: rrb.Blueprint, namespace: uuid.UUID) -> None:
    """Replace the ``uuid4`` ids of the blueprint's containers and views by
    ``uuid5`` ids of their position in the tree."""

    def walk(node: object, where: str) -> None:
        if hasattr(node, "id"):
            node.id = uuid.uuid5(namespace, where)  # type: ignore[attr-defined]
        for j, child in enumerate(getattr(node, "contents", None) or ()):
            if not isinstance(child, str):
                walk(child, f"{where}/{j}")

    walk(blueprint.root_container, "root")


def blueprint_storage(blueprint: rrb.Blueprint, application_id: str, ids: ChunkIds,
                      namespace: uuid.UUID) -> tuple[object, str]:
    """A memory sink holding ``blueprint`` as identified chunks, and its store id.

    The store id is rerun's random one; :func:`patch_file` replaces it.
    """
    from rerun.blueprint.api import create_in_memory_blueprint
    from rerun_bindings import new_blueprint

    _fix_view_ids(blueprint, namespace)
    raw = create_in_memory_blueprint(application_id=application_id, blueprint=blueprint)
    rows = _rows_in_log_order(_read_back(raw.drain_as_bytes(), "blueprint"))
    stream = rr.RecordingStream._from_native(new_blueprint(
        application_id=application_id, make_default=False, make_thread_default=False,
        default_enabled=True))
    memory = stream.memory_recording()
    stream.send_chunks([ids.identify_batch(rb) for rb in rows])
    stream.flush()
    return memory.storage, stream.get_recording_id()


def captured_chunks(send: Callable[[rr.RecordingStream], None], ids: ChunkIds) -> list[Chunk]:
    """What ``send(stream)`` logs (static archetypes, ``send_recording_name``), as
    identified chunks of one row each, in log order."""
    stream = rr.RecordingStream("capture", recording_id="capture", send_properties=False,
                                batcher_config=rr.ChunkBatcherConfig.NEVER())
    stream.set_log_time_enabled(False)
    stream.set_log_tick_enabled(False)
    memory = stream.memory_recording()
    send(stream)
    stream.flush()
    rows = _rows_in_log_order(_read_back(memory.drain_as_bytes(), "recording"))
    return [ids.identify_batch(rb) for rb in rows]


def deterministic_id(namespace: uuid.UUID, key: str, like: str) -> str:
    """A string of the same length and shape as rerun's store id ``like``
    (``rec_`` + 32 hex digits), from ``key``."""
    prefix = like[: len(like) - 32]
    return prefix + uuid.uuid5(namespace, key).hex


def patch_file(path: str, replacements: dict[bytes, bytes]) -> None:
    """Make the random parts of a finished ``.rrd`` file deterministic.

    Walks the message framing (a 16-byte header: kind and payload length), sets
    the row id of every ``SetStoreInfo`` message (protobuf: a ``Tuid`` of two
    fixed64 fields at the start) to a fixed value, and replaces every occurrence
    of each key of ``replacements`` (same length) in the payloads, up to rerun's
    footer if there is one (byte offsets do not move). Reads one message at a time.
    """
    for old, new in replacements.items():
        if len(old) != len(new):
            raise ValueError("replacements must keep the length")
    with open(path, "r+b") as f:
        pos = _STREAM_HEADER_BYTES
        f.seek(pos)
        n_store_info = 0
        while True:
            header = f.read(_MSG_HEADER.size)
            if len(header) < _MSG_HEADER.size:
                break
            kind, length = _MSG_HEADER.unpack(header)
            if kind == _FOOTER:
                break  # left alone: its CRC covers it
            start = pos + _MSG_HEADER.size
            payload = bytearray(f.read(length))
            if len(payload) != length:
                raise ValueError(f"message at byte {pos} is cut short")
            changed = False
            if kind == _SET_STORE_INFO and payload[:3] == b"\x0a\x12\x09" and payload[11] == 0x11:
                n_store_info += 1
                payload[3:11] = struct.pack("<Q", TUID_TIME_NS)
                payload[12:20] = struct.pack("<Q", n_store_info)
                changed = True
            for old, new in replacements.items():
                if old in payload:
                    payload = bytearray(payload.replace(old, new))
                    changed = True
            if changed:
                f.seek(start)
                f.write(payload)
            pos = start + length
            f.seek(pos)


_capture: tempfile._TemporaryFileWrapper | None = None  # type: ignore[type-arg]


@contextlib.contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """Send file descriptor 2 to a temporary file while the block runs.

    Yields a list that, after the block, holds the captured lines (ANSI colours
    removed). rerun's native threads log to fd 2 directly (not through Python),
    so redirecting the descriptor is the only way to keep them off the terminal.
    """
    global _capture
    lines: list[str] = []
    try:
        saved = os.dup(2)
    except OSError:  # no stderr at all: nothing to protect
        yield lines
        return
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        _capture = sink
        try:
            yield lines
        finally:
            _capture = None
            os.dup2(saved, 2)
            os.close(saved)
            lines.extend(_read_lines(sink))


def _read_lines(sink: object) -> list[str]:
    text = os.pread(sink.fileno(), 64 * 1024, 0).decode("utf-8", "replace")  # type: ignore[attr-defined]
    return [_ANSI.sub("", line).strip() for line in text.splitlines() if line.strip()]


def sink_failure() -> str | None:
    """rerun's reason if its file writer has logged an error so far (inside
    :func:`captured_stderr`), else ``None``."""
    if _capture is None:
        return None
    lines = [line for line in _read_lines(_capture) if " ERROR " in f" {line} "]
    return rerun_reason(lines) if lines else None


def rerun_reason(lines: list[str]) -> str | None:
    """The most telling part of rerun's captured log lines (its first error), if any."""
    for level in ("ERROR", "WARN"):
        for line in lines:
            if f" {level} " in f" {line} " and "write_footer=false" not in line:
                return line.rsplit(": ", 1)[-1]
    return None
