"""Where the runs of a study execute: a local pool of worker processes, or Dask.

Both engines take the tasks and call ``on_row(row)`` in the calling process
for each finished run, in finishing order; the rows themselves do not depend
on the engine (:mod:`marine_pbc.studies.worker`).

``local``: our own pool of ``multiprocessing`` worker processes (forked on
Linux, spawned elsewhere: :func:`start_method`), one
duplex pipe each, :data:`PREFETCH` tasks in flight per worker so a worker
never waits for the parent. Each worker imports the package and loads the
native fast path once (the parent compiles it into the cache first), then
runs task after task. A worker that dies (killed, crashed) is replaced and
its tasks are sent again, the one it was running counting as an attempt;
after :data:`MAX_ATTEMPTS` deaths on the same run that run becomes an
``error`` row. (``concurrent.futures.ProcessPoolExecutor`` breaks entirely
when one worker dies, hence our own pool.) A worker whose parent dies (even
by SIGKILL) exits at once: on Linux the kernel sends it SIGKILL
(``PR_SET_PDEATHSIG``), elsewhere a thread notices within
:data:`PARENT_POLL_S`; it also closes its copy of the parent's pipe ends, so
it sees the pipe close when the parent goes.

``dask``: ``dask.distributed``: an existing scheduler (``tcp://host:8786``,
workers from ``dask worker`` or dask-jobqueue) or a ``LocalCluster`` of
single-threaded worker processes. The scheduler retries a task whose worker
was lost (``distributed.scheduler.allowed-failures``, 3 by default), after
which the run is an ``error`` row. Workers must see the scenario and model
files at the same paths (shared file system) and run the same marine-pbc.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import multiprocessing
import multiprocessing.connection
import os
import signal
import sys
import threading
import uuid
from collections.abc import Callable, Iterator
from typing import Any

from marine_pbc.studies.worker import Task, execute, failed_row, warm

PREFETCH = 2
"""Tasks in flight per local worker (one running, one waiting in its pipe)."""

MAX_ATTEMPTS = 3
"""Worker deaths tolerated on one run before it is recorded as an error."""

PARENT_POLL_S = 1.0
"""How often a local worker checks that the sweep that started it is still alive [s]."""

SCHEDULER_TIMEOUT_S = 5
"""Longest wait for an existing Dask scheduler to answer [s] (a wrong address fails fast)."""

SCHEDULER_SCHEMES = ("tcp", "tls", "inproc", "ucx", "ws", "wss")
"""Address schemes of dask.distributed's comms (``tcp://host:port`` is the usual one)."""

_PR_SET_PDEATHSIG = 1
"""prctl(2) option: the signal this process gets when its parent thread exits."""

OnRow = Callable[[dict[str, Any]], None]

DASK_CONFIG = {
    "distributed.logging.distributed": "error",
    # A worker's statistical profiler (a stack sample every 10 ms) and GIL monitor cost
    # CPU in the worker process beside the run (measured: 1.3x the CPU seconds of the
    # same run in a plain process with them on); a study does not need them.
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.gil.enabled": False,
    # housekeeping wake-ups of each worker's event loop (defaults 20 ms, 100 ms, 500 ms):
    # a study's tasks last ~0.1-1 s, so coarser ticks lose nothing
    "distributed.admin.tick.interval": "500ms",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}
"""Dask settings for the clusters we start (LocalCluster workers inherit them); for an
existing cluster set them when starting its workers, e.g.
``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False dask worker ADDRESS``."""


def _die_with_parent(parent_pid: int) -> None:
    """Exit as soon as the process that started us is gone (see the module docstring)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # it died before prctl took effect
        os._exit(1)

    def watch() -> None:
        while True:
            threading.Event().wait(PARENT_POLL_S)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="marine-pbc-parent-watch", daemon=True).start()


def _worker_main(conn: multiprocessing.connection.Connection, parent_pid: int,
                 inherited: list[multiprocessing.connection.Connection]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops us (Ctrl-C goes to all)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # its SIGTERM ends us (not the CLI's handler)
    for other in inherited:  # forked copies of the parent's pipe ends: ours would keep
        with contextlib.suppress(OSError):  # our own pipe open after the parent died
            other.close()
    _die_with_parent(parent_pid)
    warm()
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        conn.send(execute(task))


class _Worker:
    def __init__(self, ctx, others: list[_Worker] = ()) -> None:
        self.conn, child = ctx.Pipe(duplex=True)
        inherited = [self.conn, *(w.conn for w in others)] \
            if ctx.get_start_method() == "fork" else []
        self.process = ctx.Process(target=_worker_main, args=(child, os.getpid(), inherited),
                                   daemon=True)
        self.process.start()
        child.close()
        self.inflight: collections.deque[Task] = collections.deque()

    def stop(self, terminate: bool = False) -> None:
        if not terminate:
            with contextlib.suppress(OSError):
                self.conn.send(None)
            self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(timeout=5)
        self.conn.close()


class LocalPool:
    """``workers`` local worker processes kept between calls of :meth:`run` (a tuning's
    batches reuse them: no start-up per batch); a context manager that stops them."""

    def __init__(self, workers: int) -> None:
        self.workers = max(1, int(workers))
        self.pool: list[_Worker] = []
        self.ctx = None

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close(terminate=exc[0] is not None)

    def close(self, terminate: bool = False) -> None:
        for w in self.pool:
            w.stop(terminate=terminate)
        self.pool = []

    def _grow(self, n: int) -> None:
        if self.ctx is None:
            warm()  # compile the fast path once, here, before the workers load it
            self.ctx = multiprocessing.get_context(start_method())
        while len(self.pool) < n:
            self.pool.append(_Worker(self.ctx, self.pool))

    def run(self, tasks: list[Task], on_row: OnRow) -> None:
        """Run ``tasks`` on the pool (see the module docstring), calling ``on_row`` per
        finished run; a worker that dies is replaced."""
        self._grow(min(self.workers, max(1, len(tasks))))
        pool, ctx = self.pool, self.ctx
        pending = collections.deque(tasks)
        attempts: collections.Counter[int] = collections.Counter()
        try:
            while pending or any(w.inflight for w in pool):
                for w in pool:
                    while pending and len(w.inflight) < PREFETCH:
                        task = pending.popleft()
                        w.inflight.append(task)
                        try:
                            w.conn.send(task)
                        except OSError:
                            break  # dead: found below through its sentinel
                waitables = {}
                for w in pool:
                    waitables[w.conn] = w
                    waitables[w.process.sentinel] = w
                ready = multiprocessing.connection.wait(list(waitables))
                dead = set()
                for obj in ready:
                    w = waitables[obj]
                    if obj is w.conn:
                        _receive(w, on_row)
                    elif not w.process.is_alive():
                        dead.add(w)
                for w in dead:
                    _receive(w, on_row)  # results it sent before dying
                    for k, task in enumerate(w.inflight):
                        if k == 0:
                            attempts[task.index] += 1
                        if attempts[task.index] >= MAX_ATTEMPTS:
                            on_row(failed_row(task, "error", f"the worker process died "
                                              f"{MAX_ATTEMPTS} times running this run "
                                              f"(exit code {w.process.exitcode})"))
                        else:
                            pending.appendleft(task)
                    w.inflight.clear()
                    w.stop(terminate=True)
                    pool[pool.index(w)] = _Worker(ctx, [x for x in pool if x is not w])
        except BaseException:
            self.close(terminate=True)
            raise


def run_local(tasks: list[Task], on_row: OnRow, workers: int) -> None:
    """Run ``tasks`` on ``workers`` local processes (see the module docstring)."""
    with LocalPool(workers) as pool:
        pool.run(tasks, on_row)


def _receive(w: _Worker, on_row: OnRow) -> None:
    while w.inflight:
        try:
            if not w.conn.poll():
                return
            row = w.conn.recv()
        except (EOFError, OSError):
            return
        task = w.inflight.popleft()
        assert row["run"] == task.index, (row["run"], task.index)
        on_row(row)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while child processes start (they keep it ignored, and Python and
    asyncio leave an ignored SIGINT alone), so a terminal's Ctrl-C, sent to the whole
    process group, reaches only us; we then shut the workers down."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int) -> Iterator[Any]:
    """A ``dask.distributed.Client``: connected to ``scheduler``, or to a new
    LocalCluster of ``workers`` single-threaded processes (closed on exit), logging quiet."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as e:
        from marine_pbc.errors import StudyError

        raise StudyError(f"--engine dask: needs dask.distributed (pip install "
                         f"'marine-pbc[study]'): {e}") from None
    import dask

    quiet = logging.CRITICAL
    with dask.config.set(DASK_CONFIG):
        saved = {n: logging.getLogger(n).level for n in ("distributed", "tornado", "asyncio")}
        for n in saved:
            logging.getLogger(n).setLevel(logging.ERROR)
        cluster = None
        try:
            if scheduler:
                check_scheduler(scheduler)
                try:
                    with dask.config.set({"distributed.comm.timeouts.connect":
                                          f"{SCHEDULER_TIMEOUT_S}s"}):
                        client = Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s")
                except (Exception, MemoryError) as e:  # noqa: BLE001 - OSError, TimeoutError,
                    # a port that does not speak Dask (garbage frames: ValueError, MemoryError)
                    from marine_pbc.errors import StudyError

                    why = (" ".join(str(e).split())[:160] or type(e).__name__) \
                        if isinstance(e, (OSError, TimeoutError)) else \
                        f"what answers there does not speak the Dask protocol: {type(e).__name__}"
                    raise StudyError(f"--scheduler: cannot connect to a Dask scheduler at "
                                     f"{scheduler!r} within {SCHEDULER_TIMEOUT_S} s "
                                     f"({why})") from None
            else:
                warm()  # same machine: compile the fast path once before the workers start
                with _sigint_ignored():  # inherited: Ctrl-C stops the study, not the workers
                    cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                           processes=True, dashboard_address=None,
                                           silence_logs=logging.ERROR)
                client = Client(cluster)
            try:
                yield client
            finally:
                for n in saved:  # shutdown heartbeats and closed-stream noise
                    logging.getLogger(n).setLevel(quiet)
                client.close()
                if cluster is not None:
                    cluster.close()
        finally:
            for n, level in saved.items():
                logging.getLogger(n).setLevel(level)


def check_scheduler(address: str) -> str:
    """``address`` if it looks like a Dask scheduler address (``[SCHEME://]HOST:PORT``,
    SCHEME one of :data:`SCHEDULER_SCHEMES`), else :class:`StudyError` naming it."""
    import re

    from marine_pbc.errors import StudyError, short_repr

    expected = "a Dask scheduler address such as tcp://host:8786"
    if not address or not address.strip():
        raise StudyError(f"--scheduler: got {short_repr(address)}, expected {expected}")
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    m = re.fullmatch(r"(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.\-]+):([0-9]{1,5})/?", rest)
    if scheme == "inproc" and rest:
        return address
    if scheme not in SCHEDULER_SCHEMES or m is None or not 0 < int(m.group(2)) < 65536:
        raise StudyError(f"--scheduler: got {short_repr(address)}, expected {expected}")
    return address


def run_dask(tasks: list[Task], on_row: OnRow, workers: int,
             scheduler: str | None = None, client: Any = None) -> None:
    """Run ``tasks`` on Dask (see the module docstring); ``client``: an existing
    ``Client`` to use instead of connecting to ``scheduler`` / starting a LocalCluster."""
    if client is None:
        with dask_client(scheduler, workers) as new:
            _submit_all(new, tasks, on_row)
    else:
        _submit_all(client, tasks, on_row)


def _submit_all(client: Any, tasks: list[Task], on_row: OnRow) -> None:
    from dask.distributed import as_completed

    tag = uuid.uuid4().hex[:8]
    futures = {client.submit(execute, t, key=f"marine-pbc-{tag}-{t.index}", pure=False): t
               for t in tasks}
    try:
        for fut in as_completed(futures):
            task = futures[fut]
            try:
                row = fut.result()
            except Exception as e:  # noqa: BLE001 - KilledWorker, lost scheduler, ...
                row = failed_row(task, "error", f"dask: {type(e).__name__}: {e}")
            on_row(row)
            fut.release()
    except BaseException:
        client.cancel(list(futures))
        raise


def start_method() -> str:
    """``fork`` where it is safe and available (Linux, and this process has no other
    thread, e.g. none left by a Dask client: workers then start in milliseconds with
    everything imported and the fast path loaded), else ``spawn``."""
    methods = multiprocessing.get_all_start_methods()
    linux = sys.platform.startswith("linux") and "fork" in methods
    return "fork" if linux and threading.active_count() == 1 else "spawn"


def default_workers() -> int:
    return os.cpu_count() or 1
