"""Shared test helpers (from test_open_loop.py): full_added_mass, planar_thrust, sixdof_thrust."""

from __future__ import annotations

import numpy as np


def planar_thrust(t: float) -> np.ndarray:
    """Four different smooth time-varying thruster forces [N]."""
    return np.array(
        [
            20 * np.sin(0.3 * t) + 10,
            15 * np.cos(0.2 * t),
            -10 + 5 * np.sin(0.5 * t + 1),
            8 * np.sin(0.1 * t) ** 2,
        ]
    )


def full_added_mass() -> np.ndarray:
    """A full symmetric positive-definite 6×6 M_A, heave added mass 3.6× the rigid mass."""
    M_A = np.diag([150.0, 264, 500, 12, 25, 114.6])
    couplings = {(1, 5): 50.0, (0, 4): 15.0, (1, 3): -10.0, (2, 4): 8.0, (0, 2): 20.0, (3, 5): 2.0}
    for (i, j), value in couplings.items():
        M_A[i, j] = M_A[j, i] = value
    assert np.min(np.linalg.eigvalsh(M_A)) > 0
    return M_A


def sixdof_thrust(t: float) -> np.ndarray:
    k = np.arange(1, 9)
    return 12 * np.sin(0.05 * k * t + k) + 3 * np.cos(0.21 * t * (k % 3 + 1))
