"""The atomic, deterministic file sink of every recording writer (:func:`write_stream`).

A recording is streamed to a temporary file beside its path (:func:`temp_name`), closed
(with a bounded wait when rerun's file writer died on a write error), made deterministic
(:mod:`marine_pbc.io.recording.rrdfile`) and renamed onto the path; on any error the
temporary is removed and the path is left as it was.
"""

from __future__ import annotations

import os
import secrets
import threading
from collections.abc import Callable
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb
import rerun_bindings as bindings

from marine_pbc.errors import RecordingError
from marine_pbc.io.recording.layout import RECORDING_NAMESPACE
from marine_pbc.io.recording.rrdfile import (
    ChunkIds,
    blueprint_storage,
    captured_stderr,
    deterministic_id,
    patch_file,
    rerun_reason,
    sink_failure,
)

__all__ = ["DISCONNECT_WAIT_S", "FLUSH_POLL_S", "flush", "temp_name", "write_stream"]

FLUSH_POLL_S = 0.5
"""How often a waiting flush checks whether rerun's file writer has died [s]."""

def _remove(path: str) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def write_stream(path: Path, send: Callable[[rr.RecordingStream, ChunkIds], None], *,
                 application_id: str, recording_id: str, blueprint: rrb.Blueprint,
                 footer: bool) -> Path:
    """Write a recording at ``path`` atomically: open a stream saved to a temporary
    beside ``path`` with ``blueprint`` as its default, let ``send(stream, ids)`` send
    every chunk (identified by ``ids``), close it, make the file deterministic and
    rename it onto ``path``. On any error the temporary is removed, ``path`` is left
    as it was and :class:`RecordingError` is raised (see :func:`write_recording`)."""
    directory = path.parent
    if not directory.is_dir():
        raise RecordingError(f"cannot write recording {path}: directory {directory} does not exist")
    tmp = temp_name(path)

    stream: rr.RecordingStream | None = None
    rerun_lines: list[str] = []
    try:
        with captured_stderr() as rerun_lines:
            try:
                # batcher NEVER: nothing is cut by wall-clock time (everything we send
                # is an identified chunk anyway, which the batcher passes through).
                stream = rr.RecordingStream(application_id, recording_id=recording_id,
                                            send_properties=False,
                                            batcher_config=rr.ChunkBatcherConfig.NEVER())
                if not stream.is_enabled():
                    raise RecordingError(
                        f"cannot write recording {path}: rerun logging is disabled "
                        "(is RERUN=off set in the environment?)")
                blueprint_id = _write(stream, tmp, send, application_id=application_id,
                                      blueprint=blueprint, footer=footer)
            finally:
                if stream is not None:
                    _close(stream)
                    stream = None
        # Length-preserving: the blueprint store id rerun drew at random.
        patch_file(tmp, {blueprint_id.encode("ascii"): deterministic_id(
            RECORDING_NAMESPACE, f"blueprint\n{recording_id}", blueprint_id).encode("ascii")})
        os.replace(tmp, path)
    except BaseException as exc:
        _remove(tmp)
        if isinstance(exc, RecordingError) or not isinstance(exc, Exception):
            raise
        reason = rerun_reason(rerun_lines) or (str(exc).splitlines() or [repr(exc)])[0]
        raise RecordingError(f"cannot write recording {path}: {reason}") from exc
    return path


def _write(stream: rr.RecordingStream, tmp: str,
           send: Callable[[rr.RecordingStream, ChunkIds], None], *, application_id: str,
           blueprint: rrb.Blueprint, footer: bool) -> str:
    """Send everything to ``stream`` saved at ``tmp``; return the blueprint's store id."""
    stream.set_log_time_enabled(False)
    stream.set_log_tick_enabled(False)
    ids = ChunkIds()
    storage, blueprint_id = blueprint_storage(blueprint, application_id, ids,
                                              RECORDING_NAMESPACE)
    # No footer by default: its manifest lists columns in hash-map order (not
    # deterministic); the last chunk, END_ENTITY, marks a complete file instead.
    bindings.save(path=tmp, default_blueprint=storage, recording=stream.to_native(),
                  write_footer=footer)
    send(stream, ids)
    flush(stream)
    return blueprint_id


def flush(stream: rr.RecordingStream) -> None:
    """``stream.flush()``, but raise instead of waiting forever when the file writer died.

    rerun's flush can block for good once its file-writer thread has stopped on a
    write error (seen with EFBIG); the thread reports that only in its log, which
    :func:`captured_stderr` collects, so poll with a timeout and look there.
    """
    while True:
        try:
            stream.flush(timeout_sec=FLUSH_POLL_S)
            return
        except RuntimeError as exc:
            if "timeout" not in str(exc).lower() and "timed out" not in str(exc).lower():
                raise
        reason = sink_failure()
        if reason is not None:
            raise _SinkFailed(reason)


class _SinkFailed(Exception):
    """rerun's file writer stopped on a write error (the message is its reason)."""


DISCONNECT_WAIT_S = 2.0
"""How long a failed stream's ``disconnect()`` may take before it is abandoned [s]."""

_ABANDONED: list[rr.RecordingStream] = []
"""Streams whose ``disconnect()`` did not return after a write error (kept referenced)."""


def _close(stream: rr.RecordingStream) -> None:
    """Flush and close the file sink (raises what the file writer hit).

    When rerun's file writer has died (a write error), ``disconnect()`` can wait
    for it forever: it then runs in a daemon thread for at most
    :data:`DISCONNECT_WAIT_S` (while rerun's log is still captured) and the
    stream is abandoned if it has not returned (and rerun's exit hook, which would
    wait for it too, unregistered); the caller removes the file.
    """
    failure = sink_failure()
    if failure is None:
        try:
            flush(stream)
        except _SinkFailed as exc:
            failure = str(exc)
        else:
            stream.disconnect()
            return
    closer = threading.Thread(target=stream.disconnect, daemon=True)
    closer.start()
    closer.join(DISCONNECT_WAIT_S)
    if closer.is_alive():
        _ABANDONED.append(stream)
        # rerun's exit hook would flush the abandoned stream and wait forever too;
        # every stream of ours is disconnected explicitly, so it has nothing to do.
        rr.unregister_shutdown()
    raise _SinkFailed(failure)


def temp_name(path: Path) -> str:
    """``.mpbc-<8 hex>.tmp`` beside ``path``: short and of fixed length, so any
    name the file system accepts for ``path`` works."""
    return str(path.parent / f".mpbc-{secrets.token_hex(4)}.tmp")
