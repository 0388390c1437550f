"""What every navigation sensor model shares: parameter specs, the seeded stream, the clock.

A sensor model is a class built as ``Model(rate_hz, rng, **parameters)`` with its
parameters in SI units and radians, and one or more ``measure`` methods that take the true
quantities and return a reading with the noise of the model, drawn from ``rng`` (a
``numpy.random.Generator``; nothing else is random).  Each model draws a fixed number of
numbers per sample whatever the state (an invalid DVL beam, a USBL dropout still consume
theirs), so the stream a sample sees depends only on the seed and the sample index.

The YAML side of a model is its tuple of :class:`Parameter` (key, unit, default, factor to
SI, kind of check): the scenario parser validates and converts every sensor's keys from it,
so a new sensor is one module (the model and its parameters) and one entry of
:data:`marine_pbc.navigation.sensors.SENSORS` (docs/navigation.md).
"""

from __future__ import annotations

import heapq
import math
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from marine_pbc.physics.kinematics import rotation

__all__ = [
    "STANDARD_GRAVITY",
    "SENSOR_STREAM",
    "Parameter",
    "SensorParameterError",
    "LatencyBuffer",
    "sensor_rng",
    "mounting_rotation",
    "check_rng",
    "check_number",
    "check_vector",
    "SampledSensor",
]

STANDARD_GRAVITY = 9.80665
"""g₀ [m/s²]: the unit "g" of accelerometer datasheets (1 µg = 9.80665e-6 m/s²)."""

SENSOR_STREAM = 0x6E617669
"""Second entropy word of the sensors' Generators (``b"navi"``): a sensor named ``name``
draws from ``default_rng([seed, SENSOR_STREAM, crc32(name)])``, independent of the
measurement noise (``default_rng(seed)``), of the current and of every other sensor, so
adding or removing a sensor changes no other draw."""


class SensorParameterError(ValueError):
    """A sensor model's parameter is invalid; ``field`` names the constructor argument."""

    def __init__(self, field: str, value: Any, expected: str) -> None:
        self.field = field
        self.value = value
        self.expected = expected
        super().__init__(f"{field}: got {value!r}, expected {expected}")


@dataclass(frozen=True)
class Parameter:
    """One YAML key of a sensor type and the constructor argument it becomes.

    ``value_si = value_yaml * scale`` (vectors element-wise); ``kind`` is the check made on
    the YAML value: ``number`` (finite), ``nonnegative``, ``positive``, ``probability``
    (in [0, 1]), ``vector`` (``length`` finite numbers), ``choice`` (one of ``choices``)
    or ``integer`` (one of ``choices``, integers).
    """

    key: str
    """The YAML key (units as the datasheet gives them; angles under ``*_deg``)."""
    field: str
    """The constructor keyword argument (SI units, radians)."""
    default: Any
    """The default, in YAML units (the datasheet value of the model's reference part)."""
    unit: str
    """The YAML unit, as written in error messages and docs/navigation.md."""
    scale: float = 1.0
    """Factor from the YAML unit to SI."""
    kind: str = "nonnegative"
    length: int = 3
    choices: tuple = ()
    doc: str = ""
    below: float | None = None
    """Exclusive upper bound of a number, in YAML units (None: none)."""
    """One line: what it is."""

    def to_si(self, value: Any) -> Any:
        """The YAML value in SI units (a tuple for vectors; choices unchanged)."""
        if self.kind in ("choice", "integer"):
            return value
        if self.kind == "vector":
            return tuple(float(x) * self.scale for x in value)
        return float(value) * self.scale


def sensor_rng(seed: int, name: str) -> np.random.Generator:
    """The Generator of the sensor ``name`` of a scenario with ``seed`` (see
    :data:`SENSOR_STREAM`)."""
    return np.random.default_rng([int(seed), SENSOR_STREAM, zlib.crc32(name.encode())])


def check_rng(rng: Any) -> np.random.Generator:
    """``rng`` if it is a numpy Generator, else TypeError."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    return rng


def check_number(field: str, value: Any, *, positive: bool = False,
                 nonnegative: bool = False, at_most: float | None = None,
                 below: float | None = None) -> float:
    """``value`` as a finite float satisfying the bounds, else SensorParameterError."""
    what = ("a positive number" if positive else
            "a non-negative number" if nonnegative else "a finite number")
    if at_most is not None:
        what += f" <= {at_most:g}"
    if below is not None:
        what += f" < {below:g}"
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SensorParameterError(field, value, what) from None
    if not math.isfinite(x) or (positive and x <= 0) or (nonnegative and x < 0) \
            or (at_most is not None and x > at_most) or (below is not None and x >= below):
        raise SensorParameterError(field, value, what)
    return x


def check_vector(field: str, value: Any, length: int = 3) -> np.ndarray:
    """``value`` as a read-only finite float array of ``length``, else SensorParameterError."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (length,) or not np.all(np.isfinite(arr)):
        raise SensorParameterError(field, value, f"{length} finite numbers")
    arr.setflags(write=False)
    return arr


def mounting_rotation(field: str, rpy: Any) -> np.ndarray:
    """R_bs, sensor frame → body frame, from roll, pitch, yaw [rad] (ZYX, like the vehicle's
    attitude: R_bs = Rz(yaw) Ry(pitch) Rx(roll)); read-only (3, 3)."""
    r = check_vector(field, rpy)
    R = rotation(float(r[0]), float(r[1]), float(r[2]))
    R.setflags(write=False)
    return R


class SampledSensor:
    """A sensor sampled at ``rate_hz``: ``period`` = 1/rate_hz [s] is the Δt of its noise
    discretisation."""

    def __init__(self, rate_hz: float, rng: np.random.Generator) -> None:
        self.rate_hz = check_number("rate_hz", rate_hz, positive=True)
        self.period = 1.0 / self.rate_hz
        self.rng = check_rng(rng)


class LatencyBuffer:
    """Readings in flight: :meth:`push` one that carries ``t_arrival``, :meth:`pop_arrived`
    returns those arrived by a time, in arrival order (ties: in the order pushed).

    The filter applies a delayed fix at its measurement time ``t_measured``; the buffer only
    models when it becomes available.
    """

    def __init__(self) -> None:
        self._heap: list[tuple[float, int, Any]] = []
        self._count = 0

    def push(self, reading: Any) -> None:
        heapq.heappush(self._heap, (float(reading.t_arrival), self._count, reading))
        self._count += 1

    def pop_arrived(self, t: float) -> list:
        """Every reading with ``t_arrival <= t``, removed from the buffer."""
        out = []
        while self._heap and self._heap[0][0] <= t:
            out.append(heapq.heappop(self._heap)[2])
        return out

    def __len__(self) -> int:
        return len(self._heap)
