"""Checks shared by the gain dataclasses of the controllers (and the scenario parser)."""

from __future__ import annotations

import numpy as np

from marine_pbc.errors import GainError


def spd_matrix(name: str, K: np.ndarray, n: int, *, semi: bool = False) -> np.ndarray:
    """``K`` (n numbers: the diagonal, or n×n) as a read-only symmetric positive definite
    (``semi``: semi-definite) matrix; raises :class:`GainError` naming ``name``."""
    K = np.array(K, dtype=float)
    if K.ndim == 1:
        K = np.diag(K)
    if K.shape != (n, n):
        raise GainError(name, f"must be {n} numbers or {n}×{n}, got shape {K.shape}")
    if not np.all(np.isfinite(K)):
        raise GainError(name, "must be finite")
    if not np.allclose(K, K.T, rtol=0, atol=1e-12 * max(1.0, np.abs(K).max())):
        raise GainError(name, "must be symmetric")
    low = float(np.linalg.eigvalsh(K).min())
    if low < 0 or (not semi and low <= 0):
        kind = "positive semi-definite" if semi else "positive definite"
        raise GainError(name, f"must be {kind}, eigenvalues {np.linalg.eigvalsh(K)}")
    K.flags.writeable = False
    return K
