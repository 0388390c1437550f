"""Per-sample error series of a finished run and the integrals over its steps.

- position error: Euclidean norm of the position components of ``record.error``
  (x, y planar; x, y, z free), in m;
- heading error: ``|e_psi|`` with the heading continuous (unwrapped), so a full extra
  turn counts as 2π of error, as in the quadratic V_d of the paper;
- 6-DOF runs also: depth error ``|z̃|`` [m], roll ``|φ̃|`` and pitch ``|θ̃|`` [rad];
- integrals over the steps (:func:`effort`, :func:`saturated_any_time`): each sample
  stands for the step that follows it.

A record whose ``length`` is 0 is taken as full (all rows), like the CSV export.
The window statistics built on these are in :mod:`marine_pbc.analysis.metrics`
(which re-exports every name here).
"""

from __future__ import annotations

import numpy as np

from marine_pbc.record import RunRecord

__all__ = [
    "SPATIAL_ERRORS",
    "WINDOW_TIME_RTOL",
    "effort",
    "filled",
    "heading_error_abs",
    "position_error_norm",
    "saturated_any_time",
    "spatial_errors_abs",
    "time_slack",
]

WINDOW_TIME_RTOL = 1e-9
"""A sample belongs to a window when ``start − ε <= t <= end + ε`` with
ε = this × max(1 s, |boundary|). The recorded times are the simulator's
accumulated clock (``t += dt``), which drifts from k·dt by ~1e-11 s over
15 000 steps (150.00000000000855 instead of 150): without the slack the
last sample would fall outside the window that ends at the duration, and a
sample meant to sit on a boundary could fall on either side of it. ε stays
far below any time step (1.5e-7 s at t = 150 s)."""


SPATIAL_ERRORS = (("depth", 2, "m"), ("roll", 3, "deg"), ("pitch", 4, "deg"))
"""The further errors of a 6-DOF run: (name, column of ``record.error``, display unit)."""


def filled(record: RunRecord) -> RunRecord:
    """``record`` with its filled rows only (all rows when ``length`` is 0)."""
    return record.trimmed() if record.length > 0 else record


def position_error_norm(record: RunRecord) -> np.ndarray:
    """(N,) Euclidean norm of the position part of the pose error [m]."""
    rec = filled(record)
    k = 2 if rec.n == 3 else 3
    return np.linalg.norm(np.asarray(rec.error)[:, :k], axis=1)


def heading_error_abs(record: RunRecord) -> np.ndarray:
    """(N,) |e_psi| [rad], heading continuous."""
    rec = filled(record)
    return np.abs(np.asarray(rec.error)[:, rec.n - 1])


def time_slack(b: float) -> float:
    """The slack ε of a window boundary ``b`` [s] (:data:`WINDOW_TIME_RTOL`)."""
    return WINDOW_TIME_RTOL * max(1.0, abs(b))


def spatial_errors_abs(record: RunRecord) -> np.ndarray | None:
    """(N, 3) |z̃| [m], |φ̃| [rad], |θ̃| [rad] of a 6-DOF run (:data:`SPATIAL_ERRORS`);
    None for a planar run."""
    rec = filled(record)
    if rec.n != 6:
        return None
    return np.abs(np.asarray(rec.error, dtype=float)[:, [c for _, c, _ in SPATIAL_ERRORS]])



def effort(record) -> float:
    """Control effort ∫‖τc‖² dt ≈ Σ_k ‖τc[k]‖² (t[k+1] − t[k]) [N² s] (each sample
    stands for the step that follows it, as for the saturated time)."""
    t = np.asarray(record.t, float)
    if t.size < 2:
        return 0.0
    sq = np.sum(np.asarray(record.tau_c, float) ** 2, axis=1)
    return float(np.sum(sq[:-1] * np.diff(t)))


def saturated_any_time(record) -> float:
    """Σ_k any_j saturated[k, j] · (t[k+1] − t[k]) [s]: the time at least one thruster is
    saturated (each sample stands for the step that follows it)."""
    t = np.asarray(record.t, float)
    if t.size < 2 or not record.m:
        return 0.0
    sat = np.asarray(record.saturated, bool).any(axis=1)
    return float(np.sum(sat[:-1] * np.diff(t)))
