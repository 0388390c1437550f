"""The time tables of a fast session, filled window by window (:mod:`._tables` computes them).

A window holds the tables of ``steps`` consecutive steps from row ``k0`` (every RK4
stage time of them, and per row d̄ and the noise draws).  Windows follow each other: the
next starts where the last ended, so every row's noise is drawn once and in order however
the steps are grouped (``run``'s chunks, one step at a time, or a step-wise simulation's
control periods).  Their length is a multiple of the control period, so a sample and the
steps of its period share one window; the session's final row has a window of its own
(its stage time only).
"""

from __future__ import annotations

import numpy as np

from marine_pbc.sim.native import _native, _tables

__all__ = ["TableWindows"]


def _ptr(a: np.ndarray):
    assert a.dtype == np.float64 and a.flags.c_contiguous
    return a.ctypes.data_as(_native._D)


class TableWindows:
    """The table buffers of one context ``c`` (at most ``size`` steps) and its windows."""

    def __init__(self, c: _native.Ctx, hook, disturbance, current, n: int, dt: float, *,
                 rk4: bool, every: int, size: int) -> None:
        self.c, self.hook, self.current, self.dt = c, hook, current, dt
        size = max(size, every)  # a whole control period fits in a window
        self.rk4, self.every, self.size = rk4, every, size
        self.terms = _tables.disturbance_terms(disturbance, n)
        self.d_bar_terms = (_tables.time_only_terms(hook.d_bar) if hook.d_bar is not None
                            else None)
        entries = (3 if rk4 else 1) * size
        self.tab = tab = {
            "t": np.zeros(entries), "ref": np.zeros((entries, 3, n)),
            "body": np.zeros((entries, n)),
            "ned": np.zeros((entries, 6)), "noise": np.zeros((size + 1, 2 * n)),
            "dbar": np.zeros((size + 1, n)), "cur": np.zeros((entries, 6)),
        }
        c.tab_t, c.tab_ref = _ptr(tab["t"]), _ptr(tab["ref"])
        c.tab_body, c.tab_ned = _ptr(tab["body"]), _ptr(tab["ned"])
        c.tab_noise, c.tab_dbar = _ptr(tab["noise"]), _ptr(tab["dbar"])
        c.has_current, c.tab_cur = int(current is not None), _ptr(tab["cur"])
        self.window = (0, 0, -1)
        self.time0 = 0.0

    def start(self, time0: float) -> None:
        """A new session whose step k starts at ``time0 + k dt``: no window yet."""
        self.time0 = time0
        self.c.tab_rows = 0
        self.window = (0, 0, -1)

    def fill(self, k0: int, steps: int, rows: int) -> None:
        """Tables for ``steps`` steps from row ``k0`` (or its final row if 0), ``rows`` rows."""
        tab, c, hook = self.tab, self.c, self.hook
        times = _tables.stage_times(self.time0, self.dt, k0, steps, self.rk4)
        L = len(times)
        tab["t"][:L] = times
        _tables.reference_table(hook.reference, times, tab["ref"][:L])
        t_window = _tables.window_times(times, self.rk4 and steps > 0)
        _tables.disturbance_tables(self.terms, times, tab["body"][:L], tab["ned"][:L], t_window)
        if self.current is not None:
            _tables.current_table(self.current, times, t_window, tab["cur"][:L])
        row_t = times[:: 3 if self.rk4 and steps else 1][:rows]
        _tables.d_bar_table(hook.d_bar, row_t, tab["dbar"][:rows], self.d_bar_terms)
        due = np.ones(rows, dtype=bool)
        if hook.mode == "sampled":
            due = (np.arange(k0, k0 + rows) % self.every) == 0
        _tables.noise_table(hook.noise, due, tab["noise"][:rows])
        c.tab_len, c.tab_row0, c.tab_rows = L, k0, rows
        self.window = (k0, rows, steps)

    def cover(self, k: int, last: int) -> int:
        """Tables covering row ``k`` of a session whose final row is ``last``; returns the
        end of the rows they cover (module docstring)."""
        k0, rows, _ = self.window
        if k0 <= k < k0 + rows:
            return k0 + rows
        if k > last:
            from marine_pbc.errors import SimulationError

            raise SimulationError(f"record full: the session was opened for {last + 1} rows")
        if k == last:
            self.fill(k, 0, 1)
            return k + 1
        steps = min(self.size // self.every * self.every, last - k)
        self.fill(k, steps, steps)
        return k + steps


