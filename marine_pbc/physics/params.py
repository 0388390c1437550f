"""Checks of constructor parameters shared by the references and disturbances.

A bad value here is a programming error (the scenario loader validates user
input first), so these raise :class:`ValueError` naming the parameter.
"""

from __future__ import annotations

import math

import numpy as np


def finite(name: str, value: float) -> float:
    """``value`` as a float, or ValueError if it is not a finite number."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return v


def positive(name: str, value: float) -> float:
    """``value`` as a float, or ValueError if it is not finite and > 0."""
    v = finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be positive, got {value!r}")
    return v


def check_dof(n: int, what: str = "n") -> int:
    """``n`` if it is 3 (planar) or 6, else ValueError."""
    if isinstance(n, bool) or n not in (3, 6):
        raise ValueError(f"{what} must be 3 or 6, got {n!r}")
    return int(n)


def vector(name: str, value, lengths: int | tuple[int, ...]) -> np.ndarray:
    """``value`` as a read-only finite 1-D float array of one of ``lengths``."""
    lengths = (lengths,) if isinstance(lengths, int) else lengths
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of numbers, got {value!r}") from None
    if arr.ndim != 1 or arr.shape[0] not in lengths:
        want = " or ".join(str(k) for k in lengths)
        raise ValueError(f"{name} must have {want} components, got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    arr.setflags(write=False)
    return arr
