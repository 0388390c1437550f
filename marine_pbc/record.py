"""The run record: preallocated arrays that hold one simulation's history.

The simulator fills one row per step (row ``k`` holds the values at
``t[k] = t0 + k * dt``, t0 = 0 after a reset); logging, metrics and export only read it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

POSE_NAMES = {3: ("x", "y", "psi"), 6: ("x", "y", "z", "phi", "theta", "psi")}
"""Pose coordinate names (NED position, ZYX Euler angles) by DOF count."""

VELOCITY_NAMES = {3: ("u", "v", "r"), 6: ("u", "v", "w", "p", "q", "r")}
"""Body-frame velocity names by DOF count; also the axis names of forces."""

CURRENT_COMPONENTS = {3: 2, 6: 3}
"""Components of the recorded NED current by DOF count: [v_N, v_E] or [v_N, v_E, v_D]."""

CURRENT_NAMES = {3: ("cur_N", "cur_E"), 6: ("cur_N", "cur_E", "cur_D")}
"""CSV names of the NED current components by DOF count."""


@dataclass
class RunRecord:
    """History of one run, one row per recorded instant.

    Attributes
    ----------
    t : (N,) simulation time [s].
    eta : (N, n) true pose η (heading continuous, radians).
    nu : (N, n) true body velocity ν.
    eta_ref : (N, n) reference pose η*.
    error : (N, n) pose error η̃ = η − η* (heading continuous).
    tau_c : (N, n) controller output τc (body frame, generalized force).
    thrust : (N, m) thruster forces [N]: what each thruster applies after its curve, limits,
        dead band and rate limit (the input of the first-order lag, if any); with ideal
        thrusters and no thruster model, the allocator's force as commanded.
    command : (N, m) thruster commands: the curve's units (T200: normalised V; a table:
        its command column); ideal thrusters: the commanded force [N] (= ``thrust``
        without a thruster model).
    zeta : (N, n) the controller's integrator state: IDA-PBC's ζ (39), or a baseline's
        integral of the pose error ∫η̃ dt (PID; backstepping with integral action).
    Hd : (N,) the controller's energy function at the true state: IDA-PBC's H_d (42)
        with α(d̄) (49), backstepping's Lyapunov function V, NaN for PID (it has none).
    tau_d : (N, n) disturbance τd (body frame).
    saturated : (N, m) True where a thruster command hit its limit.
    current : (N, 2) [v_N, v_E] (planar) or (N, 3) [v_N, v_E, v_D] (6 DOF) ocean current
        v_c^n in NED [m/s] at each row, or ``None`` when the run has no current (still water).
    meta : free-form metadata (scenario text, package version, seed, ...).
    """

    n: int
    m: int
    t: np.ndarray
    eta: np.ndarray
    nu: np.ndarray
    eta_ref: np.ndarray
    error: np.ndarray
    tau_c: np.ndarray
    thrust: np.ndarray
    command: np.ndarray
    zeta: np.ndarray
    Hd: np.ndarray
    tau_d: np.ndarray
    saturated: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    length: int = 0
    """Number of rows filled so far (``<= len(t)``)."""
    current: np.ndarray | None = None
    """Ocean current v_c^n per row (N, 2 or 3) [m/s], or None in still water."""

    @classmethod
    def allocate(cls, rows: int, n: int, m: int, meta: dict[str, Any] | None = None,
                 *, current: bool = False) -> RunRecord:
        """Preallocate a record of ``rows`` rows for ``n`` DOF and ``m`` thrusters
        (with a ``current`` series when ``current`` is True)."""
        if n not in POSE_NAMES:
            raise ValueError(f"n must be 3 or 6, got {n}")

        def z(*shape: int) -> np.ndarray:
            return np.zeros(shape)

        return cls(
            n=n,
            m=m,
            t=z(rows),
            eta=z(rows, n),
            nu=z(rows, n),
            eta_ref=z(rows, n),
            error=z(rows, n),
            tau_c=z(rows, n),
            thrust=z(rows, m),
            command=z(rows, m),
            zeta=z(rows, n),
            Hd=z(rows),
            tau_d=z(rows, n),
            saturated=np.zeros((rows, m), dtype=bool),
            meta=dict(meta or {}),
            current=z(rows, CURRENT_COMPONENTS[n]) if current else None,
        )

    @property
    def pose_names(self) -> tuple[str, ...]:
        return POSE_NAMES[self.n]

    @property
    def velocity_names(self) -> tuple[str, ...]:
        return VELOCITY_NAMES[self.n]

    SERIES = (
        "t",
        "eta",
        "nu",
        "eta_ref",
        "error",
        "tau_c",
        "thrust",
        "command",
        "zeta",
        "Hd",
        "tau_d",
        "saturated",
    )
    """Names of the array attributes, in a fixed order."""

    def trimmed(self) -> RunRecord:
        """A view of the filled rows only (no copy)."""
        k = self.length
        kw = {name: getattr(self, name)[:k] for name in self.SERIES}
        cur = None if self.current is None else self.current[:k]
        return RunRecord(n=self.n, m=self.m, meta=self.meta, length=k, current=cur, **kw)

    def relative_velocity(self) -> np.ndarray:
        """Body velocity relative to the water, ν_r = ν − [Rᵀ v_c^n; 0] (N, n); ν in still water."""
        out = np.array(self.nu)
        if self.current is None:
            return out
        v = np.zeros((len(self.t), 3))
        v[:, : self.current.shape[1]] = self.current
        if self.n == 3:
            c, s = np.cos(self.eta[:, 2]), np.sin(self.eta[:, 2])
            out[:, 0] -= c * v[:, 0] + s * v[:, 1]
            out[:, 1] -= -s * v[:, 0] + c * v[:, 1]
            return out
        from marine_pbc.physics.hydrodynamics import rotation  # pure numpy

        R = np.array([rotation(*e[3:6]) for e in self.eta])  # (N, 3, 3)
        out[:, :3] -= np.einsum("kji,kj->ki", R, v)  # Rᵀ v_c^n
        return out


def json_default(obj: Any) -> Any:
    """JSON form of what a record's ``meta`` may hold (``json.dumps(default=...)``): numpy
    arrays as lists, numpy scalars as numbers, sets sorted, paths as strings, anything
    else as its ``repr`` (the recording's ``info/meta`` and the CSV's ``#`` lines)."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, (set, frozenset)):
        return sorted(obj, key=repr)
    if isinstance(obj, Path):
        return str(obj)
    return repr(obj)
