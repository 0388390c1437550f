"""The registry of navigation sensor types (``navigation.sensors.<name>.type``).

Each entry names its model class (``module:Class``, built as
``Class(rate_hz, rng, **parameters)`` with SI parameters), its default rate and the
:class:`~marine_pbc.navigation.sensor_base.Parameter` tuple of its YAML keys; the scenario
parser (:mod:`marine_pbc.scenario.navigation`) reads everything from here.  A new sensor is
one module (its model and parameters) and one ``SENSORS.add`` line below.

=========  ===============================================  ==========================
type       model                                            default part (datasheet)
=========  ===============================================  ==========================
imu        :class:`~marine_pbc.navigation.imu.Imu`          TDK InvenSense ICM-20602
dvl        :class:`~marine_pbc.navigation.dvl.Dvl`          Water Linked DVL A50
depth      :class:`~marine_pbc.navigation.aiding.DepthSensor`  Blue Robotics Bar30
heading    :class:`~marine_pbc.navigation.aiding.HeadingSensor`  VectorNav VN-100
usbl       :class:`~marine_pbc.navigation.aiding.Usbl`      Water Linked UGPS G2
=========  ===============================================  ==========================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from marine_pbc.navigation import aiding, dvl, imu
from marine_pbc.navigation.sensor_base import Parameter
from marine_pbc.registry import Implementation, Registry

__all__ = ["SENSORS", "SENSOR_TYPES", "SensorType"]


@dataclass(frozen=True)
class SensorType(Implementation):
    """A ``type`` of navigation sensor: its class, default rate and YAML parameters."""

    rate_hz: float = 1.0
    """Default sample rate [Hz] (the datasheet's, or its typical use)."""
    parameters: tuple[Parameter, ...] = ()
    """The YAML keys besides ``type``, ``name`` and ``rate_hz``."""

    def parameter(self, key: str) -> Parameter:
        """The parameter of YAML key ``key`` (KeyError if none)."""
        for p in self.parameters:
            if p.key == key:
                return p
        raise KeyError(key)

    def defaults(self) -> dict[str, Any]:
        """Every parameter's default, in SI units, by constructor argument."""
        return {p.field: p.to_si(p.default) for p in self.parameters}

    def build(self, rate_hz: float, rng: np.random.Generator, params: dict) -> Any:
        """The model: ``Class(rate_hz, rng, **params)`` (params in SI units)."""
        return self.load()(rate_hz, rng, **params)


SENSORS: Registry[SensorType] = Registry("sensor", "navigation.sensors.<name>.type")
"""Every navigation sensor ``type``."""
SENSORS.add(SensorType("imu", f"{imu.__name__}:Imu",
                       "accelerometer + gyroscope at a lever arm (ICM-20602)",
                       imu.IMU_RATE_HZ, imu.IMU_PARAMETERS))
SENSORS.add(SensorType("dvl", f"{dvl.__name__}:Dvl",
                       "4-beam Janus DVL, bottom or water track (DVL A50)",
                       dvl.DVL_RATE_HZ, dvl.DVL_PARAMETERS))
SENSORS.add(SensorType("depth", f"{aiding.__name__}:DepthSensor",
                       "pressure depth (Bar30, MS5837-30BA)",
                       aiding.DEPTH_RATE_HZ, aiding.DEPTH_PARAMETERS))
SENSORS.add(SensorType("heading", f"{aiding.__name__}:HeadingSensor",
                       "magnetometer / AHRS heading with an offset (VN-100)",
                       aiding.HEADING_RATE_HZ, aiding.HEADING_PARAMETERS))
SENSORS.add(SensorType("usbl", f"{aiding.__name__}:Usbl",
                       "acoustic position fixes with latency, dropouts, outliers (UGPS G2)",
                       aiding.USBL_RATE_HZ, aiding.USBL_PARAMETERS))

SENSOR_TYPES = SENSORS.names
"""``("imu", "dvl", "depth", "heading", "usbl")``."""
