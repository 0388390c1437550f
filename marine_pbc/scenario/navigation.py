"""Parser of the ``navigation:`` section (sensor models, :mod:`marine_pbc.navigation`).

``navigation:`` (omit or null: none; a scenario without it runs as before)::

    navigation:
      sensors:                    # a mapping name -> sensor, or a list of sensors
        imu:   {type: imu, rate_hz: 100, gyro_noise_density_deg: 0.004, ...}
        dvl:   {rate_hz: 4, max_altitude: 50}      # type defaults to the name
      # or: sensors: [{type: usbl, name: usbl_topside, latency: 1.0}, ...]

Each sensor: ``type`` (one of :data:`~marine_pbc.navigation.sensors.SENSOR_TYPES`; in the
mapping form it defaults to the sensor's name), ``name`` (list form only; default the type;
names are unique), ``rate_hz`` (> 0, 1/rate_hz an integer multiple of ``simulation.dt``
and no longer than the run; default the type's) and the type's parameters
(``SENSORS.get(type).parameters``: key, unit, default; docs/navigation.md), converted once
to SI.  Every problem is one ScenarioError
naming the key path (``navigation.sensors.dvl.max_altitude``), the value and what was
expected.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from marine_pbc.errors import ScenarioError
from marine_pbc.navigation.sensor_base import (
    Parameter,
    SensorParameterError,
    sensor_rng,
)
from marine_pbc.navigation.sensors import SENSOR_TYPES, SENSORS, SensorType
from marine_pbc.scenario import checks
from marine_pbc.scenario.config import RATE_MULTIPLE_TOL

__all__ = ["NavigationConfig", "SensorConfig", "parse_navigation", "check_duration",
           "NAVIGATION_KEYS"]

NAVIGATION_KEYS = ("sensors",)
"""The keys of ``navigation:`` (``estimator:`` comes with the filter)."""

SENSOR_KEYS = ("type", "rate_hz")
"""The keys every sensor has besides its type's parameters (``name`` too in a list)."""

_PROBE_SEED = 0
"""Seed of the throw-away model built to validate a sensor's parameters together."""


@dataclass(frozen=True, eq=False)
class SensorConfig:
    """One sensor of ``navigation.sensors``."""

    name: str
    """Its name (the mapping key, or ``name`` / the type in the list form)."""
    type: str
    rate_hz: float
    """Sample rate [Hz]."""
    sample_steps: int
    """Integration steps per sample (1/rate_hz = sample_steps · dt)."""
    params: Mapping[str, Any]
    """The model's constructor arguments, SI units and radians (every parameter, defaults
    filled in)."""
    key_path: str = ""
    """Where it is in the YAML (``navigation.sensors.dvl``, ``navigation.sensors[0]``)."""

    def build(self, seed: int) -> Any:
        """The model, drawing from ``sensor_rng(seed, name)`` (independent per sensor)."""
        return SENSORS.get(self.type).build(self.rate_hz, sensor_rng(seed, self.name),
                                            dict(self.params))


@dataclass(frozen=True, eq=False)
class NavigationConfig:
    """``navigation:``."""

    sensors: tuple[SensorConfig, ...]

    def sensor(self, name: str) -> SensorConfig:
        """The sensor named ``name`` (KeyError if none)."""
        for s in self.sensors:
            if s.name == name:
                return s
        raise KeyError(name)

    def build(self, seed: int) -> dict[str, Any]:
        """Every sensor's model, by name."""
        return {s.name: s.build(seed) for s in self.sensors}


def _expected(p: Parameter) -> str:
    unit = f" [{p.unit}]" if p.unit else ""
    what = {"number": "a finite number", "nonnegative": "a non-negative number",
            "positive": "a positive number",
            "probability": "a probability in [0, 1]"}.get(p.kind, "a value")
    if p.below is not None:
        what += f" below {p.below:g}"
    return f"{what}{unit} ({p.doc})" if p.doc else what + unit


def _parameter(p: Parameter, v: Any, path: str) -> Any:
    key = checks._key(path, p.key)
    if p.kind == "vector":
        return p.to_si(checks._vector(v, key, p.length, f"{p.doc} [{p.unit}]"))
    if p.kind == "choice":
        if not isinstance(v, str) or v not in p.choices:
            raise ScenarioError(key, v, "one of " + ", ".join(p.choices) + f" ({p.doc})")
        return v
    if p.kind == "integer":
        if isinstance(v, bool) or not isinstance(v, int) or v not in p.choices:
            raise ScenarioError(key, v, "one of " + ", ".join(map(str, p.choices))
                                + f" ({p.doc})")
        return int(v)
    x = checks._number(v, key, positive=p.kind == "positive",
                nonnegative=p.kind in ("nonnegative", "probability"), what=_expected(p))
    if p.kind == "probability" and x > 1.0:
        raise ScenarioError(key, v, _expected(p))
    if p.below is not None and not x < p.below:
        raise ScenarioError(key, v, _expected(p))
    return p.to_si(x)


def _rate(d: dict, path: str, entry: SensorType, dt: float,
          duration: float) -> tuple[float, int]:
    rate_v = d.get("rate_hz", entry.rate_hz)
    key = checks._key(path, "rate_hz")
    default = "" if "rate_hz" in d else f" (the default of type {entry.name}; set rate_hz)"
    rate = checks._number(rate_v, key, positive=True, what="a positive sample rate [Hz]")
    ratio = 1.0 / rate / dt
    if not 1.0 / rate <= duration * (1.0 + RATE_MULTIPLE_TOL):  # also inf (1e-310 Hz)
        raise ScenarioError(key, rate_v, f"a rate whose period 1/rate_hz is no longer than "
                                         f"simulation.duration = {duration:g} s{default}")
    k = round(ratio)
    if k < 1 or abs(ratio - k) > RATE_MULTIPLE_TOL * max(1.0, ratio):
        raise ScenarioError(key, rate_v,
                            f"a rate whose period 1/rate_hz is an integer multiple of "
                            f"simulation.dt = {dt:g} s (1/rate_hz / dt = {ratio:.6g}){default}")
    return rate, int(k)


def _check_latency(latency: float, shown: Any, key: str, duration: float) -> None:
    if latency > duration:
        raise ScenarioError(key, shown, f"a latency no longer than simulation.duration = "
                                        f"{duration:g} s (no fix would arrive)")


def _sensor(v: Any, path: str, name: str | None, listed: bool, dt: float,
            duration: float) -> SensorConfig:
    d = checks._mapping(v, path, "a mapping with type, rate_hz and the type's parameters")
    if "type" in d or name not in SENSORS:
        kind = checks._required(d, "type", path, "one of " + ", ".join(SENSOR_TYPES))
    else:
        kind = name
    entry = SENSORS.get(kind, checks._key(path, "type"))
    keys = (*SENSOR_KEYS, *(("name",) if listed else ()), *(p.key for p in entry.parameters))
    checks._check_keys(d, path, keys)
    if listed:
        name = checks._string(d.get("name", kind), checks._key(path, "name"),
                              "a sensor name (a string)")
    assert name is not None
    if not name.strip() or "\0" in name:
        raise ScenarioError(checks._key(path, "name") if listed else path, name,
                            "a non-empty sensor name without NUL characters")
    rate, steps = _rate(d, path, entry, dt, duration)
    params = {p.field: _parameter(p, d[p.key], path) if p.key in d else p.to_si(p.default)
              for p in entry.parameters}
    if "latency" in params:
        _check_latency(params["latency"], d.get("latency", entry.parameter("latency").default),
                       checks._key(path, "latency"), duration)
    try:  # the model's own checks of its parameters together (min < max, angle < 90°)
        entry.build(rate, sensor_rng(_PROBE_SEED, name), dict(params))
    except SensorParameterError as exc:
        p = next((p for p in entry.parameters if p.field == exc.field), None)
        key = checks._key(path, p.key) if p is not None else path
        shown = d.get(p.key, p.default) if p is not None else exc.value
        raise ScenarioError(key, shown, exc.expected) from None
    return SensorConfig(name=name, type=kind, rate_hz=rate, sample_steps=steps,
                        params=MappingProxyType(params), key_path=path)


def parse_navigation(v: Any, dt: float, duration: float) -> NavigationConfig | None:
    """The ``navigation:`` section of a run of step ``dt`` and ``duration``, or None."""
    if v is None:
        return None
    path = "navigation"
    d = checks._mapping(v, path, "a mapping with sensors (or null)")
    checks._check_keys(d, path, NAVIGATION_KEYS)
    what = "a mapping of sensor name -> sensor, or a list of sensors (each with a type)"
    raw = checks._required(d, "sensors", path, what)
    spath = checks._key(path, "sensors")
    if isinstance(raw, list):
        sensors = [_sensor(x, f"{spath}[{i}]", None, True, dt, duration)
                   for i, x in enumerate(raw)]
        seen: dict[str, int] = {}
        for i, s in enumerate(sensors):
            if s.name in seen:
                raise ScenarioError(f"{spath}[{i}].name", s.name,
                                    f"a name not used by {spath}[{seen[s.name]}] "
                                    "(sensor names are unique)")
            seen[s.name] = i
    else:
        m = checks._mapping(raw, spath, what)
        sensors = [_sensor(x, checks._key(spath, k), k, False, dt, duration)
                   for k, x in m.items()]
    if not sensors:
        raise ScenarioError(spath, raw, "at least one sensor (or no navigation section)")
    return NavigationConfig(sensors=tuple(sensors))


def check_duration(nav: NavigationConfig | None, duration: float) -> None:
    """For a run shortened to ``duration`` (``--duration``): ScenarioError at
    ``simulation.duration`` naming the sensor whose latency or sample period is longer."""
    for s in () if nav is None else nav.sensors:
        latency = s.params.get("latency")
        if latency is not None and latency > duration:
            raise ScenarioError("simulation.duration", duration,
                                f"a duration no shorter than {s.key_path}.latency = "
                                f"{latency:g} s (no fix would arrive)")
        if not 1.0 / s.rate_hz <= duration * (1.0 + RATE_MULTIPLE_TOL):
            raise ScenarioError("simulation.duration", duration,
                                f"a duration no shorter than the sample period of "
                                f"{s.key_path} (1/rate_hz = {1.0 / s.rate_hz:g} s)")
