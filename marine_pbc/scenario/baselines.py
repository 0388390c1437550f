"""``controller.type`` and the gains of the baseline controllers under ``controller.gains``.

- ``pid``: ``K_p``, ``K_d``, ``K_i`` (n numbers or n×n; K_p, K_d SPD, K_i SPSD),
  ``feed_forward`` [false], ``anti_windup`` [true].
- ``backstepping``: ``Lambda``, ``K_d``, ``K_p`` (SPD, K_p Λ symmetric), ``integral`` [false].

A gain matrix left out takes the default tuned on the design model
(:meth:`marine_pbc.control.pid.PidGains.tuned`,
:meth:`marine_pbc.control.backstepping.BacksteppingGains.tuned`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from marine_pbc.errors import GainError, ScenarioError

CONTROLLER_TYPES = ("ida_pbc", "pid", "backstepping")
"""Values of ``controller.type`` (``ida_pbc`` is the default)."""

BASELINE_MATRICES = {"pid": ("K_p", "K_d", "K_i"), "backstepping": ("Lambda", "K_d", "K_p")}
"""Gain matrices of each baseline controller, in the order of its gains dataclass."""

BASELINE_FLAGS = {"pid": {"feed_forward": False, "anti_windup": True},
                  "backstepping": {"integral": False}}
"""Boolean options of each baseline controller and their defaults."""

_CONDITIONS = {"K_i": "symmetric positive semi-definite"}


def parse_baseline_gains(kind: str, g: dict, n: int,
                         gain_matrix: Callable[[Any, str, int], np.ndarray]) -> dict:
    """Validated gains of ``kind`` from the mapping ``g`` (``controller.gains``).

    Returns ``{name: read-only (n, n) array or bool}``; matrices left out are absent.
    Raises :class:`ScenarioError` naming ``controller.gains.<key>``.
    """
    from marine_pbc.control.pid import _spd

    gpath = "controller.gains"
    allowed = BASELINE_MATRICES[kind] + tuple(BASELINE_FLAGS[kind])
    unknown = [k for k in g if k not in allowed]
    if unknown:
        raise ScenarioError(f"{gpath}.{unknown[0]}", g[unknown[0]],
                            f"one of {', '.join(allowed)} for controller.type: {kind}")
    out: dict = {}
    for name in BASELINE_MATRICES[kind]:
        if name not in g:
            continue
        path = f"{gpath}.{name}"
        m = gain_matrix(g[name], path, n)
        try:
            m = _spd(name, m, n, semi=name == "K_i")
        except GainError as e:
            cond = _CONDITIONS.get(name, "symmetric positive definite")
            raise ScenarioError(path, g[name], f"a {cond} matrix "
                                f"({str(e).removeprefix(f'{name}: ')})") from None
        out[name] = m
    for name, default in BASELINE_FLAGS[kind].items():
        v = g.get(name, default)
        if not isinstance(v, bool):
            raise ScenarioError(f"{gpath}.{name}", v, "true or false")
        out[name] = v
    if kind == "backstepping" and "Lambda" in out and "K_p" in out:
        KpL = out["K_p"] @ out["Lambda"]
        if not np.allclose(KpL, KpL.T, rtol=0, atol=1e-12 * max(1.0, np.abs(KpL).max())):
            raise ScenarioError(f"{gpath}.K_p", g["K_p"],
                                "K_p with K_p Λ symmetric (e.g. K_p and Lambda both diagonal)")
    return out
