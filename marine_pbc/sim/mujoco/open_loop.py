"""The open-loop control hook: thrust commands as a function of time, no controller."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from marine_pbc.record import RunRecord

__all__ = ["OpenLoop"]


class OpenLoop:
    """Open-loop thrust: ``thrust(t) -> (m,)`` commands, no controller states."""

    n_states = 0

    def __init__(self, thrust: Callable[[float], np.ndarray]) -> None:
        self.thrust = thrust
        self._empty = np.zeros(0)

    def reset(self, z0: np.ndarray | None) -> None:
        return None

    def begin_step(self, k: int, t: float) -> None:
        return None

    def __call__(self, t, eta, nu, z):
        return np.asarray(self.thrust(t), dtype=float), self._empty

    def write_row(self, record: RunRecord, row: int) -> None:
        return None
