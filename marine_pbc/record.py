"""The run record: preallocated arrays that hold one simulation's history.

The simulator fills one row per step (row ``k`` holds the values at
``t[k] = t0 + k * dt``, t0 = 0 after a reset); logging, metrics and export only read it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

POSE_NAMES = {3: ("x", "y", "psi"), 6: ("x", "y", "z", "phi", "theta", "psi")}
"""Pose coordinate names (NED position, ZYX Euler angles) by DOF count."""

VELOCITY_NAMES = {3: ("u", "v", "r"), 6: ("u", "v", "w", "p", "q", "r")}
"""Body-frame velocity names by DOF count; also the axis names of forces."""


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
    zeta : (N, n) integrator state ζ.
    Hd : (N,) closed-loop energy H_d (42).
    tau_d : (N, n) disturbance τd (body frame).
    saturated : (N, m) True where a thruster command hit its limit.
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

    @classmethod
    def allocate(cls, rows: int, n: int, m: int, meta: dict[str, Any] | None = None) -> RunRecord:
        """Preallocate a record of ``rows`` rows for ``n`` DOF and ``m`` thrusters."""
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
        return RunRecord(n=self.n, m=self.m, meta=self.meta, length=k, **kw)
