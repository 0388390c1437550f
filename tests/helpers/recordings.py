"""Shared test helpers (from test_recording.py):
SCENARIO, assert_records_equal, geometry, synthetic_record."""

from __future__ import annotations

import numpy as np

from marine_pbc.io.recording import (
    VehicleGeometry,
)
from marine_pbc.record import RunRecord

SCENARIO = "name: circle\nsimulation:\n  dt: 0.01\n  duration: 6.0\n"


def synthetic_record(n: int = 3, m: int = 4, rows: int = 601, dt: float = 0.01,
                     seed: int = 0) -> RunRecord:
    """A vehicle going around a 3.5 m circle (period 75 s) with some noise."""
    rng = np.random.default_rng(seed)
    rec = RunRecord.allocate(rows, n, m, meta={"seed": seed, "dt": dt, "scenario": "circle",
                                               "K_d": np.diag([0.3, 0.5, 0.1])})
    t = np.arange(rows) * dt
    w = 2 * np.pi / 75.0
    rec.t[:] = t
    rec.eta_ref[:, 0] = 3.5 * np.sin(w * t)
    rec.eta_ref[:, 1] = 3.5 * (1 - np.cos(w * t))
    rec.eta_ref[:, -1] = w * t
    rec.eta[:] = rec.eta_ref + 0.01 * rng.standard_normal((rows, n))
    if n == 6:
        rec.eta[:, 3:5] = 0.05 * rng.standard_normal((rows, 2))
    rec.error[:] = rec.eta - rec.eta_ref
    for name in ("nu", "tau_c", "zeta", "tau_d", "thrust"):
        arr = getattr(rec, name)
        arr[:] = rng.standard_normal(arr.shape) * 10.0 ** rng.integers(-8, 8, arr.shape)
    rec.Hd[:] = rng.random(rows)
    rec.saturated[:] = rng.random((rows, m)) > 0.8
    # Special values must survive too.
    rec.Hd[3] = np.nan
    rec.tau_d[4, 0] = np.inf
    rec.tau_d[5, 0] = -0.0
    rec.thrust[6, 0] = 5e-324
    rec.length = rows
    return rec


def geometry(m: int = 4) -> VehicleGeometry:
    s = np.sqrt(0.5)
    pos = np.array([[0.5, 0.35, 0.0], [0.5, -0.35, 0.0], [-0.5, 0.35, 0.0], [-0.5, -0.35, 0.0]])
    dirs = np.array([[s, -s, 0.0], [s, s, 0.0], [s, s, 0.0], [s, -s, 0.0]])
    return VehicleGeometry(pos[:m], dirs[:m], np.array([0.5, 0.35, 0.25]))


def assert_records_equal(a: RunRecord, b: RunRecord) -> None:
    assert (a.n, a.m) == (b.n, b.m)
    for name in RunRecord.SERIES:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        # Exact (bitwise apart from NaN payloads): no tolerance.
        np.testing.assert_array_equal(x, y, err_msg=name, strict=False)
        assert np.array_equal(np.signbit(x), np.signbit(y)), name
