"""Parser of the ``current:`` section (ocean currents, :mod:`marine_pbc.physics.currents`).

``current:`` (omit or null: still water)::

    type constant:      velocity [v_N, v_E] (planar) | [v_N, v_E(, v_D)] (free) in m/s,
                        or speed (m/s) + direction_deg (towards which it flows, from
                        north, clockwise: 90 = flowing east); start [0], end [forever]
    type gauss_markov:  speed: {mean, time_constant, sigma, min, max, initial [mean]} (m/s, s)
                        direction_deg: {the same keys, in degrees}; start [0], end [forever]

Gauss–Markov: ẋ + (x − mean)/time_constant = w, clipped to [min, max], σ = ``sigma`` the
stationary standard deviation, discretised exactly on the integration grid and drawn from
its own Generator seeded from ``seed`` (independent of the measurement noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from marine_pbc.errors import ScenarioError
from marine_pbc.physics.currents import CURRENTS
from marine_pbc.scenario.checks import (
    _check_keys,
    _choice,
    _key,
    _mapping,
    _number,
    _required,
    _vector,
    _window,
)

CURRENT_TYPES = CURRENTS.names
PROCESS_KEYS = ("mean", "time_constant", "sigma", "min", "max", "initial")


@dataclass(frozen=True, eq=False)
class CurrentConfig:
    """``current:``: ``kind`` the YAML ``type``; ``params`` in SI units and radians:

    - ``constant`` → ``velocity`` (2 or 3 numbers), ``start``, ``end``
    - ``gauss_markov`` → ``speed`` and ``direction`` mappings of
      {mean, time_constant, sigma, min, max, initial}, ``start``, ``end``
    """

    kind: str
    params: Any

    def build(self, seed: int, dt: float) -> Any:
        """The current object; a Gauss–Markov one draws from ``current_rng(seed)``, step ``dt``."""
        return CURRENTS.get(self.kind).build(dict(self.params), seed, dt)


def _process(v: Any, path: str, unit: str, degrees: bool) -> dict:
    d = _mapping(v, path, f"a mapping of {', '.join(PROCESS_KEYS)}")
    _check_keys(d, path, PROCESS_KEYS)
    conv = math.radians if degrees else float
    mean = _number(_required(d, "mean", path, f"the mean [{unit}]"), _key(path, "mean"),
                   what=f"the mean [{unit}]")
    tc = _number(_required(d, "time_constant", path, "a positive time constant 1/μ [s]"),
                 _key(path, "time_constant"), positive=True,
                 what="a positive time constant 1/μ [s]")
    sigma = _number(d.get("sigma", 0.0), _key(path, "sigma"), nonnegative=True,
                    what=f"a non-negative stationary standard deviation [{unit}]")
    if not degrees and mean < 0:
        raise ScenarioError(_key(path, "mean"), d["mean"], "a non-negative mean speed [m/s]")
    from marine_pbc.physics.currents import default_bounds

    lo_d, hi_d = default_bounds(mean, sigma, speed=not degrees)  # mean ± 3σ
    lo = _number(d.get("min", lo_d), _key(path, "min"), what=f"the lower bound [{unit}]")
    hi = _number(d.get("max", hi_d), _key(path, "max"), what=f"the upper bound [{unit}]")
    if "min" in d and "max" in d and lo > hi:
        raise ScenarioError(_key(path, "max"), d.get("max", hi), f"an upper bound >= min "
                            f"= {lo:g} {unit}")
    init = _number(d.get("initial", mean), _key(path, "initial"),
                   what=f"the initial value [{unit}]")
    if not degrees and lo < 0:
        raise ScenarioError(_key(path, "min"), d.get("min"), "a non-negative speed bound [m/s]")
    if not lo <= mean <= hi:
        raise ScenarioError(_key(path, "mean"), d["mean"], f"a mean within [min, max] = "
                            f"[{lo:g}, {hi:g}] {unit}")
    if not lo <= init <= hi:
        raise ScenarioError(_key(path, "initial"), d.get("initial"), f"an initial value within "
                            f"[min, max] = [{lo:g}, {hi:g}] {unit}")

    return {"mean": conv(mean), "time_constant": tc, "sigma": conv(sigma), "min": conv(lo),
            "max": conv(hi), "initial": conv(init)}


def _constant_params(d: dict, path: str, n: int) -> dict[str, Any]:
    p: dict[str, Any] = {}
    _check_keys(d, path, ("type", "velocity", "speed", "direction_deg", "start", "end"))
    if "velocity" in d and ("speed" in d or "direction_deg" in d):
        raise ScenarioError(_key(path, "speed"), d.get("speed", d.get("direction_deg")),
                            "either velocity or speed + direction_deg, not both")
    if "velocity" in d:
        vel = d["velocity"]
        if n == 3:
            p["velocity"] = _vector(vel, _key(path, "velocity"), 2, "[v_N, v_E] in m/s")
        else:
            length = len(vel) if isinstance(vel, list) and len(vel) in (2, 3) else 3
            p["velocity"] = _vector(vel, _key(path, "velocity"), length,
                                    "[v_N, v_E] or [v_N, v_E, v_D] in m/s")
    else:
        speed = _number(_required(d, "speed", path, "a speed [m/s] (with direction_deg) "
                                  "or velocity [v_N, v_E]"), _key(path, "speed"),
                        nonnegative=True, what="a non-negative speed [m/s]")
        beta = math.radians(_number(_required(d, "direction_deg", path,
                                              "the direction it flows towards [deg from "
                                              "north, clockwise]"),
                                    _key(path, "direction_deg")))
        p["velocity"] = (speed * math.cos(beta), speed * math.sin(beta))
    return p


def _gauss_markov_params(d: dict, path: str, n: int) -> dict[str, Any]:
    p: dict[str, Any] = {}
    _check_keys(d, path, ("type", "speed", "direction_deg", "start", "end"))
    p["speed"] = MappingProxyType(_process(
        _required(d, "speed", path, "a mapping of " + ", ".join(PROCESS_KEYS)),
        _key(path, "speed"), "m/s", False))
    p["direction"] = MappingProxyType(_process(
        _required(d, "direction_deg", path, "a mapping of " + ", ".join(PROCESS_KEYS)),
        _key(path, "direction_deg"), "deg", True))
    return p


CURRENT_PARAMETERS = MappingProxyType({"constant": _constant_params,
                                       "gauss_markov": _gauss_markov_params})
"""The YAML parameter parser of each ``current.type`` (``CURRENTS`` in
:mod:`marine_pbc.physics.currents`), without the window (``start``, ``end``)."""


def parse_current(v: Any, n: int) -> CurrentConfig | None:
    """The ``current:`` section for a vehicle of ``n`` DOF, or None (still water)."""
    if v is None:
        return None
    path = "current"
    d = _mapping(v, path, "a mapping with a type (constant or gauss_markov), or null")
    kind = _choice(_required(d, "type", path, "one of " + ", ".join(CURRENT_TYPES)),
                   _key(path, "type"), CURRENT_TYPES)
    p = CURRENT_PARAMETERS[kind](d, path, n)
    p["start"], p["end"] = _window(d, path)
    return CurrentConfig(kind=kind, params=MappingProxyType(p))
