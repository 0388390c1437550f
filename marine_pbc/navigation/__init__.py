"""What the controller knows of the state: measurement models (pure numpy).

- :mod:`~marine_pbc.navigation.noise`: additive Gaussian noise on the controller's inputs
  (the ``noise:`` section; what runs use today).
- Sensor models (the ``navigation:`` section; docs/navigation.md), not yet in the loop:
  :mod:`~marine_pbc.navigation.imu` (IMU at a lever arm), :mod:`~marine_pbc.navigation.dvl`
  (Janus DVL), :mod:`~marine_pbc.navigation.aiding` (pressure depth, heading, USBL), their
  shared parts in :mod:`~marine_pbc.navigation.sensor_base` and the registry of types in
  :mod:`~marine_pbc.navigation.sensors`.
"""
