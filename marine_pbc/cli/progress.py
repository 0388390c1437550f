"""The progress line of ``marine-pbc run`` (stderr; in place on a terminal)."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import TextIO

PROGRESS_DELAY_S = 2.0
"""Wall time before the first progress line (short runs print none)."""

PROGRESS_INTERVAL_S = 1.0
"""Wall time between progress lines."""


class Progress:
    """``progress(sim_time)`` callback: a line on ``stream`` every
    :data:`PROGRESS_INTERVAL_S` of wall time once the run has taken more than
    :data:`PROGRESS_DELAY_S`; overwritten in place (``\\r``) on a terminal.
    :meth:`start` restarts the clock once set-up is done, so the ETA counts stepping only."""

    def __init__(self, duration: float, stream: TextIO | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.duration = duration
        self.stream = stream or sys.stderr
        self.clock = clock
        self.t0 = clock()
        self.next_at = self.t0 + PROGRESS_DELAY_S
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.printed = False

    def start(self) -> None:
        """(Re)start the clock: call when stepping begins (after set-up and any compile)."""
        self.t0 = self.clock()
        self.next_at = self.t0 + PROGRESS_DELAY_S

    def __call__(self, sim_time: float) -> None:
        now = self.clock()
        if now < self.next_at:
            return
        self.next_at = now + PROGRESS_INTERVAL_S
        elapsed = now - self.t0
        frac = min(max(sim_time / self.duration, 0.0), 1.0) if self.duration > 0 else 1.0
        left = elapsed * (1 - frac) / frac if frac > 0 else math.nan
        line = (f"t = {sim_time:.1f} / {self.duration:g} s ({100 * frac:.0f}%), "
                f"{elapsed:.0f} s elapsed, ~{left:.0f} s left")
        if self.tty:
            self.stream.write("\r" + line + "\033[K")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
        self.printed = True

    def close(self) -> None:
        """End the in-place line (if any)."""
        if self.printed and self.tty:
            self.stream.write("\n")
            self.stream.flush()
