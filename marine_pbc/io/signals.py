"""Signals of the CLI: SIGTERM unwinds like SIGINT, and a critical section holds both.

SIGINT raises :class:`KeyboardInterrupt` (exit 130), SIGTERM raises
:class:`Terminated`, a subclass (exit 143): both unwind through ``finally`` blocks and
``except BaseException`` clean-ups, so temporary files are removed either way.
Stdlib only: installed before the heavy imports.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import Any


class Terminated(KeyboardInterrupt):
    """Raised by the SIGTERM handler: unwinds (and cleans up) like Ctrl-C, exit 143."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise Terminated


def install_signal_handlers() -> dict[int, Any] | None:
    """SIGINT raises KeyboardInterrupt, SIGTERM raises :class:`Terminated`; a signal the
    parent set to be ignored stays ignored. Returns the previous handlers (None when
    not on the main thread, where Python cannot set them)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    previous = {}
    for signum, handler in ((signal.SIGINT, signal.default_int_handler),
                            (signal.SIGTERM, _on_sigterm)):
        old = signal.getsignal(signum)
        previous[signum] = old
        if old is not signal.SIG_IGN:
            signal.signal(signum, handler)
    return previous


def restore_signal_handlers(previous: dict[int, Any] | None) -> None:
    """Put back the handlers :func:`install_signal_handlers` replaced."""
    for signum, handler in (previous or {}).items():
        signal.signal(signum, handler if handler is not None else signal.SIG_DFL)


@contextmanager
def signals_blocked(signals: Iterable[int] = (signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """Hold ``signals`` until the block ends; they take effect afterwards.

    ``pthread_sigmask`` blocks them for this thread; a signal the kernel hands to
    another thread (rerun runs threads) still reaches Python's handler, so the Python
    handlers are also replaced by one that only notes the signal, and the noted
    signals are passed to the previous handlers when the block ends.
    """
    signals = tuple(signals)
    noted: list[int] = []
    previous: dict[int, object] = {}
    if threading.current_thread() is threading.main_thread():
        for signum in signals:
            old = signal.getsignal(signum)
            if callable(old):
                previous[signum] = old
                signal.signal(signum, lambda n, _frame: noted.append(n))
    old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, set(signals))
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
        for signum, handler in previous.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]
        for signum in dict.fromkeys(noted):
            previous[signum](signum, None)  # type: ignore[operator]
